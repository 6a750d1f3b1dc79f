#include "core/perception/pipeline.h"

#include <octomap/OcTree.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "core/io/atomic_write.h"
#include "core/perception/voxel_downsample.h"

namespace backhoe {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

void check_resolution(double r, const char* what) {
  if (!std::isfinite(r) || r <= 0.0) {
    throw std::invalid_argument(std::string(what) + " = " + fmt(r) +
                                ", expected a positive, finite size [m]");
  }
}

octomap::Pointcloud to_octomap(const SensorCloud& cloud) {
  octomap::Pointcloud pc;
  pc.reserve(cloud.points_W.size());
  for (const Eigen::Vector3f& p : cloud.points_W) {
    if (p.allFinite()) pc.push_back(p.x(), p.y(), p.z());
  }
  return pc;
}

bool valid_origin(const SensorCloud& cloud) { return cloud.origin_W.allFinite(); }

// OctoMap's OcTree plus one batch operation. OcTree::updateNode descends from the root for every
// key (16 levels, a cache miss at most of them); a frame updates ~10^5 voxels, and those
// descents were most of the insertion time. update_leaves applies the same updates walking the
// tree once: it keeps the path of the previous key and each key descends only from the deepest
// node the two share (consecutive voxels along a ray share all but the last levels or so).
class BatchOcTree : public octomap::OcTree {
 public:
  explicit BatchOcTree(double resolution_m) : octomap::OcTree(resolution_m) {}

  /// For every key in order, exactly what updateNode(key, log_odds, lazy_eval = true) does:
  /// OctoMap's early abort when the leaf (or the pruned node holding it) is already clamped in
  /// the update's direction, expansion of pruned nodes, creation of missing nodes, then the
  /// clamped log-odds update of the leaf. Inner nodes are left for updateInnerOccupancy.
  /// With `target_depth` below tree_depth the keys address the nodes of that depth (the lower
  /// key bits are ignored), each updated as a childless node, as a pruned node would be.
  void update_leaves(const std::vector<octomap::OcTreeKey>& keys, float log_odds,
                     unsigned target_depth) {
    if (keys.empty()) return;
    const unsigned depth = tree_depth;
    bool root_created = false;
    if (!root) {
      root = new octomap::OcTreeNode();
      ++tree_size;
      root_created = true;
    }
    auto no_change = [&](const octomap::OcTreeNode* n) {
      return (log_odds >= 0 && n->getLogOdds() >= clamping_thres_max) ||
             (log_odds <= 0 && n->getLogOdds() <= clamping_thres_min);
    };
    std::array<octomap::OcTreeNode*, 17> path{};
    path[0] = root;
    unsigned valid = 0;  // path[0..valid] lie on the previous key's path
    for (size_t i = 0; i < keys.size(); ++i) {
      const octomap::OcTreeKey& k = keys[i];
      unsigned d = 0;
      if (i > 0) {
        const octomap::OcTreeKey& p = keys[i - 1];
        const unsigned diff = static_cast<unsigned>((k[0] ^ p[0]) | (k[1] ^ p[1]) | (k[2] ^ p[2]));
        // The child index at depth d is bit (depth - 1 - d) of each coordinate: the paths agree
        // down to the depth above the highest differing bit.
        const unsigned shared =
            diff == 0 ? depth : depth - 1 - static_cast<unsigned>(31 - __builtin_clz(diff));
        d = std::min({shared, valid, target_depth});
      }
      octomap::OcTreeNode* node = path[d];
      bool just_created = i == 0 && root_created;
      bool aborted = false;
      for (; d < target_depth; ++d) {
        const unsigned pos = octomap::computeChildIdx(k, static_cast<int>(depth - 1 - d));
        if (!nodeChildExists(node, pos)) {
          if (!nodeHasChildren(node) && !just_created) {
            // A pruned node holds this voxel: OctoMap's early abort, or expand it.
            if (no_change(node)) {
              aborted = true;
              break;
            }
            expandNode(node);
            just_created = false;
          } else {
            createNodeChild(node, pos);
            just_created = true;
          }
        } else {
          just_created = false;
        }
        node = getNodeChild(node, pos);
        path[d + 1] = node;
      }
      valid = d;
      if (aborted || no_change(node)) continue;
      if (d < depth && nodeHasChildren(node)) {
        // Finer detail below a coarse target: never overwritten (insert_leaves checks first).
        continue;
      }
      updateNodeLogOdds(node, log_odds);
    }
  }
};

pcl::PointCloud<pcl::PointXYZ> to_pcl(const FusedCloud& cloud) {
  pcl::PointCloud<pcl::PointXYZ> out;
  for (const SensorCloud& c : cloud) {
    for (const Eigen::Vector3f& p : c.points_W) {
      if (p.allFinite()) out.push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    }
  }
  return out;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// PerceptionMap

PerceptionMap::PerceptionMap(const MapSettings& s) {
  check_resolution(s.resolution_m, "map resolution");
  for (double p : {s.prob_hit, s.prob_miss, s.clamp_min, s.clamp_max}) {
    if (!(p > 0.0 && p < 1.0)) {
      throw std::invalid_argument("map probability " + fmt(p) + ", expected a value in (0, 1)");
    }
  }
  tree_ = std::make_unique<BatchOcTree>(s.resolution_m);
  batch_update_ = s.batch_update;
  tree_->setProbHit(s.prob_hit);
  tree_->setProbMiss(s.prob_miss);
  tree_->setClampingThresMin(s.clamp_min);
  tree_->setClampingThresMax(s.clamp_max);
  if (!std::isfinite(s.free_space_range_m)) {
    throw std::invalid_argument("free space range " + fmt(s.free_space_range_m) +
                                ", expected a finite range or -1");
  }
  free_space_range_m_ = s.free_space_range_m;
  if (!std::isfinite(s.free_ray_leaf_m) || s.free_ray_leaf_m < 0.0) {
    throw std::invalid_argument("free ray leaf " + fmt(s.free_ray_leaf_m) +
                                ", expected a finite size >= 0 [m]");
  }
  free_ray_leaf_m_ = s.free_ray_leaf_m;
  if (!std::isfinite(s.coarse_free_beyond_m)) {
    throw std::invalid_argument("coarse free space range " + fmt(s.coarse_free_beyond_m) +
                                ", expected a finite range or -1");
  }
  if (s.coarse_free_beyond_m >= 0.0 && !s.batch_update) {
    throw std::invalid_argument("coarse free space carving needs batch_update");
  }
  coarse_free_beyond_m_ = s.coarse_free_beyond_m;
}

PerceptionMap::~PerceptionMap() = default;
PerceptionMap::PerceptionMap(PerceptionMap&&) noexcept = default;
PerceptionMap& PerceptionMap::operator=(PerceptionMap&&) noexcept = default;

InsertStats PerceptionMap::insert(const SensorCloud& cloud) {
  const InsertStats stats = insert_leaves(cloud);
  tree_->updateInnerOccupancy();
  return stats;
}

InsertStats PerceptionMap::insert(const FusedCloud& clouds) {
  InsertStats stats;
  for (const SensorCloud& c : clouds) stats += insert_leaves(c);
  tree_->updateInnerOccupancy();
  return stats;
}

namespace {

// A set of 64-bit values by open addressing (linear probing, splitmix64's finaliser as the
// hash), sized for `expected` inserts and grown at half load. One frame inserts ~10^4 keys:
// std::unordered_set's node per key (OctoMap's KeySet) was a malloc per insert.
class FlatSet {
 public:
  explicit FlatSet(size_t expected) {
    size_t cap = 16;
    while (cap < 2 * expected) cap *= 2;
    slots_.assign(cap, kEmpty);
  }
  /// True when `v` was not in the set yet.
  bool insert(uint64_t v) {
    if (v == kEmpty) {
      const bool fresh = !has_empty_;
      has_empty_ = true;
      return fresh;
    }
    if (2 * (size_ + 1) > slots_.size()) grow();
    return place(v);
  }
  bool contains(uint64_t v) const {
    if (v == kEmpty) return has_empty_;
    const size_t mask = slots_.size() - 1;
    for (size_t i = hash(v) & mask;; i = (i + 1) & mask) {
      if (slots_[i] == v) return true;
      if (slots_[i] == kEmpty) return false;
    }
  }

 private:
  static constexpr uint64_t kEmpty = ~uint64_t{0};
  static size_t hash(uint64_t x) {
    x ^= x >> 30;
    x *= 0xbf58476d1ce4e5b9ull;
    x ^= x >> 27;
    x *= 0x94d049bb133111ebull;
    x ^= x >> 31;
    return static_cast<size_t>(x);
  }
  bool place(uint64_t v) {
    const size_t mask = slots_.size() - 1;
    for (size_t i = hash(v) & mask;; i = (i + 1) & mask) {
      if (slots_[i] == v) return false;
      if (slots_[i] == kEmpty) {
        slots_[i] = v;
        ++size_;
        return true;
      }
    }
  }
  void grow() {
    std::vector<uint64_t> old(slots_.size() * 2, kEmpty);
    old.swap(slots_);
    size_ = 0;
    for (uint64_t v : old) {
      if (v != kEmpty) place(v);
    }
  }
  std::vector<uint64_t> slots_;
  size_t size_ = 0;
  bool has_empty_ = false;
};

uint64_t packed(const octomap::OcTreeKey& k) {
  return static_cast<uint64_t>(k[0]) | static_cast<uint64_t>(k[1]) << 16 |
         static_cast<uint64_t>(k[2]) << 32;
}

// The end voxels of a scan (occupied, once each, in the cloud's order) and the end of each
// free-space ray, with the key box of the ray ends and the origin.
struct ScanEnds {
  FlatSet occupied_set{0};
  std::vector<octomap::OcTreeKey> occupied_cells;
  std::vector<octomap::point3d> ray_ends;
  octomap::OcTreeKey lo, hi;
};

// How the rays of a scan are cut: at the sensor's range, at the free-space range, and thinned
// to one ray per free_ray_leaf cell (inv_leaf = 1 / leaf, 0 for every ray).
struct RayLimits {
  double max_range_m, free_range_m, inv_leaf;
};

// First pass over the cloud's points and free-space ends.
ScanEnds collect_scan_ends(const octomap::OcTree& tree, const SensorCloud& cloud,
                           const octomap::point3d& origin, const octomap::OcTreeKey& origin_key,
                           const RayLimits& limits, InsertStats* stats) {
  // The free-ray cells, packed: 21 bits per axis (cells of >= 1 cm within +-10 km).
  FlatSet ray_cells(cloud.points_W.size() / 4);
  ScanEnds ends;
  ends.occupied_set = FlatSet(cloud.points_W.size());
  ends.ray_ends.reserve(cloud.points_W.size());
  ends.occupied_cells.reserve(cloud.points_W.size());
  ends.lo = ends.hi = origin_key;
  auto grow = [&](const octomap::OcTreeKey& k) {
    for (int i = 0; i < 3; ++i) {
      ends.lo[i] = std::min(ends.lo[i], k[i]);
      ends.hi[i] = std::max(ends.hi[i], k[i]);
    }
  };
  const size_t n_points = cloud.points_W.size();
  for (size_t i = 0; i < n_points + cloud.free_ends_W.size(); ++i) {
    const bool free_only = i >= n_points;
    const Eigen::Vector3f& p_W = free_only ? cloud.free_ends_W[i - n_points] : cloud.points_W[i];
    if (!p_W.allFinite()) continue;
    ++stats->points;
    const octomap::point3d p(p_W.x(), p_W.y(), p_W.z());
    const octomap::point3d d = p - origin;
    const double len = d.norm();
    octomap::point3d ray_end = p;
    if (limits.max_range_m > 0.0 && len > limits.max_range_m) {
      ray_end = origin + d * static_cast<float>(limits.max_range_m / len);
    } else if (!free_only) {
      octomap::OcTreeKey key;
      if (tree.coordToKeyChecked(p, key)) {
        if (!ends.occupied_set.insert(packed(key))) continue;
        ends.occupied_cells.push_back(key);
      }
    }
    if (limits.free_range_m >= 0.0 && (ray_end - origin).norm() > limits.free_range_m) {
      ray_end = origin + d * static_cast<float>(limits.free_range_m / len);
    }
    if (limits.inv_leaf > 0.0) {
      uint64_t cell = 0;
      for (int a = 0; a < 3; ++a) {
        const auto c = static_cast<int64_t>(std::floor(ray_end(a) * limits.inv_leaf));
        cell |= (static_cast<uint64_t>(c) & 0x1FFFFFu) << (21 * a);
      }
      if (!ray_cells.insert(cell)) continue;
    }
    octomap::OcTreeKey end_key;
    if (!tree.coordToKeyChecked(ray_end, end_key)) continue;
    grow(end_key);
    ends.ray_ends.push_back(ray_end);
  }
  return ends;
}

// A dense box of cells over octree keys, each key shifted right by `shift` (0: voxels, 1: the
// 2 x 2 x 2 cells of octree depth 15): index() is the cell's position in a row-major array.
class KeyBox {
 public:
  KeyBox(const int lo[3], const int n[3], int shift) : shift_(shift) {
    for (int i = 0; i < 3; ++i) {
      lo_[i] = lo[i];
      n_[i] = n[i];
    }
  }
  size_t size() const {
    return static_cast<size_t>(n_[0]) * static_cast<size_t>(n_[1]) * static_cast<size_t>(n_[2]);
  }
  bool index(const octomap::OcTreeKey& k, size_t& index) const {
    const int x = (k[0] >> shift_) - lo_[0], y = (k[1] >> shift_) - lo_[1],
              z = (k[2] >> shift_) - lo_[2];
    if (x < 0 || y < 0 || z < 0 || x >= n_[0] || y >= n_[1] || z >= n_[2]) return false;
    index = (static_cast<size_t>(z) * static_cast<size_t>(n_[1]) + static_cast<size_t>(y)) *
                static_cast<size_t>(n_[0]) +
            static_cast<size_t>(x);
    return true;
  }

 private:
  int lo_[3], n_[3];
  int shift_;
};

// The free voxels of a scan's rays and the coarse cells carved as a whole.
struct FreeCells {
  std::vector<octomap::OcTreeKey> voxels, coarse;
};

// Continuous octree key coordinates: the key of a point is the floor of its coordinates here
// (OctoMap's coordToKey: floor(p / resolution) + 2^15).
class KeySpace {
 public:
  explicit KeySpace(const octomap::OcTree& tree)
      : inv_(1.0 / tree.getResolution()), offset_(static_cast<double>(tree.coordToKey(0.0))) {}
  Eigen::Vector3d at(const octomap::point3d& p) const {
    return Eigen::Vector3d(p.x() * inv_ + offset_, p.y() * inv_ + offset_, p.z() * inv_ + offset_);
  }

 private:
  double inv_, offset_;
};

// Amanatides and Woo's traversal: calls fn(cell, t0, t1) for every cell of `size` (key units)
// that the segment a + t d, t in [ta, tb], crosses, in order, with the part of the segment in it.
template <typename Fn>
void walk_cells(const Eigen::Vector3d& a, const Eigen::Vector3d& d, double ta, double tb,
                double size, Fn&& fn) {
  const Eigen::Vector3d p = a + ta * d, q = a + tb * d;
  int64_t cell[3], step[3];
  double t_max[3], t_delta[3];
  int64_t steps = 0;
  for (int i = 0; i < 3; ++i) {
    cell[i] = static_cast<int64_t>(std::floor(p[i] / size));
    const auto last = static_cast<int64_t>(std::floor(q[i] / size));
    steps += std::abs(last - cell[i]);
    step[i] = d[i] > 0.0 ? 1 : (d[i] < 0.0 ? -1 : 0);
    if (step[i] == 0) {
      t_max[i] = t_delta[i] = std::numeric_limits<double>::infinity();
      continue;
    }
    const double boundary = static_cast<double>(cell[i] + (step[i] > 0 ? 1 : 0)) * size;
    t_max[i] = (boundary - a[i]) / d[i];
    t_delta[i] = size / std::abs(d[i]);
  }
  double t = ta;
  for (int64_t s = 0;; ++s) {
    const int axis =
        t_max[0] < t_max[1] ? (t_max[0] < t_max[2] ? 0 : 2) : (t_max[1] < t_max[2] ? 1 : 2);
    const double t_next = std::min(t_max[axis], tb);
    fn(cell, t, t_next);
    if (s >= steps || t_max[axis] >= tb) break;
    t = t_max[axis];
    cell[axis] += step[axis];
    t_max[axis] += t_delta[axis];
  }
}

octomap::OcTreeKey key_of(const int64_t cell[3], int shift) {
  auto c = [&](int i) {
    return static_cast<octomap::key_type>(std::clamp<int64_t>(cell[i] << shift, 0, 0xFFFF));
  };
  return octomap::OcTreeKey(c(0), c(1), c(2));
}

// The free space of one ray from a to b (key space): voxel by voxel (visit) up to
// `coarse_from` voxels from a, then cell by cell (2 x 2 x 2 voxels), walking the voxels only of
// the cells that carved_whole does not carve as a whole. The end voxel is not freed by its own
// ray (OctoMap's computeRayKeys). Walking the far part at the cells' size halves its steps, and
// a cell carved whole costs one step.
template <typename Visit, typename Whole>
void carve_ray(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double coarse_from, Visit& visit,
               Whole& carved_whole) {
  const Eigen::Vector3d d = b - a;
  const double len = d.norm();
  if (!(len > 0.0)) return;
  const octomap::OcTreeKey end(static_cast<octomap::key_type>(std::floor(b.x())),
                               static_cast<octomap::key_type>(std::floor(b.y())),
                               static_cast<octomap::key_type>(std::floor(b.z())));
  auto voxel = [&](const int64_t cell[3], double, double) {
    const octomap::OcTreeKey k = key_of(cell, 0);
    if (k != end) visit(k);
  };
  const double t_coarse = std::min(1.0, coarse_from / len);
  walk_cells(a, d, 0.0, t_coarse, 1.0, voxel);
  if (t_coarse >= 1.0) return;
  walk_cells(a, d, t_coarse, 1.0, 2.0, [&](const int64_t cell[3], double t0, double t1) {
    if (!carved_whole(key_of(cell, 1))) walk_cells(a, d, t0, t1, 1.0, voxel);
  });
}

// Second pass: the free voxels of every ray, each once, in ray order. A bit grid over the rays'
// bounding box replaces OctoMap's hash set for the de-duplication (rays near the sensor share
// most voxels, and hashing every step dominated the time). The occupied voxels inside the box are
// marked seen first: an end voxel of one ray is not freed by another ray of the same scan
// (OctoMap's rule). Beyond `coarse_free_beyond_m` (>= 0), free space is carved in coarse cells
// (2 x 2 x 2 voxels) that hold no end point of this scan and no finer detail in the map.
FreeCells collect_free_cells(const octomap::OcTree& tree, const ScanEnds& ends,
                             const octomap::point3d& origin, const octomap::OcTreeKey& origin_key,
                             double coarse_free_beyond_m) {
  // A margin: the ray traversal may step one voxel past the box of its end points.
  constexpr int kMargin = 2;
  int box_lo[3], box_n[3], cbox_lo[3], cbox_n[3];
  for (int i = 0; i < 3; ++i) {
    box_lo[i] = static_cast<int>(ends.lo[i]) - kMargin;
    box_n[i] = static_cast<int>(ends.hi[i]) - static_cast<int>(ends.lo[i]) + 1 + 2 * kMargin;
    cbox_lo[i] = box_lo[i] >> 1;
    cbox_n[i] = ((box_lo[i] + box_n[i] - 1) >> 1) - cbox_lo[i] + 1;
  }
  const KeyBox voxel_box(box_lo, box_n, 0), coarse_box(cbox_lo, cbox_n, 1);
  std::vector<bool> seen(voxel_box.size(), false);
  size_t index = 0;
  for (const octomap::OcTreeKey& k : ends.occupied_cells) {
    if (voxel_box.index(k, index)) seen[index] = true;
  }
  // Coarse cells: 0 not classified yet, 1 carved coarse, 2 carved voxel by voxel because the
  // cell holds an end point of this scan or finer detail in the map.
  const bool coarse = coarse_free_beyond_m >= 0.0;
  const double coarse_from_voxels = coarse_free_beyond_m / tree.getResolution();
  const double coarse_from_sq = coarse_from_voxels * coarse_from_voxels;
  std::vector<uint8_t> coarse_state;
  if (coarse) {
    coarse_state.assign(coarse_box.size(), 0);
    for (const octomap::OcTreeKey& k : ends.occupied_cells) {
      if (coarse_box.index(k, index)) coarse_state[index] = 2;
    }
  }
  const unsigned coarse_depth = tree.getTreeDepth() - 1;
  FlatSet outside(0);  // never used in practice; keeps the de-duplication exact if it is
  FreeCells free;
  // One voxel of a ray: carved as part of its coarse cell or on its own, each once.
  auto visit = [&](const octomap::OcTreeKey& k) {
    size_t ci = 0, vi = 0;
    if (coarse && coarse_box.index(k, ci) && coarse_state[ci] != 2) {
      if (coarse_state[ci] == 1) return;  // carved as a whole already
      const double dx = static_cast<double>(k[0]) - origin_key[0],
                   dy = static_cast<double>(k[1]) - origin_key[1],
                   dz = static_cast<double>(k[2]) - origin_key[2];
      coarse_state[ci] = 2;  // voxel by voxel, unless the cell qualifies:
      if (dx * dx + dy * dy + dz * dz > coarse_from_sq) {
        // Beyond the range, and no finer detail in the map (the end points of this scan were
        // marked above).
        const octomap::OcTreeKey ck(k[0] & 0xFFFEu, k[1] & 0xFFFEu, k[2] & 0xFFFEu);
        const octomap::OcTreeNode* node = tree.search(ck, coarse_depth);
        if (!node || !tree.nodeHasChildren(node)) {
          coarse_state[ci] = 1;
          free.coarse.push_back(ck);
          return;
        }
      }
    }
    if (voxel_box.index(k, vi)) {
      if (seen[vi]) return;
      seen[vi] = true;
    } else if (!outside.insert(packed(k)) || ends.occupied_set.contains(packed(k))) {
      return;
    }
    free.voxels.push_back(k);
  };
  if (!coarse) {
    octomap::KeyRay ray;
    for (const octomap::point3d& end : ends.ray_ends) {
      if (!tree.computeRayKeys(origin, end, ray)) continue;
      for (const octomap::OcTreeKey& k : ray) visit(k);
    }
    return free;
  }
  // A cell the far part of a ray enters (beyond the coarse range): carved as a whole when it
  // holds no end point of this scan and the map no finer detail, on its first visit.
  auto carved_whole = [&](const octomap::OcTreeKey& ck) {
    size_t ci = 0;
    if (!coarse_box.index(ck, ci)) return false;
    if (coarse_state[ci] == 0) {
      const octomap::OcTreeNode* node = tree.search(ck, coarse_depth);
      coarse_state[ci] = !node || !tree.nodeHasChildren(node) ? 1 : 2;
      if (coarse_state[ci] == 1) free.coarse.push_back(ck);
    }
    return coarse_state[ci] == 1;
  };
  const KeySpace space(tree);
  const Eigen::Vector3d a = space.at(origin);
  for (const octomap::point3d& end : ends.ray_ends) {
    carve_ray(a, space.at(end), coarse_from_voxels, visit, carved_whole);
  }
  return free;
}

}  // namespace

InsertStats PerceptionMap::insert_leaves(const SensorCloud& cloud) {
  InsertStats stats;
  if ((cloud.points_W.empty() && cloud.free_ends_W.empty()) || !valid_origin(cloud)) return stats;
  const octomap::point3d origin(static_cast<float>(cloud.origin_W.x()),
                                static_cast<float>(cloud.origin_W.y()),
                                static_cast<float>(cloud.origin_W.z()));
  octomap::OcTreeKey origin_key;
  if (!tree_->coordToKeyChecked(origin, origin_key)) return stats;
  const RayLimits limits{cloud.max_range_m, free_space_range_m_,
                         free_ray_leaf_m_ > 0.0 ? 1.0 / free_ray_leaf_m_ : 0.0};
  const ScanEnds ends = collect_scan_ends(*tree_, cloud, origin, origin_key, limits, &stats);
  const FreeCells free =
      collect_free_cells(*tree_, ends, origin, origin_key, coarse_free_beyond_m_);
  const unsigned coarse_depth = tree_->getTreeDepth() - 1;
  if (batch_update_) {
    auto* tree = static_cast<BatchOcTree*>(tree_.get());
    tree->update_leaves(free.coarse, tree->getProbMissLog(), coarse_depth);
    tree->update_leaves(free.voxels, tree->getProbMissLog(), tree->getTreeDepth());
    tree->update_leaves(ends.occupied_cells, tree->getProbHitLog(), tree->getTreeDepth());
  } else {
    if (!free.coarse.empty()) {
      throw std::logic_error("coarse free-space carving needs the batch update");
    }
    for (const octomap::OcTreeKey& k : free.voxels) tree_->updateNode(k, false, /*lazy_eval=*/true);
    for (const octomap::OcTreeKey& k : ends.occupied_cells) tree_->updateNode(k, true, true);
  }
  stats.free_rays = ends.ray_ends.size();
  stats.free_voxels = free.voxels.size();
  stats.coarse_free_cells = free.coarse.size();
  stats.occupied_voxels = ends.occupied_cells.size();
  return stats;
}

void PerceptionMap::insert_stock(const SensorCloud& cloud) {
  if (cloud.points_W.empty() || !valid_origin(cloud)) return;
  const octomap::Pointcloud pc = to_octomap(cloud);
  const octomap::point3d origin(static_cast<float>(cloud.origin_W.x()),
                                static_cast<float>(cloud.origin_W.y()),
                                static_cast<float>(cloud.origin_W.z()));
  tree_->insertPointCloud(pc, origin, cloud.max_range_m);
}

Occupancy PerceptionMap::state_at(const Eigen::Vector3d& p_W) const {
  const octomap::OcTreeNode* node = tree_->search(p_W.x(), p_W.y(), p_W.z());
  if (!node) return Occupancy::kUnknown;
  return tree_->isNodeOccupied(node) ? Occupancy::kOccupied : Occupancy::kFree;
}

namespace {

// Calls fn(centre) for every voxel of resolution `res` that the leaf at `it` covers (a pruned
// leaf covers n^3 of them).
template <typename LeafIterator, typename Fn>
void for_each_voxel_of_leaf(const LeafIterator& it, double res, Fn&& fn) {
  const double size = it.getSize();
  const int n = static_cast<int>(std::lround(size / res));
  const octomap::point3d c = it.getCoordinate();
  const Eigen::Vector3d corner(c.x() - 0.5 * size, c.y() - 0.5 * size, c.z() - 0.5 * size);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      for (int k = 0; k < n; ++k) fn(corner + res * Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5));
    }
  }
}

}  // namespace

std::vector<VoxelKey> PerceptionMap::occupied_keys() const {
  std::vector<VoxelKey> keys;
  const double res = tree_->getResolution();
  for (auto it = tree_->begin_leafs(), end = tree_->end_leafs(); it != end; ++it) {
    if (!tree_->isNodeOccupied(*it)) continue;
    for_each_voxel_of_leaf(it, res,
                           [&](const Eigen::Vector3d& p) { keys.push_back(voxel_key(p, res)); });
  }
  std::sort(keys.begin(), keys.end(), [](const VoxelKey& a, const VoxelKey& b) {
    return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
  });
  return keys;
}

size_t PerceptionMap::clear_occupied(const Eigen::AlignedBox3d& bounds_W,
                                     const std::function<bool(const Eigen::Vector3d&)>& taken) {
  if (bounds_W.isEmpty()) return 0;
  const double res = tree_->getResolution();
  const octomap::point3d lo(bounds_W.min().x(), bounds_W.min().y(), bounds_W.min().z());
  const octomap::point3d hi(bounds_W.max().x(), bounds_W.max().y(), bounds_W.max().z());
  std::vector<octomap::OcTreeKey> cleared;
  for (auto it = tree_->begin_leafs_bbx(lo, hi), end = tree_->end_leafs_bbx(); it != end; ++it) {
    if (!tree_->isNodeOccupied(*it)) continue;
    // A pruned leaf covers n^3 voxels of the map resolution: each is tested on its own.
    for_each_voxel_of_leaf(it, res, [&](const Eigen::Vector3d& p) {
      octomap::OcTreeKey key;
      if (taken(p) && tree_->coordToKeyChecked(octomap::point3d(p.x(), p.y(), p.z()), key)) {
        cleared.push_back(key);
      }
    });
  }
  for (const octomap::OcTreeKey& key : cleared) {
    tree_->setNodeValue(key, tree_->getClampingThresMinLog(), /*lazy_eval=*/true);
  }
  if (!cleared.empty()) tree_->updateInnerOccupancy();
  return cleared.size();
}

size_t PerceptionMap::num_leaf_nodes() const { return tree_->getNumLeafNodes(); }
double PerceptionMap::resolution_m() const { return tree_->getResolution(); }

namespace {

// OctoMap writes a header's resolution with the stream's precision (6 digits by default), so a
// map at 0.123456789 m would read back at 0.123457 m (found by tests/fuzz, octomap_bt). Sets the
// fewest digits that read back to the same double (0.1 stays "0.1").
void round_trip_precision(std::ostream& os, double value) {
  int digits = 6;
  for (; digits < std::numeric_limits<double>::max_digits10; ++digits) {
    std::ostringstream probe;
    probe.precision(digits);
    probe << value;
    if (std::stod(probe.str()) == value) break;
  }
  os.precision(digits);
}

}  // namespace

std::string PerceptionMap::to_bt() const {
  // writeBinary converts to maximum likelihood and prunes: do it on a copy, the map keeps its
  // log-odds for the next frames.
  octomap::OcTree copy(*tree_);
  std::ostringstream os(std::ios::binary);
  round_trip_precision(os, tree_->getResolution());
  copy.writeBinary(os);
  return os.str();
}

void PerceptionMap::write_bt(const std::string& path) const {
  try {
    write_atomically(path, to_bt());
  } catch (const std::runtime_error& e) {
    throw std::runtime_error("cannot write the map: " + std::string(e.what()));
  }
}

std::string PerceptionMap::to_ot() const {
  std::ostringstream os(std::ios::binary);
  round_trip_precision(os, tree_->getResolution());
  tree_->write(os);
  return os.str();
}

namespace {

// OctoMap's header reader and magic line are protected members; the format is OctoMap's, so use
// its own.
struct BtFormat : octomap::OcTree {
  using octomap::AbstractOccupancyOcTree::binaryFileHeader;
  using octomap::AbstractOcTree::readHeader;
};

// OctoMap's readBinaryData recurses over the node bits without checking for the end of the
// stream or the depth of the tree, so a truncated or corrupt .bt makes it read indeterminate
// bytes and recurse without bound (found by tests/fuzz, target octomap_bt). Walk the node bits
// first, as it will, and reject a stream that ends early, nests deeper than the tree or does not
// hold the node count of its header. Also rejects resolutions no map of ours has.
void check_bt_bytes(const std::string& bytes, const std::string& path) {
  const std::string what = "'" + path + "' is not a binary OctoMap (.bt) file: ";
  std::istringstream s(bytes);
  std::string line;
  std::getline(s, line);
  if (line.compare(0, BtFormat::binaryFileHeader.size(), BtFormat::binaryFileHeader) != 0) {
    throw std::runtime_error(what + "the first line is not '" + BtFormat::binaryFileHeader + "'");
  }
  std::string id;
  unsigned size = 0;
  double res = 0.0;
  if (!BtFormat::readHeader(s, id, size, res)) {
    throw std::runtime_error(what + "no valid header (id, size, res > 0, data)");
  }
  if (!(res >= 1e-4 && res <= 100.0)) {
    std::ostringstream os;
    os << what << "resolution " << res << " m, expected 1e-4 to 100 m";
    throw std::runtime_error(os.str());
  }
  if (size == 0) return;
  const std::streamoff start = s.tellg();
  size_t pos = start < 0 ? bytes.size() : static_cast<size_t>(start);
  constexpr int kTreeDepth = 16;  // octomap::OcTree's
  std::vector<int> open = {0};    // depths of the inner nodes whose bits are still to read
  size_t nodes = 1;
  while (!open.empty()) {
    const int depth = open.back();
    open.pop_back();
    if (pos + 2 > bytes.size()) {
      throw std::runtime_error(what + "the node data ends after " + std::to_string(nodes) +
                               " of the " + std::to_string(size) + " nodes of its header");
    }
    for (int b = 0; b < 2; ++b) {
      const auto bits = static_cast<unsigned char>(bytes[pos + static_cast<size_t>(b)]);
      for (int child = 0; child < 4; ++child) {
        const unsigned code = (bits >> (2 * child)) & 3u;  // 00 unknown, 01 / 10 leaf, 11 inner
        if (code == 0) continue;
        ++nodes;
        if (code == 3) {
          if (depth + 1 >= kTreeDepth) {
            throw std::runtime_error(what + "inner nodes deeper than the tree depth " +
                                     std::to_string(kTreeDepth));
          }
          open.push_back(depth + 1);
        }
      }
    }
    pos += 2;
    if (nodes > size) {
      throw std::runtime_error(what + "more nodes than the " + std::to_string(size) +
                               " of its header");
    }
  }
  if (nodes != size) {
    throw std::runtime_error(what + std::to_string(nodes) + " nodes, its header says " +
                             std::to_string(size));
  }
}

}  // namespace

PerceptionMap PerceptionMap::read_bt(const std::string& path, const MapSettings& settings) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open the map file '" + path + "'");
  std::ostringstream bytes;
  bytes << in.rdbuf();
  if (in.bad()) throw std::runtime_error("cannot read the map file '" + path + "'");
  check_bt_bytes(bytes.str(), path);
  std::istringstream checked(bytes.str(), std::ios::binary);
  PerceptionMap map(settings);
  if (!map.tree_->readBinary(checked) || map.tree_->getResolution() <= 0.0) {
    throw std::runtime_error("'" + path + "' is not a binary OctoMap (.bt) file");
  }
  return map;
}

// ---------------------------------------------------------------------------------------------
// Voxel grid and self filter

namespace {

SensorCloud without_points(const SensorCloud& c) {
  SensorCloud reduced;
  reduced.sensor = c.sensor;
  reduced.origin_W = c.origin_W;
  reduced.max_range_m = c.max_range_m;
  reduced.range_sigma_m = c.range_sigma_m;
  reduced.range_sigma_per_m2 = c.range_sigma_per_m2;
  return reduced;
}

}  // namespace

FusedCloud voxel_grid(const FusedCloud& cloud, double leaf_m) {
  check_resolution(leaf_m, "voxel grid leaf");
  FusedCloud out;
  for (const SensorCloud& c : cloud) {
    SensorCloud reduced = without_points(c);
    reduced.points_W = voxel_downsample(c.points_W, static_cast<float>(leaf_m));
    out.push_back(std::move(reduced));
  }
  return out;
}

FusedCloud voxel_grid_pcl(const FusedCloud& cloud, double leaf_m) {
  check_resolution(leaf_m, "voxel grid leaf");
  FusedCloud out;
  for (const SensorCloud& c : cloud) {
    SensorCloud reduced = without_points(c);
    pcl::PointCloud<pcl::PointXYZ>::Ptr in(new pcl::PointCloud<pcl::PointXYZ>);
    in->reserve(c.points_W.size());
    for (const Eigen::Vector3f& p : c.points_W) {
      if (p.allFinite()) in->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    }
    if (!in->empty()) {
      pcl::VoxelGrid<pcl::PointXYZ> grid;
      grid.setInputCloud(in);
      const auto leaf = static_cast<float>(leaf_m);
      grid.setLeafSize(leaf, leaf, leaf);
      pcl::PointCloud<pcl::PointXYZ> filtered;
      grid.filter(filtered);
      reduced.points_W.reserve(filtered.size());
      for (const pcl::PointXYZ& p : filtered) reduced.points_W.emplace_back(p.x, p.y, p.z);
    }
    out.push_back(std::move(reduced));
  }
  return out;
}

SelfFilter::SelfFilter(const Backhoe& robot, const Eigen::Isometry3d& X_WB, double padding_m)
    : robot_(robot), X_WB_(X_WB), padding_m_(padding_m) {
  if (!std::isfinite(padding_m) || padding_m < 0.0) {
    throw std::invalid_argument("self filter padding = " + fmt(padding_m) +
                                ", expected a finite value >= 0 [m]");
  }
}

void SelfFilter::set_state(const Eigen::Vector4d& q) {
  const LinkPoses X_BL = robot_.forward_kinematics(q);
  const auto pad = static_cast<float>(padding_m_);
  shapes_.clear();
  for (const LinkShape& shape : robot_.collision_shapes()) {
    const Eigen::Isometry3d X_WS = X_WB_ * X_BL[static_cast<size_t>(shape.link)] * shape.X_LS;
    Posed p;
    p.type = shape.type;
    p.X_SW = X_WS.inverse().cast<float>();
    p.center_W = X_WS.translation().cast<float>();
    const Eigen::Vector3f size = shape.size.cast<float>();
    switch (shape.type) {
      case LinkShape::Type::kBox:
        p.extent = 0.5f * size + Eigen::Vector3f::Constant(pad);
        p.bound_radius = p.extent.norm();
        break;
      case LinkShape::Type::kCylinder:
        p.extent = Eigen::Vector3f(size.x() + pad, 0.5f * size.y() + pad, 0.0f);
        p.bound_radius = std::hypot(p.extent.x(), p.extent.y());
        break;
      case LinkShape::Type::kSphere:
        p.extent = Eigen::Vector3f(size.x() + pad, 0.0f, 0.0f);
        p.bound_radius = p.extent.x();
        break;
    }
    shapes_.push_back(p);
  }
}

bool SelfFilter::on_robot(const Eigen::Vector3f& p_W) const {
  // Points exactly on a shape's surface must count as on the robot despite float rounding.
  constexpr float kSlack = 1e-3f;
  for (const Posed& s : shapes_) {
    if ((p_W - s.center_W).norm() > s.bound_radius + kSlack) continue;
    const Eigen::Vector3f p = s.X_SW * p_W;
    switch (s.type) {
      case LinkShape::Type::kBox:
        if ((p.cwiseAbs().array() <= s.extent.array() + kSlack).all()) return true;
        break;
      case LinkShape::Type::kCylinder: {
        const float r = s.extent.x() + kSlack;
        if (std::abs(p.z()) <= s.extent.y() + kSlack && p.head<2>().squaredNorm() <= r * r) {
          return true;
        }
        break;
      }
      case LinkShape::Type::kSphere:
        if (p.norm() <= s.extent.x() + kSlack) return true;
        break;
    }
  }
  return false;
}

namespace {

// Clips the parameter interval [*t0, *t1] of the line o + t d to the slab lo <= o_i + t d_i <= hi
// of one axis; false when nothing is left.
bool clip_slab(float o, float d, float lo, float hi, float* t0, float* t1) {
  if (std::abs(d) < 1e-12f) return o >= lo && o <= hi;
  float a = (lo - o) / d, b = (hi - o) / d;
  if (a > b) std::swap(a, b);
  *t0 = std::max(*t0, a);
  *t1 = std::min(*t1, b);
  return *t0 <= *t1;
}

// Clips [*t0, *t1] to the points of o + t d within `r` of the origin, in the coordinates `axes`
// (the xy plane for a cylinder's radial part, all three for a sphere).
bool clip_ball(const Eigen::Vector3f& o, const Eigen::Vector3f& d, float r, int axes, float* t0,
               float* t1) {
  const Eigen::Vector3f oo = axes == 2 ? Eigen::Vector3f(o.x(), o.y(), 0.0f) : o;
  const Eigen::Vector3f dd = axes == 2 ? Eigen::Vector3f(d.x(), d.y(), 0.0f) : d;
  const float a = dd.squaredNorm(), b = oo.dot(dd), c = oo.squaredNorm() - r * r;
  if (a < 1e-12f) return c <= 0.0f;
  const float disc = b * b - a * c;
  if (disc < 0.0f) return false;
  const float s = std::sqrt(disc);
  *t0 = std::max(*t0, (-b - s) / a);
  *t1 = std::min(*t1, (-b + s) / a);
  return *t0 <= *t1;
}

}  // namespace

bool SelfFilter::seen_through_robot(const Eigen::Vector3f& origin_W, const Eigen::Vector3f& p_W,
                                    float inflate_m, float* entry) const {
  // The point itself is excluded (the contains test has it): the segment ends just before it.
  constexpr float kEnd = 0.999f;
  // The shapes as the shadow test inflates them: by inflate_m, not by the contains padding.
  const float grow = inflate_m - static_cast<float>(padding_m_);
  const Eigen::Vector3f d_W = p_W - origin_W;
  const float len2 = d_W.squaredNorm();
  float first = std::numeric_limits<float>::infinity();
  for (const Posed& s : shapes_) {
    // Quick reject: the segment stays farther than the bounding sphere from the centre.
    const float bound = s.bound_radius + std::max(grow, 0.0f);
    const float t =
        len2 > 0.0f ? std::clamp((s.center_W - origin_W).dot(d_W) / len2, 0.0f, 1.0f) : 0.0f;
    if ((origin_W + t * d_W - s.center_W).squaredNorm() > bound * bound) continue;
    const Eigen::Vector3f o = s.X_SW * origin_W;
    const Eigen::Vector3f d = s.X_SW.linear() * d_W;
    // The whole line is clipped; a shape the sensor sits in (t0 <= 0: a camera in the cab's
    // box) hides nothing.
    float t0 = -std::numeric_limits<float>::infinity(), t1 = kEnd;
    bool hit = false;
    switch (s.type) {
      case LinkShape::Type::kBox: {
        const Eigen::Vector3f e = s.extent + Eigen::Vector3f::Constant(grow);
        hit = clip_slab(o.x(), d.x(), -e.x(), e.x(), &t0, &t1) &&
              clip_slab(o.y(), d.y(), -e.y(), e.y(), &t0, &t1) &&
              clip_slab(o.z(), d.z(), -e.z(), e.z(), &t0, &t1);
        break;
      }
      case LinkShape::Type::kCylinder:
        hit = clip_slab(o.z(), d.z(), -(s.extent.y() + grow), s.extent.y() + grow, &t0, &t1) &&
              clip_ball(o, d, s.extent.x() + grow, 2, &t0, &t1);
        break;
      case LinkShape::Type::kSphere:
        hit = clip_ball(o, d, s.extent.x() + grow, 3, &t0, &t1);
        break;
    }
    if (hit && t0 > 0.0f) {
      if (!entry) return true;
      first = std::min(first, t0);
    }
  }
  if (first == std::numeric_limits<float>::infinity()) return false;
  *entry = first;
  return true;
}

size_t SelfFilter::apply(FusedCloud& cloud, size_t* shadowed) const {
  size_t removed = 0, behind = 0;
  for (SensorCloud& c : cloud) {
    const size_t before = c.points_W.size();
    auto robot_begin =
        std::stable_partition(c.points_W.begin(), c.points_W.end(),
                              [this](const Eigen::Vector3f& p) { return !on_robot(p); });
    c.free_ends_W.insert(c.free_ends_W.end(), robot_begin, c.points_W.end());
    c.points_W.erase(robot_begin, c.points_W.end());
    // Then the points the sensor may have seen through the arm, or that may be the arm itself
    // within the sensor's error (dropped: their rays end at the arm, so they clear nothing).
    const Eigen::Vector3f origin = c.origin_W.cast<float>();
    std::vector<Eigen::Vector3f> entries;  // where the rays of the dropped points meet the arm
    const auto shadow_begin =
        std::stable_partition(c.points_W.begin(), c.points_W.end(), [&](const Eigen::Vector3f& p) {
          const float r = (p - origin).norm();
          if (!(r > 0.0f)) return true;
          // Behind the arm inflated by the padding, as the contains test: a silhouette's errors
          // are not confined to the sensor's blur (a block-matching window straddling the arm
          // and the far background matches either; a laser's edge returns mix both), and these
          // points were the voxels hanging in the air that the dig's stick then touched (issue
          // 20). The ray is extended by 3 range sigma: the point may be the arm's surface,
          // measured nearer.
          const float along =
              3.0f * static_cast<float>(c.range_sigma_m + r * r * c.range_sigma_per_m2);
          const Eigen::Vector3f end = p + (along / r) * (p - origin);
          float t = 0.0f;
          if (!seen_through_robot(origin, end, static_cast<float>(padding_m_), &t)) return true;
          entries.push_back(origin + std::min(t, 1.0f) * (end - origin));
          return false;
        });
    // The sensor did see the free space in front of the arm: those rays clear up to it.
    c.free_ends_W.insert(c.free_ends_W.end(), entries.begin(), entries.end());
    behind += static_cast<size_t>(c.points_W.end() - shadow_begin);
    c.points_W.erase(shadow_begin, c.points_W.end());
    removed += before - c.points_W.size();
  }
  if (shadowed) *shadowed = behind;
  return removed;
}

// ---------------------------------------------------------------------------------------------
// Pipeline

PerceptionPipeline::PerceptionPipeline(const Backhoe& robot, const Eigen::Isometry3d& X_WB,
                                       const PerceptionSettings& settings)
    : settings_(settings), self_filter_(robot, X_WB, settings.self_padding_m), map_(settings.map) {
  check_resolution(settings.voxel_leaf_m, "voxel grid leaf");
  if (settings.stereo_pixel_step < 1) {
    throw std::invalid_argument(
        "stereo pixel step = " + std::to_string(settings.stereo_pixel_step) +
        ", expected a step >= 1");
  }
  // Validates the shadow filter's settings before the first frame.
  LaserScan empty;
  shadow_filter(empty, settings.shadow);
}

namespace {

std::string percent(size_t a, size_t b) {
  std::ostringstream os;
  os.precision(3);
  os << (b ? 100.0 * static_cast<double>(a) / static_cast<double>(b) : 0.0) << " %";
  return os.str();
}

// One laser scan: ranges outside the sensor's range dropped, the shadow filter, the cloud in W
// appended to `clouds`; its report and warnings go to `result`.
void filter_laser(const LaserScan& scan, const PerceptionSettings& settings, FusedCloud* clouds,
                  FrameResult* result) {
  SensorReport report;
  report.sensor = scan.spec.name;
  report.cells = scan.ranges.size();
  LaserScan filtered = scan;
  const auto min_r = static_cast<float>(scan.spec.min_range_m);
  const auto max_r = static_cast<float>(scan.spec.max_range_m);
  for (float& r : filtered.ranges) {
    if (std::isnan(r)) continue;  // no return
    if (!std::isfinite(r) || r < min_r || r > max_r) {
      r = std::numeric_limits<float>::quiet_NaN();
      ++report.dropped;
    } else {
      ++report.returns;
    }
  }
  if (filtered.ranges.size() !=
      static_cast<size_t>(std::max(scan.spec.beams, 0)) * std::max(scan.spec.steps, 0)) {
    result->warnings.push_back("laser '" + scan.spec.name +
                               "': " + std::to_string(scan.ranges.size()) + " ranges for " +
                               std::to_string(scan.spec.beams) + " x " +
                               std::to_string(scan.spec.steps) + " beams: scan skipped");
    result->sensors.push_back(report);
    return;
  }
  if (report.dropped > 0) {
    result->warnings.push_back("laser '" + scan.spec.name + "': " + std::to_string(report.dropped) +
                               " ranges not finite or outside [" + fmt(scan.spec.min_range_m) +
                               ", " + fmt(scan.spec.max_range_m) + "] m were dropped");
  }
  if (report.returns > 0 &&
      static_cast<double>(report.returns) <
          settings.min_laser_return_fraction * static_cast<double>(report.cells)) {
    result->warnings.push_back("laser '" + scan.spec.name + "': only " +
                               std::to_string(report.returns) + " of " +
                               std::to_string(report.cells) + " beams returned (" +
                               percent(report.returns, report.cells) + ")");
  }
  report.shadow_removed = shadow_filter(filtered, settings.shadow);
  result->shadow_removed += report.shadow_removed;
  if (static_cast<double>(report.shadow_removed) >
      settings.max_shadow_fraction * static_cast<double>(report.returns)) {
    result->warnings.push_back("laser '" + scan.spec.name + "': the shadow filter removed " +
                               std::to_string(report.shadow_removed) + " of " +
                               std::to_string(report.returns) + " returns (" +
                               percent(report.shadow_removed, report.returns) + "): a noisy scan");
  }
  clouds->push_back(laser_to_cloud(filtered));
  report.points = clouds->back().points_W.size();
  result->sensors.push_back(report);
}

// The stereo pair: block matching, a check of the valid disparities (and of the image contrast
// when few are), the reprojected cloud in W appended to `clouds`.
void stereo_cloud(const StereoPair& pair, const PerceptionSettings& settings, FusedCloud* clouds,
                  FrameResult* result) {
  SensorReport report;
  report.sensor = pair.spec.name;
  report.cells = pair.left.pixels.size();
  auto t = Clock::now();
  std::optional<DisparityImage> disparity;
  try {
    disparity = match_stereo(pair);
  } catch (const std::invalid_argument& e) {
    result->warnings.push_back(std::string(e.what()) + ": stereo pair skipped");
  }
  result->times.stereo_match_s = seconds_since(t);
  if (disparity) {
    for (float d : disparity->disparity_px) report.returns += d > 0.0f;
    if (static_cast<double>(report.returns) <
        settings.min_disparity_fraction * static_cast<double>(report.cells)) {
      double mean = 0.0, sq = 0.0;
      for (uint8_t p : pair.left.pixels) {
        mean += p;
        sq += static_cast<double>(p) * p;
      }
      const double n = static_cast<double>(std::max<size_t>(pair.left.pixels.size(), 1));
      const double contrast = std::sqrt(std::max(0.0, sq / n - (mean / n) * (mean / n)));
      std::string why;
      if (contrast < settings.min_image_contrast) {
        why = ": the left image has no contrast (grey level std dev " + fmt(contrast) +
              "), a covered lens or a dead camera";
      }
      result->warnings.push_back("stereo '" + pair.spec.name + "': valid disparities at only " +
                                 std::to_string(report.returns) + " of " +
                                 std::to_string(report.cells) + " pixels (" +
                                 percent(report.returns, report.cells) + ")" + why);
    }
    t = Clock::now();
    clouds->push_back(
        disparity_to_cloud(*disparity, pair.spec, pair.X_WS, settings.stereo_pixel_step));
    report.points = clouds->back().points_W.size();
    result->times.reproject_s = seconds_since(t);
  }
  result->sensors.push_back(report);
}

}  // namespace

FrameResult PerceptionPipeline::process(const SensorFrame& frame) {
  FrameResult result;
  const auto t_total = Clock::now();
  if (!frame.q.allFinite()) {
    // Without the joint state the self filter cannot place the robot: the arm would enter the
    // map as an obstacle.
    std::ostringstream os;
    os.precision(17);
    os << "joint state [" << frame.q.transpose() << "] is not finite: frame skipped, map unchanged";
    result.warnings.push_back(os.str());
    result.times.total_s = seconds_since(t_total);
    return result;
  }
  auto t = Clock::now();
  FusedCloud clouds;
  for (const LaserScan& scan : frame.scans) filter_laser(scan, settings_, &clouds, &result);
  result.times.shadow_s = seconds_since(t);
  if (frame.stereo) stereo_cloud(*frame.stereo, settings_, &clouds, &result);
  t = Clock::now();
  // Fusion: every cloud is already in W; drop non-finite points so later stages never see them.
  for (SensorCloud& c : clouds) {
    c.points_W.erase(std::remove_if(c.points_W.begin(), c.points_W.end(),
                                    [](const Eigen::Vector3f& p) { return !p.allFinite(); }),
                     c.points_W.end());
    if (c.points_W.empty())
      result.warnings.push_back("sensor '" + c.sensor + "' returned no points");
  }
  result.raw = std::move(clouds);
  result.times.fuse_s = seconds_since(t);
  if (total_points(result.raw) == 0) {
    result.warnings.push_back("no sensor returned any point: the map is unchanged");
    result.times.total_s = seconds_since(t_total);
    return result;
  }
  t = Clock::now();
  result.filtered = voxel_grid(result.raw, settings_.voxel_leaf_m);
  result.times.voxel_s = seconds_since(t);
  t = Clock::now();
  self_filter_.set_state(frame.q);
  result.self_removed = self_filter_.apply(result.filtered, &result.self_shadowed);
  result.times.self_s = seconds_since(t);
  t = Clock::now();
  result.inserted = map_.insert(result.filtered);
  result.times.insert_s = seconds_since(t);
  result.times.total_s = seconds_since(t_total);
  return result;
}

FusedCloud raw_fused_cloud(const SensorFrame& frame) {
  FusedCloud out;
  for (const LaserScan& scan : frame.scans) out.push_back(laser_to_cloud(scan));
  if (frame.stereo) {
    out.push_back(
        disparity_to_cloud(match_stereo(*frame.stereo), frame.stereo->spec, frame.stereo->X_WS));
  }
  return out;
}

namespace {

// PCL writes the file itself, so it writes the temporary file of core/io's
// write_through_temporary, renamed over `path` only on success. PCL reports failure by a
// negative return or by throwing pcl::IOException (raw_fallocate failing on a full disk), whose
// message does not name the file.
template <class Save>
void save_through_temporary(const std::string& path, Save save) {
  write_through_temporary(path, [&](const std::filesystem::path& tmp) {
    std::string failure;
    try {
      if (save(tmp.string()) < 0) failure = "PCL's writer failed";
    } catch (const std::exception& e) {
      failure = e.what();
    }
    if (!failure.empty()) {
      throw std::runtime_error("cannot write the cloud to '" + path + "': " + failure);
    }
  });
}

}  // namespace

void save_pcd(const FusedCloud& cloud, const std::string& path) {
  const pcl::PointCloud<pcl::PointXYZ> pc = to_pcl(cloud);
  if (pc.empty()) {
    // PCL refuses to write an empty cloud; an empty but valid file is the honest output.
    write_atomically(path,
                     "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\n"
                     "SIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 0\nHEIGHT 1\n"
                     "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 0\nDATA ascii\n");
    return;
  }
  save_through_temporary(
      path, [&](const std::string& tmp) { return pcl::io::savePCDFileBinary(tmp, pc); });
}

void save_ply(const FusedCloud& cloud, const std::string& path) {
  const pcl::PointCloud<pcl::PointXYZ> pc = to_pcl(cloud);
  if (pc.empty()) {
    write_atomically(path,
                     "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\n"
                     "property float y\nproperty float z\nend_header\n");
    return;
  }
  save_through_temporary(
      path, [&](const std::string& tmp) { return pcl::io::savePLYFileBinary(tmp, pc); });
}

}  // namespace backhoe
