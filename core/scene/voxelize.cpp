#include "core/scene/voxelize.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace backhoe {
namespace {

// Projection interval of the triangle (v0, v1, v2) and the box radius on `axis`; the axis
// separates them when the intervals do not overlap.
bool separated(const Eigen::Vector3d& axis, const Eigen::Vector3d& v0, const Eigen::Vector3d& v1,
               const Eigen::Vector3d& v2, const Eigen::Vector3d& half) {
  const double p0 = axis.dot(v0), p1 = axis.dot(v1), p2 = axis.dot(v2);
  const double r =
      half.x() * std::abs(axis.x()) + half.y() * std::abs(axis.y()) + half.z() * std::abs(axis.z());
  return std::min({p0, p1, p2}) > r || std::max({p0, p1, p2}) < -r;
}

}  // namespace

VoxelKey voxel_key(const Eigen::Vector3d& p_W, double resolution_m) {
  return VoxelKey(static_cast<int>(std::floor(p_W.x() / resolution_m)),
                  static_cast<int>(std::floor(p_W.y() / resolution_m)),
                  static_cast<int>(std::floor(p_W.z() / resolution_m)));
}

Eigen::Vector3d voxel_center(const VoxelKey& key, double resolution_m) {
  return (key.cast<double>().array() + 0.5) * resolution_m;
}

bool voxel_key_less(const VoxelKey& a, const VoxelKey& b) {
  return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
}

bool triangle_box_overlap(const Eigen::Vector3d& c_box, const Eigen::Vector3d& half,
                          const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                          const Eigen::Vector3d& c) {
  // In the box frame: 3 box face normals, the triangle normal, and 9 edge cross products.
  const Eigen::Vector3d v0 = a - c_box, v1 = b - c_box, v2 = c - c_box;
  for (int k = 0; k < 3; ++k) {
    const double lo = std::min({v0(k), v1(k), v2(k)}), hi = std::max({v0(k), v1(k), v2(k)});
    if (lo > half(k) || hi < -half(k)) return false;
  }
  const Eigen::Vector3d e0 = v1 - v0, e1 = v2 - v1, e2 = v0 - v2;
  const Eigen::Vector3d normal = e0.cross(e1);
  if (normal.squaredNorm() > 0.0 && separated(normal, v0, v1, v2, half)) return false;
  for (const Eigen::Vector3d& edge : {e0, e1, e2}) {
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d axis = Eigen::Vector3d::Unit(k).cross(edge);
      if (axis.squaredNorm() > 0.0 && separated(axis, v0, v1, v2, half)) return false;
    }
  }
  return true;
}

std::vector<VoxelKey> surface_voxels(const std::vector<TriangleMesh>& meshes, double resolution_m) {
  if (!(resolution_m > 0.0) || !std::isfinite(resolution_m)) {
    throw std::invalid_argument("surface_voxels: resolution " + std::to_string(resolution_m) +
                                " m, expected a positive length");
  }
  std::vector<VoxelKey> keys;
  // Voxels are half-open, [k res, (k + 1) res), as OctoMap keys points: a face lying exactly
  // on a boundary (a truck floor at 1.6 m on a 0.1 m grid) belongs to the voxel above it. A
  // closed box shifted down by a hair gives that, and keeps rounding (1.6 / 0.1 is not exact)
  // from dropping the face from both voxels.
  const double eps = 1e-9 * resolution_m;
  const Eigen::Vector3d half = Eigen::Vector3d::Constant(0.5 * resolution_m);
  const Eigen::Vector3d shift = Eigen::Vector3d::Constant(eps);
  for (const TriangleMesh& mesh : meshes) {
    for (const Eigen::Vector3i& t : mesh.triangles) {
      const Eigen::Vector3d& a = mesh.vertices[t(0)];
      const Eigen::Vector3d& b = mesh.vertices[t(1)];
      const Eigen::Vector3d& c = mesh.vertices[t(2)];
      const VoxelKey lo = voxel_key(a.cwiseMin(b).cwiseMin(c).array() - eps, resolution_m);
      const VoxelKey hi = voxel_key(a.cwiseMax(b).cwiseMax(c).array() + eps, resolution_m);
      for (int x = lo.x(); x <= hi.x(); ++x) {
        for (int y = lo.y(); y <= hi.y(); ++y) {
          for (int z = lo.z(); z <= hi.z(); ++z) {
            const VoxelKey key(x, y, z);
            if (triangle_box_overlap(voxel_center(key, resolution_m) - shift, half, a, b, c)) {
              keys.push_back(key);
            }
          }
        }
      }
    }
  }
  const auto less = [](const VoxelKey& l, const VoxelKey& r) {
    return std::lexicographical_compare(l.data(), l.data() + 3, r.data(), r.data() + 3);
  };
  std::sort(keys.begin(), keys.end(), less);
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  return keys;
}

}  // namespace backhoe
