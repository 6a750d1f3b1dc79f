// The execution loop: references from the trajectory, one PID per joint, the physics step, and
// the measurements of the ExecutionReport. Bullet stays inside SimWorld (sim_world.cpp).
#include <time.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <optional>
#include <stdexcept>

#include "core/collision/clearance_bound.h"
#include "core/collision/fcl_scene_world.h"
#include "core/scene/scene_mesh.h"
#include "core/sim/execution.h"

namespace backhoe {
namespace {

// The phase active at trajectory time t (the last one starting at or before t).
const ExecutionPhase* phase_at(const std::vector<ExecutionPhase>& phases, double t) {
  const ExecutionPhase* active = phases.empty() ? nullptr : &phases.front();
  for (const ExecutionPhase& p : phases) {
    if (p.t_start_s <= t + 1e-9) active = &p;
  }
  return active;
}

double band_violation(const ExecutionPhase& phase, double psi) {
  if (!phase.loaded || !phase.band_psi_ref_tol_rad) return 0.0;
  const auto [ref, tol] = *phase.band_psi_ref_tol_rad;
  return std::max(0.0, std::abs(wrap_angle(psi - ref)) - tol);
}

// Adds the thread CPU time of its scope to *total_s.
class CpuScope {
 public:
  explicit CpuScope(double* total_s) : total_s_(total_s), t0_(thread_cpu_seconds()) {}
  ~CpuScope() { *total_s_ += thread_cpu_seconds() - t0_; }
  CpuScope(const CpuScope&) = delete;
  CpuScope& operator=(const CpuScope&) = delete;

 private:
  double* total_s_;
  double t0_;
};

}  // namespace

double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

JointController::JointController(const Backhoe& robot, const Eigen::Isometry3d& X_WB,
                                 const SimSettings& settings, const Eigen::Vector4d& effort,
                                 double payload_kg)
    : robot_(robot),
      X_WB_(X_WB),
      settings_(settings),
      effort_(effort),
      gains_(pid_gains(robot, settings.control, payload_kg)),
      damping_(joint_damping(robot)) {}

Eigen::Vector4d JointController::update(const Eigen::Vector4d& q_ref, const Eigen::Vector4d& qd_ref,
                                        const Eigen::Vector4d& q, const Eigen::Vector4d& qd,
                                        double dt, const Eigen::Vector4d& qdd_ref) {
  Eigen::Vector4d tau_ff = Eigen::Vector4d::Zero();
  if (settings_.control.gravity_feedforward) tau_ff = gravity_torques(robot_, X_WB_, q);
  if (settings_.control.inertial_feedforward) {
    // Computed torque on the reference: the torque that makes the model follow qdd_ref.
    tau_ff += mass_matrix(robot_, q_ref) * qdd_ref + coriolis_torques(robot_, q_ref, qd_ref);
  }
  // The PID's torque; with the implicit derivative, on the predicted end-of-step velocity.
  Eigen::Matrix4d implicit = Eigen::Matrix4d::Identity();
  Eigen::Vector4d implicit_bias = Eigen::Vector4d::Zero();
  if (settings_.control.implicit_derivative) {
    Eigen::Vector4d kd;
    for (int j = 0; j < kNumJoints; ++j) kd(j) = gains_[j].kd;
    const Eigen::Matrix4d M = mass_matrix(robot_, q);
    const Eigen::Matrix4d Kd_dt = (dt * kd).asDiagonal();
    implicit = M * (M + Kd_dt).inverse();
    implicit_bias = Kd_dt * M.ldlt().solve(damping_.cwiseProduct(qd));
  }
  const auto pid = [&]() {
    Eigen::Vector4d u;
    for (int j = 0; j < kNumJoints; ++j) {
      const PidGains& g = gains_[j];
      u(j) = g.kp * (q_ref(j) - q(j)) + g.ki * integral_(j) + g.kd * (qd_ref(j) - qd(j));
    }
    return Eigen::Vector4d(implicit * (u + implicit_bias));
  };
  // Integrator clamping: no integration while the output saturates in the error's direction.
  const Eigen::Vector4d unsat = tau_ff + pid();
  for (int j = 0; j < kNumJoints; ++j) {
    const double e = q_ref(j) - q(j);
    const bool saturated = std::abs(unsat(j)) >= effort_(j) && unsat(j) * e > 0;
    if (!saturated) integral_(j) += e * dt;
  }
  const Eigen::Vector4d asked = tau_ff + pid();
  Eigen::Vector4d tau;
  for (int j = 0; j < kNumJoints; ++j) {
    demand_ratio_(j) = std::abs(asked(j)) / effort_(j);
    tau(j) = std::clamp(asked(j), -effort_(j), effort_(j));
  }
  if (!settings_.hydraulics.enabled) return tau;
  // Valve and oil lag, then the pump's flow limit on the joint rate.
  const HydraulicSettings& h = settings_.hydraulics;
  const double alpha = std::min(1.0, dt / std::max(h.lag_s, 1e-6));
  actuator_ += alpha * (tau - actuator_);
  Eigen::Vector4d out = actuator_;
  for (int j = 0; j < kNumJoints; ++j) {
    const double v_max = h.flow_rate_fraction * robot_.limits()[j].velocity_rad_s;
    if (out(j) * qd(j) > 0) {
      out(j) *= std::clamp((v_max - std::abs(qd(j))) / (0.1 * v_max), 0.0, 1.0);
    }
  }
  return out;
}

namespace {

/// One execute() call: the world, the controller and what is measured, step by step. Each
/// member function is one stage of the run (see execute's doc comment).
class ExecutionRun {
 public:
  ExecutionRun(const Backhoe& robot, const Scene& scene, const Trajectory& trajectory,
               const std::vector<ExecutionPhase>& phases_in, const SimSettings& settings,
               uint64_t seed, std::chrono::steady_clock::time_point wall_start, double cpu_start_s,
               ExecutionLoop* loop, const CollisionWorld* clearance_world,
               const CollisionWorld* clearance_lower_bound)
      : wall_start_(wall_start),
        cpu_start_s_(cpu_start_s),
        loop_(loop),
        robot_(robot),
        settings_(settings),
        seed_(seed),
        dt_(settings.time_step_s),
        ref_(validate_trajectory(robot, trajectory, "trajectory")),
        phases_(phases_or_carry(phases_in, ref_)),
        q_ref_(start_reference(ref_)),
        dig_phase_(first_dig_phase(phases_, settings)),
        world_(robot, scene, world_settings(settings, dig_phase_), q_ref_, seed),
        struck_m3_(world_.cavity().struck_volume_m3),
        own_exact_(clearance_world ? nullptr : own_clearance_world(robot, scene)),
        exact_(clearance_world ? checked_clearance_world(*clearance_world, robot, scene)
                               : *own_exact_),
        clearance_{BoundedClearance(exact_, allowance(false)),
                   BoundedClearance(exact_, allowance(true))},
        lower_bound_(clearance_lower_bound
                         ? &checked_clearance_world(*clearance_lower_bound, robot, scene)
                         : nullptr),
        controller_(robot, scene.robot.X_WB, settings, world_.effort_limits(),
                    settings.soil.bulk_density_kg_m3 * settings.soil.fill_level * struck_m3_) {
    bool target_set = false;
    for (const ExecutionPhase& p : phases_) {
      if (p.loaded && !first_loaded_ && !dig_phase_) first_loaded_ = &p;
      if (p.kind == PhaseKind::kDump) {
        if (!target_set) world_.set_delivery_target(p.deliver_to);  // the first dump's
        target_set = true;
        first_dump_ = first_dump_ ? first_dump_ : &p;
      }
    }
    for (const Obstacle& o : scene.obstacles) {
      if (o.moves()) report_.moving_obstacles.push_back({o.name, o.motion->start_s});
    }
    update_dump_start();
    next_record_t_ = ref_.start_time();
    next_clearance_t_ = ref_.start_time();
    next_frame_t_ = ref_.start_time();
    profile_.setup_s = thread_cpu_seconds() - cpu_start_s_;
  }

  ExecutionResult run() {
    if (dig_phase_) start_dig_run();
    follow_trajectory();
    // Released soil lands before it is classified; the arm holds its pose meanwhile (no cutting).
    world_.set_soil_cutting(false);
    if (filled_) {
      land_released_soil();
      score_particles();
      score_volumes();
    }
    finish_report();
    result_.executed = executed_trajectory();
    result_.wall_time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start_).count();
    profile_.physics_s -= world_.soil_cpu_s();  // timed inside the step
    profile_.soil_s = world_.soil_cpu_s();
    profile_.total_s = thread_cpu_seconds() - cpu_start_s_;
    result_.profile = profile_;
    return std::move(result_);
  }

 private:
  /// Without phases the whole trajectory is one loaded carry.
  static std::vector<ExecutionPhase> phases_or_carry(const std::vector<ExecutionPhase>& phases,
                                                     const Trajectory& ref) {
    if (!phases.empty()) return phases;
    ExecutionPhase carry;
    carry.name = "carry";
    carry.kind = PhaseKind::kCarry;
    carry.loaded = true;
    carry.t_start_s = ref.start_time();
    carry.t_end_s = ref.end_time();
    return {carry};
  }
  static Eigen::Vector4d start_reference(const Trajectory& ref) {
    Eigen::VectorXd y, yd, ydd;
    ref.evaluate(ref.start_time(), &y, &yd, &ydd);
    return y;
  }
  /// A dig run: cuttable soil at the dig sites, the bucket empty until the first dig phase
  /// scoops. Without a dig phase a soil run is a filled run.
  static const ExecutionPhase* first_dig_phase(const std::vector<ExecutionPhase>& phases,
                                               const SimSettings& settings) {
    if (settings.soil.start != SoilStart::kSoil) return nullptr;
    for (const ExecutionPhase& p : phases) {
      if (p.kind == PhaseKind::kDig) return &p;
    }
    return nullptr;
  }
  /// The static scene's exact world (moving obstacles: world_, SimWorld::arm_distance_to).
  static std::unique_ptr<FclSceneWorld> own_clearance_world(const Backhoe& robot,
                                                            const Scene& scene) {
    return std::make_unique<FclSceneWorld>(robot, scene.robot.X_WB, static_scene_meshes(scene));
  }
  static const CollisionWorld& checked_clearance_world(const CollisionWorld& world,
                                                       const Backhoe& robot, const Scene& scene) {
    if (&world.robot() != &robot || world.X_WB().matrix() != scene.robot.X_WB.matrix()) {
      throw std::invalid_argument("execute: the clearance world '" + world.name() +
                                  "' is of another robot or base pose than the execution's");
    }
    return world;
  }
  static ContactAllowance allowance(bool bucket_terrain) {
    ContactAllowance allow;
    allow.bucket_terrain = bucket_terrain;
    return allow;
  }
  static SimSettings world_settings(const SimSettings& settings, const ExecutionPhase* dig) {
    SimSettings s = settings;
    if (!dig) s.soil.start = SoilStart::kFilled;
    return s;
  }

  void update_dump_start() {
    dump_start_ = std::numeric_limits<double>::infinity();
    for (const ExecutionPhase& p : phases_) {
      if (p.kind == PhaseKind::kDump) dump_start_ = std::min(dump_start_, p.t_start_s);
    }
  }

  /// The loop's next segment appended to the reference, its phase timed from it; false when the
  /// reference is complete.
  bool extend_reference(double t) {
    std::optional<ExecutionLoop::Segment> next;
    {
      const CpuScope timed(&profile_.loop_s);
      next = loop_->next_segment(t, world_.q(), world_.qd());
    }
    if (!next || next->path.empty()) return false;
    if (next->phase >= phases_.size()) {  // a broken caller: no such phase
      std::fprintf(stderr, "execute: the loop's segment names phase %zu of %zu\n", next->phase,
                   phases_.size());
      std::abort();
    }
    ExecutionPhase& phase = phases_[next->phase];
    const Trajectory segment =
        validate_trajectory(robot_, next->path, "segment of phase " + phase.name);
    const double t_start = ref_.end_time();
    ref_.append(segment);
    phase.t_start_s = t_start;
    phase.t_end_s = ref_.end_time();
    update_dump_start();
    return true;
  }

  /// The reference after t replaced by the loop's segment, which ends its phase.
  void replace_reference(double t, ExecutionLoop::Segment replanned) {
    if (replanned.phase >= phases_.size()) {  // a broken caller: no such phase
      std::fprintf(stderr, "execute: the loop's replanned segment names phase %zu of %zu\n",
                   replanned.phase, phases_.size());
      std::abort();
    }
    ExecutionPhase& phase = phases_[replanned.phase];
    const Trajectory segment =
        validate_trajectory(robot_, replanned.path, "replanned segment of phase " + phase.name);
    ref_ = ref_.until(t);
    ref_.append(segment);
    phase.t_end_s = ref_.end_time();
    update_dump_start();
  }

  void evaluate(double t, Eigen::Vector4d* q, Eigen::Vector4d* qd,
                Eigen::Vector4d* qdd = nullptr) const {
    Eigen::VectorXd y, yd, ydd;
    ref_.evaluate(t, &y, &yd, &ydd);
    *q = y;
    const bool after = t >= ref_.end_time();
    *qd = after ? Eigen::Vector4d::Zero() : Eigen::Vector4d(yd);
    if (qdd) *qdd = after ? Eigen::Vector4d::Zero() : Eigen::Vector4d(ydd);
  }

  void step_arm(const Eigen::Vector4d& qr, const Eigen::Vector4d& qdr, const Eigen::Vector4d& qddr,
                double t_traj, bool measure) {
    const Eigen::Vector4d q = world_.q(), qd = world_.qd();
    Eigen::Vector4d tau;
    {
      const CpuScope timed(&profile_.control_s);
      tau = controller_.update(qr, qdr, q, qd, dt_, qddr);
    }
    const Eigen::Vector4d applied =
        tau.cwiseMax(-world_.effort_limits()).cwiseMin(world_.effort_limits());
    world_.set_task_time(t_traj);  // moving obstacles where they are at the step's end
    {
      const CpuScope timed(&profile_.physics_s);
      world_.step(applied);  // SimWorld adds the joint damping
    }
    if (!measure) return;
    const Eigen::Vector4d q1 = world_.q(), qd1 = world_.qd();
    measure_tracking(applied, qr, q1, qd1, t_traj);
    const ExecutionPhase* phase = phase_at(phases_, t_traj);
    const double violation = band_violation(*phase, robot_.task_pose(q1).psi);
    report_.max_tilt_violation_rad = std::max(report_.max_tilt_violation_rad, violation);
    report_.tilt_violation_integral_rad_s += violation * dt_;
    record_contacts(*phase, t_traj);
    sample_clearance(*phase, q1, t_traj);
    ts_.push_back(t_traj);
    qs_.push_back(q1);
    qds_.push_back(qd1);
  }

  /// Energy, tracking error and torque demand of one measured step.
  void measure_tracking(const Eigen::Vector4d& applied, const Eigen::Vector4d& qr,
                        const Eigen::Vector4d& q1, const Eigen::Vector4d& qd1, double t_traj) {
    report_.energy_j += (applied.cwiseProduct(qd1)).cwiseAbs().sum() * dt_;
    const Eigen::Vector4d err = qr - q1;
    sq_err_sum_ += err.squaredNorm();
    err_samples_ += kNumJoints;
    report_.tracking_max_rad = std::max(report_.tracking_max_rad, err.cwiseAbs().maxCoeff());
    ++measured_steps_;
    for (int j = 0; j < kNumJoints; ++j) {
      if (std::abs(err(j)) > report_.tracking_max_joint_rad(j)) {
        report_.tracking_max_joint_rad(j) = std::abs(err(j));
        report_.tracking_max_time_s(j) = t_traj;
      }
      const double demand = controller_.demand_ratio()(j);
      if (demand >= 1.0) saturated_steps_(j) += 1.0;
      report_.peak_torque_ratio(j) = std::max(report_.peak_torque_ratio(j), demand);
    }
  }

  /// Contacts of the arm with the scene, one record per episode of a (link, body) pair; an
  /// episode ends when the pair has been apart for kContactGap_s (contacts flicker).
  void record_contacts(const ExecutionPhase& phase, double t_traj) {
    const CpuScope timed(&profile_.contacts_s);
    constexpr double kContactGap_s = 0.25;
    for (const SimWorld::LinkContact& c : world_.arm_contacts()) {
      if (c.link == static_cast<int>(LinkId::kBucket) && c.other == "terrain" &&
          phase.bucket_terrain_allowed) {
        continue;
      }
      const auto key = std::make_pair(c.link, c.other);
      auto it = open_contacts_.find(key);
      if (it == open_contacts_.end() || t_traj - it->second.second > kContactGap_s) {
        SimContact rec;
        rec.t_s = t_traj;
        rec.robot_link = robot_.link_names()[c.link];
        rec.other = c.other;
        rec.p_W = c.p_W;
        rec.depth_m = c.depth_m;
        report_.contacts.push_back(rec);
        open_contacts_[key] = {report_.contacts.size() - 1, t_traj};
        it = open_contacts_.find(key);
      }
      it->second.second = t_traj;
      SimContact& rec = report_.contacts[it->second.first];
      rec.depth_m = std::max(rec.depth_m, c.depth_m);
      for (MovingObstacleTrack& m : report_.moving_obstacles) {
        if (m.name == c.other) note_distance(&m, 0.0, t_traj);
      }
    }
  }

  void note_distance(MovingObstacleTrack* m, double d, double t_traj) {
    if (d < m->min_distance_m) {
      m->min_distance_m = d;
      m->min_distance_t_s = t_traj;
    }
    report_.min_clearance_m = std::min(report_.min_clearance_m, d);
  }

  /// The clearance every clearance_period_s. A sample that cannot lower the minimum is skipped
  /// (BoundedClearance, core/collision/clearance_bound.h): the clearance at qc is at least that
  /// of the last computed sample of the same allowance less the farthest any arm point moved
  /// since (joint_reach_bounds; self pairs included), or the clearance of the lower-bound world
  /// when there is one (asked first: microseconds against milliseconds). So when the bound is
  /// above the minimum so far the minimum stays as it is. The bounds skip the static scene's
  /// query alone; a moving obstacle's distance is taken at every sample.
  void sample_clearance(const ExecutionPhase& phase, const Eigen::Vector4d& q1, double t_traj) {
    if (t_traj + 1e-12 < next_clearance_t_) return;
    const CpuScope timed(&profile_.clearance_s);
    next_clearance_t_ += settings_.clearance_period_s;
    Eigen::Vector4d qc = q1;
    for (int j = 0; j < kNumJoints; ++j) {
      qc(j) = std::clamp(qc(j), robot_.limits()[j].lower_rad, robot_.limits()[j].upper_rad);
    }
    for (MovingObstacleTrack& m : report_.moving_obstacles) {
      note_distance(&m, world_.arm_distance_to(m.name), t_traj);
    }
    BoundedClearance& bounded = clearance_[phase.bucket_terrain_allowed ? 1 : 0];
    const double floor_m = report_.min_clearance_m;
    std::optional<double> d;  // the exact clearance, unless a bound proves it above floor_m
    if (!settings_.skip_bounded_clearance) {
      d = bounded.exact(qc);
    } else if (!lower_bound_ ||
               lower_bound_->clearance(qc, allowance(phase.bucket_terrain_allowed)) <=
                   floor_m + BoundedClearance::kMargin_m) {
      const BoundedClearanceValue v = bounded.at(qc, floor_m);
      if (v.exact) d = v.value_m;
    }
    if (!d) {
      ++profile_.clearance_skipped;
      return;
    }
    ++profile_.clearance_queries;
    report_.min_clearance_m = std::min(report_.min_clearance_m, *d);
  }

  void classify(double t_traj) {
    const CpuScope timed(&profile_.particles_s);
    const std::vector<Eigen::Vector3d> p = world_.particle_positions();
    // Cut soil made into particles since the last step: not scored (yet).
    if (p.size() > state_.size()) {
      tracked_.resize(p.size(), false);
      left_at_.resize(p.size(), std::numeric_limits<double>::infinity());
      state_.resize(p.size(), static_cast<uint8_t>(ParticleState::kPile));
    }
    for (size_t i = 0; i < p.size(); ++i) {
      if (!tracked_[i]) {
        // Cut soil: shown in the bucket while the dig goes on, pile otherwise.
        state_[i] = static_cast<uint8_t>(
            scored_ || !world_.in_bucket(p[i]) ? ParticleState::kPile : ParticleState::kInBucket);
        continue;
      }
      if (std::isinf(left_at_[i]) && !world_.in_bucket(p[i])) left_at_[i] = t_traj;
      state_[i] = static_cast<uint8_t>(std::isinf(left_at_[i])         ? ParticleState::kInBucket
                                       : world_.in_delivery_zone(p[i]) ? ParticleState::kDelivered
                                                                       : ParticleState::kSpilled);
    }
  }

  /// Dig runs record the cut soil left on the ground only in full frames (end of the dig, final).
  void record_particles(double t_traj, bool full = true) {
    const CpuScope timed(&profile_.particles_s);
    ParticleFrame frame;
    frame.t_s = t_traj;
    const std::vector<Eigen::Vector3d> p = world_.particle_positions();
    for (size_t i = 0; i < p.size(); ++i) {
      if (!full && state_[i] == static_cast<uint8_t>(ParticleState::kPile)) continue;
      frame.p_W.push_back(p[i].cast<float>());
      frame.state.push_back(state_[i]);
      frame.id.push_back(static_cast<int>(i));
    }
    result_.particles.push_back(std::move(frame));
  }

  double record_period() const {
    return settings_.record_hz > 0 ? 1.0 / settings_.record_hz : 1e300;
  }

  /// Filled runs: the soil dropped into the bucket at the first loaded phase settles with the arm
  /// held at the reference of this instant; the trajectory clock waits.
  void fill(double t_traj) {
    filled_ = true;
    world_.fill_bucket(seed_);
    Eigen::Vector4d qr, qdr;
    evaluate(t_traj, &qr, &qdr);
    const int settle_steps = static_cast<int>(std::ceil(settings_.soil.settle_time_s / dt_));
    for (int k = 0; k < settle_steps; ++k)
      step_arm(qr, Eigen::Vector4d::Zero(), Eigen::Vector4d::Zero(), t_traj, false);
    report_.particle_count = world_.remove_particles_outside_bucket();
    report_.particle_radius_m = world_.particle_radius();
    for (int i = 0; i < report_.particle_count; ++i) fill_m3_ += world_.particle_bulk_volume_m3(i);
    report_.soil_start = to_string(SoilStart::kFilled);
    tracked_.assign(report_.particle_count, true);
    left_at_.assign(report_.particle_count, std::numeric_limits<double>::infinity());
    state_.assign(report_.particle_count, static_cast<uint8_t>(ParticleState::kInBucket));
    record_particles(t_traj);
    next_record_t_ = t_traj + record_period();
  }

  /// Dig runs: the bucket starts empty; the cuts make the particles.
  void start_dig_run() {
    filled_ = true;
    report_.particle_radius_m = settings_.soil.particle_radius_m;
    report_.soil_start = to_string(SoilStart::kSoil);
    record_particles(ref_.start_time());
    next_record_t_ = ref_.start_time() + record_period();
  }

  /// The end of the dig: the particles in the bucket are the load from here on.
  void score_scoop(double t_traj) {
    scored_ = true;
    const std::vector<Eigen::Vector3d> p = world_.particle_positions();
    tracked_.resize(p.size(), false);
    left_at_.resize(p.size(), std::numeric_limits<double>::infinity());
    state_.resize(p.size(), static_cast<uint8_t>(ParticleState::kPile));
    int held = 0;
    double held_m3 = 0.0;
    for (size_t i = 0; i < p.size(); ++i) {
      tracked_[i] = world_.in_bucket(p[i]);
      held += tracked_[i] ? 1 : 0;
      held_m3 += tracked_[i] ? world_.particle_bulk_volume_m3(static_cast<int>(i)) : 0.0;
    }
    report_.particle_count = held;
    report_.fill_factor = held_m3 / struck_m3_;
    classify(t_traj);
    record_particles(t_traj);
  }

  /// The trajectory, then holding the final reference until the arm settles: the cycle time.
  void follow_trajectory() {
    double t = ref_.start_time();
    int64_t traj_steps = static_cast<int64_t>(std::ceil(ref_.duration() / dt_));
    const int64_t settle_max = static_cast<int64_t>(std::ceil(settings_.max_settle_s / dt_));
    double settled_at = std::numeric_limits<double>::quiet_NaN();
    bool growing = loop_ != nullptr;
    const double frame_period = loop_ ? loop_->frame_period_s() : 0.0;
    for (int64_t k = 0; k <= traj_steps + settle_max; ++k) {
      t = ref_.start_time() + static_cast<double>(k) * dt_;
      // The next segment is asked for before the step would evaluate the reference at or past
      // its end (where the velocity reference is zero), so the steps see the joined reference.
      while (growing && t + dt_ >= ref_.end_time()) {
        growing = extend_reference(t);
        traj_steps = static_cast<int64_t>(std::ceil(ref_.duration() / dt_));
      }
      if (!filled_ && first_loaded_ && t + 1e-9 >= first_loaded_->t_start_s) fill(t);
      const ExecutionPhase* phase = phase_at(phases_, t);
      world_.set_bucket_terrain_collision(!phase->bucket_terrain_allowed);
      world_.set_soil_cutting(dig_phase_ && phase->bucket_terrain_allowed);
      evaluate(t + dt_, &q_ref_, &qd_ref_, &qdd_ref_);
      step_arm(q_ref_, qd_ref_, qdd_ref_, t + dt_, true);
      if (frame_period > 0.0 && k < traj_steps && t + dt_ + 1e-12 >= next_frame_t_) {
        next_frame_t_ += frame_period;
        std::optional<ExecutionLoop::Segment> replanned;
        {
          const CpuScope timed(&profile_.loop_s);
          replanned = loop_->on_frame(t + dt_, world_.q(), world_.qd());
        }
        if (replanned) {
          replace_reference(t + dt_, std::move(*replanned));
          traj_steps = static_cast<int64_t>(std::ceil(ref_.duration() / dt_));
          growing = loop_ != nullptr;
        }
      }
      if (dig_phase_ && !scored_ && t + dt_ + 1e-9 >= dig_phase_->t_end_s) score_scoop(t + dt_);
      if (filled_) {
        classify(t + dt_);
        if (t + dt_ + 1e-12 >= next_record_t_) {
          record_particles(t + dt_, !dig_phase_);
          next_record_t_ += 1.0 / settings_.record_hz;
        }
      }
      if (k >= traj_steps) {
        const bool still =
            (q_ref_ - world_.q()).cwiseAbs().maxCoeff() < settings_.settle_tolerance_rad &&
            world_.qd().cwiseAbs().maxCoeff() < 0.02;
        if (still) {
          settled_at = t + dt_;
          break;
        }
      }
    }
    report_.cycle_time_s = (std::isnan(settled_at) ? t + dt_ : settled_at) - ref_.start_time();
  }

  /// The landing time after the trajectory, then the final particle frame.
  void land_released_soil() {
    const int landing_steps = static_cast<int>(std::ceil(settings_.landing_time_s / dt_));
    double tl = ts_.back();
    for (int k = 0; k < landing_steps; ++k) {
      tl += dt_;
      step_arm(q_ref_, Eigen::Vector4d::Zero(), Eigen::Vector4d::Zero(), tl, false);
      ts_.push_back(tl);
      qs_.push_back(world_.q());
      qds_.push_back(world_.qd());
      classify(tl);
      if (tl + 1e-12 >= next_record_t_) {
        record_particles(tl, !dig_phase_);
        next_record_t_ += 1.0 / settings_.record_hz;
      }
    }
    if (result_.particles.empty() || result_.particles.back().t_s != tl ||
        result_.particles.back().id.size() != state_.size()) {
      if (!result_.particles.empty() && result_.particles.back().t_s == tl)
        result_.particles.pop_back();
      record_particles(tl);
    }
  }

  /// Spill and delivered fractions of the scored particles.
  void score_particles() {
    int spilled = 0, delivered = 0, scored_count = 0;
    for (size_t i = 0; i < state_.size(); ++i) {
      if (!tracked_[i]) continue;
      ++scored_count;
      if (state_[i] == static_cast<uint8_t>(ParticleState::kDelivered)) ++delivered;
      if (state_[i] == static_cast<uint8_t>(ParticleState::kSpilled) && left_at_[i] < dump_start_) {
        ++spilled;
      }
    }
    if (scored_count > 0) {
      report_.spill_fraction = static_cast<double>(spilled) / scored_count;
      report_.delivered_fraction = static_cast<double>(delivered) / scored_count;
    }
  }

  /// Where the soil's volume is at the end (see ExecutionReport).
  void score_volumes() {
    const std::vector<Eigen::Vector3d> p = world_.particle_positions();
    for (size_t i = 0; i < state_.size(); ++i) {
      const double v = world_.particle_bulk_volume_m3(static_cast<int>(i));
      const auto s = static_cast<ParticleState>(state_[i]);
      if (s == ParticleState::kInBucket || (s == ParticleState::kPile && world_.in_bucket(p[i]))) {
        report_.in_bucket_volume_m3 += v;
      } else if (s == ParticleState::kDelivered || world_.in_delivery_zone(p[i])) {
        report_.delivered_volume_m3 += v;
      } else if (tracked_[i]) {
        report_.spilled_volume_m3 += v;
      } else {
        report_.left_volume_m3 += v;
      }
    }
    if (dig_phase_) {
      report_.cut_volume_m3 = world_.cut_volume_m3();
      report_.left_volume_m3 += world_.pending_volume_m3();
      report_.pile_particle_count = world_.cut_particle_count();
      report_.dig_site = world_.first_cut_site();
      report_.peak_cutting_force_n = world_.peak_cutting_force_n();
      result_.terrain = world_.terrain();
    }
  }

  /// Tracking RMS, saturation, collision and the failure mode.
  void finish_report() {
    report_.tracking_rms_rad = err_samples_ ? std::sqrt(sq_err_sum_ / err_samples_) : 0.0;
    if (measured_steps_ > 0) report_.saturation_fraction = saturated_steps_ / measured_steps_;
    report_.executed_collision = !report_.contacts.empty();
    report_.simulated_time_s = world_.time();
    report_.steps = static_cast<int64_t>(std::llround(world_.time() / dt_));
    const FailureThresholds& f = settings_.failure;
    // A bucket that should hold soil: the fill after settling, or the scoop of a dig run.
    const bool empty_bucket =
        (dig_phase_ && !(report_.fill_factor >= f.empty_fill_factor)) ||
        (!dig_phase_ && first_loaded_ && !(fill_m3_ / struck_m3_ >= f.empty_fill_factor));
    if (report_.executed_collision) {
      report_.failure = FailureMode::kCollision;
    } else if (empty_bucket) {
      report_.failure = FailureMode::kEmptyBucket;
    } else if (report_.max_tilt_violation_rad > f.tilt_violation_rad) {
      report_.failure = FailureMode::kTilt;
    } else if (report_.spill_fraction > f.spill_fraction) {
      report_.failure = FailureMode::kSpill;
    } else if (dump_executed() && !(report_.delivered_fraction >= f.min_delivered_fraction)) {
      report_.failure = FailureMode::kNotDelivered;
    } else if (report_.tracking_max_rad > f.tracking_max_rad) {
      report_.failure = FailureMode::kTracking;
    }
  }

  /// The executed joint trajectory: q and qd as simulated, qdd by differences of qd.
  Trajectory executed_trajectory() const {
    const auto n = static_cast<Eigen::Index>(ts_.size());
    Eigen::VectorXd T(n);
    Eigen::MatrixXd Q(n, kNumJoints), QD(n, kNumJoints), QDD = Eigen::MatrixXd::Zero(n, kNumJoints);
    for (Eigen::Index i = 0; i < n; ++i) {
      T(i) = ts_[i];
      Q.row(i) = qs_[i].transpose();
      QD.row(i) = qds_[i].transpose();
      if (i > 0) QDD.row(i) = (QD.row(i) - QD.row(i - 1)) / (T(i) - T(i - 1));
    }
    return Trajectory(T, Q, QD, QDD, Trajectory::Space::kJoint);
  }

  std::chrono::steady_clock::time_point wall_start_;
  double cpu_start_s_;
  ExecutionLoop* loop_;
  const Backhoe& robot_;
  const SimSettings& settings_;
  uint64_t seed_;
  double dt_;
  Trajectory ref_;
  std::vector<ExecutionPhase> phases_;
  Eigen::Vector4d q_ref_;
  Eigen::Vector4d qd_ref_ = Eigen::Vector4d::Zero();
  Eigen::Vector4d qdd_ref_ = Eigen::Vector4d::Zero();
  const ExecutionPhase* dig_phase_;  ///< into phases_, which never changes
  SimWorld world_;
  double struck_m3_;
  std::unique_ptr<FclSceneWorld> own_exact_;  ///< null when the caller gave the world
  const CollisionWorld& exact_;
  /// The clearance samples, bounded from the last computed one of the same allowance (index:
  /// whether the bucket may touch the terrain).
  std::array<BoundedClearance, 2> clearance_;
  const CollisionWorld* lower_bound_;  ///< a lower bound of exact_'s clearance, or null
  JointController controller_;
  const ExecutionPhase* first_loaded_ = nullptr;
  const ExecutionPhase* first_dump_ = nullptr;  ///< the dump that sets the delivery target
  /// The first dump phase was reached in the reference (an in-loop run that stopped before
  /// planning it never was: its times stay infinite).
  bool dump_executed() const { return first_dump_ && std::isfinite(first_dump_->t_start_s); }
  double dump_start_ = std::numeric_limits<double>::infinity();

  ExecutionResult result_;
  ExecutionReport& report_ = result_.report;
  std::vector<double> ts_;
  std::vector<Eigen::Vector4d> qs_, qds_;
  std::vector<double> left_at_;  ///< trajectory time a particle first left the bucket (inf: never)
  std::vector<uint8_t> state_;
  /// Particles whose fate is scored: the whole fill, or those in the bucket when the dig ended.
  std::vector<bool> tracked_;
  double next_record_t_ = 0.0;
  double next_clearance_t_ = 0.0;
  double next_frame_t_ = 0.0;
  double sq_err_sum_ = 0.0;
  int64_t err_samples_ = 0;
  /// (link, body) -> (index into report.contacts, last time seen [s])
  std::map<std::pair<int, std::string>, std::pair<size_t, double>> open_contacts_;
  Eigen::Vector4d saturated_steps_ = Eigen::Vector4d::Zero();
  int64_t measured_steps_ = 0;
  ExecutionProfile profile_;
  bool scored_ = false;  ///< dig runs: the scoop has been counted
  bool filled_ = false;
  double fill_m3_ = 0.0;  ///< filled runs: the bulk volume in the bucket after settling
};

}  // namespace

ExecutionResult execute(const Backhoe& robot, const Scene& scene, const Trajectory& trajectory,
                        const std::vector<ExecutionPhase>& phases_in, const SimSettings& settings,
                        uint64_t seed, ExecutionLoop* loop, const CollisionWorld* clearance_world,
                        const CollisionWorld* clearance_lower_bound) {
  const auto wall_start = std::chrono::steady_clock::now();
  const double cpu_start = thread_cpu_seconds();
  return ExecutionRun(robot, scene, trajectory, phases_in, settings, seed, wall_start, cpu_start,
                      loop, clearance_world, clearance_lower_bound)
      .run();
}

}  // namespace backhoe
