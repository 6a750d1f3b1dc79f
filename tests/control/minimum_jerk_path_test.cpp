#include "core/control/minimum_jerk_path.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

namespace backhoe {
namespace {

TEST(MinimumJerkThrough, ReachesEachWayPointAtRestOnTime) {
  const std::vector<Eigen::Vector4d> waypoints = {
      Eigen::Vector4d(0.0, 0.0, 0.0, 0.0), Eigen::Vector4d(1.0, -0.5, 0.2, 0.0),
      Eigen::Vector4d(1.0, -0.5, 0.2, 0.01), Eigen::Vector4d(-0.5, 0.3, 0.0, 1.2)};
  const Eigen::Vector4d rate(0.4, 0.5, 0.6, 0.8);
  const WaypointMotion m = minimum_jerk_through(waypoints, rate, 0.5);
  ASSERT_EQ(m.arrival_s.size(), waypoints.size());
  EXPECT_DOUBLE_EQ(m.arrival_s[0], 0.0);
  // Segment 1: the swing's 1 rad at 0.4 rad/s peak; segment 2 is short, so it lasts the minimum;
  // segment 3: the swing's 1.5 rad.
  EXPECT_NEAR(m.arrival_s[1], 1.875 * 1.0 / 0.4, 1e-12);
  EXPECT_NEAR(m.arrival_s[2] - m.arrival_s[1], 0.5, 1e-12);
  EXPECT_NEAR(m.arrival_s[3] - m.arrival_s[2], 1.875 * 1.5 / 0.4, 1e-12);
  EXPECT_DOUBLE_EQ(m.trajectory.duration(), m.arrival_s.back());
  for (size_t i = 0; i < waypoints.size(); ++i) {
    EXPECT_LT((m.trajectory.position(m.arrival_s[i]) - waypoints[i]).norm(), 1e-12) << i;
  }
}

TEST(MinimumJerkThrough, NoJointExceedsItsPeakRate) {
  const std::vector<Eigen::Vector4d> waypoints = {Eigen::Vector4d(0.0, 0.0, 0.0, 0.0),
                                                  Eigen::Vector4d(0.8, -0.9, 1.1, -1.4),
                                                  Eigen::Vector4d(-0.3, 0.2, 0.1, 0.5)};
  const Eigen::Vector4d rate(0.3, 0.45, 0.6, 0.9);
  const WaypointMotion m = minimum_jerk_through(waypoints, rate, 0.2, 200.0);
  Eigen::Vector4d peak = Eigen::Vector4d::Zero();
  const Eigen::MatrixXd& qd = m.trajectory.yds();
  for (Eigen::Index i = 0; i < qd.rows(); ++i) {
    peak = peak.cwiseMax(Eigen::Vector4d(qd.row(i).transpose().cwiseAbs()));
  }
  for (int j = 0; j < 4; ++j) {
    EXPECT_LE(peak(j), rate(j) * 1.001) << "joint " << j;
  }
  // The swing sets both segments' durations and reaches its peak rate in the middle of each.
  EXPECT_GT(peak(0), rate(0) * 0.99);
  // Sampled at 200 Hz or finer.
  const Eigen::VectorXd& ts = m.trajectory.ts();
  for (Eigen::Index i = 1; i < ts.size(); ++i) EXPECT_LE(ts(i) - ts(i - 1), 1.0 / 200 + 1e-12);
}

TEST(MinimumJerkThrough, RejectsWhatCannotBeTimed) {
  const Eigen::Vector4d q = Eigen::Vector4d::Zero();
  const Eigen::Vector4d rate = Eigen::Vector4d::Constant(0.5);
  EXPECT_THROW(minimum_jerk_through({}, rate, 0.5), std::invalid_argument);
  EXPECT_THROW(minimum_jerk_through({q, q}, Eigen::Vector4d(0.5, 0.0, 0.5, 0.5), 0.5),
               std::invalid_argument);
  EXPECT_THROW(minimum_jerk_through({q, q}, rate, 0.5, 0.0), std::invalid_argument);
  EXPECT_THROW(minimum_jerk_through({q, q}, rate, 0.0), std::invalid_argument);  // no motion
}

}  // namespace
}  // namespace backhoe
