#pragma once
/// @file
/// The perceived map of one benchmark trial: the scene's rig simulated at a joint state and
/// processed by the perception pipeline into the OctoMap the planners' map backends use, with
/// its perception time and its accuracy against the ground truth. For the runner.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "core/perception/faults.h"
#include "core/perception/map_accuracy.h"
#include "core/perception/pipeline.h"
#include "core/perception/sensors.h"
#include "core/robot/backhoe.h"
#include "core/scene/scene.h"
#include "core/scene/voxelize.h"

namespace backhoe {

struct PerceivedMap {
  PerceptionMap map;          ///< map.octree() is the octomap::OcTree
  double simulation_s = 0.0;  ///< sensor simulation (ray casting, rendering): not the robot's cost
  double perception_s = 0.0;  ///< the pipeline, raw scans and images to the updated map [s]
  MapAccuracy accuracy;       ///< against the ground truth at the map resolution
  double iou() const { return accuracy.all.iou(); }
  size_t map_points = 0;  ///< points that went into the map
  /// Every frame's self-filtered cloud (what went into the map), in W: what the semantics
  /// (core/perception/semantics.h) segment.
  FusedCloud cloud;
  std::vector<std::string> warnings;  ///< the pipeline's (a dead sensor, dropped values, ...)
};

/// What stays fixed over the trials of one scene, built once: the sensor simulator (static scene
/// meshes) and the ground-truth voxels at the map resolution. Keeps references to `scene` and
/// `robot`, which must outlive it.
class TrialPerception {
 public:
  /// Throws std::invalid_argument for bad settings (see PerceptionPipeline).
  TrialPerception(const Scene& scene, const Backhoe& robot,
                  const PerceptionSettings& settings = {});
  /// One frame of the rig at joint state q into a fresh map. Sensor noise (and fault) streams
  /// derive from derive_seed(seed, "perception"), so the same seed gives the same map. Faulty
  /// frames degrade the map and add warnings; they never throw. Block matching runs on one
  /// thread. The near field for the accuracy split is the stereo camera's range at q.
  PerceivedMap perceive(const Eigen::Vector4d& q, uint64_t seed,
                        const SensorFaults& faults = {}) const;
  /// A scan: one frame at each joint state of `qs`, in order, fused into one map (the pipeline
  /// updates the same OctoMap frame by frame, each frame self-filtered at its own q). Frame i's
  /// noise derives from derive_seed(seed, "perception") for i = 0 (so a one-pose scan is
  /// perceive()) and derive_seed(seed, "perception.scan.<i>") after. perception_s and
  /// simulation_s sum over the frames; the accuracy's near field is the stereo range at the
  /// last pose. Throws std::invalid_argument for an empty `qs`.
  PerceivedMap perceive_scan(const std::vector<Eigen::Vector4d>& qs, uint64_t seed,
                             const SensorFaults& faults = {}) const;
  const std::vector<VoxelKey>& truth() const { return truth_; }
  const PerceptionSettings& settings() const { return settings_; }

 private:
  friend class MapFusion;
  const Scene& scene_;
  const Backhoe& robot_;
  PerceptionSettings settings_;
  SensorSimulator sim_;
  std::vector<VoxelKey> truth_;
};

/// A map fused frame by frame over a trial (what perceive_scan does in one call, kept open): the
/// scan before the task, then the frames the rig takes while the arm works, each rendered and
/// self-filtered at the joint state it was taken at, into the same OctoMap. Keeps a reference to
/// `rig`, which must outlive it. Block matching runs on one thread.
class MapFusion {
 public:
  explicit MapFusion(const TrialPerception& rig);
  /// One frame of the rig at joint state q, its sensor noise (and faults) from `frame_seed`,
  /// taken at task time t_s (moving obstacles where they are then; 0: before the task).
  void add_frame(const Eigen::Vector4d& q, uint64_t frame_seed, const SensorFaults& faults = {},
                 double t_s = 0.0);
  /// Frees the map's voxels the arm fills at joint state q (its collision shapes grown by the
  /// self filter's padding): the arm is there, so nothing else is. A frame's self filter drops the
  /// points on the arm, but the arm hides what is behind it, so no ray clears the voxels it has
  /// moved into since they were seen (the soil it dug, a surface it passed close to). Returns
  /// how many were cleared.
  size_t clear_arm(const Eigen::Vector4d& q);
  int frames() const { return frames_; }
  const PerceptionMap& map() const { return pipeline_.map(); }
  /// The map as it stands against the ground truth, its near field the stereo camera's range at
  /// q (the arm at q is what the robot-leak count looks for).
  MapAccuracy accuracy(const Eigen::Vector4d& q) const;
  double perception_s() const { return perception_s_; }  ///< the pipeline, over every frame [s]
  double simulation_s() const { return simulation_s_; }  ///< the sensor simulation [s]
  size_t map_points() const { return map_points_; }
  /// Every frame's self-filtered cloud so far, in W (PerceivedMap::cloud).
  const FusedCloud& cloud() const { return cloud_; }
  const std::vector<std::string>& warnings() const { return warnings_; }
  /// The map and its accuracy at q (as perceive_scan returns them); the fusion is left empty.
  PerceivedMap finish(const Eigen::Vector4d& q);

 private:
  const TrialPerception& rig_;
  PerceptionPipeline pipeline_;
  SelfFilter arm_;
  int frames_ = 0;
  double perception_s_ = 0.0, simulation_s_ = 0.0;
  size_t map_points_ = 0;
  FusedCloud cloud_;
  std::vector<std::string> warnings_;
};

/// The joint states of a swing sweep from q0, as a machine scans its site before it works: the
/// swing to q0 - sweep/2, across to q0 + sweep/2 and back to q0 (each end clamped to the swing
/// limits), boom, stick and bucket held, `frames` sensor poses spread evenly along the way
/// (the first at q0). Throws std::invalid_argument for frames < 1 or a sweep outside
/// [0, 2 pi].
std::vector<Eigen::Vector4d> swing_sweep(const Backhoe& robot, const Eigen::Vector4d& q0,
                                         double sweep_rad, int frames);
/// The time the swing takes through `waypoints` (only the swing moves), each leg from rest to
/// rest at the URDF's swing velocity and acceleration limits (1 rad/s^2, the planners' default
/// cap, where the URDF has none; a trapezoid, or a triangle on a short leg) [s].
double swing_sweep_duration_s(const Backhoe& robot, const std::vector<Eigen::Vector4d>& waypoints);
/// How far the measured contents of each voxel of `cloud` may lie from the surface they
/// measured: `sigmas` times the range sigma (SensorCloud::range_sigma_m + r^2 *
/// range_sigma_per_m2) of its farthest-measured point, r that point's range from its sensor's
/// origin [m]; per voxel key of `resolution_m` (OctoMap's grid), for the points inside one of
/// `within_W` (every point when empty), one entry per voxel, sorted by key. What a perceived
/// map's soil labelling allows a voxel (core/collision/voxel_map.h, perceived_soil_voxels).
/// Throws std::invalid_argument for a resolution that is not positive or a negative or
/// non-finite `sigmas`.
std::vector<std::pair<VoxelKey, double>> voxel_measurement_tolerances(
    const FusedCloud& cloud, double resolution_m, const std::vector<Eigen::AlignedBox3d>& within_W,
    double sigmas = 3.0);

/// The way-points of that sweep (q0, one end, the other end, q0): what the arm moves through.
std::vector<Eigen::Vector4d> swing_sweep_waypoints(const Backhoe& robot, const Eigen::Vector4d& q0,
                                                   double sweep_rad);

}  // namespace backhoe
