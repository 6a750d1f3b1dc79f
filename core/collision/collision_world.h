#pragma once
/// @file
/// The one collision interface planners see. Backends (the exact scene through FCL now; the
/// perceived octree and the fast distance-field checker later) implement the protected virtuals;
/// the public, non-virtual entry points count checks and apply the contact allowances uniformly.
///
/// Frames: W world; the robot base B sits at X_WB (from the scene). Configurations q are joint
/// positions [rad] ordered swing, boom, stick, bucket.
#include <Eigen/Geometry>
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "core/robot/backhoe.h"

namespace backhoe {

/// Contacts a task phase permits. Digging is contact by design: during a dig phase the bucket
/// may touch the terrain (soil); everything else still counts.
struct ContactAllowance {
  bool bucket_terrain = false;
  /// The bucket may also touch the terrain while its tip (Backhoe::task_pose) is inside this
  /// axis-aligned box of W: the soil region of the dig a carry starts from, so the carry may
  /// lift the bucket out of the soil it has just dug. Empty: nowhere beyond bucket_terrain.
  std::optional<Eigen::AlignedBox3d> bucket_terrain_zone_W;

  /// The allowance at configuration q: bucket_terrain also when q's tip is inside the zone.
  /// p_WT: the bucket tip in W.
  ContactAllowance at(const Eigen::Vector3d& p_WT) const {
    ContactAllowance out;
    out.bucket_terrain =
        bucket_terrain || (bucket_terrain_zone_W && bucket_terrain_zone_W->contains(p_WT));
    return out;
  }
  bool operator==(const ContactAllowance& o) const {
    return bucket_terrain == o.bucket_terrain &&
           bucket_terrain_zone_W.has_value() == o.bucket_terrain_zone_W.has_value() &&
           (!bucket_terrain_zone_W ||
            (bucket_terrain_zone_W->min() == o.bucket_terrain_zone_W->min() &&
             bucket_terrain_zone_W->max() == o.bucket_terrain_zone_W->max()));
  }
  bool operator!=(const ContactAllowance& o) const { return !(*this == o); }
};

/// One pair in contact (or, for self collision, two robot parts).
struct Contact {
  std::string robot_part;  ///< robot collision shape name, e.g. "bucket_floor"
  std::string other;       ///< environment object name ("terrain", "truck", "pole") or robot part
  bool self = false;       ///< true for robot-robot contacts
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();  ///< a contact point in W [m]
};

struct CollisionResult {
  bool valid = true;   ///< no forbidden contact and q admissible
  std::string reason;  ///< why not valid ("NaN in q", "joint 'stick' outside limits", contacts)
  std::vector<Contact> contacts;
};

/// Sets `valid` (no contact) and `reason` ("bucket touches truck, stick touches boom") from
/// result->contacts: how every backend ends CollisionWorld::do_check.
void conclude_from_contacts(CollisionResult* result);

/// Distance from a point to the nearest obstacle surface (for potential fields).
struct PointProximity {
  double distance_m = 0.0;  ///< >= 0; zero when the point is inside an obstacle
  Eigen::Vector3d nearest_W = Eigen::Vector3d::Zero();
  /// Unit direction of increasing distance at the point (away from the obstacle); zero if unknown.
  Eigen::Vector3d gradient_W = Eigen::Vector3d::Zero();
  std::string object;  ///< name of the nearest object
  /// Only a lower bound is known (a capped distance field, beyond its cap): distance_m is that
  /// bound, nearest_W and gradient_W are zero.
  bool far = false;
};

class ObstacleField;

class CollisionWorld {
 public:
  virtual ~CollisionWorld() = default;
  CollisionWorld(const CollisionWorld&) = delete;
  CollisionWorld& operator=(const CollisionWorld&) = delete;

  /// Backend name as used in experiments ("exact", ...).
  virtual std::string name() const = 0;
  const Backhoe& robot() const { return robot_; }
  const Eigen::Isometry3d& X_WB() const { return X_WB_; }

  /// True when q is finite, within the joint limits and the arm is free of forbidden contacts
  /// with the environment and with itself. Counts one configuration check.
  bool is_valid(const Eigen::Vector4d& q, const ContactAllowance& allow = {}) const;
  /// Checks the straight joint-space segment q0 -> q1 at a joint step of at most `resolution_rad`
  /// (both ends included), in bisection order so a collision is found early. False when either
  /// end is not finite or outside the limits, or the resolution is not positive.
  bool is_motion_valid(const Eigen::Vector4d& q0, const Eigen::Vector4d& q1, double resolution_rad,
                       const ContactAllowance& allow = {}) const;
  /// Full report of what is wrong with q (all contacts), for results and debugging.
  CollisionResult check(const Eigen::Vector4d& q, const ContactAllowance& allow = {}) const;
  /// Smallest distance [m] between the arm and the environment (and between non-adjacent links),
  /// ignoring allowed pairs; 0 in contact. NaN q gives NaN.
  double clearance(const Eigen::Vector4d& q, const ContactAllowance& allow = {}) const;
  /// Nearest obstacle to a point in W (environment only).
  PointProximity nearest_obstacle(const Eigen::Vector3d& p_W) const;
  /// The environment as a capped distance field with O(1) queries (core/collision/
  /// obstacle_field.h), built from the backend's own map on the first call and shared by every
  /// later one (thread-safe); for potential-field planners, which query it at every control step.
  const ObstacleField& obstacle_field() const;

  /// Configuration checks made through is_valid / is_motion_valid since the last reset.
  uint64_t check_count() const { return checks_.load(std::memory_order_relaxed); }
  void reset_check_count() const { checks_.store(0, std::memory_order_relaxed); }

 protected:
  CollisionWorld(const Backhoe& robot, const Eigen::Isometry3d& X_WB);
  /// q is finite and within limits when these are called; `allow` has no zone (resolved at q by
  /// the public entry points), except in do_is_motion_valid, whose configurations differ.
  virtual bool do_is_valid(const Eigen::Vector4d& q, const ContactAllowance& allow) const = 0;
  virtual void do_check(const Eigen::Vector4d& q, const ContactAllowance& allow,
                        CollisionResult* result) const = 0;
  virtual double do_clearance(const Eigen::Vector4d& q, const ContactAllowance& allow) const = 0;
  virtual PointProximity do_nearest_obstacle(const Eigen::Vector3d& p_W) const = 0;
  /// Checks the configurations q0 + (i / segments) (q1 - q0), i = 1 .. segments (q0 is assumed
  /// checked); q0 and q1 are finite and within limits, so every one of them is. The default goes
  /// through is_valid in bisection order; a backend may check several configurations per call
  /// (as VAMP does), counting them with count_checks().
  virtual bool do_is_motion_valid(const Eigen::Vector4d& q0, const Eigen::Vector4d& q1,
                                  int segments, const ContactAllowance& allow) const;
  void count_checks(uint64_t n) const { checks_.fetch_add(n, std::memory_order_relaxed); }
  /// Builds obstacle_field(); the default is an empty field (a backend without a map).
  virtual std::shared_ptr<const ObstacleField> do_make_obstacle_field() const;

  /// The bucket tip of q in W, for resolving an allowance zone.
  Eigen::Vector3d tip_W(const Eigen::Vector4d& q) const { return X_WB_ * robot_.task_pose(q).p; }
  ContactAllowance resolve(const Eigen::Vector4d& q, const ContactAllowance& allow) const {
    return allow.bucket_terrain_zone_W ? allow.at(tip_W(q)) : allow;
  }

 private:
  /// Empty when q is admissible, otherwise why not (NaN, a joint outside its limits).
  std::string admissibility(const Eigen::Vector4d& q) const;

  const Backhoe& robot_;
  Eigen::Isometry3d X_WB_;
  mutable std::atomic<uint64_t> checks_{0};
  mutable std::once_flag field_once_;
  mutable std::shared_ptr<const ObstacleField> field_;
};

}  // namespace backhoe
