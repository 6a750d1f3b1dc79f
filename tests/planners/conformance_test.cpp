// The conformance suite every registered planner must pass (OMPL's 2denvs.cpp, Drake's
// abstract checker suite): solve a reference problem, clear and solve again identically, and
// fail cleanly, within the time limit, on impossible or bad problems.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <type_traits>
#include <vector>

#include "core/collision/fcl_scene_world.h"
#include "core/scene/scene_mesh.h"
#include "planners/astar/astar_planner.h"
#include "planners/dgmp/dgmp_planner.h"
#include "planners/dmp/dmp_planner.h"
#include "planners/interpolation/interpolation_planner.h"
#include "planners/ompl/ompl_planner.h"
#include "planners/registry.h"
#include "tests/planners/recipe_planner.h"
#include "tests/support/test_worlds.h"

namespace backhoe {
namespace {

using ::testing::HasSubstr;

constexpr double kDeg = M_PI / 180.0;

// The registered planners, and the README recipe's planner (recipe_planner.h) beside them.
constexpr const char* kRecipePlanner = "recipe-straight-line";
std::unique_ptr<Planner> make_conformance_planner(const std::string& name) {
  if (name == kRecipePlanner) return std::make_unique<testing::StraightLinePlanner>();
  return make_planner(name);
}

class PlannerConformance : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    const TriangleMesh ground = testing::flat_ground();
    Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();
    X_WO.translation() = Eigen::Vector3d(-6.0, 6.0, 1.5);
    TriangleMesh box = box_mesh(Eigen::Vector3d(1, 1, 3), X_WO);
    box.name = "box";
    box.category = "box";
    meshes_ = {ground, box};
    world_ = std::make_unique<FclSceneWorld>(robot_, Eigen::Isometry3d::Identity(), meshes_);
  }

  PlanningProblem problem(const Eigen::Vector4d& start, const TaskPose& goal_pose,
                          double time_limit_s = 5.0) const {
    Goal goal;
    goal.pose = goal_pose;
    PlanningProblem p(robot_, *world_, JointState{start}, goal);
    p.limits.time_limit_s = time_limit_s;
    p.seed = 42;
    p.phase = "test";
    return p;
  }

  const Backhoe robot_ = testing::shipped_backhoe();
  std::vector<TriangleMesh> meshes_;
  std::unique_ptr<FclSceneWorld> world_;
  const Eigen::Vector4d start_{0.0, 30 * kDeg, 90 * kDeg, 30 * kDeg};
  const Eigen::Vector4d goal_q_{1.2, 35 * kDeg, 80 * kDeg, 25 * kDeg};
};

TEST_P(PlannerConformance, SolvesAnEasyProblemWithAValidPath) {
  auto planner = make_conformance_planner(GetParam());
  const PlanningProblem p = problem(start_, robot_.task_pose(goal_q_));
  const PlanResult r = planner->solve(p);
  ASSERT_EQ(r.status, PlannerStatus::kExactSolution) << r.message;
  ASSERT_GE(r.path.size(), 2);
  EXPECT_EQ(r.path.space(), Trajectory::Space::kJoint);
  EXPECT_LT((r.path.ys().row(0).transpose() - start_).norm(), 1e-9) << "path must start at start";
  const Eigen::Vector4d end = r.path.ys().row(r.path.size() - 1).transpose();
  EXPECT_TRUE(p.goal.satisfied_by(robot_, end));
  EXPECT_GT(r.stats.collision_checks, 0u);
  // Independent dense check: valid everywhere and joint rates within limits.
  const Trajectory dense = r.path.resample(0.005);
  for (int i = 0; i < dense.size(); ++i) {
    const Eigen::Vector4d q = dense.ys().row(i).transpose();
    ASSERT_TRUE(world_->is_valid(q)) << "t=" << dense.ts()(i) << ": " << world_->check(q).reason;
    for (int j = 0; j < kNumJoints; ++j) {
      EXPECT_LE(std::abs(dense.yds()(i, j)), 1.05 * robot_.limits()[j].velocity_rad_s)
          << "joint " << j << " at t=" << dense.ts()(i);
    }
  }
}

TEST_P(PlannerConformance, ClearThenSolveAgainGivesTheSamePath) {
  auto planner = make_conformance_planner(GetParam());
  const PlanningProblem p = problem(start_, robot_.task_pose(goal_q_));
  const PlanResult first = planner->solve(p);
  planner->clear();
  const PlanResult second = planner->solve(p);
  ASSERT_EQ(first.status, second.status);
  EXPECT_EQ(first.path.ts(), second.path.ts());
  EXPECT_EQ(first.path.ys(), second.path.ys());
}

TEST_P(PlannerConformance, UnreachableGoalFailsWithinTheTimeLimit) {
  auto planner = make_conformance_planner(GetParam());
  TaskPose far;
  far.p = Eigen::Vector3d(25.0, 0.0, 1.0);
  const double limit = 1.0;
  const PlanResult r = planner->solve(problem(start_, far, limit));
  EXPECT_FALSE(solved(r.status));
  EXPECT_EQ(r.status, PlannerStatus::kInvalidGoal);
  EXPECT_THAT(r.message, HasSubstr("goal"));
  // Termination, not speed: a generous bound on the planner's own clock.
  EXPECT_LE(r.stats.planning_time_s, limit + 1.0);
}

TEST_P(PlannerConformance, GoalInsideAnObstacleIsAnInvalidGoal) {
  auto planner = make_conformance_planner(GetParam());
  TaskPose in_box;
  in_box.p = Eigen::Vector3d(-6.0, 6.0, 1.5);
  in_box.psi = 0.0;
  const PlanResult r = planner->solve(problem(start_, in_box));
  EXPECT_EQ(r.status, PlannerStatus::kInvalidGoal) << r.message;
}

TEST_P(PlannerConformance, BadStartsAreInvalidStarts) {
  auto planner = make_conformance_planner(GetParam());
  const TaskPose goal = robot_.task_pose(goal_q_);
  TaskPose buried_pose;
  buried_pose.p = Eigen::Vector3d(7.0, 0.0, -0.4);
  buried_pose.psi = 95 * kDeg;
  const IkResult buried = robot_.inverse_kinematics(buried_pose);
  ASSERT_TRUE(buried.ok());
  EXPECT_EQ(planner->solve(problem(buried.q, goal)).status, PlannerStatus::kInvalidStart);
  Eigen::Vector4d nan_start = start_;
  nan_start(1) = std::nan("");
  const PlanResult r = planner->solve(problem(nan_start, goal));
  EXPECT_EQ(r.status, PlannerStatus::kInvalidStart);
  EXPECT_THAT(r.message, HasSubstr("not finite"));
}

TEST_P(PlannerConformance, ZeroTimeLimitIsATimeout) {
  auto planner = make_conformance_planner(GetParam());
  const PlanResult r = planner->solve(problem(start_, robot_.task_pose(goal_q_), 0.0));
  EXPECT_EQ(r.status, PlannerStatus::kTimeout);
}

// A planner without via points of its own is planned through them one leg at a time
// (solve_phase): the joined path reaches each via point within the goal's tolerance on the way,
// then the goal; "via_points false" (the ablation) goes straight to the goal.
TEST_P(PlannerConformance, SolvePhasePlansThroughTheViaPointsLegByLeg) {
  auto planner = make_conformance_planner(GetParam());
  if (planner->via_points() != Planner::ViaPoints::kLegs) {
    GTEST_SKIP() << GetParam() << " follows via points itself";
  }
  PlanningProblem p = problem(start_, robot_.task_pose(goal_q_));
  const Eigen::Vector4d via_q{0.5, 45 * kDeg, 70 * kDeg, 50 * kDeg};
  p.via = {robot_.task_pose(via_q)};
  const PlanResult r = solve_phase(*planner, p);
  ASSERT_EQ(r.status, PlannerStatus::kExactSolution) << r.message;
  EXPECT_EQ(r.stats.properties.at("via legs INTEGER"), 2.0);
  EXPECT_LT((r.path.ys().row(0).transpose() - start_).norm(), 1e-9);
  EXPECT_TRUE(p.goal.satisfied_by(robot_, r.path.ys().row(r.path.size() - 1).transpose()));
  double nearest_via_m = 1e9;
  for (int i = 0; i < r.path.size(); ++i) {
    const TaskPose at = robot_.task_pose(r.path.ys().row(i).transpose());
    nearest_via_m = std::min(nearest_via_m, (at.p - p.via[0].p).norm());
    ASSERT_TRUE(world_->is_valid(r.path.ys().row(i).transpose())) << "t=" << r.path.ts()(i);
  }
  EXPECT_LE(nearest_via_m, p.goal.position_tolerance_m + 1e-9);
  // The same seed plans the same legs (after clear(), as the runner calls it per phase).
  planner->clear();
  const PlanResult again = solve_phase(*planner, p);
  EXPECT_EQ(again.path.ys(), r.path.ys());
  if (planner->params().has("via_points")) {
    planner->params().set("via_points", "false");
    EXPECT_EQ(planner->via_points(), Planner::ViaPoints::kIgnored);
    const PlanResult straight = solve_phase(*planner, p);
    ASSERT_EQ(straight.status, PlannerStatus::kExactSolution) << straight.message;
    EXPECT_EQ(straight.stats.properties.count("via legs INTEGER"), 0u);
  }
}

TEST_P(PlannerConformance, AnUnreachableViaPointFailsItsLegAsAnInvalidGoal) {
  auto planner = make_conformance_planner(GetParam());
  if (planner->via_points() != Planner::ViaPoints::kLegs) {
    GTEST_SKIP() << GetParam() << " follows via points itself";
  }
  PlanningProblem p = problem(start_, robot_.task_pose(goal_q_), 1.0);
  TaskPose far;
  far.p = Eigen::Vector3d(25.0, 0.0, 1.0);
  p.via = {robot_.task_pose(start_), far};  // the first is where the arm is: no leg
  const PlanResult r = solve_phase(*planner, p);
  EXPECT_EQ(r.status, PlannerStatus::kInvalidGoal);
  EXPECT_THAT(r.message, HasSubstr("leg 2 of 3 (to via point 2): goal"));
  EXPECT_EQ(r.stats.properties.at("via legs INTEGER"), 1.0);
  EXPECT_LE(r.stats.planning_time_s, 2.0);
}

TEST_P(PlannerConformance, ParametersAreListedAndChecked) {
  auto planner = make_conformance_planner(GetParam());
  EXPECT_EQ(planner->name(), GetParam());
  for (const ParamSet::Info& info : planner->params().list()) {
    EXPECT_FALSE(info.description.empty()) << info.name;
    planner->params().set(info.name, info.value);  // every current value is accepted back
    EXPECT_EQ(planner->params().get(info.name), info.value);
  }
  try {
    planner->params().set("no_such_parameter", "1");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("unknown parameter 'no_such_parameter'"));
  }
}

std::vector<std::string> registered_names() {
  std::vector<std::string> names;
  for (const PlannerEntry& entry : planner_registry()) names.push_back(entry.name);
  names.push_back(kRecipePlanner);
  return names;
}

INSTANTIATE_TEST_SUITE_P(EveryRegisteredPlanner, PlannerConformance,
                         ::testing::ValuesIn(registered_names()), [](const auto& param_info) {
                           std::string name = param_info.param;
                           for (char& c : name) {
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           }
                           return name;
                         });

TEST(PlannerRegistry, UnknownNameListsTheRegisteredOnes) {
  try {
    make_planner("rrt-magic");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("unknown planner 'rrt-magic'"));
    EXPECT_THAT(e.what(), HasSubstr("interpolation"));
  }
}

TEST(PlannerRegistry, NamesAreTheShippedOnesInOrder) {
  // The registry generates the OMPL entries from the algorithm table x {unconstrained,
  // constrained}; experiment files and committed results name planners by these strings.
  std::vector<std::string> names;
  for (const PlannerEntry& e : planner_registry()) {
    if (e.name.rfind("test-", 0) != 0) names.push_back(e.name);
  }
  EXPECT_THAT(names, ::testing::ElementsAre(
                         "interpolation", "rrt", "rrtconnect", "prm", "rrtstar", "lazyprm",
                         "bitstar", "kpiece", "rrt-constrained", "rrtconnect-constrained",
                         "prm-constrained", "rrtstar-constrained", "lazyprm-constrained",
                         "bitstar-constrained", "kpiece-constrained", "dmp", "dmp-no-avoidance",
                         "astar", "astar-constrained", "dgmp", "dgmp-constrained"));
  for (const PlannerEntry& e : planner_registry()) {
    EXPECT_EQ(e.make()->name(), e.name);
    EXPECT_FALSE(e.description.empty()) << e.name;
  }
}

// A planner's ParamSet writes through pointers into its own settings: a copy would edit the
// original's. Planners are therefore not copyable (nor assignable).
static_assert(!std::is_copy_constructible_v<Planner>);
static_assert(!std::is_copy_assignable_v<Planner>);
static_assert(!std::is_copy_constructible_v<InterpolationPlanner>);
static_assert(!std::is_copy_constructible_v<OmplPlanner>);
static_assert(!std::is_copy_constructible_v<DmpPlanner>);
static_assert(!std::is_copy_constructible_v<AstarPlanner>);
static_assert(!std::is_copy_constructible_v<DgmpPlanner>);

TEST(ParamSet, RejectsOutOfRangeAndMalformedValues) {
  ParamSet params;
  double range = 1.0;
  int count = 3;
  bool flag = false;
  std::string mode = "a";
  params.declare_double("range", &range, 0.0, 10.0, "step");
  params.declare_int("count", &count, 1, 5, "how many");
  params.declare_bool("flag", &flag, "switch");
  params.declare_enum("mode", &mode, {"a", "b"}, "mode");
  params.set("range", "2.5");
  EXPECT_EQ(range, 2.5);
  params.set("flag", "true");
  EXPECT_TRUE(flag);
  const auto expect_error = [&](const char* name, const char* value, const char* detail) {
    try {
      params.set(name, value);
      ADD_FAILURE() << name << "=" << value << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), HasSubstr(std::string("parameter '") + name + "'"));
      EXPECT_THAT(e.what(), HasSubstr(detail));
    }
  };
  expect_error("range", "11", "0:10");
  expect_error("range", "nan", "a number");
  expect_error("range", "2x", "a number");
  expect_error("count", "2.5", "an integer in 1:5");
  expect_error("flag", "yes", "0, 1, true or false");
  expect_error("mode", "c", "one of a|b");
  EXPECT_EQ(range, 2.5) << "a rejected value leaves the old one";
}

TEST(ParamSet, TypedEnumIsTextOnlyAtTheBoundary) {
  enum class Mode { kFirst, kSecond };
  ParamSet params;
  Mode mode = Mode::kFirst;
  params.declare_enum("mode", &mode, {{Mode::kFirst, "first"}, {Mode::kSecond, "second"}}, "mode");
  EXPECT_EQ(params.get("mode"), "first");
  params.set("mode", "second");
  EXPECT_EQ(mode, Mode::kSecond);
  EXPECT_EQ(params.get("mode"), "second");
  const std::vector<ParamSet::Info> list = params.list();
  ASSERT_EQ(list.size(), 1u);
  EXPECT_EQ(list[0].type, "enum");
  EXPECT_EQ(list[0].range, "first|second");
  EXPECT_EQ(list[0].value, "second");
  try {
    params.set("mode", "third");
    ADD_FAILURE() << "mode=third accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("parameter 'mode'"));
    EXPECT_THAT(e.what(), HasSubstr("one of first|second"));
  }
  EXPECT_EQ(mode, Mode::kSecond) << "a rejected value leaves the old one";
}

}  // namespace
}  // namespace backhoe
