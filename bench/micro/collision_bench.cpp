// One configuration check and one edge check for each collision backend on the same map
// (truck_loading; the oracle map at 0.1 m for the octree and fast backends). Compare the
// backends' times within one run: fcl::OcTree (BM_*/octree_d16) is the baseline.
#include <benchmark/benchmark.h>

#include <memory>
#include <random>
#include <string>
#include <vector>

#include "bench/micro/random_configuration.h"
#include "core/collision/fast_world.h"
#include "core/collision/fcl_scene_world.h"
#include "core/collision/octree_world.h"
#include "core/scene/seed.h"

namespace backhoe {
namespace {

struct Setup {
  Backhoe robot = Backhoe::from_urdf_file(std::string(BACKHOE_SCENES_DIR) + "/robots/backhoe.urdf");
  Scene scene = load_scene(std::string(BACKHOE_SCENES_DIR) + "/truck_loading.yaml");
  // exact, octree d16, d15, d14, fast, fast with the whole-motion certificate, and with its halves
  std::vector<std::unique_ptr<CollisionWorld>> worlds;
  std::vector<Eigen::Vector4d> configs, free_configs;
  std::vector<std::pair<Eigen::Vector4d, Eigen::Vector4d>> edges;

  Setup() {
    const auto meshes = scene_meshes(scene);
    const VoxelMap map = oracle_voxel_map(meshes, 0.1);
    worlds.push_back(std::make_unique<FclSceneWorld>(robot, scene.robot.X_WB, meshes));
    for (int depth : {16, 15, 14}) {
      OctreeWorldOptions options;
      options.depth = depth;
      worlds.push_back(std::make_unique<OctreeWorld>(robot, scene.robot.X_WB, map, options));
    }
    worlds.push_back(std::make_unique<FastWorld>(robot, scene.robot.X_WB, map));
    // Edge certificate variants of the fast checker (FastWorldOptions::certificate_pieces).
    for (int pieces : {1, 2}) {
      FastWorldOptions options;
      options.certificate_pieces = pieces;
      worlds.push_back(std::make_unique<FastWorld>(robot, scene.robot.X_WB, map, options));
    }
    std::mt19937_64 rng(derive_seed(1, "collision_bench"));
    const auto sample = [&] { return random_configuration(robot, rng); };
    while (configs.size() < 4096) configs.push_back(sample());
    while (free_configs.size() < 1024) {
      const Eigen::Vector4d q = sample();
      if (worlds.front()->is_valid(q)) free_configs.push_back(q);
    }
    // Edges of 0.2 rad (max joint) between free configurations: 20 checks at 0.01 rad.
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    while (edges.size() < 512) {
      const Eigen::Vector4d q0 = free_configs[edges.size() % free_configs.size()];
      Eigen::Vector4d dq(unit(rng), unit(rng), unit(rng), unit(rng));
      dq *= 0.2 / dq.cwiseAbs().maxCoeff();
      const Eigen::Vector4d q1 = q0 + dq;
      if (robot.within_limits(q1)) edges.emplace_back(q0, q1);
    }
  }
};

const Setup& setup() {
  static const Setup s;
  return s;
}

const char* kNames[] = {"exact_fcl_mesh",
                        "octree_d16",
                        "octree_d15",
                        "octree_d14",
                        "fast",
                        "fast_whole_certificate",
                        "fast_halves_certificate"};

void BM_ConfigCheck(benchmark::State& state) {
  const Setup& s = setup();
  const CollisionWorld& world = *s.worlds[state.range(0)];
  const bool only_free = state.range(1) == 1;
  const auto& qs = only_free ? s.free_configs : s.configs;
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(world.is_valid(qs[i]));
    i = (i + 1) % qs.size();
  }
  state.SetLabel(std::string(kNames[state.range(0)]) + (only_free ? "/free" : "/uniform"));
  state.SetItemsProcessed(state.iterations());
}

void BM_EdgeCheck(benchmark::State& state) {
  const Setup& s = setup();
  const CollisionWorld& world = *s.worlds[state.range(0)];
  size_t i = 0;
  world.reset_check_count();
  for (auto _ : state) {
    const auto& [q0, q1] = s.edges[i];
    benchmark::DoNotOptimize(world.is_motion_valid(q0, q1, 0.01));
    i = (i + 1) % s.edges.size();
  }
  state.counters["configs_per_edge"] =
      static_cast<double>(world.check_count()) / static_cast<double>(state.iterations());
  state.SetLabel(kNames[state.range(0)]);
  state.SetItemsProcessed(state.iterations());
}

BENCHMARK(BM_ConfigCheck)
    ->ArgsProduct({{0, 1, 2, 3, 4}, {0, 1}})
    ->ArgNames({"backend", "free"})
    ->Unit(benchmark::kNanosecond);
BENCHMARK(BM_EdgeCheck)->DenseRange(0, 6)->ArgName("backend")->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace backhoe

BENCHMARK_MAIN();
