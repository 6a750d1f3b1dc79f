#pragma once
/// @file
/// Time parameterisation of geometric joint paths: every planner's output becomes a Trajectory
/// that respects the joint velocity and acceleration limits, so the execution harness runs every
/// planner's path the same way.
///
/// Geometric paths (piecewise-linear way-point lists from OMPL, A*, ...) get a synchronised
/// trapezoidal velocity profile per segment, rest to rest at the way-points (the path's corners
/// have no finite-acceleration traversal without leaving the path; stopping keeps the executed
/// motion exactly on the collision-checked segments). Collinear way-points are merged first, so
/// straight stretches are one profile. Timed trajectories (DMP output, interpolation) can be
/// uniformly slowed down until they meet the limits (`scale_to_limits`).
#include <Eigen/Dense>
#include <vector>

#include "core/control/trajectory.h"
#include "core/robot/backhoe.h"

namespace backhoe {

struct TimeParameterizationSettings {
  /// Cap on the joint acceleration limits [rad/s^2]: time_parameterize() uses each joint's URDF
  /// `acceleration` limit, at most this (and this for a joint without one; hydraulic joints
  /// manage about 0.5 to 1.5 rad/s^2, a loaded swing less: see scenes/robots/backhoe.urdf).
  double acceleration_limit_rad_s2 = 1.0;
  /// Fraction of the URDF velocity limits used, in (0, 1].
  double velocity_scale = 1.0;
  /// Output sample period [s]; the profile switch times are always sampled exactly as well.
  double sample_dt_s = 0.02;
  /// Way-points whose direction changes by less than this are merged [rad].
  double collinear_tolerance_rad = 1e-6;
};

/// Rest-to-rest trapezoidal timing of the piecewise-linear path through `waypoints` (each of
/// size vmax.size()), with per-joint velocity limits `vmax` and acceleration limits `amax` (> 0).
/// The trajectory starts at t = 0 at waypoints.front() and ends at rest at waypoints.back();
/// positions stay on the segments. Duplicate consecutive way-points are skipped. One way-point
/// gives a single-sample trajectory. Throws std::invalid_argument for empty input, mismatched
/// sizes, non-finite values or non-positive limits.
Trajectory time_parameterize_path(const std::vector<Eigen::VectorXd>& waypoints,
                                  const Eigen::VectorXd& vmax, const Eigen::VectorXd& amax,
                                  const TimeParameterizationSettings& settings = {});

/// The same for a backhoe joint path, with the URDF velocity limits (times velocity_scale) and
/// robot.acceleration_limits(settings.acceleration_limit_rad_s2).
Trajectory time_parameterize(const std::vector<Eigen::Vector4d>& waypoints, const Backhoe& robot,
                             const TimeParameterizationSettings& settings = {});

/// Largest ratio of |qd| to the velocity limit and of |qdd| to the acceleration limit over the
/// samples of a joint trajectory (1 = exactly at a limit).
struct LimitRatios {
  double velocity = 0.0;
  double acceleration = 0.0;
};
LimitRatios limit_ratios(const Trajectory& trajectory, const Eigen::VectorXd& vmax,
                         const Eigen::VectorXd& amax);

/// A timed trajectory slowed down uniformly in time (t -> k t, k >= 1) so that its sampled
/// velocities and accelerations are within the limits; returned unchanged when they already are.
Trajectory scale_to_limits(const Trajectory& trajectory, const Eigen::VectorXd& vmax,
                           const Eigen::VectorXd& amax);

}  // namespace backhoe
