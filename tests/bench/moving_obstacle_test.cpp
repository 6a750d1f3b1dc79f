// A moving obstacle end to end (issue 20): on worker_crossing the worker walks onto the carry's
// arc at a seeded time; a trial planned ahead on the scene (the worker where it stood before it
// walked) executes through it in Bullet, and result.json says so: the drawn start, the contact
// named after the worker, the nearest approach 0 and a collision verdict.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "core/scene/obstacle_motion.h"
#include "core/scene/scene.h"
#include "tests/support/run_command.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace backhoe {
namespace {

TEST(MovingObstacleTrial, PlannedAheadTheArmExecutesThroughTheWalkingWorkerAndTheTrialSaysSo) {
  const std::string scene_file = std::string(BACKHOE_SCENES_DIR) + "/worker_crossing.yaml";
  const fs::path out = fs::temp_directory_path() / "moving_obstacle_trial_test";
  fs::remove_all(out);
  // Seed 2 draws a start of 1.16 s: the worker stands on the arc from 3.7 s, as the carry
  // (from 1.5 s) swings through it.
  const testing::CommandOutput r = testing::run_backhoe_bench(
      "run --scene " + scene_file +
      " --planner rrtconnect --seed 2 --check-limit 1000000 --no-export-failures --out " +
      out.string());
  ASSERT_EQ(r.exit_code, 0) << r.text;
  std::ifstream in(out / "result.json");
  ASSERT_TRUE(in.good()) << r.text;
  const json result = json::parse(in);
  ASSERT_TRUE(result.contains("moving_obstacles")) << result.dump(2);
  ASSERT_EQ(result["moving_obstacles"].size(), 1u);
  const json& worker = result["moving_obstacles"][0];
  // The start is the scene's draw for the seed.
  Scene scene = load_scene(scene_file);
  draw_obstacle_motions(&scene, 2);
  EXPECT_EQ(worker["start_s"].get<double>(), scene.obstacles.back().motion->start_s);
  EXPECT_EQ(worker["arrival_s"].get<double>(), obstacle_arrival_s(scene.obstacles.back()));
  // Planned ahead: no monitor, no stop; the arm met it after it started walking.
  EXPECT_EQ(worker["stops"], 0);
  EXPECT_TRUE(worker["executed"].get<bool>());
  EXPECT_TRUE(worker["executed_through"].get<bool>());
  EXPECT_EQ(worker["outcome"], "executed_through");
  EXPECT_EQ(worker["min_distance_m"].get<double>(), 0.0);
  const double contact_t = worker["first_contact_t_s"].get<double>();
  EXPECT_GT(contact_t, worker["start_s"].get<double>());
  bool named = false;
  for (const json& c : result["execution"]["contacts"]) {
    named = named || (c["other"] == "worker" && c["t_s"].get<double>() == contact_t);
  }
  EXPECT_TRUE(named) << result["execution"]["contacts"].dump(2);
  EXPECT_EQ(result["verdict"]["failure_mode"], "collision");
  // The planned path was checked on the exact scene with the worker at its start: valid.
  EXPECT_TRUE(result["path_valid"].get<bool>());
  std::ifstream report(out / "report.md");
  const std::string text((std::istreambuf_iterator<char>(report)), {});
  EXPECT_THAT(text, ::testing::HasSubstr("moving obstacle worker (starts at 1.16 s): "
                                         "executed_through"));
  fs::remove_all(out);
}

}  // namespace
}  // namespace backhoe
