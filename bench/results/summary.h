#pragma once
/// @file
/// summary.json's groups and the summary tables: per OMPL experiment (scene, collision setting,
/// hydraulics, dig) and planner, the success rates of its runs and the execution figures of its
/// executed runs, read from the typed trial results (bench/trial/trial_result.h).
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bench/results/ompl_log.h"

namespace backhoe {

/// One (experiment, planner) group of summary.json: what the CI compare and the summary tables
/// read. Rates are of all runs of the group; the execution figures are of its executed runs and
/// absent (null) when none was executed, the times when none solved, the fill factor when no
/// executed run dug soil (`run --dig-pile`; a run that starts filled has none).
struct GroupSummary {
  std::string experiment, planner;
  size_t runs = 0, executed_runs = 0, crashed_or_timeout = 0;
  size_t dig_runs = 0;  ///< executed runs that dug the soil of the dig site
  double solved_rate = 0.0, path_valid_rate = 0.0;
  std::optional<double> execution_success_rate, median_time_s, mean_spill_fraction,
      mean_max_tilt_violation_deg, median_cycle_time_s;
  /// Median CPU time of the planning thread over the solved runs [s] (the "cpu time" run
  /// property): unlike median_time_s it does not grow with the machine's load. Absent in
  /// summaries written before it.
  std::optional<double> median_cpu_s;
  /// Median of the planner's setup before the phases [s] (Planner::setup: learned skills, the
  /// world's obstacle field; not in median_time_s), over the solved runs.
  std::optional<double> median_setup_s;
  std::optional<double> mean_fill_factor;          ///< of the dig runs: scooped / bucket volume
  std::optional<double> mean_delivered_volume_m3;  ///< bulk soil delivered per cycle [m^3]
  std::optional<double> mean_spilled_volume_m3;    ///< bulk soil spilled per cycle [m^3]
  std::optional<double> mean_productivity_m3_h;    ///< delivered volume per hour of cycle [m^3/h]
};
nlohmann::json to_json(const GroupSummary& group);
/// Throws std::invalid_argument naming `where` and the key for a malformed group. A key an
/// older summary.json lacks reads as absent.
GroupSummary group_summary_from_json(const nlohmann::json& j, const std::string& where);
/// The groups of a summary.json; throws std::invalid_argument naming the file when it is missing
/// or malformed.
std::vector<GroupSummary> read_summary_groups(const std::string& summary_file);

/// The groups of the OMPL experiments, in their order.
std::vector<GroupSummary> summarize(const std::vector<OmplLogExperiment>& experiments);

/// Markdown tables of the groups: planning and execution (success rates, times, spill, tilt,
/// cycle), and the soil moved (fill factor, delivered and spilled m^3 per cycle, productivity).
std::string summary_table(const std::vector<GroupSummary>& groups);
std::string soil_table(const std::vector<GroupSummary>& groups);

}  // namespace backhoe
