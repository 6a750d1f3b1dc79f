#include "core/constraints/constraint_set.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <stdexcept>

#include "core/collision/clearance_bound.h"

namespace backhoe {
namespace {

// Accumulates max(0, g(t)) for a margin g sampled at increasing times, treating g as linear
// between samples: exact maxima, integrals and first crossing times for piecewise-linear g.
class MarginAccumulator {
 public:
  explicit MarginAccumulator(ConstraintEvaluation* out) : out_(out) {}
  void add(double t, double g) {
    if (!std::isfinite(g)) g = std::numeric_limits<double>::infinity();
    if (g > 0.0) out_->max_violation = std::max(out_->max_violation, g);
    if (has_previous_) {
      const double h = t - t_prev_;
      if (g_prev_ >= 0.0 && g >= 0.0) {
        out_->violation_integral += 0.5 * (g_prev_ + g) * h;
      } else if (g_prev_ > 0.0 || g > 0.0) {
        const double s = g_prev_ / (g_prev_ - g);  // zero crossing in (0, 1)
        out_->violation_integral += g_prev_ > 0.0 ? 0.5 * g_prev_ * s * h : 0.5 * g * (1.0 - s) * h;
        if (g > 0.0 && std::isnan(out_->first_violation_time_s)) {
          out_->first_violation_time_s = t_prev_ + s * h;
        }
      }
    }
    if (g > 0.0 && std::isnan(out_->first_violation_time_s)) out_->first_violation_time_s = t;
    t_prev_ = t;
    g_prev_ = g;
    has_previous_ = true;
  }

 private:
  ConstraintEvaluation* out_;
  bool has_previous_ = false;
  double t_prev_ = 0.0, g_prev_ = 0.0;
};

// The clearance constraint's margin required - clearance at every sample. A sample whose
// clearance the bound (clearance_bound.h) proves above the required distance has a negative
// margin whatever its value; MarginAccumulator reads its value only next to a violated sample
// (a zero crossing), so those neighbours are computed exactly afterwards. The maxima,
// integrals and first violation times are those of the margins all computed.
std::vector<double> clearance_margins(const CollisionWorld& world, const ContactAllowance& allow,
                                      double required_m, const Eigen::MatrixXd& ys) {
  const int n = static_cast<int>(ys.rows());
  std::vector<double> g(static_cast<size_t>(n));
  std::vector<char> exact(static_cast<size_t>(n), 0);
  BoundedClearance clearance(world, allow);
  for (int i = 0; i < n; ++i) {
    const BoundedClearanceValue c = clearance.at(ys.row(i).transpose(), required_m);
    g[static_cast<size_t>(i)] = required_m - c.value_m;
    exact[static_cast<size_t>(i)] = c.exact;
  }
  for (int i = 0; i < n; ++i) {
    // Violated as MarginAccumulator counts it: positive or not finite.
    const double gi = g[static_cast<size_t>(i)];
    if (!exact[static_cast<size_t>(i)] || (std::isfinite(gi) && gi <= 0.0)) continue;
    for (const int k : {i - 1, i + 1}) {
      if (k < 0 || k >= n || exact[static_cast<size_t>(k)]) continue;
      g[static_cast<size_t>(k)] = required_m - world.clearance(ys.row(k).transpose(), allow);
      exact[static_cast<size_t>(k)] = 1;
    }
  }
  return g;
}

double sphere_zone_penetration(const Eigen::Vector3d& c_W, double radius,
                               const Eigen::AlignedBox3d& zone) {
  const double outside = zone.exteriorDistance(c_W);
  if (outside > 0.0) return radius - outside;
  const Eigen::Vector3d to_min = c_W - zone.min(), to_max = zone.max() - c_W;
  return radius + to_min.cwiseMin(to_max).minCoeff();
}

}  // namespace

double BucketAngleBand::margin(double psi_rad) const {
  // psi is an angle: measure the deviation the short way round.
  return std::abs(std::remainder(psi_rad - psi_ref_rad, 2.0 * M_PI)) - tolerance_rad;
}

double BucketAngleBand::violation(double psi_rad) const { return std::max(0.0, margin(psi_rad)); }

ConstraintSet ConstraintSet::from_scene(const Scene& scene, const std::vector<std::string>& names,
                                        bool loaded) {
  ConstraintSet set;
  for (const std::string& name : names) {
    const auto it = scene.constraints.find(name);
    if (it == scene.constraints.end()) {
      throw SceneError(scene.source_path + ": constraint '" + name + "' is not defined");
    }
    const ConstraintSpec& spec = it->second;
    switch (spec.type) {
      case ConstraintSpec::Type::kBucketAngleBand:
        if (loaded) set.bucket_angle = BucketAngleBand{spec.psi_ref_rad, spec.psi_tolerance_rad};
        break;
      case ConstraintSpec::Type::kMinClearance:
        set.min_clearance_m = std::max(set.min_clearance_m, spec.min_distance_m);
        break;
      case ConstraintSpec::Type::kNoGoZone:
        set.no_go_zones.push_back({name, Eigen::AlignedBox3d(spec.zone_min_W, spec.zone_max_W)});
        break;
    }
    set.names.push_back(name);
  }
  return set;
}

double box_zone_penetration(const Eigen::Vector3d& c_W, const Eigen::Matrix3d& R_W,
                            const Eigen::Vector3d& half, const Eigen::AlignedBox3d& zone) {
  const Eigen::Vector3d c_zone = zone.center();
  const Eigen::Vector3d h_zone = 0.5 * zone.sizes();
  const Eigen::Vector3d d = c_W - c_zone;
  double depth = std::numeric_limits<double>::infinity();
  const auto test = [&](Eigen::Vector3d axis) {
    const double n = axis.norm();
    if (n < 1e-12) return;  // parallel edges: the face axes cover this case
    axis /= n;
    const double r_zone = h_zone.dot(axis.cwiseAbs());
    const double r_box = half.dot((R_W.transpose() * axis).cwiseAbs());
    depth = std::min(depth, r_zone + r_box - std::abs(axis.dot(d)));
  };
  for (int i = 0; i < 3; ++i) {
    test(Eigen::Vector3d::Unit(i));
    test(R_W.col(i));
  }
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) test(Eigen::Vector3d::Unit(i).cross(R_W.col(j)));
  }
  return depth;
}

std::vector<ConstraintEvaluation> evaluate(const ConstraintSet& constraints, const Backhoe& robot,
                                           const Eigen::Isometry3d& X_WB,
                                           const Trajectory& trajectory,
                                           const CollisionWorld* world,
                                           const ContactAllowance& allow) {
  if (trajectory.space() != Trajectory::Space::kJoint || trajectory.dims() != kNumJoints) {
    throw std::invalid_argument("evaluate: expected a joint-space trajectory with 4 columns, got " +
                                std::to_string(trajectory.dims()) + " columns");
  }
  using Margin = std::function<double(int)>;  // margin at sample i
  std::vector<ConstraintEvaluation> out;
  std::vector<Margin> margins;
  const auto& ys = trajectory.ys();
  const auto& yds = trajectory.yds();
  const auto& ydds = trajectory.ydds();
  const auto& limits = robot.limits();
  const auto add = [&](std::string name, std::string unit, Margin margin) {
    ConstraintEvaluation e;
    e.name = std::move(name);
    e.unit = std::move(unit);
    out.push_back(std::move(e));
    margins.push_back(std::move(margin));
  };

  if (constraints.joint_limits) {
    add("joint_position_limits", "rad", [&](int i) {
      double g = -std::numeric_limits<double>::infinity();
      for (int j = 0; j < kNumJoints; ++j) {
        g = std::max({g, limits[j].lower_rad - ys(i, j), ys(i, j) - limits[j].upper_rad});
      }
      return g;
    });
    add("joint_velocity_limits", "rad/s", [&](int i) {
      double g = -std::numeric_limits<double>::infinity();
      for (int j = 0; j < kNumJoints; ++j) {
        g = std::max(g, std::abs(yds(i, j)) - limits[j].velocity_rad_s);
      }
      return g;
    });
    const Eigen::Vector4d a_max =
        robot.acceleration_limits(constraints.joint_acceleration_limit_rad_s2);
    add("joint_acceleration_limits", "rad/s^2",
        [&, a_max](int i) { return (ydds.row(i).cwiseAbs().transpose() - a_max).maxCoeff(); });
  }
  if (constraints.bucket_angle) {
    const BucketAngleBand band = *constraints.bucket_angle;
    add("bucket_angle_band", "rad", [&, band](int i) {
      return band.margin(robot.psi_offset() + robot.psi_coefficients().dot(ys.row(i).transpose()));
    });
  }
  if (constraints.min_clearance_m > 0.0 && world != nullptr) {
    std::vector<double> g = clearance_margins(*world, allow, constraints.min_clearance_m, ys);
    add("min_clearance", "m", [g = std::move(g)](int i) { return g[static_cast<size_t>(i)]; });
  }
  for (const NoGoZone& zone : constraints.no_go_zones) {
    add("no_go_zone:" + zone.name, "m", [&, zone](int i) {
      const LinkPoses X_BL = robot.forward_kinematics(ys.row(i).transpose());
      double depth = -std::numeric_limits<double>::infinity();
      for (const LinkShape& shape : robot.collision_shapes()) {
        if (shape.link == LinkId::kBase) continue;  // the undercarriage does not move
        const Eigen::Isometry3d X_WS = X_WB * X_BL[static_cast<int>(shape.link)] * shape.X_LS;
        switch (shape.type) {
          case LinkShape::Type::kBox:
            depth = std::max(depth, box_zone_penetration(X_WS.translation(), X_WS.linear(),
                                                         0.5 * shape.size, zone.box_W));
            break;
          case LinkShape::Type::kCylinder: {
            const Eigen::Vector3d half(shape.size.x(), shape.size.x(), 0.5 * shape.size.y());
            depth = std::max(
                depth, box_zone_penetration(X_WS.translation(), X_WS.linear(), half, zone.box_W));
            break;
          }
          case LinkShape::Type::kSphere:
            depth = std::max(
                depth, sphere_zone_penetration(X_WS.translation(), shape.size.x(), zone.box_W));
            break;
        }
      }
      return depth;
    });
  }

  std::vector<MarginAccumulator> accumulators;
  accumulators.reserve(out.size());
  for (auto& e : out) accumulators.emplace_back(&e);
  for (int i = 0; i < trajectory.size(); ++i) {
    const double t = trajectory.ts()(i);
    for (size_t k = 0; k < margins.size(); ++k) accumulators[k].add(t, margins[k](i));
  }
  return out;
}

}  // namespace backhoe
