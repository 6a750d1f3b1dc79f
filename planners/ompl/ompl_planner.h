#pragma once
/// @file
/// OMPL 1.5 geometric planners in joint space, one class for all of them, unconstrained or
/// bucket-constrained. The algorithms:
///  - RRT: S. M. LaValle, "Rapidly-exploring random trees: a new tool for path planning",
///    TR 98-11, Iowa State University, 1998.
///  - RRTConnect: J. J. Kuffner and S. M. LaValle, "RRT-Connect: an efficient approach to
///    single-query path planning", ICRA 2000, doi:10.1109/ROBOT.2000.844730.
///  - PRM: L. E. Kavraki, P. Svestka, J.-C. Latombe and M. H. Overmars, "Probabilistic roadmaps
///    for path planning in high-dimensional configuration spaces", IEEE T-RA 12(4), 1996,
///    doi:10.1109/70.508439.
///  - RRT*: S. Karaman and E. Frazzoli, "Sampling-based algorithms for optimal motion planning",
///    IJRR 30(7), 2011, doi:10.1177/0278364911406761.
///  - LazyPRM: R. Bohlin and L. E. Kavraki, "Path planning using lazy PRM", ICRA 2000,
///    doi:10.1109/ROBOT.2000.844107.
///  - BIT*: J. D. Gammell, S. S. Srinivasa and T. D. Barfoot, "Batch Informed Trees (BIT*)",
///    ICRA 2015, doi:10.1109/ICRA.2015.7139620.
///  - KPIECE1: I. A. Sucan and L. E. Kavraki, "Kinodynamic motion planning by interior-exterior
///    cell exploration", WAFR 2008, doi:10.1007/978-3-642-00312-7_28.
///  - Constrained planning with projection: Z. Kingston, M. Moll and L. E. Kavraki, "Exploring
///    implicit spaces for constrained sampling-based planning", IJRR 38(10-11), 2019,
///    doi:10.1177/0278364919868530.
///
/// State validity and motion validation go through CollisionWorld with the phase's contact
/// allowance. The goal is a region: task-space poses within the goal's position and psi
/// tolerances, sampled through the closed-form IK (all IK branches). The output path is
/// optionally shortcut with OMPL's PathSimplifier and time-parameterised (trapezoidal, see
/// core/control/time_parameterization.h).
///
/// Bucket-constrained variants (constrained = true) keep psi inside the phase's bucket-angle band
/// while the bucket is loaded (problem.loaded and problem.constraints.bucket_angle); otherwise
/// they plan as the unconstrained planner. psi is linear in q, so the band is a slab of joint
/// space. manifold = "exact" plans in the coordinates (swing, boom, stick, psi) with psi bounded
/// to the band and the bucket joint derived: the map to q is linear, so straight segments and
/// every shortcut stay inside the band exactly. manifold = "projected" uses OMPL's
/// ProjectedStateSpace with an ompl::base::Constraint that is zero inside the band and the
/// distance to it outside (the inequality |psi - psi_ref| <= tol as a constraint whose
/// projection moves a state onto the band's boundary), for generality: it searches the same
/// slab, through OMPL's projection machinery.
///
/// Determinism: each solve builds its own state space whose samplers, the planner's RNG, the goal
/// sampler and the simplifier are seeded per instance (ompl::RNG::setLocalSeed) from
/// problem.seed; nearest neighbours use NearestNeighborsSqrtApprox (GNAT draws random pivots).
/// Single-query planners stop at their first solution; RRT* stops after `iterations` planner
/// iterations once it has a solution and BIT* at its first solution, so results do not depend on
/// timing unless the time limit ends the search first. PRM grows its roadmap in fixed batches
/// between solution checks in this thread (OMPL's PRM checks for solutions in a second thread,
/// which is not repeatable).
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "planners/planner.h"

namespace backhoe {

/// Settings shared by every OMPL planner; the planner-specific ones are declared only for the
/// planners that use them.
struct OmplSettings {
  double range_rad = 0.0;  ///< RRT-family extension length; 0 lets OMPL choose (0.2 x extent)
  double goal_bias = 0.05;
  double check_resolution_rad = 0.005;  ///< joint step of motion validation (tip ~4 cm)
  bool simplify = true;                 ///< OMPL PathSimplifier: reduce vertices + shortcut
  int iterations = 400;                 ///< RRT*: iterations before stopping once solved
  int max_nearest_neighbors = 10;       ///< PRM
  double rewire_factor = 1.1;           ///< RRT*, BIT*
  int samples_per_batch = 100;          ///< BIT*
  double border_fraction = 0.9;         ///< KPIECE1
  int prm_batch = 50;                   ///< PRM: roadmap samples between solution checks
  /// Constrained variants: kExact ("exact") or kProjected ("projected"), see above.
  enum class Manifold { kExact, kProjected } manifold = Manifold::kExact;
  double acceleration_limit_rad_s2 = 1.0;  ///< time parameterisation
  double velocity_scale = 1.0;             ///< fraction of the URDF velocity limits
  double sample_dt_s = 0.02;               ///< output sample period
  bool via_points = true;  ///< plan through the operator via points (Planner::ViaPoints::kLegs)
};

/// An OMPL algorithm of OmplPlanner, as the registry lists it.
struct OmplAlgorithmInfo {
  std::string name;         ///< "rrtconnect"; the constrained variant adds "-constrained"
  std::string description;  ///< of the unconstrained planner
  std::string constrained_description;  ///< of the bucket-constrained one
};

struct OmplAlgorithm;  // the table entry: allocator and parameters (ompl_planner.cpp)

/// Demonstration-guided sampling (Ye and Alterovitz 2011, DGMP): with probability `fraction` a
/// state is drawn from a normal distribution of standard deviation `sigma_rad` per coordinate
/// around a point of `points` (joint space, drawn uniformly), clamped to the bounds; otherwise
/// uniformly. Empty points: uniform sampling only.
struct SamplingGuide {
  std::vector<Eigen::Vector4d> points;
  double sigma_rad = 0.1;
  double fraction = 0.5;
};

class OmplPlanner final : public Planner {
 public:
  /// algorithm: a name of algorithms() (rrt, rrtconnect, prm, rrtstar, lazyprm, bitstar,
  /// kpiece). Throws std::invalid_argument for another name.
  OmplPlanner(const std::string& algorithm, bool constrained);
  ~OmplPlanner() override;
  /// The algorithm table, in registry order.
  static std::vector<OmplAlgorithmInfo> algorithms();
  std::string name() const override;
  ViaPoints via_points() const override {
    return settings_.via_points ? ViaPoints::kLegs : ViaPoints::kIgnored;
  }
  PlanResult solve(const PlanningProblem& problem) override;
  /// Drops the PRM roadmap (the other planners keep nothing between solves).
  void clear() override;
  const OmplSettings& settings() const { return settings_; }
  /// The sampling guide of the following solves (see SamplingGuide); seeded from problem.seed
  /// like every other sampler.
  void set_sampling_guide(SamplingGuide guide) { guide_ = std::move(guide); }

  struct Roadmap;  // PRM state kept across the queries of one scene
  struct Query;    // one solve's chart, goal range and problem definition

 private:
  std::optional<PlanResult> prepare_query(const PlanningProblem& problem, const SolveClock& clock,
                                          Query* query) const;
  std::unique_ptr<Roadmap> build_roadmap(const PlanningProblem& problem, const Query& query) const;
  PlanResult finish_path(const PlanningProblem& problem, const SolveClock& clock,
                         const Query& query, PlanResult result, std::string info);
  void end_query();  // clears the query; drops the roadmap unless the algorithm keeps it

  const OmplAlgorithm* algorithm_;
  bool constrained_;
  OmplSettings settings_;
  SamplingGuide guide_;
  std::unique_ptr<Roadmap> roadmap_;
};

}  // namespace backhoe
