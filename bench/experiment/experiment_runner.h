#pragma once
/// @file
/// The experiment runner: executes every trial of an expanded experiment
/// (bench/experiment/experiment_spec.h) as a child process (`backhoe-bench run ...`) with memory,
/// CPU and wall-clock limits, so a crash or a hang is recorded and the experiment goes on, then
/// rebuilds the results (bench/results/results_writer.h).
#include <iosfwd>
#include <string>

#include "bench/experiment/experiment_spec.h"

namespace backhoe {

struct RunnerOptions {
  std::string out_dir;
  int jobs = 1;
  int shard_k = 1;
  int shard_n = 1;
  /// The binary that runs a trial (`<exe> run ...`); /proc/self/exe by default.
  std::string exe = "/proc/self/exe";
  bool progress_bar = true;  ///< drawn only when stderr is a terminal
  /// Run an experiment larger than kMaxTrialsUnforced trials (`--force`).
  bool force = false;
  /// The folder holds another experiment (or a corrupt experiment.json): discard its trials and
  /// results and start over (`--restart`). Without it that is an error naming the differences.
  bool restart = false;
};

/// Above this many trials in the shard the runner refuses unless RunnerOptions::force (the
/// estimate is printed either way).
constexpr size_t kMaxTrialsUnforced = 100000;

/// Exit statuses of `backhoe-bench experiment` (README, "Experiments and reports").
constexpr int kExperimentAllOk = 0;      ///< every trial of the shard finished and ended ok
constexpr int kExperimentNotAllOk = 1;   ///< every trial finished, some crashed / timed out / ...
constexpr int kExperimentBadInput = 2;   ///< bad input; nothing run
constexpr int kExperimentSigint = 130;   ///< interrupted by SIGINT (128 + 2); resume to finish
constexpr int kExperimentSigterm = 143;  ///< interrupted by SIGTERM (128 + 15); resume to finish

/// Signals that end a trial from outside (the kernel's OOM killer, an operator's kill): a trial
/// ended by one is recorded "crashed" with `external_signal` in status.json and run again on
/// resume. SIGSEGV, SIGABRT, SIGBUS, SIGFPE, SIGILL are the trial's own crash and are kept.
bool is_external_signal(int signal);

/// How a trial's process ended; status.json's "outcome" is its text (to_text).
enum class ProcessOutcome { kOk, kCrashed, kTimeout, kOutOfMemory, kError };

/// "ok", "crashed", "timeout", "out_of_memory" or "error".
std::string to_text(ProcessOutcome outcome);

/// How a finished trial ended, as the parent saw it.
struct TrialOutcome {
  ProcessOutcome outcome = ProcessOutcome::kOk;
  int exit_code = 0;
  int signal = 0;
  double wall_s = 0.0;
  double cpu_s = 0.0;  ///< the process's user + system CPU time [s] (rusage)
  double max_rss_mb = 0.0;
  std::string message;           ///< the last lines of the child's stderr when it did not end "ok"
  bool external_signal = false;  ///< ended by a signal from outside (is_external_signal)
};

/// Runs the trials of the shard that have not finished yet (a trial is finished when its
/// folder holds status.json, written last and atomically, and it was not ended by an external
/// signal), `jobs` at a time, then rebuilds the results (OMPL .log files, results.db,
/// summary.json) from every finished trial folder. The folder is locked while it runs
/// (core/io/folder_lock.h) and its experiment.json holds the experiment's identity
/// (bench/results/experiment_identity.h): a folder of another experiment is refused.
/// Returns one of the kExperiment* exit statuses. Throws std::invalid_argument on bad options or
/// another experiment's folder, std::runtime_error when the folder is locked or unwritable.
int run_experiment(const ExperimentSpec& spec, const RunnerOptions& options, std::ostream& out);

}  // namespace backhoe
