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
///  - perceived maps: terrain_voxels_near_surface() labels the occupied voxels that reach down to
///    within `band_m` of the site's surveyed terrain surface (Scene::terrain) under them,
///    optionally only inside dig zones (the run labels the task's dig zones only, so the bucket
///    may touch perceived soil where it digs and nowhere else). A truck or obstacle voxel that
///    near the ground would be allowed, so keep the band small (a voxel) or give the zones.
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
  /// Subset of `occupied` no sensor saw, made obstacles by an unknown-space policy
  /// (core/perception/unknown_space.h); the backends name contacts with them "unknown" (those
  /// labelled terrain stay "terrain").
  std::vector<VoxelKey> unknown;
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

/// Occupied voxels of `occupied` (resolution `resolution_m`) whose bottom face lies at most
/// `band_m` above the highest terrain surface under the voxel (sampled at its corners, edge
/// midpoints and centre), and whose centre is inside one of `zones_W` when any are given: the
/// dig allowance for a map without labels (see the file comment). The voxel's whole footprint
/// counts because a perceived surface point may lie anywhere in its voxel, on a pile's flank up
/// to slope x half a diagonal higher than under the centre. Throws std::invalid_argument for a
/// negative band.
std::vector<VoxelKey> terrain_voxels_near_surface(
    const std::vector<VoxelKey>& occupied, double resolution_m, const Terrain& terrain,
    double band_m, const std::vector<Eigen::AlignedBox3d>& zones_W = {});

/// Marks `keys` occupied (clamping maximum) in `tree`, whose resolution is the keys' grid; prunes.
void fill_octree(const std::vector<VoxelKey>& keys, octomap::OcTree* tree);

/// Sorts and removes duplicates (lexicographic x, y, z).
void sort_unique(std::vector<VoxelKey>* keys);

}  // namespace backhoe
