#pragma once
/// @file
/// The typed result of one benchmark trial, from the runner to every writer (the OMPL .log,
/// results.db, summary, report, failure export, CI compare and `execute --phases`), with its one
/// JSON codec: result.json is `to_json(TrialResult)` and is read back only by `from_json`.
///
/// The shape follows OMPL's CompleteExperiment / PlannerExperiment: value types holding what was
/// measured, no behaviour besides the verdict. A new trial metric is one field here and one line
/// in each direction of the codec (trial_result.cpp).
///
/// Format versions: 1 is result.json as written before the typed model (no "format_version"
/// key, no "verdict"); 2 adds "format_version", "verdict" and the execution's volume fields;
/// 3 adds "goals" (where the phase goals came from, and the perceived anchors with their errors).
/// Optional blocks inside a version (perception.in_loop, perception.unknown) are written only
/// where they apply and read as absent otherwise, so they keep the version.
/// from_json reads all three; a version 1 file gets its verdict computed from its contents.
#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/robot/backhoe.h"
#include "planners/planner.h"

namespace backhoe {

/// The one failure taxonomy of a trial (ARCHITECTURE.md, "Metrics every trial records"); the
/// enumerators' order is the order of the "failure mode ENUM" values in the .log and results.db.
enum class TrialFailure {
  kNone,
  kNoPlan,
  kTimeout,
  kCollision,
  kTilt,
  kSpill,
  kTracking,
  kEmptyBucket,
  kNotDelivered,  ///< a dump phase's target got too little of the load (FailureThresholds)
};
/// "none", "no plan", "timeout", "collision", "tilt", "spill", "tracking", "empty bucket",
/// "not delivered".
const char* to_string(TrialFailure failure);
/// Every value's text, in enum order.
const std::vector<std::string>& trial_failure_names();
/// The failure named `text` ("no plan" or "no_plan", "empty bucket" or "empty_bucket"; core/sim's
/// to_string(FailureMode) names map here); nullopt for a name outside the taxonomy.
std::optional<TrialFailure> parse_trial_failure(const std::string& text);

/// A phase constraint the planned path violated (core/constraints' ConstraintEvaluation).
struct ConstraintViolation {
  std::string constraint;  ///< "bucket_angle_band", "min_clearance", "no_go_zone:<name>", ...
  std::string unit;        ///< "rad", "rad/s", "rad/s^2" or "m"
  double max_violation = 0.0;
  double violation_integral = 0.0;                                           ///< [unit * s]
  double first_violation_time_s = std::numeric_limits<double>::quiet_NaN();  ///< phase time
};

/// One phase of the task as the runner planned and scored it. Three stages: not attempted (an
/// earlier phase failed; `attempted` false), attempted without an exact solution (`status`,
/// `message` and the planner's statistics), and planned (`planned` true: the path's scores).
struct PhaseResult {
  std::string name;
  std::string kind;  ///< "dig", "carry", "dump" or "return"
  bool loaded = false;
  std::vector<std::string> constraints;
  Eigen::Vector4d start_q = Eigen::Vector4d::Zero();  ///< [rad]
  TaskPose goal;                                      ///< in the base frame B
  bool attempted = false;
  PlannerStatus status = PlannerStatus::kUnknown;  ///< meaningful when attempted
  std::string message;
  // Attempted:
  uint64_t seed = 0;
  double planning_time_s = 0.0;
  double planning_cpu_s = 0.0;  ///< CPU time of the planning thread [s] (PlannerStats)
  uint64_t collision_checks = 0, graph_states = 0, iterations = 0;
  std::map<std::string, double> properties;  ///< the planner's, "name TYPE" (PlannerStats)
  // Planned (status is an exact solution):
  bool planned = false;
  double duration_s = 0.0;
  double path_length_rad = 0.0;
  double solution_smoothness = 0.0;  ///< OMPL's smoothness of the path resampled every 0.1 s
  Eigen::Vector4d end_q = Eigen::Vector4d::Zero();
  TaskPose reached;
  double goal_error_m = 0.0, goal_psi_error_rad = 0.0;
  bool collision_free = true;  ///< the dense check against the exact scene
  double first_collision_t_s = std::numeric_limits<double>::quiet_NaN();  ///< phase time
  std::string first_collision_reason;
  double min_clearance_m = std::numeric_limits<double>::infinity();
  double max_joint_rate_ratio = 0.0;  ///< max |qd_j| / velocity limit_j
  std::vector<ConstraintViolation> constraint_violations;
  double max_band_violation_rad = 0.0;
};

/// The perceived map as it stood at one instant of an in-loop run (InLoopMapping).
struct MapState {
  std::string phase;  ///< the phase planned on it; empty for the map at the end of the run
  int frames = 0;     ///< frames fused into it so far, the scan's included
  uint64_t occupied_voxels = 0;
  double map_iou = 0.0, precision = 0.0, recall = 0.0;  ///< against the ground truth
};

/// Perception in the loop (`run --in-loop-hz`): frames taken while the arm works, at the sensor
/// rate from the simulated arm's joint states, fused into the scan's map; each phase planned on
/// the map as it stood when the phase started.
struct InLoopMapping {
  double frame_hz = 0.0;      ///< sensor rate [Hz] of trajectory time
  int frames = 0;             ///< frames fused while the arm worked (the scan's not counted)
  double time_s = 0.0;        ///< the pipeline's CPU time over them, arm clearing included [s]
  double sensor_sim_s = 0.0;  ///< simulating the rig for them (ray casting): not the robot's [s]
  double map_update_s = 0.0;  ///< the planning world rebuilt from the octree at each phase [s]
  /// Voxels freed because the arm filled them (MapFusion::clear_arm: at every frame and at each
  /// phase's start), counted each time.
  uint64_t arm_cleared_voxels = 0;
  /// Execution monitoring (`run --monitor`): the stops (the rest of the executing phase became
  /// invalid on the updated map), the replans from them, the time the stops took [s of
  /// trajectory] and the replans' planning time [s].
  int stops = 0, replans = 0;
  double stop_time_s = 0.0, replan_time_s = 0.0;
  std::vector<MapState> phases;  ///< the map each planned phase was planned on, in order
  MapState end;                  ///< the map at the end of the run
  /// The whole cycle computed, start to end: the scan's perception, every phase's planning,
  /// the Bullet execution and the in-loop frames [s wall]; and the executed cycle time
  /// (scan included) over it (above 1: faster than real time).
  double wall_s = 0.0;
  double real_time_factor = 0.0;
};

/// The perceived map the planners planned on (map source "perceived").
/// A perceived map's unknown-space policy other than free (`run --unknown`): what it made of the
/// cells no sensor saw in the map the first phase is planned on (core/perception/unknown_space.h).
struct UnknownSpaceResult {
  std::string policy;            ///< "occupied" or "near-arm"
  uint64_t added_voxels = 0;     ///< unknown cells made obstacles
  uint64_t terrain_voxels = 0;   ///< of those, labelled terrain (the dig zones' soil)
  uint64_t volume_voxels = 0;    ///< cells of the mapped volume (reach cylinder) above the ground
  uint64_t unknown_voxels = 0;   ///< of those, unknown in the map
  uint64_t arm_free_voxels = 0;  ///< of those, kept free as the arm's own volume over the scan
  uint64_t outside_band_voxels = 0;  ///< near-arm: of those, left free outside the band
  double volume_radius_m = 0.0;      ///< the reach cylinder's radius about the swing axis [m]
  double volume_top_m = 0.0;         ///< and its top [m]
  /// near-arm: the task's swing sector (directions about the swing axis in W) and its band.
  double sector_from_deg = 0.0, sector_to_deg = 0.0, band_m = 0.0;
  double time_s = 0.0;  ///< finding the cells [s]
};

struct PerceptionResult {
  double time_s = 0.0;  ///< the pipeline's CPU time over every frame [s]
  double map_iou = 0.0, precision = 0.0, recall = 0.0;
  uint64_t occupied_voxels = 0, robot_leak_voxels = 0;
  std::vector<std::string> warnings;
  /// The scan before the task: frames fused into the map (1: one frame at the start pose) and
  /// the time the machine takes to make the sweep (0 for one frame) [s].
  int scan_frames = 1;
  double scan_time_s = 0.0;
  /// In-loop runs only: the frames fused while the arm worked (the fields above are the map
  /// after the scan, which the first phase is planned on).
  std::optional<InLoopMapping> in_loop;
  /// With `run --unknown occupied` or `near-arm` only (absent: free).
  std::optional<UnknownSpaceResult> unknown;
};

/// One anchor a perceived-goals trial aimed at: where the semantics put it and where the scene
/// has it (the truth, used for nothing but this score), in W [m].
struct GoalAnchorResult {
  std::string name;  ///< "pile.top", "truck.rim_center", ...
  Eigen::Vector3d perceived_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d truth_W = Eigen::Vector3d::Zero();
  double error_m = 0.0;  ///< |perceived - truth|
};

/// The phase goals of a trial with `run --goals perceived`: set from the semantics of the
/// perceived map. `failure` is why they could not be (an object the task needs not found):
/// such a trial plans nothing and fails ("no plan") with that reason.
struct PerceivedGoalsResult {
  std::vector<GoalAnchorResult> anchors;  ///< every anchor the task uses but robot.base, found
  std::string failure;                    ///< empty when every anchor was found
  std::vector<std::string> warnings;      ///< the segmentation's
  double time_s = 0.0;                    ///< the segmentation's CPU time [s]
};

/// A contact of the arm seen by the Bullet harness (core/sim's SimContact).
struct ExecutedContact {
  double t_s = 0.0;
  std::string robot_link, other;
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();
  double depth_m = 0.0;
};

/// The joined trajectory executed in the Bullet harness (core/sim's ExecutionReport, the
/// harness settings and the derived productivity). Volumes are bulk soil volumes [m^3].
struct TrialExecution {
  double spill_fraction = 0.0, delivered_fraction = 0.0;
  double fill_factor = 0.0;  ///< dig runs; 0 for a run that dug nothing
  double cut_volume_m3 = 0.0, in_bucket_volume_m3 = 0.0, spilled_volume_m3 = 0.0;
  double delivered_volume_m3 = 0.0, left_volume_m3 = 0.0;
  /// Delivered volume per hour of cycle time [m^3/h]; 0 when the cycle took no time.
  double productivity_m3_h = 0.0;
  double max_tilt_violation_rad = 0.0, tilt_violation_integral_rad_s = 0.0;
  double tracking_rms_rad = 0.0, tracking_max_rad = 0.0;
  Eigen::Vector4d tracking_max_joint_rad = Eigen::Vector4d::Zero();
  Eigen::Vector4d tracking_max_time_s = Eigen::Vector4d::Zero();
  Eigen::Vector4d saturation_fraction = Eigen::Vector4d::Zero();
  Eigen::Vector4d peak_torque_ratio = Eigen::Vector4d::Zero();
  double cycle_time_s = 0.0, energy_j = 0.0;
  double min_clearance_m = std::numeric_limits<double>::infinity();
  bool executed_collision = false;
  TrialFailure failure = TrialFailure::kNone;
  std::vector<ExecutedContact> contacts;
  int particle_count = 0;
  std::string soil_start = "none";  ///< "filled", "soil" (or "dig_pile") or "none"
  /// The bucket started empty and dug the soil of the dig site (core/sim's SoilStart::kSoil,
  /// spelt as soil_start_from_string reads it): the run has a fill factor.
  bool dug_soil() const { return soil_start == "soil" || soil_start == "dig_pile"; }
  int pile_particle_count = 0;
  std::string dig_site;
  double particle_radius_m = 0.0, simulated_time_s = 0.0;
  int64_t steps = 0;
  uint64_t seed = 0;
  double time_step_s = 0.0;
  int solver_iterations = 0;
  bool hydraulics = false;
  double wall_time_s = 0.0;  ///< not part of the report: it differs between runs
  /// Thread CPU time of the execution [s] (perception and planning in the loop not included),
  /// and the real-time factor: simulated_time_s over it. Like wall_time_s, not part of the report.
  double cpu_time_s = 0.0;
  double real_time_factor = 0.0;
  /// That CPU time by stage [s] (core/sim's ExecutionProfile: "setup", "physics", "soil",
  /// "control", "contacts", "clearance", "particles", "loop"), and the clearance samples computed
  /// with FCL and skipped by their lower bound ("clearance_queries", "clearance_skipped").
  std::map<std::string, double> cpu_profile_s;
};

/// A moving scene obstacle in one trial (issue 20: a worker walking into the swing path, to test
/// what monitoring and reactive avoidance are for): when it started, what the execution monitor
/// did about it and how near the executed arm came. A monitor stop counts as caused by it when a
/// contact of the invalid configuration on the map lies within `stop_margin_m` of where the
/// obstacle was at that frame (core/scene/obstacle_motion.h: distance_to_obstacle).
struct MovingObstacleResult {
  std::string name, category;
  double start_s = 0.0;    ///< its motion's start on the task clock, drawn from the trial seed [s]
  double arrival_s = 0.0;  ///< when it stands at its path's end [s]
  double stop_margin_m = 0.0;
  int stops = 0;                                                     ///< monitor stops it caused
  double first_stop_t_s = std::numeric_limits<double>::quiet_NaN();  ///< trajectory time [s]
  int replans = 0;                                                   ///< replans from those stops
  int replans_solved = 0;  ///< of them, with an exact solution
  /// The Bullet run happened (as far as it went: an in-loop run whose replan failed stops there);
  /// the fields below are measured in it.
  bool executed = false;
  /// Smallest distance between the simulated arm and the obstacle where it was [m] (0: contact;
  /// core/sim's MovingObstacleTrack) and the trajectory time of it [s].
  double min_distance_m = std::numeric_limits<double>::infinity();
  double min_distance_t_s = std::numeric_limits<double>::quiet_NaN();
  bool executed_through = false;  ///< the arm touched it in Bullet (a contact named after it)
  double first_contact_t_s = std::numeric_limits<double>::quiet_NaN();
  /// The arm's largest joint speed at that contact [rad/s]: near 0, the obstacle walked into an
  /// arm at rest (a stop that came in time for the arm, not for the one walking).
  double contact_arm_speed_rad_s = std::numeric_limits<double>::quiet_NaN();
  /// "executed_through" (a contact), "avoided" (stopped for it, replanned with a solution, no
  /// contact), "stopped" (stopped for it, no solved replan, no contact), "clear" (never stopped
  /// for it, no contact) or "not_executed".
  std::string outcome() const;
};

/// Spill fraction above which a trial is flagged (a "spill" failure) by default.
constexpr double kDefaultSpillThreshold = 0.05;

/// Why a trial counts as failed: computed once, by compute_verdict, from the types.
struct Verdict {
  /// The database's one failure mode: the harness's when the trial was executed, else timeout or
  /// no plan for a phase without an exact solution, else collision for a planned path that hits
  /// the true scene, else none.
  TrialFailure failure_mode = TrialFailure::kNone;
  /// Every mode that applies, in taxonomy order: phases without a plan (no plan, timeout), a
  /// colliding planned path, a planned path outside its bucket-angle band (tilt), a spill above
  /// the threshold and the harness's own failure mode. Other violated constraints (clearance,
  /// joint limits, no-go zones) are findings but do not make a trial failed.
  std::vector<TrialFailure> modes;
  /// One line per finding, naming the phase, the time and the value ("carry: bucket angle up to
  /// 12.3 deg outside its band from t = 4.20 s").
  std::vector<std::string> findings;
  bool failed() const { return !modes.empty(); }
  /// The caption: the modes ("no failure" when none) and the first three findings.
  std::string reason() const;
};

constexpr int kTrialResultFormatVersion = 3;

/// result.json of `backhoe-bench run`.
struct TrialResult {
  int format_version = kTrialResultFormatVersion;
  std::string backhoe_bench_version;
  std::string scene_name, scene_file, robot_name, robot_file, task;
  std::string planner;
  std::map<std::string, std::string> planner_params;  ///< ParamSet values as text
  std::string collision_backend;                      ///< the planning world's name
  double map_resolution_m = 0.0;                      ///< 0 without a map backend
  std::string map_source = "none";                    ///< "none", "oracle" or "perceived"
  std::optional<PerceptionResult> perception;
  std::string goal_source = "scene";                    ///< "scene" or "perceived" (`run --goals`)
  std::optional<PerceivedGoalsResult> perceived_goals;  ///< with goal_source "perceived"
  uint64_t seed = 0;
  double time_limit_s = 0.0;      ///< per phase, wall clock [s]
  double cpu_time_limit_s = 0.0;  ///< per phase, thread CPU time [s]; 0: none
  uint64_t check_limit = 0;       ///< per phase, collision checks; 0: none
  bool solved = false;            ///< every phase planned (exact solution)
  bool path_valid = false;        ///< and the joined path passed the dense check
  double planning_time_s = 0.0;
  double planning_cpu_s = 0.0;  ///< CPU time of the phases' planning [s], summed
  /// The planner's setup before the first phase [s] (Planner::setup: learned models, the
  /// world's obstacle field), not in any planning time.
  double setup_time_s = 0.0;
  double cycle_time_s = 0.0;  ///< of the joined planned path
  std::vector<PhaseResult> phases;
  std::vector<std::pair<std::string, double>> perturbation;  ///< sampled offsets, by name
  /// The perturbation spec (bench/trial/perturbation_json.h), so `execute --phases`
  /// rebuilds the perturbed scene.
  nlohmann::json perturbation_spec = nlohmann::json::object();
  std::string trajectory_file, executed_file, particles_file;  ///< names in the trial folder
  std::optional<TrialExecution> execution;
  std::vector<MovingObstacleResult> moving_obstacles;  ///< in scene order; "moving_obstacles"
  Verdict verdict;

  /// The first attempted phase without an exact solution's status, else kExactSolution (also
  /// for a trial without phases).
  PlannerStatus status() const;
};

/// The verdict of a trial from its phases and execution (see Verdict). An arm that touched a
/// moving obstacle is a collision even when the run stopped unsolved (no execution record).
Verdict compute_verdict(const TrialResult& result, double spill_threshold = kDefaultSpillThreshold);

nlohmann::json to_json(const TrialResult& result);
nlohmann::json to_json(const TrialExecution& execution);
/// Throws std::invalid_argument naming `source` and the key for a document that is not a trial
/// result (no "phases" array, a value of the wrong type, an unknown status or failure mode, a
/// format_version newer than this build's).
TrialResult trial_result_from_json(const nlohmann::json& j, const std::string& source);
TrialExecution trial_execution_from_json(const nlohmann::json& j, const std::string& source);

/// result.json in `trial_dir`, read and decoded; throws std::runtime_error naming the file when it
/// is missing or malformed.
TrialResult read_trial_result(const std::string& trial_dir);
/// Writes `result` as <trial_dir>/result.json (temporary file and rename).
void write_trial_result(const std::string& trial_dir, const TrialResult& result);

}  // namespace backhoe
