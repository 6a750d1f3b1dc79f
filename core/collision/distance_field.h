#pragma once
/// @file
/// A dense Euclidean distance field of an occupancy map, for the fast checker and for potential
/// fields. The distance transform is the exact separable one of Felzenszwalb and Huttenlocher
/// (2012), with the nearest occupied cell carried along. OctoMap's dynamicEDT3D was the first
/// choice and was measured: 6.7 s and ~300 MB for the 12.6 M-cell cluttered_site grid (it keeps
/// 24 bytes per cell and propagates a brushfire), and its brushfire is not guaranteed exact
/// while this checker needs a true lower bound; the separable transform is exact and ~20x faster.
///
/// Grid: the occupied voxels' bounding box grown by `margin_m`, cells aligned with the map's
/// voxels. Per cell it stores F, the exact distance between the cell centre and the nearest
/// occupied voxel's box, in millimetres (rounded down), capped at `max_distance_m`: a second
/// separable transform whose per-axis cost is max(0, |d| - 1/2)^2 for an offset of d cells (the
/// lower envelope evaluated half a cell either side). Whatever is in an occupied voxel is inside
/// its box, so for a point p in a cell of centre c (the distance is 1-Lipschitz)
///     distance(p, occupied content) >= F - |p - c|            (lower_bound())
/// (A field of centre distances less sqrt(3)/2 res, the first version, was up to 0.37 res
/// lower: 0.5 res towards a face, sqrt(3)/2 res only towards a corner.)
/// Outside the grid the distance to the occupied voxels' bounding box is a lower bound too.
/// sphere_free() first asks a coarse grid (4 x 4 x 4 cells per coarse cell, the minimum of the
/// fine bound over each): 64 times smaller, it stays in cache, and it settles most spheres in
/// the open, where a fine lookup would be a cache miss.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "core/collision/collision_world.h"
#include "core/scene/voxelize.h"

namespace backhoe {

struct DistanceFieldOptions {
  double max_distance_m = 3.0;   ///< distances saturate here (lower bounds stay valid)
  double margin_m = 1.0;         ///< grid extent beyond the occupied voxels
  bool store_nearest = true;     ///< keep the nearest occupied voxel per cell (nearest())
  size_t max_cells = 200000000;  ///< refuse larger grids (std::invalid_argument)
};

class DistanceField {
 public:
  /// Throws std::invalid_argument for a resolution, margin or maximum distance that is not
  /// positive and finite, or a grid over `max_cells`. No occupied voxel gives an empty field
  /// (every point is free; nearest() reports an infinite distance).
  DistanceField(const std::vector<VoxelKey>& occupied, double resolution_m,
                const DistanceFieldOptions& options = {});

  bool empty() const { return values_mm_.empty(); }
  double resolution_m() const { return res_; }
  Eigen::Vector3i size() const { return Eigen::Vector3i(nx_, ny_, nz_); }
  double max_distance_m() const { return max_distance_m_; }

  /// Lower bound [m] of the distance from p_W to anything inside an occupied voxel (may be
  /// negative: then p may be inside). +infinity for an empty field.
  float lower_bound(float x, float y, float z) const {
    if (values_mm_.empty()) return INFINITY;
    const float fx = (x - origin_[0]) * inv_res_, fy = (y - origin_[1]) * inv_res_,
                fz = (z - origin_[2]) * inv_res_;
    if (!(fx >= 0.0f && fy >= 0.0f && fz >= 0.0f && fx < nx_ && fy < ny_ && fz < nz_)) {
      return outside_bound(x, y, z);
    }
    const int ix = static_cast<int>(fx), iy = static_cast<int>(fy), iz = static_cast<int>(fz);
    const float dx = (fx - ix - 0.5f) * res_f_, dy = (fy - iy - 0.5f) * res_f_,
                dz = (fz - iz - 0.5f) * res_f_;
    return 0.001f * values_mm_[brick_index(ix, iy, iz)] - std::sqrt(dx * dx + dy * dy + dz * dz);
  }
  /// True when the sphere (centre p_W, radius r) certainly touches nothing occupied.
  bool sphere_free(float x, float y, float z, float r) const {
    if (values_mm_.empty()) return true;
    const float fx = (x - origin_[0]) * inv_res_, fy = (y - origin_[1]) * inv_res_,
                fz = (z - origin_[2]) * inv_res_;
    if (!(fx >= 0.0f && fy >= 0.0f && fz >= 0.0f && fx < nx_ && fy < ny_ && fz < nz_)) {
      return outside_bound(x, y, z) > r;
    }
    const int ix = static_cast<int>(fx), iy = static_cast<int>(fy), iz = static_cast<int>(fz);
    // The coarse grid first: small enough to stay in cache, it settles most spheres in the
    // open without touching the fine grid.
    if (0.001f * coarse_mm_[coarse_index(ix, iy, iz)] > r) return true;
    const float slack = 0.001f * values_mm_[brick_index(ix, iy, iz)] - r;
    if (slack <= 0.0f) return false;
    const float dx = (fx - ix - 0.5f) * res_f_, dy = (fy - iy - 0.5f) * res_f_,
                dz = (fz - iz - 0.5f) * res_f_;
    return slack * slack > dx * dx + dy * dy + dz * dz;
  }

  /// A second chance for a sphere sphere_free() rejects: each of the 8 cell centres around the
  /// centre (its dual cell) gives its own bound F(c_i) - |p - c_i|, and any one above r frees
  /// the sphere. A centre on the far side of p from the surface loses little of the distance,
  /// where the one cell holding p can lose up to 2 |p - c| (sqrt(3) res). 8 lookups: for the
  /// leaves near a surface only.
  bool sphere_free_fine(float x, float y, float z, float r) const;

  /// sphere_free() with a third answer: 0 when the sphere is certainly free, 1 when it is not
  /// certainly free, 2 when moreover the cell holding the centre stores F <= near_mm, i.e. an
  /// occupied voxel's box lies within near_mm + 1 mm of the cell's centre.
  int sphere_state(float x, float y, float z, float r, uint16_t near_mm) const {
    if (values_mm_.empty()) return 0;
    const float fx = (x - origin_[0]) * inv_res_, fy = (y - origin_[1]) * inv_res_,
                fz = (z - origin_[2]) * inv_res_;
    if (!(fx >= 0.0f && fy >= 0.0f && fz >= 0.0f && fx < nx_ && fy < ny_ && fz < nz_)) {
      return outside_bound(x, y, z) > r ? 0 : 1;
    }
    const int ix = static_cast<int>(fx), iy = static_cast<int>(fy), iz = static_cast<int>(fz);
    if (0.001f * coarse_mm_[coarse_index(ix, iy, iz)] > r) return 0;
    const uint16_t value = values_mm_[brick_index(ix, iy, iz)];
    const float slack = 0.001f * value - r;
    if (slack <= 0.0f) return value <= near_mm ? 2 : 1;
    const float dx = (fx - ix - 0.5f) * res_f_, dy = (fy - iy - 0.5f) * res_f_,
                dz = (fz - iz - 0.5f) * res_f_;
    if (slack * slack > dx * dx + dy * dy + dz * dz) return 0;
    return value <= near_mm ? 2 : 1;
  }

  /// Nearest occupied voxel (its closest point to p_W, the distance to it, the unit gradient of
  /// the distance). Exact for the voxel boxes up to the transform's choice among voxel centres.
  /// O(1) everywhere: beyond max_distance_m, outside the grid or with store_nearest off the
  /// answer is far = true with distance_m = max(0, lower_bound()), never a search. An empty
  /// field gives far and an infinite distance. `object` is left empty. `key`, when given,
  /// receives the nearest voxel's key (unchanged when far).
  PointProximity nearest(const Eigen::Vector3d& p_W, VoxelKey* key = nullptr) const;

 private:
  size_t index(int ix, int iy, int iz) const {
    return (static_cast<size_t>(iz) * ny_ + iy) * nx_ + ix;
  }
  /// values_mm_ is stored in bricks of 4 x 4 x 4 cells (128 bytes, one coarse cell each), so
  /// the lookups of a sphere tree's descent, close in space, share cache lines.
  size_t brick_index(int ix, int iy, int iz) const {
    constexpr int m = (1 << kCoarseShift) - 1;
    return (coarse_index(ix, iy, iz) << (3 * kCoarseShift)) +
           static_cast<size_t>((((iz & m) << kCoarseShift) + (iy & m)) << kCoarseShift) + (ix & m);
  }
  size_t coarse_index(int ix, int iy, int iz) const {
    return (static_cast<size_t>(iz >> kCoarseShift) * cny_ + (iy >> kCoarseShift)) * cnx_ +
           (ix >> kCoarseShift);
  }
  /// Distance from p to the occupied voxels' bounding box (inline: spheres above the grid
  /// ask it often).
  float outside_bound(float x, float y, float z) const {
    const float p[3] = {x, y, z};
    float sq = 0.0f;
    for (int a = 0; a < 3; ++a) {
      const float d = std::max(std::max(box_lo_[a] - p[a], 0.0f), p[a] - box_hi_[a]);
      sq += d * d;
    }
    return std::sqrt(sq);
  }

  static constexpr int kCoarseShift = 2;  ///< coarse cells are 4 x 4 x 4 fine cells

  double res_ = 0.1;
  float res_f_ = 0.1f, inv_res_ = 10.0f;
  double max_distance_m_ = 3.0;
  float origin_[3] = {0, 0, 0};  ///< lower corner of cell (0, 0, 0) [m]
  Eigen::Vector3i origin_key_ = Eigen::Vector3i::Zero();
  int nx_ = 0, ny_ = 0, nz_ = 0;
  float box_lo_[3] = {0, 0, 0}, box_hi_[3] = {0, 0, 0};  ///< occupied voxels' bounds [m]
  std::vector<uint16_t> values_mm_;                      ///< F per cell, bricked (brick_index())
  /// Per coarse cell C: max(0, min over its fine cells of F - sqrt(3)/2 res) [mm], a lower bound
  /// of the distance to occupied content from any point of C (F is at most |p - c| above it).
  std::vector<uint16_t> coarse_mm_;
  int cnx_ = 0, cny_ = 0, cnz_ = 0;
  std::vector<int32_t> nearest_;  ///< linear index of the nearest occupied cell, -1 if none
};

}  // namespace backhoe
