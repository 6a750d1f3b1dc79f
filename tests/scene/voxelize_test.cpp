#include "core/scene/voxelize.h"

#include <gtest/gtest.h>

#include <random>

namespace backhoe {
namespace {

TEST(Voxelize, OffsetUnitBoxHasItsShellOfVoxels) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = Eigen::Vector3d(0.6, 0.6, 0.6);  // spans 0.1 .. 1.1 on every axis
  const auto keys = surface_voxels({box_mesh(Eigen::Vector3d::Ones(), X)}, 0.25);
  // Grid indices 0..4 per axis; the 3x3x3 inner block is not on the surface.
  EXPECT_EQ(keys.size(), 125u - 27u);
  for (const VoxelKey& k : keys) {
    EXPECT_TRUE((k.array() >= 0).all() && (k.array() <= 4).all()) << k.transpose();
    EXPECT_TRUE((k.array() == 0).any() || (k.array() == 4).any()) << k.transpose();
  }
}

TEST(Voxelize, FaceOnAVoxelBoundaryBelongsToTheVoxelAbove) {
  // A 2 x 2 m floor at z = 1.6 m on a 0.1 m grid: 1.6 / 0.1 is not exact in floating point.
  TriangleMesh floor;
  floor.vertices = {{0.05, 0.05, 1.6}, {1.95, 0.05, 1.6}, {1.95, 1.95, 1.6}, {0.05, 1.95, 1.6}};
  floor.triangles = {{0, 1, 2}, {0, 2, 3}};
  const auto keys = surface_voxels({floor}, 0.1);
  EXPECT_EQ(keys.size(), 20u * 20u);
  for (const VoxelKey& k : keys) EXPECT_EQ(k.z(), 16) << k.transpose();
  EXPECT_EQ(voxel_key(floor.vertices[0], 0.1).z(), 16) << "the same voxel a point there keys to";
}

TEST(Voxelize, KeysFollowOctomapsGrid) {
  EXPECT_EQ(voxel_key(Eigen::Vector3d(-0.01, 0.0, 0.19), 0.1), VoxelKey(-1, 0, 1));
  EXPECT_TRUE(voxel_center(VoxelKey(-1, 0, 1), 0.1).isApprox(Eigen::Vector3d(-0.05, 0.05, 0.15)));
  EXPECT_THROW(surface_voxels({}, 0.0), std::invalid_argument);
}

// The separating-axis test against dense sampling of random triangles: every sampled point
// inside the box proves an overlap (no false negatives); the reverse is checked on triangles
// far away.
TEST(Voxelize, TriangleBoxOverlapAgreesWithSampling) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  const Eigen::Vector3d half(0.5, 0.5, 0.5);
  int overlaps = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const Eigen::Vector3d a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng)),
        c(u(rng), u(rng), u(rng));
    bool sampled_inside = false;
    for (int i = 0; i <= 40 && !sampled_inside; ++i) {
      for (int j = 0; i + j <= 40; ++j) {
        const Eigen::Vector3d p = a + (b - a) * (i / 40.0) + (c - a) * (j / 40.0);
        if ((p.cwiseAbs().array() <= 0.5).all()) {
          sampled_inside = true;
          break;
        }
      }
    }
    const bool sat = triangle_box_overlap(Eigen::Vector3d::Zero(), half, a, b, c);
    if (sampled_inside) {
      EXPECT_TRUE(sat) << "trial " << trial;
    }
    overlaps += sat;
    const Eigen::Vector3d far(10, 0, 0);
    EXPECT_FALSE(triangle_box_overlap(Eigen::Vector3d::Zero(), half, a + far, b + far, c + far));
  }
  EXPECT_GT(overlaps, 100);
}

}  // namespace
}  // namespace backhoe
