#pragma once
/// @file
/// How trials map onto OMPL's benchmark model (see results_writer.h): OMPL experiments of
/// planners of runs, grouped from the trial records, and the .log of one OMPL experiment in the
/// grammar of OMPL 1.5's Benchmark::saveResultsToStream.
#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "bench/results/trial_records.h"

namespace backhoe {

/// One planner configuration (label) of an OMPL experiment and its runs (trials), in trial order.
struct OmplLogPlanner {
  std::string name;
  std::vector<std::pair<std::string, std::string>> common;  // sorted by name
  std::vector<std::map<std::string, RunValue>> runs;
  std::vector<std::string> trial_ids;
  std::vector<bool> has_result;  // the trial's process ended ok with a result.json
  /// The execution of each run in the Bullet harness (nullopt: not executed).
  std::vector<std::optional<TrialExecution>> executions;
  std::set<std::string> property_names;  // "name TYPE", sorted as OMPL sorts them
};

struct OmplLogExperiment {
  std::string name;
  std::vector<std::array<std::string, 3>> properties;  // name, TYPE, value
  /// Every property the trials of the experiment must agree on (properties, scene file, memory
  /// limit), as the first trial has them.
  std::vector<std::array<std::string, 3>> check_properties;
  /// The backhoe-bench versions that wrote the runs, joined by '+' (this build's when none).
  std::string version;
  std::string setup;
  uint64_t seed = 0;
  double time_limit_s = 0.0;
  double memory_mb = 0.0;
  size_t run_count = 0;
  double total_s = 0.0;
  std::vector<OmplLogPlanner> planners;
};

/// The OMPL experiments of the records (by trial.json "experiment_key") with their planners (by
/// "planner_label"), in the order they first appear; `experiment` is experiment.json. Throws
/// std::runtime_error naming both trials and the property when two trials of one experiment
/// disagree on an experiment property, or one label names two planners (a folder merged from
/// shards of different settings); planner parameters that differ between runs are combined.
std::vector<OmplLogExperiment> group_ompl_experiments(const std::vector<TrialRecord>& records,
                                                      const nlohmann::json& experiment);

/// The machine, as OMPL's log records it.
std::string host_name();
std::string cpu_info();

/// A value in the .log: OMPL writes doubles with enough digits to round-trip its statistics.
std::string log_value(const std::optional<double>& v, const std::string& type);

/// The .log text of one OMPL experiment.
std::string ompl_log(const OmplLogExperiment& e, const std::string& host, const std::string& date);

}  // namespace backhoe
