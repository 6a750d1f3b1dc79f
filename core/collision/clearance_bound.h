#pragma once
/// @file
/// Clearance queries along a sequence of configurations that skip the ones whose answer cannot
/// matter: from the last computed clearance d at qa, the clearance at qb is at least
/// d - sum_j |qb_j - qa_j| reach_j (joint_reach_bounds: no arm point moves farther; for the
/// self pairs too, whose distance seen from the proximal link changes by the joints between
/// them alone). A caller that only needs the exact value when it may be at or below a floor
/// (the minimum so far, a required distance) asks with that floor; above it the query is not
/// made. The same bound as core/sim's execution sampling.
#include <Eigen/Core>
#include <cstdint>

#include "core/collision/collision_world.h"

namespace backhoe {

/// A clearance sample: the exact clearance [m], or (exact == false) a lower bound on it that
/// lies above the floor asked with.
struct BoundedClearanceValue {
  double value_m = 0.0;
  bool exact = true;
};

class BoundedClearance {
 public:
  /// FCL's distances are exact to far below this [m]; a skip needs the bound this far above
  /// the floor, so a skipped sample's clearance is above the floor even so.
  static constexpr double kMargin_m = 1e-3;

  /// `world` (and its robot) must outlive this; `allow` is the phase's allowance, resolved per
  /// configuration as CollisionWorld::clearance resolves it.
  BoundedClearance(const CollisionWorld& world, const ContactAllowance& allow);

  /// The clearance at q (CollisionWorld::clearance), unless the bound from the last computed
  /// sample proves it above `floor_m` + kMargin_m: then that bound, not exact. A sample whose
  /// resolved allowance differs from the last computed one's is computed.
  BoundedClearanceValue at(const Eigen::Vector4d& q, double floor_m);
  /// Always computed (and the new reference for the bound).
  double exact(const Eigen::Vector4d& q);

  uint64_t queries() const { return queries_; }  ///< FCL clearance queries made
  uint64_t skipped() const { return skipped_; }  ///< samples answered by the bound

 private:
  bool bucket_terrain_at(const Eigen::Vector4d& q) const;

  const CollisionWorld& world_;
  ContactAllowance allow_;
  Eigen::Vector4d reach_;
  bool has_reference_ = false;  ///< a finite computed sample to bound from
  double reference_m_ = 0.0;
  Eigen::Vector4d reference_q_ = Eigen::Vector4d::Zero();
  bool reference_bucket_terrain_ = false;
  uint64_t queries_ = 0;
  uint64_t skipped_ = 0;
};

}  // namespace backhoe
