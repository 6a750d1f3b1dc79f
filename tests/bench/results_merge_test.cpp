// Merging shards (bench/results/results_merge.cpp): the experiment-level properties of the merged
// logs and database are checked across every shard's trials, not taken from the first one; planner
// parameters and versions that differ between shards are listed, not dropped (issue 19).
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "bench/results/results_writer.h"
#include "bench/trial/trial_result.h"
#include "core/io/atomic_write.h"
#include "core/io/text.h"

namespace fs = std::filesystem;
using nlohmann::json;
using ::testing::HasSubstr;

namespace backhoe {
namespace {

class ResultsMerge : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() /
            ("backhoe_results_merge_" + std::to_string(::getpid()) + "_" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    for (const char* shard : {"a", "b"}) {
      fs::create_directories(root_ / shard / "trials");
      write_atomically(root_ / shard / "experiment.json",
                       json({{"name", "fixture"}, {"file", "fixture.yaml"}}).dump());
    }
  }
  void TearDown() override { fs::remove_all(root_); }

  // A finished trial of planner "rrt" in shard `shard`; `trial` overrides trial.json keys.
  void add_trial(const std::string& shard, uint64_t seed, const json& trial,
                 const std::map<std::string, std::string>& params, const std::string& version) {
    const std::string id = "site__exact__ideal__rrt__s" + std::to_string(seed);
    const fs::path d = root_ / shard / "trials" / id;
    fs::create_directories(d);
    json t = {{"index", seed},
              {"id", id},
              {"experiment", "fixture"},
              {"experiment_key", "site/exact/ideal"},
              {"scene", "site"},
              {"planner", "rrt"},
              {"planner_label", "rrt"},
              {"backend", "exact"},
              {"seed", seed},
              {"time_limit_s", 10.0}};
    t.update(trial);
    write_atomically(d / "trial.json", t.dump());
    write_atomically(d / "status.json", json({{"outcome", "ok"}, {"wall_s", 1.0}}).dump());
    TrialResult r;
    r.planner = "rrt";
    r.seed = seed;
    r.backhoe_bench_version = version;
    r.planner_params = params;
    r.solved = r.path_valid = true;
    r.verdict = compute_verdict(r);
    write_trial_result(d.string(), r);
  }

  fs::path root_;
};

TEST_F(ResultsMerge, ShardsThatDisagreeOnAnExperimentPropertyAreRefusedNamingIt) {
  add_trial("a", 1, json::object(), {{"range", "0.5"}}, "0.1.0");
  add_trial("b", 2, {{"time_limit_s", 20.0}}, {{"range", "0.5"}}, "0.1.0");
  EXPECT_THAT(
      [&] {
        merge_results((root_ / "merged").string(),
                      {(root_ / "a").string(), (root_ / "b").string()});
      },
      testing::ThrowsMessage<std::runtime_error>(testing::AllOf(
          HasSubstr("site__exact__ideal__rrt__s1"), HasSubstr("site__exact__ideal__rrt__s2"),
          HasSubstr("'time limit per phase' (10 vs 20)"))));
}

TEST_F(ResultsMerge, ALabelNamingTwoPlannersIsRefused) {
  add_trial("a", 1, json::object(), {}, "0.1.0");
  add_trial("b", 2, {{"planner", "prm"}}, {}, "0.1.0");
  EXPECT_THAT(
      [&] {
        merge_results((root_ / "merged").string(),
                      {(root_ / "a").string(), (root_ / "b").string()});
      },
      testing::ThrowsMessage<std::runtime_error>(
          HasSubstr("name planner label 'rrt' for two planners (rrt vs prm)")));
}

TEST_F(ResultsMerge, DifferingPlannerParametersAndVersionsAreCombinedNotTakenFromTheFirstShard) {
  add_trial("a", 1, json::object(), {{"range", "0.5"}, {"goal_bias", "0.05"}}, "0.1.0");
  add_trial("a", 3, json::object(), {{"range", "0.5"}, {"goal_bias", "0.05"}}, "0.1.0");
  add_trial("b", 2, json::object(), {{"range", "0.7"}, {"goal_bias", "0.05"}}, "0.2.0");
  merge_results((root_ / "merged").string(), {(root_ / "a").string(), (root_ / "b").string()});
  const std::string log = read_text(root_ / "merged" / "logs" / "site_exact_ideal.log");
  EXPECT_THAT(log, HasSubstr("backhoe-bench version 0.1.0+0.2.0\n"));
  EXPECT_THAT(log, HasSubstr("range = 0.5 | 0.7\n"));
  EXPECT_THAT(log, HasSubstr("goal_bias = 0.05\n"));
  EXPECT_THAT(log, HasSubstr("time limit per phase REAL = 10\n"));
  // One shard alone keeps its one version and value.
  write_results((root_ / "a").string());
  const std::string a = read_text(root_ / "a" / "logs" / "site_exact_ideal.log");
  EXPECT_THAT(a, HasSubstr("backhoe-bench version 0.1.0\n"));
  EXPECT_THAT(a, HasSubstr("range = 0.5\n"));
}

}  // namespace
}  // namespace backhoe
