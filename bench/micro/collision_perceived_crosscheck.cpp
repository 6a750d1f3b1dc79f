// The octree backend on a perceived map against the exact scene, "wherever the map is right"
// (issue 4): one frame of the scene's sensor rig at the initial pose through the perception
// pipeline (core/perception/pipeline.h) gives the map, as `backhoe-bench run --map perceived`
// makes it. For random configurations, the map is right at q when every voxel the arm's shapes
// may touch (each moving shape's box grown by half a voxel diagonal) has the same occupancy in the
// perceived map as in the ground truth (ground_truth_voxels). Printed: how often the map is
// right, the octree's agreement with the exact scene there (and its false negatives and
// positives), and the same over all configurations, where a perception error may make the
// octree miss a collision. Exit status 1 on a false negative where the map is right: measured
// (truck_loading, 5000 configurations) those are configurations with the bucket buried below
// the terrain's surface voxel layer, where the ground truth (surface voxels) and the perceived
// map agree that nothing is occupied: a surface map cannot represent the solid ground under it.
//   collision_perceived_crosscheck [configurations = 20000] [scenes = all shipped]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "bench/micro/random_configuration.h"
#include "core/collision/fcl_scene_world.h"
#include "core/collision/octree_world.h"
#include "core/collision/voxel_map.h"
#include "core/perception/map_accuracy.h"
#include "core/perception/pipeline.h"
#include "core/perception/sensors.h"
#include "core/scene/seed.h"

using namespace backhoe;

namespace {

// A dense bit grid over a key box, for occupancy lookups of two voxel sets.
struct Bits {
  Eigen::Vector3i lo = Eigen::Vector3i::Zero(), n = Eigen::Vector3i::Zero();
  std::vector<bool> bits;
  Bits(const Eigen::Vector3i& lo_in, const Eigen::Vector3i& hi_in) : lo(lo_in) {
    n = (hi_in - lo_in).array() + 1;
    bits.assign(static_cast<size_t>(n.x()) * n.y() * n.z(), false);
  }
  bool inside(const VoxelKey& k) const {
    return ((k - lo).array() >= 0).all() && ((k - lo).array() < n.array()).all();
  }
  size_t index(const VoxelKey& k) const {
    const Eigen::Vector3i d = k - lo;
    return (static_cast<size_t>(d.z()) * n.y() + d.y()) * n.x() + d.x();
  }
  void set(const VoxelKey& k) {
    if (inside(k)) bits[index(k)] = true;
  }
  bool get(const VoxelKey& k) const { return inside(k) && bits[index(k)]; }
};

// True when every voxel each shape of the arm at q may touch is classified as in the truth.
bool map_right_at(const Backhoe& robot, const Eigen::Isometry3d& X_WB, const Eigen::Vector4d& q,
                  double res, const Bits& perceived, const Bits& truth) {
  const LinkPoses X_BL = robot.forward_kinematics(q);
  const double grow = 0.5 * std::sqrt(3.0) * res;
  for (const LinkShape& shape : robot.collision_shapes()) {
    // The undercarriage stands on the ground; no backend tests it against the environment.
    if (shape.link == LinkId::kBase) continue;
    Eigen::Vector3d half = 0.5 * shape.size;
    if (shape.type == LinkShape::Type::kCylinder) {
      half = Eigen::Vector3d(shape.size.x(), shape.size.x(), 0.5 * shape.size.y());
    } else if (shape.type == LinkShape::Type::kSphere) {
      half = Eigen::Vector3d::Constant(shape.size.x());
    }
    const Eigen::Isometry3d X_WS = X_WB * X_BL[static_cast<int>(shape.link)] * shape.X_LS;
    const Eigen::Vector3d extent = X_WS.linear().cwiseAbs() * half;
    const Eigen::Vector3d c = X_WS.translation();
    const Eigen::Vector3i lo = ((c - extent).array() / res - 1.0).floor().cast<int>();
    const Eigen::Vector3i hi = ((c + extent).array() / res + 1.0).floor().cast<int>();
    const Eigen::Isometry3d X_SW = X_WS.inverse();
    for (int x = lo.x(); x <= hi.x(); ++x) {
      for (int y = lo.y(); y <= hi.y(); ++y) {
        for (int z = lo.z(); z <= hi.z(); ++z) {
          const VoxelKey k(x, y, z);
          const Eigen::Vector3d p_S = X_SW * ((k.cast<double>().array() + 0.5) * res).matrix();
          if ((p_S.cwiseAbs().array() > half.array() + grow).any()) continue;
          if (perceived.get(k) != truth.get(k)) return false;
        }
      }
    }
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  const long n = argc > 1 ? std::atol(argv[1]) : 20000;
  std::vector<std::string> scenes = {"truck_loading", "trench_digging", "cluttered_site"};
  if (argc > 2) {
    scenes.clear();
    std::stringstream in(argv[2]);
    for (std::string s; std::getline(in, s, ',');) scenes.push_back(s);
  }
  const double res = 0.1;
  bool ok = true;
  set_stereo_threads(1);
  for (const std::string& name : scenes) {
    const Scene scene = load_scene(std::string(BACKHOE_SCENES_DIR) + "/" + name + ".yaml");
    const Backhoe robot = Backhoe::from_urdf_file(scene.robot.urdf_path);
    PerceptionSettings settings;
    settings.map.resolution_m = res;
    settings.voxel_leaf_m = res;
    PerceptionPipeline pipeline(robot, scene.robot.X_WB, settings);
    const SensorSimulator sensors(scene, robot);
    pipeline.process(sensors.simulate(scene.robot.initial_q, derive_seed(1, "perception")));
    const VoxelMap occupied = voxel_map_from_octree(pipeline.map().octree());
    const VoxelMap map = voxel_map_from_octree(
        pipeline.map().octree(),
        terrain_voxels_near_surface(occupied.occupied, res, scene.terrain, res));
    const std::vector<VoxelKey> truth = ground_truth_voxels(scene, res);
    Eigen::Vector3i lo = truth.front(), hi = truth.front();
    for (const auto* set : {&truth, &map.occupied}) {
      for (const VoxelKey& k : *set) {
        lo = lo.cwiseMin(k);
        hi = hi.cwiseMax(k);
      }
    }
    Bits perceived_bits(lo, hi), truth_bits(lo, hi);
    for (const VoxelKey& k : map.occupied) perceived_bits.set(k);
    for (const VoxelKey& k : truth) truth_bits.set(k);
    const FclSceneWorld exact(robot, scene);
    const OctreeWorld octree(robot, scene.robot.X_WB, map);
    std::mt19937_64 rng(derive_seed(2024, "collision_perceived_crosscheck/" + name));
    long right = 0, agree_right = 0, fn_right = 0, fp_right = 0, agree = 0, fn = 0, fp = 0;
    for (long i = 0; i < n; ++i) {
      const Eigen::Vector4d q = random_configuration(robot, rng);
      ContactAllowance allow;
      allow.bucket_terrain = i % 2 == 1;
      const bool truth_valid = exact.is_valid(q, allow);
      const bool v = octree.is_valid(q, allow);
      const bool is_right =
          map_right_at(robot, scene.robot.X_WB, q, res, perceived_bits, truth_bits);
      agree += v == truth_valid;
      fn += v && !truth_valid;
      fp += !v && truth_valid;
      if (is_right) {
        ++right;
        agree_right += v == truth_valid;
        fn_right += v && !truth_valid;
        fp_right += !v && truth_valid;
        if (v && !truth_valid) {
          std::printf(
              "FALSE NEGATIVE where the map is right: %s q = %.17g %.17g %.17g %.17g dig %d: %s\n",
              name.c_str(), q(0), q(1), q(2), q(3), allow.bucket_terrain ? 1 : 0,
              exact.check(q, allow).reason.c_str());
        }
      }
    }
    if (fn_right > 0) ok = false;
    std::printf(
        "%s: perceived map %zu voxels (truth %zu); %ld configurations, map right at %ld "
        "(%.1f%%): octree agrees with the exact scene at %.2f%% of those (false negatives %ld, "
        "false positives %ld); over all: agrees %.2f%% (false negatives %ld, false positives "
        "%ld)\n",
        name.c_str(), map.occupied.size(), truth.size(), n, right, 100.0 * right / n,
        right ? 100.0 * agree_right / right : 0.0, fn_right, fp_right, 100.0 * agree / n, fn, fp);
  }
  return ok ? 0 : 1;
}
