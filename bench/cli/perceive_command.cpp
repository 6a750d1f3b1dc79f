#include "bench/cli/perceive_command.h"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include "bench/cli/command.h"
#include "bench/trial/run_trial.h"
#include "core/io/atomic_write.h"
#include "core/perception/map_accuracy.h"
#include "core/perception/pipeline.h"
#include "core/perception/semantics.h"
#include "core/perception/sensors.h"
#include "core/robot/backhoe.h"
#include "core/scene/scene.h"
#include "core/scene/seed.h"

namespace backhoe {

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

nlohmann::json stats_json(const AccuracyStats& s) {
  return {{"precision", s.precision()},
          {"precision_within_one_voxel", s.precision_within_one_voxel()},
          {"recall", s.recall()},
          {"iou", s.iou()},
          {"map_occupied", s.map_occupied},
          {"truth", s.truth},
          {"true_positive", s.true_positive}};
}

nlohmann::json frame_json(const FrameResult& last, const Eigen::Vector4d& q, double sim_s) {
  const StageTimes& t = last.times;
  nlohmann::json j = {{"q_rad", {q[0], q[1], q[2], q[3]}},
                      {"simulation_s", sim_s},
                      {"perception_s", t.total_s},
                      {"stages_s",
                       {{"shadow_filter", t.shadow_s},
                        {"stereo_match", t.stereo_match_s},
                        {"reproject", t.reproject_s},
                        {"fuse", t.fuse_s},
                        {"voxel_grid", t.voxel_s},
                        {"self_filter", t.self_s},
                        {"octomap_insert", t.insert_s}}},
                      {"raw_points", total_points(last.raw)},
                      {"map_points", total_points(last.filtered)},
                      {"shadow_removed", last.shadow_removed},
                      {"self_removed", last.self_removed},
                      {"free_rays", last.inserted.free_rays},
                      {"free_voxels", last.inserted.free_voxels},
                      {"coarse_free_cells", last.inserted.coarse_free_cells},
                      {"occupied_voxels", last.inserted.occupied_voxels},
                      {"warnings", last.warnings}};
  for (const SensorReport& r : last.sensors) {
    j["sensors"].push_back({{"sensor", r.sensor},
                            {"cells", r.cells},
                            {"returns", r.returns},
                            {"dropped", r.dropped},
                            {"shadow_removed", r.shadow_removed},
                            {"points", r.points}});
  }
  return j;
}

std::string frame_text(const FrameResult& last, int f, const Eigen::Vector4d& q, double sim_s) {
  const StageTimes& t = last.times;
  std::ostringstream text;
  text << "frame " << f << ": swing " << q[0] * 180.0 / M_PI << " deg, simulation " << sim_s * 1e3
       << " ms, perception " << t.total_s * 1e3 << " ms (shadow " << t.shadow_s * 1e3 << ", stereo "
       << t.stereo_match_s * 1e3 << ", reproject " << t.reproject_s * 1e3 << ", voxel grid "
       << t.voxel_s * 1e3 << ", self filter " << t.self_s * 1e3 << ", octomap " << t.insert_s * 1e3
       << "), points raw " << total_points(last.raw) << " -> map " << total_points(last.filtered)
       << ", shadow removed " << last.shadow_removed << ", self removed " << last.self_removed
       << "\n";
  for (const std::string& w : last.warnings) text << "  warning: " << w << "\n";
  return text.str();
}

// The semantic segmentation's findings against the scene, as JSON and lines of `text`.
nlohmann::json semantics_json(const SceneSemantics& sem, const Scene& scene,
                              std::ostringstream* out) {
  std::ostringstream& text = *out;
  nlohmann::json js;
  js["ground_found"] = sem.ground.has_value();
  js["ground_height_error_m"] = sem.ground_height_error_m;
  for (const auto* list : {&sem.piles, &sem.trenches}) {
    for (const TerrainFeatureEstimate& e : *list) {
      js[list == &sem.piles ? "piles" : "trenches"].push_back(
          {{"name", e.name},
           {"found", e.found},
           {"points", e.points},
           {"point_W", {e.point_W.x(), e.point_W.y(), e.point_W.z()}},
           {"error_m", e.error_m}});
      text << (list == &sem.piles ? "pile " : "trench ") << e.name << ": "
           << (e.found ? "found" : "not found") << ", error " << e.error_m << " m\n";
    }
  }
  js["truck"] = {{"found", sem.truck.found},
                 {"walls", sem.truck.walls.size()},
                 {"floor_found", sem.truck.floor.has_value()},
                 {"floor_height_error_m", sem.truck.floor_height_error_m},
                 {"rim_height_m", sem.truck.rim_height_m},
                 {"rim_height_error_m", sem.truck.rim_height_error_m},
                 {"center_error_m", sem.truck.center_error_m}};
  for (const PerceivedAnchor& a : sem.anchors) {
    js["anchors"].push_back({{"name", a.name},
                             {"perceived_W", {a.point_W.x(), a.point_W.y(), a.point_W.z()}},
                             {"truth_W", {a.truth_W.x(), a.truth_W.y(), a.truth_W.z()}},
                             {"error_m", a.error_m()}});
    text << "anchor " << a.name << ": error " << a.error_m() << " m\n";
  }
  js["warnings"] = sem.warnings;
  if (scene.truck) {
    text << "truck: " << (sem.truck.found ? "found" : "not found") << ", " << sem.truck.walls.size()
         << " wall planes, rim height error " << sem.truck.rim_height_error_m << " m, bed floor "
         << (sem.truck.floor ? "found" : "not seen") << "\n";
  }
  for (const std::string& w : sem.warnings) text << "  warning: " << w << "\n";

  return js;
}

}  // namespace

int run_perceive(const PerceiveOptions& o, std::ostream& out) {
  if (o.frames < 1) {
    throw std::invalid_argument("--frames " + std::to_string(o.frames) + ": expected >= 1");
  }
  if (!std::isfinite(o.sweep_deg)) throw std::invalid_argument("--sweep-deg: expected a number");
  // The cost before the work: every frame ray-casts the whole rig and its cloud is kept for the
  // fused map, so frames are capped unless --force (a frame costs about 0.05 s of CPU).
  if (o.frames > kMaxPerceiveFrames && !o.force) {
    throw std::invalid_argument("--frames " + std::to_string(o.frames) + ": above the cap of " +
                                std::to_string(kMaxPerceiveFrames) +
                                " frames (each ray-casts the whole sensor rig and adds its cloud "
                                "to the map; about " +
                                std::to_string(o.frames / 20 / 60) +
                                " min of CPU at 0.05 s a frame); give --force to run them anyway");
  }
  if (!(o.resolution_m > 0.0) || !std::isfinite(o.resolution_m)) {
    throw std::invalid_argument("--resolution " + std::to_string(o.resolution_m) +
                                ": expected a positive voxel size in metres");
  }
  const Scene scene = load_scene(o.scene_file);
  check_map_cells(scene, o.resolution_m, o.force, "--resolution");
  const Backhoe robot = Backhoe::from_urdf_file(scene.robot.urdf_path);
  std::filesystem::create_directories(o.out_dir);
  const std::filesystem::path dir(o.out_dir);

  PerceptionSettings settings;
  settings.map.resolution_m = o.resolution_m;
  settings.voxel_leaf_m = o.resolution_m;
  PerceptionPipeline pipeline(robot, scene.robot.X_WB, settings);
  const SensorSimulator sim(scene, robot);
  set_stereo_threads(1);

  nlohmann::json summary;
  summary["scene"] = scene.source_path;
  summary["seed"] = o.seed;
  summary["resolution_m"] = o.resolution_m;
  summary["free_space_range_m"] = settings.map.free_space_range_m;
  summary["free_ray_leaf_m"] = settings.map.free_ray_leaf_m;
  std::ostringstream text;
  FrameResult last;
  Eigen::Vector4d q = scene.robot.initial_q;
  for (int f = 0; f < o.frames; ++f) {
    q = scene.robot.initial_q;
    if (o.frames > 1) q[0] += o.sweep_deg * M_PI / 180.0 * f / (o.frames - 1);
    const auto t_sim = std::chrono::steady_clock::now();
    // Frame 0 is seeded as a trial's perception (TrialPerception): `perceive --seed S --frames 1`
    // is the map `run --map-source perceived --seed S` plans on; later frames get their own.
    const uint64_t frame_seed = f == 0
                                    ? derive_seed(o.seed, "perception")
                                    : derive_seed(o.seed, "perception/frame " + std::to_string(f));
    const SensorFrame frame = sim.simulate(q, frame_seed);
    const double sim_s = seconds_since(t_sim);
    last = pipeline.process(frame);
    summary["frames"].push_back(frame_json(last, q, sim_s));
    text << frame_text(last, f, q, sim_s);
    for (const std::string& w : last.warnings) text << "  warning: " << w << "\n";
  }

  const std::vector<VoxelKey> truth = ground_truth_voxels(scene, o.resolution_m);
  Eigen::Vector3d near_center = scene.robot.X_WB.translation();
  double near_radius = 0.0;
  if (scene.sensors.stereo) {
    near_center = sensor_pose(robot, scene.robot.X_WB, q, scene.sensors.stereo->X_US).translation();
    near_radius = scene.sensors.stereo->max_range_m;
  }
  const MapAccuracy acc =
      evaluate_map(pipeline.map(), truth, near_center, near_radius, robot, scene.robot.X_WB, q);
  summary["accuracy"] = {{"all", stats_json(acc.all)},
                         {"near", stats_json(acc.near)},
                         {"far", stats_json(acc.far)},
                         {"observed", stats_json(acc.observed)},
                         {"robot_leak_voxels", acc.robot_leak_voxels},
                         {"bt_bytes", acc.bt_bytes}};
  text << "map vs ground truth (" << truth.size() << " voxels, terrain skirt excluded): IoU "
       << acc.all.iou() << ", precision " << acc.all.precision() << " (within one voxel "
       << acc.all.precision_within_one_voxel() << "), recall " << acc.all.recall()
       << "\n  near field (stereo, <= " << near_radius << " m): IoU " << acc.near.iou()
       << ", precision " << acc.near.precision() << ", recall " << acc.near.recall()
       << "\n  far field (lasers): IoU " << acc.far.iou() << ", precision " << acc.far.precision()
       << ", recall " << acc.far.recall() << "\n  where the sensors looked (truth voxels the map "
       << "knows): IoU " << acc.observed.iou() << ", recall " << acc.observed.recall()
       << "\n  robot voxels leaked: " << acc.robot_leak_voxels << ", map.bt " << acc.bt_bytes
       << " bytes\n";

  summary["semantics"] = semantics_json(extract_semantics(last.filtered, scene), scene, &text);

  pipeline.map().write_bt((dir / "map.bt").string());
  save_pcd(last.raw, (dir / "cloud_raw.pcd").string());
  save_pcd(last.filtered, (dir / "cloud_map.pcd").string());
  save_ply(last.filtered, (dir / "cloud_map.ply").string());
  write_atomically(dir / "summary.json", summary.dump(2) + "\n");
  write_atomically(dir / "summary.txt", text.str());
  out << text.str() << "wrote " << (dir / "map.bt").string() << ", cloud_raw.pcd, cloud_map.pcd, "
      << "cloud_map.ply, summary.json, summary.txt\n";
  return 0;
}

namespace cli {
namespace {

class PerceiveCommand final : public Command {
 public:
  CLI::App* add(CLI::App& app) override {
    PerceiveOptions& o = options_;
    auto* cmd = app.add_subcommand(
        "perceive", "Run the sensor rig and perception; write the .bt map, clouds and a summary");
    cmd->add_option("--scene", o.scene_file, "Scene YAML file")->required();
    cmd->add_option("--out", o.out_dir, "Output folder (created if missing)")->required();
    cmd->add_option("--seed", o.seed, "Trial seed for the sensor noise");
    cmd->add_option("--frames", o.frames, "Frames along the swing sweep");
    cmd->add_option("--sweep-deg", o.sweep_deg,
                    "Swing swept from the initial pose over the frames [deg]");
    cmd->add_option("--resolution", o.resolution_m, "Map resolution [m]");
    cmd->add_flag("--force", o.force, "Run above the caps (frames, map cells)");
    return cmd;
  }
  int run() override { return run_perceive(options_, std::cout); }

 private:
  PerceiveOptions options_;
};

}  // namespace

std::unique_ptr<Command> make_perceive_command() { return std::make_unique<PerceiveCommand>(); }

}  // namespace cli
}  // namespace backhoe
