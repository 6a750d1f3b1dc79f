#pragma once
/// @file
/// Task coordinates of the bucket tip that planners interpolate or learn in, in the robot base
/// frame: "cartesian" (x, y, z, psi) or "cylindrical" about the swing axis (r, theta, z, psi)
/// [m, rad]. The DMP learns its skills in them (planners/dmp) and the interpolation planner
/// interpolates in them (planners/interpolation).
#include <Eigen/Core>
#include <string>

#include "core/robot/backhoe.h"

namespace backhoe {

/// `pose` in `space` ("cartesian", else cylindrical). theta is atan2's, in (-pi, pi].
Eigen::Vector4d to_task_coordinates(const Backhoe& robot, const std::string& space,
                                    const TaskPose& pose);
/// The pose of task coordinates `y` of `space`.
TaskPose from_task_coordinates(const Backhoe& robot, const std::string& space,
                               const Eigen::Vector4d& y);

}  // namespace backhoe
