#include "core/control/time_parameterization.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace backhoe {
namespace {

// One straight segment timed with a synchronised trapezoid in the path parameter s in [0, 1].
struct Segment {
  Eigen::VectorXd q0, delta;
  double t_begin = 0.0;
  double t_accel = 0.0;   // duration of the acceleration (and deceleration) phase [s]
  double t_cruise = 0.0;  // duration of the constant-rate phase [s]
  double s_rate = 0.0;    // peak ds/dt [1/s]
  double s_acc = 0.0;     // |d2s/dt2| [1/s^2]
  double duration() const { return 2.0 * t_accel + t_cruise; }

  // s, ds/dt, d2s/dt2 at local time tau in [0, duration]; `side` picks the one-sided
  // acceleration at a switch (-1 left, +1 right).
  void evaluate(double tau, double side, double* s, double* sd, double* sdd) const {
    const double T = duration();
    tau = std::clamp(tau, 0.0, T);
    const double s_accel_end = 0.5 * s_acc * t_accel * t_accel;
    const auto in = [&](double lo, double hi) {
      return (tau > lo && tau < hi) || (tau == lo && side > 0) || (tau == hi && side < 0);
    };
    if (tau <= t_accel) {
      *s = 0.5 * s_acc * tau * tau;
      *sd = s_acc * tau;
      *sdd = in(0.0, t_accel) ? s_acc : 0.0;
    } else if (tau <= t_accel + t_cruise) {
      *s = s_accel_end + s_rate * (tau - t_accel);
      *sd = s_rate;
      *sdd = 0.0;
    } else {
      const double r = T - tau;
      *s = 1.0 - 0.5 * s_acc * r * r;
      *sd = s_acc * r;
      *sdd = in(t_accel + t_cruise, T) ? -s_acc : 0.0;
    }
  }
};

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("time parameterisation: " + what);
}

}  // namespace

Trajectory time_parameterize_path(const std::vector<Eigen::VectorXd>& waypoints,
                                  const Eigen::VectorXd& vmax, const Eigen::VectorXd& amax,
                                  const TimeParameterizationSettings& settings) {
  require(!waypoints.empty(), "the path has no way-points");
  const Eigen::Index dims = vmax.size();
  require(dims > 0 && amax.size() == dims, "limit vectors must have the same, non-zero size");
  require((vmax.array() > 0).all() && vmax.allFinite(), "velocity limits must be positive");
  require((amax.array() > 0).all() && amax.allFinite(), "acceleration limits must be positive");
  require(settings.sample_dt_s > 0 && std::isfinite(settings.sample_dt_s),
          "sample_dt_s must be positive");
  for (size_t i = 0; i < waypoints.size(); ++i) {
    require(waypoints[i].size() == dims, "way-point " + std::to_string(i) + " has " +
                                             std::to_string(waypoints[i].size()) +
                                             " values, expected " + std::to_string(dims));
    require(waypoints[i].allFinite(), "way-point " + std::to_string(i) + " is not finite");
  }

  // Drop repeated points, then merge collinear runs.
  std::vector<Eigen::VectorXd> pts{waypoints.front()};
  for (size_t i = 1; i < waypoints.size(); ++i) {
    if ((waypoints[i] - pts.back()).norm() > 1e-12) pts.push_back(waypoints[i]);
  }
  const double cos_tol = std::cos(settings.collinear_tolerance_rad);
  std::vector<Eigen::VectorXd> corners{pts.front()};
  for (size_t i = 1; i < pts.size(); ++i) {
    if (i + 1 < pts.size()) {
      const Eigen::VectorXd a = (pts[i] - corners.back()).normalized();
      const Eigen::VectorXd b = (pts[i + 1] - pts[i]).normalized();
      if (a.dot(b) >= cos_tol) continue;
    }
    corners.push_back(pts[i]);
  }

  if (corners.size() == 1) {
    Eigen::VectorXd ts(1);
    ts(0) = 0.0;
    Eigen::MatrixXd ys = corners.front().transpose();
    return Trajectory(ts, ys, Eigen::MatrixXd::Zero(1, dims), Eigen::MatrixXd::Zero(1, dims));
  }

  std::vector<Segment> segments;
  double t = 0.0;
  for (size_t i = 0; i + 1 < corners.size(); ++i) {
    Segment seg;
    seg.q0 = corners[i];
    seg.delta = corners[i + 1] - corners[i];
    seg.s_rate = std::numeric_limits<double>::infinity();
    seg.s_acc = std::numeric_limits<double>::infinity();
    for (Eigen::Index j = 0; j < dims; ++j) {
      const double d = std::abs(seg.delta(j));
      if (d <= 0.0) continue;
      // A relative margin of 1e-9 keeps rounding from putting a sample a hair over a limit.
      seg.s_rate = std::min(seg.s_rate, (1.0 - 1e-9) * settings.velocity_scale * vmax(j) / d);
      seg.s_acc = std::min(seg.s_acc, (1.0 - 1e-9) * amax(j) / d);
    }
    if (seg.s_rate * seg.s_rate / seg.s_acc >= 1.0) {
      // Triangle: the peak rate is never reached.
      seg.t_accel = std::sqrt(1.0 / seg.s_acc);
      seg.s_rate = seg.s_acc * seg.t_accel;
      seg.t_cruise = 0.0;
    } else {
      seg.t_accel = seg.s_rate / seg.s_acc;
      seg.t_cruise = (1.0 - seg.s_rate * seg.t_accel) / seg.s_rate;
    }
    seg.t_begin = t;
    t += seg.duration();
    segments.push_back(seg);
  }

  // Sample times: a uniform grid plus every profile switch, the switch twice (at t with the
  // acceleration before it and at t + kSplit with the one after), so every sample interval but
  // those kSplit-long ones is a single quadratic piece that the quintic Hermite interpolation of
  // the samples (Trajectory::evaluate) reproduces exactly.
  constexpr double kSplit = 1e-6;  // [s]
  struct Sample {
    double t;
    size_t segment;
    double tau;   // local time in the segment [s]
    double side;  // -1: acceleration before a switch, +1: after, 0: not at a switch
  };
  std::vector<Sample> switches;
  for (size_t i = 0; i < segments.size(); ++i) {
    const Segment& seg = segments[i];
    const double local[] = {0.0, seg.t_accel, seg.t_accel + seg.t_cruise, seg.duration()};
    for (int k = 0; k < 4; ++k) {
      if (k > 0 && local[k] - local[k - 1] < 4 * kSplit) continue;  // an empty phase
      const double t_s = seg.t_begin + local[k];
      if (k < 3) {
        if (k == 0 && i > 0) {
          // Where a segment starts, the one before ends decelerating.
          switches.push_back({t_s, i - 1, segments[i - 1].duration(), -1.0});
        } else {
          switches.push_back({t_s, i, local[k], -1.0});
        }
        switches.push_back({t_s + kSplit, i, local[k] + kSplit, 0.0});
      } else if (i + 1 == segments.size()) {
        switches.push_back({t_s, i, local[k], -1.0});
      }
    }
  }
  std::vector<Sample> samples = switches;
  for (size_t i = 0; i < segments.size(); ++i) {
    const Segment& seg = segments[i];
    const int steps = static_cast<int>(std::floor(seg.duration() / settings.sample_dt_s));
    for (int k = 1; k <= steps; ++k) {
      const double t_k = seg.t_begin + k * settings.sample_dt_s;
      const auto near = std::lower_bound(switches.begin(), switches.end(), t_k - 4 * kSplit,
                                         [](const Sample& a, double value) { return a.t < value; });
      if (near != switches.end() && near->t <= t_k + 4 * kSplit) continue;
      samples.push_back({t_k, i, k * settings.sample_dt_s, 0.0});
    }
  }
  std::sort(samples.begin(), samples.end(),
            [](const Sample& a, const Sample& b) { return a.t < b.t; });
  const std::vector<Sample>& unique = samples;

  const auto n = static_cast<Eigen::Index>(unique.size());
  Eigen::VectorXd ts(n);
  Eigen::MatrixXd ys(n, dims), yds(n, dims), ydds(n, dims);
  for (Eigen::Index k = 0; k < n; ++k) {
    const Segment& seg = segments[unique[k].segment];
    const double tau = unique[k].tau;
    double s = 0, sd = 0, sdd = 0;
    seg.evaluate(tau, unique[k].side < 0 ? -1.0 : 1.0, &s, &sd, &sdd);
    ts(k) = unique[k].t;
    ys.row(k) = (seg.q0 + s * seg.delta).transpose();
    yds.row(k) = (sd * seg.delta).transpose();
    ydds.row(k) = (sdd * seg.delta).transpose();
  }
  // The end is exact (no rounding in s).
  ys.row(n - 1) = corners.back().transpose();
  yds.row(n - 1).setZero();
  return Trajectory(std::move(ts), std::move(ys), std::move(yds), std::move(ydds));
}

Trajectory time_parameterize(const std::vector<Eigen::Vector4d>& waypoints, const Backhoe& robot,
                             const TimeParameterizationSettings& settings) {
  require(settings.velocity_scale > 0 && settings.velocity_scale <= 1.0,
          "velocity_scale must be in (0, 1], got " + std::to_string(settings.velocity_scale));
  require(settings.acceleration_limit_rad_s2 > 0,
          "acceleration limit must be positive, got " +
              std::to_string(settings.acceleration_limit_rad_s2));
  Eigen::VectorXd vmax(kNumJoints);
  for (int j = 0; j < kNumJoints; ++j) vmax(j) = robot.limits()[j].velocity_rad_s;
  const Eigen::VectorXd amax = robot.acceleration_limits(settings.acceleration_limit_rad_s2);
  std::vector<Eigen::VectorXd> pts(waypoints.begin(), waypoints.end());
  return time_parameterize_path(pts, vmax, amax, settings);
}

LimitRatios limit_ratios(const Trajectory& trajectory, const Eigen::VectorXd& vmax,
                         const Eigen::VectorXd& amax) {
  LimitRatios r;
  for (int i = 0; i < trajectory.size(); ++i) {
    for (int j = 0; j < trajectory.dims(); ++j) {
      r.velocity = std::max(r.velocity, std::abs(trajectory.yds()(i, j)) / vmax(j));
      r.acceleration = std::max(r.acceleration, std::abs(trajectory.ydds()(i, j)) / amax(j));
    }
  }
  return r;
}

Trajectory scale_to_limits(const Trajectory& trajectory, const Eigen::VectorXd& vmax,
                           const Eigen::VectorXd& amax) {
  require(trajectory.dims() == vmax.size() && vmax.size() == amax.size(),
          "limit vectors must match the trajectory's dimensions");
  const LimitRatios r = limit_ratios(trajectory, vmax, amax);
  const double k = std::max({1.0, r.velocity, std::sqrt(r.acceleration)});
  if (k <= 1.0) return trajectory;
  const double t0 = trajectory.start_time();
  Eigen::VectorXd ts = (trajectory.ts().array() - t0) * k + t0;
  return Trajectory(std::move(ts), trajectory.ys(), trajectory.yds() / k,
                    trajectory.ydds() / (k * k), trajectory.space());
}

}  // namespace backhoe
