// Cross-check of the collision backends on random configurations of every shipped scene:
// the fast checker must have no false negatives against the exact scene (FclSceneWorld) on the
// same geometry; its false-positive rate, and the octree backend's disagreements (at depths 16,
// 15, 14) with the exact clearance of each, are printed. Exit status 1 on any false negative.
//   collision_crosscheck [configurations per scene = 100000] [octree depths, e.g. "16,15,14"]
//                        [fast leaf bound, m = SphereModelOptions' default]
// An empty depth list ("") checks the fast backend only.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "bench/micro/random_configuration.h"
#include "core/collision/fast_world.h"
#include "core/collision/fcl_scene_world.h"
#include "core/collision/octree_world.h"
#include "core/scene/seed.h"

using namespace backhoe;

namespace {

using Clock = std::chrono::steady_clock;

struct Tally {
  const CollisionWorld* world = nullptr;
  std::string label;
  long false_negatives = 0, false_positives = 0;
  double max_fp_clearance_m = 0.0;  // exact clearance of the farthest false positive
  double seconds = 0.0;
  // The fast checker's false positives split by cause: the voxel boxes themselves touch the robot
  // (the map's padding, an exact fcl::OcTree check says so), else the checker's own padding; and
  // by the part its first contact names ("self" for self collision).
  long map_padding = 0;
  std::map<std::string, long> by_part = {};
};

}  // namespace

int main(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // progress shows when redirected to a file
  const long n = argc > 1 ? std::atol(argv[1]) : 100000;
  const double res = 0.1;
  std::vector<int> depths = {16, 15, 14};
  if (argc > 2) {
    depths.clear();
    for (const char* p = argv[2]; *p;) {
      char* end = nullptr;
      depths.push_back(static_cast<int>(std::strtol(p, &end, 10)));
      p = *end ? end + 1 : end;
    }
  }
  FastWorldOptions fast_options;
  if (argc > 3) fast_options.spheres.max_leaf_m = std::atof(argv[3]);
  const Backhoe robot =
      Backhoe::from_urdf_file(std::string(BACKHOE_SCENES_DIR) + "/robots/backhoe.urdf");
  bool ok = true;
  for (const char* name : {"truck_loading", "trench_digging", "cluttered_site"}) {
    const Scene scene = load_scene(std::string(BACKHOE_SCENES_DIR) + "/" + name + ".yaml");
    const auto meshes = scene_meshes(scene);
    const VoxelMap map = oracle_voxel_map(meshes, res);
    const FclSceneWorld exact(robot, scene.robot.X_WB, meshes);
    std::vector<std::unique_ptr<CollisionWorld>> worlds;
    std::vector<Tally> tallies;
    for (int depth : depths) {
      OctreeWorldOptions options;
      options.depth = depth;
      worlds.push_back(std::make_unique<OctreeWorld>(robot, scene.robot.X_WB, map, options));
      tallies.push_back({worlds.back().get(), "octree_d" + std::to_string(depth)});
    }
    worlds.push_back(std::make_unique<FastWorld>(robot, scene.robot.X_WB, map, fast_options));
    tallies.push_back({worlds.back().get(), "fast"});
    const OctreeWorld voxels(robot, scene.robot.X_WB, map);  // exact against the voxel boxes
    std::mt19937_64 rng(derive_seed(2024, std::string("collision_crosscheck/") + name));
    long collisions = 0;
    double exact_seconds = 0.0;
    for (long i = 0; i < n; ++i) {
      const Eigen::Vector4d q = random_configuration(robot, rng);
      ContactAllowance allow;
      allow.bucket_terrain = i % 2 == 1;  // half of them as in a dig phase
      auto t0 = Clock::now();
      const bool truth = exact.is_valid(q, allow);
      exact_seconds += std::chrono::duration<double>(Clock::now() - t0).count();
      collisions += !truth;
      for (Tally& t : tallies) {
        t0 = Clock::now();
        const bool v = t.world->is_valid(q, allow);
        t.seconds += std::chrono::duration<double>(Clock::now() - t0).count();
        if (v && !truth) {
          ++t.false_negatives;
          std::printf("FALSE NEGATIVE %s %s q = %.17g %.17g %.17g %.17g dig %d\n", name,
                      t.label.c_str(), q(0), q(1), q(2), q(3), allow.bucket_terrain ? 1 : 0);
        }
        if (!v && truth) {
          ++t.false_positives;
          t.max_fp_clearance_m = std::max(t.max_fp_clearance_m, exact.clearance(q, allow));
          if (t.label != "fast") continue;
          t.map_padding += voxels.is_valid(q, allow) ? 0 : 1;
          const CollisionResult r = t.world->check(q, allow);
          ++t.by_part[r.contacts.empty()        ? std::string("none")
                      : r.contacts.front().self ? std::string("self")
                                                : r.contacts.front().robot_part];
        }
      }
    }
    const long free = n - collisions;
    std::printf(
        "%s: %ld configurations, %ld in collision (exact), %ld free; exact %.2f us/config\n", name,
        n, collisions, free, 1e6 * exact_seconds / n);
    for (const Tally& t : tallies) {
      std::printf(
          "  %-10s false negatives %ld, false positives %ld (%.2f%% of free), farthest false "
          "positive at exact clearance %.3f m, %.2f us/config\n",
          t.label.c_str(), t.false_negatives, t.false_positives, 100.0 * t.false_positives / free,
          t.max_fp_clearance_m, 1e6 * t.seconds / n);
      if (t.false_negatives > 0) ok = false;
      if (t.label != "fast" || t.false_positives == 0) continue;
      std::printf(
          "    of them %ld also touch the voxel boxes (map padding), %ld only the checker's;",
          t.map_padding, t.false_positives - t.map_padding);
      for (const auto& [part, count] : t.by_part) std::printf(" %s %ld", part.c_str(), count);
      std::printf("\n");
    }
  }
  return ok ? 0 : 1;
}
