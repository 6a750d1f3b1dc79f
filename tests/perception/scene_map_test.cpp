// The whole rig on the shipped truck_loading scene: map accuracy against ground truth,
// determinism, semantics.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <iostream>
#include <set>

#include "core/perception/map_accuracy.h"
#include "core/perception/pipeline.h"
#include "core/perception/semantics.h"
#include "core/perception/sensors.h"
#include "core/perception/trial_perception.h"
#include "core/scene/voxelize.h"

namespace backhoe {
namespace {

struct Fixture {
  Scene scene = load_scene(std::string(BACKHOE_SCENES_DIR) + "/truck_loading.yaml");
  Backhoe robot = Backhoe::from_urdf_file(scene.robot.urdf_path);
};
const Fixture& fx() {
  static const Fixture f;
  return f;
}

// The scene's rig at the initial pose, one frame. Stated target: IoU of occupied voxels against
// the skirt-free ground truth >= 0.078 at 0.1 m (measured 0.0803 with seed 1; the stock-OctoMap
// baseline on the raw cloud gets 0.0925, see core/perception/README.md). The IoU is low because
// one frame's 23k laser rays and one stereo view sample a fraction of the 30 x 30 m site's 98k
// surface voxels (recall 0.085); precision within one voxel is 0.99. No robot voxel may leak.
// The target was 0.085 (measured 0.0926) before the self filter's shadow test (issue 20): a
// frame now drops what the sensors see just past the arm's padded silhouette, where block
// matching and edge returns left phantom voxels in the air, so one frame maps less of the ground
// behind the arm. A scan's frames see that ground from other poses: its IoU is no worse (0.265
// against 0.264 on truck_loading's 12-frame sweep, seed 1).
TEST(SceneMap, TruckLoadingMapReachesItsStatedAccuracy) {
  constexpr double kMinIou = 0.078;
  const Scene& scene = fx().scene;
  const SensorSimulator sim(scene, fx().robot);
  const SensorFrame frame = sim.simulate(scene.robot.initial_q, 1);
  PerceptionPipeline pipeline(fx().robot, scene.robot.X_WB);
  const FrameResult r = pipeline.process(frame);
  EXPECT_TRUE(r.warnings.empty()) << r.warnings.front();
  EXPECT_GT(r.self_removed, 0u);  // the sensors do see the arm
  const std::vector<VoxelKey> truth = ground_truth_voxels(scene, 0.1);
  const Eigen::Vector3d cam =
      sensor_pose(fx().robot, scene.robot.X_WB, scene.robot.initial_q, scene.sensors.stereo->X_US)
          .translation();
  const MapAccuracy acc =
      evaluate_map(pipeline.map(), truth, cam, scene.sensors.stereo->max_range_m, fx().robot,
                   scene.robot.X_WB, scene.robot.initial_q);
  std::cout << "raw points " << total_points(r.raw) << ", map points " << total_points(r.filtered)
            << ", shadow removed " << r.shadow_removed << ", self removed " << r.self_removed
            << "\nall:  P " << acc.all.precision() << " P1 " << acc.all.precision_within_one_voxel()
            << " R " << acc.all.recall() << " IoU " << acc.all.iou() << " (map "
            << acc.all.map_occupied << ", truth " << acc.all.truth << ")\nnear: P "
            << acc.near.precision() << " P1 " << acc.near.precision_within_one_voxel() << " R "
            << acc.near.recall() << " IoU " << acc.near.iou() << "\nfar:  P " << acc.far.precision()
            << " P1 " << acc.far.precision_within_one_voxel() << " R " << acc.far.recall()
            << " IoU " << acc.far.iou() << "\nleak " << acc.robot_leak_voxels << ", bt "
            << acc.bt_bytes << " bytes\n";
  EXPECT_GE(acc.all.iou(), kMinIou);
  EXPECT_GT(acc.all.precision_within_one_voxel(), 0.95);
  EXPECT_EQ(acc.robot_leak_voxels, 0u);
}

// Repeated frames as the arm moves update the map. Frame 1 is inserted without the self filter,
// so the bucket's own points (it hangs above the pile) enter the map as occupied voxels; then the
// arm lifts out of the view while the machine swings a little, and the next frames, now self
// filtered, see through where the bucket was and clear it.
TEST(SceneMap, WhereTheBucketWasBecomesFreeAsTheArmMoves) {
  const Scene& scene = fx().scene;
  const Backhoe& robot = fx().robot;
  const SensorSimulator sim(scene, robot);
  set_stereo_threads(1);
  const Eigen::Vector4d q1 = scene.robot.initial_q;
  PerceptionPipeline pipeline(robot, scene.robot.X_WB);
  pipeline.map().insert(voxel_grid(raw_fused_cloud(sim.simulate(q1, 1)), 0.1));
  // The bucket's voxels: occupied map voxels within one voxel of the bucket's surface at q1 and
  // not within one voxel of the true scene.
  const double res = 0.1;
  auto dilated = [](const std::vector<VoxelKey>& keys) {
    std::set<std::array<int, 3>> out;
    for (const VoxelKey& k : keys) {
      for (int dx = -1; dx <= 1; ++dx) {
        for (int dy = -1; dy <= 1; ++dy) {
          for (int dz = -1; dz <= 1; ++dz) out.insert({k[0] + dx, k[1] + dy, k[2] + dz});
        }
      }
    }
    return out;
  };
  const auto near_truth = dilated(ground_truth_voxels(scene, res));
  std::vector<TriangleMesh> bucket_meshes;
  const std::vector<TriangleMesh> meshes = robot_meshes(robot, scene.robot.X_WB, q1);
  for (size_t i = 0; i < meshes.size(); ++i) {
    if (robot.collision_shapes()[i].link == LinkId::kBucket) bucket_meshes.push_back(meshes[i]);
  }
  const auto near_bucket = dilated(surface_voxels(bucket_meshes, res));
  std::vector<Eigen::Vector3d> bucket_voxels;
  for (const VoxelKey& k : pipeline.map().occupied_keys()) {
    const std::array<int, 3> a{k[0], k[1], k[2]};
    if (near_bucket.count(a) && !near_truth.count(a)) bucket_voxels.push_back(voxel_center(k, res));
  }
  ASSERT_GT(bucket_voxels.size(), 50u) << "frame 1 must put the bucket into the map";

  const Eigen::Vector4d lifted = q1 + Eigen::Vector4d(0.0, 0.4, -0.5, 0.0);
  ASSERT_TRUE(robot.within_limits(lifted));
  size_t still_occupied = 0, freed = 0, before = bucket_voxels.size();
  for (int f = 0; f < 4; ++f) {
    const Eigen::Vector4d q = lifted + Eigen::Vector4d(-0.03 * f, 0.0, 0.0, 0.0);
    const FrameResult r = pipeline.process(sim.simulate(q, 2 + static_cast<uint64_t>(f)));
    EXPECT_GT(r.self_removed, 0u);
    still_occupied = freed = 0;
    for (const Eigen::Vector3d& c : bucket_voxels) {
      const Occupancy o = pipeline.map().state_at(c);
      still_occupied += o == Occupancy::kOccupied;
      freed += o == Occupancy::kFree;
    }
    std::cout << "after frame " << f + 2 << ": of " << bucket_voxels.size() << " bucket voxels, "
              << freed << " free, " << still_occupied << " occupied\n";
    EXPECT_LT(still_occupied, before) << "frame " << f + 2 << " cleared nothing";
    before = still_occupied;
  }
  // A voxel the sensors hit several times in frame 1 takes several frames of misses to clear
  // (OctoMap's log-odds); with one free ray per 0.3 m cube of ray ends (free_ray_leaf_m) a
  // frame crosses only part of them (every ray: 356 of 388 free after the same 4 frames). Rays
  // seen through the lifted arm clear only up to it (the self filter's shadow test), so the
  // voxels just behind it, as seen from the sensors, clear more slowly: 287 of 388 after 4
  // frames (over 310 before the shadow test).
  EXPECT_GE(static_cast<double>(freed), 0.7 * static_cast<double>(bucket_voxels.size()));
  EXPECT_LE(static_cast<double>(still_occupied), 0.3 * static_cast<double>(bucket_voxels.size()));
}

// The self filter keeps the robot out of the map as it moves: after every frame of a motion
// (swing, boom, stick and bucket all moving), no occupied voxel lies on the robot at any pose of
// the motion so far.
TEST(SceneMap, TheSelfFilterKeepsTheMovingArmOutOfTheMap) {
  const Scene& scene = fx().scene;
  const Backhoe& robot = fx().robot;
  const SensorSimulator sim(scene, robot);
  set_stereo_threads(1);
  PerceptionPipeline pipeline(robot, scene.robot.X_WB);
  std::vector<Eigen::Vector4d> seen;
  for (int f = 0; f < 3; ++f) {
    const Eigen::Vector4d q = scene.robot.initial_q + f * Eigen::Vector4d(-0.2, 0.15, -0.2, 0.3);
    ASSERT_TRUE(robot.within_limits(q)) << q.transpose();
    const FrameResult r = pipeline.process(sim.simulate(q, 10 + static_cast<uint64_t>(f)));
    EXPECT_GT(r.self_removed, 0u);
    seen.push_back(q);
    for (const Eigen::Vector4d& past : seen) {
      const MapAccuracy acc = evaluate_map(pipeline.map(), {}, Eigen::Vector3d::Zero(), 0.0, robot,
                                           scene.robot.X_WB, past);
      EXPECT_EQ(acc.robot_leak_voxels, 0u) << "after frame " << f << " at q " << past.transpose();
    }
  }
}

// The runner's entry point: accuracy and time are reported, and a faulty rig degrades the map
// with a warning (determinism of the frames and maps: PerceptionIsDeterministicForAFixedSeed).
TEST(SceneMap, TrialPerceptionBuildsTheTrialsMapFromASeed) {
  const TrialPerception perception(fx().scene, fx().robot);
  const Eigen::Vector4d q = fx().scene.robot.initial_q;
  const PerceivedMap a = perception.perceive(q, 4);
  EXPECT_GE(a.iou(), 0.078);  // TruckLoadingMapReachesItsStatedAccuracy says why not 0.085
  EXPECT_EQ(a.accuracy.robot_leak_voxels, 0u);
  EXPECT_GT(a.perception_s, 0.0);
  EXPECT_GT(a.simulation_s, 0.0);
  EXPECT_TRUE(a.warnings.empty());
  EXPECT_GT(a.map.num_leaf_nodes(), 1000u);
  SensorFaults dead;
  dead.dead_lasers = {"laser_left", "laser_right"};
  const PerceivedMap c = perception.perceive(q, 4, dead);
  EXPECT_THAT(c.warnings, testing::Contains(testing::HasSubstr("'laser_left' returned no points")));
  EXPECT_LT(c.map.occupied_keys().size(), a.map.occupied_keys().size());
}

// The scan before the task: a swing sweep fused into one map sees more of the site than the
// start pose's frame, and a one-pose scan is that frame.
TEST(SceneMap, ASwingSweepScanMapsMoreOfTheSiteThanOneFrame) {
  const TrialPerception perception(fx().scene, fx().robot);
  const Backhoe& robot = fx().robot;
  const Eigen::Vector4d q = fx().scene.robot.initial_q;
  const PerceivedMap one = perception.perceive(q, 4);
  EXPECT_EQ(perception.perceive_scan({q}, 4).map.to_bt(), one.map.to_bt());
  const std::vector<Eigen::Vector4d> sweep = swing_sweep(robot, q, M_PI, 8);
  ASSERT_EQ(sweep.size(), 8u);
  EXPECT_EQ(sweep.front(), q);
  for (const Eigen::Vector4d& s : sweep) {
    EXPECT_TRUE(robot.within_limits(s));
    EXPECT_EQ(s.tail<3>(), q.tail<3>());  // only the swing moves
  }
  const PerceivedMap scanned = perception.perceive_scan(sweep, 4);
  std::cout << "one frame: recall " << one.accuracy.all.recall() << ", IoU " << one.iou()
            << "; 8-frame sweep of 180 deg: recall " << scanned.accuracy.all.recall() << ", IoU "
            << scanned.iou() << "\n";
  EXPECT_GT(scanned.accuracy.all.recall(), 1.5 * one.accuracy.all.recall());
  EXPECT_EQ(scanned.accuracy.robot_leak_voxels, 0u);
  EXPECT_GT(scanned.perception_s, one.perception_s);
  // The sweep's duration: q0 -> -90 deg -> +90 deg -> q0 of swing, each leg rest to rest at the
  // swing's limits.
  const double v = robot.limits()[0].velocity_rad_s, a = robot.acceleration_limits(1.0)(0);
  const auto leg = [&](double d) { return d > v * v / a ? d / v + v / a : 2 * std::sqrt(d / a); };
  const std::vector<Eigen::Vector4d> w = swing_sweep_waypoints(robot, q, M_PI);
  ASSERT_EQ(w.size(), 4u);
  EXPECT_NEAR(swing_sweep_duration_s(robot, w), leg(M_PI / 2) + leg(M_PI) + leg(M_PI / 2), 1e-9);
  EXPECT_THROW(swing_sweep(robot, q, M_PI, 0), std::invalid_argument);
  EXPECT_THROW(swing_sweep(robot, q, -1.0, 4), std::invalid_argument);
  EXPECT_THROW(perception.perceive_scan({}, 4), std::invalid_argument);
}

// The scan leaves no phantom of the arm: the sensors see the arm's silhouette at every pose of
// the sweep (block matching smears it, a laser's edge returns mix it with the background), and
// no occupied voxel away from the true surfaces may hang within half a metre of where the arm
// stood. Such a voxel is where the dig then sends the stick (issue 20: "goal configuration:
// stick_body touches map" on every perceived truck_loading trial).
TEST(SceneMap, AScanLeavesNoPhantomVoxelsWhereTheArmStood) {
  const TrialPerception perception(fx().scene, fx().robot);
  const Backhoe& robot = fx().robot;
  const std::vector<Eigen::Vector4d> sweep =
      swing_sweep(robot, fx().scene.robot.initial_q, M_PI, 12);
  const PerceivedMap scanned = perception.perceive_scan(sweep, 1);
  const double res = perception.settings().map.resolution_m;
  std::set<std::array<int, 3>> truth;
  for (const VoxelKey& k : perception.truth()) truth.insert({k.x(), k.y(), k.z()});
  const auto near_truth = [&](const VoxelKey& k) {
    for (int dx = -1; dx <= 1; ++dx) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dz = -1; dz <= 1; ++dz) {
          if (truth.count({k.x() + dx, k.y() + dy, k.z() + dz})) return true;
        }
      }
    }
    return false;
  };
  SelfFilter near_arm(robot, fx().scene.robot.X_WB, 0.5);
  const std::vector<VoxelKey> occupied = scanned.map.occupied_keys();
  size_t phantoms = 0;
  for (const Eigen::Vector4d& q : sweep) {
    near_arm.set_state(q);
    for (const VoxelKey& k : occupied) {
      if (near_arm.on_robot(voxel_center(k, res).cast<float>()) && !near_truth(k)) ++phantoms;
    }
  }
  EXPECT_EQ(phantoms, 0u);
}

Scene small_rig_scene() {
  Scene scene = fx().scene;
  for (LaserSpec& l : scene.sensors.lasers) {
    l.beams = 8;
    l.steps = 90;
  }
  scene.sensors.stereo->width_px = 160;
  scene.sensors.stereo->height_px = 120;
  scene.sensors.stereo->focal_px = 125.0;
  scene.sensors.stereo->num_disparities = 32;
  return scene;
}

TEST(SceneMap, PerceptionIsDeterministicForAFixedSeed) {
  const Scene scene = small_rig_scene();
  const SensorSimulator sim(scene, fx().robot);
  auto run = [&](uint64_t seed) {
    const SensorFrame frame = sim.simulate(scene.robot.initial_q, seed);
    PerceptionPipeline pipeline(fx().robot, scene.robot.X_WB);
    pipeline.process(frame);
    return std::make_pair(frame, pipeline.map().to_bt());
  };
  const auto a = run(5), b = run(5), c = run(6);
  ASSERT_EQ(a.first.scans.size(), 2u);
  for (size_t i = 0; i < a.first.scans.size(); ++i) {
    // NaN != NaN, so compare bit patterns through memcmp.
    ASSERT_EQ(a.first.scans[i].ranges.size(), b.first.scans[i].ranges.size());
    EXPECT_EQ(0, std::memcmp(a.first.scans[i].ranges.data(), b.first.scans[i].ranges.data(),
                             a.first.scans[i].ranges.size() * sizeof(float)));
  }
  EXPECT_EQ(a.first.stereo->left.pixels, b.first.stereo->left.pixels);
  EXPECT_EQ(a.first.stereo->right.pixels, b.first.stereo->right.pixels);
  EXPECT_EQ(a.second, b.second);
  EXPECT_NE(a.first.stereo->left.pixels, c.first.stereo->left.pixels);
  EXPECT_NE(a.second, c.second);
}

TEST(SceneMap, SemanticsFindThePileAndTheTruck) {
  const Scene& scene = fx().scene;
  const SensorSimulator sim(scene, fx().robot);
  PerceptionPipeline pipeline(fx().robot, scene.robot.X_WB);
  // At the initial pose the bucket hides the pile's top from every sensor; this pose lifts the
  // arm out of the view (boom up, stick in).
  const Eigen::Vector4d q = scene.robot.initial_q + Eigen::Vector4d(0.0, 0.4, -0.5, 0.0);
  ASSERT_TRUE(fx().robot.within_limits(q));
  const FrameResult r = pipeline.process(sim.simulate(q, 1));
  const SceneSemantics sem = extract_semantics(r.filtered, scene);
  ASSERT_TRUE(sem.ground.has_value());
  std::cout << "ground error " << sem.ground_height_error_m << "\n";
  for (const auto& p : sem.piles) {
    std::cout << "pile " << p.name << " found " << p.found << " points " << p.points << " at "
              << p.point_W.transpose() << " error " << p.error_m << "\n";
  }
  std::cout << "truck found " << sem.truck.found << " points " << sem.truck.points << " walls "
            << sem.truck.walls.size() << " rim " << sem.truck.rim_height_m << " rim error "
            << sem.truck.rim_height_error_m << " center error " << sem.truck.center_error_m
            << " floor " << sem.truck.floor.has_value() << "\n";
  for (const auto& w : sem.warnings) std::cout << "warning: " << w << "\n";
  EXPECT_LT(std::abs(sem.ground_height_error_m), 0.05);
  ASSERT_EQ(sem.piles.size(), 1u);
  EXPECT_TRUE(sem.piles[0].found);
  EXPECT_LT(sem.piles[0].error_m, 0.3);
  EXPECT_TRUE(sem.truck.found);
  EXPECT_LT(std::abs(sem.truck.rim_height_error_m), 0.15);
  EXPECT_GE(sem.truck.walls.size(), 1u);
}

}  // namespace
}  // namespace backhoe
