#pragma once
/// @file
/// Ground-truth voxelisation of triangle meshes: which cubes of a regular grid the surfaces
/// pass through. The grid is OctoMap's at the same resolution (voxel k spans
/// [k * res, (k + 1) * res) on each axis), so these keys compare directly with a map's occupied
/// leaves: map accuracy (precision, recall, IoU) and "oracle" collision maps use them.
#include <Eigen/Core>
#include <vector>

#include "core/scene/scene_mesh.h"

namespace backhoe {

/// Integer voxel index; the voxel spans [key * res, (key + 1) * res) on each axis.
using VoxelKey = Eigen::Vector3i;

/// Voxel of a world point.
VoxelKey voxel_key(const Eigen::Vector3d& p_W, double resolution_m);
/// Centre of a voxel.
Eigen::Vector3d voxel_center(const VoxelKey& key, double resolution_m);
/// Lexicographic order of keys (x, then y, then z): the order of every sorted key list.
bool voxel_key_less(const VoxelKey& a, const VoxelKey& b);

/// Keys of every voxel that a triangle of `meshes` passes through, sorted and unique. Voxels
/// are half-open like OctoMap's keys: a face lying on a boundary belongs to the voxel above.
/// Exact for each triangle (a separating-axis triangle-box test on the candidate voxels of its
/// bounding box). Throws std::invalid_argument for a resolution that is not positive and finite.
std::vector<VoxelKey> surface_voxels(const std::vector<TriangleMesh>& meshes, double resolution_m);

/// True when the triangle (a, b, c) intersects the axis-aligned box centre `c_box`, half-size
/// `half` (Akenine-Moeller, "Fast 3D triangle-box overlap testing", JGT 6(1), 2001).
bool triangle_box_overlap(const Eigen::Vector3d& c_box, const Eigen::Vector3d& half,
                          const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                          const Eigen::Vector3d& c);

}  // namespace backhoe
