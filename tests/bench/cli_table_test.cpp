// Bad command-line input for every backhoe-bench subcommand, as a table: wrong flags, wrong
// values, wrong or unusable files. Each row names what the user typed, the message substring
// they must see and the exit code; no row may leave a result file behind.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "tests/support/run_command.h"

namespace fs = std::filesystem;

namespace {

using ::testing::HasSubstr;

// Every usage error exits 2: our own checks of bad input and CLI11's parse errors alike
// (conversion, validation, a required option missing, extra arguments; issue 19).
constexpr int kBadInput = 2;
constexpr int kCliConversion = 2;
constexpr int kCliValidation = 2;
constexpr int kCliRequired = 2;
constexpr int kCliExtras = 2;

using Output = backhoe::testing::CommandOutput;  // stdout and stderr together

Output run_cli(const std::string& args) { return backhoe::testing::run_backhoe_bench(args); }

std::vector<std::string> files_under(const fs::path& dir) {
  std::vector<std::string> files;
  std::error_code ec;
  if (!fs::exists(dir, ec)) return files;
  for (const auto& entry : fs::recursive_directory_iterator(dir, ec)) {
    if (entry.is_regular_file()) files.push_back(entry.path().string());
  }
  return files;
}

struct Case {
  std::string args;      ///< with OUT standing for a fresh output folder
  std::string expected;  ///< substring of the output
  int exit_code;
};

class CliTable : public ::testing::Test {
 protected:
  void SetUp() override {
    fs::create_directories(root_);
    // A scene whose robot file is missing, and a "folder" that is a regular file.
    std::ifstream in(std::string(BACKHOE_TEST_DATA_DIR) + "/scenes/valid_minimal.yaml");
    std::ofstream(root_ / "no_robot.yaml") << in.rdbuf();
    std::ofstream(root_ / "a_file") << "not a folder\n";
    std::ofstream(root_ / "empty.yaml");
    fs::create_directories(root_ / "empty_dir");
    std::ofstream(root_ / "not_json.json") << "{ not json\n";
    std::ofstream(root_ / "bad.csv") << "t,swing,boom,stick,bucket\n0,0,0.5,1.5,nan_here\n";
    // The machine standing still at its initial joints for 0.2 s: a valid trajectory.
    std::ofstream(root_ / "still.csv")
        << "t,swing,boom,stick,bucket\n0,0,0.5235987755982988,1.5707963267948966,"
           "0.5235987755982988\n0.2,0,0.5235987755982988,1.5707963267948966,0.5235987755982988\n";
    fs::create_directories(root_ / "current");
    std::ofstream(root_ / "current" / "summary.json") << "{}\n";
    // Experiment files: one good, and one per mistake (the line at fault is line 5 or 6).
    const std::string head =
        "name: table\nscenes: [" + scene_ + "]\nplanners: [interpolation]\nseeds: [1]\n";
    std::ofstream(root_ / "experiment.yaml") << head;
    std::ofstream(root_ / "exp_bad_distribution.yaml")
        << head << "perturbation:\n  truck: {distribution: unifo, xy_m: 0.1}\n";
    std::ofstream(root_ / "exp_negative_spread.yaml")
        << head << "perturbation:\n  pile:\n    xy_m: -0.3\n";
    std::ofstream(root_ / "exp_unknown_knob.yaml")
        << head << "perturbation:\n  crane: {xy_m: 0.3}\n";
    std::ofstream(root_ / "exp_list_key.yaml") << head << "? [a, b]\n: 1\n";
    std::ofstream(root_ / "exp_time_limit.yaml") << head << "time_limit: 0\n";
    std::ofstream(root_ / "exp_time_limit_nan.yaml") << head << "time_limit: .nan\n";
    std::ofstream(root_ / "exp_seed.yaml")
        << "name: table\nscenes: [" << scene_ << "]\nplanners: [interpolation]\nseeds: [-1]\n";
    std::ofstream(root_ / "exp_planner.yaml")
        << "name: table\nscenes: [" << scene_ << "]\nplanners: [interpolation, RRT]\nseeds: [1]\n";
    std::ofstream(root_ / "exp_param.yaml")
        << "name: table\nscenes: [" << scene_
        << "]\nplanners:\n  - {name: interpolation, params: {sample_dt: -1}}\nseeds: [1]\n";
    std::ofstream(root_ / "exp_scene.yaml")
        << "name: table\nscenes: [no_such_scene.yaml]\nplanners: [interpolation]\nseeds: [1]\n";
    std::ofstream(root_ / "exp_backend.yaml")
        << head << "collision:\n  - {backend: octree, resolution: -0.1}\n";
    std::ofstream(root_ / "exp_limits.yaml") << head << "limits: {memory_mb: lots}\n";
    std::ofstream(root_ / "exp_unknown.yaml")
        << head << "collision:\n  - {backend: octree, map: perceived, unknown: nowhere}\n";
    std::ofstream(root_ / "exp_unknown_oracle.yaml")
        << head << "collision:\n  - {backend: octree, map: oracle,\n     unknown: occupied}\n";
  }
  void TearDown() override { fs::remove_all(root_); }

  void check(const std::vector<Case>& cases) {
    int i = 0;
    for (const Case& c : cases) {
      const fs::path out = root_ / ("out" + std::to_string(i++));
      std::string args = c.args;
      for (size_t at = args.find("OUT"); at != std::string::npos; at = args.find("OUT", at)) {
        args.replace(at, 3, out.string());
      }
      for (size_t at = args.find("TMP"); at != std::string::npos; at = args.find("TMP", at)) {
        args.replace(at, 3, root_.string());
      }
      const Output o = run_cli(args);
      EXPECT_EQ(o.exit_code, c.exit_code) << args << "\n" << o.text;
      EXPECT_THAT(o.text, HasSubstr(c.expected)) << args;
      EXPECT_THAT(files_under(out), ::testing::IsEmpty()) << args;
      EXPECT_THAT(o.text, ::testing::Not(HasSubstr("terminate called"))) << args;
    }
  }

  fs::path root_ = fs::temp_directory_path() / ("backhoe_cli_table_" + std::to_string(::getpid()));
  const std::string scene_ = std::string(BACKHOE_SCENES_DIR) + "/truck_loading.yaml";
  const std::string bad_yaml_ = std::string(BACKHOE_TEST_DATA_DIR) + "/scenes/bad_syntax.yaml";
};

TEST_F(CliTable, TopLevel) {
  check({
      {"", "a command is required", kBadInput},
      {"frobnicate", "frobnicate", kCliExtras},
      {"--frobnicate", "--frobnicate", kCliExtras},
      {"scenes --dir /no/such/dir", "/no/such/dir", kCliValidation},
      {"scenes extra", "extra", kCliExtras},
      {"planners --verbose", "--verbose", kCliExtras},
      {"scene", "scene: a subcommand is required", kBadInput},
      {"scene frobnicate", "frobnicate", kCliExtras},
  });
}

TEST_F(CliTable, SceneCheck) {
  check({
      {"scene check", "FILE is required", kCliRequired},
      {"scene check /no/such/file.yaml", "/no/such/file.yaml", kBadInput},
      {"scene check " + bad_yaml_, "bad_syntax.yaml:", kBadInput},
      {"scene check TMP/empty.yaml", "empty.yaml", kBadInput},
      {"scene check TMP/a_file", "a_file", kBadInput},
      {"scene check TMP/no_robot.yaml", "robot.urdf", kBadInput},
      {"scene check " + scene_ + " " + scene_, scene_, kCliExtras},
  });
}

TEST_F(CliTable, Run) {
  const std::string base = "run --scene " + scene_ + " --planner interpolation --seed 1 --out OUT";
  check({
      {"run", "is required", kCliRequired},
      {"run --scene " + scene_ + " --seed 1 --out OUT", "--planner is required", kCliRequired},
      {"run --scene " + scene_ + " --planner interpolation --seed 1", "--out is required",
       kCliRequired},
      {base + " --bogus", "--bogus", kCliExtras},
      // A seed is taken as typed: no wrapping of negatives, no saturation of huge numbers.
      {"run --scene " + scene_ + " --planner interpolation --seed -1 --out OUT",
       "'-1': expected a whole number", kCliValidation},
      {"run --scene " + scene_ + " --planner interpolation --seed 1.5 --out OUT", "'1.5'",
       kCliValidation},
      {"run --scene " + scene_ + " --planner interpolation --seed 18446744073709551616 --out OUT",
       "'18446744073709551616'", kCliValidation},
      {base + " --time-limit abc", "abc", kCliValidation},
      {base + " --time-limit -3", "-3", kCliValidation},
      {base + " --map-resolution x", "x", kCliConversion},
      {"run --scene /no/such/scene.yaml --planner interpolation --seed 1 --out OUT",
       "/no/such/scene.yaml", kBadInput},
      {"run --scene " + bad_yaml_ + " --planner interpolation --seed 1 --out OUT",
       "bad_syntax.yaml:", kBadInput},
      {"run --scene TMP/no_robot.yaml --planner interpolation --seed 1 --out OUT", "robot.urdf",
       kBadInput},
      {"run --scene " + scene_ + " --planner '' --seed 1 --out OUT", "unknown planner ''",
       kBadInput},
      {"run --scene " + scene_ + " --planner RRT --seed 1 --out OUT", "unknown planner 'RRT'",
       kBadInput},
      {base + " --param sample_dt=", "parameter 'sample_dt'", kBadInput},
      {base + " --param sample_dt=abc", "parameter 'sample_dt': got 'abc'", kBadInput},
      {base + " --param sample_dt=nan", "parameter 'sample_dt': got 'nan'", kBadInput},
      {base + " --param sample_dt=1e9", "parameter 'sample_dt': got '1e9'", kBadInput},
      {base + " --param no_such_param=1", "no_such_param", kBadInput},
      {base + " --param =1", "expected NAME=VALUE", kBadInput},
      {base + " --backend ''", "--backend ''", kBadInput},
      {base + " --map-source perceived", "--map-source perceived with --backend exact", kBadInput},
      {base + " --scan-sweep 90", "--scan-sweep without --map-source perceived", kBadInput},
      {base + " --backend octree --map-source perceived --scan-sweep 400", "--scan-sweep 400",
       kBadInput},
      {base + " --backend octree --map-source perceived --scan-sweep 90 --scan-frames 0",
       "--scan-frames 0", kBadInput},
      {base + " --backend octree --map-source perceived --in-loop-hz -1", "--in-loop-hz -1",
       kBadInput},
      {base + " --backend octree --map-source perceived --in-loop-hz 100",
       "--in-loop-hz 100.000000: expected 0 (off) to 60", kBadInput},
      {base + " --backend octree --map-source perceived --in-loop-hz nan", "--in-loop-hz nan",
       kBadInput},
      {base + " --backend octree --in-loop-hz 2", "--in-loop-hz without --map-source perceived",
       kBadInput},
      {base + " --backend octree --map-source perceived --in-loop-hz 2 --no-execute",
       "--in-loop-hz with --no-execute", kBadInput},
      {base + " --in-loop-hz x", "x", kCliConversion},
      {base + " --backend octree --map-source perceived --monitor",
       "--monitor without --in-loop-hz", kBadInput},
      {base + " --goals perceived", "--goals perceived without --map-source perceived", kBadInput},
      {base + " --backend octree --goals perceived",
       "--goals perceived without --map-source perceived", kBadInput},
      {base + " --goals truth", "--goals 'truth': expected scene or perceived", kBadInput},
      {base + " --unknown occupied", "--unknown occupied without --map-source perceived",
       kBadInput},
      {base + " --backend octree --unknown near-arm",
       "--unknown near-arm without --map-source perceived", kBadInput},
      {base + " --backend octree --map-source perceived --unknown obstacle",
       "--unknown 'obstacle': expected free, occupied or near-arm", kBadInput},
      {base + " --backend fast --map-source perceived --unknown ''",
       "--unknown '': expected free, occupied or near-arm", kBadInput},
      {base + " --backend octree --map-resolution -0.1", "--map-resolution -0.1", kBadInput},
      {base + " --backend fast --map-resolution nan", "--map-resolution nan", kBadInput},
      {"run --scene " + scene_ + " --planner interpolation --seed 1 --out TMP/a_file", "a_file",
       kBadInput},
      {"run --scene " + scene_ + " --planner interpolation --seed 1 --out TMP/a_file/sub", "a_file",
       kBadInput},
  });
}

TEST_F(CliTable, DemoGenerate) {
  check({
      {"demo", "demo: a subcommand is required", kBadInput},
      {"demo frobnicate", "frobnicate", kCliExtras},
      {"demo generate --out OUT --count 0", "--count", kCliValidation},
      {"demo generate --out OUT --count 101", "--count", kCliValidation},
      {"demo generate --out OUT --count many", "many", kCliValidation},
      {"demo generate --out OUT --dt 0", "--dt", kCliValidation},
      {"demo generate --out OUT --dt 1", "--dt", kCliValidation},
      {"demo generate --out OUT --seed x", "'x': expected a whole number", kCliValidation},
      {"demo generate --out OUT --seed -2", "'-2'", kCliValidation},
      {"demo generate --out OUT --shake", "--shake", kCliExtras},
      {"demo generate --out OUT --scene /no/such/scene.yaml", "/no/such/scene.yaml", kBadInput},
      {"demo generate --out OUT --scene " + bad_yaml_, "bad_syntax.yaml:", kBadInput},
      {"demo generate --out OUT --scene TMP/no_robot.yaml", "robot.urdf", kBadInput},
      {"demo generate --scene " + scene_ + " --out TMP/a_file", "a_file", kBadInput},
  });
}

TEST_F(CliTable, Perceive) {
  check({
      {"perceive --out OUT", "--scene is required", kCliRequired},
      {"perceive --scene " + scene_, "--out is required", kCliRequired},
      {"perceive --scene " + scene_ + " --out OUT --frames 0", "--frames 0", kBadInput},
      {"perceive --scene " + scene_ + " --out OUT --frames two", "two", kCliConversion},
      {"perceive --scene " + scene_ + " --out OUT --sweep-deg nan", "--sweep-deg", kBadInput},
      {"perceive --scene " + scene_ + " --out OUT --resolution 0", "resolution", kBadInput},
      {"perceive --scene " + scene_ + " --out OUT --resolution -1", "resolution", kBadInput},
      {"perceive --scene " + scene_ + " --out OUT --seed -4", "'-4'", kCliValidation},
      {"perceive --scene /no/such/scene.yaml --out OUT", "/no/such/scene.yaml", kBadInput},
      {"perceive --scene " + bad_yaml_ + " --out OUT", "bad_syntax.yaml:", kBadInput},
      {"perceive --scene TMP/no_robot.yaml --out OUT", "robot.urdf", kBadInput},
      {"perceive --scene " + scene_ + " --out TMP/a_file", "a_file", kBadInput},
  });
}

TEST_F(CliTable, Experiment) {
  const std::string good = "experiment TMP/experiment.yaml --out OUT --no-progress";
  check({
      {"experiment", "FILE is required", kCliRequired},
      {"experiment /no/such/experiment.yaml --out OUT", "/no/such/experiment.yaml", kBadInput},
      {"experiment TMP/empty.yaml --out OUT", "empty.yaml", kBadInput},
      {"experiment " + bad_yaml_ + " --out OUT", "bad_syntax.yaml:", kBadInput},
      {"experiment TMP/empty_dir --out OUT", "empty_dir: not found", kBadInput},
      {good + " --bogus", "--bogus", kCliExtras},
      {good + " --jobs 0", "--jobs", kCliValidation},
      {good + " --jobs two", "two", kCliValidation},
      {good + " --shard 0/2", "--shard '0/2': expected K/N", kBadInput},
      {good + " --shard 3/2", "--shard '3/2': expected K/N", kBadInput},
      {good + " --shard half", "--shard 'half'", kBadInput},
      // The line of the entry at fault, with the experiment file (issue 10's finding).
      {"experiment TMP/exp_bad_distribution.yaml --out OUT",
       "exp_bad_distribution.yaml:6: perturbation: truck: perturbation distribution 'unifo'",
       kBadInput},
      {"experiment TMP/exp_negative_spread.yaml --out OUT",
       "exp_negative_spread.yaml:7: perturbation: spread -0.3", kBadInput},
      {"experiment TMP/exp_unknown_knob.yaml --out OUT",
       "exp_unknown_knob.yaml:6: perturbation: unknown element 'crane'", kBadInput},
      {"experiment TMP/exp_list_key.yaml --out OUT", "exp_list_key.yaml:5", kBadInput},
      {"experiment TMP/exp_time_limit.yaml --out OUT", "exp_time_limit.yaml:5: time_limit",
       kBadInput},
      {"experiment TMP/exp_time_limit_nan.yaml --out OUT", "exp_time_limit_nan.yaml:5: time_limit",
       kBadInput},
      {"experiment TMP/exp_seed.yaml --out OUT", "exp_seed.yaml:4: seeds: got '-1'", kBadInput},
      {"experiment TMP/exp_planner.yaml --out OUT", "exp_planner.yaml:3: unknown planner 'RRT'",
       kBadInput},
      {"experiment TMP/exp_param.yaml --out OUT", "exp_param.yaml:4: parameter 'sample_dt'",
       kBadInput},
      {"experiment TMP/exp_scene.yaml --out OUT",
       "exp_scene.yaml:2: scene 'no_such_scene.yaml': not found", kBadInput},
      {"experiment TMP/exp_backend.yaml --out OUT", "exp_backend.yaml:6: resolution", kBadInput},
      {"experiment TMP/exp_unknown.yaml --out OUT",
       "exp_unknown.yaml:6: unknown 'nowhere': expected free, occupied or near-arm", kBadInput},
      {"experiment TMP/exp_unknown_oracle.yaml --out OUT",
       "exp_unknown_oracle.yaml:7: unknown: occupied: unknown space is the cells the sensors did "
       "not see",
       kBadInput},
      {"experiment TMP/exp_limits.yaml --out OUT", "exp_limits.yaml:5: memory_mb: got 'lots'",
       kBadInput},
      {"experiment TMP/experiment.yaml --out TMP/a_file --no-progress", "a_file", kBadInput},
      {"experiment TMP/experiment.yaml --out TMP/a_file/sub --no-progress", "a_file", kBadInput},
  });
}

TEST_F(CliTable, Report) {
  check({
      {"report", "DIR is required", kCliRequired},
      {"report /no/such/results", "report /no/such/results: no finished trials", kBadInput},
      {"report TMP/empty_dir", "empty_dir: no finished trials", kBadInput},
      {"report TMP/a_file", "a_file: no finished trials", kBadInput},
      {"report TMP/empty_dir TMP/empty_dir", "empty_dir", kCliExtras},
      {"report TMP/empty_dir --html", "--html", kCliExtras},
  });
}

TEST_F(CliTable, Merge) {
  check({
      {"merge TMP/empty_dir", "--out is required", kCliRequired},
      {"merge --out OUT", "INPUTS is required", kCliRequired},
      {"merge --out OUT /no/such/results", "merge: /no/such/results is not a result folder",
       kBadInput},
      {"merge --out OUT TMP/empty_dir", "empty_dir is not a result folder", kBadInput},
      {"merge --out OUT TMP/a_file", "a_file is not a result folder", kBadInput},
      {"merge --out OUT TMP/empty_dir --sort", "--sort", kCliExtras},
  });
}

TEST_F(CliTable, Compare) {
  const std::string both = "compare --current TMP/empty_dir --baseline TMP/empty_dir";
  check({
      {"compare --baseline TMP/empty_dir", "--current is required", kCliRequired},
      {"compare --current TMP/empty_dir", "--baseline is required", kCliRequired},
      {"compare --current /no/such/current --baseline TMP/empty_dir", "/no/such/current",
       kBadInput},
      {both, "empty_dir", kBadInput},
      {"compare --current TMP/current --baseline TMP/empty_dir --calibration TMP/not_json.json",
       "not_json.json: malformed JSON", kBadInput},
      {both + " --max-success-drop lots", "lots", kCliConversion},
      {both + " --warn-time-ratio x", "x", kCliConversion},
      {both + " --quiet", "--quiet", kCliExtras},
  });
}

TEST_F(CliTable, Execute) {
  const std::string base = "execute --scene " + scene_ + " --out OUT --trajectory ";
  check({
      {"execute --scene " + scene_ + " --out OUT", "--trajectory is required", kCliRequired},
      {"execute --trajectory TMP/bad.csv --out OUT", "--scene is required", kCliRequired},
      {"execute --scene " + scene_ + " --trajectory TMP/bad.csv", "--out is required",
       kCliRequired},
      {base + "/no/such/trajectory.csv", "/no/such/trajectory.csv", kBadInput},
      {base + "TMP/bad.csv", "bad.csv:2", kBadInput},
      {base + "TMP/empty.yaml", "empty.yaml", kBadInput},
      {base + "TMP/bad.csv --seed -1", "'-1': expected a whole number", kCliValidation},
      {base + "TMP/bad.csv --record-hz fast", "fast", kCliConversion},
      {"execute --scene /no/such/scene.yaml --out OUT --trajectory TMP/bad.csv",
       "/no/such/scene.yaml", kBadInput},
      {"execute --scene " + bad_yaml_ + " --out OUT --trajectory TMP/bad.csv",
       "bad_syntax.yaml:", kBadInput},
      {base + "TMP/still.csv --phases TMP/not_json.json", "not_json.json", kBadInput},
      {base + "TMP/still.csv --phases /no/such/result.json", "/no/such/result.json", kBadInput},
      {base + "TMP/bad.csv --hydraulic", "--hydraulic", kCliExtras},
  });
}

TEST_F(CliTable, Export) {
  check({
      {"export --out OUT", "--trial is required", kCliRequired},
      {"export --trial /no/such/trial --out OUT", "--trial /no/such/trial: not a folder",
       kBadInput},
      {"export --trial TMP/a_file --out OUT", "a_file: not a folder", kBadInput},
      {"export --trial TMP/empty_dir --out OUT", "empty_dir", kBadInput},
      {"export --trial TMP/empty_dir --out OUT --spill-threshold 2", "--spill-threshold",
       kCliValidation},
      {"export --trial TMP/empty_dir --out OUT --spill-threshold x", "x", kCliValidation},
      {"export --trial TMP/empty_dir --out OUT --meshes", "--meshes", kCliExtras},
  });
}

TEST_F(CliTable, PerceiveMore) {
  const std::string base = "perceive --scene " + scene_ + " --out OUT";
  check({
      {base + " --frames -2", "--frames -2", kBadInput},
      {base + " --sweep-deg wide", "wide", kCliConversion},
      {base + " --resolution nan", "resolution", kBadInput},
      {base + " --seed 1.5", "'1.5'", kCliValidation},
      {base + " --lidar", "--lidar", kCliExtras},
      {"perceive --scene TMP/empty.yaml --out OUT", "empty.yaml", kBadInput},
      {"perceive --scene TMP/empty_dir --out OUT", "empty_dir", kBadInput},
  });
}

}  // namespace
