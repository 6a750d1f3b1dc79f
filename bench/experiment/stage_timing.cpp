#include "bench/experiment/stage_timing.h"

#include <fstream>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <sstream>
#include <vector>

#include "bench/trial/trial_result.h"

namespace fs = std::filesystem;

namespace backhoe {

namespace {

// status.json's cpu_s, or a negative number when the folder has none.
double status_cpu_s(const fs::path& dir) {
  std::ifstream in(dir / "status.json", std::ios::binary);
  if (!in) return -1.0;
  const nlohmann::json status = nlohmann::json::parse(in, nullptr, false);
  if (!status.is_object() || !status.contains("cpu_s") || !status["cpu_s"].is_number()) {
    return -1.0;
  }
  return status["cpu_s"].get<double>();
}

}  // namespace

StageTiming stage_timing(const fs::path& trials_dir) {
  StageTiming t;
  std::error_code ec;
  std::vector<fs::path> dirs;
  for (const fs::directory_entry& e : fs::directory_iterator(trials_dir, ec)) {
    if (e.is_directory()) dirs.push_back(e.path());
  }
  for (const fs::path& dir : dirs) {
    const double cpu = status_cpu_s(dir);
    if (cpu < 0.0 || !fs::is_regular_file(dir / "result.json")) continue;
    TrialResult r;
    try {
      r = read_trial_result(dir.string());
    } catch (const std::exception&) {
      continue;  // the results writer reports unreadable results
    }
    ++t.trials;
    t.cpu_s += cpu;
    t.planning_s += r.planning_time_s;
    t.setup_s += r.setup_time_s;
    if (r.perception) t.perception_s += r.perception->time_s;
    if (r.execution) {
      ++t.executed;
      t.execution_s += r.execution->cpu_time_s;
      t.simulated_s += r.execution->simulated_time_s;
      for (const auto& [stage, s] : r.execution->cpu_profile_s) {
        if (stage.rfind("clearance_", 0) != 0) t.execution_stages[stage] += s;  // not counts
      }
    }
  }
  return t;
}

std::string stage_timing_text(const StageTiming& t) {
  std::ostringstream os;
  if (t.trials == 0) return "";
  const double n = static_cast<double>(t.trials);
  os << std::fixed << std::setprecision(2) << "CPU per trial (mean of " << t.trials
     << "): " << t.cpu_s / n << " s; planning " << t.planning_s / n << " s and planner setup "
     << t.setup_s / n << " s (their wall clocks), perception " << t.perception_s / n
     << " s, execution " << t.execution_s / n << " s";
  const double rest = t.cpu_s - t.planning_s - t.setup_s - t.perception_s - t.execution_s;
  os << ", the rest (loading, collision worlds, validation, writing) " << rest / n << " s\n";
  if (t.executed > 0 && t.execution_s > 0.0) {
    const double m = static_cast<double>(t.executed);
    os << "execution per executed trial (" << t.executed << "): " << t.execution_s / m
       << " s CPU for " << t.simulated_s / m << " s simulated (real-time factor "
       << std::setprecision(1) << t.simulated_s / t.execution_s << ")" << std::setprecision(2);
    for (const auto& [stage, s] : t.execution_stages) os << ", " << stage << " " << s / m << " s";
    os << "\n";
  }
  return os.str();
}

}  // namespace backhoe
