#pragma once
/// @file
/// Semantics the task planner aims at, found in the fused cloud with PCL's segmentation (RANSAC
/// planes, Euclidean clustering) and fits to the segments: the ground plane, the truck (its pose
/// from its visible faces, its rim from their top edge), the apex of each soil pile (a concave
/// quadric fitted to the pile's cap) and the footprint and floor of each trench, each with its
/// error against the scene file so a report shows how far "perceived" is from "true".
///
/// What the scene file gives the estimator (the operator's knowledge of the site, not poses):
/// which objects exist and, as a coarse prior, where to look for each (a segment is matched to an
/// object within `search_radius_m` of the scene's position); the truck's type dimensions (bed
/// length and width, wall height, cab length: a fleet catalogue), since from the machine only the
/// truck's near face is seen; which end of a trench is its "start". Positions, heights, the
/// truck's yaw and rim height come from the cloud.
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
  double rim_height_m = 0.0;           ///< top edge of the bed's visible wall faces
  double yaw_rad = 0.0;                ///< of the truck frame K (x towards the cab) in W
  double yaw_error_rad = 0.0;          ///< perceived - true, wrapped to (-pi, pi]
  double rim_height_error_m = 0.0;     ///< perceived - true (floor height + wall height)
  double floor_height_error_m = 0.0;   ///< perceived - true, when the floor was found
  Eigen::Vector2d center_xy = Eigen::Vector2d::Zero();  ///< bed centre: seen face + the type's size
  double center_error_m = 0.0;  ///< horizontal distance to the true bed centre
};

struct TerrainFeatureEstimate {
  std::string name;  ///< the scene's pile or trench
  bool found = false;
  size_t points = 0;
  /// Pile: the apex of the quadric fitted to its cap. Trench: its footprint's centre on its
  /// floor plane.
  Eigen::Vector3d point_W = Eigen::Vector3d::Zero();
  double error_m = 0.0;  ///< distance to the scene's "<name>.top" / "<name>.center" anchor
};

/// One scene anchor (Scene::anchor_point's names) located from the cloud, with the truth.
struct PerceivedAnchor {
  std::string name;  ///< "pile.top", "truck.rim_center", "trench.end", ...
  Eigen::Vector3d point_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d truth_W = Eigen::Vector3d::Zero();  ///< the scene's anchor_point (scoring only)
  double error_m() const { return (point_W - truth_W).norm(); }
};

struct SceneSemantics {
  std::optional<PlaneEstimate> ground;
  double ground_height_error_m = 0.0;  ///< perceived - scene base height, at the ground centroid
  TruckEstimate truck;
  std::vector<TerrainFeatureEstimate> piles, trenches;
  /// Every anchor of a found object: "<pile>.top" / ".base", "<trench>.start" / ".end" /
  /// ".center", "<truck>.rim_center" / ".bed_center" / ".cab_top".
  std::vector<PerceivedAnchor> anchors;
  std::vector<std::string> warnings;
  /// The anchor called `name`, or nullptr when its object was not found.
  const PerceivedAnchor* anchor(const std::string& name) const;
};

/// Segments the fused (self-filtered) cloud. The scene is used only to name what was found and
/// to measure the errors; an empty cloud gives nothing found and a warning.
SceneSemantics extract_semantics(const FusedCloud& cloud, const Scene& scene,
                                 const SemanticsSettings& settings = {});

}  // namespace backhoe
