// Forward/inverse kinematics and Jacobians of the backhoe model, over the shipped robots and a
// generic test arm written with unusual URDF conventions.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "core/robot/backhoe.h"

namespace backhoe {
namespace {

using ::testing::HasSubstr;

constexpr double kPi = 3.14159265358979323846;
double deg(double d) { return d * kPi / 180.0; }

const Backhoe& big_backhoe() {
  static const Backhoe robot =
      Backhoe::from_urdf_file(std::string(BACKHOE_SCENES_DIR) + "/robots/backhoe.urdf");
  return robot;
}
const Backhoe& compact_backhoe() {
  static const Backhoe robot =
      Backhoe::from_urdf_file(std::string(BACKHOE_SCENES_DIR) + "/robots/compact_backhoe.urdf");
  return robot;
}

/// Every URDF in scenes/robots (sorted), then the generic test arm.
std::vector<std::string> kinematics_robots() {
  std::vector<std::string> files;
  for (const auto& entry :
       std::filesystem::directory_iterator(std::string(BACKHOE_SCENES_DIR) + "/robots")) {
    if (entry.path().extension() == ".urdf") files.push_back(entry.path().string());
  }
  std::sort(files.begin(), files.end());
  files.push_back(std::string(BACKHOE_TEST_DATA_DIR) + "/urdf/generic_arm.urdf");
  return files;
}

/// The robot of a URDF path, loaded once.
const Backhoe& robot_at(const std::string& path) {
  static std::mutex mutex;
  static std::map<std::string, std::unique_ptr<Backhoe>> robots;
  std::lock_guard<std::mutex> lock(mutex);
  auto& robot = robots[path];
  if (!robot) robot = std::make_unique<Backhoe>(Backhoe::from_urdf_file(path));
  return *robot;
}

Eigen::Vector4d sample_in_limits(const Backhoe& robot, std::mt19937_64& rng) {
  Eigen::Vector4d q;
  for (int i = 0; i < kNumJoints; ++i) {
    std::uniform_real_distribution<double> u(robot.limits()[i].lower_rad,
                                             robot.limits()[i].upper_rad);
    q[i] = u(rng);
  }
  return q;
}

/// psi measured from the FK geometry alone: the chord from the tip to the bucket pivot in the arm
/// plane, from the plane's forward horizontal direction (up x boom axis), positive up.
double psi_from_geometry(const Backhoe& robot, const Eigen::Vector4d& q) {
  const Eigen::Matrix<double, 6, 4> J = robot.geometric_jacobian(q, LinkId::kBoom);
  const Eigen::Vector3d a2 = J.block<3, 1>(3, 1);  // boom axis in the base frame
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d e_r = up.cross(a2).normalized();
  const LinkPoses X = robot.forward_kinematics(q);
  // Forward is towards the arm (the stick pivot with only the swing turned), whichever way the
  // boom axis is declared.
  const Eigen::Vector3d to_stick =
      robot.forward_kinematics(Eigen::Vector4d(q(0), 0, 0, 0))[static_cast<int>(LinkId::kStick)]
          .translation() -
      robot.swing_axis_point();
  if (to_stick.dot(e_r) < 0) e_r = -e_r;
  const Eigen::Vector3d chord = X[static_cast<int>(LinkId::kBucket)].translation() -
                                X[static_cast<int>(LinkId::kBucketTip)].translation();
  return std::atan2(chord.dot(up), chord.dot(e_r));
}

double smallest_singular_value(const Eigen::Matrix4d& J) {
  return Eigen::JacobiSVD<Eigen::Matrix4d>(J).singularValues()(3);
}

class KinematicsTest : public ::testing::TestWithParam<std::string> {
 protected:
  const Backhoe& robot() const { return robot_at(GetParam()); }
};

TEST_P(KinematicsTest, FkIkRoundTripOverRandomConfigurations) {
  const Backhoe& r = robot();
  std::mt19937_64 rng(20240611);
  for (int n = 0; n < 10000; ++n) {
    const Eigen::Vector4d q = sample_in_limits(r, rng);
    const TaskPose pose = r.task_pose(q);
    const IkResult ik = r.inverse_kinematics(pose);
    ASSERT_TRUE(ik.ok()) << "sample " << n << ": " << to_string(ik.status) << ": " << ik.message
                         << "\nq = " << q.transpose();
    EXPECT_TRUE(r.within_limits(ik.q)) << ik.q.transpose();
    const TaskPose back = r.task_pose(ik.q);
    ASSERT_LT((back.p - pose.p).norm(), 1e-9)
        << "sample " << n << " q = " << q.transpose() << " ik = " << ik.q.transpose();
    ASSERT_LT(std::abs(wrap_angle(back.psi - pose.psi)), 1e-9) << "sample " << n;
  }
}

TEST_P(KinematicsTest, IkWithReferenceReturnsTheSampledConfiguration) {
  const Backhoe& r = robot();
  std::mt19937_64 rng(77);
  int checked = 0;
  for (int n = 0; n < 10000; ++n) {
    const Eigen::Vector4d q = sample_in_limits(r, rng);
    // Near a singularity (elbow straight, tip on the swing axis) q is not recoverable to 1e-9.
    if (smallest_singular_value(r.task_jacobian(q)) < 1e-2) continue;
    ++checked;
    const IkResult ik = r.inverse_kinematics(r.task_pose(q), q);
    ASSERT_TRUE(ik.ok()) << ik.message;
    ASSERT_LT(std::abs(wrap_angle(ik.q[0] - q[0])), 1e-9) << "sample " << n;
    ASSERT_LT((ik.q.tail<3>() - q.tail<3>()).cwiseAbs().maxCoeff(), 1e-9)
        << "sample " << n << " q = " << q.transpose() << " ik = " << ik.q.transpose();
  }
  EXPECT_GT(checked, 9500);
}

TEST_P(KinematicsTest, EverySolutionOfIkAllReachesThePose) {
  const Backhoe& r = robot();
  std::mt19937_64 rng(5);
  for (int n = 0; n < 2000; ++n) {
    const Eigen::Vector4d q = sample_in_limits(r, rng);
    const TaskPose pose = r.task_pose(q);
    const std::vector<Eigen::Vector4d> all = r.inverse_kinematics_all(pose);
    ASSERT_GE(all.size(), 1u);
    ASSERT_LE(all.size(), 4u);
    bool found_q = false;
    for (const Eigen::Vector4d& s : all) {
      for (int i = 0; i < kNumJoints; ++i) {
        EXPECT_GT(s[i], -kPi - 1e-12);
        EXPECT_LE(s[i], kPi + 1e-12);
      }
      const TaskPose back = r.task_pose(s);
      ASSERT_LT((back.p - pose.p).norm(), 1e-9) << "sample " << n << " s = " << s.transpose();
      ASSERT_LT(std::abs(wrap_angle(back.psi - pose.psi)), 1e-9);
      bool same = true;
      for (int i = 0; i < kNumJoints; ++i) same &= std::abs(wrap_angle(s[i] - q[i])) < 1e-6;
      found_q |= same;
    }
    if (smallest_singular_value(r.task_jacobian(q)) > 1e-2) {
      EXPECT_TRUE(found_q) << n;
    }
  }
}

TEST_P(KinematicsTest, IkWithoutReferencePicksTheSolutionNearestMidLimits) {
  const Backhoe& r = robot();
  std::mt19937_64 rng(99);
  Eigen::Vector4d mid, vel;
  for (int i = 0; i < kNumJoints; ++i) {
    mid[i] = 0.5 * (r.limits()[i].lower_rad + r.limits()[i].upper_rad);
    vel[i] = r.limits()[i].velocity_rad_s;
  }
  auto cost = [&](const Eigen::Vector4d& q) {
    Eigen::Vector4d d = q - mid;
    d[0] = wrap_angle(d[0]);
    return d.cwiseQuotient(vel).squaredNorm();
  };
  for (int n = 0; n < 500; ++n) {
    const TaskPose pose = r.task_pose(sample_in_limits(r, rng));
    const IkResult ik = r.inverse_kinematics(pose);
    ASSERT_TRUE(ik.ok());
    for (const Eigen::Vector4d& s : r.inverse_kinematics_all(pose)) {
      // All test robots have limits inside (-pi, pi], so the wrapped solutions are the
      // candidates IK chooses from.
      if (r.within_limits(s)) {
        EXPECT_LE(cost(ik.q), cost(s) + 1e-12);
      }
    }
  }
}

/// inverse_kinematics() as the general solver defines it, written again from the public API:
/// of the solutions inverse_kinematics_all() gives, each joint moved by the multiple of 2 pi
/// inside its limits nearest the reference, the one inside the limits with the smallest
/// velocity-weighted distance to `ref` (the first of equals). Empty when none is inside.
std::optional<Eigen::Vector4d> reference_ik(const Backhoe& r, const TaskPose& pose,
                                            const Eigen::Vector4d& ref) {
  std::optional<Eigen::Vector4d> best;
  double best_distance = 0.0;
  for (const Eigen::Vector4d& s : r.inverse_kinematics_all(pose)) {
    Eigen::Vector4d q;
    for (int i = 0; i < kNumJoints; ++i) {
      const double lo = r.limits()[i].lower_rad, hi = r.limits()[i].upper_rad;
      const double k_lo = std::ceil((lo - 1e-9 - s[i]) / (2 * kPi));
      const double k_hi = std::floor((hi + 1e-9 - s[i]) / (2 * kPi));
      q[i] = k_lo > k_hi
                 ? s[i]
                 : s[i] + std::clamp(std::round((ref[i] - s[i]) / (2 * kPi)), k_lo, k_hi) * 2 * kPi;
    }
    if (!r.within_limits(q)) continue;
    double distance = 0.0;
    for (int i = 0; i < kNumJoints; ++i) {
      const double dq = i == 0 ? wrap_angle(q[i] - ref[i]) : q[i] - ref[i];
      distance += std::pow(dq / r.limits()[i].velocity_rad_s, 2);
    }
    if (!best || distance < best_distance) {
      best = q;
      best_distance = distance;
    }
  }
  return best;
}

TEST_P(KinematicsTest, IkGivesTheGeneralSolversSolutionOnRandomPosesAndReferences) {
  // The IK drops the candidates the limits reject before computing their angles; its answers
  // must stay the general solver's. Configurations in and around the limits (joints exactly at
  // a limit a quarter of the time, a fifth of them beyond the limits), psi given modulo 2 pi,
  // references anywhere in the limits or none.
  const Backhoe& r = robot();
  std::mt19937_64 rng(424242);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int ok = 0, out_of_limits = 0;
  for (int n = 0; n < 20000; ++n) {
    Eigen::Vector4d q;
    const bool beyond = n % 5 == 4;
    for (int i = 0; i < kNumJoints; ++i) {
      const double lo = r.limits()[i].lower_rad, hi = r.limits()[i].upper_rad;
      const double u = unit(rng);
      const double span = beyond ? 1.3 : 1.0;
      q[i] = u < 0.125 ? lo : u < 0.25 ? hi : lo + (hi - lo) * (0.5 + span * (unit(rng) - 0.5));
    }
    TaskPose pose = r.task_pose(q);
    pose.psi += 2 * kPi * std::floor(3 * unit(rng) - 1);
    const bool with_ref = n % 3 != 0;
    Eigen::Vector4d ref;
    for (int i = 0; i < kNumJoints; ++i) {
      const double lo = r.limits()[i].lower_rad, hi = r.limits()[i].upper_rad;
      ref[i] = with_ref ? lo + (hi - lo) * unit(rng) : 0.5 * (lo + hi);
    }
    const IkResult ik = with_ref ? r.inverse_kinematics(pose, ref) : r.inverse_kinematics(pose);
    const std::optional<Eigen::Vector4d> expected = reference_ik(r, pose, ref);
    ASSERT_EQ(ik.ok(), expected.has_value())
        << "sample " << n << " q = " << q.transpose() << ": " << ik.message;
    if (!expected) {
      EXPECT_NE(ik.status, IkStatus::kOk);
      ++out_of_limits;
      continue;
    }
    ++ok;
    ASSERT_LT((ik.q - *expected).cwiseAbs().maxCoeff(), 1e-12)
        << std::setprecision(17) << "sample " << n << " q = " << q.transpose()
        << "\nik = " << ik.q.transpose() << "\nexpected = " << expected->transpose();
    const TaskPose back = r.task_pose(ik.q);
    ASSERT_LT((back.p - pose.p).norm(), 1e-9) << "sample " << n;
    ASSERT_LT(std::abs(wrap_angle(back.psi - pose.psi)), 1e-9) << "sample " << n;
  }
  // Both paths are exercised: solutions inside the limits and poses only reachable outside.
  EXPECT_GT(ok, 15000);
  EXPECT_GT(out_of_limits, 100);
}

TEST_P(KinematicsTest, PsiIsLinearAndMatchesTheTipFrame) {
  const Backhoe& r = robot();
  EXPECT_EQ(r.psi_coefficients()[0], 0.0);
  for (int i = 1; i < kNumJoints; ++i) EXPECT_EQ(std::abs(r.psi_coefficients()[i]), 1.0);
  std::mt19937_64 rng(11);
  for (int n = 0; n < 1000; ++n) {
    const Eigen::Vector4d q = sample_in_limits(r, rng);
    const double psi = r.task_pose(q).psi;
    EXPECT_NEAR(psi, r.psi_offset() + r.psi_coefficients().dot(q), 1e-12);
    EXPECT_NEAR(wrap_angle(psi - psi_from_geometry(r, q)), 0.0, 1e-9) << q.transpose();
  }
}

TEST_P(KinematicsTest, TaskJacobianMatchesCentralDifferences) {
  const Backhoe& r = robot();
  std::mt19937_64 rng(3);
  const double h = 1e-6;
  for (int n = 0; n < 200; ++n) {
    const Eigen::Vector4d q = sample_in_limits(r, rng);
    const Eigen::Matrix4d J = r.task_jacobian(q);
    for (int k = 0; k < kNumJoints; ++k) {
      Eigen::Vector4d dq = Eigen::Vector4d::Zero();
      dq[k] = h;
      const TaskPose plus = r.task_pose(q + dq), minus = r.task_pose(q - dq);
      const Eigen::Vector3d dp = (plus.p - minus.p) / (2 * h);
      const double dpsi = (plus.psi - minus.psi) / (2 * h);
      EXPECT_LT((J.block<3, 1>(0, k) - dp).norm(), 1e-6) << "joint " << k;
      EXPECT_NEAR(J(3, k), dpsi, 1e-6) << "joint " << k;
      EXPECT_EQ(J(3, k), r.psi_coefficients()[k]);
    }
  }
}

TEST_P(KinematicsTest, GeometricJacobianMatchesCentralDifferences) {
  const Backhoe& r = robot();
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> point(-1.0, 1.0);
  const double h = 1e-6;
  for (int n = 0; n < 100; ++n) {
    const Eigen::Vector4d q = sample_in_limits(r, rng);
    for (int l = 0; l < kNumLinks; ++l) {
      const LinkId link = static_cast<LinkId>(l);
      const Eigen::Vector3d p_L(point(rng), point(rng), point(rng));
      const Eigen::Matrix<double, 6, 4> J = r.geometric_jacobian(q, link, p_L);
      for (int k = 0; k < kNumJoints; ++k) {
        Eigen::Vector4d dq = Eigen::Vector4d::Zero();
        dq[k] = h;
        const Eigen::Isometry3d Xp = r.forward_kinematics(q + dq)[l];
        const Eigen::Isometry3d Xm = r.forward_kinematics(q - dq)[l];
        const Eigen::Vector3d v = (Xp * p_L - Xm * p_L) / (2 * h);
        // Angular velocity from R(q + h) R(q - h)^T = exp([w] 2h).
        const Eigen::AngleAxisd aa(Xp.linear() * Xm.linear().transpose());
        const Eigen::Vector3d w = aa.axis() * aa.angle() / (2 * h);
        EXPECT_LT((J.block<3, 1>(0, k) - v).norm(), 1e-6) << "link " << l << " joint " << k;
        EXPECT_LT((J.block<3, 1>(3, k) - w).norm(), 1e-6) << "link " << l << " joint " << k;
      }
    }
  }
}

TEST_P(KinematicsTest, TipStaysWithinMaxReach) {
  const Backhoe& r = robot();
  std::mt19937_64 rng(8);
  const Eigen::Vector3d a = r.swing_axis();
  for (int n = 0; n < 2000; ++n) {
    const Eigen::Vector4d q = sample_in_limits(r, rng);
    Eigen::Vector3d d = r.tip_pose(q).translation() - r.swing_axis_point();
    d -= a * a.dot(d);
    EXPECT_LE(d.norm(), r.max_reach() + 1e-9);
  }
}

TEST_P(KinematicsTest, PoseBeyondMaxReachIsUnreachable) {
  const Backhoe& r = robot();
  TaskPose pose;
  pose.p = r.swing_axis_point() + Eigen::Vector3d(r.max_reach() + 0.5, 0.0, 0.0);
  pose.psi = 1.0;
  const IkResult ik = r.inverse_kinematics(pose);
  EXPECT_EQ(ik.status, IkStatus::kUnreachable);
  EXPECT_THAT(ik.message, HasSubstr("unreachable"));
  EXPECT_THAT(ik.message, HasSubstr("beyond the maximum reach"));
  EXPECT_TRUE(r.inverse_kinematics_all(pose).empty());
}

TEST_P(KinematicsTest, NonFiniteInputIsInvalid) {
  const Backhoe& r = robot();
  std::mt19937_64 rng(1);
  const TaskPose pose = r.task_pose(sample_in_limits(r, rng));
  TaskPose nan_y = pose;
  nan_y.p.y() = std::numeric_limits<double>::quiet_NaN();
  IkResult ik = r.inverse_kinematics(nan_y);
  EXPECT_EQ(ik.status, IkStatus::kInvalidInput);
  EXPECT_THAT(ik.message, HasSubstr("p.y = nan"));
  TaskPose inf_psi = pose;
  inf_psi.psi = std::numeric_limits<double>::infinity();
  ik = r.inverse_kinematics(inf_psi);
  EXPECT_EQ(ik.status, IkStatus::kInvalidInput);
  EXPECT_THAT(ik.message, HasSubstr("psi = inf"));
  Eigen::Vector4d bad_ref = Eigen::Vector4d::Zero();
  bad_ref[2] = std::numeric_limits<double>::quiet_NaN();
  ik = r.inverse_kinematics(pose, bad_ref);
  EXPECT_EQ(ik.status, IkStatus::kInvalidInput);
  EXPECT_THAT(ik.message, HasSubstr("q_ref[2]"));
  EXPECT_TRUE(r.inverse_kinematics_all(nan_y).empty());
}

TEST_P(KinematicsTest, PoseFarBelowTheGroundIsUnreachable) {
  const Backhoe& r = robot();
  TaskPose pose;
  pose.p = r.swing_axis_point() + Eigen::Vector3d(1.5, 0.0, -3.0 * r.max_reach());
  pose.psi = deg(90);
  const IkResult ik = r.inverse_kinematics(pose);
  EXPECT_EQ(ik.status, IkStatus::kUnreachable) << ik.message;
  EXPECT_THAT(ik.message, HasSubstr("too far from"));
  EXPECT_THAT(ik.message, HasSubstr("p_BT = ("));
}

INSTANTIATE_TEST_SUITE_P(Robots, KinematicsTest, ::testing::ValuesIn(kinematics_robots()),
                         [](const ::testing::TestParamInfo<std::string>& p) {
                           return std::filesystem::path(p.param).stem().string();
                         });

// ---------------------------------------------------------------------------------------------
// The shipped 20 t backhoe: numbers and conventions.

TEST(BigBackhoe, PsiConventions) {
  const Backhoe& r = big_backhoe();
  EXPECT_EQ(r.psi_coefficients(), Eigen::Vector4d(0, 1, -1, -1));
  EXPECT_NEAR(r.psi_offset(), kPi / 2, 1e-12);

  auto mouth_B = [&](const Eigen::Vector4d& q) {
    // The mouth faces the bucket frame's -z side.
    return Eigen::Vector3d(
        -(r.forward_kinematics(q)[static_cast<int>(LinkId::kBucket)].linear().col(2)));
  };
  const Eigen::Vector4d carry(0, deg(30), deg(90), deg(30));
  EXPECT_NEAR(r.task_pose(carry).psi, 0.0, 1e-12);
  EXPECT_GT(mouth_B(carry).z(), 0.999);  // mouth up, bucket level
  const LinkPoses X_carry = r.forward_kinematics(carry);
  EXPECT_NEAR(X_carry[5].translation().z(), X_carry[4].translation().z(), 1e-9);

  const Eigen::Vector4d dig(0, deg(30), deg(90), deg(-60));
  EXPECT_NEAR(r.task_pose(dig).psi, deg(90), 1e-12);
  const LinkPoses X_dig = r.forward_kinematics(dig);
  // Teeth straight down: the tip is 1.5 m below the bucket pivot.
  EXPECT_NEAR((X_dig[5].translation() - X_dig[4].translation()).z(), -1.5, 1e-9);

  const Eigen::Vector4d dump(0, deg(50), deg(45), deg(-65));
  EXPECT_NEAR(r.task_pose(dump).psi, deg(160), 1e-12);
  EXPECT_LT(mouth_B(dump).z(), -0.9);  // mouth down

  for (const auto& q : {carry, dig, dump}) EXPECT_TRUE(r.within_limits(q));
}

TEST(BigBackhoe, ZeroConfigurationAndReach) {
  const Backhoe& r = big_backhoe();
  EXPECT_TRUE(r.swing_axis_point().isApprox(Eigen::Vector3d(0, 0, 1.0)));
  EXPECT_TRUE(r.swing_axis().isApprox(Eigen::Vector3d::UnitZ()));
  const LinkPoses X = r.forward_kinematics(Eigen::Vector4d::Zero());
  EXPECT_LT((X[2].translation() - Eigen::Vector3d(0.2, 0, 2.0)).norm(), 1e-12);  // boom foot
  EXPECT_LT((X[3].translation() - Eigen::Vector3d(5.9, 0, 2.0)).norm(), 1e-12);  // stick pivot
  EXPECT_LT((X[4].translation() - Eigen::Vector3d(8.8, 0, 2.0)).norm(), 1e-12);  // bucket pivot
  EXPECT_LT((X[5].translation() - Eigen::Vector3d(8.8, 0, 0.5)).norm(), 1e-12);  // tip
  EXPECT_NEAR(r.max_reach(), 0.2 + 5.7 + 2.9 + 1.5, 1e-12);
  // Positive boom raises the boom; positive swing turns left (counter-clockwise from above).
  EXPECT_GT(r.forward_kinematics(Eigen::Vector4d(0, 0.1, 0, 0))[3].translation().z(), 2.0);
  EXPECT_GT(r.forward_kinematics(Eigen::Vector4d(0.1, 0, 0, 0))[3].translation().y(), 0.0);
}

TEST(BigBackhoe, PoseNextToTheBoomFootIsTooClose) {
  const Backhoe& r = big_backhoe();
  const Eigen::Vector3d foot = r.forward_kinematics(Eigen::Vector4d::Zero())[2].translation();
  for (const double psi : {0.0, 1.0, 2.0, -2.0}) {
    const IkResult ik = r.inverse_kinematics(TaskPose{foot, psi});
    EXPECT_EQ(ik.status, IkStatus::kUnreachable);
    EXPECT_THAT(ik.message, HasSubstr("too close to"));
  }
}

TEST(BigBackhoe, InReachPoseBeyondTheBoomLimitIsOutOfLimits) {
  const Backhoe& r = big_backhoe();
  const Eigen::Vector4d q(0.3, deg(60), deg(100), deg(10));
  const IkResult ik = r.inverse_kinematics(r.task_pose(q));
  EXPECT_EQ(ik.status, IkStatus::kOutOfLimits) << ik.message;
  EXPECT_THAT(ik.message, HasSubstr("joint 'boom' = 60 deg"));
  EXPECT_THAT(ik.message, HasSubstr("upper limit 55 deg"));
  // Limits aside the pose is reachable.
  EXPECT_FALSE(r.inverse_kinematics_all(r.task_pose(q)).empty());
}

TEST(BigBackhoe, InReachPoseBeyondTheBucketLimitIsOutOfLimits) {
  const Backhoe& r = big_backhoe();
  const Eigen::Vector4d q(-1.0, deg(10), deg(80), deg(-75));
  const IkResult ik = r.inverse_kinematics(r.task_pose(q));
  EXPECT_EQ(ik.status, IkStatus::kOutOfLimits) << ik.message;
  EXPECT_THAT(ik.message, HasSubstr("joint 'bucket' = -75 deg is below its lower limit -70 deg"));
}

TEST(BigBackhoe, SwingWrapsAcrossPi) {
  const Backhoe& r = big_backhoe();
  // Swing just inside -pi: the closed form gives an angle near +pi, wrapped into the limits.
  const Eigen::Vector4d q(-3.14, deg(20), deg(90), deg(0));
  const IkResult ik = r.inverse_kinematics(r.task_pose(q));
  ASSERT_TRUE(ik.ok()) << ik.message;
  EXPECT_NEAR(ik.q[0], -3.14, 1e-9);
}

// ---------------------------------------------------------------------------------------------
// The compact backhoe (side-shifted arm plane).

TEST(CompactBackhoe, LateralOffsetAndReach) {
  const Backhoe& r = compact_backhoe();
  EXPECT_EQ(r.psi_coefficients(), Eigen::Vector4d(0, 1, -1, -1));
  EXPECT_NEAR(r.psi_offset(), kPi / 2, 1e-12);
  const LinkPoses X = r.forward_kinematics(Eigen::Vector4d::Zero());
  EXPECT_LT((X[2].translation() - Eigen::Vector3d(0.15, 0.10, 1.2)).norm(), 1e-12);
  // The whole arm stays 0.10 m to the side of the swing axis, whatever the pitch joints do.
  std::mt19937_64 rng(12);
  for (int n = 0; n < 100; ++n) {
    Eigen::Vector4d q = sample_in_limits(r, rng);
    q[0] = 0.0;
    EXPECT_NEAR(r.tip_pose(q).translation().y(), 0.10, 1e-12);
  }
  EXPECT_NEAR(r.max_reach(), std::hypot(0.15 + 2.8 + 1.6 + 0.8, 0.10), 1e-12);
}

TEST(CompactBackhoe, PoseInsideTheLateralOffsetIsUnreachable) {
  const Backhoe& r = compact_backhoe();
  const IkResult ik = r.inverse_kinematics(TaskPose{Eigen::Vector3d(0.05, 0.0, 1.0), 0.5});
  EXPECT_EQ(ik.status, IkStatus::kUnreachable);
  EXPECT_THAT(ik.message, HasSubstr("closer than the lateral offset 0.1 m"));
}

TEST(CompactBackhoe, PoseNextToTheBoomFootIsTooClose) {
  const Backhoe& r = compact_backhoe();
  const Eigen::Vector3d foot = r.forward_kinematics(Eigen::Vector4d::Zero())[2].translation();
  for (const double psi : {0.0, 1.0, 2.0, -2.0}) {
    const IkResult ik = r.inverse_kinematics(TaskPose{foot, psi});
    EXPECT_EQ(ik.status, IkStatus::kUnreachable) << ik.message;
    EXPECT_THAT(ik.message, HasSubstr("too close to"));
  }
}

TEST(CompactBackhoe, SwingBeyondItsLimitIsOutOfLimits) {
  const Backhoe& r = compact_backhoe();
  const Eigen::Vector4d q(deg(120), deg(30), deg(90), deg(20));
  const IkResult ik = r.inverse_kinematics(r.task_pose(q));
  EXPECT_EQ(ik.status, IkStatus::kOutOfLimits) << ik.message;
  EXPECT_THAT(ik.message, HasSubstr("joint 'swing' = 120 deg is above its upper limit 95 deg"));
}

// ---------------------------------------------------------------------------------------------
// Small helpers.

TEST(WrapAngle, WrapsIntoMinusPiPi) {
  EXPECT_DOUBLE_EQ(wrap_angle(0.5), 0.5);
  EXPECT_DOUBLE_EQ(wrap_angle(kPi), kPi);
  EXPECT_DOUBLE_EQ(wrap_angle(-kPi), kPi);
  EXPECT_NEAR(wrap_angle(3 * kPi + 0.25), -kPi + 0.25, 1e-12);
  EXPECT_NEAR(wrap_angle(-7.0), -7.0 + 2 * kPi, 1e-12);
  EXPECT_TRUE(std::isnan(wrap_angle(std::numeric_limits<double>::quiet_NaN())));
}

TEST(WithinLimits, ChecksEveryJointAndFiniteness) {
  const Backhoe& r = big_backhoe();
  Eigen::Vector4d q(0, deg(10), deg(90), deg(0));
  EXPECT_TRUE(r.within_limits(q));
  q[1] = deg(55) + 1e-10;
  EXPECT_TRUE(r.within_limits(q));
  EXPECT_FALSE(r.within_limits(q, 0.0));
  q[1] = deg(56);
  EXPECT_FALSE(r.within_limits(q));
  q[1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(r.within_limits(q));
}

TEST(IkStatus, HasNames) {
  EXPECT_STREQ(to_string(IkStatus::kOk), "ok");
  EXPECT_STREQ(to_string(IkStatus::kUnreachable), "unreachable");
  EXPECT_STREQ(to_string(IkStatus::kOutOfLimits), "out_of_limits");
  EXPECT_STREQ(to_string(IkStatus::kInvalidInput), "invalid_input");
}

}  // namespace
}  // namespace backhoe
