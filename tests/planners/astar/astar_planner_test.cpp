// A* on the joint lattice: the known optimal path of a small case, the band on the psi lattice,
// and a timeout that is a status.
#include "planners/astar/astar_planner.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

namespace backhoe {
namespace {

using ::testing::HasSubstr;

// A world defined in joint space: a wall over swing in (0.25, 0.55) for boom below 0.29 rad.
class JointWallWorld final : public CollisionWorld {
 public:
  explicit JointWallWorld(const Backhoe& robot)
      : CollisionWorld(robot, Eigen::Isometry3d::Identity()) {}
  std::string name() const override { return "joint-wall"; }

 protected:
  bool do_is_valid(const Eigen::Vector4d& q, const ContactAllowance&) const override {
    return !(q(0) > 0.25 && q(0) < 0.55 && q(1) < 0.29);
  }
  void do_check(const Eigen::Vector4d& q, const ContactAllowance& allow,
                CollisionResult* result) const override {
    result->valid = do_is_valid(q, allow);
    if (!result->valid) result->reason = "inside the joint-space wall";
  }
  double do_clearance(const Eigen::Vector4d& q, const ContactAllowance& allow) const override {
    return do_is_valid(q, allow) ? 1.0 : 0.0;
  }
  PointProximity do_nearest_obstacle(const Eigen::Vector3d&) const override { return {}; }
};

class AstarPlannerTest : public ::testing::Test {
 protected:
  PlanningProblem problem(const Eigen::Vector4d& start, const Eigen::Vector4d& goal_q) const {
    Goal goal;
    goal.pose = robot_.task_pose(goal_q);
    goal.q = goal_q;
    PlanningProblem p(robot_, world_, JointState{start}, goal);
    p.limits.time_limit_s = 20.0;
    p.seed = 1;
    return p;
  }
  const Backhoe robot_ =
      Backhoe::from_urdf_file(std::string(BACKHOE_SCENES_DIR) + "/robots/backhoe.urdf");
  JointWallWorld world_{robot_};
};

TEST_F(AstarPlannerTest, FindsTheKnownOptimalPathOnASmallLattice) {
  AstarPlanner planner(false);
  for (const char* p :
       {"resolution_swing", "resolution_boom", "resolution_stick", "resolution_bucket"}) {
    planner.params().set(p, "0.1");
  }
  planner.params().set("connectivity", "axis");
  const Eigen::Vector4d start(0.0, 0.0, 1.2, 0.0), goal(0.8, 0.0, 1.2, 0.0);
  const PlanResult r = planner.solve(problem(start, goal));
  ASSERT_EQ(r.status, PlannerStatus::kExactSolution) << r.message;
  // By hand: the boom must rise to 0.3 before swing 0.25 and may only drop below 0.29 after
  // swing 0.55. Cheapest: swing to 0.2, boom up 0.3, swing to 0.6, boom down 0.2, swing to 0.7,
  // then the straight last segment (0.1, -0.1) to the goal (within one step of it).
  const double v_swing = robot_.limits()[0].velocity_rad_s;
  const double v_boom = robot_.limits()[1].velocity_rad_s;
  const double expected = 0.7 / v_swing + 0.5 / v_boom + std::hypot(0.1 / v_swing, 0.1 / v_boom);
  EXPECT_NEAR(planner.last_lattice_cost(), expected, 1e-9);
  const std::vector<Eigen::Vector4d>& path = planner.last_lattice_path();
  ASSERT_GE(path.size(), 2u);
  EXPECT_NEAR(path[path.size() - 2](0), 0.7, 1e-9);
  EXPECT_NEAR(path[path.size() - 2](1), 0.1, 1e-9);
  double max_boom = 0.0;
  for (const auto& q : path) max_boom = std::max(max_boom, q(1));
  EXPECT_NEAR(max_boom, 0.3, 1e-9) << "no higher than needed";
  // The timed, shortcut path is valid densely.
  const Trajectory dense = r.path.resample(0.005);
  for (int i = 0; i < dense.size(); ++i) {
    ASSERT_TRUE(world_.is_valid(dense.ys().row(i).transpose())) << "t=" << dense.ts()(i);
  }
}

TEST_F(AstarPlannerTest, FullConnectivityIsNoWorseThanAxisMoves) {
  AstarPlanner axis(false), full(false);
  for (AstarPlanner* p : {&axis, &full}) {
    for (const char* name :
         {"resolution_swing", "resolution_boom", "resolution_stick", "resolution_bucket"}) {
      p->params().set(name, "0.1");
    }
  }
  axis.params().set("connectivity", "axis");
  const Eigen::Vector4d start(0.0, 0.0, 1.2, 0.0), goal(0.8, 0.0, 1.3, 0.1);
  ASSERT_EQ(axis.solve(problem(start, goal)).status, PlannerStatus::kExactSolution);
  ASSERT_EQ(full.solve(problem(start, goal)).status, PlannerStatus::kExactSolution);
  EXPECT_LE(full.last_lattice_cost(), axis.last_lattice_cost() + 1e-12);
}

TEST_F(AstarPlannerTest, ConstrainedLatticeKeepsPsiInTheBand) {
  AstarPlanner planner(true);
  const Eigen::Vector4d start(0.0, 0.0, 1.2, 0.0), goal(0.8, 0.1, 1.3, 0.0);  // same psi
  PlanningProblem p = problem(start, goal);
  p.loaded = true;
  BucketAngleBand band;
  band.psi_ref_rad = robot_.task_pose(start).psi;
  band.tolerance_rad = 0.05;
  p.constraints.bucket_angle = band;
  const PlanResult r = planner.solve(p);
  ASSERT_EQ(r.status, PlannerStatus::kExactSolution) << r.message;
  const Trajectory dense = r.path.resample(0.005);
  for (int i = 0; i < dense.size(); ++i) {
    const Eigen::Vector4d q = dense.ys().row(i).transpose();
    ASSERT_LE(band.violation(robot_.psi_offset() + robot_.psi_coefficients().dot(q)), 1e-9);
  }
}

TEST_F(AstarPlannerTest, TinyTimeLimitIsATimeout) {
  AstarPlanner planner(false);
  for (const char* name :
       {"resolution_swing", "resolution_boom", "resolution_stick", "resolution_bucket"}) {
    planner.params().set(name, "0.005");
  }
  PlanningProblem p =
      problem(Eigen::Vector4d(0.0, 0.0, 1.2, 0.0), Eigen::Vector4d(0.8, 0.0, 1.2, 0.0));
  p.limits.time_limit_s = 0.05;
  const PlanResult r = planner.solve(p);
  EXPECT_EQ(r.status, PlannerStatus::kTimeout);
  EXPECT_THAT(r.message, HasSubstr("time limit"));
}

}  // namespace
}  // namespace backhoe
