// The soil figures of an experiment's summary and report: fill factor, delivered and spilled
// m^3 per cycle, productivity and spill per (experiment, planner), from trial folders whose
// result.json is written by the typed codec (write_trial_result) and read back by the results
// writer, through summary.json (read_summary_groups), summary.md and report.html.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sqlite3.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "bench/report/report.h"
#include "bench/results/results_compare.h"
#include "bench/results/results_writer.h"
#include "bench/trial/trial_result.h"
#include "core/io/atomic_write.h"

namespace fs = std::filesystem;
using nlohmann::json;
using ::testing::HasSubstr;

namespace backhoe {
namespace {

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

struct Soil {
  bool dug = false;
  double fill = 0.0, delivered_m3 = 0.0, spilled_m3 = 0.0, spill_fraction = 0.0, cycle_s = 0.0;
};

class ResultsSummary : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("backhoe_results_summary_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    use_folder(dir_);
  }
  // Later trials go to the experiment folder `root` (created, with its experiment.json).
  void use_folder(const fs::path& root) {
    root_ = root;
    fs::create_directories(root_ / "trials");
    write_atomically(root_ / "experiment.json",
                     json({{"name", "fixture"}, {"file", "fixture.yaml"}}).dump());
  }
  void TearDown() override { fs::remove_all(dir_); }

  // One finished trial of `planner` with seed `seed` whose execution moved `soil`.
  // `planning_s`: the one phase's wall and CPU planning time (with `dig_properties` only).
  void add_trial(const std::string& planner, uint64_t seed, const Soil& soil,
                 const std::map<std::string, double>& dig_properties = {},
                 std::pair<double, double> planning_s = {0.0, 0.0}) {
    const std::string id = "site__exact__ideal-soil__" + planner + "__s" + std::to_string(seed);
    const fs::path d = root_ / "trials" / id;
    fs::create_directories(d);
    write_atomically(d / "trial.json", json({{"index", index_++},
                                             {"id", id},
                                             {"experiment", "fixture"},
                                             {"experiment_key", "site/exact/ideal-soil"},
                                             {"planner", planner},
                                             {"planner_label", planner},
                                             {"backend", "exact"},
                                             {"seed", seed},
                                             {"time_limit_s", 1.0}})
                                           .dump());
    write_atomically(d / "status.json", json({{"outcome", "ok"}, {"wall_s", 1.0}}).dump());
    TrialResult r;
    r.planner = planner;
    r.seed = seed;
    r.robot_file = std::string(BACKHOE_SCENES_DIR) + "/robots/backhoe.urdf";
    r.solved = r.path_valid = true;
    if (!dig_properties.empty()) {
      PhaseResult dig;
      dig.name = "dig";
      dig.kind = "dig";
      dig.attempted = true;
      dig.status = PlannerStatus::kExactSolution;
      dig.properties = dig_properties;
      dig.planning_time_s = planning_s.first;
      dig.planning_cpu_s = planning_s.second;
      r.phases.push_back(dig);
    }
    TrialExecution e;
    e.soil_start = soil.dug ? "soil" : "filled";
    e.fill_factor = soil.fill;
    e.delivered_volume_m3 = soil.delivered_m3;
    e.spilled_volume_m3 = soil.spilled_m3;
    e.spill_fraction = soil.spill_fraction;
    e.cycle_time_s = soil.cycle_s;
    e.productivity_m3_h = soil.delivered_m3 / (soil.cycle_s / 3600.0);
    r.execution = e;
    r.verdict = compute_verdict(r);
    write_trial_result(d.string(), r);
  }

  fs::path dir_, root_;
  size_t index_ = 0;
};

TEST_F(ResultsSummary, SoilFiguresPerPlannerComeThroughTheCodecIntoSummaryAndReport) {
  // "dig" dug soil twice; "full" started filled, so it has no fill factor.
  add_trial("dig", 1, {true, 0.5, 0.4, 0.02, 0.04, 20.0});
  add_trial("dig", 2, {true, 0.7, 0.6, 0.04, 0.06, 30.0});
  add_trial("full", 1, {false, 0.0, 0.45, 0.0, 0.0, 18.0});
  const backhoe::ResultsSummary written = write_results(dir_.string());
  ASSERT_EQ(written.trials, 3u);

  const std::vector<GroupSummary> groups = read_summary_groups((dir_ / "summary.json").string());
  ASSERT_EQ(groups.size(), 2u);
  const GroupSummary& dig = groups[0];
  EXPECT_EQ(dig.planner, "dig");
  EXPECT_EQ(dig.executed_runs, 2u);
  EXPECT_EQ(dig.dig_runs, 2u);
  EXPECT_NEAR(dig.mean_fill_factor.value_or(-1), 0.6, 1e-12);
  EXPECT_NEAR(dig.mean_delivered_volume_m3.value_or(-1), 0.5, 1e-12);
  EXPECT_NEAR(dig.mean_spilled_volume_m3.value_or(-1), 0.03, 1e-12);
  EXPECT_NEAR(dig.mean_spill_fraction.value_or(-1), 0.05, 1e-12);
  // 0.4 m^3 in 20 s is 72 m^3/h, 0.6 m^3 in 30 s is 72 m^3/h.
  EXPECT_NEAR(dig.mean_productivity_m3_h.value_or(-1), 72.0, 1e-12);
  const GroupSummary& full = groups[1];
  EXPECT_EQ(full.planner, "full");
  EXPECT_EQ(full.dig_runs, 0u);
  EXPECT_FALSE(full.mean_fill_factor.has_value());
  EXPECT_NEAR(full.mean_delivered_volume_m3.value_or(-1), 0.45, 1e-12);
  EXPECT_NEAR(full.mean_productivity_m3_h.value_or(-1), 90.0, 1e-12);

  // The soil table: planner, executed, dug, fill, delivered, productivity, spill, spilled.
  const std::string md = read_text(dir_ / "summary.md");
  EXPECT_THAT(md, HasSubstr("| site/exact/ideal-soil | dig | 2 | 2 | 0.600 | 0.5000 | 72.0 | "
                            "0.050 | 0.0300 |"));
  EXPECT_THAT(md, HasSubstr("| site/exact/ideal-soil | full | 1 | 0 | - | 0.4500 | 90.0 | "
                            "0.000 | 0.0000 |"));

  // The HTML report shows the same figures in its soil table.
  std::ostringstream out;
  ASSERT_EQ(run_report(dir_.string(), out), 0) << out.str();
  const std::string html = read_text(dir_ / "report.html");
  EXPECT_THAT(html, HasSubstr("Soil moved"));
  // (cmark-gfm writes one cell a line.)
  EXPECT_THAT(html, HasSubstr("<td>dig</td>\n<td>2</td>\n<td>2</td>\n<td>0.600</td>\n"
                              "<td>0.5000</td>\n<td>72.0</td>\n<td>0.050</td>\n<td>0.0300</td>"));
}

// The README's "Adding a metric" recipe for a planner's own figure: the planner sets
// PlanResult::stats.properties["bucket passes INTEGER"] and, with no other change, the phase's
// column appears in results.db and in the OMPL log.
TEST_F(ResultsSummary, APlannerPropertyBecomesAPhaseColumnWithNoOtherChange) {
  add_trial("dig", 1, {true, 0.5, 0.4, 0.02, 0.04, 20.0}, {{"bucket passes INTEGER", 3.0}});
  write_results(dir_.string());
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open_v2((dir_ / "results.db").c_str(), &db, SQLITE_OPEN_READONLY, nullptr),
            SQLITE_OK);
  sqlite3_stmt* q = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db, "SELECT dig_bucket_passes FROM runs", -1, &q, nullptr),
            SQLITE_OK)
      << sqlite3_errmsg(db);
  ASSERT_EQ(sqlite3_step(q), SQLITE_ROW);
  EXPECT_EQ(sqlite3_column_int(q, 0), 3);
  sqlite3_finalize(q);
  sqlite3_close(db);
  const std::string log = read_text(dir_ / "logs" / "site_exact_ideal-soil.log");
  EXPECT_THAT(log, HasSubstr("\ndig bucket passes INTEGER\n"));
}

// The CI compare judges planning time on the planning thread's CPU time: a run on a loaded
// machine (the wall clock 3x, the CPU time as in the baseline) is ok, a planner that really got
// slower (its CPU time 3x) warns; against a baseline without CPU times it reads the wall clock.
TEST_F(ResultsSummary, TheCiCompareJudgesPlanningTimeOnCpuTimeWhereBothSidesHaveIt) {
  const Soil soil{false, 0.0, 0.45, 0.0, 0.0, 18.0};
  const std::map<std::string, double> none = {{"bucket passes INTEGER", 1.0}};
  const auto experiment = [&](const std::string& name, std::pair<double, double> planning_s) {
    use_folder(dir_ / name);
    for (uint64_t seed = 1; seed <= 3; ++seed) add_trial("rrt", seed, soil, none, planning_s);
    write_results(root_.string());
    return root_.string();
  };
  const std::string base = experiment("base", {0.10, 0.10});
  const std::string loaded = experiment("loaded", {0.30, 0.10});
  const std::string slower = experiment("slower", {0.30, 0.30});
  const auto compare = [&](const std::string& current, const std::string& baseline) {
    CompareOptions o;
    o.current_dir = current;
    o.baseline_dir = baseline;
    std::ostringstream out;
    const int rc = compare_results(o, out);
    EXPECT_EQ(rc, 0) << out.str();  // a time ratio only warns
    return out.str();
  };
  EXPECT_THAT(compare(loaded, base), HasSubstr("| 1.00 (cpu) | ok |"));
  EXPECT_THAT(compare(slower, base), HasSubstr("| 3.00 (cpu) | warn: slower |"));
  // A baseline stored before the CPU times: the wall clock, as before.
  const fs::path summary = fs::path(base) / "summary.json";
  json old = json::parse(read_text(summary));
  for (json& g : old["groups"]) g.erase("median_cpu_s");
  write_atomically(summary, old.dump());
  EXPECT_THAT(compare(loaded, base), HasSubstr("| 3.00 (wall) | warn: slower |"));
}

// A summary.json written before the soil figures existed still reads; they read as absent.
TEST(ResultsSummaryJson, OlderGroupsWithoutSoilFiguresRead) {
  const json old = {{"experiment", "e"},
                    {"planner", "p"},
                    {"runs", 3},
                    {"solved_rate", 1.0},
                    {"mean_spill_fraction", 0.1}};
  const GroupSummary g = group_summary_from_json(old, "summary.json: groups[0]");
  EXPECT_EQ(g.dig_runs, 0u);
  EXPECT_FALSE(g.mean_fill_factor.has_value());
  EXPECT_FALSE(g.mean_productivity_m3_h.has_value());
  EXPECT_NEAR(g.mean_spill_fraction.value_or(-1), 0.1, 1e-12);
  const GroupSummary back = group_summary_from_json(to_json(g), "round trip");
  EXPECT_EQ(to_json(back), to_json(g));
}

}  // namespace
}  // namespace backhoe
