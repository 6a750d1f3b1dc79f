#pragma once
/// @file
/// Turns a scene task (dig -> carry -> dump -> return) into one PlanningProblem per phase:
/// goals and via points resolved from scene anchors into the robot base frame, the phase's named
/// constraints, and the contacts the phase allows (the bucket may touch soil while digging).
#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

#include "planners/planner.h"

namespace backhoe {

struct PhasePlan {
  PhaseSpec spec;
  TaskPose goal_B;              ///< goal in the base frame
  std::vector<TaskPose> via_B;  ///< via points in the base frame
  ConstraintSet constraints;
  ContactAllowance allow;
};

/// Contact allowances: a dig phase lets the bucket touch the terrain; the phase right after a
/// dig lets it touch the terrain while the bucket tip is inside the dig zone (the box of the
/// dig's via points and goal grown by kDigZoneMargin_m): it starts where the dig ended, in or
/// just above the soil, and may lift the bucket out of it. The conservative map backends (the
/// octree's voxels, the fast checker's padding) otherwise see the dig's end, 0.1 m above the
/// pile, as terrain contact and reject the carry's start.
///
/// Anchors resolve through the scene (Scene::anchor_point) or, for perceived goals, through
/// `anchors`: world points by anchor name (the semantics' estimates); there only "robot.base"
/// still comes from the scene (the machine knows where it stands), and every other anchor the
/// task uses must be given.
class TaskSequencer {
 public:
  static constexpr double kDigZoneMargin_m = 0.5;
  using AnchorPoints = std::map<std::string, Eigen::Vector3d>;

  /// Resolves every phase of `task_name` (the scene's first task when empty). Throws SceneError
  /// for an unknown task, std::invalid_argument for an anchor missing from `anchors`.
  TaskSequencer(const Scene& scene, const Backhoe& robot, const std::string& task_name = "",
                const AnchorPoints* anchors = nullptr);

  /// The anchors the phases of `task_name` aim at (goals and via points), in order of first
  /// use, "robot.base" left out: what perceived goals must find. Throws SceneError for an
  /// unknown task.
  static std::vector<std::string> perceived_anchor_names(const Scene& scene,
                                                         const std::string& task_name = "");

  const std::string& task_name() const { return task_name_; }
  const std::vector<PhasePlan>& phases() const { return phases_; }
  /// The dig zone of every dig phase, in order (W): the box of its via points and goal grown
  /// by kDigZoneMargin_m, the tip region of its soil.
  const std::vector<Eigen::AlignedBox3d>& dig_zones_W() const { return dig_zones_W_; }
  /// The problem of phase `index` starting at `start` (the end of the previous phase's path)
  /// with velocity `start_qd` (that path's end velocity). Its seed is derived from the trial
  /// seed and the phase index; every phase but the last may flow into the next (flow_out).
  PlanningProblem make_problem(size_t index, const CollisionWorld& world,
                               const Eigen::Vector4d& start, const Termination& limits,
                               uint64_t trial_seed,
                               const Eigen::Vector4d& start_qd = Eigen::Vector4d::Zero()) const;

 private:
  const Backhoe& robot_;
  std::string task_name_;
  std::string site_;  ///< the scene file's name (PlanningProblem::site)
  std::vector<PhasePlan> phases_;
  std::vector<Eigen::AlignedBox3d> dig_zones_W_;
};

}  // namespace backhoe
