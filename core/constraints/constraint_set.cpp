#include "core/constraints/constraint_set.h"

#include <algorithm>
#include <cmath>

namespace backhoe {

double BucketAngleBand::violation(double psi_rad) const {
  // psi is an angle: measure the deviation the short way round.
  const double deviation = std::remainder(psi_rad - psi_ref_rad, 2.0 * M_PI);
  return std::max(0.0, std::abs(deviation) - tolerance_rad);
}

ConstraintSet ConstraintSet::from_scene(const Scene& scene, const std::vector<std::string>& names) {
  ConstraintSet set;
  for (const std::string& name : names) {
    const auto it = scene.constraints.find(name);
    if (it == scene.constraints.end()) {
      throw SceneError(scene.source_path + ": constraint '" + name + "' is not defined");
    }
    const ConstraintSpec& spec = it->second;
    switch (spec.type) {
      case ConstraintSpec::Type::kBucketAngleBand:
        set.bucket_angle = BucketAngleBand{spec.psi_ref_rad, spec.psi_tolerance_rad};
        break;
      case ConstraintSpec::Type::kMinClearance:
        set.min_clearance_m = std::max(set.min_clearance_m, spec.min_distance_m);
        break;
      case ConstraintSpec::Type::kNoGoZone:
        set.no_go_zones.push_back({name, Eigen::AlignedBox3d(spec.zone_min_W, spec.zone_max_W)});
        break;
    }
    set.names.push_back(name);
  }
  return set;
}

}  // namespace backhoe
