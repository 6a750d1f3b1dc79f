#pragma once
/// @file
/// Why a task pose is or is not reachable by a robot: its working envelope within the joint
/// limits and a verdict with a reason per pose, for scene checks of any robot against any site.
///
/// Frames as in core/robot/backhoe.h: poses are bucket tip positions in the robot base frame B
/// [m] with the bucket angle psi [rad].
#include <Eigen/Core>
#include <optional>
#include <string>

#include "core/robot/backhoe.h"

namespace backhoe {

/// The tip's envelope within the boom, stick and bucket limits (the swing turns it about the
/// swing axis), from a grid of `samples` values per joint over its range.
struct ReachEnvelope {
  double max_radius_m = 0.0;  ///< farthest tip distance from the swing axis [m]
  double max_height_m = 0.0;  ///< highest tip, base frame z [m] (bounds the dump height)
  double min_height_m = 0.0;  ///< lowest tip, base frame z [m] (the digging depth below B)
};
ReachEnvelope reach_envelope(const Backhoe& robot, int samples = 48);

enum class ReachVerdict {
  kOk,               ///< IK finds joints inside the limits
  kBeyondReach,      ///< farther from the swing axis than the envelope
  kBelowDigDepth,    ///< lower than the envelope's lowest tip
  kAboveDumpHeight,  ///< higher than the envelope's highest tip
  kPsiUnreachable,   ///< the position is reachable, not with this bucket angle
  kJointLimit,       ///< inside the envelope's bounds, but no joints inside the limits reach it
  kUnreachable,      ///< no arm configuration reaches it, limits aside (e.g. at the boom foot)
  kInvalid,          ///< a NaN or infinite value
};
/// "ok", "beyond reach", "below dig depth", "above dump height", "psi unreachable",
/// "joint limit", "unreachable", "invalid".
const char* to_string(ReachVerdict verdict);

struct ReachCheck {
  ReachVerdict verdict = ReachVerdict::kInvalid;
  Eigen::Vector4d q = Eigen::Vector4d::Zero();  ///< the IK solution when kOk
  std::string reason;                           ///< why, with the numbers (empty when kOk)
  bool ok() const { return verdict == ReachVerdict::kOk; }
};

/// IK of `pose` (nearest `q_ref` when given) and, when it fails, the first reason that holds:
/// the envelope's radius, its lowest and highest tip, the psi values reachable at the position
/// (sampled every degree), then the IK's own message.
ReachCheck check_reach(const Backhoe& robot, const ReachEnvelope& envelope, const TaskPose& pose,
                       const std::optional<Eigen::Vector4d>& q_ref = std::nullopt);

/// Per joint j: an upper bound [m] on the distance from joint j's axis of any point of the
/// collision shapes of the links it moves, whatever the configuration, so that no shape point
/// moves farther than sum_j |qb_j - qa_j| * bound_j between configurations qa and qb. Infinite
/// when a joint's child frame does not lie on its axis (the bound is then not derived).
Eigen::Vector4d joint_reach_bounds(const Backhoe& robot);

}  // namespace backhoe
