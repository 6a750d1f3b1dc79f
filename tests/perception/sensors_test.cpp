// Laser simulation and shadow filter, stereo rendering and block matching.
#include "core/perception/sensors.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace backhoe {
namespace {

using ::testing::HasSubstr;

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

LaserSpec line_laser(int steps, double fov_rad) {
  LaserSpec spec;
  spec.name = "line";
  spec.beams = 1;
  spec.steps = steps;
  spec.horizontal_min_rad = -0.5 * fov_rad;
  spec.horizontal_max_rad = 0.5 * fov_rad;
  spec.min_range_m = 0.1;
  spec.max_range_m = 40.0;
  return spec;
}

// A 2D scan with a near wall, a far wall and hand-injected veiling points between them at the
// depth edge: the filter removes the veils, keeps every point of the near surface (the real edge)
// and of the far one beyond `neighbors` of the edge.
TEST(ShadowFilter, RemovesInjectedVeilingPointsAndKeepsRealEdges) {
  LaserScan scan;
  scan.spec = line_laser(200, 1.0);
  scan.ranges.assign(200, kNaN);
  for (int s = 0; s < 200; ++s) {
    if (s < 100) scan.ranges[s] = 5.0f;
    if (s >= 105) scan.ranges[s] = 10.0f;
  }
  for (int s = 100; s < 105; ++s) scan.ranges[s] = 5.0f + (s - 99) * (5.0f / 6.0f);
  const ShadowFilterSettings settings;  // 10 / 170 deg, window 1, neighbours 1
  const size_t removed = shadow_filter(scan, settings);
  for (int s = 100; s < 105; ++s) EXPECT_TRUE(std::isnan(scan.ranges[s])) << "veil at " << s;
  for (int s = 0; s < 100; ++s) EXPECT_FLOAT_EQ(scan.ranges[s], 5.0f) << "near surface " << s;
  for (int s = 105 + settings.neighbors; s < 200; ++s) {
    EXPECT_FLOAT_EQ(scan.ranges[s], 10.0f) << "far surface " << s;
  }
  EXPECT_LE(removed, 5u + settings.neighbors);
}

TEST(ShadowFilter, KeepsAWallSeenObliquely) {
  // A flat wall at 60 deg incidence: no depth edge, nothing to remove.
  LaserScan scan;
  scan.spec = line_laser(181, 1.0);
  for (int s = 0; s < 181; ++s) {
    const double h = -0.5 + s * (1.0 / 180.0);
    // Line x cos(a) + y sin(a) = 6 with a = 0.5 rad: range = 6 / cos(h - a).
    scan.ranges.push_back(static_cast<float>(6.0 / std::cos(h - 0.5)));
  }
  EXPECT_EQ(shadow_filter(scan), 0u);
}

TEST(ShadowFilter, RejectsBadSettings) {
  LaserScan scan;
  scan.spec = line_laser(10, 1.0);
  scan.ranges.assign(10, 1.0f);
  ShadowFilterSettings s;
  s.min_angle_rad = 0.0;
  EXPECT_THAT([&] { shadow_filter(scan, s); },
              testing::ThrowsMessage<std::invalid_argument>(HasSubstr("angles")));
  s = {};
  s.window = -1;
  EXPECT_THROW(shadow_filter(scan, s), std::invalid_argument);
}

// A real laser against a box in front of a wall: the simulator's mixed returns at the box's
// edges lie between the surfaces, and the filter removes all of them.
TEST(LaserSim, VeilingPointsAtDepthEdgesAreRemovedByTheShadowFilter) {
  Eigen::Isometry3d X_box = Eigen::Isometry3d::Identity();
  X_box.translation() = Eigen::Vector3d(4.5, 0.0, 0.0);
  Eigen::Isometry3d X_wall = Eigen::Isometry3d::Identity();
  X_wall.translation() = Eigen::Vector3d(10.05, 0.0, 0.0);
  const RayCaster caster({box_mesh(Eigen::Vector3d(1.0, 1.0, 1.0), X_box),
                          box_mesh(Eigen::Vector3d(0.1, 30.0, 30.0), X_wall)});
  LaserSpec spec = line_laser(360, 1.2);
  spec.beams = 5;
  spec.vertical_min_rad = -0.05;
  spec.vertical_max_rad = 0.05;
  spec.range_noise_std_m = 0.01;
  LaserScan scan = simulate_laser(caster, spec, Eigen::Isometry3d::Identity(), 7);
  auto count_between = [](const LaserScan& s) {
    int n = 0;
    for (int b = 0; b < s.spec.beams; ++b) {
      for (int k = 0; k < s.spec.steps; ++k) {
        const float r = s.at(b, k);
        if (std::isnan(r)) continue;
        const double x = r * s.direction_S(b, k).x();
        if (x > 4.1 && x < 9.9) ++n;
      }
    }
    return n;
  };
  const int veils_before = count_between(scan);
  EXPECT_GE(veils_before, 2 * spec.beams);  // both edges of the box, every beam
  const size_t valid_before = laser_to_cloud(scan).points_W.size();
  shadow_filter(scan);
  EXPECT_EQ(count_between(scan), 0);
  // Only the veils and a few points per edge and beam go (ScanShadowsFilter also drops the
  // first far point next to a veil: `neighbors` = 1).
  EXPECT_GE(laser_to_cloud(scan).points_W.size() + 8 * spec.beams, valid_before);
}

// Single rays, packets of 8 and ray streams find the same first hits (the sensors use streams).
TEST(RayCaster, BatchModesFindTheHitsOfSingleRays) {
  Eigen::Isometry3d X_box = Eigen::Isometry3d::Identity();
  X_box.translation() = Eigen::Vector3d(4.0, 0.5, 0.0);
  Eigen::Isometry3d X_wall = Eigen::Isometry3d::Identity();
  X_wall.translation() = Eigen::Vector3d(9.0, 0.0, 0.0);
  const RayCaster caster({box_mesh(Eigen::Vector3d(1.0, 1.0, 1.0), X_box),
                          box_mesh(Eigen::Vector3d(0.1, 6.0, 6.0), X_wall)});
  std::vector<Eigen::Vector3f> dirs;
  for (int i = 0; i < 203; ++i) {  // not a multiple of 8
    const double a = -0.8 + 0.008 * i, b = 0.3 * std::sin(0.1 * i);
    dirs.push_back(Eigen::Vector3f(static_cast<float>(std::cos(a) * std::cos(b)),
                                   static_cast<float>(std::sin(a) * std::cos(b)),
                                   static_cast<float>(std::sin(b))));
  }
  const Eigen::Vector3f o(0.0f, 0.0f, 0.1f);
  size_t hits_box = 0, misses = 0;
  for (RayBatchMode mode : {RayBatchMode::kSingle, RayBatchMode::kPacket8, RayBatchMode::kStream}) {
    std::vector<RayHit> hits;
    caster.cast_batch(o, dirs, 0.0f, 50.0f, hits, mode);
    ASSERT_EQ(hits.size(), dirs.size());
    for (size_t i = 0; i < dirs.size(); ++i) {
      const RayHit single = caster.cast(o, dirs[i], 0.0f, 50.0f);
      ASSERT_EQ(hits[i].hit, single.hit) << i;
      EXPECT_EQ(hits[i].mesh, single.mesh) << i;
      EXPECT_NEAR(hits[i].distance_m, single.distance_m, 1e-5f) << i;
      EXPECT_NEAR((hits[i].normal_W - single.normal_W).norm(), 0.0f, 1e-5f) << i;
      if (mode == RayBatchMode::kSingle) {
        hits_box += single.mesh == 0;
        misses += !single.hit;
      }
    }
  }
  EXPECT_GT(hits_box, 5u);
  EXPECT_GT(misses, 5u);
}

TEST(LaserSim, RejectsNegativeRangesAndEmptyScans) {
  const RayCaster caster({});
  LaserSpec spec = line_laser(10, 1.0);
  spec.max_range_m = -5.0;
  EXPECT_THAT([&] { simulate_laser(caster, spec, Eigen::Isometry3d::Identity(), 1); },
              testing::ThrowsMessage<std::invalid_argument>(HasSubstr("max_range = -5")));
  spec = line_laser(0, 1.0);
  EXPECT_THAT([&] { simulate_laser(caster, spec, Eigen::Isometry3d::Identity(), 1); },
              testing::ThrowsMessage<std::invalid_argument>(HasSubstr("steps")));
  // A laser that sees nothing gives an all-NaN scan and an empty cloud, not a crash.
  const LaserScan empty =
      simulate_laser(caster, line_laser(10, 1.0), Eigen::Isometry3d::Identity(), 1);
  EXPECT_TRUE(
      std::all_of(empty.ranges.begin(), empty.ranges.end(), [](float r) { return std::isnan(r); }));
  EXPECT_TRUE(laser_to_cloud(empty).points_W.empty());
}

StereoSpec small_stereo() {
  StereoSpec spec;
  spec.name = "cam";
  spec.width_px = 320;
  spec.height_px = 240;
  spec.focal_px = 250.0;
  spec.baseline_m = 0.2;
  spec.image_noise_std = 2.0;
  spec.num_disparities = 64;
  spec.block_size = 11;
  spec.max_range_m = 15.0;
  return spec;
}

// A caster layered over a base (the sensors' static scene plus the arm of a frame) finds the
// hits of one caster of all the meshes, with the same mesh indices, in every batch mode; the
// box in the layer hides part of the wall of the base, and the base's box part of the layer's far
// box.
TEST(RayCaster, ALayerOverABaseFindsTheHitsOfOneCasterOfAllMeshes) {
  auto box_at = [](double x, double y, const Eigen::Vector3d& size, const std::string& cat) {
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.translation() = Eigen::Vector3d(x, y, 0.0);
    TriangleMesh m = box_mesh(size, X);
    m.category = cat;
    return m;
  };
  const std::vector<TriangleMesh> base = {box_at(4.0, 0.5, {1.0, 1.0, 1.0}, "truck"),
                                          box_at(9.0, 0.0, {0.1, 6.0, 6.0}, "terrain")};
  const std::vector<TriangleMesh> layer = {box_at(3.0, -1.0, {0.5, 0.5, 0.5}, "robot"),
                                           TriangleMesh{},
                                           box_at(6.0, 1.6, {0.4, 0.4, 4.0}, "robot")};
  std::vector<TriangleMesh> all = base;
  all.insert(all.end(), layer.begin(), layer.end());
  const RayCaster one(all);
  const RayCaster layered(std::make_shared<const RayCaster>(base), layer);
  ASSERT_EQ(layered.num_meshes(), one.num_meshes());
  for (int m = 0; m < one.num_meshes(); ++m) EXPECT_EQ(layered.category(m), one.category(m));
  std::vector<Eigen::Vector3f> dirs;
  for (int i = 0; i < 301; ++i) {
    const double a = -0.9 + 0.006 * i, b = 0.2 * std::sin(0.13 * i);
    dirs.push_back(Eigen::Vector3f(static_cast<float>(std::cos(a) * std::cos(b)),
                                   static_cast<float>(std::sin(a) * std::cos(b)),
                                   static_cast<float>(std::sin(b))));
  }
  const Eigen::Vector3f o(0.0f, 0.0f, 0.1f);
  std::vector<int> per_mesh(all.size() + 1, 0);
  for (RayBatchMode mode : {RayBatchMode::kSingle, RayBatchMode::kPacket8, RayBatchMode::kStream}) {
    std::vector<RayHit> expected, hits;
    one.cast_batch(o, dirs, 0.0f, 50.0f, expected, mode);
    layered.cast_batch(o, dirs, 0.0f, 50.0f, hits, mode);
    ASSERT_EQ(hits.size(), dirs.size());
    for (size_t i = 0; i < dirs.size(); ++i) {
      const RayHit single = layered.cast(o, dirs[i], 0.0f, 50.0f);
      for (const RayHit& h : {hits[i], single}) {
        ASSERT_EQ(h.hit, expected[i].hit) << i;
        EXPECT_EQ(h.mesh, expected[i].mesh) << i;
        EXPECT_NEAR(h.distance_m, expected[i].distance_m, 1e-5f) << i;
        EXPECT_NEAR((h.normal_W - expected[i].normal_W).norm(), 0.0f, 1e-5f) << i;
      }
      if (mode == RayBatchMode::kStream) ++per_mesh[static_cast<size_t>(expected[i].mesh + 1)];
    }
  }
  // Every mesh but the empty one is the first hit of some ray, and some rays miss.
  for (size_t m : {0u, 1u, 2u, 4u}) EXPECT_GT(per_mesh[m + 1], 3) << "mesh " << m;
  EXPECT_EQ(per_mesh[4], 0);
  EXPECT_GT(per_mesh[0], 3);
  EXPECT_THROW(RayCaster(nullptr, layer), std::invalid_argument);
}

// The stereo images of a layered caster are those of one caster of the same meshes (the sensors
// layer the arm over the static scene per frame), and the image noise is N(0, image_noise_std)
// per pixel: the difference between a noisy and a noise-free render of the same scene has the
// spec's standard deviation and no mean, away from the clamped grey levels.
TEST(Stereo, ALayeredRenderIsTheSameImageAndItsNoiseHasTheSpecsSigma) {
  Eigen::Isometry3d X_plane = Eigen::Isometry3d::Identity();
  X_plane.translation() = Eigen::Vector3d(0.0, 0.0, 5.05);
  TriangleMesh plane = box_mesh(Eigen::Vector3d(30.0, 30.0, 0.1), X_plane);
  plane.category = "terrain";
  Eigen::Isometry3d X_box = Eigen::Isometry3d::Identity();
  X_box.translation() = Eigen::Vector3d(0.3, 0.1, 3.0);
  TriangleMesh box = box_mesh(Eigen::Vector3d(0.4, 0.4, 0.4), X_box);
  box.category = "robot";
  const RayCaster one({plane, box});
  const RayCaster layered(std::make_shared<const RayCaster>(std::vector<TriangleMesh>{plane}),
                          {box});
  StereoSpec spec = small_stereo();
  const StereoPair a = render_stereo(one, spec, Eigen::Isometry3d::Identity(), 5);
  const StereoPair b = render_stereo(layered, spec, Eigen::Isometry3d::Identity(), 5);
  EXPECT_EQ(a.left.pixels, b.left.pixels);
  EXPECT_EQ(a.right.pixels, b.right.pixels);
  // Same seed, same frame; another seed, other noise.
  EXPECT_EQ(render_stereo(one, spec, Eigen::Isometry3d::Identity(), 5).left.pixels, a.left.pixels);
  EXPECT_NE(render_stereo(one, spec, Eigen::Isometry3d::Identity(), 6).left.pixels, a.left.pixels);
  StereoSpec clean = spec;
  clean.image_noise_std = 0.0;
  spec.image_noise_std = 4.0;
  const StereoPair noisy = render_stereo(one, spec, Eigen::Isometry3d::Identity(), 7);
  const StereoPair flat = render_stereo(one, clean, Eigen::Isometry3d::Identity(), 7);
  double sum = 0.0, sum2 = 0.0;
  size_t n = 0;
  for (size_t i = 0; i < flat.left.pixels.size(); ++i) {
    if (flat.left.pixels[i] < 20 || flat.left.pixels[i] > 235) continue;
    const double d = static_cast<double>(noisy.left.pixels[i]) - flat.left.pixels[i];
    sum += d;
    sum2 += d * d;
    ++n;
  }
  ASSERT_GT(n, 2000u);
  const double mean = sum / static_cast<double>(n);
  // Rounding both images to grey levels adds about 2 * 1/12 to the variance.
  const double sigma = std::sqrt(sum2 / static_cast<double>(n) - mean * mean - 2.0 / 12.0);
  EXPECT_NEAR(mean, 0.0, 0.15);
  EXPECT_NEAR(sigma, 4.0, 0.2);
}

// A textured plane 5 m in front of the camera (OpenCV frame: z forward): disparity
// f * b / z = 10 px; one sixteenth of a pixel is 3 cm of depth there. Stated tolerance: median
// depth error under 5 cm, 95 % of the points within 15 cm, half of the image matched.
TEST(Stereo, BlockMatchingRecoversTheDepthOfATexturedPlane) {
  Eigen::Isometry3d X_plane = Eigen::Isometry3d::Identity();
  X_plane.translation() = Eigen::Vector3d(0.0, 0.0, 5.05);
  TriangleMesh plane = box_mesh(Eigen::Vector3d(30.0, 30.0, 0.1), X_plane);
  plane.category = "terrain";
  const RayCaster caster({plane});
  const StereoSpec spec = small_stereo();
  const StereoPair pair = render_stereo(caster, spec, Eigen::Isometry3d::Identity(), 3);
  const DisparityImage disparity = match_stereo(pair);
  const SensorCloud cloud = disparity_to_cloud(disparity, spec, Eigen::Isometry3d::Identity());
  ASSERT_GE(cloud.points_W.size(), static_cast<size_t>(spec.width_px * spec.height_px / 2));
  std::vector<double> err;
  for (const Eigen::Vector3f& p : cloud.points_W) err.push_back(std::abs(p.z() - 5.0));
  std::sort(err.begin(), err.end());
  EXPECT_LT(err[err.size() / 2], 0.05);
  EXPECT_LT(err[err.size() * 95 / 100], 0.15);
}

TEST(Stereo, RejectsAZeroBaselineAndBadMatcherSettings) {
  const RayCaster caster({});
  StereoSpec spec = small_stereo();
  spec.baseline_m = 0.0;
  EXPECT_THAT([&] { render_stereo(caster, spec, Eigen::Isometry3d::Identity(), 1); },
              testing::ThrowsMessage<std::invalid_argument>(HasSubstr("baseline = 0")));
  spec = small_stereo();
  spec.num_disparities = 50;
  EXPECT_THAT([&] { validate_stereo_spec(spec); },
              testing::ThrowsMessage<std::invalid_argument>(HasSubstr("num_disparities")));
  // A camera that sees only sky matches nothing: an empty cloud.
  const StereoPair sky = render_stereo(caster, small_stereo(), Eigen::Isometry3d::Identity(), 1);
  EXPECT_TRUE(disparity_to_cloud(match_stereo(sky), sky.spec, sky.X_WS).points_W.empty());
}

}  // namespace
}  // namespace backhoe
