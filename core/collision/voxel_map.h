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
///  - perceived maps: perceived_soil_voxels() labels, inside the task's dig zones only, the
///    occupied voxels the site's terrain surface (the heightfield its mesh is made of) explains
///    within each voxel's measurement tolerance (its sensors' range noise), except those under or
///    beside something standing on the ground there (a pole, a truck wall, a worker): the bucket
///    may touch perceived soil where it digs, as it may touch the terrain on the exact scene, and
///    nothing else. terrain_voxels_near_surface() is the older rule (a fixed band over the
///    analytic surface, no standing-object test), kept for oracle maps and benchmarks.
#include <Eigen/Geometry>
#include <optional>
#include <utility>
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

/// How far the measured contents of a voxel may lie from the surface they measured, per voxel
/// key [m] (core/perception's voxel_measurement_tolerances: a multiple of its sensors' range
/// sigma at the range of its farthest point). A key may repeat; its largest value counts.
using VoxelTolerances = std::vector<std::pair<VoxelKey, double>>;

/// The soil of a perceived map the bucket may touch: the dig allowance of the exact scene (the
/// bucket may touch the terrain, nothing else) on a map without labels. Of `occupied`
/// (resolution `resolution_m`, keys on OctoMap's grid), the voxels whose centre is inside one of
/// `zones_W` and which
///  - the terrain explains: the voxel's bottom lies at most t above the highest sample of
///    `surface` over its footprint grown by t on each side, t its tolerance (`tolerances`, 0 for
///    a voxel without one, e.g. unseen space an unknown-space policy filled): a point measured
///    within t of the surface, on a steep wall up to t off sideways, or below it (soil dug or
///    not seen). The highest sample of each cell bounds the cell's mesh (its triangles) and
///    the sensors, Bullet and the exact scene all see that mesh, not the analytic terrain;
///  - stand under or beside no object: an object's foot is a seen voxel (not in `unseen`) the
///    terrain does not explain, with the voxel above it occupied too (one voxel alone is
///    noise), lying one or two voxels above such a soil voxel in its column or a neighbouring
///    one. No soil is labelled in the columns within 1 + ceil(t_foot / resolution) of a foot
///    (the object's foot perceived up to t_foot sideways): the ground a pole stands on and its
///    lowest voxels stay obstacles, as the exact scene forbids the bucket the pole there.
/// Sorted. Throws std::invalid_argument for a resolution that is not positive, an empty
/// `surface` or a negative or non-finite tolerance.
std::vector<VoxelKey> perceived_soil_voxels(const std::vector<VoxelKey>& occupied,
                                            double resolution_m, const Heightfield& surface,
                                            const std::vector<Eigen::AlignedBox3d>& zones_W,
                                            const VoxelTolerances& tolerances = {},
                                            const std::vector<VoxelKey>& unseen = {});

/// Marks `keys` occupied (clamping maximum) in `tree`, whose resolution is the keys' grid; prunes.
void fill_octree(const std::vector<VoxelKey>& keys, octomap::OcTree* tree);

/// Sorts and removes duplicates (lexicographic x, y, z).
void sort_unique(std::vector<VoxelKey>* keys);

}  // namespace backhoe
