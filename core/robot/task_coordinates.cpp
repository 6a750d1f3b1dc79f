#include "core/robot/task_coordinates.h"

#include <cmath>

namespace backhoe {

Eigen::Vector4d to_task_coordinates(const Backhoe& robot, const std::string& space,
                                    const TaskPose& pose) {
  if (space == "cartesian") return Eigen::Vector4d(pose.p.x(), pose.p.y(), pose.p.z(), pose.psi);
  const Eigen::Vector3d d = pose.p - robot.swing_axis_point();
  return Eigen::Vector4d(std::hypot(d.x(), d.y()), std::atan2(d.y(), d.x()), pose.p.z(), pose.psi);
}

TaskPose from_task_coordinates(const Backhoe& robot, const std::string& space,
                               const Eigen::Vector4d& y) {
  TaskPose pose;
  if (space == "cartesian") {
    pose.p = y.head<3>();
  } else {
    const Eigen::Vector3d& c = robot.swing_axis_point();
    pose.p = Eigen::Vector3d(c.x() + y(0) * std::cos(y(1)), c.y() + y(0) * std::sin(y(1)), y(2));
  }
  pose.psi = y(3);
  return pose;
}

}  // namespace backhoe
