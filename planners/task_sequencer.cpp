#include "planners/task_sequencer.h"

#include <algorithm>
#include <filesystem>
#include <functional>
#include <stdexcept>

#include "core/scene/seed.h"

namespace backhoe {
namespace {

constexpr const char* kRobotBase = "robot.base";

using Resolve = std::function<Eigen::Vector3d(const std::string&)>;

TaskPose to_base(const Resolve& anchor_point, const Eigen::Isometry3d& X_BW,
                 const AnchoredPose& pose) {
  TaskPose out;
  out.p = X_BW * (anchor_point(pose.anchor) + pose.offset_W);
  out.psi = pose.psi_rad;
  return out;
}

const TaskSpec& find_task(const Scene& scene, const std::string& task_name) {
  if (scene.tasks.empty()) throw SceneError(scene.source_path + ": the scene has no tasks");
  return task_name.empty() ? scene.tasks.front() : scene.task(task_name);
}

}  // namespace

std::vector<std::string> TaskSequencer::perceived_anchor_names(const Scene& scene,
                                                               const std::string& task_name) {
  std::vector<std::string> names;
  auto add = [&](const AnchoredPose& p) {
    if (p.anchor != kRobotBase && std::find(names.begin(), names.end(), p.anchor) == names.end()) {
      names.push_back(p.anchor);
    }
  };
  for (const PhaseSpec& spec : find_task(scene, task_name).phases) {
    for (const AnchoredPose& via : spec.via) add(via);
    add(spec.goal);
  }
  return names;
}

TaskSequencer::TaskSequencer(const Scene& scene, const Backhoe& robot, const std::string& task_name,
                             const AnchorPoints* anchors)
    : robot_(robot) {
  const TaskSpec& task = find_task(scene, task_name);
  const Resolve anchor_point = [&](const std::string& name) -> Eigen::Vector3d {
    if (anchors == nullptr || name == kRobotBase) return scene.anchor_point(name);
    const auto it = anchors->find(name);
    if (it == anchors->end()) {
      throw std::invalid_argument("task '" + task.name + "': anchor '" + name +
                                  "' has no perceived position");
    }
    return it->second;
  };
  task_name_ = task.name;
  site_ = std::filesystem::path(scene.source_path).filename().string();
  const Eigen::Isometry3d X_BW = scene.robot.X_WB.inverse();
  std::optional<Eigen::AlignedBox3d> dig_zone_W;  // of the phase before, when a dig
  for (const PhaseSpec& spec : task.phases) {
    PhasePlan phase;
    phase.spec = spec;
    phase.goal_B = to_base(anchor_point, X_BW, spec.goal);
    for (const AnchoredPose& via : spec.via) {
      phase.via_B.push_back(to_base(anchor_point, X_BW, via));
    }
    phase.constraints = ConstraintSet::from_scene(scene, spec.constraints, spec.loaded);
    phase.allow.bucket_terrain = spec.kind == PhaseKind::kDig;
    // The phase after a dig starts with the bucket where the dig left it, in or just above the
    // soil: it may touch the terrain while its tip is still in the dig's soil region (and
    // nowhere else), so it can lift the bucket out.
    if (spec.kind != PhaseKind::kDig) phase.allow.bucket_terrain_zone_W = dig_zone_W;
    dig_zone_W.reset();
    if (spec.kind == PhaseKind::kDig) {
      Eigen::AlignedBox3d zone(anchor_point(spec.goal.anchor) + spec.goal.offset_W);
      for (const AnchoredPose& via : spec.via) {
        zone.extend(Eigen::Vector3d(anchor_point(via.anchor) + via.offset_W));
      }
      const Eigen::Vector3d margin = Eigen::Vector3d::Constant(kDigZoneMargin_m);
      dig_zone_W = Eigen::AlignedBox3d(zone.min() - margin, zone.max() + margin);
      dig_zones_W_.push_back(*dig_zone_W);
    }
    phases_.push_back(std::move(phase));
  }
}

PlanningProblem TaskSequencer::make_problem(size_t index, const CollisionWorld& world,
                                            const Eigen::Vector4d& start, const Termination& limits,
                                            uint64_t trial_seed,
                                            const Eigen::Vector4d& start_qd) const {
  const PhasePlan& phase = phases_.at(index);
  Goal goal;
  goal.pose = phase.goal_B;
  PlanningProblem problem(robot_, world, JointState{start}, goal);
  problem.start_qd = start_qd;
  problem.flow_out = index + 1 < phases_.size();
  problem.via = phase.via_B;
  problem.constraints = phase.constraints;
  problem.allow = phase.allow;
  problem.limits = limits;
  problem.seed = derive_seed(trial_seed, "phase/" + std::to_string(index));
  problem.phase = phase.spec.name;
  problem.site = site_;
  problem.kind = phase.spec.kind;
  problem.loaded = phase.spec.loaded;
  return problem;
}

}  // namespace backhoe
