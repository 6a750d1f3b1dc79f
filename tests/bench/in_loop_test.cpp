// Perception in the loop (`run --in-loop-hz`, issue 20): each phase planned when it starts, on
// the perceived map as it stands then, while frames from the simulated arm's joint states grow
// the map; the default path (plan every phase first, execute once) is left as it was.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "tests/support/run_command.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

class InLoop : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("in_loop_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
            "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // One trial of truck_loading (dig, carry, dump, return) with the perturbation paper-perceived
  // draws, planned by rrtconnect on the perceived octree; `extra` adds flags.
  json run(const std::string& name, const std::string& extra) {
    const fs::path out = dir_ / name;
    const std::string args =
        "run --scene " + std::string(BACKHOE_SCENES_DIR) +
        "/truck_loading.yaml --planner rrtconnect --seed 2 --backend octree --map-source "
        "perceived --check-limit 1000000 --no-export-failures --perturbation "
        "'{\"truck\":{\"distribution\":\"gaussian\",\"xy_m\":0.15,\"yaw_deg\":3},"
        "\"pile\":{\"distribution\":\"uniform\",\"xy_m\":0.3,\"height_m\":0.1},"
        "\"obstacles\":{\"distribution\":\"gaussian\",\"xy_m\":0.1,\"yaw_deg\":5}}' --out " +
        out.string() + " " + extra;
    const backhoe::testing::CommandOutput r = backhoe::testing::run_backhoe_bench(args);
    EXPECT_EQ(r.exit_code, 0) << r.text;
    std::ifstream in(out / "result.json");
    EXPECT_TRUE(in.good()) << r.text;
    return in ? json::parse(in) : json::object();
  }

  static std::vector<std::string> lines(const fs::path& file) {
    std::ifstream in(file);
    std::vector<std::string> out;
    for (std::string line; std::getline(in, line);) out.push_back(line);
    return out;
  }

  fs::path dir_;
};

// One in-loop trial (a frame every 2 s of execution) against the same trial without the flag.
// The map grows while the arm works, and every phase after the first is planned on a map with
// the frames of the phases before it. Without the flag there is no in-loop record; the in-loop
// run plans its first phase on the same map as the default run, so the two first phases and the
// executed joints up to the end of the first phase are the same (the loop continues the one
// simulation, and phase 0's reference is the default run's until it ends).
TEST_F(InLoop, TheMapGrowsEachPhaseIsPlannedOnItAndTheDefaultRunIsAsBefore) {
  const double hz = 0.5;
  const json r = run("loop", "--in-loop-hz 0.5");
  ASSERT_TRUE(r["perception"].contains("in_loop")) << r.dump(1);
  const json& loop = r["perception"]["in_loop"];
  EXPECT_EQ(loop["frame_hz"], hz);
  ASSERT_TRUE(r["solved"].get<bool>()) << r.dump(1);
  ASSERT_FALSE(r["execution"].is_null());
  const json& phases = loop["phases"];
  ASSERT_EQ(phases.size(), r["phases"].size());
  ASSERT_GE(phases.size(), 3u);
  // The first phase on the scan's map (one frame at the start pose), the same map the
  // perception record describes.
  EXPECT_EQ(phases[0]["phase"], r["phases"][0]["name"]);
  EXPECT_EQ(phases[0]["frames"], 1);
  EXPECT_EQ(phases[0]["map_iou"], r["perception"]["map_iou"]);
  for (size_t i = 1; i < phases.size(); ++i) {
    EXPECT_EQ(phases[i]["phase"], r["phases"][i]["name"]);
    // A frame every 1 / hz s of the phase before: the map it is planned on has them.
    const double before_s = r["phases"][i - 1]["duration_s"].get<double>();
    EXPECT_GE(phases[i]["frames"].get<int>() - phases[i - 1]["frames"].get<int>(),
              static_cast<int>(before_s * hz) - 1)
        << "phase " << i;
    EXPECT_GE(phases[i]["occupied_voxels"].get<double>(),
              0.9 * phases[i - 1]["occupied_voxels"].get<double>());
  }
  // Every frame fused: one every 1 / hz s over the executed reference.
  const double cycle_s = r["cycle_time_s"].get<double>();
  EXPECT_NEAR(loop["frames"].get<double>(), cycle_s * hz, 2.0);
  EXPECT_EQ(loop["end"]["frames"].get<int>(), 1 + loop["frames"].get<int>());
  // More of the site known at the end than at the start, and for the last phase.
  EXPECT_GT(loop["end"]["occupied_voxels"].get<double>(),
            1.2 * phases[0]["occupied_voxels"].get<double>());
  EXPECT_GT(loop["end"]["recall"].get<double>(), phases[0]["recall"].get<double>() + 0.02);
  EXPECT_GT(phases.back()["recall"].get<double>(), phases[0]["recall"].get<double>());
  EXPECT_GT(loop["time_s"].get<double>(), 0.0);
  EXPECT_GT(loop["wall_s"].get<double>(), 0.0);
  EXPECT_GT(loop["real_time_factor"].get<double>(), 0.0);
  EXPECT_TRUE(fs::exists(dir_ / "loop" / "executed.csv"));
  EXPECT_TRUE(fs::exists(dir_ / "loop" / "map.bt"));

  const json plain = run("plain", "");
  EXPECT_FALSE(plain["perception"].contains("in_loop"));
  const json& p0 = plain["phases"][0];
  const json& l0 = r["phases"][0];
  EXPECT_EQ(p0["end_q"], l0["end_q"]);
  EXPECT_EQ(p0["duration_s"], l0["duration_s"]);
  EXPECT_EQ(p0["collision_checks"], l0["collision_checks"]);
  EXPECT_EQ(plain["perception"]["map_iou"], r["perception"]["map_iou"]);
  const std::vector<std::string> a = lines(dir_ / "plain" / "executed.csv");
  const std::vector<std::string> b = lines(dir_ / "loop" / "executed.csv");
  // executed.csv: a header, then one row per 1/120 s step.
  const size_t first_phase_rows = static_cast<size_t>(p0["duration_s"].get<double>() * 120.0);
  ASSERT_GT(first_phase_rows, 10u);
  ASSERT_GT(a.size(), first_phase_rows);
  ASSERT_GT(b.size(), first_phase_rows);
  for (size_t i = 0; i < first_phase_rows; ++i) ASSERT_EQ(a[i], b[i]) << "row " << i;
}

}  // namespace
