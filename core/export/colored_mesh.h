#pragma once
/// @file
/// Vertex-coloured triangle meshes for export, and the builders of the failure layers: scene
/// meshes, voxel sets as one merged surface (only the faces no other voxel of the set covers),
/// tubes along polylines, markers at points. Every mesh is in the world frame W (z up) [m].
///
/// Meshes carry no normals: viewers shade them flat (three.js does so for a glTF primitive without
/// normals), which is what voxels, boxes and tubes want.
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "core/scene/scene_mesh.h"
#include "core/scene/voxelize.h"

namespace backhoe {

/// Linear RGBA in [0, 1].
using Rgba = Eigen::Vector4f;

/// A triangle mesh with one colour per vertex, in W [m].
struct ColoredMesh {
  std::string name;  ///< layer name: lower case, digits and '_' (a glTF node name and a file stem)
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Rgba> colors;  ///< one per vertex
  std::vector<Eigen::Vector3i> triangles;

  bool empty() const { return triangles.empty(); }
  /// Axis-aligned bounds of the vertices; empty box for an empty mesh.
  Eigen::AlignedBox3d bounds() const;
  /// Appends a scene mesh, every vertex in `color`.
  void append(const TriangleMesh& mesh, const Rgba& color);
  /// Appends another coloured mesh (indices shifted).
  void append(const ColoredMesh& other);
};

/// The surface of a set of voxels on OctoMap's grid (core/scene/voxelize.h): for every voxel,
/// the faces whose neighbour across the face is not in `keys`, two triangles each, counter-
/// clockwise seen from outside. `colors[i]` colours voxel `keys[i]`; vertices are shared between
/// faces of voxels of the same colour. Throws std::invalid_argument if the sizes differ or the
/// resolution is not positive.
ColoredMesh voxel_surface(const std::vector<VoxelKey>& keys, const std::vector<Rgba>& colors,
                          double resolution_m, const std::string& name);

/// A tube of `radius_m` along the polyline `points` (W), `sides` facets around, with a ring of
/// vertices at every point coloured `colors[i]` (so a colour marks where something happened along
/// the path), closed by caps. Consecutive duplicate points are skipped. Fewer than two distinct
/// points give an empty mesh. Throws std::invalid_argument for a radius that is not positive or
/// sizes that differ.
ColoredMesh tube_mesh(const std::vector<Eigen::Vector3d>& points, const std::vector<Rgba>& colors,
                      double radius_m, const std::string& name, int sides = 8);

/// An octahedron of circumradius `radius_m` at every point (cheap markers for particles and
/// contact points), coloured `colors[i]`. Throws std::invalid_argument as tube_mesh.
ColoredMesh point_markers(const std::vector<Eigen::Vector3d>& points,
                          const std::vector<Rgba>& colors, double radius_m,
                          const std::string& name);

}  // namespace backhoe
