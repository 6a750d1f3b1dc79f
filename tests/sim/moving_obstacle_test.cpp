// A moving obstacle in the Bullet harness (issue 20): a kinematic body moved along
// obstacle_pose_at, its distance to the arm, and an arm contact with it named after it.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/scene/obstacle_motion.h"
#include "core/scene/scene.h"
#include "core/sim/execution.h"
#include "tests/support/test_worlds.h"

namespace backhoe {
namespace {

using ::testing::HasSubstr;

constexpr double kDeg = M_PI / 180.0;
const Eigen::Vector4d kQ0 = Eigen::Vector4d(0, 30, 90, 30) * kDeg;  // tip near (5.1, 0, 2.3)

// truck_loading with one more obstacle walking along -y at x = 5.1, z = z_m, from y = 5 to `to_y`
// at 2 m/s from t = 0.5 s.
Scene walking_scene(Obstacle::Shape shape, const Eigen::Vector3d& size, double to_y, double z_m) {
  Scene s = load_scene(std::string(BACKHOE_SCENES_DIR) + "/truck_loading.yaml");
  Obstacle o;
  o.name = "walker";
  o.category = "worker";
  o.shape = shape;
  o.size = size;
  o.X_WO = Eigen::Isometry3d(Eigen::Translation3d(5.1, 5.0, z_m));
  ObstacleMotion m;
  m.to_W = Eigen::Vector3d(5.1, to_y, z_m);
  m.speed_mps = 2.0;
  m.start_min_s = m.start_max_s = m.start_s = 0.5;
  o.motion = m;
  s.obstacles.push_back(o);
  return s;
}

// The arm's distance to a ball of radius r at p_W from the link shapes (swing link to bucket)
// at Bullet's link poses, by the point-to-shape formula: independent of Bullet's GJK.
double analytic_distance(const Backhoe& robot, const LinkPoses& X_WL, const Eigen::Vector3d& p_W,
                         double r) {
  double best = std::numeric_limits<double>::infinity();
  for (const LinkShape& shape : robot.collision_shapes()) {
    if (shape.link == LinkId::kBase) continue;  // the undercarriage is no Bullet collider
    Obstacle as_obstacle;
    as_obstacle.shape = shape.type == LinkShape::Type::kBox        ? Obstacle::Shape::kBox
                        : shape.type == LinkShape::Type::kCylinder ? Obstacle::Shape::kCylinder
                                                                   : Obstacle::Shape::kSphere;
    as_obstacle.size = shape.size;
    const Eigen::Isometry3d X_WS = X_WL[static_cast<size_t>(shape.link)] * shape.X_LS;
    best = std::min(best, distance_to_obstacle(as_obstacle, X_WS, p_W) - r);
  }
  return std::max(best, 0.0);
}

Trajectory hold(const Eigen::Vector4d& q, double duration_s) {
  Eigen::VectorXd T(2);
  T << 0.0, duration_s;
  Eigen::MatrixXd Q(2, 4);
  Q.row(0) = q.transpose();
  Q.row(1) = q.transpose();
  return Trajectory::from_positions(T, Q);
}

TEST(MovingObstacle, TheKinematicBodyFollowsThePoseFunctionAndItsDistanceIsExact) {
  const Backhoe robot = testing::shipped_backhoe();
  const Scene scene = walking_scene(Obstacle::Shape::kSphere, {0.4, 0, 0}, 1.5, 3.0);
  SimWorld world(robot, scene, SimSettings{}, kQ0);
  const Obstacle& ball = scene.obstacles.back();
  for (const double t : {0.0, 1.0, 2.0, 10.0}) {
    world.set_task_time(t);
    const Eigen::Vector3d p = obstacle_pose_at(ball, t).translation();
    const double expected = analytic_distance(robot, world.link_poses_W(), p, 0.4);
    EXPECT_NEAR(world.arm_distance_to("walker"), expected, 2e-3) << "t " << t;
  }
  world.set_task_time(0.0);
  const double far = world.arm_distance_to("walker");
  world.set_task_time(10.0);  // 3.5 m nearer
  EXPECT_LT(world.arm_distance_to("walker"), far - 2.0);
  try {
    world.arm_distance_to("truck");
    FAIL() << "the truck is no moving obstacle";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("no moving obstacle 'truck'"));
  }
}

TEST(MovingObstacle, WalkingIntoTheHeldArmIsACollisionNamedAfterIt) {
  const Backhoe robot = testing::shipped_backhoe();
  // A 4 m tall post carried across the bucket's place: it must meet the arm.
  const Scene scene = walking_scene(Obstacle::Shape::kBox, {0.6, 0.6, 4.0}, -2.0, 2.0);
  const ExecutionResult r = execute(robot, scene, hold(kQ0, 5.0), {}, SimSettings{}, 3);
  ASSERT_TRUE(r.report.executed_collision);
  EXPECT_EQ(r.report.failure, FailureMode::kCollision);
  const auto hit = std::find_if(r.report.contacts.begin(), r.report.contacts.end(),
                                [](const SimContact& c) { return c.other == "walker"; });
  ASSERT_NE(hit, r.report.contacts.end());
  // Not before it started, and not before it can have walked the 3 m or so to the bucket.
  EXPECT_GT(hit->t_s, 0.5 + 2.0 / 2.0);
  ASSERT_EQ(r.report.moving_obstacles.size(), 1u);
  EXPECT_EQ(r.report.moving_obstacles[0].name, "walker");
  EXPECT_EQ(r.report.moving_obstacles[0].min_distance_m, 0.0);
  EXPECT_EQ(r.report.min_clearance_m, 0.0);
}

TEST(MovingObstacle, StoppingShortIsNoContactAndItsNearestApproachIsMeasured) {
  const Backhoe robot = testing::shipped_backhoe();
  const Scene scene = walking_scene(Obstacle::Shape::kSphere, {0.4, 0, 0}, 2.0, 2.5);
  const ExecutionResult r = execute(robot, scene, hold(kQ0, 3.0), {}, SimSettings{}, 3);
  for (const SimContact& c : r.report.contacts) EXPECT_NE(c.other, "walker");
  ASSERT_EQ(r.report.moving_obstacles.size(), 1u);
  const MovingObstacleTrack& m = r.report.moving_obstacles[0];
  // It stands at y = 2 from t = 2 s: the held arm is nearest it from then on.
  SimWorld still(robot, scene, SimSettings{}, kQ0);
  still.set_task_time(10.0);
  EXPECT_NEAR(m.min_distance_m, still.arm_distance_to("walker"), 0.02);
  EXPECT_GT(m.min_distance_m, 0.2);
  EXPECT_GE(m.min_distance_t_s, 2.0 - 0.1);
  EXPECT_LE(r.report.min_clearance_m, m.min_distance_m);
}

}  // namespace
}  // namespace backhoe
