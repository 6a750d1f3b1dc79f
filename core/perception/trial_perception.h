#pragma once
/// @file
/// The perceived map of one benchmark trial: the scene's rig simulated at a joint state and
/// processed by the perception pipeline into the OctoMap the planners' map backends use, with
/// its perception time and its accuracy against the ground truth. For the runner.
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "core/perception/faults.h"
#include "core/perception/map_accuracy.h"
#include "core/perception/pipeline.h"
#include "core/perception/sensors.h"
#include "core/robot/backhoe.h"
#include "core/scene/scene.h"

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
  const Scene& scene_;
  const Backhoe& robot_;
  PerceptionSettings settings_;
  SensorSimulator sim_;
  std::vector<VoxelKey> truth_;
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
/// The way-points of that sweep (q0, one end, the other end, q0): what the arm moves through.
std::vector<Eigen::Vector4d> swing_sweep_waypoints(const Backhoe& robot, const Eigen::Vector4d& q0,
                                                   double sweep_rad);

}  // namespace backhoe
