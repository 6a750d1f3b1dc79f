// OMPL baselines: success rate over seeds on an easy phase, the bucket-angle band kept densely
// by both constrained manifolds, PRM roadmap reuse, and determinism per seed.
#include "planners/ompl/ompl_planner.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "core/collision/fcl_scene_world.h"
#include "core/scene/scene_mesh.h"

namespace backhoe {
namespace {

using ::testing::HasSubstr;

constexpr double kDeg = M_PI / 180.0;

class OmplPlannerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    Terrain terrain;
    terrain.origin_xy = Eigen::Vector2d(-15, -15);
    terrain.size_xy = Eigen::Vector2d(30, 30);
    terrain.resolution_m = 0.5;
    TriangleMesh ground = terrain_mesh(terrain);
    ground.name = "terrain";
    ground.category = "terrain";
    Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();
    // A wall between start and goal, so the swing must go over or around it.
    X_WO.translation() = Eigen::Vector3d(5.0, 4.0, 1.0);
    TriangleMesh wall = box_mesh(Eigen::Vector3d(1.0, 1.0, 2.0), X_WO);
    wall.name = "wall";
    wall.category = "box";
    meshes_ = {ground, wall};
    world_ = std::make_unique<FclSceneWorld>(robot_, Eigen::Isometry3d::Identity(), meshes_);
  }

  PlanningProblem problem(const Eigen::Vector4d& goal_q, uint64_t seed) const {
    Goal goal;
    goal.pose = robot_.task_pose(goal_q);
    PlanningProblem p(robot_, *world_, JointState{start_}, goal);
    p.limits.time_limit_s = 5.0;
    p.seed = seed;
    p.phase = "carry";
    return p;
  }

  // A loaded carry keeping psi within 5 deg of the start's psi.
  PlanningProblem loaded_problem(uint64_t seed) const {
    PlanningProblem p = problem(carry_goal_, seed);
    p.loaded = true;
    BucketAngleBand band;
    band.psi_ref_rad = robot_.task_pose(start_).psi;
    band.tolerance_rad = 5 * kDeg;
    p.constraints.bucket_angle = band;
    return p;
  }

  double psi(const Eigen::Vector4d& q) const {
    return robot_.psi_offset() + robot_.psi_coefficients().dot(q);
  }

  const Backhoe robot_ =
      Backhoe::from_urdf_file(std::string(BACKHOE_SCENES_DIR) + "/robots/backhoe.urdf");
  std::vector<TriangleMesh> meshes_;
  std::unique_ptr<FclSceneWorld> world_;
  const Eigen::Vector4d start_{0.0, 30 * kDeg, 90 * kDeg, 30 * kDeg};
  const Eigen::Vector4d easy_goal_{1.2, 35 * kDeg, 80 * kDeg, 25 * kDeg};
  // Same psi as the start (boom - stick - bucket unchanged), swung past the wall.
  const Eigen::Vector4d carry_goal_{1.4, 40 * kDeg, 95 * kDeg, 35 * kDeg};
};

TEST_F(OmplPlannerTest, BaselinesSucceedOnAnEasyPhaseOverTwentySeeds) {
  for (const char* algorithm : {"rrt", "rrtconnect", "prm"}) {
    OmplPlanner planner(algorithm, false);
    int solved_count = 0;
    for (uint64_t seed = 1; seed <= 20; ++seed) {
      planner.clear();
      const PlanResult r = planner.solve(problem(easy_goal_, seed));
      if (r.status == PlannerStatus::kExactSolution) ++solved_count;
    }
    EXPECT_GE(solved_count, 19) << algorithm;
  }
}

// KPIECE1 discretises a projection of the state space. OMPL's default one is drawn from its
// process-wide seed, so a solve depended on how many RNGs the process had made before; the
// projection is now drawn from the trial's seed (SeededSpace::registerProjections).
TEST_F(OmplPlannerTest, KpieceIsTheSameWhateverRandomNumbersTheProcessDrewBefore) {
  OmplPlanner planner("kpiece", false);
  const PlanResult first = planner.solve(problem(carry_goal_, 3));
  ASSERT_EQ(first.status, PlannerStatus::kExactSolution) << first.message;
  // Other solves make OMPL RNGs, each taking the next seed of OMPL's process-wide generator.
  OmplPlanner other("rrt", false);
  for (uint64_t seed = 1; seed <= 3; ++seed) (void)other.solve(problem(easy_goal_, seed));
  planner.clear();
  const PlanResult second = planner.solve(problem(carry_goal_, 3));
  EXPECT_EQ(second.path.ys(), first.path.ys());
}

TEST_F(OmplPlannerTest, ConstrainedPathsStayInsideTheBandWhenCheckedDensely) {
  for (const char* algorithm : {"rrtconnect", "rrt", "prm"}) {
    for (const char* manifold : {"exact", "projected"}) {
      OmplPlanner planner(algorithm, true);
      planner.params().set("manifold", manifold);
      const PlanningProblem p = loaded_problem(7);
      const BucketAngleBand& band = *p.constraints.bucket_angle;
      const PlanResult r = planner.solve(p);
      ASSERT_EQ(r.status, PlannerStatus::kExactSolution)
          << algorithm << "/" << manifold << ": " << r.message;
      EXPECT_THAT(r.message, HasSubstr("simplified length"));
      // The band densely (collision validity is resolution-limited: the conformance suite
      // checks it at its own step).
      const Trajectory dense = r.path.resample(0.002);
      double worst = 0.0;
      for (int i = 0; i < dense.size(); ++i) {
        const Eigen::Vector4d q = dense.ys().row(i).transpose();
        worst = std::max(worst, band.violation(psi(q)));
      }
      EXPECT_LE(worst, 1e-6) << algorithm << "/" << manifold;
      const Eigen::Vector4d end = r.path.ys().row(r.path.size() - 1).transpose();
      EXPECT_TRUE(p.goal.satisfied_by(robot_, end)) << algorithm << "/" << manifold;
    }
  }
}

TEST_F(OmplPlannerTest, ConstrainedVariantRejectsAStartOutsideTheBand) {
  OmplPlanner planner("rrtconnect", true);
  PlanningProblem p = loaded_problem(3);
  p.constraints.bucket_angle->psi_ref_rad += 20 * kDeg;
  const PlanResult r = planner.solve(p);
  EXPECT_EQ(r.status, PlannerStatus::kInvalidStart);
  EXPECT_THAT(r.message, HasSubstr("outside the bucket-angle band"));
}

TEST_F(OmplPlannerTest, UnloadedConstrainedVariantPlansAsTheUnconstrainedOne) {
  OmplPlanner constrained("rrtconnect", true), plain("rrtconnect", false);
  PlanningProblem p = loaded_problem(5);
  p.loaded = false;
  const PlanResult a = constrained.solve(p), b = plain.solve(p);
  ASSERT_EQ(a.status, PlannerStatus::kExactSolution);
  EXPECT_EQ(a.path.ys(), b.path.ys());
}

TEST_F(OmplPlannerTest, PrmKeepsItsRoadmapAcrossQueriesUntilCleared) {
  OmplPlanner planner("prm", false);
  const PlanResult first = planner.solve(problem(easy_goal_, 1));
  ASSERT_EQ(first.status, PlannerStatus::kExactSolution) << first.message;
  EXPECT_THAT(first.message, HasSubstr("roadmap new"));
  EXPECT_THAT(first.message, HasSubstr("construction time"));
  const PlanResult second = planner.solve(problem(carry_goal_, 2));
  ASSERT_EQ(second.status, PlannerStatus::kExactSolution) << second.message;
  EXPECT_THAT(second.message, HasSubstr("roadmap reused (query 2)"));
  EXPECT_GE(second.stats.graph_states, first.stats.graph_states);
  planner.clear();
  const PlanResult third = planner.solve(problem(easy_goal_, 1));
  EXPECT_THAT(third.message, HasSubstr("roadmap new"));
  EXPECT_EQ(third.path.ys(), first.path.ys()) << "after clear() the first query repeats";
  // Construction and query time apart, in OMPL's property naming.
  for (const PlanResult* r : {&first, &second}) {
    ASSERT_EQ(r->stats.properties.count("roadmap construction time REAL"), 1u);
    ASSERT_EQ(r->stats.properties.count("query time REAL"), 1u);
    EXPECT_GE(r->stats.properties.at("query time REAL"), 0.0);
    EXPECT_LE(r->stats.properties.at("roadmap construction time REAL") +
                  r->stats.properties.at("query time REAL"),
              r->stats.planning_time_s + 1e-9);
  }
  EXPECT_EQ(first.stats.properties.at("roadmap reused BOOLEAN"), 0.0);
  EXPECT_EQ(second.stats.properties.at("roadmap reused BOOLEAN"), 1.0);
}

TEST_F(OmplPlannerTest, SimplificationIsReportedAsOmplsBenchmarkDoes) {
  OmplPlanner planner("rrtconnect", false);
  const PlanResult on = planner.solve(problem(carry_goal_, 4));
  ASSERT_EQ(on.status, PlannerStatus::kExactSolution) << on.message;
  const auto& p = on.stats.properties;
  for (const char* key :
       {"simplification time REAL", "solution length REAL", "solution smoothness REAL",
        "solution clearance REAL", "simplified solution length REAL",
        "simplified solution smoothness REAL", "simplified solution clearance REAL",
        "simplified correct solution BOOLEAN"}) {
    EXPECT_EQ(p.count(key), 1u) << key;
  }
  // Shortcutting never lengthens the path; the start-goal distance bounds it from below.
  const Eigen::Vector4d q_first = on.path.ys().row(0).transpose();
  const Eigen::Vector4d q_last = on.path.ys().row(on.path.ys().rows() - 1).transpose();
  const double direct = (q_last - q_first).norm();
  EXPECT_LE(p.at("simplified solution length REAL"), p.at("solution length REAL") + 1e-9);
  EXPECT_GE(p.at("simplified solution length REAL"), direct - 1e-6);
  EXPECT_EQ(p.at("simplified correct solution BOOLEAN"), 1.0);
  EXPECT_GT(p.at("simplified solution clearance REAL"), 0.0);
  EXPECT_LE(p.at("simplified solution clearance REAL"), world_->clearance(q_last) + 1e-9);
  planner.params().set("simplify", "0");
  const PlanResult off = planner.solve(problem(carry_goal_, 4));
  ASSERT_EQ(off.status, PlannerStatus::kExactSolution) << off.message;
  EXPECT_EQ(off.stats.properties.count("simplification time REAL"), 0u);
  EXPECT_EQ(off.stats.properties.count("simplified solution length REAL"), 0u);
  EXPECT_EQ(off.stats.properties.at("correct solution BOOLEAN"), 1.0);
  EXPECT_NEAR(off.stats.properties.at("solution length REAL"), p.at("solution length REAL"), 1e-9)
      << "the same seed searches the same raw path";
}

TEST_F(OmplPlannerTest, DifferentSeedsGiveDifferentPathsAndTheSameSeedTheSamePath) {
  OmplPlanner planner("rrtconnect", false);
  planner.params().set("simplify", "0");
  const PlanResult a = planner.solve(problem(carry_goal_, 11));
  const PlanResult b = planner.solve(problem(carry_goal_, 11));
  const PlanResult c = planner.solve(problem(carry_goal_, 12));
  ASSERT_EQ(a.status, PlannerStatus::kExactSolution);
  ASSERT_EQ(c.status, PlannerStatus::kExactSolution);
  EXPECT_EQ(a.path.ys(), b.path.ys());
  EXPECT_NE(a.path.ys(), c.path.ys());
}

TEST(OmplPlannerNames, EachAlgorithmDeclaresItsOwnParametersAndTheSharedOnes) {
  const auto names = [](const Planner& p) {
    std::set<std::string> out;
    for (const ParamSet::Info& i : p.params().list()) out.insert(i.name);
    return out;
  };
  const std::vector<std::string> shared = {"check_resolution", "simplify",  "acceleration_limit",
                                           "velocity_scale",   "sample_dt", "via_points"};
  const std::map<std::string, std::vector<std::string>> own = {
      {"rrt", {"range", "goal_bias"}},
      {"rrtconnect", {"range"}},
      {"prm", {"max_nearest_neighbors", "batch"}},
      {"rrtstar", {"range", "goal_bias", "iterations", "rewire_factor"}},
      {"lazyprm", {"range"}},
      {"bitstar", {"rewire_factor", "samples_per_batch"}},
      {"kpiece", {"range", "goal_bias", "border_fraction"}}};
  ASSERT_EQ(OmplPlanner::algorithms().size(), own.size());
  for (const OmplAlgorithmInfo& a : OmplPlanner::algorithms()) {
    ASSERT_TRUE(own.count(a.name)) << a.name;
    std::set<std::string> expected(own.at(a.name).begin(), own.at(a.name).end());
    expected.insert(shared.begin(), shared.end());
    EXPECT_EQ(names(OmplPlanner(a.name, false)), expected) << a.name;
    expected.insert("manifold");  // the constrained variant's choice of band handling
    EXPECT_EQ(names(OmplPlanner(a.name, true)), expected) << a.name;
  }
}

TEST(OmplPlannerNames, UnknownAlgorithmIsRejected) {
  EXPECT_THAT([] { OmplPlanner("rrt-magic", false); },
              ::testing::ThrowsMessage<std::invalid_argument>(::testing::AllOf(
                  ::testing::HasSubstr("'rrt-magic'"), ::testing::HasSubstr("rrtconnect"))));
  EXPECT_EQ(OmplPlanner("kpiece", true).name(), "kpiece-constrained");
}

}  // namespace
}  // namespace backhoe
