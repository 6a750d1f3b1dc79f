// `backhoe-bench execute`: bad input is rejected before anything is written; a good trajectory
// writes execution.json, executed.csv and particles.csv.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "bench/cli/execute_command.h"
#include "bench/trial/run_trial.h"

namespace backhoe {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

fs::path temp_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("backhoe_sim_cli_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

ExecuteOptions options_for(const fs::path& csv, const fs::path& out) {
  ExecuteOptions o;
  o.scene_file = std::string(BACKHOE_SCENES_DIR) + "/truck_loading.yaml";
  o.trajectory_file = csv.string();
  o.out_dir = out.string();
  return o;
}

void write(const fs::path& path, const std::string& text) { std::ofstream(path) << text; }

TEST(ExecuteCommand, RejectsBadTrajectoriesAndWritesNothing) {
  const fs::path dir = temp_dir("bad");
  const fs::path out = dir / "out";
  std::ostringstream log;
  const std::string header = "t,swing,boom,stick,bucket\n";
  write(dir / "nan.csv", header + "0,0,0.5236,1.5708,0.5236\n1,nan,0.5236,1.5708,0.5236\n");
  EXPECT_THAT([&] { run_execute(options_for(dir / "nan.csv", out), log); },
              ::testing::Throws<std::exception>());
  try {
    run_execute(options_for(dir / "nan.csv", out), log);
  } catch (const std::exception& e) {
    EXPECT_THAT(e.what(), HasSubstr("nan.csv:3"));
  }
  write(dir / "time.csv", header + "0,0,0.5236,1.5708,0.5236\n0,0,0.5236,1.5708,0.5236\n");
  try {
    run_execute(options_for(dir / "time.csv", out), log);
    ADD_FAILURE() << "non-increasing time accepted";
  } catch (const std::exception& e) {
    EXPECT_THAT(e.what(), HasSubstr("time.csv:3"));
  }
  write(dir / "jump.csv", header + "0,0,0.5236,1.5708,0.5236\n0.1,0.5,0.5236,1.5708,0.5236\n");
  try {
    run_execute(options_for(dir / "jump.csv", out), log);
    ADD_FAILURE() << "rate jump accepted";
  } catch (const std::exception& e) {
    EXPECT_THAT(e.what(), AllOf(HasSubstr("jump.csv: row 2"), HasSubstr("rate limit")));
  }
  write(dir / "three.csv", "t,a,b,c\n0,0,0,0\n1,0,0,0\n");
  try {
    run_execute(options_for(dir / "three.csv", out), log);
    ADD_FAILURE() << "3 joints accepted";
  } catch (const std::exception& e) {
    EXPECT_THAT(e.what(), HasSubstr("3 dimensions, expected 4"));
  }
  EXPECT_FALSE(fs::exists(out));
}

TEST(ExecuteCommand, WritesTheReportAndRecords) {
  const fs::path dir = temp_dir("good");
  write(dir / "hold.csv",
        "t,swing,boom,stick,bucket\n0,0,0.5236,1.5708,0.5236\n1,0.2,0.5236,1.5708,0.5236\n");
  ExecuteOptions o = options_for(dir / "hold.csv", dir / "out");
  o.record_hz = 5;
  std::ostringstream log;
  EXPECT_EQ(run_execute(o, log), 0);
  std::ifstream in(dir / "out" / "execution.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  for (const char* key : {"spill_fraction", "delivered_fraction", "max_tilt_violation_rad",
                          "tilt_violation_integral_rad_s", "tracking_rms_rad", "tracking_max_rad",
                          "cycle_time_s", "energy_J", "min_clearance_m", "executed_collision",
                          "failure_mode", "contacts", "fill_factor"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["failure_mode"], "none");
  std::ifstream particles(dir / "out" / "particles.csv");
  std::string line;
  std::getline(particles, line);
  EXPECT_EQ(line, "t,id,x,y,z,state");
  std::getline(particles, line);
  EXPECT_THAT(line, HasSubstr(",in_bucket"));
  std::ifstream executed(dir / "out" / "executed.csv");
  std::getline(executed, line);
  EXPECT_THAT(line, HasSubstr("t,swing,boom,stick,bucket"));
}

TEST(ExecuteCommand, RepeatsTheInRunExecutionOfATrialExactly) {
  // `execute --phases result.json` on a trial's saved trajectory gives the in-run execution
  // report, field for field: the trial's seed, settings and perturbed scene are taken from its
  // result.json (the trajectory CSV round-trips at 17 digits).
  const fs::path dir = temp_dir("repeat");
  RunOptions run;
  run.scene_file = std::string(BACKHOE_SCENES_DIR) + "/truck_loading.yaml";
  run.planner = "interpolation";
  run.seed = 3;
  run.out_dir = (dir / "trial").string();
  run.export_failures = false;
  run.perturbation.truck = {PerturbationDistribution::kGaussian, 0.15, 3.0 * M_PI / 180.0, 0.0};
  run.perturbation.pile = {PerturbationDistribution::kUniform, 0.3, 0.0, 0.1};
  ASSERT_TRUE(run_trial(run).solved);
  std::ifstream result_in(dir / "trial" / "result.json");
  const nlohmann::json result = nlohmann::json::parse(result_in);
  ASSERT_TRUE(result.contains("execution"));
  ASSERT_FALSE(result["perturbation"].empty());

  ExecuteOptions o = options_for(dir / "trial" / "trajectory.csv", dir / "out");
  o.phases_file = (dir / "trial" / "result.json").string();
  std::ostringstream log;
  ASSERT_EQ(run_execute(o, log), 0);
  std::ifstream in(dir / "out" / "execution.json");
  nlohmann::json repeated = nlohmann::json::parse(in);
  nlohmann::json in_run = result["execution"];
  for (nlohmann::json* j : {&repeated, &in_run}) {
    for (const char* key : {"wall_time_s", "cpu_time_s", "real_time_factor", "cpu_profile_s",
                            "scene", "trajectory"}) {
      j->erase(key);
    }
  }
  EXPECT_EQ(repeated, in_run) << "repeated " << repeated.dump(1) << "\nin run " << in_run.dump(1);
  // The unperturbed scene is not the trial's: named, nothing written.
  nlohmann::json edited = result;
  edited["perturbation"]["truck dx"] = 0.5;
  std::ofstream(dir / "edited.json") << edited.dump();
  o.phases_file = (dir / "edited.json").string();
  o.out_dir = (dir / "out2").string();
  EXPECT_THAT([&] { run_execute(o, log); }, ::testing::ThrowsMessage<std::invalid_argument>(AllOf(
                                                HasSubstr("edited.json"), HasSubstr("truck dx"))));
  EXPECT_FALSE(fs::exists(dir / "out2"));
}

}  // namespace
}  // namespace backhoe
