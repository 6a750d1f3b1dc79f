#include "core/collision/collision_world.h"

#include "core/collision/obstacle_field.h"

#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>
#include <vector>

namespace backhoe {

CollisionWorld::CollisionWorld(const Backhoe& robot, const Eigen::Isometry3d& X_WB)
    : robot_(robot), X_WB_(X_WB) {}

std::string CollisionWorld::admissibility(const Eigen::Vector4d& q) const {
  for (int j = 0; j < kNumJoints; ++j) {
    if (!std::isfinite(q(j))) {
      return "joint '" + robot_.joint_names()[j] + "' is not finite (" + std::to_string(q(j)) + ")";
    }
  }
  for (int j = 0; j < kNumJoints; ++j) {
    const JointLimits& lim = robot_.limits()[j];
    if (q(j) < lim.lower_rad - 1e-9 || q(j) > lim.upper_rad + 1e-9) {
      std::ostringstream os;
      os << std::setprecision(17) << "joint '" << robot_.joint_names()[j] << "' at " << q(j)
         << " rad is outside its limits [" << lim.lower_rad << ", " << lim.upper_rad << "]";
      return os.str();
    }
  }
  return {};
}

bool CollisionWorld::is_valid(const Eigen::Vector4d& q, const ContactAllowance& allow) const {
  checks_.fetch_add(1, std::memory_order_relaxed);
  if (!admissibility(q).empty()) return false;
  return do_is_valid(q, resolve(q, allow));
}

bool CollisionWorld::is_motion_valid(const Eigen::Vector4d& q0, const Eigen::Vector4d& q1,
                                     double resolution_rad, const ContactAllowance& allow) const {
  if (!(resolution_rad > 0.0) || !std::isfinite(resolution_rad)) return false;
  if (!admissibility(q0).empty() || !admissibility(q1).empty()) {
    checks_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  const double span = (q1 - q0).cwiseAbs().maxCoeff();
  const int segments = std::max(1, static_cast<int>(std::ceil(span / resolution_rad)));
  return do_is_motion_valid(q0, q1, segments, allow);
}

bool CollisionWorld::do_is_motion_valid(const Eigen::Vector4d& q0, const Eigen::Vector4d& q1,
                                        int segments, const ContactAllowance& allow) const {
  if (!is_valid(q1, allow)) return false;
  // Bisection order (as OMPL's DiscreteMotionValidator): midpoints of ever finer halves, so a
  // collision in the middle of the motion is found after few checks. q0 is assumed checked.
  std::vector<std::pair<int, int>> queue{{0, segments}};
  for (size_t head = 0; head < queue.size(); ++head) {
    const auto [lo, hi] = queue[head];
    if (hi - lo < 2) continue;
    const int mid = (lo + hi) / 2;
    const double s = static_cast<double>(mid) / segments;
    if (!is_valid(q0 + s * (q1 - q0), allow)) return false;
    queue.emplace_back(lo, mid);
    queue.emplace_back(mid, hi);
  }
  return true;
}

void conclude_from_contacts(CollisionResult* out) {
  out->valid = out->contacts.empty();
  if (!out->valid) {
    std::ostringstream os;
    for (size_t c = 0; c < out->contacts.size(); ++c) {
      os << (c ? ", " : "") << out->contacts[c].robot_part << " touches " << out->contacts[c].other;
    }
    out->reason = os.str();
  }
}

CollisionResult CollisionWorld::check(const Eigen::Vector4d& q,
                                      const ContactAllowance& allow) const {
  CollisionResult result;
  result.reason = admissibility(q);
  if (!result.reason.empty()) {
    result.valid = false;
    return result;
  }
  do_check(q, resolve(q, allow), &result);
  return result;
}

double CollisionWorld::clearance(const Eigen::Vector4d& q, const ContactAllowance& allow) const {
  if (!q.allFinite()) return std::numeric_limits<double>::quiet_NaN();
  return do_clearance(q, resolve(q, allow));
}

PointProximity CollisionWorld::nearest_obstacle(const Eigen::Vector3d& p_W) const {
  if (!p_W.allFinite()) {
    PointProximity none;
    none.distance_m = std::numeric_limits<double>::quiet_NaN();
    return none;
  }
  return do_nearest_obstacle(p_W);
}

const ObstacleField& CollisionWorld::obstacle_field() const {
  std::call_once(field_once_, [this] { field_ = do_make_obstacle_field(); });
  return *field_;
}

std::shared_ptr<const ObstacleField> CollisionWorld::do_make_obstacle_field() const {
  return std::make_shared<const ObstacleField>(VoxelMap{});
}

}  // namespace backhoe
