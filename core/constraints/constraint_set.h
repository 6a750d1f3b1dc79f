#pragma once
/// @file
/// The task constraints attached to a phase, built from the scene's named constraints. Planners
/// read them to enforce, the harness and reports to score (evaluation over a trajectory arrives
/// with the constraint-model work; see the issue tracker).
#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "core/scene/scene.h"

namespace backhoe {

/// |psi - psi_ref| <= tolerance while the bucket is loaded [rad].
struct BucketAngleBand {
  double psi_ref_rad = 0.0;
  double tolerance_rad = 0.0;
  /// How far psi is outside the band (0 inside) [rad].
  double violation(double psi_rad) const;
};

/// An axis-aligned box in the world frame that no part of the arm may enter.
struct NoGoZone {
  std::string name;
  Eigen::AlignedBox3d box_W;
};

struct ConstraintSet {
  std::optional<BucketAngleBand> bucket_angle;
  double min_clearance_m = 0.0;
  std::vector<NoGoZone> no_go_zones;
  /// Names of the scene constraints this set was built from, in order.
  std::vector<std::string> names;

  /// Builds the set for a phase from the scene's constraint table. Throws SceneError for an
  /// unknown name (the scene loader validates names already; this guards programmatic use).
  static ConstraintSet from_scene(const Scene& scene, const std::vector<std::string>& names);
};

}  // namespace backhoe
