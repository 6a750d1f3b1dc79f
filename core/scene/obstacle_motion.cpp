#include "core/scene/obstacle_motion.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/scene/seed.h"

namespace backhoe {

namespace {
// A double in [0, 1) from 64 random bits: the same on every platform (std:: distributions are
// not).
double unit_interval(uint64_t bits) { return static_cast<double>(bits >> 11) * 0x1.0p-53; }
}  // namespace

double obstacle_arrival_s(const Obstacle& o) {
  if (!o.motion) return -std::numeric_limits<double>::infinity();
  const ObstacleMotion& m = *o.motion;
  return m.start_s + (m.to_W - o.X_WO.translation()).norm() / m.speed_mps;
}

Eigen::Isometry3d obstacle_pose_at(const Obstacle& o, double t_s) {
  if (!o.motion || !(t_s > o.motion->start_s)) return o.X_WO;
  const ObstacleMotion& m = *o.motion;
  const Eigen::Vector3d from = o.X_WO.translation();
  const Eigen::Vector3d way = m.to_W - from;
  const double length = way.norm();
  const double walked = (t_s - m.start_s) * m.speed_mps;
  Eigen::Isometry3d X = o.X_WO;
  X.translation() = walked >= length ? m.to_W : Eigen::Vector3d(from + (walked / length) * way);
  return X;
}

Obstacle obstacle_at(const Obstacle& o, double t_s) {
  Obstacle out = o;
  out.X_WO = obstacle_pose_at(o, t_s);
  return out;
}

bool has_moving_obstacles(const Scene& scene) {
  return std::any_of(scene.obstacles.begin(), scene.obstacles.end(),
                     [](const Obstacle& o) { return o.moves(); });
}

std::vector<std::pair<std::string, double>> draw_obstacle_motions(Scene* scene,
                                                                  uint64_t trial_seed) {
  std::vector<std::pair<std::string, double>> out;
  for (Obstacle& o : scene->obstacles) {
    if (!o.motion) continue;
    ObstacleMotion& m = *o.motion;
    const double u = unit_interval(derive_seed(trial_seed, "obstacle_motion/" + o.name));
    m.start_s = m.start_min_s + u * (m.start_max_s - m.start_min_s);
    out.emplace_back(o.name, m.start_s);
  }
  return out;
}

double distance_to_obstacle(const Obstacle& o, const Eigen::Isometry3d& X_WO,
                            const Eigen::Vector3d& p_W) {
  const Eigen::Vector3d p = X_WO.inverse() * p_W;  // in the obstacle's frame
  switch (o.shape) {
    case Obstacle::Shape::kBox: {
      const Eigen::Vector3d out = (p.cwiseAbs() - 0.5 * o.size).cwiseMax(0.0);
      return out.norm();
    }
    case Obstacle::Shape::kCylinder: {
      const double radial = std::max(0.0, std::hypot(p.x(), p.y()) - o.size.x());
      const double axial = std::max(0.0, std::abs(p.z()) - 0.5 * o.size.y());
      return std::hypot(radial, axial);
    }
    case Obstacle::Shape::kSphere:
      return std::max(0.0, p.norm() - o.size.x());
  }
  return std::numeric_limits<double>::infinity();
}

}  // namespace backhoe
