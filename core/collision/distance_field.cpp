#include "core/collision/distance_field.h"

#include <algorithm>
#include <limits>
#include <memory>
#include <sstream>
#include <stdexcept>

namespace backhoe {
namespace {

void check_positive(double v, const char* what) {
  if (!(v > 0.0) || !std::isfinite(v)) {
    std::ostringstream os;
    os << "DistanceField: " << what << " " << v << ", expected a positive finite value";
    throw std::invalid_argument(os.str());
  }
}

// Closest point of the voxel box `key` to p, and the distance.
double voxel_box_distance(const VoxelKey& key, double res, const Eigen::Vector3d& p,
                          Eigen::Vector3d* closest) {
  const Eigen::Vector3d lo = key.cast<double>() * res;
  *closest = p.cwiseMax(lo).cwiseMin(lo + Eigen::Vector3d::Constant(res));
  return (p - *closest).norm();
}

constexpr float kInf = std::numeric_limits<float>::infinity();

// Felzenszwalb and Huttenlocher's exact 1D squared distance transform (lower envelope of
// parabolas, "Distance transforms of sampled functions", Theory of Computing 8, 2012), carrying
// the nearest site's index along so the 3D pass yields the nearest occupied cell.
struct Lines {
  std::vector<double> f, z;
  std::vector<int> v;
  std::vector<int32_t> site;
  explicit Lines(int n) : f(n), z(n + 1), v(n), site(n) {}
  // The lower envelope of the parabolas f[q] + (x - q)^2 of the finite f (v, z); returns its
  // last index, -1 when no f is finite.
  int lower_envelope(int n) {
    int k = -1;
    for (int q = 0; q < n; ++q) {
      if (f[q] == kInf) continue;
      if (k < 0) {
        k = 0;
        v[0] = q;
        z[0] = -kInf;
        z[1] = kInf;
        continue;
      }
      // z[0] = -inf stops the loop at k = 0.
      const auto cross = [&](int p) {
        return ((f[q] + double(q) * q) - (f[p] + double(p) * p)) / (2.0 * (q - p));
      };
      double s = cross(v[k]);
      while (s <= z[k]) s = cross(v[--k]);
      ++k;
      v[k] = q;
      z[k] = s;
      z[k + 1] = kInf;
    }
    return k;
  }
  void run(std::vector<float>* d2, std::vector<int32_t>* nearest, size_t first, size_t stride,
           int n) {
    for (int q = 0; q < n; ++q) {
      const size_t i = first + q * stride;
      f[q] = (*d2)[i];
      site[q] = (*nearest)[i];
    }
    if (lower_envelope(n) < 0) return;  // no site on this line: everything stays infinite
    int j = 0;
    for (int q = 0; q < n; ++q) {
      while (z[j + 1] < q) ++j;
      const int p = v[j];
      const size_t i = first + q * stride;
      (*d2)[i] = static_cast<float>(double(q - p) * (q - p) + f[p]);
      (*nearest)[i] = site[p];
    }
  }
  // The same lower envelope, for the distance to the voxel boxes: per axis the cost of an
  // offset of d cells is max(0, |d| - 1/2)^2, which for integer d is min(f(q) (d = 0), the
  // envelope at q - 1/2, the envelope at q + 1/2). Exact, as the centre transform is.
  void run_box(std::vector<float>* d2, size_t first, size_t stride, int n) {
    for (int q = 0; q < n; ++q) f[q] = (*d2)[first + q * stride];
    if (lower_envelope(n) < 0) return;
    int j = 0;
    const auto envelope = [&](double x) {
      while (z[j + 1] < x) ++j;
      const double d = x - v[j];
      return d * d + f[v[j]];
    };
    for (int q = 0; q < n; ++q) {
      const double below = envelope(q - 0.5), above = envelope(q + 0.5);
      (*d2)[first + q * stride] = static_cast<float>(std::min({double(f[q]), below, above}));
    }
  }
};

}  // namespace

DistanceField::DistanceField(const std::vector<VoxelKey>& occupied, double resolution_m,
                             const DistanceFieldOptions& options)
    : res_(resolution_m), max_distance_m_(options.max_distance_m) {
  check_positive(resolution_m, "resolution");
  check_positive(options.max_distance_m, "maximum distance");
  check_positive(options.margin_m, "margin");
  res_f_ = static_cast<float>(res_);
  inv_res_ = static_cast<float>(1.0 / res_);
  if (occupied.empty()) return;
  Eigen::Vector3i lo = occupied.front(), hi = occupied.front();
  for (const VoxelKey& k : occupied) {
    lo = lo.cwiseMin(k);
    hi = hi.cwiseMax(k);
  }
  for (int a = 0; a < 3; ++a) {
    box_lo_[a] = static_cast<float>(lo(a) * res_);
    box_hi_[a] = static_cast<float>((hi(a) + 1) * res_);
  }
  const int margin = static_cast<int>(std::ceil(options.margin_m / res_));
  origin_key_ = lo.array() - margin;
  const Eigen::Vector3i n = (hi - lo).array() + 1 + 2 * margin;
  const double cells = static_cast<double>(n.x()) * n.y() * n.z();
  if (cells > static_cast<double>(options.max_cells)) {
    std::ostringstream os;
    os << "DistanceField: a grid of " << n.transpose() << " cells at " << res_
       << " m exceeds the limit of " << options.max_cells << " cells";
    throw std::invalid_argument(os.str());
  }
  nx_ = n.x();
  ny_ = n.y();
  nz_ = n.z();
  for (int a = 0; a < 3; ++a) origin_[a] = static_cast<float>(origin_key_(a) * res_);

  const size_t total = static_cast<size_t>(nx_) * ny_ * nz_;
  const int n_max = std::max({nx_, ny_, nz_});
  Lines lines(n_max);
  const size_t sx = 1, sy = static_cast<size_t>(nx_), sz = static_cast<size_t>(nx_) * ny_;
  // Exact squared distances [cells^2] and nearest occupied cell, one axis at a time: only for
  // nearest() (the stored values come from the box transform below).
  std::vector<float> d2;
  std::vector<int32_t> nearest;
  if (options.store_nearest) {
    d2.assign(total, kInf);
    nearest.assign(total, -1);
    for (const VoxelKey& k : occupied) {
      const size_t i =
          index(k.x() - origin_key_.x(), k.y() - origin_key_.y(), k.z() - origin_key_.z());
      d2[i] = 0.0f;
      nearest[i] = static_cast<int32_t>(i);
    }
    for (int iz = 0; iz < nz_; ++iz) {
      for (int iy = 0; iy < ny_; ++iy) lines.run(&d2, &nearest, index(0, iy, iz), sx, nx_);
    }
    for (int iz = 0; iz < nz_; ++iz) {
      for (int ix = 0; ix < nx_; ++ix) lines.run(&d2, &nearest, index(ix, 0, iz), sy, ny_);
    }
    for (int iy = 0; iy < ny_; ++iy) {
      for (int ix = 0; ix < nx_; ++ix) lines.run(&d2, &nearest, index(ix, iy, 0), sz, nz_);
    }
  }
  // Squared distances [cells^2] from every cell centre to the nearest occupied voxel's box.
  std::vector<float> box2(total, kInf);
  for (const VoxelKey& k : occupied) {
    box2[index(k.x() - origin_key_.x(), k.y() - origin_key_.y(), k.z() - origin_key_.z())] = 0.0f;
  }
  for (int iz = 0; iz < nz_; ++iz) {
    for (int iy = 0; iy < ny_; ++iy) lines.run_box(&box2, index(0, iy, iz), sx, nx_);
  }
  for (int iz = 0; iz < nz_; ++iz) {
    for (int ix = 0; ix < nx_; ++ix) lines.run_box(&box2, index(ix, 0, iz), sy, ny_);
  }
  for (int iy = 0; iy < ny_; ++iy) {
    for (int ix = 0; ix < nx_; ++ix) lines.run_box(&box2, index(ix, iy, 0), sz, nz_);
  }
  cnx_ = ((nx_ - 1) >> kCoarseShift) + 1;
  cny_ = ((ny_ - 1) >> kCoarseShift) + 1;
  cnz_ = ((nz_ - 1) >> kCoarseShift) + 1;
  const size_t bricks = static_cast<size_t>(cnx_) * cny_ * cnz_;
  // Brick cells beyond the grid are never read; zero is the conservative value anyway.
  values_mm_.assign(bricks << (3 * kCoarseShift), 0);
  coarse_mm_.assign(bricks, UINT16_MAX);
  const double pad = 0.5 * std::sqrt(3.0) * res_;
  const double cap_m = std::min(options.max_distance_m, 65.0);
  for (int iz = 0; iz < nz_; ++iz) {
    for (int iy = 0; iy < ny_; ++iy) {
      for (int ix = 0; ix < nx_; ++ix) {
        const size_t i = index(ix, iy, iz);
        const double box_m = std::min(cap_m, std::sqrt(static_cast<double>(box2[i])) * res_);
        // Rounded down: never above the truth (box2 holds sums of quarter cells^2, exact).
        const auto v = static_cast<uint16_t>(std::floor(1000.0 * box_m));
        values_mm_[brick_index(ix, iy, iz)] = v;
        uint16_t& c = coarse_mm_[coarse_index(ix, iy, iz)];
        c = std::min(c, v);
        // Beyond the cap nearest() answers "far".
        if (options.store_nearest &&
            std::min(cap_m, std::sqrt(static_cast<double>(d2[i])) * res_) >= cap_m) {
          nearest[i] = -1;
        }
      }
    }
  }
  if (options.store_nearest) nearest_ = std::move(nearest);
  const int pad_mm = static_cast<int>(std::ceil(1000.0 * pad));
  for (uint16_t& c : coarse_mm_) c = static_cast<uint16_t>(std::max(0, c - pad_mm));
}

bool DistanceField::sphere_free_fine(float x, float y, float z, float r) const {
  if (values_mm_.empty()) return true;
  const float f[3] = {(x - origin_[0]) * inv_res_ - 0.5f, (y - origin_[1]) * inv_res_ - 0.5f,
                      (z - origin_[2]) * inv_res_ - 0.5f};
  const int n[3] = {nx_, ny_, nz_};
  int lo[3];
  for (int a = 0; a < 3; ++a) {
    if (!(f[a] > -1.0f && f[a] < n[a])) return sphere_free(x, y, z, r);  // outside or at the rim
    lo[a] = static_cast<int>(std::floor(f[a]));
  }
  for (int corner = 0; corner < 8; ++corner) {
    const int i[3] = {lo[0] + (corner & 1), lo[1] + ((corner >> 1) & 1), lo[2] + (corner >> 2)};
    if (i[0] < 0 || i[1] < 0 || i[2] < 0 || i[0] >= nx_ || i[1] >= ny_ || i[2] >= nz_) continue;
    const float slack = 0.001f * values_mm_[brick_index(i[0], i[1], i[2])] - r;
    if (slack <= 0.0f) continue;
    const float dx = (f[0] - i[0]) * res_f_, dy = (f[1] - i[1]) * res_f_,
                dz = (f[2] - i[2]) * res_f_;
    if (slack * slack > dx * dx + dy * dy + dz * dz) return true;
  }
  return false;
}

PointProximity DistanceField::nearest(const Eigen::Vector3d& p_W, VoxelKey* key_out) const {
  PointProximity out;
  out.distance_m = std::numeric_limits<double>::infinity();
  out.far = true;
  if (values_mm_.empty()) return out;
  if (!nearest_.empty()) {
    const Eigen::Vector3d f = (p_W - Eigen::Vector3d(origin_[0], origin_[1], origin_[2])) / res_;
    const Eigen::Vector3i ic = f.array().floor().cast<int>();
    if ((ic.array() >= 0).all() && ic.x() < nx_ && ic.y() < ny_ && ic.z() < nz_) {
      const int32_t o = nearest_[index(ic.x(), ic.y(), ic.z())];
      if (o >= 0) {
        const int ox = o % nx_, oy = (o / nx_) % ny_, oz = o / (nx_ * ny_);
        const VoxelKey key = origin_key_ + Eigen::Vector3i(ox, oy, oz);
        Eigen::Vector3d closest;
        out.distance_m = voxel_box_distance(key, res_, p_W, &closest);
        out.far = false;
        if (key_out) *key_out = key;
        out.nearest_W = closest;
        const Eigen::Vector3d away = p_W - closest;
        out.gradient_W =
            away.norm() > 1e-9 ? Eigen::Vector3d(away.normalized()) : Eigen::Vector3d::Zero();
        return out;
      }
    }
  }
  // Beyond the cap, outside the grid or without stored nearest voxels: a lower bound only.
  out.distance_m = std::max(
      0.0, static_cast<double>(lower_bound(static_cast<float>(p_W.x()), static_cast<float>(p_W.y()),
                                           static_cast<float>(p_W.z()))));
  return out;
}

}  // namespace backhoe
