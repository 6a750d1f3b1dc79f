#pragma once
/// @file
/// The one place that turns a scene into ground-truth triangle meshes. Sensors (ray casting),
/// collision (FCL), physics (Bullet) and mesh export all use these, so they see the same world.
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "core/scene/scene.h"

namespace backhoe {

/// A triangle mesh in the world frame. Triangles are counter-clockwise seen from outside.
struct TriangleMesh {
  std::string name;      ///< scene object name ("terrain", "truck", the obstacle's name)
  std::string category;  ///< "terrain", "truck" or the obstacle's category
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
  /// Axis-aligned bounds of the vertices (min, max); zero for an empty mesh.
  Eigen::AlignedBox3d bounds() const;
  /// Appends another mesh's geometry (indices shifted).
  void append(const TriangleMesh& other);
};

/// Closed box of full extents `size` centred at the origin of X_WS.
TriangleMesh box_mesh(const Eigen::Vector3d& size, const Eigen::Isometry3d& X_WS);
/// Closed cylinder of `radius` and `length` along the z axis of X_WS, centred on its origin.
TriangleMesh cylinder_mesh(double radius, double length, const Eigen::Isometry3d& X_WS,
                           int segments = 24);
/// Closed UV sphere.
TriangleMesh sphere_mesh(double radius, const Eigen::Isometry3d& X_WS, int segments = 16);

/// The terrain heightfield as a triangulated surface (two triangles per grid cell), closed by
/// a skirt down to `terrain.base_height_m - skirt_depth_m` so it is a solid for collision (or
/// `skirt_depth_m` below the lowest sample when a trench reaches deeper than the base height).
/// Throws std::invalid_argument for skirt_depth_m <= 0.
TriangleMesh terrain_mesh(const Terrain& terrain, double skirt_depth_m = 1.0);
/// The truck: bed floor, four walls, chassis and cab, as one mesh.
TriangleMesh truck_mesh(const Truck& truck);
TriangleMesh obstacle_mesh(const Obstacle& obstacle);

/// Every object of the scene: terrain first, then the truck (if any), then obstacles, each at its
/// start pose (a moving obstacle where it stands before its motion starts).
std::vector<TriangleMesh> scene_meshes(const Scene& scene);
/// scene_meshes without the moving obstacles (Obstacle::moves): what stays put.
std::vector<TriangleMesh> static_scene_meshes(const Scene& scene);
/// The moving obstacles' meshes where each is at task time t_s (obstacle_pose_at), in scene
/// order; empty for a scene without moving obstacles.
std::vector<TriangleMesh> moving_obstacle_meshes(const Scene& scene, double t_s);

}  // namespace backhoe
