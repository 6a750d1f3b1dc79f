#pragma once
/// @file
/// A conservative sphere approximation of the robot's link shapes for the fast checker.
///
/// Every shape (Backhoe::collision_shapes(): box, cylinder, sphere) is covered in three levels:
/// one bounding sphere per shape, the shape split into blocks of at most `max_block_m` per side
/// (one bounding sphere each), every block split into cells of at most `max_leaf_m` per side whose
/// circumscribed spheres are the leaves. Each level covers the shape's whole volume (not only its
/// surface), so "every leaf free" implies "the shape is free" for both the environment and self
/// collision, and "a block sphere free" lets the checker skip the block's leaves. Leaves of a
/// cylinder's bounding box that miss the cylinder are dropped. Leaf centres are stored as a
/// structure of arrays (x, y, z, r), contiguous per block, in the link frame [m].
#include <Eigen/Core>
#include <vector>

#include "core/robot/backhoe.h"

namespace backhoe {

struct SphereModelOptions {
  double max_leaf_m = 0.15;  ///< leaf cell edge bound; the padding is at most its half diagonal
  double max_block_m = 0.8;  ///< block edge bound (middle level)
};

struct SphereModel {
  struct Node {  ///< a shape or a block: bounding sphere and the range of children
    LinkId link = LinkId::kBase;
    Eigen::Vector3f c_L = Eigen::Vector3f::Zero();  ///< centre in the link frame [m]
    float radius = 0.0f;                            ///< [m]
    int first = 0;  ///< shape: first block index; block: first leaf index
    int count = 0;
  };
  std::vector<Node> shapes;  ///< one per LinkShape, in the robot's order
  std::vector<Node> blocks;
  // Leaves, structure of arrays, in the link frame of their shape.
  std::vector<float> x, y, z, r;
  std::vector<int> leaf_shape;  ///< index into `shapes` of every leaf

  size_t num_leaves() const { return r.size(); }
};

/// Builds the three-level cover. Throws std::invalid_argument for a non-positive or non-finite
/// bound, or a shape with a non-positive size.
SphereModel make_sphere_model(const std::vector<LinkShape>& shapes,
                              const SphereModelOptions& options = {});

}  // namespace backhoe
