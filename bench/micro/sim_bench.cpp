// Simulation speed of the Bullet execution harness (issue 7), against a plain Bullet baseline
// measured in the same run. This benchmark includes Bullet directly for the baseline only (the
// plain world the issue describes); everything else goes through core/sim.
//
//   BM_PlainBulletBaseline   500 spheres of 4 cm in a moving kinematic box, 240 Hz, default
//                            sequential-impulse solver (10 iterations), one thread
//   BM_HarnessSoil/N         the harness world (arm, terrain, truck) with N particles sized to
//                            fill the bucket to the default level, the arm swinging, default
//                            settings
//   BM_TruckLoadingCycle/A   a whole carry -> dump -> return cycle of truck_loading through
//                            execute(), default settings (the ones the physics tests use);
//                            A = 1 with the hydraulic model, A = 2 without clearance queries,
//                            A = 3 a dig run of the whole dig -> carry -> dump -> return cycle
//                            (cuttable soil at the pile, the bucket empty), A = 4 the same
//                            whole cycle filled (the bucket filled at the carry)
//   BM_SoilCycleAgainstBaselines  in one iteration: the plain world above for 5 simulated s,
//                            the whole cycle filled and the whole cycle with soil; counters
//                            soil_real_time_factor (simulated s per CPU s of the soil cycle),
//                            soil_over_filled (CPU time of the soil cycle over the filled one,
//                            issue 17's target <= 3), soil_over_plain (the soil cycle's
//                            real-time factor over the plain world's), fill_factor, cut_m3,
//                            delivered_m3
// Counters: real_time_factor = simulated seconds per CPU second of this (single-threaded)
// process, us_per_particle_step = CPU microseconds per particle per step. CPU time, not wall
// time: on a machine shared with other jobs the wall clock counts their work too.
// Run pinned: taskset -c 1 sim_bench --benchmark_repetitions=3
#include <benchmark/benchmark.h>
#include <btBulletDynamicsCommon.h>

#include <time.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <utility>
#include <vector>

#include "core/control/minimum_jerk_path.h"
#include "core/robot/backhoe.h"
#include "core/scene/scene.h"
#include "core/sim/execution.h"
#include "planners/task_sequencer.h"

namespace {

using namespace backhoe;

double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// The plain particle world: `seconds` of simulated time after 1 s of settling; returns the CPU
// seconds of the timed part.
double plain_world_cpu_s(double seconds) {
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher(&config);
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  btDiscreteDynamicsWorld world(&dispatcher, &broadphase, &solver, &config);
  world.setGravity(btVector3(0, 0, -9.81f));
  // A 1.2 x 1.2 x 0.8 m open box of 5 cm plates, kinematic, moved by hand every step.
  btCompoundShape box;
  btBoxShape floor(btVector3(0.6f, 0.6f, 0.025f)), wall_x(btVector3(0.025f, 0.6f, 0.4f)),
      wall_y(btVector3(0.6f, 0.025f, 0.4f));
  box.addChildShape(btTransform(btQuaternion::getIdentity(), btVector3(0, 0, 0)), &floor);
  box.addChildShape(btTransform(btQuaternion::getIdentity(), btVector3(0.6f, 0, 0.4f)), &wall_x);
  box.addChildShape(btTransform(btQuaternion::getIdentity(), btVector3(-0.6f, 0, 0.4f)), &wall_x);
  box.addChildShape(btTransform(btQuaternion::getIdentity(), btVector3(0, 0.6f, 0.4f)), &wall_y);
  box.addChildShape(btTransform(btQuaternion::getIdentity(), btVector3(0, -0.6f, 0.4f)), &wall_y);
  btRigidBody container(btRigidBody::btRigidBodyConstructionInfo(0, nullptr, &box));
  container.setCollisionFlags(container.getCollisionFlags() |
                              btCollisionObject::CF_KINEMATIC_OBJECT);
  container.setActivationState(DISABLE_DEACTIVATION);
  world.addRigidBody(&container);
  btSphereShape sphere(0.04f);
  btVector3 inertia;
  sphere.calculateLocalInertia(0.1f, inertia);
  std::vector<std::unique_ptr<btRigidBody>> spheres;
  for (int i = 0; i < 500; ++i) {
    btRigidBody::btRigidBodyConstructionInfo info(0.1f, nullptr, &sphere, inertia);
    info.m_startWorldTransform.setIdentity();
    info.m_startWorldTransform.setOrigin(btVector3(
        -0.5f + 0.1f * (i % 10), -0.5f + 0.1f * ((i / 10) % 10), 0.1f + 0.1f * (i / 100)));
    spheres.push_back(std::make_unique<btRigidBody>(info));
    world.addRigidBody(spheres.back().get());
  }
  const btScalar dt = 1.0f / 240.0f;
  double t = 0.0;
  const auto step = [&] {
    t += dt;
    // Swings the box 0.3 m to and fro at 0.5 Hz.
    btTransform X = btTransform::getIdentity();
    X.setOrigin(btVector3(static_cast<btScalar>(0.3 * std::sin(M_PI * t)), 0, 0));
    container.getMotionState() ? container.getMotionState()->setWorldTransform(X)
                               : container.setWorldTransform(X);
    world.stepSimulation(dt, 0);
  };
  for (int k = 0; k < 240; ++k) step();  // settle, not timed
  const double t0 = cpu_seconds();
  for (int k = 0; k < static_cast<int>(std::lround(seconds * 240)); ++k) step();
  return cpu_seconds() - t0;
}

void BM_PlainBulletBaseline(benchmark::State& state) {
  // Counters from the CPU time of the stepping alone (each iteration builds and settles a world).
  double cpu = 0.0;
  int64_t steps = 0;
  for (auto _ : state) {
    cpu += plain_world_cpu_s(1.0);
    steps += 240;
  }
  const double simulated = steps / 240.0;
  state.counters["simulated_s"] = simulated;
  state.counters["real_time_factor"] = simulated / cpu;
  state.counters["us_per_particle_step"] = 1e6 * cpu / (static_cast<double>(steps) * 500);
}
BENCHMARK(BM_PlainBulletBaseline)->Unit(benchmark::kMillisecond);

const Backhoe& robot() {
  static const Backhoe r =
      Backhoe::from_urdf_file(std::string(BACKHOE_SCENES_DIR) + "/robots/backhoe.urdf");
  return r;
}
const Scene& scene() {
  static const Scene s = load_scene(std::string(BACKHOE_SCENES_DIR) + "/truck_loading.yaml");
  return s;
}

void BM_HarnessSoil(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  SimSettings settings;
  if (n > 0) {
    // The radius that makes n spheres the default fill at the default packing.
    const double v = settings.soil.packing_fraction * settings.soil.fill_level *
                     bucket_struck_volume(robot()) / n;
    settings.soil.particle_radius_m = std::cbrt(v * 3.0 / (4.0 * M_PI));
  }
  const Eigen::Vector4d q0(0.0, 0.5236, 1.5708, 0.5236);
  SimWorld world(robot(), scene(), settings, q0);
  if (n > 0) world.fill_bucket(1, n);
  JointController pid(robot(), scene().robot.X_WB, settings, world.effort_limits(), 700.0);
  const double dt = settings.time_step_s;
  double t = 0.0;
  const auto step = [&] {
    t += dt;
    Eigen::Vector4d q_ref = q0, qd_ref = Eigen::Vector4d::Zero(), qdd_ref = Eigen::Vector4d::Zero();
    q_ref(0) = 0.5 * std::sin(0.5 * t);  // swing +-0.5 rad, peak 0.25 rad/s
    qd_ref(0) = 0.25 * std::cos(0.5 * t);
    qdd_ref(0) = -0.125 * std::sin(0.5 * t);
    world.step(pid.update(q_ref, qd_ref, world.q(), world.qd(), dt, qdd_ref));
  };
  for (int k = 0; k < static_cast<int>(1.0 / dt); ++k) step();  // settle, not timed
  int64_t steps = 0;
  const int per_iteration = static_cast<int>(std::lround(1.0 / dt));
  for (auto _ : state) {
    for (int k = 0; k < per_iteration; ++k) step();
    steps += per_iteration;
  }
  const double simulated = steps * dt;
  state.counters["particles"] = world.particle_count();
  state.counters["real_time_factor"] = benchmark::Counter(simulated, benchmark::Counter::kIsRate);
  if (n > 0) {
    state.counters["us_per_particle_step"] =
        benchmark::Counter(1e-6 * steps * world.particle_count(),
                           benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  }
}
BENCHMARK(BM_HarnessSoil)->Arg(0)->Arg(250)->Arg(500)->Arg(1000)->Unit(benchmark::kMillisecond);

// The carry -> dump -> return cycle of truck_loading: IK of each phase's via points and goal,
// minimum-jerk segments at 60% of the joint rate limits, phases with the scene's bands.
struct Cycle {
  Trajectory trajectory;
  std::vector<ExecutionPhase> phases;
};

Cycle truck_loading_cycle(bool with_dig = false) {
  const TaskSequencer sequencer(scene(), robot(), "truck_loading");
  Cycle cycle;
  std::vector<Eigen::Vector4d> waypoints;
  std::vector<std::pair<size_t, size_t>> phase_waypoints;  // first and last way-point of a phase
  for (const PhasePlan& phase : sequencer.phases()) {
    std::vector<TaskPose> targets = phase.via_B;
    targets.push_back(phase.goal_B);
    if (phase.spec.kind == PhaseKind::kDig && with_dig) {
      waypoints.push_back(scene().robot.initial_q);
    } else if (phase.spec.kind == PhaseKind::kDig) {
      // The cycle starts where the dig ends: curled and loaded.
      waypoints.push_back(robot().inverse_kinematics(phase.goal_B, scene().robot.initial_q).q);
      continue;
    }
    if (waypoints.empty()) continue;
    ExecutionPhase p;
    p.name = phase.spec.name;
    p.kind = phase.spec.kind;
    p.loaded = phase.spec.loaded;
    p.bucket_terrain_allowed = phase.spec.kind == PhaseKind::kDig;
    if (phase.constraints.bucket_angle) {
      p.band_psi_ref_tol_rad = std::make_pair(phase.constraints.bucket_angle->psi_ref_rad,
                                              phase.constraints.bucket_angle->tolerance_rad);
    }
    const size_t first = waypoints.size() - 1;
    for (const TaskPose& target : targets) {
      waypoints.push_back(robot().inverse_kinematics(target, waypoints.back()).q);
    }
    phase_waypoints.emplace_back(first, waypoints.size() - 1);
    cycle.phases.push_back(p);
  }
  Eigen::Vector4d rate;
  for (int j = 0; j < 4; ++j) rate(j) = 0.6 * robot().limits()[j].velocity_rad_s;
  WaypointMotion motion = minimum_jerk_through(waypoints, rate, 0.5);
  for (size_t i = 0; i < cycle.phases.size(); ++i) {
    cycle.phases[i].t_start_s = motion.arrival_s[phase_waypoints[i].first];
    cycle.phases[i].t_end_s = motion.arrival_s[phase_waypoints[i].second];
  }
  cycle.trajectory = std::move(motion.trajectory);
  return cycle;
}

void BM_TruckLoadingCycle(benchmark::State& state) {
  const Cycle cycle = truck_loading_cycle(state.range(0) >= 3);
  SimSettings settings;
  if (state.range(0) == 3) settings.soil.start = SoilStart::kSoil;
  settings.hydraulics.enabled = state.range(0) == 1;
  if (state.range(0) == 2) settings.clearance_period_s = 1e9;  // cost of the clearance queries
  double simulated = 0.0;
  ExecutionReport last;
  for (auto _ : state) {
    const ExecutionResult r =
        execute(robot(), scene(), cycle.trajectory, cycle.phases, settings, 1);
    simulated += r.report.simulated_time_s;
    last = r.report;
  }
  state.counters["cycle_s"] = cycle.trajectory.duration();
  state.counters["particles"] = last.particle_count;
  state.counters["pile_particles"] = last.pile_particle_count;
  if (std::isfinite(last.fill_factor)) state.counters["fill_factor"] = last.fill_factor;
  state.counters["cut_m3"] = last.cut_volume_m3;
  state.counters["delivered_m3"] = last.delivered_volume_m3;
  state.counters["spill"] = last.spill_fraction;
  state.counters["delivered"] = last.delivered_fraction;
  state.counters["tracking_max_rad"] = last.tracking_max_rad;
  state.counters["contacts"] = static_cast<double>(last.contacts.size());
  state.counters["real_time_factor"] = benchmark::Counter(simulated, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_TruckLoadingCycle)
    ->Arg(0)
    ->Arg(1)
    ->Arg(2)
    ->Arg(3)
    ->Arg(4)
    ->Unit(benchmark::kSecond)
    ->Iterations(1);

void BM_SoilCycleAgainstBaselines(benchmark::State& state) {
  const Cycle cycle = truck_loading_cycle(true);
  SimSettings filled;
  SimSettings soil;
  soil.soil.start = SoilStart::kSoil;
  double rtf_plain = 0, rtf_filled = 0, rtf_soil = 0, ratio = 0;
  ExecutionReport last;
  for (auto _ : state) {
    const double plain_s = 5.0;
    const double plain_cpu = plain_world_cpu_s(plain_s);
    double t0 = cpu_seconds();
    const ExecutionReport f =
        execute(robot(), scene(), cycle.trajectory, cycle.phases, filled, 1).report;
    const double filled_cpu = cpu_seconds() - t0;
    t0 = cpu_seconds();
    last = execute(robot(), scene(), cycle.trajectory, cycle.phases, soil, 1).report;
    const double soil_cpu = cpu_seconds() - t0;
    rtf_plain = plain_s / plain_cpu;
    rtf_filled = f.simulated_time_s / filled_cpu;
    rtf_soil = last.simulated_time_s / soil_cpu;
    ratio = soil_cpu / filled_cpu;
  }
  state.counters["plain_real_time_factor"] = rtf_plain;
  state.counters["filled_real_time_factor"] = rtf_filled;
  state.counters["soil_real_time_factor"] = rtf_soil;
  state.counters["soil_over_filled"] = ratio;
  state.counters["soil_over_plain"] = rtf_soil / rtf_plain;
  state.counters["cycle_s"] = cycle.trajectory.duration();
  state.counters["fill_factor"] = last.fill_factor;
  state.counters["cut_m3"] = last.cut_volume_m3;
  state.counters["delivered_m3"] = last.delivered_volume_m3;
  state.counters["spilled_m3"] = last.spilled_volume_m3;
  state.counters["particles"] = last.pile_particle_count;
  state.counters["tracking_max_rad"] = last.tracking_max_rad;
}
BENCHMARK(BM_SoilCycleAgainstBaselines)->Unit(benchmark::kSecond)->Iterations(1);

// A setting against the defaults, both in one iteration on the whole dig -> carry -> dump ->
// return cycle with soil (and, A >= 10, the same cycle filled). A % 10: 1 solver iterations 4,
// 2 solver iterations 3, 3 without the clearance samples' lower-bound skip, 4 solver iterations
// 5. Counters: cpu_ratio (the setting's execution CPU over the defaults'), the execution stages
// of both (ExecutionProfile), and each scored metric's change (setting - default).
void BM_SettingAgainstDefault(benchmark::State& state) {
  const int variant = static_cast<int>(state.range(0)) % 10;
  const bool filled = state.range(0) >= 10;
  const Cycle cycle = truck_loading_cycle(!filled);
  SimSettings base;
  if (!filled) base.soil.start = SoilStart::kSoil;
  SimSettings other = base;
  if (variant == 1) other.solver_iterations = 4;
  if (variant == 2) other.solver_iterations = 3;
  if (variant == 3) other.skip_bounded_clearance = false;
  if (variant == 4) other.solver_iterations = 5;
  ExecutionResult a, b;
  for (auto _ : state) {
    a = execute(robot(), scene(), cycle.trajectory, cycle.phases, base, 1);
    b = execute(robot(), scene(), cycle.trajectory, cycle.phases, other, 1);
  }
  const ExecutionReport &ra = a.report, &rb = b.report;
  state.counters["cpu_default_s"] = a.profile.execution_s();
  state.counters["cpu_setting_s"] = b.profile.execution_s();
  state.counters["cpu_ratio"] = b.profile.execution_s() / a.profile.execution_s();
  state.counters["physics_default_s"] = a.profile.physics_s;
  state.counters["physics_setting_s"] = b.profile.physics_s;
  state.counters["clearance_default_s"] = a.profile.clearance_s;
  state.counters["clearance_setting_s"] = b.profile.clearance_s;
  state.counters["control_s"] = a.profile.control_s;
  state.counters["soil_s"] = a.profile.soil_s;
  state.counters["particles_s"] = a.profile.particles_s;
  state.counters["contacts_s"] = a.profile.contacts_s;
  state.counters["setup_s"] = a.profile.setup_s;
  state.counters["clearance_queries"] = a.profile.clearance_queries;
  state.counters["clearance_skipped"] = a.profile.clearance_skipped;
  state.counters["real_time_factor"] = ra.simulated_time_s / a.profile.execution_s();
  const auto nan_as_zero = [](double v) { return std::isfinite(v) ? v : 0.0; };
  state.counters["d_fill_factor"] = nan_as_zero(rb.fill_factor) - nan_as_zero(ra.fill_factor);
  state.counters["d_delivered"] = rb.delivered_fraction - ra.delivered_fraction;
  state.counters["d_spill"] = rb.spill_fraction - ra.spill_fraction;
  state.counters["d_tracking_max_rad"] = rb.tracking_max_rad - ra.tracking_max_rad;
  state.counters["d_max_tilt_rad"] = rb.max_tilt_violation_rad - ra.max_tilt_violation_rad;
  state.counters["d_min_clearance_m"] = rb.min_clearance_m - ra.min_clearance_m;
  state.counters["d_cycle_s"] = rb.cycle_time_s - ra.cycle_time_s;
  state.counters["d_energy_rel"] = rb.energy_j / ra.energy_j - 1.0;
  state.counters["d_contacts"] =
      static_cast<double>(rb.contacts.size()) - static_cast<double>(ra.contacts.size());
  state.counters["same_failure"] = ra.failure == rb.failure ? 1.0 : 0.0;
}
BENCHMARK(BM_SettingAgainstDefault)
    ->Arg(1)
    ->Arg(2)
    ->Arg(3)
    ->Arg(4)
    ->Arg(11)
    ->Arg(12)
    ->Arg(13)
    ->Unit(benchmark::kSecond)
    ->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
