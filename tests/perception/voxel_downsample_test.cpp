// The perception frame's fast paths against the references they replace: the voxel downsample
// against pcl::VoxelGrid, block matching over the camera's disparity range against the spec's
// whole range.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <random>

#include "core/perception/pipeline.h"
#include "core/perception/sensors.h"

namespace backhoe {
namespace {

// The points of each leaf (PCL's float arithmetic: floor(p * (1 / leaf))), ordered as PCL orders
// its output (by z, then y, then x leaf).
std::map<std::array<int, 3>, int> leaf_counts(const SensorCloud& c, double leaf_m) {
  const float inv = 1.0f / static_cast<float>(leaf_m);
  std::map<std::array<int, 3>, int> counts;
  for (const Eigen::Vector3f& p : c.points_W) {
    if (!p.allFinite()) continue;
    auto i = [&](int a) { return static_cast<int>(std::floor(p[a] * inv)); };
    ++counts[{i(2), i(1), i(0)}];
  }
  return counts;
}

// Same leaves (PCL's: every occupied leaf once, in its order) as pcl::VoxelGrid, and each
// centroid coordinate within 1e-6 m of PCL's, or where a float sum's rounding is larger, within
// its bound: two float sums of the same n terms in different orders (PCL's order is its
// unstable sort's) differ by at most 2 (n - 1) eps sum |x|, so the means by 2 (n - 1) eps |x|.
void expect_same_as_pcl(const FusedCloud& cloud, double leaf_m) {
  const FusedCloud ours = voxel_grid(cloud, leaf_m), pcl = voxel_grid_pcl(cloud, leaf_m);
  ASSERT_EQ(ours.size(), pcl.size());
  const float eps = std::numeric_limits<float>::epsilon();
  for (size_t s = 0; s < ours.size(); ++s) {
    const std::map<std::array<int, 3>, int> counts = leaf_counts(cloud[s], leaf_m);
    ASSERT_EQ(ours[s].points_W.size(), counts.size()) << cloud[s].sensor;
    ASSERT_EQ(pcl[s].points_W.size(), counts.size()) << cloud[s].sensor;
    EXPECT_EQ(ours[s].origin_W, pcl[s].origin_W);
    EXPECT_EQ(ours[s].max_range_m, pcl[s].max_range_m);
    size_t i = 0;
    for (const auto& [leaf, n] : counts) {
      for (int a = 0; a < 3; ++a) {
        const float x = ours[s].points_W[i][a], y = pcl[s].points_W[i][a];
        const float bound = 2.0f * static_cast<float>(n - 1) * eps * (std::abs(y) + 1e-3f);
        ASSERT_LE(std::abs(x - y), std::max(1e-6f, bound))
            << cloud[s].sensor << " leaf " << i << " of " << n << " points, axis " << a;
        // In its leaf, to the rounding of the mean.
        const double lo = leaf[static_cast<size_t>(2 - a)] * leaf_m;
        EXPECT_GE(x, lo - 1e-5);
        EXPECT_LE(x, lo + leaf_m + 1e-5);
      }
      ++i;
    }
  }
}

TEST(VoxelDownsample, MatchesPclVoxelGridOnRandomCloudsWithPointsOnLeafBoundaries) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-7.3f, 12.1f);
  SensorCloud spread, clustered;
  spread.sensor = "spread";
  clustered.sensor = "clustered";
  clustered.origin_W = Eigen::Vector3d(1.0, -2.0, 3.0);
  for (int i = 0; i < 20000; ++i) spread.points_W.emplace_back(u(rng), u(rng), u(rng));
  // Many points per leaf, some exactly on leaf boundaries (multiples of the leaf), and NaNs.
  std::uniform_int_distribution<int> grid(-30, 30);
  std::normal_distribution<float> jitter(0.0f, 0.03f);
  for (int i = 0; i < 20000; ++i) {
    const Eigen::Vector3f c(0.1f * static_cast<float>(grid(rng)),
                            0.1f * static_cast<float>(grid(rng)),
                            0.05f * static_cast<float>(grid(rng)));
    clustered.points_W.push_back(i % 3 == 0 ? c
                                            : c + Eigen::Vector3f(jitter(rng), jitter(rng), 0.0f));
    if (i % 1000 == 0) clustered.points_W.emplace_back(std::nanf(""), 0.0f, 1.0f);
  }
  for (double leaf : {0.1, 0.25, 0.07}) expect_same_as_pcl({spread, clustered}, leaf);
  // A cloud of one point, and one of nothing but NaN.
  SensorCloud one, none;
  one.points_W.emplace_back(-0.1f, 0.2f, 0.3f);
  none.points_W.emplace_back(std::nanf(""), 0.0f, 0.0f);
  expect_same_as_pcl({one, none}, 0.1);
  EXPECT_EQ(voxel_grid({none}, 0.1)[0].points_W.size(), 0u);
}

struct RigFrame {
  Scene scene = load_scene(std::string(BACKHOE_SCENES_DIR) + "/truck_loading.yaml");
  Backhoe robot = Backhoe::from_urdf_file(scene.robot.urdf_path);
  SensorFrame frame = SensorSimulator(scene, robot).simulate(scene.robot.initial_q, 1);
};
const RigFrame& rig() {
  static const RigFrame r;
  return r;
}

TEST(VoxelDownsample, MatchesPclVoxelGridOnTheRigsClouds) {
  FusedCloud clouds;
  for (const LaserScan& scan : rig().frame.scans) clouds.push_back(laser_to_cloud(scan));
  const StereoPair& pair = *rig().frame.stereo;
  clouds.push_back(disparity_to_cloud(match_stereo(pair), pair.spec, pair.X_WS));
  ASSERT_GT(total_points(clouds), 100000u);
  expect_same_as_pcl(clouds, 0.1);
  expect_same_as_pcl(clouds, 0.2);
}

TEST(DisparityRange, SearchesOnlyWhatTheCamerasRangeCanProduce) {
  StereoSpec spec = rig().frame.stereo->spec;  // f b = 150 px m, 15 m, 64 disparities
  const DisparitySearch full = disparity_search(spec, DisparityRange::kSpec);
  EXPECT_EQ(full.min_px, 0);
  EXPECT_EQ(full.count, 64);
  // floor(150 / 15) - 1 = 9, then the multiple of 16 that stays within [0, 64).
  const DisparitySearch near = disparity_search(spec, DisparityRange::kSensorRange);
  EXPECT_EQ(near.min_px, 9);
  EXPECT_EQ(near.count, 48);
  spec.max_range_m = 100.0;  // reaches disparity 1: nothing to cut
  EXPECT_EQ(disparity_search(spec, DisparityRange::kSensorRange).min_px, 0);
  EXPECT_EQ(disparity_search(spec, DisparityRange::kSensorRange).count, 64);
  spec.max_range_m = 2.0;  // 75 px, beyond the spec's 64: one block of 16 still searched
  EXPECT_EQ(disparity_search(spec, DisparityRange::kSensorRange).count, 16);
}

// On the rig's pair the shorter search finds the disparities the whole search finds, where
// both search: 99 % of the pixels valid in both agree within half a pixel, and the clouds have
// about as many points (the shorter search has fewer rivals for its uniqueness test).
TEST(DisparityRange, ShorterSearchFindsTheSameDisparitiesOnTheRig) {
  const StereoPair& pair = *rig().frame.stereo;
  const DisparityImage all = match_stereo(pair, DisparityRange::kSpec);
  const DisparityImage cut = match_stereo(pair, DisparityRange::kSensorRange);
  const DisparitySearch s = disparity_search(pair.spec, DisparityRange::kSensorRange);
  size_t both = 0, agree = 0;
  for (size_t i = 0; i < all.disparity_px.size(); ++i) {
    const float a = all.disparity_px[i], c = cut.disparity_px[i];
    if (!(a > s.min_px + 1.0f && a < s.min_px + s.count - 2.0f) || !(c > 0.0f)) continue;
    ++both;
    agree += std::abs(a - c) <= 0.5f;
  }
  ASSERT_GT(both, all.disparity_px.size() / 4);
  EXPECT_GE(static_cast<double>(agree), 0.99 * static_cast<double>(both));
  const size_t n_all = disparity_to_cloud(all, pair.spec, pair.X_WS).points_W.size();
  const size_t n_cut = disparity_to_cloud(cut, pair.spec, pair.X_WS).points_W.size();
  EXPECT_NEAR(static_cast<double>(n_cut), static_cast<double>(n_all), 0.05 * n_all);
  for (float d : cut.disparity_px) {
    if (d > 0.0f) {
      ASSERT_GE(d, static_cast<float>(s.min_px));
    }
  }
}

}  // namespace
}  // namespace backhoe
