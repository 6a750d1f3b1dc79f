#pragma once
/// @file
/// Map accuracy against ground truth: the true scene voxelised at the map resolution on OctoMap's
/// grid (core/scene/voxelize.h), compared with the map's occupied voxels.
#include <Eigen/Geometry>
#include <vector>

#include "core/perception/pipeline.h"
#include "core/robot/backhoe.h"
#include "core/scene/scene.h"
#include "core/scene/voxelize.h"

namespace backhoe {

/// The scene's surfaces as voxels, what a perfect map would hold. The terrain's artificial skirt
/// (side walls and bottom that close the terrain into a solid, see terrain_mesh) can be seen by no
/// sensor and is left out: every terrain triangle with a vertex on the skirt's bottom (the mesh's
/// lowest z, at least 1 m below any sampled height) is dropped before voxelising, which removes
/// the bottom and every side-wall triangle and keeps the sampled surface exactly.
std::vector<VoxelKey> ground_truth_voxels(const Scene& scene, double resolution_m);

/// Precision, recall and IoU of occupied voxels (exact key match).
struct AccuracyStats {
  size_t map_occupied = 0;   ///< occupied voxels in the map (in this region)
  size_t truth = 0;          ///< ground-truth voxels (in this region)
  size_t true_positive = 0;  ///< in both
  /// Map voxels within one voxel (26-neighbourhood) of a truth voxel: precision with the
  /// quantisation of a surface that lies on a voxel boundary forgiven.
  size_t near_positive = 0;
  double precision() const;
  double precision_within_one_voxel() const;
  double recall() const;
  double iou() const;
};

struct MapAccuracy {
  AccuracyStats all;
  AccuracyStats near;  ///< voxels within the stereo camera's max range of its origin
  AccuracyStats far;   ///< the rest (lasers only)
  /// Restricted to what the sensors observed: truth voxels the map knows (free or occupied, not
  /// unknown), against every occupied map voxel. Separates accuracy from coverage: one frame sees a
  /// fraction of the site, and `all` counts every unseen surface voxel as a miss.
  AccuracyStats observed;
  size_t robot_leak_voxels =
      0;                ///< occupied voxels whose centre lies on the robot (self-filter misses)
  size_t bt_bytes = 0;  ///< pruned binary .bt size
};

/// Compares the map with `truth` (sorted, as ground_truth_voxels returns). Near field: voxel
/// centres within `near_radius_m` of `near_center_W` (the stereo camera); robot leak: occupied
/// voxel centres inside the robot's shapes at q grown by half a voxel diagonal.
MapAccuracy evaluate_map(const PerceptionMap& map, const std::vector<VoxelKey>& truth,
                         const Eigen::Vector3d& near_center_W, double near_radius_m,
                         const Backhoe& robot, const Eigen::Isometry3d& X_WB,
                         const Eigen::Vector4d& q);

}  // namespace backhoe
