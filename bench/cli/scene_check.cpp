#include "bench/cli/scene_check.h"

#include <cmath>
#include <filesystem>
#include <iomanip>
#include <optional>
#include <sstream>
#include <vector>

#include "core/collision/fcl_scene_world.h"
#include "core/robot/backhoe.h"
#include "core/robot/reach.h"
#include "core/scene/scene.h"
#include "core/sim/dump_landing.h"
#include "core/sim/execution.h"
#include "planners/task_sequencer.h"

namespace backhoe {
namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

std::string num(double v, int precision = 3) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(precision) << v;
  return out.str();
}

std::string describe(const TaskPose& pose) {
  return "(p_B = (" + num(pose.p.x()) + ", " + num(pose.p.y()) + ", " + num(pose.p.z()) +
         ") m, psi " + num(pose.psi * kRadToDeg, 1) + " deg)";
}

std::string degrees(const Eigen::Vector4d& q) {
  std::string out;
  for (int j = 0; j < 4; ++j) out += (j ? ", " : "") + num(q(j) * kRadToDeg, 1);
  return "(" + out + ") deg";
}

/// The start joints of `robot` on the scene: the scene's initial joints for its own robot,
/// else the scene robot's initial tip pose carried over. Adds a problem when that fails.
std::optional<Eigen::Vector4d> start_joints(const Scene& scene, const Backhoe& scene_robot,
                                            const Backhoe& robot, bool same_robot,
                                            const ReachEnvelope& envelope, std::ostream& out,
                                            std::vector<std::string>* problems) {
  if (same_robot) {
    if (!robot.within_limits(scene.robot.initial_q)) {
      problems->push_back("initial joints " + degrees(scene.robot.initial_q) +
                          ": outside the joint limits");
      return std::nullopt;
    }
    return scene.robot.initial_q;
  }
  const TaskPose pose = scene_robot.task_pose(scene.robot.initial_q);
  const ReachCheck c = check_reach(robot, envelope, pose);
  if (!c.ok()) {
    problems->push_back("initial pose of '" + scene_robot.name() + "' " + describe(pose) + ": " +
                        to_string(c.verdict) + ": " + c.reason);
    return std::nullopt;
  }
  out << "  initial pose: the tip pose of '" << scene_robot.name() << "' at its initial joints "
      << describe(pose) << ", carried over: q = " << degrees(c.q) << "\n";
  return c.q;
}

// ---- The machine's own body at its start pose against the obstacles. The collision worlds
// leave the undercarriage out (it stands on the ground and never moves), so an obstacle placed
// inside it would pass every check and execute with no contact. Both are primitives (box,
// cylinder, sphere): each is sampled on a grid of its volume and the samples are tested inside
// the other, exactly to the grid spacing.

enum class Solid { kBox, kCylinder, kSphere };

bool inside(Solid type, const Eigen::Vector3d& size, const Eigen::Isometry3d& X_WS,
            const Eigen::Vector3d& p_W) {
  const Eigen::Vector3d p = X_WS.inverse() * p_W;
  constexpr double kEps = 1e-9;
  switch (type) {
    case Solid::kBox:
      return (p.cwiseAbs() - 0.5 * size).maxCoeff() <= kEps;
    case Solid::kCylinder:
      return std::hypot(p.x(), p.y()) <= size.x() + kEps &&
             std::abs(p.z()) <= 0.5 * size.y() + kEps;
    case Solid::kSphere:
      return p.norm() <= size.x() + kEps;
  }
  return false;
}

// Points of a grid over the solid's volume (surface included), at most 40 per axis.
std::vector<Eigen::Vector3d> volume_samples(Solid type, const Eigen::Vector3d& size,
                                            const Eigen::Isometry3d& X_WS) {
  Eigen::Vector3d half;
  if (type == Solid::kBox) half = 0.5 * size;
  if (type == Solid::kCylinder) half = Eigen::Vector3d(size.x(), size.x(), 0.5 * size.y());
  if (type == Solid::kSphere) half = Eigen::Vector3d::Constant(size.x());
  std::vector<Eigen::Vector3d> out;
  constexpr int kSteps = 40;
  for (int i = 0; i <= kSteps; ++i) {
    for (int j = 0; j <= kSteps; ++j) {
      for (int k = 0; k <= kSteps; ++k) {
        const Eigen::Vector3d p_S =
            Eigen::Vector3d(-1.0 + 2.0 * i / kSteps, -1.0 + 2.0 * j / kSteps,
                            -1.0 + 2.0 * k / kSteps)
                .cwiseProduct(half);
        const Eigen::Vector3d p_W = X_WS * p_S;
        if (inside(type, size, X_WS, p_W)) out.push_back(p_W);
      }
    }
  }
  return out;
}

Solid solid_of(LinkShape::Type t) {
  return t == LinkShape::Type::kBox        ? Solid::kBox
         : t == LinkShape::Type::kCylinder ? Solid::kCylinder
                                           : Solid::kSphere;
}
Solid solid_of(Obstacle::Shape t) {
  return t == Obstacle::Shape::kBox        ? Solid::kBox
         : t == Obstacle::Shape::kCylinder ? Solid::kCylinder
                                           : Solid::kSphere;
}

// Problems for every obstacle that overlaps a shape of the undercarriage (the base link) at q.
void check_base_against_obstacles(const Scene& scene, const Backhoe& robot,
                                  const Eigen::Vector4d& q, std::vector<std::string>* problems) {
  const LinkPoses X_BL = robot.forward_kinematics(q);
  for (const LinkShape& shape : robot.collision_shapes()) {
    if (shape.link != LinkId::kBase) continue;
    const Eigen::Isometry3d X_WS =
        scene.robot.X_WB * X_BL[static_cast<size_t>(LinkId::kBase)] * shape.X_LS;
    const std::vector<Eigen::Vector3d> base_points =
        volume_samples(solid_of(shape.type), shape.size, X_WS);
    for (const Obstacle& o : scene.obstacles) {
      const Solid os = solid_of(o.shape);
      bool overlap = false;
      for (const Eigen::Vector3d& p : base_points) {
        if ((overlap = inside(os, o.size, o.X_WO, p))) break;
      }
      if (!overlap) {
        for (const Eigen::Vector3d& p : volume_samples(os, o.size, o.X_WO)) {
          if ((overlap = inside(solid_of(shape.type), shape.size, X_WS, p))) break;
        }
      }
      if (overlap) {
        const Eigen::Vector3d c = o.X_WO.translation();
        problems->push_back("obstacle '" + o.name + "' at (" + num(c.x()) + ", " + num(c.y()) +
                            ", " + num(c.z()) + ") m overlaps the machine's own body (shape '" +
                            shape.name + "' of the undercarriage) at its start pose");
      }
    }
  }
}

// ---- Where a dump's soil lands (core/sim/dump_landing.h): the path from the phase's start
// through its via points to its goal, joint-linear between them (a sample per degree of the
// largest joint move), poured by the bucket's geometry and judged against the dump's target.

std::vector<Eigen::Vector4d> joint_path(const std::vector<Eigen::Vector4d>& waypoints) {
  constexpr double kStepRad = 1.0 / kRadToDeg;
  std::vector<Eigen::Vector4d> path{waypoints.front()};
  for (size_t i = 1; i < waypoints.size(); ++i) {
    const Eigen::Vector4d d = waypoints[i] - waypoints[i - 1];
    const int n = std::max(1, static_cast<int>(std::ceil(d.cwiseAbs().maxCoeff() / kStepRad)));
    for (int k = 1; k <= n; ++k) path.push_back(waypoints[i - 1] + d * (double(k) / n));
  }
  return path;
}

std::string point(const Eigen::Vector3d& p) {
  return "(" + num(p.x(), 2) + ", " + num(p.y(), 2) + ", " + num(p.z(), 2) + ") m";
}

// Adds a problem when less than FailureThresholds::min_delivered_fraction of a dump's load is
// predicted to land where its target keeps it; prints where it lands either way.
void check_dump_landing(const Scene& scene, const Backhoe& robot, const PhaseSpec& phase,
                        const std::vector<Eigen::Vector4d>& waypoints, const std::string& where,
                        std::ostream& out, std::vector<std::string>* problems) {
  const std::string pile = delivery_target(scene, phase);
  if (pile.empty() && !scene.truck) {
    problems->push_back(where + " dump: no target to deliver to (the goal is anchored on '" +
                        phase.goal.anchor +
                        "': neither a pile nor a truck, and the scene has no "
                        "truck)");
    return;
  }
  const SimSettings defaults;
  const DumpLanding landing = predict_dump_landing(
      robot, scene, joint_path(waypoints), defaults.soil.fill_level, defaults.soil.friction);
  if (landing.parcels.empty()) {
    problems->push_back(where +
                        " dump: the bucket keeps its load (its rim never drops below the "
                        "soil's surface on the way to the goal)");
    return;
  }
  const DumpTargetVerdict v = dump_target_verdict(scene, pile, landing, defaults.soil.friction,
                                                  defaults.soil.particle_radius_m);
  const double need = defaults.failure.min_delivered_fraction;
  const std::string summary =
      v.target + ": " + num(100.0 * v.on_target_fraction, 0) + " % of the load lands on it (" +
      num(100.0 * landing.retained_fraction, 0) + " % stays in the bucket); the soil starts to " +
      "pour at psi " + num(landing.first_pour_psi_rad * kRadToDeg, 0) + " deg and its median " +
      v.median + ", at " + point(landing.median_landing_W);
  out << "  " << where << " dump onto " << summary << "\n";
  if (v.on_target_fraction < need) {
    problems->push_back(where + " dump misses " + summary + "; at least " + num(100.0 * need, 0) +
                        " % must (FailureThresholds::min_delivered_fraction)");
  }
}

}  // namespace

int run_scene_check(const SceneCheckOptions& options, std::ostream& out) {
  const Scene scene = load_scene(options.scene_file);
  const Backhoe scene_robot = Backhoe::from_urdf_file(scene.robot.urdf_path);
  std::error_code ec;
  const bool same_robot =
      options.robot_urdf.empty() ||
      std::filesystem::equivalent(options.robot_urdf, scene.robot.urdf_path, ec);
  const Backhoe robot = same_robot ? scene_robot : Backhoe::from_urdf_file(options.robot_urdf);
  const FclSceneWorld world(robot, scene);
  const ReachEnvelope envelope = reach_envelope(robot);
  out << scene.source_path << ": scene '" << scene.name << "', robot '" << robot.name() << "' ("
      << robot.source() << (same_robot ? "" : "; the scene's robot is '" + scene_robot.name() + "'")
      << "), " << scene.obstacles.size() << " obstacles, " << scene.tasks.size() << " tasks\n";
  out << "  envelope of '" << robot.name() << "': reach " << num(envelope.max_radius_m, 2)
      << " m from the swing axis, tip z " << num(envelope.min_height_m, 2) << " .. "
      << num(envelope.max_height_m, 2) << " m\n";
  std::vector<std::string> problems;
  const std::optional<Eigen::Vector4d> q0 =
      start_joints(scene, scene_robot, robot, same_robot, envelope, out, &problems);
  if (q0) {
    const CollisionResult start = world.check(*q0);
    if (!start.valid) problems.push_back("initial joints: " + start.reason);
    check_base_against_obstacles(scene, robot, *q0, &problems);
  }
  int points = 0, reachable = 0;
  const std::string file = scene.source_path;
  for (const TaskSpec& task : scene.tasks) {
    const TaskSequencer sequencer(scene, robot, task.name);
    std::optional<Eigen::Vector4d> q = q0;
    for (const PhasePlan& phase : sequencer.phases()) {
      const std::string where = file + ": " + task.name + "/" + phase.spec.name;
      // The phase's joint waypoints from where it starts; empty once a point is unreachable.
      std::vector<Eigen::Vector4d> waypoints;
      if (q) waypoints.push_back(*q);
      const auto check = [&](const TaskPose& pose, const std::string& what) {
        ++points;
        const ReachCheck c = check_reach(robot, envelope, pose, q);
        if (!c.ok()) {
          problems.push_back(where + " " + what + " " + describe(pose) + ": " +
                             to_string(c.verdict) + ": " + c.reason);
          return c;
        }
        ++reachable;
        q = c.q;
        return c;
      };
      for (size_t i = 0; i < phase.via_B.size(); ++i) {
        // A via point is passed through: reachable and, like the goal, collision free.
        const ReachCheck via = check(phase.via_B[i], "via " + std::to_string(i));
        if (!via.ok()) {
          waypoints.clear();
          continue;
        }
        if (!waypoints.empty()) waypoints.push_back(via.q);
        const CollisionResult collision = world.check(via.q, phase.allow);
        if (!collision.valid) {
          problems.push_back(where + " via " + std::to_string(i) + " " + describe(phase.via_B[i]) +
                             " collides: " + collision.reason);
        }
      }
      const ReachCheck goal = check(phase.goal_B, "goal");
      if (!goal.ok()) continue;
      const CollisionResult collision = world.check(goal.q, phase.allow);
      if (!collision.valid) {
        problems.push_back(where + " goal " + describe(phase.goal_B) +
                           " collides: " + collision.reason);
      }
      if (phase.spec.kind == PhaseKind::kDump && !waypoints.empty()) {
        waypoints.push_back(goal.q);
        check_dump_landing(scene, robot, phase.spec, waypoints, where, out, &problems);
      }
    }
  }
  for (const auto& p : problems) out << "  problem: " << p << "\n";
  out << "  " << reachable << " of " << points << " goal and via points reachable by '"
      << robot.name() << "'\n";
  out << (problems.empty() ? "OK" : "INVALID") << "\n";
  return problems.empty() ? 0 : 1;
}

}  // namespace backhoe
