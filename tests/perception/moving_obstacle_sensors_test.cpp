// A moving obstacle in the simulated sensors (issue 20): a frame taken at task time t sees the
// obstacle where obstacle_pose_at puts it at t, and nothing where it was.
#include <gtest/gtest.h>

#include <string>

#include "core/perception/sensors.h"
#include "core/scene/obstacle_motion.h"
#include "core/scene/scene.h"
#include "tests/support/test_worlds.h"

namespace backhoe {
namespace {

constexpr double kDeg = M_PI / 180.0;

// truck_loading's lasers (no stereo: the lasers suffice here) and a worker crossing in front of
// the machine, from (3.5, 4) to (3.5, -4) at 2 m/s from t = 1 s (there at t = 5 s).
Scene crossing() {
  Scene s = load_scene(std::string(BACKHOE_SCENES_DIR) + "/truck_loading.yaml");
  s.sensors.stereo.reset();
  Obstacle w;
  w.name = "worker";
  w.category = "worker";
  w.shape = Obstacle::Shape::kCylinder;
  w.size = Eigen::Vector3d(0.3, 1.8, 0);
  w.X_WO = Eigen::Isometry3d(Eigen::Translation3d(3.5, 4.0, 0.9));
  ObstacleMotion m;
  m.to_W = Eigen::Vector3d(3.5, -4.0, 0.9);
  m.speed_mps = 2.0;
  m.start_min_s = m.start_max_s = m.start_s = 1.0;
  w.motion = m;
  s.obstacles.push_back(w);
  return s;
}

// Laser returns within 5 cm of the worker's surface posed at X_WO, the ground it stands on aside.
int hits_on(const SensorFrame& frame, const Obstacle& worker, const Eigen::Isometry3d& X_WO) {
  int n = 0;
  for (const LaserScan& scan : frame.scans) {
    for (const Eigen::Vector3f& p : laser_to_cloud(scan).points_W) {
      n += p.z() > 0.1 && distance_to_obstacle(worker, X_WO, p.cast<double>()) < 0.05 ? 1 : 0;
    }
  }
  return n;
}

TEST(MovingObstacleSensors, AFrameSeesTheObstacleWhereItIsAtTheFramesTime) {
  const Scene scene = crossing();
  const Backhoe robot = testing::shipped_backhoe();
  const SensorSimulator sim(scene, robot);
  const Obstacle& worker = scene.obstacles.back();
  const Eigen::Vector4d q = scene.robot.initial_q;
  const Eigen::Isometry3d start = obstacle_pose_at(worker, 0.0);
  const Eigen::Isometry3d end = obstacle_pose_at(worker, 5.0);
  ASSERT_GT((start.translation() - end.translation()).norm(), 7.9);
  // Before the task (and by default): at its start pose.
  const SensorFrame before = sim.simulate(q, 1);
  EXPECT_GT(hits_on(before, worker, start), 20);
  EXPECT_EQ(hits_on(before, worker, end), 0);
  // At t = 5 s it stands at the end of its walk, and its start is empty.
  const SensorFrame after = sim.simulate(q, 1, 5.0);
  EXPECT_GT(hits_on(after, worker, end), 20);
  EXPECT_EQ(hits_on(after, worker, start), 0);
  // Half way (t = 3 s), in front of the machine: there, and neither at the start nor the end.
  const Eigen::Isometry3d mid = obstacle_pose_at(worker, 3.0);
  EXPECT_NEAR(mid.translation().y(), 0.0, 1e-12);
  const SensorFrame during = sim.simulate(q, 1, 3.0);
  EXPECT_GT(hits_on(during, worker, mid), 20);
  EXPECT_EQ(hits_on(during, worker, start) + hits_on(during, worker, end), 0);
  // The static scene is the same whatever the time: the meshes the simulator keeps.
  for (const TriangleMesh& m : sim.static_meshes()) EXPECT_NE(m.name, "worker");
}

}  // namespace
}  // namespace backhoe
