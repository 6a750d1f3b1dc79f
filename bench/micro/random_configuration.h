#pragma once
// The micro suites' sample of the configuration space: each joint uniform within its URDF limits,
// drawn in joint order from the suite's own seeded generator.
#include <Eigen/Core>
#include <random>

#include "core/robot/backhoe.h"

namespace backhoe {

inline Eigen::Vector4d random_configuration(const Backhoe& robot, std::mt19937_64& rng) {
  Eigen::Vector4d q;
  for (int j = 0; j < kNumJoints; ++j) {
    q(j) = std::uniform_real_distribution<double>(robot.limits()[j].lower_rad,
                                                  robot.limits()[j].upper_rad)(rng);
  }
  return q;
}

}  // namespace backhoe
