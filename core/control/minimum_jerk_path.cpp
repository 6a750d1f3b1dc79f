#include "core/control/minimum_jerk_path.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace backhoe {

WaypointMotion minimum_jerk_through(const std::vector<Eigen::Vector4d>& waypoints,
                                    const Eigen::Vector4d& peak_rate_rad_s, double min_segment_s,
                                    double sample_rate_hz) {
  if (waypoints.empty()) throw std::invalid_argument("minimum_jerk_through: no way-points");
  if (!(peak_rate_rad_s.array() > 0.0).all() || !(sample_rate_hz > 0.0) ||
      !std::isfinite(sample_rate_hz) || !(min_segment_s >= 0.0)) {
    throw std::invalid_argument(
        "minimum_jerk_through: peak rates and the sample rate must be "
        "positive and the minimum segment time non-negative");
  }
  WaypointMotion motion;
  motion.arrival_s.push_back(0.0);
  std::vector<double> ts{0.0};
  std::vector<Eigen::Vector4d> qs{waypoints.front()};
  double t = 0.0;
  for (size_t k = 1; k < waypoints.size(); ++k) {
    const Eigen::Vector4d& q0 = waypoints[k - 1];
    const Eigen::Vector4d& q1 = waypoints[k];
    double duration = min_segment_s;
    for (int j = 0; j < 4; ++j) {
      duration = std::max(duration, 1.875 * std::abs(q1(j) - q0(j)) / peak_rate_rad_s(j));
    }
    if (!(duration > 0.0)) {
      throw std::invalid_argument("minimum_jerk_through: way-point " + std::to_string(k) +
                                  " repeats the one before and the minimum segment time is 0");
    }
    const int n = std::max(1, static_cast<int>(std::ceil(duration * sample_rate_hz)));
    for (int i = 1; i <= n; ++i) {
      Eigen::VectorXd y;
      minimum_jerk(q0, q1, duration, duration * i / n, &y, nullptr, nullptr);
      ts.push_back(t + duration * i / n);
      qs.push_back(y);
    }
    t += duration;
    motion.arrival_s.push_back(t);
  }
  Eigen::VectorXd T(ts.size());
  Eigen::MatrixXd Q(ts.size(), 4);
  for (size_t i = 0; i < ts.size(); ++i) {
    T(i) = ts[i];
    Q.row(i) = qs[i].transpose();
  }
  motion.trajectory = Trajectory::from_positions(T, Q);
  return motion;
}

}  // namespace backhoe
