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

std::vector<std::pair<VoxelKey, double>> voxel_measurement_tolerances(
    const FusedCloud& cloud, double resolution_m, const std::vector<Eigen::AlignedBox3d>& within_W,
    double sigmas) {
  if (!(resolution_m > 0.0) || !std::isfinite(resolution_m)) {
    throw std::invalid_argument("voxel_measurement_tolerances: resolution " +
                                std::to_string(resolution_m) + " m, expected a positive length");
  }
  if (!(sigmas >= 0.0) || !std::isfinite(sigmas)) {
    throw std::invalid_argument("voxel_measurement_tolerances: sigmas " + std::to_string(sigmas) +
                                ", expected a number >= 0");
  }
  std::vector<std::pair<VoxelKey, double>> out;
  for (const SensorCloud& c : cloud) {
    for (const Eigen::Vector3f& pf : c.points_W) {
      const Eigen::Vector3d p = pf.cast<double>();
      if (!p.allFinite()) continue;
      if (!within_W.empty() &&
          std::none_of(within_W.begin(), within_W.end(),
                       [&](const Eigen::AlignedBox3d& box) { return box.contains(p); })) {
        continue;
      }
      const double r2 = (p - c.origin_W).squaredNorm();
      out.emplace_back(voxel_key(p, resolution_m),
                       sigmas * (c.range_sigma_m + r2 * c.range_sigma_per_m2));
    }
  }
  // Per key, the largest first; then one entry per key.
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) {
    if (a.first != b.first) return voxel_key_less(a.first, b.first);
    return a.second > b.second;
  });
  out.erase(std::unique(out.begin(), out.end(),
                        [](const auto& a, const auto& b) { return a.first == b.first; }),
            out.end());
  return out;
}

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
  MapFusion fusion(*this);
  for (size_t i = 0; i < qs.size(); ++i) {
    fusion.add_frame(qs[i],
                     derive_seed(seed, i == 0 ? std::string("perception")
                                              : "perception.scan." + std::to_string(i)),
                     faults);
  }
  return fusion.finish(qs.back());
}

MapFusion::MapFusion(const TrialPerception& rig)
    : rig_(rig),
      pipeline_(rig.robot_, rig.scene_.robot.X_WB, rig.settings_),
      arm_(rig.robot_, rig.scene_.robot.X_WB, rig.settings_.self_padding_m) {
  set_stereo_threads(1);
}

void MapFusion::add_frame(const Eigen::Vector4d& q, uint64_t frame_seed, const SensorFaults& faults,
                          double t_s) {
  const auto t_sim = std::chrono::steady_clock::now();
  SensorFrame frame = rig_.sim_.simulate(q, frame_seed, t_s);
  inject_faults(frame, faults, frame_seed);
  simulation_s_ += seconds_since(t_sim);
  const FrameResult r = pipeline_.process(frame);
  perception_s_ += r.times.total_s;
  map_points_ += total_points(r.filtered);
  cloud_.insert(cloud_.end(), r.filtered.begin(), r.filtered.end());
  warnings_.insert(warnings_.end(), r.warnings.begin(), r.warnings.end());
  ++frames_;
}

size_t MapFusion::clear_arm(const Eigen::Vector4d& q) {
  arm_.set_state(q);
  Eigen::AlignedBox3d arm_W;
  for (const TriangleMesh& m : robot_meshes(rig_.robot_, rig_.scene_.robot.X_WB, q)) {
    if (!m.vertices.empty()) arm_W.extend(m.bounds());
  }
  const double pad = rig_.settings_.self_padding_m + pipeline_.map().resolution_m();
  arm_W.min().array() -= pad;
  arm_W.max().array() += pad;
  return pipeline_.map().clear_occupied(
      arm_W, [this](const Eigen::Vector3d& p_W) { return arm_.on_robot(p_W.cast<float>()); });
}

MapAccuracy MapFusion::accuracy(const Eigen::Vector4d& q) const {
  const Scene& scene = rig_.scene_;
  Eigen::Vector3d near_center = scene.robot.X_WB.translation();
  double near_radius = 0.0;
  if (scene.sensors.stereo) {
    near_center =
        sensor_pose(rig_.robot_, scene.robot.X_WB, q, scene.sensors.stereo->X_US).translation();
    near_radius = scene.sensors.stereo->max_range_m;
  }
  return evaluate_map(pipeline_.map(), rig_.truth_, near_center, near_radius, rig_.robot_,
                      scene.robot.X_WB, q);
}

PerceivedMap MapFusion::finish(const Eigen::Vector4d& q) {
  PerceivedMap out;
  out.simulation_s = simulation_s_;
  out.perception_s = perception_s_;
  out.map_points = map_points_;
  out.cloud = std::move(cloud_);
  cloud_.clear();
  out.warnings = std::move(warnings_);
  out.accuracy = accuracy(q);
  out.map = std::move(pipeline_.map());
  warnings_.clear();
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
