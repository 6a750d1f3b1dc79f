#include "planners/dmp/dmp_planner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <iomanip>
#include <map>
#include <sstream>

namespace backhoe {
namespace {

using Clock = std::chrono::steady_clock;

std::string describe(double t, const Eigen::Vector4d& y) {
  std::ostringstream os;
  os << std::setprecision(6) << "t=" << t << " s, task coordinates [" << y.transpose() << "]";
  return os.str();
}

std::string default_demos_dir() {
  if (const char* env = std::getenv("BACKHOE_DEMOS_DIR")) return env;
  return std::string(BACKHOE_SCENES_DIR) + "/demos";
}

// Cartesian task acceleration (base frame) to the DMP's coordinates at task point y.
Eigen::Vector4d to_space_accel(const std::string& space, const Eigen::Vector4d& y,
                               const Eigen::Vector4d& a) {
  if (space == "cartesian") return a;
  const double c = std::cos(y(1)), s = std::sin(y(1));
  Eigen::Vector4d out;
  out(0) = c * a(0) + s * a(1);
  out(1) = (-s * a(0) + c * a(1)) / std::max(y(0), 0.5);
  out(2) = a(2);
  out(3) = a(3);
  return out;
}

}  // namespace

std::vector<SkillEntry> learn_library(const Backhoe& robot, const std::vector<Demonstration>& demos,
                                      const std::string& space, const DmpLearnSettings& learn) {
  std::map<std::pair<std::string, std::string>, std::vector<const Demonstration*>> groups;
  for (const Demonstration& d : demos) groups[{d.task, d.skill}].push_back(&d);
  std::vector<SkillEntry> library;
  for (const auto& [key, group] : groups) {
    std::vector<Trajectory> task_demos;
    std::vector<std::string> files;
    for (const Demonstration* d : group) {
      task_demos.push_back(joints_to_task(robot, space, d->joints));
      files.push_back(d->file);
    }
    SkillEntry entry;
    entry.task = key.first;
    entry.skill =
        learn_skill(task_demos, learn,
                    (key.first.empty() ? std::string("user") : key.first) + "/" + key.second);
    entry.skill.kind = key.second;
    entry.skill.space = space;
    entry.skill.dimensions = task_coordinate_names(space);
    entry.skill.units = task_coordinate_units(space);
    entry.skill.demonstrations = files;
    library.push_back(std::move(entry));
  }
  return library;
}

DmpRollout roll_out_skill(const PlanningProblem& problem, const DmpSkill& skill,
                          const Eigen::Vector4d& x0, const Eigen::Vector4d& g, double tau,
                          const Eigen::VectorXd& sign, const DmpSettings& settings,
                          const std::function<bool()>& out_of_time) {
  const Backhoe& robot = problem.robot;
  const std::string& space = settings.space;
  const auto& limits = robot.limits();
  const double dt = settings.integration_dt_s;
  const int out_every = std::max(1, static_cast<int>(std::lround(settings.sample_dt_s / dt)));
  const TaskPose goal_pose = from_task_coordinates(robot, space, g);
  const bool avoid = settings.avoidance.method != "none";
  DmpRollout out;
  DmpIntegrator dmp(skill, x0, g, tau, sign);
  ArmAvoidance avoidance(robot, problem.world, settings.avoidance, problem.allow);
  Eigen::Vector4d q = problem.start.q, qd = Eigen::Vector4d::Zero();
  out.ts.push_back(0.0);
  out.qs.push_back(q);
  const int max_steps = static_cast<int>(std::ceil(3.0 * tau / dt));
  Eigen::VectorXd coupling = Eigen::VectorXd::Zero(4);
  bool converged = false;
  for (int k = 0; k < max_steps; ++k) {
    if ((k & 255) == 0 && out_of_time()) {
      out.status = PlannerStatus::kTimeout;
      out.message = "time limit reached during the rollout at t=" + std::to_string(dmp.t()) + " s";
      return out;
    }
    if (avoid) {
      const Eigen::Vector3d tip = robot.task_pose(q).p;
      // After t = tau the coupling fades out over tau / 2: the DMP's own convergence then
      // ends the motion at the goal even when the goal is near an obstacle.
      const double gate = std::clamp(1.0 - (dmp.t() - tau) / (0.5 * tau), 0.0, 1.0);
      Eigen::Vector4d a = avoidance.accel(dmp.t(), q, qd, (tip - goal_pose.p).norm(), gate);
      if (problem.loaded) a(3) = 0.0;  // the arm's repulsion must not tip a loaded bucket
      coupling = to_space_accel(space, dmp.x(), a);
    }
    dmp.step(dt, coupling);
    const Eigen::Vector4d y = dmp.x();
    const IkResult ik = robot.inverse_kinematics(from_task_coordinates(robot, space, y), q);
    if (!ik.ok()) {
      out.status = PlannerStatus::kNoSolution;
      out.message = "unreachable sample at " + describe(dmp.t(), y) + ": " + ik.message;
      return out;
    }
    qd = (ik.q - q) / dt;
    q = ik.q;
    ++out.steps;
    converged = dmp.converged(1e-4, 1e-3);
    if ((k + 1) % out_every == 0 || converged) {
      out.ts.push_back(dmp.t());
      out.qs.push_back(q);
    }
    if (converged) break;
  }
  if (out.ts.back() < dmp.t()) {
    out.ts.push_back(dmp.t());
    out.qs.push_back(q);
  }
  for (size_t i = 1; i < out.qs.size(); ++i) {
    const double h = out.ts[i] - out.ts[i - 1];
    for (int j = 0; j < kNumJoints; ++j) {
      out.rate_ratio = std::max(
          out.rate_ratio, std::abs(out.qs[i](j) - out.qs[i - 1](j)) / h / limits[j].velocity_rad_s);
    }
  }
  const Eigen::Vector4d amax = robot.acceleration_limits(settings.acceleration_limit_rad_s2);
  for (size_t i = 1; i + 1 < out.qs.size(); ++i) {
    const double h0 = out.ts[i] - out.ts[i - 1], h1 = out.ts[i + 1] - out.ts[i];
    const Eigen::Vector4d acc =
        2.0 * ((out.qs[i + 1] - out.qs[i]) / h1 - (out.qs[i] - out.qs[i - 1]) / h0) / (h0 + h1);
    out.accel_ratio = std::max(out.accel_ratio, acc.cwiseAbs().cwiseQuotient(amax).maxCoeff());
  }
  return out;
}

DmpPlanner::DmpPlanner(std::string name, DmpSettings settings)
    : name_(std::move(name)), settings_(std::move(settings)) {
  if (settings_.demos_dir.empty()) settings_.demos_dir = default_demos_dir();
  params_.declare_enum("space", &settings_.space, {"cylindrical", "cartesian"},
                       "DMP coordinates: r, theta, z, psi about the swing axis, or x, y, z, psi");
  params_.declare_int("num_basis", &settings_.num_basis, 2, 500,
                      "Gaussian basis functions of each forcing term");
  params_.declare_double("overlap", &settings_.overlap, 0.1, 5.0,
                         "basis width relative to the spacing of the centres");
  params_.declare_enum("regression", &settings_.regression, {"lwr", "least_squares"},
                       "forcing-term fit: locally weighted regression or global least squares");
  params_.declare_double("stiffness", &settings_.stiffness, 1.0, 1e4,
                         "K of the transformation systems (D = 2 sqrt(K), critically damped)");
  params_.declare_double("alpha", &settings_.alpha, 0.5, 50.0, "phase decay alpha");
  params_.declare_double("integration_dt", &settings_.integration_dt_s, 1e-4, 0.01,
                         "rollout integration step [s]");
  params_.declare_double("sample_dt", &settings_.sample_dt_s, 1e-3, 1.0,
                         "output path sample period [s]");
  params_.declare_double("speed_fraction", &settings_.speed_fraction, 0.05, 1.0,
                         "fastest joint's rate as a fraction of its limit (sets tau)");
  params_.declare_double("acceleration_limit", &settings_.acceleration_limit_rad_s2, 0.01, 100.0,
                         "cap on the URDF joint acceleration limits used for timing [rad/s^2]");
  params_.declare_double("min_duration", &settings_.min_duration_s, 0.1, 60.0,
                         "shortest phase duration [s]");
  params_.declare_double("check_resolution", &settings_.check_resolution_rad, 1e-4, 0.5,
                         "largest joint step between collision checks along the path [rad]");
  params_.declare_bool("validate", &settings_.validate,
                       "check the path against the collision world (0: return it unchecked)");
  params_.declare_bool("mirror_swing", &settings_.mirror_swing,
                       "mirror a skill's swing when the phase swings the other way");
  AvoidanceSettings& a = settings_.avoidance;
  params_.declare_enum("avoidance", &a.method, {"potential", "steering", "none"},
                       "coupling term: Park 2008 potentials, Hoffmann 2009 steering, or none");
  params_.declare_double("influence_distance", &a.influence_m, 0.05, 5.0,
                         "distance of influence d0 of the obstacles [m]");
  params_.declare_double("static_gain", &a.static_gain, 0.0, 100.0,
                         "eta of the static potential [m^4/s^2]");
  params_.declare_double("dynamic_gain", &a.dynamic_gain, 0.0, 100.0,
                         "lambda of the dynamic potential");
  params_.declare_double("dynamic_beta", &a.dynamic_beta, 1.0, 10.0,
                         "beta of the dynamic potential");
  params_.declare_double("steering_gain", &a.steering_gain, 0.0, 1000.0,
                         "gamma of the steering-angle term [1/s]");
  params_.declare_double("steering_beta", &a.steering_beta, 0.0, 100.0,
                         "beta of the steering-angle term [1/rad]");
  params_.declare_double("max_accel", &a.max_accel_m_s2, 0.0, 100.0,
                         "clamp of one control point's repulsive acceleration [m/s^2]");
  params_.declare_double("arm_radius", &a.arm_radius_m, 0.0, 2.0,
                         "distance margin around the boom and stick axes [m]");
  params_.declare_double("bucket_radius", &a.bucket_radius_m, 0.0, 2.0,
                         "distance margin around the tip and bucket points [m]");
  params_.declare_double("query_dt", &a.query_dt_s, 1e-4, 1.0,
                         "period of the distance queries per control point [s]");
  params_.declare_double("goal_fade", &a.goal_fade_m, 0.0, 5.0,
                         "the coupling fades within this tip distance of the goal [m]");
  params_.declare_bool("whole_arm", &a.whole_arm,
                       "control points on the boom and stick too (0: bucket tip only)");
}

void DmpPlanner::clear() {
  library_.clear();
  library_key_.clear();
}

std::string DmpPlanner::learn_key() const {
  std::ostringstream os;
  os << std::setprecision(17) << settings_.demos_dir << "|" << settings_.space << "|"
     << settings_.num_basis << "|" << settings_.overlap << "|" << settings_.regression << "|"
     << settings_.stiffness << "|" << settings_.alpha;
  return os.str();
}

const std::vector<SkillEntry>& DmpPlanner::library(const Backhoe& robot) {
  const std::string key = learn_key() + "|" + robot.source();
  if (library_key_ != key || library_.empty()) {
    DmpLearnSettings learn;
    learn.stiffness = settings_.stiffness;
    learn.alpha = settings_.alpha;
    learn.meta.num_basis = settings_.num_basis;
    learn.meta.overlap = settings_.overlap;
    learn.meta.regression = settings_.regression;
    library_ =
        learn_library(robot, load_demonstrations(settings_.demos_dir), settings_.space, learn);
    library_key_ = key;
  }
  return library_;
}

PlanResult DmpPlanner::solve(const PlanningProblem& problem) {
  const SolveClock clock(problem);
  const auto elapsed = [&] { return clock.elapsed_s(); };
  const auto finish = [&](PlanResult r) { return clock.finish(std::move(r)); };
  const auto fail = [&](PlannerStatus status, std::string message) {
    return clock.fail(status, std::move(message));
  };
  const Backhoe& robot = problem.robot;
  Eigen::Vector4d goal_q;
  if (auto bad = clock.check_problem(&goal_q)) return std::move(*bad);

  const std::vector<SkillEntry>* lib = nullptr;
  try {
    lib = &library(robot);
  } catch (const std::exception& e) {
    return fail(PlannerStatus::kAbort, std::string("cannot learn the skill library: ") + e.what());
  }
  if (lib->empty()) {
    return fail(PlannerStatus::kAbort, "no demonstrations in " + settings_.demos_dir);
  }
  const std::string& space = settings_.space;
  const Eigen::Vector4d x0 = to_task_coordinates(robot, space, robot.task_pose(problem.start.q));
  Eigen::Vector4d g = to_task_coordinates(robot, space, robot.task_pose(goal_q));
  if (space == "cylindrical") g(1) = x0(1) + wrap_angle(g(1) - x0(1));

  // Task planner: the skill of this phase's kind whose demonstrations started and ended nearest
  // this problem's start and goal (theta weighted as 5 m per rad, psi 1 m per rad).
  const std::string kind = to_string(problem.kind);
  const Eigen::Vector4d w =
      space == "cylindrical" ? Eigen::Vector4d(1, 5, 1, 1) : Eigen::Vector4d(1, 1, 1, 1);
  const SkillEntry* best = nullptr;
  double best_cost = 0.0;
  for (int pass = 0; pass < 2 && !best; ++pass) {
    for (const SkillEntry& e : *lib) {
      if (pass == 0 && e.skill.kind != kind) continue;
      Eigen::Vector4d ds = x0 - e.skill.start, dg = g - e.skill.goal;
      if (space == "cylindrical") {
        // Compare swings by their size: a mirrored swing is as good a match.
        const double demo_swing = e.skill.goal(1) - e.skill.start(1);
        ds(1) = 0.0;
        dg(1) = std::abs(g(1) - x0(1)) - std::abs(demo_swing);
      }
      const double cost = ds.cwiseProduct(w).norm() + dg.cwiseProduct(w).norm();
      if (!best || cost < best_cost) {
        best = &e;
        best_cost = cost;
      }
    }
  }
  const DmpSkill& skill = best->skill;
  Eigen::VectorXd sign = Eigen::VectorXd::Ones(4);
  if (space == "cylindrical" && settings_.mirror_swing &&
      (g(1) - x0(1)) * (skill.goal(1) - skill.start(1)) < 0.0) {
    sign(1) = -1.0;
  }

  const double time_limit_s = problem.limits.time_limit_s;
  auto run = [&](double tau) {
    return roll_out_skill(problem, skill, x0, g, tau, sign, settings_,
                          [&] { return clock.elapsed_s() > time_limit_s; });
  };

  // tau from the joint rate limits: re-time until the fastest joint runs at speed_fraction.
  double tau = std::max(skill.tau_s, settings_.min_duration_s);
  DmpRollout best_rollout;
  uint64_t total_steps = 0;
  for (int iter = 0; iter < 8; ++iter) {
    best_rollout = run(tau);
    total_steps += best_rollout.steps;
    if (best_rollout.status != PlannerStatus::kExactSolution) break;
    // Rates scale with 1/tau, accelerations with 1/tau^2.
    const double ratio = std::max(best_rollout.rate_ratio / settings_.speed_fraction,
                                  std::sqrt(best_rollout.accel_ratio));
    if (ratio <= 1.0 && (ratio >= 0.8 || tau <= settings_.min_duration_s)) break;
    const double next =
        std::max(settings_.min_duration_s, tau * ratio * (ratio > 1.0 ? 1.02 : 1.0));
    if (next == tau) break;
    tau = next;
  }
  PlanResult result;
  result.stats.iterations = total_steps;
  result.stats.graph_states = static_cast<uint64_t>(lib->size());
  if (best_rollout.status != PlannerStatus::kExactSolution) {
    return fail(best_rollout.status, "skill '" + skill.name + "': " + best_rollout.message);
  }
  if (best_rollout.rate_ratio > 1.0 + 1e-6) {
    std::ostringstream os;
    os << "skill '" << skill.name << "': a joint runs at " << best_rollout.rate_ratio
       << " x its rate limit after re-timing (tau " << tau << " s)";
    return fail(PlannerStatus::kNoSolution, os.str());
  }

  const auto n = static_cast<Eigen::Index>(best_rollout.ts.size());
  Eigen::VectorXd times(n);
  Eigen::MatrixXd positions(n, kNumJoints);
  for (Eigen::Index i = 0; i < n; ++i) {
    times(i) = best_rollout.ts[static_cast<size_t>(i)];
    positions.row(i) = best_rollout.qs[static_cast<size_t>(i)].transpose();
  }
  result.path = Trajectory::from_positions(std::move(times), std::move(positions));
  const auto& qs = best_rollout.qs;
  if (!problem.goal.satisfied_by(robot, qs.back())) {
    result.status = PlannerStatus::kNoSolution;
    result.message = "skill '" + skill.name + "' ended outside the goal tolerance at " +
                     describe(best_rollout.ts.back(),
                              to_task_coordinates(robot, space, robot.task_pose(qs.back())));
    return finish(std::move(result));
  }
  if (settings_.validate) {
    for (size_t i = 0; i + 1 < qs.size(); ++i) {
      if (elapsed() > problem.limits.time_limit_s) {
        return fail(PlannerStatus::kTimeout, "time limit reached while checking the path");
      }
      if (!problem.world.is_motion_valid(qs[i], qs[i + 1], settings_.check_resolution_rad,
                                         problem.allow)) {
        const CollisionResult why = problem.world.check(qs[i + 1], problem.allow);
        std::ostringstream os;
        os << std::setprecision(6) << "skill '" << skill.name
           << "': path collides near t=" << best_rollout.ts[i + 1] << " s, q=["
           << qs[i + 1].transpose()
           << "] rad: " << (why.reason.empty() ? std::string("between samples") : why.reason);
        result.status = PlannerStatus::kNoSolution;
        result.message = os.str();
        return finish(std::move(result));
      }
    }
  }
  result.status = PlannerStatus::kExactSolution;
  result.message = "skill '" + skill.name + "'";
  return finish(std::move(result));
}

}  // namespace backhoe
