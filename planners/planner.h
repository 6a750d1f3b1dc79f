#pragma once
/// @file
/// The planner interface every planner implements, in OMPL's shape (a class per planner with
/// solve / clear, typed string-keyed parameters with ranges, expected failure returned as a
/// status and never thrown), with settings and results as plain value types in VAMP's manner.
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "core/collision/collision_world.h"
#include "core/constraints/constraint_set.h"
#include "core/control/trajectory.h"
#include "core/robot/backhoe.h"
#include "core/scene/scene.h"

namespace backhoe {

/// OMPL's ompl::base::PlannerStatus values in the same order (so .log files and Planner Arena
/// databases read the same), plus kNoSolution: the planner ran to completion and has no valid
/// path (for example an interpolated path that collides or leaves the workspace).
enum class PlannerStatus {
  kUnknown = 0,
  kInvalidStart,
  kInvalidGoal,
  kUnrecognizedGoalType,
  kTimeout,
  kApproximateSolution,
  kExactSolution,
  kCrash,
  kAbort,
  kNoSolution,
};
/// OMPL's wording: "Exact solution", "Invalid start", ..., plus "No solution".
const char* to_string(PlannerStatus status);
inline bool solved(PlannerStatus status) { return status == PlannerStatus::kExactSolution; }

/// A task-space goal region: the bucket tip within `position_tolerance_m` of pose.p and psi
/// within `psi_tolerance_rad` of pose.psi. `q` is the IK solution nearest the start, when any.
struct Goal {
  TaskPose pose;  ///< in the robot base frame
  double position_tolerance_m = 0.01;
  double psi_tolerance_rad = 0.01;
  std::optional<Eigen::Vector4d> q;
  bool satisfied_by(const Backhoe& robot, const Eigen::Vector4d& q_end) const;
};

/// A phase's planning budget. Three limits, each off when not positive except the wall clock;
/// a planner stops at the first it reaches (SolveClock::exhausted) and returns kTimeout.
/// - `check_limit`: collision checks (configurations through CollisionWorld::is_valid and
///   is_motion_valid) counted from the start of the solve. Load-independent and exact: the same
///   seed stops at the same check on any machine, so this is the budget that may decide results.
/// - `cpu_time_limit_s`: CPU time of the planning thread (CLOCK_THREAD_CPUTIME_ID) [s]. Nearly
///   load-independent (a busy machine takes the core away, not CPU time; cache contention still
///   moves it by some percent), for planners whose work is not collision checks.
/// - `time_limit_s`: wall clock [s]; with either budget above it is a safety net only.
struct Termination {
  double time_limit_s = 10.0;     ///< wall-clock planning budget [s]
  double cpu_time_limit_s = 0.0;  ///< thread CPU time budget [s]; <= 0: none
  uint64_t check_limit = 0;       ///< collision-check budget [configurations]; 0: none
};

/// One phase of a task, ready to plan.
struct PlanningProblem {
  PlanningProblem(const Backhoe& robot_in, const CollisionWorld& world_in, JointState start_in,
                  Goal goal_in)
      : robot(robot_in), world(world_in), start(start_in), goal(std::move(goal_in)) {}

  const Backhoe& robot;
  const CollisionWorld& world;
  JointState start;
  Goal goal;
  /// Joint velocity at the start [rad/s]. Zero unless the previous phase flowed into this one
  /// (its path ended moving, see flow_out): the path should then leave with this velocity.
  Eigen::Vector4d start_qd = Eigen::Vector4d::Zero();
  /// Another phase follows this one: a planner may end the path moving, inside the goal
  /// tolerance, and the next phase starts with its end velocity (phases that flow into each
  /// other, as an operator's do; Nemec and Ude 2012). Planners that plan rest to rest ignore it.
  bool flow_out = false;
  /// Operator via points (base frame) before the goal, for planners that use them.
  std::vector<TaskPose> via;
  ConstraintSet constraints;
  ContactAllowance allow;
  Termination limits;
  uint64_t seed = 0;
  std::string phase;  ///< phase name, for messages
  /// The scene file's name ("truck_loading.yaml"; empty when unknown): the site class, for
  /// planners whose knowledge is per site (the DMP's demonstrations).
  std::string site;
  PhaseKind kind = PhaseKind::kCarry;
  bool loaded = false;
};

struct PlannerStats {
  double planning_time_s = 0.0;
  /// CPU time of the solving thread [s]: what a load-independent comparison reads (the wall
  /// time above grows with whatever else the machine runs).
  double planning_cpu_s = 0.0;
  uint64_t collision_checks = 0;
  uint64_t graph_states = 0;
  uint64_t iterations = 0;
  /// Planner-specific per-run figures in OMPL's benchmark naming, "name TYPE" with TYPE one of
  /// REAL, INTEGER, BOOLEAN (for example "roadmap construction time REAL", "simplified solution
  /// length REAL"). The runner writes each into result.json, the .log and the database as is.
  std::map<std::string, double> properties;
};

struct PlanResult {
  PlannerStatus status = PlannerStatus::kUnknown;
  /// Time-parameterised joint-space path (swing, boom, stick, bucket [rad]) from the start;
  /// empty unless solved, except that a kNoSolution result may keep the rejected candidate
  /// (for example the colliding interpolated path) so the failure can be inspected.
  Trajectory path;
  PlannerStats stats;
  std::string message;  ///< why, when not solved
};

/// Typed, string-keyed planner parameters bound to fields of the planner's settings struct,
/// with ranges, as OMPL's ParamSet (`declareParam<double>("range", ..., "0.:1.:10000.")`).
class ParamSet {
 public:
  struct Info {
    std::string name;
    std::string type;   ///< "double", "int", "bool" or "enum"
    std::string value;  ///< current value, as text
    std::string range;  ///< "lo:hi" for numbers, "a|b|c" for enums, "0|1" for bool
    std::string description;
  };

  void declare_double(const std::string& name, double* field, double lo, double hi,
                      const std::string& description);
  void declare_int(const std::string& name, int* field, int lo, int hi,
                   const std::string& description);
  void declare_bool(const std::string& name, bool* field, const std::string& description);
  void declare_enum(const std::string& name, std::string* field, std::vector<std::string> choices,
                    const std::string& description);
  /// A typed enum setting: its text only at this boundary (`choices` pairs each value with the
  /// text that sets it, listed in that order).
  template <typename E>
  void declare_enum(const std::string& name, E* field,
                    std::vector<std::pair<E, std::string>> choices,
                    const std::string& description) {
    std::vector<std::string> texts;
    for (const auto& c : choices) texts.push_back(c.second);
    declare_choice(
        name, std::move(texts), description,
        [field, choices](size_t i) { *field = choices[i].first; },
        [field, choices] {
          for (const auto& [value, text] : choices) {
            if (value == *field) return text;
          }
          return std::string();
        });
  }

  bool has(const std::string& name) const { return params_.count(name) > 0; }
  /// Sets from text; throws std::invalid_argument naming the parameter, the value and the range.
  void set(const std::string& name, const std::string& value);
  std::string get(const std::string& name) const;
  /// All parameters, sorted by name.
  std::vector<Info> list() const;

 private:
  struct Param {
    Info info;
    std::function<void(const std::string&)> setter;
    std::function<std::string()> getter;
  };
  // An enum of `choices`: set(i) takes the index of the text given, get() the current text.
  void declare_choice(const std::string& name, std::vector<std::string> choices,
                      const std::string& description, std::function<void(size_t)> set,
                      std::function<std::string()> get);

  std::map<std::string, Param> params_;
};

/// The time parameterisation's settings of a planner that times a geometric path
/// (acceleration_limit [rad/s^2], velocity_scale, sample_dt [s]), declared alike everywhere.
void declare_timing_params(ParamSet* params, double* acceleration_limit_rad_s2,
                           double* velocity_scale, double* sample_dt_s);

/// The "via_points" setting of a planner that plans via points as legs (Planner::ViaPoints):
/// true plans through them (kLegs), false straight to the goal (kIgnored).
void declare_via_points_param(ParamSet* params, bool* via_points);

class Planner {
 public:
  Planner() = default;
  /// Not copyable: params() binds each setting to a field of this planner, so a copy's ParamSet
  /// would set the original's settings.
  Planner(const Planner&) = delete;
  Planner& operator=(const Planner&) = delete;
  virtual ~Planner() = default;
  virtual std::string name() const = 0;
  /// How a phase's operator via points (PlanningProblem::via) are met; see solve_phase().
  enum class ViaPoints {
    kNative,   ///< solve() follows problem.via itself (the DMP's modulation, interpolation)
    kLegs,     ///< solve_phase() plans start -> via 1 -> ... -> goal, one solve() per leg
    kIgnored,  ///< straight to the goal (an ablation: the dig then never enters the soil)
  };
  /// kLegs unless a planner says otherwise: a planner written without via points still digs
  /// through them, as a practitioner plans a dig with a sampling planner (a goal per way-point,
  /// the legs joined, as MoveIt's sequence of motion requests).
  virtual ViaPoints via_points() const { return ViaPoints::kLegs; }
  /// Plans one phase. Expected failures (bad start, unreachable goal, timeout) are statuses;
  /// only broken internal invariants throw.
  virtual PlanResult solve(const PlanningProblem& problem) = 0;
  /// Forgets what earlier solves built (roadmaps, caches); solve after clear behaves as new.
  virtual void clear() {}
  /// Prepares what does not depend on the phase, once per robot and world, before the first
  /// solve (as OMPL's Planner::setup, which OMPL's Benchmark calls outside the timed solve):
  /// a model learned offline (the DMP's skills from demonstrations) or a representation of the
  /// world every query reads (the world's obstacle_field()), in the way the collision worlds
  /// build their BVHs and distance fields before any planner's clock starts. The trial runner
  /// times it as the trial's setup time, reported beside the planning times and never in them.
  /// solve() without setup() does the same work inside its own clock. Throws nothing: what
  /// fails here fails again in solve(), which reports it. The default does nothing.
  virtual void setup(const Backhoe& robot, const CollisionWorld& world) {
    (void)robot;
    (void)world;
  }
  ParamSet& params() { return params_; }
  const ParamSet& params() const { return params_; }

 protected:
  ParamSet params_;
};

/// A problem inside `problem` (a leg, a repair): its robot, world, constraints, allowance, phase
/// name, site, kind and load, from `start` at rest to `goal` within `limits`, drawing on `seed`.
PlanningProblem sub_problem(const PlanningProblem& problem, const Eigen::Vector4d& start, Goal goal,
                            const Termination& limits, uint64_t seed);

/// Plans a phase as the runner does: planner.solve(problem), except for a planner whose
/// via_points() is kLegs and a problem with via points, which is solved one leg at a time
/// (start to via 1, via 1 to via 2, ..., the last via to the goal). Each leg is a problem of its
/// own: the goal's tolerances, the phase's constraints and allowance, what is left of the budget
/// (SolveClock::remaining), the seed derived per leg, at rest between legs; a leg whose start
/// already reaches its via point is skipped. The legs' paths are joined (at rest at each via
/// point, as rest-to-rest timed paths), their statistics summed (lengths, times and counts;
/// clearances are the least; booleans hold when every leg's does) and "via legs INTEGER" counts
/// the legs planned. A leg that fails ends the solve with its status, its message prefixed by the
/// leg ("leg 2 of 4 (to via point 2): ..."); an unreachable via point is then kInvalidGoal.
PlanResult solve_phase(Planner& planner, const PlanningProblem& problem);

/// Checks shared by every planner: a finite, valid start and a reachable, valid goal. Returns a
/// failed PlanResult (kInvalidStart / kInvalidGoal with the reason) or nullopt when fine; on
/// success fills `goal_q` with the goal's IK solution nearest the start.
std::optional<PlanResult> check_start_and_goal(const PlanningProblem& problem,
                                               Eigen::Vector4d* goal_q);

/// The bookkeeping every solve shares: the wall-clock time and the collision checks since it
/// was made, written into a result's stats by finish().
class SolveClock {
 public:
  explicit SolveClock(const PlanningProblem& problem);
  /// Wall-clock time since the clock was made [s].
  double elapsed_s() const;
  /// CPU time of the calling thread since the clock was made [s] (the solve's thread).
  double cpu_elapsed_s() const;
  /// Collision checks made since the clock was made.
  uint64_t checks() const;
  /// True once any limit of problem.limits is reached: the wall clock, the thread's CPU time or
  /// the collision checks. Cheap enough for every planner iteration: the CPU clock is read only
  /// once the wall clock has passed the CPU limit (a thread's CPU time never exceeds it).
  bool exhausted() const;
  /// Which limit exhausted() reached, for messages ("the check limit of 20000 checks"); the
  /// wall clock's when none is reached yet.
  std::string exhausted_limit() const;
  /// What is left of problem.limits for a sub-problem (each limit minus what was used; a limit
  /// that is off stays off; a used-up one is a tiny positive remainder, so exhausted at once).
  Termination remaining() const;
  /// `result` with stats.planning_time_s, planning_cpu_s and collision_checks filled in.
  PlanResult finish(PlanResult result) const;
  /// A finished failure with the given status and reason.
  PlanResult fail(PlannerStatus status, std::string message) const;
  /// The shared checks of a problem, as finished results: kTimeout for a time limit that is not
  /// positive, then check_start_and_goal. nullopt, with goal_q set, when the problem is fine.
  std::optional<PlanResult> check_problem(Eigen::Vector4d* goal_q) const;

 private:
  const PlanningProblem& problem_;
  std::chrono::steady_clock::time_point begin_;
  double cpu_begin_s_ = 0.0;
  uint64_t checks_before_ = 0;
};

}  // namespace backhoe
