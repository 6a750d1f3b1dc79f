// The whole rig on the shipped truck_loading scene: map accuracy against ground truth,
// determinism, semantics.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstring>
#include <iostream>

#include "core/perception/map_accuracy.h"
#include "core/perception/pipeline.h"
#include "core/perception/semantics.h"
#include "core/perception/sensors.h"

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
// the skirt-free ground truth >= 0.085 at 0.1 m (measured 0.0926 with seed 1; the stock-OctoMap
// baseline on the raw cloud gets 0.0925, see core/perception/README.md). The IoU is low because
// one frame's 23k laser rays and one stereo view sample a fraction of the 30 x 30 m site's 98k
// surface voxels (recall 0.10); precision within one voxel is 0.99. No robot voxel may leak.
TEST(SceneMap, TruckLoadingMapReachesItsStatedAccuracy) {
  constexpr double kMinIou = 0.085;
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
