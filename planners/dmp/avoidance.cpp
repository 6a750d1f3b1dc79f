#include "planners/dmp/avoidance.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/collision/obstacle_field.h"
#include "core/collision/sphere_model.h"

namespace backhoe {

std::vector<ControlPoint> make_control_points(const Backhoe& robot,
                                              const AvoidanceSettings& settings) {
  std::vector<ControlPoint> points;
  ControlPoint tip;
  tip.link = LinkId::kBucketTip;
  tip.on_bucket = true;
  tip.name = "bucket_tip";
  points.push_back(tip);
  if (!settings.whole_arm) return points;
  SphereModelOptions options;
  options.max_leaf_m = settings.sphere_size_m;
  const std::vector<LinkShape>& shapes = robot.collision_shapes();
  const SphereModel model = make_sphere_model(shapes, options);
  for (size_t node = 0; node < model.num_nodes(); ++node) {
    if (!model.is_leaf(static_cast<int>(node))) continue;
    const LinkShape& shape = shapes[static_cast<size_t>(model.node_shape[node])];
    // The moving arm; the undercarriage and the upper structure only swing in place.
    if (shape.link != LinkId::kBoom && shape.link != LinkId::kStick &&
        shape.link != LinkId::kBucket && shape.link != LinkId::kBucketTip) {
      continue;
    }
    const int root = model.shapes[static_cast<size_t>(model.node_shape[node])].root;
    ControlPoint c;
    c.link = shape.link;
    c.p_L = Eigen::Vector3d(model.x[node], model.y[node], model.z[node]);
    c.radius_m = model.r[node];
    c.root_L = Eigen::Vector3d(model.x[root], model.y[root], model.z[root]);
    c.root_radius_m = model.r[root];
    c.on_bucket = shape.link == LinkId::kBucket || shape.link == LinkId::kBucketTip;
    c.name = shape.name + "_" + std::to_string(node);
    points.push_back(c);
  }
  return points;
}

Eigen::Vector3d repulsion(const AvoidanceSettings& s, double d_in, const Eigen::Vector3d& n,
                          const Eigen::Vector3d& v) {
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  const double d0 = s.influence_m;
  if (!(d_in < d0) || n.squaredNorm() < 0.5) return a;
  // Inside 5 cm the field keeps pushing at its value there rather than blowing up (a stiffer
  // field would make the rollout chatter at its step).
  const double d = std::max(d_in, 0.05);
  const double speed = v.norm();
  if (s.method == "volumetric") {
    // Ginesi's potential as is within 0.7 d0, faded to zero at d0 by a smoothstep.
    const double w = std::clamp((d0 - d) / (0.3 * d0), 0.0, 1.0);
    const double window = w * w * (3.0 - 2.0 * w);
    a += s.volumetric_gain * std::exp(-s.volumetric_eta * d) * (s.volumetric_eta * d + 1.0) /
         (d * d) * window * n;
  } else if (s.method == "potential") {
    a += s.static_gain * (1.0 / d - 1.0 / d0) / (d * d) * n;
    if (speed > 1e-9 && s.dynamic_gain > 0.0) {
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
  return a;
}

ArmAvoidance::ArmAvoidance(const Backhoe& robot, const CollisionWorld& world,
                           const AvoidanceSettings& settings, const ContactAllowance& allow,
                           const Eigen::Vector4d& goal_q)
    : robot_(robot),
      world_(world),
      settings_(settings),
      allow_(allow),
      points_(make_control_points(robot, settings)) {
  // A goal near a limit must stay an equilibrium: there the margin shrinks to half the goal's
  // distance from the limit (the projection handles what the coupling then leaves).
  for (int j = 0; j < kNumJoints; ++j) {
    const JointLimits& lim = robot.limits()[j];
    margin_lo_(j) = std::min(settings_.limit_margin_rad, 0.5 * (goal_q(j) - lim.lower_rad));
    margin_hi_(j) = std::min(settings_.limit_margin_rad, 0.5 * (lim.upper_rad - goal_q(j)));
  }
  if (settings_.method == "none") return;
  field_ = &world.obstacle_field();
  if (!field_->empty() && field_->max_distance_m() < settings_.influence_m + 0.2) {
    throw std::invalid_argument(
        "DMP avoidance: the collision world's obstacle field is capped at " +
        std::to_string(field_->max_distance_m()) + " m, below the distance of influence " +
        std::to_string(settings_.influence_m) + " m + 0.2 m");
  }
}

namespace {

// Position Jacobians of points on the arm at one configuration from the tip's geometric
// Jacobian, computed once: column k of a point p is z_k x (p - o_k) = J_tip,k + z_k x (p - p_tip)
// (z_k the tip Jacobian's angular column), for the joints that move p's link (joint k moves link
// frames k + 1 and later, as in Backhoe::geometric_jacobian).
struct ArmJacobians {
  ArmJacobians(const Backhoe& robot, const LinkPoses& X)
      : tip(robot.geometric_jacobian(X, LinkId::kBucketTip)),
        p_tip(X[static_cast<int>(LinkId::kBucketTip)].translation()) {}
  Eigen::Matrix<double, 3, 4> position(LinkId link, const Eigen::Vector3d& p_B) const {
    Eigen::Matrix<double, 3, 4> J = Eigen::Matrix<double, 3, 4>::Zero();
    const int index = static_cast<int>(link);
    const Eigen::Vector3d r = p_B - p_tip;
    for (int k = 0; k < kNumJoints && k + 1 <= index; ++k) {
      J.col(k) = tip.block<3, 1>(0, k) + tip.block<3, 1>(3, k).cross(r);
    }
    return J;
  }
  Eigen::Matrix<double, 6, 4> tip;
  Eigen::Vector3d p_tip;
};

}  // namespace

Eigen::Vector4d ArmAvoidance::obstacle_qdd(const LinkPoses& X, const Eigen::Vector4d& qd_u,
                                           bool ignore_terrain, CouplingInfo* info) const {
  Eigen::Vector4d qdd = Eigen::Vector4d::Zero();
  const ArmJacobians jacobians(robot_, X);
  const Eigen::Isometry3d& X_WB = world_.X_WB();
  const Eigen::Matrix3d R_BW = X_WB.linear().transpose();
  const ControlPoint* screened = nullptr;  // the last shape whose root was out of influence
  for (const ControlPoint& c : points_) {
    // Screening by the field's lower bound, a shape's root sphere first: most of the arm is far
    // from everything.
    if (c.root_radius_m > 0.0) {
      if (screened && screened->link == c.link && screened->root_L == c.root_L) continue;
      const Eigen::Vector3d r_W = X_WB * (X[static_cast<int>(c.link)] * c.root_L);
      if (field_->lower_bound(r_W, ignore_terrain) - c.root_radius_m >= settings_.influence_m) {
        screened = &c;
        continue;
      }
    }
    const Eigen::Vector3d p_B = X[static_cast<int>(c.link)] * c.p_L;
    const Eigen::Vector3d p_W = X_WB * p_B;
    if (field_->lower_bound(p_W, ignore_terrain) - c.radius_m >= settings_.influence_m) continue;
    const PointProximity prox = field_->nearest(p_W, ignore_terrain);
    ++queries_;
    if (prox.far) continue;
    const double d = prox.distance_m - c.radius_m;
    info->min_distance_m = std::min(info->min_distance_m, d);
    if (!(d < settings_.influence_m)) continue;
    ++info->points_in_influence;
    const Eigen::Matrix<double, 3, 4> J = jacobians.position(c.link, p_B);
    const Eigen::Vector3d a = repulsion(settings_, d, R_BW * prox.gradient_W, J * qd_u);
    if (a.squaredNorm() == 0.0) continue;
    // J J^T + mu^2 I is symmetric positive definite (mu > 0): its closed-form 3 x 3 inverse.
    const Eigen::Matrix3d JJt = J * J.transpose() + settings_.damping_mu * settings_.damping_mu *
                                                        Eigen::Matrix3d::Identity();
    qdd += J.transpose() * (JJt.inverse() * a);
  }
  return qdd;
}

Eigen::Vector4d ArmAvoidance::limit_qdd(const Eigen::Vector4d& q) const {
  Eigen::Vector4d qdd = Eigen::Vector4d::Zero();
  if (!(settings_.limit_gain > 0.0)) return qdd;
  for (int j = 0; j < kNumJoints; ++j) {
    const JointLimits& lim = robot_.limits()[j];
    const double d_lo = q(j) - lim.lower_rad, d_hi = lim.upper_rad - q(j);
    if (d_lo < margin_lo_(j)) {
      qdd(j) += settings_.limit_gain * std::pow(1.0 - std::max(d_lo, 0.0) / margin_lo_(j), 2);
    }
    if (d_hi < margin_hi_(j)) {
      qdd(j) -= settings_.limit_gain * std::pow(1.0 - std::max(d_hi, 0.0) / margin_hi_(j), 2);
    }
  }
  return qdd;
}

Eigen::Vector4d ArmAvoidance::coupling(const Eigen::Vector4d& q, const Eigen::Vector4d& qd_u,
                                       double goal_distance_m, double gate, bool loaded,
                                       CouplingInfo* info) const {
  CouplingInfo local;
  if (!info) info = &local;
  const LinkPoses X = robot_.forward_kinematics(q);
  const Eigen::Matrix4d J_task = robot_.task_jacobian(X);
  Eigen::Vector4d out = J_task * limit_qdd(q);
  if (settings_.method == "none") {
    if (loaded) out(3) = 0.0;
    return out;
  }
  const double fade = gate * (settings_.goal_fade_m > 0.0
                                  ? std::clamp(goal_distance_m / settings_.goal_fade_m, 0.0, 1.0)
                                  : 1.0);
  if (fade > 0.0) {
    const Eigen::Vector3d tip_W =
        world_.X_WB() * X[static_cast<int>(LinkId::kBucketTip)].translation();
    const bool ignore_terrain = allow_.at(tip_W).bucket_terrain;
    Eigen::Vector4d obstacle = J_task * obstacle_qdd(X, qd_u, ignore_terrain, info);
    if (loaded) obstacle(3) = 0.0;
    const double norm = obstacle.head<3>().norm();
    if (norm > settings_.max_coupling) {
      obstacle *= settings_.max_coupling / norm;
      ++info->clamped_steps;
    }
    out += fade * obstacle;
  }
  if (loaded) out(3) = 0.0;
  return out;
}

}  // namespace backhoe
