// Model-side pieces of the harness that need no Bullet: joint inertias and gravity torques of the
// URDF arm, pole-placement gains, the bucket's container geometry and trajectory validation.
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include <urdf_parser/urdf_parser.h>

#include "core/sim/bucket_geometry.h"
#include "core/sim/execution.h"

namespace backhoe {
namespace {

std::string num(double v) {
  std::ostringstream os;
  os << std::setprecision(10) << v;
  return os.str();
}

// Joint j moves link LinkId(j + 1) and everything distal to it.
LinkId child_link(int j) { return static_cast<LinkId>(j + 1); }

}  // namespace

const char* to_string(FailureMode mode) {
  switch (mode) {
    case FailureMode::kNone:
      return "none";
    case FailureMode::kCollision:
      return "collision";
    case FailureMode::kTilt:
      return "tilt";
    case FailureMode::kSpill:
      return "spill";
    case FailureMode::kTracking:
      return "tracking";
  }
  return "unknown";
}

const char* to_string(ParticleState state) {
  switch (state) {
    case ParticleState::kInBucket:
      return "in_bucket";
    case ParticleState::kSpilled:
      return "spilled";
    case ParticleState::kDelivered:
      return "delivered";
    case ParticleState::kPile:
      return "pile";
  }
  return "unknown";
}

const char* to_string(SoilStart start) {
  return start == SoilStart::kDigPile ? "dig_pile" : "filled";
}

SoilStart soil_start_from_string(const std::string& text) {
  if (text == "filled") return SoilStart::kFilled;
  if (text == "dig_pile") return SoilStart::kDigPile;
  throw std::invalid_argument("soil start '" + text + "': expected filled or dig_pile");
}

bool DigBed::contains(const Eigen::Vector2d& p_xy) const {
  const Eigen::Vector2d d = p_xy - center_xy;
  const double u = d.dot(axis_xy), v = d.x() * axis_xy.y() - d.y() * axis_xy.x();
  return std::abs(u) <= 0.5 * length_m && std::abs(v) <= 0.5 * width_m;
}

DigBed dig_bed(const Backhoe& robot, const Scene& scene, const Trajectory& trajectory,
               const ExecutionPhase& dig, const SoilSettings& soil) {
  const double r = soil.particle_radius_m;
  if (!(r > 0.0) || !(soil.packing_fraction > 0.0) || soil.packing_fraction > 0.74 ||
      !(soil.bed_length_m > 0.0) || !(soil.bed_depth_m > 0.0) ||
      !(soil.bed_width_margin_m >= 0.0) ||
      !std::isfinite(soil.bed_length_m + soil.bed_depth_m + soil.bed_width_margin_m)) {
    throw std::invalid_argument("dig bed: length " + num(soil.bed_length_m) + " m, depth " +
                                num(soil.bed_depth_m) + " m, width margin " +
                                num(soil.bed_width_margin_m) + " m, particle radius " + num(r) +
                                " m, packing " + num(soil.packing_fraction) +
                                ": expected positive lengths and packing in (0, 0.74]");
  }
  // The lowest point of the bucket tip in the dig phase, in W.
  Eigen::Vector3d lowest(0, 0, std::numeric_limits<double>::infinity());
  const double t0 = std::max(dig.t_start_s, trajectory.start_time());
  const double t1 = std::min(dig.t_end_s, trajectory.end_time());
  for (double t = t0; t <= t1 + 1e-9; t += 0.05) {
    const Eigen::Vector3d p_W =
        scene.robot.X_WB * robot.task_pose(Eigen::Vector4d(trajectory.position(t))).p;
    if (p_W.z() < lowest.z()) lowest = p_W;
  }
  const Eigen::Vector2d base_xy = scene.robot.X_WB.translation().head<2>();
  const auto segment_distance = [](const Eigen::Vector2d& p, const Eigen::Vector2d& a,
                                   const Eigen::Vector2d& b) {
    const Eigen::Vector2d ab = b - a;
    const double s =
        ab.squaredNorm() > 0 ? std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0., 1.) : 0.0;
    return (a + s * ab - p).norm();
  };
  DigBed bed;
  double best = std::numeric_limits<double>::infinity();
  std::string names;
  const auto consider = [&](const std::string& name, double distance, const DigBed& candidate) {
    names += (names.empty() ? "" : ", ") + name;
    if (!soil.dig_site.empty() ? name == soil.dig_site : distance < best) {
      best = soil.dig_site.empty() ? distance : -1.0;
      bed = candidate;
    }
  };
  for (const Pile& pile : scene.terrain.piles) {
    DigBed b;
    b.site = pile.name;
    b.center_xy = pile.center_xy;
    const Eigen::Vector2d radial = pile.center_xy - base_xy;
    b.axis_xy = radial.norm() > 1e-9 ? Eigen::Vector2d(radial.normalized()) : Eigen::Vector2d(1, 0);
    consider(pile.name, (lowest.head<2>() - pile.center_xy).norm(), b);
  }
  for (const Trench& trench : scene.terrain.trenches) {
    DigBed b;
    b.site = trench.name;
    Eigen::Vector2d near = trench.start_xy, far = trench.end_xy;
    if ((near - base_xy).norm() > (far - base_xy).norm()) std::swap(near, far);
    b.axis_xy = far - near;
    b.axis_xy =
        b.axis_xy.norm() > 1e-9 ? Eigen::Vector2d(b.axis_xy.normalized()) : Eigen::Vector2d(1, 0);
    b.center_xy = far - 0.5 * soil.bed_length_m * b.axis_xy;
    consider(trench.name, segment_distance(lowest.head<2>(), trench.start_xy, trench.end_xy), b);
  }
  if (bed.site.empty()) {
    throw std::invalid_argument("dig run on scene '" + scene.name + "': " +
                                (soil.dig_site.empty()
                                     ? std::string("the scene has no pile or trench to dig")
                                     : "no pile or trench named '" + soil.dig_site +
                                           "' (the scene has: " + (names.empty() ? "none" : names) +
                                           ")"));
  }
  const sim_internal::BucketGeometry g = sim_internal::bucket_geometry(robot);
  bed.length_m = soil.bed_length_m;
  bed.width_m = 2.0 * g.half_width_outer_m + 2.0 * soil.bed_width_margin_m;
  bed.depth_m = soil.bed_depth_m;
  const double sphere_volume = 4.0 / 3.0 * M_PI * r * r * r;
  bed.particle_count = static_cast<int>(std::lround(soil.packing_fraction * bed.length_m *
                                                    bed.width_m * bed.depth_m / sphere_volume));
  if (bed.particle_count > soil.max_bed_particles) {
    throw std::invalid_argument(
        "dig bed " + num(bed.length_m) + " x " + num(bed.width_m) + " x " + num(bed.depth_m) +
        " m of " + num(r) + " m particles needs " + std::to_string(bed.particle_count) +
        " particles, more than max_bed_particles " + std::to_string(soil.max_bed_particles));
  }
  return bed;
}

Eigen::Vector4d joint_inertias(const Backhoe& robot, const Eigen::Vector4d& q, double payload_kg) {
  const LinkPoses X = robot.forward_kinematics(q);
  Eigen::Vector4d inertia = Eigen::Vector4d::Zero();
  for (int j = 0; j < kNumJoints; ++j) {
    const int child = static_cast<int>(child_link(j));
    const Eigen::Vector3d a =
        robot.geometric_jacobian(q, LinkId::kBucket).block<3, 1>(3, j).normalized();
    const Eigen::Vector3d p = X[child].translation();
    const auto add_mass = [&](double m, const Eigen::Vector3d& c_B, const Eigen::Matrix3d& I_B) {
      const Eigen::Vector3d r = c_B - p;
      const Eigen::Vector3d r_perp = r - r.dot(a) * a;
      inertia(j) += a.dot(I_B * a) + m * r_perp.squaredNorm();
    };
    for (int k = child; k <= static_cast<int>(LinkId::kBucket); ++k) {
      const LinkInertial& in = robot.inertials()[k];
      const Eigen::Matrix3d R = X[k].linear();
      add_mass(in.mass_kg, X[k] * in.p_LCom, R * in.I_Com * R.transpose());
    }
    const LinkInertial& bucket = robot.inertials()[static_cast<int>(LinkId::kBucket)];
    add_mass(payload_kg, X[static_cast<int>(LinkId::kBucket)] * bucket.p_LCom,
             Eigen::Matrix3d::Zero());
  }
  return inertia;
}

Eigen::Vector4d gravity_torques(const Backhoe& robot, const Eigen::Isometry3d& X_WB,
                                const Eigen::Vector4d& q) {
  const Eigen::Vector3d g_B = X_WB.linear().transpose() * Eigen::Vector3d(0, 0, -9.81);
  Eigen::Vector4d generalized = Eigen::Vector4d::Zero();
  for (int k = static_cast<int>(LinkId::kUpper); k <= static_cast<int>(LinkId::kBucket); ++k) {
    const LinkInertial& in = robot.inertials()[k];
    const Eigen::Matrix<double, 6, 4> J =
        robot.geometric_jacobian(q, static_cast<LinkId>(k), in.p_LCom);
    generalized += J.topRows<3>().transpose() * (in.mass_kg * g_B);
  }
  return -generalized;  // the torques that cancel gravity's generalized force
}

Eigen::Matrix4d mass_matrix(const Backhoe& robot, const Eigen::Vector4d& q) {
  const LinkPoses X = robot.forward_kinematics(q);
  Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
  for (int k = static_cast<int>(LinkId::kUpper); k <= static_cast<int>(LinkId::kBucket); ++k) {
    const LinkInertial& in = robot.inertials()[k];
    const Eigen::Matrix<double, 6, 4> J =
        robot.geometric_jacobian(q, static_cast<LinkId>(k), in.p_LCom);
    const Eigen::Matrix3d R = X[k].linear();
    const Eigen::Matrix3d I = R * in.I_Com * R.transpose();
    M += in.mass_kg * J.topRows<3>().transpose() * J.topRows<3>() +
         J.bottomRows<3>().transpose() * I * J.bottomRows<3>();
  }
  return 0.5 * (M + M.transpose());
}

Eigen::Vector4d coriolis_torques(const Backhoe& robot, const Eigen::Vector4d& q,
                                 const Eigen::Vector4d& qd) {
  // C(q, qd) qd = Mdot qd - 1/2 d/dq (qd^T M qd), both by central differences.
  constexpr double h = 1e-5;
  const Eigen::Matrix4d M_dot =
      (mass_matrix(robot, q + h * qd) - mass_matrix(robot, q - h * qd)) / (2.0 * h);
  Eigen::Vector4d grad;
  for (int i = 0; i < kNumJoints; ++i) {
    Eigen::Vector4d dq = Eigen::Vector4d::Zero();
    dq(i) = h;
    grad(i) = (qd.dot(mass_matrix(robot, q + dq) * qd) - qd.dot(mass_matrix(robot, q - dq) * qd)) /
              (2.0 * h);
  }
  return M_dot * qd - 0.5 * grad;
}

Eigen::Vector4d joint_damping(const Backhoe& robot) {
  Eigen::Vector4d damping = Eigen::Vector4d::Zero();
  const urdf::ModelInterfaceSharedPtr model = urdf::parseURDF(robot.urdf_xml());
  for (int j = 0; j < kNumJoints && model; ++j) {
    const urdf::JointConstSharedPtr joint = model->getJoint(robot.joint_names()[j]);
    if (joint && joint->dynamics) damping(j) = std::max(0.0, joint->dynamics->damping);
  }
  return damping;
}

std::array<PidGains, kNumJoints> pid_gains(const Backhoe& robot, const ControllerSettings& settings,
                                           double payload_kg) {
  const Eigen::Vector4d J = joint_inertias(robot, settings.nominal_q, payload_kg);
  std::array<PidGains, kNumJoints> gains;
  for (int j = 0; j < kNumJoints; ++j) {
    const double w = settings.bandwidth_rad_s(j);
    if (!(w > 0.0) || !std::isfinite(w)) {
      throw std::invalid_argument("controller bandwidth of joint '" + robot.joint_names()[j] +
                                  "' is " + num(w) + " rad/s, expected a positive number");
    }
    gains[j].kd = 3.0 * J(j) * w;
    gains[j].kp = 3.0 * J(j) * w * w;
    gains[j].ki = J(j) * w * w * w;
  }
  return gains;
}

namespace sim_internal {

std::vector<Eigen::Vector2d> convex_hull(std::vector<Eigen::Vector2d> points) {
  // Snapped to a 1 nm grid first: coordinates equal up to rounding must compare equal, or the
  // monotone order breaks and a near-collinear test drops a true corner.
  for (Eigen::Vector2d& p : points) p = (p * 1e9).array().round() / 1e9;
  std::sort(points.begin(), points.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  const auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a,
                        const Eigen::Vector2d& b) {
    return (a - o).x() * (b - o).y() - (a - o).y() * (b - o).x();
  };
  if (points.size() < 3) return points;
  std::vector<Eigen::Vector2d> hull(2 * points.size());
  size_t k = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], points[i]) <= 0) --k;
    hull[k++] = points[i];
  }
  for (size_t i = points.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(hull[k - 2], hull[k - 1], points[i - 1]) <= 0) --k;
    hull[k++] = points[i - 1];
  }
  hull.resize(k - 1);
  return hull;
}

double inside_distance(const std::vector<Eigen::Vector2d>& polygon, const Eigen::Vector2d& p) {
  double d = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < polygon.size(); ++i) {
    const Eigen::Vector2d& a = polygon[i];
    const Eigen::Vector2d& b = polygon[(i + 1) % polygon.size()];
    const Eigen::Vector2d e = (b - a).normalized();
    // Left of a counter-clockwise edge is inside.
    d = std::min(d, e.x() * (p - a).y() - e.y() * (p - a).x());
  }
  return d;
}

double polygon_area(const std::vector<Eigen::Vector2d>& polygon) {
  double a = 0.0;
  for (size_t i = 0; i < polygon.size(); ++i) {
    const Eigen::Vector2d& p = polygon[i];
    const Eigen::Vector2d& q = polygon[(i + 1) % polygon.size()];
    a += p.x() * q.y() - q.x() * p.y();
  }
  return 0.5 * std::abs(a);
}

BucketGeometry bucket_geometry(const Backhoe& robot, double heap_m) {
  BucketGeometry g;
  std::vector<Eigen::Vector2d> corners;
  double min_dim = std::numeric_limits<double>::infinity();
  // Side plates (thin along y of L) give the width; the others (floor, back, lip) the profile,
  // by the corners of their mid-surfaces.
  for (const LinkShape& s : robot.collision_shapes()) {
    if (s.link != LinkId::kBucket || s.type != LinkShape::Type::kBox) continue;
    int thin = 0;
    s.size.minCoeff(&thin);
    min_dim = std::min(min_dim, s.size(thin));
    const Eigen::Vector3d thin_axis_L = s.X_LS.linear().col(thin);
    const bool side = std::abs(thin_axis_L.y()) > 0.9;
    for (int c = 0; c < 8; ++c) {
      Eigen::Vector3d local(((c & 1) ? 0.5 : -0.5) * s.size.x(),
                            ((c & 2) ? 0.5 : -0.5) * s.size.y(),
                            ((c & 4) ? 0.5 : -0.5) * s.size.z());
      const Eigen::Vector3d p_outer = s.X_LS * local;
      g.half_width_outer_m = std::max(g.half_width_outer_m, std::abs(p_outer.y()));
      if (side) continue;
      local(thin) = 0.0;
      const Eigen::Vector3d p_L = s.X_LS * local;
      corners.emplace_back(p_L.x(), p_L.z());
    }
  }
  if (corners.size() < 8) {
    throw RobotModelError(robot.source() +
                          ": the bucket link has no box collision plates to hold soil");
  }
  g.plate_thickness_m = min_dim;
  g.half_width_inner_m = g.half_width_outer_m - min_dim;
  g.hull_xz = convex_hull(corners);
  std::vector<Eigen::Vector2d> heaped = corners;
  for (const Eigen::Vector2d& c : corners) heaped.emplace_back(c.x(), c.y() - heap_m);
  g.heaped_hull_xz = convex_hull(heaped);
  g.struck_volume_m3 = polygon_area(g.hull_xz) * 2.0 * g.half_width_inner_m;
  return g;
}

}  // namespace sim_internal

double bucket_struck_volume(const Backhoe& robot) {
  return sim_internal::bucket_geometry(robot).struck_volume_m3;
}

Trajectory validate_trajectory(const Backhoe& robot, const Trajectory& trajectory,
                               const std::string& source, double rate_tolerance) {
  if (trajectory.empty()) throw TrajectoryError(source + ": the trajectory has no samples");
  if (trajectory.dims() != kNumJoints) {
    throw TrajectoryError(
        source + ": " + std::to_string(trajectory.dims()) + " dimensions, expected " +
        std::to_string(kNumJoints) + " (" +
        (trajectory.space() == Trajectory::Space::kJoint ? "joints of '" : "x y z psi for '") +
        robot.name() + "')");
  }
  const auto row_name = [&](int i) {
    return source + ": row " + std::to_string(i + 1) + " (t = " + num(trajectory.ts()(i)) + " s)";
  };
  for (int i = 0; i < trajectory.size(); ++i) {
    if (!std::isfinite(trajectory.ts()(i)) || !trajectory.ys().row(i).allFinite() ||
        !trajectory.yds().row(i).allFinite() || !trajectory.ydds().row(i).allFinite()) {
      throw TrajectoryError(row_name(i) + ": a value is not finite");
    }
    if (i > 0 && !(trajectory.ts()(i) > trajectory.ts()(i - 1))) {
      throw TrajectoryError(row_name(i) + ": time does not increase (previous " +
                            num(trajectory.ts()(i - 1)) + " s)");
    }
  }
  Trajectory joint = trajectory;
  if (trajectory.space() == Trajectory::Space::kTask) {
    Eigen::MatrixXd qs(trajectory.size(), kNumJoints);
    std::optional<Eigen::Vector4d> q_ref;
    for (int i = 0; i < trajectory.size(); ++i) {
      TaskPose pose;
      pose.p = trajectory.ys().row(i).head<3>().transpose();
      pose.psi = trajectory.ys()(i, 3);
      const IkResult ik = robot.inverse_kinematics(pose, q_ref);
      if (!ik.ok()) throw TrajectoryError(row_name(i) + ": no joint solution: " + ik.message);
      qs.row(i) = ik.q.transpose();
      q_ref = ik.q;
    }
    joint = Trajectory::from_positions(trajectory.ts(), qs, Trajectory::Space::kJoint);
  }
  for (int i = 0; i < joint.size(); ++i) {
    for (int j = 0; j < kNumJoints; ++j) {
      const JointLimits& lim = robot.limits()[j];
      const double q = joint.ys()(i, j);
      if (q < lim.lower_rad - 1e-6 || q > lim.upper_rad + 1e-6) {
        throw TrajectoryError(row_name(i) + ": joint '" + robot.joint_names()[j] + "' = " + num(q) +
                              " rad, outside its limits [" + num(lim.lower_rad) + ", " +
                              num(lim.upper_rad) + "] of robot '" + robot.name() + "'");
      }
      if (i == 0) continue;
      const double dt = joint.ts()(i) - joint.ts()(i - 1);
      const double rate = std::abs(q - joint.ys()(i - 1, j)) / dt;
      if (rate > lim.velocity_rad_s * (1.0 + rate_tolerance)) {
        throw TrajectoryError(row_name(i) + ": joint '" + robot.joint_names()[j] + "' jumps " +
                              num(q - joint.ys()(i - 1, j)) + " rad in " + num(dt) + " s (" +
                              num(rate) + " rad/s), beyond its rate limit " +
                              num(lim.velocity_rad_s) + " rad/s");
      }
    }
  }
  return joint;
}

}  // namespace backhoe
