// The failure export of a real trial: `run` on the shipped truck-loading scene, then the layers
// the execution harness adds (executed.csv, particles.csv, the "execution" object) written into
// the trial as the harness writes them. Every exported file loads in assimp with vertices and
// colours, the scene layers have the scene's bounds, the manifest names every file, and the voxel
// layers partition the perceived occupied voxels.
#include <assimp/scene.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>
#include <assimp/Importer.hpp>

#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <set>

#include "bench/trial/failure_export.h"
#include "bench/trial/run_trial.h"
#include "core/control/trajectory.h"
#include "core/perception/map_accuracy.h"
#include "core/perception/pipeline.h"
#include "core/perception/trial_perception.h"
#include "core/scene/scene.h"
#include "core/scene/scene_mesh.h"

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace backhoe {
namespace {

using ::testing::HasSubstr;

const std::string kScene = std::string(BACKHOE_SCENES_DIR) + "/truck_loading.yaml";

json read_json(const fs::path& p) {
  std::ifstream in(p);
  return json::parse(in);
}

// Bounds of the vertices of every mesh in an assimp scene, per node name (vertices are in W).
std::map<std::string, Eigen::AlignedBox3d> node_bounds(const aiScene* scene) {
  std::map<std::string, Eigen::AlignedBox3d> out;
  std::function<void(const aiNode*)> walk = [&](const aiNode* node) {
    for (unsigned i = 0; i < node->mNumMeshes; ++i) {
      const aiMesh* m = scene->mMeshes[node->mMeshes[i]];
      for (unsigned v = 0; v < m->mNumVertices; ++v) {
        out[node->mName.C_Str()].extend(
            Eigen::Vector3d(m->mVertices[v].x, m->mVertices[v].y, m->mVertices[v].z));
      }
    }
    for (unsigned i = 0; i < node->mNumChildren; ++i) walk(node->mChildren[i]);
  };
  walk(scene->mRootNode);
  return out;
}

class FailureExport : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    trial_ = new fs::path(fs::temp_directory_path() /
                          ("backhoe_export_trial_" + std::to_string(::getpid())));
    RunOptions run;
    run.scene_file = kScene;
    run.planner = "interpolation";
    run.seed = 3;
    run.out_dir = trial_->string();
    run.export_failures = false;  // exported below, with the harness's files added
    run_trial(run);
    // The map.bt `run --backend octree --map-source perceived` writes (the map it plans on):
    // one frame of the rig through the trial perception entry point.
    const Scene scene = load_scene(kScene);
    const Backhoe robot = Backhoe::from_urdf_file(scene.robot.urdf_path);
    PerceptionSettings perception;
    perception.map.resolution_m = run.map_resolution_m;
    perception.voxel_leaf_m = run.map_resolution_m;
    TrialPerception(scene, robot, perception)
        .perceive(scene.robot.initial_q, run.seed)
        .map.write_bt((*trial_ / "map.bt").string());
    // What the execution harness adds: the executed trajectory (the plan, lagging), the
    // particles' frames and an execution report with contacts and a spill.
    const Trajectory planned = Trajectory::read_csv((*trial_ / "trajectory.csv").string());
    Eigen::MatrixXd ys = planned.ys();
    ys.col(1).array() -= 0.03;
    Trajectory::from_positions(planned.ts(), ys)
        .write_csv((*trial_ / "executed.csv").string(), joint_column_names());
    std::ofstream particles(*trial_ / "particles.csv");
    particles << "t,id,x,y,z,state\n";
    for (int frame = 0; frame < 2; ++frame) {
      for (int id = 0; id < 20; ++id) {
        const char* state = id < 5 ? "spilled" : id < 12 ? "delivered" : "in_bucket";
        particles << frame * 1.5 << "," << id << "," << 3.0 + 0.1 * id << "," << 1.0 + frame
                  << ",0.5," << state << "\n";
      }
    }
    particles.close();
    json result = read_json(*trial_ / "result.json");
    result["execution"] = {{"spill_fraction", 0.25},
                           {"failure_mode", "spill"},
                           {"contacts",
                            {{{"t_s", 2.0},
                              {"robot_link", "bucket_link"},
                              {"other", "truck"},
                              {"p_W", {4.0, 1.0, 1.2}}},
                             {{"t_s", 2.5},
                              {"robot_link", "stick"},
                              {"other", "terrain"},
                              {"p_W", {3.0, 0.5, 0.1}}}}}};
    std::ofstream(*trial_ / "result.json") << result.dump(2);

    FailureExportOptions options;
    options.write_viewer = false;  // the viewer has its own (Chromium) test
    result_ = new FailureExportResult(export_failure(trial_->string(), options));
  }
  static void TearDownTestSuite() {
    fs::remove_all(*trial_);
    delete trial_;
    delete result_;
  }
  static fs::path* trial_;
  static FailureExportResult* result_;
};
fs::path* FailureExport::trial_ = nullptr;
FailureExportResult* FailureExport::result_ = nullptr;

TEST_F(FailureExport, TheVerdictNamesTheSpill) {
  EXPECT_TRUE(result_->exported);
  EXPECT_TRUE(result_->verdict.failed());
  EXPECT_THAT(result_->verdict.modes, ::testing::Contains(TrialFailure::kSpill));
  EXPECT_THAT(result_->verdict.reason(), HasSubstr("25.0 % of the material spilled"));
}

TEST_F(FailureExport, EveryFileLoadsInAssimpWithVerticesAndColours) {
  const fs::path dir = result_->out_dir;
  std::set<std::string> layers;
  for (const ColoredMesh& l : result_->layers) layers.insert(l.name);
  for (const char* expected :
       {"scene_terrain", "scene_truck", "map_occupied", "map_false_negative", "tip_path_planned",
        "tip_path_executed", "contacts_executed", "particles", "particles_spilled", "robot_start",
        "robot_first_contact", "robot_end"}) {
    EXPECT_EQ(layers.count(expected), 1u) << expected;
  }
  int meshes_checked = 0;
  for (const fs::directory_entry& e : fs::directory_iterator(dir)) {
    const std::string ext = e.path().extension().string();
    if (ext != ".ply" && ext != ".glb") continue;
    Assimp::Importer importer;
    const aiScene* scene = importer.ReadFile(e.path().string(), 0);
    ASSERT_NE(scene, nullptr) << e.path() << ": " << importer.GetErrorString();
    ASSERT_GT(scene->mNumMeshes, 0u) << e.path();
    for (unsigned i = 0; i < scene->mNumMeshes; ++i) {
      EXPECT_GT(scene->mMeshes[i]->mNumVertices, 0u) << e.path();
      EXPECT_TRUE(scene->mMeshes[i]->HasVertexColors(0)) << e.path();
    }
    if (ext == ".glb") {
      EXPECT_EQ(scene->mNumMeshes, result_->layers.size());
    }
    ++meshes_checked;
  }
  EXPECT_EQ(meshes_checked, static_cast<int>(result_->layers.size()) + 1);
}

TEST_F(FailureExport, SceneLayersHaveTheScenesBounds) {
  Assimp::Importer importer;
  const aiScene* glb = importer.ReadFile((fs::path(result_->out_dir) / "failure.glb").string(), 0);
  ASSERT_NE(glb, nullptr) << importer.GetErrorString();
  const auto bounds = node_bounds(glb);
  const Scene scene = load_scene(kScene);
  Eigen::AlignedBox3d all;
  for (const TriangleMesh& m : scene_meshes(scene)) {
    const std::string layer = m.category == "terrain" ? "scene_terrain"
                              : m.category == "truck" ? "scene_truck"
                                                      : "scene_obstacles";
    ASSERT_EQ(bounds.count(layer), 1u) << layer;
    EXPECT_TRUE(bounds.at(layer).contains(m.bounds().min().cast<float>().cast<double>()));
    all.extend(m.bounds());
  }
  const Eigen::AlignedBox3d terrain = bounds.at("scene_terrain");
  const Eigen::AlignedBox3d truth = terrain_mesh(scene.terrain).bounds();
  EXPECT_LT((terrain.min() - truth.min()).norm(), 1e-4);
  EXPECT_LT((terrain.max() - truth.max()).norm(), 1e-4);
  // Everything else lies on the site: exactly for the robot, paths, particles and contacts; the
  // map's voxels within a voxel plus the sensor noise of the site's edge.
  for (const auto& [name, box] : bounds) {
    const double margin = name.rfind("map_", 0) == 0 ? 1.0 : 1e-3;
    EXPECT_GE(box.min().z(), all.min().z() - margin) << name;
    for (int axis = 0; axis < 2; ++axis) {
      EXPECT_LE(box.max()[axis], all.max()[axis] + margin) << name;
      EXPECT_GE(box.min()[axis], all.min()[axis] - margin) << name;
    }
  }
}

TEST_F(FailureExport, TheManifestNamesEveryFile) {
  const json manifest = read_json(fs::path(result_->out_dir) / "manifest.json");
  std::set<std::string> named;
  for (const json& f : manifest["files"]) {
    named.insert(f["file"].get<std::string>());
    EXPECT_FALSE(f["shows"].get<std::string>().empty()) << f.dump();
  }
  std::set<std::string> present;
  for (const fs::directory_entry& e : fs::directory_iterator(result_->out_dir)) {
    present.insert(e.path().filename().string());
  }
  EXPECT_EQ(named, present);
  for (const char* f :
       {"failure.glb", "map.bt", "executed.csv", "trajectory.csv", "manifest.json"}) {
    EXPECT_EQ(present.count(f), 1u) << f;
  }
  EXPECT_TRUE(manifest["failed"].get<bool>());
  EXPECT_THAT(manifest["reason"].get<std::string>(), HasSubstr("spill"));
  EXPECT_EQ(manifest["key_instants"].size(),
            result_->layers.size() -
                std::count_if(result_->layers.begin(), result_->layers.end(),
                              [](const ColoredMesh& l) { return l.name.rfind("robot_", 0) != 0; }));
  // The first executed contact is on the bucket: its shapes are the offending ones.
  for (const json& k : manifest["key_instants"]) {
    if (k["name"] == "first_contact") {
      EXPECT_THAT(k["offending_shapes"].get<std::vector<std::string>>(),
                  ::testing::Contains("bucket_floor"));
    }
  }
}

TEST_F(FailureExport, VoxelLayersPartitionThePerceivedOccupiedVoxels) {
  const PerceptionMap map =
      PerceptionMap::read_bt((fs::path(result_->out_dir) / "map.bt").string());
  const std::vector<VoxelKey> occupied = map.occupied_keys();
  const VoxelLayers& v = result_->voxels;
  ASSERT_GT(occupied.size(), 0u);
  EXPECT_EQ(v.true_positive.size() + v.false_positive.size(), occupied.size());
  std::set<std::array<int, 3>> perceived, split;
  for (const VoxelKey& k : occupied) perceived.insert({k.x(), k.y(), k.z()});
  for (const auto* list : {&v.true_positive, &v.false_positive}) {
    for (const VoxelKey& k : *list) EXPECT_TRUE(split.insert({k.x(), k.y(), k.z()}).second);
  }
  EXPECT_EQ(split, perceived);
  const std::vector<VoxelKey> truth =
      ground_truth_voxels(load_scene(kScene), result_->map_resolution_m);
  EXPECT_EQ(v.true_positive.size() + v.false_negative.size(), truth.size());
  const json manifest = read_json(fs::path(result_->out_dir) / "manifest.json");
  EXPECT_EQ(manifest["voxels"]["perceived_occupied"].get<size_t>(), occupied.size());
}

TEST_F(FailureExport, OnlyIfFailedSkipsACleanTrialAndBadInputNamesTheFile) {
  const fs::path clean = *trial_ / "clean";
  fs::create_directories(clean);
  json result = read_json(*trial_ / "result.json");
  result.erase("execution");
  for (json& p : result["phases"]) {
    p["status"] = "Exact solution";
    p["collision_free"] = true;
    p["constraint_violations"] = json::array();
  }
  std::ofstream(clean / "result.json") << result.dump();
  FailureExportOptions options;
  options.only_if_failed = true;
  const FailureExportResult r = export_failure(clean.string(), options);
  EXPECT_FALSE(r.exported);
  EXPECT_FALSE(r.verdict.failed());
  EXPECT_FALSE(fs::exists(clean / "failure"));

  std::ofstream(clean / "result.json") << "{ not json";
  EXPECT_THAT([&] { export_failure(clean.string()); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("result.json")));
  EXPECT_THAT([&] { export_failure((clean / "nowhere").string()); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("cannot open")));
}

// A trial that plans on a perceived map writes that map as map.bt, and its export shows it
// instead of perceiving again: the same occupied voxels as the trial perception of its seed.
TEST(FailureExportOfAPerceivedTrial, ShowsTheMapTheTrialPlannedOn) {
  const fs::path trial =
      fs::temp_directory_path() / ("backhoe_export_perceived_" + std::to_string(::getpid()));
  RunOptions run;
  run.scene_file = kScene;
  run.planner = "interpolation";
  run.seed = 5;
  run.out_dir = trial.string();
  run.backend = CollisionBackend::kOctree;
  run.map_source = MapSource::kPerceived;
  run.execute = false;
  run.export_failures = false;
  run_trial(run);
  ASSERT_TRUE(fs::exists(trial / "map.bt"));
  const TrialResult result = read_trial_result(trial.string());
  ASSERT_TRUE(result.perception.has_value());
  EXPECT_EQ(result.map_source, "perceived");

  const Scene scene = load_scene(kScene);
  const Backhoe robot = Backhoe::from_urdf_file(scene.robot.urdf_path);
  PerceptionSettings settings;
  settings.map.resolution_m = run.map_resolution_m;
  settings.voxel_leaf_m = run.map_resolution_m;
  const PerceivedMap expected =
      TrialPerception(scene, robot, settings).perceive(scene.robot.initial_q, run.seed);
  EXPECT_EQ(PerceptionMap::read_bt((trial / "map.bt").string()).occupied_keys(),
            expected.map.occupied_keys());
  EXPECT_DOUBLE_EQ(result.perception->map_iou, expected.iou());

  FailureExportOptions options;
  options.write_viewer = false;
  const FailureExportResult exported = export_failure(trial.string(), options);
  const json manifest = read_json(fs::path(exported.out_dir) / "manifest.json");
  EXPECT_EQ(manifest["voxels"]["map_source"], "the trial's map.bt");
  EXPECT_EQ(exported.voxels.true_positive.size() + exported.voxels.false_positive.size(),
            expected.map.occupied_keys().size());
  fs::remove_all(trial);
}

TEST(FailureExportOfAnExactTrial, HasNoMapLayersAndNeverPerceives) {
  // A trial planned on the exact scene has no map.bt: the export shows the scene, the paths
  // and the robot, and says why there is no map instead of running perception itself.
  const fs::path trial =
      fs::temp_directory_path() / ("backhoe_export_exact_" + std::to_string(::getpid()));
  RunOptions run;
  run.scene_file = kScene;
  run.planner = "interpolation";
  run.seed = 4;
  run.out_dir = trial.string();
  run.execute = false;
  run.export_failures = false;
  run_trial(run);
  ASSERT_FALSE(fs::exists(trial / "map.bt"));
  FailureExportOptions options;
  options.write_viewer = false;
  const FailureExportResult exported = export_failure(trial.string(), options);
  EXPECT_THAT(exported.skipped, ::testing::Contains(HasSubstr("map_occupied")));
  EXPECT_FALSE(fs::exists(fs::path(exported.out_dir) / "map.bt"));
  for (const ColoredMesh& l : exported.layers) EXPECT_NE(l.name.rfind("map_", 0), 0u) << l.name;
  const json manifest = read_json(fs::path(exported.out_dir) / "manifest.json");
  EXPECT_THAT(manifest["voxels"]["map_source"].get<std::string>(), HasSubstr("exact scene"));
  fs::remove_all(trial);
}

}  // namespace
}  // namespace backhoe
