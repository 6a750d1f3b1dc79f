#pragma once
/// @file
/// Semantics the task planner aims at, found in the fused cloud with PCL's segmentation (RANSAC
/// planes, Euclidean clustering): the ground plane, the truck bed (floor plane, walls, rim) and
/// the top of each soil pile or the floor of each trench, each with its error against the scene
/// file so a report shows how far "perceived" is from "true".
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "core/perception/sensors.h"
#include "core/scene/scene.h"

namespace backhoe {

struct SemanticsSettings {
  double plane_distance_m = 0.08;  ///< RANSAC inlier distance
  double plane_angle_rad = 0.17;   ///< allowed tilt of a "horizontal" / "vertical" plane (~10 deg)
  double cluster_tolerance_m = 0.3;
  int min_cluster_points = 20;
  double feature_height_m = 0.15;  ///< above / below the ground plane to count as pile / trench
  double search_radius_m = 4.0;    ///< a cluster is matched to a scene object this close to it
};

/// A plane n . p + d = 0 (n unit) and its inliers.
struct PlaneEstimate {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double offset = 0.0;
  size_t inliers = 0;
  Eigen::Vector3d centroid_W = Eigen::Vector3d::Zero();
};

struct TruckEstimate {
  bool found = false;
  size_t points = 0;
  std::optional<PlaneEstimate> floor;  ///< the bed floor, when the sensors see into the bed
  std::vector<PlaneEstimate> walls;    ///< vertical planes of the bed walls and cab front
  double rim_height_m = 0.0;           ///< highest point of the bed walls seen
  double rim_height_error_m = 0.0;     ///< perceived - true (floor height + wall height)
  double floor_height_error_m = 0.0;   ///< perceived - true, when the floor was found
  Eigen::Vector2d center_xy = Eigen::Vector2d::Zero();  ///< centroid of the bed-region points
  double center_error_m = 0.0;  ///< horizontal distance to the true bed centre
};

struct TerrainFeatureEstimate {
  std::string name;  ///< the scene's pile or trench
  bool found = false;
  size_t points = 0;
  /// Pile: its highest point seen. Trench: the centroid of its floor points.
  Eigen::Vector3d point_W = Eigen::Vector3d::Zero();
  double error_m = 0.0;  ///< distance to the scene's "<name>.top" / "<name>.center" anchor
};

struct SceneSemantics {
  std::optional<PlaneEstimate> ground;
  double ground_height_error_m = 0.0;  ///< perceived - scene base height, at the ground centroid
  TruckEstimate truck;
  std::vector<TerrainFeatureEstimate> piles, trenches;
  std::vector<std::string> warnings;
};

/// Segments the fused (self-filtered) cloud. The scene is used only to name what was found and
/// to measure the errors; an empty cloud gives nothing found and a warning.
SceneSemantics extract_semantics(const FusedCloud& cloud, const Scene& scene,
                                 const SemanticsSettings& settings = {});

}  // namespace backhoe
