// The DMP planner on small worlds: obstacle avoidance on and off, the whole arm against a pole
// beside the boom, unreachable samples, re-timing to the joint rate limits, bad demonstrations.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "core/collision/fcl_scene_world.h"
#include "core/control/time_parameterization.h"
#include "planners/dmp/dmp_planner.h"
#include "tests/planners/dmp/swing_fixture.h"
#include "tests/support/test_worlds.h"

namespace backhoe {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

constexpr double kDeg = M_PI / 180.0;

using DmpPlannerTest = testing::SwingFixture;

TEST_F(DmpPlannerTest, ObstacleOnThePathIsAvoidedWithAvoidanceAndHitWithout) {
  const std::string dir = demo_dir("line");
  const FclSceneWorld ground(robot_, Eigen::Isometry3d::Identity(), {testing::flat_ground()});
  const PlanResult nominal = planner(dir, "none")->solve(problem(ground));
  ASSERT_EQ(nominal.status, PlannerStatus::kExactSolution) << nominal.message;
  // A ball just under the tip's path, half way.
  const Eigen::Vector4d q_mid = half_way(nominal.path);
  Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();
  X_WO.translation() = robot_.task_pose(q_mid).p - Eigen::Vector3d(0, 0, 0.15);
  TriangleMesh ball = sphere_mesh(0.3, X_WO);
  ball.name = "ball";
  ball.category = "box";
  const FclSceneWorld world(robot_, Eigen::Isometry3d::Identity(), {testing::flat_ground(), ball});
  const PlanResult off = planner(dir, "none")->solve(problem(world));
  EXPECT_EQ(off.status, PlannerStatus::kNoSolution);
  EXPECT_THAT(off.message, HasSubstr("collides"));
  EXPECT_FALSE(off.path.empty()) << "the colliding candidate is kept";
  EXPECT_LE(min_clearance(world, off.path), 0.0);
  for (const char* method : {"volumetric", "potential", "steering"}) {
    const PlanResult on = planner(dir, method)->solve(problem(world));
    ASSERT_EQ(on.status, PlannerStatus::kExactSolution) << method << ": " << on.message;
    const double clearance = min_clearance(world, on.path);
    std::cout << method << ": clearance from the ball " << clearance << " m\n";
    EXPECT_GT(clearance, 0.0) << method;
  }
}

TEST_F(DmpPlannerTest, TheWholeArmKeepsClearanceFromAPoleBesideTheBoom) {
  const std::string dir = demo_dir("pole");
  const FclSceneWorld ground(robot_, Eigen::Isometry3d::Identity(), {testing::flat_ground()});
  const PlanResult nominal = planner(dir, "none")->solve(problem(ground));
  ASSERT_EQ(nominal.status, PlannerStatus::kExactSolution) << nominal.message;
  // A pole reaching up to the boom's axis half way along the swing, over 2 m from the tip.
  const Eigen::Vector4d q_mid = half_way(nominal.path);
  const LinkPoses X = robot_.forward_kinematics(q_mid);
  // The centre of the boom's last collision box (knee to stick pivot) (the boom is bent; its
  // pivots' midpoint is outside it).
  Eigen::Vector3d boom_mid = Eigen::Vector3d::Zero();
  for (const LinkShape& shape : robot_.collision_shapes()) {
    if (shape.link == LinkId::kBoom) {
      boom_mid = (X[static_cast<int>(LinkId::kBoom)] * shape.X_LS).translation();  // last
    }
  }
  ASSERT_GT((robot_.task_pose(q_mid).p - boom_mid).norm(), 2.0);
  Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();
  X_WO.translation() = Eigen::Vector3d(boom_mid.x(), boom_mid.y(), 0.5 * boom_mid.z());
  TriangleMesh pole = cylinder_mesh(0.1, boom_mid.z(), X_WO);
  pole.name = "pole";
  pole.category = "pole";
  const FclSceneWorld world(robot_, Eigen::Isometry3d::Identity(), {testing::flat_ground(), pole});
  EXPECT_EQ(planner(dir, "none")->solve(problem(world)).status, PlannerStatus::kNoSolution);
  const PlanResult tip_only = planner(dir, "volumetric", false)->solve(problem(world));
  EXPECT_EQ(tip_only.status, PlannerStatus::kNoSolution) << "the tip never comes near the pole";
  const PlanResult arm = planner(dir, "volumetric", true)->solve(problem(world));
  ASSERT_EQ(arm.status, PlannerStatus::kExactSolution) << arm.message;
  const double clearance = min_clearance(world, arm.path);
  std::cout << "whole arm: clearance from the pole " << clearance << " m\n";
  EXPECT_GT(clearance, 0.0);
}

TEST_F(DmpPlannerTest, AnUnreachableSampleIsAReportedFailure) {
  // The demonstration reaches 1.5 m further out on the way; with a goal 1.5 m further out
  // too, the generalised motion goes beyond the arm's reach.
  const std::string dir = demo_dir("far", 1.5);
  const FclSceneWorld ground(robot_, Eigen::Isometry3d::Identity(), {testing::flat_ground()});
  PlanningProblem p = problem(ground);
  Eigen::Vector4d y = to_task_coordinates(robot_, "cylindrical", p.goal.pose);
  y(0) += 1.5;
  p.goal.pose = from_task_coordinates(robot_, "cylindrical", y);
  ASSERT_TRUE(robot_.inverse_kinematics(p.goal.pose, q_b_).ok());
  const PlanResult r = planner(dir, "none")->solve(p);
  EXPECT_EQ(r.status, PlannerStatus::kNoSolution);
  EXPECT_THAT(r.message, HasSubstr("unreachable sample at u="));
  EXPECT_TRUE(r.path.empty());
}

TEST_F(DmpPlannerTest, ThePathIsTimedTimeOptimallyWithinTheJointLimits) {
  const std::string dir = demo_dir("timing");
  const FclSceneWorld ground(robot_, Eigen::Isometry3d::Identity(), {testing::flat_ground()});
  Eigen::VectorXd vmax(4);
  for (int j = 0; j < kNumJoints; ++j) vmax(j) = robot_.limits()[j].velocity_rad_s;
  const Eigen::VectorXd amax = robot_.acceleration_limits(1.0);
  double durations[2];
  for (int k = 0; k < 2; ++k) {
    auto p = planner(dir, "none");
    const double scale = k == 0 ? 1.0 : 0.5;
    p->params().set("velocity_scale", std::to_string(scale));
    const PlanResult r = p->solve(problem(ground));
    ASSERT_EQ(r.status, PlannerStatus::kExactSolution) << r.message;
    const LimitRatios ratios = limit_ratios(r.path, scale * vmax, amax);
    EXPECT_LE(ratios.velocity, 1.0 + 1e-3) << "scale " << scale;
    EXPECT_LE(ratios.acceleration, 1.03) << "scale " << scale;
    // Time-optimal: a limit binds somewhere.
    EXPECT_GT(std::max(ratios.velocity, ratios.acceleration), 0.97) << "scale " << scale;
    durations[k] = r.path.duration();
  }
  EXPECT_GT(durations[1], durations[0]);
}

TEST_F(DmpPlannerTest, TheCoupledPathIsTheSameForTwoValuesOfTau) {
  // A coupling of the state alone (x and the canonical velocity): a point repeller at c.
  const std::string dir = demo_dir("tau");
  DmpSettings settings;
  settings.demos_dir = dir;
  DmpPlanner p("dmp", settings);
  const DmpSkill& skill = p.library(robot_).front().skill;
  const Eigen::Vector4d x0 = skill.start, g = skill.goal;
  const Eigen::Vector4d c = 0.5 * (x0 + g) + Eigen::Vector4d(0.2, 0.0, -0.3, 0.0);
  auto path = [&](double tau) {
    DmpIntegrator dmp(skill, x0, g, tau);
    std::vector<Eigen::Vector4d> xs;
    const double dt = 1e-3 * tau;  // the same canonical step
    for (int k = 0; k < 1500; ++k) {
      const Eigen::Vector4d d = dmp.x() - c;
      const Eigen::Vector4d v = dmp.canonical_velocity();
      dmp.step(dt, Eigen::VectorXd(50.0 * d / std::pow(d.norm() + 0.1, 3) - 0.5 * v));
      xs.push_back(dmp.x());
    }
    return xs;
  };
  const std::vector<Eigen::Vector4d> a = path(2.0), b = path(7.5);
  double worst = 0.0, deviation = 0.0;
  for (size_t i = 0; i < a.size(); ++i) worst = std::max(worst, (a[i] - b[i]).norm());
  // ... and the coupling did bend it.
  const Trajectory plain = rollout(skill, x0, g, 1.0, 1e-3, 1.5);
  for (size_t i = 0; i < a.size() && i < static_cast<size_t>(plain.size()); ++i) {
    deviation = std::max(deviation, (a[i] - plain.ys().row(i).transpose()).norm());
  }
  EXPECT_LT(worst, 1e-9);
  EXPECT_GT(deviation, 0.01);
}

TEST_F(DmpPlannerTest, AGoalGrazingAJointLimitIsReached) {
  // The goal's stick angle a hair inside its lower limit: the DMP's overshoot-free approach
  // still grazes it, and the joint-limit coupling and projection keep every sample inside.
  Eigen::Vector4d q_goal = q_b_;
  q_goal(2) = robot_.limits()[2].lower_rad + 1e-4;
  const Eigen::Vector4d q_start(0.0, 30 * kDeg, robot_.limits()[2].lower_rad + 0.3, 30 * kDeg);
  const std::string dir = demo_dir("limit");
  const FclSceneWorld ground(robot_, Eigen::Isometry3d::Identity(), {testing::flat_ground()});
  Goal goal;
  goal.pose = robot_.task_pose(q_goal);
  PlanningProblem p(robot_, ground, JointState{q_start}, goal);
  p.kind = PhaseKind::kCarry;
  p.limits.time_limit_s = 120.0;
  ASSERT_TRUE(robot_.inverse_kinematics(goal.pose, q_goal).ok());
  for (const char* method : {"none", "volumetric"}) {
    const PlanResult r = planner(dir, method)->solve(p);
    ASSERT_EQ(r.status, PlannerStatus::kExactSolution) << method << ": " << r.message;
    for (int i = 0; i < r.path.size(); ++i) {
      for (int j = 0; j < kNumJoints; ++j) {
        EXPECT_GE(r.path.ys()(i, j), robot_.limits()[j].lower_rad - 1e-9) << method;
        EXPECT_LE(r.path.ys()(i, j), robot_.limits()[j].upper_rad + 1e-9) << method;
      }
    }
    EXPECT_LE(r.stats.properties.at("limit projection error REAL"), 0.05) << method;
  }
}

TEST_F(DmpPlannerTest, PhaseJoinsAreContinuousInVelocity) {
  // Two carries in a row, the second continuing the swing, from a demonstration that passes
  // its goal moving: with flow the first ends moving (inside its goal tolerance) and the second
  // leaves with that velocity, as the runner chains them (start_qd = the previous path's end
  // velocity); without flow both stop at the join.
  const std::string dir = demo_dir("flow", 0.0, true);
  const FclSceneWorld ground(robot_, Eigen::Isometry3d::Identity(), {testing::flat_ground()});
  const Eigen::Vector4d q_c(2.0, 30 * kDeg, 90 * kDeg, 30 * kDeg);
  const Eigen::VectorXd amax = robot_.acceleration_limits(1.0);
  for (const bool flow : {true, false}) {
    auto p = planner(dir, "none");
    p->params().set("flow", flow ? "1" : "0");
    PlanningProblem first = problem(ground);
    first.flow_out = true;
    const PlanResult a = p->solve(first);
    ASSERT_EQ(a.status, PlannerStatus::kExactSolution) << a.message;
    const Eigen::Vector4d q_join = a.path.ys().row(a.path.size() - 1).transpose();
    const Eigen::Vector4d qd_join = a.path.yds().row(a.path.size() - 1).transpose();
    EXPECT_TRUE(first.goal.satisfied_by(robot_, q_join));
    Goal goal;
    goal.pose = robot_.task_pose(q_c);
    PlanningProblem second(robot_, ground, JointState{q_join}, goal);
    second.kind = PhaseKind::kCarry;
    second.limits.time_limit_s = 120.0;
    second.start_qd = qd_join;
    const PlanResult b = p->solve(second);
    ASSERT_EQ(b.status, PlannerStatus::kExactSolution) << b.message;
    const Eigen::Vector4d qd_start = b.path.yds().row(0).transpose();
    if (!flow) {
      EXPECT_LT(qd_join.norm(), 1e-9);
      EXPECT_LT(qd_start.norm(), 1e-9);
      continue;
    }
    // No stop at the join, and the same velocity on both sides of it.
    EXPECT_GT(qd_join.norm(), 0.05);
    EXPECT_LT((qd_start - qd_join).norm(), 0.02 * qd_join.norm())
        << "end of the first [" << qd_join.transpose() << "], start of the second ["
        << qd_start.transpose() << "]";
    EXPECT_LT(b.stats.properties.at("join velocity jump REAL"), 0.02 * qd_join.norm());
    // The joined trajectory changes velocity at the join no faster than the limits allow.
    Trajectory joined = a.path;
    joined.append(b.path);
    for (int i = 1; i < joined.size(); ++i) {
      const double dt = joined.ts()(i) - joined.ts()(i - 1);
      const Eigen::Vector4d dqd = (joined.yds().row(i) - joined.yds().row(i - 1)).transpose();
      for (int j = 0; j < kNumJoints; ++j) {
        ASSERT_LE(std::abs(dqd(j)), 1.05 * amax(j) * dt + 1e-9)
            << "joint " << j << " at t=" << joined.ts()(i);
      }
    }
  }
}

TEST_F(DmpPlannerTest, ThePhasesViaPointsArePassed) {
  // An operator's via point 0.5 m above the demonstrated swing, half way: the modulated
  // primitive passes it and still ends at the goal; without via points it is missed by 0.5 m.
  const std::string dir = demo_dir("via");
  const FclSceneWorld ground(robot_, Eigen::Isometry3d::Identity(), {testing::flat_ground()});
  PlanningProblem p = problem(ground);
  TaskPose via = robot_.task_pose(Eigen::Vector4d(0.5, q_a_(1), q_a_(2), q_a_(3)));
  via.p.z() += 0.5;
  p.via = {via};
  for (const bool use : {true, false}) {
    auto planner_ = planner(dir, "none");
    planner_->params().set("via_points", use ? "1" : "0");
    const PlanResult r = planner_->solve(p);
    ASSERT_EQ(r.status, PlannerStatus::kExactSolution) << r.message;
    const double miss = r.stats.properties.at("via point miss REAL");
    double nearest = 1e9;
    for (int i = 0; i < r.path.size(); ++i) {
      nearest =
          std::min(nearest, (robot_.task_pose(r.path.ys().row(i).transpose()).p - via.p).norm());
    }
    if (use) {
      EXPECT_LT(miss, 0.01);
      EXPECT_LT(nearest, 0.05);  // the timed path's samples are 20 ms apart
    } else {
      EXPECT_GT(miss, 0.4);
    }
    EXPECT_TRUE(p.goal.satisfied_by(robot_, r.path.ys().row(r.path.size() - 1).transpose()));
  }
}

TEST_F(DmpPlannerTest, SetupMovesLearningAndTheFieldOutOfTheSolveAndChangesNoPath) {
  // Planner::setup learns the skills and has the world build its obstacle field; a solve after
  // it learns nothing and plans the same path as a solve without it.
  const std::string dir = demo_dir("line");
  Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();
  X_WO.translation() = Eigen::Vector3d(4.0, 3.0, 0.5);
  TriangleMesh box = sphere_mesh(0.5, X_WO);
  box.name = "ball";
  box.category = "box";
  const FclSceneWorld cold(robot_, Eigen::Isometry3d::Identity(), {testing::flat_ground(), box});
  const PlanResult without = planner(dir, "volumetric")->solve(problem(cold));
  ASSERT_EQ(without.status, PlannerStatus::kExactSolution) << without.message;
  EXPECT_GT(without.stats.properties.at("skill learning time REAL"), 0.0);

  const FclSceneWorld warm(robot_, Eigen::Isometry3d::Identity(), {testing::flat_ground(), box});
  auto prepared = planner(dir, "volumetric");
  prepared->setup(robot_, warm);
  const PlanResult with = prepared->solve(problem(warm));
  ASSERT_EQ(with.status, PlannerStatus::kExactSolution) << with.message;
  EXPECT_EQ(with.stats.properties.at("skill learning time REAL"), 0.0);
  ASSERT_EQ(with.path.size(), without.path.size());
  EXPECT_EQ((with.path.ys() - without.path.ys()).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(with.path.duration(), without.path.duration());

  // Unusable demonstrations: setup does not throw, and the solve still reports why.
  const fs::path bad = fs::path(::testing::TempDir()) / "dmp_bad_setup";
  fs::create_directories(bad);
  std::ofstream(bad / "x_dig_01.csv") << "0,0,0.5,1.5,0.3\n0.1,0,0.5,1.5\n";
  auto broken = planner(bad.string(), "volumetric");
  EXPECT_NO_THROW(broken->setup(robot_, warm));
  const PlanResult r = broken->solve(problem(warm));
  EXPECT_EQ(r.status, PlannerStatus::kAbort);
  EXPECT_THAT(r.message, HasSubstr("x_dig_01.csv: line 2 (row 2)"));
}

TEST_F(DmpPlannerTest, BadDemonstrationsAreAnAbortNamingTheFile) {
  const fs::path dir = fs::path(::testing::TempDir()) / "dmp_bad";
  fs::create_directories(dir);
  std::ofstream(dir / "x_dig_01.csv") << "0,0,0.5,1.5,0.3\n0.1,0,0.5,1.5\n";
  const FclSceneWorld ground(robot_, Eigen::Isometry3d::Identity(), {testing::flat_ground()});
  const PlanResult r = planner(dir.string(), "potential")->solve(problem(ground));
  EXPECT_EQ(r.status, PlannerStatus::kAbort);
  EXPECT_THAT(r.message, HasSubstr("x_dig_01.csv: line 2 (row 2)"));
}

TEST_F(DmpPlannerTest, AnotherRobotsJointLogsAreNotLearned) {
  // Joint logs are of one machine: with only another robot's ("# robot:"), nothing is learned.
  const fs::path dir = fs::path(demo_dir("other_robot"));
  Demonstration d = read_joint_log((dir / "test_carry_01.csv").string());
  d.meta["robot"] = "excavator_36t";
  write_joint_log((dir / "test_carry_01.csv").string(), d);
  const FclSceneWorld ground(robot_, Eigen::Isometry3d::Identity(), {testing::flat_ground()});
  const PlanResult r = planner(dir.string(), "none")->solve(problem(ground));
  EXPECT_EQ(r.status, PlannerStatus::kAbort);
  EXPECT_THAT(r.message, HasSubstr("no demonstrations of robot '" + robot_.name() + "'"));
  d.meta["robot"] = robot_.name();
  write_joint_log((dir / "test_carry_01.csv").string(), d);
  EXPECT_EQ(planner(dir.string(), "none")->solve(problem(ground)).status,
            PlannerStatus::kExactSolution);
}

// Every shipped demonstration, learned as its own skill and rolled out from its own start to its
// own goal, is reproduced to millimetres. Prints the worst error per regression.
TEST(DmpSkillLibrary, ReproducesTheShippedDemonstrationsToMillimetres) {
  const Backhoe robot = testing::shipped_backhoe();
  for (const char* regression : {"lwr", "least_squares"}) {
    DmpSettings settings;
    settings.regression = regression;
    DmpPlanner planner("dmp", settings);
    const std::vector<Demonstration> demos = load_demonstrations(planner.settings().demos_dir);
    const std::vector<SkillEntry>& lib = planner.library(robot);
    ASSERT_EQ(lib.size(), demos.size());
    double worst_m = 0.0, worst_rad = 0.0;
    std::string worst_file;
    for (size_t k = 0; k < demos.size(); ++k) {
      const Trajectory ref =
          low_pass(joints_to_task(robot, "cylindrical", demos[k].joints), settings.demo_filter_s);
      const auto entry = std::find_if(lib.begin(), lib.end(), [&](const SkillEntry& e) {
        return e.skill.demonstrations.front() == demos[k].file;
      });
      ASSERT_NE(entry, lib.end()) << demos[k].file;
      const DmpSkill& skill = entry->skill;
      const Eigen::VectorXd x0 = ref.ys().row(0).transpose();
      const Eigen::VectorXd g = ref.ys().row(ref.size() - 1).transpose();
      // From the demonstration's own start state: a phase that another flows into starts
      // moving.
      DmpIntegrator dmp(skill, x0, g, ref.duration());
      dmp.set_start_velocity(ref.duration() * ref.yds().row(0).transpose());
      std::vector<Eigen::VectorXd> ys{x0};
      const double dt = 1e-3;
      while (dmp.t() < ref.duration()) {
        dmp.step(dt);
        ys.push_back(dmp.x());
      }
      for (int i = 0; i < ref.size(); ++i) {
        const double t = ref.ts()(i) - ref.start_time();
        const size_t at = std::min(ys.size() - 1, static_cast<size_t>(std::lround(t / dt)));
        const Eigen::VectorXd& y = ys[at];
        const TaskPose a = from_task_coordinates(robot, "cylindrical", y);
        const TaskPose b =
            from_task_coordinates(robot, "cylindrical", Eigen::Vector4d(ref.ys().row(i)));
        const double e = (a.p - b.p).norm();
        if (e > worst_m) {
          worst_m = e;
          worst_file = demos[k].file + " t=" + std::to_string(ref.ts()(i) - ref.start_time()) +
                       " of " + std::to_string(ref.duration());
        }
        worst_rad = std::max(worst_rad, std::abs(y(3) - ref.ys()(i, 3)));
      }
    }
    std::cout << regression << ": worst reproduction error " << 1000 * worst_m << " mm ("
              << worst_file << "), " << worst_rad << " rad\n";
    // The default, a global least-squares fit of 60 basis functions, to millimetres; LWR with
    // the same basis keeps tens of millimetres where a stroke starts at its acceleration limit
    // (printed, for the ablation).
    if (std::string(regression) == "least_squares") {
      EXPECT_LT(worst_m, 0.005) << worst_file;
      EXPECT_LT(worst_rad, 0.005);
    }
  }
}

}  // namespace
}  // namespace backhoe
