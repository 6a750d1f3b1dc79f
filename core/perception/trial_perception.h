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
  size_t map_points = 0;              ///< points that went into the map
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
  const std::vector<VoxelKey>& truth() const { return truth_; }
  const PerceptionSettings& settings() const { return settings_; }

 private:
  const Scene& scene_;
  const Backhoe& robot_;
  PerceptionSettings settings_;
  SensorSimulator sim_;
  std::vector<VoxelKey> truth_;
};

}  // namespace backhoe
