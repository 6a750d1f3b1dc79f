// The dig allowance on a perceived map (issue 20): perceived_soil_voxels() on a synthetic
// trench measured by a sensor with stereo-like range noise (sigma growing with the square of the
// range), with a pole standing on the trench floor and a truck-like wall on the bank beyond its
// end, both inside the dig zone. The soil the terrain explains is labelled, steep walls
// included; the pole, the wall and the ground they stand on stay obstacles.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>

#include "core/collision/voxel_map.h"
#include "core/perception/trial_perception.h"
#include "core/scene/scene.h"

namespace backhoe {
namespace {

using ::testing::HasSubstr;

constexpr double kRes = 0.1;
// Laser-like floor plus the stereo term of a 500 px, 0.3 m baseline pair at a quarter pixel.
constexpr double kSigma0_m = 0.02;
constexpr double kSigmaPerM2 = 0.25 / (500.0 * 0.3);
const Eigen::Vector3d kSensor_W(0.0, 0.0, 2.5);
const Eigen::Vector2d kPole_W(4.0, 0.1);
constexpr double kPoleRadius_m = 0.15;
constexpr double kWallX_m = 7.5;
constexpr double kWallHalfWidth_m = 1.2;

struct Key3Less {
  bool operator()(const VoxelKey& a, const VoxelKey& b) const {
    return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
  }
};
using KeySet = std::set<VoxelKey, Key3Less>;

Terrain trench_site() {
  Terrain t;
  t.origin_xy = Eigen::Vector2d(-5, -5);
  t.size_xy = Eigen::Vector2d(20, 10);
  t.resolution_m = 0.2;
  Trench tr;
  tr.name = "trench";
  tr.start_xy = Eigen::Vector2d(2.0, 0.0);
  tr.end_xy = Eigen::Vector2d(6.0, 0.0);
  tr.width_m = 1.6;
  tr.depth_m = 1.5;
  t.trenches.push_back(tr);
  return t;
}

// A surface point as the sensor measures it: moved along its ray by the range noise.
Eigen::Vector3f measured(const Eigen::Vector3d& s, std::mt19937_64& rng) {
  const Eigen::Vector3d ray = s - kSensor_W;
  const double r = ray.norm();
  std::normal_distribution<double> noise(0.0, kSigma0_m + r * r * kSigmaPerM2);
  return (s + noise(rng) * ray / r).cast<float>();
}

struct Scan {
  SensorCloud cloud;
  KeySet terrain, objects;  // voxels holding a point of the terrain / of the pole or the wall
};

Scan scan_site(const Heightfield& hf) {
  std::mt19937_64 rng(20);
  Scan scan;
  scan.cloud.sensor = "stereo-like";
  scan.cloud.origin_W = kSensor_W;
  scan.cloud.range_sigma_m = kSigma0_m;
  scan.cloud.range_sigma_per_m2 = kSigmaPerM2;
  const auto add = [&](const Eigen::Vector3d& s, KeySet* into) {
    const Eigen::Vector3f p = measured(s, rng);
    scan.cloud.points_W.push_back(p);
    into->insert(voxel_key(p.cast<double>(), kRes));
  };
  // The heightfield's mesh as sampled (its trench walls slope across one 0.2 m cell).
  for (double x = 1.0; x <= 8.5; x += 0.02) {
    for (double y = -2.0; y <= 2.0; y += 0.02) {
      if (std::hypot(x - kPole_W.x(), y - kPole_W.y()) < kPoleRadius_m) continue;
      add(Eigen::Vector3d(x, y, hf.height_at(x, y)), &scan.terrain);
    }
  }
  for (double z = -1.5; z <= 1.5; z += 0.02) {
    for (double a = 0.0; a < 2 * M_PI; a += 0.1) {
      add(Eigen::Vector3d(kPole_W.x() + kPoleRadius_m * std::cos(a),
                          kPole_W.y() + kPoleRadius_m * std::sin(a), z),
          &scan.objects);
    }
  }
  for (double z = 0.0; z <= 1.6; z += 0.02) {
    for (double y = -kWallHalfWidth_m; y <= kWallHalfWidth_m; y += 0.02)
      add(Eigen::Vector3d(kWallX_m, y, z), &scan.objects);
  }
  return scan;
}

std::vector<VoxelKey> occupied_of(const Scan& scan) {
  KeySet all = scan.terrain;
  all.insert(scan.objects.begin(), scan.objects.end());
  return std::vector<VoxelKey>(all.begin(), all.end());
}

const Eigen::AlignedBox3d kZone(Eigen::Vector3d(1.5, -2.0, -3.0), Eigen::Vector3d(8.5, 2.0, 3.0));

TEST(PerceivedSoil, TheTrenchIsSoilThePoleAndTheWallAndTheirGroundAreNot) {
  const Terrain terrain = trench_site();
  const Heightfield hf = terrain.sample();
  const Scan scan = scan_site(hf);
  const std::vector<VoxelKey> occupied = occupied_of(scan);
  const auto tolerances = voxel_measurement_tolerances({scan.cloud}, kRes, {kZone});
  const std::vector<VoxelKey> labels =
      perceived_soil_voxels(occupied, kRes, hf, {kZone}, tolerances);
  const KeySet soil(labels.begin(), labels.end());

  for (const VoxelKey& k : scan.objects) {
    EXPECT_FALSE(soil.count(k)) << "object voxel labelled soil: " << k.transpose();
  }
  // The ground under and beside the pole (its foot perceived up to its tolerance sideways).
  for (const VoxelKey& k : soil) {
    const Eigen::Vector3d c = voxel_center(k, kRes);
    EXPECT_GT((c.head<2>() - kPole_W).norm(), kPoleRadius_m + kRes) << c.transpose();
    EXPECT_FALSE(std::abs(c.x() - kWallX_m) < 2 * kRes && std::abs(c.y()) < kWallHalfWidth_m + kRes)
        << c.transpose();
  }
  // Away from both objects every voxel of the trench (floor, side and end walls) and its banks
  // is soil, up to the noise's tails beyond the tolerance (3 sigma).
  int terrain_voxels = 0, missed = 0, missed_before = 0;
  const std::vector<VoxelKey> before =
      terrain_voxels_near_surface(occupied, kRes, terrain, kRes, {kZone});
  const KeySet old_rule(before.begin(), before.end());
  for (const VoxelKey& k : scan.terrain) {
    const Eigen::Vector3d c = voxel_center(k, kRes);
    if (scan.objects.count(k) || !kZone.contains(c) || (c.head<2>() - kPole_W).norm() < 1.2 ||
        c.x() > kWallX_m - 1.2) {
      continue;
    }
    ++terrain_voxels;
    missed += soil.count(k) == 0;
    missed_before += old_rule.count(k) == 0;
  }
  ASSERT_GT(terrain_voxels, 4000);
  EXPECT_LT(missed, terrain_voxels / 200) << missed << " of " << terrain_voxels;
  // The fixed one-voxel band over the analytic surface (vertical walls where the mesh's slope
  // across a cell) missed the walls and the noisy far floor: the refusals of the dig.
  EXPECT_GT(missed_before, 5 * missed + 20) << missed_before << " vs " << missed;
}

TEST(PerceivedSoil, AnOutlierInTheAirIsNoSoilAndNoObject) {
  const Terrain terrain = trench_site();
  const Heightfield hf = terrain.sample();
  // The trench floor at z = -1.5 seen point-blank (no noise), one stray point 0.7 m above it.
  std::vector<VoxelKey> occupied;
  for (int x = 30; x < 50; ++x) {
    for (int y = -5; y < 5; ++y) occupied.emplace_back(x, y, -16);
  }
  const VoxelKey stray(40, 0, -8);
  occupied.push_back(stray);
  const std::vector<VoxelKey> soil = perceived_soil_voxels(occupied, kRes, hf, {kZone});
  EXPECT_EQ(soil.size(), occupied.size() - 1);
  EXPECT_FALSE(std::binary_search(soil.begin(), soil.end(), stray, Key3Less()));
  // Two voxels stacked on the floor are an object: the floor around them is no longer soil.
  occupied.back() = VoxelKey(40, 0, -15);
  occupied.emplace_back(40, 0, -14);
  occupied.emplace_back(40, 0, -13);
  const std::vector<VoxelKey> with_object = perceived_soil_voxels(occupied, kRes, hf, {kZone});
  EXPECT_FALSE(
      std::binary_search(with_object.begin(), with_object.end(), VoxelKey(40, 0, -16), Key3Less()));
  EXPECT_FALSE(
      std::binary_search(with_object.begin(), with_object.end(), VoxelKey(41, 1, -16), Key3Less()));
  EXPECT_TRUE(
      std::binary_search(with_object.begin(), with_object.end(), VoxelKey(43, 0, -16), Key3Less()));
  // Outside every zone nothing is soil.
  const Eigen::AlignedBox3d elsewhere(Eigen::Vector3d(-4, -4, -1), Eigen::Vector3d(-3, -3, 1));
  EXPECT_TRUE(perceived_soil_voxels(occupied, kRes, hf, {elsewhere}).empty());
}

TEST(PerceivedSoil, BadToleranceOrSurfaceIsAClearError) {
  const Heightfield hf = trench_site().sample();
  const std::vector<VoxelKey> one{VoxelKey(0, 0, 0)};
  EXPECT_THAT(
      [&] {
        perceived_soil_voxels(one, kRes, hf, {kZone}, {{one[0], -0.1}});
      },
      ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("tolerance -0.1")));
  EXPECT_THAT([&] { perceived_soil_voxels(one, kRes, Heightfield{}, {kZone}); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("empty")));
  EXPECT_THAT([&] { voxel_measurement_tolerances({}, 0.0, {}); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("resolution 0")));
}

}  // namespace
}  // namespace backhoe
