#include "planners/planner.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include <time.h>

#include "core/scene/seed.h"

namespace backhoe {
namespace {

std::string format_double(double v) {
  std::ostringstream os;
  os << std::setprecision(12) << v;
  return os.str();
}

[[noreturn]] void bad_value(const std::string& name, const std::string& value,
                            const std::string& expected) {
  throw std::invalid_argument("parameter '" + name + "': got '" + value + "', expected " +
                              expected);
}

double parse_double(const std::string& name, const std::string& text, const std::string& range) {
  size_t used = 0;
  double v = 0.0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    bad_value(name, text, "a number in " + range);
  }
  if (used != text.size() || !std::isfinite(v)) bad_value(name, text, "a number in " + range);
  return v;
}

}  // namespace

const char* to_string(PlannerStatus status) {
  switch (status) {
    case PlannerStatus::kUnknown:
      return "Unknown status";
    case PlannerStatus::kInvalidStart:
      return "Invalid start";
    case PlannerStatus::kInvalidGoal:
      return "Invalid goal";
    case PlannerStatus::kUnrecognizedGoalType:
      return "Unrecognized goal type";
    case PlannerStatus::kTimeout:
      return "Timeout";
    case PlannerStatus::kApproximateSolution:
      return "Approximate solution";
    case PlannerStatus::kExactSolution:
      return "Exact solution";
    case PlannerStatus::kCrash:
      return "Crash";
    case PlannerStatus::kAbort:
      return "Abort";
    case PlannerStatus::kNoSolution:
      return "No solution";
  }
  return "Unknown status";
}

bool Goal::satisfied_by(const Backhoe& robot, const Eigen::Vector4d& q_end) const {
  const TaskPose reached = robot.task_pose(q_end);
  return (reached.p - pose.p).norm() <= position_tolerance_m &&
         std::abs(wrap_angle(reached.psi - pose.psi)) <= psi_tolerance_rad;
}

void ParamSet::declare_double(const std::string& name, double* field, double lo, double hi,
                              const std::string& description) {
  const std::string range = format_double(lo) + ":" + format_double(hi);
  Param p;
  p.info = {name, "double", "", range, description};
  p.setter = [=](const std::string& text) {
    const double v = parse_double(name, text, range);
    if (v < lo || v > hi) bad_value(name, text, "a number in " + range);
    *field = v;
  };
  p.getter = [=] { return format_double(*field); };
  params_[name] = std::move(p);
}

void ParamSet::declare_int(const std::string& name, int* field, int lo, int hi,
                           const std::string& description) {
  const std::string range = std::to_string(lo) + ":" + std::to_string(hi);
  Param p;
  p.info = {name, "int", "", range, description};
  p.setter = [=](const std::string& text) {
    size_t used = 0;
    long v = 0;
    try {
      v = std::stol(text, &used);
    } catch (const std::exception&) {
      bad_value(name, text, "an integer in " + range);
    }
    if (used != text.size() || v < lo || v > hi) bad_value(name, text, "an integer in " + range);
    *field = static_cast<int>(v);
  };
  p.getter = [=] { return std::to_string(*field); };
  params_[name] = std::move(p);
}

void ParamSet::declare_bool(const std::string& name, bool* field, const std::string& description) {
  Param p;
  p.info = {name, "bool", "", "0|1", description};
  p.setter = [=](const std::string& text) {
    if (text == "1" || text == "true") {
      *field = true;
    } else if (text == "0" || text == "false") {
      *field = false;
    } else {
      bad_value(name, text, "0, 1, true or false");
    }
  };
  p.getter = [=] { return std::string(*field ? "1" : "0"); };
  params_[name] = std::move(p);
}

void ParamSet::declare_enum(const std::string& name, std::string* field,
                            std::vector<std::string> choices, const std::string& description) {
  declare_choice(
      name, choices, description, [field, choices](size_t i) { *field = choices[i]; },
      [field] { return *field; });
}

void ParamSet::declare_choice(const std::string& name, std::vector<std::string> choices,
                              const std::string& description, std::function<void(size_t)> set,
                              std::function<std::string()> get) {
  std::string range;
  for (const auto& c : choices) range += (range.empty() ? "" : "|") + c;
  Param p;
  p.info = {name, "enum", "", range, description};
  p.setter = [=](const std::string& text) {
    const auto it = std::find(choices.begin(), choices.end(), text);
    if (it == choices.end()) bad_value(name, text, "one of " + range);
    set(static_cast<size_t>(it - choices.begin()));
  };
  p.getter = std::move(get);
  params_[name] = std::move(p);
}

void declare_timing_params(ParamSet* params, double* acceleration_limit_rad_s2,
                           double* velocity_scale, double* sample_dt_s) {
  params->declare_double(
      "acceleration_limit", acceleration_limit_rad_s2, 0.01, 100.0,
      "cap on the URDF joint acceleration limits of the time parameterisation [rad/s^2]");
  params->declare_double("velocity_scale", velocity_scale, 0.01, 1.0,
                         "fraction of the URDF joint velocity limits used for timing");
  params->declare_double("sample_dt", sample_dt_s, 1e-3, 1.0,
                         "output trajectory sample period [s]");
}

void declare_via_points_param(ParamSet* params, bool* via_points) {
  params->declare_bool("via_points", via_points,
                       "plan through the phase's operator via points, one solve per leg (the dig "
                       "enters the soil where the operator's stroke does); false: straight to the "
                       "goal");
}

void ParamSet::set(const std::string& name, const std::string& value) {
  const auto it = params_.find(name);
  if (it == params_.end()) {
    std::string known;
    for (const auto& [key, param] : params_) known += (known.empty() ? "" : ", ") + key;
    throw std::invalid_argument("unknown parameter '" + name +
                                "' (known: " + (known.empty() ? "none" : known) + ")");
  }
  it->second.setter(value);
}

std::string ParamSet::get(const std::string& name) const {
  const auto it = params_.find(name);
  if (it == params_.end()) throw std::invalid_argument("unknown parameter '" + name + "'");
  return it->second.getter();
}

std::vector<ParamSet::Info> ParamSet::list() const {
  std::vector<Info> out;
  for (const auto& [name, param] : params_) {
    Info info = param.info;
    info.value = param.getter();
    out.push_back(std::move(info));
  }
  return out;
}

std::optional<PlanResult> check_start_and_goal(const PlanningProblem& problem,
                                               Eigen::Vector4d* goal_q) {
  const auto fail = [](PlannerStatus status, std::string message) {
    PlanResult r;
    r.status = status;
    r.message = std::move(message);
    return std::optional<PlanResult>(std::move(r));
  };
  const Eigen::Vector4d& q0 = problem.start.q;
  const CollisionResult start = problem.world.check(q0, problem.allow);
  if (!start.valid) return fail(PlannerStatus::kInvalidStart, "start: " + start.reason);
  Eigen::Vector4d q1;
  if (problem.goal.q) {
    q1 = *problem.goal.q;
    if (!problem.goal.satisfied_by(problem.robot, q1)) {
      return fail(PlannerStatus::kInvalidGoal,
                  "goal: the given goal configuration does not reach the goal pose");
    }
  } else {
    const IkResult ik = problem.robot.inverse_kinematics(problem.goal.pose, q0);
    if (!ik.ok()) return fail(PlannerStatus::kInvalidGoal, "goal: " + ik.message);
    q1 = ik.q;
  }
  const CollisionResult goal = problem.world.check(q1, problem.allow);
  if (!goal.valid) return fail(PlannerStatus::kInvalidGoal, "goal configuration: " + goal.reason);
  *goal_q = q1;
  return std::nullopt;
}

namespace {

// A leg's figure folded into the phase's: booleans hold when every leg's does, a clearance is
// the least, a fraction or smoothness the mean over the legs, anything else (lengths, times,
// counts) the sum.
void fold_property(const std::string& name, double value, int legs_before,
                   std::map<std::string, double>* into) {
  const auto it = into->find(name);
  if (it == into->end()) {
    (*into)[name] = value;
    return;
  }
  const auto ends_with = [&](const std::string& tail) {
    return name.size() >= tail.size() &&
           name.compare(name.size() - tail.size(), tail.size(), tail) == 0;
  };
  if (ends_with(" BOOLEAN")) {
    it->second = std::min(it->second, value);
  } else if (name.find("clearance") != std::string::npos) {
    it->second = std::min(it->second, value);
  } else if (name.find("fraction") != std::string::npos ||
             name.find("smoothness") != std::string::npos) {
    it->second += (value - it->second) / (legs_before + 1);
  } else {
    it->second += value;
  }
}

// Leg k of n (k < n - 1 ends at via point k, the last at the phase's goal) as a problem of its
// own, from `start` with `start_qd`.
PlanningProblem leg_problem(const PlanningProblem& problem, size_t k, const Eigen::Vector4d& start,
                            const Eigen::Vector4d& start_qd, const Termination& limits) {
  const size_t n = problem.via.size() + 1;
  Goal goal = problem.goal;
  if (k + 1 < n) {
    goal.pose = problem.via[k];
    goal.q.reset();
  }
  PlanningProblem leg = sub_problem(problem, start, goal, limits,
                                    derive_seed(problem.seed, "via leg/" + std::to_string(k)));
  leg.start_qd = start_qd;
  leg.flow_out = k + 1 == n && problem.flow_out;
  leg.phase += " (leg " + std::to_string(k + 1) + " of " + std::to_string(n) + ")";
  return leg;
}

}  // namespace

PlanningProblem sub_problem(const PlanningProblem& problem, const Eigen::Vector4d& start, Goal goal,
                            const Termination& limits, uint64_t seed) {
  PlanningProblem sub(problem.robot, problem.world, JointState{start}, std::move(goal));
  sub.constraints = problem.constraints;
  sub.allow = problem.allow;
  sub.limits = limits;
  sub.seed = seed;
  sub.phase = problem.phase;
  sub.site = problem.site;
  sub.kind = problem.kind;
  sub.loaded = problem.loaded;
  return sub;
}

PlanResult solve_phase(Planner& planner, const PlanningProblem& problem) {
  if (problem.via.empty() || planner.via_points() != Planner::ViaPoints::kLegs) {
    return planner.solve(problem);
  }
  const SolveClock clock(problem);
  const size_t n = problem.via.size() + 1;
  PlanResult out;
  out.status = PlannerStatus::kExactSolution;
  Eigen::Vector4d q = problem.start.q;
  Eigen::Vector4d qd = problem.start_qd;
  int legs = 0;
  for (size_t k = 0; k < n; ++k) {
    const PlanningProblem leg = leg_problem(problem, k, q, qd, clock.remaining());
    if (k + 1 < n && leg.goal.satisfied_by(problem.robot, q)) continue;
    const PlanResult r = planner.solve(leg);
    out.stats.graph_states += r.stats.graph_states;
    out.stats.iterations += r.stats.iterations;
    for (const auto& [name, value] : r.stats.properties) {
      fold_property(name, value, legs, &out.stats.properties);
    }
    ++legs;
    const std::string which = "leg " + std::to_string(k + 1);
    if (!solved(r.status)) {
      const std::string where =
          k + 1 < n ? " (to via point " + std::to_string(k + 1) + ")" : " (to the goal)";
      out.status = r.status;
      out.message = which + " of " + std::to_string(n) + where + ": " + r.message;
      out.path = Trajectory();  // a failed solve returns no path
      break;
    }
    out.path.append(r.path);
    const Eigen::Index last = r.path.size() - 1;
    q = r.path.ys().row(last).transpose();
    qd = r.path.yds().row(last).transpose();
    out.message += (out.message.empty() ? "" : "; ") + which + ": " + r.message;
  }
  out.stats.properties["via legs INTEGER"] = legs;
  return clock.finish(std::move(out));
}

namespace {

double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace

SolveClock::SolveClock(const PlanningProblem& problem)
    : problem_(problem),
      begin_(std::chrono::steady_clock::now()),
      cpu_begin_s_(thread_cpu_s()),
      checks_before_(problem.world.check_count()) {}

double SolveClock::elapsed_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - begin_).count();
}

double SolveClock::cpu_elapsed_s() const { return thread_cpu_s() - cpu_begin_s_; }

uint64_t SolveClock::checks() const { return problem_.world.check_count() - checks_before_; }

bool SolveClock::exhausted() const {
  const Termination& l = problem_.limits;
  if (l.check_limit > 0 && checks() >= l.check_limit) return true;
  const double wall = elapsed_s();
  if (wall >= l.time_limit_s) return true;
  return l.cpu_time_limit_s > 0.0 && wall >= l.cpu_time_limit_s &&
         cpu_elapsed_s() >= l.cpu_time_limit_s;
}

std::string SolveClock::exhausted_limit() const {
  const Termination& l = problem_.limits;
  if (l.check_limit > 0 && checks() >= l.check_limit) {
    return "the check limit of " + std::to_string(l.check_limit) + " collision checks";
  }
  if (l.cpu_time_limit_s > 0.0 && cpu_elapsed_s() >= l.cpu_time_limit_s) {
    return "the CPU time limit of " + format_double(l.cpu_time_limit_s) + " s";
  }
  return "the time limit of " + format_double(l.time_limit_s) + " s";
}

Termination SolveClock::remaining() const {
  // A used-up limit stays positive (0 would mean "none" for the budgets, and "no time" is a
  // kTimeout before planning for the wall clock), so the sub-problem is exhausted at once.
  constexpr double kTiny = 1e-9;
  const Termination& l = problem_.limits;
  Termination r;
  r.time_limit_s = std::max(kTiny, l.time_limit_s - elapsed_s());
  if (l.cpu_time_limit_s > 0.0) {
    r.cpu_time_limit_s = std::max(kTiny, l.cpu_time_limit_s - cpu_elapsed_s());
  }
  if (l.check_limit > 0) {
    const uint64_t used = checks();
    r.check_limit = used >= l.check_limit ? 1 : l.check_limit - used;
  }
  return r;
}

PlanResult SolveClock::finish(PlanResult result) const {
  result.stats.planning_time_s = elapsed_s();
  result.stats.planning_cpu_s = cpu_elapsed_s();
  result.stats.collision_checks = problem_.world.check_count() - checks_before_;
  return result;
}

PlanResult SolveClock::fail(PlannerStatus status, std::string message) const {
  PlanResult r;
  r.status = status;
  r.message = std::move(message);
  return finish(std::move(r));
}

std::optional<PlanResult> SolveClock::check_problem(Eigen::Vector4d* goal_q) const {
  if (!(problem_.limits.time_limit_s > 0.0)) {
    return fail(
        PlannerStatus::kTimeout,
        "time limit " + format_double(problem_.limits.time_limit_s) + " s leaves no time to plan");
  }
  if (auto bad = check_start_and_goal(problem_, goal_q)) return finish(std::move(*bad));
  return std::nullopt;
}

}  // namespace backhoe
