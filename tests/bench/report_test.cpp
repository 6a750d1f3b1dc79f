// The experiment report (bench/report/report.h) on a fixture of two scenes: the per-experiment
// tables with their Wilson intervals, the paired tests' p-values (McNemar, Wilcoxon), the figures
// faceted per experiment, one failure page per experiment with a viewer link where the failure
// meshes exist and the regenerating command where they do not; the same tables again from
// results.db alone (a committed folder without trial folders) and rates from summary.json alone.
#include "bench/report/report.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "bench/results/results_writer.h"
#include "bench/trial/trial_result.h"
#include "core/io/atomic_write.h"
#include "core/io/text.h"

namespace fs = std::filesystem;
using nlohmann::json;
using ::testing::HasSubstr;
using ::testing::Not;

namespace backhoe {
namespace {

// A page with the report's no-break spaces (U+00A0, between a value and its unit or inside an
// interval) as spaces.
std::string plain(const fs::path& file) {
  std::string s = read_text(file);
  for (size_t at; (at = s.find("\u00a0")) != std::string::npos;) s.replace(at, 2, " ");
  return s;
}

// Hollander and Wolfe's paired data (Wilcoxon exact p = 0.0390625, statistic 5; scipy agrees,
// tests/bench/report_statistics_test.cpp) as the planning times of dmp and rrt on seeds 1..9.
constexpr double kDmpTime[] = {1.83, 0.50, 1.62, 2.48, 1.68, 1.88, 1.55, 3.06, 1.30};
constexpr double kRrtTime[] = {0.878, 0.647, 0.598, 2.05, 1.06, 1.29, 1.06, 3.14, 1.29};

class Report : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("backhoe_report_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "trials");
    write_atomically(dir_ / "experiment.json",
                     json({{"name", "fixture"}, {"file", "fixture.yaml"}}).dump());
    // alpha: dmp executes every seed, rrt only seeds 1 and 2 (7 discordant pairs, McNemar
    // p = 2 / 2^7 = 0.015625). beta: rrt executes every seed, dmp seeds 1..5 (p = 2 / 2^4).
    for (uint64_t s = 1; s <= 9; ++s) {
      add_trial("alpha", "dmp", s, kDmpTime[s - 1], 30.0 + s, true);
      add_trial("alpha", "rrt", s, kRrtTime[s - 1], 20.0 + 1.1 * s, s <= 2);
      add_trial("beta", "dmp", s, 0.5 + 0.01 * s, 25.0, s <= 5);
      add_trial("beta", "rrt", s, 0.2, 25.0, true);
    }
  }
  void TearDown() override { fs::remove_all(dir_); }

  void add_trial(const std::string& scene, const std::string& planner, uint64_t seed, double time_s,
                 double cycle_s, bool ok) {
    const std::string id = scene + "__exact__ideal__" + planner + "__s" + std::to_string(seed);
    const fs::path d = dir_ / "trials" / id;
    fs::create_directories(d);
    write_atomically(d / "trial.json", json({{"index", index_++},
                                             {"id", id},
                                             {"experiment", "fixture"},
                                             {"experiment_key", scene + "/exact/ideal"},
                                             {"scene", scene},
                                             {"planner", planner},
                                             {"planner_label", planner},
                                             {"backend", "exact"},
                                             {"seed", seed},
                                             {"time_limit_s", 10.0}})
                                           .dump());
    write_atomically(d / "status.json", json({{"outcome", "ok"}, {"wall_s", 1.0}}).dump());
    TrialResult r;
    r.planner = planner;
    r.seed = seed;
    r.robot_file = std::string(BACKHOE_SCENES_DIR) + "/robots/backhoe.urdf";
    r.solved = r.path_valid = true;
    PhaseResult carry;
    carry.name = carry.kind = "carry";
    carry.attempted = true;
    carry.status = PlannerStatus::kExactSolution;
    carry.collision_free = true;
    carry.planning_time_s = time_s;
    carry.path_length_rad = 2.0;
    r.phases.push_back(carry);
    TrialExecution e;
    e.cycle_time_s = cycle_s;
    e.failure = ok ? TrialFailure::kNone : TrialFailure::kCollision;
    e.executed_collision = !ok;
    r.execution = e;
    r.verdict = compute_verdict(r);
    write_trial_result(d.string(), r);
  }

  fs::path dir_;
  size_t index_ = 0;
};

// The tables every source (trial folders, results.db) must give alike.
void expect_tables(const std::string& md) {
  // Wilson intervals: 9 of 9 is [70.1, 100] %, 2 of 9 [6.3, 54.7] %, 5 of 9 [26.7, 81.1] %
  // (scipy.stats.binomtest(k, n).proportion_ci(method="wilson")).
  EXPECT_THAT(md, HasSubstr("### alpha/exact/ideal"));
  EXPECT_THAT(md, HasSubstr("| rrt | 9 | 100 % [70, 100] | 100 % [70, 100] | 22 % [6, 55] |"));
  EXPECT_THAT(md, HasSubstr("| dmp | 9 | 100 % [70, 100] | 100 % [70, 100] | 56 % [27, 81] |"));
  // The median planning time of dmp (1.68 s of the nine) with its bootstrap interval, which
  // lies within the data.
  EXPECT_THAT(md, HasSubstr("| dmp | 9 | 100 % [70, 100] | 100 % [70, 100] | 100 % [70, 100] | "
                            "1.68 ["));
  // Paired: 9 pairs, 9 / 2 executed ok, 7 / 0 discordant, McNemar p = 0.015625; Wilcoxon on the
  // planning times exact p = 0.0390625 (median difference 0.49 s); on the cycle times every
  // difference is positive: exact p = 2 / 2^9 = 0.00390625.
  // Effect sizes: 7 of 9 pairs only dmp, +78 pp with Newcombe's method-10 interval [34, 94];
  // rank-biserial r: R- = 5 of 45 on the planning times ((40 - 5) / 45 = +0.78), every cycle
  // difference positive (+1).
  EXPECT_THAT(md, HasSubstr("| dmp | rrt | 9 | 9 / 2 | 7 / 0 | +78 [34, 94] | 0.0156 | 9 | 0.49 | "
                            "0.0391 (exact) | +0.78 | 9 | 9.5 | 0.00391 (exact) | +1.00 |"));
  EXPECT_THAT(md, HasSubstr("| dmp | rrt | 9 | 5 / 9 | 0 / 4 | -44 [-73, -5] | 0.125 |"));
}

TEST_F(Report, TablesIntervalsPairedTestsFiguresAndFailurePagesPerExperiment) {
  // One failed trial has its failure meshes exported: the page links its viewer.
  const fs::path viewer = dir_ / "trials" / "alpha__exact__ideal__rrt__s4" / "failure";
  fs::create_directories(viewer);
  write_atomically(viewer / "viewer.html", "<html></html>\n");
  // A successful trial the failure export flagged anyway is listed with the export's reason.
  const fs::path flagged = dir_ / "trials" / "alpha__exact__ideal__dmp__s1" / "failure";
  fs::create_directories(flagged);
  write_atomically(flagged / "manifest.json",
                   json({{"reason", "tilt: carry: bucket angle outside its band"}}).dump());

  std::ostringstream out;
  ASSERT_EQ(run_report(dir_.string(), out, {7, 500}), 0) << out.str();
  const std::string md = plain(dir_ / "report.md");
  expect_tables(md);
  EXPECT_THAT(md, HasSubstr("Built from the trial folders"));
  EXPECT_THAT(md, HasSubstr("500 resamples, seeded from report seed 7"));

  // Figures: faceted by experiment (data.json holds both, in run order), every one embedded.
  const json data = json::parse(read_text(dir_ / "plots" / "data.json"));
  ASSERT_EQ(data["experiments"].size(), 2u);
  EXPECT_EQ(data["experiments"][0]["key"], "alpha/exact/ideal");
  EXPECT_EQ(data["experiments"][1]["key"], "beta/exact/ideal");
  const json plots = json::parse(read_text(dir_ / "plots" / "plots.json"));
  std::set<std::string> files;
  for (const json& p : plots["plots"]) files.insert(p["file"].get<std::string>());
  for (const char* f : {"success.png", "time.png", "cycle.png", "length.png"}) {
    EXPECT_TRUE(files.count(f)) << f;
    EXPECT_TRUE(fs::is_regular_file(dir_ / "plots" / f)) << f;
    EXPECT_THAT(md, HasSubstr(std::string("](plots/") + f + ")"));
  }
  // No trajectory file in the fixture: each experiment's bucket-angle figure says why it is not
  // drawn.
  EXPECT_EQ(plots["skipped"].dump().find("Bucket angle over time, alpha/exact/ideal") !=
                std::string::npos,
            true)
      << plots["skipped"].dump();
  const std::string html = plain(dir_ / "report.html");
  EXPECT_THAT(html, HasSubstr("<img src=\"data:image/png;base64,"));
  EXPECT_THAT(html, HasSubstr("<table>"));
  EXPECT_THAT(html, HasSubstr("<td>22 % [6, 55]</td>"));
  EXPECT_THAT(html, HasSubstr("href=\"failures/alpha_exact_ideal.html\""));
  EXPECT_THAT(html, HasSubstr("href=\"failures/beta_exact_ideal.html\""));

  // A failure page per experiment: alpha lists rrt's seven, beta dmp's four.
  const std::string alpha = read_text(dir_ / "failures" / "alpha_exact_ideal.md");
  EXPECT_THAT(alpha, HasSubstr("7 of 18 runs failed. 1 more succeeded but were flagged"));
  EXPECT_THAT(alpha, HasSubstr("| alpha__exact__ideal__dmp__s1 | dmp | 1 | none; flagged: tilt: "
                               "carry: bucket angle outside its band |"));
  EXPECT_THAT(alpha, HasSubstr("| rrt | 9 | 7 | collision 7 |"));
  EXPECT_THAT(alpha, HasSubstr("[viewer](../trials/alpha__exact__ideal__rrt__s4/failure/"
                               "viewer.html)"));
  EXPECT_THAT(alpha, HasSubstr("`backhoe-bench export --trial "
                               "results/local/fixture/trials/alpha__exact__ideal__rrt__s3`"));
  EXPECT_THAT(alpha,
              HasSubstr("backhoe-bench experiment fixture.yaml --out results/local/fixture"));
  EXPECT_THAT(alpha, Not(HasSubstr("rrt__s1 |")));  // seeds 1 and 2 of rrt succeeded
  const std::string beta = read_text(dir_ / "failures" / "beta_exact_ideal.md");
  EXPECT_THAT(beta, HasSubstr("4 of 18 runs failed."));
  EXPECT_THAT(beta, HasSubstr("beta__exact__ideal__dmp__s9"));
  EXPECT_THAT(read_text(dir_ / "failures" / "beta_exact_ideal.html"),
              HasSubstr("href=\"../report.html\""));

  // The same data and seed give the same report.
  std::ostringstream again;
  ASSERT_EQ(run_report(dir_.string(), again, {7, 500}), 0);
  EXPECT_EQ(plain(dir_ / "report.md"), md);
}

TEST_F(Report, ACommittedFolderWithoutTrialFoldersIsReportedFromItsDatabase) {
  write_results(dir_.string());
  const fs::path committed = dir_ / "committed";
  fs::create_directories(committed);
  for (const char* f : {"results.db", "summary.json", "experiment.json"}) {
    fs::copy_file(dir_ / f, committed / f);
  }
  std::ostringstream out;
  ASSERT_EQ(run_report(committed.string(), out), 0) << out.str();
  const std::string md = plain(committed / "report.md");
  expect_tables(md);
  EXPECT_THAT(md, HasSubstr("Built from `results.db`"));
  // Nothing but the report is written into a committed folder.
  EXPECT_FALSE(fs::exists(committed / "logs"));
  EXPECT_FALSE(fs::exists(committed / "summary.md"));
  const std::string alpha = read_text(committed / "failures" / "alpha_exact_ideal.md");
  EXPECT_THAT(alpha, HasSubstr("`backhoe-bench export --trial "
                               "results/local/fixture/trials/alpha__exact__ideal__rrt__s4`"));
}

TEST_F(Report, ASummaryAloneGivesRatesWithIntervalsAndSaysWhatIsMissing) {
  write_results(dir_.string());
  const fs::path committed = dir_ / "summary-only";
  fs::create_directories(committed);
  fs::copy_file(dir_ / "summary.json", committed / "summary.json");
  std::ostringstream out;
  ASSERT_EQ(run_report(committed.string(), out), 0) << out.str();
  const std::string md = plain(committed / "report.md");
  EXPECT_THAT(md, HasSubstr("Built from `summary.json` alone"));
  EXPECT_THAT(md, HasSubstr("| rrt | 9 | 100 % [70, 100] | 100 % [70, 100] | 22 % [6, 55] |"));
  EXPECT_THAT(md, Not(HasSubstr("McNemar p")));
  EXPECT_FALSE(fs::exists(committed / "failures"));
}

TEST_F(Report, AnEmptyFolderIsRefusedNamingWhatItLacks) {
  const fs::path empty = dir_ / "empty";
  fs::create_directories(empty);
  std::ostringstream out;
  EXPECT_THAT([&] { run_report(empty.string(), out); },
              testing::ThrowsMessage<std::invalid_argument>(
                  HasSubstr("no results.db and no summary.json")));
}

}  // namespace
}  // namespace backhoe
