#pragma once
/// @file
/// A conservative sphere hierarchy of the robot's link shapes for the fast checker.
///
/// Every shape (Backhoe::collision_shapes(): box, cylinder, sphere) is covered by a binary tree
/// of spheres: the root circumscribes the shape, every node circumscribes a box cell of the
/// shape (its bounding box for a cylinder), and a node's two children are the halves of its
/// cell split across the cell's longest side, down to leaves whose cells are at most
/// `max_leaf_m` per side. Each level covers the shape's whole volume (not only its surface), so
/// "every leaf free" implies "the shape is free" for both the environment and self collision,
/// and "a node free" lets the checker skip the node's subtree. Cells of a cylinder's bounding box
/// that miss the cylinder are dropped; a sphere shape is one exact leaf. Near an obstacle only
/// the cells near it are refined, so a check costs a few lookups per shape in the open and
/// about the leaves within the padding of a surface next to one.
///
/// Nodes are stored as a structure of arrays (x, y, z, r) in the link frame [m], depth first
/// (a node's subtree is contiguous, its first child right after it).
#include <Eigen/Core>
#include <vector>

#include "core/robot/backhoe.h"

namespace backhoe {

struct SphereModelOptions {
  double max_leaf_m = 0.1;  ///< leaf cell edge bound; the padding is at most its half diagonal
};

struct SphereModel {
  struct Shape {
    LinkId link = LinkId::kBase;
    int root = 0;  ///< index of the shape's root node
    int end = 0;   ///< one past the shape's last node (the subtree is [root, end))
  };
  std::vector<Shape> shapes;  ///< one per LinkShape, in the robot's order
  // Nodes, structure of arrays, in the link frame of their shape, depth first.
  std::vector<float> x, y, z, r;
  /// One past the node's subtree: the next node to visit when the node is free. A leaf's
  /// `skip` is its own index + 1.
  std::vector<int> skip;
  std::vector<int> node_shape;  ///< index into `shapes` of every node
  /// 1 when the node's centre lies inside its shape (every box cell's does; a cylinder's
  /// bounding-box cell's may not): a contact found near it is the shape's.
  std::vector<char> inside;

  size_t num_nodes() const { return r.size(); }
  bool is_leaf(int node) const { return skip[node] == node + 1; }
  size_t num_leaves() const;
};

/// Builds the hierarchy. Throws std::invalid_argument for a non-positive or non-finite bound,
/// or a shape with a non-positive size.
SphereModel make_sphere_model(const std::vector<LinkShape>& shapes,
                              const SphereModelOptions& options = {});

}  // namespace backhoe
