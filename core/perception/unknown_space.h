#pragma once
/// @file
/// Unknown space of a perceived map as a policy (issue 20): what the planners' map makes of the
/// cells no ray has reached. An OctoMap tree holds three states (OcTree::search: no node is
/// unknown); the map backends see only occupied voxels, so without a policy unknown is free.
/// The policies (definitions and their reasons in core/perception/README.md, "Unknown space"):
///  - free: unknown is free (the default; the map as before);
///  - occupied: unknown cells of the mapped volume (ReachCylinder: where any part of the arm can
///    be, from the ground up) are obstacles, except the arm's own volume over the scan (the
///    arm was there, and the self filter clears its padding at every frame);
///  - near-arm: the same, only within the task's swing sector (TaskSector: the swing angles the
///    task's way-points span, widened by the arm's half-width and the self filter's padding).
/// The ground under the surveyed terrain surface is not part of the volume (the soil the bucket
/// digs is labelled terrain by the runner, as perceived soil is).
#include <Eigen/Geometry>
#include <optional>
#include <vector>

#include "core/perception/unknown_policy.h"
#include "core/robot/backhoe.h"
#include "core/scene/scene.h"
#include "core/scene/voxelize.h"

namespace octomap {
class OcTree;
}

namespace backhoe {

/// The mapped volume: a vertical cylinder about the swing axis (W) holding every point any
/// collision shape of the arm reaches over its joint limits, from the ground up to the highest
/// such point. Computed by sampling the joint limits (17 values per joint, ends included) and
/// taking every shape's corners (a cylinder's or sphere's bounding box), grown by `margin_m`.
struct ReachCylinder {
  Eigen::Vector2d axis_xy_W = Eigen::Vector2d::Zero();  ///< the swing axis' (x, y) in W [m]
  double radius_m = 0.0;                                ///< from the swing axis, horizontally [m]
  double top_z_m = 0.0;                                 ///< the highest point [m]
  bool contains_xy(const Eigen::Vector2d& p_xy_W) const {
    return (p_xy_W - axis_xy_W).norm() <= radius_m;
  }
};
/// Throws std::invalid_argument for a negative or non-finite margin.
ReachCylinder reach_cylinder(const Backhoe& robot, const Eigen::Isometry3d& X_WB, double margin_m);

/// near-arm's band: the planar wedge about the swing axis between the swing directions
/// `from_rad` and `to_rad` (from <= to, angles of W's x-y plane about the axis, unwrapped; a
/// span of 2 pi or more is every direction), grown by `band_m` horizontally, and the disc of
/// `core_radius_m` about the axis (the machine's own body, whose tail swings opposite the arm).
struct TaskSector {
  Eigen::Vector2d axis_xy_W = Eigen::Vector2d::Zero();
  double from_rad = 0.0, to_rad = 0.0;
  double band_m = 0.0;
  double core_radius_m = 0.0;
  /// Horizontal distance of p from the wedge [m] (0 inside).
  double distance_m(const Eigen::Vector2d& p_xy_W) const;
  bool contains_xy(const Eigen::Vector2d& p_xy_W) const {
    return distance_m(p_xy_W) <= band_m || (p_xy_W - axis_xy_W).norm() <= core_radius_m;
  }
};
/// The sector of the task's way-points: the direction about the swing axis of each of
/// `points_W` (the start tip, every via point and goal in order), each unwrapped to the nearest
/// of the previous one (the swing takes the short way), the span of them all. band_m: the
/// widest reach of the arm's shapes across its plane (over the sampled joint limits, swing 0)
/// plus `padding_m`; core_radius_m: the farthest the base's and upper structure's shapes reach
/// from the axis, plus `padding_m`. Throws std::invalid_argument for no point, or a negative or
/// non-finite padding.
TaskSector task_sector(const Backhoe& robot, const Eigen::Isometry3d& X_WB,
                       const std::vector<Eigen::Vector3d>& points_W, double padding_m);

/// What a policy adds to the map.
struct UnknownSpaceSpec {
  UnknownPolicy policy = UnknownPolicy::kFree;
  ReachCylinder volume;
  std::optional<TaskSector> sector;  ///< near-arm's band (required for kNearArm)
  /// The arm's joint states whose volume stays free (the scan's swept configurations), each
  /// shape grown by `arm_padding_m`.
  std::vector<Eigen::Vector4d> arm_free_q;
  double arm_padding_m = 0.2;
};

struct UnknownSpaceFill {
  std::vector<VoxelKey> voxels;   ///< the unknown cells made obstacles, sorted
  size_t volume_cells = 0;        ///< cells of the mapped volume above the ground
  size_t unknown_cells = 0;       ///< of those, unknown in the tree
  size_t arm_free_cells = 0;      ///< unknown cells kept free as the arm's own volume
  size_t outside_band_cells = 0;  ///< near-arm: unknown cells left free outside the band
};

/// The unknown cells (OcTree::search finds no node; pruned nodes count as known at every voxel
/// they cover) of `spec.volume` above `ground` (a voxel whose top is above the lowest terrain
/// height under its footprint) that `spec.policy` makes obstacles, on the tree's grid
/// (voxel_key convention of core/scene/voxelize.h). kFree adds nothing. Throws
/// std::invalid_argument for kNearArm without a sector.
UnknownSpaceFill unknown_space_voxels(const octomap::OcTree& tree, const Terrain& ground,
                                      const Backhoe& robot, const Eigen::Isometry3d& X_WB,
                                      const UnknownSpaceSpec& spec);

/// The joint states of the arm swinging through `waypoints` (only the swing moves, as in
/// swing_sweep_waypoints), sampled so that no point of the arm within `reach_m` of the swing
/// axis moves more than `step_m` between two samples; the way-points included.
std::vector<Eigen::Vector4d> swept_swing_states(const std::vector<Eigen::Vector4d>& waypoints,
                                                double reach_m, double step_m);

}  // namespace backhoe
