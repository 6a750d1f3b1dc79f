# Perception: simulated lasers and stereo, shadow filter, block matching, fusion, voxel grid,
# self filter, OctoMap building, map accuracy and semantics. PCL, OpenCV, Embree and OctoMap stay
# inside this library (linked PRIVATE, headers SYSTEM); the public headers use Eigen and std only.
# VTK is only an optional dependency of the PCL components we use (io, 2d via segmentation), and
# importing Debian's VTK targets fails without MPI: keep PCL from looking for it.
set(CMAKE_DISABLE_FIND_PACKAGE_VTK TRUE)
find_package(PCL 1.13 REQUIRED COMPONENTS common filters segmentation sample_consensus io kdtree search)
find_package(embree 3 REQUIRED)
find_package(octomap REQUIRED)
# Debian ships OpenCV's modules without OpenCVConfig.cmake unless libopencv-dev is installed, so
# the three modules we use are found directly.
find_path(BACKHOE_OPENCV_INCLUDE_DIR opencv2/calib3d.hpp PATH_SUFFIXES opencv4 REQUIRED)
find_library(BACKHOE_OPENCV_CORE opencv_core REQUIRED)
find_library(BACKHOE_OPENCV_IMGPROC opencv_imgproc REQUIRED)
find_library(BACKHOE_OPENCV_CALIB3D opencv_calib3d REQUIRED)

backhoe_add_library(perception
  SOURCES ray_caster.cpp sensors.cpp pipeline.cpp map_accuracy.cpp semantics.cpp faults.cpp
    trial_perception.cpp unknown_space.cpp voxel_downsample.cpp
  DEPS backhoe::scene backhoe::robot)
target_include_directories(backhoe_perception SYSTEM PRIVATE
  ${PCL_INCLUDE_DIRS} ${BACKHOE_OPENCV_INCLUDE_DIR} ${OCTOMAP_INCLUDE_DIRS})
target_compile_definitions(backhoe_perception PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(backhoe_perception PRIVATE
  backhoe::io
  ${PCL_LIBRARIES}
  embree ${OCTOMAP_LIBRARIES}
  ${BACKHOE_OPENCV_CALIB3D} ${BACKHOE_OPENCV_IMGPROC} ${BACKHOE_OPENCV_CORE})
