// The trial result codec (bench/trial/trial_result.h): a result with every stage and field set
// round-trips through to_json / from_json field for field; a mutated field changes the encoding;
// a version 1 file (written before the typed model) decodes and gets its verdict computed; bad
// documents are rejected naming the key. The verdict and the failure taxonomy are checked on
// hand-built results.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <nlohmann/json.hpp>

#include "bench/trial/report_volume.h"
#include "bench/trial/trial_execution.h"
#include "bench/trial/trial_result.h"
#include "core/sim/execution.h"

namespace backhoe {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using json = nlohmann::json;

PhaseResult planned_phase(const std::string& name, const std::string& kind, double duration) {
  PhaseResult p;
  p.name = name;
  p.kind = kind;
  p.loaded = kind == "carry";
  p.constraints = {"bucket_angle_band", "min_clearance"};
  p.start_q = Eigen::Vector4d(0.1, -0.2, 0.3, -0.4);
  p.goal.p = Eigen::Vector3d(4.0, 1.5, -0.25);
  p.goal.psi = 0.7;
  p.attempted = true;
  p.status = PlannerStatus::kExactSolution;
  p.seed = 123456789012345ull;
  p.planning_time_s = 0.125;
  p.planning_cpu_s = 0.0625;
  p.collision_checks = 4242;
  p.graph_states = 17;
  p.iterations = 99;
  p.properties = {{"simplified solution length REAL", 2.5}, {"valid segments INTEGER", 12}};
  p.planned = true;
  p.duration_s = duration;
  p.path_length_rad = 1.75;
  p.solution_smoothness = 0.0625;
  p.end_q = Eigen::Vector4d(0.5, 0.25, -0.125, 1.0);
  p.reached.p = Eigen::Vector3d(4.01, 1.49, -0.26);
  p.reached.psi = 0.69;
  p.goal_error_m = 0.017;
  p.goal_psi_error_rad = 0.01;
  p.min_clearance_m = 0.31;
  p.max_joint_rate_ratio = 0.8;
  p.max_band_violation_rad = 0.0;
  return p;
}

TrialResult full_result() {
  TrialResult r;
  r.backhoe_bench_version = "1.2.3";
  r.scene_name = "truck_loading";
  r.scene_file = "/scenes/truck_loading.yaml";
  r.robot_name = "backhoe";
  r.robot_file = "/scenes/robots/backhoe.urdf";
  r.task = "load_truck";
  r.planner = "rrtconnect";
  r.planner_params = {{"range", "0.5"}, {"simplify", "1"}};
  r.collision_backend = "octree";
  r.map_resolution_m = 0.1;
  r.map_source = "perceived";
  r.perception =
      PerceptionResult{0.5, 0.8, 0.9, 0.85, 1234, 3, {"stereo: few points"}, 12, 17.1, {}, {}};
  InLoopMapping loop;
  loop.frame_hz = 2.0;
  loop.frames = 25;
  loop.time_s = 2.5;
  loop.sensor_sim_s = 3.5;
  loop.map_update_s = 0.25;
  loop.arm_cleared_voxels = 140;
  loop.stops = 1;
  loop.replans = 1;
  loop.stop_time_s = 0.75;
  loop.replan_time_s = 0.125;
  loop.phases = {{"dig", 12, 20000, 0.25, 0.5, 0.375}, {"carry", 14, 21000, 0.3, 0.5, 0.4}};
  loop.end = {"", 38, 30000, 0.35, 0.45, 0.5};
  loop.wall_s = 8.0;
  loop.real_time_factor = 2.75;
  r.perception->in_loop = loop;
  r.perception->unknown =
      UnknownSpaceResult{"near-arm", 577466, 830,   2571918, 1970654, 143435, 1249753,
                         10.0,       8.15,   -92.5, 3.25,    1.75,    0.625};
  r.goal_source = "perceived";
  r.perceived_goals =
      PerceivedGoalsResult{{{"pile.top", {7.55, 0.01, 1.18}, {7.5, 0.0, 1.2}, 0.0548},
                            {"truck.rim_center", {0.504, -6.5, 2.506}, {0.5, -6.5, 2.5}, 0.0072}},
                           "",
                           {"semantics: the truck bed floor is not seen (hidden by the walls)"},
                           0.45};
  r.seed = 7;
  r.time_limit_s = 10.0;
  r.solved = true;
  r.path_valid = false;
  r.planning_time_s = 0.25;
  r.planning_cpu_s = 0.1875;
  r.cycle_time_s = 12.5;
  r.phases.push_back(planned_phase("dig", "dig", 4.0));
  PhaseResult carry = planned_phase("carry", "carry", 8.5);
  carry.collision_free = false;
  carry.first_collision_t_s = 1.25;
  carry.first_collision_reason = "bucket_floor / truck_bed";
  carry.max_band_violation_rad = 0.2;
  carry.constraint_violations.push_back({"bucket_angle_band", "rad", 0.2, 0.05, 2.0});
  carry.constraint_violations.push_back({"min_clearance", "m", 0.1, 0.02, 1.0});
  r.phases.push_back(carry);
  r.perturbation = {{"pile dx", -0.125}, {"truck yaw", 0.03}};
  r.perturbation_spec = {{"truck", {{"distribution", "gaussian"}, {"xy_m", 0.15}}}};
  r.trajectory_file = "trajectory.csv";
  TrialExecution e;
  e.spill_fraction = 0.125;
  e.delivered_fraction = 0.75;
  e.fill_factor = 0.9;
  e.cut_volume_m3 = 0.5;
  e.in_bucket_volume_m3 = 0.05;
  e.spilled_volume_m3 = 0.0625;
  e.delivered_volume_m3 = 0.375;
  e.left_volume_m3 = 0.0125;
  e.productivity_m3_h = 108.0;
  e.max_tilt_violation_rad = 0.3;
  e.tilt_violation_integral_rad_s = 0.45;
  e.tracking_rms_rad = 0.01;
  e.tracking_max_rad = 0.04;
  e.tracking_max_joint_rad = Eigen::Vector4d(0.01, 0.02, 0.03, 0.04);
  e.tracking_max_time_s = Eigen::Vector4d(1, 2, 3, 4);
  e.saturation_fraction = Eigen::Vector4d(0, 0.1, 0.2, 0);
  e.peak_torque_ratio = Eigen::Vector4d(0.5, 0.9, 1.0, 0.25);
  e.cycle_time_s = 12.5;
  e.energy_j = 2.5e5;
  e.min_clearance_m = 0.05;
  e.executed_collision = true;
  e.failure = TrialFailure::kEmptyBucket;
  e.contacts.push_back({3.5, "bucket", "truck", Eigen::Vector3d(4, 1, 1.2), 0.01});
  e.particle_count = 400;
  e.soil_start = "dig_pile";
  e.pile_particle_count = 800;
  e.dig_site = "pile";
  e.particle_radius_m = 0.04;
  e.simulated_time_s = 15.0;
  e.steps = 3600;
  e.seed = 7;
  e.time_step_s = 1.0 / 240.0;
  e.solver_iterations = 50;
  e.hydraulics = true;
  e.wall_time_s = 3.25;
  e.cpu_time_s = 1.5;
  e.real_time_factor = 10.0;
  e.cpu_profile_s = {{"physics", 1.0}, {"clearance", 0.25}, {"clearance_queries", 150}};
  r.execution = e;
  r.executed_file = "executed.csv";
  r.particles_file = "particles.csv";
  MovingObstacleResult worker;
  worker.name = "worker";
  worker.category = "worker";
  worker.start_s = 4.25;
  worker.arrival_s = 6.75;
  worker.stop_margin_m = 0.3;
  worker.stops = 2;
  worker.first_stop_t_s = 5.0;
  worker.replans = 2;
  worker.replans_solved = 1;
  worker.executed = true;
  worker.min_distance_m = 0.375;
  worker.min_distance_t_s = 7.5;
  r.moving_obstacles.push_back(worker);
  r.verdict = compute_verdict(r);
  return r;
}

TEST(TrialResultCodec, EveryFieldRoundTrips) {
  const TrialResult a = full_result();
  const json j = to_json(a);
  const TrialResult b = trial_result_from_json(j, "test");
  // Field for field through a second encoding (every field is in the encoding: see the mutation
  // test below), then the ones worth naming.
  EXPECT_EQ(to_json(b).dump(2), j.dump(2));
  EXPECT_EQ(b.format_version, kTrialResultFormatVersion);
  ASSERT_EQ(b.phases.size(), 2u);
  EXPECT_EQ(b.phases[1].first_collision_reason, "bucket_floor / truck_bed");
  EXPECT_EQ(b.phases[0].seed, 123456789012345ull);
  EXPECT_EQ(b.phases[0].end_q, a.phases[0].end_q);
  EXPECT_EQ(b.phases[0].properties, a.phases[0].properties);
  ASSERT_TRUE(b.execution.has_value());
  EXPECT_EQ(b.execution->failure, TrialFailure::kEmptyBucket);
  EXPECT_EQ(b.execution->tilt_violation_integral_rad_s, 0.45);
  EXPECT_EQ(b.execution->delivered_volume_m3, 0.375);
  EXPECT_EQ(b.execution->contacts.at(0).p_W, Eigen::Vector3d(4, 1, 1.2));
  EXPECT_EQ(b.execution->real_time_factor, 10.0);
  EXPECT_EQ(b.execution->cpu_profile_s, a.execution->cpu_profile_s);
  EXPECT_EQ(b.perturbation, a.perturbation);
  ASSERT_TRUE(b.perception.has_value());
  EXPECT_EQ(b.perception->warnings, a.perception->warnings);
  ASSERT_TRUE(b.perception->in_loop.has_value());
  EXPECT_EQ(b.perception->in_loop->phases.size(), 2u);
  EXPECT_EQ(b.perception->in_loop->phases[1].phase, "carry");
  EXPECT_EQ(b.perception->in_loop->end.frames, 38);
  EXPECT_EQ(b.perception->in_loop->replans, 1);
  ASSERT_TRUE(b.perception->unknown.has_value());
  EXPECT_EQ(b.perception->unknown->policy, "near-arm");
  EXPECT_EQ(b.perception->unknown->added_voxels, 577466u);
  EXPECT_EQ(b.perception->unknown->outside_band_voxels, 1249753u);
  EXPECT_EQ(b.perception->unknown->sector_from_deg, -92.5);
  EXPECT_EQ(b.perception->unknown->time_s, 0.625);
  // The default policy (free) writes no block: a free trial's perception is as before.
  TrialResult free_policy = a;
  free_policy.perception->unknown.reset();
  const json jf = to_json(free_policy);
  EXPECT_FALSE(jf.at("perception").contains("unknown"));
  EXPECT_FALSE(trial_result_from_json(jf, "test").perception->unknown.has_value());
  EXPECT_EQ(b.verdict.modes, a.verdict.modes);
  EXPECT_EQ(b.verdict.findings, a.verdict.findings);
  EXPECT_EQ(b.verdict.failure_mode, TrialFailure::kEmptyBucket);
  EXPECT_EQ(b.goal_source, "perceived");
  ASSERT_TRUE(b.perceived_goals.has_value());
  ASSERT_EQ(b.perceived_goals->anchors.size(), 2u);
  EXPECT_EQ(b.perceived_goals->anchors[1].name, "truck.rim_center");
  EXPECT_EQ(b.perceived_goals->anchors[0].perceived_W, Eigen::Vector3d(7.55, 0.01, 1.18));
  EXPECT_EQ(b.perceived_goals->anchors[0].truth_W, Eigen::Vector3d(7.5, 0.0, 1.2));
  EXPECT_EQ(b.perceived_goals->warnings, a.perceived_goals->warnings);
  ASSERT_EQ(b.moving_obstacles.size(), 1u);
  EXPECT_EQ(b.moving_obstacles[0].name, "worker");
  EXPECT_EQ(b.moving_obstacles[0].start_s, 4.25);
  EXPECT_EQ(b.moving_obstacles[0].replans_solved, 1);
  EXPECT_EQ(b.moving_obstacles[0].min_distance_m, 0.375);
  EXPECT_TRUE(std::isnan(b.moving_obstacles[0].first_contact_t_s));  // null: no contact
  EXPECT_EQ(j["moving_obstacles"][0]["outcome"], "avoided");
}

MovingObstacleResult moving_obstacle_round_trip(const MovingObstacleResult& m) {
  TrialResult r;
  r.moving_obstacles.push_back(m);
  return trial_result_from_json(to_json(r), "m").moving_obstacles.at(0);
}

// What a trial records of a moving obstacle: its outcome from the monitor's stops and the
// execution's contacts, and a collision verdict for an arm that touched it, even in a run that
// stopped unsolved (no execution record).
TEST(TrialResultCodec, AMovingObstaclesOutcomeAndATouchIsACollision) {
  MovingObstacleResult m;
  m.name = "worker";
  EXPECT_EQ(m.outcome(), "not_executed");
  m.executed = true;
  EXPECT_EQ(m.outcome(), "clear");
  m.stops = m.replans = 1;
  EXPECT_EQ(m.outcome(), "stopped");
  m.replans_solved = 1;
  EXPECT_EQ(m.outcome(), "avoided");
  m.executed_through = true;
  m.first_contact_t_s = 6.5;
  m.contact_arm_speed_rad_s = 0.25;
  EXPECT_EQ(m.outcome(), "executed_through");
  EXPECT_EQ(moving_obstacle_round_trip(m).contact_arm_speed_rad_s, 0.25);
  TrialResult r;
  r.phases.push_back(planned_phase("carry", "carry", 8.0));
  r.solved = false;
  r.moving_obstacles.push_back(m);
  const Verdict v = compute_verdict(r);
  EXPECT_THAT(v.modes, ElementsAre(TrialFailure::kCollision));
  ASSERT_FALSE(v.findings.empty());
  EXPECT_THAT(v.findings.back(), HasSubstr("moving obstacle worker at t = 6.50 s"));
  // With an execution record its contacts speak for it: no second finding.
  r.execution = TrialExecution{};
  r.execution->executed_collision = true;
  r.execution->failure = TrialFailure::kCollision;
  for (const std::string& f : compute_verdict(r).findings) {
    EXPECT_THAT(f, ::testing::Not(HasSubstr("moving obstacle")));
  }
  // A scene without moving obstacles writes no key.
  EXPECT_FALSE(to_json(TrialResult{}).contains("moving_obstacles"));
}

// Perceived goals that could not be set: the trial failed (no plan) with the reason first.
TEST(TrialResultCodec, GoalsNotPerceivedAreANoPlanFailureWithTheirReason) {
  TrialResult r;
  PhaseResult dig;
  dig.name = "dig";
  dig.kind = "dig";
  dig.message = "goals: not found in the perceived map: pile.top";
  r.phases.push_back(dig);
  r.goal_source = "perceived";
  r.perceived_goals = PerceivedGoalsResult{{}, "not found in the perceived map: pile.top", {}, 0.1};
  r.verdict = compute_verdict(r);
  EXPECT_TRUE(r.verdict.failed());
  EXPECT_EQ(r.verdict.failure_mode, TrialFailure::kNoPlan);
  ASSERT_FALSE(r.verdict.findings.empty());
  EXPECT_EQ(r.verdict.findings.front(), "goals: not found in the perceived map: pile.top");
  const TrialResult b = trial_result_from_json(to_json(r), "t");
  EXPECT_EQ(b.perceived_goals->failure, r.perceived_goals->failure);
  EXPECT_EQ(compute_verdict(b).failure_mode, TrialFailure::kNoPlan);
}

// A version 2 file (no "goals") reads as scene goals; an unknown source is refused by name.
TEST(TrialResultCodec, GoalsDefaultToTheSceneAndAnUnknownSourceIsRefused) {
  json j = to_json(full_result());
  j.erase("goals");
  j["format_version"] = 2;
  const TrialResult b = trial_result_from_json(j, "old.json");
  EXPECT_EQ(b.goal_source, "scene");
  EXPECT_FALSE(b.perceived_goals.has_value());
  j["goals"] = {{"source", "oracle"}};
  EXPECT_THAT([&] { trial_result_from_json(j, "bad.json"); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  ::testing::HasSubstr("bad.json.goals.source: 'oracle'")));
  j["goals"] = {{"source", "perceived"},
                {"anchors", {{{"name", "pile.top"}, {"truth_W", {1, 2}}}}}};
  EXPECT_THAT([&] { trial_result_from_json(j, "bad.json"); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  ::testing::HasSubstr("bad.json.goals.anchors[0].truth_W")));
}

TEST(TrialResultCodec, AMutatedFieldChangesTheEncoding) {
  const std::string base = to_json(full_result()).dump();
  std::vector<std::function<void(TrialResult*)>> mutations = {
      [](TrialResult* r) { r->phases[0].graph_states += 1; },
      [](TrialResult* r) { r->phases[1].constraint_violations[0].violation_integral *= 2; },
      [](TrialResult* r) { r->execution->tilt_violation_integral_rad_s += 1e-9; },
      [](TrialResult* r) { r->execution->left_volume_m3 += 1; },
      [](TrialResult* r) { r->execution->peak_torque_ratio(3) = 0.0; },
      [](TrialResult* r) { r->execution->cpu_profile_s["physics"] += 0.5; },
      [](TrialResult* r) { r->execution->cpu_time_s = 0.0; },
      [](TrialResult* r) { r->perception->robot_leak_voxels = 0; },
      [](TrialResult* r) { r->perception->in_loop->phases[0].recall += 0.125; },
      [](TrialResult* r) { r->perception->in_loop->stops += 1; },
      [](TrialResult* r) { r->perception->in_loop.reset(); },
      [](TrialResult* r) { r->perception->unknown->terrain_voxels += 1; },
      [](TrialResult* r) { r->perception->unknown->policy = "occupied"; },
      [](TrialResult* r) { r->perception->unknown.reset(); },
      [](TrialResult* r) { r->planner_params["range"] = "1"; },
      [](TrialResult* r) { r->perceived_goals->anchors[0].perceived_W.z() += 0.01; },
      [](TrialResult* r) { r->perceived_goals->anchors[1].error_m = 0.5; },
      [](TrialResult* r) { r->verdict.findings.pop_back(); },
      [](TrialResult* r) { r->moving_obstacles[0].min_distance_m = 0.25; },
      [](TrialResult* r) { r->moving_obstacles[0].stops = 0; },
      [](TrialResult* r) { r->moving_obstacles.clear(); },
  };
  for (size_t i = 0; i < mutations.size(); ++i) {
    TrialResult r = full_result();
    mutations[i](&r);
    const std::string mutated = to_json(r).dump();
    EXPECT_NE(mutated, base) << "mutation " << i;
    EXPECT_EQ(to_json(trial_result_from_json(json::parse(mutated), "m")).dump(), mutated)
        << "mutation " << i;
  }
}

TEST(TrialResultCodec, StagesNotReachedKeepTheirDefaults) {
  TrialResult r;
  r.phases.push_back(planned_phase("dig", "dig", 3.0));
  r.phases[0].status = PlannerStatus::kTimeout;
  r.phases[0].planned = false;
  PhaseResult carry;
  carry.name = "carry";
  carry.kind = "carry";
  carry.message = "an earlier phase failed: dig: out of time";
  r.phases.push_back(carry);
  r.verdict = compute_verdict(r);
  const json j = to_json(r);
  EXPECT_EQ(j["phases"][1]["status"], "Not attempted");
  EXPECT_FALSE(j["phases"][0].contains("duration_s"));
  EXPECT_FALSE(j.contains("execution"));
  const TrialResult b = trial_result_from_json(j, "t");
  EXPECT_FALSE(b.phases[1].attempted);
  EXPECT_FALSE(b.phases[0].planned);
  EXPECT_EQ(b.status(), PlannerStatus::kTimeout);
  EXPECT_FALSE(b.execution.has_value());
  EXPECT_EQ(b.verdict.failure_mode, TrialFailure::kTimeout);
  EXPECT_THAT(b.verdict.modes, ElementsAre(TrialFailure::kTimeout));
}

TEST(TrialResultCodec, AVersionOneFileDecodesWithItsVerdictComputed) {
  json j = to_json(full_result());
  j.erase("format_version");
  j.erase("verdict");
  j["execution"].erase("cut_volume_m3");
  j["execution"]["fill_factor"] = nullptr;  // version 1 wrote NaN as null for filled runs
  const TrialResult r = trial_result_from_json(j, "old.json");
  EXPECT_EQ(r.format_version, 1);
  EXPECT_EQ(r.execution->cut_volume_m3, 0.0);
  EXPECT_EQ(r.execution->fill_factor, 0.0);
  EXPECT_TRUE(r.verdict.failed());
  EXPECT_EQ(r.verdict.modes, compute_verdict(r).modes);
}

TEST(TrialResultCodec, BadDocumentsNameTheKey) {
  EXPECT_THAT([] { trial_result_from_json(json::object(), "r.json"); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("r.json: no \"phases\"")));
  json j = to_json(full_result());
  j["phases"][1]["graph_states"] = "many";
  EXPECT_THAT(
      [&] { trial_result_from_json(j, "r.json"); },
      ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("r.json: phases[1].graph_states")));
  j = to_json(full_result());
  j["execution"]["failure_mode"] = "exploded";
  EXPECT_THAT([&] { trial_result_from_json(j, "r.json"); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  AllOf(HasSubstr("r.json.execution.failure_mode"), HasSubstr("'exploded'"),
                        HasSubstr("empty bucket"))));
  j = to_json(full_result());
  j["phases"][0]["status"] = "Solved-ish";
  EXPECT_THAT([&] { trial_result_from_json(j, "r.json"); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("'Solved-ish'")));
  j = to_json(full_result());
  j["format_version"] = kTrialResultFormatVersion + 1;
  EXPECT_THAT([&] { trial_result_from_json(j, "r.json"); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("format_version")));
}

TEST(TrialVerdict, ModesInTaxonomyOrderAndTheDatabaseMode) {
  TrialResult r = full_result();
  Verdict v = compute_verdict(r);
  // Planned collision, planned tilt, spill 12.5 % > 5 %, the harness's empty bucket.
  EXPECT_THAT(v.modes, ElementsAre(TrialFailure::kCollision, TrialFailure::kTilt,
                                   TrialFailure::kSpill, TrialFailure::kEmptyBucket));
  EXPECT_EQ(v.failure_mode, TrialFailure::kEmptyBucket);  // executed: the harness's mode
  // The clearance violation of a colliding phase is not a finding of its own.
  EXPECT_EQ(v.findings.size(), 4u);
  EXPECT_THAT(v.reason(), HasSubstr("carry: planned path collides at t = 5.25 s"));  // 4 + 1.25
  EXPECT_THAT(v.findings[1], HasSubstr("carry: bucket angle up to 11.5 deg"));
  EXPECT_FALSE(compute_verdict(r, 0.2).modes.empty());
  EXPECT_THAT(compute_verdict(r, 0.2).modes,
              ::testing::Not(::testing::Contains(TrialFailure::kSpill)));

  r.execution.reset();
  v = compute_verdict(r);
  EXPECT_EQ(v.failure_mode, TrialFailure::kCollision);  // solved, path invalid, not executed
  r.path_valid = true;
  for (PhaseResult& p : r.phases) {
    p.collision_free = true;
    p.constraint_violations.clear();
  }
  v = compute_verdict(r);
  EXPECT_FALSE(v.failed());
  EXPECT_EQ(v.failure_mode, TrialFailure::kNone);
  EXPECT_EQ(v.reason(), "no failure");
}

TEST(TrialFailureNames, OneTaxonomyWithCoreSimsSpellings) {
  EXPECT_THAT(trial_failure_names(),
              ElementsAre("none", "no plan", "timeout", "collision", "tilt", "spill", "tracking",
                          "empty bucket", "not delivered"));
  EXPECT_EQ(parse_trial_failure("no_plan"), TrialFailure::kNoPlan);
  EXPECT_EQ(parse_trial_failure("empty_bucket"), TrialFailure::kEmptyBucket);
  EXPECT_EQ(parse_trial_failure("tracking"), TrialFailure::kTracking);
  EXPECT_FALSE(parse_trial_failure("exploded").has_value());
  // Every failure mode the Bullet harness reports is one of the taxonomy's.
  for (const FailureMode m : {FailureMode::kNone, FailureMode::kCollision, FailureMode::kTilt,
                              FailureMode::kSpill, FailureMode::kTracking}) {
    EXPECT_TRUE(parse_trial_failure(to_string(m)).has_value()) << to_string(m);
  }
}

// The volumes are read from an execution report that has them, 0 from one that has not (core/sim
// gains the fields in parallel) or when a value is not finite.
struct ReportWithVolumes {
  double cut_volume_m3 = 0.5, in_bucket_volume_m3 = 0.125, spilled_volume_m3 = 0.0625;
  double delivered_volume_m3 = 0.25, left_volume_m3 = std::nan("");
};
struct ReportWithoutVolumes {
  double spill_fraction = 0.1;
};

TEST(ReportVolume, ReadWhenPresentElseZero) {
  const ReportWithVolumes with;
  EXPECT_EQ(report_volume::cut(with), 0.5);
  EXPECT_EQ(report_volume::in_bucket(with), 0.125);
  EXPECT_EQ(report_volume::spilled(with), 0.0625);
  EXPECT_EQ(report_volume::delivered(with), 0.25);
  EXPECT_EQ(report_volume::left(with), 0.0);  // NaN
  const ReportWithoutVolumes without;
  EXPECT_EQ(report_volume::cut(without), 0.0);
  EXPECT_EQ(report_volume::delivered(without), 0.0);
  EXPECT_EQ(report_volume::left(ExecutionReport{}), 0.0);
}

TEST(TrialExecutionScan, AScanBeforeTheTaskCountsInTheCycleAndItsProductivity) {
  TrialExecution e;
  e.cycle_time_s = 30.0;
  e.delivered_volume_m3 = 0.5;
  e.productivity_m3_h = 60.0;
  count_scan_in_cycle(0.0, &e);  // no scan: unchanged
  EXPECT_EQ(e.cycle_time_s, 30.0);
  EXPECT_EQ(e.productivity_m3_h, 60.0);
  count_scan_in_cycle(15.0, &e);
  EXPECT_DOUBLE_EQ(e.cycle_time_s, 45.0);
  EXPECT_DOUBLE_EQ(e.productivity_m3_h, 0.5 / (45.0 / 3600.0));  // 40 m^3/h
}

}  // namespace
}  // namespace backhoe
