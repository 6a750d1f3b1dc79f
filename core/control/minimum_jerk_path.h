#pragma once
/// @file
/// Scripted joint motions: rest-to-rest minimum-jerk segments through joint way-points, each as
/// short as a peak joint rate allows. The harness's tests and benchmarks drive the arm with these
/// (a scooping stroke, a whole truck-loading cycle) where no planner is under test.
#include <Eigen/Core>
#include <vector>

#include "core/control/trajectory.h"

namespace backhoe {

/// A minimum-jerk motion and the time it reaches each of its way-points.
struct WaypointMotion {
  Trajectory trajectory;
  std::vector<double> arrival_s;  ///< arrival_s[i]: time at way-point i [s]; arrival_s[0] = 0
};

/// Rest-to-rest minimum-jerk segments through `waypoints` (joint positions [rad]), starting at
/// t = 0. Segment i lasts max(min_segment_s, max_j 1.875 |q_{i+1,j} - q_{i,j}| / peak_rate(j))
/// (a minimum-jerk profile peaks at 1.875 times its mean rate), so no joint exceeds
/// peak_rate [rad/s]. Positions are sampled at `sample_rate_hz` (at least one sample per
/// segment, its end) and differentiated (Trajectory::from_positions). Throws
/// std::invalid_argument for fewer than one way-point, a non-positive rate or sample rate.
WaypointMotion minimum_jerk_through(const std::vector<Eigen::Vector4d>& waypoints,
                                    const Eigen::Vector4d& peak_rate_rad_s, double min_segment_s,
                                    double sample_rate_hz = 50.0);

}  // namespace backhoe
