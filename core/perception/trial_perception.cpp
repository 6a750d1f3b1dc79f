#include "core/perception/trial_perception.h"

#include <chrono>

#include "core/scene/seed.h"

namespace backhoe {

namespace {
double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

TrialPerception::TrialPerception(const Scene& scene, const Backhoe& robot,
                                 const PerceptionSettings& settings)
    : scene_(scene),
      robot_(robot),
      settings_(settings),
      sim_(scene, robot),
      truth_(ground_truth_voxels(scene, settings.map.resolution_m)) {
  // Validates the settings now rather than at the first trial.
  PerceptionPipeline check(robot_, scene_.robot.X_WB, settings_);
}

PerceivedMap TrialPerception::perceive(const Eigen::Vector4d& q, uint64_t seed,
                                       const SensorFaults& faults) const {
  set_stereo_threads(1);
  const uint64_t frame_seed = derive_seed(seed, "perception");
  const auto t_sim = std::chrono::steady_clock::now();
  SensorFrame frame = sim_.simulate(q, frame_seed);
  inject_faults(frame, faults, frame_seed);
  PerceivedMap out;
  out.simulation_s = seconds_since(t_sim);
  PerceptionPipeline pipeline(robot_, scene_.robot.X_WB, settings_);
  const FrameResult r = pipeline.process(frame);
  out.perception_s = r.times.total_s;
  out.map_points = total_points(r.filtered);
  out.warnings = r.warnings;
  Eigen::Vector3d near_center = scene_.robot.X_WB.translation();
  double near_radius = 0.0;
  if (scene_.sensors.stereo) {
    near_center =
        sensor_pose(robot_, scene_.robot.X_WB, q, scene_.sensors.stereo->X_US).translation();
    near_radius = scene_.sensors.stereo->max_range_m;
  }
  out.accuracy =
      evaluate_map(pipeline.map(), truth_, near_center, near_radius, robot_, scene_.robot.X_WB, q);
  out.map = std::move(pipeline.map());
  return out;
}

}  // namespace backhoe
