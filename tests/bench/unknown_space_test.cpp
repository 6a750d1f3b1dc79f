// `run --unknown` (issue 20) end to end: free is the map as before, occupied and near-arm add the
// unseen cells of the arm's reach as obstacles while the start pose stays valid and the dig
// zone's soil diggable, and result.json records what they added.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "bench/trial/run_trial.h"
#include "bench/trial/trial_result.h"

namespace fs = std::filesystem;

namespace backhoe {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

fs::path temp_dir(const std::string& name) {
  // The pid: other checkouts on the machine may run this test at the same time.
  const fs::path dir = fs::temp_directory_path() /
                       ("backhoe_unknown_space_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string file_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// One frame at the start pose on a perceived octree of 0.2 m (an eighth of the cells a 0.1 m
// map's policy adds: seconds, not tens of them), interpolation, nothing executed.
RunOptions perceived_trial(UnknownPolicy unknown, const fs::path& out) {
  RunOptions o;
  o.map_resolution_m = 0.2;
  o.check_dt_s = 0.1;  // the exact scene's dense check of each phase is what costs here
  o.scene_file = std::string(BACKHOE_SCENES_DIR) + "/truck_loading.yaml";
  o.planner = "interpolation";
  o.seed = 2;
  o.out_dir = out.string();
  o.backend = CollisionBackend::kOctree;
  o.map_source = MapSource::kPerceived;
  o.unknown = unknown;
  o.execute = false;
  o.export_failures = false;
  return o;
}

// Free (the default) writes no unknown block, and no policy touches the sensors' map: map.bt
// and its voxel count are the same under free and occupied. One collision check per phase: the
// maps are what is compared, not the plans.
TEST(UnknownSpacePolicy, FreeIsTheDefaultAndThePoliciesLeaveTheSensorsMapAlone) {
  const fs::path dir = temp_dir("free");
  RunOptions free_policy = perceived_trial(UnknownPolicy::kFree, dir / "free");
  RunOptions occupied = perceived_trial(UnknownPolicy::kOccupied, dir / "occupied");
  EXPECT_EQ(RunOptions{}.unknown, UnknownPolicy::kFree);
  free_policy.check_limit = occupied.check_limit = 1;
  run_trial(free_policy);
  run_trial(occupied);
  const nlohmann::json a = nlohmann::json::parse(file_text(dir / "free" / "result.json"));
  EXPECT_FALSE(a.at("perception").contains("unknown"));
  EXPECT_EQ(file_text(dir / "free" / "map.bt"), file_text(dir / "occupied" / "map.bt"));
  const TrialResult f = read_trial_result((dir / "free").string());
  const TrialResult o = read_trial_result((dir / "occupied").string());
  EXPECT_FALSE(f.perception->unknown.has_value());
  ASSERT_TRUE(o.perception->unknown.has_value());
  EXPECT_EQ(o.perception->occupied_voxels, f.perception->occupied_voxels);
  EXPECT_EQ(o.perception->map_iou, f.perception->map_iou);
  fs::remove_all(dir);
}

TEST(UnknownSpacePolicy, OccupiedAndNearArmAddTheUnseenReachAndKeepTheStartValid) {
  const fs::path dir = temp_dir("occupied");
  run_trial(perceived_trial(UnknownPolicy::kOccupied, dir / "occupied"));
  run_trial(perceived_trial(UnknownPolicy::kNearArm, dir / "near"));
  const TrialResult occupied = read_trial_result((dir / "occupied").string());
  const TrialResult near = read_trial_result((dir / "near").string());
  ASSERT_TRUE(occupied.perception->unknown.has_value());
  ASSERT_TRUE(near.perception->unknown.has_value());
  const UnknownSpaceResult& o = *occupied.perception->unknown;
  const UnknownSpaceResult& n = *near.perception->unknown;
  EXPECT_EQ(o.policy, "occupied");
  EXPECT_EQ(n.policy, "near-arm");
  EXPECT_GT(o.added_voxels, 10000u);
  EXPECT_EQ(o.added_voxels + o.arm_free_voxels, o.unknown_voxels);
  EXPECT_GT(o.arm_free_voxels, 0u);
  EXPECT_GT(o.terrain_voxels, 0u) << "the unseen soil of the dig zone stays diggable";
  EXPECT_LT(n.added_voxels, o.added_voxels);
  EXPECT_EQ(n.added_voxels + n.outside_band_voxels, o.added_voxels);
  EXPECT_LT(n.sector_from_deg, n.sector_to_deg);
  EXPECT_GT(n.band_m, 0.0);
  for (const TrialResult* r : {&occupied, &near}) {
    ASSERT_FALSE(r->phases.empty());
    EXPECT_TRUE(r->phases[0].attempted);
    EXPECT_NE(r->phases[0].status, PlannerStatus::kInvalidStart) << r->phases[0].message;
    EXPECT_THAT(r->phases[0].message, Not(HasSubstr("start")));
    // What blocks a phase here is named: unseen cells are "unknown", not "map".
    if (!solved(r->phases[0].status)) {
      EXPECT_THAT(r->phases[0].message, HasSubstr("touches unknown"));
    }
  }
  fs::remove_all(dir);
}

TEST(UnknownSpacePolicy, RefusedWithoutAPerceivedMap) {
  const fs::path dir = temp_dir("refused");
  RunOptions o = perceived_trial(UnknownPolicy::kOccupied, dir / "out");
  o.map_source = MapSource::kOracle;
  EXPECT_THAT([&] { run_trial(o); }, ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr(
                                         "--unknown occupied without --map-source perceived")));
  EXPECT_FALSE(fs::exists(dir / "out" / "result.json"));
  EXPECT_THAT([] { parse_unknown_flag("unseen"); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  HasSubstr("--unknown 'unseen': expected free, occupied or near-arm")));
  EXPECT_EQ(parse_unknown_flag("near-arm"), UnknownPolicy::kNearArm);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace backhoe
