#include "bench/run_trial.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "bench/execute_command.h"
#include "bench/experiment.h"
#include "core/collision/fast_world.h"
#include "core/collision/fcl_scene_world.h"
#include "core/collision/octree_world.h"
#include "core/collision/voxel_map.h"
#include "core/constraints/constraint_set.h"
#include "core/export/failure_export.h"
#include "core/io/atomic_write.h"
#include "core/perception/map_accuracy.h"
#include "core/perception/pipeline.h"
#include "core/perception/sensors.h"
#include "core/robot/backhoe.h"
#include "core/scene/scene.h"
#include "core/scene/seed.h"
#include "planners/registry.h"
#include "planners/task_sequencer.h"

namespace fs = std::filesystem;

namespace backhoe {
namespace {

using json = nlohmann::json;

json to_json(const Eigen::Vector4d& q) { return json::array({q(0), q(1), q(2), q(3)}); }
json to_json(const TaskPose& pose) {
  return {{"p", json::array({pose.p.x(), pose.p.y(), pose.p.z()})}, {"psi", pose.psi}};
}

// The independent check of one phase's path: every sample at check_dt against the exact
// scene with the phase's allowances, the bucket-angle band, and the clearance.
struct PathCheck {
  bool valid = true;
  double first_invalid_t = std::numeric_limits<double>::quiet_NaN();
  std::string first_invalid_reason;
  double min_clearance_m = std::numeric_limits<double>::infinity();
  double max_joint_rate_ratio = 0.0;  // max |qd_j| / velocity limit_j
};

PathCheck check_path(const Backhoe& robot, const CollisionWorld& world, const PhasePlan& phase,
                     const Trajectory& path, double dt) {
  PathCheck out;
  if (path.empty()) return out;
  const Trajectory dense = path.resample(dt);
  // Clearance is a distance query per shape: sample it ten times more coarsely.
  const int clearance_every = 10;
  for (int i = 0; i < dense.size(); ++i) {
    const Eigen::Vector4d q = dense.ys().row(i).transpose();
    const Eigen::Vector4d qd = dense.yds().row(i).transpose();
    const double t = dense.ts()(i);
    for (int j = 0; j < kNumJoints; ++j) {
      out.max_joint_rate_ratio =
          std::max(out.max_joint_rate_ratio, std::abs(qd(j)) / robot.limits()[j].velocity_rad_s);
    }
    if (out.valid) {
      const CollisionResult r = world.check(q, phase.allow);
      if (!r.valid) {
        out.valid = false;
        out.first_invalid_t = t;
        out.first_invalid_reason = r.reason;
      }
    }
    if (i % clearance_every == 0 || i + 1 == dense.size()) {
      out.min_clearance_m = std::min(out.min_clearance_m, world.clearance(q, phase.allow));
    }
  }
  return out;
}

// OMPL's PathGeometric::smoothness() on the path resampled every `dt` seconds (so planners
// that emit 1 kHz samples and planners that emit a few way-points are scored alike): the sum over
// consecutive triples of the squared discrete curvature 2 (pi - angle) / (a + b) in joint space.
double path_smoothness(const Trajectory& path, double dt) {
  if (path.size() < 3) return 0.0;
  const Trajectory r = path.resample(dt);
  double s = 0.0;
  for (int i = 2; i < r.size(); ++i) {
    const Eigen::Vector4d q0 = r.ys().row(i - 2).transpose();
    const Eigen::Vector4d q1 = r.ys().row(i - 1).transpose();
    const Eigen::Vector4d q2 = r.ys().row(i).transpose();
    const double a = (q1 - q0).norm(), b = (q2 - q1).norm(), c = (q2 - q0).norm();
    if (a <= 1e-12 || b <= 1e-12) continue;
    const double cos_value = (a * a + b * b - c * c) / (2.0 * a * b);
    if (cos_value > -1.0 && cos_value < 1.0) {
      const double k = 2.0 * (M_PI - std::acos(cos_value)) / (a + b);
      s += k * k;
    }
  }
  return s;
}

std::string fixed(double v, int digits) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(digits) << v;
  return os.str();
}

}  // namespace

TrialSummary run_trial(const RunOptions& options) {
  // Everything that can be wrong with the input is found before anything is written.
  Scene scene = load_scene(options.scene_file);
  const PerturbationSample perturbation = perturb_scene(&scene, options.perturbation, options.seed);
  const Backhoe robot = Backhoe::from_urdf_file(scene.robot.urdf_path);
  std::unique_ptr<Planner> planner = make_planner(options.planner);
  for (const auto& [name, value] : options.params) planner->params().set(name, value);
  const TaskSequencer sequencer(scene, robot, options.task);
  if (!(options.time_limit_s >= 0.0) || !std::isfinite(options.time_limit_s)) {
    throw std::invalid_argument("--time-limit " + std::to_string(options.time_limit_s) +
                                ": expected a finite number of seconds >= 0");
  }
  if (options.backend != "exact" && options.backend != "fast" && options.backend != "octree") {
    throw std::invalid_argument("--backend '" + options.backend +
                                "': expected exact, fast or octree");
  }
  if (options.map_source != "oracle" && options.map_source != "perceived") {
    throw std::invalid_argument("--map-source '" + options.map_source +
                                "': expected oracle or perceived");
  }
  if (!(options.map_resolution_m > 0.0) || !std::isfinite(options.map_resolution_m)) {
    throw std::invalid_argument("--map-resolution " + std::to_string(options.map_resolution_m) +
                                ": expected a positive length in metres");
  }
  const fs::path out_dir(options.out_dir);
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec || !fs::is_directory(out_dir)) {
    throw std::runtime_error("output folder " + out_dir.string() +
                             " cannot be created: " + (ec ? ec.message() : "not a directory"));
  }

  spdlog::info("trial: scene {} ({}), planner {}, seed {}", scene.name, scene.source_path,
               planner->name(), options.seed);
  const auto t_world = std::chrono::steady_clock::now();
  const FclSceneWorld world(robot, scene);
  std::unique_ptr<CollisionWorld> map_world;
  double perception_time_s = 0.0;
  json perception = nullptr;
  if (options.backend == "fast" || options.backend == "octree") {
    VoxelMap map;
    if (options.map_source == "perceived") {
      // One frame of the rig at the initial pose, as the machine sees the site before it moves.
      const auto t_perceive = std::chrono::steady_clock::now();
      PerceptionSettings settings;
      settings.map.resolution_m = options.map_resolution_m;
      settings.voxel_leaf_m = options.map_resolution_m;
      PerceptionPipeline pipeline(robot, scene.robot.X_WB, settings);
      const SensorSimulator sensors(scene, robot);
      set_stereo_threads(1);
      const FrameResult frame = pipeline.process(
          sensors.simulate(scene.robot.initial_q, derive_seed(options.seed, "perception")));
      const octomap::OcTree& tree = pipeline.map().octree();
      const VoxelMap occupied = voxel_map_from_octree(tree);
      map = voxel_map_from_octree(
          tree, terrain_voxels_near_surface(occupied.occupied, occupied.resolution_m, scene.terrain,
                                            options.map_resolution_m));
      perception_time_s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t_perceive).count();
      Eigen::Vector3d near_center = scene.robot.X_WB.translation();
      double near_radius = 0.0;
      if (scene.sensors.stereo) {
        near_center =
            sensor_pose(robot, scene.robot.X_WB, scene.robot.initial_q, scene.sensors.stereo->X_US)
                .translation();
        near_radius = scene.sensors.stereo->max_range_m;
      }
      const MapAccuracy accuracy =
          evaluate_map(pipeline.map(), ground_truth_voxels(scene, options.map_resolution_m),
                       near_center, near_radius, robot, scene.robot.X_WB, scene.robot.initial_q);
      perception = {{"time_s", perception_time_s},
                    {"map_iou", accuracy.all.iou()},
                    {"precision", accuracy.all.precision()},
                    {"recall", accuracy.all.recall()},
                    {"occupied_voxels", map.occupied.size()},
                    {"robot_leak_voxels", accuracy.robot_leak_voxels},
                    {"warnings", frame.warnings}};
      spdlog::info("perceived map: {} voxels in {:.3f} s, IoU {:.3f}", map.occupied.size(),
                   perception_time_s, accuracy.all.iou());
    } else {
      map = oracle_voxel_map(scene, options.map_resolution_m);
    }
    if (options.backend == "fast") {
      map_world = std::make_unique<FastWorld>(robot, scene.robot.X_WB, map);
    } else {
      map_world = std::make_unique<OctreeWorld>(robot, scene.robot.X_WB, map);
    }
  }
  const CollisionWorld& planning_world =
      map_world ? *map_world : static_cast<const CollisionWorld&>(world);
  spdlog::info("collision worlds built in {:.3f} s; planning on '{}'",
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t_world).count(),
               planning_world.name());

  json phases = json::array();
  Trajectory joined;
  Eigen::Vector4d q = scene.robot.initial_q;
  bool all_solved = true, all_valid = true;
  double total_planning_s = 0.0;
  std::string first_failure;
  std::ostringstream table;
  table << "| phase | status | plan time [s] | checks | duration [s] | collision free | "
           "min clearance [m] | band violation [deg] | constraints violated |\n"
           "|---|---|---|---|---|---|---|---|---|\n";
  Termination limits;
  limits.time_limit_s = options.time_limit_s;
  for (size_t i = 0; i < sequencer.phases().size(); ++i) {
    const PhasePlan& phase = sequencer.phases()[i];
    json record = {{"name", phase.spec.name},     {"kind", to_string(phase.spec.kind)},
                   {"loaded", phase.spec.loaded}, {"constraints", phase.constraints.names},
                   {"start_q", to_json(q)},       {"goal", to_json(phase.goal_B)}};
    if (!all_solved) {
      record["status"] = "Not attempted";
      record["message"] = "an earlier phase failed: " + first_failure;
      phases.push_back(record);
      table << "| " << phase.spec.name << " | not attempted | | | | | | | |\n";
      continue;
    }
    const PlanningProblem problem =
        sequencer.make_problem(i, planning_world, q, limits, options.seed);
    planner->clear();
    PlanResult result = planner->solve(problem);
    total_planning_s += result.stats.planning_time_s;
    record["status"] = to_string(result.status);
    record["message"] = result.message;
    record["seed"] = problem.seed;
    record["planning_time_s"] = result.stats.planning_time_s;
    record["collision_checks"] = result.stats.collision_checks;
    record["graph_states"] = result.stats.graph_states;
    record["iterations"] = result.stats.iterations;
    record["properties"] = result.stats.properties;
    spdlog::info("phase {} ({}): {} in {:.4f} s{}{}", phase.spec.name, to_string(phase.spec.kind),
                 to_string(result.status), result.stats.planning_time_s,
                 result.message.empty() ? "" : ": ", result.message);
    if (!solved(result.status)) {
      all_solved = false;
      first_failure = phase.spec.name + ": " + result.message;
      phases.push_back(record);
      table << "| " << phase.spec.name << " | " << to_string(result.status) << " | "
            << fixed(result.stats.planning_time_s, 4) << " | " << result.stats.collision_checks
            << " | | | | | |\n";
      continue;
    }
    const PathCheck check = check_path(robot, world, phase, result.path, options.check_dt_s);
    const Eigen::Vector4d q_end = result.path.ys().row(result.path.size() - 1).transpose();
    const TaskPose reached = robot.task_pose(q_end);
    record["duration_s"] = result.path.duration();
    record["path_length_rad"] = result.path.path_length();
    record["solution_smoothness"] = path_smoothness(result.path, 0.1);
    record["end_q"] = to_json(q_end);
    record["reached"] = to_json(reached);
    record["goal_error_m"] = (reached.p - phase.goal_B.p).norm();
    record["goal_psi_error_rad"] = std::abs(wrap_angle(reached.psi - phase.goal_B.psi));
    record["collision_free"] = check.valid;
    if (!check.valid) {
      record["first_collision"] = {{"t", check.first_invalid_t},
                                   {"reason", check.first_invalid_reason}};
    }
    record["min_clearance_m"] = check.min_clearance_m;
    record["max_joint_rate_ratio"] = check.max_joint_rate_ratio;
    // The phase's constraints scored at the path's own samples (its rates and accelerations
    // are the planner's, not an interpolant's); margins are treated as linear between them.
    const auto scores =
        evaluate(phase.constraints, robot, scene.robot.X_WB, result.path, &world, phase.allow);
    json violated = json::array();
    std::string violated_text;
    double band_violation = 0.0;
    for (const ConstraintEvaluation& e : scores) {
      if (e.name == "bucket_angle_band") band_violation = e.max_violation;
      if (!e.violated()) continue;
      violated.push_back({{"constraint", e.name},
                          {"unit", e.unit},
                          {"max_violation", e.max_violation},
                          {"violation_integral", e.violation_integral},
                          {"first_violation_time_s", e.first_violation_time_s}});
      violated_text += (violated_text.empty() ? "" : ", ") + e.name;
    }
    record["constraint_violations"] = violated;
    record["max_band_violation_rad"] = band_violation;
    all_valid = all_valid && check.valid;
    phases.push_back(record);
    table << "| " << phase.spec.name << " | " << to_string(result.status) << " | "
          << fixed(result.stats.planning_time_s, 4) << " | " << result.stats.collision_checks
          << " | " << fixed(result.path.duration(), 2) << " | " << (check.valid ? "yes" : "NO")
          << " | " << fixed(check.min_clearance_m, 3) << " | "
          << fixed(band_violation * 180.0 / M_PI, 2) << " | "
          << (violated_text.empty() ? "none" : violated_text) << " |\n";
    joined.append(result.path);
    q = q_end;
  }

  TrialSummary summary;
  summary.solved = all_solved;
  summary.path_valid = all_solved && all_valid;
  json params = json::object();
  for (const ParamSet::Info& p : planner->params().list()) params[p.name] = p.value;
  json result = {
      {"backhoe_bench_version", BACKHOE_VERSION},
      {"scene", {{"name", scene.name}, {"file", scene.source_path}}},
      {"robot", {{"name", robot.name()}, {"file", robot.source()}}},
      {"task", sequencer.task_name()},
      {"planner", {{"name", planner->name()}, {"params", params}}},
      {"collision_backend", planning_world.name()},
      {"map_resolution_m", map_world ? options.map_resolution_m : 0.0},
      {"map_source", map_world ? options.map_source : std::string("none")},
      {"perception", perception},
      {"seed", options.seed},
      {"time_limit_s", options.time_limit_s},
      {"solved", summary.solved},
      {"path_valid", summary.path_valid},
      {"planning_time_s", total_planning_s},
      {"cycle_time_s", joined.duration()},
      {"phases", phases},
  };
  json sampled = json::object();
  for (const auto& [name, value] : perturbation) sampled[name] = value;
  result["perturbation"] = sampled;
  // What `execute --phases result.json` needs to rebuild the executed scene exactly.
  result["perturbation_spec"] = perturbation_to_json(options.perturbation);
  if (!joined.empty()) {
    joined.write_csv((out_dir / "trajectory.csv").string(), joint_column_names());
    result["trajectory_file"] = "trajectory.csv";
  }
  if (options.execute && summary.solved && !joined.empty()) {
    // The joined trajectory in the Bullet harness against the true scene (core/sim).
    SimSettings sim;
    sim.hydraulics.enabled = options.hydraulics;
    sim.soil.start = options.dig_pile ? SoilStart::kDigPile : SoilStart::kFilled;
    const ExecutionResult executed =
        execute(robot, scene, joined, execution_phases(scene, phases, "run"), sim, options.seed);
    write_execution_files(out_dir, executed);
    result["execution"] = execution_json(executed.report, sim, options.seed);
    result["execution"]["wall_time_s"] = executed.wall_time_s;
    result["executed_file"] = "executed.csv";
    result["particles_file"] = "particles.csv";
    table << "\n" << execution_summary_line(executed.report) << "\n";
    spdlog::info("{} ({:.1f} s wall)", execution_summary_line(executed.report),
                 executed.wall_time_s);
  }
  std::ostringstream report;
  report << "# " << scene.name << " / " << sequencer.task_name() << " with " << planner->name()
         << "\n\nseed " << options.seed << ", planning on collision backend "
         << planning_world.name() << " (checked on the exact scene), time limit "
         << options.time_limit_s << " s per phase\n\n"
         << table.str() << "\nsolved: " << (summary.solved ? "yes" : "no")
         << ", path collision free: " << (summary.path_valid ? "yes" : "no")
         << ", cycle time: " << fixed(joined.duration(), 2)
         << " s, total planning time: " << fixed(total_planning_s, 4) << " s\n";
  write_atomically(out_dir / "report.md", report.str());
  summary.result_file = (out_dir / "result.json").string();
  write_atomically(out_dir / "result.json", result.dump(2) + "\n");
  summary.text = report.str() + "\nresult: " + summary.result_file + "\n";
  if (options.export_failures && classify_trial(out_dir.string()).failed &&
      (options.failure_export_slots.empty() ||
       acquire_export_slot(options.failure_export_slots, options.max_failure_exports))) {
    try {  // the trial's results stand whether or not its meshes can be written
      const FailureExportResult exported = export_failure(out_dir.string(), {}, &scene);
      summary.text += "failure exported: " + exported.out_dir + "/viewer.html\n";
    } catch (const std::exception& e) {
      spdlog::warn("failure export of {} failed: {}", out_dir.string(), e.what());
    }
  }
  return summary;
}

}  // namespace backhoe
