#pragma once
/// @file
/// Internal to core/sim: the bucket as a container, from the bucket link's collision plates.
/// The x-z profile is the convex hull of the plates' corners (bucket link frame L); the mouth is
/// the open side, facing -z of L as both shipped URDFs document.
#include <Eigen/Core>
#include <vector>

#include "core/robot/backhoe.h"

namespace backhoe::sim_internal {

struct BucketGeometry {
  /// Counter-clockwise convex hull, in the (x, z) plane of L [m], of the corners of the floor, back
  /// and lip plates' mid-surfaces (the side plates give the width).
  std::vector<Eigen::Vector2d> hull_xz;
  /// The same hull extended by `heap_m` towards the mouth (-z): soil heaped above the mouth.
  std::vector<Eigen::Vector2d> heaped_hull_xz;
  double half_width_outer_m = 0.0;  ///< |y| of the side plates' outer faces
  double half_width_inner_m = 0.0;  ///< |y| of their inner faces
  double plate_thickness_m = 0.0;   ///< thinnest plate dimension
  double struck_volume_m3 = 0.0;    ///< hull area times inner width
};

BucketGeometry bucket_geometry(const Backhoe& robot, double heap_m = 0.4);
/// Convex hull (Andrew's monotone chain), counter-clockwise, no collinear points.
std::vector<Eigen::Vector2d> convex_hull(std::vector<Eigen::Vector2d> points);
/// Signed distance from p to the boundary of a counter-clockwise convex polygon: positive inside.
double inside_distance(const std::vector<Eigen::Vector2d>& polygon, const Eigen::Vector2d& p);
double polygon_area(const std::vector<Eigen::Vector2d>& polygon);

}  // namespace backhoe::sim_internal
