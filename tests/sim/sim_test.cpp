// Physics checks of the Bullet execution harness (issue 7): tests that would catch a fake.
// Particle counts are the defaults the benchmarks use (radius 8 cm, fill 0.5: ~120 spheres).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <optional>

#include "core/collision/fast_world.h"
#include "core/collision/fcl_scene_world.h"
#include "core/collision/voxel_map.h"
#include "core/scene/scene.h"
#include "core/scene/scene_mesh.h"
#include "core/sim/execution.h"
#include "tests/support/skip.h"
#include "tests/support/test_worlds.h"

namespace backhoe {
namespace {

using ::testing::HasSubstr;

constexpr double kDeg = M_PI / 180.0;

Scene loading_scene() {
  return load_scene(std::string(BACKHOE_SCENES_DIR) + "/truck_loading.yaml");
}

// Minimum-jerk moves between way-points, `durations[i]` seconds each, sampled at 50 Hz.
Trajectory moves(const std::vector<Eigen::Vector4d>& points, const std::vector<double>& durations) {
  std::vector<double> ts;
  std::vector<Eigen::Vector4d> qs;
  double t0 = 0.0;
  ts.push_back(0.0);
  qs.push_back(points[0]);
  for (size_t s = 0; s + 1 < points.size(); ++s) {
    const int n = std::max(1, static_cast<int>(std::ceil(durations[s] * 50)));
    for (int i = 1; i <= n; ++i) {
      const double t = durations[s] * i / n;
      Eigen::VectorXd y, yd, ydd;
      minimum_jerk(points[s], points[s + 1], durations[s], t, &y, &yd, &ydd);
      ts.push_back(t0 + t);
      qs.push_back(y);
    }
    t0 += durations[s];
  }
  Eigen::VectorXd T(ts.size());
  Eigen::MatrixXd Q(ts.size(), 4);
  for (size_t i = 0; i < ts.size(); ++i) {
    T(i) = ts[i];
    Q.row(i) = qs[i].transpose();
  }
  return Trajectory::from_positions(T, Q);
}

Eigen::Vector4d deg(double a, double b, double c, double d) {
  return Eigen::Vector4d(a, b, c, d) * kDeg;
}

// In-bucket fraction at the end of a run.
double kept_fraction(const ExecutionResult& r) {
  const ParticleFrame& last = r.particles.back();
  int in = 0;
  for (uint8_t s : last.state) in += s == static_cast<uint8_t>(ParticleState::kInBucket);
  return static_cast<double>(in) / last.state.size();
}

TEST(SimWorld, BulletLinkPosesMatchKinematics) {
  const Backhoe robot = testing::shipped_backhoe();
  const Scene scene = loading_scene();
  for (const Eigen::Vector4d& q :
       {deg(0, 30, 90, 30), deg(-70, -10, 60, -40), deg(120, 50, 140, 75)}) {
    SimWorld world(robot, scene, SimSettings{}, q);
    const LinkPoses X_sim = world.link_poses_W();
    const LinkPoses X_B = robot.forward_kinematics(q);
    for (int k = 0; k < kNumLinks; ++k) {
      const Eigen::Isometry3d X_W = scene.robot.X_WB * X_B[k];
      EXPECT_LT((X_sim[k].translation() - X_W.translation()).norm(), 1e-4) << "link " << k;
      EXPECT_LT((X_sim[k].linear() - X_W.linear()).norm(), 1e-4) << "link " << k;
    }
    EXPECT_LT((world.q() - q).norm(), 1e-6);
  }
}

Backhoe test_robot(const std::string& file) {
  return Backhoe::from_urdf_file(std::string(BACKHOE_TEST_DATA_DIR) + "/urdf/" + file);
}

TEST(BucketCavity, TheShippedBucketOpensOnMinusZ) {
  const BucketCavity c = bucket_cavity(testing::shipped_backhoe());
  EXPECT_EQ(c.link, "bucket_link");
  EXPECT_LT((c.opening_normal_L - Eigen::Vector3d(0, 0, -1)).norm(), 0.35);  // the mouth's tilt
  EXPECT_LT(c.opening_normal_L.z(), -0.9);
  EXPECT_LT((c.cutting_edge_L - Eigen::Vector3d(1.5, 0, 0)).norm(), 1e-5);
  // The lip runs from the tip (1.5, 0) to the heel (1.3, 0.9).
  EXPECT_LT((c.lip_direction_L - Eigen::Vector3d(-0.2, 0, 0.9).normalized()).norm(), 1e-5);
  EXPECT_NEAR(c.cutting_edge_width_m, 1.2, 1e-9);
  EXPECT_NEAR(c.inner_width_m, 1.1, 1e-9);
  EXPECT_NEAR(c.struck_volume_m3, 0.866, 0.01);
}

TEST(BucketCavity, ABucketOpeningOnPlusZIsFoundFromItsPlates) {
  const Backhoe shipped = testing::shipped_backhoe();
  const Backhoe flipped = test_robot("bucket_opening_up.urdf");
  // The same machine: the same tip and psi everywhere.
  for (const Eigen::Vector4d& q : {deg(0, 30, 90, 30), deg(40, -10, 60, -50)}) {
    EXPECT_LT((flipped.task_pose(q).p - shipped.task_pose(q).p).norm(), 1e-9);
    EXPECT_NEAR(flipped.task_pose(q).psi, shipped.task_pose(q).psi, 1e-9);
  }
  const BucketCavity a = bucket_cavity(shipped), b = bucket_cavity(flipped);
  EXPECT_GT(b.opening_normal_L.z(), 0.9);
  EXPECT_NEAR(b.opening_normal_L.x(), a.opening_normal_L.x(), 1e-9);
  EXPECT_LT((b.cutting_edge_L - Eigen::Vector3d(1.5, 0, 0)).norm(), 1e-5);
  EXPECT_NEAR(b.struck_volume_m3, a.struck_volume_m3, 1e-9);
  // The same cavity in W at any pose.
  const Eigen::Vector4d q = deg(20, 30, 90, 30);
  const Eigen::Isometry3d X_a = shipped.forward_kinematics(q)[4],
                          X_b = flipped.forward_kinematics(q)[4];
  EXPECT_LT((X_a.linear() * a.opening_normal_L - X_b.linear() * b.opening_normal_L).norm(), 1e-9);
}

TEST(BucketCavity, PsiIsTheBucketsAngleWhateverTheTipFrame) {
  // backhoe_reframed.urdf: the tip frame's x along the bucket (ROS), the bucket frame turned,
  // the boom and stick axes reversed. psi is the chord from the tip to the bucket pivot, from
  // the arm's forward direction: the same as the shipped robot's at the same physical pose
  // (boom and stick negated).
  const Backhoe shipped = testing::shipped_backhoe();
  const Backhoe reframed = test_robot("backhoe_reframed.urdf");
  for (const Eigen::Vector4d& q :
       {deg(0, 30, 90, 30), deg(-35, 10, 120, -45), deg(60, 45, 50, 70)}) {
    const Eigen::Vector4d q_r(q(0), -q(1), -q(2), q(3));
    EXPECT_LT((reframed.task_pose(q_r).p - shipped.task_pose(q).p).norm(), 1e-9);
    EXPECT_NEAR(reframed.task_pose(q_r).psi, shipped.task_pose(q).psi, 1e-9) << q.transpose();
    // The tip frames differ by a half turn about their z axis.
    EXPECT_NEAR(reframed.tip_pose(q_r).linear().col(0).dot(shipped.tip_pose(q).linear().col(0)),
                -1.0, 1e-9);
  }
  EXPECT_NEAR(bucket_cavity(reframed).struck_volume_m3, bucket_cavity(shipped).struck_volume_m3,
              1e-9);
}

TEST(BucketCavity, ABucketWithoutACavityIsAnErrorNamingTheUrdfAndLink) {
  EXPECT_THAT([] { bucket_cavity(test_robot("bucket_solid.urdf")); },
              ::testing::ThrowsMessage<RobotModelError>(AllOf(HasSubstr("bucket_solid.urdf"),
                                                              HasSubstr("bucket link 'bucket'"),
                                                              HasSubstr("side plate"))));
  EXPECT_THAT([] { bucket_cavity(test_robot("bucket_closed.urdf")); },
              ::testing::ThrowsMessage<RobotModelError>(
                  AllOf(HasSubstr("bucket_closed.urdf"), HasSubstr("no opening"))));
  const Scene scene = loading_scene();
  EXPECT_THAT(
      [&] { SimWorld(test_robot("bucket_solid.urdf"), scene, SimSettings{}, deg(0, 30, 90, 30)); },
      ::testing::ThrowsMessage<RobotModelError>(HasSubstr("bucket_solid.urdf")));
}

TEST(SimWorld, BucketTerrainCollisionSwitchesOffAndOn) {
  // The bucket pushed 0.3 m into flat ground: contacts while its terrain collision is on, none
  // while it is off (dig phases), and they come back when it is switched on again.
  const Backhoe robot = testing::shipped_backhoe();
  const Scene scene = loading_scene();
  TaskPose pose;
  pose.p = Eigen::Vector3d(6.0, 3.0, -0.3);
  pose.psi = 1.2;
  const IkResult ik = robot.inverse_kinematics(pose);
  ASSERT_TRUE(ik.ok()) << ik.message;
  SimWorld world(robot, scene, SimSettings{}, ik.q);
  const auto bucket_terrain = [&] {
    int n = 0;
    for (const auto& c : world.arm_contacts()) n += c.link == 4 && c.other == "terrain";
    return n;
  };
  const auto hold = [&] {
    for (int k = 0; k < 3; ++k) world.step(gravity_torques(robot, scene.robot.X_WB, world.q()));
  };
  hold();
  EXPECT_GT(bucket_terrain(), 0);
  world.set_bucket_terrain_collision(false);
  hold();
  EXPECT_EQ(bucket_terrain(), 0);
  world.set_bucket_terrain_collision(true);
  hold();
  EXPECT_GT(bucket_terrain(), 0);
}

TEST(SimModel, GainsFromPolePlacementArePositiveAndScaleWithInertia) {
  const Backhoe robot = testing::shipped_backhoe();
  const ControllerSettings c;
  const Eigen::Vector4d nominal = controller_nominal_pose(robot, c);
  // backhoe.urdf declares the pose its gains were tuned at (the level carry pose).
  EXPECT_LT((nominal - Eigen::Vector4d(0, 0.5236, 1.5708, 0.5236)).norm(), 1e-12);
  const Eigen::Vector4d J = joint_inertias(robot, nominal, 0.0);
  const Eigen::Vector4d J_loaded = joint_inertias(robot, nominal, 900.0);
  for (int j = 0; j < 4; ++j) {
    EXPECT_GT(J(j), 0.0);
    EXPECT_GT(J_loaded(j), J(j));
  }
  // The swing carries the whole arm and house: the largest inertia, the bucket the smallest.
  EXPECT_GT(J(0), J(1));
  EXPECT_GT(J(2), J(3));
  const auto g = pid_gains(robot, c, 0.0);
  for (int j = 0; j < 4; ++j) {
    const double w = c.bandwidth_rad_s(j);
    EXPECT_NEAR(g[j].kp, 3 * J(j) * w * w, 1e-6 * g[j].kp);
    EXPECT_NEAR(g[j].ki, J(j) * w * w * w, 1e-6 * g[j].ki);
    EXPECT_NEAR(g[j].kd, 3 * J(j) * w, 1e-6 * g[j].kd);
  }
  EXPECT_NEAR(bucket_struck_volume(robot), 0.866, 0.01);
}

// Over every shipped robot that declares acceleration limits for all its joints.
class AccelerationLimits : public ::testing::TestWithParam<std::string> {};

TEST_P(AccelerationLimits, UrdfAccelerationLimitsAreWithinTheDrives) {
  // Every planner times its motion to the URDF's <limit acceleration>; the drives must be able
  // to give the loaded arm that acceleration anywhere in the joint range, on top of gravity
  // (the arm's, and the payload's at the tip radius, an upper bound of its lever arm).
  const Backhoe robot = Backhoe::from_urdf_file(GetParam());
  const auto& lim = robot.limits();
  for (int j = 0; j < 4; ++j) {
    if (!(lim[j].acceleration_rad_s2 > 0.0)) {
      BACKHOE_SKIP() << robot.joint_names()[j] << " declares no acceleration limit";
    }
  }
  const Scene scene = loading_scene();
  const SoilSettings soil;
  const double payload_kg = soil.bulk_density_kg_m3 * soil.fill_level * bucket_struck_volume(robot);
  const Eigen::Vector4d a = robot.acceleration_limits(10.0);
  double worst_ratio = 0.0, largest_swing_torque = 0.0;
  int worst_joint = -1;
  for (int ib = 0; ib <= 8; ++ib) {
    for (int is = 0; is <= 8; ++is) {
      for (int ik = 0; ik <= 8; ++ik) {
        Eigen::Vector4d q;
        q(0) = 0.0;
        q(1) = lim[1].lower_rad + ib / 8.0 * (lim[1].upper_rad - lim[1].lower_rad);
        q(2) = lim[2].lower_rad + is / 8.0 * (lim[2].upper_rad - lim[2].lower_rad);
        q(3) = lim[3].lower_rad + ik / 8.0 * (lim[3].upper_rad - lim[3].lower_rad);
        const Eigen::Vector4d J = joint_inertias(robot, q, payload_kg);
        const Eigen::Vector4d g = gravity_torques(robot, scene.robot.X_WB, q);
        const double reach = robot.task_pose(q).p.head<2>().norm();
        largest_swing_torque = std::max(largest_swing_torque, J(0) * a(0));
        for (int j = 0; j < 4; ++j) {
          const double payload_torque = j == 0 ? 0.0 : payload_kg * 9.81 * reach;
          const double ratio = (J(j) * a(j) + std::abs(g(j)) + payload_torque) / lim[j].effort_nm;
          if (j != 1 && ratio > worst_ratio) {
            worst_ratio = ratio;
            worst_joint = j;
          }
          if (j == 0) {
            EXPECT_LE(J(0) * a(0), 0.8 * lim[0].effort_nm) << q.transpose();
          }
          // The boom holds the loaded arm at full reach only with little to spare: its limit
          // leaves the acceleration term at most a third of the drive.
          if (j == 1) {
            EXPECT_LE(J(1) * a(1), lim[1].effort_nm / 3.0) << q.transpose();
          }
        }
      }
    }
  }
  EXPECT_LE(worst_ratio, 1.0) << "joint " << worst_joint;
  // The swing limit is not needlessly low: it uses at least half the swing torque somewhere.
  EXPECT_GT(largest_swing_torque, 0.5 * lim[0].effort_nm);
}

INSTANTIATE_TEST_SUITE_P(ShippedRobots, AccelerationLimits,
                         ::testing::ValuesIn(testing::shipped_robot_files()),
                         [](const ::testing::TestParamInfo<std::string>& p) {
                           return testing::file_stem(p.param);
                         });

TEST(SimModel, EveryShippedRobotHasAControllerDesignPoseInsideItsLimits) {
  // Declared (backhoe.urdf) or derived: the level carry pose at the boom pivot's height.
  for (const std::string& file : testing::shipped_robot_files()) {
    SCOPED_TRACE(file);
    const Backhoe robot = Backhoe::from_urdf_file(file);
    const Eigen::Vector4d q = controller_nominal_pose(robot, ControllerSettings{});
    EXPECT_TRUE(robot.within_limits(q)) << q.transpose();
    EXPECT_NEAR(wrap_angle(robot.task_pose(q).psi), 0.0, 0.05);
    const Eigen::Vector4d J = joint_inertias(robot, q, 0.0);
    EXPECT_GT(J.minCoeff(), 0.0);
  }
  // A robot without the declaration gets its level carry pose: psi = 0 at the boom pivot's
  // height; a setting overrides both.
  const Backhoe generic = test_robot("backhoe_reframed.urdf");
  const Eigen::Vector4d q = controller_nominal_pose(generic, ControllerSettings{});
  EXPECT_NEAR(generic.task_pose(q).psi, 0.0, 1e-9);
  EXPECT_NEAR(generic.task_pose(q).p.z(),
              generic.forward_kinematics(Eigen::Vector4d::Zero())[2].translation().z(), 1e-9);
  ControllerSettings set;
  set.nominal_q = deg(10, 20, 30, 40);
  EXPECT_EQ(controller_nominal_pose(generic, set), *set.nominal_q);
}

TEST(SimModel, AMalformedControllerDeclarationIsAnErrorNamingTheFile) {
  std::string xml = testing::shipped_backhoe().urdf_xml();
  const std::string good = "nominal_joints=\"0 0.5236 1.5708 0.5236\"";
  ASSERT_NE(xml.find(good), std::string::npos);
  for (const char* bad : {"nominal_joints=\"0 0.5 1.5\"", "nominal_joints=\"0 0.5 1.5 x\"",
                          "nominal_joints=\"0 0.5 3.0 0.5\""}) {
    std::string text = xml;
    text.replace(text.find(good), good.size(), bad);
    const Backhoe robot = Backhoe::from_urdf_string(text, "bad_nominal.urdf");
    EXPECT_THAT([&] { controller_nominal_pose(robot, ControllerSettings{}); },
                ::testing::ThrowsMessage<RobotModelError>(
                    AllOf(HasSubstr("bad_nominal.urdf:"), HasSubstr("nominal_joints"))))
        << bad;
  }
}

TEST(SimModel, GravityTorquesHoldTheArmInBullet) {
  // Feedforward alone (no PID) must nearly hold the unloaded arm: the model and Bullet agree.
  const Backhoe robot = testing::shipped_backhoe();
  const Scene scene = loading_scene();
  const Eigen::Vector4d q0 = deg(0, 30, 90, 30);
  SimWorld world(robot, scene, SimSettings{}, q0);
  for (int k = 0; k < 60; ++k) world.step(gravity_torques(robot, scene.robot.X_WB, world.q()));
  EXPECT_LT((world.q() - q0).cwiseAbs().maxCoeff(), 0.01);
  SimWorld falling(robot, scene, SimSettings{}, q0);
  for (int k = 0; k < 60; ++k) falling.step(Eigen::Vector4d::Zero());
  EXPECT_GT((falling.q() - q0).cwiseAbs().maxCoeff(), 0.05);  // without it the arm drops
}

TEST(SimModel, MassMatrixMatchesBulletForwardDynamics) {
  // The computed-torque feedforward's model against Bullet's articulated-body dynamics: the
  // torque M(q) qdd + g(q) applied to the arm at rest gives Bullet's joint acceleration qdd.
  const Backhoe robot = testing::shipped_backhoe();
  const Scene scene = loading_scene();
  const Eigen::Vector4d q0 = deg(20, 30, 90, 30);
  const Eigen::Matrix4d M = mass_matrix(robot, q0);
  EXPECT_LT((M - M.transpose()).norm(), 1e-9 * M.norm());
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d>(M).eigenvalues().minCoeff(), 0.0);
  // The diagonal is the inertia about each joint with the distal joints locked.
  const Eigen::Vector4d J = joint_inertias(robot, q0, 0.0);
  for (int j = 0; j < 4; ++j) EXPECT_NEAR(M(j, j), J(j), 1e-6 * J(j)) << "joint " << j;
  const Eigen::Vector4d qdd(0.2, 0.15, -0.3, 0.6);
  SimWorld world(robot, scene, SimSettings{}, q0);
  const Eigen::Vector4d tau = M * qdd + gravity_torques(robot, scene.robot.X_WB, q0);
  ASSERT_TRUE((tau.cwiseAbs().array() < world.effort_limits().array()).all()) << tau.transpose();
  world.step(tau);
  const Eigen::Vector4d measured = world.qd() / SimSettings{}.time_step_s;
  for (int j = 0; j < 4; ++j) {
    EXPECT_NEAR(measured(j), qdd(j), 0.03 * qdd.cwiseAbs().maxCoeff()) << "joint " << j;
  }
  // Without the inertial term the same step barely moves the arm.
  SimWorld still(robot, scene, SimSettings{}, q0);
  still.step(gravity_torques(robot, scene.robot.X_WB, q0));
  EXPECT_LT((still.qd() / SimSettings{}.time_step_s).cwiseAbs().maxCoeff(), 0.05);
}

TEST(SimModel, CoriolisTorquesArePowerFree) {
  // With C from the Christoffel symbols, Mdot - 2C is skew: qd . (Mdot qd - 2 C qd) = 0, and the
  // term vanishes at rest and is quadratic in qd.
  const Backhoe robot = testing::shipped_backhoe();
  const Eigen::Vector4d q = deg(10, 20, 80, 10), qd(0.5, -0.3, 0.4, 0.8);
  const Eigen::Vector4d c = coriolis_torques(robot, q, qd);
  const double h = 1e-6;
  const Eigen::Matrix4d M_dot =
      (mass_matrix(robot, q + h * qd) - mass_matrix(robot, q - h * qd)) / (2 * h);
  EXPECT_GT(c.norm(), 1.0);  // real centrifugal torques of a 20 t arm [N m]
  EXPECT_NEAR(qd.dot(M_dot * qd - 2.0 * c), 0.0, 1e-4 * std::abs(qd.dot(M_dot * qd)) + 1e-3);
  EXPECT_LT(coriolis_torques(robot, q, Eigen::Vector4d::Zero()).norm(), 1e-9);
  EXPECT_LT((coriolis_torques(robot, q, 2.0 * qd) - 4.0 * c).norm(), 1e-4 * c.norm());
}

TEST(Execute, ABucketOpeningOnPlusZIsFilledAndKeepsItsSoil) {
  const Backhoe robot = test_robot("bucket_opening_up.urdf");
  const Scene scene = loading_scene();
  const Trajectory traj = moves({deg(0, 30, 90, 30), deg(-60, 30, 90, 30)}, {5.0});
  const ExecutionResult r = execute(robot, scene, traj, {}, SimSettings{}, 7);
  EXPECT_GT(r.report.particle_count, 100);
  EXPECT_GE(kept_fraction(r), 0.98);
  EXPECT_GT(r.report.in_bucket_volume_m3, 0.35);
  EXPECT_EQ(r.report.failure, FailureMode::kNone) << to_string(r.report.failure);
}

TEST(Execute, AFillThatRollsOffIsAnEmptyBucketFailure) {
  // A loaded carry with the bucket held mouth down (psi ~ 160 deg): nothing stays in it.
  const Backhoe robot = testing::shipped_backhoe();
  const Scene scene = loading_scene();
  const Trajectory traj = moves({deg(0, 30, 50, -60), deg(0, 30, 50, -60)}, {1.0});
  const ExecutionReport r = execute(robot, scene, traj, {}, SimSettings{}, 7).report;
  EXPECT_EQ(r.particle_count, 0);
  EXPECT_EQ(r.in_bucket_volume_m3, 0.0);
  EXPECT_EQ(r.failure, FailureMode::kEmptyBucket);
  EXPECT_STREQ(to_string(r.failure), "empty bucket");
}

// The physics checks over every shipped robot (scenes/robots/*.urdf) and
// tests/data/urdf/backhoe_reframed.urdf (the shipped machine with its bucket frame turned, a ROS
// tip frame, boom and stick axes reversed). The shipped robot's poses are carried over by their
// task pose scaled to the robot's size: the tip's distance from the swing axis and its height
// above the boom pivot in the ratio of the max reaches, psi unchanged (identity for the shipped
// robot and its reframed copy). Each robot runs with its own controller design pose
// (controller_nominal_pose), as every trial does.
class SoilPhysics : public ::testing::TestWithParam<std::string> {
 protected:
  Backhoe robot() const { return Backhoe::from_urdf_file(GetParam()); }
  static double boom_pivot_height(const Backhoe& r) {
    return r.forward_kinematics(Eigen::Vector4d::Zero())[static_cast<int>(LinkId::kBoom)]
        .translation()
        .z();
  }
  // The joints of `r` for the shipped robot's joints q (the same psi, the tip scaled).
  static Eigen::Vector4d on(const Backhoe& r, const Eigen::Vector4d& q) {
    const Backhoe shipped = testing::shipped_backhoe();
    const double scale = r.max_reach() / shipped.max_reach();
    TaskPose pose = shipped.task_pose(q);
    pose.p.head<2>() *= scale;
    pose.p.z() = boom_pivot_height(r) + scale * (pose.p.z() - boom_pivot_height(shipped));
    const IkResult ik = r.inverse_kinematics(pose);
    EXPECT_TRUE(ik.ok()) << ik.message;
    EXPECT_LT((r.task_pose(ik.q).p - pose.p).norm(), 1e-6);
    EXPECT_NEAR(wrap_angle(r.task_pose(ik.q).psi - pose.psi), 0.0, 1e-6);
    return ik.q;
  }
  // The particle count a filled bucket of `r` starts with (SoilSettings: fill level x struck
  // volume x packing over the sphere volume).
  static double filled_count(const Backhoe& r) {
    const SoilSettings soil;
    return soil.fill_level * bucket_struck_volume(r) * soil.packing_fraction /
           (4.0 / 3.0 * M_PI * std::pow(soil.particle_radius_m, 3));
  }
  // Each robot runs with its own controller design pose (controller_nominal_pose), as every
  // trial does; backhoe_reframed, the shipped machine, with the shipped one's carried over.
  SimSettings settings_for(const Backhoe& r) const {
    SimSettings s;
    if (testing::file_stem(GetParam()) == "backhoe_reframed") {
      s.control.nominal_q =
          on(r, controller_nominal_pose(testing::shipped_backhoe(), ControllerSettings{}));
    }
    return s;
  }
  // A fast swing with the bucket level and tilted 25 deg towards the cutting edge. For the
  // shipped robot 70 deg in 2.6 s (peak 0.85 rad/s, tip 5.1 m out); for another the same peak
  // tangential acceleration of the tip (a minimum-jerk move of D in T peaks at 5.77 D / T^2),
  // over a shorter swing where 95 % of its swing rate limit cannot give that over 70 deg (the
  // peak rate is 1.875 D / T).
  double swing_spill(double tilt_deg) const {
    const Backhoe r = robot();
    const Scene scene = loading_scene();
    const Eigen::Vector4d q0 = on(r, deg(0, 30, 90, 30 + tilt_deg));
    const double radius_ship =
        testing::shipped_backhoe().task_pose(deg(0, 30, 90, 30 + tilt_deg)).p.head<2>().norm();
    const double tip_accel = 5.77 * 70.0 * kDeg / (2.6 * 2.6) * radius_ship;
    const double alpha = tip_accel / r.task_pose(q0).p.head<2>().norm();
    const double rate = 0.95 * r.limits()[0].velocity_rad_s;
    double swing = 70.0 * kDeg, duration = std::sqrt(5.77 * swing / alpha);
    if (1.875 * swing / duration > rate) {
      swing = 5.77 * rate * rate / (1.875 * 1.875 * alpha);
      duration = 1.875 * swing / rate;
    }
    duration = std::round(duration * 1000.0) / 1000.0;  // the shipped robot's 2.6 s exactly
    Eigen::Vector4d q1 = q0;
    q1(0) += swing;
    const Trajectory traj = moves({q0, q1}, {duration});
    return execute(r, scene, traj, {}, settings_for(r), 11).report.spill_fraction;
  }
};

TEST_P(SoilPhysics, LevelCarryKeepsTheSoil) {
  const Backhoe robot = this->robot();
  const Scene scene = loading_scene();
  // A 60 deg swing at a level bucket over 5 s (peak 0.39 rad/s, below half the swing limit).
  const Trajectory traj =
      moves({on(robot, deg(0, 30, 90, 30)), on(robot, deg(-60, 30, 90, 30))}, {5.0});
  const ExecutionResult r = execute(robot, scene, traj, {}, settings_for(robot), 7);
  EXPECT_GT(r.report.particle_count, 0.8 * filled_count(robot));
  EXPECT_GE(kept_fraction(r), 0.98);
  EXPECT_LE(r.report.spill_fraction, 0.02);
  EXPECT_LT(r.report.tracking_max_rad, 0.05);
  EXPECT_FALSE(r.report.executed_collision);
  EXPECT_GT(r.report.energy_j, 0.0);
  EXPECT_GE(r.report.cycle_time_s, 5.0);
  EXPECT_GT(r.report.min_clearance_m, 0.1);
  EXPECT_EQ(r.report.failure, FailureMode::kNone) << to_string(r.report.failure);
}

TEST_P(SoilPhysics, DumpReleasesTheSoil) {
  const Backhoe robot = this->robot();
  const Scene scene = loading_scene();
  // Open the bucket from level to psi = 140 deg (stick out, bucket uncurled) over 4 s.
  const Trajectory traj =
      moves({on(robot, deg(0, 30, 90, 30)), on(robot, deg(0, 30, 50, -60))}, {4.0});
  ExecutionPhase dump;
  dump.name = "dump";
  dump.kind = PhaseKind::kDump;
  dump.loaded = true;
  dump.t_start_s = 0.0;
  dump.t_end_s = traj.end_time();
  const ExecutionResult r = execute(robot, scene, traj, {dump}, settings_for(robot), 7);
  EXPECT_GT(r.report.particle_count, 0.8 * filled_count(robot));
  EXPECT_LE(kept_fraction(r), 0.10);
  EXPECT_EQ(r.report.spill_fraction, 0.0);  // released in the dump phase: not spill
}

TEST_P(SoilPhysics, TiltedFastSwingSpillsMoreThanLevel) {
  const double level = swing_spill(0.0);
  const double tilted = swing_spill(25.0);
  EXPECT_GT(tilted, level + 0.05) << "level " << level << ", tilted " << tilted;
}

std::vector<std::string> physics_robots() {
  std::vector<std::string> files = testing::shipped_robot_files();
  files.push_back(std::string(BACKHOE_TEST_DATA_DIR) + "/urdf/backhoe_reframed.urdf");
  return files;
}

INSTANTIATE_TEST_SUITE_P(Robots, SoilPhysics, ::testing::ValuesIn(physics_robots()),
                         [](const ::testing::TestParamInfo<std::string>& p) {
                           return testing::file_stem(p.param);
                         });

TEST(Execute, JointStepResponseSettles) {
  // A 0.05 rad step of the reference of each joint in turn, loaded bucket at the carry pose:
  // settles (within 2% of the step) in the time the triple pole predicts, with bounded overshoot.
  const Backhoe robot = testing::shipped_backhoe();
  const Scene scene = loading_scene();
  SimSettings settings;
  const Eigen::Vector4d q0 = deg(0, 30, 90, 30);
  for (int j = 0; j < 4; ++j) {
    SimWorld world(robot, scene, settings, q0);
    JointController pid(robot, scene.robot.X_WB, settings, world.effort_limits(), 0.0);
    const double dt = settings.time_step_s;
    for (int k = 0; k < 120; ++k)
      world.step(pid.update(q0, Eigen::Vector4d::Zero(), world.q(), world.qd(), dt));
    Eigen::Vector4d q_ref = world.q();
    const double start = q_ref(j);
    q_ref(j) += 0.05;
    double overshoot = 0.0, settled_at = -1.0;
    const double w = settings.control.bandwidth_rad_s(j);
    for (int k = 0; k < static_cast<int>(12.0 / w / dt); ++k) {
      world.step(pid.update(q_ref, Eigen::Vector4d::Zero(), world.q(), world.qd(), dt));
      const double y = (world.q()(j) - start) / 0.05;
      overshoot = std::max(overshoot, y - 1.0);
      if (std::abs(y - 1.0) > 0.02)
        settled_at = -1.0;
      else if (settled_at < 0)
        settled_at = (k + 1) * dt;
    }
    std::cout << robot.joint_names()[j] << ": settled (2%) in " << settled_at << " s, overshoot "
              << 100 * overshoot << "%\n";
    // (s + w)^3 with the PID zero at -w/3, plus the URDF joint damping: measured 2% settling
    // 7.9/w (swing) .. 9.7/w (bucket), overshoot 23..25% (core/sim/README.md).
    EXPECT_GT(settled_at, 0.0) << "joint " << j;
    EXPECT_LT(settled_at, 10.5 / w) << "joint " << j;
    EXPECT_LT(overshoot, 0.30) << "joint " << j;
    EXPECT_GT(overshoot, 0.10) << "joint " << j;  // a real PID zero, not a critically damped fake
  }
}

TEST(Execute, InertialFeedforwardTightensTracking) {
  // A swing, boom and bucket move within every torque limit (swing peak 0.38 rad/s^2, 4.4e4 of
  // 7e4 N m): the computed-torque feedforward removes most of the PID's tracking error.
  const Backhoe robot = testing::shipped_backhoe();
  const Scene scene = loading_scene();
  const Trajectory traj = moves({deg(0, 30, 90, 30), deg(-60, 20, 80, 20)}, {4.0});
  SimSettings pid_only;
  pid_only.control.inertial_feedforward = false;
  const ExecutionReport off = execute(robot, scene, traj, {}, pid_only, 11).report;
  const ExecutionReport on = execute(robot, scene, traj, {}, SimSettings{}, 11).report;
  std::cout << "tracking max: PID only " << off.tracking_max_rad << " rad, with feedforward "
            << on.tracking_max_rad << " rad; rms " << off.tracking_rms_rad << " / "
            << on.tracking_rms_rad << " rad\n";
  EXPECT_LT(on.tracking_max_rad, 0.5 * off.tracking_max_rad);
  EXPECT_LT(on.tracking_rms_rad, 0.5 * off.tracking_rms_rad);
  EXPECT_EQ(on.saturation_fraction.maxCoeff(), 0.0);
  EXPECT_LT(on.peak_torque_ratio.maxCoeff(), 1.0);
  EXPECT_GT(on.peak_torque_ratio(0), 0.2);  // the swing works
}

TEST(Execute, HoldingStillKeepsTrackingBounded) {
  const Backhoe robot = testing::shipped_backhoe();
  const Scene scene = loading_scene();
  const Trajectory traj = moves({deg(0, 30, 90, 30), deg(0, 30, 90, 30)}, {3.0});
  const ExecutionResult r = execute(robot, scene, traj, {}, SimSettings{}, 3);
  EXPECT_LT(r.report.tracking_max_rad, 0.01);
  EXPECT_LT(r.report.tracking_rms_rad, 0.003);
}

TEST(Execute, TrajectoryThroughTheTruckWallReportsAContact) {
  const Backhoe robot = testing::shipped_backhoe();
  const Scene scene = loading_scene();
  // The truck stands at swing -90 deg; a low reach swung through it.
  const Trajectory traj = moves({deg(-40, 25, 70, 30), deg(-110, 25, 70, 30)}, {4.0});
  const ExecutionResult r = execute(robot, scene, traj, {}, SimSettings{}, 5);
  ASSERT_TRUE(r.report.executed_collision);
  EXPECT_EQ(r.report.failure, FailureMode::kCollision);
  bool truck = false;
  for (const SimContact& c : r.report.contacts) truck = truck || c.other == "truck";
  EXPECT_TRUE(truck);
  EXPECT_EQ(r.report.min_clearance_m, 0.0);
}

TEST(Execute, SameSeedSameReport) {
  const Backhoe robot = testing::shipped_backhoe();
  const Scene scene = loading_scene();
  const Trajectory traj = moves({deg(0, 30, 90, 30), deg(-40, 35, 85, 25)}, {3.0});
  const ExecutionReport a = execute(robot, scene, traj, {}, SimSettings{}, 42).report;
  const ExecutionReport b = execute(robot, scene, traj, {}, SimSettings{}, 42).report;
  EXPECT_EQ(a.spill_fraction, b.spill_fraction);
  EXPECT_EQ(a.tracking_rms_rad, b.tracking_rms_rad);
  EXPECT_EQ(a.tracking_max_rad, b.tracking_max_rad);
  EXPECT_EQ(a.energy_j, b.energy_j);
  EXPECT_EQ(a.cycle_time_s, b.cycle_time_s);
  EXPECT_EQ(a.min_clearance_m, b.min_clearance_m);
  EXPECT_EQ(a.particle_count, b.particle_count);
  EXPECT_EQ(a.contacts.size(), b.contacts.size());
  EXPECT_EQ(a.steps, b.steps);
}

// The clearance samples' skip (issue 21) rests on this bound: no collision-shape point moves
// farther than sum_j |dq_j| bound_j between two configurations.
TEST(JointReachBounds, NoShapePointMovesFartherThanTheBound) {
  const Backhoe robot = testing::shipped_backhoe();
  const Eigen::Vector4d bound = joint_reach_bounds(robot);
  ASSERT_TRUE(bound.allFinite()) << bound.transpose();
  EXPECT_GT(bound(0), 5.0);  // the swing moves the whole arm, metres from its axis
  EXPECT_GE(bound(0), bound(1));
  uint64_t state = 21;
  const auto uniform = [&state]() {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(state >> 11) / 9007199254740992.0;
  };
  const auto random_q = [&]() {
    Eigen::Vector4d q;
    for (int j = 0; j < kNumJoints; ++j) {
      const JointLimits& l = robot.limits()[j];
      q(j) = l.lower_rad + uniform() * (l.upper_rad - l.lower_rad);
    }
    return q;
  };
  double tightest = 0.0;  // the largest displacement over its bound seen
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector4d qa = random_q();
    // Near pairs (one sample apart) and far ones.
    const Eigen::Vector4d qb = trial % 2 ? random_q() : Eigen::Vector4d(qa + 0.05 * random_q());
    const LinkPoses Xa = robot.forward_kinematics(qa), Xb = robot.forward_kinematics(qb);
    const double allowed = (qb - qa).cwiseAbs().dot(bound);
    for (const LinkShape& shape : robot.collision_shapes()) {
      if (shape.type != LinkShape::Type::kBox) continue;
      const int k = static_cast<int>(shape.link);
      for (int c = 0; c < 8; ++c) {
        const Eigen::Vector3d corner_S(((c & 1) ? 0.5 : -0.5) * shape.size.x(),
                                       ((c & 2) ? 0.5 : -0.5) * shape.size.y(),
                                       ((c & 4) ? 0.5 : -0.5) * shape.size.z());
        const Eigen::Vector3d p_L = shape.X_LS * corner_S;
        const double moved = (Xb[k] * p_L - Xa[k] * p_L).norm();
        EXPECT_LE(moved, allowed + 1e-9) << shape.name << " corner " << c;
        if (allowed > 0) tightest = std::max(tightest, moved / allowed);
      }
    }
  }
  EXPECT_GT(tightest, 0.3) << "the bound is far looser than it needs to be";
}

// Skipping the clearance samples that cannot lower the minimum leaves every result as it is;
// the profile accounts for the execution's CPU time and the samples.
TEST(Execute, SkippedClearanceSamplesLeaveTheReportAsItIs) {
  const Backhoe robot = testing::shipped_backhoe();
  const Scene scene = loading_scene();
  // Towards the truck (it stands at swing -90 deg) and back: the clearance falls, then rises.
  const Trajectory traj =
      moves({deg(0, 30, 90, 30), deg(-60, 35, 85, 25), deg(0, 30, 90, 30)}, {3.0, 3.0});
  SimSettings every;
  every.skip_bounded_clearance = false;
  const ExecutionResult a = execute(robot, scene, traj, {}, every, 12);
  const ExecutionResult b = execute(robot, scene, traj, {}, SimSettings{}, 12);
  ASSERT_TRUE(std::isfinite(a.report.min_clearance_m));
  EXPECT_EQ(a.report.min_clearance_m, b.report.min_clearance_m);
  EXPECT_EQ(a.report.spill_fraction, b.report.spill_fraction);
  EXPECT_EQ(a.report.tracking_max_rad, b.report.tracking_max_rad);
  EXPECT_EQ(a.report.energy_j, b.report.energy_j);
  EXPECT_EQ(a.report.steps, b.report.steps);
  EXPECT_EQ(a.profile.clearance_skipped, 0);
  EXPECT_GT(b.profile.clearance_skipped, 0);
  EXPECT_EQ(a.profile.clearance_queries, b.profile.clearance_queries + b.profile.clearance_skipped);
  // One sample per 0.1 s of the measured steps (trajectory and settling).
  EXPECT_NEAR(a.profile.clearance_queries, b.report.cycle_time_s / 0.1, 2.0);
  for (const ExecutionResult* r : {&a, &b}) {
    const ExecutionProfile& p = r->profile;
    EXPECT_GT(p.physics_s, 0.0);
    EXPECT_GT(p.clearance_s, 0.0);
    EXPECT_GT(p.setup_s, 0.0);
    EXPECT_EQ(p.loop_s, 0.0);
    EXPECT_EQ(p.soil_s, 0.0);  // a filled run cuts nothing
    const double stages = p.setup_s + p.physics_s + p.soil_s + p.control_s + p.contacts_s +
                          p.clearance_s + p.particles_s;
    EXPECT_LE(stages, p.total_s + 1e-6);
    EXPECT_GT(stages, 0.5 * p.total_s);  // the stages are most of it
  }
}

// The trial's exact world (the one it scored its paths on) as the clearance world: the same
// report as with the execution's own, none of its BVHs built again; with the fast checker's
// lower bound, fewer exact queries and the same minimum; a world of another base pose is
// refused, naming the world.
TEST(Execute, AGivenClearanceWorldGivesTheSameReport) {
  const Backhoe robot = testing::shipped_backhoe();
  const Scene scene = loading_scene();
  for (const Obstacle& o : scene.obstacles) ASSERT_FALSE(o.moves()) << o.name;
  const Trajectory traj =
      moves({deg(0, 30, 90, 30), deg(-60, 35, 85, 25), deg(0, 30, 90, 30)}, {3.0, 3.0});
  const FclSceneWorld exact(robot, scene);
  const ExecutionResult own = execute(robot, scene, traj, {}, SimSettings{}, 12);
  const ExecutionResult given = execute(robot, scene, traj, {}, SimSettings{}, 12, nullptr, &exact);
  ASSERT_TRUE(std::isfinite(own.report.min_clearance_m));
  EXPECT_EQ(own.report.min_clearance_m, given.report.min_clearance_m);
  EXPECT_EQ(own.report.energy_j, given.report.energy_j);
  EXPECT_EQ(own.report.spill_fraction, given.report.spill_fraction);
  EXPECT_EQ(own.report.steps, given.report.steps);
  EXPECT_EQ(own.profile.clearance_queries, given.profile.clearance_queries);
  EXPECT_EQ(own.profile.clearance_skipped, given.profile.clearance_skipped);
  // The fast checker on the oracle map bounds the clearance from below: fewer exact queries,
  // the same minimum to the bit.
  const FastWorld fast(robot, scene.robot.X_WB, oracle_voxel_map(scene, 0.1));
  const ExecutionResult bounded =
      execute(robot, scene, traj, {}, SimSettings{}, 12, nullptr, &exact, &fast);
  EXPECT_EQ(own.report.min_clearance_m, bounded.report.min_clearance_m);
  EXPECT_EQ(own.report.energy_j, bounded.report.energy_j);
  EXPECT_LT(bounded.profile.clearance_queries, own.profile.clearance_queries);
  EXPECT_EQ(bounded.profile.clearance_queries + bounded.profile.clearance_skipped,
            own.profile.clearance_queries + own.profile.clearance_skipped);
  Eigen::Isometry3d X_WB = scene.robot.X_WB;
  X_WB.translate(Eigen::Vector3d(0.5, 0.0, 0.0));
  const FclSceneWorld moved(robot, X_WB, scene_meshes(scene));
  try {
    execute(robot, scene, traj, {}, SimSettings{}, 12, nullptr, &moved);
    FAIL() << "a clearance world of another base pose was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("clearance world 'exact'"));
    EXPECT_THAT(e.what(), HasSubstr("another robot or base pose"));
  }
}

// Hands over the segments after the first one at a time and records the frames it is given.
class SegmentFeed final : public ExecutionLoop {
 public:
  SegmentFeed(std::vector<Trajectory> rest, double period_s)
      : rest_(std::move(rest)), period_s_(period_s) {}
  double frame_period_s() const override { return period_s_; }
  std::optional<Segment> on_frame(double t_s, const Eigen::Vector4d& q,
                                  const Eigen::Vector4d& /*qd*/) override {
    frame_t.push_back(t_s);
    frame_q.push_back(q);
    return std::nullopt;
  }
  std::optional<Segment> next_segment(double t_s, const Eigen::Vector4d& /*q*/,
                                      const Eigen::Vector4d& /*qd*/) override {
    asked_t.push_back(t_s);
    if (next_ >= rest_.size()) return std::nullopt;
    const size_t i = next_++;
    return Segment{rest_[i], i + 1};
  }
  std::vector<double> frame_t, asked_t;
  std::vector<Eigen::Vector4d> frame_q;

 private:
  std::vector<Trajectory> rest_;
  double period_s_;
  size_t next_ = 0;
};

// The one simulation carries on across phases: a carry, a swing and a dump handed over one at a
// time as the arm reaches each start give the report, the executed joints and the particles of
// executing the joined trajectory whole; the frames come at the sensor rate with the simulated
// (not the reference) joint state.
TEST(Execute, PhasesHandedOverInTheLoopGiveTheWholeTrajectorysRun) {
  const Backhoe robot = testing::shipped_backhoe();
  const Scene scene = loading_scene();
  const std::vector<Trajectory> segments = {
      moves({deg(0, 30, 90, 30), deg(-20, 35, 85, 25)}, {2.0}),
      moves({deg(-20, 35, 85, 25), deg(-40, 35, 85, 25)}, {2.0}),
      moves({deg(-40, 35, 85, 25), deg(-40, 30, 50, -60)}, {3.0})};
  Trajectory joined;
  std::vector<ExecutionPhase> phases;
  for (size_t i = 0; i < segments.size(); ++i) {
    const double t0 = joined.empty() ? 0.0 : joined.end_time();
    joined.append(segments[i]);
    ExecutionPhase p;
    p.name = "phase" + std::to_string(i);
    p.kind = i + 1 == segments.size() ? PhaseKind::kDump : PhaseKind::kCarry;
    p.loaded = true;
    p.t_start_s = t0;
    p.t_end_s = joined.end_time();
    phases.push_back(p);
  }
  const ExecutionResult whole = execute(robot, scene, joined, phases, SimSettings{}, 9);

  std::vector<ExecutionPhase> ahead = phases;
  for (size_t i = 1; i < ahead.size(); ++i) {
    ahead[i].t_start_s = ahead[i].t_end_s = std::numeric_limits<double>::infinity();
  }
  SegmentFeed feed({segments[1], segments[2]}, 0.5);
  const ExecutionResult looped = execute(robot, scene, segments[0], ahead, SimSettings{}, 9, &feed);

  const ExecutionReport& a = whole.report;
  const ExecutionReport& b = looped.report;
  EXPECT_GT(a.particle_count, 0);
  EXPECT_EQ(a.particle_count, b.particle_count);
  EXPECT_EQ(a.spill_fraction, b.spill_fraction);
  EXPECT_EQ(a.delivered_fraction, b.delivered_fraction);
  EXPECT_EQ(a.tracking_rms_rad, b.tracking_rms_rad);
  EXPECT_EQ(a.tracking_max_rad, b.tracking_max_rad);
  EXPECT_EQ(a.energy_j, b.energy_j);
  EXPECT_EQ(a.cycle_time_s, b.cycle_time_s);
  EXPECT_EQ(a.min_clearance_m, b.min_clearance_m);
  EXPECT_EQ(a.contacts.size(), b.contacts.size());
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_EQ(a.failure, b.failure);
  ASSERT_EQ(whole.executed.size(), looped.executed.size());
  EXPECT_EQ(whole.executed.ys(), looped.executed.ys());
  ASSERT_EQ(whole.particles.size(), looped.particles.size());
  EXPECT_EQ(whole.particles.back().p_W, looped.particles.back().p_W);

  // Asked at each segment's end (within a step), then once more to hear that it is complete.
  ASSERT_EQ(feed.asked_t.size(), 3u);
  const double dt = SimSettings{}.time_step_s;
  EXPECT_NEAR(feed.asked_t[0], phases[0].t_end_s, 1.5 * dt);
  EXPECT_NEAR(feed.asked_t[1], phases[1].t_end_s, 1.5 * dt);
  EXPECT_NEAR(feed.asked_t[2], phases[2].t_end_s, 1.5 * dt);
  // A frame every 0.5 s of the 7 s reference, the first at the first step.
  ASSERT_EQ(feed.frame_t.size(), 15u);
  EXPECT_NEAR(feed.frame_t[0], dt, 1e-9);
  double max_lag = 0.0;
  for (size_t f = 0; f < feed.frame_t.size(); ++f) {
    if (f > 0) {
      EXPECT_NEAR(feed.frame_t[f] - feed.frame_t[f - 1], 0.5, 1.5 * dt);  // the next step on
    }
    // The simulated joints at that instant: the executed record's sample, not the reference.
    const Eigen::VectorXd& ts = looped.executed.ts();
    const auto at = std::find(ts.data(), ts.data() + ts.size(), feed.frame_t[f]) - ts.data();
    ASSERT_LT(at, ts.size()) << "frame " << f << " at t " << feed.frame_t[f];
    EXPECT_EQ(Eigen::Vector4d(looped.executed.ys().row(at).transpose()), feed.frame_q[f]);
    Eigen::VectorXd ref;
    joined.evaluate(feed.frame_t[f], &ref);
    max_lag = std::max(max_lag, (ref - feed.frame_q[f]).cwiseAbs().maxCoeff());
  }
  EXPECT_GT(max_lag, 0.0);
}

// Replaces the reference once, at its `at`-th frame, with a stop along the reference's tangent
// followed by a move to `goal`, then hands nothing more over.
class ReplanAtFrame final : public ExecutionLoop {
 public:
  ReplanAtFrame(const Trajectory& reference, int at, const Eigen::Vector4d& goal)
      : reference_(reference), at_(at), goal_(goal) {}
  double frame_period_s() const override { return 0.25; }
  std::optional<Segment> on_frame(double t_s, const Eigen::Vector4d& /*q*/,
                                  const Eigen::Vector4d& /*qd*/) override {
    if (frames_++ != at_) return std::nullopt;
    replaced_at = t_s;
    replacement = stop_and_move(reference_, t_s, goal_);
    return Segment{replacement, 0};
  }
  std::optional<Segment> next_segment(double /*t_s*/, const Eigen::Vector4d& /*q*/,
                                      const Eigen::Vector4d& /*qd*/) override {
    return std::nullopt;
  }
  // From the reference's state at t: a 0.5 s linear velocity ramp to rest, then 2 s to goal.
  static Trajectory stop_and_move(const Trajectory& reference, double t,
                                  const Eigen::Vector4d& goal) {
    Eigen::VectorXd y, yd;
    reference.evaluate(t, &y, &yd);
    const double T = 0.5;
    const int n = 25;
    Eigen::VectorXd ts(n + 1);
    Eigen::MatrixXd Q(n + 1, 4), QD(n + 1, 4), QDD(n + 1, 4);
    for (int i = 0; i <= n; ++i) {
      const double tau = T * i / n;
      ts(i) = tau;
      Q.row(i) = (y + yd * tau - 0.5 * yd / T * tau * tau).transpose();
      QD.row(i) = (yd * (1.0 - tau / T)).transpose();
      QDD.row(i) = (-yd / T).transpose();
    }
    Trajectory out(ts, Q, QD, QDD);
    out.append(moves({Q.row(n).transpose(), goal}, {2.0}));
    return out;
  }
  double replaced_at = -1.0;
  Trajectory replacement;

 private:
  Trajectory reference_;
  int at_;
  Eigen::Vector4d goal_;
  int frames_ = 0;
};

// A replan mid-phase replaces the reference after the frame: the run is that of the reference
// up to the frame followed by the replacement (to within the rounding of the cut).
TEST(Execute, AReplanAtAFrameReplacesTheRestOfTheReference) {
  const Backhoe robot = testing::shipped_backhoe();
  const Scene scene = loading_scene();
  const Trajectory planned = moves({deg(0, 30, 90, 30), deg(-40, 35, 85, 25)}, {3.0});
  ExecutionPhase carry;
  carry.name = "carry";
  carry.loaded = true;
  carry.t_start_s = 0.0;
  carry.t_end_s = planned.end_time();
  ReplanAtFrame loop(planned, 4, deg(-10, 40, 80, 20));
  const ExecutionResult looped = execute(robot, scene, planned, {carry}, SimSettings{}, 4, &loop);
  ASSERT_GT(loop.replaced_at, 0.9);
  ASSERT_LT(loop.replaced_at, 1.1);
  Trajectory expected_ref = planned.until(loop.replaced_at);
  expected_ref.append(loop.replacement);
  ExecutionPhase expected_carry = carry;
  expected_carry.t_end_s = expected_ref.end_time();
  const ExecutionResult whole =
      execute(robot, scene, expected_ref, {expected_carry}, SimSettings{}, 4);
  EXPECT_NEAR(looped.report.cycle_time_s, whole.report.cycle_time_s, 0.05);
  EXPECT_GT(looped.report.cycle_time_s, planned.duration() + 0.4);  // the stop and the new move
  const Trajectory& a = looped.executed;
  const Trajectory& b = whole.executed;
  const Eigen::Index n = std::min(a.size(), b.size());
  ASSERT_GT(n, 300);
  EXPECT_LT((a.ys().topRows(n) - b.ys().topRows(n)).cwiseAbs().maxCoeff(), 1e-4);
  // Where the arm ended: the replacement's goal, not the planned end.
  const Eigen::Vector4d end = a.ys().row(a.size() - 1).transpose();
  EXPECT_LT((end - deg(-10, 40, 80, 20)).cwiseAbs().maxCoeff(), 0.02);
  EXPECT_GT((end - deg(-40, 35, 85, 25)).cwiseAbs().maxCoeff(), 0.3);
}

TEST(Validate, RejectsWrongRobotLimitsAndRates) {
  const Backhoe robot = testing::shipped_backhoe();
  Eigen::VectorXd ts(2);
  ts << 0.0, 1.0;
  Eigen::MatrixXd three(2, 3);
  three.setZero();
  EXPECT_THAT([&] { validate_trajectory(robot, Trajectory::from_positions(ts, three), "f.csv"); },
              ::testing::ThrowsMessage<TrajectoryError>(HasSubstr("3 dimensions, expected 4")));
  Eigen::MatrixXd q(2, 4);
  q.row(0) = deg(0, 30, 90, 30).transpose();
  q.row(1) = deg(0, 30, 170, 30).transpose();  // stick beyond 145 deg
  EXPECT_THAT([&] { validate_trajectory(robot, Trajectory::from_positions(ts, q), "f.csv"); },
              ::testing::ThrowsMessage<TrajectoryError>(AllOf(
                  HasSubstr("f.csv: row 2"), HasSubstr("joint 'stick'"), HasSubstr("limits"))));
  q.row(1) = deg(60, 30, 90, 30).transpose();  // 1.05 rad in 1 s, limit 0.9 rad/s
  EXPECT_THAT([&] { validate_trajectory(robot, Trajectory::from_positions(ts, q), "f.csv"); },
              ::testing::ThrowsMessage<TrajectoryError>(
                  AllOf(HasSubstr("row 2"), HasSubstr("joint 'swing'"), HasSubstr("rate limit"))));
  q.row(1) = deg(40, 30, 90, 30).transpose();
  EXPECT_NO_THROW(validate_trajectory(robot, Trajectory::from_positions(ts, q), "f.csv"));
}

TEST(Validate, TaskSpaceTrajectoriesGoThroughTheIk) {
  const Backhoe robot = testing::shipped_backhoe();
  const Eigen::Vector4d q0 = deg(0, 30, 90, 30), q1 = deg(10, 32, 88, 28);
  Eigen::VectorXd ts(2);
  ts << 0.0, 2.0;
  Eigen::MatrixXd y(2, 4);
  for (int i = 0; i < 2; ++i) {
    const TaskPose p = robot.task_pose(i ? q1 : q0);
    y.row(i) << p.p.x(), p.p.y(), p.p.z(), p.psi;
  }
  const Trajectory joint = validate_trajectory(
      robot, Trajectory::from_positions(ts, y, Trajectory::Space::kTask), "task.csv");
  EXPECT_EQ(joint.space(), Trajectory::Space::kJoint);
  EXPECT_LT((joint.ys().row(1).transpose() - q1).norm(), 1e-6);
  y(1, 0) = 40.0;  // out of reach
  EXPECT_THAT(
      [&] {
        validate_trajectory(robot, Trajectory::from_positions(ts, y, Trajectory::Space::kTask),
                            "task.csv");
      },
      ::testing::ThrowsMessage<TrajectoryError>(HasSubstr("row 2")));
}

}  // namespace
}  // namespace backhoe
