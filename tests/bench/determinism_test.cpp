// Same seed, same result: `backhoe-bench run` twice with one seed writes the same result.json
// (wall-clock fields aside) and a byte-identical trajectory.csv, for a sampling planner
// (rrtconnect) and for dmp; another seed changes the sampling planner's path, so the seed is
// what the result depends on. An experiment gives the same results.db, summary.json and trial
// files with --jobs 2 as its two shards run with --jobs 1 and merged.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "tests/support/run_command.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

int run_cli(const std::string& args, std::string* text) {
  const backhoe::testing::CommandOutput out = backhoe::testing::run_backhoe_bench(args);
  text->append(out.text);
  return out.exit_code;
}

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

// The fields that measure wall-clock time, and the wall-clock figures planners quote in their
// messages ("simplification time 0.0123 s"): everything else must repeat exactly.
bool is_wall_clock_key(const std::string& key) {
  // Planner properties in OMPL's naming that are timings: "simplification time REAL",
  // "roadmap construction time REAL", "query time REAL".
  if (key.size() > 10 && key.compare(key.size() - 10, 10, " time REAL") == 0) return true;
  // summary.json: the median planning time of a group, and the experiment's start date; the
  // execution's CPU time, its real-time factor and its CPU time by stage (result.json). The
  // planning thread's CPU time (planning_cpu_s, median_cpu_s) is load-independent but not
  // repeatable to the nanosecond.
  return key == "planning_time_s" || key == "planning_cpu_s" || key == "setup_time_s" ||
         key == "time_s" || key == "wall_time_s" || key == "median_time_s" ||
         key == "median_cpu_s" || key == "median_setup_s" || key == "started_at" ||
         key == "cpu_time_s" || key == "real_time_factor" || key == "cpu_profile_s";
}

// A column of results.db's runs table that holds a wall-clock figure or a resource measurement
// of the trial's process. The run properties (bench/results/results_writer.cpp) are "time"
// (planning time summed over the phases), "setup time" (the planner's, before the phases),
// "wall time", "memory" (peak RSS), "perception time" and
// per phase
// "<phase> time" plus the phase's planner properties ("<phase> simplification time", checked
// with is_wall_clock_key as in result.json). Everything else (cycle time, spill, ...) is
// computed from the seed and must repeat. `phases` are the phase names ("dig", ...).
bool is_wall_clock_column(const std::string& column, const std::set<std::string>& phases) {
  if (column == "time" || column == "cpu_time" || column == "setup_time" || column == "wall_time" ||
      column == "memory" || column == "perception_time" || column == "real_time_factor") {
    return true;
  }
  if (column == "simplification_time") return true;  // summed over the phases
  for (const std::string& phase : phases) {
    if (column.rfind(phase + "_", 0) != 0) continue;
    std::string rest = column.substr(phase.size() + 1);
    if (rest == "time") return true;
    std::replace(rest.begin(), rest.end(), '_', ' ');
    if (is_wall_clock_key(rest + " REAL")) return true;
  }
  return false;
}

void strip_wall_clock(json* j) {
  static const std::regex kTimeInText(R"(time [-+0-9.eE]+ s)");
  if (j->is_object()) {
    for (auto it = j->begin(); it != j->end();) {
      if (is_wall_clock_key(it.key())) {
        it = j->erase(it);
      } else {
        strip_wall_clock(&it.value());
        ++it;
      }
    }
  } else if (j->is_array()) {
    for (json& e : *j) strip_wall_clock(&e);
  } else if (j->is_string()) {
    *j = std::regex_replace(j->get<std::string>(), kTimeInText, "time <wall clock> s");
  }
}

class Determinism : public ::testing::Test {
 protected:
  void TearDown() override { fs::remove_all(root_); }

  // Runs one trial into root_/<tag>; returns the result with wall-clock fields stripped.
  json run(const std::string& planner, int seed, const std::string& tag) {
    const fs::path out = root_ / tag;
    std::string text;
    const int rc = run_cli("run --scene " + std::string(BACKHOE_SCENES_DIR) +
                               "/truck_loading.yaml --planner " + planner + " --seed " +
                               std::to_string(seed) + " --out " + out.string(),
                           &text);
    EXPECT_EQ(rc, 0) << text;
    std::ifstream in(out / "result.json");
    json result = json::parse(in, nullptr, /*allow_exceptions=*/false);
    EXPECT_FALSE(result.is_discarded()) << out;
    strip_wall_clock(&result);
    return result;
  }
  std::string trajectory(const std::string& tag) {
    return read_file(root_ / tag / "trajectory.csv");
  }

  fs::path root_ =
      fs::temp_directory_path() / ("backhoe_determinism_" + std::to_string(::getpid()));
};

TEST_F(Determinism, RrtConnectRepeatsWithTheSameSeedAndChangesWithAnother) {
  const json a = run("rrtconnect", 7, "a");
  const json b = run("rrtconnect", 7, "b");
  ASSERT_TRUE(a.value("solved", false)) << a.dump(2);
  EXPECT_EQ(a.dump(2), b.dump(2));
  const std::string path_a = trajectory("a");
  EXPECT_FALSE(path_a.empty());
  EXPECT_EQ(path_a, trajectory("b"));

  const json c = run("rrtconnect", 8, "c");
  EXPECT_NE(path_a, trajectory("c")) << "seed 8 planned the same path as seed 7";
  EXPECT_NE(a["phases"].dump(), c["phases"].dump());
}

TEST_F(Determinism, DmpRepeatsWithTheSameSeed) {
  const json a = run("dmp", 3, "a");
  const json b = run("dmp", 3, "b");
  ASSERT_TRUE(a.contains("phases")) << a.dump(2);
  EXPECT_EQ(a.dump(2), b.dump(2));
  EXPECT_FALSE(trajectory("a").empty());
  EXPECT_EQ(trajectory("a"), trajectory("b"));
}

// ---- an experiment with --jobs 1, --jobs 2, and as two shards merged ----

// The rows of results.db that must repeat: every table the results writer fills, runs joined
// with their experiment and planner names, ordered by trial, wall-clock columns left out
// (is_wall_clock_column; "totaltime" and "date" of experiments are wall clock too). Each row is
// a map column -> value, so a mismatch names its column.
std::vector<std::map<std::string, std::string>> stable_rows(const fs::path& db_file,
                                                            const std::string& sql) {
  std::vector<std::map<std::string, std::string>> rows;
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(db_file.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    ADD_FAILURE() << "cannot open " << db_file;
    sqlite3_close(db);
    return rows;
  }
  sqlite3_stmt* s = nullptr;
  if (sqlite3_prepare_v2(db, sql.c_str(), -1, &s, nullptr) != SQLITE_OK) {
    ADD_FAILURE() << sqlite3_errmsg(db) << " in " << sql;
    sqlite3_close(db);
    return rows;
  }
  std::set<std::string> phases;
  for (int c = 0; c < sqlite3_column_count(s); ++c) {
    const std::string name = sqlite3_column_name(s, c);
    if (name.size() > 7 && name.compare(name.size() - 7, 7, "_solved") == 0) {
      phases.insert(name.substr(0, name.size() - 7));
    }
  }
  while (sqlite3_step(s) == SQLITE_ROW) {
    std::map<std::string, std::string> row;
    for (int c = 0; c < sqlite3_column_count(s); ++c) {
      const std::string name = sqlite3_column_name(s, c);
      if (is_wall_clock_column(name, phases) || name == "totaltime" || name == "date") continue;
      const auto* text = sqlite3_column_text(s, c);
      // Full precision, so a difference in the 17th digit shows.
      if (sqlite3_column_type(s, c) == SQLITE_FLOAT) {
        std::ostringstream os;
        os.precision(17);
        os << sqlite3_column_double(s, c);
        row[name] = os.str();
      } else {
        row[name] = text ? reinterpret_cast<const char*>(text) : "NULL";
      }
    }
    rows.push_back(row);
  }
  sqlite3_finalize(s);
  sqlite3_close(db);
  return rows;
}

// Everything in a result folder that must not depend on --jobs or sharding.
struct ExperimentResults {
  std::vector<std::map<std::string, std::string>> runs, experiments, planners, enums;
  json summary;
  std::map<std::string, json> results;              // trial id -> result.json, wall clock out
  std::map<std::string, std::string> trajectories;  // trial id -> trajectory.csv
  std::map<std::string, std::string> outcomes;      // trial id -> status.json "outcome"
};

ExperimentResults read_results(const fs::path& dir) {
  ExperimentResults r;
  const fs::path db = dir / "results.db";
  EXPECT_TRUE(fs::is_regular_file(db)) << db;
  r.runs = stable_rows(db,
                       "SELECT e.name AS experiment_name, p.name AS planner_name, t.trial, r.* "
                       "FROM runs r JOIN runTrials t ON t.runid = r.id JOIN experiments e ON "
                       "r.experimentid = e.id JOIN plannerConfigs p ON r.plannerid = p.id ORDER "
                       "BY t.trial");
  r.experiments = stable_rows(db, "SELECT * FROM experiments ORDER BY id");
  r.planners = stable_rows(db, "SELECT * FROM plannerConfigs ORDER BY id");
  r.enums = stable_rows(db, "SELECT * FROM enums ORDER BY name, value");
  std::ifstream in(dir / "summary.json");
  r.summary = json::parse(in, nullptr, /*allow_exceptions=*/false);
  EXPECT_FALSE(r.summary.is_discarded()) << dir / "summary.json";
  strip_wall_clock(&r.summary);
  for (const auto& entry : fs::directory_iterator(dir / "trials")) {
    const std::string id = entry.path().filename().string();
    std::ifstream status(entry.path() / "status.json");
    r.outcomes[id] = json::parse(status, nullptr, false).value("outcome", "?");
    std::ifstream result(entry.path() / "result.json");
    json j = json::parse(result, nullptr, false);
    strip_wall_clock(&j);
    r.results[id] = j;
    r.trajectories[id] = read_file(entry.path() / "trajectory.csv");
  }
  return r;
}

void expect_same_results(const ExperimentResults& a, const ExperimentResults& b,
                         const std::string& what) {
  SCOPED_TRACE(what);
  ASSERT_EQ(a.runs.size(), b.runs.size());
  for (size_t i = 0; i < a.runs.size(); ++i) {
    for (const auto& [column, value] : a.runs[i]) {
      const auto it = b.runs[i].find(column);
      EXPECT_TRUE(it != b.runs[i].end() && it->second == value)
          << "runs row " << i << " (" << a.runs[i].at("planner_name") << ", seed "
          << a.runs[i].at("seed") << ") column " << column << ": " << value << " vs "
          << (it == b.runs[i].end() ? std::string("missing") : it->second);
    }
    EXPECT_EQ(a.runs[i].size(), b.runs[i].size()) << "runs row " << i << ": other columns";
  }
  EXPECT_EQ(a.experiments, b.experiments);
  EXPECT_EQ(a.planners, b.planners);
  EXPECT_EQ(a.enums, b.enums);
  EXPECT_EQ(a.summary.dump(2), b.summary.dump(2));
  EXPECT_EQ(a.outcomes, b.outcomes);
  ASSERT_EQ(a.results.size(), b.results.size());
  for (const auto& [id, result] : a.results) {
    ASSERT_TRUE(b.results.count(id)) << id;
    EXPECT_EQ(result.dump(2), b.results.at(id).dump(2)) << id;
    EXPECT_TRUE(a.trajectories.at(id) == b.trajectories.at(id)) << id << ": trajectory.csv";
  }
}

// Two runs of one experiment: all four trials with --jobs 2 (two trials at a time, so two child
// processes compete for the cores), and the two shards 1/2 and 2/2 run one after the other with
// --jobs 1, then merged. Equal results show at once that a trial's results do not depend on
// what runs beside it (--jobs) nor on its shard (--shard + merge). (A third run, all trials with
// --jobs 1, would add a dmp trial's ~30 s of CPU per seed and tell nothing the shards do not.)
TEST_F(Determinism, ExperimentIsTheSameWithOneOrTwoJobsAndAfterShardAndMerge) {
  // dmp and rrtconnect on truck_loading, two seeds, with the scene perturbation and the Bullet
  // execution: every random source of a trial (perturbation, planner, soil particles) is in it.
  // The budget is load-independent (collision checks and thread CPU time, passed to every
  // trial as --check-limit / --cpu-time-limit) and the wall-clock limit far above what either
  // planner needs, because a phase that ends at a wall-clock limit ends at a wall-clock moment.
  fs::create_directories(root_);
  const fs::path file = root_ / "det.yaml";
  std::ofstream(file) << "name: det\n"
                      << "scenes: [" << BACKHOE_SCENES_DIR << "/truck_loading.yaml]\n"
                      << "planners: [dmp, rrtconnect]\n"
                      << "seeds: [4, 5]\n"
                      << "time_limit: 60\n"
                      << "budget: {checks: 1000000, cpu_s: 30}\n"
                      << "execute: true\n"
                      << "perturbation:\n"
                      << "  truck: {distribution: gaussian, xy_m: 0.15, yaw_deg: 3}\n"
                      << "  pile: {distribution: uniform, xy_m: 0.3, height_m: 0.1}\n";
  auto experiment = [&](const std::string& tag, const std::string& flags) {
    std::string text;
    const int rc = run_cli("experiment " + file.string() + " --out " + (root_ / tag).string() +
                               " --no-progress " + flags,
                           &text);
    EXPECT_EQ(rc, 0) << text;
  };
  experiment("jobs2", "--jobs 2");
  experiment("shard1", "--shard 1/2 --jobs 1");
  experiment("shard2", "--shard 2/2 --jobs 1");
  std::string text;
  ASSERT_EQ(run_cli("merge --out " + (root_ / "merged").string() + " " +
                        (root_ / "shard1").string() + " " + (root_ / "shard2").string(),
                    &text),
            0)
      << text;

  const ExperimentResults two = read_results(root_ / "jobs2");
  ASSERT_EQ(two.runs.size(), 4u);
  // The comparison means something: every trial planned every phase and was executed.
  for (const auto& row : two.runs) {
    EXPECT_EQ(row.at("solved"), "1") << row.at("planner_name") << " seed " << row.at("seed");
    EXPECT_NE(row.at("spill_fraction"), "NULL") << row.at("planner_name") << " not executed";
  }
  for (const auto& [id, csv] : two.trajectories) EXPECT_FALSE(csv.empty()) << id;
  expect_same_results(two, read_results(root_ / "merged"),
                      "--jobs 2 against shards 1/2 + 2/2 (each --jobs 1) merged");
}

}  // namespace
