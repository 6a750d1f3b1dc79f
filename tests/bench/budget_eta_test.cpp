// The experiment file's load-independent budget (`budget: {checks, cpu_s}`), and the runner's
// time-left estimate (bench/experiment/eta.h) on a simulated run: with the seed-major launch
// order and per-group means it is within 25 % of the true time left after 5 % of the trials,
// where the old estimate (mean rate in expansion order) is not.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bench/experiment/eta.h"
#include "bench/experiment/experiment_spec.h"
#include "bench/experiment/stage_timing.h"
#include "bench/trial/trial_result.h"

namespace fs = std::filesystem;

namespace backhoe {
namespace {

using ::testing::HasSubstr;

class ExperimentBudget : public ::testing::Test {
 protected:
  void SetUp() override {
    // One folder per test process: CTest runs this suite's tests as parallel processes, which
    // share GoogleTest's random seed (and other checkouts on the machine may run them too).
    dir_ = fs::temp_directory_path() /
           ("budget_eta_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  ExperimentSpec load(const std::string& budget_line) {
    const fs::path file = dir_ / "e.yaml";
    std::ofstream(file) << "name: e\n"
                        << "scenes: [" << BACKHOE_SCENES_DIR << "/truck_loading.yaml]\n"
                        << "planners: [rrtconnect]\n"
                        << "seeds: [1]\n"
                        << "time_limit: 60\n"
                        << budget_line << "\n";
    return load_experiment(file.string(), BACKHOE_SCENES_DIR);
  }
  // The error load() throws for the file with `line`, or "no error".
  std::string message(const std::string& line) {
    try {
      load(line);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "no error";
  }
  fs::path dir_;
};

TEST_F(ExperimentBudget, ChecksAndCpuTimeAreRead) {
  const ExperimentSpec spec = load("budget: {checks: 250000, cpu_s: 2.5}");
  EXPECT_EQ(spec.budget.checks, 250000u);
  EXPECT_DOUBLE_EQ(spec.budget.cpu_s, 2.5);
  EXPECT_DOUBLE_EQ(spec.time_limit_s, 60.0);
  const ExperimentSpec none = load("");
  EXPECT_FALSE(none.budget.any());
}

TEST_F(ExperimentBudget, BadValuesNameTheKeyAndLine) {
  EXPECT_THAT(message("budget: {checks: 0}"), HasSubstr("checks: expected a whole number"));
  EXPECT_THAT(message("budget: {checks: 2.5}"), HasSubstr("checks: expected a whole number"));
  EXPECT_THAT(message("budget: {cpu_s: -1}"), HasSubstr("cpu_s: expected a positive number"));
  EXPECT_THAT(message("budget: {wall: 3}"), HasSubstr("wall"));
  EXPECT_THAT(message("budget: 5"), HasSubstr("budget: expected a map"));
  EXPECT_THAT(message("budget: {checks: 0}"), HasSubstr("e.yaml:6"));
}

TEST_F(ExperimentBudget, FastExactIsABackendOnTheOracleMapOnly) {
  const ExperimentSpec spec =
      load("collision: [{backend: fast-exact, map: oracle, resolution: 0.1}]");
  ASSERT_EQ(spec.collision.size(), 1u);
  EXPECT_EQ(spec.collision[0].backend, CollisionBackend::kFastExact);
  EXPECT_EQ(spec.collision[0].label(), "fast-exact-oracle-0.1");
  try {
    load("collision: [{backend: fast-exact, map: perceived}]");
    FAIL() << "a perceived map for fast-exact was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("backend fast-exact: map 'perceived', expected oracle"));
  }
}

TEST_F(ExperimentBudget, AScanBeforeTheTaskIsACollisionSettingOfAPerceivedMap) {
  const ExperimentSpec spec = load(
      "collision: [{backend: octree, map: perceived, resolution: 0.1},\n"
      "            {backend: octree, map: perceived, resolution: 0.1, scan: {sweep_deg: 180}},\n"
      "            {backend: octree, map: perceived, resolution: 0.1,\n"
      "             scan: {sweep_deg: 90, frames: 4}}]");
  ASSERT_EQ(spec.collision.size(), 3u);
  EXPECT_EQ(spec.collision[0].label(), "octree-perceived-0.1");  // one frame: the old label
  EXPECT_EQ(spec.collision[1].label(), "octree-perceived-0.1-scan180x12");
  EXPECT_EQ(spec.collision[2].label(), "octree-perceived-0.1-scan90x4");
  EXPECT_DOUBLE_EQ(spec.collision[2].scan_sweep_deg, 90.0);
  EXPECT_EQ(spec.collision[2].scan_frames, 4);
  // Three settings, three experiments: the scan is an axis of the collision list.
  const std::vector<TrialSpec> trials = expand_trials(spec);
  ASSERT_EQ(trials.size(), 3u);
  EXPECT_EQ(trials[1].experiment_key, "truck_loading/octree-perceived-0.1-scan180x12/ideal");
  // The identity names the scan only where there is one (older experiments keep theirs).
  const nlohmann::json identity = experiment_identity(spec);
  EXPECT_FALSE(identity["collision"][0].contains("scan"));
  EXPECT_EQ(identity["collision"][1]["scan"]["sweep_deg"], 180.0);
  EXPECT_THAT(message("collision: [{backend: octree, map: oracle, scan: {sweep_deg: 90}}]"),
              HasSubstr("scan: a scan before the task needs map: perceived"));
  EXPECT_THAT(message("collision: [{backend: octree, map: perceived, scan: {sweep_deg: 400}}]"),
              HasSubstr("sweep_deg 400, expected more than 0 and at most 360"));
  EXPECT_THAT(
      message("collision: [{backend: octree, map: perceived, scan: {sweep_deg: 90, frames: 1}}]"),
      HasSubstr("scan: frames 1, expected 2 to 1000"));
  EXPECT_THAT(message("collision: [{backend: octree, map: perceived, scan: {frames: 3}}]"),
              HasSubstr("scan: sweep_deg missing"));
  EXPECT_THAT(message("collision: [{backend: octree, map: perceived, scan: {sweep: 3}}]"),
              HasSubstr("sweep"));
}

TEST_F(ExperimentBudget, PerceptionInTheLoopIsACollisionSettingOfAPerceivedMap) {
  const ExperimentSpec spec = load(
      "collision: [{backend: octree, map: perceived, resolution: 0.1,\n"
      "             scan: {sweep_deg: 180, frames: 12}},\n"
      "            {backend: octree, map: perceived, resolution: 0.1,\n"
      "             scan: {sweep_deg: 180, frames: 12}, in_loop: {hz: 2}}]");
  ASSERT_EQ(spec.collision.size(), 2u);
  EXPECT_EQ(spec.collision[0].label(), "octree-perceived-0.1-scan180x12");
  EXPECT_EQ(spec.collision[1].label(), "octree-perceived-0.1-scan180x12-loop2hz");
  EXPECT_DOUBLE_EQ(spec.collision[1].in_loop_hz, 2.0);
  const nlohmann::json identity = experiment_identity(spec);
  EXPECT_FALSE(identity["collision"][0].contains("in_loop"));  // older identities unchanged
  EXPECT_EQ(identity["collision"][1]["in_loop"]["hz"], 2.0);
  EXPECT_FALSE(identity["collision"][1]["in_loop"].contains("monitor"));
  const ExperimentSpec monitored = load(
      "collision: [{backend: octree, map: perceived, resolution: 0.1,\n"
      "             in_loop: {hz: 1, monitor: true}}]");
  EXPECT_TRUE(monitored.collision[0].monitor);
  EXPECT_EQ(monitored.collision[0].label(), "octree-perceived-0.1-loop1hz-monitor");
  EXPECT_EQ(experiment_identity(monitored)["collision"][0]["in_loop"]["monitor"], true);
  EXPECT_THAT(message("collision: [{backend: octree, map: oracle, in_loop: {hz: 2}}]"),
              HasSubstr("in_loop: frames in the loop update a perceived map"));
  EXPECT_THAT(message("collision: [{backend: octree, map: perceived, in_loop: {hz: 0}}]"),
              HasSubstr("in_loop: hz 0, expected more than 0 and at most 60"));
  EXPECT_THAT(message("collision: [{backend: octree, map: perceived, in_loop: {hz: 500}}]"),
              HasSubstr("in_loop: hz 500"));
  EXPECT_THAT(message("collision: [{backend: octree, map: perceived, in_loop: {rate: 2}}]"),
              HasSubstr("rate"));
  EXPECT_THAT(message("collision: [{backend: octree, map: perceived, in_loop: {}}]"),
              HasSubstr("in_loop: hz missing"));
  EXPECT_THAT(
      message("collision: [{backend: octree, map: perceived, in_loop: {hz: 1, monitor: 3}}]"),
      HasSubstr("monitor"));
  EXPECT_THAT(
      message("execute: false\ncollision: [{backend: octree, map: perceived, in_loop: {hz: 2}}]"),
      HasSubstr("in_loop with execute: false"));
}

TEST_F(ExperimentBudget, PerceivedGoalsAreACollisionSettingOfAPerceivedMap) {
  const ExperimentSpec spec = load(
      "collision: [{backend: octree, map: perceived, resolution: 0.1, scan: {sweep_deg: 180}},\n"
      "            {backend: octree, map: perceived, resolution: 0.1, scan: {sweep_deg: 180},\n"
      "             goals: perceived},\n"
      "            {backend: fast, map: perceived, goals: scene}]");
  ASSERT_EQ(spec.collision.size(), 3u);
  EXPECT_EQ(spec.collision[0].goals, GoalSource::kScene);
  EXPECT_EQ(spec.collision[0].label(), "octree-perceived-0.1-scan180x12");  // as before
  EXPECT_EQ(spec.collision[1].goals, GoalSource::kPerceived);
  EXPECT_EQ(spec.collision[1].label(), "octree-perceived-0.1-scan180x12-goals-perceived");
  EXPECT_EQ(spec.collision[2].label(), "fast-perceived-0.1");  // scene goals: the old label
  const std::vector<TrialSpec> trials = expand_trials(spec);
  ASSERT_EQ(trials.size(), 3u);
  EXPECT_EQ(trials[1].experiment_key,
            "truck_loading/octree-perceived-0.1-scan180x12-goals-perceived/ideal");
  // The identity names the goals only where perceived (older experiments keep theirs).
  const nlohmann::json identity = experiment_identity(spec);
  EXPECT_FALSE(identity["collision"][0].contains("goals"));
  EXPECT_EQ(identity["collision"][1]["goals"], "perceived");
  EXPECT_FALSE(identity["collision"][2].contains("goals"));
  EXPECT_THAT(message("collision: [{backend: octree, map: oracle, goals: perceived}]"),
              HasSubstr("goals: perceived goals are found in the perceived map"));
  EXPECT_THAT(message("collision: [{backend: octree, map: perceived, goals: truth}]"),
              HasSubstr("goals 'truth': expected scene or perceived"));
}

TEST_F(ExperimentBudget, UnknownSpaceIsACollisionSettingOfAPerceivedMap) {
  const ExperimentSpec spec = load(
      "collision: [{backend: octree, map: perceived, resolution: 0.1, scan: {sweep_deg: 180}},\n"
      "            {backend: octree, map: perceived, resolution: 0.1, scan: {sweep_deg: 180},\n"
      "             unknown: near-arm},\n"
      "            {backend: fast, map: perceived, unknown: occupied},\n"
      "            {backend: octree, map: perceived, unknown: free}]");
  ASSERT_EQ(spec.collision.size(), 4u);
  EXPECT_EQ(spec.collision[0].unknown, UnknownPolicy::kFree);
  EXPECT_EQ(spec.collision[0].label(), "octree-perceived-0.1-scan180x12");  // as before
  EXPECT_EQ(spec.collision[1].unknown, UnknownPolicy::kNearArm);
  EXPECT_EQ(spec.collision[1].label(), "octree-perceived-0.1-scan180x12-unknown-near-arm");
  EXPECT_EQ(spec.collision[2].label(), "fast-perceived-0.1-unknown-occupied");
  EXPECT_EQ(spec.collision[3].label(), "octree-perceived-0.1");  // free given: the old label
  const std::vector<TrialSpec> trials = expand_trials(spec);
  ASSERT_EQ(trials.size(), 4u);
  EXPECT_EQ(trials[1].experiment_key,
            "truck_loading/octree-perceived-0.1-scan180x12-unknown-near-arm/ideal");
  // The identity names the policy only where it is not free (older experiments keep theirs).
  const nlohmann::json identity = experiment_identity(spec);
  EXPECT_FALSE(identity["collision"][0].contains("unknown"));
  EXPECT_EQ(identity["collision"][1]["unknown"], "near-arm");
  EXPECT_EQ(identity["collision"][2]["unknown"], "occupied");
  EXPECT_FALSE(identity["collision"][3].contains("unknown"));
  EXPECT_THAT(message("collision: [{backend: octree, map: oracle, unknown: occupied}]"),
              HasSubstr("e.yaml:6: unknown: occupied: unknown space is the cells the sensors"));
  EXPECT_THAT(message("collision: [{backend: octree, map: perceived, unknown: [occupied]}]"),
              HasSubstr("unknown"));
  EXPECT_THAT(message("collision: [{backend: octree, map: perceived, unknown: Occupied}]"),
              HasSubstr("unknown 'Occupied': expected free, occupied or near-arm"));
}

// A run of paper.yaml's shape (3 scenes x 12 planners x 20 seeds) whose planners differ 60-fold
// in trial duration, slowest first in the expansion (as the DMP is), with a seeded +-30 %
// spread per trial; two jobs, list-scheduled in launch order.
struct Simulated {
  std::vector<TrialSpec> trials;
  std::vector<double> duration_s;  // by trial index
};

Simulated paper_shaped_run() {
  Simulated s;
  const std::vector<std::string> scenes = {"truck_loading", "trench_digging", "cluttered_site"};
  uint64_t state = 12345;
  const auto uniform = [&] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(state >> 11) / static_cast<double>(1ull << 53);
  };
  for (size_t sc = 0; sc < scenes.size(); ++sc) {
    for (int p = 0; p < 12; ++p) {
      for (uint64_t seed = 1; seed <= 20; ++seed) {
        TrialSpec t;
        t.index = s.trials.size();
        t.seed = seed;
        t.id = scenes[sc] + "__exact__ideal__planner" + std::to_string(p) + "__s" +
               std::to_string(seed);
        s.trials.push_back(t);
        const double base = 60.0 / (1.0 + 5.0 * p) * (1.0 + 0.3 * static_cast<double>(sc));
        s.duration_s.push_back(base * (0.7 + 0.6 * uniform()));
      }
    }
  }
  return s;
}

// Runs `order` on two jobs; calls `at_fraction` when 5 % of the trials have finished, with the
// elapsed time, and returns the total wall time.
double simulate(const Simulated& s, const std::vector<TrialSpec>& order,
                const std::function<void(double, const std::vector<EtaEstimator::Running>&,
                                         const std::vector<const TrialSpec*>&)>& at_five_percent) {
  struct Job {
    const TrialSpec* t = nullptr;
    double start = 0.0, end = 0.0;
  };
  std::vector<Job> jobs(2);
  size_t next = 0, done = 0;
  double now = 0.0;
  std::vector<const TrialSpec*> finished;
  const size_t five = (order.size() + 19) / 20;
  for (Job& j : jobs) {
    j.t = &order[next++];
    j.start = now;
    j.end = now + s.duration_s[j.t->index];
  }
  bool reported = false;
  while (done < order.size()) {
    Job* first = nullptr;
    for (Job& j : jobs) {
      if (j.t && (!first || j.end < first->end)) first = &j;
    }
    now = first->end;
    finished.push_back(first->t);
    ++done;
    first->t = nullptr;
    if (next < order.size()) {
      first->t = &order[next++];
      first->start = now;
      first->end = now + s.duration_s[first->t->index];
    }
    if (!reported && done >= five) {
      reported = true;
      std::vector<EtaEstimator::Running> running;
      for (const Job& j : jobs) {
        if (j.t) running.push_back({j.t, now - j.start});
      }
      at_five_percent(now, running, finished);
    }
  }
  return now;
}

TEST(ExperimentEta, WithinTwentyFivePercentAfterFivePercentOfTheTrials) {
  const Simulated s = paper_shaped_run();
  std::vector<uint64_t> seeds;
  for (uint64_t k = 1; k <= 20; ++k) seeds.push_back(k);
  const std::vector<TrialSpec> order = launch_order(s.trials, seeds);
  ASSERT_EQ(order.size(), s.trials.size());
  EXPECT_EQ(order[35].seed, 1u);  // every group's first seed before any group's second
  EXPECT_EQ(order[36].seed, 2u);

  double estimate = NAN, elapsed = NAN;
  const double total = simulate(s, order, [&](double now, const auto& running, const auto& done) {
    EtaEstimator eta(s.trials);
    for (const TrialSpec* t : done) eta.finished(*t, s.duration_s[t->index]);
    estimate = eta.left_s(now, running);
    elapsed = now;
  });
  const double truth = total - elapsed;
  EXPECT_NEAR(estimate, truth, 0.25 * truth) << "estimate " << estimate << " s, truth " << truth;

  // The old estimate: the mean rate so far, in expansion order (slowest planner first).
  double old_estimate = NAN, old_elapsed = NAN;
  const double old_total = simulate(s, s.trials, [&](double now, const auto&, const auto& done) {
    old_estimate =
        now / static_cast<double>(done.size()) * static_cast<double>(s.trials.size() - done.size());
    old_elapsed = now;
  });
  const double old_truth = old_total - old_elapsed;
  EXPECT_GT(std::abs(old_estimate - old_truth), 0.25 * old_truth)
      << "the simulated run no longer shows the old estimate's error";
}

TEST(ExperimentEta, UnknownBeforeTheFirstTrialAndZeroAtTheEnd) {
  const Simulated s = paper_shaped_run();
  EtaEstimator eta(s.trials);
  EXPECT_TRUE(std::isnan(eta.left_s(10.0)));
  for (const TrialSpec& t : s.trials) eta.finished(t, s.duration_s[t.index]);
  EXPECT_DOUBLE_EQ(eta.left_s(1000.0), 0.0);
}

// The runner's per-stage line (issue 21) from the trial folders: status.json's process CPU time,
// result.json's planning, perception and execution stages; the rest is what none of them timed.
TEST_F(ExperimentBudget, StageTimingAddsUpTheTrialFolders) {
  const auto trial = [&](const std::string& name, double cpu_s, bool executed) {
    const fs::path d = dir_ / "trials" / name;
    fs::create_directories(d);
    TrialResult r;
    r.planning_time_s = 1.0;
    r.setup_time_s = 0.25;
    if (executed) {
      TrialExecution e;
      e.cpu_time_s = 2.0;
      e.simulated_time_s = 20.0;
      e.cpu_profile_s = {{"physics", 1.5}, {"clearance", 0.5}, {"clearance_queries", 200}};
      r.execution = e;
    }
    write_trial_result(d.string(), r);
    if (cpu_s >= 0) std::ofstream(d / "status.json") << nlohmann::json{{"cpu_s", cpu_s}}.dump();
  };
  trial("a", 4.0, true);
  trial("b", 2.0, false);
  trial("running", -1.0, true);  // no status.json yet: not counted
  const StageTiming t = stage_timing(dir_ / "trials");
  EXPECT_EQ(t.trials, 2u);
  EXPECT_EQ(t.executed, 1u);
  EXPECT_DOUBLE_EQ(t.cpu_s, 6.0);
  EXPECT_DOUBLE_EQ(t.planning_s, 2.0);
  EXPECT_DOUBLE_EQ(t.execution_s, 2.0);
  EXPECT_DOUBLE_EQ(t.execution_stages.at("physics"), 1.5);
  EXPECT_EQ(t.execution_stages.count("clearance_queries"), 0u);  // a count, not seconds
  const std::string text = stage_timing_text(t);
  EXPECT_THAT(text, HasSubstr("CPU per trial (mean of 2): 3.00 s; planning 1.00 s"));
  // 6 - 2 planning - 0.5 setup - 2 execution, over 2 trials.
  EXPECT_THAT(text, HasSubstr("validation, writing) 0.75 s"));
  EXPECT_THAT(text, HasSubstr("real-time factor 10.0"));
  EXPECT_THAT(text, HasSubstr("physics 1.50 s"));
  EXPECT_EQ(stage_timing_text(stage_timing(dir_ / "none")), "");
}

}  // namespace
}  // namespace backhoe
