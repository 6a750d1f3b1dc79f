#include "core/collision/clearance_bound.h"

#include <cmath>

#include "core/robot/reach.h"

namespace backhoe {

BoundedClearance::BoundedClearance(const CollisionWorld& world, const ContactAllowance& allow)
    : world_(world), allow_(allow), reach_(joint_reach_bounds(world.robot())) {}

bool BoundedClearance::bucket_terrain_at(const Eigen::Vector4d& q) const {
  if (!allow_.bucket_terrain_zone_W) return allow_.bucket_terrain;
  return allow_.at(world_.X_WB() * world_.robot().task_pose(q).p).bucket_terrain;
}

BoundedClearanceValue BoundedClearance::at(const Eigen::Vector4d& q, double floor_m) {
  if (has_reference_) {
    const bool bucket_terrain = bucket_terrain_at(q);
    const double moved = (q - reference_q_).cwiseAbs().dot(reach_);
    const double bound = reference_m_ - moved;
    // NaN q or an infinite reach give a NaN or -inf bound: computed.
    if (bucket_terrain == reference_bucket_terrain_ && bound > floor_m + kMargin_m) {
      ++skipped_;
      return {bound, false};
    }
  }
  return {exact(q), true};
}

double BoundedClearance::exact(const Eigen::Vector4d& q) {
  const double d = world_.clearance(q, allow_);
  ++queries_;
  has_reference_ = std::isfinite(d) && q.allFinite();
  if (has_reference_) {
    reference_m_ = d;
    reference_q_ = q;
    reference_bucket_terrain_ = bucket_terrain_at(q);
  }
  return d;
}

}  // namespace backhoe
