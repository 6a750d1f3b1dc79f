#include "core/perception/unknown_space.h"

#include <octomap/OcTree.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace backhoe {
namespace {

// OctoMap keys are voxel indices shifted by half the key range (tree_max_val).
constexpr int kKeyOffset = 32768;
// Samples per joint over its limits (ends included) for the reach envelope.
constexpr int kJointSamples = 17;

void check_length(double v, const char* what) {
  if (!(v >= 0.0) || !std::isfinite(v)) {
    throw std::invalid_argument(std::string(what) + " " + std::to_string(v) +
                                " m: expected a finite length >= 0");
  }
}

// The 8 corners of a shape's box in its frame (a cylinder's or sphere's bounding box).
std::array<Eigen::Vector3d, 8> shape_corners_S(const LinkShape& s) {
  Eigen::Vector3d h = Eigen::Vector3d::Zero();
  switch (s.type) {
    case LinkShape::Type::kBox:
      h = 0.5 * s.size;
      break;
    case LinkShape::Type::kCylinder:
      h = Eigen::Vector3d(s.size.x(), s.size.x(), 0.5 * s.size.y());
      break;
    case LinkShape::Type::kSphere:
      h = Eigen::Vector3d::Constant(s.size.x());
      break;
  }
  std::array<Eigen::Vector3d, 8> out;
  for (int i = 0; i < 8; ++i) {
    out[i] = Eigen::Vector3d((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(),
                             (i & 4) ? h.z() : -h.z());
  }
  return out;
}

// Calls visit(X_WS, shape) for every shape at every sampled joint state (swing at its limits
// and midpoint unless `swing` is given).
template <typename Visit>
void for_each_sampled_shape(const Backhoe& robot, const Eigen::Isometry3d& X_WB,
                            const std::optional<double>& swing, Visit&& visit) {
  const auto& lim = robot.limits();
  auto value = [&](int j, int i, int n) {
    return lim[j].lower_rad + (lim[j].upper_rad - lim[j].lower_rad) * i / (n - 1);
  };
  const int swings = swing ? 1 : 3;
  for (int a = 0; a < swings; ++a) {
    for (int b = 0; b < kJointSamples; ++b) {
      for (int c = 0; c < kJointSamples; ++c) {
        for (int d = 0; d < kJointSamples; ++d) {
          const Eigen::Vector4d q(swing ? *swing : value(0, a, 3), value(1, b, kJointSamples),
                                  value(2, c, kJointSamples), value(3, d, kJointSamples));
          const LinkPoses X = robot.forward_kinematics(q);
          for (const LinkShape& s : robot.collision_shapes()) {
            visit(X_WB * X[static_cast<size_t>(s.link)] * s.X_LS, s);
          }
        }
      }
    }
  }
}

// A posed shape grown by a padding, for point tests.
struct PaddedShape {
  LinkShape::Type type;
  Eigen::Isometry3d X_SW;
  Eigen::Vector3d extent;  // box: half sizes; cylinder: (r, half length, -); sphere: (r, -, -)
  Eigen::AlignedBox3d bounds_W;
  bool contains(const Eigen::Vector3d& p_W) const {
    const Eigen::Vector3d p = X_SW * p_W;
    switch (type) {
      case LinkShape::Type::kBox:
        return (p.cwiseAbs() - extent).maxCoeff() <= 0.0;
      case LinkShape::Type::kCylinder:
        return p.head<2>().norm() <= extent.x() && std::abs(p.z()) <= extent.y();
      case LinkShape::Type::kSphere:
        return p.norm() <= extent.x();
    }
    return false;
  }
};

PaddedShape pad_shape(const LinkShape& s, const Eigen::Isometry3d& X_WS, double pad) {
  PaddedShape out;
  out.type = s.type;
  out.X_SW = X_WS.inverse();
  switch (s.type) {
    case LinkShape::Type::kBox:
      out.extent = 0.5 * s.size + Eigen::Vector3d::Constant(pad);
      break;
    case LinkShape::Type::kCylinder:
      out.extent = Eigen::Vector3d(s.size.x() + pad, 0.5 * s.size.y() + pad, 0.0);
      break;
    case LinkShape::Type::kSphere:
      out.extent = Eigen::Vector3d(s.size.x() + pad, 0.0, 0.0);
      break;
  }
  for (const Eigen::Vector3d& c : shape_corners_S(s)) {
    out.bounds_W.extend(X_WS * (c + c.cwiseSign() * pad));
  }
  return out;
}

// A dense box of flags over the voxels of [lo, hi] (inclusive keys).
class VoxelGrid {
 public:
  VoxelGrid(const VoxelKey& lo, const VoxelKey& hi)
      : lo_(lo), n_((hi - lo).array() + 1), flags_(static_cast<size_t>(n_.prod()), 0) {}
  bool inside(const VoxelKey& k) const {
    return ((k - lo_).array() >= 0).all() && ((k - lo_).array() < n_.array()).all();
  }
  uint8_t& at(const VoxelKey& k) {
    const VoxelKey d = k - lo_;
    return flags_[(static_cast<size_t>(d.x()) * n_.y() + d.y()) * n_.z() + d.z()];
  }
  const VoxelKey& lo() const { return lo_; }
  const Eigen::Vector3i& n() const { return n_; }

 private:
  VoxelKey lo_;
  Eigen::Vector3i n_;
  std::vector<uint8_t> flags_;
};

constexpr uint8_t kKnown = 1, kArm = 2;

// Flags every voxel of the grid some node of the tree (a leaf of any depth) covers.
void mark_known(const octomap::OcTree& tree, VoxelGrid* grid) {
  const double res = tree.getResolution();
  const VoxelKey hi = grid->lo() + grid->n() - VoxelKey::Ones();
  auto centre = [res](const VoxelKey& k) {
    const Eigen::Vector3d c = voxel_center(k, res);
    return octomap::point3d(static_cast<float>(c.x()), static_cast<float>(c.y()),
                            static_cast<float>(c.z()));
  };
  const octomap::point3d lo_p = centre(grid->lo()), hi_p = centre(hi);
  const unsigned max_depth = tree.getTreeDepth();
  for (auto it = tree.begin_leafs_bbx(lo_p, hi_p), end = tree.end_leafs_bbx(); it != end; ++it) {
    const int span = 1 << (max_depth - it.getDepth());
    const octomap::OcTreeKey k = it.getIndexKey();
    const VoxelKey k0(static_cast<int>(k[0]) - kKeyOffset, static_cast<int>(k[1]) - kKeyOffset,
                      static_cast<int>(k[2]) - kKeyOffset);
    for (int dx = 0; dx < span; ++dx) {
      for (int dy = 0; dy < span; ++dy) {
        for (int dz = 0; dz < span; ++dz) {
          const VoxelKey v = k0 + VoxelKey(dx, dy, dz);
          if (grid->inside(v)) grid->at(v) |= kKnown;
        }
      }
    }
  }
}

// Flags the voxels whose centre lies in the arm (shapes grown by the padding) at each state.
void mark_arm(const Backhoe& robot, const Eigen::Isometry3d& X_WB,
              const std::vector<Eigen::Vector4d>& qs, double pad, double res, VoxelGrid* grid) {
  for (const Eigen::Vector4d& q : qs) {
    const LinkPoses X = robot.forward_kinematics(q);
    for (const LinkShape& s : robot.collision_shapes()) {
      const PaddedShape shape = pad_shape(s, X_WB * X[static_cast<size_t>(s.link)] * s.X_LS, pad);
      const VoxelKey lo = voxel_key(shape.bounds_W.min(), res);
      const VoxelKey hi = voxel_key(shape.bounds_W.max(), res);
      for (int x = lo.x(); x <= hi.x(); ++x) {
        for (int y = lo.y(); y <= hi.y(); ++y) {
          for (int z = lo.z(); z <= hi.z(); ++z) {
            const VoxelKey k(x, y, z);
            if (grid->inside(k) && !(grid->at(k) & kArm) && shape.contains(voxel_center(k, res))) {
              grid->at(k) |= kArm;
            }
          }
        }
      }
    }
  }
}

// The lowest terrain height under a voxel column's footprint (corners, edge midpoints, centre).
double ground_under(const Terrain& ground, const Eigen::Vector2d& c, double half) {
  double lowest = std::numeric_limits<double>::infinity();
  for (int i = -1; i <= 1; ++i) {
    for (int j = -1; j <= 1; ++j) {
      lowest = std::min(lowest, ground.height_at(c.x() + i * half, c.y() + j * half));
    }
  }
  return lowest;
}

}  // namespace

ReachCylinder reach_cylinder(const Backhoe& robot, const Eigen::Isometry3d& X_WB, double margin_m) {
  check_length(margin_m, "reach_cylinder: margin");
  ReachCylinder out;
  out.axis_xy_W = (X_WB * robot.swing_axis_point()).head<2>();
  double radius = 0.0, top = -std::numeric_limits<double>::infinity();
  for_each_sampled_shape(robot, X_WB, std::nullopt,
                         [&](const Eigen::Isometry3d& X_WS, const LinkShape& s) {
                           for (const Eigen::Vector3d& c : shape_corners_S(s)) {
                             const Eigen::Vector3d p = X_WS * c;
                             radius = std::max(radius, (p.head<2>() - out.axis_xy_W).norm());
                             top = std::max(top, p.z());
                           }
                         });
  out.radius_m = radius + margin_m;
  out.top_z_m = top + margin_m;
  return out;
}

double TaskSector::distance_m(const Eigen::Vector2d& p_xy_W) const {
  const Eigen::Vector2d d = p_xy_W - axis_xy_W;
  const double r = d.norm();
  if (to_rad - from_rad >= 2.0 * M_PI || r == 0.0) return 0.0;
  // The direction's angle past the wedge's start, in [0, 2 pi).
  double a = std::fmod(std::atan2(d.y(), d.x()) - from_rad, 2.0 * M_PI);
  if (a < 0.0) a += 2.0 * M_PI;
  const double span = to_rad - from_rad;
  if (a <= span) return 0.0;
  // Off the wedge by `off` on the nearer side: the distance to that bounding half-line.
  const double off = std::min(a - span, 2.0 * M_PI - a);
  return off >= 0.5 * M_PI ? r : r * std::sin(off);
}

TaskSector task_sector(const Backhoe& robot, const Eigen::Isometry3d& X_WB,
                       const std::vector<Eigen::Vector3d>& points_W, double padding_m) {
  if (points_W.empty()) throw std::invalid_argument("task_sector: no way-point");
  check_length(padding_m, "task_sector: padding");
  TaskSector out;
  out.axis_xy_W = (X_WB * robot.swing_axis_point()).head<2>();
  double prev = 0.0;
  for (size_t i = 0; i < points_W.size(); ++i) {
    const Eigen::Vector2d d = points_W[i].head<2>() - out.axis_xy_W;
    double a = std::atan2(d.y(), d.x());
    if (i > 0) a = prev + std::remainder(a - prev, 2.0 * M_PI);
    out.from_rad = i == 0 ? a : std::min(out.from_rad, a);
    out.to_rad = i == 0 ? a : std::max(out.to_rad, a);
    prev = a;
  }
  // The arm's half-width: how far its shapes reach across the plane of the tip's direction
  // (swing 0), over the sampled joint limits.
  const Eigen::Vector4d q_mid = [&] {
    Eigen::Vector4d q;
    for (int j = 0; j < kNumJoints; ++j) {
      q(j) = 0.5 * (robot.limits()[j].lower_rad + robot.limits()[j].upper_rad);
    }
    q(0) = 0.0;
    return q;
  }();
  const Eigen::Vector2d tip = (X_WB * robot.tip_pose(q_mid).translation()).head<2>();
  const Eigen::Vector2d e_r = (tip - out.axis_xy_W).normalized();
  const Eigen::Vector2d e_lat(-e_r.y(), e_r.x());
  double half_width = 0.0, core = 0.0;
  for_each_sampled_shape(robot, X_WB, 0.0, [&](const Eigen::Isometry3d& X_WS, const LinkShape& s) {
    const bool body = s.link == LinkId::kBase || s.link == LinkId::kUpper;
    for (const Eigen::Vector3d& c : shape_corners_S(s)) {
      const Eigen::Vector2d p = (X_WS * c).head<2>() - out.axis_xy_W;
      if (body) {
        core = std::max(core, p.norm());
      } else {
        half_width = std::max(half_width, std::abs(p.dot(e_lat)));
      }
    }
  });
  out.band_m = half_width + padding_m;
  out.core_radius_m = core + padding_m;
  return out;
}

std::vector<Eigen::Vector4d> swept_swing_states(const std::vector<Eigen::Vector4d>& waypoints,
                                                double reach_m, double step_m) {
  std::vector<Eigen::Vector4d> out;
  if (waypoints.empty()) return out;
  out.push_back(waypoints.front());
  const double max_angle = reach_m > 0.0 && step_m > 0.0 ? step_m / reach_m : M_PI;
  for (size_t i = 1; i < waypoints.size(); ++i) {
    const Eigen::Vector4d& a = waypoints[i - 1];
    const Eigen::Vector4d& b = waypoints[i];
    const int n = std::max(1, static_cast<int>(std::ceil(std::abs(b(0) - a(0)) / max_angle)));
    for (int k = 1; k <= n; ++k) out.push_back(a + (b - a) * (static_cast<double>(k) / n));
  }
  return out;
}

UnknownSpaceFill unknown_space_voxels(const octomap::OcTree& tree, const Terrain& ground,
                                      const Backhoe& robot, const Eigen::Isometry3d& X_WB,
                                      const UnknownSpaceSpec& spec) {
  UnknownSpaceFill out;
  if (spec.policy == UnknownPolicy::kFree) return out;
  if (spec.policy == UnknownPolicy::kNearArm && !spec.sector) {
    throw std::invalid_argument("unknown space near-arm: no task sector given");
  }
  const double res = tree.getResolution();
  const double half = 0.5 * res;
  const ReachCylinder& vol = spec.volume;
  const VoxelKey lo =
      voxel_key(Eigen::Vector3d(vol.axis_xy_W.x() - vol.radius_m, vol.axis_xy_W.y() - vol.radius_m,
                                std::min(0.0, vol.top_z_m) - res),
                res);
  VoxelKey hi = voxel_key(Eigen::Vector3d(vol.axis_xy_W.x() + vol.radius_m,
                                          vol.axis_xy_W.y() + vol.radius_m, vol.top_z_m),
                          res);
  // Columns start at the ground: the grid's floor is the lowest ground under the cylinder.
  double floor_z = std::numeric_limits<double>::infinity();
  for (int x = lo.x(); x <= hi.x(); ++x) {
    for (int y = lo.y(); y <= hi.y(); ++y) {
      const Eigen::Vector2d c = voxel_center(VoxelKey(x, y, 0), res).head<2>();
      if (vol.contains_xy(c)) floor_z = std::min(floor_z, ground_under(ground, c, half));
    }
  }
  if (!std::isfinite(floor_z) || floor_z > vol.top_z_m) return out;
  VoxelKey lo_z = lo;
  lo_z.z() = voxel_key(Eigen::Vector3d(0, 0, floor_z), res).z();
  VoxelGrid grid(lo_z, hi);
  mark_known(tree, &grid);
  mark_arm(robot, X_WB, spec.arm_free_q, spec.arm_padding_m, res, &grid);
  for (int x = lo_z.x(); x <= hi.x(); ++x) {
    for (int y = lo_z.y(); y <= hi.y(); ++y) {
      const Eigen::Vector2d c = voxel_center(VoxelKey(x, y, 0), res).head<2>();
      if (!vol.contains_xy(c)) continue;
      const double g = ground_under(ground, c, half);
      const bool in_band = spec.policy != UnknownPolicy::kNearArm || spec.sector->contains_xy(c);
      for (int z = lo_z.z(); z <= hi.z(); ++z) {
        if ((z + 1) * res <= g || z * res > vol.top_z_m) continue;
        ++out.volume_cells;
        const uint8_t f = grid.at(VoxelKey(x, y, z));
        if (f & kKnown) continue;
        ++out.unknown_cells;
        if (f & kArm) {
          ++out.arm_free_cells;
        } else if (!in_band) {
          ++out.outside_band_cells;
        } else {
          out.voxels.emplace_back(x, y, z);
        }
      }
    }
  }
  return out;  // x, y, z loops in order: sorted lexicographically
}

}  // namespace backhoe
