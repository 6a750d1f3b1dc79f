#include "core/perception/map_accuracy.h"

#include <algorithm>
#include <cmath>
#include <unordered_set>

#include "core/scene/scene_mesh.h"

namespace backhoe {

namespace {

struct KeyHash {
  size_t operator()(const VoxelKey& k) const {
    return (static_cast<size_t>(static_cast<uint32_t>(k.x())) * 73856093u) ^
           (static_cast<size_t>(static_cast<uint32_t>(k.y())) * 19349663u) ^
           (static_cast<size_t>(static_cast<uint32_t>(k.z())) * 83492791u);
  }
};
using KeySet = std::unordered_set<VoxelKey, KeyHash>;

double ratio(size_t a, size_t b) { return b == 0 ? 0.0 : static_cast<double>(a) / b; }

}  // namespace

double AccuracyStats::precision() const { return ratio(true_positive, map_occupied); }
double AccuracyStats::precision_within_one_voxel() const {
  return ratio(near_positive, map_occupied);
}
double AccuracyStats::recall() const { return ratio(true_positive, truth); }
double AccuracyStats::iou() const {
  return ratio(true_positive, map_occupied + truth - true_positive);
}

std::vector<VoxelKey> ground_truth_voxels(const Scene& scene, double resolution_m) {
  std::vector<TriangleMesh> meshes = scene_meshes(scene);
  for (TriangleMesh& mesh : meshes) {
    if (mesh.category != "terrain" || mesh.vertices.empty()) continue;
    double bottom = mesh.vertices.front().z();
    for (const Eigen::Vector3d& v : mesh.vertices) bottom = std::min(bottom, v.z());
    std::vector<Eigen::Vector3i> kept;
    for (const Eigen::Vector3i& t : mesh.triangles) {
      bool skirt = false;
      for (int k = 0; k < 3; ++k) skirt = skirt || mesh.vertices[t[k]].z() <= bottom + 1e-9;
      if (!skirt) kept.push_back(t);
    }
    mesh.triangles = std::move(kept);
  }
  return surface_voxels(meshes, resolution_m);
}

MapAccuracy evaluate_map(const PerceptionMap& map, const std::vector<VoxelKey>& truth,
                         const Eigen::Vector3d& near_center_W, double near_radius_m,
                         const Backhoe& robot, const Eigen::Isometry3d& X_WB,
                         const Eigen::Vector4d& q) {
  const double res = map.resolution_m();
  const KeySet truth_set(truth.begin(), truth.end());
  const std::vector<VoxelKey> occupied = map.occupied_keys();
  auto is_near = [&](const VoxelKey& k) {
    return (voxel_center(k, res) - near_center_W).norm() <= near_radius_m;
  };
  MapAccuracy acc;
  for (const VoxelKey& k : truth) {
    ++acc.all.truth;
    ++(is_near(k) ? acc.near : acc.far).truth;
    if (map.state_at(voxel_center(k, res)) != Occupancy::kUnknown) ++acc.observed.truth;
  }
  SelfFilter on_robot(robot, X_WB, 0.5 * std::sqrt(3.0) * res);
  on_robot.set_state(q);
  for (const VoxelKey& k : occupied) {
    AccuracyStats& region = is_near(k) ? acc.near : acc.far;
    ++acc.all.map_occupied;
    ++acc.observed.map_occupied;
    ++region.map_occupied;
    if (truth_set.count(k)) {
      ++acc.all.true_positive;
      ++acc.observed.true_positive;
      ++region.true_positive;
    }
    bool close = false;
    for (int dx = -1; dx <= 1 && !close; ++dx) {
      for (int dy = -1; dy <= 1 && !close; ++dy) {
        for (int dz = -1; dz <= 1 && !close; ++dz) {
          close = truth_set.count(k + VoxelKey(dx, dy, dz)) > 0;
        }
      }
    }
    if (close) {
      ++acc.all.near_positive;
      ++acc.observed.near_positive;
      ++region.near_positive;
    }
    if (on_robot.on_robot(voxel_center(k, res).cast<float>())) ++acc.robot_leak_voxels;
  }
  acc.bt_bytes = map.to_bt().size();
  return acc;
}

}  // namespace backhoe
