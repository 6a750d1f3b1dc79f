#pragma once
/// @file
/// PCL VoxelGrid's downsample (one centroid per occupied leaf) without its sort: the same leaves
/// in the same order and the same centroids, by a stable radix sort of the leaf indices.
#include <Eigen/Core>
#include <vector>

namespace backhoe {

/// The centroid of the points in each occupied leaf of size `leaf_m`, exactly as
/// pcl::VoxelGrid<PointXYZ> (PCL 1.13, no field filter, min_points_per_voxel 0) computes them:
/// leaf (i, j, k) = floor(p * (1 / leaf)) in float, the output ordered by PCL's leaf index
/// i + j * nx + k * nx * ny over the points' bounding box, each centroid the float sum of its
/// points divided by their count. PCL sorts with boost's spreadsort, which is not stable, so its
/// sums run in an unspecified order; here they run in input order, and the centroids agree with
/// PCL's to the rounding of a float sum (a few ulps). One difference: where PCL's 32-bit leaf
/// index would overflow (a box of more than 2^31 leaves) PCL warns and returns the input
/// unchanged; here the index is 64-bit and the cloud is downsampled. Non-finite points are
/// skipped. `leaf_m` must be positive and finite (the caller checks).
std::vector<Eigen::Vector3f> voxel_downsample(const std::vector<Eigen::Vector3f>& points,
                                              float leaf_m);

}  // namespace backhoe
