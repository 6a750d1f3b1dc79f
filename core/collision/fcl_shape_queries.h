#pragma once
// Internal to core/collision: the queries the two FCL backends (exact scene, octree) share. The
// robot's link shapes as FCL geometry are tested against a list of obstacles (meshes as BVHs,
// maps as fcl::OcTree), with the same broad phase (bounding sphere of the shape against the
// obstacle's box), the same bucket-on-terrain allowance and the same self pairs.
#include <fcl/fcl.h>

#include <string>
#include <utility>
#include <vector>

#include "core/collision/collision_world.h"
#include "core/collision/link_shapes_fcl.h"

namespace backhoe::collision_internal {

/// One obstacle; `geometry` is owned by the backend and outlives the queries.
struct FclObstacle {
  std::string name;
  bool terrain = false;
  const fcl::CollisionGeometryd* geometry = nullptr;
  Eigen::AlignedBox3d bounds_W;  ///< of the obstacle, in W
};

class FclShapeQueries {
 public:
  struct RobotShape {
    LinkShape shape;
    Geometry geometry;
    double radius = 0.0;  ///< bounding_radius(shape)
  };

  /// The robot's collision shapes and the pairs of them on non-adjacent links.
  explicit FclShapeQueries(const Backhoe& robot);

  void add_obstacle(FclObstacle obstacle) { obstacles_.push_back(std::move(obstacle)); }
  const std::vector<FclObstacle>& obstacles() const { return obstacles_; }

  /// Poses of every robot shape in W for configuration q.
  std::vector<fcl::Transform3d> shape_poses(const Backhoe& robot, const Eigen::Isometry3d& X_WB,
                                            const Eigen::Vector4d& q) const;

  bool is_valid(const std::vector<fcl::Transform3d>& poses, const ContactAllowance& allow) const;
  /// Every contact (robot part against obstacle or another robot part), then
  /// conclude_from_contacts.
  void check(const std::vector<fcl::Transform3d>& poses, const ContactAllowance& allow,
             CollisionResult* out) const;
  /// The smallest distance between a robot shape and an obstacle or another robot shape [m],
  /// 0 on contact, infinity with nothing to test.
  double clearance(const std::vector<fcl::Transform3d>& poses, const ContactAllowance& allow) const;

 private:
  // Calls visit(shape, obstacle or other shape, is_self) for every pair that may touch within
  // `margin`; stops when visit returns false.
  template <typename Visit>
  void for_each_pair(const std::vector<fcl::Transform3d>& poses, const ContactAllowance& allow,
                     double margin, Visit&& visit) const;
  bool may_touch(int shape, const fcl::Transform3d& X_WS, int obstacle, double margin) const;
  const fcl::CollisionGeometryd* other(int k, bool self) const {
    return self ? shapes_[k].geometry.get() : obstacles_[k].geometry;
  }

  std::vector<RobotShape> shapes_;
  std::vector<std::pair<int, int>> self_pairs_;  // indices into shapes_
  std::vector<FclObstacle> obstacles_;
};

}  // namespace backhoe::collision_internal
