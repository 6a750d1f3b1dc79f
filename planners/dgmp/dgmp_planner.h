#pragma once
/// @file
/// Demonstration-guided motion planning: the paper's reference [17], J. Ye and R. Alterovitz,
/// "Demonstration-guided motion planning", ISRR 2011 (Springer STAR 100, 2017,
/// doi:10.1007/978-3-319-29363-9_17). The demonstrations give the motion where it is free, a
/// sampling-based planner guided by them repairs it where the scene blocks it.
///
/// Here the prior is the DMP planner's path for the phase (the skill library, task planner and
/// rollout of planners/dmp, without its potential fields by default: the obstacles are the
/// sampling planner's job, as in DGMP). The prior's chords are checked against the world (and,
/// for dgmp-constrained in a loaded phase, against the bucket-angle band). Every blocked stretch,
/// grown by `repair_margin` of path on both sides, is replaced by an OMPL RRTConnect path
/// between its valid ends whose samples are drawn, with probability `guide_fraction`, near the
/// prior's own points of that stretch (normal, `guide_sigma` per joint; SamplingGuide). When no
/// candidate's rollout reaches the goal, the whole phase is planned that way, guided by the last
/// rollout. The stitched path is checked chord by chord and timed time-optimally (TOPP-RA, as
/// the DMP's), flowing into the next phase as the DMP's does.
///
/// Ye and Alterovitz learn a time-indexed Gaussian model of the demonstrations and plan with a
/// cost of deviation from it; this planner keeps the DMP's generalisation as the model's mean and
/// the guide's spread as its covariance, and takes the first repair (RRTConnect's), not the
/// least-deviation one.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "planners/dmp/dmp_planner.h"
#include "planners/ompl/ompl_planner.h"
#include "planners/planner.h"

namespace backhoe {

struct DgmpSettings {
  /// Coupling of the prior's rollout (the dmp planner's `avoidance`): none by default.
  std::string prior_avoidance = "none";
  double guide_sigma_rad = 0.15;       ///< spread of the guided samples around the prior [rad]
  double guide_fraction = 0.5;         ///< share of the repair's samples drawn near the prior
  double repair_margin_rad = 0.1;      ///< path kept clear before and after a blocked stretch [rad]
  double check_resolution_rad = 0.01;  ///< joint step of the chord checks [rad]
};

class DgmpPlanner final : public Planner {
 public:
  /// constrained: repairs with rrtconnect-constrained, and the prior's band violations in a
  /// loaded phase count as blocked.
  /// `prior`: the DMP planner's settings (demonstrations folder, learning, rollout); its
  /// avoidance is the parameter prior_avoidance.
  explicit DgmpPlanner(bool constrained, DmpSettings prior = {});
  std::string name() const override { return constrained_ ? "dgmp-constrained" : "dgmp"; }
  /// The DMP prior follows the via points; the repair keeps what of it is valid.
  ViaPoints via_points() const override { return ViaPoints::kNative; }
  PlanResult solve(const PlanningProblem& problem) override;
  void clear() override { repair_.clear(); }
  /// The prior's setup (DmpPlanner::setup, with the prior's avoidance).
  void setup(const Backhoe& robot, const CollisionWorld& world) override;
  const DgmpSettings& settings() const { return settings_; }

  /// A stretch of the prior to replace: samples a..b (a and b admissible, kept), and the
  /// configuration the repair ends at (prior[b], or the goal configuration when the prior's end
  /// is blocked).
  struct Stretch {
    size_t a = 0, b = 0;
    Eigen::Vector4d target = Eigen::Vector4d::Zero();
  };

 private:
  struct Prior {
    DmpCandidate best;                   ///< best.entry null: no rollout reached the goal
    std::vector<Eigen::Vector4d> guide;  ///< the last rollout's joint path
    std::string why;                     ///< why the candidates before best failed
  };
  struct Repaired {
    std::vector<Eigen::Vector4d> path;
    double replaced_rad = 0.0;
    uint64_t collision_checks = 0, graph_states = 0;
  };
  std::optional<PlanResult> find_prior(const PlanningProblem& problem,
                                       const Eigen::Vector4d& goal_q, const SolveClock& clock,
                                       Prior* prior);
  /// The prior with every stretch replaced by a guided RRTConnect path (guide: the samples to
  /// draw near; empty: each stretch's own prior samples).
  std::optional<PlanResult> repair(const PlanningProblem& problem,
                                   const std::vector<Eigen::Vector4d>& qs,
                                   const std::vector<Stretch>& stretches,
                                   const std::vector<Eigen::Vector4d>& guide,
                                   const std::string& why, const SolveClock& clock, Repaired* out);

  bool constrained_;
  DgmpSettings settings_;
  DmpPlanner prior_;
  OmplPlanner repair_;
};

}  // namespace backhoe
