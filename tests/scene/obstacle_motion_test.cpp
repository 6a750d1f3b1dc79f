// Moving obstacles (issue 20): the `motion` key, where an obstacle is at a time, the per-trial
// draw of its start, and the distance to its shape.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>

#include "core/scene/obstacle_motion.h"
#include "core/scene/perturbation.h"
#include "core/scene/scene.h"
#include "core/scene/scene_mesh.h"

namespace backhoe {
namespace {

using ::testing::HasSubstr;

// A site with a static pole and a worker walking 6 m along -y at 1.5 m/s (4 s), starting
// between 2 and 5 s.
const char* kSite = R"(format_version: 1
name: walk
robot:
  urdf: robot.urdf
  initial_joints_deg: [0, 30, 90, 30]
terrain:
  origin: [-10, -10]
  size: [20, 20]
  resolution: 0.5
obstacles:
  - {name: pole, shape: cylinder, radius: 0.2, length: 4, pose: {xyz: [-3, 0, 2]}}
  - {name: worker, category: worker, shape: cylinder, radius: 0.3, length: 1.8,
     pose: {xyz: [4, 3, 0.9], rpy_deg: [0, 0, 30]},
     motion: {to: [4, -3, 0.9], speed_mps: 1.5, start_s: {min: 2, max: 5}}}
)";

Scene site() { return parse_scene(kSite, "<walk>", ""); }

TEST(ObstacleMotion, ParsedWithItsStartRangeAndStartsAtTheEarliestUntilDrawn) {
  const Scene s = site();
  ASSERT_EQ(s.obstacles.size(), 2u);
  EXPECT_FALSE(s.obstacles[0].moves());
  ASSERT_TRUE(s.obstacles[1].moves());
  const ObstacleMotion& m = *s.obstacles[1].motion;
  EXPECT_EQ(m.path, ObstacleMotion::Path::kStraight);
  EXPECT_EQ(m.to_W, Eigen::Vector3d(4, -3, 0.9));
  EXPECT_EQ(m.speed_mps, 1.5);
  EXPECT_EQ(m.start_min_s, 2.0);
  EXPECT_EQ(m.start_max_s, 5.0);
  EXPECT_EQ(m.start_s, 2.0);
  EXPECT_TRUE(has_moving_obstacles(s));
  // A fixed start: one number.
  std::string fixed = kSite;
  fixed.replace(fixed.find("{min: 2, max: 5}"), 16, "3.5");
  const Scene f = parse_scene(fixed, "<fixed>", "");
  EXPECT_EQ(f.obstacles[1].motion->start_min_s, 3.5);
  EXPECT_EQ(f.obstacles[1].motion->start_max_s, 3.5);
}

TEST(ObstacleMotion, StandsUntilItsStartWalksStraightThenStandsAtItsEnd) {
  Scene s = site();
  Obstacle& w = s.obstacles[1];
  w.motion->start_s = 2.0;
  EXPECT_DOUBLE_EQ(obstacle_arrival_s(w), 2.0 + 6.0 / 1.5);
  for (const double t : {-10.0, 0.0, 2.0}) {
    EXPECT_TRUE(obstacle_pose_at(w, t).isApprox(w.X_WO)) << t;
  }
  const Eigen::Isometry3d mid = obstacle_pose_at(w, 4.0);  // 3 m walked
  EXPECT_NEAR((mid.translation() - Eigen::Vector3d(4, 0, 0.9)).norm(), 0.0, 1e-12);
  EXPECT_TRUE(mid.linear().isApprox(w.X_WO.linear()));  // it keeps its heading
  for (const double t : {6.0, 7.0, 1e6}) {
    EXPECT_NEAR((obstacle_pose_at(w, t).translation() - w.motion->to_W).norm(), 0.0, 1e-12) << t;
  }
  // A static obstacle never moves, and obstacle_at poses a copy.
  EXPECT_TRUE(obstacle_pose_at(s.obstacles[0], 100.0).isApprox(s.obstacles[0].X_WO));
  EXPECT_TRUE(obstacle_at(w, 4.0).X_WO.isApprox(mid));
  EXPECT_EQ(std::isinf(obstacle_arrival_s(s.obstacles[0])), true);
}

TEST(ObstacleMotion, StartDrawnFromTheSeedReproduciblyWithinItsRange) {
  std::set<double> starts;
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    Scene a = site(), b = site();
    const auto drawn = draw_obstacle_motions(&a, seed);
    draw_obstacle_motions(&b, seed);
    ASSERT_EQ(drawn.size(), 1u);
    EXPECT_EQ(drawn[0].first, "worker");
    const double t = a.obstacles[1].motion->start_s;
    EXPECT_EQ(drawn[0].second, t);
    EXPECT_EQ(b.obstacles[1].motion->start_s, t);  // same seed, same start
    EXPECT_GE(t, 2.0);
    EXPECT_LE(t, 5.0);
    starts.insert(t);
  }
  EXPECT_GE(starts.size(), 19u);  // the seed decides
  // Spread over the range, not stuck at one end.
  EXPECT_LT(*starts.begin(), 3.0);
  EXPECT_GT(*starts.rbegin(), 4.0);
}

TEST(ObstacleMotion, RoundTripsThroughSceneToYaml) {
  const Scene s = site();
  const Scene copy = parse_scene(scene_to_yaml(s), "<copy>", "");
  ASSERT_TRUE(copy.obstacles[1].moves());
  const ObstacleMotion &a = *s.obstacles[1].motion, &b = *copy.obstacles[1].motion;
  EXPECT_EQ(b.to_W, a.to_W);
  EXPECT_EQ(b.speed_mps, a.speed_mps);
  EXPECT_EQ(b.start_min_s, a.start_min_s);
  EXPECT_EQ(b.start_max_s, a.start_max_s);
  EXPECT_FALSE(copy.obstacles[0].moves());
}

TEST(ObstacleMotion, PerturbationMovesTheWalkWithItsStart) {
  Scene s = site();
  PerturbationSpec spec;
  spec.obstacles = {PerturbationDistribution::kUniform, 0.5, 0.2, 0.0};
  const Eigen::Vector3d way = s.obstacles[1].motion->to_W - s.obstacles[1].X_WO.translation();
  perturb_scene(&s, spec, 7);
  const Obstacle& w = s.obstacles[1];
  const Eigen::Vector3d moved = w.motion->to_W - w.X_WO.translation();
  EXPECT_NEAR(moved.norm(), way.norm(), 1e-12);  // the same walk, turned with the obstacle
  EXPECT_NEAR(moved.z(), way.z(), 1e-12);
}

TEST(ObstacleMotion, MeshesSplitIntoStaticAndMovingAtTheirTime) {
  Scene s = site();
  s.obstacles[1].motion->start_s = 0.0;
  EXPECT_EQ(scene_meshes(s).size(), 3u);  // terrain, pole, worker at its start
  const auto fixed = static_scene_meshes(s);
  ASSERT_EQ(fixed.size(), 2u);
  EXPECT_EQ(fixed.back().name, "pole");
  const auto moving = moving_obstacle_meshes(s, 2.0);  // 3 m along
  ASSERT_EQ(moving.size(), 1u);
  EXPECT_EQ(moving[0].name, "worker");
  EXPECT_NEAR(moving[0].bounds().center().y(), 0.0, 1e-9);
}

TEST(ObstacleMotion, DistanceToEachShape) {
  Obstacle box;
  box.shape = Obstacle::Shape::kBox;
  box.size = Eigen::Vector3d(2, 2, 2);
  const Eigen::Isometry3d X = Eigen::Isometry3d(Eigen::Translation3d(1, 0, 0));
  EXPECT_DOUBLE_EQ(distance_to_obstacle(box, X, Eigen::Vector3d(1, 0, 0)), 0.0);
  EXPECT_DOUBLE_EQ(distance_to_obstacle(box, X, Eigen::Vector3d(4, 0, 0)), 2.0);
  EXPECT_NEAR(distance_to_obstacle(box, X, Eigen::Vector3d(3, 2, 1)), std::sqrt(2.0), 1e-12);
  Obstacle cyl;
  cyl.shape = Obstacle::Shape::kCylinder;
  cyl.size = Eigen::Vector3d(0.5, 2, 0);
  EXPECT_DOUBLE_EQ(distance_to_obstacle(cyl, X, Eigen::Vector3d(1, 2, 0)), 1.5);
  EXPECT_DOUBLE_EQ(distance_to_obstacle(cyl, X, Eigen::Vector3d(1, 0, 3)), 2.0);
  EXPECT_NEAR(distance_to_obstacle(cyl, X, Eigen::Vector3d(1, 1.5, 2)), std::sqrt(2.0), 1e-12);
  Obstacle ball;
  ball.shape = Obstacle::Shape::kSphere;
  ball.size = Eigen::Vector3d(1, 0, 0);
  EXPECT_DOUBLE_EQ(distance_to_obstacle(ball, X, Eigen::Vector3d(1, 3, 0)), 2.0);
  EXPECT_DOUBLE_EQ(distance_to_obstacle(ball, X, Eigen::Vector3d(1.5, 0, 0)), 0.0);
}

TEST(ObstacleMotion, ZeroSpeedAndANegativeStartAreErrors) {
  std::string text = kSite;
  text.replace(text.find("speed_mps: 1.5"), 14, "speed_mps: 0");
  try {
    parse_scene(text, "<zero>", "");
    FAIL() << "a zero speed loaded";
  } catch (const SceneError& e) {
    EXPECT_THAT(e.what(), HasSubstr("<zero>:14:"));
    EXPECT_THAT(e.what(), HasSubstr("obstacles[1].motion.speed_mps: got 0"));
  }
  text = kSite;
  text.replace(text.find("min: 2"), 6, "min: -1");
  try {
    parse_scene(text, "<negative>", "");
    FAIL() << "a negative start loaded";
  } catch (const SceneError& e) {
    EXPECT_THAT(e.what(), HasSubstr("obstacles[1].motion.start_s.min: got -1"));
    EXPECT_THAT(e.what(), HasSubstr("a time in seconds >= 0"));
  }
}

}  // namespace
}  // namespace backhoe
