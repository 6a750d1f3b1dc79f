#include "core/constraints/constraint_set.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/collision/clearance_bound.h"
#include "core/collision/fcl_scene_world.h"
#include "core/scene/scene_mesh.h"
#include "tests/support/test_worlds.h"

namespace backhoe {
namespace {

using ::testing::HasSubstr;

constexpr double kDeg = M_PI / 180.0;

class Constraints : public ::testing::Test {
 protected:
  const Backhoe robot_ = testing::shipped_backhoe();
  const Eigen::Vector4d q0_{0.0, 30 * kDeg, 90 * kDeg, 30 * kDeg};

  // Samples of q0 with the given columns replaced per sample; explicit derivatives.
  Trajectory make(const std::vector<double>& ts,
                  const std::function<void(int, double, Eigen::Vector4d*, Eigen::Vector4d*,
                                           Eigen::Vector4d*)>& f) {
    const int n = static_cast<int>(ts.size());
    Eigen::VectorXd t(n);
    Eigen::MatrixXd y(n, 4), yd(n, 4), ydd(n, 4);
    for (int i = 0; i < n; ++i) {
      Eigen::Vector4d q = q0_, qd = Eigen::Vector4d::Zero(), qdd = Eigen::Vector4d::Zero();
      f(i, ts[i], &q, &qd, &qdd);
      t(i) = ts[i];
      y.row(i) = q.transpose();
      yd.row(i) = qd.transpose();
      ydd.row(i) = qdd.transpose();
    }
    return Trajectory(t, y, yd, ydd);
  }
  static const ConstraintEvaluation& find(const std::vector<ConstraintEvaluation>& all,
                                          const std::string& name) {
    for (const auto& e : all) {
      if (e.name == name) return e;
    }
    throw std::runtime_error("no evaluation named " + name);
  }
};

TEST_F(Constraints, BucketAngleBandGivesExactMaximumIntegralAndFirstTime) {
  // psi(t) = -0.05 + 0.1 t through the bucket joint (psi = ... - bucket): leaves the band
  // |psi| <= 0.1 at t = 1.5 and reaches 0.25 at t = 3.
  const double psi_q0 = robot_.task_pose(q0_).psi;
  const Trajectory traj = make({0.0, 0.7, 1.9, 3.0}, [&](int, double t, Eigen::Vector4d* q,
                                                         Eigen::Vector4d*, Eigen::Vector4d*) {
    (*q)(3) = q0_(3) - ((-0.05 + 0.1 * t) - psi_q0);
  });
  ConstraintSet set;
  set.joint_limits = false;
  set.bucket_angle = BucketAngleBand{0.0, 0.1};
  const auto all = evaluate(set, robot_, Eigen::Isometry3d::Identity(), traj);
  ASSERT_EQ(all.size(), 1u);
  const ConstraintEvaluation& band = all[0];
  EXPECT_EQ(band.name, "bucket_angle_band");
  EXPECT_NEAR(band.max_violation, 0.15, 1e-12);
  EXPECT_NEAR(band.first_violation_time_s, 1.5, 1e-12);
  EXPECT_NEAR(band.violation_integral, 0.05 * 1.5 * 1.5, 1e-12);
}

TEST_F(Constraints, JointRateAndAccelerationLimits) {
  const double v_max = robot_.limits()[0].velocity_rad_s;
  // Swing velocity ramps from 0 to 2 v_max over [0, 2]: above the limit after t = 1, by v_max
  // at the end, a triangle of area v_max / 2. Acceleration is 3 rad/s^2 in the middle sample.
  const Trajectory traj = make({0.0, 0.5, 2.0}, [&](int i, double t, Eigen::Vector4d*,
                                                    Eigen::Vector4d* qd, Eigen::Vector4d* qdd) {
    (*qd)(0) = v_max * t;
    (*qdd)(2) = i == 1 ? -3.0 : 0.0;
  });
  const auto all = evaluate(ConstraintSet{}, robot_, Eigen::Isometry3d::Identity(), traj);
  const ConstraintEvaluation& vel = find(all, "joint_velocity_limits");
  EXPECT_NEAR(vel.max_violation, v_max, 1e-12);
  EXPECT_NEAR(vel.first_violation_time_s, 1.0, 1e-12);
  EXPECT_NEAR(vel.violation_integral, 0.5 * v_max, 1e-12);
  const ConstraintEvaluation& acc = find(all, "joint_acceleration_limits");
  // The stick's limit is the 1.0 cap; at rest the margin is set by the lowest limit (the swing's
  // URDF 0.25): margin -a, 2, -a at t = 0, 0.5, 2; two triangles of height 2.
  EXPECT_DOUBLE_EQ(robot_.acceleration_limits(1.0)(2), 1.0);
  const double a = robot_.acceleration_limits(1.0).minCoeff();
  EXPECT_DOUBLE_EQ(a, 0.25);
  EXPECT_NEAR(acc.max_violation, 2.0, 1e-12);  // |-3| - 1
  const double t_in = 0.5 * a / (2.0 + a), t_out = 0.5 + 1.5 * 2.0 / (2.0 + a);
  EXPECT_NEAR(acc.first_violation_time_s, t_in, 1e-12);
  EXPECT_NEAR(acc.violation_integral, 0.5 * 2.0 * (t_out - t_in), 1e-12);
  const ConstraintEvaluation& pos = find(all, "joint_position_limits");
  EXPECT_FALSE(pos.violated());
  EXPECT_TRUE(std::isnan(pos.first_violation_time_s));
  EXPECT_EQ(pos.violation_integral, 0.0);
}

TEST_F(Constraints, JointPositionLimitOvershoot) {
  const double upper = robot_.limits()[1].upper_rad;
  const Trajectory traj =
      make({0.0, 1.0, 2.0}, [&](int i, double, Eigen::Vector4d* q, Eigen::Vector4d*,
                                Eigen::Vector4d*) { (*q)(1) = upper + (i == 1 ? 0.2 : -0.2); });
  const auto all = evaluate(ConstraintSet{}, robot_, Eigen::Isometry3d::Identity(), traj);
  const ConstraintEvaluation& pos = find(all, "joint_position_limits");
  EXPECT_NEAR(pos.max_violation, 0.2, 1e-12);
  EXPECT_NEAR(pos.first_violation_time_s, 0.5, 1e-12);
  EXPECT_NEAR(pos.violation_integral, 0.2 * 1.0 / 2.0, 1e-12);
}

TEST(BoxZonePenetration, KnownGeometry) {
  const Eigen::AlignedBox3d zone(Eigen::Vector3d::Constant(-0.5), Eigen::Vector3d::Constant(0.5));
  const Eigen::Vector3d half(0.5, 0.5, 0.5);
  EXPECT_NEAR(box_zone_penetration({0.8, 0, 0}, Eigen::Matrix3d::Identity(), half, zone), 0.2,
              1e-12);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(M_PI / 4, Eigen::Vector3d::UnitZ()).matrix();
  EXPECT_NEAR(box_zone_penetration({1.0, 0, 0}, R, half, zone), 0.5 + 0.5 * std::sqrt(2.0) - 1.0,
              1e-12);
  EXPECT_NEAR(box_zone_penetration({2.0, 0, 0}, R, half, zone), -(1.5 - 0.5 * std::sqrt(2.0)),
              1e-12);
  EXPECT_NEAR(box_zone_penetration({0, 0, 0}, Eigen::Matrix3d::Identity(), half, zone), 1.0, 1e-12);
}

TEST_F(Constraints, NoGoZoneAroundTheBucketIsEnteredForTheWholeTrajectory) {
  const Eigen::Vector3d tip = robot_.task_pose(q0_).p;
  ConstraintSet set;
  set.joint_limits = false;
  set.no_go_zones.push_back(
      {"around_tip", Eigen::AlignedBox3d(tip.array() - 0.3, tip.array() + 0.3)});
  set.no_go_zones.push_back(
      {"far_away", Eigen::AlignedBox3d(Eigen::Vector3d(20, 20, 0), Eigen::Vector3d(21, 21, 1))});
  const Trajectory still =
      make({0.0, 2.0}, [](int, double, Eigen::Vector4d*, Eigen::Vector4d*, Eigen::Vector4d*) {});
  const auto all = evaluate(set, robot_, Eigen::Isometry3d::Identity(), still);
  const ConstraintEvaluation& near = find(all, "no_go_zone:around_tip");
  EXPECT_GT(near.max_violation, 0.3);  // the bucket plates go right through the 0.6 m box
  EXPECT_EQ(near.first_violation_time_s, 0.0);
  EXPECT_NEAR(near.violation_integral, 2.0 * near.max_violation, 1e-12);
  EXPECT_FALSE(find(all, "no_go_zone:far_away").violated());
  // Moving the robot base 10 m away takes the arm out of the zone.
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
  X_WB.translation().x() = 10.0;
  EXPECT_FALSE(find(evaluate(set, robot_, X_WB, still), "no_go_zone:around_tip").violated());
}

TEST_F(Constraints, ClearanceIsScoredThroughTheCollisionWorld) {
  const FclSceneWorld world(robot_, Eigen::Isometry3d::Identity(), {testing::flat_ground()});
  const double c = world.clearance(q0_);
  ConstraintSet set;
  set.joint_limits = false;
  set.min_clearance_m = c + 0.25;
  const Trajectory still =
      make({0.0, 4.0}, [](int, double, Eigen::Vector4d*, Eigen::Vector4d*, Eigen::Vector4d*) {});
  const auto all = evaluate(set, robot_, Eigen::Isometry3d::Identity(), still, &world);
  const ConstraintEvaluation& clearance = find(all, "min_clearance");
  EXPECT_NEAR(clearance.max_violation, 0.25, 1e-9);
  EXPECT_NEAR(clearance.violation_integral, 1.0, 1e-9);
  EXPECT_EQ(clearance.unit, "m");
  // Without a world the clearance constraint cannot be scored and is left out.
  EXPECT_THROW(find(evaluate(set, robot_, Eigen::Isometry3d::Identity(), still), "min_clearance"),
               std::runtime_error);
}

// Lowers the boom towards the ground and back: the clearance falls below the required
// distance in the middle. The bound skips most of the far samples; the scores equal those of
// the trajectory taken a pair of samples at a time (where nothing can be skipped unread),
// bit for bit.
TEST_F(Constraints, BoundedClearanceSkipsQueriesAndScoresAsEverySampleComputed) {
  const FclSceneWorld world(robot_, Eigen::Isometry3d::Identity(), {testing::flat_ground()});
  std::vector<double> ts;
  for (int i = 0; i <= 200; ++i) ts.push_back(0.02 * i);
  const Trajectory dip =
      make(ts, [](int, double t, Eigen::Vector4d* q, Eigen::Vector4d*, Eigen::Vector4d*) {
        (*q)(1) -= 25 * kDeg * std::sin(M_PI * t / 4.0);
      });
  const double c_far = world.clearance(dip.ys().row(0).transpose());
  const double c_near = world.clearance(dip.ys().row(100).transpose());
  ASSERT_GT(c_far, c_near + 0.2);
  ConstraintSet set;
  set.joint_limits = false;
  set.min_clearance_m = c_near + 0.1;

  const ConstraintEvaluation whole =
      find(evaluate(set, robot_, Eigen::Isometry3d::Identity(), dip, &world), "min_clearance");
  ConstraintEvaluation pairs;
  for (int i = 0; i + 1 < dip.size(); ++i) {
    const Trajectory pair(dip.ts().segment(i, 2), dip.ys().middleRows(i, 2),
                          dip.yds().middleRows(i, 2), dip.ydds().middleRows(i, 2));
    const ConstraintEvaluation e =
        find(evaluate(set, robot_, Eigen::Isometry3d::Identity(), pair, &world), "min_clearance");
    pairs.max_violation = std::max(pairs.max_violation, e.max_violation);
    pairs.violation_integral += e.violation_integral;
    if (std::isnan(pairs.first_violation_time_s)) {
      pairs.first_violation_time_s = e.first_violation_time_s;
    }
  }
  ASSERT_TRUE(whole.violated());
  EXPECT_EQ(whole.max_violation, pairs.max_violation);
  EXPECT_EQ(whole.violation_integral, pairs.violation_integral);
  EXPECT_EQ(whole.first_violation_time_s, pairs.first_violation_time_s);

  // What evaluate's floor (the required distance) skips: the samples far above it.
  BoundedClearance required(world, {});
  for (int i = 0; i < dip.size(); ++i)
    required.at(dip.ys().row(i).transpose(), set.min_clearance_m);
  EXPECT_GT(required.skipped(), 0u);

  // check_path's floor, the minimum so far: the rising half is skipped; the minimum is exact.
  BoundedClearance bounded(world, {});
  double min_all = std::numeric_limits<double>::infinity();
  double min_bounded = min_all;
  for (int i = 0; i < dip.size(); ++i) {
    const Eigen::Vector4d q = dip.ys().row(i).transpose();
    const double exact = world.clearance(q);
    min_all = std::min(min_all, exact);
    const BoundedClearanceValue c = bounded.at(q, min_bounded);
    if (c.exact) {
      EXPECT_EQ(c.value_m, exact);
      min_bounded = std::min(min_bounded, c.value_m);
    } else {
      EXPECT_LE(c.value_m, exact);
      EXPECT_GT(c.value_m, min_bounded);
    }
  }
  EXPECT_EQ(min_bounded, min_all);
  EXPECT_GT(bounded.skipped(), 0u);
  EXPECT_EQ(bounded.skipped() + bounded.queries(), static_cast<uint64_t>(dip.size()));
}

TEST_F(Constraints, BandOnlyWhileLoadedAndUnknownNamesRejected) {
  Scene scene;
  scene.source_path = "mem.yaml";
  ConstraintSpec band;
  band.name = "level";
  band.type = ConstraintSpec::Type::kBucketAngleBand;
  band.psi_tolerance_rad = 0.2;
  scene.constraints["level"] = band;
  EXPECT_TRUE(ConstraintSet::from_scene(scene, {"level"}, true).bucket_angle.has_value());
  EXPECT_FALSE(ConstraintSet::from_scene(scene, {"level"}, false).bucket_angle.has_value());
  try {
    ConstraintSet::from_scene(scene, {"nope"}, true);
    FAIL();
  } catch (const SceneError& e) {
    EXPECT_THAT(e.what(), HasSubstr("constraint 'nope' is not defined"));
  }
}

TEST_F(Constraints, TaskSpaceTrajectoriesAreRejected) {
  Eigen::VectorXd t(2);
  t << 0, 1;
  const Trajectory task =
      Trajectory::from_positions(t, Eigen::MatrixXd::Zero(2, 4), Trajectory::Space::kTask);
  EXPECT_THROW(evaluate(ConstraintSet{}, robot_, Eigen::Isometry3d::Identity(), task),
               std::invalid_argument);
}

}  // namespace
}  // namespace backhoe
