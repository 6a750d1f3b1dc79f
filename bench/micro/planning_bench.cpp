// RRTConnect on the truck_loading carry phase (start: the dig goal's IK solution), through the
// CollisionWorld interface, on each collision backend: the exact FCL scene, the octree
// (fcl::OcTree) and the fast checker on the oracle map at 0.1 m, as `backhoe-bench run
// --backend` builds them. Compare the medians of one run (the octree is the baseline of the
// fast checker). Each iteration is one solve with a new seed (seed = iteration index, a
// deterministic sequence); counters: success rate and collision checks per solve.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <vector>

#include "core/collision/fast_world.h"
#include "core/collision/fcl_scene_world.h"
#include "core/collision/octree_world.h"
#include "core/scene/scene.h"
#include "planners/registry.h"
#include "planners/task_sequencer.h"

namespace backhoe {
namespace {

struct Setup {
  Scene scene = load_scene(std::string(BACKHOE_SCENES_DIR) + "/truck_loading.yaml");
  Backhoe robot = Backhoe::from_urdf_file(scene.robot.urdf_path);
  TaskSequencer sequencer{scene, robot};
  std::unique_ptr<CollisionWorld> exact = std::make_unique<FclSceneWorld>(robot, scene);
  VoxelMap map = oracle_voxel_map(scene, 0.1);
  std::unique_ptr<CollisionWorld> octree =
      std::make_unique<OctreeWorld>(robot, scene.robot.X_WB, map);
  std::unique_ptr<CollisionWorld> fast = std::make_unique<FastWorld>(robot, scene.robot.X_WB, map);

  size_t carry_index() const {
    for (size_t i = 0; i < sequencer.phases().size(); ++i) {
      if (sequencer.phases()[i].spec.kind == PhaseKind::kCarry) return i;
    }
    throw std::runtime_error("truck_loading has no carry phase");
  }
  Eigen::Vector4d carry_start() const {
    const size_t carry = carry_index();
    if (carry == 0) return scene.robot.initial_q;
    const IkResult ik =
        robot.inverse_kinematics(sequencer.phases()[carry - 1].goal_B, scene.robot.initial_q);
    if (!ik.ok()) throw std::runtime_error("dig goal unreachable: " + ik.message);
    return ik.q;
  }
};

Setup& setup() {
  static Setup s;
  return s;
}

void run(benchmark::State& state, const std::string& planner_name, const std::string& manifold,
         const CollisionWorld& world) {
  Setup& s = setup();
  auto planner = make_planner(planner_name);
  if (!manifold.empty()) planner->params().set("manifold", manifold);
  Termination limits;
  limits.time_limit_s = 10.0;
  const Eigen::Vector4d start = s.carry_start();
  uint64_t seed = 0, solved_count = 0, checks = 0;
  std::vector<double> times_ms;
  double worst_band_violation = 0.0;
  for (auto _ : state) {
    const PlanningProblem problem =
        s.sequencer.make_problem(s.carry_index(), world, start, limits, ++seed);
    planner->clear();
    const PlanResult r = planner->solve(problem);
    benchmark::DoNotOptimize(r.path.size());
    solved_count += solved(r.status) ? 1 : 0;
    checks += r.stats.collision_checks;
    times_ms.push_back(1e3 * r.stats.planning_time_s);
    // The bucket-angle band, densely along the returned path (every planner, constrained or
    // not: the unconstrained ones are allowed to leave it).
    if (solved(r.status) && problem.constraints.bucket_angle) {
      const Trajectory dense = r.path.resample(0.01);
      for (int i = 0; i < dense.size(); ++i) {
        const Eigen::Vector4d q = dense.ys().row(i).transpose();
        worst_band_violation = std::max(
            worst_band_violation, problem.constraints.bucket_angle->violation(
                                      s.robot.psi_offset() + s.robot.psi_coefficients().dot(q)));
      }
    }
  }
  state.counters["max_band_violation_deg"] = worst_band_violation * 180.0 / M_PI;
  // The median planning time (wall clock, as the planners' time limits are) of the solves.
  std::sort(times_ms.begin(), times_ms.end());
  const size_t n = times_ms.size();
  state.counters["median_ms"] =
      n == 0 ? 0.0 : (n % 2 ? times_ms[n / 2] : 0.5 * (times_ms[n / 2 - 1] + times_ms[n / 2]));
  state.counters["success"] =
      benchmark::Counter(static_cast<double>(solved_count) / static_cast<double>(seed));
  state.counters["checks"] =
      benchmark::Counter(static_cast<double>(checks) / static_cast<double>(seed));
}

const CollisionWorld& world(int backend) {
  Setup& s = setup();
  return backend == 0 ? *s.exact : backend == 1 ? *s.octree : *s.fast;
}
const char* const kBackends[] = {"exact", "octree", "fast"};

void BM_RRTConnect_Carry(benchmark::State& state) {
  run(state, "rrtconnect", "", world(static_cast<int>(state.range(0))));
  state.SetLabel(kBackends[state.range(0)]);
}
void BM_RRTConnectConstrained_Carry_ExactManifold(benchmark::State& state) {
  run(state, "rrtconnect-constrained", "exact", world(static_cast<int>(state.range(0))));
  state.SetLabel(kBackends[state.range(0)]);
}
void BM_RRTConnectConstrained_Carry_ProjectedManifold(benchmark::State& state) {
  run(state, "rrtconnect-constrained", "projected", world(static_cast<int>(state.range(0))));
  state.SetLabel(kBackends[state.range(0)]);
}

BENCHMARK(BM_RRTConnect_Carry)
    ->DenseRange(0, 2)
    ->ArgName("backend")
    ->Unit(benchmark::kMillisecond)
    ->Iterations(20);
BENCHMARK(BM_RRTConnectConstrained_Carry_ExactManifold)
    ->DenseRange(0, 2)
    ->ArgName("backend")
    ->Unit(benchmark::kMillisecond)
    ->Iterations(20);
BENCHMARK(BM_RRTConnectConstrained_Carry_ProjectedManifold)
    ->DenseRange(0, 2)
    ->ArgName("backend")
    ->Unit(benchmark::kMillisecond)
    ->Iterations(20);

}  // namespace
}  // namespace backhoe

BENCHMARK_MAIN();
