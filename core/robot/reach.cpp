#include "core/robot/reach.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>
#include <vector>

namespace backhoe {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::string num(double v, int precision = 3) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(precision) << v;
  return out.str();
}

/// Distance of a base-frame point from the swing axis [m].
double radius_of(const Backhoe& robot, const Eigen::Vector3d& p_B) {
  Eigen::Vector3d d = p_B - robot.swing_axis_point();
  d -= robot.swing_axis() * robot.swing_axis().dot(d);
  return d.norm();
}

/// The psi values [deg] at which `position` is reachable, as "a..b" intervals of a 1 deg scan.
std::string reachable_psi(const Backhoe& robot, const Eigen::Vector3d& position,
                          const std::optional<Eigen::Vector4d>& q_ref, bool* any) {
  std::vector<std::pair<int, int>> intervals;
  for (int d = -180; d < 180; ++d) {
    TaskPose pose;
    pose.p = position;
    pose.psi = d * kPi / 180.0;
    if (!robot.inverse_kinematics(pose, q_ref).ok()) continue;
    if (!intervals.empty() && intervals.back().second == d - 1) {
      intervals.back().second = d;
    } else {
      intervals.emplace_back(d, d);
    }
  }
  // An interval running through +-180 deg is one interval.
  if (intervals.size() > 1 && intervals.front().first == -180 && intervals.back().second == 179) {
    intervals.front().first = intervals.back().first - 360;
    intervals.pop_back();
  }
  *any = !intervals.empty();
  std::string out;
  for (const auto& [a, b] : intervals) {
    out += (out.empty() ? "" : ", ") + std::to_string(a) + ".." + std::to_string(b);
  }
  return out;
}

}  // namespace

const char* to_string(ReachVerdict verdict) {
  switch (verdict) {
    case ReachVerdict::kOk:
      return "ok";
    case ReachVerdict::kBeyondReach:
      return "beyond reach";
    case ReachVerdict::kBelowDigDepth:
      return "below dig depth";
    case ReachVerdict::kAboveDumpHeight:
      return "above dump height";
    case ReachVerdict::kPsiUnreachable:
      return "psi unreachable";
    case ReachVerdict::kJointLimit:
      return "joint limit";
    case ReachVerdict::kUnreachable:
      return "unreachable";
    case ReachVerdict::kInvalid:
      return "invalid";
  }
  return "unknown";
}

ReachEnvelope reach_envelope(const Backhoe& robot, int samples) {
  const auto& lim = robot.limits();
  ReachEnvelope env;
  env.min_height_m = std::numeric_limits<double>::infinity();
  env.max_height_m = -std::numeric_limits<double>::infinity();
  const int n = std::max(2, samples);
  const auto at = [&](int joint, int i) {
    return lim[joint].lower_rad + (lim[joint].upper_rad - lim[joint].lower_rad) * i / (n - 1);
  };
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      for (int k = 0; k < n; ++k) {
        const Eigen::Vector3d p =
            robot.tip_pose(Eigen::Vector4d(0.0, at(1, i), at(2, j), at(3, k))).translation();
        env.max_radius_m = std::max(env.max_radius_m, radius_of(robot, p));
        env.max_height_m = std::max(env.max_height_m, p.z());
        env.min_height_m = std::min(env.min_height_m, p.z());
      }
    }
  }
  return env;
}

ReachCheck check_reach(const Backhoe& robot, const ReachEnvelope& envelope, const TaskPose& pose,
                       const std::optional<Eigen::Vector4d>& q_ref) {
  ReachCheck out;
  const IkResult ik = robot.inverse_kinematics(pose, q_ref);
  if (ik.ok()) {
    out.verdict = ReachVerdict::kOk;
    out.q = ik.q;
    return out;
  }
  if (ik.status == IkStatus::kInvalidInput) {
    out.verdict = ReachVerdict::kInvalid;
    out.reason = ik.message;
    return out;
  }
  // The grid's envelope is a sampled bound: a little slack so a pose at its edge is judged by IK.
  constexpr double kSlack_m = 0.05;
  const double r = radius_of(robot, pose.p);
  if (r > envelope.max_radius_m + kSlack_m) {
    out.verdict = ReachVerdict::kBeyondReach;
    out.reason = "the tip is " + num(r) + " m from the swing axis; '" + robot.name() +
                 "' reaches " + num(envelope.max_radius_m) + " m within its joint limits";
    return out;
  }
  if (pose.p.z() < envelope.min_height_m - kSlack_m) {
    out.verdict = ReachVerdict::kBelowDigDepth;
    out.reason = "the tip is at z = " + num(pose.p.z()) + " m; '" + robot.name() +
                 "' digs down to z = " + num(envelope.min_height_m) + " m";
    return out;
  }
  if (pose.p.z() > envelope.max_height_m + kSlack_m) {
    out.verdict = ReachVerdict::kAboveDumpHeight;
    out.reason = "the tip is at z = " + num(pose.p.z()) + " m; '" + robot.name() +
                 "' lifts it to z = " + num(envelope.max_height_m) + " m at most";
    return out;
  }
  bool any_psi = false;
  const std::string psi_ranges = reachable_psi(robot, pose.p, q_ref, &any_psi);
  if (any_psi) {
    out.verdict = ReachVerdict::kPsiUnreachable;
    out.reason = "psi " + num(pose.psi * 180.0 / kPi, 1) + " deg; at this point '" + robot.name() +
                 "' holds the bucket at psi " + psi_ranges + " deg only";
    return out;
  }
  out.verdict =
      ik.status == IkStatus::kOutOfLimits ? ReachVerdict::kJointLimit : ReachVerdict::kUnreachable;
  out.reason = ik.message;
  return out;
}

// The distance to the joint's origin, chained through the joint origins further out; a point
// moves at most sum_j |dq_j| reach(j) along the straight joint-space path between two
// configurations, so at most that between them.
Eigen::Vector4d joint_reach_bounds(const Backhoe& robot) {
  const Eigen::Vector4d zero = Eigen::Vector4d::Zero();
  const LinkPoses X0 = robot.forward_kinematics(zero);
  // Joint j's origin is the origin of the frame of link j + 1 (URDF: the child frame).
  std::array<double, kNumLinks> own{};  // farthest shape point of link k from its joint origin
  for (const LinkShape& shape : robot.collision_shapes()) {
    const int k = static_cast<int>(shape.link);
    if (k < 1 || k > kNumJoints) continue;
    own[k] = std::max(own[k], shape.X_LS.translation().norm() + bounding_radius(shape));
  }
  Eigen::Vector4d reach = Eigen::Vector4d::Zero();
  double outer = 0.0;  // bound for joint j + 1
  for (int j = kNumJoints - 1; j >= 0; --j) {
    Eigen::Vector4d q = zero;
    q(j) = 0.1;
    const Eigen::Vector3d o = X0[j + 1].translation();
    if ((robot.forward_kinematics(q)[j + 1].translation() - o).norm() > 1e-9) {
      return Eigen::Vector4d::Constant(std::numeric_limits<double>::infinity());
    }
    const double to_next = j + 1 < kNumJoints ? (X0[j + 2].translation() - o).norm() + outer : 0.0;
    reach(j) = std::max(own[j + 1], to_next);
    outer = reach(j);
  }
  return reach;
}

}  // namespace backhoe
