// Sweep of planners over the shipped scenes, per collision backend and seed: every phase of
// the scene's first task, each phase started at the IK solution of the previous phase's goal
// (the initial configuration for the first), as `backhoe-bench run` sequences it. Prints one
// markdown table row per scene x backend x planner x phase kind: success rate, median planning
// time, median graph states, median collision checks, median path length (joint space, rad).
//   planning_sweep [seeds = 20] [time limit s = 5] [planners] [scenes] [backends]
// (lists comma separated; backends of exact, octree, fast).
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "core/collision/fast_world.h"
#include "core/collision/fcl_scene_world.h"
#include "core/collision/octree_world.h"
#include "core/scene/scene.h"
#include "planners/registry.h"
#include "planners/task_sequencer.h"

using namespace backhoe;

namespace {

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, ',');) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double path_length(const Trajectory& path) {
  double length = 0.0;
  for (int i = 1; i < path.size(); ++i) length += (path.ys().row(i) - path.ys().row(i - 1)).norm();
  return length;
}

}  // namespace

int main(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  const int seeds = argc > 1 ? std::atoi(argv[1]) : 20;
  const double time_limit = argc > 2 ? std::atof(argv[2]) : 5.0;
  const std::vector<std::string> planners =
      split(argc > 3 ? argv[3] : "rrt,rrtconnect,prm,astar,rrtconnect-constrained");
  const std::vector<std::string> scenes =
      split(argc > 4 ? argv[4] : "truck_loading,trench_digging,cluttered_site");
  const std::vector<std::string> backends = split(argc > 5 ? argv[5] : "exact,octree,fast");
  if (seeds < 1 || !(time_limit > 0.0)) {
    std::fprintf(stderr, "planning_sweep: seeds %d and time limit %g must be positive\n", seeds,
                 time_limit);
    return 2;
  }
  std::printf("%d seeds, time limit %g s per phase\n\n", seeds, time_limit);
  std::printf(
      "| scene | backend | planner | phase | success | median time [ms] | median graph states "
      "| median checks | median path length [rad] |\n|---|---|---|---|---|---|---|---|---|\n");
  for (const std::string& scene_name : scenes) {
    const Scene scene = load_scene(std::string(BACKHOE_SCENES_DIR) + "/" + scene_name + ".yaml");
    const Backhoe robot = Backhoe::from_urdf_file(scene.robot.urdf_path);
    const TaskSequencer sequencer(scene, robot);
    const VoxelMap map = oracle_voxel_map(scene, 0.1);
    std::vector<std::pair<std::string, std::unique_ptr<CollisionWorld>>> worlds;
    worlds.emplace_back("exact", std::make_unique<FclSceneWorld>(robot, scene));
    worlds.emplace_back("octree", std::make_unique<OctreeWorld>(robot, scene.robot.X_WB, map));
    worlds.emplace_back("fast", std::make_unique<FastWorld>(robot, scene.robot.X_WB, map));
    // Phase starts: the initial configuration, then the IK solution of each goal.
    std::vector<Eigen::Vector4d> starts{scene.robot.initial_q};
    for (size_t i = 0; i + 1 < sequencer.phases().size(); ++i) {
      const IkResult ik = robot.inverse_kinematics(sequencer.phases()[i].goal_B, starts.back());
      starts.push_back(ik.ok() ? ik.q : starts.back());
    }
    for (const auto& [backend, world] : worlds) {
      if (std::find(backends.begin(), backends.end(), backend) == backends.end()) continue;
      for (const std::string& name : planners) {
        auto planner = make_planner(name);
        for (size_t i = 0; i < sequencer.phases().size(); ++i) {
          int ok = 0;
          std::vector<double> times, states, checks, lengths;
          std::map<std::string, int> failures;
          for (int seed = 1; seed <= seeds; ++seed) {
            Termination limits;
            limits.time_limit_s = time_limit;
            const PlanningProblem problem =
                sequencer.make_problem(i, *world, starts[i], limits, static_cast<uint64_t>(seed));
            planner->clear();
            const PlanResult r = planner->solve(problem);
            times.push_back(1e3 * r.stats.planning_time_s);
            checks.push_back(static_cast<double>(r.stats.collision_checks));
            states.push_back(static_cast<double>(r.stats.graph_states));
            if (solved(r.status)) {
              ++ok;
              lengths.push_back(path_length(r.path));
            } else {
              ++failures[to_string(r.status)];
            }
          }
          std::ostringstream why;
          for (const auto& [status, n] : failures) why << "; " << n << " " << status;
          std::printf("| %s | %s | %s | %s | %d/%d%s | %.1f | %.0f | %.0f | %.2f |\n",
                      scene_name.c_str(), backend.c_str(), name.c_str(),
                      sequencer.phases()[i].spec.name.c_str(), ok, seeds, why.str().c_str(),
                      median(times), median(states), median(checks), median(lengths));
        }
      }
    }
  }
  return 0;
}
