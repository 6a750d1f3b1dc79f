#pragma once
/// @file
/// Perception after the sensors (the paper's Fig. 3): fuse the per-sensor clouds in W, reduce
/// them with a voxel grid (PCL VoxelGrid), remove the robot's own points (self filter at the
/// current joint state) and insert them into an OctoMap occupancy octree by ray casting from each
/// sensor's origin, so free, occupied and unknown space are all modelled. The map is the
/// collision map the planners use, saved as a pruned binary .bt.
#include <Eigen/Geometry>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/perception/sensors.h"
#include "core/robot/backhoe.h"
#include "core/scene/voxelize.h"

namespace octomap {
class OcTree;
}

namespace backhoe {

struct MapSettings {
  double resolution_m = 0.1;
  double prob_hit = 0.7;  ///< OctoMap's sensor model (its defaults)
  double prob_miss = 0.4;
  double clamp_min = 0.1192;
  double clamp_max = 0.971;
  /// Rays clear free space only up to this distance from the sensor (-1: up to every end point);
  /// end points farther away are still marked occupied. The map serves the arm's collision
  /// checks, so free space beyond its reach buys nothing but time (see the README's numbers).
  double free_space_range_m = -1.0;
  /// Free space is carved by one ray per cube of this size around the ray ends (after the
  /// free-space range cut; 0: every ray);
  /// every end point still marks its voxel occupied. Near the sensor the rays of neighbouring
  /// points cross the same voxels anyway; far away they diverge and each adds its own free voxels,
  /// which is what dominates the insertion time.
  double free_ray_leaf_m = 0.0;
  /// Apply a frame's voxel updates in one walk of the tree (true) or with one
  /// OcTree::updateNode per voxel (false, OctoMap's own path); the two give identical trees.
  bool batch_update = true;
  /// Free space farther than this from the sensor [m] is carved in cells of 2 x 2 x 2 voxels
  /// (the octree's depth 15: 0.2 m at 0.1 m resolution), as a pruned node, wherever the cell
  /// holds no end point of the scan and the map has no finer detail there (those cells are
  /// carved voxel by voxel as before). Occupied space keeps full resolution. -1: never. Needs
  /// batch_update.
  double coarse_free_beyond_m = -1.0;
};

enum class Occupancy { kUnknown, kFree, kOccupied };

/// What one insertion did.
struct InsertStats {
  size_t points = 0;             ///< finite points given
  size_t free_rays = 0;          ///< rays cast for free space (after the free-ray leaf cut)
  size_t free_voxels = 0;        ///< distinct voxels updated as free
  size_t occupied_voxels = 0;    ///< distinct voxels updated as occupied
  size_t coarse_free_cells = 0;  ///< distinct 2 x 2 x 2 cells updated as free
  InsertStats& operator+=(const InsertStats& o) {
    points += o.points;
    free_rays += o.free_rays;
    free_voxels += o.free_voxels;
    occupied_voxels += o.occupied_voxels;
    coarse_free_cells += o.coarse_free_cells;
    return *this;
  }
};

/// An OctoMap occupancy octree. Throws std::invalid_argument for a resolution that is not
/// positive and finite or probabilities outside (0, 1).
class PerceptionMap {
 public:
  explicit PerceptionMap(const MapSettings& settings = {});
  ~PerceptionMap();
  PerceptionMap(PerceptionMap&&) noexcept;
  PerceptionMap& operator=(PerceptionMap&&) noexcept;

  /// Inserts one sensor's points by ray casting from its origin (OctoMap's computeRayKeys): the
  /// end voxels become more occupied, the voxels the rays cross more free, each voxel updated once
  /// per call (as OctoMap's discretised insertPointCloud). A point beyond the cloud's max range
  /// only clears space up to it (OctoMap's semantics); free space is cleared up to
  /// free_space_range_m. The cloud's free_ends_W only clear free space up to them. Non-finite
  /// points are skipped.
  InsertStats insert(const SensorCloud& cloud);
  /// Inserts every sensor's cloud of one frame (each as insert() does), then updates the inner
  /// nodes once for the frame instead of once per sensor.
  InsertStats insert(const FusedCloud& clouds);
  /// The baseline: stock OcTree::insertPointCloud of every point, no discretisation.
  void insert_stock(const SensorCloud& cloud);

  Occupancy state_at(const Eigen::Vector3d& p_W) const;
  /// Keys (voxel_key convention of core/scene/voxelize.h) of every occupied voxel at the map
  /// resolution, pruned nodes expanded; sorted.
  std::vector<VoxelKey> occupied_keys() const;
  size_t num_leaf_nodes() const;
  double resolution_m() const;
  /// The pruned binary (.bt) serialisation of the maximum-likelihood map.
  std::string to_bt() const;
  /// Writes to_bt() to `path`; throws std::runtime_error naming the path on failure.
  void write_bt(const std::string& path) const;
  /// The full serialisation (.ot: every node's log-odds, not pruned): what a later frame builds
  /// on, and what two maps must share to be the same map.
  std::string to_ot() const;
  /// Reads a .bt file; throws std::runtime_error naming the path if it cannot be read.
  /// `settings` apply to later inserts (the resolution is the file's).
  static PerceptionMap read_bt(const std::string& path, const MapSettings& settings = {});
  /// The OctoMap tree itself, for consumers that link OctoMap (FCL's OcTree collision backend).
  const octomap::OcTree& octree() const { return *tree_; }
  /// Marks free every occupied voxel (at the map resolution, pruned nodes split) inside
  /// `bounds_W` whose centre `taken` says something else fills, at the clamping minimum of the
  /// log-odds: what MoveIt's occupancy map updater does with the cells of the robot's own
  /// model. Returns how many.
  size_t clear_occupied(const Eigen::AlignedBox3d& bounds_W,
                        const std::function<bool(const Eigen::Vector3d&)>& taken);

 private:
  InsertStats insert_leaves(const SensorCloud& cloud);
  std::unique_ptr<octomap::OcTree> tree_;
  double free_space_range_m_ = -1.0;
  double free_ray_leaf_m_ = 0.0;
  bool batch_update_ = true;
  double coarse_free_beyond_m_ = -1.0;
};

/// PCL VoxelGrid's downsample of each sensor's cloud (one centroid per occupied leaf of `leaf_m`),
/// origins kept, computed by voxel_downsample (voxel_downsample.h: the same leaves, order and
/// centroids as PCL, without its sort). Throws std::invalid_argument for a leaf that is not
/// positive and finite.
FusedCloud voxel_grid(const FusedCloud& cloud, double leaf_m);
/// The same with pcl::VoxelGrid itself: the reference voxel_grid is tested and timed against.
FusedCloud voxel_grid_pcl(const FusedCloud& cloud, double leaf_m);

/// Removes the robot from the clouds at joint state q, with its collision shapes inflated by
/// `padding_m`, by the two tests of robot_body_filter (ROS): the contains test (the point lies on
/// the inflated robot) and the shadow test (the point is seen through the inflated robot: the
/// segment from the sensor to it crosses a shape first). A real sensor cannot see through the
/// arm, so a point behind it is an artifact of its silhouette: block matching's mixed
/// disparities at the bucket's edge, a laser's veiling return. Left in, such points become
/// phantom voxels hanging in the air where the arm stood during the scan.
class SelfFilter {
 public:
  /// Throws std::invalid_argument for a negative or non-finite padding.
  SelfFilter(const Backhoe& robot, const Eigen::Isometry3d& X_WB, double padding_m);
  /// True when p_W lies within padding of any shape at q (shapes posed by set_state).
  bool on_robot(const Eigen::Vector3f& p_W) const;
  /// True when the segment from origin_W to p_W (p_W excluded) enters a shape inflated by
  /// `inflate_m` (not by the padding: what hides a point is the arm itself, blurred by the
  /// sensor). A shape the origin lies in hides nothing.
  /// `entry`, when given, gets where the segment first enters a shape (0..1 along it).
  bool seen_through_robot(const Eigen::Vector3f& origin_W, const Eigen::Vector3f& p_W,
                          float inflate_m = 0.0f, float* entry = nullptr) const;
  void set_state(const Eigen::Vector4d& q);
  /// Filters in place: the points on the robot move from points_W to free_ends_W (their rays
  /// still clear the space in front of the arm, as MoveIt's self filter does). Dropped: the
  /// points seen through the arm inflated by the padding, the ray extended by 3 range sigma (the
  /// point may be the arm's surface measured nearer; SensorCloud::range_sigma_m); their rays
  /// clear only up to the arm (the point where they enter it goes to free_ends_W).
  /// Returns how many points left points_W; `shadowed`, when given, gets how many of them were
  /// dropped.
  size_t apply(FusedCloud& cloud, size_t* shadowed = nullptr) const;

 private:
  struct Posed {
    LinkShape::Type type;
    Eigen::Isometry3f X_SW;  // world -> shape frame
    Eigen::Vector3f extent;  // box: half sizes + padding; cylinder: (r + pad, half length + pad)
    Eigen::Vector3f center_W;
    float bound_radius;  // bounding sphere for a quick reject
  };
  const Backhoe& robot_;
  Eigen::Isometry3d X_WB_;
  double padding_m_;
  std::vector<Posed> shapes_;
};

struct PerceptionSettings {
  ShadowFilterSettings shadow;
  double voxel_leaf_m = 0.1;  ///< VoxelGrid leaf, usually the map resolution
  /// Reproject every n-th disparity pixel of every n-th row. A step of 2 saves ~4 ms of voxel
  /// grid but lost 0.008 of IoU on truck_loading (block matching leaves holes, and the denser
  /// cloud fills them): off by default.
  int stereo_pixel_step = 1;
  double self_padding_m = 0.2;  ///< grows the link shapes for the self filter
  /// The map: OctoMap's sensor model; free space cleared within 12 m of each sensor (the shipped
  /// arm reaches about 9 m from the swing axis) by one ray per 0.3 m cube of ray ends.
  /// Free space beyond 2 m of the sensor in 0.2 m cells (see MapSettings).
  MapSettings map{0.1, 0.7, 0.4, 0.1192, 0.971, 12.0, 0.3, true, 2.0};
  /// Sensor health: a frame is processed whatever it holds, but these raise a warning in the
  /// result. A laser returning fewer than this fraction of its beams (truck_loading: ~0.75 for a
  /// healthy laser, the rest is sky)...
  double min_laser_return_fraction = 0.5;
  /// ...or whose shadow filter removes more than this fraction of its returns (healthy: ~0.01;
  /// range noise makes neighbouring returns look like veiling points)...
  double max_shadow_fraction = 0.1;
  /// ...a stereo pair with valid disparities at fewer than this fraction of its pixels
  /// (healthy: ~0.6), or a left image whose grey levels vary less than this (std dev).
  double min_disparity_fraction = 0.1;
  double min_image_contrast = 2.0;
};

/// Wall time of each stage of one frame [s] (steady clock).
struct StageTimes {
  double shadow_s = 0, stereo_match_s = 0, reproject_s = 0, fuse_s = 0, voxel_s = 0, self_s = 0,
         insert_s = 0, total_s = 0;
};

/// What one sensor delivered in a frame.
struct SensorReport {
  std::string sensor;
  size_t cells = 0;    ///< beams x steps, or pixels
  size_t returns = 0;  ///< valid ranges (after dropping those outside the range), or disparities
  size_t dropped = 0;  ///< laser: non-finite or out-of-range values dropped before filtering
  size_t shadow_removed = 0;
  size_t points = 0;  ///< in the raw fused cloud
};

struct FrameResult {
  FusedCloud raw;       ///< laser points after the shadow filter plus the stereo points, in W
  FusedCloud filtered;  ///< after the voxel grid and the self filter: what went into the map
  size_t shadow_removed = 0, self_removed = 0;
  size_t self_shadowed = 0;  ///< of self_removed: points seen through the robot (dropped)
  InsertStats inserted;
  StageTimes times;
  std::vector<SensorReport> sensors;
  /// A sensor that saw nothing or too little, values dropped, a black image, ...: the frame is
  /// still used, with what it holds.
  std::vector<std::string> warnings;
};

/// The robot's perception: raw sensor frames in, the updated map out.
class PerceptionPipeline {
 public:
  /// Throws std::invalid_argument for bad settings (zero voxel size, negative padding, ...).
  PerceptionPipeline(const Backhoe& robot, const Eigen::Isometry3d& X_WB,
                     const PerceptionSettings& settings = {});
  /// Processes one frame: shadow filter, block matching, fusion, voxel grid, self filter at the
  /// frame's q, map update. Faulty data degrades the result and never throws: laser ranges that
  /// are not finite or outside the sensor's range are dropped, a stereo pair that cannot be
  /// matched (wrong image sizes) is skipped, and each is named in the warnings, as is a sensor
  /// that returned too little (see PerceptionSettings). A frame in which no sensor returned
  /// anything leaves the map as it was and says so.
  FrameResult process(const SensorFrame& frame);
  const PerceptionMap& map() const { return map_; }
  PerceptionMap& map() { return map_; }
  const PerceptionSettings& settings() const { return settings_; }

 private:
  PerceptionSettings settings_;
  SelfFilter self_filter_;
  PerceptionMap map_;
};

/// The clouds of a frame without any filtering (no shadow filter, voxel grid or self filter):
/// what the baseline inserts.
FusedCloud raw_fused_cloud(const SensorFrame& frame);

/// Saves the fused points (every sensor) as binary PCD / PLY; throws std::runtime_error naming the
/// path on failure.
void save_pcd(const FusedCloud& cloud, const std::string& path);
void save_ply(const FusedCloud& cloud, const std::string& path);

}  // namespace backhoe
