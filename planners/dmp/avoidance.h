#pragma once
/// @file
/// Obstacle-avoidance coupling terms p(x, v) of the DMP, computed from the collision world's
/// distance queries (CollisionWorld::nearest_obstacle: distance, nearest point, gradient), so the
/// planner avoids what the collision map holds, whatever its backend.
///
/// - "potential": the static and the dynamic (velocity-dependent) potential fields of
///   D.-H. Park, H. Hoffmann, P. Pastor, S. Schaal, "Movement reproduction and obstacle avoidance
///   with dynamic movement primitives and potential fields", Humanoids 2008,
///   doi:10.1109/ICHR.2008.4755937:
///     static   U_s = eta/2 (1/d - 1/d0)^2 for d < d0,
///     dynamic  U_d = lambda (-cos theta)^beta |v| / d for cos theta < 0 (approaching), d < d0,
///   with d the distance to the nearest obstacle point and theta the angle between the velocity
///   and the direction away from it; the coupling is the acceleration a = -grad U.
/// - "steering": the steering-angle term of H. Hoffmann, P. Pastor, D.-H. Park, S. Schaal,
///   "Biologically-inspired dynamical systems for movement generation: automatic real-time goal
///   adaptation and obstacle avoidance", ICRA 2009, doi:10.1109/ROBOT.2009.5152423:
///     a = gamma phi exp(-beta phi) R v, R a +90 deg rotation about (o - x) x v,
///   here windowed by (1 - d/d0) so it acts only within the distance of influence.
///
/// Control points: the bucket tip and points along the boom, the stick and the bucket. A point's
/// repulsive acceleration a_c becomes a joint acceleration through the damped pseudo-inverse of
/// its position Jacobian, dqdd = J_c^T (J_c J_c^T + mu^2 I)^-1 a_c, and a task-space acceleration
/// through the task Jacobian, J_task dqdd, so the whole arm, not only the tip, is pushed away.
#include <Eigen/Dense>
#include <cstdint>
#include <string>
#include <vector>

#include "core/collision/collision_world.h"
#include "core/robot/backhoe.h"

namespace backhoe {

/// Gains of the coupling terms; the defaults are the values used in the benchmarks.
struct AvoidanceSettings {
  std::string method = "potential";  ///< potential | steering | none
  double influence_m = 1.2;          ///< d0: distance of influence
  double static_gain = 0.4;          ///< eta [m^4/s^2]: a = eta (1/d - 1/d0) / d^2
  double dynamic_gain = 2.0;         ///< lambda [1]: a ~ lambda |v| / d^2 head-on
  double dynamic_beta = 2.0;         ///< beta of the dynamic potential
  double steering_gain = 100.0;      ///< gamma [1/s]
  double steering_beta = 2.0;        ///< beta [1/rad]
  double max_accel_m_s2 = 6.0;       ///< clamp of one control point's acceleration
  double arm_radius_m = 0.35;        ///< half thickness of boom and stick around their axes
  double bucket_radius_m = 0.15;     ///< margin around the tip and the bucket points
  double query_dt_s = 0.05;  ///< distance queries per point every query_dt; a plane in between
  double goal_fade_m = 0.4;  ///< coupling fades linearly within this tip distance of the goal
  bool whole_arm = true;     ///< control points on the boom and stick (else the tip only)
  double damping_mu = 0.05;  ///< mu of the damped pseudo-inverse [m]
};

/// A point fixed in a link frame.
struct ControlPoint {
  LinkId link = LinkId::kBucketTip;
  Eigen::Vector3d p_L = Eigen::Vector3d::Zero();
  double radius_m = 0.0;   ///< distance margin subtracted from the obstacle distance
  bool on_bucket = false;  ///< may touch terrain while digging
  std::string name;
};

/// The control points used for `robot`: the tip, two points on the bucket, three on the stick,
/// three on the boom (evenly along each link's pivot-to-pivot axis).
std::vector<ControlPoint> make_control_points(const Backhoe& robot,
                                              const AvoidanceSettings& settings);

/// Repulsive acceleration [m/s^2] at a point at distance d [m] (margin subtracted) from the
/// nearest obstacle point, n the unit direction away from it, v the point's velocity [m/s].
Eigen::Vector3d repulsion(const AvoidanceSettings& settings, double d, const Eigen::Vector3d& n,
                          const Eigen::Vector3d& v);

/// The whole-arm coupling for one rollout: caches each control point's nearest obstacle (a
/// tangent plane between queries) and maps the repulsion to task space.
class ArmAvoidance {
 public:
  ArmAvoidance(const Backhoe& robot, const CollisionWorld& world, const AvoidanceSettings& settings,
               const ContactAllowance& allow);
  /// Task-space acceleration [x y z m/s^2, psi rad/s^2] in the robot base frame at time t [s]
  /// for joints q and joint velocities qd; `goal_distance_m` is the tip's distance to the goal
  /// (for the fade). Zero when method == "none".
  /// `gate` in [0, 1] scales the result (the planner fades the coupling out after t = tau, so
  /// the goal, which may lie inside an obstacle's influence, is an equilibrium).
  Eigen::Vector4d accel(double t_s, const Eigen::Vector4d& q, const Eigen::Vector4d& qd,
                        double goal_distance_m, double gate = 1.0);
  uint64_t queries() const { return queries_; }
  /// Smallest (margin-subtracted) distance any control point had to an obstacle [m].
  double min_distance_m() const { return min_distance_m_; }

 private:
  struct Cache {
    bool valid = false;
    double next_query_s = 0.0;
    Eigen::Vector3d nearest_B = Eigen::Vector3d::Zero();
    Eigen::Vector3d normal_B = Eigen::Vector3d::Zero();
    bool ignore = false;  ///< allowed contact (bucket on soil while digging)
  };
  const Backhoe& robot_;
  const CollisionWorld& world_;
  AvoidanceSettings settings_;
  ContactAllowance allow_;
  std::vector<ControlPoint> points_;
  std::vector<Cache> cache_;
  Eigen::Isometry3d X_BW_;
  uint64_t queries_ = 0;
  double min_distance_m_ = 1e9;
};

}  // namespace backhoe
