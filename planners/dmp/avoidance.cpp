#include "planners/dmp/avoidance.h"

#include <algorithm>
#include <cmath>

namespace backhoe {

std::vector<ControlPoint> make_control_points(const Backhoe& robot,
                                              const AvoidanceSettings& settings) {
  const LinkPoses X = robot.forward_kinematics(Eigen::Vector4d::Zero());
  std::vector<ControlPoint> points;
  ControlPoint tip;
  tip.link = LinkId::kBucketTip;
  tip.radius_m = settings.bucket_radius_m;
  tip.on_bucket = true;
  tip.name = "bucket_tip";
  points.push_back(tip);
  if (!settings.whole_arm) return points;
  // Points along a link's axis, from its pivot to the next link's pivot (or to the tip).
  auto along = [&](LinkId link, LinkId next, const std::vector<double>& fractions, double radius,
                   bool on_bucket, const std::string& name) {
    const Eigen::Isometry3d& X_BL = X[static_cast<int>(link)];
    const Eigen::Vector3d a = X_BL.translation();
    const Eigen::Vector3d b = X[static_cast<int>(next)].translation();
    for (size_t i = 0; i < fractions.size(); ++i) {
      ControlPoint c;
      c.link = link;
      c.p_L = X_BL.inverse() * (a + fractions[i] * (b - a));
      c.radius_m = radius;
      c.on_bucket = on_bucket;
      c.name = name + "_" + std::to_string(i);
      points.push_back(c);
    }
  };
  along(LinkId::kBucket, LinkId::kBucketTip, {0.0, 0.5}, settings.bucket_radius_m, true, "bucket");
  along(LinkId::kStick, LinkId::kBucket, {0.2, 0.5, 0.8}, settings.arm_radius_m, false, "stick");
  along(LinkId::kBoom, LinkId::kStick, {0.3, 0.6, 0.9}, settings.arm_radius_m, false, "boom");
  return points;
}

Eigen::Vector3d repulsion(const AvoidanceSettings& s, double d_in, const Eigen::Vector3d& n,
                          const Eigen::Vector3d& v) {
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  const double d0 = s.influence_m;
  if (!(d_in < d0) || n.squaredNorm() < 0.5) return a;
  // Inside the margin the field keeps pushing at its value at 2 cm rather than blowing up.
  const double d = std::max(d_in, 0.02);
  const double speed = v.norm();
  if (s.method == "potential") {
    a += s.static_gain * (1.0 / d - 1.0 / d0) / (d * d) * n;
    if (speed > 1e-9) {
      const Eigen::Vector3d r = d * n;  // from the nearest obstacle point to the point
      const double c = v.dot(r) / (speed * d);
      if (c < 0.0) {
        const Eigen::Vector3d grad_c = v / (speed * d) - v.dot(r) * r / (speed * d * d * d);
        a += s.dynamic_gain * std::pow(-c, s.dynamic_beta - 1.0) * speed / d *
             (s.dynamic_beta * grad_c - c * n / d);
      }
    }
  } else if (s.method == "steering") {
    if (speed > 1e-9) {
      const Eigen::Vector3d to_obstacle = -n;
      const double phi = std::acos(std::clamp(to_obstacle.dot(v) / speed, -1.0, 1.0));
      Eigen::Vector3d axis = to_obstacle.cross(v);
      if (axis.norm() < 1e-9 * speed) {
        // Head-on: any perpendicular; pick the one closest to vertical, so the arm goes over.
        axis = to_obstacle.cross(Eigen::Vector3d::UnitZ());
        if (axis.norm() < 1e-9) axis = to_obstacle.cross(Eigen::Vector3d::UnitX());
      }
      axis.normalize();
      const double window = 1.0 - d / d0;
      a += s.steering_gain * phi * std::exp(-s.steering_beta * phi) * window * axis.cross(v);
    }
  }
  const double norm = a.norm();
  if (norm > s.max_accel_m_s2) a *= s.max_accel_m_s2 / norm;
  return a;
}

ArmAvoidance::ArmAvoidance(const Backhoe& robot, const CollisionWorld& world,
                           const AvoidanceSettings& settings, const ContactAllowance& allow)
    : robot_(robot),
      world_(world),
      settings_(settings),
      allow_(allow),
      points_(make_control_points(robot, settings)),
      cache_(points_.size()),
      X_BW_(world.X_WB().inverse()) {}

Eigen::Vector4d ArmAvoidance::accel(double t_s, const Eigen::Vector4d& q, const Eigen::Vector4d& qd,
                                    double goal_distance_m, double gate) {
  Eigen::Vector4d out = Eigen::Vector4d::Zero();
  if (settings_.method == "none") return out;
  const double fade = gate * (settings_.goal_fade_m > 0.0
                                  ? std::clamp(goal_distance_m / settings_.goal_fade_m, 0.0, 1.0)
                                  : 1.0);
  if (fade <= 0.0) return out;
  const LinkPoses X = robot_.forward_kinematics(q);
  const Eigen::Matrix4d J_task = robot_.task_jacobian(q);
  for (size_t i = 0; i < points_.size(); ++i) {
    const ControlPoint& c = points_[i];
    const Eigen::Vector3d p_B = X[static_cast<int>(c.link)] * c.p_L;
    Cache& cache = cache_[i];
    if (!cache.valid || t_s >= cache.next_query_s) {
      const PointProximity prox = world_.nearest_obstacle(world_.X_WB() * p_B);
      ++queries_;
      cache.valid = true;
      cache.next_query_s = t_s + settings_.query_dt_s;
      cache.nearest_B = X_BW_ * prox.nearest_W;
      cache.normal_B = X_BW_.linear() * prox.gradient_W;
      if (cache.normal_B.squaredNorm() < 0.5 && prox.distance_m > 1e-9) {
        cache.normal_B = (p_B - cache.nearest_B) / prox.distance_m;
      }
      cache.ignore = allow_.bucket_terrain && c.on_bucket && prox.object.rfind("terrain", 0) == 0;
    }
    if (cache.ignore) continue;
    // Between queries the obstacle is its tangent plane at the nearest point.
    const double d = (p_B - cache.nearest_B).dot(cache.normal_B) - c.radius_m;
    min_distance_m_ = std::min(min_distance_m_, d);
    if (!(d < settings_.influence_m)) continue;
    const Eigen::Matrix<double, 6, 4> J6 = robot_.geometric_jacobian(q, c.link, c.p_L);
    const Eigen::Matrix<double, 3, 4> J = J6.topRows<3>();
    const Eigen::Vector3d v = J * qd;
    const Eigen::Vector3d a = fade * repulsion(settings_, d, cache.normal_B, v);
    if (a.squaredNorm() == 0.0) continue;
    if (c.link == LinkId::kBucketTip) {
      out.head<3>() += a;
      continue;
    }
    const Eigen::Matrix3d JJt = J * J.transpose() + settings_.damping_mu * settings_.damping_mu *
                                                        Eigen::Matrix3d::Identity();
    const Eigen::Vector4d qdd = J.transpose() * JJt.ldlt().solve(a);
    out += J_task * qdd;
  }
  return out;
}

}  // namespace backhoe
