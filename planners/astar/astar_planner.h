#pragma once
/// @file
/// A* on a discretised joint-space lattice: P. E. Hart, N. J. Nilsson and B. Raphael, "A formal
/// basis for the heuristic determination of minimum cost paths", IEEE Trans. SSC 4(2), 1968,
/// doi:10.1109/TSSC.1968.300136. The search is Boost.Graph's astar_search_no_init over an
/// implicit graph (vertices created as the search reaches them), not a hand-written queue.
///
/// The lattice is anchored at the start with one step per coordinate (parameters); every vertex
/// connects to its 3^4 - 1 neighbours ("full") or its 8 axis neighbours ("axis"). The cost of a
/// move is its time-weighted Euclidean length sqrt(sum_j (dq_j / v_j)^2) (v_j the URDF velocity
/// limit) and the heuristic is the same norm to the goal configuration: admissible and consistent,
/// so the lattice path found is optimal. Collision checking is lazy: the search weighs an edge by
/// its length when its end state is valid (one cached state check per vertex, shared by the up
/// to 80 edges into it); only the edges of a found path are checked as segments (at
/// check_resolution, cached), and an invalid one is given infinite weight before the search
/// runs again, so the result is the optimal lattice path among valid edges. (Checking every
/// weighed edge as a segment cost ~80 segment checks per expansion and timed out on the
/// carries.)
/// The search ends at the first expanded vertex within one lattice step of the goal (in every
/// coordinate) whose straight segment to the goal configuration is valid. An optional greedy
/// shortcut pass then removes lattice corners.
///
/// Bucket-constrained variant: the lattice is over (swing, boom, stick, psi) with psi bounded to
/// the phase's bucket-angle band while loaded and the bucket joint derived (psi is linear in q,
/// so lattice segments and shortcuts stay inside the band).
#include <string>

#include "planners/planner.h"

namespace backhoe {

struct AstarSettings {
  double resolution_swing_rad = 0.1;
  double resolution_boom_rad = 0.05;
  double resolution_stick_rad = 0.05;
  double resolution_bucket_rad = 0.1;  ///< the psi step in the constrained variant
  std::string connectivity = "full";   ///< full (80 neighbours) | axis (8)
  double check_resolution_rad = 0.01;
  bool shortcut = true;
  double acceleration_limit_rad_s2 = 1.0;
  double velocity_scale = 1.0;
  double sample_dt_s = 0.02;
  bool via_points = true;  ///< plan through the operator via points (Planner::ViaPoints::kLegs)
};

class AstarPlanner final : public Planner {
 public:
  explicit AstarPlanner(bool constrained);
  std::string name() const override { return constrained_ ? "astar-constrained" : "astar"; }
  ViaPoints via_points() const override {
    return settings_.via_points ? ViaPoints::kLegs : ViaPoints::kIgnored;
  }
  PlanResult solve(const PlanningProblem& problem) override;
  AstarSettings& settings() { return settings_; }

  /// The lattice path (way-points, chart end point included) of the last successful solve,
  /// before shortcutting and timing, and its cost (time-weighted length) [s]; for tests.
  const std::vector<Eigen::Vector4d>& last_lattice_path() const { return last_path_; }
  double last_lattice_cost() const { return last_cost_; }

 private:
  bool constrained_;
  AstarSettings settings_;
  std::vector<Eigen::Vector4d> last_path_;
  double last_cost_ = 0.0;
};

}  // namespace backhoe
