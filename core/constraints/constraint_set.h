#pragma once
/// @file
/// The task constraints attached to a phase, and their evaluation over a trajectory. Planners
/// read the same objects to enforce what the harness and the reports score.
///
/// Every constraint is a signed margin g(t) >= 0 where violated (its violation) and < 0 where
/// satisfied. evaluate() integrates max(0, g) over time, treating g as linear between samples,
/// so a trajectory whose margins are piecewise linear in time is scored exactly; resample a
/// trajectory first to score it more densely.
#include <Eigen/Geometry>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "core/collision/collision_world.h"
#include "core/control/trajectory.h"
#include "core/robot/backhoe.h"
#include "core/scene/scene.h"

namespace backhoe {

/// |psi - psi_ref| <= tolerance while the bucket is loaded [rad].
struct BucketAngleBand {
  double psi_ref_rad = 0.0;
  double tolerance_rad = 0.0;
  /// Signed margin: |psi - psi_ref| - tolerance, the deviation measured the short way round [rad].
  double margin(double psi_rad) const;
  /// How far psi is outside the band (0 inside) [rad].
  double violation(double psi_rad) const;
};

/// An axis-aligned box in the world frame that no part of the arm may enter.
struct NoGoZone {
  std::string name;
  Eigen::AlignedBox3d box_W;
};

struct ConstraintSet {
  /// Present only for a phase in which the bucket is loaded.
  std::optional<BucketAngleBand> bucket_angle;
  double min_clearance_m = 0.0;  ///< 0: no clearance constraint
  std::vector<NoGoZone> no_go_zones;
  /// Joint position, velocity and acceleration limits come from the robot; the acceleration
  /// limits are capped at joint_acceleration_limit_rad_s2 (see Backhoe::acceleration_limits).
  bool joint_limits = true;
  double joint_acceleration_limit_rad_s2 = 1.0;
  /// Names of the scene constraints this set was built from, in order.
  std::vector<std::string> names;

  /// Builds the set for a phase from the scene's constraint table; the bucket-angle band only
  /// applies when `loaded`. Throws SceneError for an unknown name (the scene loader validates
  /// names already; this guards programmatic use).
  static ConstraintSet from_scene(const Scene& scene, const std::vector<std::string>& names,
                                  bool loaded);
};

/// The score of one constraint over a trajectory.
struct ConstraintEvaluation {
  std::string name;  ///< "bucket_angle_band", "joint_position_limits", ..., "no_go_zone:<name>"
  std::string unit;  ///< "rad", "rad/s", "rad/s^2" or "m"
  double max_violation = 0.0;       ///< 0 when never violated
  double violation_integral = 0.0;  ///< integral of the violation over time [unit * s]
  /// First time the violation becomes positive [s]; NaN when never violated.
  double first_violation_time_s = std::numeric_limits<double>::quiet_NaN();
  bool violated() const { return max_violation > 0.0; }
};

/// Scores a joint-space trajectory against every constraint of the set. `world` (with the
/// phase's contact allowance) is needed for the clearance constraint; pass nullptr to skip it.
/// No-go zones are checked against the arm's collision shapes (boxes, cylinders as their
/// bounding boxes, spheres): the violation is how deep the deepest shape reaches into the zone.
/// Throws std::invalid_argument for a task-space trajectory or one with other than 4 columns.
std::vector<ConstraintEvaluation> evaluate(const ConstraintSet& constraints, const Backhoe& robot,
                                           const Eigen::Isometry3d& X_WB,
                                           const Trajectory& trajectory,
                                           const CollisionWorld* world = nullptr,
                                           const ContactAllowance& allow = {});

/// Depth [m] to which an oriented box (centre, rotation, half extents, in W) reaches into an
/// axis-aligned zone: the largest distance, along the zone's axes, that the box would have to
/// move to leave it; <= 0 when they are apart (minus the gap along the best separating
/// zone axis). Exact for the 15 separating axes of two boxes.
double box_zone_penetration(const Eigen::Vector3d& c_W, const Eigen::Matrix3d& R_W,
                            const Eigen::Vector3d& half, const Eigen::AlignedBox3d& zone);

}  // namespace backhoe
