// Unknown space as a policy (issue 20): the mapped volume, the task's sector, and the unknown
// cells of a perceived map each policy makes obstacles.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include <algorithm>
#include <random>

#include "core/perception/trial_perception.h"
#include "core/perception/unknown_space.h"
#include "core/scene/voxelize.h"

namespace backhoe {
namespace {

constexpr double kRes = 0.1;

struct Site {
  Scene scene = load_scene(std::string(BACKHOE_SCENES_DIR) + "/cluttered_site.yaml");
  Backhoe robot = Backhoe::from_urdf_file(scene.robot.urdf_path);
  // One frame at the start pose, the runner's perception at 0.1 m.
  PerceivedMap perceived = TrialPerception(scene, robot).perceive(scene.robot.initial_q, 1);
};
const Site& site() {
  static const Site s;
  return s;
}

UnknownSpaceSpec spec_of(UnknownPolicy policy) {
  const Site& s = site();
  UnknownSpaceSpec spec;
  spec.policy = policy;
  spec.volume = reach_cylinder(s.robot, s.scene.robot.X_WB, kRes);
  spec.arm_free_q = {s.scene.robot.initial_q};
  spec.arm_padding_m = PerceptionSettings{}.self_padding_m;
  // The truck-loading task's way-points: the start tip, the pile, the truck.
  spec.sector =
      task_sector(s.robot, s.scene.robot.X_WB,
                  {s.scene.robot.X_WB * s.robot.tip_pose(s.scene.robot.initial_q).translation(),
                   s.scene.anchor_point("pile.top"), s.scene.anchor_point("truck.rim_center")},
                  spec.arm_padding_m);
  return spec;
}

const UnknownSpaceFill& fill_of(UnknownPolicy policy) {
  static const UnknownSpaceFill occupied =
      unknown_space_voxels(site().perceived.map.octree(), site().scene.terrain, site().robot,
                           site().scene.robot.X_WB, spec_of(UnknownPolicy::kOccupied));
  static const UnknownSpaceFill near_arm =
      unknown_space_voxels(site().perceived.map.octree(), site().scene.terrain, site().robot,
                           site().scene.robot.X_WB, spec_of(UnknownPolicy::kNearArm));
  return policy == UnknownPolicy::kOccupied ? occupied : near_arm;
}

bool has(const std::vector<VoxelKey>& sorted, const VoxelKey& k) {
  return std::binary_search(
      sorted.begin(), sorted.end(), k, [](const VoxelKey& a, const VoxelKey& b) {
        return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
      });
}

TEST(UnknownSpace, PolicyNamesRoundTrip) {
  for (UnknownPolicy p :
       {UnknownPolicy::kFree, UnknownPolicy::kOccupied, UnknownPolicy::kNearArm}) {
    EXPECT_EQ(unknown_policy_from_text(to_text(p)), p);
  }
  EXPECT_EQ(to_text(UnknownPolicy::kNearArm), "near-arm");
  EXPECT_FALSE(unknown_policy_from_text("occupied ").has_value());
  EXPECT_FALSE(unknown_policy_from_text("near_arm").has_value());
  EXPECT_FALSE(unknown_policy_from_text("").has_value());
}

// Every shape corner of the arm at random joint states within its limits lies in the cylinder.
TEST(UnknownSpace, TheReachCylinderHoldsTheArmOverItsLimits) {
  const Backhoe& robot = site().robot;
  const Eigen::Isometry3d& X_WB = site().scene.robot.X_WB;
  const ReachCylinder c = reach_cylinder(robot, X_WB, 0.0);
  // max_reach() is the tip's, stretched out with the limits ignored; within the limits the
  // arm reaches less, its bucket's shapes a little past the tip.
  EXPECT_GT(c.radius_m, 0.8 * robot.max_reach());
  EXPECT_LT(c.radius_m, robot.max_reach() + 1.5);
  EXPECT_GT(c.top_z_m, site().scene.robot.X_WB.translation().z() + 4.0);
  std::mt19937_64 rng(7);
  for (int i = 0; i < 2000; ++i) {
    Eigen::Vector4d q;
    for (int j = 0; j < kNumJoints; ++j) {
      q(j) = std::uniform_real_distribution<double>(robot.limits()[j].lower_rad,
                                                    robot.limits()[j].upper_rad)(rng);
    }
    const LinkPoses X = robot.forward_kinematics(q);
    for (const LinkShape& s : robot.collision_shapes()) {
      const Eigen::Vector3d p = X_WB * X[static_cast<size_t>(s.link)] * s.X_LS.translation();
      EXPECT_TRUE(c.contains_xy(p.head<2>())) << s.name;
      EXPECT_LE(p.z(), c.top_z_m) << s.name;
    }
  }
  EXPECT_THROW(reach_cylinder(robot, X_WB, -0.1), std::invalid_argument);
}

TEST(UnknownSpace, TheSectorSpansTheWayPointsAndItsBand) {
  TaskSector s;
  s.from_rad = -M_PI / 2;
  s.to_rad = 0.0;
  s.band_m = 0.5;
  s.core_radius_m = 1.0;
  EXPECT_DOUBLE_EQ(s.distance_m({3.0, -3.0}), 0.0);     // inside
  EXPECT_NEAR(s.distance_m({4.0, 0.4}), 0.4, 1e-12);    // 0.4 m past the x axis
  EXPECT_NEAR(s.distance_m({-2.0, -4.0}), 2.0, 1e-12);  // 2 m past the -y axis
  EXPECT_NEAR(s.distance_m({-3.0, 4.0}), 5.0, 1e-12);   // behind the axis: its distance
  EXPECT_TRUE(s.contains_xy({4.0, 0.4}));
  EXPECT_FALSE(s.contains_xy({-3.0, 4.0}));
  EXPECT_TRUE(s.contains_xy({-0.6, 0.6}));  // the machine's body
  // The sector of way-points crossing the -x axis unwraps instead of spanning the circle.
  const Backhoe& robot = site().robot;
  const TaskSector t =
      task_sector(robot, Eigen::Isometry3d::Identity(), {{-5.0, 0.5, 1.0}, {-5.0, -0.5, 1.0}}, 0.2);
  EXPECT_NEAR(t.to_rad - t.from_rad, 2.0 * std::atan2(0.5, 5.0), 1e-9);
  EXPECT_GT(t.band_m, 0.2);
  EXPECT_LT(t.band_m, 2.0);
  EXPECT_THROW(task_sector(robot, Eigen::Isometry3d::Identity(), {}, 0.2), std::invalid_argument);
}

TEST(UnknownSpace, SweptSwingStatesMoveAtMostAStep) {
  const Eigen::Vector4d a(0.0, 0.5, 1.5, 0.5);
  Eigen::Vector4d b = a;
  b(0) = 1.0;
  const std::vector<Eigen::Vector4d> qs = swept_swing_states({a, b, a}, 10.0, 0.1);
  ASSERT_GE(qs.size(), 2u * 100u + 1u);
  EXPECT_EQ(qs.front(), a);
  EXPECT_EQ(qs.back(), a);
  for (size_t i = 1; i < qs.size(); ++i) EXPECT_LE(std::abs(qs[i](0) - qs[i - 1](0)), 0.01 + 1e-12);
}

TEST(UnknownSpace, FreeAddsNothing) {
  const UnknownSpaceFill f =
      unknown_space_voxels(site().perceived.map.octree(), site().scene.terrain, site().robot,
                           site().scene.robot.X_WB, spec_of(UnknownPolicy::kFree));
  EXPECT_TRUE(f.voxels.empty());
  EXPECT_EQ(f.volume_cells, 0u);
}

// cluttered_site's utility pole stands 7 m out, 9 m tall; the rig on the upper structure looks
// down and never sees it above a few metres: those cells are unknown, and occupied makes them
// obstacles. What the map knows, the arm at its start pose and the ground below the surface
// never are.
TEST(UnknownSpace, OccupiedMakesTheUnseenPoleAnObstacleAndKeepsTheArmFree) {
  const Site& s = site();
  const octomap::OcTree& tree = s.perceived.map.octree();
  const UnknownSpaceFill& f = fill_of(UnknownPolicy::kOccupied);
  ASSERT_FALSE(f.voxels.empty());
  EXPECT_TRUE(
      std::is_sorted(f.voxels.begin(), f.voxels.end(), [](const VoxelKey& a, const VoxelKey& b) {
        return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
      }));
  EXPECT_EQ(f.voxels.size() + f.arm_free_cells, f.unknown_cells);
  EXPECT_LT(f.unknown_cells, f.volume_cells);
  for (double z = 5.05; z < 8.0; z += 0.5) {
    EXPECT_TRUE(has(f.voxels, voxel_key(Eigen::Vector3d(6.05, -3.45, z), kRes))) << z;
  }
  const ReachCylinder vol = reach_cylinder(s.robot, s.scene.robot.X_WB, kRes);
  for (size_t i = 0; i < f.voxels.size(); i += 97) {
    const Eigen::Vector3d c = voxel_center(f.voxels[i], kRes);
    EXPECT_EQ(tree.search(c.x(), c.y(), c.z()), nullptr) << c.transpose();
    EXPECT_TRUE(vol.contains_xy(c.head<2>())) << c.transpose();
    EXPECT_LE(c.z() - 0.5 * kRes, vol.top_z_m);
    EXPECT_GT(c.z() + 0.5 * kRes, s.scene.terrain.height_at(c.x(), c.y()) - kRes);
  }
  // The arm at its start pose: the centre of each shape and points along its axis are free.
  const Eigen::Vector4d& q0 = s.scene.robot.initial_q;
  const LinkPoses X = s.robot.forward_kinematics(q0);
  EXPECT_GT(f.arm_free_cells, 1000u);
  for (const LinkShape& shape : s.robot.collision_shapes()) {
    const Eigen::Isometry3d X_WS =
        s.scene.robot.X_WB * X[static_cast<size_t>(shape.link)] * shape.X_LS;
    for (double t = -0.4; t <= 0.4; t += 0.1) {
      const Eigen::Vector3d p = X_WS * Eigen::Vector3d(0, 0, t * shape.size.z());
      EXPECT_FALSE(has(f.voxels, voxel_key(p, kRes))) << shape.name << " " << p.transpose();
    }
  }
}

TEST(UnknownSpace, NearArmAddsFewerVoxelsAndNoneOutsideItsBand) {
  const UnknownSpaceFill& occupied = fill_of(UnknownPolicy::kOccupied);
  const UnknownSpaceFill& near = fill_of(UnknownPolicy::kNearArm);
  const UnknownSpaceSpec spec = spec_of(UnknownPolicy::kNearArm);
  ASSERT_FALSE(near.voxels.empty());
  EXPECT_LT(near.voxels.size(), occupied.voxels.size());
  EXPECT_GT(near.outside_band_cells, 0u);
  EXPECT_EQ(near.voxels.size() + near.outside_band_cells, occupied.voxels.size());
  for (const VoxelKey& k : near.voxels) {
    ASSERT_TRUE(has(occupied.voxels, k));
    ASSERT_TRUE(spec.sector->contains_xy(voxel_center(k, kRes).head<2>())) << k.transpose();
  }
  // The pole stands between the pile and the truck, in the task's sector.
  EXPECT_TRUE(has(near.voxels, voxel_key(Eigen::Vector3d(6.05, -3.45, 6.05), kRes)));
  // The worker stands on the far side (+67 deg): its unknown cells stay free.
  EXPECT_FALSE(has(near.voxels, voxel_key(Eigen::Vector3d(2.5, 6.0, 2.5), kRes)));
  EXPECT_TRUE(has(occupied.voxels, voxel_key(Eigen::Vector3d(2.55, 6.05, 5.05), kRes)));
  UnknownSpaceSpec no_sector = spec;
  no_sector.sector.reset();
  EXPECT_THAT(
      [&] {
        unknown_space_voxels(site().perceived.map.octree(), site().scene.terrain, site().robot,
                             site().scene.robot.X_WB, no_sector);
      },
      ::testing::ThrowsMessage<std::invalid_argument>(::testing::HasSubstr("near-arm")));
}

}  // namespace
}  // namespace backhoe
