// Semantics that drive the task (issue 20): the pile's or trench's centre and the truck's rim
// from the perception pipeline's fused cloud, on the shipped scenes from a swing scan and from
// one frame, and on a site laid out differently from the scene file the estimator is given.
// Targets: pile / trench centre within 0.15 m, truck rim height within 0.05 m.
#include <gtest/gtest.h>

#include <iostream>

#include "core/perception/semantics.h"
#include "core/perception/trial_perception.h"

namespace backhoe {
namespace {

constexpr double kCentreTarget_m = 0.15;
constexpr double kRimTarget_m = 0.05;

Scene shipped(const std::string& file) {
  return load_scene(std::string(BACKHOE_SCENES_DIR) + "/" + file);
}

// The rig of `world` over a 180 deg swing scan (12 frames) or one frame at the start pose,
// segmented with `prior` as the scene file the estimator is given.
SceneSemantics perceive(const Scene& world, const Scene& prior, bool scan) {
  const Backhoe robot = Backhoe::from_urdf_file(world.robot.urdf_path);
  const TrialPerception rig(world, robot);
  const std::vector<Eigen::Vector4d> qs = scan
                                              ? swing_sweep(robot, world.robot.initial_q, M_PI, 12)
                                              : std::vector<Eigen::Vector4d>{world.robot.initial_q};
  const PerceivedMap m = rig.perceive_scan(qs, 1);
  SceneSemantics sem = extract_semantics(m.cloud, prior);
  std::cout << world.name << (scan ? ", scan" : ", one frame") << ": " << total_points(m.cloud)
            << " points\n";
  for (const PerceivedAnchor& a : sem.anchors) {
    std::cout << "  " << a.name << " at " << a.point_W.transpose() << ": error "
              << (a.point_W - world.anchor_point(a.name)).norm() << " m";
    if (&world != &prior) std::cout << " (" << a.error_m() << " m from the file's)";
    std::cout << "\n";
  }
  for (const std::string& w : sem.warnings) std::cout << "  warning: " << w << "\n";
  return sem;
}

// The distance of the perceived `anchor` from `world`'s; fails the test when not found.
double error_against(const SceneSemantics& sem, const Scene& world, const std::string& anchor) {
  const PerceivedAnchor* a = sem.anchor(anchor);
  EXPECT_NE(a, nullptr) << anchor << " not found";
  return a ? (a->point_W - world.anchor_point(anchor)).norm()
           : std::numeric_limits<double>::infinity();
}

// The targets; `trench_ends_m` bounds the trench's start and end (its centre has the target).
void expect_targets(const Scene& world, const SceneSemantics& sem,
                    double trench_ends_m = kCentreTarget_m) {
  for (const Pile& p : world.terrain.piles) {
    EXPECT_LT(error_against(sem, world, p.name + ".top"), kCentreTarget_m) << p.name;
  }
  for (const Trench& t : world.terrain.trenches) {
    EXPECT_LT(error_against(sem, world, t.name + ".center"), kCentreTarget_m) << t.name;
    for (const char* point : {".start", ".end"}) {
      EXPECT_LT(error_against(sem, world, t.name + point), trench_ends_m) << t.name << point;
    }
  }
  if (world.truck) {
    ASSERT_TRUE(sem.truck.found);
    const PerceivedAnchor* rim = sem.anchor(world.truck->name + ".rim_center");
    ASSERT_NE(rim, nullptr);
    const Eigen::Vector3d truth = world.anchor_point(world.truck->name + ".rim_center");
    EXPECT_LT(std::abs(rim->point_W.z() - truth.z()), kRimTarget_m);
    EXPECT_LT((rim->point_W - truth).head<2>().norm(), kCentreTarget_m);
  }
}

class ShippedScene : public ::testing::TestWithParam<const char*> {};

TEST_P(ShippedScene, EstimatesFromAScanMeetTheTargets) {
  const Scene scene = shipped(GetParam());
  const SceneSemantics sem = perceive(scene, scene, true);
  expect_targets(scene, sem);
  // Against the scene itself: the recorded errors are the same distances.
  for (const PerceivedAnchor& a : sem.anchors) {
    EXPECT_DOUBLE_EQ(a.error_m(), (a.point_W - scene.anchor_point(a.name)).norm());
  }
}

// From one frame at the start pose the bucket stands over the trench: the self filter's shadow
// test drops the ground seen just past the arm, so the trench's ends (not a target of issue 20;
// its centre is) come within 0.25 m (0.19 and 0.23 m on trench_digging, seed 1); the scan's
// frames see them from other poses (EstimatesFromAScanMeetTheTargets).
TEST_P(ShippedScene, EstimatesFromOneFrameMeetTheTargets) {
  const Scene scene = shipped(GetParam());
  expect_targets(scene, perceive(scene, scene, false), 0.25);
}

INSTANTIATE_TEST_SUITE_P(Semantics, ShippedScene,
                         ::testing::Values("truck_loading.yaml", "trench_digging.yaml",
                                           "cluttered_site.yaml"),
                         [](const ::testing::TestParamInfo<const char*>& p) {
                           std::string n = p.param;
                           return n.substr(0, n.find('.'));
                         });

// The world differs from the scene file the estimator is given by more than a metre: the pile is
// moved, taller and narrower; the truck is turned side-on to the machine (yaw 0, its side wall
// facing the machine instead of its tailgate) and moved. The estimates follow the world.
TEST(Semantics, APileMovedAndATruckTurnedSideOnAreFoundWhereTheyAre) {
  const Scene prior = shipped("truck_loading.yaml");
  Scene world = prior;
  world.terrain.piles[0].center_xy = Eigen::Vector2d(6.2, 3.5);
  world.terrain.piles[0].radius_m = 2.0;
  world.terrain.piles[0].height_m = 1.5;
  world.truck->X_WK = Eigen::Translation3d(1.2, -7.2, 0.0) * Eigen::Isometry3d::Identity();
  const SceneSemantics sem = perceive(world, prior, true);
  EXPECT_GT((prior.anchor_point("pile.top") - world.anchor_point("pile.top")).norm(), 1.0);
  expect_targets(world, sem);
  EXPECT_LT(std::abs(sem.truck.yaw_rad), 0.05);  // the cab's end found: +x
}

// A trench dug on a diagonal, shorter and shallower than the file says. Its ends are bounded
// at 0.2 m, not the centre's 0.15 m: the terrain is a heightfield on a 0.2 m grid (its cell's
// diagonal is 0.28 m), so a diagonal trench's square ends are a staircase in the world the
// sensors see (measured: start 0.147 m, end 0.095 m, centre 0.118 m).
TEST(Semantics, ADiagonalTrenchIsFoundWhereItIs) {
  const Scene prior = shipped("trench_digging.yaml");
  Scene world = prior;
  Trench& t = world.terrain.trenches[0];
  t.start_xy = Eigen::Vector2d(3.6, 1.6);
  t.end_xy = Eigen::Vector2d(6.0, 4.0);
  t.width_m = 1.3;
  t.depth_m = 1.1;
  const SceneSemantics sem = perceive(world, prior, true);
  EXPECT_GT((prior.anchor_point("trench.end") - world.anchor_point("trench.end")).norm(), 1.0);
  expect_targets(world, sem, 0.2);
}

TEST(Semantics, AnEmptyCloudFindsNothingAndSaysSo) {
  const Scene scene = shipped("truck_loading.yaml");
  const SceneSemantics sem = extract_semantics(FusedCloud{}, scene);
  EXPECT_TRUE(sem.anchors.empty());
  EXPECT_EQ(sem.anchor("pile.top"), nullptr);
  EXPECT_FALSE(sem.truck.found);
  ASSERT_FALSE(sem.warnings.empty());
  EXPECT_NE(sem.warnings.front().find("nothing to segment"), std::string::npos);
}

}  // namespace
}  // namespace backhoe
