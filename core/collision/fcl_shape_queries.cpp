#include "core/collision/fcl_shape_queries.h"

#include <algorithm>
#include <limits>

namespace backhoe::collision_internal {

FclShapeQueries::FclShapeQueries(const Backhoe& robot) {
  for (const LinkShape& shape : robot.collision_shapes()) {
    shapes_.push_back({shape, make_shape(shape), bounding_radius(shape)});
  }
  for (size_t i = 0; i < shapes_.size(); ++i) {
    for (size_t j = i + 1; j < shapes_.size(); ++j) {
      if (!adjacent(shapes_[i].shape.link, shapes_[j].shape.link)) {
        self_pairs_.emplace_back(static_cast<int>(i), static_cast<int>(j));
      }
    }
  }
}

std::vector<fcl::Transform3d> FclShapeQueries::shape_poses(const Backhoe& robot,
                                                           const Eigen::Isometry3d& X_WB,
                                                           const Eigen::Vector4d& q) const {
  const LinkPoses X_BL = robot.forward_kinematics(q);
  std::vector<fcl::Transform3d> poses(shapes_.size());
  for (size_t i = 0; i < shapes_.size(); ++i) {
    const LinkShape& s = shapes_[i].shape;
    poses[i] = fcl::Transform3d((X_WB * X_BL[static_cast<int>(s.link)] * s.X_LS).matrix());
  }
  return poses;
}

bool FclShapeQueries::may_touch(int shape, const fcl::Transform3d& X_WS, int obstacle,
                                double margin) const {
  const Eigen::Vector3d c = X_WS.translation();
  const double r = shapes_[shape].radius + margin;
  return obstacles_[obstacle].bounds_W.intersects(
      Eigen::AlignedBox3d(c.array() - r, c.array() + r));
}

template <typename Visit>
void FclShapeQueries::for_each_pair(const std::vector<fcl::Transform3d>& poses,
                                    const ContactAllowance& allow, double margin,
                                    Visit&& visit) const {
  for (size_t i = 0; i < shapes_.size(); ++i) {
    const LinkShape& s = shapes_[i].shape;
    if (s.link == LinkId::kBase) continue;  // the undercarriage stands on the ground
    for (size_t k = 0; k < obstacles_.size(); ++k) {
      if (obstacles_[k].terrain && allow.bucket_terrain && s.link == LinkId::kBucket) continue;
      const int shape = static_cast<int>(i), obstacle = static_cast<int>(k);
      if (!may_touch(shape, poses[i], obstacle, margin)) continue;
      if (!visit(shape, obstacle, false)) return;
    }
  }
  for (const auto& [a, b] : self_pairs_) {
    if (!visit(a, b, true)) return;
  }
}

bool FclShapeQueries::is_valid(const std::vector<fcl::Transform3d>& poses,
                               const ContactAllowance& allow) const {
  fcl::CollisionRequestd request;
  bool collides = false;
  for_each_pair(poses, allow, 0.0, [&](int i, int k, bool self) {
    fcl::CollisionResultd result;
    const fcl::Transform3d X_other = self ? poses[k] : fcl::Transform3d::Identity();
    fcl::collide(shapes_[i].geometry.get(), poses[i], other(k, self), X_other, request, result);
    collides = result.isCollision();
    return !collides;
  });
  return !collides;
}

void FclShapeQueries::check(const std::vector<fcl::Transform3d>& poses,
                            const ContactAllowance& allow, CollisionResult* out) const {
  fcl::CollisionRequestd request(1, true);
  for_each_pair(poses, allow, 0.0, [&](int i, int k, bool self) {
    fcl::CollisionResultd result;
    const fcl::Transform3d X_other = self ? poses[k] : fcl::Transform3d::Identity();
    fcl::collide(shapes_[i].geometry.get(), poses[i], other(k, self), X_other, request, result);
    if (result.isCollision()) {
      Contact contact;
      contact.robot_part = shapes_[i].shape.name;
      contact.self = self;
      contact.other = self ? shapes_[k].shape.name : obstacles_[k].name;
      if (result.numContacts() > 0) contact.p_W = result.getContact(0).pos;
      out->contacts.push_back(std::move(contact));
    }
    return true;
  });
  conclude_from_contacts(out);
}

double FclShapeQueries::clearance(const std::vector<fcl::Transform3d>& poses,
                                  const ContactAllowance& allow) const {
  double best = std::numeric_limits<double>::infinity();
  fcl::DistanceRequestd request;
  // Broad phase with a growing margin: only pairs whose bounds come closer than the best
  // distance so far can lower it.
  for_each_pair(poses, allow, 1e3, [&](int i, int k, bool self) {
    if (!self && !may_touch(i, poses[i], k, best)) return true;
    fcl::DistanceResultd result;
    const fcl::Transform3d X_other = self ? poses[k] : fcl::Transform3d::Identity();
    fcl::distance(shapes_[i].geometry.get(), poses[i], other(k, self), X_other, request, result);
    best = std::min(best, std::max(0.0, result.min_distance));
    return best > 0.0;
  });
  return best;
}

}  // namespace backhoe::collision_internal
