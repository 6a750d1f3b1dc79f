#include "bench/trial/run_trial.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>

#include "bench/trial/failure_export.h"
#include "bench/trial/perturbation_json.h"
#include "bench/trial/trial_execution.h"
#include "bench/trial/trial_result.h"
#include "bench/trial/world_cache.h"
#include "core/collision/clearance_bound.h"
#include "core/collision/confirmed_world.h"
#include "core/collision/fast_world.h"
#include "core/collision/fcl_scene_world.h"
#include "core/collision/octree_world.h"
#include "core/collision/voxel_map.h"
#include "core/constraints/constraint_set.h"
#include "core/io/atomic_write.h"
#include "core/perception/map_accuracy.h"
#include "core/perception/pipeline.h"
#include "core/perception/semantics.h"
#include "core/perception/sensors.h"
#include "core/perception/trial_perception.h"
#include "core/perception/unknown_space.h"
#include "core/robot/backhoe.h"
#include "core/scene/obstacle_motion.h"
#include "core/scene/scene.h"
#include "core/scene/scene_mesh.h"
#include "core/scene/seed.h"
#include "planners/registry.h"
#include "planners/task_sequencer.h"

namespace fs = std::filesystem;

namespace backhoe {
namespace {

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
  // Clearance is a distance query per shape: sample it ten times more coarsely, and only where
  // the bound from the last computed sample does not keep it above the minimum so far
  // (clearance_bound.h), so the minimum is the one of every sample computed.
  const int clearance_every = 10;
  BoundedClearance clearance(world, phase.allow);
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
      const BoundedClearanceValue c = clearance.at(q, out.min_clearance_m);
      if (c.exact) out.min_clearance_m = std::min(out.min_clearance_m, c.value_m);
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

[[noreturn]] void throw_fast_exact_map(const std::string& map_source) {
  throw std::invalid_argument(
      "--backend fast-exact filters the exact scene with its oracle map: "
      "--map-source '" +
      map_source + "' is not supported (expected oracle)");
}

// Everything that can be wrong with the options themselves (the files are checked as they load).
void validate_options(const RunOptions& options) {
  if (!(options.time_limit_s >= 0.0) || !(options.time_limit_s <= kMaxPhaseTimeLimitS)) {
    throw std::invalid_argument("--time-limit " + std::to_string(options.time_limit_s) +
                                " s: expected a number of seconds per phase from 0 to " +
                                std::to_string(kMaxPhaseTimeLimitS));
  }
  if (!(options.cpu_time_limit_s >= 0.0) || !std::isfinite(options.cpu_time_limit_s)) {
    throw std::invalid_argument("--cpu-time-limit " + std::to_string(options.cpu_time_limit_s) +
                                ": expected a finite number of seconds >= 0");
  }
  if (options.backend == CollisionBackend::kFastExact && options.map_source != MapSource::kOracle) {
    throw_fast_exact_map(to_text(options.map_source));
  }
  if (!(options.scan_sweep_deg >= 0.0 && options.scan_sweep_deg <= 360.0)) {
    throw std::invalid_argument("--scan-sweep " + std::to_string(options.scan_sweep_deg) +
                                ": expected 0 to 360 degrees");
  }
  if (options.scan_sweep_deg > 0.0 && options.map_source != MapSource::kPerceived) {
    throw std::invalid_argument(
        "--scan-sweep without --map-source perceived: the scan builds the perceived map");
  }
  if (options.scan_frames < 1 || options.scan_frames > 360) {
    throw std::invalid_argument("--scan-frames " + std::to_string(options.scan_frames) +
                                ": expected 1 to 360 frames");
  }
  if (options.map_source == MapSource::kPerceived && options.backend == CollisionBackend::kExact) {
    throw std::invalid_argument(
        "--map-source perceived with --backend exact: the exact backend plans on the scene "
        "itself, not on a map; add --backend octree (or fast) to plan on the perceived map");
  }
  if (options.goals == GoalSource::kPerceived && options.map_source != MapSource::kPerceived) {
    throw std::invalid_argument(
        "--goals perceived without --map-source perceived: the goals are found in the perceived "
        "map; add --map-source perceived (with --backend octree or fast)");
  }
  if (!(options.map_resolution_m > 0.0) || !std::isfinite(options.map_resolution_m)) {
    throw std::invalid_argument("--map-resolution " + std::to_string(options.map_resolution_m) +
                                ": expected a positive length in metres");
  }
  if (!(options.in_loop_hz >= 0.0 && options.in_loop_hz <= kMaxInLoopHz)) {
    throw std::invalid_argument("--in-loop-hz " + std::to_string(options.in_loop_hz) +
                                ": expected 0 (off) to " + std::to_string(kMaxInLoopHz) +
                                " frames per second");
  }
  if (options.in_loop_hz > 0.0 && options.map_source != MapSource::kPerceived) {
    throw std::invalid_argument(
        "--in-loop-hz without --map-source perceived: the in-loop frames update the perceived "
        "map");
  }
  if (options.monitor && !(options.in_loop_hz > 0.0)) {
    throw std::invalid_argument(
        "--monitor without --in-loop-hz: the executing phase is checked on the map the in-loop "
        "frames update");
  }
  if (options.unknown != UnknownPolicy::kFree && options.map_source != MapSource::kPerceived) {
    throw std::invalid_argument("--unknown " + to_text(options.unknown) +
                                " without --map-source perceived: unknown space is the cells the "
                                "sensors did not see (an oracle map has none); add --map-source "
                                "perceived (with --backend octree or fast)");
  }
  if (options.in_loop_hz > 0.0 && !options.execute) {
    throw std::invalid_argument(
        "--in-loop-hz with --no-execute: the in-loop frames are taken from the executed arm");
  }
}

}  // namespace

CollisionBackend parse_backend_flag(const std::string& text) {
  const std::optional<CollisionBackend> backend = backend_from_text(text);
  if (!backend) {
    throw std::invalid_argument("--backend '" + text +
                                "': expected exact, fast, fast-exact or octree");
  }
  return *backend;
}

MapSource parse_map_source_flag(const std::string& text, CollisionBackend backend) {
  if (backend == CollisionBackend::kFastExact && text != "oracle") throw_fast_exact_map(text);
  const std::optional<MapSource> source = map_source_from_text(text);
  if (!source) {
    throw std::invalid_argument("--map-source '" + text + "': expected oracle or perceived");
  }
  return *source;
}

GoalSource parse_goals_flag(const std::string& text) {
  const std::optional<GoalSource> goals = goal_source_from_text(text);
  if (!goals) throw std::invalid_argument("--goals '" + text + "': expected scene or perceived");
  return *goals;
}

UnknownPolicy parse_unknown_flag(const std::string& text) {
  const std::optional<UnknownPolicy> policy = unknown_policy_from_text(text);
  if (!policy) {
    throw std::invalid_argument("--unknown '" + text + "': expected free, occupied or near-arm");
  }
  return *policy;
}

void check_map_cells(const Scene& scene, double resolution_m, bool force, const std::string& flag) {
  Eigen::AlignedBox3d bounds;
  for (const TriangleMesh& m : scene_meshes(scene)) {
    if (!m.vertices.empty()) bounds.extend(m.bounds());
  }
  if (bounds.isEmpty()) return;
  const Eigen::Vector3d size = bounds.sizes();
  const double r = resolution_m;
  const double cells = std::ceil(size.x() / r) * std::ceil(size.y() / r) * std::ceil(size.z() / r);
  if (cells > kMaxMapCells && !force) {
    std::ostringstream os;
    os << flag << " " << r << " m: the map of scene " << scene.source_path << " (" << size.x()
       << " x " << size.y() << " x " << size.z() << " m) would have " << cells
       << " cells, above the cap of " << kMaxMapCells
       << " (gigabytes of distance field and octree); give a coarser resolution, or --force";
    throw std::invalid_argument(os.str());
  }
}

namespace {

fs::path make_out_dir(const std::string& dir) {
  const fs::path out_dir(dir);
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec || !fs::is_directory(out_dir)) {
    throw std::runtime_error("output folder " + out_dir.string() +
                             " cannot be created: " + (ec ? ec.message() : "not a directory"));
  }
  return out_dir;
}

// The collision worlds of a trial: the exact scene (the independent check, the scores) and,
// for the map backends, the world the planners plan on.
struct PlanningWorld {
  PlanningWorld(const Backhoe& robot, const Scene& scene) : exact(robot, scene) {}
  const CollisionWorld& planning() const {
    return map ? *map : static_cast<const CollisionWorld&>(exact);
  }
  FclSceneWorld exact;
  std::unique_ptr<CollisionWorld> map;
  /// fast-exact: the fast checker on the scene's oracle map, whose clearance is a lower bound of
  /// the exact scene's (the execution's clearance samples skip on it); null otherwise.
  std::shared_ptr<const CollisionWorld> oracle_fast;
  std::optional<PerceptionResult> perception;
  /// Perceived maps: the rig and the map it fuses, kept for the in-loop frames.
  struct Mapping {
    Mapping(const Scene& scene, const Backhoe& robot, const PerceptionSettings& settings)
        : rig(scene, robot, settings), fusion(rig) {}
    TrialPerception rig;
    MapFusion fusion;
    std::vector<Eigen::AlignedBox3d> dig_zones_W;  ///< where the bucket may touch its soil
    /// What the unknown-space policy adds (its arm states grow with the in-loop frames).
    UnknownSpaceSpec unknown;
  };
  std::unique_ptr<Mapping> mapping;
  std::optional<SceneSemantics> semantics;  ///< of the perceived map, for perceived goals
  double semantics_time_s = 0.0;
};

// Where the bucket may touch perceived soil: each dig zone of the task (a box of bucket-tip
// positions) grown by how far the bucket's shapes reach from its tip, so the soil under a bucket
// whose tip is in the zone is inside.
std::vector<Eigen::AlignedBox3d> perceived_dig_zones_W(const Backhoe& robot,
                                                       const TaskSequencer& sequencer) {
  const Eigen::Vector4d q = Eigen::Vector4d::Zero();
  const LinkPoses X = robot.forward_kinematics(q);
  const Eigen::Vector3d p_BT = robot.tip_pose(q).translation();
  double reach = 0.0;
  for (const LinkShape& shape : robot.collision_shapes()) {
    if (shape.link != LinkId::kBucket) continue;
    const Eigen::Vector3d c = (X[static_cast<size_t>(LinkId::kBucket)] * shape.X_LS).translation();
    reach = std::max(reach, (c - p_BT).norm() + bounding_radius(shape));
  }
  std::vector<Eigen::AlignedBox3d> zones;
  for (const Eigen::AlignedBox3d& z : sequencer.dig_zones_W()) {
    const Eigen::Vector3d grow = Eigen::Vector3d::Constant(reach);
    zones.emplace_back(z.min() - grow, z.max() + grow);
  }
  return zones;
}

// The planners' voxel map of a fused perceived map: its occupied cells and the unknown cells
// its policy makes obstacles, those of the soil the bucket may touch (in the task's dig zones,
// explained by the terrain within the sensors' noise, not under a standing object; voxel_map.h)
// labelled terrain. `record`, when given, gets what the policy added.
VoxelMap voxel_map_of(const Backhoe& robot, const Scene& scene,
                      const PlanningWorld::Mapping& mapping, UnknownSpaceResult* record = nullptr) {
  const octomap::OcTree& tree = mapping.fusion.map().octree();
  const auto soil = [&](const std::vector<VoxelKey>& occupied, double res,
                        const std::vector<VoxelKey>& unseen) {
    return perceived_soil_voxels(
        occupied, res, scene.terrain.sample(), mapping.dig_zones_W,
        voxel_measurement_tolerances(mapping.fusion.cloud(), res, mapping.dig_zones_W), unseen);
  };
  if (mapping.unknown.policy == UnknownPolicy::kFree) {
    const VoxelMap occupied = voxel_map_from_octree(tree);
    return voxel_map_from_octree(tree, soil(occupied.occupied, occupied.resolution_m, {}));
  }
  const auto t0 = std::chrono::steady_clock::now();
  UnknownSpaceFill fill =
      unknown_space_voxels(tree, scene.terrain, robot, scene.robot.X_WB, mapping.unknown);
  VoxelMap map = voxel_map_from_octree(tree);
  map.occupied.insert(map.occupied.end(), fill.voxels.begin(), fill.voxels.end());
  sort_unique(&map.occupied);
  map.unknown = std::move(fill.voxels);
  sort_unique(&map.unknown);
  map.terrain = soil(map.occupied, map.resolution_m, map.unknown);
  if (record != nullptr) {
    std::vector<VoxelKey> unknown_soil;
    std::set_intersection(map.terrain.begin(), map.terrain.end(), map.unknown.begin(),
                          map.unknown.end(), std::back_inserter(unknown_soil), voxel_key_less);
    record->policy = to_text(mapping.unknown.policy);
    record->added_voxels = map.unknown.size();
    record->terrain_voxels = unknown_soil.size();
    record->volume_voxels = fill.volume_cells;
    record->unknown_voxels = fill.unknown_cells;
    record->arm_free_voxels = fill.arm_free_cells;
    record->outside_band_voxels = fill.outside_band_cells;
    record->volume_radius_m = mapping.unknown.volume.radius_m;
    record->volume_top_m = mapping.unknown.volume.top_z_m;
    if (mapping.unknown.sector) {
      record->sector_from_deg = mapping.unknown.sector->from_rad * 180.0 / M_PI;
      record->sector_to_deg = mapping.unknown.sector->to_rad * 180.0 / M_PI;
      record->band_m = mapping.unknown.sector->band_m;
    }
    record->time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  return map;
}

// near-arm's band: the sector of the task's way-points (the start tip, then every phase's via
// points and goal), widened by the arm's half-width and `spec`'s padding.
TaskSector sector_of_task(const Backhoe& robot, const Scene& scene, const TaskSequencer& sequencer,
                          const UnknownSpaceSpec& spec) {
  const Eigen::Isometry3d& X_WB = scene.robot.X_WB;
  std::vector<Eigen::Vector3d> points{X_WB * robot.tip_pose(scene.robot.initial_q).translation()};
  for (const PhasePlan& phase : sequencer.phases()) {
    for (const TaskPose& via : phase.via_B) points.push_back(X_WB * via.p);
    points.push_back(X_WB * phase.goal_B.p);
  }
  return task_sector(robot, X_WB, points, spec.arm_padding_m);
}

// The unknown-space policy of a trial: the arm's reach cylinder (grown by a voxel: a shape
// corner inside a voxel makes it part of the volume), the arm's states over the scan (the swing
// sampled so no point of the arm moves more than a voxel) padded as the self filter pads it,
// and for near-arm the task's sector.
UnknownSpaceSpec unknown_space_spec(const Backhoe& robot, const Scene& scene,
                                    const TaskSequencer& sequencer, const RunOptions& options,
                                    const PerceptionSettings& settings) {
  UnknownSpaceSpec spec;
  spec.policy = options.unknown;
  if (spec.policy == UnknownPolicy::kFree) return spec;
  const Eigen::Isometry3d& X_WB = scene.robot.X_WB;
  const double res = options.map_resolution_m;
  spec.volume = reach_cylinder(robot, X_WB, res);
  spec.arm_padding_m = settings.self_padding_m;
  const Eigen::Vector4d& q0 = scene.robot.initial_q;
  const double sweep = options.scan_sweep_deg * M_PI / 180.0;
  spec.arm_free_q = sweep > 0.0 ? swept_swing_states(swing_sweep_waypoints(robot, q0, sweep),
                                                     spec.volume.radius_m, res)
                                : std::vector<Eigen::Vector4d>{q0};
  if (spec.policy == UnknownPolicy::kNearArm) {
    spec.sector = sector_of_task(robot, scene, sequencer, spec);
  }
  return spec;
}

// The world the map backends plan on, over `map`.
std::unique_ptr<CollisionWorld> map_world(const Backhoe& robot, const Scene& scene,
                                          const RunOptions& options, VoxelMap map) {
  if (options.backend == CollisionBackend::kFast) {
    return std::make_unique<FastWorld>(robot, scene.robot.X_WB, std::move(map));
  }
  return std::make_unique<OctreeWorld>(robot, scene.robot.X_WB, std::move(map));
}

// One frame of the rig at the initial pose, as the machine sees the site before it moves, through
// the one trial-perception entry point (TrialPerception: sensor noise from
// derive_seed(seed, "perception")). The octree is written as <out_dir>/map.bt, the map the
// trial planned on (the failure export shows it); returns it as the planners' voxel map.
// The scan's frames are those of TrialPerception::perceive_scan (the same seeds), fused in the
// kept fusion so in-loop frames can join them. With `goal_prior` (perceived goals: the scene
// file as given, before any perturbation), the scan's fused cloud is segmented into
// `world->semantics`.
VoxelMap perceived_map(const Backhoe& robot, const Scene& scene, const RunOptions& options,
                       const fs::path& out_dir, const Scene* goal_prior, PlanningWorld* world) {
  PerceptionResult* perception = &*world->perception;
  PlanningWorld::Mapping* mapping = world->mapping.get();
  const Eigen::Vector4d& q0 = scene.robot.initial_q;
  const double sweep = options.scan_sweep_deg * M_PI / 180.0;
  const std::vector<Eigen::Vector4d> scan = sweep > 0.0
                                                ? swing_sweep(robot, q0, sweep, options.scan_frames)
                                                : std::vector<Eigen::Vector4d>{q0};
  MapFusion& fusion = mapping->fusion;
  for (size_t i = 0; i < scan.size(); ++i) {
    fusion.add_frame(scan[i],
                     derive_seed(options.seed, i == 0 ? std::string("perception")
                                                      : "perception.scan." + std::to_string(i)));
  }
  const MapAccuracy accuracy = fusion.accuracy(scan.back());
  perception->scan_frames = static_cast<int>(scan.size());
  perception->scan_time_s =
      sweep > 0.0 ? swing_sweep_duration_s(robot, swing_sweep_waypoints(robot, q0, sweep)) : 0.0;
  fusion.map().write_bt((out_dir / "map.bt").string());
  if (goal_prior != nullptr) {
    const auto t_sem = std::chrono::steady_clock::now();
    world->semantics = extract_semantics(fusion.cloud(), *goal_prior);
    world->semantics_time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_sem).count();
  }
  UnknownSpaceResult unknown;
  VoxelMap map = voxel_map_of(robot, scene, *mapping, &unknown);
  if (options.unknown != UnknownPolicy::kFree) {
    perception->unknown = unknown;
    spdlog::info(
        "unknown space {}: {} of {} cells of the reach cylinder (r {:.2f} m, top {:.2f} m) "
        "unknown, {} kept free as the arm's, {} outside the band; {} made obstacles ({} soil) "
        "in {:.3f} s",
        unknown.policy, unknown.unknown_voxels, unknown.volume_voxels, unknown.volume_radius_m,
        unknown.volume_top_m, unknown.arm_free_voxels, unknown.outside_band_voxels,
        unknown.added_voxels, unknown.terrain_voxels, unknown.time_s);
  }
  perception->time_s = fusion.perception_s();
  perception->map_iou = accuracy.all.iou();
  perception->precision = accuracy.all.precision();
  perception->recall = accuracy.all.recall();
  perception->occupied_voxels = map.occupied.size() - map.unknown.size();  // the sensors' own
  perception->robot_leak_voxels = accuracy.robot_leak_voxels;
  perception->warnings = fusion.warnings();
  spdlog::info("perceived map: {} frames ({:.1f} s of sweep), {} voxels in {:.3f} s, IoU {:.3f}",
               perception->scan_frames, perception->scan_time_s, map.occupied.size(),
               perception->time_s, accuracy.all.iou());
  return map;
}

// The scene's oracle voxel map, read from the run's world cache when another trial of the same
// scene content built it (world_cache.h).
VoxelMap oracle_map(const Scene& scene, const RunOptions& options) {
  WorldCacheUse use = WorldCacheUse::kNone;
  VoxelMap map = cached_oracle_voxel_map(scene_meshes(scene), options.map_resolution_m,
                                         options.world_cache_dir, &use);
  if (use == WorldCacheUse::kRead) spdlog::info("oracle voxel map read from the world cache");
  return map;
}

std::unique_ptr<PlanningWorld> make_planning_world(const Backhoe& robot, const Scene& scene,
                                                   const TaskSequencer& sequencer,
                                                   const RunOptions& options,
                                                   const fs::path& out_dir,
                                                   const Scene* goal_prior) {
  const auto t_world = std::chrono::steady_clock::now();
  auto world = std::make_unique<PlanningWorld>(robot, scene);
  if (options.backend == CollisionBackend::kFastExact) {
    // The fast checker on the scene's oracle map in front of the exact scene (confirmed_world.h).
    world->oracle_fast =
        std::make_shared<FastWorld>(robot, scene.robot.X_WB, oracle_map(scene, options));
    world->map = std::make_unique<ConfirmedWorld>(world->exact, world->oracle_fast);
  } else if (options.backend == CollisionBackend::kFast ||
             options.backend == CollisionBackend::kOctree) {
    VoxelMap map;
    if (options.map_source == MapSource::kPerceived) {
      PerceptionSettings settings;
      settings.map.resolution_m = options.map_resolution_m;
      settings.voxel_leaf_m = options.map_resolution_m;
      world->mapping = std::make_unique<PlanningWorld::Mapping>(scene, robot, settings);
      world->perception.emplace();
      world->mapping->dig_zones_W = perceived_dig_zones_W(robot, sequencer);
      world->mapping->unknown = unknown_space_spec(robot, scene, sequencer, options, settings);
      map = perceived_map(robot, scene, options, out_dir, goal_prior, world.get());
    } else {
      map = oracle_map(scene, options);
    }
    world->map = map_world(robot, scene, options, std::move(map));
  }
  spdlog::info("collision worlds built in {:.3f} s; planning on '{}'",
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t_world).count(),
               world->planning().name());
  return world;
}

PhaseResult phase_header(const PhasePlan& phase, const Eigen::Vector4d& start_q) {
  PhaseResult record;
  record.name = phase.spec.name;
  record.kind = to_string(phase.spec.kind);
  record.loaded = phase.spec.loaded;
  record.constraints = phase.constraints.names;
  record.start_q = start_q;
  record.goal = phase.goal_B;
  return record;
}

// Plans phase `index` from `start_q` on the planning world; the record holds the planner's
// status and statistics, `path` the planned path.
PhaseResult plan_phase(Planner& planner, const TaskSequencer& sequencer, size_t index,
                       const CollisionWorld& planning_world, const Eigen::Vector4d& start_q,
                       const Eigen::Vector4d& start_qd, const Termination& limits,
                       uint64_t trial_seed, Trajectory* path) {
  const PhasePlan& phase = sequencer.phases()[index];
  PhaseResult record = phase_header(phase, start_q);
  const PlanningProblem problem =
      sequencer.make_problem(index, planning_world, start_q, limits, trial_seed, start_qd);
  planner.clear();
  PlanResult result = solve_phase(planner, problem);
  record.attempted = true;
  record.status = result.status;
  record.message = result.message;
  record.seed = problem.seed;
  record.planning_time_s = result.stats.planning_time_s;
  record.planning_cpu_s = result.stats.planning_cpu_s;
  record.collision_checks = result.stats.collision_checks;
  record.graph_states = result.stats.graph_states;
  record.iterations = result.stats.iterations;
  record.properties = result.stats.properties;
  spdlog::info("phase {} ({}): {} in {:.4f} s{}{}", phase.spec.name, to_string(phase.spec.kind),
               to_string(result.status), result.stats.planning_time_s,
               result.message.empty() ? "" : ": ", result.message);
  *path = std::move(result.path);
  return record;
}

// Scores a planned phase on the exact scene: the dense check, the goal error, and the phase's
// constraints at the path's own samples (its rates and accelerations are the planner's, not an
// interpolant's; margins are treated as linear between them).
void score_phase(const Backhoe& robot, const Scene& scene, const CollisionWorld& exact,
                 const PhasePlan& phase, const Trajectory& path, double check_dt_s,
                 PhaseResult* record) {
  const PathCheck check = check_path(robot, exact, phase, path, check_dt_s);
  const Eigen::Vector4d q_end = path.ys().row(path.size() - 1).transpose();
  const TaskPose reached = robot.task_pose(q_end);
  record->planned = true;
  record->duration_s = path.duration();
  record->path_length_rad = path.path_length();
  record->solution_smoothness = path_smoothness(path, 0.1);
  record->end_q = q_end;
  record->reached = reached;
  record->goal_error_m = (reached.p - phase.goal_B.p).norm();
  record->goal_psi_error_rad = std::abs(wrap_angle(reached.psi - phase.goal_B.psi));
  record->collision_free = check.valid;
  record->first_collision_t_s = check.first_invalid_t;
  record->first_collision_reason = check.first_invalid_reason;
  record->min_clearance_m = check.min_clearance_m;
  record->max_joint_rate_ratio = check.max_joint_rate_ratio;
  for (const ConstraintEvaluation& e :
       evaluate(phase.constraints, robot, scene.robot.X_WB, path, &exact, phase.allow)) {
    if (e.name == "bucket_angle_band") record->max_band_violation_rad = e.max_violation;
    if (!e.violated()) continue;
    record->constraint_violations.push_back(
        {e.name, e.unit, e.max_violation, e.violation_integral, e.first_violation_time_s});
  }
}

// Every phase in sequence, each from where the previous one ended; after the first phase
// without an exact solution the rest are not attempted. Returns the joined path.
Trajectory plan_phases(const Backhoe& robot, const Scene& scene, Planner& planner,
                       const TaskSequencer& sequencer, const PlanningWorld& world,
                       const RunOptions& options, TrialResult* result) {
  Trajectory joined;
  Eigen::Vector4d q = scene.robot.initial_q;
  Eigen::Vector4d qd = Eigen::Vector4d::Zero();  // a phase that flows ends moving
  Termination limits;
  limits.time_limit_s = options.time_limit_s;
  limits.cpu_time_limit_s = options.cpu_time_limit_s;
  limits.check_limit = options.check_limit;
  // What does not depend on the phase (learned skills, the world's obstacle field) is prepared
  // once, outside every phase's planning clock, as the worlds' own BVHs and fields are.
  const auto t_setup = std::chrono::steady_clock::now();
  planner.setup(robot, world.planning());
  result->setup_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_setup).count();
  spdlog::info("planner setup: {:.4f} s", result->setup_time_s);
  std::string first_failure;
  for (size_t i = 0; i < sequencer.phases().size(); ++i) {
    const PhasePlan& phase = sequencer.phases()[i];
    if (!first_failure.empty()) {
      PhaseResult record = phase_header(phase, q);
      record.message = "an earlier phase failed: " + first_failure;
      result->phases.push_back(record);
      continue;
    }
    Trajectory path;
    PhaseResult record =
        plan_phase(planner, sequencer, i, world.planning(), q, qd, limits, options.seed, &path);
    result->planning_time_s += record.planning_time_s;
    result->planning_cpu_s += record.planning_cpu_s;
    if (!solved(record.status)) {
      first_failure = phase.spec.name + ": " + record.message;
    } else {
      score_phase(robot, scene, world.exact, phase, path, options.check_dt_s, &record);
      joined.append(path);
      q = record.end_q;
      qd = path.yds().row(path.size() - 1).transpose();
    }
    result->phases.push_back(record);
  }
  result->solved = first_failure.empty();
  result->path_valid =
      result->solved && std::all_of(result->phases.begin(), result->phases.end(),
                                    [](const PhaseResult& p) { return p.collision_free; });
  result->cycle_time_s = joined.duration();
  return joined;
}

SimSettings trial_sim_settings(const RunOptions& options) {
  SimSettings sim;
  sim.hydraulics.enabled = options.hydraulics;
  sim.soil.start = options.dig_pile ? SoilStart::kSoil : SoilStart::kFilled;
  return sim;
}

// The trial's record of each moving obstacle, before anything has happened: its drawn start
// (draw_obstacle_motions has been made) and the margin that attributes a monitor stop to it: two
// voxels of the map and 0.1 m of sensor noise and mixed returns.
std::vector<MovingObstacleResult> moving_obstacle_records(const Scene& scene,
                                                          const RunOptions& options) {
  std::vector<MovingObstacleResult> out;
  for (const Obstacle& o : scene.obstacles) {
    if (!o.moves()) continue;
    MovingObstacleResult m;
    m.name = o.name;
    m.category = o.category;
    m.start_s = o.motion->start_s;
    m.arrival_s = obstacle_arrival_s(o);
    m.stop_margin_m = 2.0 * options.map_resolution_m + 0.1;
    out.push_back(m);
  }
  return out;
}

// What the Bullet run measured of each moving obstacle: its nearest approach and any contact,
// with the arm's largest joint speed then (from the executed joints: near 0, it walked into an
// arm at rest).
void record_moving_obstacles(const ExecutionResult& executed,
                             std::vector<MovingObstacleResult>* moving) {
  const ExecutionReport& report = executed.report;
  for (MovingObstacleResult& m : *moving) {
    m.executed = true;
    for (const MovingObstacleTrack& t : report.moving_obstacles) {
      if (t.name != m.name) continue;
      m.min_distance_m = t.min_distance_m;
      m.min_distance_t_s = t.min_distance_t_s;
    }
    for (const SimContact& c : report.contacts) {  // in time order
      if (c.other != m.name || m.executed_through) continue;
      m.executed_through = true;
      m.first_contact_t_s = c.t_s;
      const Eigen::VectorXd& ts = executed.executed.ts();
      const auto at = std::lower_bound(ts.data(), ts.data() + ts.size(), c.t_s - 1e-9);
      if (at != ts.data() + ts.size()) {
        m.contact_arm_speed_rad_s =
            executed.executed.yds().row(at - ts.data()).cwiseAbs().maxCoeff();
      }
    }
    spdlog::info(
        "moving obstacle {}: starts at {:.2f} s, {} stop(s), {} replan(s) ({} solved), "
        "min distance {:.3f} m at {:.2f} s: {}",
        m.name, m.start_s, m.stops, m.replans, m.replans_solved, m.min_distance_m,
        m.min_distance_t_s, m.outcome());
  }
}

// The trial's exact world as the execution's clearance world: it is of every scene mesh, the
// execution's of the static ones, so only a scene without moving obstacles shares it.
const CollisionWorld* shared_clearance_world(const Scene& scene, const PlanningWorld& world) {
  for (const Obstacle& o : scene.obstacles) {
    if (o.moves()) return nullptr;
  }
  return &world.exact;
}

// The joined trajectory in the Bullet harness against the true scene (core/sim).
TrialExecution execute_trial(const Backhoe& robot, const Scene& scene, const Trajectory& joined,
                             const TrialResult& result, const RunOptions& options,
                             const PlanningWorld& world, const fs::path& out_dir,
                             std::vector<MovingObstacleResult>* moving) {
  const SimSettings sim = trial_sim_settings(options);
  const ExecutionResult executed =
      execute(robot, scene, joined, execution_phases(scene, result.task, result.phases, "run"), sim,
              options.seed, nullptr, shared_clearance_world(scene, world), world.oracle_fast.get());
  record_moving_obstacles(executed, moving);
  write_execution_files(out_dir, executed);
  TrialExecution execution = trial_execution(executed, sim, options.seed);
  if (result.perception) count_scan_in_cycle(result.perception->scan_time_s, &execution);
  spdlog::info("{} ({:.1f} s wall, {:.1f} s CPU, real-time factor {:.1f})",
               execution_summary_line(execution), executed.wall_time_s, execution.cpu_time_s,
               execution.real_time_factor);
  return execution;
}

// Perception and planning in the loop (RunOptions::in_loop_hz): each phase planned when the
// execution reaches its start, on the map as it stands then; frames fused from the simulated
// arm's joint states meanwhile. Phase k + 1 starts from phase k's planned end (and its planned
// end velocity): that is where the reference the controller tracks is, so the reference stays
// continuous and the step that starts the phase sees the joined reference (a start at the
// simulated state would put the tracking error as a jump into the reference).
class InLoopTrial final : public ExecutionLoop {
 public:
  InLoopTrial(const Backhoe& robot, const Scene& scene, Planner& planner,
              const TaskSequencer& sequencer, PlanningWorld& world, const RunOptions& options,
              TrialResult* result)
      : robot_(robot),
        scene_(scene),
        planner_(planner),
        sequencer_(sequencer),
        world_(world),
        options_(options),
        result_(result),
        q_(scene.robot.initial_q),
        qd_(Eigen::Vector4d::Zero()) {
    limits_.time_limit_s = options.time_limit_s;
    limits_.cpu_time_limit_s = options.cpu_time_limit_s;
    limits_.check_limit = options.check_limit;
    mapping_.frame_hz = options.in_loop_hz;
    q_sensed_ = q_;
  }

  double frame_period_s() const override { return 1.0 / options_.in_loop_hz; }

  std::optional<Segment> on_frame(double t_s, const Eigen::Vector4d& q,
                                  const Eigen::Vector4d& /*qd*/) override {
    MapFusion& fusion = world_.mapping->fusion;
    const double perception_before = fusion.perception_s();
    const double sim_before = fusion.simulation_s();
    fusion.add_frame(
        q, derive_seed(options_.seed, "perception.loop." + std::to_string(mapping_.frames)), {},
        t_s);
    clear_arm(q);
    // The arm is where it is: its volume is no unknown obstacle either.
    if (options_.unknown != UnknownPolicy::kFree) world_.mapping->unknown.arm_free_q.push_back(q);
    mapping_.time_s += fusion.perception_s() - perception_before;
    mapping_.sensor_sim_s += fusion.simulation_s() - sim_before;
    ++mapping_.frames;
    q_sensed_ = q;
    if (!options_.monitor || failed_) return std::nullopt;
    return monitor(t_s);
  }

  std::optional<Segment> next_segment(double /*t_s*/, const Eigen::Vector4d& q,
                                      const Eigen::Vector4d& /*qd*/) override {
    // The arm is where it is as the phase starts, whatever the last frame saw there.
    q_sensed_ = q;
    clear_arm(q);
    return plan_next();
  }

  // Plans the next phase on the map as it stands (the first on the scan's map, which the
  // planning world already holds); std::nullopt when every phase is done or one failed (the
  // phases after it are recorded as not attempted).
  std::optional<Segment> plan_next() {
    const std::vector<PhasePlan>& phases = sequencer_.phases();
    if (next_ >= phases.size() || failed_) return std::nullopt;
    const size_t index = next_++;
    if (index > 0) update_map();
    mapping_.phases.push_back(map_state(phases[index].spec.name));
    const auto t_setup = std::chrono::steady_clock::now();
    planner_.setup(robot_, world_.planning());  // the world's obstacle field is new
    result_->setup_time_s +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_setup).count();
    Trajectory path;
    PhaseResult record = plan_phase(planner_, sequencer_, index, world_.planning(), q_, qd_,
                                    limits_, options_.seed, &path);
    result_->planning_time_s += record.planning_time_s;
    result_->planning_cpu_s += record.planning_cpu_s;
    if (!solved(record.status)) {
      failed_ = true;
      const std::string failure = phases[index].spec.name + ": " + record.message;
      result_->phases.push_back(record);
      for (size_t i = index + 1; i < phases.size(); ++i) {
        PhaseResult rest = phase_header(phases[i], q_);
        rest.message = "an earlier phase failed: " + failure;
        result_->phases.push_back(rest);
      }
      return std::nullopt;
    }
    score_phase(robot_, scene_, world_.exact, phases[index], path, options_.check_dt_s, &record);
    q_ = record.end_q;
    qd_ = path.yds().row(path.size() - 1).transpose();
    result_->phases.push_back(record);
    current_start_t_ = joined_.empty() ? path.start_time() : joined_.end_time();
    joined_.append(path);
    current_ = index;
    current_path_ = path;
    return Segment{std::move(path), index};
  }

  // The execution's phases, before any is planned: the first timed by its path, the others
  // never active until their segment arrives.
  std::vector<ExecutionPhase> execution_phases_ahead(const Trajectory& first) const {
    std::vector<PhaseResult> headers;
    for (const PhasePlan& phase : sequencer_.phases()) {
      PhaseResult header = phase_header(phase, q_);
      header.planned = true;  // its kind, load, band and target are known; its times are not
      headers.push_back(header);
    }
    std::vector<ExecutionPhase> out =
        execution_phases(scene_, result_->task, headers, "in-loop run");
    for (ExecutionPhase& p : out) {
      p.t_start_s = p.t_end_s = std::numeric_limits<double>::infinity();
    }
    out.front().t_start_s = first.start_time();
    out.front().t_end_s = first.end_time();
    return out;
  }

  // The map at the end of the run, the trial's verdict fields and map.bt (the fused map).
  InLoopMapping finish(const fs::path& out_dir) {
    mapping_.end = map_state("");
    world_.mapping->fusion.map().write_bt((out_dir / "map.bt").string());
    result_->solved = !failed_ && next_ == sequencer_.phases().size();
    result_->path_valid =
        result_->solved && std::all_of(result_->phases.begin(), result_->phases.end(),
                                       [](const PhaseResult& p) { return p.collision_free; });
    result_->cycle_time_s = joined_.duration();
    return mapping_;
  }

  const Trajectory& joined() const { return joined_; }

 private:
  void clear_arm(const Eigen::Vector4d& q) {
    const auto t0 = std::chrono::steady_clock::now();
    mapping_.arm_cleared_voxels += world_.mapping->fusion.clear_arm(q);
    mapping_.time_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }

  // Execution monitoring: the rest of the executing phase checked on the map as it stands after
  // the frame at trajectory time t_s. Where it has become invalid the arm stops (the reference
  // decelerates along its tangent at the acceleration limits, all joints together) and the phase
  // is replanned from the stop, at rest, on the current map; the returned segment (the stop and
  // the new path) replaces the reference after t_s. A replan that fails leaves the stop and
  // fails the phase (the trial is unsolved).
  std::optional<Segment> monitor(double t_s) {
    const std::vector<PhasePlan>& phases = sequencer_.phases();
    const PhasePlan& phase = phases[current_];
    const double phase_t = t_s - current_start_t_ + current_path_.start_time();
    if (phase_t >= current_path_.end_time()) return std::nullopt;
    update_map();
    const Trajectory rest = current_path_.resample(options_.check_dt_s);
    std::string reason;
    std::vector<Contact> contacts;
    double invalid_at = -1.0;
    for (int i = 0; i < rest.size(); ++i) {
      if (rest.ts()(i) < phase_t) continue;
      const CollisionResult r = world_.planning().check(rest.ys().row(i).transpose(), phase.allow);
      if (!r.valid) {
        reason = r.reason;
        contacts = r.contacts;
        invalid_at = rest.ts()(i);
        break;
      }
    }
    if (invalid_at < 0.0) return std::nullopt;
    // The stop from the reference's state at t_s.
    Eigen::VectorXd y, yd;
    current_path_.evaluate(phase_t, &y, &yd);
    const Eigen::Vector4d q0 = y, qd0 = yd;
    const Eigen::Vector4d a = robot_.acceleration_limits(1.0);
    double stop_s = 0.0;
    for (int j = 0; j < kNumJoints; ++j) stop_s = std::max(stop_s, std::abs(qd0(j)) / a(j));
    stop_s = std::max(stop_s, 0.05);
    const int n = std::max(2, static_cast<int>(std::ceil(stop_s * 50.0)));
    Eigen::VectorXd T(n + 1);
    Eigen::MatrixXd Q(n + 1, kNumJoints), QD(n + 1, kNumJoints), QDD(n + 1, kNumJoints);
    for (int i = 0; i <= n; ++i) {
      const double tau = stop_s * i / n;
      T(i) = tau;
      Q.row(i) = (q0 + qd0 * tau - 0.5 * qd0 / stop_s * tau * tau).transpose();
      QD.row(i) = (qd0 * (1.0 - tau / stop_s)).transpose();
      QDD.row(i) = (-qd0 / stop_s).transpose();
    }
    const Trajectory stop(T, Q, QD, QDD, Trajectory::Space::kJoint);
    const Eigen::Vector4d q_stop = Q.row(n).transpose();
    for (int j = 0; j < kNumJoints; ++j) {
      if (q_stop(j) < robot_.limits()[j].lower_rad || q_stop(j) > robot_.limits()[j].upper_rad) {
        spdlog::warn(
            "monitor: phase {} invalid at {:.2f} s ({}), but its stop leaves the joint "
            "limits: not stopped",
            phase.spec.name, invalid_at, reason);
        return std::nullopt;
      }
    }
    ++mapping_.stops;
    mapping_.stop_time_s += stop_s;
    const std::vector<MovingObstacleResult*> causes = stop_causes(contacts, t_s);
    spdlog::info(
        "monitor: phase {} invalid at {:.2f} s on the map of frame {} ({}): stop in "
        "{:.2f} s at t {:.2f} s and replan",
        phase.spec.name, invalid_at, mapping_.frames, reason, stop_s, t_s);
    // The phase so far and the stop: what the phase's record scores with the new path.
    Trajectory executed_part = current_path_.until(phase_t);
    executed_part.append(stop);
    const auto t_setup = std::chrono::steady_clock::now();
    planner_.setup(robot_, world_.planning());
    result_->setup_time_s +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_setup).count();
    Trajectory path;
    PhaseResult record = plan_phase(planner_, sequencer_, current_, world_.planning(), q_stop,
                                    Eigen::Vector4d::Zero(), limits_, options_.seed, &path);
    ++mapping_.replans;
    mapping_.replan_time_s += record.planning_time_s;
    for (MovingObstacleResult* m : causes) {
      if (m->stops++ == 0) m->first_stop_t_s = t_s;
      ++m->replans;
      m->replans_solved += solved(record.status) ? 1 : 0;
    }
    result_->planning_time_s += record.planning_time_s;
    result_->planning_cpu_s += record.planning_cpu_s;
    record.start_q = result_->phases[current_].start_q;
    std::ostringstream why;
    why << "replanned from a stop at " << fixed(t_s + stop_s, 3) << " s (the path was invalid at "
        << fixed(invalid_at, 3) << " s of the phase on the map of frame " << mapping_.frames << ": "
        << reason << "): " << record.message;
    record.message = why.str();
    Trajectory phase_path = executed_part;
    Segment segment{stop, current_};
    if (solved(record.status)) {
      phase_path.append(path);
      segment.path.append(path);
      score_phase(robot_, scene_, world_.exact, phase, phase_path, options_.check_dt_s, &record);
      q_ = record.end_q;
      qd_ = path.yds().row(path.size() - 1).transpose();
    } else {
      failed_ = true;  // the arm stops; the phases after this one are not attempted
      const std::string failure = phase.spec.name + " (replanned): " + record.message;
      for (size_t i = current_ + 1; i < phases.size(); ++i) {
        PhaseResult rest_record = phase_header(phases[i], q_stop);
        rest_record.message = "an earlier phase failed: " + failure;
        result_->phases.push_back(rest_record);
      }
    }
    // The record of the phase: replaced in place (the phases after it come later, or just did).
    result_->phases[current_] = record;
    joined_ = joined_.until(t_s);
    joined_.append(segment.path);
    current_path_ = phase_path;
    return segment;
  }

  // The moving obstacles a monitor stop at task time t_s is for: those a contact of the invalid
  // configuration lies near (MovingObstacleResult::stop_margin_m), where each was at t_s.
  std::vector<MovingObstacleResult*> stop_causes(const std::vector<Contact>& contacts,
                                                 double t_s) const {
    std::vector<MovingObstacleResult*> out;
    for (MovingObstacleResult& m : result_->moving_obstacles) {
      for (const Obstacle& o : scene_.obstacles) {
        if (o.name != m.name) continue;
        const Eigen::Isometry3d X_WO = obstacle_pose_at(o, t_s);
        const bool near = std::any_of(contacts.begin(), contacts.end(), [&](const Contact& c) {
          return !c.self && distance_to_obstacle(o, X_WO, c.p_W) <= m.stop_margin_m;
        });
        if (near) out.push_back(&m);
      }
    }
    return out;
  }

  // The planning world rebuilt from the fused octree as it stands.
  void update_map() {
    const auto t0 = std::chrono::steady_clock::now();
    world_.map = map_world(robot_, scene_, options_, voxel_map_of(robot_, scene_, *world_.mapping));
    mapping_.map_update_s +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }

  MapState map_state(const std::string& phase) const {
    const MapFusion& fusion = world_.mapping->fusion;
    const MapAccuracy accuracy = fusion.accuracy(q_sensed_);
    MapState m;
    m.phase = phase;
    m.frames = fusion.frames();
    m.occupied_voxels = accuracy.all.map_occupied;
    m.map_iou = accuracy.all.iou();
    m.precision = accuracy.all.precision();
    m.recall = accuracy.all.recall();
    spdlog::info("in-loop map{}{}: {} frames, {} voxels, IoU {:.3f}, recall {:.3f}",
                 phase.empty() ? " at the end" : " for phase ", phase, m.frames, m.occupied_voxels,
                 m.map_iou, m.recall);
    return m;
  }

  const Backhoe& robot_;
  const Scene& scene_;
  Planner& planner_;
  const TaskSequencer& sequencer_;
  PlanningWorld& world_;
  const RunOptions& options_;
  TrialResult* result_;
  Termination limits_;
  Eigen::Vector4d q_, qd_;    ///< the planned end of the last planned phase
  Eigen::Vector4d q_sensed_;  ///< the simulated arm at the last frame (the accuracy's near field)
  size_t next_ = 0;
  bool failed_ = false;
  size_t current_ = 0;          ///< the phase executing
  Trajectory current_path_;     ///< its path, in its own time (with a replan: as executed)
  double current_start_t_ = 0;  ///< where that path starts on the trajectory's time axis [s]
  Trajectory joined_;
  InLoopMapping mapping_;
};

// The in-loop trial: phase 0 planned on the scan's map, then the execution, which asks for each
// next phase as it reaches its start and fuses frames meanwhile. A phase that fails to plan
// stops the run where the arm is: the trial is unsolved and, as a trial planned ahead that
// failed, has no execution record. Returns the joined planned path.
Trajectory run_in_loop(const Backhoe& robot, const Scene& scene, Planner& planner,
                       const TaskSequencer& sequencer, PlanningWorld& world,
                       const RunOptions& options, const fs::path& out_dir,
                       std::chrono::steady_clock::time_point t_cycle, TrialResult* result) {
  InLoopTrial loop(robot, scene, planner, sequencer, world, options, result);
  std::optional<ExecutionLoop::Segment> first = loop.plan_next();
  std::optional<ExecutionResult> executed;
  if (first) {
    const SimSettings sim = trial_sim_settings(options);
    executed =
        execute(robot, scene, first->path, loop.execution_phases_ahead(first->path), sim,
                options.seed, &loop, shared_clearance_world(scene, world), world.oracle_fast.get());
  }
  InLoopMapping mapping = loop.finish(out_dir);
  if (executed) record_moving_obstacles(*executed, &result->moving_obstacles);
  mapping.wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_cycle).count();
  if (executed && result->solved) {
    write_execution_files(out_dir, *executed);
    TrialExecution execution =
        trial_execution(*executed, trial_sim_settings(options), options.seed);
    count_scan_in_cycle(result->perception->scan_time_s, &execution);
    mapping.real_time_factor = mapping.wall_s > 0.0 ? execution.cycle_time_s / mapping.wall_s : 0.0;
    spdlog::info(
        "{} ({:.1f} s wall in all, {:.2f}x real time; {} in-loop frames, {:.3f} s of "
        "perception)",
        execution_summary_line(execution), mapping.wall_s, mapping.real_time_factor, mapping.frames,
        mapping.time_s);
    result->execution = execution;
  }
  result->perception->in_loop = mapping;
  return loop.joined();
}

// report.md: the phase table and the totals, from the result.
std::string report_markdown(const TrialResult& r) {
  std::ostringstream table;
  table << "| phase | status | plan time [s] | checks | duration [s] | collision free | "
           "min clearance [m] | band violation [deg] | constraints violated |\n"
           "|---|---|---|---|---|---|---|---|---|\n";
  for (const PhaseResult& p : r.phases) {
    table << "| " << p.name << " | ";
    if (!p.attempted) {
      table << "not attempted | | | | | | | |\n";
      continue;
    }
    table << to_string(p.status) << " | " << fixed(p.planning_time_s, 4) << " | "
          << p.collision_checks << " |";
    if (!p.planned) {
      table << " | | | | |\n";
      continue;
    }
    std::string violated;
    for (const ConstraintViolation& v : p.constraint_violations) {
      violated += (violated.empty() ? "" : ", ") + v.constraint;
    }
    table << " " << fixed(p.duration_s, 2) << " | " << (p.collision_free ? "yes" : "NO") << " | "
          << fixed(p.min_clearance_m, 3) << " | "
          << fixed(p.max_band_violation_rad * 180.0 / M_PI, 2) << " | "
          << (violated.empty() ? "none" : violated) << " |\n";
  }
  if (r.execution) table << "\n" << execution_summary_line(*r.execution) << "\n";
  for (const MovingObstacleResult& m : r.moving_obstacles) {
    table << "\nmoving obstacle " << m.name << " (starts at " << fixed(m.start_s, 2)
          << " s): " << m.outcome() << ", " << m.stops << " stop(s), " << m.replans_solved << " of "
          << m.replans << " replan(s) solved, min distance "
          << (std::isfinite(m.min_distance_m) ? fixed(m.min_distance_m, 3) + " m" : "n/a") << "\n";
  }
  if (r.perceived_goals) {
    table << "\ngoals perceived";
    for (const GoalAnchorResult& a : r.perceived_goals->anchors) {
      table << ", " << a.name << " " << fixed(a.error_m, 3) << " m from the scene's";
    }
    if (!r.perceived_goals->failure.empty()) table << "; " << r.perceived_goals->failure;
    table << "\n";
  }
  std::ostringstream report;
  report << "# " << r.scene_name << " / " << r.task << " with " << r.planner << "\n\nseed "
         << r.seed << ", planning on collision backend " << r.collision_backend
         << " (checked on the exact scene), time limit " << r.time_limit_s << " s per phase\n\n"
         << table.str() << "\nsolved: " << (r.solved ? "yes" : "no")
         << ", path collision free: " << (r.path_valid ? "yes" : "no")
         << ", cycle time: " << fixed(r.cycle_time_s, 2)
         << " s, total planning time: " << fixed(r.planning_time_s, 4) << " s\n";
  return report.str();
}

// The trial's files: trajectory.csv (written by the caller), report.md, then result.json last,
// so a folder with result.json is complete. Then the failure export, when the verdict says so.
TrialSummary write_trial(const fs::path& out_dir, const TrialResult& result, const Scene& scene,
                         const RunOptions& options) {
  TrialSummary summary;
  summary.solved = result.solved;
  summary.path_valid = result.path_valid;
  const std::string report = report_markdown(result);
  write_atomically(out_dir / "report.md", report);
  write_trial_result(out_dir.string(), result);
  summary.result_file = (out_dir / "result.json").string();
  summary.text = report + "\nresult: " + summary.result_file + "\n";
  if (options.export_failures && result.verdict.failed() &&
      (options.failure_export_slots.empty() ||
       acquire_export_slot(options.failure_export_slots, options.max_failure_exports))) {
    try {  // the trial's results stand whether or not its meshes can be written
      const FailureExportResult exported =
          export_failure(result, out_dir.string(), FailureExportOptions{}, &scene);
      summary.text += "failure exported: " + exported.out_dir + "/viewer.html\n";
    } catch (const std::exception& e) {
      spdlog::warn("failure export of {} failed: {}", out_dir.string(), e.what());
    }
  }
  return summary;
}

// Perceived goals: every anchor the task aims at (robot.base aside) from the semantics, scored
// against the scene (the truth); `points` gets the found ones. An anchor not found is the
// result's failure, naming it and the segmentation's warnings.
PerceivedGoalsResult perceived_goals(const Scene& scene, const PlanningWorld& world,
                                     const std::string& task, TaskSequencer::AnchorPoints* points) {
  PerceivedGoalsResult goals;
  const SceneSemantics& sem = *world.semantics;
  goals.warnings = sem.warnings;
  goals.time_s = world.semantics_time_s;
  std::vector<std::string> missing;
  for (const std::string& name : TaskSequencer::perceived_anchor_names(scene, task)) {
    const PerceivedAnchor* a = sem.anchor(name);
    if (a == nullptr) {
      missing.push_back(name);
      continue;
    }
    const Eigen::Vector3d truth = scene.anchor_point(name);
    goals.anchors.push_back({name, a->point_W, truth, (a->point_W - truth).norm()});
    (*points)[name] = a->point_W;
    spdlog::info("perceived goal anchor {}: ({:.3f}, {:.3f}, {:.3f}), {:.3f} m from the scene's",
                 name, a->point_W.x(), a->point_W.y(), a->point_W.z(),
                 goals.anchors.back().error_m);
  }
  if (!missing.empty()) {
    std::string list;
    for (const std::string& m : missing) list += (list.empty() ? "" : ", ") + m;
    goals.failure = "not found in the perceived map: " + list;
    for (const std::string& w : sem.warnings) goals.failure += "; " + w;
  }
  return goals;
}

// The phases of a trial whose goals could not be perceived: not attempted, with the reason.
void record_unplanned(const Scene& scene, const TaskSequencer& sequencer, const std::string& reason,
                      TrialResult* result) {
  for (const PhasePlan& phase : sequencer.phases()) {
    PhaseResult record = phase_header(phase, scene.robot.initial_q);
    record.goal = TaskPose{};  // no goal was set: the scene's is the truth, not a goal
    record.message = "goals: " + reason;
    result->phases.push_back(record);
  }
  result->solved = false;
  result->path_valid = false;
}

}  // namespace

TrialSummary run_trial(const RunOptions& options) {
  // Everything that can be wrong with the input is found before anything is written.
  Scene scene = load_scene(options.scene_file);
  const PerturbationSample perturbation = perturb_scene(&scene, options.perturbation, options.seed);
  draw_obstacle_motions(&scene, options.seed);
  const Backhoe robot = Backhoe::from_urdf_file(scene.robot.urdf_path);
  std::unique_ptr<Planner> planner = make_planner(options.planner);
  for (const auto& [name, value] : options.params) planner->params().set(name, value);
  const TaskSequencer sequencer(scene, robot, options.task);
  validate_options(options);
  if (uses_map(options.backend)) {
    check_map_cells(scene, options.map_resolution_m, options.force, "--map-resolution");
  }
  const fs::path out_dir = make_out_dir(options.out_dir);

  spdlog::info("trial: scene {} ({}), planner {}, seed {}", scene.name, scene.source_path,
               planner->name(), options.seed);
  const auto t_cycle = std::chrono::steady_clock::now();
  // Perceived goals: the semantics are matched to the scene file as given (a perturbation moves
  // the truth, not what the estimator is told).
  std::optional<Scene> goal_prior;
  if (options.goals == GoalSource::kPerceived) goal_prior = load_scene(options.scene_file);
  const std::unique_ptr<PlanningWorld> world = make_planning_world(
      robot, scene, sequencer, options, out_dir, goal_prior ? &*goal_prior : nullptr);

  TrialResult result;
  result.backhoe_bench_version = BACKHOE_VERSION;
  result.scene_name = scene.name;
  result.scene_file = scene.source_path;
  result.robot_name = robot.name();
  result.robot_file = robot.source();
  result.task = sequencer.task_name();
  result.planner = planner->name();
  for (const ParamSet::Info& p : planner->params().list()) result.planner_params[p.name] = p.value;
  result.collision_backend = world->planning().name();
  result.map_resolution_m = world->map ? options.map_resolution_m : 0.0;
  result.map_source = world->map ? to_text(options.map_source) : std::string("none");
  result.perception = world->perception;
  result.goal_source = to_text(options.goals);
  // The hook where perceived goals replace the scene's anchors in the sequencer.
  std::optional<TaskSequencer> perceived_sequencer;
  if (options.goals == GoalSource::kPerceived) {
    TaskSequencer::AnchorPoints points;
    result.perceived_goals = perceived_goals(scene, *world, options.task, &points);
    if (result.perceived_goals->failure.empty()) {
      perceived_sequencer.emplace(scene, robot, options.task, &points);
      // The soil the bucket may touch is where the perceived goals send it to dig.
      world->mapping->dig_zones_W = perceived_dig_zones_W(robot, *perceived_sequencer);
      UnknownSpaceSpec& unknown = world->mapping->unknown;
      if (unknown.sector) {
        unknown.sector = sector_of_task(robot, scene, *perceived_sequencer, unknown);
      }
      world->map = map_world(robot, scene, options,
                             voxel_map_of(robot, scene, *world->mapping,
                                          result.perception && result.perception->unknown
                                              ? &*result.perception->unknown
                                              : nullptr));
    } else {
      spdlog::warn("goals: {}", result.perceived_goals->failure);
    }
  }
  const TaskSequencer& plan_sequencer = perceived_sequencer ? *perceived_sequencer : sequencer;
  result.seed = options.seed;
  result.time_limit_s = options.time_limit_s;
  result.cpu_time_limit_s = options.cpu_time_limit_s;
  result.check_limit = options.check_limit;
  result.perturbation = perturbation;
  // What `execute --phases result.json` needs to rebuild the executed scene exactly.
  result.perturbation_spec = perturbation_to_json(options.perturbation);
  result.moving_obstacles = moving_obstacle_records(scene, options);

  Trajectory joined;
  if (result.perceived_goals && !result.perceived_goals->failure.empty()) {
    record_unplanned(scene, sequencer, result.perceived_goals->failure, &result);
  } else if (options.in_loop_hz > 0.0) {
    joined = run_in_loop(robot, scene, *planner, plan_sequencer, *world, options, out_dir, t_cycle,
                         &result);
  } else {
    joined = plan_phases(robot, scene, *planner, plan_sequencer, *world, options, &result);
  }
  // A scan before the task is part of the cycle the machine works (0 without one).
  if (result.solved && result.perception) result.cycle_time_s += result.perception->scan_time_s;
  if (!joined.empty()) {
    joined.write_csv((out_dir / "trajectory.csv").string(), joint_column_names());
    result.trajectory_file = "trajectory.csv";
  }
  if (options.execute && result.solved && !joined.empty() && options.in_loop_hz <= 0.0) {
    result.execution = execute_trial(robot, scene, joined, result, options, *world, out_dir,
                                     &result.moving_obstacles);
  }
  if (result.execution) {
    result.executed_file = "executed.csv";
    result.particles_file = "particles.csv";
  }
  result.verdict = compute_verdict(result);
  return write_trial(out_dir, result, scene, options);
}

}  // namespace backhoe
