#include "core/collision/octree_world.h"

#include "core/collision/fcl_scene_world.h"
#include "core/collision/obstacle_field.h"

#include <fcl/fcl.h>
#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "core/collision/fcl_shape_queries.h"

namespace backhoe {
namespace {

int floor_div(int a, int b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

std::vector<VoxelKey> coarsen(const std::vector<VoxelKey>& keys, int factor) {
  std::vector<VoxelKey> out;
  out.reserve(keys.size());
  for (const VoxelKey& k : keys) {
    out.emplace_back(floor_div(k.x(), factor), floor_div(k.y(), factor), floor_div(k.z(), factor));
  }
  sort_unique(&out);
  return out;
}

}  // namespace

struct OctreeWorld::Impl {
  struct Map {
    std::string name;  // "map", "unknown" or "terrain"
    bool terrain = false;
    std::shared_ptr<octomap::OcTree> tree;
    std::shared_ptr<fcl::OcTreed> geometry;
    Eigen::AlignedBox3d bounds_W;  // of the occupied voxels
  };
  explicit Impl(const Backhoe& robot) : queries(robot) {}

  double resolution = 0.1;
  size_t voxels = 0;
  VoxelMap source;  // the map as given, for the obstacle field
  std::vector<Map> maps;
  collision_internal::FclShapeQueries queries;  // the robot's shapes against the maps

  void add_map(const std::vector<VoxelKey>& keys, const std::string& name, bool terrain) {
    if (keys.empty()) return;
    Map map;
    map.name = name;
    map.terrain = terrain;
    map.tree = std::make_shared<octomap::OcTree>(resolution);
    fill_octree(keys, map.tree.get());
    map.geometry =
        std::make_shared<fcl::OcTreed>(std::static_pointer_cast<const octomap::OcTree>(map.tree));
    map.geometry->computeLocalAABB();
    for (const VoxelKey& k : keys) {
      map.bounds_W.extend(k.cast<double>() * resolution);
      map.bounds_W.extend((k.cast<double>().array() + 1.0).matrix() * resolution);
    }
    queries.add_obstacle({map.name, map.terrain, map.geometry.get(), map.bounds_W});
    maps.push_back(std::move(map));
  }

  void build(const VoxelMap& map, const OctreeWorldOptions& options) {
    if (options.depth < 1 || options.depth > 16) {
      throw std::invalid_argument("OctreeWorld: depth " + std::to_string(options.depth) +
                                  ", expected 1 .. 16");
    }
    if (!(map.resolution_m > 0.0) || !std::isfinite(map.resolution_m)) {
      throw std::invalid_argument("OctreeWorld: map resolution " +
                                  std::to_string(map.resolution_m) +
                                  " m, expected a positive length");
    }
    const int factor = 1 << (16 - options.depth);
    resolution = map.resolution_m * factor;
    std::vector<VoxelKey> occupied = coarsen(map.occupied, factor);
    std::vector<VoxelKey> terrain = coarsen(map.terrain, factor);
    std::vector<VoxelKey> others_fine;
    {
      std::vector<VoxelKey> all = map.occupied, labels = map.terrain;
      sort_unique(&all);
      sort_unique(&labels);
      std::set_difference(all.begin(), all.end(), labels.begin(), labels.end(),
                          std::back_inserter(others_fine), voxel_key_less);
    }
    const std::vector<VoxelKey> others = coarsen(others_fine, factor);
    // The unknown cells a policy added go in their own tree, so contacts name them; a coarse
    // voxel holding a seen obstacle stays "map".
    std::vector<VoxelKey> unknown_fine, seen_fine;
    {
      std::vector<VoxelKey> unknown = map.unknown;
      sort_unique(&unknown);
      std::set_intersection(others_fine.begin(), others_fine.end(), unknown.begin(), unknown.end(),
                            std::back_inserter(unknown_fine), voxel_key_less);
      std::set_difference(others_fine.begin(), others_fine.end(), unknown.begin(), unknown.end(),
                          std::back_inserter(seen_fine), voxel_key_less);
    }
    const std::vector<VoxelKey> seen = coarsen(seen_fine, factor);
    std::vector<VoxelKey> unknown_only;
    {
      const std::vector<VoxelKey> unknown = coarsen(unknown_fine, factor);
      std::set_difference(unknown.begin(), unknown.end(), seen.begin(), seen.end(),
                          std::back_inserter(unknown_only), voxel_key_less);
    }
    // A coarse voxel holding anything but terrain stays forbidden for the bucket.
    std::vector<VoxelKey> terrain_only;
    std::set_difference(terrain.begin(), terrain.end(), others.begin(), others.end(),
                        std::back_inserter(terrain_only), voxel_key_less);
    voxels = occupied.size();
    add_map(seen, "map", false);
    add_map(unknown_only, "unknown", false);
    add_map(terrain_only, "terrain", true);
  }
};

OctreeWorld::OctreeWorld(const Backhoe& robot, const Eigen::Isometry3d& X_WB, const VoxelMap& map,
                         const OctreeWorldOptions& options)
    : CollisionWorld(robot, X_WB), impl_(std::make_unique<Impl>(robot)) {
  impl_->build(map, options);
  impl_->source = map;
  sort_unique(&impl_->source.occupied);
}

OctreeWorld::OctreeWorld(const Backhoe& robot, const Eigen::Isometry3d& X_WB,
                         const octomap::OcTree& tree, const std::vector<VoxelKey>& terrain,
                         const OctreeWorldOptions& options)
    : OctreeWorld(robot, X_WB, voxel_map_from_octree(tree, terrain), options) {}

OctreeWorld::~OctreeWorld() = default;

double OctreeWorld::query_resolution_m() const { return impl_->resolution; }
size_t OctreeWorld::num_voxels() const { return impl_->voxels; }

bool OctreeWorld::do_is_valid(const Eigen::Vector4d& q, const ContactAllowance& allow) const {
  return impl_->queries.is_valid(impl_->queries.shape_poses(robot(), X_WB(), q), allow);
}

void OctreeWorld::do_check(const Eigen::Vector4d& q, const ContactAllowance& allow,
                           CollisionResult* out) const {
  impl_->queries.check(impl_->queries.shape_poses(robot(), X_WB(), q), allow, out);
}

double OctreeWorld::do_clearance(const Eigen::Vector4d& q, const ContactAllowance& allow) const {
  return impl_->queries.clearance(impl_->queries.shape_poses(robot(), X_WB(), q), allow);
}

PointProximity OctreeWorld::do_nearest_obstacle(const Eigen::Vector3d& p_W) const {
  // Directly on OctoMap: occupied leaves in a box around p that grows until the nearest one
  // found is closer than the box's half size (then nothing outside the box can be nearer).
  PointProximity out;
  out.distance_m = std::numeric_limits<double>::infinity();
  for (const Impl::Map& map : impl_->maps) {
    const Eigen::Vector3d lo = map.bounds_W.min(), hi = map.bounds_W.max();
    const double to_box = (p_W - p_W.cwiseMax(lo).cwiseMin(hi)).norm();
    const double extent = (hi - lo).norm();
    for (double half = to_box + 2.0 * impl_->resolution;; half *= 2.0) {
      const Eigen::Vector3d qlo = (p_W.array() - half).matrix().cwiseMax(lo);
      const Eigen::Vector3d qhi = (p_W.array() + half).matrix().cwiseMin(hi);
      double best = std::numeric_limits<double>::infinity();
      Eigen::Vector3d best_point = Eigen::Vector3d::Zero();
      const octomap::point3d bmin(static_cast<float>(qlo.x()), static_cast<float>(qlo.y()),
                                  static_cast<float>(qlo.z()));
      const octomap::point3d bmax(static_cast<float>(qhi.x()), static_cast<float>(qhi.y()),
                                  static_cast<float>(qhi.z()));
      for (auto it = map.tree->begin_leafs_bbx(bmin, bmax), end = map.tree->end_leafs_bbx();
           it != end; ++it) {
        if (!map.tree->isNodeOccupied(*it)) continue;
        const Eigen::Vector3d c(it.getX(), it.getY(), it.getZ());
        const double h = 0.5 * it.getSize();
        const Eigen::Vector3d c_lo = c.array() - h, c_hi = c.array() + h;
        const Eigen::Vector3d nearest = p_W.cwiseMax(c_lo).cwiseMin(c_hi);
        const double d = (p_W - nearest).norm();
        if (d < best) {
          best = d;
          best_point = nearest;
        }
      }
      if (best <= half || half > to_box + extent) {
        if (best < out.distance_m) {
          out.distance_m = best;
          out.nearest_W = best_point;
          out.object = map.name;
        }
        break;
      }
    }
  }
  if (std::isfinite(out.distance_m)) {
    const Eigen::Vector3d away = p_W - out.nearest_W;
    out.gradient_W =
        away.norm() > 1e-9 ? Eigen::Vector3d(away.normalized()) : Eigen::Vector3d::Zero();
  }
  return out;
}

std::shared_ptr<const ObstacleField> OctreeWorld::do_make_obstacle_field() const {
  return std::make_shared<const ObstacleField>(
      crop_to_reach(impl_->source, robot(), X_WB(), FclSceneWorld::kObstacleFieldMargin));
}

}  // namespace backhoe
