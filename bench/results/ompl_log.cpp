#include "bench/results/ompl_log.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <stdexcept>

namespace backhoe {

using json = nlohmann::json;

std::string log_value(const std::optional<double>& v, const std::string& type) {
  if (!v) return "";
  std::ostringstream os;
  if (type == "REAL") {
    os << std::setprecision(12) << *v;
  } else {
    os << static_cast<long long>(std::llround(*v));
  }
  return os.str();
}

std::string host_name() {
  char buf[256] = {0};
  if (gethostname(buf, sizeof(buf) - 1) != 0) return "UNKNOWN";
  std::string s(buf);
  return s.empty() ? "UNKNOWN" : s;
}

std::string cpu_info() {
  std::ifstream in("/proc/cpuinfo");
  std::string line, model;
  int cores = 0;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      ++cores;
      if (model.empty()) model = line.substr(line.find(':') + 2);
    }
  }
  return model + " (" + std::to_string(cores) + " logical cores)\n";
}

namespace {

// The experiment-level properties of a trial's OMPL experiment (the experiments row, the .log's
// "experiment properties"), from its trial.json.
std::vector<std::array<std::string, 3>> experiment_properties(const json& t) {
  const bool exact = t.value("backend", std::string()) == "exact";
  return {
      // Not "experiment": Planner Arena renames the experiments table's name column to
      // experiment, and two columns of one name stop its loader.
      {"benchmark", "VARCHAR", t.value("experiment", std::string())},
      {"scene", "VARCHAR", t.value("scene", std::string())},
      {"collision backend", "VARCHAR", t.value("backend", std::string())},
      {"map source", "VARCHAR", exact ? std::string("none") : t.value("map_source", std::string())},
      {"map resolution", "REAL", log_value(exact ? 0.0 : t.value("map_resolution_m", 0.0), "REAL")},
      {"hydraulics", "BOOLEAN", t.value("hydraulics", false) ? "1" : "0"},
      {"execute", "BOOLEAN", t.value("execute", true) ? "1" : "0"},
      {"time limit per phase", "REAL", log_value(t.value("time_limit_s", 0.0), "REAL")},
      {"perturbation", "VARCHAR", t.value("perturbation", json::object()).dump()},
      {"scene file", "", t.value("scene_file", std::string())},  // in the setup text
      {"memory limit", "", log_value(t.value("memory_limit_mb", 0.0), "REAL")},
  };
}

std::string trial_id(const TrialRecord& r) {
  return r.trial.value("id", std::filesystem::path(r.dir).filename().string());
}

}  // namespace

std::vector<OmplLogExperiment> group_ompl_experiments(const std::vector<TrialRecord>& records,
                                                      const json& experiment) {
  std::vector<OmplLogExperiment> out;
  // Per experiment, the trial its properties were taken from; per (experiment, planner label),
  // the trial its planner name was taken from. A folder merged from shards holds trials written
  // by several runs: every trial must agree with the first on these, or the folder is refused.
  std::map<std::string, std::string> first_trial;
  std::map<std::string, std::string> first_planner_trial;
  std::map<std::string, std::set<std::string>> versions;
  for (const TrialRecord& r : records) {
    const std::string key = r.trial.value("experiment_key", std::string("unknown"));
    auto e = std::find_if(out.begin(), out.end(), [&](const auto& x) { return x.name == key; });
    const json& t = r.trial;
    std::vector<std::array<std::string, 3>> props = experiment_properties(t);
    if (e == out.end()) {
      OmplLogExperiment x;
      x.name = key;
      x.seed = t.value("seed", uint64_t{0});
      x.time_limit_s = t.value("time_limit_s", 0.0) * 4.0;
      x.memory_mb = t.value("memory_limit_mb", 0.0);
      x.setup = "backhoe-bench experiment " + experiment.value("name", std::string()) + " (" +
                experiment.value("file", std::string()) + ")\nscene file " +
                t.value("scene_file", std::string()) +
                "\none run = one trial: the task's phases planned in sequence; times, graph "
                "states, collision checks and solution length summed over the phases; the time "
                "limit is per phase (the per-run limit above assumes 4 phases)\n";
      for (const auto& p : props) {
        if (!p[1].empty()) x.properties.push_back(p);
      }
      out.push_back(x);
      e = out.end() - 1;
      first_trial[key] = trial_id(r);
      e->check_properties = props;
    } else {
      for (size_t i = 0; i < props.size(); ++i) {
        if (props[i][2] == e->check_properties[i][2]) continue;
        throw std::runtime_error(
            "results: trials " + first_trial[key] + " and " + trial_id(r) + " of experiment " +
            key + " disagree on its property '" + props[i][0] + "' (" + e->check_properties[i][2] +
            " vs " + props[i][2] +
            "): the folder mixes trials of different experiment settings (merged shards must "
            "come from the same experiment file and binary)");
      }
    }
    if (r.result && !r.result->backhoe_bench_version.empty()) {
      versions[key].insert(r.result->backhoe_bench_version);
    }
    e->seed = std::min(e->seed, r.trial.value("seed", uint64_t{0}));
    e->total_s += r.status.value("wall_s", 0.0);
    const std::string label = r.trial.value("planner_label", std::string("unknown"));
    const std::string planner = r.trial.value("planner", std::string());
    auto p = std::find_if(e->planners.begin(), e->planners.end(),
                          [&](const auto& x) { return x.name == label; });
    if (p == e->planners.end()) {
      OmplLogPlanner x;
      x.name = label;
      x.common.emplace_back("planner", planner);
      e->planners.push_back(x);
      p = e->planners.end() - 1;
      first_planner_trial[key + "|" + label] = trial_id(r);
    } else if (p->common.front().second != planner) {
      throw std::runtime_error("results: trials " + first_planner_trial[key + "|" + label] +
                               " and " + trial_id(r) + " of experiment " + key +
                               " name planner label '" + label + "' for two planners (" +
                               p->common.front().second + " vs " + planner + ")");
    }
    // The planner's parameters as its results report them: a parameter whose value differs
    // between runs (shards run by different builds) lists every value, "a | b", rather than
    // the first run's alone.
    if (r.result) {
      for (const auto& [k, v] : r.result->planner_params) {
        const std::string& name = k;  // C++17 lambdas cannot capture a structured binding
        auto c = std::find_if(p->common.begin() + 1, p->common.end(),
                              [&](const auto& x) { return x.first == name; });
        if (c == p->common.end()) {
          p->common.emplace_back(k, v);
          continue;
        }
        const std::string sep = " | ";
        const std::string padded = sep + c->second + sep;
        if (padded.find(sep + v + sep) == std::string::npos) c->second += sep + v;
      }
      std::sort(p->common.begin() + 1, p->common.end());
    }
    p->runs.push_back(run_properties(r));
    p->trial_ids.push_back(trial_id(r));
    p->has_result.push_back(r.result.has_value());
    p->executions.push_back(r.result ? r.result->execution : std::nullopt);
    for (const auto& [k, v] : p->runs.back()) p->property_names.insert(k);
    e->run_count = std::max(e->run_count, p->runs.size());
  }
  // The version of the runs: every build that wrote one of them (joined by '+', one token as
  // OMPL's log parser reads it), else this build.
  for (OmplLogExperiment& e : out) {
    std::string v;
    for (const std::string& s : versions[e.name]) v += (v.empty() ? "" : "+") + s;
    e.version = v.empty() ? std::string(BACKHOE_VERSION) : v;
  }
  return out;
}

std::string ompl_log(const OmplLogExperiment& e, const std::string& host, const std::string& date) {
  std::ostringstream out;
  out << "backhoe-bench version " << e.version << "\n";
  out << "Experiment " << e.name << "\n";
  out << e.properties.size() << " experiment properties\n";
  for (const auto& p : e.properties) out << p[0] << " " << p[1] << " = " << p[2] << "\n";
  out << "Running on " << host << "\n";
  out << "Starting at " << date << "\n";
  out << "<<<|\n" << e.setup << "|>>>\n";
  out << "<<<|\n" << cpu_info() << "|>>>\n";
  out << e.seed << " is the random seed\n";
  out << log_value(e.time_limit_s, "REAL") << " seconds per run\n";
  out << log_value(e.memory_mb, "REAL") << " MB per run\n";
  out << e.run_count << " runs per planner\n";
  out << log_value(e.total_s, "REAL") << " seconds spent to collect the data\n";
  out << "2 enum types\n";
  out << "status";
  for (const auto& v : status_enum_values()) out << "|" << v;
  out << "\nfailure_mode";
  for (const auto& v : failure_mode_enum_values()) out << "|" << v;
  out << "\n";
  out << e.planners.size() << " planners\n";
  for (const OmplLogPlanner& p : e.planners) {
    out << p.name << "\n";
    out << p.common.size() << " common properties\n";
    for (const auto& [k, v] : p.common) out << k << " = " << v << "\n";
    out << p.property_names.size() << " properties for each run\n";
    for (const auto& name : p.property_names) out << name << "\n";
    out << p.runs.size() << " runs\n";
    for (const auto& run : p.runs) {
      for (const auto& name : p.property_names) {
        const auto it = run.find(name);
        // A property another run of the planner has: 0, as for a stage the trial never reached.
        out << (it != run.end() ? log_value(it->second.value, it->second.type)
                                : log_value(0.0, name.substr(name.rfind(' ') + 1)));
        out << "; ";
      }
      out << "\n";
    }
    out << ".\n";
  }
  return out.str();
}

}  // namespace backhoe
