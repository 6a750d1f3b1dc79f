#pragma once
/// @file
/// Way-point interpolation: the "polynomial interpolation" approach the paper names first, and
/// the worked example of how to add a planner (see README, "Adding a planner").
///
/// The bucket tip moves through the phase's operator via points to the goal with one
/// minimum-jerk segment per pair of way-points (Flash and Hogan, "The coordination of arm
/// movements: an experimentally confirmed mathematical model", J. Neuroscience 5(7), 1985,
/// doi:10.1523/JNEUROSCI.05-07-01688.1985), in cylindrical coordinates about the swing axis
/// (r, theta, z, psi) by default, so a swing stays a swing. Every sample goes through the
/// closed-form IK; segment durations grow until no joint exceeds its velocity or acceleration
/// limit. It does not avoid obstacles: it checks its path and reports a collision as
/// kNoSolution, which is exactly the weakness the comparison is meant to show.
#include <string>

#include "planners/planner.h"

namespace backhoe {

struct InterpolationSettings {
  std::string space = "cylindrical";  ///< cylindrical | cartesian | joint
  double sample_dt_s = 0.02;          ///< output sample period
  double min_segment_time_s = 0.5;
  double acceleration_limit_rad_s2 = 1.0;  ///< hydraulic joints: about 0.5 to 1.5 rad/s^2
  double check_resolution_rad = 0.01;      ///< joint step of the path validity check
  bool validate = true;                    ///< check the path against the collision world
};

class InterpolationPlanner final : public Planner {
 public:
  InterpolationPlanner();
  std::string name() const override { return "interpolation"; }
  /// Its way-points are the start, the via points and the goal.
  ViaPoints via_points() const override { return ViaPoints::kNative; }
  PlanResult solve(const PlanningProblem& problem) override;
  const InterpolationSettings& settings() const { return settings_; }

 private:
  InterpolationSettings settings_;
};

}  // namespace backhoe
