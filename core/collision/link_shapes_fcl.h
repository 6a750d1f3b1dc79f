#pragma once
// Internal to core/collision: the robot's link primitives as FCL geometry, shared by the
// backends that go through FCL (exact scene, octree), and the link adjacency every backend
// uses to skip the always-touching joint neighbours in self collision.
#include <fcl/fcl.h>

#include <cmath>
#include <cstdlib>
#include <memory>

#include "core/robot/backhoe.h"

namespace backhoe::collision_internal {

using Geometry = std::shared_ptr<fcl::CollisionGeometryd>;

inline Geometry make_shape(const LinkShape& shape) {
  switch (shape.type) {
    case LinkShape::Type::kBox:
      return std::make_shared<fcl::Boxd>(shape.size.x(), shape.size.y(), shape.size.z());
    case LinkShape::Type::kCylinder:
      return std::make_shared<fcl::Cylinderd>(shape.size.x(), shape.size.y());
    case LinkShape::Type::kSphere:
      return std::make_shared<fcl::Sphered>(shape.size.x());
  }
  return nullptr;
}

/// Links joined by one joint (or the same link): never tested against each other.
inline bool adjacent(LinkId a, LinkId b) {
  return std::abs(static_cast<int>(a) - static_cast<int>(b)) <= 1;
}

}  // namespace backhoe::collision_internal
