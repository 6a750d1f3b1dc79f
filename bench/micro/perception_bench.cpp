// Perception micro benchmarks on truck_loading at the initial pose, one core.
//   perception_bench [--benchmark_filter=...]
// Sensor simulation (ray casting, rendering) is timed apart: it is not the robot's perception
// cost. The whole frame (raw scans and images to the updated map) is compared with the baseline,
// stock OcTree::insertPointCloud of the raw, unfiltered fused cloud at the same resolution; both
// report their map IoU against the ground truth as counters.
#include <benchmark/benchmark.h>
#include <btBulletCollisionCommon.h>

#include <algorithm>
#include <cmath>
#include <memory>

#include "core/perception/map_accuracy.h"
#include "core/perception/pipeline.h"
#include "core/perception/semantics.h"
#include "core/perception/sensors.h"

namespace backhoe {
namespace {

struct Setup {
  Scene scene = load_scene(std::string(BACKHOE_SCENES_DIR) + "/truck_loading.yaml");
  Backhoe robot = Backhoe::from_urdf_file(scene.robot.urdf_path);
  SensorSimulator sim{scene, robot};
  Eigen::Vector4d q = scene.robot.initial_q;
  SensorFrame frame;
  SensorFrame previous;  ///< the same pose, other noise: what the map holds in the steady state
  std::vector<VoxelKey> truth;
  Eigen::Vector3d camera_W;
  Setup() {
    set_stereo_threads(1);
    frame = sim.simulate(q, 1);
    previous = sim.simulate(q, 2);
    truth = ground_truth_voxels(scene, PerceptionSettings{}.map.resolution_m);
    camera_W = sensor_pose(robot, scene.robot.X_WB, q, scene.sensors.stereo->X_US).translation();
  }
  MapAccuracy accuracy(const PerceptionMap& map) const {
    return evaluate_map(map, truth, camera_W, scene.sensors.stereo->max_range_m, robot,
                        scene.robot.X_WB, q);
  }
};
const Setup& setup() {
  static const Setup s;
  return s;
}

void add_accuracy(benchmark::State& state, const MapAccuracy& acc, size_t points) {
  state.counters["iou"] = acc.all.iou();
  state.counters["iou_near"] = acc.near.iou();
  state.counters["iou_far"] = acc.far.iou();
  state.counters["precision"] = acc.all.precision();
  state.counters["recall"] = acc.all.recall();
  state.counters["robot_leak"] = static_cast<double>(acc.robot_leak_voxels);
  state.counters["bt_bytes"] = static_cast<double>(acc.bt_bytes);
  state.counters["points"] = static_cast<double>(points);
}

// --- sensor simulation (not perception cost) -------------------------------------------------

void BM_Sim_Lasers(benchmark::State& state) {
  const Setup& s = setup();
  std::vector<TriangleMesh> meshes = s.sim.static_meshes();
  for (TriangleMesh& m : robot_meshes(s.robot, s.scene.robot.X_WB, s.q)) meshes.push_back(m);
  const RayCaster caster(meshes);
  size_t rays = 0;
  for (auto _ : state) {
    for (const LaserSpec& spec : s.scene.sensors.lasers) {
      const LaserScan scan =
          simulate_laser(caster, spec, sensor_pose(s.robot, s.scene.robot.X_WB, s.q, spec.X_US), 1);
      benchmark::DoNotOptimize(scan.ranges.data());
      rays += scan.ranges.size();
    }
  }
  state.counters["rays/s"] =
      benchmark::Counter(static_cast<double>(rays), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Sim_Lasers)->Unit(benchmark::kMillisecond);

void BM_Sim_StereoRender(benchmark::State& state) {
  const Setup& s = setup();
  std::vector<TriangleMesh> meshes = s.sim.static_meshes();
  for (TriangleMesh& m : robot_meshes(s.robot, s.scene.robot.X_WB, s.q)) meshes.push_back(m);
  const RayCaster caster(meshes);
  const StereoSpec& spec = *s.scene.sensors.stereo;
  size_t rays = 0;
  for (auto _ : state) {
    const StereoPair pair =
        render_stereo(caster, spec, sensor_pose(s.robot, s.scene.robot.X_WB, s.q, spec.X_US), 1);
    benchmark::DoNotOptimize(pair.left.pixels.data());
    rays += 2u * spec.width_px * spec.height_px;
  }
  state.counters["rays/s"] =
      benchmark::Counter(static_cast<double>(rays), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Sim_StereoRender)->Unit(benchmark::kMillisecond);

// One whole frame of the rig as the in-loop trial pays it (SensorSimulator::simulate: the arm's
// layer over the static scene's caster, both lasers, the stereo pair).
void BM_Sim_Frame(benchmark::State& state) {
  const Setup& s = setup();
  uint64_t seed = 10;
  for (auto _ : state) {
    const SensorFrame frame = s.sim.simulate(s.q, ++seed);
    benchmark::DoNotOptimize(frame.stereo->left.pixels.data());
  }
}
BENCHMARK(BM_Sim_Frame)->Unit(benchmark::kMillisecond);

// Ray casting the stereo camera's 640 x 480 rays against the scene and the arm: Embree with
// single rays, packets of 8 and one ray stream (arg 0, 1, 2), and Bullet's
// btCollisionWorld::rayTest on the same triangles (BM_Sim_BulletRayTest). This benchmark is
// the one place outside core/sim that includes Bullet, to compare it against Embree; it is
// linked into this benchmark only.
struct CameraRays {
  Eigen::Vector3f origin;
  std::vector<Eigen::Vector3f> directions;
  float far = 0.0f;
};
CameraRays camera_rays(const Setup& s) {
  const StereoSpec& spec = *s.scene.sensors.stereo;
  const Eigen::Isometry3d X_WC = sensor_pose(s.robot, s.scene.robot.X_WB, s.q, spec.X_US);
  CameraRays r;
  r.origin = X_WC.translation().cast<float>();
  r.far = static_cast<float>(4.0 * spec.max_range_m);
  const double cx = 0.5 * (spec.width_px - 1), cy = 0.5 * (spec.height_px - 1);
  for (int v = 0; v < spec.height_px; ++v) {
    for (int u = 0; u < spec.width_px; ++u) {
      const Eigen::Vector3d d_C((u - cx) / spec.focal_px, (v - cy) / spec.focal_px, 1.0);
      r.directions.push_back((X_WC.linear() * d_C.normalized()).cast<float>());
    }
  }
  return r;
}
std::vector<TriangleMesh> scene_and_robot(const Setup& s) {
  std::vector<TriangleMesh> meshes = s.sim.static_meshes();
  for (TriangleMesh& m : robot_meshes(s.robot, s.scene.robot.X_WB, s.q)) meshes.push_back(m);
  return meshes;
}

void BM_Sim_RayCast(benchmark::State& state) {
  const Setup& s = setup();
  const RayCaster caster(scene_and_robot(s));
  const CameraRays rays = camera_rays(s);
  const auto mode = static_cast<RayBatchMode>(state.range(0));
  std::vector<RayHit> hits;
  size_t cast = 0, hit = 0;
  for (auto _ : state) {
    caster.cast_batch(rays.origin, rays.directions, 0.05f, rays.far, hits, mode);
    cast += hits.size();
  }
  for (const RayHit& h : hits) hit += h.hit;
  state.counters["rays/s"] =
      benchmark::Counter(static_cast<double>(cast), benchmark::Counter::kIsRate);
  state.counters["hits"] = static_cast<double>(hit);
}
BENCHMARK(BM_Sim_RayCast)->Unit(benchmark::kMillisecond)->Arg(0)->Arg(1)->Arg(2);

void BM_Sim_BulletRayTest(benchmark::State& state) {
  const Setup& s = setup();
  const std::vector<TriangleMesh> meshes = scene_and_robot(s);
  btTriangleMesh triangles;
  for (const TriangleMesh& m : meshes) {
    for (const Eigen::Vector3i& t : m.triangles) {
      auto v = [&](int i) {
        const Eigen::Vector3d& p = m.vertices[static_cast<size_t>(t[i])];
        return btVector3(static_cast<btScalar>(p.x()), static_cast<btScalar>(p.y()),
                         static_cast<btScalar>(p.z()));
      };
      triangles.addTriangle(v(0), v(1), v(2));
    }
  }
  btBvhTriangleMeshShape shape(&triangles, true);
  btCollisionObject object;
  object.setCollisionShape(&shape);
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher(&config);
  btDbvtBroadphase broadphase;
  btCollisionWorld world(&dispatcher, &broadphase, &config);
  world.addCollisionObject(&object);
  world.updateAabbs();
  const CameraRays rays = camera_rays(s);
  const RayCaster caster(meshes);
  std::vector<RayHit> embree;
  caster.cast_batch(rays.origin, rays.directions, 0.0f, rays.far, embree);
  const btVector3 from(rays.origin.x(), rays.origin.y(), rays.origin.z());
  size_t cast = 0, hit = 0, agree = 0;
  for (auto _ : state) {
    hit = agree = 0;
    for (size_t i = 0; i < rays.directions.size(); ++i) {
      const Eigen::Vector3f e = rays.origin + rays.far * rays.directions[i];
      const btVector3 to(e.x(), e.y(), e.z());
      btCollisionWorld::ClosestRayResultCallback cb(from, to);
      world.rayTest(from, to, cb);
      if (cb.hasHit()) {
        ++hit;
        const float d = cb.m_closestHitFraction * rays.far;
        agree += embree[i].hit && std::abs(embree[i].distance_m - d) < 1e-3f;
      }
    }
    cast += rays.directions.size();
  }
  state.counters["rays/s"] =
      benchmark::Counter(static_cast<double>(cast), benchmark::Counter::kIsRate);
  state.counters["hits"] = static_cast<double>(hit);
  state.counters["agree_with_embree"] = static_cast<double>(agree);
}
BENCHMARK(BM_Sim_BulletRayTest)->Unit(benchmark::kMillisecond);

void BM_Sim_BuildRayCaster(benchmark::State& state) {
  const Setup& s = setup();
  for (auto _ : state) {
    std::vector<TriangleMesh> meshes = s.sim.static_meshes();
    for (TriangleMesh& m : robot_meshes(s.robot, s.scene.robot.X_WB, s.q)) meshes.push_back(m);
    const RayCaster caster(meshes);
    benchmark::DoNotOptimize(&caster);
  }
}
BENCHMARK(BM_Sim_BuildRayCaster)->Unit(benchmark::kMillisecond);

// --- perception stages -----------------------------------------------------------------------

void BM_Stage_ShadowFilter(benchmark::State& state) {
  const Setup& s = setup();
  for (auto _ : state) {
    size_t points = 0;
    for (const LaserScan& scan : s.frame.scans) {
      LaserScan copy = scan;
      shadow_filter(copy);
      points += laser_to_cloud(copy).points_W.size();
    }
    benchmark::DoNotOptimize(points);
  }
}
BENCHMARK(BM_Stage_ShadowFilter)->Unit(benchmark::kMillisecond);

// Arg 0: the disparities the camera's range can produce (the pipeline's); 1: the spec's whole
// [0, num_disparities).
void BM_Stage_StereoBM(benchmark::State& state) {
  const Setup& s = setup();
  const DisparityRange range =
      state.range(0) ? DisparityRange::kSpec : DisparityRange::kSensorRange;
  size_t valid = 0;
  for (auto _ : state) {
    const DisparityImage d = match_stereo(*s.frame.stereo, range);
    benchmark::DoNotOptimize(d.disparity_px.data());
    valid = static_cast<size_t>(
        std::count_if(d.disparity_px.begin(), d.disparity_px.end(), [](float v) { return v > 0; }));
  }
  state.counters["disparities"] =
      static_cast<double>(disparity_search(s.frame.stereo->spec, range).count);
  state.counters["valid_px"] = static_cast<double>(valid);
}
BENCHMARK(BM_Stage_StereoBM)->Unit(benchmark::kMillisecond)->Arg(0)->Arg(1);

void BM_Stage_Reproject(benchmark::State& state) {
  const Setup& s = setup();
  const DisparityImage d = match_stereo(*s.frame.stereo);
  for (auto _ : state) {
    const SensorCloud c = disparity_to_cloud(d, s.frame.stereo->spec, s.frame.stereo->X_WS);
    benchmark::DoNotOptimize(c.points_W.data());
  }
}
BENCHMARK(BM_Stage_Reproject)->Unit(benchmark::kMillisecond);

FusedCloud filtered_raw(const Setup& s) {
  FusedCloud clouds;
  for (const LaserScan& scan : s.frame.scans) {
    LaserScan copy = scan;
    shadow_filter(copy);
    clouds.push_back(laser_to_cloud(copy));
  }
  clouds.push_back(disparity_to_cloud(match_stereo(*s.frame.stereo), s.frame.stereo->spec,
                                      s.frame.stereo->X_WS,
                                      PerceptionSettings{}.stereo_pixel_step));
  return clouds;
}

// Arg 0: voxel_grid (the pipeline's, PCL-equivalent); 1: pcl::VoxelGrid itself.
void BM_Stage_VoxelGrid(benchmark::State& state) {
  const Setup& s = setup();
  const FusedCloud raw = filtered_raw(s);
  size_t out = 0;
  for (auto _ : state) {
    const FusedCloud reduced = state.range(0)
                                   ? voxel_grid_pcl(raw, PerceptionSettings{}.voxel_leaf_m)
                                   : voxel_grid(raw, PerceptionSettings{}.voxel_leaf_m);
    benchmark::DoNotOptimize(reduced.data());
    out = total_points(reduced);
  }
  state.counters["points_in"] = static_cast<double>(total_points(raw));
  state.counters["points_out"] = static_cast<double>(out);
}
BENCHMARK(BM_Stage_VoxelGrid)->Unit(benchmark::kMillisecond)->Arg(0)->Arg(1);

void BM_Stage_SelfFilter(benchmark::State& state) {
  const Setup& s = setup();
  const FusedCloud reduced = voxel_grid(filtered_raw(s), PerceptionSettings{}.voxel_leaf_m);
  SelfFilter filter(s.robot, s.scene.robot.X_WB, PerceptionSettings{}.self_padding_m);
  for (auto _ : state) {
    FusedCloud copy = reduced;
    filter.set_state(s.q);
    benchmark::DoNotOptimize(filter.apply(copy));
  }
  state.counters["points_in"] = static_cast<double>(total_points(reduced));
}
BENCHMARK(BM_Stage_SelfFilter)->Unit(benchmark::kMillisecond);

void BM_Stage_OctomapInsert(benchmark::State& state) {
  const Setup& s = setup();
  FusedCloud reduced = voxel_grid(filtered_raw(s), PerceptionSettings{}.voxel_leaf_m);
  SelfFilter filter(s.robot, s.scene.robot.X_WB, PerceptionSettings{}.self_padding_m);
  filter.set_state(s.q);
  filter.apply(reduced);
  MapSettings settings;
  settings.free_space_range_m = static_cast<double>(state.range(0));
  settings.free_ray_leaf_m = 0.01 * static_cast<double>(state.range(2));
  settings.batch_update = state.range(3) != 0;
  settings.coarse_free_beyond_m = static_cast<double>(state.range(4));
  const size_t sensor = static_cast<size_t>(state.range(1));
  FusedCloud input;
  for (size_t i = 0; i < reduced.size(); ++i) {
    if (sensor >= reduced.size() || i == sensor) input.push_back(reduced[i]);
  }
  InsertStats stats;
  std::unique_ptr<PerceptionMap> map;
  for (auto _ : state) {
    state.PauseTiming();
    map = std::make_unique<PerceptionMap>(settings);  // the previous map's teardown is not timed
    state.ResumeTiming();
    stats = map->insert(input);
  }
  state.counters["points_in"] = static_cast<double>(stats.points);
  state.counters["free_rays"] = static_cast<double>(stats.free_rays);
  state.counters["free_voxels"] = static_cast<double>(stats.free_voxels);
  state.counters["occupied_voxels"] = static_cast<double>(stats.occupied_voxels);
  state.counters["coarse_cells"] = static_cast<double>(stats.coarse_free_cells);
}
// Args: free-space range [m] (-1: every ray to its end), sensor index (9: all), free-ray leaf
// [cm], batch update (1) or one OcTree::updateNode per voxel (0), coarse free space beyond [m]
// (-1: never).
BENCHMARK(BM_Stage_OctomapInsert)
    ->Unit(benchmark::kMillisecond)
    ->Args({-1, 9, 0, 1, -1})
    ->Args({-1, 9, 30, 1, -1})
    ->Args({12, 9, 20, 1, -1})
    ->Args({12, 9, 30, 0, -1})
    ->Args({12, 9, 30, 1, -1})
    ->Args({12, 9, 0, 1, 2})
    ->Args({12, 9, 30, 1, 2})
    ->Args({12, 9, 30, 1, 4})
    ->Args({12, 9, 30, 1, 6})
    ->Args({12, 0, 30, 1, -1})
    ->Args({12, 2, 30, 1, -1})
    ->Args({12, 9, 50, 1, -1})
    ->Args({8, 9, 30, 1, -1});

// --- whole frame and baseline ----------------------------------------------------------------

// Arg 0: the frame goes into an empty map (the first frame); 1: into the map of the previous
// frame at the same pose (the steady state of a running machine: most nodes exist already).
void BM_WholeFrame(benchmark::State& state) {
  const Setup& s = setup();
  std::unique_ptr<PerceptionPipeline> pipeline;
  size_t points = 0;
  for (auto _ : state) {
    state.PauseTiming();
    pipeline = std::make_unique<PerceptionPipeline>(s.robot, s.scene.robot.X_WB);
    if (state.range(0)) pipeline->process(s.previous);
    state.ResumeTiming();
    points = total_points(pipeline->process(s.frame).filtered);
  }
  add_accuracy(state, s.accuracy(pipeline->map()), points);
}
BENCHMARK(BM_WholeFrame)->Unit(benchmark::kMillisecond)->Arg(0)->Arg(1);

// The baseline in the same two states: stock OcTree::insertPointCloud of the raw, unfiltered
// fused cloud (no shadow filter, voxel grid or self filter), every point its own ray.
void BM_Baseline_StockInsertPointCloudRaw(benchmark::State& state) {
  const Setup& s = setup();
  const FusedCloud raw = raw_fused_cloud(s.frame);
  const FusedCloud raw_previous = raw_fused_cloud(s.previous);
  std::unique_ptr<PerceptionMap> map;
  for (auto _ : state) {
    state.PauseTiming();
    map = std::make_unique<PerceptionMap>();
    if (state.range(0)) {
      for (const SensorCloud& c : raw_previous) map->insert_stock(c);
    }
    state.ResumeTiming();
    for (const SensorCloud& c : raw) map->insert_stock(c);
  }
  add_accuracy(state, s.accuracy(*map), total_points(raw));
}
BENCHMARK(BM_Baseline_StockInsertPointCloudRaw)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3)
    ->Arg(0)
    ->Arg(1);

void BM_Semantics(benchmark::State& state) {
  const Setup& s = setup();
  PerceptionPipeline pipeline(s.robot, s.scene.robot.X_WB);
  const FrameResult r = pipeline.process(s.frame);
  for (auto _ : state) {
    const SceneSemantics sem = extract_semantics(r.filtered, s.scene);
    benchmark::DoNotOptimize(sem.piles.data());
  }
}
BENCHMARK(BM_Semantics)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace backhoe

BENCHMARK_MAIN();
