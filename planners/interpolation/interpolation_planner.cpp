#include "planners/interpolation/interpolation_planner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <optional>
#include <sstream>

#include "core/robot/task_coordinates.h"

namespace backhoe {
namespace {

using Clock = std::chrono::steady_clock;

// Way-point coordinates in the interpolation space; angles are unwrapped along the sequence so
// each segment turns the short way.
struct Waypoint {
  Eigen::Vector4d y;  // the interpolated coordinates
  Eigen::Vector4d q;  // an IK solution, for timing and continuity
};

Eigen::Vector4d to_space(const std::string& space, const Backhoe& robot, const TaskPose& pose,
                         const Eigen::Vector4d& q) {
  return space == "joint" ? q : to_task_coordinates(robot, space, pose);
}

TaskPose from_space(const std::string& space, const Backhoe& robot, const Eigen::Vector4d& y) {
  return from_task_coordinates(robot, space, y);
}

std::string describe(double t, const Eigen::Vector4d& q) {
  std::ostringstream os;
  os << std::setprecision(6) << "t=" << t << " s, q=[" << q.transpose() << "] rad";
  return os.str();
}

// Way-points: start, via points, goal; each with an IK solution continuing from the last, and
// angles (theta or swing, and psi) unwrapped so every segment turns by at most pi. Returns the
// failure when a via point has no IK solution.
std::optional<PlanResult> make_waypoints(const PlanningProblem& problem, const SolveClock& clock,
                                         const std::string& space, const Eigen::Vector4d& goal_q,
                                         std::vector<Waypoint>* out) {
  const Backhoe& robot = problem.robot;
  std::vector<Waypoint>& waypoints = *out;
  waypoints.push_back(
      {to_space(space, robot, robot.task_pose(problem.start.q), problem.start.q), problem.start.q});
  for (size_t i = 0; i < problem.via.size(); ++i) {
    const IkResult ik = robot.inverse_kinematics(problem.via[i], waypoints.back().q);
    if (!ik.ok()) {
      return clock.fail(PlannerStatus::kNoSolution,
                        "via point " + std::to_string(i) + ": " + ik.message);
    }
    waypoints.push_back({to_space(space, robot, problem.via[i], ik.q), ik.q});
  }
  waypoints.push_back({to_space(space, robot, problem.goal.pose, goal_q), goal_q});
  if (space != "cartesian") {
    // Unwrap angles (theta or swing, and psi) so every segment turns by at most pi.
    for (size_t i = 1; i < waypoints.size(); ++i) {
      for (int k : {1, 3}) {
        const double prev = waypoints[i - 1].y(k);
        waypoints[i].y(k) = prev + wrap_angle(waypoints[i].y(k) - prev);
      }
    }
  } else {
    for (size_t i = 1; i < waypoints.size(); ++i) {
      waypoints[i].y(3) =
          waypoints[i - 1].y(3) + wrap_angle(waypoints[i].y(3) - waypoints[i - 1].y(3));
    }
  }
  return std::nullopt;
}

// How much longer a sampled segment must last for its joint rates, measured as the output
// trajectory will carry them (the same finite differences over the segment, starting from rest
// at (t0, q0)), to stay within the velocity limits and acceleration caps: 1 when they are.
double rate_stretch(double t0, const Eigen::Vector4d& q0, const std::vector<double>& seg_ts,
                    const std::vector<Eigen::Vector4d>& seg_qs, const Backhoe& robot,
                    const Eigen::Vector4d& amax) {
  const auto& limits = robot.limits();
  const auto m = static_cast<Eigen::Index>(seg_qs.size());
  Eigen::VectorXd seg_times(m + 1);
  Eigen::MatrixXd seg_positions(m + 1, kNumJoints);
  seg_times(0) = t0;
  seg_positions.row(0) = q0.transpose();
  for (Eigen::Index k = 0; k < m; ++k) {
    seg_times(k + 1) = seg_ts[k];
    seg_positions.row(k + 1) = seg_qs[k].transpose();
  }
  const Trajectory rates = Trajectory::from_positions(seg_times, seg_positions);
  double stretch = 1.0;
  for (int j = 0; j < kNumJoints; ++j) {
    stretch =
        std::max(stretch, rates.yds().col(j).cwiseAbs().maxCoeff() / limits[j].velocity_rad_s);
    stretch = std::max(stretch, std::sqrt(rates.ydds().col(j).cwiseAbs().maxCoeff() / amax(j)));
  }
  return stretch;
}

}  // namespace

InterpolationPlanner::InterpolationPlanner() {
  params_.declare_enum("space", &settings_.space, {"cylindrical", "cartesian", "joint"},
                       "interpolation coordinates: cylindrical about the swing axis, cartesian, "
                       "or joint space");
  params_.declare_double("sample_dt", &settings_.sample_dt_s, 1e-3, 1.0,
                         "output sample period [s]");
  params_.declare_double("min_segment_time", &settings_.min_segment_time_s, 0.0, 60.0,
                         "shortest duration of one way-point segment [s]");
  params_.declare_double("acceleration_limit", &settings_.acceleration_limit_rad_s2, 0.01, 100.0,
                         "cap on the URDF joint acceleration limits used for timing [rad/s^2]");
  params_.declare_double("check_resolution", &settings_.check_resolution_rad, 1e-4, 0.5,
                         "largest joint step between collision checks along the path [rad]");
  params_.declare_bool("validate", &settings_.validate,
                       "check the path against the collision world (0: return it unchecked)");
}

PlanResult InterpolationPlanner::solve(const PlanningProblem& problem) {
  const SolveClock clock(problem);
  const auto finish = [&](PlanResult r) { return clock.finish(std::move(r)); };
  const auto fail = [&](PlannerStatus status, std::string message) {
    return clock.fail(status, std::move(message));
  };
  const Backhoe& robot = problem.robot;
  Eigen::Vector4d goal_q;
  if (auto bad = clock.check_problem(&goal_q)) return std::move(*bad);

  std::vector<Waypoint> waypoints;
  if (auto bad = make_waypoints(problem, clock, settings_.space, goal_q, &waypoints)) {
    return std::move(*bad);
  }

  std::vector<double> ts{0.0};
  std::vector<Eigen::Vector4d> qs{problem.start.q};
  const auto& limits = robot.limits();
  const Eigen::Vector4d amax = robot.acceleration_limits(settings_.acceleration_limit_rad_s2);
  for (size_t seg = 0; seg + 1 < waypoints.size(); ++seg) {
    const Waypoint& a = waypoints[seg];
    const Waypoint& b = waypoints[seg + 1];
    // Minimum-jerk peaks at 1.875x the mean speed and 5.77 delta / T^2 acceleration.
    double duration = settings_.min_segment_time_s;
    for (int j = 0; j < kNumJoints; ++j) {
      const double delta = std::abs(b.q(j) - a.q(j));
      duration = std::max(duration, 1.875 * delta / limits[j].velocity_rad_s);
      duration = std::max(duration, std::sqrt(5.7735 * delta / amax(j)));
    }
    // The joint path of a task-space segment is not itself minimum-jerk: sample, measure the
    // joint rates, and stretch the segment until they are within limits.
    std::vector<double> seg_ts;
    std::vector<Eigen::Vector4d> seg_qs;
    for (int attempt = 0; attempt < 8; ++attempt) {
      if (clock.exhausted()) {
        return fail(
            PlannerStatus::kTimeout,
            clock.exhausted_limit() + " reached while timing segment " + std::to_string(seg));
      }
      seg_ts.clear();
      seg_qs.clear();
      const int steps = std::max(2, static_cast<int>(std::ceil(duration / settings_.sample_dt_s)));
      Eigen::Vector4d q_prev = qs.back();
      for (int k = 1; k <= steps; ++k) {
        const double t = duration * k / steps;
        Eigen::VectorXd y;
        minimum_jerk(a.y, b.y, duration, t, &y, nullptr, nullptr);
        Eigen::Vector4d q;
        if (settings_.space == "joint") {
          q = y;
        } else {
          const IkResult ik =
              robot.inverse_kinematics(from_space(settings_.space, robot, y), q_prev);
          if (!ik.ok()) {
            return fail(PlannerStatus::kNoSolution, "segment " + std::to_string(seg) +
                                                        " at t=" + std::to_string(ts.back() + t) +
                                                        " s: " + ik.message);
          }
          q = ik.q;
        }
        seg_ts.push_back(ts.back() + t);
        seg_qs.push_back(q);
        q_prev = q;
      }
      const double stretch = rate_stretch(ts.back(), qs.back(), seg_ts, seg_qs, robot, amax);
      if (stretch <= 1.0) break;
      duration *= std::min(stretch * 1.02, 4.0);
    }
    ts.insert(ts.end(), seg_ts.begin(), seg_ts.end());
    qs.insert(qs.end(), seg_qs.begin(), seg_qs.end());
  }

  const auto n = static_cast<Eigen::Index>(ts.size());
  Eigen::VectorXd times(n);
  Eigen::MatrixXd positions(n, kNumJoints);
  for (Eigen::Index i = 0; i < n; ++i) {
    times(i) = ts[i];
    positions.row(i) = qs[i].transpose();
  }
  PlanResult result;
  result.path = Trajectory::from_positions(std::move(times), std::move(positions));
  result.stats.graph_states = static_cast<uint64_t>(waypoints.size());
  result.stats.iterations = static_cast<uint64_t>(n);

  if (settings_.validate) {
    for (Eigen::Index i = 0; i + 1 < n; ++i) {
      if (clock.exhausted()) {
        return fail(PlannerStatus::kTimeout,
                    clock.exhausted_limit() + " reached while checking the path");
      }
      if (!problem.world.is_motion_valid(qs[i], qs[i + 1], settings_.check_resolution_rad,
                                         problem.allow)) {
        // The colliding candidate stays in the result, so a failure can be looked at.
        const CollisionResult why = problem.world.check(qs[i + 1], problem.allow);
        result.status = PlannerStatus::kNoSolution;
        result.message = "path collides near " + describe(ts[i + 1], qs[i + 1]) + ": " +
                         (why.reason.empty() ? std::string("between samples") : why.reason);
        return finish(std::move(result));
      }
    }
  }
  result.status = PlannerStatus::kExactSolution;
  return finish(std::move(result));
}

}  // namespace backhoe
