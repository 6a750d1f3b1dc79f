#pragma once
/// @file
/// Experiments: a YAML file (scenes/experiments/*.yaml, format in scenes/experiments/README.md)
/// that crosses scenes x planners (with parameters) x collision settings (backend, map source,
/// resolution) x hydraulics x seeds at one time limit, expanded into trials in a fixed order.
/// The spec and its expansion only; bench/experiment/experiment_runner.h runs the trials.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "bench/trial/collision_choice.h"
#include "core/perception/unknown_policy.h"
#include "core/scene/perturbation.h"

namespace backhoe {

/// The ranges the experiment file's numbers are checked against where they are read (each
/// message names the key, the value, the unit and the range).
constexpr double kMinMapResolutionM = 0.01;       ///< collision resolution [m]
constexpr double kMaxMapResolutionM = 5.0;        ///< collision resolution [m]
constexpr double kMinMemoryMb = 64.0;             ///< limits.memory_mb when not 0 [MB]
constexpr double kMaxMemoryMb = 1048576.0;        ///< limits.memory_mb: 1 TiB [MB]
constexpr double kMaxTrialSeconds = 7.0 * 86400;  ///< limits.cpu_s, limits.wall_s: a week [s]
constexpr size_t kMaxSeeds = 2000000;             ///< seeds in one file
/// Trials one experiment file may expand to (the expansion is held in memory, about 0.5 kB a
/// trial). The runner has a lower cap (kMaxTrialsUnforced) above which it refuses unless told
/// --force.
constexpr size_t kMaxTrials = 2000000;

/// The map a trial plans on: backend exact (the scene meshes; map source and resolution
/// unused), octree, fast or fast-exact on an oracle or perceived map of `map_resolution_m`
/// (bench/trial/collision_choice.h).
struct CollisionSetting {
  CollisionBackend backend = CollisionBackend::kExact;
  MapSource map_source = MapSource::kOracle;
  double map_resolution_m = 0.1;
  /// A perceived map's scan before the task (`run --scan-sweep` / `--scan-frames`): a swing
  /// sweep of this many degrees, `scan_frames` frames fused into the map, its duration counted
  /// in the cycle; 0: one frame at the start pose.
  double scan_sweep_deg = 0.0;
  int scan_frames = 12;
  /// Perception in the loop (`run --in-loop-hz`): frames per second of execution fused into the
  /// perceived map, each phase planned on the map as it stands when it starts; 0: off.
  double in_loop_hz = 0.0;
  /// With in_loop: execution monitoring (`run --monitor`): stop and replan a phase whose rest
  /// has become invalid on the updated map.
  bool monitor = false;
  /// `goals: perceived` (`run --goals perceived`, a perceived map only): the phase goals from
  /// the semantics of the perceived map; kScene (the key absent): the scene file's anchors.
  GoalSource goals = GoalSource::kScene;
  /// `unknown: occupied | near-arm` (`run --unknown`, a perceived map only): what the planners'
  /// map makes of the cells no sensor saw; kFree (the key absent or free): free, as before.
  UnknownPolicy unknown = UnknownPolicy::kFree;
  /// "exact", "octree-perceived-0.1", "octree-perceived-0.1-scan180x12",
  /// "octree-perceived-0.1-scan180x12-loop2hz", "...-loop2hz-monitor", "...-goals-perceived",
  /// "...-unknown-occupied": used in trial ids and OMPL experiment names.
  std::string label() const;
};

/// One planner configuration: a registered planner name with parameter values. `label` tells
/// two configurations of the same planner apart (defaults to the name).
struct PlannerSetting {
  std::string name;
  std::string label;
  std::vector<std::pair<std::string, std::string>> params;
};

/// Per-trial limits of the child process. 0 means "derive": wall = 2 x (phases x time limit)
/// + 120 s with 4 phases assumed, CPU = wall + 10 s.
struct TrialLimits {
  double memory_mb = 4096.0;  ///< RLIMIT_AS of the child [MB]; 0 = no limit
  double cpu_s = 0.0;         ///< RLIMIT_CPU [s]
  double wall_s = 0.0;        ///< killed (process group, SIGKILL) after this [s]
};

/// The load-independent planning budget of every phase (`budget: {checks: N, cpu_s: S}`),
/// passed to each trial as `run --check-limit N --cpu-time-limit S` (Termination in
/// planners/planner.h); 0: none. With a budget, `time_limit` is only the wall-clock safety net.
struct PlanningBudget {
  uint64_t checks = 0;  ///< collision checks per phase
  double cpu_s = 0.0;   ///< thread CPU time per phase [s]
  bool any() const { return checks > 0 || cpu_s > 0.0; }
};

struct ExperimentSpec {
  std::string name;
  std::string description;
  std::string source_path;
  std::vector<std::string> scene_files;  ///< resolved paths
  std::string task;                      ///< empty: each scene's first task
  std::vector<PlannerSetting> planners;
  std::vector<CollisionSetting> collision;
  std::vector<uint64_t> seeds;
  double time_limit_s = 5.0;  ///< per phase, wall clock
  PlanningBudget budget;      ///< per phase, load-independent
  std::vector<bool> hydraulics = {false};
  /// How the bucket gets its load: "filled" (it starts full) or "soil" (it digs the cuttable
  /// soil of the dig site, `run --dig-pile`).
  std::vector<std::string> dig = {"filled"};
  bool execute = true;  ///< run the Bullet execution after planning (when the build has it)
  PerturbationSpec perturbation;
  TrialLimits limits;
  double resolved_wall_s() const;
  double resolved_cpu_s() const;
};

/// A number as trial ids, labels and the child's arguments spell it (stream default: "0.1", "5").
std::string number_text(double v);
/// A number at full precision (17 digits), for messages that tell two close values apart.
std::string full_number(double v);

/// The experiment's identity (bench/results/experiment_identity.h): the expanded specification
/// as JSON, without paths (a folder moved to another machine keeps its identity) but with a
/// digest of each scene file's contents. Throws std::invalid_argument naming a scene file that
/// cannot be read.
nlohmann::json experiment_identity(const ExperimentSpec& spec);

/// Reads and validates an experiment file. Scene paths are resolved against the file's folder,
/// then against `scenes_dir`. Planner names and parameters are checked against the registry.
/// Throws std::invalid_argument naming the file, line and value on any problem.
ExperimentSpec load_experiment(const std::string& path, const std::string& scenes_dir);

/// One trial of an experiment.
struct TrialSpec {
  size_t index = 0;  ///< position in the full expansion (the same in every shard)
  std::string id;    ///< "<scene>__<collision>__<hyd>__<planner label>__s<seed>", a folder name
  /// The OMPL experiment it belongs to: "<scene>/<collision>/<ideal|hydraulics>", with "-soil"
  /// for a dig in soil (one word, as the .log's "Experiment NAME" line is read by its last token).
  std::string experiment_key;
  std::string scene_file;
  std::string scene_stem;
  PlannerSetting planner;
  CollisionSetting collision;
  bool hydraulics = false;
  bool soil = false;  ///< a dig in soil (ExperimentSpec::dig "soil")
  uint64_t seed = 0;
};

/// Every trial in a fixed order: scene, collision setting, hydraulics, dig, planner, seed. Trial
/// ids are unique by construction (load_experiment refuses every duplicate axis value); a
/// duplicate id is a broken invariant and throws std::logic_error naming it.
std::vector<TrialSpec> expand_trials(const ExperimentSpec& spec);

/// "K/N" -> (K, N), 1 <= K <= N; throws std::invalid_argument naming the value otherwise.
std::pair<int, int> parse_shard(const std::string& text);
/// Trials of shard K of N: those whose index i satisfies i % N == K - 1 (a deterministic,
/// balanced slice that does not depend on which trials have finished).
std::vector<TrialSpec> shard_trials(const std::vector<TrialSpec>& trials, int k, int n);

}  // namespace backhoe
