#pragma once
/// @file
/// The occupancy map the octree and distance-field backends are built from: occupied voxels on
/// OctoMap's grid (voxel k spans [k * res, (k + 1) * res) on each axis, core/scene/voxelize.h) and
/// the subset labelled terrain.
///
/// Dig allowance in a map. A map has no object labels, so "the bucket may touch the terrain" needs
/// a label set: `terrain` holds the voxels the bucket may touch during a dig phase; every other
/// occupied voxel stays forbidden. Two ways to make it:
///  - oracle maps (tests, benchmarks): the voxels the scene's terrain mesh passes through and no
///    other object's mesh does (a voxel shared by the truck and the ground stays forbidden);
///  - perceived maps: terrain_voxels_near_surface() labels the occupied voxels whose centre is at
///    most `band_m` above the site's surveyed terrain surface (Scene::terrain), optionally only
///    inside a dig-zone box. A truck or obstacle voxel within the band would be allowed, so keep
///    the band small (a voxel or two) or give the dig zone.
#include <Eigen/Geometry>
#include <optional>
#include <vector>

#include "core/scene/scene.h"
#include "core/scene/scene_mesh.h"
#include "core/scene/voxelize.h"

namespace octomap {
class OcTree;
}

namespace backhoe {

struct VoxelMap {
  double resolution_m = 0.1;
  std::vector<VoxelKey> occupied;  ///< every occupied voxel, sorted and unique (terrain included)
  std::vector<VoxelKey> terrain;   ///< subset of `occupied` the bucket may touch when digging
};

/// Ground-truth map of meshes: surface_voxels() of every mesh; meshes of category "terrain" give
/// the terrain labels. Throws std::invalid_argument for a resolution that is not positive.
VoxelMap oracle_voxel_map(const std::vector<TriangleMesh>& meshes, double resolution_m);
/// Same for a scene's meshes (scene_meshes()).
VoxelMap oracle_voxel_map(const Scene& scene, double resolution_m);

/// The occupied leaves of an OctoMap tree (OcTree::isNodeOccupied), pruned leaves expanded to
/// voxels of the tree's resolution, with the given terrain labels (keys on the same grid; those not
/// occupied in the tree are dropped).
VoxelMap voxel_map_from_octree(const octomap::OcTree& tree,
                               const std::vector<VoxelKey>& terrain = {});

/// Occupied voxels of `occupied` (resolution `resolution_m`) whose centre is at most `band_m`
/// above the terrain surface, and inside `dig_zone_W` when given: the dig allowance for a map
/// without labels (see the file comment). Throws std::invalid_argument for a negative band.
std::vector<VoxelKey> terrain_voxels_near_surface(
    const std::vector<VoxelKey>& occupied, double resolution_m, const Terrain& terrain,
    double band_m, const std::optional<Eigen::AlignedBox3d>& dig_zone_W = std::nullopt);

/// Marks `keys` occupied (clamping maximum) in `tree`, whose resolution is the keys' grid; prunes.
void fill_octree(const std::vector<VoxelKey>& keys, octomap::OcTree* tree);

/// Sorts and removes duplicates (lexicographic x, y, z).
void sort_unique(std::vector<VoxelKey>* keys);

}  // namespace backhoe
