#pragma once
/// @file
/// One benchmark trial: load the scene and robot, sequence the task, plan every phase with one
/// planner, check the joined path densely against the exact scene, and write the results
/// (result.json, trajectory.csv, report.md) into the output folder, atomically.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "bench/trial/collision_choice.h"
#include "core/perception/unknown_policy.h"
#include "core/scene/perturbation.h"

namespace backhoe {

/// The largest planning time limit per phase [s] (`run --time-limit`, an experiment's
/// time_limit): above an hour a hung planner would hold its trial for days.
constexpr double kMaxPhaseTimeLimitS = 3600.0;
/// Above this many cells of a map backend's grid (the scene's bounds over the voxel size cubed)
/// `run` refuses unless `force`: the distance field and the octree would need gigabytes.
constexpr double kMaxMapCells = 5.0e7;
/// The fastest sensor rate of perception in the loop (`run --in-loop-hz`) [Hz]: a frame every
/// other step of the harness's 120 Hz physics.
constexpr double kMaxInLoopHz = 60.0;

/// Refuses (std::invalid_argument naming `flag`, the value, the scene's bounds and the cell
/// count) a map of `scene` at `resolution_m` whose grid over the scene's bounds would have more
/// than kMaxMapCells cells, unless `force`.
void check_map_cells(const Scene& scene, double resolution_m, bool force, const std::string& flag);

/// `run --backend TEXT` as typed; throws std::invalid_argument naming the flag, the text and the
/// backends there are.
CollisionBackend parse_backend_flag(const std::string& text);
/// `run --map-source TEXT` with that backend; throws std::invalid_argument naming the flag, the
/// text and what is expected (fast-exact takes the oracle map only).
MapSource parse_map_source_flag(const std::string& text, CollisionBackend backend);
/// `--goals`: scene or perceived; throws std::invalid_argument naming the flag otherwise.
GoalSource parse_goals_flag(const std::string& text);
/// `--unknown`: free, occupied or near-arm; throws std::invalid_argument naming the flag
/// otherwise.
UnknownPolicy parse_unknown_flag(const std::string& text);

struct RunOptions {
  std::string scene_file;
  std::string planner;
  uint64_t seed = 0;
  std::string out_dir;
  std::string task;            ///< empty: the scene's first task
  double time_limit_s = 10.0;  ///< wall clock per phase [s] (a safety net with a budget below)
  /// Load-independent budgets per phase (Termination in planners/planner.h): thread CPU time
  /// [s] and collision checks; 0: none.
  double cpu_time_limit_s = 0.0;
  uint64_t check_limit = 0;
  std::vector<std::pair<std::string, std::string>> params;
  double check_dt_s = 0.01;  ///< sample period of the independent path check
  /// Collision backend the planners plan against (bench/trial/collision_choice.h): exact (FCL on
  /// the scene meshes), fast (spheres against a distance field), fast-exact or octree
  /// (fcl::OcTree); the map backends use a map of `map_resolution_m` from `map_source`.
  /// The independent check and the constraint scores always use the exact scene.
  CollisionBackend backend = CollisionBackend::kExact;
  double map_resolution_m = 0.1;
  /// Execute the joined trajectory in the Bullet harness when every phase solved (core/sim):
  /// result.json gets "execution", the folder executed.csv and particles.csv.
  bool execute = true;
  /// Build a map above kMaxMapCells (`run --force`).
  bool force = false;
  bool hydraulics = false;  ///< with the hydraulic actuator model
  /// A dig run: the execution starts with a soil bed at the dig site and an empty bucket, and
  /// measures the fill factor (SoilStart::kDigPile in core/sim).
  bool dig_pile = false;
  /// Export a failed trial (its Verdict has a failure mode; bench/trial/failure_export.h) into
  /// <out_dir>/failure/: meshes, manifest.json and viewer.html. `failure_export_slots` bounds the
  /// exports of an experiment whose trials run as separate processes (acquire_export_slot in
  /// bench/trial/failure_export.h): at most `max_failure_exports` per folder; empty: no bound.
  bool export_failures = true;
  std::string failure_export_slots;
  int max_failure_exports = 10;
  /// Folder of collision-world parts shared by the trials of a run (bench/trial/world_cache.h:
  /// the oracle voxel map per distinct scene content); empty: every trial builds its own.
  /// Results are the same either way.
  std::string world_cache_dir;
  /// Where the map backends' map comes from: oracle (voxelised from the scene) or
  /// perceived (one frame of the sensor rig at the initial pose through the perception
  /// pipeline, sensor noise from derive_seed(seed, "perception"); its OctoMap is the map, and
  /// result.json records the perception time and the map's IoU against the ground truth).
  MapSource map_source = MapSource::kOracle;
  /// Perceived maps: a swing sweep of this many degrees about the start pose before the task
  /// (core/perception swing_sweep), `scan_frames` frames fused into the map; 0: one frame at
  /// the start pose. The sweep's duration is recorded (perception.scan_time_s) and counted in
  /// the planned and the executed cycle time (the machine spends it before the task).
  double scan_sweep_deg = 0.0;
  int scan_frames = 12;
  /// Perceived maps, executed trials: perception in the loop. Each phase is planned when it
  /// starts, on the map as it stands then, and executed in the one Bullet simulation (planned
  /// from the previous phase's planned end, which the reference passes through); while a phase
  /// executes the rig takes a frame every 1 / in_loop_hz s of trajectory time at the simulated
  /// arm's joint state, self-filtered there and fused into the scan's OctoMap (noise from
  /// derive_seed(seed, "perception.loop.<n>")). result.json records perception.in_loop. 0: off
  /// (plan every phase first, then execute the joined path).
  double in_loop_hz = 0.0;
  /// With in_loop_hz: execution monitoring. At every frame the rest of the executing phase is
  /// checked on the updated map; where it has become invalid the arm stops (decelerating along
  /// the path at the acceleration limits) and the phase is replanned from the stop on the current
  /// map. perception.in_loop counts the stops and replans and their cost.
  bool monitor = false;
  /// Where the phase goals come from: the scene file's anchors, or (kPerceived, needs
  /// map_source kPerceived) the truck, piles and trenches found by the semantics in the
  /// perceived map's fused cloud (core/perception/semantics.h); the scene's poses then only
  /// score. result.json records every perceived anchor with its error ("goals"); a trial whose
  /// task needs an object that was not found fails with that reason, nothing planned.
  GoalSource goals = GoalSource::kScene;
  /// Perceived maps: what the planners' map makes of the cells no sensor saw
  /// (core/perception/unknown_space.h): free (as before), occupied in the arm's reach cylinder,
  /// or occupied only in the task's swing sector (near-arm); the arm's own volume over the scan
  /// stays free, the dig zones' soil diggable. result.json records perception.unknown.
  UnknownPolicy unknown = UnknownPolicy::kFree;
  /// MotionBenchMaker-style scene variation drawn from the trial seed before anything else;
  /// the sampled offsets are recorded in result.json ("perturbation").
  PerturbationSpec perturbation;
};

struct TrialSummary {
  bool solved = false;      ///< every phase planned (exact solution)
  bool path_valid = false;  ///< and the joined path passed the dense check
  std::string result_file;
  std::string text;  ///< human-readable table printed by the CLI
};

/// Runs the trial. Bad input (missing files, invalid scene, unknown planner or parameter, an
/// unwritable output folder) throws with a message naming the file or value; in that case no
/// result file is written. Planner failures are results, not exceptions.
TrialSummary run_trial(const RunOptions& options);

}  // namespace backhoe
