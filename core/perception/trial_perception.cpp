#include "core/perception/trial_perception.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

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
  return perceive_scan({q}, seed, faults);
}

PerceivedMap TrialPerception::perceive_scan(const std::vector<Eigen::Vector4d>& qs, uint64_t seed,
                                            const SensorFaults& faults) const {
  if (qs.empty()) throw std::invalid_argument("perceive_scan: no scan pose");
  set_stereo_threads(1);
  PerceivedMap out;
  PerceptionPipeline pipeline(robot_, scene_.robot.X_WB, settings_);
  for (size_t i = 0; i < qs.size(); ++i) {
    const uint64_t frame_seed = derive_seed(
        seed, i == 0 ? std::string("perception") : "perception.scan." + std::to_string(i));
    const auto t_sim = std::chrono::steady_clock::now();
    SensorFrame frame = sim_.simulate(qs[i], frame_seed);
    inject_faults(frame, faults, frame_seed);
    out.simulation_s += seconds_since(t_sim);
    const FrameResult r = pipeline.process(frame);
    out.perception_s += r.times.total_s;
    out.map_points += total_points(r.filtered);
    out.cloud.insert(out.cloud.end(), r.filtered.begin(), r.filtered.end());
    out.warnings.insert(out.warnings.end(), r.warnings.begin(), r.warnings.end());
  }
  const Eigen::Vector4d& q = qs.back();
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

std::vector<Eigen::Vector4d> swing_sweep_waypoints(const Backhoe& robot, const Eigen::Vector4d& q0,
                                                   double sweep_rad) {
  if (!(sweep_rad >= 0.0 && sweep_rad <= 2.0 * M_PI)) {
    throw std::invalid_argument("scan sweep " + std::to_string(sweep_rad) +
                                " rad: expected 0 to 2 pi");
  }
  const JointLimits& swing = robot.limits()[0];
  Eigen::Vector4d a = q0, b = q0;
  a(0) = std::clamp(q0(0) - 0.5 * sweep_rad, swing.lower_rad, swing.upper_rad);
  b(0) = std::clamp(q0(0) + 0.5 * sweep_rad, swing.lower_rad, swing.upper_rad);
  return {q0, a, b, q0};
}

double swing_sweep_duration_s(const Backhoe& robot, const std::vector<Eigen::Vector4d>& waypoints) {
  const double v = robot.limits()[0].velocity_rad_s;
  // The planners' default cap (TimeParameterizationSettings) where the URDF gives no limit.
  const double a = robot.acceleration_limits(1.0)(0);
  double t = 0.0;
  for (size_t i = 1; i < waypoints.size(); ++i) {
    const double d = std::abs(waypoints[i](0) - waypoints[i - 1](0));
    t += d > v * v / a ? d / v + v / a : 2.0 * std::sqrt(d / a);
  }
  return t;
}

std::vector<Eigen::Vector4d> swing_sweep(const Backhoe& robot, const Eigen::Vector4d& q0,
                                         double sweep_rad, int frames) {
  if (frames < 1) {
    throw std::invalid_argument("scan frames " + std::to_string(frames) + ": expected >= 1");
  }
  const std::vector<Eigen::Vector4d> w = swing_sweep_waypoints(robot, q0, sweep_rad);
  // Arc length of the swing along q0 -> a -> b -> q0; frame k at k / frames of it.
  std::vector<double> at{0.0};
  for (size_t i = 1; i < w.size(); ++i) at.push_back(at.back() + std::abs(w[i](0) - w[i - 1](0)));
  std::vector<Eigen::Vector4d> qs;
  for (int k = 0; k < frames; ++k) {
    const double s = at.back() * k / frames;
    size_t i = 1;
    while (i + 1 < w.size() && at[i] < s) ++i;
    const double len = at[i] - at[i - 1];
    const double u = len > 0.0 ? (s - at[i - 1]) / len : 0.0;
    qs.push_back(w[i - 1] + u * (w[i] - w[i - 1]));
  }
  return qs;
}

}  // namespace backhoe
