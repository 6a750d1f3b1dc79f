backhoe_add_test(robot_test SOURCES kinematics_test.cpp urdf_loader_test.cpp DEPS backhoe::robot)

# The shipped robots are valid URDF for the reference parser's own tool too.
find_program(CHECK_URDF check_urdf)
if(CHECK_URDF)
  foreach(robot backhoe compact_backhoe)
    add_test(NAME check_urdf.${robot}
             COMMAND ${CHECK_URDF} ${BACKHOE_SCENES_DIR}/robots/${robot}.urdf)
  endforeach()
endif()
