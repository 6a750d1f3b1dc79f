#pragma once
/// @file
/// `backhoe-bench scene check FILE [--robot URDF]`: validates a scene for its own robot or for
/// another robot class. For every task's via points and goals (and the start) it says whether
/// the robot reaches them inside its joint limits and, when not, why (core/robot/reach.h:
/// beyond reach, below dig depth, above dump height, psi unreachable, joint limit,
/// unreachable), naming the scene file, the task, the phase and the point; goals and via points
/// are also checked for collision against the exact scene, and the obstacles against the
/// machine's undercarriage at its start pose (which the collision worlds leave out). For every
/// dump phase it predicts where the load lands (core/sim/dump_landing.h, along the joint-linear
/// path from the phase's start through its via points to its goal) and reports a dump that puts
/// less than FailureThresholds::min_delivered_fraction of it where its target (the truck's bed,
/// or the heap the goal is anchored on) keeps it, with where the median lands and how far off.
///
/// With --robot, the scene's initial joints (written for the scene's robot) are carried over
/// by their task pose: the tip position and psi of the scene's robot at its initial joints.
#include <ostream>
#include <string>

namespace backhoe {

struct SceneCheckOptions {
  std::string scene_file;
  std::string robot_urdf;  ///< empty: the scene's robot
};

/// Prints the report to `out`; returns 0 when every point is reachable and collision free and
/// every dump lands on its target, 1 otherwise. Bad input (scene, URDF) throws SceneError or
/// RobotModelError naming the file.
int run_scene_check(const SceneCheckOptions& options, std::ostream& out);

}  // namespace backhoe
