#include "bench/results/trial_records.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <stdexcept>

#include "planners/planner.h"

namespace fs = std::filesystem;

namespace backhoe {

using json = nlohmann::json;

json read_json_file(const fs::path& p) {
  std::ifstream in(p);
  if (!in) throw std::runtime_error("cannot read " + p.string());
  try {
    return json::parse(in);
  } catch (const json::exception& e) {
    throw std::runtime_error(p.string() + ": malformed JSON: " + e.what());
  }
}

const std::vector<std::string>& status_enum_values() {
  static const std::vector<std::string> values = [] {
    std::vector<std::string> v;
    for (int i = 0; i <= static_cast<int>(PlannerStatus::kNoSolution); ++i) {
      v.push_back(to_string(static_cast<PlannerStatus>(i)));
    }
    return v;
  }();
  return values;
}

const std::vector<std::string>& failure_mode_enum_values() { return trial_failure_names(); }

namespace {

// The fields every reader takes from trial.json, checked once: a hand-edited or foreign file
// is refused naming the key, not read as a wrapped number.
void check_trial_json(const json& t, const fs::path& file) {
  if (!t.is_object()) throw std::runtime_error(file.string() + ": expected a JSON object");
  for (const char* key : {"seed", "index"}) {
    if (t.contains(key) && !t[key].is_number_unsigned()) {
      throw std::runtime_error(file.string() + ": \"" + key + "\": got " + t[key].dump() +
                               ", expected a whole number >= 0");
    }
  }
  for (const char* key : {"id", "experiment_key", "planner_label"}) {
    if (t.contains(key) && !t[key].is_string()) {
      throw std::runtime_error(file.string() + ": \"" + key + "\": got " + t[key].dump() +
                               ", expected a string");
    }
  }
}

}  // namespace

std::vector<TrialRecord> load_trial_records(const std::string& out_dir) {
  std::vector<TrialRecord> out;
  const fs::path trials = fs::path(out_dir) / "trials";
  if (!fs::is_directory(trials)) return out;
  for (const auto& entry : fs::directory_iterator(trials)) {
    if (!entry.is_directory()) continue;
    const fs::path d = entry.path();
    if (!fs::is_regular_file(d / "status.json") || !fs::is_regular_file(d / "trial.json")) {
      continue;
    }
    TrialRecord r;
    r.dir = d.string();
    r.trial = read_json_file(d / "trial.json");
    check_trial_json(r.trial, d / "trial.json");
    r.status = read_json_file(d / "status.json");
    if (fs::is_regular_file(d / "result.json") && r.status.value("outcome", "") == "ok") {
      r.result = read_trial_result(d.string());
    }
    out.push_back(std::move(r));
  }
  std::sort(out.begin(), out.end(), [](const TrialRecord& a, const TrialRecord& b) {
    const auto ia = a.trial.value("index", size_t{0}), ib = b.trial.value("index", size_t{0});
    if (ia != ib) return ia < ib;
    return a.trial.value("id", std::string()) < b.trial.value("id", std::string());
  });
  return out;
}

namespace {

// The run properties of one trial, keyed "name TYPE"; every value is set (0 where the trial never
// got there), so no column of a run is NULL.
class RunProperties {
 public:
  void set(const std::string& name, const std::string& type, double v) {
    p_[name + " " + type] = RunValue{type, std::isfinite(v) ? v : 0.0};
  }
  void set(const std::string& name, bool v) { set(name, "BOOLEAN", v ? 1.0 : 0.0); }
  std::map<std::string, RunValue> take() { return std::move(p_); }

 private:
  std::map<std::string, RunValue> p_;
};

}  // namespace

std::string phase_property_name(const std::string& phase, const std::string& name) {
  // Planner Arena's "include results after simplification" plots column simplified_<attr>
  // beside <attr>: the phase's simplified figures are "simplified <phase> <figure>".
  static const std::string kSimplified = "simplified ";
  if (name.rfind(kSimplified, 0) == 0) return kSimplified + phase + " " + name.substr(11);
  return phase + " " + name;
}

namespace {

void phase_properties(const PhaseResult& ph, RunProperties* p) {
  if (!ph.attempted) return;
  const std::string& name = ph.name.empty() ? std::string("phase") : ph.name;
  const bool ok = solved(ph.status);
  p->set(name + " time", "REAL", ph.planning_time_s);
  p->set(name + " solved", ok);
  p->set(name + " graph states", "INTEGER", static_cast<double>(ph.graph_states));
  p->set(name + " collision checks", "INTEGER", static_cast<double>(ph.collision_checks));
  if (ok) {
    p->set(name + " solution length", "REAL", ph.path_length_rad);
    p->set(name + " solution clearance", "REAL", ph.min_clearance_m);
    p->set(name + " path valid", ph.collision_free);
  }
  for (const auto& [k, v] : ph.properties) {
    const auto sp = k.rfind(' ');
    if (sp == std::string::npos) continue;
    p->set(phase_property_name(name, k.substr(0, sp)), k.substr(sp + 1), v);
  }
  // OMPL's standard attributes, after the planner's own: the path is correct when the dense
  // check against the exact scene passes (stricter than OMPL's PathGeometric::check of the
  // way-points); our planners return exact solutions or none.
  p->set(name + " correct solution", ok && ph.collision_free);
  p->set(name + " approximate solution", ph.status == PlannerStatus::kApproximateSolution);
}

double property_or(const PhaseResult& ph, const std::string& key, double fallback) {
  const auto it = ph.properties.find(key);
  return it == ph.properties.end() ? fallback : it->second;
}

// The planned path summed over the phases (OMPL's per-run figures of a trial).
void planning_properties(const TrialResult& r, RunProperties* p) {
  double time = 0, cpu = 0, length = 0, smooth = 0, band = 0, graph = 0, checks = 0, motions = 0;
  double clearance = std::numeric_limits<double>::infinity();
  // OMPL's simplified_* figures of the whole trial, when every solved phase's planner
  // simplified: a phase without simplification contributes its raw path.
  bool any_simplified = false;
  double simplified_length = 0, simplified_smooth = 0, simplification_s = 0;
  double simplified_clearance = std::numeric_limits<double>::infinity();
  double valid_fraction_sum = 0;
  int valid_fraction_phases = 0;
  bool approximate = false;
  for (const PhaseResult& ph : r.phases) {
    if (!ph.attempted) continue;
    time += ph.planning_time_s;
    cpu += ph.planning_cpu_s;
    graph += static_cast<double>(ph.graph_states);
    checks += static_cast<double>(ph.collision_checks);
    motions += property_or(ph, "graph motions INTEGER", 0.0);
    approximate = approximate || ph.status == PlannerStatus::kApproximateSolution;
    if (ph.properties.count("valid segment fraction REAL")) {
      valid_fraction_sum += ph.properties.at("valid segment fraction REAL");
      ++valid_fraction_phases;
    }
    if (solved(ph.status)) {
      length += ph.path_length_rad;
      smooth += ph.solution_smoothness;
      band = std::max(band, ph.max_band_violation_rad);
      if (std::isfinite(ph.min_clearance_m)) clearance = std::min(clearance, ph.min_clearance_m);
      any_simplified = any_simplified || ph.properties.count("simplified solution length REAL");
      simplified_length += property_or(ph, "simplified solution length REAL", ph.path_length_rad);
      simplified_smooth +=
          property_or(ph, "simplified solution smoothness REAL", ph.solution_smoothness);
      simplification_s += property_or(ph, "simplification time REAL", 0.0);
      const double c = property_or(ph, "simplified solution clearance REAL", ph.min_clearance_m);
      if (std::isfinite(c)) simplified_clearance = std::min(simplified_clearance, c);
    }
    phase_properties(ph, p);
  }
  p->set("graph motions", "INTEGER", motions);
  p->set("approximate solution", approximate);
  p->set("correct solution", r.solved && r.path_valid);
  // Only planners that check motions (OMPL's motion validator) report the fraction.
  if (valid_fraction_phases > 0) {
    p->set("valid segment fraction", "REAL", valid_fraction_sum / valid_fraction_phases);
  }
  if (any_simplified) {
    p->set("simplified solution length", "REAL", r.solved ? simplified_length : 0.0);
    p->set("simplified solution smoothness", "REAL", r.solved ? simplified_smooth : 0.0);
    p->set("simplified solution clearance", "REAL", r.solved ? simplified_clearance : 0.0);
    p->set("simplification time", "REAL", simplification_s);
  }
  const bool solved = r.solved;
  p->set("time", "REAL", time);
  // The planning thread's CPU time: the figure that does not grow with the machine's load.
  p->set("cpu time", "REAL", cpu);
  p->set("setup time", "REAL", r.setup_time_s);
  p->set("solved", solved);
  p->set("graph states", "INTEGER", graph);
  p->set("collision checks", "INTEGER", checks);
  p->set("solution length", "REAL", solved ? length : 0.0);
  p->set("solution smoothness", "REAL", solved ? smooth : 0.0);
  p->set("solution clearance", "REAL", solved ? clearance : 0.0);
  p->set("path valid", r.path_valid);
  p->set("planned cycle time", "REAL", solved ? r.cycle_time_s : 0.0);
  p->set("planned max tilt violation", "REAL", solved ? band : 0.0);
  p->set("perception time", "REAL", r.perception ? r.perception->time_s : 0.0);
  p->set("map iou", "REAL", r.perception ? r.perception->map_iou : 0.0);
}

// The Bullet harness's figures (0 / false for a trial that was not executed).
void execution_properties(const std::optional<TrialExecution>& ex, RunProperties* p) {
  const TrialExecution e = ex ? *ex : TrialExecution{};
  p->set("spill fraction", "REAL", e.spill_fraction);
  p->set("delivered fraction", "REAL", e.delivered_fraction);
  p->set("fill factor", "REAL", e.fill_factor);
  p->set("cut volume", "REAL", e.cut_volume_m3);
  p->set("in bucket volume", "REAL", e.in_bucket_volume_m3);
  p->set("spilled volume", "REAL", e.spilled_volume_m3);
  p->set("delivered volume", "REAL", e.delivered_volume_m3);
  p->set("left volume", "REAL", e.left_volume_m3);
  p->set("productivity", "REAL", e.productivity_m3_h);
  p->set("max tilt violation", "REAL", e.max_tilt_violation_rad);
  p->set("tilt violation integral", "REAL", e.tilt_violation_integral_rad_s);
  p->set("tracking rms", "REAL", e.tracking_rms_rad);
  p->set("cycle time", "REAL", e.cycle_time_s);
  p->set("energy", "REAL", e.energy_j);
  // Simulated seconds per wall-clock second of the execution (a wall-clock figure: it varies
  // with the machine and its load, as "wall time" does).
  p->set("real time factor", "REAL",
         ex && e.wall_time_s > 0.0 ? e.simulated_time_s / e.wall_time_s : 0.0);
  p->set("min clearance", "REAL", ex ? e.min_clearance_m : 0.0);
  p->set("executed collision", e.executed_collision);
  p->set("execution success", ex.has_value() && e.failure == TrialFailure::kNone);
}

}  // namespace

std::map<std::string, RunValue> run_properties(const TrialRecord& record) {
  RunProperties p;
  const std::string outcome = record.status.value("outcome", std::string("crashed"));
  // Not "seed": Planner Arena joins runs with experiments, whose seed column would rename it.
  p.set("trial seed", "INTEGER", static_cast<double>(record.trial.value("seed", uint64_t{0})));
  p.set("memory", "REAL", record.status.value("max_rss_mb", 0.0));
  p.set("wall time", "REAL", record.status.value("wall_s", 0.0));
  // Trial-level status: the first phase that did not solve, or the process outcome.
  static const TrialResult kNoResult;
  const TrialResult& r = record.result ? *record.result : kNoResult;
  PlannerStatus status = r.status();
  TrialFailure failure = r.verdict.failure_mode;
  if (outcome == "timeout") {
    status = PlannerStatus::kTimeout;
    failure = TrialFailure::kTimeout;
  } else if (outcome == "crashed" || outcome == "out_of_memory") {
    status = PlannerStatus::kCrash;
    failure = TrialFailure::kNoPlan;
  } else if (outcome == "error" || !record.result) {
    status = PlannerStatus::kAbort;
    failure = TrialFailure::kNoPlan;
  }
  p.set("status", "ENUM", static_cast<double>(static_cast<int>(status)));
  planning_properties(r, &p);
  execution_properties(r.execution, &p);
  p.set("failure mode", "ENUM", static_cast<double>(static_cast<int>(failure)));
  for (const auto& [k, v] : r.perturbation) p.set(k, "REAL", v);
  return p.take();
}

}  // namespace backhoe
