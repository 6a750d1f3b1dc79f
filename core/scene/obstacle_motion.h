#pragma once
/// @file
/// Where a scene obstacle is at a time (issue 20): the one function every user of a moving
/// obstacle goes through (the Bullet harness moves a kinematic body by it, the in-loop sensor
/// frames render it by it, the trial's record measures against it), and the per-trial draw of
/// its start time.
///
/// Time is the task's clock (trajectory time [s], 0 when the first phase starts). Before its
/// start an obstacle stands at its start pose X_WO: the scan before the task and the exact-scene
/// checks of the planned phases see it there (a planner cannot know the future).
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "core/scene/scene.h"

namespace backhoe {

/// Pose of `o` in W at task time t_s: X_WO for a static obstacle and, for a moving one, before
/// its motion's start_s; then along its path (ObstacleMotion) at its speed; from its arrival on,
/// at the path's end. The orientation is X_WO's throughout.
Eigen::Isometry3d obstacle_pose_at(const Obstacle& o, double t_s);
/// Task time at which a moving obstacle reaches the end of its path and stands [s]; for a static
/// obstacle -infinity (it always stands).
double obstacle_arrival_s(const Obstacle& o);
/// A copy of `o` posed where it is at t_s (X_WO = obstacle_pose_at(o, t_s)), its motion kept.
Obstacle obstacle_at(const Obstacle& o, double t_s);
/// True when any obstacle of the scene moves.
bool has_moving_obstacles(const Scene& scene);

/// Draws the start time of every moving obstacle of `scene` for one trial: uniform in
/// [start_min_s, start_max_s], from derive_seed(trial_seed, "obstacle_motion/<name>") (so each
/// obstacle's draw is independent of every other random stream of the trial); sets
/// motion->start_s and returns (name, start_s) in scene order.
std::vector<std::pair<std::string, double>> draw_obstacle_motions(Scene* scene,
                                                                  uint64_t trial_seed);

/// Distance [m] from p_W to the surface of `o` posed at X_WO (0 inside it): exact for spheres,
/// boxes and cylinders.
double distance_to_obstacle(const Obstacle& o, const Eigen::Isometry3d& X_WO,
                            const Eigen::Vector3d& p_W);

}  // namespace backhoe
