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

namespace fs = std::filesystem;

namespace {

using ::testing::HasSubstr;

// CLI11's exit codes for parse errors (CLI::ExitCodes); our own handlers exit 2 on bad input.
constexpr int kBadInput = 2;
constexpr int kCliConversion = 104;
constexpr int kCliValidation = 105;
constexpr int kCliRequired = 106;
constexpr int kCliExtras = 109;

struct Output {
  int exit_code = -1;
  std::string text;  // stdout and stderr together
};

Output run_cli(const std::string& args) {
  const std::string command = std::string(BACKHOE_BENCH_EXE) + " " + args + " 2>&1";
  Output out;
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return out;
  std::array<char, 4096> buffer{};
  size_t n = 0;
  while ((n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0) out.text.append(buffer.data(), n);
  const int status = pclose(pipe);
  out.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return out;
}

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

}  // namespace
