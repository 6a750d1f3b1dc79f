#pragma once
/// @file
/// A trial's execution in the Bullet harness (core/sim), as `run` (the joined trajectory of a
/// solved trial) and `execute` (a trajectory file) both do it: the execution phases from the
/// planned phases, the typed TrialExecution from the harness's report, and the files.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "bench/trial/trial_result.h"
#include "core/scene/scene.h"
#include "core/sim/execution.h"

namespace backhoe {

/// The execution phases from a trial's planned phases ("kind", "loaded", "constraints",
/// "duration_s"), laid end to end from t = 0; bands from the scene's constraints, bucket-terrain
/// contact allowed while digging; a dump phase delivers to the object its goal in the scene's
/// task `task` is anchored on (the truck, or a spoil pile). Throws std::invalid_argument naming
/// `source` and the phase for a phase that was not planned or has an unknown kind.
std::vector<ExecutionPhase> execution_phases(const Scene& scene, const std::string& task,
                                             const std::vector<PhaseResult>& phases,
                                             const std::string& source);

/// The trial's view of an execution: every ExecutionReport field, the harness settings, and the
/// volumes and productivity where core/sim reports them (0 otherwise).
TrialExecution trial_execution(const ExecutionResult& result, const SimSettings& settings,
                               uint64_t seed);
/// Counts a scan made before the task (`run --scan-sweep`: the machine swings and looks before
/// it digs) in the execution's cycle time, and the productivity over that longer cycle.
void count_scan_in_cycle(double scan_time_s, TrialExecution* execution);
/// executed.csv (Trajectory::write_csv format) and particles.csv (t,id,x,y,z,state) in `dir`,
/// each through a temporary file and a rename.
void write_execution_files(const std::filesystem::path& dir, const ExecutionResult& result);
/// One line for report.md.
std::string execution_summary_line(const TrialExecution& execution);

}  // namespace backhoe
