// Scene loading: the shipped scenes, every key of the format, terrain heights, and one fixture
// per validation error (tests/data/scenes/bad_*.yaml) checked for file:line:column, key and value.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "core/robot/backhoe.h"
#include "core/robot/reach.h"
#include "core/scene/scene.h"
#include "core/scene/scene_mesh.h"
#include "core/scene/yaml_limits.h"
#include "tests/support/skip.h"

namespace backhoe {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

const std::string kFixtures = std::string(BACKHOE_TEST_DATA_DIR) + "/scenes";
const std::string kScenes = BACKHOE_SCENES_DIR;

std::string fixture(const std::string& name) { return kFixtures + "/" + name; }

std::vector<std::string> shipped_scene_files() {
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(kScenes)) {
    if (e.is_regular_file() && e.path().extension() == ".yaml") files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  return files;
}

void expect_near(const Eigen::Vector3d& actual, const Eigen::Vector3d& expected,
                 double tol = 1e-12) {
  EXPECT_TRUE((actual - expected).cwiseAbs().maxCoeff() <= tol)
      << "actual " << actual.transpose() << ", expected " << expected.transpose();
}

/// Every task-space target of a task, in the world frame, with its phase.
struct Target {
  const PhaseSpec* phase;
  const AnchoredPose* pose;
  Eigen::Vector3d p_W;
};
std::vector<Target> targets(const Scene& s) {
  std::vector<Target> out;
  for (const TaskSpec& t : s.tasks) {
    for (const PhaseSpec& p : t.phases) {
      for (const AnchoredPose& v : p.via) {
        out.push_back({&p, &v, s.anchor_point(v.anchor) + v.offset_W});
      }
      out.push_back({&p, &p.goal, s.anchor_point(p.goal.anchor) + p.goal.offset_W});
    }
  }
  return out;
}

// --- Shipped scenes ------------------------------------------------------------------------------

TEST(ShippedScenes, AllLoadAndAreComplete) {
  const std::vector<std::string> files = shipped_scene_files();
  std::set<std::string> names;
  for (const std::string& f : files) {
    SCOPED_TRACE(f);
    const Scene s = load_scene(f);
    names.insert(s.name);
    EXPECT_EQ(s.name, fs::path(f).stem().string());
    EXPECT_EQ(s.source_path, f);
    EXPECT_FALSE(s.description.empty());
    EXPECT_EQ(fs::path(s.robot.urdf_path),
              (fs::path(kScenes) / "robots/backhoe.urdf").lexically_normal());
    ASSERT_EQ(s.tasks.size(), 1u);
    const TaskSpec& task = s.tasks[0];
    ASSERT_EQ(task.phases.size(), 4u);
    EXPECT_EQ(task.phases[0].kind, PhaseKind::kDig);
    EXPECT_EQ(task.phases[1].kind, PhaseKind::kCarry);
    EXPECT_EQ(task.phases[2].kind, PhaseKind::kDump);
    EXPECT_EQ(task.phases[3].kind, PhaseKind::kReturn);
    EXPECT_FALSE(task.phases[0].loaded);
    EXPECT_TRUE(task.phases[1].loaded);
    EXPECT_TRUE(task.phases[2].loaded);
    EXPECT_FALSE(task.phases[3].loaded);
    EXPECT_FALSE(task.phases[0].via.empty());
    const auto& carry = task.phases[1].constraints;
    EXPECT_NE(std::find(carry.begin(), carry.end(), "bucket_level"), carry.end());
    ASSERT_EQ(s.sensors.lasers.size(), 2u);
    EXPECT_TRUE(s.sensors.stereo.has_value());
  }
  EXPECT_EQ(names, (std::set<std::string>{"bench_loading", "cluttered_site", "trench_digging",
                                          "truck_loading", "wall_loading", "worker_crossing"}));
}

TEST(ShippedScenes, SensorsLookForwardAndDown) {
  for (const std::string& f : shipped_scene_files()) {
    SCOPED_TRACE(f);
    const Scene s = load_scene(f);
    const LaserSpec& left = s.sensors.lasers[0];
    const LaserSpec& right = s.sensors.lasers[1];
    EXPECT_EQ(left.name, "laser_left");
    EXPECT_EQ(right.name, "laser_right");
    EXPECT_GT(left.X_US.translation().y(), 0.5);
    EXPECT_LT(right.X_US.translation().y(), -0.5);
    for (const LaserSpec& l : s.sensors.lasers) {
      const Eigen::Vector3d x = l.X_US.linear().col(0);
      EXPECT_GT(x.x(), 0.5);   // forward
      EXPECT_LT(x.z(), -0.1);  // pitched down
      EXPECT_LT(l.min_range_m, l.max_range_m);
    }
    // OpenCV camera frame: z (optical axis) forward and down, x to the right (-y of U), y down.
    const Eigen::Matrix3d R = s.sensors.stereo->X_US.linear();
    EXPECT_GT(R.col(2).x(), 0.8);
    EXPECT_LT(R.col(2).z(), -0.2);
    EXPECT_NEAR(R.col(0).y(), -1.0, 1e-9);
    EXPECT_LT(R.col(1).z(), -0.8);
    EXPECT_EQ(s.sensors.stereo->num_disparities % 16, 0);
  }
}

/// Rough reach of the shipped arm (boom 5.7, stick 2.9, bucket 1.5 m from a boom foot 2.0 m up
/// and 0.2 m forward): a scene target the arm cannot possibly reach is a broken scene.
TEST(ShippedScenes, TargetsAreWithinReachAndSensiblyPlaced) {
  for (const std::string& f : shipped_scene_files()) {
    SCOPED_TRACE(f);
    const Scene s = load_scene(f);
    for (const Target& t : targets(s)) {
      SCOPED_TRACE(t.phase->name + " line " + std::to_string(t.pose->line));
      const Eigen::Vector3d p_B = s.robot.X_WB.inverse() * t.p_W;
      const double rho = std::hypot(p_B.x(), p_B.y());
      EXPECT_LT(std::hypot(rho - 0.2, p_B.z() - 2.0), 5.7 + 2.9 + 1.5 - 0.5);
      EXPECT_GT(rho, 3.0);  // clear of the machine's own body
      const double ground = s.terrain.height_at(t.p_W.x(), t.p_W.y());
      if (t.phase->kind != PhaseKind::kDig) {
        EXPECT_GT(t.p_W.z(), ground + 1.0);
      }
      EXPECT_GT(t.p_W.z(), ground - 0.5);  // digging cuts at most 0.5 m into the surface
      for (const Obstacle& o : s.obstacles) {
        EXPECT_GT(obstacle_mesh(o).bounds().exteriorDistance(t.p_W), 1.0) << o.name;
      }
      // The carry ends over the bed, inside its walls and well above the rim; the dump opens
      // the bucket inside the bed, clear of the floor.
      const bool goal = t.pose == &t.phase->goal;
      if (s.truck && goal &&
          (t.phase->kind == PhaseKind::kCarry || t.phase->kind == PhaseKind::kDump)) {
        const Truck& k = *s.truck;
        const Eigen::Vector3d p_K = k.X_WK.inverse() * t.p_W;
        EXPECT_LT(std::abs(p_K.x()), 0.5 * k.bed_length_m - k.wall_thickness_m);
        EXPECT_LT(std::abs(p_K.y()), 0.5 * k.bed_width_m - k.wall_thickness_m);
        if (t.phase->kind == PhaseKind::kCarry) {
          EXPECT_GT(p_K.z(), k.bed_floor_height_m + k.wall_height_m + 1.0);
        } else {
          EXPECT_GT(p_K.z(), k.bed_floor_height_m + 0.5);
        }
      }
      for (const std::string& c : t.phase->constraints) {
        const ConstraintSpec& spec = s.constraints.at(c);
        if (spec.type == ConstraintSpec::Type::kBucketAngleBand) {
          EXPECT_LE(std::abs(t.pose->psi_rad - spec.psi_ref_rad), spec.psi_tolerance_rad);
        }
        if (spec.type == ConstraintSpec::Type::kNoGoZone) {
          const bool inside = (t.p_W.array() >= spec.zone_min_W.array()).all() &&
                              (t.p_W.array() <= spec.zone_max_W.array()).all();
          EXPECT_FALSE(inside) << c;
        }
      }
    }
    // The counterweight swings out to about 2.4 m: nothing may stand inside that circle.
    for (const Obstacle& o : s.obstacles) {
      EXPECT_GT(o.X_WO.translation().head<2>().norm(), 3.0) << o.name;
    }
    if (s.truck) {
      const Truck& k = *s.truck;
      for (double x :
           {-0.5 * k.bed_length_m, 0.5 * k.bed_length_m + k.cab_gap_m + k.cab_length_m}) {
        for (double y : {-0.5 * k.bed_width_m, 0.5 * k.bed_width_m}) {
          EXPECT_GT((k.X_WK * Eigen::Vector3d(x, y, 0)).head<2>().norm(), 3.0);
        }
      }
    }
  }
}

TEST(ShippedScenes, TruckLoadingCoordinates) {
  const Scene s = load_scene(kScenes + "/truck_loading.yaml");
  ASSERT_TRUE(s.truck.has_value());
  EXPECT_TRUE(s.obstacles.empty());
  expect_near(s.anchor_point("pile.top"), {7.5, 0, 1.2});
  expect_near(s.anchor_point("pile.base"), {7.5, 0, 0});
  expect_near(s.anchor_point("truck.bed_center"), {0.5, -6.5, 1.6}, 1e-9);
  expect_near(s.anchor_point("truck.rim_center"), {0.5, -6.5, 2.5}, 1e-9);
  expect_near(s.anchor_point("truck.cab_top"), {0.5, -10.3, 3.0}, 1e-9);
  expect_near(s.anchor_point("robot.base"), {0, 0, 0});
  const TaskSpec& t = s.task("truck_loading");
  auto world = [&](const AnchoredPose& a) {
    return Eigen::Vector3d(s.anchor_point(a.anchor) + a.offset_W);
  };
  expect_near(world(t.phases[0].via[0]), {8.0, 0, 2.2}, 1e-9);
  expect_near(world(t.phases[0].via[1]), {7.8, 0, 0.9}, 1e-9);
  expect_near(world(t.phases[0].via[2]), {6.5, 0, 0.7}, 1e-9);
  expect_near(world(t.phases[0].goal), {6.0, 0, 1.8}, 1e-9);
  expect_near(world(t.phases[1].via[0]), {5.4, -3.1, 3.8}, 1e-9);
  expect_near(world(t.phases[1].goal), {0.5, -5.7, 3.6}, 1e-9);
  expect_near(world(t.phases[2].goal), {0.5, -7.9, 2.25}, 1e-9);
  expect_near(world(t.phases[3].via[0]), {0.5, -7.1, 4.0}, 1e-9);
  expect_near(world(t.phases[3].goal), {8.0, 0, 2.2}, 1e-9);
  EXPECT_NEAR(t.phases[0].via[0].psi_rad, 100 * kDeg, 1e-12);
  EXPECT_NEAR(t.phases[1].goal.psi_rad, 0.0, 1e-12);
  EXPECT_NEAR(t.phases[2].goal.psi_rad, 115 * kDeg, 1e-12);
  // The penetration via point is below the pile surface, the dig goal above it.
  EXPECT_LT(world(t.phases[0].via[1]).z(), s.terrain.height_at(7.8, 0));
  EXPECT_GT(world(t.phases[0].goal).z(), s.terrain.height_at(6.0, 0));
  // The truck is at about -90 deg of swing, backed up to the machine, its cab pointing away.
  const Eigen::Vector3d bed = s.anchor_point("truck.bed_center");
  EXPECT_NEAR(std::atan2(bed.y(), bed.x()) / kDeg, -85.6, 0.1);
  EXPECT_LT(s.anchor_point("truck.cab_top").y(), bed.y() - 3.0);
}

TEST(ShippedScenes, TrenchDiggingCoordinates) {
  const Scene s = load_scene(kScenes + "/trench_digging.yaml");
  EXPECT_FALSE(s.truck.has_value());
  expect_near(s.anchor_point("trench.start"), {4.5, 0, -1.5});
  expect_near(s.anchor_point("trench.end"), {8.0, 0, -1.5});
  expect_near(s.anchor_point("trench.center"), {6.25, 0, -1.5});
  // The spoil heap (issue 22): under where the dump's soil lands, the goals where they were.
  expect_near(s.anchor_point("spoil.top"), {1.0, 6.2, 0.8});
  EXPECT_DOUBLE_EQ(s.terrain.height_at(6.0, 0.79), -1.5);
  EXPECT_DOUBLE_EQ(s.terrain.height_at(6.0, 0.81), 0.0);
  const TaskSpec& t = s.task("trench_digging");
  auto world = [&](const AnchoredPose& a) {
    return Eigen::Vector3d(s.anchor_point(a.anchor) + a.offset_W);
  };
  expect_near(world(t.phases[0].via[1]), {7.3, 0, -1.7}, 1e-9);  // into the trench floor
  expect_near(world(t.phases[0].goal), {5.3, 0, 0.8}, 1e-9);
  expect_near(world(t.phases[1].goal), {1.0, 6.3, 3.0}, 1e-9);
  expect_near(world(t.phases[2].goal), {1.0, 7.4, 3.5}, 1e-9);
  const Eigen::Vector3d spoil = s.anchor_point("spoil.top");
  EXPECT_NEAR(std::atan2(spoil.y(), spoil.x()) / kDeg, 80.8, 0.1);
}

TEST(ShippedScenes, ClutteredSiteObstacles) {
  const Scene s = load_scene(kScenes + "/cluttered_site.yaml");
  ASSERT_EQ(s.obstacles.size(), 4u);
  std::map<std::string, const Obstacle*> by_category;
  for (const Obstacle& o : s.obstacles) by_category[o.category] = &o;
  for (const char* c : {"pole", "power_line", "fence", "worker"}) {
    ASSERT_EQ(by_category.count(c), 1u) << c;
  }
  const Obstacle& pole = *by_category["pole"];
  EXPECT_EQ(pole.shape, Obstacle::Shape::kCylinder);
  expect_near(pole.size, {0.15, 9.0, 0});
  expect_near(s.anchor_point("pole.top"), {6.0, -3.5, 9.0});
  // The pole stands between the pile (0 deg) and the truck (-85 deg), 7 m out.
  const double pole_deg = std::atan2(-3.5, 6.0) / kDeg;
  EXPECT_LT(pole_deg, -10);
  EXPECT_GT(pole_deg, -75);
  const Obstacle& line = *by_category["power_line"];
  const Eigen::Vector3d axis = line.X_WO.linear().col(2);
  EXPECT_NEAR(std::abs(axis.z()), 0.0, 1e-12);  // horizontal
  EXPECT_GE(line.X_WO.translation().z(), 8.0);
  EXPECT_LE(line.X_WO.translation().z(), 9.0);
  EXPECT_NEAR(s.anchor_point("power_line.top").z(), 8.55, 1e-12);
  const Obstacle& worker = *by_category["worker"];
  expect_near(s.anchor_point("worker.top"), {2.5, 6.0, 1.8});
  EXPECT_LT(worker.X_WO.translation().head<2>().norm(), 8.0);
  // Carry, dump and return keep out of the cab and the worker.
  for (size_t i = 1; i < 4; ++i) {
    const auto& c = s.tasks[0].phases[i].constraints;
    EXPECT_NE(std::find(c.begin(), c.end(), "no_cab"), c.end());
    EXPECT_NE(std::find(c.begin(), c.end(), "no_worker"), c.end());
  }
  const ConstraintSpec& no_cab = s.constraints.at("no_cab");
  const Eigen::Vector3d cab = s.anchor_point("truck.cab_top");
  EXPECT_TRUE((cab.array() > no_cab.zone_min_W.array()).all());
  EXPECT_TRUE((cab.array() < no_cab.zone_max_W.array()).all());
  const ConstraintSpec& no_worker = s.constraints.at("no_worker");
  const Eigen::Vector3d head = s.anchor_point("worker.top");
  EXPECT_TRUE((head.array() > no_worker.zone_min_W.array()).all());
  EXPECT_TRUE((head.array() < no_worker.zone_max_W.array()).all());
}

/// With the shipped URDF present, every target must be reachable inside the joint limits and the
/// initial joints must be inside them. Skipped until scenes/robots/backhoe.urdf exists.
TEST(ShippedScenes, TargetsReachableByShippedRobot) {
  const std::string urdf = kScenes + "/robots/backhoe.urdf";
  if (!fs::exists(urdf)) BACKHOE_SKIP() << urdf << " does not exist yet";
  const Backhoe robot = Backhoe::from_urdf_file(urdf);
  for (const std::string& f : shipped_scene_files()) {
    SCOPED_TRACE(f);
    const Scene s = load_scene(f);
    EXPECT_TRUE(robot.within_limits(s.robot.initial_q)) << s.robot.initial_q.transpose();
    const Eigen::Vector3d tip_W = s.robot.X_WB * robot.tip_pose(s.robot.initial_q).translation();
    EXPECT_GT(tip_W.z(), s.terrain.height_at(tip_W.x(), tip_W.y()) + 0.5);
    for (const Target& t : targets(s)) {
      TaskPose pose;
      pose.p = s.robot.X_WB.inverse() * t.p_W;
      pose.psi = t.pose->psi_rad;
      const IkResult ik = robot.inverse_kinematics(pose, s.robot.initial_q);
      EXPECT_TRUE(ik.ok()) << t.phase->name << " (line " << t.pose->line << "): " << ik.message;
    }
  }
}

TEST(ShippedScenes, ReadmeExamplesParse) {
  std::ifstream in(kScenes + "/README.md");
  ASSERT_TRUE(in) << "scenes/README.md";
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  int examples = 0;
  for (size_t at = text.find("```yaml\n"); at != std::string::npos;
       at = text.find("```yaml\n", at + 1)) {
    const size_t begin = at + 8;
    const size_t end = text.find("```", begin);
    ASSERT_NE(end, std::string::npos);
    const std::string yaml = text.substr(begin, end - begin);
    SCOPED_TRACE(yaml);
    EXPECT_NO_THROW(parse_scene(yaml, "README.md example", kScenes));
    ++examples;
  }
  EXPECT_GE(examples, 2);
}

// --- Every key of the format -------------------------------------------------------------------

TEST(SceneLoader, MinimalSceneGetsDefaults) {
  const Scene s = load_scene(fixture("valid_minimal.yaml"));
  EXPECT_EQ(s.name, "valid_minimal");
  EXPECT_EQ(s.description, "");
  EXPECT_TRUE(s.robot.X_WB.isApprox(Eigen::Isometry3d::Identity()));
  EXPECT_EQ(s.robot.urdf_path, (fs::path(kFixtures) / "robot.urdf").lexically_normal().string());
  EXPECT_NEAR(s.robot.initial_q[1], 30 * kDeg, 1e-15);
  EXPECT_DOUBLE_EQ(s.terrain.base_height_m, 0.0);
  EXPECT_TRUE(s.terrain.piles.empty());
  EXPECT_FALSE(s.truck.has_value());
  EXPECT_TRUE(s.obstacles.empty());
  EXPECT_TRUE(s.sensors.lasers.empty());
  EXPECT_FALSE(s.sensors.stereo.has_value());
  EXPECT_TRUE(s.constraints.empty());
  EXPECT_TRUE(s.tasks.empty());
}

TEST(SceneLoader, FullSceneValues) {
  const Scene s = load_scene(fixture("valid_full.yaml"));
  EXPECT_EQ(s.description, "Every key of the scene format.");
  EXPECT_EQ(s.robot.urdf_path,
            (fs::path(BACKHOE_TEST_DATA_DIR) / "urdf/backhoe.urdf").lexically_normal().string());
  // rpy_deg [0, 0, 90]: x of the base points along world y.
  expect_near(s.robot.X_WB * Eigen::Vector3d(1, 0, 0), {1, 3, 0.5}, 1e-12);
  EXPECT_TRUE(s.robot.initial_q.isApprox(Eigen::Vector4d(10, 20, 30, 40) * kDeg));

  const Terrain& t = s.terrain;
  expect_near({t.origin_xy.x(), t.origin_xy.y(), t.resolution_m}, {-10, -8, 0.25});
  EXPECT_DOUBLE_EQ(t.size_xy.x(), 20);
  ASSERT_EQ(t.piles.size(), 1u);
  ASSERT_EQ(t.trenches.size(), 1u);
  ASSERT_EQ(t.slopes.size(), 1u);
  EXPECT_EQ(t.trenches[0].name, "ditch");
  EXPECT_DOUBLE_EQ(t.trenches[0].width_m, 1.0);
  EXPECT_DOUBLE_EQ(t.slopes[0].grade, 0.2);

  ASSERT_TRUE(s.truck.has_value());
  const Truck& k = *s.truck;
  EXPECT_EQ(k.name, "hauler");
  EXPECT_DOUBLE_EQ(k.bed_length_m, 4.0);
  EXPECT_DOUBLE_EQ(k.wall_thickness_m, 0.2);
  EXPECT_DOUBLE_EQ(k.cab_gap_m, 0.4);
  EXPECT_DOUBLE_EQ(k.cab_height_m, 2.8);

  ASSERT_EQ(s.obstacles.size(), 3u);
  EXPECT_EQ(s.obstacles[0].category, "box");
  expect_near(s.obstacles[0].size, {1, 2, 3});
  EXPECT_EQ(s.obstacles[1].category, "obstacle");  // the default
  EXPECT_EQ(s.obstacles[1].shape, Obstacle::Shape::kCylinder);
  expect_near(s.obstacles[1].size, {0.25, 4.0, 0});
  EXPECT_EQ(s.obstacles[2].shape, Obstacle::Shape::kSphere);
  expect_near(s.obstacles[2].size, {0.5, 0, 0});

  ASSERT_EQ(s.sensors.lasers.size(), 2u);
  const LaserSpec& l = s.sensors.lasers[0];
  EXPECT_EQ(l.beams, 16);
  EXPECT_EQ(l.steps, 90);
  EXPECT_NEAR(l.vertical_min_rad, -30 * kDeg, 1e-15);
  EXPECT_NEAR(l.horizontal_max_rad, 90 * kDeg, 1e-15);
  EXPECT_DOUBLE_EQ(l.min_range_m, 0.5);
  EXPECT_DOUBLE_EQ(l.range_noise_std_m, 0.02);
  // The second laser reuses the first one's mount through a YAML alias.
  EXPECT_TRUE(s.sensors.lasers[1].X_US.isApprox(l.X_US));
  EXPECT_DOUBLE_EQ(s.sensors.lasers[1].range_noise_std_m, 0.0);
  EXPECT_DOUBLE_EQ(s.sensors.lasers[1].min_range_m, 0.0);
  ASSERT_TRUE(s.sensors.stereo.has_value());
  const StereoSpec& st = *s.sensors.stereo;
  EXPECT_EQ(st.name, "stereo");
  EXPECT_EQ(st.width_px, 320);
  EXPECT_EQ(st.num_disparities, 64);
  EXPECT_EQ(st.block_size, 11);
  EXPECT_DOUBLE_EQ(st.image_noise_std, 0.0);
  EXPECT_DOUBLE_EQ(st.baseline_m, 0.25);

  ASSERT_EQ(s.constraints.size(), 3u);
  const ConstraintSpec& level = s.constraints.at("level");
  EXPECT_EQ(level.type, ConstraintSpec::Type::kBucketAngleBand);
  EXPECT_EQ(level.name, "level");
  EXPECT_NEAR(level.psi_ref_rad, 5 * kDeg, 1e-15);
  EXPECT_NEAR(level.psi_tolerance_rad, 10 * kDeg, 1e-15);
  EXPECT_DOUBLE_EQ(s.constraints.at("clear").min_distance_m, 0.2);
  expect_near(s.constraints.at("keep_out").zone_min_W, {-1, -7, 0});
  expect_near(s.constraints.at("keep_out").zone_max_W, {1, -3, 4});

  ASSERT_EQ(s.tasks.size(), 2u);
  const TaskSpec& load = s.task("load");
  ASSERT_EQ(load.phases.size(), 4u);
  EXPECT_EQ(load.phases[0].via.size(), 2u);
  EXPECT_EQ(load.phases[0].via[0].line, 66);
  EXPECT_EQ(load.phases[0].goal.line, 68);
  expect_near(load.phases[0].goal.offset_W, {-1, 0, 0.2});
  EXPECT_NEAR(load.phases[0].goal.psi_rad, 25 * kDeg, 1e-15);
  EXPECT_EQ(load.phases[1].constraints, (std::vector<std::string>{"level", "clear", "keep_out"}));
  // loaded defaults by kind (dig, return: empty; carry, dump: loaded) unless given.
  EXPECT_FALSE(load.phases[0].loaded);
  EXPECT_TRUE(load.phases[1].loaded);
  EXPECT_FALSE(load.phases[2].loaded);
  EXPECT_FALSE(load.phases[3].loaded);
  EXPECT_TRUE(load.phases[2].constraints.empty());
  EXPECT_EQ(s.task("inspect").phases[0].via.size(), 7u);
}

TEST(SceneLoader, AnchorsResolveToTheDocumentedPoints) {
  const Scene s = load_scene(fixture("valid_full.yaml"));
  expect_near(s.anchor_point("robot.base"), {1, 2, 0.5});
  // Ground at base_height 0.5; heap 1.5 high.
  expect_near(s.anchor_point("heap.top"), {5, 0, 2.0});
  expect_near(s.anchor_point("heap.base"), {5, 0, 0.5});
  // On the trench floor: base 0.5 - depth 1.2.
  expect_near(s.anchor_point("ditch.start"), {-6, -4, -0.7});
  expect_near(s.anchor_point("ditch.end"), {-2, -4, -0.7});
  expect_near(s.anchor_point("ditch.center"), {-4, -4, -0.7});
  // Truck at (0, -5, 0.5), yaw 90: the cab is towards +y. bed_center is at floor height.
  expect_near(s.anchor_point("hauler.bed_center"), {0, -5, 0.5 + 1.5}, 1e-12);
  expect_near(s.anchor_point("hauler.rim_center"), {0, -5, 0.5 + 2.5}, 1e-12);
  expect_near(s.anchor_point("hauler.cab_top"), {0, -5 + 2.0 + 0.4 + 0.75, 0.5 + 2.8}, 1e-12);
  expect_near(s.anchor_point("crate.center"), {6, 5, 2});
  expect_near(s.anchor_point("crate.top"), {6, 5, 3.5});
  // A cylinder lying along y: its top is one radius above its axis.
  expect_near(s.anchor_point("pipe.center"), {-5, 6, 3});
  expect_near(s.anchor_point("pipe.top"), {-5, 6, 3.25}, 1e-12);
  expect_near(s.anchor_point("ball.top"), {0, 6, 1.5});
}

TEST(SceneLoader, UnknownAnchorAndTaskThrowListingTheChoices) {
  const Scene s = load_scene(fixture("valid_full.yaml"));
  try {
    s.anchor_point("heap.summit");
    FAIL() << "expected SceneError";
  } catch (const SceneError& e) {
    EXPECT_THAT(e.what(), HasSubstr("valid_full.yaml"));
    EXPECT_THAT(e.what(), HasSubstr("'heap.summit'"));
    EXPECT_THAT(e.what(), HasSubstr("heap.top, heap.base"));
  }
  try {
    s.anchor_point("ramp.top");
    FAIL() << "expected SceneError";
  } catch (const SceneError& e) {
    EXPECT_THAT(e.what(), HasSubstr("slopes have no anchors"));
    EXPECT_THAT(e.what(), HasSubstr("hauler.cab_top"));
  }
  try {
    s.task("haul");
    FAIL() << "expected SceneError";
  } catch (const SceneError& e) {
    EXPECT_THAT(e.what(), HasSubstr("'haul'"));
    EXPECT_THAT(e.what(), HasSubstr("one of: load, inspect"));
  }
}

TEST(SceneLoader, ParseSceneUsesSourceNameAndBaseDir) {
  const std::string text =
      "format_version: 1\nname: inline\nrobot: {urdf: r.urdf, initial_joints_deg: [0, 0, 0, 0]}\n"
      "terrain: {origin: [0, 0], size: [4, 4], resolution: 1}\n";
  const Scene s = parse_scene(text, "<inline>", "/base/dir");
  EXPECT_EQ(s.source_path, "<inline>");
  EXPECT_EQ(s.robot.urdf_path, "/base/dir/r.urdf");
  const Scene abs = parse_scene(
      "format_version: 1\nname: inline\nrobot: {urdf: /abs/r.urdf, initial_joints_deg: [0, 0, 0, "
      "0]}\n"
      "terrain: {origin: [0, 0], size: [4, 4], resolution: 1}\n",
      "<inline>", "/base/dir");
  EXPECT_EQ(abs.robot.urdf_path, "/abs/r.urdf");
  try {
    parse_scene("format_version: 1\nname: inline\nsize: 3\n", "<inline>", "");
    FAIL() << "expected SceneError";
  } catch (const SceneError& e) {
    EXPECT_THAT(e.what(), HasSubstr("<inline>:3:1: size: unknown key"));
  }
}

TEST(SceneLoader, UnreadableFile) {
  for (const std::string& path : {fixture("does_not_exist.yaml"), kFixtures}) {
    try {
      load_scene(path);
      FAIL() << "expected SceneError for " << path;
    } catch (const SceneError& e) {
      EXPECT_THAT(e.what(), HasSubstr(path + ": (file): got "));
      EXPECT_THAT(e.what(), HasSubstr("expected a readable YAML scene file"));
    }
  }
}

TEST(SceneLoader, PhaseKindNames) {
  EXPECT_STREQ(to_string(PhaseKind::kDig), "dig");
  EXPECT_STREQ(to_string(PhaseKind::kCarry), "carry");
  EXPECT_STREQ(to_string(PhaseKind::kDump), "dump");
  EXPECT_STREQ(to_string(PhaseKind::kReturn), "return");
}

// --- Round trip --------------------------------------------------------------------------------

/// Field-by-field comparison; angles (converted through degrees) within `tol`, the rest exact
/// up to `tol` as well. Ignores source_path and line numbers, which name where text came from.
::testing::AssertionResult same_scene(const Scene& a, const Scene& b, double tol = 1e-12) {
  std::string diff;
  auto check = [&](bool ok, const std::string& what) {
    if (!ok && diff.empty()) diff = what;
  };
  auto num = [&](double x, double y, const std::string& what) {
    check(std::abs(x - y) <= tol, what + ": " + std::to_string(x) + " vs " + std::to_string(y));
  };
  auto vec = [&](const auto& x, const auto& y, const std::string& what) {
    check(x.size() == y.size() && (x - y).cwiseAbs().maxCoeff() <= tol, what);
  };
  auto iso = [&](const Eigen::Isometry3d& x, const Eigen::Isometry3d& y, const std::string& what) {
    check((x.matrix() - y.matrix()).cwiseAbs().maxCoeff() <= tol, what);
  };
  check(a.name == b.name, "name");
  check(a.description == b.description, "description");
  check(a.robot.urdf_path == b.robot.urdf_path, "robot.urdf");
  iso(a.robot.X_WB, b.robot.X_WB, "robot.base_pose");
  vec(a.robot.initial_q, b.robot.initial_q, "robot.initial_joints_deg");
  const Terrain &ta = a.terrain, &tb = b.terrain;
  vec(ta.origin_xy, tb.origin_xy, "terrain.origin");
  vec(ta.size_xy, tb.size_xy, "terrain.size");
  num(ta.resolution_m, tb.resolution_m, "terrain.resolution");
  num(ta.base_height_m, tb.base_height_m, "terrain.base_height");
  check(ta.piles.size() == tb.piles.size(), "piles");
  for (size_t i = 0; diff.empty() && i < ta.piles.size(); ++i) {
    check(ta.piles[i].name == tb.piles[i].name, "pile name");
    vec(ta.piles[i].center_xy, tb.piles[i].center_xy, "pile center");
    num(ta.piles[i].radius_m, tb.piles[i].radius_m, "pile radius");
    num(ta.piles[i].height_m, tb.piles[i].height_m, "pile height");
  }
  check(ta.trenches.size() == tb.trenches.size(), "trenches");
  for (size_t i = 0; diff.empty() && i < ta.trenches.size(); ++i) {
    check(ta.trenches[i].name == tb.trenches[i].name, "trench name");
    vec(ta.trenches[i].start_xy, tb.trenches[i].start_xy, "trench start");
    vec(ta.trenches[i].end_xy, tb.trenches[i].end_xy, "trench end");
    num(ta.trenches[i].width_m, tb.trenches[i].width_m, "trench width");
    num(ta.trenches[i].depth_m, tb.trenches[i].depth_m, "trench depth");
  }
  check(ta.slopes.size() == tb.slopes.size(), "slopes");
  for (size_t i = 0; diff.empty() && i < ta.slopes.size(); ++i) {
    check(ta.slopes[i].name == tb.slopes[i].name, "slope name");
    vec(ta.slopes[i].min_xy, tb.slopes[i].min_xy, "slope min");
    vec(ta.slopes[i].max_xy, tb.slopes[i].max_xy, "slope max");
    vec(ta.slopes[i].direction_xy, tb.slopes[i].direction_xy, "slope direction");
    num(ta.slopes[i].grade, tb.slopes[i].grade, "slope grade");
  }
  check(a.truck.has_value() == b.truck.has_value(), "truck");
  if (diff.empty() && a.truck) {
    const Truck &ka = *a.truck, &kb = *b.truck;
    check(ka.name == kb.name, "truck.name");
    iso(ka.X_WK, kb.X_WK, "truck.pose");
    const double va[] = {ka.bed_length_m,  ka.bed_width_m,      ka.bed_floor_height_m,
                         ka.wall_height_m, ka.wall_thickness_m, ka.cab_length_m,
                         ka.cab_width_m,   ka.cab_height_m,     ka.cab_gap_m};
    const double vb[] = {kb.bed_length_m,  kb.bed_width_m,      kb.bed_floor_height_m,
                         kb.wall_height_m, kb.wall_thickness_m, kb.cab_length_m,
                         kb.cab_width_m,   kb.cab_height_m,     kb.cab_gap_m};
    for (int i = 0; i < 9; ++i) num(va[i], vb[i], "truck dimension " + std::to_string(i));
  }
  check(a.obstacles.size() == b.obstacles.size(), "obstacles");
  for (size_t i = 0; diff.empty() && i < a.obstacles.size(); ++i) {
    const Obstacle &oa = a.obstacles[i], &ob = b.obstacles[i];
    check(oa.name == ob.name && oa.category == ob.category && oa.shape == ob.shape,
          "obstacle " + oa.name);
    vec(oa.size, ob.size, "obstacle size " + oa.name);
    iso(oa.X_WO, ob.X_WO, "obstacle pose " + oa.name);
    check(oa.moves() == ob.moves(), "obstacle motion " + oa.name);
    if (diff.empty() && oa.moves()) {
      const ObstacleMotion &ma = *oa.motion, &mb = *ob.motion;
      check(ma.path == mb.path, "obstacle path " + oa.name);
      vec(ma.to_W, mb.to_W, "obstacle motion to " + oa.name);
      vec(Eigen::Vector3d(ma.speed_mps, ma.start_min_s, ma.start_max_s),
          Eigen::Vector3d(mb.speed_mps, mb.start_min_s, mb.start_max_s),
          "obstacle motion numbers " + oa.name);
    }
  }
  check(a.sensors.lasers.size() == b.sensors.lasers.size(), "lasers");
  for (size_t i = 0; diff.empty() && i < a.sensors.lasers.size(); ++i) {
    const LaserSpec &la = a.sensors.lasers[i], &lb = b.sensors.lasers[i];
    check(la.name == lb.name && la.beams == lb.beams && la.steps == lb.steps, "laser " + la.name);
    iso(la.X_US, lb.X_US, "laser mount " + la.name);
    vec(Eigen::Vector4d(la.vertical_min_rad, la.vertical_max_rad, la.horizontal_min_rad,
                        la.horizontal_max_rad),
        Eigen::Vector4d(lb.vertical_min_rad, lb.vertical_max_rad, lb.horizontal_min_rad,
                        lb.horizontal_max_rad),
        "laser fov " + la.name);
    vec(Eigen::Vector3d(la.min_range_m, la.max_range_m, la.range_noise_std_m),
        Eigen::Vector3d(lb.min_range_m, lb.max_range_m, lb.range_noise_std_m),
        "laser range " + la.name);
  }
  check(a.sensors.stereo.has_value() == b.sensors.stereo.has_value(), "stereo");
  if (diff.empty() && a.sensors.stereo) {
    const StereoSpec &sa = *a.sensors.stereo, &sb = *b.sensors.stereo;
    check(sa.name == sb.name && sa.width_px == sb.width_px && sa.height_px == sb.height_px &&
              sa.num_disparities == sb.num_disparities && sa.block_size == sb.block_size,
          "stereo");
    iso(sa.X_US, sb.X_US, "stereo mount");
    vec(Eigen::Vector4d(sa.focal_px, sa.baseline_m, sa.image_noise_std, sa.max_range_m),
        Eigen::Vector4d(sb.focal_px, sb.baseline_m, sb.image_noise_std, sb.max_range_m),
        "stereo numbers");
  }
  check(a.constraints.size() == b.constraints.size(), "constraints");
  for (const auto& [name, ca] : a.constraints) {
    if (!diff.empty()) break;
    const auto it = b.constraints.find(name);
    check(it != b.constraints.end(), "constraint " + name);
    if (!diff.empty()) break;
    const ConstraintSpec& cb = it->second;
    check(ca.name == cb.name && ca.type == cb.type, "constraint " + name);
    vec(Eigen::Vector3d(ca.psi_ref_rad, ca.psi_tolerance_rad, ca.min_distance_m),
        Eigen::Vector3d(cb.psi_ref_rad, cb.psi_tolerance_rad, cb.min_distance_m),
        "constraint values " + name);
    vec(ca.zone_min_W, cb.zone_min_W, "zone min " + name);
    vec(ca.zone_max_W, cb.zone_max_W, "zone max " + name);
  }
  auto anchored = [&](const AnchoredPose& x, const AnchoredPose& y, const std::string& what) {
    check(x.anchor == y.anchor, what + " anchor");
    vec(x.offset_W, y.offset_W, what + " offset");
    num(x.psi_rad, y.psi_rad, what + " psi");
  };
  check(a.tasks.size() == b.tasks.size(), "tasks");
  for (size_t i = 0; diff.empty() && i < a.tasks.size(); ++i) {
    check(a.tasks[i].name == b.tasks[i].name, "task name");
    check(a.tasks[i].phases.size() == b.tasks[i].phases.size(), "phases");
    for (size_t j = 0; diff.empty() && j < a.tasks[i].phases.size(); ++j) {
      const PhaseSpec &pa = a.tasks[i].phases[j], &pb = b.tasks[i].phases[j];
      check(pa.name == pb.name && pa.kind == pb.kind && pa.loaded == pb.loaded, "phase " + pa.name);
      check(pa.constraints == pb.constraints, "phase constraints " + pa.name);
      anchored(pa.goal, pb.goal, "goal of " + pa.name);
      check(pa.via.size() == pb.via.size(), "via of " + pa.name);
      for (size_t k = 0; diff.empty() && k < pa.via.size(); ++k) {
        anchored(pa.via[k], pb.via[k], "via of " + pa.name);
      }
    }
  }
  if (diff.empty()) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "scenes differ at " << diff;
}

TEST(SceneRoundTrip, WriteReadCompareThenMutate) {
  std::vector<std::string> files = shipped_scene_files();
  files.push_back(fixture("valid_full.yaml"));
  files.push_back(fixture("valid_minimal.yaml"));
  for (const std::string& f : files) {
    SCOPED_TRACE(f);
    const Scene original = load_scene(f);
    const std::string text = scene_to_yaml(original);
    const Scene copy = parse_scene(text, "<round trip>", "/elsewhere");
    EXPECT_TRUE(same_scene(original, copy)) << text;
    // Writing the copy gives the same text: nothing drifts on repeated round trips.
    EXPECT_EQ(scene_to_yaml(copy), text);
    Scene mutated = copy;
    if (!mutated.terrain.piles.empty()) {
      mutated.terrain.piles[0].height_m += 0.01;
    } else {
      mutated.terrain.base_height_m += 0.01;
    }
    EXPECT_FALSE(same_scene(original, parse_scene(scene_to_yaml(mutated), "<mutated>", "")));
    mutated = copy;
    mutated.robot.initial_q[2] += 1e-6;
    EXPECT_FALSE(same_scene(original, parse_scene(scene_to_yaml(mutated), "<mutated>", "")));
  }
}

TEST(SceneRoundTrip, ArbitraryRotationsAndNumbers) {
  Scene s = load_scene(fixture("valid_full.yaml"));
  // A pose near the pitch singularity and one with every angle non-zero.
  s.obstacles[0].X_WO.linear() =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
      Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  s.obstacles[1].X_WO.linear() =
      Eigen::AngleAxisd(2.9, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
  s.terrain.piles[0].height_m = 1.0 / 3.0;
  s.tasks[0].phases[0].goal.psi_rad = 0.123456789012345;
  const Scene copy = parse_scene(scene_to_yaml(s), "<round trip>", "");
  EXPECT_TRUE(same_scene(s, copy, 1e-12));
  EXPECT_EQ(copy.terrain.piles[0].height_m, 1.0 / 3.0);  // lengths are exact
}

// --- Validation: one fixture per error ---------------------------------------------------------

struct BadScene {
  const char* file;
  const char* location;  ///< "file:line:column"
  const char* key;       ///< the key path, as printed
  const char* found;     ///< what the message says was found
  const char* expected;  ///< what the message says was expected
};

void PrintTo(const BadScene& b, std::ostream* os) { *os << b.file; }

const BadScene kBadScenes[] = {
    {"bad_syntax.yaml", "bad_syntax.yaml:11:71", "(syntax)", "got invalid YAML (illegal flow end)",
     "well-formed YAML"},
    {"bad_empty.yaml", "bad_empty.yaml:1:1", "(top level)", "got null", "a mapping of scene keys"},
    {"bad_not_a_mapping.yaml", "bad_not_a_mapping.yaml:1:1", "(top level)",
     "got a list of 2 values", "a mapping of scene keys"},
    {"bad_format_version.yaml", "bad_format_version.yaml:1:17", "format_version", "got 2",
     "expected 1"},
    {"bad_missing_top_key.yaml", "bad_missing_top_key.yaml:1:1", "terrain",
     "missing required key of the top level", "origin, size, resolution"},
    {"bad_missing_key.yaml", "bad_missing_key.yaml:12:3", "truck.bed.length",
     "missing required key of 'truck.bed'", "a positive length in metres"},
    {"bad_unknown_key.yaml", "bad_unknown_key.yaml:13:5", "truck.bed.lenght",
     "unknown key (did you mean 'length'?)",
     "one of: length, width, floor_height, wall_height, wall_thickness"},
    {"bad_unknown_top_key.yaml", "bad_unknown_top_key.yaml:10:1", "obstacle",
     "unknown key (did you mean 'obstacles'?)", "one of: format_version, name, description"},
    {"bad_unknown_key_for_shape.yaml", "bad_unknown_key_for_shape.yaml:11:31",
     "obstacles[0].radius", "unknown key",
     "one of: name, category, shape, size, pose, motion, scales_with_site (for shape box)"},
    {"bad_motion_speed.yaml", "bad_motion_speed.yaml:12:43", "obstacles[0].motion.speed_mps",
     "got -1.2", "a positive speed in metres per second"},
    {"bad_motion_non_finite.yaml", "bad_motion_non_finite.yaml:12:23", "obstacles[0].motion.to[1]",
     "got .nan (not finite)", "a finite coordinate in metres"},
    {"bad_motion_unknown_key.yaml", "bad_motion_unknown_key.yaml:12:32",
     "obstacles[0].motion.speed", "unknown key", "one of: path, to, speed_mps, start_s"},
    {"bad_motion_start_order.yaml", "bad_motion_start_order.yaml:12:71",
     "obstacles[0].motion.start_s.max", "got 2", "a time in seconds >= min (4 s)"},
    {"bad_merge_key.yaml", "bad_merge_key.yaml:12:8", "terrain.features[1].<<",
     "got a YAML merge key", "yaml-cpp does not expand '<<' merges"},
    {"bad_duplicate_key.yaml", "bad_duplicate_key.yaml:10:3", "terrain.resolution", "duplicate key",
     "first given at line 9"},
    {"bad_wrong_type.yaml", "bad_wrong_type.yaml:9:15", "terrain.resolution", "got fine",
     "a positive grid spacing in metres"},
    {"bad_wrong_type_map.yaml", "bad_wrong_type_map.yaml:8:9", "terrain.size", "got a mapping",
     "2 values [x, y]"},
    {"bad_quoted_number.yaml", "bad_quoted_number.yaml:11:69", "terrain.features[0].height",
     "got the quoted string \"1.0\"", "a positive length in metres"},
    {"bad_integer.yaml", "bad_integer.yaml:14:14", "sensors.lasers[0].beams", "got 32.5",
     "an integer in [1, 4096]"},
    {"bad_non_finite.yaml", "bad_non_finite.yaml:11:56", "terrain.features[0].radius",
     "got .inf (not finite)", "a length in metres of at least one terrain cell"},
    {"bad_negative_length.yaml", "bad_negative_length.yaml:12:17", "truck.bed.length", "got -2",
     "a positive length in metres"},
    {"bad_angle_range.yaml", "bad_angle_range.yaml:19:64", "tasks[0].phases[0].goal.psi_deg",
     "got 400", "an angle in degrees in [-180, 180]"},
    {"bad_vector_length.yaml", "bad_vector_length.yaml:7:11", "terrain.origin", "got 3 values",
     "2 values [x, y] in metres"},
    {"bad_pose_vector_length.yaml", "bad_pose_vector_length.yaml:14:17", "obstacles[0].pose.xyz",
     "got 2 values", "3 values [x, y, z] in metres"},
    {"bad_phase_kind.yaml", "bad_phase_kind.yaml:18:15", "tasks[0].phases[0].kind",
     "got 'digg' (did you mean 'dig'?)", "one of: dig, carry, dump, return"},
    {"bad_feature_type.yaml", "bad_feature_type.yaml:11:14", "terrain.features[0].type",
     "got 'hill'", "one of: pile, trench, slope"},
    {"bad_obstacle_shape.yaml", "bad_obstacle_shape.yaml:11:25", "obstacles[0].shape", "got 'cone'",
     "one of: box, cylinder, sphere"},
    {"bad_constraint_type.yaml", "bad_constraint_type.yaml:11:17", "constraints.speed.type",
     "got 'max_speed'", "one of: bucket_angle_band, min_clearance, no_go_zone"},
    {"bad_duplicate_name.yaml", "bad_duplicate_name.yaml:13:12", "obstacles[0].name",
     "got 'pile' again", "'pile' is already used at line 11"},
    {"bad_reserved_name.yaml", "bad_reserved_name.yaml:11:12", "obstacles[0].name", "got 'robot'",
     "reserved for robot.base"},
    {"bad_name_chars.yaml", "bad_name_chars.yaml:11:12", "obstacles[0].name", "got 'pole.top'",
     "a name of letters, digits, '_' or '-'"},
    {"bad_unknown_anchor.yaml", "bad_unknown_anchor.yaml:19:24", "tasks[0].phases[0].goal.anchor",
     "got 'pile.tip'", "one of the anchors of 'pile': pile.top, pile.base"},
    {"bad_unknown_anchor_object.yaml", "bad_unknown_anchor_object.yaml:19:24",
     "tasks[0].phases[0].goal.anchor", "got 'heap.top'", "one of: robot.base, pile.top, pile.base"},
    {"bad_unknown_constraint.yaml", "bad_unknown_constraint.yaml:20:23",
     "tasks[0].phases[0].constraints[0]", "got 'clearence' (did you mean 'clearance'?)",
     "a constraint defined under 'constraints': clearance"},
    {"bad_no_phases.yaml", "bad_no_phases.yaml:12:13", "tasks[0].phases", "got no phases",
     "a non-empty list of phases"},
    {"bad_duplicate_phase.yaml", "bad_duplicate_phase.yaml:21:15", "tasks[0].phases[1].name",
     "got 'dig' again", "'dig' is already used at line 17"},
    {"bad_duplicate_task.yaml", "bad_duplicate_task.yaml:21:11", "tasks[1].name", "got 't' again",
     "'t' is already used at line 15"},
    {"bad_stereo_disparities.yaml", "bad_stereo_disparities.yaml:17:22",
     "sensors.stereo.num_disparities", "got 60", "a positive multiple of 16"},
    {"bad_stereo_block_even.yaml", "bad_stereo_block_even.yaml:18:17", "sensors.stereo.block_size",
     "got 10", "an odd block size in [5, 255] pixels"},
    {"bad_stereo_block_small.yaml", "bad_stereo_block_small.yaml:18:17",
     "sensors.stereo.block_size", "got 3", "an odd block size in [5, 255] pixels"},
    {"bad_stereo_baseline.yaml", "bad_stereo_baseline.yaml:16:15", "sensors.stereo.baseline",
     "got 0", "a positive length in metres"},
    {"bad_laser_range.yaml", "bad_laser_range.yaml:18:14", "sensors.lasers[0].range",
     "got [40, 0.5] (min >= max)", "[min, max] with min < max"},
    {"bad_resolution.yaml", "bad_resolution.yaml:9:15", "terrain.resolution", "got 0",
     "a positive grid spacing in metres"},
    {"bad_site_smaller_than_cell.yaml", "bad_site_smaller_than_cell.yaml:8:9", "terrain.size",
     "got [0.2, 10], smaller than one cell", "at least one cell (resolution 0.5 m)"},
    {"bad_feature_outside_site.yaml", "bad_feature_outside_site.yaml:11:40",
     "terrain.features[0].center", "got [30, 0], outside the site", "a point in [-5, 5] x [-5, 5]"},
    {"bad_zone_inverted.yaml", "bad_zone_inverted.yaml:11:49", "constraints.zone.max",
     "got [1, -1, 1]", "each component greater than min [0, 0, 0]"},
    {"bad_trench_narrow.yaml", "bad_trench_narrow.yaml:15:14", "terrain.features[0].width",
     "got 0.2", "at least one terrain cell (resolution 0.5 m)"},
    {"bad_truck_floor.yaml", "bad_truck_floor.yaml:12:48", "truck.bed.floor_height", "got 0.05",
     "a floor height above the floor slab's thickness"},
};

class BadSceneTest : public ::testing::TestWithParam<BadScene> {};

TEST_P(BadSceneTest, MessageNamesFileLineKeyValueAndExpectation) {
  const BadScene& b = GetParam();
  const std::string path = fixture(b.file);
  try {
    load_scene(path);
    FAIL() << b.file << " loaded, expected a SceneError";
  } catch (const SceneError& e) {
    const std::string what = e.what();
    // "<path>:<line>:<column>: <key>: <found>, expected <expected>"
    EXPECT_EQ(what.rfind(kFixtures + "/" + b.location + ": ", 0), 0u) << what;
    EXPECT_THAT(what, HasSubstr(std::string(b.location) + ": " + b.key + ": "));
    EXPECT_THAT(what, HasSubstr(std::string(b.key) + ": " + b.found));
    EXPECT_THAT(what, HasSubstr(", expected "));
    EXPECT_THAT(what, HasSubstr(b.expected));
  }
}

INSTANTIATE_TEST_SUITE_P(Fixtures, BadSceneTest, ::testing::ValuesIn(kBadScenes),
                         [](const ::testing::TestParamInfo<BadScene>& p) {
                           std::string name = fs::path(p.param.file).stem().string();
                           std::replace(name.begin(), name.end(), '-', '_');
                           return name;
                         });

TEST(BadSceneFixtures, EveryFixtureIsInTheTable) {
  std::set<std::string> listed;
  for (const BadScene& b : kBadScenes) listed.insert(b.file);
  for (const auto& e : fs::directory_iterator(kFixtures)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("bad_", 0) == 0) {
      EXPECT_EQ(listed.count(name), 1u) << name << " is not tested";
    }
  }
}

// --- Terrain -----------------------------------------------------------------------------------

Terrain flat_site() {
  Terrain t;
  t.origin_xy = Eigen::Vector2d(-10, -10);
  t.size_xy = Eigen::Vector2d(20, 20);
  t.resolution_m = 0.5;
  t.base_height_m = 0.25;
  return t;
}

TEST(Terrain, PileProfile) {
  Terrain t = flat_site();
  t.piles.push_back({"pile", Eigen::Vector2d(2, 1), 2.0, 1.2});
  EXPECT_DOUBLE_EQ(t.height_at(2, 1), 0.25 + 1.2);  // apex
  // h (1 - (r/R)^2)^2 at r = R/2: 0.5625 h.
  EXPECT_DOUBLE_EQ(t.height_at(3, 1), 0.25 + 1.2 * 0.5625);
  EXPECT_DOUBLE_EQ(t.height_at(2, -1), 0.25);  // r = R
  EXPECT_DOUBLE_EQ(t.height_at(5, 1), 0.25);
  // Overlapping piles add up.
  t.piles.push_back({"second", Eigen::Vector2d(2, 1), 1.0, 0.5});
  EXPECT_DOUBLE_EQ(t.height_at(2, 1), 0.25 + 1.7);
}

TEST(Terrain, TrenchHasVerticalWallsAndAFlatFloor) {
  Terrain t = flat_site();
  t.trenches.push_back({"trench", Eigen::Vector2d(1, 0), Eigen::Vector2d(5, 0), 1.0, 1.5});
  EXPECT_DOUBLE_EQ(t.height_at(3, 0), 0.25 - 1.5);
  EXPECT_DOUBLE_EQ(t.height_at(1.0, 0.49), 0.25 - 1.5);
  EXPECT_DOUBLE_EQ(t.height_at(3, 0.5), 0.25 - 1.5);  // walls belong to the trench
  EXPECT_DOUBLE_EQ(t.height_at(3, 0.51), 0.25);
  EXPECT_DOUBLE_EQ(t.height_at(0.99, 0), 0.25);
  EXPECT_DOUBLE_EQ(t.height_at(5.01, 0), 0.25);
  // A diagonal trench.
  t.trenches.push_back({"diag", Eigen::Vector2d(-5, -5), Eigen::Vector2d(-1, -1), 0.4, 0.5});
  EXPECT_DOUBLE_EQ(t.height_at(-3, -3), 0.25 - 0.5);
  EXPECT_DOUBLE_EQ(t.height_at(-3 + 0.1, -3 - 0.1), 0.25 - 0.5);  // 0.14 m off the axis
  EXPECT_DOUBLE_EQ(t.height_at(-3 + 0.2, -3 - 0.2), 0.25);        // 0.28 m off the axis
  // Crossing trenches do not add up; a trench through a pile follows the pile's surface.
  t.trenches.push_back({"cross", Eigen::Vector2d(3, -2), Eigen::Vector2d(3, 2), 0.6, 1.0});
  EXPECT_DOUBLE_EQ(t.height_at(3, 0), 0.25 - 1.5);
  t.piles.push_back({"pile", Eigen::Vector2d(3, 1.5), 1.0, 1.0});
  EXPECT_DOUBLE_EQ(t.height_at(3, 1.5), 0.25 + 1.0 - 1.0);
}

TEST(Terrain, SlopeRisesAlongItsDirectionInsideItsRectangle) {
  Terrain t = flat_site();
  t.slopes.push_back(
      {"ramp", Eigen::Vector2d(0, 0), Eigen::Vector2d(4, 2), Eigen::Vector2d(1, 0), 0.1});
  EXPECT_DOUBLE_EQ(t.height_at(0, 1), 0.25);
  EXPECT_DOUBLE_EQ(t.height_at(2, 1), 0.25 + 0.2);
  EXPECT_DOUBLE_EQ(t.height_at(4, 1), 0.25 + 0.4);
  EXPECT_DOUBLE_EQ(t.height_at(4.1, 1), 0.25);  // outside the rectangle
  EXPECT_DOUBLE_EQ(t.height_at(2, 2.1), 0.25);
  // Towards -x the slope starts at the rectangle's max x.
  t.slopes[0].direction_xy = Eigen::Vector2d(-1, 0);
  EXPECT_DOUBLE_EQ(t.height_at(4, 1), 0.25);
  EXPECT_DOUBLE_EQ(t.height_at(1, 1), 0.25 + 0.3);
  // A direction that is not unit length is normalised: (2, 2) rises along the diagonal.
  t.slopes[0].direction_xy = Eigen::Vector2d(2, 2);
  EXPECT_NEAR(t.height_at(1, 1), 0.25 + 0.1 * std::sqrt(2.0), 1e-15);
}

TEST(Terrain, SampleCoversTheSite) {
  Terrain t = flat_site();
  t.piles.push_back({"pile", Eigen::Vector2d(2, 1), 2.0, 1.2});
  t.trenches.push_back({"trench", Eigen::Vector2d(-6, -4), Eigen::Vector2d(-2, -4), 1.0, 1.5});
  const Heightfield hf = t.sample();
  EXPECT_EQ(hf.nx, 41);
  EXPECT_EQ(hf.ny, 41);
  ASSERT_EQ(hf.heights.size(), 41u * 41u);
  EXPECT_EQ(hf.origin_xy, t.origin_xy);
  EXPECT_DOUBLE_EQ(hf.resolution_m, 0.5);
  for (int iy = 0; iy < hf.ny; ++iy) {
    for (int ix = 0; ix < hf.nx; ++ix) {
      EXPECT_EQ(hf.at(ix, iy), t.height_at(-10 + 0.5 * ix, -10 + 0.5 * iy));
    }
  }
  EXPECT_DOUBLE_EQ(hf.at(24, 22), 0.25 + 1.2);  // the pile apex at (2, 1)
  // A size that is not a multiple of the resolution: the grid overhangs by less than a cell.
  t.size_xy = Eigen::Vector2d(10.2, 3.0);
  const Heightfield odd = t.sample();
  EXPECT_EQ(odd.nx, 22);
  EXPECT_EQ(odd.ny, 7);
  t.resolution_m = 0.0;
  EXPECT_THROW(t.sample(), SceneError);
}

TEST(Heightfield, BilinearIsExactOnTheGridAndLinearBetween) {
  Terrain t = flat_site();
  t.resolution_m = 0.2;  // not exactly representable: grid lookups must still be exact
  t.piles.push_back({"pile", Eigen::Vector2d(1.3, -0.7), 3.0, 2.0});
  t.slopes.push_back(
      {"ramp", Eigen::Vector2d(-8, -8), Eigen::Vector2d(-2, 8), Eigen::Vector2d(0, 1), 0.3});
  const Heightfield hf = t.sample();
  for (int iy = 0; iy < hf.ny; iy += 3) {
    for (int ix = 0; ix < hf.nx; ix += 3) {
      const double x = hf.origin_xy.x() + hf.resolution_m * ix;
      const double y = hf.origin_xy.y() + hf.resolution_m * iy;
      ASSERT_EQ(hf.height_at(x, y), hf.at(ix, iy)) << ix << ", " << iy;
    }
  }
  // Cell centre: the mean of the four corners; edge midpoint: the mean of two.
  const int ix = 50, iy = 40;
  const double x = hf.origin_xy.x() + 0.2 * ix, y = hf.origin_xy.y() + 0.2 * iy;
  EXPECT_NEAR(
      hf.height_at(x + 0.1, y + 0.1),
      0.25 * (hf.at(ix, iy) + hf.at(ix + 1, iy) + hf.at(ix, iy + 1) + hf.at(ix + 1, iy + 1)),
      1e-12);
  EXPECT_NEAR(hf.height_at(x + 0.05, y), 0.75 * hf.at(ix, iy) + 0.25 * hf.at(ix + 1, iy), 1e-12);
  // Outside the grid it clamps to the edge.
  EXPECT_EQ(hf.height_at(-50, -50), hf.at(0, 0));
  EXPECT_EQ(hf.height_at(50, 50), hf.at(hf.nx - 1, hf.ny - 1));
  EXPECT_NEAR(hf.height_at(x + 0.1, -50), 0.5 * (hf.at(ix, 0) + hf.at(ix + 1, 0)), 1e-12);
  EXPECT_THROW(Heightfield().height_at(0, 0), std::invalid_argument);
}

}  // namespace
}  // namespace backhoe

// ---------------------------------------------------------------------------------------------
// Another robot on a scene's site (`site: FILE`): scenes/excavator_36t/*.yaml.

namespace backhoe {
namespace {

TEST(SiteScene, EveryShippedSiteSceneIsItsSiteWithAnotherRobot) {
  int checked = 0;
  for (const auto& dir : fs::directory_iterator(kScenes)) {
    if (!dir.is_directory() || dir.path().filename() == "demos" ||
        dir.path().filename() == "experiments" || dir.path().filename() == "robots") {
      continue;
    }
    for (const auto& e : fs::directory_iterator(dir.path())) {
      if (e.path().extension() != ".yaml") continue;
      SCOPED_TRACE(e.path().string());
      const Scene on_site = load_scene(e.path().string());
      const Scene site = load_scene(kScenes + "/" + e.path().filename().string());
      const Backhoe from = Backhoe::from_urdf_file(site.robot.urdf_path);
      const Backhoe to = Backhoe::from_urdf_file(on_site.robot.urdf_path);
      // A site laid out for the machine (scaled_to_machine, the similar site about the swing
      // axis at the origin and the ground at z = 0: SiteScene.ScaledToMachine... checks its
      // geometry) or as given: the same site, byte for byte in the writer's form, apart from the
      // robot and the name.
      std::ifstream in(e.path());
      const std::string text((std::istreambuf_iterator<char>(in)), {});
      const bool scaled = text.find("layout: scaled_to_machine") != std::string::npos;
      const double s =
          scaled ? reach_envelope(to).max_radius_m / reach_envelope(from).max_radius_m : 1.0;
      if (!scaled) {
        Scene same = on_site;
        same.robot = site.robot;
        same.name = site.name;
        same.source_path = site.source_path;
        EXPECT_EQ(scene_to_yaml(same), scene_to_yaml(site));
      } else {
        EXPECT_NEAR(on_site.terrain.piles[0].height_m, s * site.terrain.piles[0].height_m, 1e-12);
      }
      EXPECT_EQ(fs::path(on_site.robot.urdf_path).parent_path().filename(), "robots");
      // The start carried over: the same tip position in W (moved with the site) and psi.
      EXPECT_NE(from.name(), to.name());
      EXPECT_TRUE(to.within_limits(on_site.robot.initial_q));
      const TaskPose a = from.task_pose(site.robot.initial_q);
      const TaskPose b = to.task_pose(on_site.robot.initial_q);
      EXPECT_LT((s * (site.robot.X_WB * a.p) - on_site.robot.X_WB * b.p).norm(), 1e-9);
      EXPECT_NEAR(wrap_angle(a.psi - b.psi), 0.0, 1e-9);
      ++checked;
    }
  }
  EXPECT_GE(checked, 3);
}

TEST(SiteScene, GivenJointsAndBasePoseAreKeptAndMistakesNameTheFile) {
  const std::string head = "format_version: 1\nname: on_site\nsite: truck_loading.yaml\n";
  const Scene given = parse_scene(head +
                                      "robot:\n  urdf: robots/excavator_36t.urdf\n"
                                      "  base_pose: {xyz: [0.5, 0, 0]}\n"
                                      "  initial_joints_deg: [0, 10, 20, 30]\n",
                                  "given.yaml", kScenes);
  EXPECT_LT((given.robot.initial_q - Eigen::Vector4d(0, 10, 20, 30) * M_PI / 180).norm(), 1e-12);
  EXPECT_NEAR(given.robot.X_WB.translation().x(), 0.5, 1e-12);
  EXPECT_EQ(given.name, "on_site");
  EXPECT_EQ(given.source_path, "given.yaml");

  EXPECT_THAT(
      [&] {
        parse_scene(head + "robot: {urdf: robots/excavator_36t.urdf}\nterrain: {}\n", "extra.yaml",
                    kScenes);
      },
      ::testing::ThrowsMessage<SceneError>(AllOf(HasSubstr("extra.yaml:"), HasSubstr("terrain"))));
  EXPECT_THAT(
      [&] {
        parse_scene("format_version: 1\nname: x\nsite: no_such.yaml\nrobot: {urdf: r.urdf}\n",
                    "missing.yaml", kScenes);
      },
      ::testing::ThrowsMessage<SceneError>(
          AllOf(HasSubstr("missing.yaml:3"), HasSubstr("site"), HasSubstr("no_such.yaml"))));
  // The compact backhoe cannot reach the shipped robot's start: say so and ask for joints.
  EXPECT_THAT(
      [&] {
        parse_scene(head + "robot: {urdf: robots/compact_backhoe.urdf}\n", "compact.yaml", kScenes);
      },
      ::testing::ThrowsMessage<SceneError>(AllOf(HasSubstr("compact.yaml:"),
                                                 HasSubstr("out of reach of 'compact_backhoe'"),
                                                 HasSubstr("initial_joints_deg"))));
}

TEST(SiteScene, ScaledToReachIsTheSiteItselfForTheSiteRobotAndMovesObjectsNotSizes) {
  const Scene site = load_scene(kScenes + "/truck_loading.yaml");
  const std::string head =
      "format_version: 1\nname: scaled\nsite: truck_loading.yaml\nlayout: scaled_to_reach\n";
  // backhoe.urdf on its own site: the ratio is exactly 1, the site byte for byte.
  Scene same = parse_scene(head + "robot: {urdf: robots/backhoe.urdf}\n", "same.yaml", kScenes);
  EXPECT_LT((same.robot.initial_q - site.robot.initial_q).norm(), 1e-9);
  same.robot = site.robot;
  same.name = site.name;
  same.source_path = site.source_path;
  EXPECT_EQ(scene_to_yaml(same), scene_to_yaml(site));

  // The 36 t excavator: positions about the swing axis (the origin) by the ratio of the reaches.
  const Scene big =
      parse_scene(head + "robot: {urdf: robots/excavator_36t.urdf}\n", "big.yaml", kScenes);
  const double ratio =
      reach_envelope(Backhoe::from_urdf_file(kScenes + "/robots/excavator_36t.urdf")).max_radius_m /
      reach_envelope(Backhoe::from_urdf_file(kScenes + "/robots/backhoe.urdf")).max_radius_m;
  EXPECT_GT(ratio, 1.1);
  ASSERT_EQ(big.terrain.piles.size(), site.terrain.piles.size());
  EXPECT_LT((big.terrain.piles[0].center_xy - ratio * site.terrain.piles[0].center_xy).norm(),
            1e-12);
  EXPECT_EQ(big.terrain.piles[0].radius_m, site.terrain.piles[0].radius_m);
  EXPECT_EQ(big.terrain.piles[0].height_m, site.terrain.piles[0].height_m);
  EXPECT_LT(
      (big.truck->X_WK.translation().head<2>() - ratio * site.truck->X_WK.translation().head<2>())
          .norm(),
      1e-12);
  EXPECT_EQ(big.truck->X_WK.translation().z(), site.truck->X_WK.translation().z());
  EXPECT_EQ(big.truck->bed_length_m, site.truck->bed_length_m);
  const ConstraintSpec& zone = big.constraints.at("no_cab");
  const ConstraintSpec& zone0 = site.constraints.at("no_cab");
  EXPECT_NEAR((zone.zone_max_W - zone.zone_min_W - (zone0.zone_max_W - zone0.zone_min_W)).norm(),
              0.0, 1e-12);
  // Offsets from objects stay; offsets from robot.base scale.
  const PhaseSpec& carry = big.tasks[0].phases[1];
  const PhaseSpec& carry0 = site.tasks[0].phases[1];
  EXPECT_EQ(carry.goal.offset_W, carry0.goal.offset_W);
  ASSERT_EQ(carry.via[0].anchor, "robot.base");
  EXPECT_LT((carry.via[0].offset_W.head<2>() - ratio * carry0.via[0].offset_W.head<2>()).norm(),
            1e-12);
  EXPECT_EQ(carry.via[0].offset_W.z(), carry0.via[0].offset_W.z());

  EXPECT_THAT(
      [&] {
        parse_scene(
            "format_version: 1\nname: x\nsite: truck_loading.yaml\nlayout: stretched\n"
            "robot: {urdf: robots/excavator_36t.urdf}\n",
            "layout.yaml", kScenes);
      },
      ::testing::ThrowsMessage<SceneError>(AllOf(
          HasSubstr("layout.yaml:4"), HasSubstr("'stretched'"), HasSubstr("scaled_to_reach"))));
}

TEST(SiteScene, ScaledToMachineScalesSiteInfrastructureAsTheTruck) {
  // wall_loading's retaining wall is `scales_with_site`: the compact machine's similar site
  // builds it smaller (size and height about the ground, as the truck), and it round-trips.
  // Obstacles without the key keep their size (the test below).
  const Scene site = load_scene(kScenes + "/wall_loading.yaml");
  ASSERT_EQ(site.obstacles.size(), 1u);
  ASSERT_TRUE(site.obstacles[0].scales_with_site);
  const std::string head =
      "format_version: 1\nname: similar\nsite: wall_loading.yaml\nlayout: scaled_to_machine\n";
  const Scene small =
      parse_scene(head + "robot: {urdf: robots/compact_backhoe.urdf}\n", "small.yaml", kScenes);
  const double s = small.truck->bed_floor_height_m / site.truck->bed_floor_height_m;
  ASSERT_LT(s, 0.7);
  const Obstacle& wall = small.obstacles[0];
  const Obstacle& wall0 = site.obstacles[0];
  EXPECT_LT((wall.size - s * wall0.size).norm(), 1e-12);
  EXPECT_LT((wall.X_WO.translation() - s * wall0.X_WO.translation()).norm(), 1e-9);
  EXPECT_THAT(scene_to_yaml(small), HasSubstr("scales_with_site: true"));
  const Scene again = parse_scene(scene_to_yaml(small), "again.yaml", kScenes);
  EXPECT_TRUE(again.obstacles[0].scales_with_site);
  EXPECT_EQ(scene_to_yaml(again), scene_to_yaml(small));
}

TEST(SiteScene, ScaledToMachineMakesTheSiteSimilarAndKeepsObstaclesTheirSize) {
  const Scene site = load_scene(kScenes + "/cluttered_site.yaml");
  const std::string head =
      "format_version: 1\nname: similar\nsite: cluttered_site.yaml\nlayout: scaled_to_machine\n";
  // For the site's own robot the ratio is 1: the site itself.
  Scene same = parse_scene(head + "robot: {urdf: robots/backhoe.urdf}\n", "same.yaml", kScenes);
  same.robot = site.robot;
  same.name = site.name;
  same.source_path = site.source_path;
  EXPECT_EQ(scene_to_yaml(same), scene_to_yaml(site));

  const Scene small =
      parse_scene(head + "robot: {urdf: robots/compact_backhoe.urdf}\n", "small.yaml", kScenes);
  const double s =
      reach_envelope(Backhoe::from_urdf_file(kScenes + "/robots/compact_backhoe.urdf"))
          .max_radius_m /
      reach_envelope(Backhoe::from_urdf_file(kScenes + "/robots/backhoe.urdf")).max_radius_m;
  ASSERT_LT(s, 0.7);
  // Task geometry scales about the swing axis (the origin) and the ground (z = 0).
  const Pile& pile = small.terrain.piles[0];
  const Pile& pile0 = site.terrain.piles[0];
  EXPECT_LT((pile.center_xy - s * pile0.center_xy).norm(), 1e-12);
  EXPECT_DOUBLE_EQ(pile.radius_m, s * pile0.radius_m);
  EXPECT_DOUBLE_EQ(pile.height_m, s * pile0.height_m);
  EXPECT_LT((small.terrain.origin_xy - s * site.terrain.origin_xy).norm(), 1e-12);
  EXPECT_EQ(small.terrain.slopes[0].grade, site.terrain.slopes[0].grade);
  EXPECT_DOUBLE_EQ(small.truck->bed_floor_height_m, s * site.truck->bed_floor_height_m);
  EXPECT_DOUBLE_EQ(small.truck->cab_height_m, s * site.truck->cab_height_m);
  EXPECT_LT(
      (small.truck->X_WK.translation().head<2>() - s * site.truck->X_WK.translation().head<2>())
          .norm(),
      1e-12);
  for (std::size_t p = 0; p < site.tasks[0].phases.size(); ++p) {
    const PhaseSpec& phase = small.tasks[0].phases[p];
    const PhaseSpec& phase0 = site.tasks[0].phases[p];
    EXPECT_LT((phase.goal.offset_W - s * phase0.goal.offset_W).norm(), 1e-12) << phase.name;
    EXPECT_EQ(phase.goal.psi_rad, phase0.goal.psi_rad) << phase.name;
    for (std::size_t v = 0; v < phase.via.size(); ++v) {
      EXPECT_LT((phase.via[v].offset_W - s * phase0.via[v].offset_W).norm(), 1e-12) << phase.name;
    }
  }
  // The cab's zone scales with the truck; the worker's zone and the obstacles keep their size.
  const auto extent = [](const ConstraintSpec& c) { return c.zone_max_W - c.zone_min_W; };
  EXPECT_LT(
      (extent(small.constraints.at("no_cab")) - s * extent(site.constraints.at("no_cab"))).norm(),
      1e-12);
  EXPECT_LT(
      (extent(small.constraints.at("no_worker")) - extent(site.constraints.at("no_worker"))).norm(),
      1e-12);
  // Obstacles move radially with the site, except where that would put them in the compact
  // machine's long tractor body (the fence behind it): there as far out as needed, at most where
  // they stood.
  ASSERT_EQ(small.obstacles.size(), site.obstacles.size());
  for (std::size_t i = 0; i < site.obstacles.size(); ++i) {
    const Obstacle& o = small.obstacles[i];
    const Obstacle& o0 = site.obstacles[i];
    EXPECT_EQ(o.size, o0.size) << o.name;
    EXPECT_EQ(o.X_WO.translation().z(), o0.X_WO.translation().z()) << o.name;
    const Eigen::Vector2d p = o.X_WO.translation().head<2>(), p0 = o0.X_WO.translation().head<2>();
    if (o.name == "fence") {
      EXPECT_GT((p - s * p0).norm(), 0.1) << "the fence would stand in the tractor";
      const Eigen::Vector2d along = p0 - s * p0;
      const double u = (p - s * p0).dot(along) / along.squaredNorm();
      EXPECT_GT(u, 0.0);
      EXPECT_LE(u, 1.0 + 1e-12);
      EXPECT_LT((s * p0 + u * along - p).norm(), 1e-9);  // on the way back to its place
    } else {
      EXPECT_LT((p - s * p0).norm(), 1e-12) << o.name;
    }
  }
  // The worker's zone went where the worker went.
  const Obstacle& worker = small.obstacles[3];
  ASSERT_EQ(worker.name, "worker");
  const ConstraintSpec& nw = small.constraints.at("no_worker");
  EXPECT_TRUE(
      Eigen::AlignedBox3d(nw.zone_min_W, nw.zone_max_W).contains(worker.X_WO.translation()));
  // The start: the site robot's tip moved with the site, at the same psi.
  const Backhoe from = Backhoe::from_urdf_file(kScenes + "/robots/backhoe.urdf");
  const Backhoe to = Backhoe::from_urdf_file(kScenes + "/robots/compact_backhoe.urdf");
  const TaskPose start0 = from.task_pose(site.robot.initial_q);
  const TaskPose start = to.task_pose(small.robot.initial_q);
  EXPECT_LT((start.p - s * start0.p).norm(), 1e-6);
  EXPECT_NEAR(start.psi, start0.psi, 1e-6);
}

// The limits every YAML loader shares (core/scene/yaml_limits.h), on their own and through the
// scene loader (the experiment loader's rows are in tests/bench/input_attacks_test.cpp).
TEST(YamlLimits, NodeBudgetSizeBinaryQuotesAndBrackets) {
  std::string bomb = "a0: &a0 [x, x, x, x, x, x, x, x, x, x]\n";
  for (int i = 1; i <= 8; ++i) {
    bomb += "a" + std::to_string(i) + ": &a" + std::to_string(i) + " [";
    for (int k = 0; k < 10; ++k) bomb += (k ? ", *a" : "*a") + std::to_string(i - 1);
    bomb += "]\n";
  }
  // The walk stops at the budget: 10^9 nodes cost 200,001 visits.
  EXPECT_EQ(yaml_expanded_nodes(YAML::Load(bomb)), kMaxYamlNodes + 1);
  EXPECT_EQ(yaml_expanded_nodes(YAML::Load("a: [1, 2, {b: 3}]")), 8u);
  // Deep nesting is walked without recursion.
  const std::string deep = std::string(200, '[') + std::string(200, ']');
  EXPECT_EQ(yaml_expanded_nodes(YAML::Load(deep)), 200u);
  EXPECT_THAT([&] { parse_scene(bomb + "format_version: 1\nname: *a8\n", "bomb.yaml", "."); },
              ::testing::ThrowsMessage<SceneError>(
                  AllOf(HasSubstr("bomb.yaml: (syntax): got a document of more than 200000 nodes"),
                        HasSubstr("alias bomb"))));

  EXPECT_THAT(yaml_text_problem(std::string(kMaxYamlBytes + 1, ' '))->got,
              HasSubstr("a file of 8388609 bytes"));
  const auto nul = yaml_text_problem(std::string("a: 1\nb: 2\n\0", 11));
  ASSERT_TRUE(nul);
  EXPECT_EQ(nul->line, 2);
  EXPECT_FALSE(yaml_text_problem("a: 'it''s'\nb: \"x\\\"y\"\n"));

  // yaml-cpp ends a quote never closed at the end of the file without an error: refused at the
  // quote's own line (0-based 6: line 7), closed quotes with escapes pass.
  const std::string open_quote = "a: 1\nb: 2\nc: 3\nd: 4\ne:\n  f: 1\n  g: \"abc\n  h: 2\n";
  const auto q = yaml_document_problem(open_quote, YAML::Load(open_quote));
  ASSERT_TRUE(q);
  EXPECT_EQ(q->line, 6);
  const std::string closed = "a: 'it''s'\nb: \"x\\\"y\"\n";
  EXPECT_FALSE(yaml_document_problem(closed, YAML::Load(closed)));

  // An unclosed flow list is blamed on its bracket's line, not where yaml-cpp gave up.
  const std::string bracket = "a: 1\nb: [1, [2]\nc: 3\nd: 4\n";
  try {
    YAML::Load(bracket);
    ADD_FAILURE() << "yaml-cpp accepted an unclosed flow list";
  } catch (const YAML::Exception& e) {
    EXPECT_EQ(yaml_parse_error_line(bracket, e), 1);
  }
}

}  // namespace
}  // namespace backhoe
