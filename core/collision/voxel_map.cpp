#include "core/collision/voxel_map.h"

#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <unordered_set>

namespace backhoe {
namespace {

// OctoMap keys are voxel indices shifted by half the key range (tree_max_val).
constexpr int kKeyOffset = 32768;

void check_resolution(double resolution_m, const char* where) {
  if (!(resolution_m > 0.0) || !std::isfinite(resolution_m)) {
    throw std::invalid_argument(std::string(where) + ": resolution " +
                                std::to_string(resolution_m) + " m, expected a positive length");
  }
}

// Every voxel a triangle of `meshes` touches, boundaries included. core/scene's surface_voxels
// tests the exact voxel box and only the voxels of the triangle's bounding box, so a face lying
// on a voxel boundary plane (the truck's bed at z = 1.6 m on a 0.1 m grid) can fall between the
// two layers by one rounding error and give no voxel at all. A collision map must not lose
// surfaces: here the candidate range and the box grow by 1e-6 voxel.
std::vector<VoxelKey> touched_voxels(const std::vector<TriangleMesh>& meshes, double res) {
  std::vector<VoxelKey> keys;
  const double eps = 1e-6 * res;
  const Eigen::Vector3d half = Eigen::Vector3d::Constant(0.5 * res + eps);
  for (const TriangleMesh& mesh : meshes) {
    for (const Eigen::Vector3i& t : mesh.triangles) {
      const Eigen::Vector3d& a = mesh.vertices[t(0)];
      const Eigen::Vector3d& b = mesh.vertices[t(1)];
      const Eigen::Vector3d& c = mesh.vertices[t(2)];
      const VoxelKey lo = voxel_key(a.cwiseMin(b).cwiseMin(c).array() - eps, res);
      const VoxelKey hi = voxel_key(a.cwiseMax(b).cwiseMax(c).array() + eps, res);
      for (int x = lo.x(); x <= hi.x(); ++x) {
        for (int y = lo.y(); y <= hi.y(); ++y) {
          for (int z = lo.z(); z <= hi.z(); ++z) {
            const VoxelKey key(x, y, z);
            if (triangle_box_overlap(voxel_center(key, res), half, a, b, c)) keys.push_back(key);
          }
        }
      }
    }
  }
  sort_unique(&keys);
  return keys;
}

struct KeyHash {
  size_t operator()(const VoxelKey& k) const {
    return (static_cast<size_t>(static_cast<uint32_t>(k.x())) * 73856093u) ^
           (static_cast<size_t>(static_cast<uint32_t>(k.y())) * 19349663u) ^
           (static_cast<size_t>(static_cast<uint32_t>(k.z())) * 83492791u);
  }
  size_t operator()(const Eigen::Vector2i& k) const { return (*this)(VoxelKey(k.x(), k.y(), 0)); }
};
using KeySet = std::unordered_set<VoxelKey, KeyHash>;
using ColumnSet = std::unordered_set<Eigen::Vector2i, KeyHash>;

// The highest sample of every cell of `hf` that the rectangle [lo, hi] of xy overlaps: an upper
// bound of the cell's surface however it is interpolated (the mesh's two triangles, bilinear).
double highest_sample_over(const Heightfield& hf, const Eigen::Vector2d& lo,
                           const Eigen::Vector2d& hi) {
  const auto index = [&](double v, double origin, int n, bool up) {
    const double g = (v - origin) / hf.resolution_m;
    const double i = up ? std::ceil(g) : std::floor(g);
    return static_cast<int>(std::clamp(i, 0.0, static_cast<double>(n - 1)));
  };
  double highest = -std::numeric_limits<double>::infinity();
  for (int iy = index(lo.y(), hf.origin_xy.y(), hf.ny, false),
           y1 = index(hi.y(), hf.origin_xy.y(), hf.ny, true);
       iy <= y1; ++iy) {
    for (int ix = index(lo.x(), hf.origin_xy.x(), hf.nx, false),
             x1 = index(hi.x(), hf.origin_xy.x(), hf.nx, true);
         ix <= x1; ++ix) {
      highest = std::max(highest, hf.at(ix, iy));
    }
  }
  return highest;
}

std::unordered_map<VoxelKey, double, KeyHash> tolerance_index(const VoxelTolerances& tolerances) {
  std::unordered_map<VoxelKey, double, KeyHash> index;
  index.reserve(tolerances.size());
  for (const auto& [key, t] : tolerances) {
    if (!(t >= 0.0) || !std::isfinite(t)) {
      throw std::invalid_argument("perceived_soil_voxels: tolerance " + std::to_string(t) +
                                  " m at voxel (" + std::to_string(key.x()) + ", " +
                                  std::to_string(key.y()) + ", " + std::to_string(key.z()) +
                                  "), expected a length >= 0");
    }
    double& slot = index[key];
    slot = std::max(slot, t);
  }
  return index;
}

// The feet of the objects standing on the soil candidates (see perceived_soil_voxels), each with
// the columns around it in which no soil is labelled.
ColumnSet columns_under_objects(const std::vector<VoxelKey>& candidates, const KeySet& occupied,
                                const KeySet& unseen,
                                const std::unordered_map<VoxelKey, double, KeyHash>& tolerance,
                                double resolution_m) {
  const KeySet soil(candidates.begin(), candidates.end());
  ColumnSet columns;
  KeySet feet;
  for (const VoxelKey& c : candidates) {
    for (int dz = 1; dz <= 2; ++dz) {
      for (int dx = -1; dx <= 1; ++dx) {
        for (int dy = -1; dy <= 1; ++dy) {
          const VoxelKey n = c + VoxelKey(dx, dy, dz);
          if (feet.count(n) || soil.count(n) || unseen.count(n) || !occupied.count(n) ||
              !occupied.count(n + VoxelKey(0, 0, 1))) {
            continue;
          }
          feet.insert(n);
          const auto t = tolerance.find(n);
          const int m = 1 + static_cast<int>(
                                std::ceil((t == tolerance.end() ? 0.0 : t->second) / resolution_m));
          for (int i = -m; i <= m; ++i) {
            for (int j = -m; j <= m; ++j) columns.insert(Eigen::Vector2i(n.x() + i, n.y() + j));
          }
        }
      }
    }
  }
  return columns;
}

}  // namespace

void sort_unique(std::vector<VoxelKey>* keys) {
  std::sort(keys->begin(), keys->end(), voxel_key_less);
  keys->erase(std::unique(keys->begin(), keys->end()), keys->end());
}

VoxelMap oracle_voxel_map(const std::vector<TriangleMesh>& meshes, double resolution_m) {
  check_resolution(resolution_m, "oracle_voxel_map");
  std::vector<TriangleMesh> ground, others;
  for (const TriangleMesh& mesh : meshes) {
    (mesh.category == "terrain" ? ground : others).push_back(mesh);
  }
  VoxelMap map;
  map.resolution_m = resolution_m;
  const std::vector<VoxelKey> ground_keys = touched_voxels(ground, resolution_m);
  const std::vector<VoxelKey> other_keys = touched_voxels(others, resolution_m);
  std::set_difference(ground_keys.begin(), ground_keys.end(), other_keys.begin(), other_keys.end(),
                      std::back_inserter(map.terrain), voxel_key_less);
  std::set_union(ground_keys.begin(), ground_keys.end(), other_keys.begin(), other_keys.end(),
                 std::back_inserter(map.occupied), voxel_key_less);
  return map;
}

VoxelMap oracle_voxel_map(const Scene& scene, double resolution_m) {
  return oracle_voxel_map(scene_meshes(scene), resolution_m);
}

VoxelMap voxel_map_from_octree(const octomap::OcTree& tree, const std::vector<VoxelKey>& terrain) {
  VoxelMap map;
  map.resolution_m = tree.getResolution();
  check_resolution(map.resolution_m, "voxel_map_from_octree");
  const unsigned max_depth = tree.getTreeDepth();
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    if (!tree.isNodeOccupied(*it)) continue;
    // A pruned leaf at depth d covers 2^(max_depth - d) voxels per axis.
    const int span = 1 << (max_depth - it.getDepth());
    const octomap::OcTreeKey k = it.getIndexKey();
    for (int dx = 0; dx < span; ++dx) {
      for (int dy = 0; dy < span; ++dy) {
        for (int dz = 0; dz < span; ++dz) {
          map.occupied.emplace_back(static_cast<int>(k[0]) - kKeyOffset + dx,
                                    static_cast<int>(k[1]) - kKeyOffset + dy,
                                    static_cast<int>(k[2]) - kKeyOffset + dz);
        }
      }
    }
  }
  sort_unique(&map.occupied);
  std::vector<VoxelKey> labels = terrain;
  sort_unique(&labels);
  std::set_intersection(labels.begin(), labels.end(), map.occupied.begin(), map.occupied.end(),
                        std::back_inserter(map.terrain), voxel_key_less);
  return map;
}

std::vector<VoxelKey> terrain_voxels_near_surface(const std::vector<VoxelKey>& occupied,
                                                  double resolution_m, const Terrain& terrain,
                                                  double band_m,
                                                  const std::vector<Eigen::AlignedBox3d>& zones_W) {
  check_resolution(resolution_m, "terrain_voxels_near_surface");
  if (!(band_m >= 0.0) || !std::isfinite(band_m)) {
    throw std::invalid_argument("terrain_voxels_near_surface: band " + std::to_string(band_m) +
                                " m, expected a length >= 0");
  }
  const double half = 0.5 * resolution_m;
  std::vector<VoxelKey> out;
  for (const VoxelKey& key : occupied) {
    const Eigen::Vector3d c = voxel_center(key, resolution_m);
    if (!zones_W.empty() &&
        std::none_of(zones_W.begin(), zones_W.end(),
                     [&](const Eigen::AlignedBox3d& z) { return z.contains(c); })) {
      continue;
    }
    double highest = -std::numeric_limits<double>::infinity();
    for (int i = -1; i <= 1; ++i) {
      for (int j = -1; j <= 1; ++j) {
        highest = std::max(highest, terrain.height_at(c.x() + i * half, c.y() + j * half));
      }
    }
    if (c.z() - half <= highest + band_m) out.push_back(key);
  }
  return out;
}

std::vector<VoxelKey> perceived_soil_voxels(const std::vector<VoxelKey>& occupied,
                                            double resolution_m, const Heightfield& surface,
                                            const std::vector<Eigen::AlignedBox3d>& zones_W,
                                            const VoxelTolerances& tolerances,
                                            const std::vector<VoxelKey>& unseen) {
  check_resolution(resolution_m, "perceived_soil_voxels");
  if (surface.nx < 1 || surface.ny < 1 ||
      surface.heights.size() != static_cast<size_t>(surface.nx) * surface.ny) {
    throw std::invalid_argument("perceived_soil_voxels: empty or inconsistent surface (nx " +
                                std::to_string(surface.nx) + ", ny " + std::to_string(surface.ny) +
                                ")");
  }
  const auto tolerance = tolerance_index(tolerances);
  const double half = 0.5 * resolution_m;
  std::vector<VoxelKey> candidates;
  for (const VoxelKey& key : occupied) {
    const Eigen::Vector3d c = voxel_center(key, resolution_m);
    if (std::none_of(zones_W.begin(), zones_W.end(),
                     [&](const Eigen::AlignedBox3d& z) { return z.contains(c); })) {
      continue;
    }
    const auto it = tolerance.find(key);
    const double t = it == tolerance.end() ? 0.0 : it->second;
    const Eigen::Vector2d reach = Eigen::Vector2d::Constant(half + t);
    const double highest = highest_sample_over(surface, c.head<2>() - reach, c.head<2>() + reach);
    if (c.z() - half <= highest + t) candidates.push_back(key);
  }
  const ColumnSet objects =
      columns_under_objects(candidates, KeySet(occupied.begin(), occupied.end()),
                            KeySet(unseen.begin(), unseen.end()), tolerance, resolution_m);
  std::vector<VoxelKey> soil;
  for (const VoxelKey& k : candidates) {
    if (!objects.count(Eigen::Vector2i(k.x(), k.y()))) soil.push_back(k);
  }
  sort_unique(&soil);
  return soil;
}

void fill_octree(const std::vector<VoxelKey>& keys, octomap::OcTree* tree) {
  for (const VoxelKey& k : keys) {
    const octomap::OcTreeKey key(static_cast<octomap::key_type>(k.x() + kKeyOffset),
                                 static_cast<octomap::key_type>(k.y() + kKeyOffset),
                                 static_cast<octomap::key_type>(k.z() + kKeyOffset));
    tree->updateNode(key, tree->getClampingThresMaxLog(), /*lazy_eval=*/true);
  }
  tree->updateInnerOccupancy();
  tree->prune();
}

}  // namespace backhoe
