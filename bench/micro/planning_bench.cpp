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

#include <time.h>

#include "core/collision/confirmed_world.h"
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
  // The fast checker with leaves of at most 0.05 m (half the default's padding of the arm).
  std::unique_ptr<CollisionWorld> fast_fine_leaves = std::make_unique<FastWorld>(
      robot, scene.robot.X_WB, map, FastWorldOptions{SphereModelOptions{0.05}, {}});
  // The fast checker with edge certificates over the motion and its halves (the old default).
  std::unique_ptr<CollisionWorld> fast_certificates =
      std::make_unique<FastWorld>(robot, scene.robot.X_WB, map, FastWorldOptions{{}, {}, 2});
  // The fast checker confirmed by the exact scene (the exact scene's answers and search).
  std::unique_ptr<CollisionWorld> fast_exact = std::make_unique<ConfirmedWorld>(
      *exact, std::make_shared<FastWorld>(robot, scene.robot.X_WB, map));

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

double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n == 0 ? 0.0 : (n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]));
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
  std::vector<double> times_ms, cpu_ms;
  double worst_band_violation = 0.0;
  for (auto _ : state) {
    const PlanningProblem problem =
        s.sequencer.make_problem(s.carry_index(), world, start, limits, ++seed);
    planner->clear();
    const double cpu0 = thread_cpu_ms();
    const PlanResult r = planner->solve(problem);
    cpu_ms.push_back(thread_cpu_ms() - cpu0);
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
  // The median planning time of the solves: wall clock (the planners' own figure) and the
  // thread's CPU time (what a load-independent budget counts; the target).
  state.counters["median_ms"] = median(times_ms);
  state.counters["median_cpu_ms"] = median(cpu_ms);
  state.counters["success"] =
      benchmark::Counter(static_cast<double>(solved_count) / static_cast<double>(seed));
  state.counters["checks"] =
      benchmark::Counter(static_cast<double>(checks) / static_cast<double>(seed));
}

// A pass-through world that sorts the checks of its inner world by what asked for them: single
// configurations, edges found valid and edges found in collision (with the configurations those
// edges had), to compare backends' check counts for the same planner and problem.
class CheckBreakdownWorld final : public CollisionWorld {
 public:
  /// `reference`, when given, is asked about every configuration and edge `inner` rejects:
  /// the rejections it would not make are the inner world's false positives.
  explicit CheckBreakdownWorld(const CollisionWorld& inner,
                               const CollisionWorld* reference = nullptr)
      : CollisionWorld(inner.robot(), inner.X_WB()), inner_(inner), reference_(reference) {}
  std::string name() const override { return inner_.name(); }
  struct Tally {
    uint64_t single = 0, valid_edges = 0, valid_edge_checks = 0, invalid_edges = 0,
             invalid_edge_checks = 0, invalid_edge_configs = 0, invalid_singles = 0,
             singles_valid_on_reference = 0, edges_valid_on_reference = 0;
  };
  mutable Tally tally;

 protected:
  bool do_is_valid(const Eigen::Vector4d& q, const ContactAllowance& allow) const override {
    ++tally.single;
    const bool ok = inner_.is_valid(q, allow);
    if (!ok) {
      ++tally.invalid_singles;
      if (reference_ && reference_->is_valid(q, allow)) ++tally.singles_valid_on_reference;
    }
    return ok;
  }
  void do_check(const Eigen::Vector4d& q, const ContactAllowance& allow,
                CollisionResult* result) const override {
    *result = inner_.check(q, allow);
  }
  double do_clearance(const Eigen::Vector4d& q, const ContactAllowance& allow) const override {
    return inner_.clearance(q, allow);
  }
  PointProximity do_nearest_obstacle(const Eigen::Vector3d& p_W) const override {
    return inner_.nearest_obstacle(p_W);
  }
  bool do_is_motion_valid(const Eigen::Vector4d& q0, const Eigen::Vector4d& q1, int segments,
                          const ContactAllowance& allow) const override {
    const double span = (q1 - q0).cwiseAbs().maxCoeff();
    const uint64_t before = inner_.check_count();
    // The same segment count on the inner world (ceil(span / resolution) == segments).
    const bool ok = inner_.is_motion_valid(q0, q1, span / segments * (1.0 + 1e-9), allow);
    const uint64_t used = inner_.check_count() - before;
    count_checks(used);
    if (ok) {
      ++tally.valid_edges;
      tally.valid_edge_checks += used;
    } else {
      ++tally.invalid_edges;
      tally.invalid_edge_checks += used;
      tally.invalid_edge_configs += static_cast<uint64_t>(segments);
      if (reference_ &&
          reference_->is_motion_valid(q0, q1, span / segments * (1.0 + 1e-9), allow)) {
        ++tally.edges_valid_on_reference;
      }
    }
    return ok;
  }

 private:
  const CollisionWorld& inner_;
  const CollisionWorld* reference_;
};

const CollisionWorld& world(int backend) {
  Setup& s = setup();
  const CollisionWorld* worlds[] = {s.exact.get(),      s.octree.get(),
                                    s.fast.get(),       s.fast_fine_leaves.get(),
                                    s.fast_exact.get(), s.fast_certificates.get()};
  return *worlds[backend];
}
const char* const kBackends[] = {"exact",          "octree",     "fast",
                                 "fast-leaf-0.05", "fast-exact", "fast-certificates"};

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

// Where the checks of one backend's RRTConnect solves go (counters per solve): why the fast
// backend's solves make more checks than the exact one's for the same problem.
void BM_RRTConnect_Carry_CheckBreakdown(benchmark::State& state) {
  const CheckBreakdownWorld counting(world(static_cast<int>(state.range(0))), &world(0));
  run(state, "rrtconnect", "", counting);
  const auto per_solve = [&](uint64_t v) {
    return benchmark::Counter(static_cast<double>(v) / static_cast<double>(state.iterations()));
  };
  const CheckBreakdownWorld::Tally& t = counting.tally;
  state.counters["single_checks"] = per_solve(t.single);
  state.counters["valid_edges"] = per_solve(t.valid_edges);
  state.counters["valid_edge_checks"] = per_solve(t.valid_edge_checks);
  state.counters["invalid_edges"] = per_solve(t.invalid_edges);
  state.counters["invalid_edge_checks"] = per_solve(t.invalid_edge_checks);
  state.counters["invalid_edge_configs"] = per_solve(t.invalid_edge_configs);
  state.counters["invalid_singles"] = per_solve(t.invalid_singles);
  // Rejections the exact scene would not make (the map backends' conservative padding).
  state.counters["singles_valid_on_exact"] = per_solve(t.singles_valid_on_reference);
  state.counters["edges_valid_on_exact"] = per_solve(t.edges_valid_on_reference);
  state.SetLabel(kBackends[state.range(0)]);
}

BENCHMARK(BM_RRTConnect_Carry)
    ->DenseRange(0, 5)
    ->ArgName("backend")
    ->Unit(benchmark::kMillisecond)
    ->Iterations(20);
BENCHMARK(BM_RRTConnect_Carry_CheckBreakdown)
    ->Arg(0)
    ->Arg(2)
    ->Arg(3)
    ->Arg(4)
    ->ArgName("backend")
    ->Unit(benchmark::kMillisecond)
    ->Iterations(20);
// The constrained variants on exact, octree, fast, fast-exact and fast with certificates
// (kBackends' indices).
void constrained_backends(benchmark::internal::Benchmark* b) {
  b->Arg(0)->Arg(1)->Arg(2)->Arg(4)->Arg(5)->ArgName("backend")->Unit(benchmark::kMillisecond);
  b->Iterations(20);
}
BENCHMARK(BM_RRTConnectConstrained_Carry_ExactManifold)->Apply(constrained_backends);
BENCHMARK(BM_RRTConnectConstrained_Carry_ProjectedManifold)->Apply(constrained_backends);

}  // namespace
}  // namespace backhoe

BENCHMARK_MAIN();
