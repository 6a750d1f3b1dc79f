#include "bench/results/summary.h"

#include "bench/results/trial_records.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace backhoe {
namespace {

using json = nlohmann::json;

double median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}
double mean(const std::vector<double>& v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}
std::string cell(double v, int digits, const char* suffix = "") {
  if (!std::isfinite(v)) return "-";
  std::ostringstream os;
  os << std::fixed << std::setprecision(digits) << v << suffix;
  return os.str();
}

std::optional<double> finite(double v) {
  return std::isfinite(v) ? std::optional<double>(v) : std::nullopt;
}

double finite_or_zero(double v) { return std::isfinite(v) ? v : 0.0; }

// Per (experiment, planner): rates over its runs, execution figures over its executed runs.
GroupSummary summarize(const OmplLogExperiment& e, const OmplLogPlanner& p) {
  std::vector<double> times, cpu_times, setups, spill, tilt, cycle, fill, delivered, spilled,
      productivity;
  double solved = 0, valid = 0, exec_ok = 0;
  GroupSummary g;
  g.experiment = e.name;
  g.planner = p.name;
  g.runs = p.runs.size();
  for (size_t i = 0; i < p.runs.size(); ++i) {
    const auto& run = p.runs[i];
    auto get = [&](const char* k) {
      const auto it = run.find(k);
      return it == run.end() ? 0.0 : it->second.value.value_or(0.0);
    };
    solved += get("solved BOOLEAN");
    valid += get("solved BOOLEAN") * get("path valid BOOLEAN");
    if (!p.has_result[i]) ++g.crashed_or_timeout;
    if (get("solved BOOLEAN") > 0) {
      times.push_back(get("time REAL"));
      if (run.count("cpu time REAL")) cpu_times.push_back(get("cpu time REAL"));
      setups.push_back(get("setup time REAL"));
    }
    if (!p.executions[i]) continue;
    const TrialExecution& x = *p.executions[i];
    ++g.executed_runs;
    exec_ok += x.failure == TrialFailure::kNone ? 1.0 : 0.0;
    // As the database records them: a figure the harness could not compute counts as 0.
    spill.push_back(finite_or_zero(x.spill_fraction));
    tilt.push_back(finite_or_zero(x.max_tilt_violation_rad) * 180.0 / M_PI);
    cycle.push_back(finite_or_zero(x.cycle_time_s));
    delivered.push_back(finite_or_zero(x.delivered_volume_m3));
    spilled.push_back(finite_or_zero(x.spilled_volume_m3));
    productivity.push_back(finite_or_zero(x.productivity_m3_h));
    if (x.dug_soil()) {
      ++g.dig_runs;
      fill.push_back(finite_or_zero(x.fill_factor));
    }
  }
  const double n = static_cast<double>(p.runs.size());
  g.solved_rate = solved / n;
  g.path_valid_rate = valid / n;
  if (g.executed_runs) g.execution_success_rate = exec_ok / n;
  g.median_time_s = finite(median(times));
  // Only when every solved run has it (a log written before it has none).
  if (cpu_times.size() == times.size()) g.median_cpu_s = finite(median(cpu_times));
  g.median_setup_s = finite(median(setups));
  g.mean_spill_fraction = finite(mean(spill));
  g.mean_max_tilt_violation_deg = finite(mean(tilt));
  g.median_cycle_time_s = finite(median(cycle));
  g.mean_fill_factor = finite(mean(fill));
  g.mean_delivered_volume_m3 = finite(mean(delivered));
  g.mean_spilled_volume_m3 = finite(mean(spilled));
  g.mean_productivity_m3_h = finite(mean(productivity));
  return g;
}

std::string optional_cell(const std::optional<double>& v, int digits, const char* suffix = "") {
  return cell(v ? *v : std::numeric_limits<double>::quiet_NaN(), digits, suffix);
}

json optional_json(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }

}  // namespace

namespace {

// A Markdown table: the header, its separator, one line per row of cells.
std::string markdown_table(const std::vector<std::string>& header,
                           const std::vector<std::vector<std::string>>& rows) {
  std::ostringstream table;
  std::string separator;
  for (const std::string& h : header) {
    table << "| " << h << " ";
    separator += "|---";
  }
  table << "|\n" << separator << "|\n";
  for (const std::vector<std::string>& row : rows) {
    for (const std::string& c : row) table << "| " << c << " ";
    table << "|\n";
  }
  return table.str();
}

}  // namespace

std::string summary_table(const std::vector<GroupSummary>& groups) {
  std::vector<std::vector<std::string>> rows;
  for (const GroupSummary& g : groups) {
    rows.push_back({g.experiment, g.planner, std::to_string(g.runs),
                    cell(100.0 * g.solved_rate, 0, "%"), cell(100.0 * g.path_valid_rate, 0, "%"),
                    g.execution_success_rate ? cell(100.0 * *g.execution_success_rate, 0, "%")
                                             : std::string("-"),
                    std::to_string(g.crashed_or_timeout), optional_cell(g.median_time_s, 4),
                    optional_cell(g.median_setup_s, 3), optional_cell(g.mean_spill_fraction, 3),
                    optional_cell(g.mean_max_tilt_violation_deg, 2),
                    optional_cell(g.median_cycle_time_s, 2)});
  }
  return markdown_table({"experiment", "planner", "runs", "solved", "path valid", "executed ok",
                         "crashed/timeout", "median time [s]", "median setup [s]", "mean spill",
                         "mean max tilt [deg]", "median cycle [s]"},
                        rows);
}

std::string soil_table(const std::vector<GroupSummary>& groups) {
  std::vector<std::vector<std::string>> rows;
  for (const GroupSummary& g : groups) {
    rows.push_back(
        {g.experiment, g.planner, std::to_string(g.executed_runs), std::to_string(g.dig_runs),
         optional_cell(g.mean_fill_factor, 3), optional_cell(g.mean_delivered_volume_m3, 4),
         optional_cell(g.mean_productivity_m3_h, 1), optional_cell(g.mean_spill_fraction, 3),
         optional_cell(g.mean_spilled_volume_m3, 4)});
  }
  return markdown_table(
      {"experiment", "planner", "executed", "dug soil", "mean fill factor", "delivered [m^3/cycle]",
       "productivity [m^3/h]", "mean spill", "spilled [m^3/cycle]"},
      rows);
}

std::vector<GroupSummary> summarize(const std::vector<OmplLogExperiment>& experiments) {
  std::vector<GroupSummary> out;
  for (const OmplLogExperiment& e : experiments) {
    for (const OmplLogPlanner& p : e.planners) out.push_back(summarize(e, p));
  }
  return out;
}

json to_json(const GroupSummary& g) {
  return {{"experiment", g.experiment},
          {"planner", g.planner},
          {"runs", g.runs},
          {"solved_rate", g.solved_rate},
          {"path_valid_rate", g.path_valid_rate},
          {"execution_success_rate", optional_json(g.execution_success_rate)},
          {"executed_runs", g.executed_runs},
          {"crashed_or_timeout", g.crashed_or_timeout},
          {"median_time_s", optional_json(g.median_time_s)},
          {"median_cpu_s", optional_json(g.median_cpu_s)},
          {"median_setup_s", optional_json(g.median_setup_s)},
          {"mean_spill_fraction", optional_json(g.mean_spill_fraction)},
          {"mean_max_tilt_violation_deg", optional_json(g.mean_max_tilt_violation_deg)},
          {"median_cycle_time_s", optional_json(g.median_cycle_time_s)},
          {"dig_runs", g.dig_runs},
          {"mean_fill_factor", optional_json(g.mean_fill_factor)},
          {"mean_delivered_volume_m3", optional_json(g.mean_delivered_volume_m3)},
          {"mean_spilled_volume_m3", optional_json(g.mean_spilled_volume_m3)},
          {"mean_productivity_m3_h", optional_json(g.mean_productivity_m3_h)}};
}

GroupSummary group_summary_from_json(const json& j, const std::string& where) {
  if (!j.is_object()) throw std::invalid_argument(where + ": expected an object");
  GroupSummary g;
  const auto number = [&](const char* key) -> std::optional<double> {
    const auto it = j.find(key);
    if (it == j.end() || it->is_null()) return std::nullopt;
    if (!it->is_number()) {
      throw std::invalid_argument(where + "." + key + ": " + it->dump() + " is not a number");
    }
    return it->get<double>();
  };
  const auto text = [&](const char* key) {
    const auto it = j.find(key);
    if (it == j.end() || !it->is_string()) {
      throw std::invalid_argument(where + "." + key + ": expected a string");
    }
    return it->get<std::string>();
  };
  g.experiment = text("experiment");
  g.planner = text("planner");
  g.runs = static_cast<size_t>(number("runs").value_or(0));
  g.executed_runs = static_cast<size_t>(number("executed_runs").value_or(0));
  g.crashed_or_timeout = static_cast<size_t>(number("crashed_or_timeout").value_or(0));
  g.solved_rate = number("solved_rate").value_or(0);
  g.path_valid_rate = number("path_valid_rate").value_or(0);
  g.execution_success_rate = number("execution_success_rate");
  g.median_time_s = number("median_time_s");
  g.median_cpu_s = number("median_cpu_s");
  g.median_setup_s = number("median_setup_s");
  g.mean_spill_fraction = number("mean_spill_fraction");
  g.mean_max_tilt_violation_deg = number("mean_max_tilt_violation_deg");
  g.median_cycle_time_s = number("median_cycle_time_s");
  g.dig_runs = static_cast<size_t>(number("dig_runs").value_or(0));
  g.mean_fill_factor = number("mean_fill_factor");
  g.mean_delivered_volume_m3 = number("mean_delivered_volume_m3");
  g.mean_spilled_volume_m3 = number("mean_spilled_volume_m3");
  g.mean_productivity_m3_h = number("mean_productivity_m3_h");
  return g;
}

std::vector<GroupSummary> read_summary_groups(const std::string& summary_file) {
  json j;
  try {
    j = read_json_file(summary_file);
  } catch (const std::runtime_error& e) {
    throw std::invalid_argument(std::string("compare: ") + e.what());
  }
  if (!j.is_object() || !j.contains("groups") || !j["groups"].is_array()) {
    throw std::invalid_argument("compare: " + summary_file + ": no \"groups\" array");
  }
  std::vector<GroupSummary> out;
  for (size_t i = 0; i < j["groups"].size(); ++i) {
    out.push_back(group_summary_from_json(j["groups"][i],
                                          summary_file + ": groups[" + std::to_string(i) + "]"));
  }
  return out;
}

}  // namespace backhoe
