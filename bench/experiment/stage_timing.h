#pragma once
/// @file
/// Where an experiment's trials spent their CPU time, by stage, from the finished trial folders:
/// the process's CPU time (status.json "cpu_s", from the runner's rusage), the planners' clocks
/// and the perception pipeline's (result.json), and the execution's CPU time by stage (result.json
/// "execution": "cpu_time_s", "cpu_profile_s"). What is left is the rest of the trial: loading,
/// building the collision worlds, validating the planned path on the exact scene, writing.
#include <cstddef>
#include <filesystem>
#include <map>
#include <string>

namespace backhoe {

struct StageTiming {
  size_t trials = 0;          ///< finished trials with a status.json that has cpu_s
  double cpu_s = 0.0;         ///< their processes' CPU time [s]
  double planning_s = 0.0;    ///< the planners' own clocks, every phase [s of wall time]
  double setup_s = 0.0;       ///< the planners' setup before the first phase [s of wall time]
  double perception_s = 0.0;  ///< the perception pipeline [s of CPU time]
  size_t executed = 0;        ///< trials executed in Bullet
  double execution_s = 0.0;   ///< their execution [s of CPU time]
  double simulated_s = 0.0;   ///< simulated time of those executions [s]
  /// The execution's CPU time by stage [s] (core/sim's ExecutionProfile names).
  std::map<std::string, double> execution_stages;
};

/// Adds up every trial folder in `trials_dir` (a folder without status.json or with a result.json
/// that does not read is left out).
StageTiming stage_timing(const std::filesystem::path& trials_dir);

/// Per-trial means, one line per stage: "CPU per trial: 7.1 s; planning 1.2 s (wall), ...".
std::string stage_timing_text(const StageTiming& timing);

}  // namespace backhoe
