// Dig runs of the Bullet execution harness (issue 7): a bed of soil particles at the dig site,
// an empty bucket, and the fill the dig achieves, measured from the particles. Tests that would
// catch a fake: the scene's own dig stroke through the bed scoops soil, the same stroke 1 m higher
// scoops none, and the same seed gives the same report.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <utility>

#include "core/control/minimum_jerk_path.h"
#include "core/scene/scene.h"
#include "core/sim/execution.h"
#include "tests/support/test_worlds.h"

namespace backhoe {
namespace {

using ::testing::HasSubstr;

Scene loading_scene() {
  return load_scene(std::string(BACKHOE_SCENES_DIR) + "/truck_loading.yaml");
}

// A scooping stroke built from the scene's dig phase (pile.top anchors): from above the far side
// of the pile (the first via point), penetrate and drag towards the machine 0.2 m deeper than the
// scene's stroke with the teeth at 80 deg, curl the bucket to 25 deg at the end of the drag, then
// lift out to the scene's dig goal; all raised by `lift_m`. IK of each target and minimum-jerk
// moves at half the joint rate limits, 50 Hz samples. Returns the trajectory and its dig phase.
std::pair<Trajectory, ExecutionPhase> dig_stroke(const Backhoe& robot, const Scene& scene,
                                                 double lift_m) {
  const PhaseSpec& spec = scene.tasks.front().phases.front();
  EXPECT_EQ(spec.kind, PhaseKind::kDig);
  EXPECT_EQ(spec.via.size(), 3u);
  std::vector<AnchoredPose> targets = spec.via;
  targets[1].offset_W.z() -= 0.2;  // penetrate
  targets[2].offset_W.z() -= 0.2;  // drag
  targets[2].psi_rad = 80.0 * M_PI / 180.0;
  AnchoredPose curl = targets[2];
  curl.psi_rad = 25.0 * M_PI / 180.0;
  targets.push_back(curl);
  targets.push_back(spec.goal);
  const auto ik_of = [&](const AnchoredPose& target, const Eigen::Vector4d& near) {
    TaskPose pose;
    pose.p = scene.robot.X_WB.inverse() *
             (scene.anchor_point(target.anchor) + target.offset_W + Eigen::Vector3d(0, 0, lift_m));
    pose.psi = target.psi_rad;
    const IkResult ik = robot.inverse_kinematics(pose, near);
    EXPECT_TRUE(ik.ok()) << ik.message;
    return Eigen::Vector4d(ik.q);
  };
  std::vector<Eigen::Vector4d> waypoints{ik_of(targets[0], scene.robot.initial_q)};
  for (size_t k = 1; k < targets.size(); ++k) {
    waypoints.push_back(ik_of(targets[k], waypoints.back()));
  }
  Eigen::Vector4d half_rate;
  for (int j = 0; j < 4; ++j) half_rate(j) = 0.5 * robot.limits()[j].velocity_rad_s;
  WaypointMotion motion = minimum_jerk_through(waypoints, half_rate, 1.0);
  ExecutionPhase dig;
  dig.name = "dig";
  dig.kind = PhaseKind::kDig;
  dig.loaded = false;
  dig.t_start_s = 0.0;
  dig.t_end_s = motion.arrival_s.back();
  dig.bucket_terrain_allowed = true;
  return {std::move(motion.trajectory), dig};
}

SimSettings dig_settings() {
  SimSettings s;
  s.soil.start = SoilStart::kDigPile;
  s.record_hz = 2.0;
  // The bed stays awake until it has rested 2 s (Bullet's deactivation time): short holds keep
  // the test to seconds.
  s.max_settle_s = 1.0;
  s.landing_time_s = 0.5;
  return s;
}

TEST(DigRun, TheBedSitsInThePileAndIsBounded) {
  const Backhoe robot = testing::shipped_backhoe();
  const Scene scene = loading_scene();
  const auto [traj, dig] = dig_stroke(robot, scene, 0.0);
  const SoilSettings soil;
  const DigBed bed = dig_bed(robot, scene, traj, dig, soil);
  EXPECT_EQ(bed.site, "pile");
  EXPECT_LT((bed.center_xy - scene.terrain.piles[0].center_xy).norm(), 1e-9);
  EXPECT_NEAR(bed.axis_xy.x(), 1.0, 1e-9);    // radial from the base at the origin
  EXPECT_NEAR(bed.width_m, 1.2 + 0.6, 1e-6);  // bucket outer width + 2 x 0.3 m
  // 2.4 x 1.8 x 0.6 m at packing 0.6 of 8 cm spheres: 725 particles, 3 struck buckets.
  EXPECT_EQ(bed.particle_count, 725);
  EXPECT_LE(bed.particle_count, soil.max_bed_particles);
  SoilSettings huge = soil;
  huge.bed_length_m = 6.0;
  EXPECT_THAT([&] { dig_bed(robot, scene, traj, dig, huge); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("max_bed_particles")));
  SoilSettings named = soil;
  named.dig_site = "quarry";
  EXPECT_THAT([&] { dig_bed(robot, scene, traj, dig, named); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  AllOf(HasSubstr("'quarry'"), HasSubstr("pile"))));
  EXPECT_THAT([] { soil_start_from_string("full"); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("'full'")));
}

TEST(DigRun, TheStrokeScoopsTheSameStrokeAboveThePileDoesNotAndTheSeedDecides) {
  const Backhoe robot = testing::shipped_backhoe();
  const Scene scene = loading_scene();
  const auto [traj, dig] = dig_stroke(robot, scene, 0.0);
  const ExecutionResult r = execute(robot, scene, traj, {dig}, dig_settings(), 5);
  const ExecutionReport& a = r.report;
  std::cout << "dig stroke (" << traj.duration() << " s): " << a.pile_particle_count
            << " bed particles, " << a.particle_count << " scooped, fill factor " << a.fill_factor
            << ", wall " << r.wall_time_s << " s\n";
  EXPECT_EQ(a.soil_start, "dig_pile");
  EXPECT_EQ(a.dig_site, "pile");
  EXPECT_EQ(a.pile_particle_count, 725);
  EXPECT_GT(a.fill_factor, 0.2);
  EXPECT_LT(a.fill_factor, 1.6);  // at most a heaped bucket
  const double sphere = 4.0 / 3.0 * M_PI * std::pow(a.particle_radius_m, 3);
  EXPECT_NEAR(a.fill_factor, a.particle_count * sphere / 0.6 / bucket_struck_volume(robot), 1e-12);
  // The bed left on the terrain is no spill; what was scooped stays in the curled bucket.
  EXPECT_LT(a.spill_fraction, 0.1);
  EXPECT_FALSE(a.executed_collision);
  // The record: the full bed at the start, at the end of the dig and at the end.
  ASSERT_GE(r.particles.size(), 3u);
  EXPECT_EQ(static_cast<int>(r.particles.front().p_W.size()), a.pile_particle_count);
  EXPECT_EQ(static_cast<int>(r.particles.back().p_W.size()), a.pile_particle_count);

  const ExecutionReport again = execute(robot, scene, traj, {dig}, dig_settings(), 5).report;
  EXPECT_EQ(again.fill_factor, a.fill_factor);
  EXPECT_EQ(again.particle_count, a.particle_count);
  EXPECT_EQ(again.spill_fraction, a.spill_fraction);
  EXPECT_EQ(again.tracking_rms_rad, a.tracking_rms_rad);
  EXPECT_EQ(again.energy_j, a.energy_j);
  EXPECT_EQ(again.steps, a.steps);

  const auto [high, high_dig] = dig_stroke(robot, scene, 1.0);
  const ExecutionReport b = execute(robot, scene, high, {high_dig}, dig_settings(), 5).report;
  std::cout << "1 m above: fill factor " << b.fill_factor << "\n";
  EXPECT_EQ(b.pile_particle_count, a.pile_particle_count);
  EXPECT_EQ(b.fill_factor, 0.0);
  EXPECT_EQ(b.particle_count, 0);
  EXPECT_EQ(b.spill_fraction, 0.0);
}

TEST(DigRun, WithoutADigPhaseTheBucketIsFilled) {
  const Backhoe robot = testing::shipped_backhoe();
  const Scene scene = loading_scene();
  ExecutionPhase carry;
  carry.name = "carry";
  carry.kind = PhaseKind::kCarry;
  carry.loaded = true;
  carry.t_end_s = 1.0;
  Eigen::MatrixXd Q(2, 4);
  Q << scene.robot.initial_q.transpose(), scene.robot.initial_q.transpose();
  const Trajectory hold = Trajectory::from_positions(Eigen::Vector2d(0.0, 1.0), Q);
  const ExecutionReport c = execute(robot, scene, hold, {carry}, dig_settings(), 9).report;
  EXPECT_EQ(c.soil_start, "filled");
  EXPECT_TRUE(std::isnan(c.fill_factor));
  EXPECT_EQ(c.pile_particle_count, 0);
  EXPECT_GT(c.particle_count, 100);
}

}  // namespace
}  // namespace backhoe
