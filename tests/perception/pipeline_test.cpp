// Voxel grid, self filter, OctoMap map building and .bt io, bad input.
#include "core/perception/pipeline.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <random>

#include "core/scene/scene.h"

namespace backhoe {
namespace {

using ::testing::HasSubstr;

const Backhoe& robot() {
  static const Backhoe r = Backhoe::from_urdf_file(
      load_scene(std::string(BACKHOE_SCENES_DIR) + "/truck_loading.yaml").robot.urdf_path);
  return r;
}

// Points sampled uniformly on every triangle of the robot's posed shapes, at random joint states
// inside the limits: the self filter (with its default padding, and with none) removes them all.
TEST(SelfFilter, RemovesEveryPointSampledOnTheRobotSurface) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
  X_WB.translation() = Eigen::Vector3d(1.0, -2.0, 0.5);
  for (double padding : {0.0, PerceptionSettings{}.self_padding_m}) {
    SelfFilter filter(robot(), X_WB, padding);
    for (int trial = 0; trial < 20; ++trial) {
      Eigen::Vector4d q;
      for (int j = 0; j < kNumJoints; ++j) {
        const JointLimits& l = robot().limits()[static_cast<size_t>(j)];
        q[j] = l.lower_rad + unit(rng) * (l.upper_rad - l.lower_rad);
      }
      SensorCloud cloud;
      for (const TriangleMesh& mesh : robot_meshes(robot(), X_WB, q)) {
        for (const Eigen::Vector3i& t : mesh.triangles) {
          double a = unit(rng), b = unit(rng);
          if (a + b > 1.0) {
            a = 1.0 - a;
            b = 1.0 - b;
          }
          const Eigen::Vector3d p = mesh.vertices[t[0]] +
                                    a * (mesh.vertices[t[1]] - mesh.vertices[t[0]]) +
                                    b * (mesh.vertices[t[2]] - mesh.vertices[t[0]]);
          cloud.points_W.push_back(p.cast<float>());
        }
      }
      const size_t n = cloud.points_W.size();
      ASSERT_GT(n, 100u);
      cloud.points_W.push_back(Eigen::Vector3f(30.0f, 30.0f, 0.0f));  // far from the robot
      cloud.origin_W = Eigen::Vector3d(30.0, 30.0, 10.0);             // right above it
      FusedCloud fused{cloud};
      filter.set_state(q);
      EXPECT_EQ(filter.apply(fused), n) << "padding " << padding << " q " << q.transpose();
      ASSERT_EQ(fused[0].points_W.size(), 1u);
    }
  }
  EXPECT_THAT([&] { SelfFilter(robot(), X_WB, -0.1); },
              testing::ThrowsMessage<std::invalid_argument>(HasSubstr("padding = -0.1")));
}

// The shadow test (robot_body_filter's): a point the sensor can only have seen through the arm
// is dropped, and so is a point within the sensor's own error of the arm; a point beside the
// arm, or beyond a shape the sensor sits inside, is kept.
TEST(SelfFilter, DropsPointsSeenThroughTheArmOrWithinTheSensorsErrorOfIt) {
  const Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
  const Eigen::Vector4d q = Eigen::Vector4d(0.0, 0.5, 1.5, 0.5);  // the arm in the x-z plane
  SelfFilter filter(robot(), X_WB, 0.2);
  filter.set_state(q);
  Eigen::Vector3f centre = Eigen::Vector3f::Zero();  // of the bucket's first shape
  for (const LinkShape& shape : robot().collision_shapes()) {
    if (shape.link != LinkId::kBucket) continue;
    centre = (robot().forward_kinematics(q)[static_cast<size_t>(LinkId::kBucket)] * shape.X_LS)
                 .translation()
                 .cast<float>();
    break;
  }
  // A sensor 10 m to the side of the bucket, looking at it across the arm's plane.
  const Eigen::Vector3f u = Eigen::Vector3f::UnitY();
  const Eigen::Vector3f sensor = centre + 10.0f * u;
  ASSERT_TRUE(filter.on_robot(centre));
  ASSERT_FALSE(filter.on_robot(sensor));
  const Eigen::Vector3f behind = centre - 3.0f * u;  // past the bucket on the same ray
  ASSERT_FALSE(filter.on_robot(behind));
  EXPECT_TRUE(filter.seen_through_robot(sensor, behind));
  // Out beyond the bucket tip (the arm's farthest point): a ray that misses the arm.
  const Eigen::Vector3f side = behind + Eigen::Vector3f(4.0f, 0.0f, 0.0f);
  EXPECT_FALSE(filter.seen_through_robot(sensor, side, 0.2f));
  // A shape hides nothing from a sensor inside it (a camera in the cab's box).
  EXPECT_FALSE(filter.seen_through_robot(centre, centre - 0.05f * u));
  SensorCloud cloud;
  cloud.origin_W = sensor.cast<double>();
  cloud.points_W = {behind, side};
  FusedCloud fused{cloud};
  size_t shadowed = 0;
  EXPECT_EQ(filter.apply(fused, &shadowed), 1u);
  EXPECT_EQ(shadowed, 1u);
  ASSERT_EQ(fused[0].points_W.size(), 1u);
  EXPECT_EQ(fused[0].points_W[0], side);
  // A point seen through the arm clears its ray only up to the arm.
  ASSERT_EQ(fused[0].free_ends_W.size(), 1u);
  EXPECT_TRUE(filter.on_robot(fused[0].free_ends_W[0] - 0.01f * u));
  EXPECT_GT((fused[0].free_ends_W[0] - behind).norm(), 3.0f);
  // Where the ray along -u enters the padded bucket, and the true one.
  float padded = 0.0f, bare = 0.0f;
  while (padded < 10.0f && !filter.on_robot(sensor - padded * u)) padded += 0.005f;
  SelfFilter no_padding(robot(), X_WB, 0.0);
  no_padding.set_state(q);
  while (bare < 10.0f && !no_padding.on_robot(sensor - bare * u)) bare += 0.005f;
  ASSERT_LT(padded, bare);
  // A point 5 cm in front of the padded bucket: kept by an exact sensor, dropped by a stereo
  // camera, whose range is uncertain by more than the 0.25 m to the bucket at 10 m (it may be
  // the bucket's own surface, measured nearer).
  const Eigen::Vector3f front = sensor - (padded - 0.05f) * u;
  ASSERT_FALSE(filter.on_robot(front));
  SensorCloud exact_cloud = cloud, stereo_cloud = cloud;
  exact_cloud.points_W = {front};
  stereo_cloud.points_W = {front};
  stereo_cloud.range_sigma_per_m2 = kStereoDisparitySigmaPx / (500.0 * 0.3);
  FusedCloud a{exact_cloud}, b{stereo_cloud};
  EXPECT_EQ(filter.apply(a), 0u);
  EXPECT_EQ(filter.apply(b), 1u);
  // A point seen just past the bucket's edge, within the padding but beyond the bucket itself:
  // hidden, as the contains test pads the arm.
  Eigen::Vector3f past_edge = behind;
  while (past_edge.z() < behind.z() + 5.0f && filter.seen_through_robot(sensor, past_edge, 0.0f)) {
    past_edge.z() += 0.005f;
  }
  ASSERT_FALSE(filter.seen_through_robot(sensor, past_edge, 0.0f));
  ASSERT_TRUE(filter.seen_through_robot(sensor, past_edge, 0.2f));
  SensorCloud edge_cloud = cloud;
  edge_cloud.points_W = {past_edge};
  FusedCloud c{edge_cloud};
  EXPECT_EQ(filter.apply(c), 1u);
}

SensorCloud wall_cloud(double x, const Eigen::Vector3d& origin, double max_range) {
  SensorCloud c;
  c.sensor = "test";
  c.origin_W = origin;
  c.max_range_m = max_range;
  for (double y = -2.0; y <= 2.0; y += 0.05) {
    for (double z = -1.0; z <= 1.0; z += 0.05) {
      c.points_W.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z));
    }
  }
  return c;
}

TEST(PerceptionMap, ModelsFreeOccupiedAndUnknownAndClearsWhatMoved) {
  PerceptionMap map;
  // An object (the bucket) 3 m away, seen for two frames...
  for (int i = 0; i < 2; ++i) map.insert(wall_cloud(3.0, Eigen::Vector3d::Zero(), 20.0));
  EXPECT_EQ(map.state_at({3.02, 0.0, 0.0}), Occupancy::kOccupied);
  EXPECT_EQ(map.state_at({1.5, 0.0, 0.0}), Occupancy::kFree);
  EXPECT_EQ(map.state_at({5.0, 0.0, 0.0}), Occupancy::kUnknown);  // behind it
  EXPECT_EQ(map.state_at({0.0, 10.0, 0.0}), Occupancy::kUnknown);
  // ...then moves away: the rays now reach a wall at 6 m and clear where it was (two hits at
  // log-odds +0.85 take five misses at -0.41 to undo: OctoMap's default sensor model).
  for (int i = 0; i < 6; ++i) map.insert(wall_cloud(6.0, Eigen::Vector3d::Zero(), 20.0));
  EXPECT_EQ(map.state_at({3.02, 0.0, 0.0}), Occupancy::kFree);
  EXPECT_EQ(map.state_at({6.02, 0.0, 0.0}), Occupancy::kOccupied);
}

// The batch update (one walk of the tree per frame) must build exactly the tree that OctoMap's
// own updateNode per voxel builds: fresh nodes, repeated hits up to the clamping thresholds,
// a wall that moved, rays cut at the free-space range and the sensor range, and a map read back
// from a pruned .bt (so pruned nodes are expanded or left alone as OctoMap does).
TEST(PerceptionMap, BatchUpdateBuildsTheTreeOfOneUpdateNodePerVoxel) {
  MapSettings batch;
  batch.free_space_range_m = 4.5;
  batch.free_ray_leaf_m = 0.2;
  MapSettings reference = batch;
  reference.batch_update = false;
  PerceptionMap a(batch), b(reference);
  std::mt19937_64 rng(7);
  std::normal_distribution<float> noise(0.0f, 0.03f);
  auto noisy = [&](SensorCloud c) {
    for (Eigen::Vector3f& p : c.points_W) p += Eigen::Vector3f(noise(rng), noise(rng), noise(rng));
    return c;
  };
  std::vector<SensorCloud> frames;
  for (int i = 0; i < 7; ++i)
    frames.push_back(noisy(wall_cloud(3.0, Eigen::Vector3d::Zero(), 20.0)));
  for (int i = 0; i < 3; ++i) {
    frames.push_back(noisy(wall_cloud(6.0, Eigen::Vector3d(0.0, 0.3, 0.0), 5.5)));
    frames.push_back(noisy(wall_cloud(-2.5, Eigen::Vector3d(0.4, -0.2, 0.1), 20.0)));
  }
  for (const SensorCloud& c : frames) {
    a.insert(c);
    b.insert(c);
    ASSERT_EQ(a.to_ot(), b.to_ot());
  }
  EXPECT_GT(a.num_leaf_nodes(), 10000u);
  const std::string path =
      (std::filesystem::temp_directory_path() / "perception_test_batch.bt").string();
  a.write_bt(path);
  PerceptionMap pa = PerceptionMap::read_bt(path, batch),
                pb = PerceptionMap::read_bt(path, reference);
  std::remove(path.c_str());
  ASSERT_LT(pa.num_leaf_nodes(), a.num_leaf_nodes());  // the .bt is pruned
  for (int i = 0; i < 4; ++i) {
    const SensorCloud c = noisy(wall_cloud(1.5 + i, Eigen::Vector3d(0.0, 0.1 * i, 0.0), 20.0));
    pa.insert(c);
    pb.insert(c);
    ASSERT_EQ(pa.to_ot(), pb.to_ot()) << "frame " << i << " after the .bt";
  }
}

// Coarse free space: beyond its range free space is carved in 0.2 m cells, but every end point
// stays a 0.1 m occupied voxel and voxels the map already holds are updated one by one, so the
// occupied voxels are those of the voxel-by-voxel map, free space is free, with fewer nodes.
TEST(PerceptionMap, CoarseFreeSpaceKeepsEveryEndPointAndTheMapsDetail) {
  MapSettings fine;
  fine.free_space_range_m = 12.0;
  MapSettings coarse = fine;
  coarse.coarse_free_beyond_m = 1.0;
  PerceptionMap a(coarse), b(fine);
  const std::vector<SensorCloud> frames{
      wall_cloud(3.0, Eigen::Vector3d::Zero(), 20.0),
      wall_cloud(6.0, Eigen::Vector3d::Zero(), 20.0),  // seen through where the first wall was
      wall_cloud(3.0, Eigen::Vector3d(0.0, 0.5, 0.0), 20.0),
      wall_cloud(-4.0, Eigen::Vector3d(0.3, 0.0, 0.0), 20.0)};
  for (const SensorCloud& c : frames) {
    const InsertStats sa = a.insert(c), sb = b.insert(c);
    EXPECT_GT(sa.coarse_free_cells, 0u);
    EXPECT_LT(sa.free_voxels, sb.free_voxels);
    EXPECT_EQ(a.occupied_keys(), b.occupied_keys());
  }
  EXPECT_LT(a.num_leaf_nodes(), b.num_leaf_nodes() / 2);
  for (double x = 0.5; x < 2.9; x += 0.13) {
    EXPECT_EQ(a.state_at({x, 0.05, 0.05}), Occupancy::kFree) << x;
    EXPECT_EQ(b.state_at({x, 0.05, 0.05}), Occupancy::kFree) << x;
  }
  MapSettings bad = coarse;
  bad.batch_update = false;
  EXPECT_THAT([&] { PerceptionMap m(bad); },
              testing::ThrowsMessage<std::invalid_argument>(HasSubstr("needs batch_update")));
}

// What something else fills is freed (MapFusion::clear_arm: the arm's own cells), only inside
// the box given, each voxel once, and the rest of the map is as it was.
TEST(PerceptionMap, ClearOccupiedFreesTheVoxelsTakenInsideTheBox) {
  PerceptionMap map;
  for (int i = 0; i < 3; ++i) map.insert(wall_cloud(3.0, Eigen::Vector3d::Zero(), 20.0));
  const std::vector<VoxelKey> before = map.occupied_keys();
  const Eigen::Vector3d centre(3.0, 0.0, 0.0);
  const auto taken = [&](const Eigen::Vector3d& p) { return (p - centre).norm() < 0.5; };
  // The box holds the sphere's half with y < 0.
  const Eigen::AlignedBox3d box(Eigen::Vector3d(2.0, -1.0, -1.0), Eigen::Vector3d(4.0, 0.0, 1.0));
  const size_t cleared = map.clear_occupied(box, taken);
  const std::vector<VoxelKey> after = map.occupied_keys();
  EXPECT_GT(cleared, 10u);
  EXPECT_EQ(after.size() + cleared, before.size());
  EXPECT_EQ(map.state_at({3.05, -0.25, 0.05}), Occupancy::kFree);
  EXPECT_EQ(map.state_at({3.05, 0.25, 0.05}), Occupancy::kOccupied);   // in the sphere, not the box
  EXPECT_EQ(map.state_at({3.05, -0.85, 0.05}), Occupancy::kOccupied);  // in the box, not taken
  for (const VoxelKey& k : after) {
    const Eigen::Vector3d c = voxel_center(k, map.resolution_m());
    EXPECT_FALSE(box.contains(c) && taken(c)) << k.transpose();
  }
  EXPECT_EQ(map.clear_occupied(box, taken), 0u);  // nothing left to clear
}

TEST(PerceptionMap, BtRoundTripPreservesTheMap) {
  PerceptionMap map;
  map.insert(wall_cloud(3.0, Eigen::Vector3d::Zero(), 20.0));
  map.insert(wall_cloud(-4.0, Eigen::Vector3d(0.5, 0.0, 0.0), 20.0));
  const std::string path =
      (std::filesystem::temp_directory_path() / "perception_test_roundtrip.bt").string();
  map.write_bt(path);
  const PerceptionMap back = PerceptionMap::read_bt(path);
  EXPECT_DOUBLE_EQ(back.resolution_m(), map.resolution_m());
  EXPECT_EQ(back.occupied_keys(), map.occupied_keys());
  EXPECT_GT(map.occupied_keys().size(), 1000u);
  EXPECT_EQ(back.to_bt(), map.to_bt());
  for (double x = -5.0; x <= 5.0; x += 0.37) {
    EXPECT_EQ(back.state_at({x, 0.1, 0.1}), map.state_at({x, 0.1, 0.1})) << x;
  }
  // Mutate: the maps must now differ.
  PerceptionMap changed = PerceptionMap::read_bt(path);
  changed.insert(wall_cloud(8.0, Eigen::Vector3d::Zero(), 20.0));
  EXPECT_NE(changed.occupied_keys(), map.occupied_keys());
  std::remove(path.c_str());
  EXPECT_THAT([] { PerceptionMap::read_bt("/nonexistent/map.bt"); },
              testing::ThrowsMessage<std::runtime_error>(HasSubstr("/nonexistent/map.bt")));
}

TEST(VoxelGrid, KeepsOnePointPerLeafAndTheOrigins) {
  SensorCloud c = wall_cloud(3.0, Eigen::Vector3d(1.0, 2.0, 3.0), 20.0);
  c.points_W.emplace_back(std::nanf(""), 0.0f, 0.0f);
  const FusedCloud reduced = voxel_grid({c}, 0.1);
  ASSERT_EQ(reduced.size(), 1u);
  EXPECT_EQ(reduced[0].origin_W, c.origin_W);
  // 4 m x 2 m at 5 cm spacing onto 0.1 m leaves: 40 x 20 (+ boundary rows).
  EXPECT_GE(reduced[0].points_W.size(), 800u);
  EXPECT_LE(reduced[0].points_W.size(), 41u * 21u);
  EXPECT_THAT([&] { voxel_grid({c}, 0.0); },
              testing::ThrowsMessage<std::invalid_argument>(HasSubstr("voxel grid leaf = 0")));
}

TEST(Pipeline, EmptyOrAllNanInputGivesAnEmptyMapWithAWarning) {
  PerceptionPipeline pipeline(robot(), Eigen::Isometry3d::Identity());
  SensorFrame frame;
  FrameResult r = pipeline.process(frame);
  EXPECT_THAT(r.warnings, testing::Contains(HasSubstr("no sensor returned any point")));
  LaserScan scan;
  scan.spec.name = "blind";
  scan.spec.beams = 2;
  scan.spec.steps = 3;
  scan.spec.max_range_m = 10.0;
  scan.ranges.assign(6, std::nanf(""));
  frame.scans.push_back(scan);
  r = pipeline.process(frame);
  EXPECT_THAT(r.warnings, testing::Contains(HasSubstr("sensor 'blind' returned no points")));
  EXPECT_EQ(pipeline.map().num_leaf_nodes(), 0u);
  EXPECT_TRUE(pipeline.map().occupied_keys().empty());

  PerceptionSettings bad;
  bad.voxel_leaf_m = 0.0;
  EXPECT_THAT([&] { PerceptionPipeline(robot(), Eigen::Isometry3d::Identity(), bad); },
              testing::ThrowsMessage<std::invalid_argument>(HasSubstr("voxel grid leaf = 0")));
  bad = {};
  bad.map.resolution_m = -0.1;
  EXPECT_THAT([&] { PerceptionPipeline(robot(), Eigen::Isometry3d::Identity(), bad); },
              testing::ThrowsMessage<std::invalid_argument>(HasSubstr("map resolution = -0.1")));
}

}  // namespace
}  // namespace backhoe
