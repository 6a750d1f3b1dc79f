#include "planners/dgmp/dgmp_planner.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include "core/control/time_parameterization.h"
#include "core/scene/seed.h"

namespace backhoe {
namespace {

std::string fmt(double v) {
  std::ostringstream os;
  os << std::setprecision(4) << v;
  return os.str();
}

}  // namespace

DgmpPlanner::DgmpPlanner(bool constrained, DmpSettings prior)
    : constrained_(constrained),
      prior_("dmp", std::move(prior)),
      repair_("rrtconnect", constrained) {
  params_.declare_enum("prior_avoidance", &settings_.prior_avoidance,
                       {"none", "volumetric", "potential", "steering"},
                       "coupling of the DMP prior's rollout (the dmp planner's avoidance)");
  params_.declare_double("guide_sigma", &settings_.guide_sigma_rad, 0.001, 3.0,
                         "standard deviation of the repair's guided samples around the prior "
                         "[rad per joint]");
  params_.declare_double("guide_fraction", &settings_.guide_fraction, 0.0, 1.0,
                         "share of the repair's samples drawn near the prior (0: uniform)");
  params_.declare_double("repair_margin", &settings_.repair_margin_rad, 0.0, 2.0,
                         "joint path kept clear before and after a blocked stretch [rad]");
  params_.declare_double("check_resolution", &settings_.check_resolution_rad, 1e-4, 0.5,
                         "largest joint step between collision checks on the prior [rad]");
}

namespace {

// Whether q may be on the path: valid in the world and, for a banded (constrained, loaded)
// phase, psi inside the bucket-angle band.
bool admissible(const PlanningProblem& problem, bool banded, const Eigen::Vector4d& q) {
  if (banded && problem.constraints.bucket_angle &&
      problem.constraints.bucket_angle->violation(problem.robot.task_pose(q).psi) > 0.0) {
    return false;
  }
  return problem.world.is_valid(q, problem.allow);
}

// The blocked stretches of the prior path qs, grown by `margin` samples on both sides and merged
// where they meet; a stretch reaching a blocked end of the path ends at goal_q.
std::vector<DgmpPlanner::Stretch> blocked_stretches(const PlanningProblem& problem, bool banded,
                                                    const std::vector<Eigen::Vector4d>& qs,
                                                    const Eigen::Vector4d& goal_q,
                                                    double resolution, size_t margin) {
  std::vector<bool> ok(qs.size() - 1);
  for (size_t i = 0; i + 1 < qs.size(); ++i) {
    ok[i] = problem.world.is_motion_valid(qs[i], qs[i + 1], resolution, problem.allow) &&
            admissible(problem, banded, qs[i + 1]);
  }
  std::vector<DgmpPlanner::Stretch> out;
  for (size_t i = 0; i < ok.size(); ++i) {
    if (ok[i]) continue;
    size_t last = i;
    while (last + 1 < ok.size() && !ok[last + 1]) ++last;
    DgmpPlanner::Stretch s;
    s.a = i > margin ? i - margin : 0;
    s.b = std::min(qs.size() - 1, last + 1 + margin);
    // The end of the stretch must itself be admissible: move it on past blocked samples.
    while (s.b + 1 < qs.size() && !admissible(problem, banded, qs[s.b])) ++s.b;
    s.target = qs[s.b];
    if (s.b + 1 == qs.size()) s.target = goal_q;
    if (!out.empty() && s.a <= out.back().b) {
      out.back().b = s.b;
      out.back().target = s.target;
    } else {
      out.push_back(s);
    }
    i = std::max(i, s.b > 0 ? s.b - 1 : 0);
  }
  return out;
}

// The joint path of a timed trajectory's samples (duplicates are skipped by the timing).
std::vector<Eigen::Vector4d> samples_of(const Trajectory& path) {
  std::vector<Eigen::Vector4d> out;
  for (int i = 0; i < path.size(); ++i) out.push_back(path.ys().row(i).transpose());
  return out;
}

}  // namespace

// The first candidate the DMP's task planner rolls out to the goal (prior->best; none when no
// rollout reaches it), the last rollout (the guide without a feasible prior), and why the others
// failed. A finished failure for a bad library or the time limit.
std::optional<PlanResult> DgmpPlanner::find_prior(const PlanningProblem& problem,
                                                  const Eigen::Vector4d& goal_q,
                                                  const SolveClock& clock, Prior* prior) {
  const auto out_of_time = [&] { return clock.exhausted(); };
  std::vector<const SkillEntry*> ranked;
  try {
    if (prior_.library(problem.robot).empty()) {
      return clock.fail(PlannerStatus::kAbort, "no demonstrations of robot '" +
                                                   problem.robot.name() + "' in " +
                                                   prior_.settings().demos_dir);
    }
    ranked = prior_.rank_skills(problem, goal_q);
  } catch (const std::exception& e) {
    return clock.fail(PlannerStatus::kAbort,
                      std::string("cannot learn the skill library: ") + e.what());
  }
  for (const SkillEntry* entry : ranked) {
    DmpCandidate c;
    try {
      c = prior_.roll_out(problem, *entry, goal_q, out_of_time);
    } catch (const std::invalid_argument& e) {
      return clock.fail(PlannerStatus::kAbort, e.what());
    }
    if (c.rollout.status == PlannerStatus::kTimeout) {
      return clock.fail(PlannerStatus::kTimeout,
                        "prior: " + c.failure + " (" + clock.exhausted_limit() + ")");
    }
    if (!c.rollout.qs.empty()) prior->guide = c.rollout.qs;
    if (c.failure.empty()) {
      prior->best = std::move(c);
      return std::nullopt;
    }
    prior->why += (prior->why.empty() ? "" : "; ") + std::string("skill '") + entry->skill.name +
                  "': " + c.failure;
  }
  return std::nullopt;
}

namespace {

// The repair of one stretch: from `from` to the configuration `to`, within what is `remaining` of
// the phase's budget, with the phase's world, contacts, constraints and load.
PlanningProblem repair_problem(const PlanningProblem& problem, const Eigen::Vector4d& from,
                               const Eigen::Vector4d& to, const Termination& remaining, size_t k) {
  Goal goal;
  goal.pose = problem.robot.task_pose(to);
  goal.q = to;
  goal.position_tolerance_m = 1e-4;
  goal.psi_tolerance_rad = 1e-4;
  return sub_problem(problem, from, goal, remaining,
                     derive_seed(problem.seed, "dgmp/repair/" + std::to_string(k)));
}

}  // namespace

std::optional<PlanResult> DgmpPlanner::repair(const PlanningProblem& problem,
                                              const std::vector<Eigen::Vector4d>& qs,
                                              const std::vector<Stretch>& stretches,
                                              const std::vector<Eigen::Vector4d>& guide,
                                              const std::string& why, const SolveClock& clock,
                                              Repaired* out) {
  out->path = {qs.front()};
  size_t next = 1;  // first prior sample not yet in the path
  for (size_t k = 0; k < stretches.size(); ++k) {
    const Stretch& s = stretches[k];
    out->path.insert(out->path.end(), qs.begin() + static_cast<long>(next),
                     qs.begin() + static_cast<long>(s.a) + 1);
    if (clock.exhausted()) {
      return clock.fail(
          PlannerStatus::kTimeout,
          clock.exhausted_limit() + " reached before repair " + std::to_string(k + 1));
    }
    const Termination remaining = clock.remaining();
    // Samples near the prior's own points of the stretch (the whole last rollout without one).
    SamplingGuide g;
    if (guide.empty()) {
      g.points.assign(qs.begin() + static_cast<long>(s.a), qs.begin() + static_cast<long>(s.b) + 1);
    } else {
      g.points = guide;
    }
    g.sigma_rad = settings_.guide_sigma_rad;
    g.fraction = settings_.guide_fraction;
    repair_.set_sampling_guide(std::move(g));
    repair_.clear();
    const PlanResult r =
        repair_.solve(repair_problem(problem, out->path.back(), s.target, remaining, k));
    out->collision_checks += r.stats.collision_checks;
    out->graph_states += r.stats.graph_states;
    if (!solved(r.status)) {
      const std::string where = "repair " + std::to_string(k + 1) + " of " +
                                std::to_string(stretches.size()) + " (prior samples " +
                                std::to_string(s.a) + " to " + std::to_string(s.b) + ")";
      return clock.fail(r.status == PlannerStatus::kTimeout ? PlannerStatus::kTimeout
                                                            : PlannerStatus::kNoSolution,
                        (why.empty() ? "" : why + "; ") + where + ": " + r.message);
    }
    const std::vector<Eigen::Vector4d> repaired = samples_of(r.path);
    out->path.insert(out->path.end(), repaired.begin() + 1, repaired.end());
    for (size_t i = s.a; i < s.b; ++i) out->replaced_rad += (qs[i + 1] - qs[i]).norm();
    next = s.b + 1;
    if (s.b + 1 == qs.size()) out->path.back() = s.target;
  }
  if (next < qs.size())
    out->path.insert(out->path.end(), qs.begin() + static_cast<long>(next), qs.end());
  return std::nullopt;
}

void DgmpPlanner::setup(const Backhoe& robot, const CollisionWorld& world) {
  prior_.params().set("avoidance", settings_.prior_avoidance);
  prior_.setup(robot, world);
}

PlanResult DgmpPlanner::solve(const PlanningProblem& problem) {
  const SolveClock clock(problem);
  Eigen::Vector4d goal_q;
  if (auto bad = clock.check_problem(&goal_q)) return std::move(*bad);
  prior_.params().set("avoidance", settings_.prior_avoidance);
  const bool banded = constrained_ && problem.loaded && problem.constraints.bucket_angle;
  Prior prior;
  if (auto bad = find_prior(problem, goal_q, clock, &prior)) return std::move(*bad);
  const bool feasible = prior.best.entry != nullptr;

  // Without a feasible prior the whole phase is one stretch, guided by the last rollout.
  const std::vector<Eigen::Vector4d> qs =
      feasible ? prior.best.qs : std::vector<Eigen::Vector4d>{problem.start.q, goal_q};
  const size_t margin = static_cast<size_t>(
      std::ceil(settings_.repair_margin_rad / prior_.settings().path_spacing_rad));
  const std::vector<Stretch> stretches =
      feasible
          ? blocked_stretches(problem, banded, qs, goal_q, settings_.check_resolution_rad, margin)
          : std::vector<Stretch>{{0, 1, goal_q}};
  Repaired repaired;
  if (auto bad =
          repair(problem, qs, stretches, feasible ? std::vector<Eigen::Vector4d>{} : prior.guide,
                 prior.why, clock, &repaired)) {
    return std::move(*bad);
  }
  const std::vector<Eigen::Vector4d>& path = repaired.path;

  // The stitched path, checked as a whole and timed as the DMP's is.
  for (size_t i = 0; i + 1 < path.size(); ++i) {
    if (!problem.world.is_motion_valid(path[i], path[i + 1], settings_.check_resolution_rad,
                                       problem.allow) ||
        !admissible(problem, banded, path[i + 1])) {
      return clock.fail(PlannerStatus::kNoSolution,
                        "the stitched path fails the check between samples " + std::to_string(i) +
                            " and " + std::to_string(i + 1));
    }
  }
  if (!problem.goal.satisfied_by(problem.robot, path.back())) {
    return clock.fail(PlannerStatus::kNoSolution, "the stitched path ends outside the goal");
  }
  const bool ends_on_prior = stretches.empty() || stretches.back().b + 1 < qs.size();
  PlanResult result;
  try {
    result.path = time_optimal_parameterize(
        path, problem.robot, prior_.timing(),
        prior_.join_speeds(problem, path,
                           ends_on_prior ? prior.best.rollout.end_qd : Eigen::Vector4d::Zero()));
  } catch (const std::invalid_argument& e) {
    return clock.fail(PlannerStatus::kNoSolution,
                      std::string("timing the path failed: ") + e.what());
  }
  double prior_rad = 0.0;
  for (size_t i = 0; i + 1 < qs.size(); ++i) prior_rad += (qs[i + 1] - qs[i]).norm();
  const double replaced = prior_rad > 0 ? repaired.replaced_rad / prior_rad : 1.0;
  result.status = PlannerStatus::kExactSolution;
  result.message = (feasible ? "prior skill '" + prior.best.entry->skill.name + "'"
                             : "no feasible prior (" + prior.why + "); planned guided") +
                   ", " + std::to_string(stretches.size()) + " repaired stretch(es), " +
                   fmt(replaced) + " of the prior replaced";
  result.stats.graph_states = repaired.graph_states;
  result.stats.iterations = prior.best.rollout.steps;
  auto& p = result.stats.properties;
  p["repaired stretches INTEGER"] = static_cast<double>(stretches.size());
  p["prior replaced fraction REAL"] = replaced;
  p["prior feasible BOOLEAN"] = feasible ? 1.0 : 0.0;
  p["repair collision checks INTEGER"] = static_cast<double>(repaired.collision_checks);
  p["join velocity jump REAL"] = (result.path.yds().row(0).transpose() - problem.start_qd).norm();
  return clock.finish(std::move(result));
}

}  // namespace backhoe
