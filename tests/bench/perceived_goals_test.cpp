// `run --goals perceived` (issue 20): the phase goals set from the semantics of the perceived map,
// the scene's poses used only to score them; an object not found fails the trial with its
// reason; the sequencer's anchor points.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "bench/trial/run_trial.h"
#include "bench/trial/trial_result.h"
#include "core/robot/backhoe.h"
#include "core/scene/scene.h"
#include "planners/task_sequencer.h"

namespace fs = std::filesystem;

namespace backhoe {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

std::string scene_path(const std::string& file) {
  return std::string(BACKHOE_SCENES_DIR) + "/" + file;
}

fs::path temp_dir(const std::string& name) {
  // The pid: other checkouts on the machine may run this test at the same time.
  const fs::path dir = fs::temp_directory_path() /
                       ("backhoe_perceived_goals_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// One frame at the start pose on the perceived octree, interpolation, nothing executed.
RunOptions perceived_trial(const std::string& scene_file, GoalSource goals, const fs::path& out) {
  RunOptions o;
  o.scene_file = scene_file;
  o.planner = "interpolation";
  o.seed = 3;
  o.out_dir = out.string();
  o.backend = CollisionBackend::kOctree;
  o.map_source = MapSource::kPerceived;
  o.goals = goals;
  o.execute = false;
  o.export_failures = false;
  return o;
}

TEST(PerceivedGoals, SetThePhaseGoalsFromTheMapAndRecordTheirErrors) {
  const fs::path dir = temp_dir("set");
  const std::string file = scene_path("truck_loading.yaml");
  run_trial(perceived_trial(file, GoalSource::kScene, dir / "scene"));
  run_trial(perceived_trial(file, GoalSource::kPerceived, dir / "perceived"));
  const TrialResult by_scene = read_trial_result((dir / "scene").string());
  const TrialResult by_map = read_trial_result((dir / "perceived").string());
  EXPECT_EQ(by_scene.goal_source, "scene");
  EXPECT_FALSE(by_scene.perceived_goals.has_value());
  EXPECT_EQ(by_map.goal_source, "perceived");
  ASSERT_TRUE(by_map.perceived_goals.has_value());
  EXPECT_EQ(by_map.perceived_goals->failure, "");
  const Scene scene = load_scene(file);
  std::map<std::string, GoalAnchorResult> anchors;
  for (const GoalAnchorResult& a : by_map.perceived_goals->anchors) anchors[a.name] = a;
  ASSERT_EQ(anchors.size(), 2u);  // what the task aims at, robot.base aside
  for (const auto& [name, a] : anchors) {
    EXPECT_EQ(a.truth_W, scene.anchor_point(name)) << name;
    EXPECT_DOUBLE_EQ(a.error_m, (a.perceived_W - a.truth_W).norm()) << name;
    EXPECT_GT(a.error_m, 0.0) << name << ": a perceived anchor is never exactly the truth";
  }
  EXPECT_LT(anchors.at("pile.top").error_m, 0.15);
  EXPECT_LT(std::abs(anchors.at("truck.rim_center").perceived_W.z() - 2.5), 0.05);
  // Each phase's goal moved from the scene's by its anchor's estimate error (in the base frame).
  const Eigen::Matrix3d R_BW = scene.robot.X_WB.linear().transpose();
  ASSERT_EQ(by_map.phases.size(), by_scene.phases.size());
  const TaskSpec& task = scene.tasks.front();
  for (size_t i = 0; i < by_map.phases.size(); ++i) {
    const GoalAnchorResult& a = anchors.at(task.phases[i].goal.anchor);
    const Eigen::Vector3d moved = by_map.phases[i].goal.p - by_scene.phases[i].goal.p;
    EXPECT_LT((moved - R_BW * (a.perceived_W - a.truth_W)).norm(), 1e-9) << task.phases[i].name;
    EXPECT_GT(moved.norm(), 0.0) << task.phases[i].name;
    EXPECT_EQ(by_map.phases[i].goal.psi, by_scene.phases[i].goal.psi);
  }
  fs::remove_all(dir);
}

// The pile moved behind the machine, outside the one frame's view: the dig cannot be aimed, and
// the trial says so instead of falling back to the scene's pile.
TEST(PerceivedGoals, AnObjectNotFoundFailsTheTrialWithItsReason) {
  const fs::path dir = temp_dir("missing");
  std::ifstream in(scene_path("truck_loading.yaml"));
  std::stringstream text;
  text << in.rdbuf();
  std::string yaml = text.str();
  const std::string pile = "center: [7.5, 0]";
  ASSERT_NE(yaml.find(pile), std::string::npos);
  yaml.replace(yaml.find(pile), pile.size(), "center: [-9.5, 0]");
  const std::string robots = "urdf: robots/";
  yaml.replace(yaml.find(robots), robots.size(),
               "urdf: " + std::string(BACKHOE_SCENES_DIR) + "/robots/");
  const fs::path file = dir / "pile_behind.yaml";
  std::ofstream(file) << yaml;
  const TrialSummary summary =
      run_trial(perceived_trial(file.string(), GoalSource::kPerceived, dir / "trial"));
  EXPECT_FALSE(summary.solved);
  const TrialResult r = read_trial_result((dir / "trial").string());
  ASSERT_TRUE(r.perceived_goals.has_value());
  EXPECT_THAT(r.perceived_goals->failure, HasSubstr("not found in the perceived map: pile.top"));
  EXPECT_THAT(r.perceived_goals->failure, HasSubstr("pile 'pile': nothing above the ground"));
  ASSERT_EQ(r.perceived_goals->anchors.size(), 1u);  // the truck was found
  EXPECT_EQ(r.perceived_goals->anchors[0].name, "truck.rim_center");
  EXPECT_EQ(r.verdict.failure_mode, TrialFailure::kNoPlan);
  ASSERT_FALSE(r.verdict.findings.empty());
  EXPECT_THAT(r.verdict.findings.front(), HasSubstr("goals: not found in the perceived map"));
  for (const PhaseResult& p : r.phases) {
    EXPECT_FALSE(p.attempted) << p.name;
    EXPECT_THAT(p.message, HasSubstr("pile.top")) << p.name;
  }
  fs::remove_all(dir);
}

TEST(PerceivedGoals, NeedAPerceivedMapAndAKnownSource) {
  RunOptions o = perceived_trial(scene_path("truck_loading.yaml"), GoalSource::kPerceived,
                                 temp_dir("flags") / "never");
  o.map_source = MapSource::kOracle;
  EXPECT_THAT([&] { run_trial(o); }, ThrowsMessage<std::invalid_argument>(HasSubstr(
                                         "--goals perceived without --map-source perceived")));
  EXPECT_FALSE(fs::exists(o.out_dir));
  fs::remove_all(fs::path(o.out_dir).parent_path());
  EXPECT_EQ(parse_goals_flag("scene"), GoalSource::kScene);
  EXPECT_EQ(parse_goals_flag("perceived"), GoalSource::kPerceived);
  EXPECT_THAT([] { parse_goals_flag("truth"); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("--goals 'truth'")));
}

TEST(TaskSequencerAnchors, PerceivedPointsReplaceTheScenesAndNoneMayBeMissing) {
  const Scene scene = load_scene(scene_path("truck_loading.yaml"));
  const Backhoe robot = Backhoe::from_urdf_file(scene.robot.urdf_path);
  EXPECT_EQ(TaskSequencer::perceived_anchor_names(scene),
            (std::vector<std::string>{"pile.top", "truck.rim_center"}));
  const TaskSequencer truth(scene, robot);
  const Eigen::Vector3d d_pile(0.3, -0.2, 0.1), d_rim(-0.1, 0.2, 0.05);
  const TaskSequencer::AnchorPoints points = {
      {"pile.top", scene.anchor_point("pile.top") + d_pile},
      {"truck.rim_center", scene.anchor_point("truck.rim_center") + d_rim}};
  const TaskSequencer moved(scene, robot, "", &points);
  ASSERT_EQ(moved.phases().size(), truth.phases().size());
  const Eigen::Matrix3d R_BW = scene.robot.X_WB.linear().transpose();
  for (size_t i = 0; i < truth.phases().size(); ++i) {
    const std::string& anchor = truth.phases()[i].spec.goal.anchor;
    const Eigen::Vector3d d = anchor == "pile.top" ? d_pile : d_rim;
    EXPECT_LT((moved.phases()[i].goal_B.p - truth.phases()[i].goal_B.p - R_BW * d).norm(), 1e-12);
    for (size_t k = 0; k < truth.phases()[i].via_B.size(); ++k) {
      const std::string& via = truth.phases()[i].spec.via[k].anchor;
      const Eigen::Vector3d dv =
          via == "robot.base" ? Eigen::Vector3d::Zero() : (via == "pile.top" ? d_pile : d_rim);
      EXPECT_LT((moved.phases()[i].via_B[k].p - truth.phases()[i].via_B[k].p - R_BW * dv).norm(),
                1e-12);
    }
  }
  const TaskSequencer::AnchorPoints no_truck = {{"pile.top", points.at("pile.top")}};
  EXPECT_THAT([&] { TaskSequencer(scene, robot, "", &no_truck); },
              ThrowsMessage<std::invalid_argument>(
                  HasSubstr("anchor 'truck.rim_center' has no perceived position")));
}

}  // namespace
}  // namespace backhoe
