#include "planners/ompl/ompl_planner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <iomanip>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>

#include <ompl/base/ConstrainedSpaceInformation.h>
#include <ompl/base/Constraint.h>
#include <ompl/base/MotionValidator.h>
#include <ompl/base/PlannerData.h>
#include <ompl/base/goals/GoalSampleableRegion.h>
#include <ompl/base/objectives/PathLengthOptimizationObjective.h>
#include <ompl/base/spaces/RealVectorStateProjections.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/base/spaces/constraint/ProjectedStateSpace.h>
#include <ompl/datastructures/NearestNeighborsSqrtApprox.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/planners/informedtrees/BITstar.h>
#include <ompl/geometric/planners/kpiece/KPIECE1.h>
#include <ompl/geometric/planners/prm/LazyPRM.h>
#include <ompl/geometric/planners/prm/PRM.h>
#include <ompl/geometric/planners/rrt/RRT.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/util/Console.h>

#include "core/control/time_parameterization.h"
#include "core/scene/seed.h"

namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace backhoe {
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kTwoPi = 2.0 * M_PI;

std::uint_fast32_t seed32(uint64_t seed, const std::string& purpose) {
  const uint64_t s = derive_seed(seed, purpose);
  return static_cast<std::uint_fast32_t>((s ^ (s >> 32)) & 0xffffffffu) | 1u;
}

// ---- Coordinates -------------------------------------------------------------------------------
// kJoint: y = q. kPsi: y = (swing, boom, stick, psi) with the bucket derived (linear, invertible
// because the bucket's psi coefficient is +-1). kProjected: y = q on the manifold psi = target.
struct Chart {
  enum class Mode { kJoint, kPsi, kProjected };
  Mode mode = Mode::kJoint;
  Eigen::Vector4d c = Eigen::Vector4d::Zero();
  double offset = 0.0;

  Eigen::Vector4d to_q(const Eigen::Vector4d& y) const {
    if (mode != Mode::kPsi) return y;
    Eigen::Vector4d q = y;
    q(3) = (y(3) - offset - c(0) * y(0) - c(1) * y(1) - c(2) * y(2)) / c(3);
    return q;
  }
  Eigen::Vector4d to_y(const Eigen::Vector4d& q) const {
    if (mode != Mode::kPsi) return q;
    Eigen::Vector4d y = q;
    y(3) = offset + c.dot(q);
    return y;
  }
};

Eigen::Vector4d read_state(const Chart& chart, const ob::State* s) {
  Eigen::Vector4d y;
  if (chart.mode == Chart::Mode::kProjected) {
    const auto& v = *s->as<ob::ConstrainedStateSpace::StateType>();
    for (int i = 0; i < 4; ++i) y(i) = v[i];
  } else {
    const double* v = s->as<ob::RealVectorStateSpace::StateType>()->values;
    for (int i = 0; i < 4; ++i) y(i) = v[i];
  }
  return y;
}

void write_state(const Chart& chart, const Eigen::Vector4d& y, ob::State* s) {
  if (chart.mode == Chart::Mode::kProjected) {
    auto& v = *s->as<ob::ConstrainedStateSpace::StateType>();
    for (int i = 0; i < 4; ++i) v[i] = y(i);
  } else {
    double* v = s->as<ob::RealVectorStateSpace::StateType>()->values;
    for (int i = 0; i < 4; ++i) v[i] = y(i);
  }
}

// ---- Seeded sampling ----------------------------------------------------------------------------
// Guide points in the chart's coordinates (see SamplingGuide).
struct ChartGuide {
  std::vector<Eigen::Vector4d> points;
  double sigma = 0.1, fraction = 0.0;
};

class SeededSampler : public ob::RealVectorStateSampler {
 public:
  SeededSampler(const ob::StateSpace* space, std::uint_fast32_t seed, const ChartGuide* guide)
      : ob::RealVectorStateSampler(space), guide_(guide) {
    rng_.setLocalSeed(seed);
  }
  void sampleUniform(ob::State* state) override {
    if (guide_ == nullptr || guide_->points.empty() || rng_.uniform01() >= guide_->fraction) {
      ob::RealVectorStateSampler::sampleUniform(state);
      return;
    }
    const Eigen::Vector4d& c =
        guide_->points[rng_.uniformInt(0, static_cast<int>(guide_->points.size()) - 1)];
    const ob::RealVectorBounds& b = space_->as<ob::RealVectorStateSpace>()->getBounds();
    double* v = state->as<ob::RealVectorStateSpace::StateType>()->values;
    for (int i = 0; i < 4; ++i) {
      v[i] = std::clamp(c(i) + rng_.gaussian(0.0, guide_->sigma), b.low[i], b.high[i]);
    }
  }

 private:
  const ChartGuide* guide_;
};

// Every sampler this space hands out (through allocStateSampler or allocDefaultStateSampler,
// also from wrappers such as the projected space) gets the next seed of a per-solve sequence.
class SeededSpace : public ob::RealVectorStateSpace {
 public:
  SeededSpace(std::uint_fast32_t seed, ChartGuide guide = {})
      : ob::RealVectorStateSpace(4), seed_(seed), guide_(std::move(guide)) {}
  ob::StateSamplerPtr allocDefaultStateSampler() const override {
    return std::make_shared<SeededSampler>(this, seed_ + 7919u * static_cast<unsigned>(count_++),
                                           &guide_);
  }
  // OMPL's default projection of a 4-D real vector space (RealVectorStateSpace::
  // registerProjections) is a random linear map to 2-D drawn from OMPL's process-wide seed, with
  // cell sizes inferred by sampling: KPIECE1's tree then depends on how many RNGs the process
  // made before it. The same kind of projection drawn from the trial's seed: Gaussian entries
  // over the bounds' extents, rows orthonormalised (as ProjectionMatrix::ComputeRandom), and
  // OMPL's 20 cells per projected axis (magic::PROJECTION_DIMENSION_SPLITS) over the bounds'
  // image.
  void registerProjections() override {
    constexpr int kFrom = 4, kTo = 2, kSplits = 20;
    ompl::RNG rng;
    rng.setLocalSeed(seed_ + 104729u);
    const std::vector<double> extent = getBounds().getDifference();
    Eigen::MatrixXd m(kTo, kFrom);
    for (int r = 0; r < kTo; ++r) {
      for (int c = 0; c < kFrom; ++c) m(r, c) = rng.gaussian01() / std::max(extent[c], 1e-9);
      for (int k = 0; k < r; ++k) m.row(r) -= m.row(r).dot(m.row(k)) * m.row(k);
      m.row(r).normalize();
    }
    std::vector<double> cells(kTo);
    for (int r = 0; r < kTo; ++r) {
      double span = 0.0;  // the image of the bounds' box along row r
      for (int c = 0; c < kFrom; ++c) span += std::abs(m(r, c)) * extent[c];
      cells[r] = span / kSplits;
    }
    registerDefaultProjection(
        std::make_shared<ob::RealVectorLinearProjectionEvaluator>(this, cells, m));
  }

 private:
  std::uint_fast32_t seed_;
  ChartGuide guide_;
  mutable int count_ = 0;
};

// The bucket-angle band as an OMPL constraint: zero inside [lo, hi] (shrunk by the projection
// tolerance, so a state projected to within the tolerance is inside the true band), the signed
// distance to it outside. Newton projection moves a state outside exactly onto the boundary
// (psi is linear in q) and leaves a state inside untouched, so the projected space plans in the
// whole band, not on one level of psi.
class PsiBandConstraint : public ob::Constraint {
 public:
  PsiBandConstraint(const Eigen::Vector4d& c, double offset, double lo, double hi)
      : ob::Constraint(4, 1), c_(c), offset_(offset) {
    const double margin = std::min(getTolerance(), 0.25 * (hi - lo));
    lo_ = lo + margin;
    hi_ = hi - margin;
  }
  void function(const Eigen::Ref<const Eigen::VectorXd>& x,
                Eigen::Ref<Eigen::VectorXd> out) const override {
    const double psi = offset_ + c_.dot(x.head<4>());
    out(0) = psi < lo_ ? psi - lo_ : psi > hi_ ? psi - hi_ : 0.0;
  }
  void jacobian(const Eigen::Ref<const Eigen::VectorXd>& x,
                Eigen::Ref<Eigen::MatrixXd> out) const override {
    const double psi = offset_ + c_.dot(x.head<4>());
    if (psi < lo_ || psi > hi_) {
      out.row(0) = c_.transpose();
    } else {
      out.setZero();
    }
  }

 private:
  Eigen::Vector4d c_;
  double offset_, lo_ = 0.0, hi_ = 0.0;
};

// ---- Validity
// ------------------------------------------------------------------------------------
struct WorldQuery {
  const CollisionWorld* world = nullptr;
  ContactAllowance allow;
  Chart chart;
  double resolution_rad = 0.005;
};

class WorldValidity : public ob::StateValidityChecker {
 public:
  WorldValidity(const ob::SpaceInformationPtr& si, const WorldQuery* query)
      : ob::StateValidityChecker(si), query_(query) {}
  bool isValid(const ob::State* s) const override {
    return query_->world->is_valid(query_->chart.to_q(read_state(query_->chart, s)), query_->allow);
  }

 private:
  const WorldQuery* query_;
};

// Straight segments in the chart are straight in joint space (the chart is linear), so the
// world's own segment check applies.
class WorldMotion : public ob::MotionValidator {
 public:
  WorldMotion(const ob::SpaceInformationPtr& si, const WorldQuery* query)
      : ob::MotionValidator(si), query_(query) {}
  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    const bool ok = query_->world->is_motion_valid(
        query_->chart.to_q(read_state(query_->chart, s1)),
        query_->chart.to_q(read_state(query_->chart, s2)), query_->resolution_rad, query_->allow);
    ok ? ++valid_ : ++invalid_;
    return ok;
  }
  bool checkMotion(const ob::State* s1, const ob::State* s2,
                   std::pair<ob::State*, double>& last_valid) const override {
    // Walk from s1 at the resolution to report the last valid state, as OMPL's validators do.
    const Eigen::Vector4d y1 = read_state(query_->chart, s1);
    const Eigen::Vector4d y2 = read_state(query_->chart, s2);
    const Eigen::Vector4d q1 = query_->chart.to_q(y1), q2 = query_->chart.to_q(y2);
    const double span = (q2 - q1).cwiseAbs().maxCoeff();
    const int steps = std::max(1, static_cast<int>(std::ceil(span / query_->resolution_rad)));
    for (int k = 1; k <= steps; ++k) {
      const double t = static_cast<double>(k) / steps;
      if (!query_->world->is_valid(q1 + t * (q2 - q1), query_->allow)) {
        const double t_last = static_cast<double>(k - 1) / steps;
        if (last_valid.first != nullptr) {
          write_state(query_->chart, y1 + t_last * (y2 - y1), last_valid.first);
        }
        last_valid.second = t_last;
        ++invalid_;
        return false;
      }
    }
    ++valid_;
    return true;
  }

 private:
  const WorldQuery* query_;
};

// ---- Goal region -----------------------------------------------------------------------------
// Bucket-tip poses within the position tolerance and psi within [psi_lo, psi_hi] (unwrapped,
// the intersection of the goal tolerance and, when constrained, the band), through every IK
// branch. The first sample is the given goal configuration.
class IkGoalRegion : public ob::GoalSampleableRegion {
 public:
  IkGoalRegion(const ob::SpaceInformationPtr& si, const PlanningProblem& problem,
               const Chart& chart, const Eigen::Vector4d& first_q, double psi_lo, double psi_hi,
               unsigned int max_samples, std::uint_fast32_t seed)
      : ob::GoalSampleableRegion(si),
        problem_(problem),
        chart_(chart),
        first_q_(first_q),
        psi_lo_(psi_lo),
        psi_hi_(psi_hi),
        max_samples_(max_samples) {
    rng_.setLocalSeed(seed);
    setThreshold(1e-9);
  }

  double distanceGoal(const ob::State* st) const override {
    const Eigen::Vector4d q = chart_.to_q(read_state(chart_, st));
    const TaskPose reached = problem_.robot.task_pose(q);
    const double dp = std::max(0.0, (reached.p - problem_.goal.pose.p).norm() -
                                        problem_.goal.position_tolerance_m * (1.0 - 1e-9));
    const double dpsi = std::max(0.0, std::abs(wrap_angle(reached.psi - problem_.goal.pose.psi)) -
                                          problem_.goal.psi_tolerance_rad * (1.0 - 1e-9));
    return dp + dpsi;
  }

  void sampleGoal(ob::State* st) const override {
    if (!first_used_) {
      first_used_ = true;
      write_state(chart_, chart_.to_y(first_q_), st);
      return;
    }
    const Backhoe& robot = problem_.robot;
    for (int attempt = 0; attempt < 200; ++attempt) {
      // Uniform in the ball of 0.9 x the tolerance (margin against rounding).
      Eigen::Vector3d d;
      do {
        d = Eigen::Vector3d(rng_.uniformReal(-1, 1), rng_.uniformReal(-1, 1),
                            rng_.uniformReal(-1, 1));
      } while (d.squaredNorm() > 1.0);
      TaskPose pose;
      pose.p = problem_.goal.pose.p + 0.9 * problem_.goal.position_tolerance_m * d;
      const double mid = 0.5 * (psi_lo_ + psi_hi_), half = 0.45 * (psi_hi_ - psi_lo_);
      pose.psi = mid + half * rng_.uniformReal(-1, 1);
      const std::vector<Eigen::Vector4d> all = robot.inverse_kinematics_all(pose);
      if (all.empty()) continue;
      const Eigen::Vector4d q = all[rng_.uniformInt(0, static_cast<int>(all.size()) - 1)];
      if (!robot.within_limits(q)) continue;
      const Eigen::Vector4d y = chart_.to_y(q);
      if (chart_.mode != Chart::Mode::kJoint) {
        // The wrapped IK solution may sit one turn of psi away from the band.
        const double psi = chart_.offset + chart_.c.dot(q);
        if (psi < psi_lo_ - 1e-9 || psi > psi_hi_ + 1e-9) continue;
      }
      write_state(chart_, y, st);
      if (!si_->satisfiesBounds(st)) continue;
      if (!si_->isValid(st)) continue;
      return;
    }
    write_state(chart_, chart_.to_y(first_q_), st);
  }

  unsigned int maxSampleCount() const override { return max_samples_; }

 private:
  const PlanningProblem& problem_;
  Chart chart_;
  Eigen::Vector4d first_q_;
  double psi_lo_, psi_hi_;
  unsigned int max_samples_;
  mutable ompl::RNG rng_;
  mutable bool first_used_ = false;
};

// ---- Planners with per-instance seeds ---------------------------------------------------------
// The RNG members are protected in OMPL 1.5; KPIECE1's Discretization keeps its RNG private,
// reached through the explicit-instantiation access rule (explicit instantiations may name
// private members; the standard's only sanctioned way to do so without editing OMPL).
template <typename Tag, typename Tag::type Member>
struct MemberAccess {
  friend typename Tag::type member(Tag) { return Member; }
};

// An OMPL planner whose one RNG (its protected rng_) is seeded from the trial seed.
template <typename Base>
class Seeded : public Base {
 public:
  using Base::Base;
  void seed(std::uint_fast32_t s) { this->rng_.setLocalSeed(s); }
};
using SeededRRT = Seeded<og::RRT>;
using SeededRRTConnect = Seeded<og::RRTConnect>;
using SeededRRTstar = Seeded<og::RRTstar>;
class SeededKPIECE1 : public og::KPIECE1 {
 public:
  using og::KPIECE1::KPIECE1;
  using Disc = og::Discretization<og::KPIECE1::Motion>;
  struct DiscRng {
    using type = ompl::RNG Disc::*;
    friend type member(DiscRng);
  };
  void seed(std::uint_fast32_t s) {
    rng_.setLocalSeed(s);
    (disc_.*member(DiscRng{})).setLocalSeed(s + 1u);
  }
};
template struct MemberAccess<SeededKPIECE1::DiscRng,
                             &og::Discretization<og::KPIECE1::Motion>::rng_>;

// PRM grown in fixed batches with the solution check in this thread (OMPL's PRM::solve checks in
// a second thread, so the roadmap size at the first solution depends on timing).
class SteppedPRM : public og::PRM {
 public:
  SteppedPRM(const ob::SpaceInformationPtr& si, int batch) : og::PRM(si), batch_(batch) {}
  void seed(std::uint_fast32_t s) { rng_.setLocalSeed(s); }
  double construction_time_s = 0.0;

  ob::PlannerStatus solve(const ob::PlannerTerminationCondition& ptc) override {
    checkValidity();
    auto* goal = dynamic_cast<ob::GoalSampleableRegion*>(pdef_->getGoal().get());
    if (goal == nullptr) return ob::PlannerStatus::UNRECOGNIZED_GOAL_TYPE;
    while (const ob::State* st = pis_.nextStart()) {
      startM_.push_back(addMilestone(si_->cloneState(st)));
    }
    if (startM_.empty()) return ob::PlannerStatus::INVALID_START;
    if (!sampler_) sampler_ = si_->allocValidStateSampler();
    if (!simpleSampler_) simpleSampler_ = si_->allocStateSampler();
    ob::State* work = si_->allocState();
    std::vector<ob::State*> expand_work(kBounceSteps);
    si_->allocStates(expand_work);
    ob::PathPtr solution;
    bool found = false;
    unsigned int goal_draws = 0;
    while (!ptc) {
      // A new goal sample now and then (the first immediately).
      if (goalM_.empty() || goal_draws < 1 + goalM_.size() / 4) {
        if (const ob::State* st = goalM_.empty() ? pis_.nextGoal(ptc) : pis_.nextGoal()) {
          goalM_.push_back(addMilestone(si_->cloneState(st)));
        }
        ++goal_draws;
      }
      if (!goalM_.empty() && maybeConstructSolution(startM_, goalM_, solution)) {
        found = true;
        break;
      }
      const auto t0 = Clock::now();
      int grown = 0;
      const ob::PlannerTerminationCondition grow_ptc([&] { return ptc() || grown++ >= batch_; });
      growRoadmap(grow_ptc, work);
      int expanded = 0;
      const ob::PlannerTerminationCondition expand_ptc(
          [&] { return ptc() || expanded++ >= batch_ / 2; });
      expandRoadmap(expand_ptc, expand_work);
      construction_time_s += std::chrono::duration<double>(Clock::now() - t0).count();
      goal_draws = 0;
    }
    si_->freeState(work);
    si_->freeStates(expand_work);
    if (!found) return ob::PlannerStatus::TIMEOUT;
    pdef_->addSolutionPath(solution, false, 0.0, getName());
    return ob::PlannerStatus::EXACT_SOLUTION;
  }

 private:
  static constexpr size_t kBounceSteps = 5;  // PRM's own magic::MAX_RANDOM_BOUNCE_STEPS
  int batch_;
};

// Simplifier whose shortcut choices come from the trial seed.
class SeededSimplifier : public og::PathSimplifier {
 public:
  SeededSimplifier(const ob::SpaceInformationPtr& si, std::uint_fast32_t s)
      : og::PathSimplifier(si) {
    rng_.setLocalSeed(s);
  }
};

std::string fmt(double v) {
  std::ostringstream os;
  os << std::setprecision(6) << v;
  return os.str();
}

// OMPL's PathGeometric length, smoothness and clearance of a joint-space path: the path is
// copied into a plain 4-D joint space so the figures are in joint units whatever chart the
// planner searched in; the clearance is the world's (the planning backend's) at the way-points,
// as OMPL takes the validity checker's clearance at the path's states.
struct PathFigures {
  double length_rad = 0.0, smoothness = 0.0, clearance_m = 0.0;
};
PathFigures path_figures(const Backhoe& robot, const CollisionWorld& world,
                         const ContactAllowance& allow, const std::vector<Eigen::Vector4d>& q) {
  auto space = std::make_shared<ob::RealVectorStateSpace>(4);
  ob::RealVectorBounds bounds(4);
  for (int j = 0; j < kNumJoints; ++j) {
    bounds.setLow(j, robot.limits()[j].lower_rad);
    bounds.setHigh(j, robot.limits()[j].upper_rad);
  }
  space->setBounds(bounds);
  auto si = std::make_shared<ob::SpaceInformation>(space);
  si->setStateValidityChecker([](const ob::State*) { return true; });
  si->setup();
  og::PathGeometric path(si);
  ob::State* st = si->allocState();
  for (const Eigen::Vector4d& qi : q) {
    for (int j = 0; j < 4; ++j) st->as<ob::RealVectorStateSpace::StateType>()->values[j] = qi(j);
    path.append(st);
  }
  si->freeState(st);
  PathFigures f;
  f.length_rad = path.length();
  f.smoothness = path.smoothness();
  f.clearance_m = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector4d& qi : q)
    f.clearance_m = std::min(f.clearance_m, world.clearance(qi, allow));
  return f;
}

double unwrap_near(double angle, double reference) {
  return angle + kTwoPi * std::round((reference - angle) / kTwoPi);
}

// ---- The algorithms ---------------------------------------------------------------------------
// Each setting an algorithm uses is declared by one of these, so a setting has the same name,
// range and text in every planner that has it.
void declare_range(ParamSet* p, OmplSettings* s) {
  p->declare_double("range", &s->range_rad, 0.0, 10.0,
                    "maximum motion added in one step [rad, in joint space]; 0 = OMPL "
                    "default (0.2 x space extent)");
}
void declare_goal_bias(ParamSet* p, OmplSettings* s) {
  p->declare_double("goal_bias", &s->goal_bias, 0.0, 1.0,
                    "probability of extending towards a goal sample");
}
void declare_iterations(ParamSet* p, OmplSettings* s) {
  p->declare_int("iterations", &s->iterations, 1, 10000000,
                 "RRT* iterations after which it stops once it has a solution");
}
void declare_rewire_factor(ParamSet* p, OmplSettings* s) {
  p->declare_double("rewire_factor", &s->rewire_factor, 1.0, 10.0,
                    "rewiring radius / k-nearest multiplier");
}

}  // namespace

/// One OMPL algorithm as OMPL's PlannerAllocator sees it, with what the wrapper needs to know:
/// `allocate` makes the planner on a space information from the settings and the planner seed,
/// `declare_params` declares the settings it uses (in this order before the shared ones).
struct OmplAlgorithm {
  const char* name;
  const char* display;      ///< the algorithm's name in its paper ("RRTConnect")
  const char* description;  ///< the unconstrained registry entry's text
  /// The roadmap is kept across the queries of one scene (PRM).
  bool keeps_roadmap;
  /// Stops on its own criterion, not at its first solution (RRT*: `iterations`; BIT*: its
  /// first solution improvement): the cost threshold is left to the planner.
  bool optimizing;
  /// Stops `iterations` planner iterations after its first solution (RRT*).
  bool iteration_budget;
  /// Goal samples the IK goal region prepares (BIT*'s informed sampler builds one subset per
  /// goal sample up front).
  unsigned goal_samples;
  std::function<ob::PlannerPtr(const ob::SpaceInformationPtr&, const OmplSettings&,
                               std::uint_fast32_t)>
      allocate;
  std::function<void(ParamSet*, OmplSettings*)> declare_params;
};

namespace {

template <typename P>
std::shared_ptr<P> seeded(const ob::SpaceInformationPtr& si, std::uint_fast32_t seed) {
  auto p = std::make_shared<P>(si);
  p->seed(seed);
  return p;
}

// The table: to add an OMPL algorithm, one entry here (and its paper in the header).
const std::vector<OmplAlgorithm>& algorithm_table() {
  static const std::vector<OmplAlgorithm> table = {
      {"rrt", "RRT", "OMPL RRT in joint space, IK goal region", false, false, false, 256,
       [](const ob::SpaceInformationPtr& si, const OmplSettings& s, std::uint_fast32_t seed) {
         auto p = seeded<SeededRRT>(si, seed);
         p->setNearestNeighbors<ompl::NearestNeighborsSqrtApprox>();
         p->setGoalBias(s.goal_bias);
         if (s.range_rad > 0) p->setRange(s.range_rad);
         return ob::PlannerPtr(p);
       },
       [](ParamSet* p, OmplSettings* s) {
         declare_range(p, s);
         declare_goal_bias(p, s);
       }},
      {"rrtconnect", "RRTConnect", "OMPL RRTConnect in joint space, IK goal region", false, false,
       false, 256,
       [](const ob::SpaceInformationPtr& si, const OmplSettings& s, std::uint_fast32_t seed) {
         auto p = seeded<SeededRRTConnect>(si, seed);
         p->setNearestNeighbors<ompl::NearestNeighborsSqrtApprox>();
         if (s.range_rad > 0) p->setRange(s.range_rad);
         return ob::PlannerPtr(p);
       },
       declare_range},
      {"prm", "PRM", "OMPL PRM in joint space; the roadmap is kept across the queries of one scene",
       true, false, false, 256,
       [](const ob::SpaceInformationPtr& si, const OmplSettings& s, std::uint_fast32_t seed) {
         // PRM::setup sets the distance function only on its default nearest-neighbour
         // structure (GNAT: random pivots, exact answers).
         auto p = std::make_shared<SteppedPRM>(si, s.prm_batch);
         p->seed(seed);
         p->setMaxNearestNeighbors(static_cast<unsigned>(s.max_nearest_neighbors));
         return ob::PlannerPtr(p);
       },
       [](ParamSet* p, OmplSettings* s) {
         p->declare_int("max_nearest_neighbors", &s->max_nearest_neighbors, 1, 1000,
                        "roadmap neighbours connected to each new milestone");
         p->declare_int("batch", &s->prm_batch, 1, 100000,
                        "roadmap growth steps between solution checks");
       }},
      {"rrtstar", "RRT*", "OMPL RRT* in joint space (path length), fixed iteration budget", false,
       true, true, 256,
       [](const ob::SpaceInformationPtr& si, const OmplSettings& s, std::uint_fast32_t seed) {
         auto p = seeded<SeededRRTstar>(si, seed);
         p->setNearestNeighbors<ompl::NearestNeighborsSqrtApprox>();
         p->setGoalBias(s.goal_bias);
         p->setRewireFactor(s.rewire_factor);
         if (s.range_rad > 0) p->setRange(s.range_rad);
         return ob::PlannerPtr(p);
       },
       [](ParamSet* p, OmplSettings* s) {
         declare_range(p, s);
         declare_goal_bias(p, s);
         declare_iterations(p, s);
         declare_rewire_factor(p, s);
       }},
      {"lazyprm", "LazyPRM", "OMPL LazyPRM in joint space", false, false, false, 256,
       [](const ob::SpaceInformationPtr& si, const OmplSettings& s, std::uint_fast32_t) {
         // LazyPRM::setup sets the distance function only on its default (GNAT, exact answers).
         auto p = std::make_shared<og::LazyPRM>(si);
         if (s.range_rad > 0) p->setRange(s.range_rad);
         return ob::PlannerPtr(p);
       },
       declare_range},
      {"bitstar", "BIT*", "OMPL BIT* in joint space, stops at its first solution", false, true,
       false, 8,
       [](const ob::SpaceInformationPtr& si, const OmplSettings& s, std::uint_fast32_t) {
         // BIT* keeps OMPL's default GNAT: its random pivots change the tree shape, not the
         // (exact) nearest-neighbour answers.
         auto p = std::make_shared<og::BITstar>(si);
         p->setStopOnSolnImprovement(true);
         p->setRewireFactor(s.rewire_factor);
         p->setSamplesPerBatch(static_cast<unsigned>(s.samples_per_batch));
         return ob::PlannerPtr(p);
       },
       [](ParamSet* p, OmplSettings* s) {
         declare_rewire_factor(p, s);
         p->declare_int("samples_per_batch", &s->samples_per_batch, 1, 1000000,
                        "BIT* samples per batch");
       }},
      {"kpiece", "KPIECE1", "OMPL KPIECE1 in joint space", false, false, false, 256,
       [](const ob::SpaceInformationPtr& si, const OmplSettings& s, std::uint_fast32_t seed) {
         auto p = seeded<SeededKPIECE1>(si, seed);
         p->setGoalBias(s.goal_bias);
         p->setBorderFraction(s.border_fraction);
         if (s.range_rad > 0) p->setRange(s.range_rad);
         return ob::PlannerPtr(p);
       },
       [](ParamSet* p, OmplSettings* s) {
         declare_range(p, s);
         declare_goal_bias(p, s);
         p->declare_double("border_fraction", &s->border_fraction, 0.0, 1.0,
                           "fraction of time spent expanding border cells");
       }},
  };
  return table;
}

const OmplAlgorithm& find_algorithm(const std::string& name) {
  for (const OmplAlgorithm& a : algorithm_table()) {
    if (name == a.name) return a;
  }
  std::string known;
  for (const OmplAlgorithm& a : algorithm_table())
    known += (known.empty() ? "" : ", ") + std::string(a.name);
  throw std::invalid_argument("unknown OMPL algorithm '" + name + "' (known: " + known + ")");
}

}  // namespace

// Everything one solve builds; PRM keeps it across the queries of one scene.
struct OmplPlanner::Roadmap {
  const CollisionWorld* world = nullptr;
  ContactAllowance allow;
  Chart::Mode mode = Chart::Mode::kJoint;
  double psi_lo = 0.0, psi_hi = 0.0;
  std::unique_ptr<WorldQuery> query;
  ob::StateSpacePtr space;
  ob::SpaceInformationPtr si;
  ob::PlannerPtr planner;
  uint64_t queries = 0;
};

// One solve's chart, goal range and problem definition.
struct OmplPlanner::Query {
  Chart chart;
  Eigen::Vector4d goal_q = Eigen::Vector4d::Zero();
  double psi_goal_lo = 0.0, psi_goal_hi = 0.0;
  double band_lo = 0.0, band_hi = 0.0;  // the bucket-angle band (0, 0 when not banded)
  ob::ProblemDefinitionPtr pdef;
};

OmplPlanner::OmplPlanner(const std::string& algorithm, bool constrained)
    : algorithm_(&find_algorithm(algorithm)), constrained_(constrained) {
  ompl::msg::setLogLevel(ompl::msg::LOG_ERROR);
  algorithm_->declare_params(&params_, &settings_);
  params_.declare_double("check_resolution", &settings_.check_resolution_rad, 1e-4, 0.5,
                         "largest joint step between collision checks on a motion [rad]");
  params_.declare_bool("simplify", &settings_.simplify,
                       "shortcut the path with OMPL's PathSimplifier (reduce vertices, shortcut)");
  if (constrained_) {
    params_.declare_enum("manifold", &settings_.manifold,
                         {{OmplSettings::Manifold::kExact, "exact"},
                          {OmplSettings::Manifold::kProjected, "projected"}},
                         "how the bucket-angle band is kept: exact (plan in swing, boom, stick, "
                         "psi with the bucket derived) or projected (OMPL ProjectedStateSpace)");
  }
  declare_timing_params(&params_, &settings_.acceleration_limit_rad_s2, &settings_.velocity_scale,
                        &settings_.sample_dt_s);
  declare_via_points_param(&params_, &settings_.via_points);
}

OmplPlanner::~OmplPlanner() = default;

std::vector<OmplAlgorithmInfo> OmplPlanner::algorithms() {
  std::vector<OmplAlgorithmInfo> out;
  for (const OmplAlgorithm& a : algorithm_table()) {
    out.push_back(
        {a.name, a.description,
         std::string("OMPL ") + a.display + " keeping psi in the bucket-angle band while loaded"});
  }
  return out;
}

std::string OmplPlanner::name() const {
  return constrained_ ? std::string(algorithm_->name) + "-constrained" : algorithm_->name;
}

void OmplPlanner::clear() { roadmap_.reset(); }

// The chart and the goal's psi range of one problem (see the header on the constrained
// variants); a failed result for a start or goal outside the band.
std::optional<PlanResult> OmplPlanner::prepare_query(const PlanningProblem& problem,
                                                     const SolveClock& clock, Query* q) const {
  const Backhoe& robot = problem.robot;
  const Eigen::Vector4d& q0 = problem.start.q;
  const auto fail = [&](PlannerStatus status, std::string message) {
    return clock.fail(status, std::move(message));
  };
  Chart& chart = q->chart;
  chart.c = robot.psi_coefficients();
  chart.offset = robot.psi_offset();
  const double psi0 = chart.offset + chart.c.dot(q0);
  double goal_psi = unwrap_near(problem.goal.pose.psi, psi0);
  q->psi_goal_lo = goal_psi - problem.goal.psi_tolerance_rad;
  q->psi_goal_hi = goal_psi + problem.goal.psi_tolerance_rad;
  const bool banded = constrained_ && problem.loaded && problem.constraints.bucket_angle;
  if (!banded) return std::nullopt;
  const BucketAngleBand& band = *problem.constraints.bucket_angle;
  const double ref = unwrap_near(band.psi_ref_rad, psi0);
  q->band_lo = ref - band.tolerance_rad;
  q->band_hi = ref + band.tolerance_rad;
  const std::string band_text = "[" + fmt(q->band_lo) + ", " + fmt(q->band_hi) + "] rad";
  if (psi0 < q->band_lo - 1e-9 || psi0 > q->band_hi + 1e-9) {
    return fail(PlannerStatus::kInvalidStart,
                "start: psi " + fmt(psi0) + " rad is outside the bucket-angle band " + band_text);
  }
  goal_psi = unwrap_near(problem.goal.pose.psi, ref);
  q->psi_goal_lo = std::max(goal_psi - problem.goal.psi_tolerance_rad, q->band_lo);
  q->psi_goal_hi = std::min(goal_psi + problem.goal.psi_tolerance_rad, q->band_hi);
  chart.mode = settings_.manifold == OmplSettings::Manifold::kProjected ? Chart::Mode::kProjected
                                                                        : Chart::Mode::kPsi;
  if (q->psi_goal_lo > q->psi_goal_hi + 1e-12) {
    return fail(PlannerStatus::kInvalidGoal,
                "goal: psi " + fmt(goal_psi) + " +- " + fmt(problem.goal.psi_tolerance_rad) +
                    " rad does not meet the bucket-angle band " + band_text);
  }
  const double goal_q_psi = unwrap_near(chart.offset + chart.c.dot(q->goal_q), psi0);
  if (goal_q_psi < q->psi_goal_lo - 1e-9 || goal_q_psi > q->psi_goal_hi + 1e-9) {
    // The nominal goal configuration is off the band: find a goal sample on it.
    TaskPose pose = problem.goal.pose;
    pose.psi = 0.5 * (q->psi_goal_lo + q->psi_goal_hi);
    const IkResult ik = robot.inverse_kinematics(pose, q0);
    if (!ik.ok() || !problem.world.is_valid(ik.q, problem.allow)) {
      return fail(PlannerStatus::kInvalidGoal,
                  "goal: no valid configuration with psi inside the band reaches the goal");
    }
    q->goal_q = ik.q;
  }
  return std::nullopt;
}

// The state space, validity checking and planner of one query's chart.
std::unique_ptr<OmplPlanner::Roadmap> OmplPlanner::build_roadmap(const PlanningProblem& problem,
                                                                 const Query& q) const {
  const Chart& chart = q.chart;
  auto rm = std::make_unique<Roadmap>();
  rm->world = &problem.world;
  rm->allow = problem.allow;
  rm->mode = chart.mode;
  rm->psi_lo = q.band_lo;
  rm->psi_hi = q.band_hi;
  rm->query = std::make_unique<WorldQuery>();
  rm->query->world = &problem.world;
  rm->query->allow = problem.allow;
  rm->query->chart = chart;
  rm->query->resolution_rad = settings_.check_resolution_rad;

  ChartGuide guide;
  guide.sigma = guide_.sigma_rad;
  guide.fraction = guide_.fraction;
  for (const Eigen::Vector4d& p : guide_.points) guide.points.push_back(chart.to_y(p));
  auto ambient = std::make_shared<SeededSpace>(seed32(problem.seed, "ompl/sampler"), guide);
  ob::RealVectorBounds bounds(4);
  for (int j = 0; j < kNumJoints; ++j) {
    bounds.setLow(j, problem.robot.limits()[j].lower_rad);
    bounds.setHigh(j, problem.robot.limits()[j].upper_rad);
  }
  if (chart.mode == Chart::Mode::kPsi) {
    bounds.setLow(3, q.band_lo);
    bounds.setHigh(3, q.band_hi);
  }
  ambient->setBounds(bounds);
  if (chart.mode == Chart::Mode::kProjected) {
    auto constraint =
        std::make_shared<PsiBandConstraint>(chart.c, chart.offset, q.band_lo, q.band_hi);
    auto css = std::make_shared<ob::ProjectedStateSpace>(ambient, constraint);
    css->setDelta(std::max(settings_.check_resolution_rad, 0.01));
    rm->space = css;
    rm->si = std::make_shared<ob::ConstrainedSpaceInformation>(css);
  } else {
    rm->space = ambient;
    rm->si = std::make_shared<ob::SpaceInformation>(ambient);
    rm->si->setMotionValidator(std::make_shared<WorldMotion>(rm->si, rm->query.get()));
  }
  rm->si->setStateValidityChecker(std::make_shared<WorldValidity>(rm->si, rm->query.get()));
  rm->si->setStateValidityCheckingResolution(
      std::min(1.0, settings_.check_resolution_rad / rm->space->getMaximumExtent()));
  rm->si->setup();
  rm->planner = algorithm_->allocate(rm->si, settings_, seed32(problem.seed, "ompl/planner"));
  return rm;
}

// The path the planner found: simplified (when set), checked segment by segment, timed, and
// OMPL's benchmark figures of the raw and the simplified path.
PlanResult OmplPlanner::finish_path(const PlanningProblem& problem, const SolveClock& clock,
                                    const Query& q, PlanResult result, std::string info_text) {
  const Eigen::Vector4d& q0 = problem.start.q;
  const Chart& chart = q.chart;
  std::ostringstream info_stream;
  info_stream << info_text;
  std::ostringstream* info = &info_stream;
  std::map<std::string, double>& properties = result.stats.properties;
  og::PathGeometric geometric =
      *std::static_pointer_cast<og::PathGeometric>(q.pdef->getSolutionPath());
  const double raw_length = geometric.length();
  const size_t raw_states = geometric.getStateCount();
  std::vector<Eigen::Vector4d> raw_waypoints;
  for (size_t i = 0; i < raw_states; ++i) {
    raw_waypoints.push_back(chart.to_q(read_state(chart, geometric.getState(i))));
  }
  raw_waypoints.front() = q0;
  if (settings_.simplify) {
    const auto t0 = Clock::now();
    SeededSimplifier simplifier(roadmap_->si, seed32(problem.seed, "ompl/simplify"));
    simplifier.reduceVertices(geometric);
    simplifier.shortcutPath(geometric);
    simplifier.reduceVertices(geometric);
    const double simplification_s = std::chrono::duration<double>(Clock::now() - t0).count();
    properties["simplification time REAL"] = simplification_s;
    *info << "simplified length " << fmt(geometric.length()) << " (raw " << fmt(raw_length)
          << "), simplified states " << geometric.getStateCount() << " (raw " << raw_states
          << "), simplification time " << fmt(simplification_s) << " s";
  } else {
    *info << "length " << fmt(raw_length) << ", states " << raw_states;
  }
  std::vector<Eigen::Vector4d> waypoints;
  for (size_t i = 0; i < geometric.getStateCount(); ++i) {
    waypoints.push_back(chart.to_q(read_state(chart, geometric.getState(i))));
  }
  end_query();
  waypoints.front() = q0;  // exact start (the chart round trip may differ in the last bit)
  // Independent check of what is returned (the projected space validates geodesics at its own
  // step; on the linear manifold they are these straight segments).
  for (size_t i = 0; i + 1 < waypoints.size(); ++i) {
    if (!problem.world.is_motion_valid(waypoints[i], waypoints[i + 1],
                                       settings_.check_resolution_rad, problem.allow)) {
      return clock.fail(PlannerStatus::kNoSolution,
                        "the planned path fails the segment check between way-points " +
                            std::to_string(i) + " and " + std::to_string(i + 1));
    }
  }
  // The segment check above is OMPL's PathGeometric::check of the returned path.
  properties[settings_.simplify ? "simplified correct solution BOOLEAN"
                                : "correct solution BOOLEAN"] = 1.0;
  TimeParameterizationSettings timing;
  timing.acceleration_limit_rad_s2 = settings_.acceleration_limit_rad_s2;
  timing.velocity_scale = settings_.velocity_scale;
  timing.sample_dt_s = settings_.sample_dt_s;
  result.path = time_parameterize(waypoints, problem.robot, timing);
  result.status = PlannerStatus::kExactSolution;
  result.message = info->str();
  std::map<std::string, double> kept = std::move(properties);
  result = clock.finish(std::move(result));
  // Path figures as OMPL's benchmark records them, after the timed solve (as there): the raw
  // solution, and with simplification on the simplified one, in joint space [rad].
  const auto record = [&](const std::string& prefix, const std::vector<Eigen::Vector4d>& path) {
    const PathFigures f = path_figures(problem.robot, problem.world, problem.allow, path);
    kept[prefix + "solution length REAL"] = f.length_rad;
    kept[prefix + "solution smoothness REAL"] = f.smoothness;
    kept[prefix + "solution clearance REAL"] = f.clearance_m;
    kept[prefix + "solution segments INTEGER"] = static_cast<double>(path.size() - 1);
  };
  record("", raw_waypoints);
  if (settings_.simplify) record("simplified ", waypoints);
  result.stats.properties = std::move(kept);
  return result;
}

void OmplPlanner::end_query() {
  roadmap_->planner->clearQuery();
  if (!algorithm_->keeps_roadmap) roadmap_.reset();
}

PlanResult OmplPlanner::solve(const PlanningProblem& problem) {
  const SolveClock clock(problem);
  Query q;
  const Chart& chart = q.chart;
  if (auto bad = clock.check_problem(&q.goal_q)) return std::move(*bad);
  if (auto bad = prepare_query(problem, clock, &q)) return std::move(*bad);

  // The state space, validity and planner; PRM keeps them across queries of one scene.
  const bool reuse = algorithm_->keeps_roadmap && roadmap_ && roadmap_->world == &problem.world &&
                     roadmap_->allow == problem.allow && roadmap_->mode == chart.mode &&
                     (chart.mode == Chart::Mode::kJoint ||
                      (roadmap_->psi_lo == q.band_lo && roadmap_->psi_hi == q.band_hi &&
                       chart.mode == Chart::Mode::kPsi));
  if (!reuse) {
    roadmap_ = build_roadmap(problem, q);
  } else {
    // A new query on the kept roadmap.
    roadmap_->query->allow = problem.allow;
    roadmap_->query->chart = chart;
    static_cast<SteppedPRM&>(*roadmap_->planner).seed(seed32(problem.seed, "ompl/planner"));
  }
  Roadmap& rm = *roadmap_;
  ++rm.queries;
  auto* prm = algorithm_->keeps_roadmap ? &static_cast<SteppedPRM&>(*rm.planner) : nullptr;
  const double construction_before = prm ? prm->construction_time_s : 0.0;

  q.pdef = std::make_shared<ob::ProblemDefinition>(rm.si);
  const ob::ProblemDefinitionPtr& pdef = q.pdef;
  {
    ob::ScopedState<> start(rm.space);
    write_state(chart, chart.to_y(problem.start.q), start.get());
    pdef->addStartState(start);
  }
  pdef->setGoal(std::make_shared<IkGoalRegion>(rm.si, problem, chart, q.goal_q, q.psi_goal_lo,
                                               q.psi_goal_hi, algorithm_->goal_samples,
                                               seed32(problem.seed, "ompl/goal")));
  auto objective = std::make_shared<ob::PathLengthOptimizationObjective>(rm.si);
  pdef->setOptimizationObjective(objective);
  if (!algorithm_->optimizing) {
    objective->setCostThreshold(objective->infiniteCost());  // the first solution will do
  }
  bool have_solution = false;
  pdef->setIntermediateSolutionCallback([&](const ob::Planner*,
                                            const std::vector<const ob::State*>&,
                                            const ob::Cost&) { have_solution = true; });
  rm.planner->setProblemDefinition(pdef);
  rm.planner->setup();

  uint64_t evaluations = 0;
  const bool iteration_budget = algorithm_->iteration_budget;
  const ob::PlannerTerminationCondition ptc([&] {
    ++evaluations;
    if (clock.exhausted()) return true;
    return iteration_budget && have_solution &&
           evaluations >= static_cast<uint64_t>(settings_.iterations);
  });
  // OMPL's Benchmark resets the motion counters before each run; "valid segment fraction" is
  // then this query's valid motions over the motions checked.
  rm.si->getMotionValidator()->resetMotionCounter();
  ob::PlannerStatus status;
  try {
    status = rm.planner->solve(ptc);
  } catch (const ompl::Exception& e) {
    return clock.fail(PlannerStatus::kCrash, std::string("OMPL: ") + e.what());
  }
  PlanResult result;
  {
    ob::PlannerData data(rm.si);
    rm.planner->getPlannerData(data);
    result.stats.graph_states = data.numVertices();
    result.stats.properties["graph motions INTEGER"] = static_cast<double>(data.numEdges());
  }
  result.stats.properties["valid segment fraction REAL"] =
      rm.si->getMotionValidator()->getValidMotionFraction();
  result.stats.iterations = evaluations;
  const double search_s = clock.elapsed_s();
  std::ostringstream info;
  if (prm) {
    const double construction = prm->construction_time_s - construction_before;
    info << "roadmap " << (reuse ? "reused" : "new") << " (query " << rm.queries
         << "), construction time " << fmt(construction) << " s, query time "
         << fmt(search_s - construction) << " s; ";
    result.stats.properties["roadmap construction time REAL"] = construction;
    result.stats.properties["query time REAL"] = search_s - construction;
    result.stats.properties["roadmap reused BOOLEAN"] = reuse ? 1.0 : 0.0;
  }
  if (status != ob::PlannerStatus::EXACT_SOLUTION || !pdef->hasExactSolution()) {
    end_query();
    const bool timed_out = clock.exhausted();
    PlanResult r =
        clock.fail(timed_out ? PlannerStatus::kTimeout : PlannerStatus::kNoSolution,
                   info.str() + (timed_out ? "no exact solution within " + clock.exhausted_limit()
                                           : std::string("OMPL: ") + status.asString()));
    r.stats.graph_states = result.stats.graph_states;
    r.stats.iterations = evaluations;
    r.stats.properties = std::move(result.stats.properties);
    return r;
  }
  return finish_path(problem, clock, q, std::move(result), info.str());
}

}  // namespace backhoe
