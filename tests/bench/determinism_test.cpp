// Same seed, same result: `backhoe-bench run` twice with one seed writes the same result.json
// (wall-clock fields aside) and a byte-identical trajectory.csv, for a sampling planner
// (rrtconnect) and for dmp; another seed changes the sampling planner's path, so the seed is
// what the result depends on.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <string>

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

int run_cli(const std::string& args, std::string* text) {
  const std::string command = std::string(BACKHOE_BENCH_EXE) + " " + args + " 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return -1;
  std::array<char, 4096> buffer{};
  size_t n = 0;
  while ((n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0) text->append(buffer.data(), n);
  const int status = pclose(pipe);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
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
  return key == "planning_time_s" || key == "time_s" || key == "wall_time_s";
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

}  // namespace
