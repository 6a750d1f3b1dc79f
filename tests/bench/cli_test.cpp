// The command line as a user runs it: a table of wrong flags, values and files, each with its
// message and a non-zero exit and no result file; then one real run on the default scene.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <vector>

#include "tests/support/run_command.h"
#include "tests/support/shipped_files.h"

namespace fs = std::filesystem;

namespace {

using ::testing::HasSubstr;

using Output = backhoe::testing::CommandOutput;  // stdout and stderr together

Output run_cli(const std::string& args) { return backhoe::testing::run_backhoe_bench(args); }

const std::string kScenes = BACKHOE_SCENES_DIR;
const std::string kData = BACKHOE_TEST_DATA_DIR;

class Cli : public ::testing::Test {
 protected:
  fs::path out_ = fs::temp_directory_path() / ("backhoe_cli_test_" + std::to_string(::getpid()));
  void TearDown() override { fs::remove_all(out_); }
};

TEST_F(Cli, BadInputGivesAMessageANonZeroExitAndNoResult) {
  const std::string scene = kScenes + "/truck_loading.yaml";
  const std::string out = out_.string();
  struct Case {
    std::string args;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {"", "a command is required"},
      {"frobnicate", "frobnicate"},
      {"run --scene " + scene + " --planner interpolation --seed 1 --out " + out + " --bogus",
       "--bogus"},
      {"run --scene " + scene + " --planner interpolation --out " + out, "--seed is required"},
      {"run --scene " + scene + " --planner interpolation --seed abc --out " + out, "abc"},
      {"run --scene /no/such/scene.yaml --planner interpolation --seed 1 --out " + out,
       "/no/such/scene.yaml"},
      {"run --scene " + scene + " --planner rrt-magic --seed 1 --out " + out,
       "unknown planner 'rrt-magic'"},
      {"run --scene " + scene + " --planner interpolation --seed 1 --out " + out +
           " --param sample_dt=-1",
       "parameter 'sample_dt': got '-1'"},
      {"run --scene " + scene + " --planner interpolation --seed 1 --out " + out +
           " --param nonsense",
       "expected NAME=VALUE"},
      {"run --scene " + scene + " --planner interpolation --seed 1 --out " + out +
           " --time-limit -3",
       "-3"},
      {"run --scene " + scene + " --planner interpolation --seed 1 --out " + out +
           " --task no_such_task",
       "no_such_task"},
      {"scene check /no/such/file.yaml", "/no/such/file.yaml"},
      {"run --scene " + scene + " --planner interpolation --seed 1 --out " + out +
           " --backend voxels",
       "--backend 'voxels': expected exact, fast, fast-exact or octree"},
      {"run --scene " + scene + " --planner interpolation --seed 1 --out " + out +
           " --backend fast --map-resolution 0",
       "--map-resolution 0"},
  };
  for (const Case& c : cases) {
    const Output o = run_cli(c.args);
    EXPECT_NE(o.exit_code, 0) << c.args << "\n" << o.text;
    EXPECT_THAT(o.text, HasSubstr(c.expected)) << c.args;
    EXPECT_FALSE(fs::exists(out_ / "result.json")) << c.args;
  }
}

TEST_F(Cli, MalformedSceneFixturesNameTheFileAndLine) {
  int checked = 0;
  for (const auto& entry : fs::directory_iterator(kData + "/scenes")) {
    const std::string file = entry.path().filename().string();
    if (entry.path().extension() != ".yaml" || file.rfind("bad_", 0) != 0) continue;
    const Output o = run_cli("scene check " + entry.path().string());
    EXPECT_NE(o.exit_code, 0) << entry.path();
    EXPECT_THAT(o.text, HasSubstr(entry.path().filename().string() + ":")) << o.text;
    ++checked;
  }
  EXPECT_GT(checked, 5);
}

TEST_F(Cli, ListsScenesAndPlanners) {
  const Output scenes = run_cli("scenes");
  EXPECT_EQ(scenes.exit_code, 0) << scenes.text;
  for (const std::string& name : backhoe::testing::shipped_scene_names()) {
    EXPECT_THAT(scenes.text, HasSubstr(name));
  }
  const Output planners = run_cli("planners");
  EXPECT_EQ(planners.exit_code, 0);
  EXPECT_THAT(planners.text, HasSubstr("interpolation"));
  EXPECT_THAT(planners.text, HasSubstr("sample_dt (double, 0.001:1)"));
}

TEST_F(Cli, ShippedScenesPassSceneCheck) {
  for (const std::string& name : backhoe::testing::shipped_scene_names()) {
    const Output o = run_cli("scene check " + kScenes + "/" + name + ".yaml");
    EXPECT_EQ(o.exit_code, 0) << o.text;
    EXPECT_THAT(o.text, HasSubstr("OK"));
  }
}

// Where a dump's soil lands (core/sim/dump_landing.h): the shipped trench site's dump puts it
// on its heap, and the site as it was before (a smaller, steeper heap 1.2 m farther out under
// the same goals,
// where its executed trials delivered 2 to 4 % to it) is flagged, naming the file,
// task and phase, where the soil lands and how far off.
TEST_F(Cli, SceneCheckFlagsADumpWhoseSoilMissesItsTarget) {
  const Output shipped = run_cli("scene check " + kScenes + "/trench_digging.yaml");
  EXPECT_EQ(shipped.exit_code, 0) << shipped.text;
  EXPECT_THAT(shipped.text, HasSubstr("trench_digging/dump dump onto heap 'spoil': 100 % of the "
                                      "load lands on it"));
  const Output truck = run_cli("scene check " + kScenes + "/truck_loading.yaml");
  EXPECT_EQ(truck.exit_code, 0) << truck.text;
  EXPECT_THAT(truck.text, HasSubstr("dump onto truck 'truck' bed: 100 % of the load lands on it"));

  const fs::path tree = out_ / "old_trench";
  fs::create_directories(tree / "robots");
  fs::copy_file(kScenes + "/robots/backhoe.urdf", tree / "robots" / "backhoe.urdf");
  std::ifstream in(kScenes + "/trench_digging.yaml");
  std::stringstream text;
  text << in.rdbuf();
  std::string yaml = text.str();
  const auto replace = [&](const std::string& from, const std::string& to) {
    const size_t at = yaml.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    yaml.replace(at, from.size(), to);
  };
  replace("center: [1.0, 6.2], radius: 3.5, height: 0.8",
          "center: [1.0, 7.0], radius: 2.0, height: 1.0");
  replace("offset: [0, 0.1, 2.2], psi_deg: 0", "offset: [0, -0.7, 2.0], psi_deg: 0");
  replace("offset: [0, 1.2, 2.7], psi_deg: 120", "offset: [0, 0.4, 2.5], psi_deg: 120");
  const fs::path file = tree / "old_trench.yaml";
  std::ofstream(file) << yaml;
  const Output old = run_cli("scene check " + file.string());
  EXPECT_EQ(old.exit_code, 1) << old.text;
  EXPECT_THAT(old.text, HasSubstr("problem: " + file.string() +
                                  ": trench_digging/dump dump misses heap 'spoil': "));
  EXPECT_THAT(old.text, HasSubstr("from the heap's centre (1.00, 7.00), inside its 2.00 m radius "
                                  "on a 37 deg flank, steeper than the soil's 31 deg friction "
                                  "angle"));
  EXPECT_THAT(old.text, HasSubstr("at least 80 % must"));
  // Every goal and via point is still reachable: only the dump's landing is wrong.
  EXPECT_THAT(old.text, HasSubstr("7 of 7 goal and via points reachable"));
  EXPECT_THAT(old.text, HasSubstr("INVALID"));
}

TEST_F(Cli, EveryShippedSiteHasAValidLayoutForEveryShippedRobotClass) {
  // Every robot class in scenes/robots other than the sites' own works every shipped site
  // through scenes/<robot>/<site>.yaml (the site, laid out for it or as given), and every one
  // of those files passes `scene check`: all goals and via points reachable, start valid.
  int robots = 0;
  for (const auto& entry : fs::directory_iterator(kScenes + "/robots")) {
    if (entry.path().extension() != ".urdf" || entry.path().stem() == "backhoe") continue;
    ++robots;
    const std::string robot = entry.path().stem().string();
    for (const std::string& name : backhoe::testing::shipped_scene_names()) {
      const std::string scene = kScenes + "/" + robot + "/" + name + ".yaml";
      ASSERT_TRUE(fs::exists(scene)) << "no layout of site '" << name << "' for " << robot;
      const Output o = run_cli("scene check " + scene);
      EXPECT_EQ(o.exit_code, 0) << o.text;
      EXPECT_THAT(o.text, HasSubstr("robot '" + robot + "'")) << o.text;
      EXPECT_THAT(o.text, HasSubstr("OK")) << o.text;
    }
  }
  EXPECT_GE(robots, 2);
}

TEST_F(Cli, SceneCheckForEveryShippedRobotSaysWhatIsOutOfReachAndWhy) {
  // Every shipped scene against every shipped robot class: a verdict (0 OK, 1 problems), never
  // bad input; every problem names the scene file, and a point out of reach says why.
  std::vector<fs::path> robots;
  for (const auto& entry : fs::directory_iterator(kScenes + "/robots")) {
    if (entry.path().extension() == ".urdf") robots.push_back(entry.path());
  }
  ASSERT_GE(robots.size(), 3u);
  const std::vector<std::string> verdicts = {
      "beyond reach", "below dig depth", "above dump height", "psi unreachable",
      "joint limit",  "unreachable",     "collides"};
  for (const fs::path& robot : robots) {
    for (const std::string& name : backhoe::testing::shipped_scene_names()) {
      const std::string scene = kScenes + "/" + name + ".yaml";
      const Output o = run_cli("scene check " + scene + " --robot " + robot.string());
      ASSERT_TRUE(o.exit_code == 0 || o.exit_code == 1) << o.text;
      EXPECT_THAT(o.text, HasSubstr("goal and via points reachable")) << o.text;
      std::istringstream lines(o.text);
      for (std::string line; std::getline(lines, line);) {
        if (line.find("problem: ") == std::string::npos) continue;
        if (line.find("initial") == std::string::npos) {
          EXPECT_THAT(line, HasSubstr(scene + ": ")) << line;
        }
        EXPECT_TRUE(std::any_of(verdicts.begin(), verdicts.end(), [&](const std::string& v) {
          return line.find(v) != std::string::npos;
        })) << line;
      }
    }
  }
  // The 36 t excavator reaches every goal and via point of the shipped scenes.
  for (const std::string& name : backhoe::testing::shipped_scene_names()) {
    const Output o = run_cli("scene check " + kScenes + "/" + name + ".yaml --robot " + kScenes +
                             "/robots/excavator_36t.urdf");
    EXPECT_EQ(o.exit_code, 0) << o.text;
    EXPECT_THAT(o.text, HasSubstr("carried over"));
  }
  // The compact backhoe (5 m of reach) reaches no point of truck_loading as given, and says so
  // per point (its own layout of the site is scenes/compact_backhoe/, below).
  const Output compact = run_cli("scene check " + kScenes + "/truck_loading.yaml --robot " +
                                 kScenes + "/robots/compact_backhoe.urdf");
  EXPECT_EQ(compact.exit_code, 1);
  EXPECT_THAT(compact.text, HasSubstr("truck_loading.yaml: truck_loading/dig via 0 (p_B = (8.000, "
                                      "0.000, 2.200) m, psi 100.0 deg): beyond reach: the tip is "
                                      "8.000 m from the swing axis; 'compact_backhoe' reaches"));
  EXPECT_THAT(compact.text, HasSubstr("truck_loading/dump goal"));
  EXPECT_THAT(compact.text, HasSubstr("0 of 9 goal and via points reachable"));
  EXPECT_THAT(run_cli("scene check " + kScenes + "/truck_loading.yaml --robot /no/such.urdf").text,
              HasSubstr("/no/such.urdf"));
}

TEST_F(Cli, RunWritesAResultForInterpolationOnTruckLoading) {
  const Output o =
      run_cli("run --scene " + kScenes +
              "/truck_loading.yaml --planner interpolation --seed 3 --out " + out_.string());
  ASSERT_EQ(o.exit_code, 0) << o.text;
  EXPECT_THAT(o.text, HasSubstr("seed 3"));
  ASSERT_TRUE(fs::exists(out_ / "result.json"));
  EXPECT_TRUE(fs::exists(out_ / "report.md"));
  EXPECT_TRUE(fs::exists(out_ / "trajectory.csv"));
  std::ifstream in(out_ / "result.json");
  const auto result = nlohmann::json::parse(in);
  EXPECT_EQ(result["planner"]["name"], "interpolation");
  EXPECT_EQ(result["seed"], 3);
  EXPECT_EQ(result["scene"]["name"], "truck_loading");
  ASSERT_EQ(result["phases"].size(), 4u);
  for (const auto& phase : result["phases"]) {
    EXPECT_EQ(phase["status"], "Exact solution") << phase.dump(2);
    EXPECT_TRUE(phase.value("collision_free", false)) << phase.dump(2);
    EXPECT_LT(phase.value("goal_error_m", 1.0), 0.01);
    EXPECT_LE(phase.value("max_joint_rate_ratio", 2.0), 1.05);
  }
  EXPECT_TRUE(result["solved"].get<bool>());
  EXPECT_GT(result["cycle_time_s"].get<double>(), 5.0);
  for (const auto& entry : fs::directory_iterator(out_)) {
    EXPECT_NE(entry.path().filename().string().front(), '.') << "temporary file left behind";
  }
}

// Issue 20: on a map perceived by a scan, the bucket may dig the perceived soil of the task's
// dig zone, and the arm's own silhouette leaves no phantom voxel in its way. Every phase plans on
// both sites that need no unseen obstacle (before: "goal configuration: stick_body touches map"
// at the dig), and the dense check on the exact scene passes. rrtconnect plans its dig leg by
// leg through the via points, on trench_digging into the trench floor against its end wall
// (before the soil labels followed the mesh's walls and the sensors' noise: "leg 2 of 4 (to via
// point 2): goal configuration: bucket_side_left touches map").
TEST_F(Cli, ThePerceivedMapOfAScanLetsTheBucketDigItsSoil) {
  for (const auto& [site, planner, seed] :
       {std::tuple<std::string, std::string, int>{"truck_loading", "rrtconnect", 1},
        std::tuple<std::string, std::string, int>{"trench_digging", "rrtconnect", 4}}) {
    const Output o = run_cli("run --scene " + kScenes + "/" + site + ".yaml --planner " + planner +
                             " --seed " + std::to_string(seed) +
                             " --backend octree --map-source perceived --scan-sweep 180 "
                             "--no-execute --out " +
                             out_.string());
    ASSERT_EQ(o.exit_code, 0) << o.text;
    std::ifstream in(out_ / "result.json");
    const auto result = nlohmann::json::parse(in);
    for (const auto& phase : result["phases"]) {
      EXPECT_EQ(phase["status"], "Exact solution") << site << ": " << phase.dump(2);
    }
    // Both digs have three via points: four legs, each solved.
    EXPECT_EQ(result["phases"][0]["properties"].value("via legs INTEGER", 0.0), 4.0) << site;
    EXPECT_TRUE(result["path_valid"].get<bool>()) << site;
    EXPECT_EQ(result["perception"]["scan_frames"], 12);
    fs::remove_all(out_);
  }
}

}  // namespace

// The README's "Adding a scene" recipe in a temporary tree: a scene file (here the default scene
// moved to another site: its pile elsewhere) beside its robot, found by listing the folder,
// checked, and run, with nothing registered anywhere.
TEST_F(Cli, AddingASceneIsOneFileThatScenesCheckAndRunAccept) {
  const fs::path tree = out_ / "my_scenes";
  fs::create_directories(tree / "robots");
  fs::copy_file(kScenes + "/robots/backhoe.urdf", tree / "robots" / "backhoe.urdf");
  std::ifstream shipped(kScenes + "/truck_loading.yaml");
  std::stringstream text;
  text << shipped.rdbuf();
  std::string yaml = text.str();
  const auto replace = [&](const std::string& from, const std::string& to) {
    const size_t at = yaml.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    yaml.replace(at, from.size(), to);
  };
  replace("name: truck_loading", "name: my_site");
  replace("center: [7.5, 0], radius: 2.5", "center: [7.0, 1.0], radius: 2.3");
  std::ofstream(tree / "my_site.yaml") << yaml;

  const Output listed = run_cli("scenes --dir " + tree.string() + " 2>&1");
  EXPECT_EQ(listed.exit_code, 0) << listed.text;
  EXPECT_THAT(listed.text, HasSubstr("my_site\n  file: " + (tree / "my_site.yaml").string()));
  const Output checked = run_cli("scene check " + (tree / "my_site.yaml").string() + " 2>&1");
  EXPECT_EQ(checked.exit_code, 0) << checked.text;
  EXPECT_THAT(checked.text, HasSubstr("scene 'my_site'"));
  const fs::path trial = out_ / "my_site_trial";
  const Output ran =
      run_cli("run --scene " + (tree / "my_site.yaml").string() +
              " --planner interpolation --seed 1 --no-execute --out " + trial.string() + " 2>&1");
  ASSERT_EQ(ran.exit_code, 0) << ran.text;
  std::ifstream result(trial / "result.json");
  const nlohmann::json j = nlohmann::json::parse(result);
  EXPECT_EQ(j["scene"]["name"], "my_site");
  EXPECT_FALSE(j["phases"].empty());
}
