// Model-side pieces of the harness that need no Bullet: joint inertias and gravity torques of the
// URDF arm, pole-placement gains, the bucket's container geometry and trajectory validation.
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

#include <tinyxml.h>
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
    case FailureMode::kEmptyBucket:
      return "empty bucket";
    case FailureMode::kNotDelivered:
      return "not delivered";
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

const char* to_string(SoilStart start) { return start == SoilStart::kSoil ? "soil" : "filled"; }

SoilStart soil_start_from_string(const std::string& text) {
  if (text == "filled") return SoilStart::kFilled;
  if (text == "soil" || text == "dig_pile") return SoilStart::kSoil;
  throw std::invalid_argument("soil start '" + text +
                              "': expected filled or soil (dig_pile is the former name of soil)");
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

namespace {

/// The URDF's `<backhoe_bench nominal_joints="..."/>`, if declared.
std::optional<Eigen::Vector4d> declared_nominal_pose(const Backhoe& robot) {
  TiXmlDocument doc;
  doc.Parse(robot.urdf_xml().c_str());
  const TiXmlElement* root = doc.RootElement();
  const TiXmlElement* e = root ? root->FirstChildElement("backhoe_bench") : nullptr;
  const char* text = e ? e->Attribute("nominal_joints") : nullptr;
  if (text == nullptr) return std::nullopt;
  std::istringstream in(text);
  Eigen::Vector4d q;
  for (int j = 0; j < kNumJoints; ++j) in >> q(j);
  std::string rest;
  if (in.fail() || (in >> rest) || !q.allFinite()) {
    throw RobotModelError(robot.source() + ":" + std::to_string(e->Row()) +
                          ": <backhoe_bench nominal_joints=\"" + text +
                          "\">: expected 4 finite joint angles [rad] (swing boom stick bucket)");
  }
  if (!robot.within_limits(q)) {
    throw RobotModelError(robot.source() + ":" + std::to_string(e->Row()) +
                          ": <backhoe_bench nominal_joints=\"" + text +
                          "\">: the pose is outside the joint limits");
  }
  return q;
}

/// The level carry pose (controller_nominal_pose's doc comment).
Eigen::Vector4d level_carry_pose(const Backhoe& robot) {
  const LinkPoses X0 = robot.forward_kinematics(Eigen::Vector4d::Zero());
  const double height = X0[static_cast<int>(LinkId::kBoom)].translation().z();
  // The arm plane's forward direction at swing = 0: from the swing axis towards the stick pivot.
  Eigen::Vector3d forward =
      X0[static_cast<int>(LinkId::kStick)].translation() - robot.swing_axis_point();
  forward.z() = 0.0;
  forward = forward.norm() > 1e-9 ? forward.normalized() : Eigen::Vector3d::UnitX();
  for (double fraction = 0.5; fraction > 0.05; fraction -= 0.05) {
    TaskPose carry;
    carry.p = robot.swing_axis_point() + fraction * robot.max_reach() * forward;
    carry.p.z() = height;
    carry.psi = 0.0;
    const IkResult ik = robot.inverse_kinematics(carry);
    if (ik.ok()) return ik.q;
  }
  throw RobotModelError(robot.source() +
                        ": no level carry pose (psi = 0 at the boom pivot's height) is reachable "
                        "inside the joint limits; declare the controller's design pose with "
                        "<backhoe_bench nominal_joints=\"swing boom stick bucket\"/>");
}

}  // namespace

Eigen::Vector4d controller_nominal_pose(const Backhoe& robot, const ControllerSettings& settings) {
  if (settings.nominal_q) return *settings.nominal_q;
  if (const std::optional<Eigen::Vector4d> declared = declared_nominal_pose(robot))
    return *declared;
  return level_carry_pose(robot);
}

std::array<PidGains, kNumJoints> pid_gains(const Backhoe& robot, const ControllerSettings& settings,
                                           double payload_kg) {
  const Eigen::Vector4d J =
      joint_inertias(robot, controller_nominal_pose(robot, settings), payload_kg);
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

namespace {

struct PlateSegment {
  Eigen::Vector2d a, b;
};

// The bucket's plates seen along its joint axis: every non-side plate's mid-surface corners and
// segment, and the side plates' lateral extent.
struct PlateScan {
  std::vector<Eigen::Vector2d> corners;
  std::vector<PlateSegment> plates;
  double min_dim = std::numeric_limits<double>::infinity();
  double side_lo = std::numeric_limits<double>::infinity(), side_hi = -side_lo;
  double side_lo_t = 0.0, side_hi_t = 0.0;
  int boxes = 0, sides = 0;
};

// The lateral axis (the bucket joint's axis in L, from a small motion of the joint) and a
// profile basis normal to it.
void bucket_axes(const Backhoe& robot, BucketGeometry* out) {
  BucketGeometry& g = *out;
  const int bucket = static_cast<int>(LinkId::kBucket);
  Eigen::Vector4d q_eps = Eigen::Vector4d::Zero();
  q_eps(3) = 1e-3;
  const Eigen::Matrix3d R_rel =
      robot.forward_kinematics(Eigen::Vector4d::Zero())[bucket].linear().transpose() *
      robot.forward_kinematics(q_eps)[bucket].linear();
  g.axis_L = Eigen::AngleAxisd(R_rel).axis().normalized();
  // A profile basis: L's x (or z) made normal to the axis.
  Eigen::Vector3d e1 = Eigen::Vector3d::UnitX() - g.axis_L.x() * g.axis_L;
  if (e1.norm() < 0.3) e1 = Eigen::Vector3d::UnitZ() - g.axis_L.z() * g.axis_L;
  g.e1_L = e1.normalized();
  g.e2_L = g.e1_L.cross(g.axis_L);
}

PlateScan scan_plates(const Backhoe& robot, const BucketGeometry& g) {
  PlateScan scan;
  std::vector<Eigen::Vector2d>& corners = scan.corners;
  std::vector<PlateSegment>& plates = scan.plates;
  double& min_dim = scan.min_dim;
  double &side_lo = scan.side_lo, &side_hi = scan.side_hi;
  double &side_lo_t = scan.side_lo_t, &side_hi_t = scan.side_hi_t;
  int &boxes = scan.boxes, &sides = scan.sides;
  for (const LinkShape& s : robot.collision_shapes()) {
    if (s.link != LinkId::kBucket || s.type != LinkShape::Type::kBox) continue;
    ++boxes;
    int thin = 0;
    s.size.minCoeff(&thin);
    min_dim = std::min(min_dim, s.size(thin));
    const Eigen::Vector3d thin_axis_L = s.X_LS.linear().col(thin);
    if (std::abs(thin_axis_L.dot(g.axis_L)) > 0.9) {
      // A side plate: its centre's lateral coordinate and thickness.
      ++sides;
      const double c = s.X_LS.translation().dot(g.axis_L);
      if (c < side_lo) side_lo = c, side_lo_t = s.size(thin);
      if (c > side_hi) side_hi = c, side_hi_t = s.size(thin);
      continue;
    }
    std::vector<Eigen::Vector2d> mid;
    for (int c = 0; c < 8; ++c) {
      Eigen::Vector3d local(((c & 1) ? 0.5 : -0.5) * s.size.x(),
                            ((c & 2) ? 0.5 : -0.5) * s.size.y(),
                            ((c & 4) ? 0.5 : -0.5) * s.size.z());
      local(thin) = 0.0;
      mid.push_back(g.profile(s.X_LS * local));
    }
    corners.insert(corners.end(), mid.begin(), mid.end());
    // The plate's mid-surface seen along the axis: the segment between its extreme corners.
    PlateSegment seg{mid[0], mid[0]};
    for (const Eigen::Vector2d& a : mid) {
      for (const Eigen::Vector2d& b : mid) {
        if ((a - b).squaredNorm() > (seg.a - seg.b).squaredNorm()) seg = {a, b};
      }
    }
    plates.push_back(seg);
  }
  return scan;
}

// The mouth: the longest hull edge no plate covers (its midpoint off every plate's segment); its
// index in g.hull (g.mouth_length_m set), or a RobotModelError.
int find_mouth(const std::vector<PlateSegment>& plates, double min_dim, const std::string& where,
               BucketGeometry* out) {
  BucketGeometry& g = *out;
  const auto segment_distance = [](const Eigen::Vector2d& p, const PlateSegment& s) {
    const Eigen::Vector2d ab = s.b - s.a;
    const double t =
        ab.squaredNorm() > 0 ? std::clamp((p - s.a).dot(ab) / ab.squaredNorm(), 0., 1.) : 0.0;
    return (s.a + t * ab - p).norm();
  };
  int mouth = -1;
  const size_t n = g.hull.size();
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& a = g.hull[i];
    const Eigen::Vector2d& b = g.hull[(i + 1) % n];
    const Eigen::Vector2d mid = 0.5 * (a + b);
    bool covered = false;
    for (const PlateSegment& s : plates) covered = covered || segment_distance(mid, s) < min_dim;
    if (!covered && (b - a).norm() > g.mouth_length_m) {
      g.mouth_length_m = (b - a).norm();
      mouth = static_cast<int>(i);
    }
  }
  if (mouth < 0 || g.mouth_length_m < 2.0 * min_dim) {
    throw RobotModelError(where +
                          ": the plates close the profile on every side, so the bucket has no "
                          "opening the harness can fill it through");
  }
  return mouth;
}

}  // namespace

BucketGeometry bucket_geometry(const Backhoe& robot, double heap_m) {
  BucketGeometry g;
  g.link = robot.link_names()[static_cast<int>(LinkId::kBucket)];
  const std::string where = robot.source() + ": bucket link '" + g.link + "'";
  bucket_axes(robot, &g);
  const PlateScan scan = scan_plates(robot, g);
  const std::vector<Eigen::Vector2d>& corners = scan.corners;
  const double min_dim = scan.min_dim;
  const double side_lo = scan.side_lo, side_hi = scan.side_hi;
  const double side_lo_t = scan.side_lo_t, side_hi_t = scan.side_hi_t;
  const int boxes = scan.boxes, sides = scan.sides;
  const std::vector<PlateSegment>& plates = scan.plates;
  if (boxes == 0) {
    throw RobotModelError(where +
                          ": no box collision plates, so no cavity the harness can fill with "
                          "soil (expected a floor, back and lip plate and two side plates)");
  }
  if (sides < 2 || !(side_hi - side_lo > 0.5 * (side_lo_t + side_hi_t))) {
    throw RobotModelError(where + ": " + std::to_string(sides) +
                          " side plate(s) (boxes thinnest along the bucket joint axis) on distinct "
                          "sides; a cavity the harness can fill needs one on each side");
  }
  g.plate_thickness_m = min_dim;
  g.lateral_center_m = 0.5 * (side_lo + side_hi);
  g.half_width_outer_m = 0.5 * (side_hi + 0.5 * side_hi_t - (side_lo - 0.5 * side_lo_t));
  g.half_width_inner_m = 0.5 * (side_hi - 0.5 * side_hi_t - (side_lo + 0.5 * side_lo_t));
  g.hull = convex_hull(corners);
  const double area = g.hull.size() >= 3 ? polygon_area(g.hull) : 0.0;
  if (plates.size() < 2 || area < 1e-4) {
    throw RobotModelError(where + ": the " + std::to_string(plates.size()) +
                          " plate(s) between the side plates enclose " + num(area) +
                          " m^2 of profile; a cavity the harness can fill needs a floor, back and "
                          "lip around a profile");
  }
  const int mouth = find_mouth(plates, min_dim, where, &g);
  const size_t n = g.hull.size();
  const Eigen::Vector2d a = g.hull[mouth], b = g.hull[(mouth + 1) % n];
  const Eigen::Vector2d dir = (b - a).normalized();
  g.opening_normal_2d = Eigen::Vector2d(dir.y(), -dir.x());  // right of a ccw edge: outward
  g.opening_normal_L = g.opening_normal_2d.x() * g.e1_L + g.opening_normal_2d.y() * g.e2_L;
  // The cutting edge is the mouth's end farther from the pivot (the joint axis through L's
  // origin); the lip is the other hull edge that meets it.
  const bool a_is_edge = a.norm() >= b.norm();
  g.cutting_edge_2d = a_is_edge ? a : b;
  g.mouth_back_2d = a_is_edge ? b : a;
  const Eigen::Vector2d lip_end = a_is_edge ? g.hull[(mouth + n - 1) % n] : g.hull[(mouth + 2) % n];
  const Eigen::Vector2d lip = (lip_end - g.cutting_edge_2d).normalized();
  g.lip_direction_L = lip.x() * g.e1_L + lip.y() * g.e2_L;
  g.cutting_edge_L = g.point_L(g.cutting_edge_2d.x(), g.cutting_edge_2d.y(), 0.0);
  // The heap rises normal to the chord from the pivot to the cutting edge, on the mouth's side
  // (vertical when the chord is level, as at a level carry).
  const Eigen::Vector2d chord = g.cutting_edge_2d.normalized();
  g.heap_direction_2d = Eigen::Vector2d(-chord.y(), chord.x());
  if (g.heap_direction_2d.dot(g.opening_normal_2d) < 0) g.heap_direction_2d *= -1.0;
  std::vector<Eigen::Vector2d> heaped = corners;
  for (const Eigen::Vector2d& c : corners) heaped.push_back(c + heap_m * g.heap_direction_2d);
  g.heaped_hull = convex_hull(heaped);
  g.struck_volume_m3 = area * 2.0 * g.half_width_inner_m;
  return g;
}

}  // namespace sim_internal

BucketCavity bucket_cavity(const Backhoe& robot) {
  const sim_internal::BucketGeometry g = sim_internal::bucket_geometry(robot);
  BucketCavity c;
  c.link = g.link;
  c.lateral_axis_L = g.axis_L;
  c.opening_normal_L = g.opening_normal_L;
  c.cutting_edge_L = g.cutting_edge_L;
  c.lip_direction_L = g.lip_direction_L;
  c.cutting_edge_width_m = 2.0 * g.half_width_outer_m;
  c.inner_width_m = 2.0 * g.half_width_inner_m;
  c.struck_volume_m3 = g.struck_volume_m3;
  return c;
}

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
