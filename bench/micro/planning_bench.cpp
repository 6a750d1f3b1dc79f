// RRTConnect on the truck_loading carry phase (start: the dig goal's IK solution), through the
// CollisionWorld interface, so each collision backend drops in as one more world factory. Only
// the exact FCL scene backend ("exact") exists as this is written; add the perceived octree and
// the fast checker to worlds() when they land and compare the medians in the same run.
// Each iteration is one solve with a new seed (seed = iteration index, deterministic sequence).
#include <benchmark/benchmark.h>

#include <functional>
#include <memory>

#include "core/collision/fcl_scene_world.h"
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
  for (auto _ : state) {
    const PlanningProblem problem =
        s.sequencer.make_problem(s.carry_index(), world, start, limits, ++seed);
    planner->clear();
    const PlanResult r = planner->solve(problem);
    benchmark::DoNotOptimize(r.path.size());
    solved_count += solved(r.status) ? 1 : 0;
    checks += r.stats.collision_checks;
  }
  state.counters["success"] =
      benchmark::Counter(static_cast<double>(solved_count) / static_cast<double>(seed));
  state.counters["checks"] =
      benchmark::Counter(static_cast<double>(checks) / static_cast<double>(seed));
}

void BM_RRTConnect_Carry_Exact(benchmark::State& state) {
  run(state, "rrtconnect", "", *setup().exact);
}
void BM_RRTConnectConstrained_Carry_Exact_ExactManifold(benchmark::State& state) {
  run(state, "rrtconnect-constrained", "exact", *setup().exact);
}
void BM_RRTConnectConstrained_Carry_Exact_ProjectedManifold(benchmark::State& state) {
  run(state, "rrtconnect-constrained", "projected", *setup().exact);
}

BENCHMARK(BM_RRTConnect_Carry_Exact)->Unit(benchmark::kMillisecond)->Iterations(20)->Repetitions(1);
BENCHMARK(BM_RRTConnectConstrained_Carry_Exact_ExactManifold)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(20);
BENCHMARK(BM_RRTConnectConstrained_Carry_Exact_ProjectedManifold)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(20);

}  // namespace
}  // namespace backhoe

BENCHMARK_MAIN();
