#include "core/collision/fcl_scene_world.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/scene/scene_mesh.h"

namespace backhoe {
namespace {

using ::testing::HasSubstr;

constexpr double kDeg = M_PI / 180.0;

Backhoe big_robot() {
  return Backhoe::from_urdf_file(std::string(BACKHOE_SCENES_DIR) + "/robots/backhoe.urdf");
}

Terrain flat_site() {
  Terrain terrain;
  terrain.origin_xy = Eigen::Vector2d(-15, -15);
  terrain.size_xy = Eigen::Vector2d(30, 30);
  terrain.resolution_m = 0.5;
  return terrain;
}

std::vector<TriangleMesh> flat_ground_with(const std::vector<TriangleMesh>& extra = {}) {
  std::vector<TriangleMesh> meshes{terrain_mesh(flat_site())};
  meshes.front().name = "terrain";
  meshes.front().category = "terrain";
  meshes.insert(meshes.end(), extra.begin(), extra.end());
  return meshes;
}

const Eigen::Vector4d kRaised(0.0, 30 * kDeg, 90 * kDeg, 30 * kDeg);

// The bucket tip 0.4 m under flat ground, teeth down, 7 m in front.
Eigen::Vector4d buried(const Backhoe& robot) {
  TaskPose pose;
  pose.p = Eigen::Vector3d(7.0, 0.0, -0.4);
  pose.psi = 95 * kDeg;
  const IkResult ik = robot.inverse_kinematics(pose);
  EXPECT_TRUE(ik.ok()) << ik.message;
  return ik.q;
}

TEST(FclSceneWorld, RaisedBucketIsFreeAndBuriedBucketCollides) {
  const Backhoe robot = big_robot();
  const FclSceneWorld world(robot, Eigen::Isometry3d::Identity(), flat_ground_with());
  EXPECT_TRUE(world.is_valid(kRaised));
  const Eigen::Vector4d q_buried = buried(robot);
  EXPECT_FALSE(world.is_valid(q_buried));
  const CollisionResult why = world.check(q_buried);
  EXPECT_FALSE(why.valid);
  ASSERT_FALSE(why.contacts.empty());
  EXPECT_EQ(why.contacts.front().other, "terrain");
  EXPECT_THAT(why.reason, HasSubstr("touches terrain"));
  // A dig phase allows the bucket in the soil; nothing else is in the ground here.
  ContactAllowance dig;
  dig.bucket_terrain = true;
  EXPECT_TRUE(world.is_valid(q_buried, dig));
}

TEST(FclSceneWorld, ObstacleAtTheBucketCollidesByName) {
  const Backhoe robot = big_robot();
  const Eigen::Vector3d tip_W = robot.task_pose(kRaised).p;
  Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();
  X_WO.translation() = tip_W;
  TriangleMesh pole = cylinder_mesh(0.15, 6.0, X_WO);
  pole.name = "pole";
  pole.category = "pole";
  const FclSceneWorld world(robot, Eigen::Isometry3d::Identity(), flat_ground_with({pole}));
  const CollisionResult why = world.check(kRaised);
  ASSERT_FALSE(why.valid);
  EXPECT_EQ(why.contacts.front().other, "pole");
  EXPECT_FALSE(why.contacts.front().self);
}

TEST(FclSceneWorld, MovedBaseMovesTheArm) {
  const Backhoe robot = big_robot();
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
  X_WB.translation() = Eigen::Vector3d(0, 0, -3.0);  // the machine sunk 3 m: its arm in the ground
  const FclSceneWorld world(robot, X_WB, flat_ground_with());
  EXPECT_FALSE(world.is_valid(kRaised));
}

TEST(FclSceneWorld, SelfCollisionIsFoundWithoutAnyEnvironment) {
  const Backhoe robot = big_robot();
  const FclSceneWorld world(robot, Eigen::Isometry3d::Identity(), {});
  EXPECT_TRUE(world.is_valid(kRaised));
  std::mt19937_64 rng(7);
  int self = 0;
  for (int i = 0; i < 20000 && self == 0; ++i) {
    Eigen::Vector4d q;
    for (int j = 0; j < kNumJoints; ++j) {
      q(j) = std::uniform_real_distribution<double>(robot.limits()[j].lower_rad,
                                                    robot.limits()[j].upper_rad)(rng);
    }
    const CollisionResult r = world.check(q);
    if (!r.valid) {
      ASSERT_FALSE(r.contacts.empty());
      EXPECT_TRUE(r.contacts.front().self) << r.reason;
      ++self;
    }
  }
  EXPECT_GT(self, 0) << "a folded arm should be able to hit itself";
}

TEST(FclSceneWorld, ClearanceAndNearestObstacleOnFlatGround) {
  const Backhoe robot = big_robot();
  const FclSceneWorld world(robot, Eigen::Isometry3d::Identity(), flat_ground_with());
  const double clearance = world.clearance(kRaised);
  EXPECT_GT(clearance, 0.0);
  EXPECT_LE(clearance, robot.task_pose(kRaised).p.z() + 1e-6);
  EXPECT_EQ(world.clearance(buried(robot)), 0.0);
  const PointProximity near = world.nearest_obstacle(Eigen::Vector3d(3.0, 2.0, 2.5));
  EXPECT_NEAR(near.distance_m, 2.5, 1e-4);
  EXPECT_NEAR(near.nearest_W.z(), 0.0, 1e-4);
  EXPECT_NEAR(near.gradient_W.z(), 1.0, 1e-4);
  EXPECT_EQ(near.object, "terrain");
}

TEST(FclSceneWorld, MotionValidityAndCheckCounting) {
  const Backhoe robot = big_robot();
  const FclSceneWorld world(robot, Eigen::Isometry3d::Identity(), flat_ground_with());
  Eigen::Vector4d q1 = kRaised;
  q1(0) += 1.0;
  world.reset_check_count();
  EXPECT_TRUE(world.is_motion_valid(kRaised, q1, 0.01));
  EXPECT_GE(world.check_count(), 100u);  // 1 rad at 0.01 rad steps
  EXPECT_FALSE(world.is_motion_valid(kRaised, buried(robot), 0.01));
  EXPECT_FALSE(world.is_motion_valid(kRaised, q1, 0.0)) << "zero resolution is not a check";
}

TEST(FclSceneWorld, BadConfigurationsAreInvalidWithAReason) {
  const Backhoe robot = big_robot();
  const FclSceneWorld world(robot, Eigen::Isometry3d::Identity(), flat_ground_with());
  Eigen::Vector4d q = kRaised;
  q(2) = std::nan("");
  EXPECT_FALSE(world.is_valid(q));
  EXPECT_THAT(world.check(q).reason, HasSubstr("joint 'stick' is not finite"));
  EXPECT_TRUE(std::isnan(world.clearance(q)));
  q = kRaised;
  q(1) = 80 * kDeg;
  EXPECT_FALSE(world.is_valid(q));
  EXPECT_THAT(world.check(q).reason, HasSubstr("outside its limits"));
}

}  // namespace
}  // namespace backhoe
