#include "planners/dmp/dmp_planner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <iomanip>
#include <limits>
#include <map>
#include <sstream>

#include "core/control/time_parameterization.h"

namespace backhoe {
namespace {

std::string describe(double u, const Eigen::Vector4d& y) {
  std::ostringstream os;
  os << std::setprecision(6) << "u=" << u << " (canonical time), task coordinates ["
     << y.transpose() << "]";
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

// The joint solution of `pose` nearest q (limits ignored), clamped into the joint limits.
std::optional<Eigen::Vector4d> projected_solution(const Backhoe& robot, const TaskPose& pose,
                                                  const Eigen::Vector4d& q) {
  std::optional<Eigen::Vector4d> best;
  double best_d = 0.0;
  for (const Eigen::Vector4d& sol : robot.inverse_kinematics_all(pose)) {
    Eigen::Vector4d near = q;
    for (int j = 0; j < kNumJoints; ++j) near(j) += wrap_angle(sol(j) - q(j));
    const double d = (near - q).norm();
    if (!best || d < best_d) {
      best = near;
      best_d = d;
    }
  }
  if (!best) return best;
  for (int j = 0; j < kNumJoints; ++j) {
    (*best)(j) = std::clamp((*best)(j), robot.limits()[j].lower_rad, robot.limits()[j].upper_rad);
  }
  return best;
}

// The rollout's joint path every `spacing_rad` or more: the path that is timed, checked and
// executed (its chords). A coarser grid than the integration steps keeps step-to-step jitter of
// the IK and of a stiff coupling near an obstacle out of the timing's curvature.
std::vector<Eigen::Vector4d> timing_grid(const std::vector<Eigen::Vector4d>& qs,
                                         double spacing_rad) {
  std::vector<Eigen::Vector4d> grid{qs.front()};
  for (size_t i = 1; i < qs.size(); ++i) {
    if ((qs[i] - grid.back()).norm() >= spacing_rad) grid.push_back(qs[i]);
  }
  if (grid.size() == 1 || grid.back() != qs.back()) grid.push_back(qs.back());
  return grid;
}

// The DMP's canonical velocity (its coordinates per canonical time) of joint motion qd_u [rad per
// canonical time] at q, by a forward difference of the task coordinates.
Eigen::Vector4d canonical_velocity(const Backhoe& robot, const std::string& space,
                                   const Eigen::Vector4d& q, const Eigen::Vector4d& qd_u) {
  const double h = 1e-5 / std::max(1.0, qd_u.cwiseAbs().maxCoeff());
  const Eigen::Vector4d y0 = to_task_coordinates(robot, space, robot.task_pose(q));
  Eigen::Vector4d y1 = to_task_coordinates(robot, space, robot.task_pose(q + h * qd_u));
  if (space == "cylindrical") y1(1) = y0(1) + wrap_angle(y1(1) - y0(1));
  y1(3) = y0(3) + wrap_angle(y1(3) - y0(3));
  return (y1 - y0) / h;
}

// The phase's via points as a modulation of the primitive's output (the via-point adaptation of
// via-movement primitives: Zhou, Gao and Asfour, "Learning via-movement primitives", Humanoids
// 2019). Each via point gets a canonical time u_v: where the uncoupled rollout to the new goal
// has covered the share of its tip path that the way-point polyline start, via points, goal has
// covered at the via point (in order, whatever the rollout's shape). Its offset from the via
// point there, delta_v, is added to the primitive's position with quintic blends between the
// knots (0, 0), (u_v, delta_v), ..., (1, 0): the path passes every via point, and the ends, the
// goal and the dynamics past u = 1 are unchanged.
class ViaModulation {
 public:
  ViaModulation(const Backhoe& robot, const std::vector<TaskPose>& via, const DmpSkill& skill,
                const Eigen::Vector4d& x0, const Eigen::Vector4d& g, const Eigen::VectorXd& sign,
                const std::string& space, double du) {
    if (via.empty()) return;
    DmpIntegrator plain(skill, x0, g, 1.0, sign);
    std::vector<double> us{0.0}, travelled{0.0};
    std::vector<Eigen::Vector4d> ys{x0};
    Eigen::Vector3d p_prev = from_task_coordinates(robot, space, x0).p;
    while (plain.t() < 1.0) {
      plain.step(du);
      const Eigen::Vector3d p = from_task_coordinates(robot, space, plain.x()).p;
      us.push_back(plain.t());
      ys.push_back(plain.x());
      travelled.push_back(travelled.back() + (p - p_prev).norm());
      p_prev = p;
    }
    // Shares of the way-point polyline at each via point.
    std::vector<Eigen::Vector3d> points{from_task_coordinates(robot, space, x0).p};
    for (const TaskPose& v : via) points.push_back(v.p);
    points.push_back(from_task_coordinates(robot, space, g).p);
    std::vector<double> along{0.0};
    for (size_t i = 1; i < points.size(); ++i) {
      along.push_back(along.back() + (points[i] - points[i - 1]).norm());
    }
    if (!(along.back() > 0.0) || !(travelled.back() > 0.0)) return;
    u_.push_back(0.0);
    delta_.push_back(Eigen::Vector4d::Zero());
    size_t i = 0;
    for (size_t v = 0; v < via.size(); ++v) {
      const double share = along[v + 1] / along.back();
      while (i + 1 < ys.size() && travelled[i] < share * travelled.back()) ++i;
      if (i == 0 || i + 1 >= ys.size() || us[i] <= u_.back()) continue;
      Eigen::Vector4d y = to_task_coordinates(robot, space, via[v]);
      if (space == "cylindrical") y(1) = ys[i](1) + wrap_angle(y(1) - ys[i](1));
      y(3) = ys[i](3) + wrap_angle(y(3) - ys[i](3));
      u_.push_back(us[i]);
      delta_.push_back(y - ys[i]);
    }
    u_.push_back(1.0);
    delta_.push_back(Eigen::Vector4d::Zero());
  }
  bool active() const { return u_.size() > 2; }
  /// The offset at canonical time u (zero outside (0, 1)).
  Eigen::Vector4d at(double u) const {
    if (!active() || u <= 0.0 || u >= 1.0) return Eigen::Vector4d::Zero();
    size_t k = 0;
    while (k + 2 < u_.size() && u >= u_[k + 1]) ++k;
    const double t = (u - u_[k]) / (u_[k + 1] - u_[k]);
    const double h = t * t * t * (10.0 - 15.0 * t + 6.0 * t * t);
    return (1.0 - h) * delta_[k] + h * delta_[k + 1];
  }

 private:
  std::vector<double> u_;
  std::vector<Eigen::Vector4d> delta_;
};

}  // namespace

std::vector<SkillEntry> learn_library(const Backhoe& robot, const std::vector<Demonstration>& demos,
                                      const std::string& space, const DmpLearnSettings& learn,
                                      bool pooled, double filter_s) {
  // Groups in file order: (site, task, skill) when pooled (a task of the same name on two sites
  // is two skills), else every demonstration alone.
  const auto site_of = [](const Demonstration& d) {
    const auto it = d.meta.find("scene");
    return it == d.meta.end() ? std::string() : it->second;
  };
  std::map<std::pair<std::string, std::string>, std::vector<const Demonstration*>> groups;
  for (const Demonstration& d : demos) {
    groups[{site_of(d) + "|" + d.task, pooled ? d.skill : d.skill + "/" + d.file}].push_back(&d);
  }
  std::vector<SkillEntry> library;
  for (const auto& [key, group] : groups) {
    std::vector<Trajectory> task_demos;
    std::vector<std::string> files;
    for (const Demonstration* d : group) {
      task_demos.push_back(low_pass(joints_to_task(robot, space, d->joints), filter_s));
      files.push_back(d->file);
    }
    const std::string kind = group.front()->skill;
    const std::string& task = group.front()->task;
    std::string name = (task.empty() ? std::string("user") : task) + "/" + kind;
    if (!pooled) {
      const std::string file = group.front()->file;
      name += "/" + file.substr(file.find_last_of('/') + 1);
    } else if (!site_of(*group.front()).empty()) {
      name += " (" + site_of(*group.front()) + ")";
    }
    SkillEntry entry;
    entry.task = task;
    entry.site = site_of(*group.front());
    entry.skill = learn_skill(task_demos, learn, name);
    entry.skill.kind = kind;
    entry.skill.space = space;
    entry.skill.dimensions = task_coordinate_names(space);
    entry.skill.units = task_coordinate_units(space);
    entry.skill.demonstrations = files;
    library.push_back(std::move(entry));
  }
  return library;
}

DmpRollout roll_out_skill(const PlanningProblem& problem, const DmpSkill& skill,
                          const Eigen::Vector4d& x0, const Eigen::Vector4d& g,
                          const Eigen::VectorXd& sign, const DmpSettings& settings,
                          const std::function<bool()>& out_of_time) {
  const Backhoe& robot = problem.robot;
  const std::string& space = settings.space;
  const double du = settings.canonical_dt;
  const TaskPose goal_pose = from_task_coordinates(robot, space, g);
  const double pos_tol = settings.goal_fraction * problem.goal.position_tolerance_m;
  const double psi_tol = settings.goal_fraction * problem.goal.psi_tolerance_rad;
  DmpRollout out;
  // tau = 1: the integrator's time is canonical time u = t / skill.tau_s.
  DmpIntegrator dmp(skill, x0, g, 1.0, sign);
  const double tempo = std::max(skill.tau_s, 1e-3);  // [s per canonical time]
  Eigen::Vector4d qd_u = tempo * problem.start_qd;
  if (qd_u.squaredNorm() > 0.0) {
    dmp.set_start_velocity(canonical_velocity(robot, space, problem.start.q, qd_u));
  }
  Eigen::Vector4d goal_q = problem.goal.q.value_or(problem.start.q);
  if (!problem.goal.q) {
    const IkResult ik = robot.inverse_kinematics(problem.goal.pose, problem.start.q);
    if (ik.ok()) goal_q = ik.q;
  }
  const ArmAvoidance avoidance(robot, problem.world, settings.avoidance, problem.allow, goal_q);
  // Without use_via_points no modulation is built (its uncoupled pre-rollout is skipped).
  const ViaModulation via(robot, settings.use_via_points ? problem.via : std::vector<TaskPose>{},
                          skill, x0, g, sign, space, du);
  Eigen::Vector4d q = problem.start.q;
  out.qs.push_back(q);
  const int max_steps = static_cast<int>(std::ceil(settings.max_canonical_time / du));
  const bool flow = settings.flow && problem.flow_out;
  double previous_d = std::numeric_limits<double>::infinity(), previous_psi = previous_d;
  CouplingInfo info;
  for (int k = 0; k < max_steps; ++k) {
    if ((k & 127) == 0 && out_of_time()) {
      out.status = PlannerStatus::kTimeout;
      out.message = "planning budget reached during the rollout at u=" + std::to_string(dmp.t());
      return out;
    }
    const TaskPose now = robot.task_pose(q);
    // From u = 2 the obstacle term fades out over 0.5: a rollout held off its goal by an
    // obstacle then ends at the goal (and its path check reports the collision) instead of
    // stalling. Near the goal the term fades with the tip's distance anyway (goal_fade).
    const double gate = std::clamp(1.0 - (dmp.t() - 2.0) / 0.5, 0.0, 1.0);
    const Eigen::Vector4d a =
        avoidance.coupling(q, qd_u, (now.p - goal_pose.p).norm(), gate, problem.loaded, &info);
    dmp.step(du, to_space_accel(space, dmp.x(), a));
    const Eigen::Vector4d y = dmp.x() + via.at(dmp.t());
    const TaskPose target = from_task_coordinates(robot, space, y);
    const IkResult ik = robot.inverse_kinematics(target, q);
    Eigen::Vector4d q_next;
    if (ik.ok()) {
      q_next = ik.q;
    } else {
      const std::optional<Eigen::Vector4d> projected =
          ik.status == IkStatus::kOutOfLimits ? projected_solution(robot, target, q) : std::nullopt;
      if (!projected) {
        out.status = PlannerStatus::kNoSolution;
        out.message = "unreachable sample at " + describe(dmp.t(), y) + ": " + ik.message;
        return out;
      }
      const TaskPose reached = robot.task_pose(*projected);
      const double error_m = (reached.p - target.p).norm();
      const double psi_error = std::abs(wrap_angle(reached.psi - target.psi));
      // psi is a task dimension that may give way while the bucket is empty, never loaded.
      if (error_m > settings.projection_tolerance_m ||
          (problem.loaded && psi_error > problem.goal.psi_tolerance_rad)) {
        std::ostringstream os;
        os << std::setprecision(4) << "unreachable sample at " << describe(dmp.t(), y)
           << ": outside the joint limits, and the nearest pose within them is " << error_m
           << " m and " << psi_error << " rad away (" << ik.message << ")";
        out.status = PlannerStatus::kNoSolution;
        out.message = os.str();
        return out;
      }
      // The primitive goes on unprojected, so the arm never drifts further than the tolerance
      // from the path the DMP generates.
      out.projection_error_m = std::max(out.projection_error_m, error_m);
      ++out.projections;
      q_next = *projected;
    }
    const Eigen::Vector4d qd_before = qd_u;
    qd_u = (q_next - q) / du;
    q = q_next;
    out.qs.push_back(q);
    ++out.steps;
    if (dmp.t() >= 0.9) {
      const TaskPose at = robot.task_pose(q);
      const double d = (at.p - goal_pose.p).norm();
      const double dpsi = std::abs(wrap_angle(at.psi - goal_pose.psi));
      if (dmp.t() >= 1.0 && d <= pos_tol && dpsi <= psi_tol) break;
      // A primitive demonstrated passing its goal moving (a phase that flows into the next)
      // passes it: a flowing phase ends at the closest approach inside the goal tolerance.
      if (flow && previous_d <= problem.goal.position_tolerance_m && d > previous_d &&
          previous_psi <= problem.goal.psi_tolerance_rad) {
        out.qs.pop_back();
        q = out.qs.back();
        qd_u = qd_before;
        break;
      }
      previous_d = d;
      previous_psi = dpsi;
    }
  }
  out.end_qd = qd_u / tempo;
  // How near the path comes to each via point (the largest miss).
  for (const TaskPose& v : problem.via) {
    double nearest = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector4d& qi : out.qs) {
      nearest = std::min(nearest, (robot.task_pose(qi).p - v.p).norm());
    }
    out.via_miss_m = std::max(out.via_miss_m, nearest);
  }
  out.distance_queries = avoidance.queries();
  out.min_distance_m = std::min(info.min_distance_m, settings.avoidance.influence_m);
  out.clamped_steps = info.clamped_steps;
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
  params_.declare_enum("library", &settings_.library, {"per_demonstration", "pooled"},
                       "one skill per demonstration, or one per task phase from all of them");
  params_.declare_double("demo_filter", &settings_.demo_filter_s, 0.0, 2.0,
                         "Gaussian low-pass of the demonstrations before learning [s]; 0: off");
  params_.declare_int("candidates", &settings_.candidates, 1, 100,
                      "skills rolled out per phase, nearest first (the first feasible is kept)");
  params_.declare_double("canonical_dt", &settings_.canonical_dt, 1e-4, 0.05,
                         "integration step in canonical time t / tau");
  params_.declare_double("max_canonical_time", &settings_.max_canonical_time, 1.0, 20.0,
                         "a rollout not at the goal by this canonical time fails");
  params_.declare_double("goal_fraction", &settings_.goal_fraction, 0.01, 1.0,
                         "the rollout stops within this fraction of the goal tolerances");
  params_.declare_double("velocity_scale", &settings_.velocity_scale, 0.01, 1.0,
                         "timing: fraction of the URDF velocity limits");
  params_.declare_double("acceleration_limit", &settings_.acceleration_limit_rad_s2, 0.01, 100.0,
                         "timing: cap on the URDF joint acceleration limits [rad/s^2]");
  params_.declare_double("sample_dt", &settings_.sample_dt_s, 1e-3, 1.0,
                         "output path sample period [s]");
  params_.declare_int("max_reversals", &settings_.max_reversals, 0, 10000,
                      "a rollout whose joint path turns back more often has failed");
  params_.declare_double("path_spacing", &settings_.path_spacing_rad, 1e-4, 0.2,
                         "joint-space spacing of the timed and checked path points [rad]");
  params_.declare_double("projection_tolerance", &settings_.projection_tolerance_m, 0.0, 1.0,
                         "largest task error a joint-limit projection may cause [m]");
  params_.declare_double("check_resolution", &settings_.check_resolution_rad, 1e-4, 0.5,
                         "largest joint step between collision checks along the path [rad]");
  params_.declare_bool("validate", &settings_.validate,
                       "check the path against the collision world (0: return it unchecked)");
  params_.declare_bool("via_points", &settings_.use_via_points,
                       "modulate the primitive through the phase's via points (0: ignore them)");
  params_.declare_bool("flow", &settings_.flow,
                       "a phase followed by another ends moving and the next continues its motion "
                       "(0: every phase ends at rest)");
  params_.declare_bool("mirror_swing", &settings_.mirror_swing,
                       "mirror a skill's swing when the phase swings the other way");
  AvoidanceSettings& a = settings_.avoidance;
  params_.declare_enum("avoidance", &a.method, {"volumetric", "potential", "steering", "none"},
                       "coupling: Ginesi 2019 volumetric, Park 2008 potentials, Hoffmann 2009 "
                       "steering, or none (joint-limit coupling only)");
  params_.declare_double("influence_distance", &a.influence_m, 0.05, 2.5,
                         "distance of influence d0 of the obstacles [m]");
  params_.declare_double("volumetric_gain", &a.volumetric_gain, 0.0, 1e4,
                         "A of the volumetric potential [m^3 per canonical time^2]");
  params_.declare_double("volumetric_eta", &a.volumetric_eta, 0.0, 100.0,
                         "eta of the volumetric potential [1/m]");
  params_.declare_double("static_gain", &a.static_gain, 0.0, 1e4,
                         "eta of Park's static potential [m^4 per canonical time^2]");
  params_.declare_double("dynamic_gain", &a.dynamic_gain, 0.0, 100.0,
                         "lambda of Park's dynamic potential");
  params_.declare_double("dynamic_beta", &a.dynamic_beta, 1.0, 10.0,
                         "beta of Park's dynamic potential");
  params_.declare_double("steering_gain", &a.steering_gain, 0.0, 1e4,
                         "gamma of the steering-angle term [per canonical time]");
  params_.declare_double("steering_beta", &a.steering_beta, 0.0, 100.0,
                         "beta of the steering-angle term [1/rad]");
  params_.declare_double("max_coupling", &a.max_coupling, 0.0, 1e5,
                         "clamp of the total obstacle term [m per canonical time^2]");
  params_.declare_double("sphere_size", &a.sphere_size_m, 0.05, 5.0,
                         "largest collision-sphere cell of the control points [m]");
  params_.declare_double("goal_fade", &a.goal_fade_m, 0.0, 5.0,
                         "the obstacle term fades within this tip distance of the goal [m]");
  params_.declare_bool("whole_arm", &a.whole_arm,
                       "every collision sphere of the arm (0: the bucket tip only)");
  params_.declare_double("limit_margin", &a.limit_margin_rad, 0.0, 1.0,
                         "the joint-limit coupling acts within this of a limit [rad]");
  params_.declare_double("limit_gain", &a.limit_gain, 0.0, 1e5,
                         "joint-limit coupling at the limit [rad per canonical time^2]; 0: off");
}

void DmpPlanner::setup(const Backhoe& robot, const CollisionWorld& world) {
  try {
    library(robot);
  } catch (const std::exception&) {
    return;  // solve() learns again and reports why it cannot
  }
  if (settings_.avoidance.method != "none") world.obstacle_field();
}

std::string DmpPlanner::learn_key() const {
  std::ostringstream os;
  os << std::setprecision(17) << settings_.demos_dir << "|" << settings_.space << "|"
     << settings_.num_basis << "|" << settings_.overlap << "|" << settings_.regression << "|"
     << settings_.stiffness << "|" << settings_.alpha << "|" << settings_.library << "|"
     << settings_.demo_filter_s;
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
    // Joint logs are of one machine: those of another robot ("# robot:") are not this one's.
    std::vector<Demonstration> demos = load_demonstrations(settings_.demos_dir);
    demos.erase(std::remove_if(demos.begin(), demos.end(),
                               [&](const Demonstration& d) {
                                 const auto it = d.meta.find("robot");
                                 return it != d.meta.end() && it->second != robot.name();
                               }),
                demos.end());
    library_ = learn_library(robot, demos, settings_.space, learn, settings_.library == "pooled",
                             settings_.demo_filter_s);
    library_key_ = key;
    ++times_learned_;
  }
  return library_;
}

// The problem's start and goal in the DMP's coordinates (the goal's swing unwrapped next to the
// start's).
std::pair<Eigen::Vector4d, Eigen::Vector4d> DmpPlanner::task_ends(
    const PlanningProblem& problem, const Eigen::Vector4d& goal_q) const {
  const Backhoe& robot = problem.robot;
  const std::string& space = settings_.space;
  const Eigen::Vector4d x0 = to_task_coordinates(robot, space, robot.task_pose(problem.start.q));
  Eigen::Vector4d g = to_task_coordinates(robot, space, robot.task_pose(goal_q));
  if (space == "cylindrical") g(1) = x0(1) + wrap_angle(g(1) - x0(1));
  return {x0, g};
}

std::vector<const SkillEntry*> DmpPlanner::rank_skills(const PlanningProblem& problem,
                                                       const Eigen::Vector4d& goal_q) {
  const std::vector<SkillEntry>& lib = library(problem.robot);
  const auto [x0, g] = task_ends(problem, goal_q);
  const bool cylindrical = settings_.space == "cylindrical";
  // The skills of this phase's kind (any kind when none), nearest demonstrated start and goal
  // first (theta weighted as 5 m per rad, psi 1 m per rad).
  const std::string kind = to_string(problem.kind);
  const Eigen::Vector4d w = cylindrical ? Eigen::Vector4d(1, 5, 1, 1) : Eigen::Vector4d(1, 1, 1, 1);
  std::vector<std::pair<double, const SkillEntry*>> ranked;
  for (int pass = 0; pass < 2 && ranked.empty(); ++pass) {
    for (const SkillEntry& e : lib) {
      if (pass == 0 && e.skill.kind != kind) continue;
      Eigen::Vector4d ds = x0 - e.skill.start, dg = g - e.skill.goal;
      if (cylindrical) {
        // Compare swings by their size: a mirrored swing is as good a match.
        const double demo_swing = e.skill.goal(1) - e.skill.start(1);
        ds(1) = 0.0;
        dg(1) = std::abs(g(1) - x0(1)) - std::abs(demo_swing);
      }
      ranked.emplace_back(ds.cwiseProduct(w).norm() + dg.cwiseProduct(w).norm(), &e);
    }
  }
  // The site's own demonstrations first (the scene class), then by distance.
  const auto other_site = [&](const SkillEntry* e) {
    return problem.site.empty() || e->site != problem.site;
  };
  std::stable_sort(ranked.begin(), ranked.end(), [&](const auto& a, const auto& b) {
    if (other_site(a.second) != other_site(b.second)) return !other_site(a.second);
    return a.first < b.first;
  });
  if (static_cast<int>(ranked.size()) > settings_.candidates) ranked.resize(settings_.candidates);
  std::vector<const SkillEntry*> out;
  for (const auto& r : ranked) out.push_back(r.second);
  return out;
}

DmpCandidate DmpPlanner::roll_out(const PlanningProblem& problem, const SkillEntry& entry,
                                  const Eigen::Vector4d& goal_q,
                                  const std::function<bool()>& out_of_time) const {
  const Backhoe& robot = problem.robot;
  const std::string& space = settings_.space;
  const auto [x0, g] = task_ends(problem, goal_q);
  const DmpSkill& skill = entry.skill;
  Eigen::VectorXd sign = Eigen::VectorXd::Ones(4);
  if (space == "cylindrical" && settings_.mirror_swing &&
      (g(1) - x0(1)) * (skill.goal(1) - skill.start(1)) < 0.0) {
    sign(1) = -1.0;
  }
  DmpCandidate c;
  c.entry = &entry;
  c.rollout = roll_out_skill(problem, skill, x0, g, sign, settings_, out_of_time);
  if (c.rollout.status != PlannerStatus::kExactSolution) {
    c.failure = c.rollout.message;
    return c;
  }
  c.qs = timing_grid(c.rollout.qs, settings_.path_spacing_rad);
  // A rollout that chatters against an obstacle turns back on itself again and again; each
  // reversal is a stop of the arm. Dozens are a failed rollout, not a motion.
  int reversals = 0;
  for (size_t i = 1; i + 1 < c.qs.size(); ++i) {
    if ((c.qs[i] - c.qs[i - 1]).dot(c.qs[i + 1] - c.qs[i]) < 0.0) ++reversals;
  }
  if (reversals > settings_.max_reversals) {
    c.failure = std::to_string(reversals) + " reversals of the joint path (it chatters; at most " +
                std::to_string(settings_.max_reversals) + ")";
  } else if (!problem.goal.satisfied_by(robot, c.qs.back())) {
    c.failure = "ended outside the goal tolerance at " +
                describe(settings_.max_canonical_time,
                         to_task_coordinates(robot, space, robot.task_pose(c.qs.back())));
  }
  return c;
}

PathSpeeds DmpPlanner::join_speeds(const PlanningProblem& problem,
                                   const std::vector<Eigen::Vector4d>& qs,
                                   const Eigen::Vector4d& end_qd) const {
  // A flowing phase leaves with the velocity the previous one ended with (its component along
  // the path) and may end moving, no faster than the primitive at the demonstrated tempo.
  PathSpeeds speeds;
  if (qs.size() >= 2) {
    speeds.start = std::max(0.0, problem.start_qd.dot((qs[1] - qs[0]).normalized()));
  }
  if (problem.flow_out && settings_.flow) speeds.end_max = end_qd.norm();
  return speeds;
}

TimeParameterizationSettings DmpPlanner::timing() const {
  TimeParameterizationSettings timing;
  timing.acceleration_limit_rad_s2 = settings_.acceleration_limit_rad_s2;
  timing.velocity_scale = settings_.velocity_scale;
  timing.sample_dt_s = settings_.sample_dt_s;
  return timing;
}

std::optional<Trajectory> DmpPlanner::time_path(const PlanningProblem& problem,
                                                const DmpCandidate& c, std::string* why) const {
  Trajectory path;
  try {
    path = time_optimal_parameterize(c.qs, problem.robot, timing(),
                                     join_speeds(problem, c.qs, c.rollout.end_qd));
  } catch (const std::invalid_argument& e) {
    *why += std::string("timing the path failed: ") + e.what();
    return std::nullopt;
  }
  // A path the limits let through only at a crawl somewhere (a sharp turn the coupling left
  // in it) is no generalisation of the demonstration.
  const double tau_s = c.entry->skill.tau_s;
  if (path.duration() > 10.0 * std::max(tau_s, 1.0)) {
    std::ostringstream os;
    os << std::setprecision(4) << "the timed path takes " << path.duration() << " s, over 10x its"
       << " demonstration's " << tau_s << " s (it crawls through a sharp turn)";
    *why += os.str();
    return std::nullopt;
  }
  return path;
}

// The path's chords against the world: "" when valid, else why (kTimeout sets *timed_out).
std::string DmpPlanner::check_chords(const PlanningProblem& problem,
                                     const std::vector<Eigen::Vector4d>& qs,
                                     const SolveClock& clock, bool* timed_out) const {
  for (size_t i = 0; i + 1 < qs.size(); ++i) {
    if (clock.exhausted()) {
      *timed_out = true;
      return clock.exhausted_limit() + " reached while checking the path";
    }
    if (problem.world.is_motion_valid(qs[i], qs[i + 1], settings_.check_resolution_rad,
                                      problem.allow)) {
      continue;
    }
    const CollisionResult c = problem.world.check(qs[i + 1], problem.allow);
    std::ostringstream os;
    os << std::setprecision(6) << "path collides at q=[" << qs[i + 1].transpose()
       << "] rad: " << (c.reason.empty() ? std::string("between samples") : c.reason);
    return os.str();
  }
  return "";
}

// The candidate's figures as the benchmark properties of the result.
static void record_rollout(const DmpCandidate& c, const PlanningProblem& problem,
                           PlanResult* result) {
  std::map<std::string, double>& p = result->stats.properties;
  p["limit projection error REAL"] = c.rollout.projection_error_m;
  p["limit projections INTEGER"] = c.rollout.projections;
  p["min control point distance REAL"] = c.rollout.min_distance_m;
  p["coupling clamped steps INTEGER"] = c.rollout.clamped_steps;
  p["via point miss REAL"] = c.rollout.via_miss_m;
  if (result->path.size() > 0) {
    p["join velocity jump REAL"] =
        (result->path.yds().row(0).transpose() - problem.start_qd).norm();
  }
}

std::optional<PlanResult> DmpPlanner::learned(const PlanningProblem& problem,
                                              const SolveClock& clock, double* learn_s) {
  const double t_learn = clock.elapsed_s();
  const uint64_t learned_before = times_learned_;
  try {
    if (library(problem.robot).empty()) {
      return clock.fail(
          PlannerStatus::kAbort,
          "no demonstrations of robot '" + problem.robot.name() + "' in " + settings_.demos_dir);
    }
  } catch (const std::exception& e) {
    return clock.fail(PlannerStatus::kAbort,
                      std::string("cannot learn the skill library: ") + e.what());
  }
  // Zero when the library was already learned (at setup or by an earlier phase).
  *learn_s = times_learned_ > learned_before ? clock.elapsed_s() - t_learn : 0.0;
  return std::nullopt;
}

PlanResult DmpPlanner::solve(const PlanningProblem& problem) {
  const SolveClock clock(problem);
  Eigen::Vector4d goal_q;
  if (auto bad = clock.check_problem(&goal_q)) return std::move(*bad);
  double learn_s = 0.0;
  if (auto bad = learned(problem, clock, &learn_s)) return std::move(*bad);
  const auto out_of_time = [&] { return clock.exhausted(); };

  PlanResult result;
  result.status = PlannerStatus::kNoSolution;
  std::string why;
  uint64_t steps = 0, queries = 0;
  int rollouts = 0;
  for (const SkillEntry* entry : rank_skills(problem, goal_q)) {
    DmpCandidate c;
    try {
      c = roll_out(problem, *entry, goal_q, out_of_time);
    } catch (const std::invalid_argument& e) {
      return clock.fail(PlannerStatus::kAbort, e.what());
    }
    ++rollouts;
    steps += c.rollout.steps;
    queries += c.rollout.distance_queries;
    why += (why.empty() ? "" : "; ") + std::string("skill '") + entry->skill.name + "': ";
    if (c.rollout.status == PlannerStatus::kTimeout) {
      return clock.fail(PlannerStatus::kTimeout,
                        why + c.failure + " (" + clock.exhausted_limit() + ")");
    }
    if (!c.failure.empty()) {
      why += c.failure;
      continue;
    }
    std::optional<Trajectory> path = time_path(problem, c, &why);
    if (!path) continue;
    bool timed_out = false;
    const std::string collision =
        settings_.validate ? check_chords(problem, c.qs, clock, &timed_out) : "";
    if (timed_out) return clock.fail(PlannerStatus::kTimeout, why + collision);
    if (!collision.empty()) {
      why += collision;
      // The first colliding candidate is kept for inspection.
      if (result.path.empty()) {
        result.path = std::move(*path);
        record_rollout(c, problem, &result);
      }
      continue;
    }
    result.path = std::move(*path);
    record_rollout(c, problem, &result);
    result.status = PlannerStatus::kExactSolution;
    result.message = "skill '" + entry->skill.name + "'";
    break;
  }
  result.stats.iterations = steps;
  result.stats.graph_states = static_cast<uint64_t>(library(problem.robot).size());
  result.stats.properties["rollouts INTEGER"] = rollouts;
  result.stats.properties["distance queries INTEGER"] = static_cast<double>(queries);
  result.stats.properties["skill learning time REAL"] = learn_s;
  if (result.status != PlannerStatus::kExactSolution) result.message = why;
  return clock.finish(std::move(result));
}

}  // namespace backhoe
