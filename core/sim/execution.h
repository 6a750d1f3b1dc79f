#pragma once
/// @file
/// The Bullet execution harness: executes a joint-space trajectory on a btMultiBody model of the
/// arm (built from the same URDF as the kinematics), in a world built from the same scene (terrain
/// heightfield, static truck and obstacles from core/scene/scene_mesh.h), with soil as sphere
/// particles in the bucket, and measures what happened (ExecutionReport).
///
/// Frames (Drake notation): W world (z up), B robot base, L a link frame, K the truck frame.
/// Nothing in this header includes Bullet; core/sim is the only place that does.
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/control/trajectory.h"
#include "core/robot/backhoe.h"
#include "core/robot/reach.h"  // joint_reach_bounds, which the clearance sampling uses
#include "core/scene/scene.h"

namespace backhoe {

class CollisionWorld;  // core/collision/collision_world.h: the clearance samples' exact world

/// Where the soil is when the trajectory starts.
enum class SoilStart {
  /// In the bucket, settled at the first loaded phase (a carry/dump run).
  kFilled,
  /// Cuttable soil at the dig sites and an empty bucket, when the run has a dig phase (a dig
  /// run): the bucket fills by cutting (see SimWorld::set_soil_cutting). Without a dig phase the
  /// run falls back to kFilled.
  kSoil,
  /// The former name of kSoil (the dig runs of a particle bed it replaced).
  kDigPile = kSoil,
};
/// "filled" or "soil".
const char* to_string(SoilStart start);
/// "filled", "soil" or "dig_pile" (the former name of "soil"); throws std::invalid_argument
/// naming the text otherwise.
SoilStart soil_start_from_string(const std::string& text);

/// Soil as rigid spheres. The count follows from the bucket's struck volume, the fill level, the
/// particle radius and a random-packing fraction unless `particle_count` is given. Every particle
/// has the mass of its share of the bulk soil: bulk_density * fill_level * V_struck / count.
struct SoilSettings {
  SoilStart start = SoilStart::kFilled;
  double fill_level = 0.5;             ///< fraction of the struck bucket volume filled, (0, 1.2]
  double particle_radius_m = 0.08;     ///< sphere radius [m]
  int particle_count = 0;              ///< 0: from the volume (see above)
  double packing_fraction = 0.6;       ///< random close packing of equal spheres is ~0.64
  double bulk_density_kg_m3 = 1700.0;  ///< loose moist earth / sandy gravel: 1500..1900
  /// Coulomb friction between soil and everything (internal friction angle ~31 deg: tan = 0.6).
  double friction = 0.6;
  /// Bullet rolling friction (torque resisting rolling ~ coefficient * normal force * radius);
  /// stands in for the angularity of real grains, without it spheres roll out like marbles.
  double rolling_friction = 0.1;
  double spinning_friction = 0.05;
  double restitution = 0.05;  ///< soil hardly bounces
  /// Particles are dropped into the bucket held still at the first loaded pose and settle for
  /// this long before the trajectory clock starts [s].
  double settle_time_s = 1.0;
  /// Soil runs (SoilStart::kSoil): the terrain within `zone_margin_m` of every pile's footprint
  /// and every trench's rectangle is cuttable soil (only the named site's when `dig_site` is
  /// set). Cut soil becomes particles of this radius, friction and restitution, each carrying
  /// its bulk volume sphere volume / packing_fraction at bulk_density. The cutting resistance
  /// (core/sim/soil_cutting.h) takes `friction` as tan(phi), bulk_density and the values below.
  std::string dig_site;         ///< pile or trench name; empty: every pile and trench
  double zone_margin_m = 1.0;   ///< soil zones reach this far beyond a site's footprint [m]
  double cohesion_pa = 5000.0;  ///< FEE cohesion c (loose moist loam: 0..10 kPa)
  double adhesion_pa = 0.0;     ///< FEE soil-steel adhesion c_a
  double tool_friction = 0.4;   ///< FEE tan(delta), soil on steel
  /// A run cutting more soil than this many particles' worth leaves the rest unspawned (it
  /// counts as left in the bed) [particles].
  int max_soil_particles = 1500;
};

/// Per-joint PID gains [N m / rad, N m / (rad s), N m s / rad].
struct PidGains {
  double kp = 0.0, ki = 0.0, kd = 0.0;
};

/// Joint control: one PID per joint, gains by pole placement on the linearised joint dynamics
/// J_i qdd = tau (J_i the inertia about joint i at `nominal_q`, distal joints locked, loaded
/// bucket): the closed-loop polynomial J s^3 + kd s^2 + kp s + ki is placed at (s + w_i)^3, so kd =
/// 3 J w, kp = 3 J w^2, ki = J w^3.
struct ControllerSettings {
  /// Closed-loop bandwidth w_i of each joint [rad/s]: swing, boom, stick, bucket.
  Eigen::Vector4d bandwidth_rad_s = Eigen::Vector4d(2.5, 4.0, 5.0, 8.0);
  /// Pose at which the joint inertias are taken [rad]; empty: the robot's own
  /// (controller_nominal_pose: declared in its URDF, else its level carry pose).
  std::optional<Eigen::Vector4d> nominal_q;
  /// Adds the static gravity torques of the arm model (URDF inertials, no payload) to the PID
  /// output; the integral term takes the payload.
  bool gravity_feedforward = true;
  /// Beyond the paper: computed-torque (inverse-dynamics) feedforward of the reference,
  /// M(q_ref) qdd_ref + C(q_ref, qd_ref) qd_ref, from the URDF inertials (no payload), added to
  /// the gravity feedforward and the PID on the error. Without it the PID alone must produce the
  /// torque that accelerates the arm, which costs a tracking error of ~J qdd / kp.
  bool inertial_feedforward = true;
  /// The derivative term acts on the velocity at the end of the control step, predicted with the
  /// model mass matrix (Tan, Liu, Turk, "Stable Proportional-Derivative Controllers", IEEE CG&A
  /// 2011, doi:10.1109/MCG.2011.30): u = M (M + dt Kd)^-1 (u_explicit + dt Kd M^-1 D qd). The
  /// continuous-time PID is unchanged; without it the explicit loop is unstable at 120 Hz where
  /// dt * eig(M^-1 (Kd + D)) > 2 (the stick-bucket mode of the uncurled arm reaches 2.4) and the
  /// stick and bucket chatter between their torque limits every step.
  bool implicit_derivative = true;
};

/// Optional hydraulic actuator model: the torque the valve asks for is delivered through a
/// first-order lag (valve spool and oil compressibility), and the pump flow limits the joint
/// rate: the torque pushing a joint faster falls linearly to zero between 90% and 100% of
/// flow_rate_fraction times the URDF velocity limit.
struct HydraulicSettings {
  bool enabled = false;
  double lag_s = 0.12;
  double flow_rate_fraction = 1.0;
};

/// Thresholds that decide the failure mode.
struct FailureThresholds {
  double tilt_violation_rad = 0.0873;  ///< 5 deg outside the loaded phase's band
  double spill_fraction = 0.05;
  double tracking_max_rad = 0.1;
  /// Below this fill factor (bulk soil in the bucket over its struck volume) a bucket that should
  /// hold soil counts as empty.
  double empty_fill_factor = 0.05;
  /// A run that executes a dump phase and delivers less than this fraction of its load to the
  /// dump's target (the truck's bed or the spoil heap, delivery_target) failed its task
  /// ("not delivered"): at most spill_fraction may leave the bucket on the way, and at most the
  /// rest of 20 % may miss the target at the dump. Without it a dump that poured the whole load
  /// beside the target scored as a success.
  double min_delivered_fraction = 0.8;
};

struct SimSettings {
  double time_step_s = 1.0 / 120.0;  ///< fixed physics and control step [s]
  int solver_iterations = 6;         ///< sequential-impulse iterations per step
  /// Let resting particles sleep (Bullet's deactivation), a large saving once soil has landed.
  bool sleeping = true;
  /// After the trajectory ends the reference is held until the joints have settled
  /// (|error| < settle_tolerance_rad and |qd| < 0.02 rad/s) or for at most this long [s].
  double max_settle_s = 2.0;
  double settle_tolerance_rad = 0.01;
  /// Soil keeps falling after the bucket stops: the simulation continues this long after the
  /// arm has settled so released particles land before they are classified [s].
  double landing_time_s = 1.0;
  double record_hz = 10.0;  ///< particle frames per second; 0: first and final frame only
  /// Minimum clearance (FCL distance on the true scene at the simulated joints) is measured every
  /// this many seconds of simulated time [s]; these queries are ~1/3 of a cycle's CPU time.
  double clearance_period_s = 0.1;
  /// Skip a clearance sample when a lower bound on it (the last computed sample less the farthest
  /// the arm moved since) is above the minimum so far: the minimum is the same, for less CPU.
  bool skip_bounded_clearance = true;
  SoilSettings soil;
  ControllerSettings control;
  HydraulicSettings hydraulics;
  FailureThresholds failure;
};

/// One phase of the executed trajectory, on the trajectory's time axis.
struct ExecutionPhase {
  std::string name;
  PhaseKind kind = PhaseKind::kCarry;
  bool loaded = false;
  double t_start_s = 0.0;
  double t_end_s = 0.0;
  /// Bucket-angle band of a loaded phase: |psi - psi_ref| <= tolerance [rad].
  std::optional<std::pair<double, double>> band_psi_ref_tol_rad;
  /// The bucket may touch the ground (dig phases): such contacts are not reported.
  bool bucket_terrain_allowed = false;
  /// Dump phases: the scene object that receives the soil (the object the phase's goal is
  /// anchored on, delivery_target): the truck (its bed) or a pile (a spoil heap: its footprint).
  /// Empty: the truck, if the scene has one.
  std::string deliver_to;
};

/// A contact of the arm with the environment seen in the simulation (the first point of each
/// contact episode of a pair: robot link, other body).
struct SimContact {
  double t_s = 0.0;
  std::string robot_link;  ///< URDF link name
  std::string other;       ///< scene object name ("terrain", "truck", obstacle name)
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();
  double depth_m = 0.0;  ///< deepest penetration seen during the episode (positive) [m]
};

/// A moving scene obstacle (Obstacle::motion) during an execution. The harness moves it as a
/// kinematic body along obstacle_pose_at on the trajectory's clock (which waits while the soil
/// settles, and so does the obstacle); an arm contact with it is a SimContact named after it.
struct MovingObstacleTrack {
  std::string name;
  double start_s = 0.0;  ///< the trial's start time of its motion (ObstacleMotion::start_s)
  /// The smallest distance between the arm's link shapes (swing link to bucket, as simulated) and
  /// the obstacle where it was, sampled with the clearance (SimSettings::clearance_period_s)
  /// and at every step it touched the arm (0) [m]; and the trajectory time of it [s].
  double min_distance_m = std::numeric_limits<double>::infinity();
  double min_distance_t_s = std::numeric_limits<double>::quiet_NaN();
};

/// kEmptyBucket: the bucket should have held soil and held (nearly) none: a filled run whose
/// fill rolled off while settling, or a dig run that scooped less than
/// FailureThresholds::empty_fill_factor. kNotDelivered: a run with a dump phase whose target got
/// less than FailureThresholds::min_delivered_fraction of the load.
enum class FailureMode { kNone, kCollision, kTilt, kSpill, kTracking, kEmptyBucket, kNotDelivered };
const char* to_string(FailureMode mode);

/// What happened when a trajectory was executed. Fractions are of all soil particles.
struct ExecutionReport {
  /// Particles that left the bucket before the first dump phase and did not end in the truck bed.
  double spill_fraction = 0.0;
  /// Particles at the dump target at the end (the truck bed, or the spoil pile a dump phase is
  /// anchored on; see ExecutionPhase::deliver_to), 0 without one.
  double delivered_fraction = 0.0;
  /// Dig runs: the bulk volume of the particles in the bucket (heap included) at the end of the
  /// first dig phase over the struck bucket volume, count * sphere volume / packing_fraction /
  /// V_struck (so a filled run at fill_level 0.5 would score 0.5; above 1 is a heaped bucket).
  /// NaN when the run is not a dig run.
  double fill_factor = std::numeric_limits<double>::quiet_NaN();
  /// "filled" (particles in the bucket at the first loaded phase), "soil" (a dig run) or
  /// "none" (no loaded phase: no soil).
  std::string soil_start = "none";
  /// Dig runs: the particles the cut soil became, and the pile or trench of the first cut ("" when
  /// nothing was cut).
  int pile_particle_count = 0;
  std::string dig_site;
  /// Bulk soil volumes [m^3] at the end of the run. Dig runs: cut = the volume the cutting edge
  /// removed from the terrain; of it, in_bucket (in the bucket at the end), delivered (at the
  /// dump target: the truck bed or the spoil pile), spilled (scooped, i.e. in the bucket at the end
  /// of the first dig phase, and now neither in the bucket nor at the dump target, wherever and
  /// whenever it left) and left (cut but never scooped: on the ground, plus the cut not yet made
  /// into a particle, less than one particle's volume). cut = in_bucket + delivered + spilled +
  /// left. Filled runs: cut and left are 0 and the fill splits into in_bucket + delivered +
  /// spilled.
  double cut_volume_m3 = 0.0;
  double in_bucket_volume_m3 = 0.0;
  double spilled_volume_m3 = 0.0;
  double delivered_volume_m3 = 0.0;
  double left_volume_m3 = 0.0;
  /// Dig runs: the largest cutting resistance applied to the bucket (FEE, see soil_cutting.h) [N].
  double peak_cutting_force_n = 0.0;
  double max_tilt_violation_rad = 0.0;         ///< psi of the simulated bucket outside the band
  double tilt_violation_integral_rad_s = 0.0;  ///< its time integral
  double tracking_rms_rad = 0.0;               ///< RMS over time and joints of q_ref - q
  double tracking_max_rad = 0.0;               ///< largest |q_ref - q| of any joint
  /// Per joint (swing, boom, stick, bucket): largest |q_ref - q| [rad] and the trajectory time
  /// at which it occurred [s].
  Eigen::Vector4d tracking_max_joint_rad = Eigen::Vector4d::Zero();
  Eigen::Vector4d tracking_max_time_s = Eigen::Vector4d::Zero();
  /// Per joint: fraction of the measured steps in which the controller asked for at least the
  /// effort limit (the actuator saturated), and the largest |torque asked| / effort limit.
  Eigen::Vector4d saturation_fraction = Eigen::Vector4d::Zero();
  Eigen::Vector4d peak_torque_ratio = Eigen::Vector4d::Zero();
  std::vector<SimContact> contacts;
  bool executed_collision = false;  ///< any contact was reported
  double cycle_time_s = 0.0;        ///< from the start until the arm settled at the final reference
  double energy_j = 0.0;            ///< integral of sum |tau_i qd_i| [J]
  /// Smallest FCL distance between the arm at the simulated joints and the static scene, or the
  /// moving obstacles' min_distance_m when smaller.
  double min_clearance_m = std::numeric_limits<double>::infinity();
  std::vector<MovingObstacleTrack> moving_obstacles;  ///< in scene order
  FailureMode failure = FailureMode::kNone;
  /// The particles spill and delivered fractions are of: all of the fill, or those scooped in
  /// a dig run (pile particles left on the terrain are never spill).
  int particle_count = 0;
  double particle_radius_m = 0.0;
  double simulated_time_s = 0.0;  ///< including settling and landing
  int64_t steps = 0;
};

/// The executed trajectory and the particle record, besides the report.
struct ParticleFrame {
  double t_s = 0.0;
  std::vector<Eigen::Vector3f> p_W;
  std::vector<uint8_t> state;  ///< ParticleState values
  /// Particle ids of the entries; empty: 0 .. n-1. Dig runs record the particles left on the
  /// ground (state kPile) only at the end of the dig and in the final frame.
  std::vector<int> id;
};
enum class ParticleState : uint8_t { kInBucket = 0, kSpilled = 1, kDelivered = 2, kPile = 3 };
const char* to_string(ParticleState state);

/// Where one execute() call's CPU time went [s of the calling thread's CPU time]. Not part of the
/// report: it differs between runs and machines.
struct ExecutionProfile {
  double setup_s = 0.0;       ///< the Bullet world and the exact scene for the clearance
  double physics_s = 0.0;     ///< Bullet's stepping (soil_s not included)
  double soil_s = 0.0;        ///< dig phases: cutting resistance, terrain cut, particle spawning
  double control_s = 0.0;     ///< the joint controller (feedforward, PID, actuator)
  double contacts_s = 0.0;    ///< arm contacts from Bullet's manifolds, contact episodes
  double clearance_s = 0.0;   ///< the FCL clearance samples
  double particles_s = 0.0;   ///< classifying and recording the particles
  double loop_s = 0.0;        ///< ExecutionLoop callbacks (perception and planning in the loop)
  double total_s = 0.0;       ///< the whole call, loop_s included
  int clearance_queries = 0;  ///< clearance samples computed with FCL
  /// Samples whose lower bound (from the last computed sample, or the clearance_lower_bound
  /// world) could not lower the minimum.
  int clearance_skipped = 0;
  /// The execution alone: total_s less loop_s [s of CPU time].
  double execution_s() const { return total_s - loop_s; }
};

struct ExecutionResult {
  ExecutionReport report;
  Trajectory executed;  ///< joint space, one sample per step (q, qd; qdd by differences)
  std::vector<ParticleFrame> particles;
  /// Dig runs: the terrain heightfield at the end, the cuts made (empty otherwise).
  Heightfield terrain;
  double wall_time_s = 0.0;  ///< not part of the report: it differs between runs
  ExecutionProfile profile;  ///< not part of the report either
};

/// CPU time of the calling thread [s] (CLOCK_THREAD_CPUTIME_ID).
double thread_cpu_seconds();

/// Inertia about each joint axis at q with the distal joints locked [kg m^2], from the URDF
/// inertials, plus a point `payload_kg` at the bucket's centre of mass.
Eigen::Vector4d joint_inertias(const Backhoe& robot, const Eigen::Vector4d& q, double payload_kg);
/// Torques [N m] that hold the arm model still at q against gravity (g = 9.81 along -z of W).
Eigen::Vector4d gravity_torques(const Backhoe& robot, const Eigen::Isometry3d& X_WB,
                                const Eigen::Vector4d& q);
/// Joint-space mass matrix M(q) of the arm model [kg m^2] (URDF inertials, no payload):
/// sum over links of m Jv^T Jv + Jw^T I_W Jw at the link COMs.
Eigen::Matrix4d mass_matrix(const Backhoe& robot, const Eigen::Vector4d& q);
/// Coriolis and centrifugal torques C(q, qd) qd [N m] of the arm model, from the Christoffel
/// symbols of mass_matrix (its derivatives by central differences, step 1e-5 rad).
Eigen::Vector4d coriolis_torques(const Backhoe& robot, const Eigen::Vector4d& q,
                                 const Eigen::Vector4d& qd);
/// Viscous joint damping of the URDF <dynamics damping> [N m s / rad] (0 where none is given).
Eigen::Vector4d joint_damping(const Backhoe& robot);
/// Pole-placement gains of every joint for the settings (see ControllerSettings).
/// The pose the controller's gains are designed at [rad]: `settings.nominal_q` when set, else the
/// URDF's `<backhoe_bench nominal_joints="swing boom stick bucket"/>` (radians; backhoe.urdf
/// declares the pose its gains were tuned at), else the level carry pose: the tip forward at
/// half the robot's max reach from the swing axis, at the boom pivot's height, psi = 0 (IK
/// nearest the middle of the limits; the radius steps inwards until the pose is reachable).
/// Throws RobotModelError naming the URDF for a malformed declaration, a declared pose outside
/// the joint limits, or a robot without a reachable level carry pose.
Eigen::Vector4d controller_nominal_pose(const Backhoe& robot, const ControllerSettings& settings);

std::array<PidGains, kNumJoints> pid_gains(const Backhoe& robot, const ControllerSettings& settings,
                                           double payload_kg);

/// One PID per joint (gains from pid_gains), with the optional gravity feedforward, torque
/// saturation at the effort limits with integrator clamping, and the optional hydraulic actuator.
class JointController {
 public:
  JointController(const Backhoe& robot, const Eigen::Isometry3d& X_WB, const SimSettings& settings,
                  const Eigen::Vector4d& effort_limits_nm, double payload_kg);
  /// Torque for this step [N m] from the references q_ref [rad], qd_ref [rad/s], qdd_ref
  /// [rad/s^2] (used by the inertial feedforward only) and the measured q, qd; dt [s] is the
  /// control period.
  Eigen::Vector4d update(const Eigen::Vector4d& q_ref, const Eigen::Vector4d& qd_ref,
                         const Eigen::Vector4d& q, const Eigen::Vector4d& qd, double dt,
                         const Eigen::Vector4d& qdd_ref = Eigen::Vector4d::Zero());
  const std::array<PidGains, kNumJoints>& gains() const { return gains_; }
  /// |torque asked| / effort limit of each joint at the last update, before saturation.
  const Eigen::Vector4d& demand_ratio() const { return demand_ratio_; }

 private:
  const Backhoe& robot_;
  Eigen::Isometry3d X_WB_;
  SimSettings settings_;
  Eigen::Vector4d effort_;
  std::array<PidGains, kNumJoints> gains_;
  Eigen::Vector4d damping_;  ///< URDF joint damping [N m s / rad] (the plant's, in SimWorld)
  Eigen::Vector4d integral_ = Eigen::Vector4d::Zero();
  Eigen::Vector4d actuator_ = Eigen::Vector4d::Zero();
  Eigen::Vector4d demand_ratio_ = Eigen::Vector4d::Zero();
};

/// The bucket as a container, derived from the bucket link's URDF collision boxes whatever the
/// orientation of its link frame L (core/sim/README.md, "The bucket"): the lateral axis is the
/// bucket joint's axis; boxes thinnest along it are the side plates, the others (floor, back,
/// lip) make the profile, the convex hull of their mid-surfaces in the plane normal to the
/// axis. The longest hull edge no plate covers is the mouth; the end of the mouth farther from
/// the bucket pivot is the cutting edge.
struct BucketCavity {
  std::string link;                   ///< URDF name of the bucket link
  Eigen::Vector3d lateral_axis_L;     ///< unit, the bucket joint axis
  Eigen::Vector3d opening_normal_L;   ///< unit, out of the mouth
  Eigen::Vector3d cutting_edge_L;     ///< centre of the cutting edge [m]
  Eigen::Vector3d lip_direction_L;    ///< unit, from the cutting edge along the lip
  double cutting_edge_width_m = 0.0;  ///< outer width between the side plates [m]
  double inner_width_m = 0.0;         ///< between the side plates' inner faces [m]
  double struck_volume_m3 = 0.0;      ///< profile area x inner width
};
/// Throws RobotModelError naming the URDF and the bucket link when its collision boxes make no
/// cavity the harness can fill (no boxes, no side plate on each side, no profile, no opening).
BucketCavity bucket_cavity(const Backhoe& robot);

/// Struck volume of the bucket [m^3]: bucket_cavity(robot).struck_volume_m3.
double bucket_struck_volume(const Backhoe& robot);

/// Checks a trajectory before it is executed and returns it in joint space. Throws
/// TrajectoryError naming the source, row (1-based sample index + header: file line) and value
/// for: a dimension other than 4, a non-finite value, non-increasing time, a joint outside its
/// limits (by more than 1e-6 rad), or a step between samples faster than the joint's velocity
/// limit (times 1 + rate_tolerance). A task-space trajectory is converted by the closed-form IK
/// sample by sample (an unreachable sample is an error naming its row).
Trajectory validate_trajectory(const Backhoe& robot, const Trajectory& trajectory,
                               const std::string& source, double rate_tolerance = 0.05);

/// The physics world: arm, terrain, truck, obstacles, soil. Exposed so tests can inspect it.
class SimWorld {
 public:
  /// Builds the world with the arm at q0 (held by its controller once stepping). With
  /// settings.soil.start kSoil the dig sites' terrain is cuttable soil (see set_soil_cutting).
  /// Throws RobotModelError when the bucket has no cavity (bucket_cavity).
  /// `seed` jitters the cut soil's particles (derive_seed(seed, "sim.cut.<n>")).
  SimWorld(const Backhoe& robot, const Scene& scene, const SimSettings& settings,
           const Eigen::Vector4d& q0, uint64_t seed = 0);
  ~SimWorld();
  SimWorld(const SimWorld&) = delete;
  SimWorld& operator=(const SimWorld&) = delete;

  /// Joint positions [rad] and velocities [rad/s] of the simulated arm.
  Eigen::Vector4d q() const;
  Eigen::Vector4d qd() const;
  /// Pose in W of each link frame (LinkId order, kBucketTip from the bucket) as Bullet has it.
  LinkPoses link_poses_W() const;
  /// Drops `count` particles (0: SoilSettings) into the bucket at its current pose; seeded.
  void fill_bucket(uint64_t seed, int count = 0);
  int particle_count() const;
  double particle_radius() const;
  /// Particle centres in W [m].
  std::vector<Eigen::Vector3d> particle_positions() const;
  /// True when p_W lies inside the bucket's container (heap above the mouth included).
  bool in_bucket(const Eigen::Vector3d& p_W) const;
  /// True when p_W lies inside the truck bed (to 0.5 m above the rim); false without a truck.
  bool in_truck_bed(const Eigen::Vector3d& p_W) const;
  /// Where dumped soil counts as delivered: `object` names the truck (its bed, the default) or
  /// a pile (a spoil heap: within its footprint radius, up to 1 m above its apex). Throws
  /// std::invalid_argument naming the object when it is neither.
  void set_delivery_target(const std::string& object);
  /// True when p_W lies where soil is delivered (set_delivery_target; the truck bed by default).
  bool in_delivery_zone(const Eigen::Vector3d& p_W) const;

  /// Removes particles outside the bucket (those that rolled off while settling); returns how
  /// many are left.
  int remove_particles_outside_bucket();
  /// Whether the bucket collides with the terrain. Off in dig phases: there the terrain yields
  /// to the bucket (in soil runs it is cut, see set_soil_cutting).
  void set_bucket_terrain_collision(bool enabled);
  /// Soil runs: while on, every step (1) the cutting resistance (FEE, soil_cutting.h) of the
  /// soil ahead of the cutting edge is applied against the edge's motion, (2) the soil zones'
  /// heightfield nodes the cutting edge passes below are lowered to it and (3) the removed
  /// volume becomes particles in the bucket's free space (lowest first) or, when it is full,
  /// ahead of its mouth, moving with the bucket. No effect outside soil runs.
  void set_soil_cutting(bool enabled);
  /// Bulk volume cut from the terrain so far [m^3], and the part not yet made into particles.
  double cut_volume_m3() const;
  double pending_volume_m3() const;
  /// Bulk volume each particle carries [m^3] (cut soil: sphere volume / packing fraction).
  double particle_bulk_volume_m3(int particle) const;
  /// Particles made from cut soil so far.
  int cut_particle_count() const;
  /// The site (pile or trench name) of the first cut, "" before it.
  const std::string& first_cut_site() const;
  /// Cutting resistance applied in the last step [N] and its largest so far.
  double cutting_force_n() const;
  double peak_cutting_force_n() const;
  /// The terrain heightfield as it stands (cuts included).
  const Heightfield& terrain() const;
  /// The bucket cavity the world uses.
  const BucketCavity& cavity() const;

  /// Applies actuator torques [N m] (clamped to the URDF effort limits), less the URDF joint
  /// damping times the joint speed, for one step, and steps.
  void step(const Eigen::Vector4d& tau);
  double time() const;
  /// Contacts of arm links with scene bodies at the current step (points with depth >= 0).
  struct LinkContact {
    int link = 0;  ///< LinkId value
    std::string other;
    Eigen::Vector3d p_W = Eigen::Vector3d::Zero();
    double depth_m = 0.0;
  };
  std::vector<LinkContact> arm_contacts() const;
  /// Moves every moving obstacle's kinematic body to where it is at task time t_s
  /// (obstacle_pose_at); the next step() sees it there (and moving at the speed it took).
  void set_task_time(double t_s);
  /// Smallest distance [m] between the arm's link shapes and the moving obstacle `name` as they
  /// stand (GJK on Bullet's shapes; 0 when they overlap). Throws std::invalid_argument naming the
  /// obstacle when the scene has no moving obstacle of that name.
  double arm_distance_to(const std::string& name) const;
  /// Thread CPU time spent in step() on the soil (cutting resistance, cut, particles) [s].
  double soil_cpu_s() const;
  /// Torque limits [N m] and joint viscous damping [N m s / rad] from the URDF.
  const Eigen::Vector4d& effort_limits() const;
  const Eigen::Vector4d& joint_damping() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The object a dump phase delivers to (ExecutionPhase::deliver_to): the pile its goal is
/// anchored on ("spoil.top" -> "spoil"), or "" (the truck, if any) for any other anchor.
std::string delivery_target(const Scene& scene, const PhaseSpec& phase);

/// Perception and planning in the loop: what execute() calls while the arm moves, so a trial can
/// sense the site from the simulated arm's joint states and plan each phase when it starts, on
/// the one simulation (the world, the soil and the controller's state carry on across phases).
class ExecutionLoop {
 public:
  virtual ~ExecutionLoop() = default;
  /// Period of on_frame in trajectory time [s]; 0 or less: no frames.
  virtual double frame_period_s() const = 0;
  /// The next segment of the reference (next_segment), or the rest of the current phase
  /// replanned (on_frame): `path` and the index into execute()'s phases of the phase it is.
  struct Segment {
    Trajectory path;
    size_t phase = 0;
  };
  /// After the physics step that reaches trajectory time t_s (one call per period, from the first
  /// step on, while the reference lasts), with the simulated joint state [rad, rad/s]. A segment
  /// returned replaces the reference after t_s (Trajectory::until(t_s), then appended: it must
  /// start at the reference's state at t_s) and ends that phase (its t_end_s is the new end).
  virtual std::optional<Segment> on_frame(double t_s, const Eigen::Vector4d& q,
                                          const Eigen::Vector4d& qd) = 0;
  /// Called once when the next step would reach the end of the reference (at trajectory time
  /// t_s, with the simulated joint state): returns the next segment, appended to the reference as
  /// Trajectory::append does (so its first sample is the reference's end), and the phase it is,
  /// whose times are set from it. std::nullopt: the reference is complete; the arm holds its end
  /// and the run is scored.
  virtual std::optional<Segment> next_segment(double t_s, const Eigen::Vector4d& q,
                                              const Eigen::Vector4d& qd) = 0;
};

/// Executes `trajectory` (validated first, see validate_trajectory) on `scene` with `robot`.
/// Without phases, the whole trajectory is one loaded carry without a band. With a loaded phase,
/// the bucket is filled at the start of the first loaded phase and the soil settles first. A dig
/// run (settings.soil.start kSoil and a dig phase) starts with an empty bucket and cuttable soil
/// at the dig sites, cuts in the dig phases, counts the particles in the bucket at the end of
/// the first dig phase (fill_factor) and scores spill and delivery of those. Same inputs and
/// seed give the same report.
///
/// With `loop`, the reference grows while it is executed (ExecutionLoop::next_segment): phases
/// not yet planned carry t_start_s = t_end_s = infinity (never active) until their segment
/// arrives. A loop that hands over the segments of a trajectory one phase at a time gives the
/// report of executing that trajectory whole.
///
/// `clearance_world`: the exact world of the scene's static meshes (an FclSceneWorld of
/// static_scene_meshes(scene), or of scene_meshes(scene) when no obstacle moves) for `robot` at
/// scene.robot.X_WB, e.g. the one the trial scored its paths on; null: execute builds its own
/// (the BVHs of every mesh again). The report is the same either way.
///
/// `clearance_lower_bound`: a world whose clearance is a lower bound of the exact scene's at
/// every configuration (FastWorld on the scene's oracle map: conservative spheres against a
/// distance field of boxes that hold the meshes, core/collision/fast_world.h); a sample it puts
/// above the minimum so far is not computed exactly, so the minimum is the same. Never a
/// perceived map's world, which can miss what the scene has. Throws std::invalid_argument when
/// either world is of another robot or base pose.
ExecutionResult execute(const Backhoe& robot, const Scene& scene, const Trajectory& trajectory,
                        const std::vector<ExecutionPhase>& phases, const SimSettings& settings,
                        uint64_t seed, ExecutionLoop* loop = nullptr,
                        const CollisionWorld* clearance_world = nullptr,
                        const CollisionWorld* clearance_lower_bound = nullptr);

}  // namespace backhoe
