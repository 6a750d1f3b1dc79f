#include "bench/results/results_compare.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "bench/results/experiment_identity.h"
#include "bench/results/results_writer.h"
#include "core/io/atomic_write.h"
#include "core/io/text.h"

namespace fs = std::filesystem;

namespace backhoe {
namespace {

using json = nlohmann::json;

// The files compare reads are its input: a problem with one is bad input, named.
std::string read_input(const fs::path& p) {
  try {
    return read_text(p);
  } catch (const std::runtime_error& e) {
    throw std::invalid_argument(std::string("compare: ") + e.what());
  }
}

json read_json(const fs::path& p) {
  try {
    return read_json_file(p);
  } catch (const std::runtime_error& e) {
    throw std::invalid_argument(std::string("compare: ") + e.what());
  }
}

// The median real or CPU time (`field`: "real_time" or "cpu_time") of the first benchmark (its
// "median" aggregate with repetitions) [ns].
double calibration_ns(const json& j, const std::string& file, const char* field) {
  if (!j.contains("benchmarks") || j["benchmarks"].empty()) {
    throw std::invalid_argument("compare: " + file + ": no benchmarks in it");
  }
  const std::string first =
      j["benchmarks"][0].value("run_name", j["benchmarks"][0].value("name", ""));
  double value = NAN;
  for (const json& b : j["benchmarks"]) {
    if (b.value("run_name", b.value("name", "")) != first) continue;
    const std::string agg = b.value("aggregate_name", std::string());
    const bool use = agg == "median" || (agg.empty() && std::isnan(value));
    if (!use) continue;
    const std::string unit = b.value("time_unit", std::string("ns"));
    const double scale = unit == "ms" ? 1e6 : unit == "us" ? 1e3 : unit == "s" ? 1e9 : 1.0;
    value = b.value(field, NAN) * scale;
  }
  if (!(value > 0.0)) {
    throw std::invalid_argument("compare: " + file + ": no usable " + std::string(field));
  }
  return value;
}

std::string f(std::optional<double> v, int digits) {
  if (!v) return "-";
  std::ostringstream os;
  os << std::fixed << std::setprecision(digits) << *v;
  return os.str();
}

// --update: the current run's summary (and calibration, summary.md) become the baseline.
int update_baseline(const CompareOptions& o, const fs::path& current, const fs::path& baseline,
                    std::ostream& out) {
  fs::create_directories(baseline);
  write_atomically(baseline / "summary.json", read_input(current / "summary.json"));
  if (!o.calibration_file.empty()) {
    write_atomically(baseline / "calibration.json", read_input(o.calibration_file));
  }
  if (fs::is_regular_file(current / "summary.md")) {
    write_atomically(baseline / "summary.md", read_input(current / "summary.md"));
  }
  out << "baseline updated in " << baseline.string() << " from " << current.string() << "\n";
  return 0;
}

// The same experiment on both sides (experiment_identity.h; the scenes' contents may differ:
// the baseline outlives scene edits, which the comparison itself then shows).
void require_same_experiment(const fs::path& current, const fs::path& baseline) {
  const json cur_experiment = read_json(current / "summary.json").value("experiment", json());
  const json base_experiment = read_json(baseline / "summary.json").value("experiment", json());
  if (!cur_experiment.is_object() || !base_experiment.is_object()) {
    throw std::invalid_argument(
        "compare: " + (current / "summary.json").string() + " or " +
        (baseline / "summary.json").string() +
        " has no 'experiment' object, so the experiments cannot be checked");
  }
  const std::vector<std::string> diff =
      experiment_differences(base_experiment, cur_experiment, /*ignore_scene_contents=*/true);
  if (!diff.empty()) {
    throw std::invalid_argument("compare: " + current.string() +
                                " is another experiment than the baseline " + baseline.string() +
                                ": " + join_differences(diff) +
                                " (run the baseline's experiment, or store a new baseline with "
                                "--update)");
  }
}

// The calibration of each side [ns], its wall and its CPU time; both sides set or the times are
// compared as measured.
struct Calibration {
  std::optional<double> current_ns, baseline_ns;          ///< real_time
  std::optional<double> current_cpu_ns, baseline_cpu_ns;  ///< cpu_time
  bool normalised() const { return current_ns && baseline_ns; }
};

// Reads both times of a calibration file into `real_ns` and `cpu_ns`.
void read_calibration(const std::string& file, std::optional<double>* real_ns,
                      std::optional<double>* cpu_ns) {
  const json j = read_json(file);
  *real_ns = calibration_ns(j, file, "real_time");
  *cpu_ns = calibration_ns(j, file, "cpu_time");
}

// The time ratio of a group, current over baseline, normalised by the calibrations: the planning
// thread's CPU time when both summaries have it (load-independent), else the wall clock.
// `basis` says which ("cpu" or "wall").
std::optional<double> time_ratio(const GroupSummary& g, const GroupSummary& b,
                                 const Calibration& cal, std::string* basis) {
  const bool cpu = g.median_cpu_s && b.median_cpu_s;
  *basis = cpu ? "cpu" : "wall";
  const auto ct = cpu ? g.median_cpu_s : g.median_time_s;
  const auto bt = cpu ? b.median_cpu_s : b.median_time_s;
  if (!ct || !bt || !(*bt > 0.0)) return std::nullopt;
  double ratio = *ct / *bt;
  const auto& cal_now = cpu ? cal.current_cpu_ns : cal.current_ns;
  const auto& cal_base = cpu ? cal.baseline_cpu_ns : cal.baseline_ns;
  if (cal_now && cal_base) ratio *= *cal_base / *cal_now;
  return ratio;
}

void print_header(const CompareOptions& o, const fs::path& baseline, const Calibration& cal,
                  std::ostream& out) {
  out << "CI benchmark against " << baseline.string() << " (fail: a success rate "
      << o.max_success_drop << " lower or mean spill " << o.max_spill_rise
      << " higher; warn: median planning time x" << o.warn_time_ratio
      << " (the planning thread's CPU time where both summaries have it, else wall clock), "
      << (cal.normalised() ? "normalised by the calibration benchmark of each run"
                           : "NOT normalised (no calibration on one side)")
      << ")\n";
  if (cal.normalised()) {
    out << "calibration: " << f(*cal.current_ns / 1e6, 3) << " ms now, "
        << f(*cal.baseline_ns / 1e6, 3) << " ms in the baseline\n";
  }
  out << "\n| experiment | planner | solved (base) | path valid (base) | executed ok (base) "
         "| spill (base) | time ratio | verdict |\n|---|---|---|---|---|---|---|---|\n";
}

std::string group_key(const GroupSummary& g) { return g.experiment + " " + g.planner; }

// One table row for a group the baseline has too; its verdict starts "ok", "warn" or "FAIL".
std::string compare_group(const GroupSummary& g, const GroupSummary& b, const CompareOptions& o,
                          const Calibration& cal, std::string* verdict_out) {
  std::string verdict = "ok";
  std::ostringstream row;
  row << "| " << g.experiment << " | " << g.planner << " | ";
  const std::pair<const char*, std::pair<std::optional<double>, std::optional<double>>> rates[] = {
      {"solved_rate", {g.solved_rate, b.solved_rate}},
      {"path_valid_rate", {g.path_valid_rate, b.path_valid_rate}},
      {"execution_success_rate", {g.execution_success_rate, b.execution_success_rate}}};
  for (const auto& [rate, values] : rates) {
    const auto& [c, bb] = values;
    row << f(c, 2) << " (" << f(bb, 2) << ") | ";
    if (c && bb && *bb - *c > o.max_success_drop + 1e-9) {
      verdict = std::string("FAIL: ") + rate + " dropped";
    }
  }
  const auto cs = g.mean_spill_fraction, bs = b.mean_spill_fraction;
  row << f(cs, 3) << " (" << f(bs, 3) << ") | ";
  if (cs && bs && *cs - *bs > o.max_spill_rise + 1e-9) verdict = "FAIL: spill rose";
  std::string basis;
  const std::optional<double> ratio = time_ratio(g, b, cal, &basis);
  row << (ratio ? f(ratio, 2) + " (" + basis + ")" : std::string("-")) << " | ";
  if (verdict == "ok" && ratio && *ratio > o.warn_time_ratio) verdict = "warn: slower";
  row << verdict << " |\n";
  *verdict_out = verdict;
  return row.str();
}

}  // namespace

int compare_results(const CompareOptions& o, std::ostream& out) {
  const fs::path current(o.current_dir), baseline(o.baseline_dir);
  Calibration cal;
  if (!o.calibration_file.empty()) {
    read_calibration(o.calibration_file, &cal.current_ns, &cal.current_cpu_ns);
  }
  // Read first: an update never stores a summary that does not decode.
  const std::vector<GroupSummary> cur = read_summary_groups((current / "summary.json").string());
  if (o.update) return update_baseline(o, current, baseline, out);
  const std::vector<GroupSummary> base = read_summary_groups((baseline / "summary.json").string());
  require_same_experiment(current, baseline);
  if (cur.empty() || base.empty()) {
    out << "CI benchmark FAILED: no groups in " << (cur.empty() ? current : baseline).string()
        << "/summary.json (an experiment with no finished trial)\n";
    return 1;
  }
  if (fs::is_regular_file(baseline / "calibration.json")) {
    read_calibration((baseline / "calibration.json").string(), &cal.baseline_ns,
                     &cal.baseline_cpu_ns);
  }
  std::map<std::string, GroupSummary> base_groups;
  for (const GroupSummary& g : base) base_groups[group_key(g)] = g;
  print_header(o, baseline, cal, out);
  int failures = 0, warnings = 0;
  for (const GroupSummary& g : cur) {
    const auto it = base_groups.find(group_key(g));
    if (it == base_groups.end()) {
      out << "| " << g.experiment << " | " << g.planner << " | " << f(g.solved_rate, 2)
          << " (new) | " << f(g.path_valid_rate, 2) << " | " << f(g.execution_success_rate, 2)
          << " | " << f(g.mean_spill_fraction, 3) << " | - | new, not in the baseline |\n";
      continue;
    }
    std::string verdict;
    out << compare_group(g, it->second, o, cal, &verdict);
    if (verdict.rfind("warn", 0) == 0) ++warnings;
    if (verdict.rfind("FAIL", 0) == 0) ++failures;
  }
  // A baseline group the current run does not have is a failure: a planner that vanished
  // (or crashed on every trial) must not pass.
  std::map<std::string, bool> current_groups;
  for (const GroupSummary& g : cur) current_groups[group_key(g)] = true;
  for (const GroupSummary& b : base) {
    if (current_groups.count(group_key(b))) continue;
    out << "| " << b.experiment << " | " << b.planner << " | - (" << f(b.solved_rate, 2)
        << ") | - | - | - | - | FAIL: missing from the current run |\n";
    ++failures;
  }
  out << "\n"
      << (failures ? "CI benchmark FAILED: " : "CI benchmark passed: ") << failures << " failing, "
      << warnings << " warnings\n";
  return failures ? 1 : 0;
}

}  // namespace backhoe
