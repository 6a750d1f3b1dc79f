// Dig runs of the Bullet execution harness (issue 17): cuttable soil at the dig sites, an empty
// bucket, and what the dig achieves, measured from the heightfield and the particles. Tests that
// would catch a fake: the cut volume is recomputed from the final heightfield and the particles'
// fates from the last particle frame; the scene's own stroke fills the bucket, the same stroke
// 1 m higher cuts nothing and is an empty-bucket failure, a stroke far too deep stalls the arm,
// and the same seed gives the same report.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <iostream>
#include <optional>
#include <utility>

#include "core/control/minimum_jerk_path.h"
#include "core/scene/scene.h"
#include "core/sim/dump_landing.h"
#include "core/sim/execution.h"
#include "core/sim/soil_cutting.h"
#include "tests/support/skip.h"
#include "tests/support/test_worlds.h"

namespace backhoe {
namespace {

using ::testing::HasSubstr;
constexpr double kDeg = M_PI / 180.0;

Scene scene_named(const std::string& name) {
  return load_scene(std::string(BACKHOE_SCENES_DIR) + "/" + name + ".yaml");
}

// A stroke built from the scene's dig phase (its via points and goal, anchored on the dig site):
// the via points after the first lowered by `deeper_m`, all raised by `lift_m`; IK of each
// target and minimum-jerk moves at half the joint rate limits. Returns the trajectory and its
// dig phase.
std::pair<Trajectory, ExecutionPhase> dig_stroke(const Backhoe& robot, const Scene& scene,
                                                 double lift_m, double deeper_m = 0.0) {
  const PhaseSpec& spec = scene.tasks.front().phases.front();
  EXPECT_EQ(spec.kind, PhaseKind::kDig);
  std::vector<AnchoredPose> targets = spec.via;
  for (size_t k = 1; k < targets.size(); ++k) targets[k].offset_W.z() -= deeper_m;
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

SimSettings soil_settings() {
  SimSettings s;
  s.soil.start = SoilStart::kSoil;
  s.record_hz = 2.0;
  s.max_settle_s = 1.0;
  s.landing_time_s = 0.5;
  return s;
}

// The volume removed from the terrain, from the heightfields before and after [m^3].
double removed_volume(const Heightfield& before, const Heightfield& after) {
  EXPECT_EQ(before.heights.size(), after.heights.size());
  double v = 0.0;
  for (size_t k = 0; k < before.heights.size(); ++k) {
    EXPECT_LE(after.heights[k], before.heights[k] + 1e-9) << "node " << k << " was raised";
    v += (before.heights[k] - after.heights[k]) * before.resolution_m * before.resolution_m;
  }
  return v;
}

// Bulk volume per state in the final particle frame (each cut particle carries
// sphere volume / packing).
std::array<double, 4> volume_by_state(const ExecutionResult& r, const SimSettings& s) {
  std::array<double, 4> v{};
  const double v_p =
      4.0 / 3.0 * M_PI * std::pow(s.soil.particle_radius_m, 3) / s.soil.packing_fraction;
  for (uint8_t st : r.particles.back().state) v[st] += v_p;
  return v;
}

TEST(SoilCutting, TheFeeIsRankinePassivePressureForASmoothVerticalWall) {
  // Rankine: F = w (gamma g d^2 K_p / 2 + 2 c d sqrt(K_p)), K_p = (1 + sin phi) / (1 - sin phi).
  SoilStrength soil;
  soil.tool_friction = 0.0;
  const double phi = std::atan(soil.internal_friction);
  const double K_p = (1 + std::sin(phi)) / (1 - std::sin(phi));
  const CuttingResistance r = cutting_resistance(0.8, 1.2, 90.0 * kDeg, soil);
  EXPECT_NEAR(r.n_gamma, 0.5 * K_p, 0.005 * K_p);
  EXPECT_NEAR(r.n_c, 2.0 * std::sqrt(K_p), 0.01 * std::sqrt(K_p));
  EXPECT_NEAR(r.failure_angle_rad, 45.0 * kDeg - 0.5 * phi, 0.5 * kDeg);
  const double rankine = 1.2 * (1700 * 9.81 * 0.64 * 0.5 * K_p + 2 * 5000 * 0.8 * std::sqrt(K_p));
  EXPECT_NEAR(r.force_n, rankine, 0.005 * rankine);
  // Friction on the blade and depth raise the resistance; no depth, no force.
  EXPECT_GT(cutting_resistance(0.8, 1.2, 90.0 * kDeg, SoilStrength{}).force_n, r.force_n);
  EXPECT_GT(cutting_resistance(1.0, 1.2, 60.0 * kDeg, soil).force_n,
            cutting_resistance(0.5, 1.2, 60.0 * kDeg, soil).force_n * 2.0);
  EXPECT_EQ(cutting_resistance(0.0, 1.2, 60.0 * kDeg, soil).force_n, 0.0);
  SoilStrength bad;
  bad.cohesion_pa = -1.0;
  EXPECT_THAT([&] { cutting_resistance(0.5, 1.2, 1.0, bad); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("cohesion_pa = -1")));
}

TEST(SoilStartNames, FilledSoilAndTheFormerName) {
  EXPECT_EQ(soil_start_from_string("filled"), SoilStart::kFilled);
  EXPECT_EQ(soil_start_from_string("soil"), SoilStart::kSoil);
  EXPECT_EQ(soil_start_from_string("dig_pile"), SoilStart::kSoil);
  EXPECT_STREQ(to_string(SoilStart::kSoil), "soil");
  EXPECT_STREQ(to_string(SoilStart::kFilled), "filled");
  EXPECT_THAT([] { soil_start_from_string("full"); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("'full'")));
  EXPECT_STREQ(to_string(FailureMode::kEmptyBucket), "empty bucket");
}

TEST(DigRun, SoilZonesNeedADigSite) {
  const Backhoe robot = testing::shipped_backhoe();
  Scene scene = scene_named("trench_digging");
  SimSettings named = soil_settings();
  named.soil.dig_site = "quarry";
  EXPECT_THAT([&] { SimWorld(robot, scene, named, scene.robot.initial_q); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  AllOf(HasSubstr("'quarry'"), HasSubstr("trench"), HasSubstr("spoil"))));
  scene.terrain.piles.clear();
  scene.terrain.trenches.clear();
  EXPECT_THAT([&] { SimWorld(robot, scene, soil_settings(), scene.robot.initial_q); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("no pile or trench")));
}

TEST(DigRun, TheTrenchStrokeFillsTheBucketAndConservesVolume) {
  const Backhoe robot = testing::shipped_backhoe();
  const Scene scene = scene_named("trench_digging");
  const auto [traj, dig] = dig_stroke(robot, scene, 0.0);
  const SimSettings settings = soil_settings();
  const ExecutionResult r = execute(robot, scene, traj, {dig}, settings, 5);
  const ExecutionReport& a = r.report;
  std::cout << "trench stroke (" << traj.duration() << " s): cut " << a.cut_volume_m3
            << " m^3 into " << a.pile_particle_count << " particles, fill factor " << a.fill_factor
            << ", in bucket " << a.in_bucket_volume_m3 << ", spilled " << a.spilled_volume_m3
            << ", left " << a.left_volume_m3 << " m^3; peak cutting force "
            << a.peak_cutting_force_n << " N, tracking max " << a.tracking_max_rad << " rad"
            << " (stick " << a.tracking_max_joint_rad(2) << "), wall " << r.wall_time_s << " s\n";
  EXPECT_EQ(a.soil_start, "soil");
  EXPECT_EQ(a.dig_site, "trench");
  EXPECT_GE(a.fill_factor, 0.5);
  EXPECT_LT(a.fill_factor, 1.6);  // at most a heaped bucket
  EXPECT_GT(a.peak_cutting_force_n, 1000.0);
  EXPECT_LT(a.tracking_max_rad, 0.1);
  EXPECT_EQ(a.failure, FailureMode::kNone) << to_string(a.failure);
  EXPECT_FALSE(a.executed_collision);
  // The cut, from the heightfields; the balance of where it went, from the particles.
  const double cut = removed_volume(scene.terrain.sample(), r.terrain);
  EXPECT_NEAR(a.cut_volume_m3, cut, 1e-6 * cut);
  const std::array<double, 4> by_state = volume_by_state(r, settings);
  const double accounted =
      a.in_bucket_volume_m3 + a.spilled_volume_m3 + a.delivered_volume_m3 + a.left_volume_m3;
  EXPECT_NEAR(accounted, cut, 0.02 * cut);
  const double particles = by_state[0] + by_state[1] + by_state[2] + by_state[3];
  EXPECT_NEAR(particles, cut, 0.02 * cut);
  EXPECT_NEAR(by_state[static_cast<int>(ParticleState::kInBucket)], a.in_bucket_volume_m3,
              0.02 * cut);
  EXPECT_EQ(a.delivered_volume_m3, 0.0);  // no truck
  // The scooped soil stays in the curled bucket.
  EXPECT_GT(a.in_bucket_volume_m3, 0.9 * a.fill_factor * bucket_struck_volume(robot));

  const ExecutionReport again = execute(robot, scene, traj, {dig}, settings, 5).report;
  EXPECT_EQ(again.cut_volume_m3, a.cut_volume_m3);
  EXPECT_EQ(again.fill_factor, a.fill_factor);
  EXPECT_EQ(again.particle_count, a.particle_count);
  EXPECT_EQ(again.energy_j, a.energy_j);
  EXPECT_EQ(again.steps, a.steps);
}

// The scene's own dig stroke for every shipped robot, on the site as that robot's scene gives
// it: the shipped scene for its own robot, scenes/<robot>/<scene>.yaml (another robot on the
// site) for another; a robot without one is skipped, naming `scene check --robot`.
class DigRobots : public ::testing::TestWithParam<std::string> {
 protected:
  std::optional<Scene> scene_for(const Backhoe& robot, const std::string& name) const {
    const Scene shipped = scene_named(name);
    if (std::filesystem::equivalent(shipped.robot.urdf_path, GetParam())) return shipped;
    const std::string on_site = std::string(BACKHOE_SCENES_DIR) + "/" +
                                testing::file_stem(GetParam()) + "/" + name + ".yaml";
    if (!std::filesystem::exists(on_site)) return std::nullopt;
    Scene s = load_scene(on_site);
    EXPECT_EQ(s.robot.urdf_path, std::filesystem::path(GetParam()).lexically_normal().string())
        << robot.name();
    return s;
  }
};

TEST_P(DigRobots, TheTrenchStrokePlacesParticlesFillsAndBalancesItsVolume) {
  const Backhoe robot = Backhoe::from_urdf_file(GetParam());
  const std::optional<Scene> scene = scene_for(robot, "trench_digging");
  if (!scene) {
    BACKHOE_SKIP() << robot.name()
                   << " has no trench_digging site scene (`backhoe-bench scene check "
                   << "scenes/trench_digging.yaml --robot " << GetParam() << "` says why)";
  }
  const auto [traj, dig] = dig_stroke(robot, *scene, 0.0);
  const SimSettings settings = soil_settings();
  const ExecutionResult r = execute(robot, *scene, traj, {dig}, settings, 5);
  const ExecutionReport& a = r.report;
  std::cout << robot.name() << " trench stroke: cut " << a.cut_volume_m3 << " m^3 into "
            << a.pile_particle_count << " particles, fill factor " << a.fill_factor << " of its "
            << bucket_struck_volume(robot) << " m^3, tracking max " << a.tracking_max_rad
            << " rad, failure " << to_string(a.failure) << "\n";
  EXPECT_GT(a.pile_particle_count, 0);
  EXPECT_GE(a.fill_factor, 0.5);
  EXPECT_LT(a.tracking_max_rad, 0.1);
  EXPECT_EQ(a.failure, FailureMode::kNone) << to_string(a.failure);
  const double cut = removed_volume(scene->terrain.sample(), r.terrain);
  EXPECT_NEAR(a.cut_volume_m3, cut, 1e-6 * cut);
  EXPECT_NEAR(
      a.in_bucket_volume_m3 + a.spilled_volume_m3 + a.delivered_volume_m3 + a.left_volume_m3, cut,
      0.02 * cut);
  const std::array<double, 4> by_state = volume_by_state(r, settings);
  // The particles are the cut less the pending cut, which is less than one particle's volume
  // (on the compact backhoe's 33 particles one is 3 % of the cut).
  const double particles = by_state[0] + by_state[1] + by_state[2] + by_state[3];
  const double one_particle = 4.0 / 3.0 * M_PI * std::pow(settings.soil.particle_radius_m, 3) /
                              settings.soil.packing_fraction;
  EXPECT_LE(particles, cut + 0.02 * cut);
  EXPECT_GE(particles, cut - one_particle - 0.02 * cut);
  // The same stroke 1 m higher cuts nothing: an empty bucket, never `none`.
  const auto [high, high_dig] = dig_stroke(robot, *scene, 1.0);
  const ExecutionReport b = execute(robot, *scene, high, {high_dig}, settings, 5).report;
  EXPECT_EQ(b.cut_volume_m3, 0.0);
  EXPECT_EQ(b.failure, FailureMode::kEmptyBucket);
}

INSTANTIATE_TEST_SUITE_P(ShippedRobots, DigRobots,
                         ::testing::ValuesIn(testing::shipped_robot_files()),
                         [](const ::testing::TestParamInfo<std::string>& p) {
                           return testing::file_stem(p.param);
                         });

TEST(DigRun, AStrokeAboveTheGroundCutsNothingAndIsAnEmptyBucket) {
  const Backhoe robot = testing::shipped_backhoe();
  const Scene scene = scene_named("trench_digging");
  const auto [high, dig] = dig_stroke(robot, scene, 1.0);
  const ExecutionReport b = execute(robot, scene, high, {dig}, soil_settings(), 5).report;
  std::cout << "1 m above: fill factor " << b.fill_factor << ", cut " << b.cut_volume_m3
            << " m^3, failure " << to_string(b.failure) << "\n";
  EXPECT_EQ(b.fill_factor, 0.0);
  EXPECT_EQ(b.cut_volume_m3, 0.0);
  EXPECT_EQ(b.particle_count, 0);
  EXPECT_EQ(b.peak_cutting_force_n, 0.0);
  EXPECT_EQ(b.failure, FailureMode::kEmptyBucket);
}

TEST(DigRun, AFarTooDeepStrokeStallsTheArm) {
  // 0.9 m below the scene's stroke: the FEE's resistance at 1.1..1.2 m of cut (about 150 kN)
  // is far beyond what the stick and bucket drives give at the edge.
  const Backhoe robot = testing::shipped_backhoe();
  const Scene scene = scene_named("trench_digging");
  const auto [deep, dig] = dig_stroke(robot, scene, 0.0, 0.9);
  const auto [normal, normal_dig] = dig_stroke(robot, scene, 0.0);
  const ExecutionReport d = execute(robot, scene, deep, {dig}, soil_settings(), 5).report;
  const ExecutionReport n = execute(robot, scene, normal, {normal_dig}, soil_settings(), 5).report;
  std::cout << "0.9 m deeper: peak cutting force " << d.peak_cutting_force_n
            << " N, tracking max per joint " << d.tracking_max_joint_rad.transpose() << " rad, cut "
            << d.cut_volume_m3 << " m^3, failure " << to_string(d.failure) << "\n";
  EXPECT_GT(d.peak_cutting_force_n, 2.0 * n.peak_cutting_force_n);
  EXPECT_GT(d.tracking_max_rad, 0.1);
  EXPECT_GT(d.tracking_max_joint_rad(2), 0.1);  // the stick
  EXPECT_NE(d.failure, FailureMode::kNone);
}

TEST(DigRun, AReframedRobotCutsAndFillsAsTheShippedOne) {
  // backhoe_reframed.urdf (bucket frame turned, ROS tip frame, boom and stick axes reversed) is the
  // same machine: the scene's stroke, built from task poses, cuts and fills as the shipped robot's.
  const Backhoe shipped = testing::shipped_backhoe();
  const Backhoe reframed =
      Backhoe::from_urdf_file(std::string(BACKHOE_TEST_DATA_DIR) + "/urdf/backhoe_reframed.urdf");
  const Scene scene = scene_named("trench_digging");
  const auto [traj_s, dig_s] = dig_stroke(shipped, scene, 0.0);
  const auto [traj_r, dig_r] = dig_stroke(reframed, scene, 0.0);
  SimSettings settings = soil_settings();
  const ExecutionReport s = execute(shipped, scene, traj_s, {dig_s}, settings, 5).report;
  TaskPose nominal = shipped.task_pose(controller_nominal_pose(shipped, settings.control));
  settings.control.nominal_q = reframed.inverse_kinematics(nominal).q;
  const ExecutionReport r = execute(reframed, scene, traj_r, {dig_r}, settings, 5).report;
  std::cout << "reframed: cut " << r.cut_volume_m3 << " m^3 (shipped " << s.cut_volume_m3
            << "), fill factor " << r.fill_factor << " (shipped " << s.fill_factor << ")\n";
  EXPECT_GE(r.fill_factor, 0.5);
  EXPECT_GT(r.particle_count, 100);
  EXPECT_NEAR(r.cut_volume_m3, s.cut_volume_m3, 0.05 * s.cut_volume_m3);
  EXPECT_NEAR(r.fill_factor, s.fill_factor, 0.1 * s.fill_factor);
  EXPECT_EQ(r.failure, FailureMode::kNone) << to_string(r.failure);
}

TEST(DigRun, ThePileStrokeOnTruckLoadingScoops) {
  const Backhoe robot = testing::shipped_backhoe();
  const Scene scene = scene_named("truck_loading");
  const auto [traj, dig] = dig_stroke(robot, scene, 0.0);
  const ExecutionResult r = execute(robot, scene, traj, {dig}, soil_settings(), 3);
  const ExecutionReport& a = r.report;
  std::cout << "pile stroke: cut " << a.cut_volume_m3 << " m^3, fill factor " << a.fill_factor
            << ", tracking max " << a.tracking_max_rad << " rad, wall " << r.wall_time_s << " s\n";
  EXPECT_EQ(a.dig_site, "pile");
  EXPECT_GT(a.fill_factor, 0.3);
  EXPECT_NEAR(removed_volume(scene.terrain.sample(), r.terrain), a.cut_volume_m3,
              1e-6 * a.cut_volume_m3);
  EXPECT_NEAR(
      a.in_bucket_volume_m3 + a.spilled_volume_m3 + a.delivered_volume_m3 + a.left_volume_m3,
      a.cut_volume_m3, 0.02 * a.cut_volume_m3);
}

// The scene's whole first task (every phase's via points and goal), by IK and minimum-jerk
// moves at 60% of the joint rate limits, one ExecutionPhase per scene phase (no angle bands).
std::pair<Trajectory, std::vector<ExecutionPhase>> task_cycle(const Backhoe& robot,
                                                              const Scene& scene) {
  std::vector<Eigen::Vector4d> waypoints{scene.robot.initial_q};
  std::vector<std::pair<size_t, size_t>> spans;
  std::vector<ExecutionPhase> phases;
  for (const PhaseSpec& spec : scene.tasks.front().phases) {
    std::vector<AnchoredPose> targets = spec.via;
    targets.push_back(spec.goal);
    const size_t first = waypoints.size() - 1;
    for (const AnchoredPose& target : targets) {
      TaskPose pose;
      pose.p = scene.robot.X_WB.inverse() * (scene.anchor_point(target.anchor) + target.offset_W);
      pose.psi = target.psi_rad;
      const IkResult ik = robot.inverse_kinematics(pose, waypoints.back());
      EXPECT_TRUE(ik.ok()) << spec.name << ": " << ik.message;
      waypoints.push_back(ik.q);
    }
    spans.emplace_back(first, waypoints.size() - 1);
    ExecutionPhase p;
    p.name = spec.name;
    p.kind = spec.kind;
    p.loaded = spec.loaded;
    p.bucket_terrain_allowed = spec.kind == PhaseKind::kDig;
    p.deliver_to = delivery_target(scene, spec);
    phases.push_back(p);
  }
  Eigen::Vector4d rate;
  for (int j = 0; j < 4; ++j) rate(j) = 0.6 * robot.limits()[j].velocity_rad_s;
  WaypointMotion motion = minimum_jerk_through(waypoints, rate, 0.5);
  for (size_t i = 0; i < phases.size(); ++i) {
    phases[i].t_start_s = motion.arrival_s[spans[i].first];
    phases[i].t_end_s = motion.arrival_s[spans[i].second];
  }
  return {std::move(motion.trajectory), phases};
}

TEST(DigRun, TheWholeTruckLoadingCycleDeliversWhatItScooped) {
  const Backhoe robot = testing::shipped_backhoe();
  const Scene scene = scene_named("truck_loading");
  const auto [traj, phases] = task_cycle(robot, scene);
  const SimSettings settings = soil_settings();
  const ExecutionResult r = execute(robot, scene, traj, phases, settings, 2);
  const ExecutionReport& a = r.report;
  const double scooped = a.fill_factor * bucket_struck_volume(robot);
  std::cout << "truck_loading cycle (" << traj.duration() << " s): cut " << a.cut_volume_m3
            << " m^3, fill factor " << a.fill_factor << ", delivered " << a.delivered_volume_m3
            << " m^3 (fraction " << a.delivered_fraction << "), spilled " << a.spilled_volume_m3
            << ", in bucket " << a.in_bucket_volume_m3 << ", left " << a.left_volume_m3 << ", wall "
            << r.wall_time_s << " s\n";
  EXPECT_GT(a.fill_factor, 0.3);
  EXPECT_GT(a.delivered_fraction, 0.8);
  // The delivered volume is the delivered fraction of the scoop.
  EXPECT_NEAR(a.delivered_volume_m3, a.delivered_fraction * scooped, 0.02 * scooped);
  const std::array<double, 4> by_state = volume_by_state(r, settings);
  EXPECT_NEAR(by_state[static_cast<int>(ParticleState::kDelivered)], a.delivered_volume_m3,
              0.02 * a.cut_volume_m3);
  const double cut = removed_volume(scene.terrain.sample(), r.terrain);
  EXPECT_NEAR(a.cut_volume_m3, cut, 1e-6 * cut);
  EXPECT_NEAR(
      a.in_bucket_volume_m3 + a.spilled_volume_m3 + a.delivered_volume_m3 + a.left_volume_m3, cut,
      0.02 * cut);
  EXPECT_FALSE(a.executed_collision);
}

// The dump's landing prediction (core/sim/dump_landing.h) on its own: a bucket held level keeps
// its load; opened to the trench dump's psi it empties over the cutting edge, and the soil is
// thrown out of the mouth, towards the machine, landing nearer the swing axis than the rim.
TEST(DumpLanding, ALevelBucketKeepsItsLoadAndAnOpenedOnePoursItOutOfTheMouth) {
  const Backhoe robot = testing::shipped_backhoe();
  const Scene scene = scene_named("trench_digging");
  const Eigen::Vector4d level = scene.robot.initial_q;  // psi 0
  const DumpLanding kept = predict_dump_landing(robot, scene, {level, level});
  EXPECT_TRUE(kept.parcels.empty());
  EXPECT_DOUBLE_EQ(kept.retained_fraction, 1.0);
  EXPECT_NEAR(kept.load_m3, 0.5 * bucket_struck_volume(robot), 1e-9);
  // Open the bucket (bucket joint only) from psi 0 to 120 deg, a degree per sample.
  std::vector<Eigen::Vector4d> path;
  for (int k = 0; k <= 120; ++k) path.push_back(level - Eigen::Vector4d(0, 0, 0, k * kDeg));
  ASSERT_NEAR(robot.task_pose(path.back()).psi, 120.0 * kDeg, 1e-9);
  const DumpLanding poured = predict_dump_landing(robot, scene, path);
  ASSERT_FALSE(poured.parcels.empty());
  EXPECT_LT(poured.retained_fraction, 0.05);
  double total = 0.0, farthest_throw = 0.0;
  for (const DumpParcel& p : poured.parcels) {
    total += p.fraction;
    // Straight below the rim or thrown out of the mouth, towards the cab.
    const double nearer = p.lip_W.head<2>().norm() - p.landing_W.head<2>().norm();
    EXPECT_GE(nearer, -1e-9);
    farthest_throw = std::max(farthest_throw, nearer);
    EXPECT_NEAR(p.landing_W.z(), scene.terrain.height_at(p.landing_W.x(), p.landing_W.y()), 1e-9);
    EXPECT_LT(p.landing_W.z(), p.lip_W.z());
  }
  EXPECT_GT(farthest_throw, 0.5);
  EXPECT_NEAR(total + poured.retained_fraction, 1.0, 1e-9);
  EXPECT_GT(poured.first_pour_psi_rad, 30.0 * kDeg);  // soil stands at its friction angle first
  // Bad input names the value.
  EXPECT_THAT([&] { predict_dump_landing(robot, scene, path, 1.5); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("fill_fraction = 1.500")));
  EXPECT_THAT([&] { dump_target_verdict(scene, "quarry", poured); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("'quarry'")));
}

// The fraction of the trench dump's load the landing prediction puts where the heap keeps it,
// along the joint-linear path from the carry goal to the dump goal (as task_cycle moves).
double predicted_on_heap(const Backhoe& robot, const Scene& scene) {
  const auto ik_of = [&](const AnchoredPose& target) {
    TaskPose pose;
    pose.p = scene.robot.X_WB.inverse() * (scene.anchor_point(target.anchor) + target.offset_W);
    pose.psi = target.psi_rad;
    return Eigen::Vector4d(robot.inverse_kinematics(pose).q);
  };
  const std::vector<PhaseSpec>& phases = scene.tasks.front().phases;
  const Eigen::Vector4d a = ik_of(phases[1].goal), b = ik_of(phases[2].goal);
  std::vector<Eigen::Vector4d> path;
  for (int k = 0; k <= 200; ++k) path.push_back(a + (b - a) * (k / 200.0));
  const DumpLanding landing = predict_dump_landing(robot, scene, path);
  return dump_target_verdict(scene, "spoil", landing).on_target_fraction;
}

// trench_digging as it was laid out before issue 22: a 2 m, 1 m high heap at (1.0, 7.0) under
// the same carry and dump goals (in the world), onto whose steep flank the dump poured.
Scene former_trench_site() {
  Scene scene = scene_named("trench_digging");
  Pile& spoil = scene.terrain.piles.front();
  const Eigen::Vector3d moved(1.0 - spoil.center_xy.x(), 7.0 - spoil.center_xy.y(),
                              1.0 - spoil.height_m);
  spoil.center_xy = Eigen::Vector2d(1.0, 7.0);
  spoil.radius_m = 2.0;
  spoil.height_m = 1.0;
  for (PhaseSpec& phase : scene.tasks.front().phases) {
    if (phase.goal.anchor == "spoil.top") phase.goal.offset_W -= moved;
  }
  return scene;
}

TEST(DigRun, TheFormerTrenchSitesDumpPouredOffItsHeapAsPredicted) {
  // The layout before issue 22: the soil ran off the heap's toe towards the machine and the run
  // failed its task, though nothing spilled on the way; the landing prediction said so too.
  const Backhoe robot = testing::shipped_backhoe();
  const Scene scene = former_trench_site();
  const auto [traj, phases] = task_cycle(robot, scene);
  const SimSettings settings = soil_settings();
  const ExecutionReport a = execute(robot, scene, traj, phases, settings, 2).report;
  const double predicted = predicted_on_heap(robot, scene);
  std::cout << "former trench site: delivered fraction " << a.delivered_fraction
            << ", predicted on the heap " << predicted << "\n";
  EXPECT_LT(predicted, settings.failure.min_delivered_fraction);
  ASSERT_LT(a.delivered_fraction, settings.failure.min_delivered_fraction);
  EXPECT_LE(a.spill_fraction, settings.failure.spill_fraction);
  EXPECT_EQ(a.failure, FailureMode::kNotDelivered);
  EXPECT_STREQ(to_string(a.failure), "not delivered");
}

TEST(DigRun, TheTrenchCycleDeliversWhatLandsOnTheSpoilPileItDumpsOn) {
  // trench_digging's dump goal is anchored on the spoil pile: soil that comes to rest on the
  // pile's footprint is delivered (the task's target), soil elsewhere on the ground is spilled.
  // The heap lies under where the dump's soil lands (scene check's prediction, scenes/README.md),
  // so the cycle delivers; the fraction is measured, not assumed.
  const Backhoe robot = testing::shipped_backhoe();
  const Scene scene = scene_named("trench_digging");
  EXPECT_GE(predicted_on_heap(robot, scene), 0.8);
  const auto [traj, phases] = task_cycle(robot, scene);
  ASSERT_EQ(phases[2].kind, PhaseKind::kDump);
  EXPECT_EQ(phases[2].deliver_to, "spoil");
  EXPECT_EQ(phases[0].deliver_to, "");
  const SimSettings settings = soil_settings();
  const ExecutionResult r = execute(robot, scene, traj, phases, settings, 2);
  const ExecutionReport& a = r.report;
  std::cout << "trench cycle (" << traj.duration() << " s): cut " << a.cut_volume_m3
            << " m^3, fill factor " << a.fill_factor << ", delivered " << a.delivered_volume_m3
            << " m^3 (fraction " << a.delivered_fraction << "), spilled " << a.spilled_volume_m3
            << ", in bucket " << a.in_bucket_volume_m3 << ", left " << a.left_volume_m3 << "\n";
  EXPECT_GT(a.fill_factor, 0.5);
  EXPECT_LT(a.in_bucket_volume_m3, 0.05 * a.cut_volume_m3);  // the dump emptied the bucket
  // Each scored particle at the end is delivered exactly when it lies on the spoil footprint.
  const Pile& spoil = scene.terrain.piles.front();
  ASSERT_EQ(spoil.name, "spoil");
  const ParticleFrame& last = r.particles.back();
  int delivered = 0, spilled = 0;
  for (size_t i = 0; i < last.state.size(); ++i) {
    const auto state = static_cast<ParticleState>(last.state[i]);
    if (state != ParticleState::kDelivered && state != ParticleState::kSpilled) continue;
    const bool on_spoil =
        (last.p_W[i].head<2>().cast<double>() - spoil.center_xy).norm() <= spoil.radius_m;
    EXPECT_EQ(state == ParticleState::kDelivered, on_spoil) << "particle " << i;
    (state == ParticleState::kDelivered ? delivered : spilled)++;
  }
  EXPECT_GT(delivered, 0);
  const double scooped = a.fill_factor * bucket_struck_volume(robot);
  EXPECT_NEAR(a.delivered_volume_m3, a.delivered_fraction * scooped, 0.02 * scooped);
  EXPECT_NEAR(static_cast<double>(delivered) / (delivered + spilled), a.delivered_fraction, 0.02);
  // Enough reached the heap for the task (issue 22; before it 2.5 %, "not delivered").
  EXPECT_GE(a.delivered_fraction, settings.failure.min_delivered_fraction);
  EXPECT_LE(a.spill_fraction, settings.failure.spill_fraction);
  EXPECT_EQ(a.failure, FailureMode::kNone) << to_string(a.failure);
  EXPECT_NEAR(
      a.in_bucket_volume_m3 + a.spilled_volume_m3 + a.delivered_volume_m3 + a.left_volume_m3,
      a.cut_volume_m3, 0.02 * a.cut_volume_m3);
  // A dump target that is neither the truck nor a pile is an error naming it.
  SimWorld world(robot, scene, settings, scene.robot.initial_q);
  EXPECT_THAT([&] { world.set_delivery_target("quarry"); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("'quarry'")));
}

TEST(DigRun, WithoutADigPhaseTheBucketIsFilled) {
  const Backhoe robot = testing::shipped_backhoe();
  const Scene scene = scene_named("truck_loading");
  ExecutionPhase carry;
  carry.name = "carry";
  carry.kind = PhaseKind::kCarry;
  carry.loaded = true;
  carry.t_end_s = 1.0;
  Eigen::MatrixXd Q(2, 4);
  Q << scene.robot.initial_q.transpose(), scene.robot.initial_q.transpose();
  const Trajectory hold = Trajectory::from_positions(Eigen::Vector2d(0.0, 1.0), Q);
  const ExecutionReport c = execute(robot, scene, hold, {carry}, soil_settings(), 9).report;
  EXPECT_EQ(c.soil_start, "filled");
  EXPECT_TRUE(std::isnan(c.fill_factor));
  EXPECT_EQ(c.pile_particle_count, 0);
  EXPECT_EQ(c.cut_volume_m3, 0.0);
  EXPECT_GT(c.particle_count, 100);
  EXPECT_GT(c.in_bucket_volume_m3, 0.35);
  EXPECT_EQ(c.failure, FailureMode::kNone);
}

}  // namespace
}  // namespace backhoe
