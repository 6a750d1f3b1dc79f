// `backhoe-bench execute`: bad input is rejected before anything is written; a good trajectory
// writes execution.json, executed.csv and particles.csv.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "bench/execute_command.h"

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

}  // namespace
}  // namespace backhoe
