#pragma once
/// @file
/// The backhoe arm model: a swing joint about a vertical axis followed by three revolute joints
/// (boom, stick, bucket) about parallel horizontal axes, loaded from URDF with urdfdom.
///
/// Frames (Drake notation): B is the robot base frame (the URDF root link), L a link frame,
/// T the `bucket_tip` frame. `X_BL` is the pose of link L in B; `p_BT` the tip position in B.
///
/// Task space is [x y z psi]: the bucket tip position p_BT in B [m] and the bucket angle psi [rad].
/// psi is the bucket's own angle: the angle, in the arm plane, of the chord from the bucket tip
/// (the cutting edge, the bucket_tip frame's origin) to the bucket pivot (the bucket joint's
/// axis), measured from the horizontal "forward" direction of the arm plane, positive rotating
/// up (about the boom axis). The tip frame's orientation does not enter (a tip frame with x
/// along the bucket, the usual ROS way, gives the same psi). With the shipped URDFs (whose tip
/// frame's x axis lies along that chord) psi = 0 is the level carry pose (bucket opening facing
/// up), psi ~ pi/2 is the digging pose (teeth down), psi ~ pi is dumping (opening facing down).
/// Because the three pitch axes are parallel, psi is linear in the joints:
///   psi = psi_offset() + psi_coefficients().dot(q).
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace backhoe {

/// Number of actuated joints: swing, boom, stick, bucket.
inline constexpr int kNumJoints = 4;

/// Joint positions [rad], ordered swing, boom, stick, bucket.
struct JointState {
  Eigen::Vector4d q = Eigen::Vector4d::Zero();
};

/// A bucket pose in task space: tip position in the base frame [m] and bucket angle psi [rad].
struct TaskPose {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  double psi = 0.0;
};

/// Limits of one joint, as read from the URDF <limit> element.
struct JointLimits {
  double lower_rad = 0.0;
  double upper_rad = 0.0;
  double velocity_rad_s = 0.0;
  double effort_nm = 0.0;
  /// The `acceleration` attribute of <limit> [rad/s^2], our extension (URDF has none; urdfdom
  /// ignores the attribute): what the joint's drive can give the loaded arm. 0 = not given.
  double acceleration_rad_s2 = 0.0;
};

/// The link frames FK reports, in this order. kBucketTip is the fixed `bucket_tip` frame.
enum class LinkId : int {
  kBase = 0,
  kUpper = 1,
  kBoom = 2,
  kStick = 3,
  kBucket = 4,
  kBucketTip = 5
};
inline constexpr int kNumLinks = 6;

/// A primitive collision shape attached to a link.
struct LinkShape {
  enum class Type { kBox, kCylinder, kSphere };
  LinkId link = LinkId::kBase;
  Type type = Type::kBox;
  /// Box: full extents (x, y, z) [m]. Cylinder: (radius, length, 0), axis along the shape's z.
  /// Sphere: (radius, 0, 0).
  Eigen::Vector3d size = Eigen::Vector3d::Zero();
  /// Pose of the shape frame S in its link frame L.
  Eigen::Isometry3d X_LS = Eigen::Isometry3d::Identity();
  /// The URDF <collision name="..."> attribute, or "<link>_<index>" when absent.
  std::string name;
};

/// Radius of a sphere about the shape frame's origin that contains the shape, for cheap
/// broad-phase tests.
inline double bounding_radius(const LinkShape& shape) {
  switch (shape.type) {
    case LinkShape::Type::kBox:
      return 0.5 * shape.size.norm();
    case LinkShape::Type::kCylinder:
      return std::hypot(shape.size.x(), 0.5 * shape.size.y());
    case LinkShape::Type::kSphere:
      return shape.size.x();
  }
  return 0.0;
}

/// Mass properties of one link, from the URDF <inertial> element (zero mass when absent).
struct LinkInertial {
  double mass_kg = 0.0;
  Eigen::Vector3d p_LCom = Eigen::Vector3d::Zero();
  Eigen::Matrix3d I_Com = Eigen::Matrix3d::Zero();  ///< about the COM, in the link frame [kg m^2]
};

/// Pose of every link frame in the base frame, indexed by LinkId.
using LinkPoses = std::array<Eigen::Isometry3d, kNumLinks>;

enum class IkStatus {
  kOk,           ///< q is a solution inside the joint limits
  kUnreachable,  ///< no arm configuration reaches the pose, limits aside
  kOutOfLimits,  ///< configurations reach the pose, but none inside the joint limits
  kInvalidInput  ///< the pose had a NaN or infinite value
};
const char* to_string(IkStatus status);

struct IkResult {
  IkStatus status = IkStatus::kInvalidInput;
  /// The chosen solution; meaningful only when status == kOk.
  Eigen::Vector4d q = Eigen::Vector4d::Zero();
  /// Human-readable reason when status != kOk (names the pose and the violated limit).
  std::string message;
  bool ok() const { return status == IkStatus::kOk; }
};

/// Thrown for a URDF that cannot be read or does not have the structure a backhoe needs.
/// The message names the file and what is wrong.
class RobotModelError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A backhoe arm. Immutable after loading; all queries are const and thread-safe.
class Backhoe {
 public:
  /// Loads and checks a URDF file. Throws RobotModelError naming the file and the problem.
  static Backhoe from_urdf_file(const std::string& path);
  /// Same as from_urdf_file, from XML text; `source_name` is used in error messages.
  static Backhoe from_urdf_string(const std::string& xml, const std::string& source_name);

  const std::string& name() const { return name_; }
  /// The file (or source name) this model was loaded from.
  const std::string& source() const { return source_; }
  /// The URDF text, so other subsystems (Bullet) build from exactly the same model.
  const std::string& urdf_xml() const { return urdf_xml_; }

  /// URDF names of the link frames, indexed by LinkId.
  const std::array<std::string, kNumLinks>& link_names() const { return link_names_; }
  /// URDF names of the joints: swing, boom, stick, bucket.
  const std::array<std::string, kNumJoints>& joint_names() const { return joint_names_; }
  const std::array<JointLimits, kNumJoints>& limits() const { return limits_; }
  /// Per-joint acceleration limits [rad/s^2]: each joint's URDF `acceleration` limit, capped at
  /// `cap_rad_s2` (a planner's setting); `cap_rad_s2` for joints without one.
  Eigen::Vector4d acceleration_limits(double cap_rad_s2) const;
  const std::array<LinkInertial, kNumLinks>& inertials() const { return inertials_; }
  /// Collision primitives of every link (the bucket has several: floor, back, side plates).
  const std::vector<LinkShape>& collision_shapes() const { return shapes_; }

  /// True when every joint is within [lower - tol, upper + tol] and finite.
  bool within_limits(const Eigen::Vector4d& q, double tol_rad = 1e-9) const;

  /// Pose of every link frame in the base frame.
  LinkPoses forward_kinematics(const Eigen::Vector4d& q) const;
  /// Pose of the bucket_tip frame in the base frame.
  Eigen::Isometry3d tip_pose(const Eigen::Vector4d& q) const;
  /// Task-space pose [p_BT, psi] for joint positions q. psi is the linear expression above, not
  /// wrapped (so it is continuous in q); compare psi values modulo 2 pi.
  TaskPose task_pose(const Eigen::Vector4d& q) const;

  /// Closed-form inverse kinematics. Among the solutions inside the joint limits (forward or
  /// backward reach, elbow up or down, swing wrapped by 2 pi) returns the one closest to q_ref
  /// (weighted joint distance, swing wrapped), or the one closest to the middle of the limits
  /// without q_ref. Never throws for unreachable poses: the status says why.
  /// The distance is sum_i ((q_i - ref_i) / velocity_limit_i)^2 (time-like), the swing difference
  /// wrapped to (-pi, pi]. A joint counts as inside its limits within within_limits()'s default
  /// tolerance (1e-9 rad). pose.psi may be given modulo 2 pi.
  IkResult inverse_kinematics(const TaskPose& pose,
                              const std::optional<Eigen::Vector4d>& q_ref = std::nullopt) const;
  /// Every joint solution of the pose, limits ignored (up to 4), with angles wrapped to (-pi, pi].
  std::vector<Eigen::Vector4d> inverse_kinematics_all(const TaskPose& pose) const;

  /// Geometric Jacobian [linear; angular] (6x4) of a point p_L fixed in link `link`, in the base
  /// frame.
  Eigen::Matrix<double, 6, 4> geometric_jacobian(
      const Eigen::Vector4d& q, LinkId link,
      const Eigen::Vector3d& p_L = Eigen::Vector3d::Zero()) const;
  /// The same from the link poses of forward_kinematics(q), for callers that already have them
  /// (one FK for several points).
  Eigen::Matrix<double, 6, 4> geometric_jacobian(
      const LinkPoses& X, LinkId link, const Eigen::Vector3d& p_L = Eigen::Vector3d::Zero()) const;
  /// Task Jacobian d[x y z psi]/dq (4x4).
  Eigen::Matrix4d task_jacobian(const Eigen::Vector4d& q) const;
  /// The same from the link poses of forward_kinematics(q).
  Eigen::Matrix4d task_jacobian(const LinkPoses& X) const;

  /// psi = psi_offset() + psi_coefficients().dot(q); coefficients are (0, +-1, +-1, +-1).
  double psi_offset() const { return psi_offset_; }
  const Eigen::Vector4d& psi_coefficients() const { return psi_coeff_; }

  /// A point on the swing axis, in the base frame [m], and the axis direction (unit, vertical).
  const Eigen::Vector3d& swing_axis_point() const { return swing_point_; }
  const Eigen::Vector3d& swing_axis() const { return swing_axis_; }
  /// Largest distance from the swing axis the tip can reach, limits ignored [m] (for scene checks):
  /// |boom foot radius| + boom + stick + bucket lengths, combined with the lateral offset.
  double max_reach() const;

 private:
  Backhoe() = default;
  struct Joint {
    Eigen::Isometry3d X_PJ = Eigen::Isometry3d::Identity();  ///< joint frame in parent link frame
    Eigen::Vector3d axis_J = Eigen::Vector3d::UnitZ();       ///< unit axis in the joint frame
  };
  void compute_planar_model();
  /// A closed-form IK solution before wrapping into the limits.
  struct IkCandidate {
    Eigen::Vector4d q = Eigen::Vector4d::Zero();
    bool backward = false;  ///< swing turned ~pi: the tip is behind the arm plane's origin
  };
  /// At most four candidates in place (no allocation on the IK path).
  struct IkCandidates {
    std::array<IkCandidate, 4> items;
    int size = 0;
    const IkCandidate* begin() const { return items.data(); }
    const IkCandidate* end() const { return items.data() + size; }
    bool empty() const { return size == 0; }
  };
  /// Up to four solutions (forward/backward reach x two elbows), limits ignored; angles may
  /// differ from the wrapped ones by multiples of 2 pi. When there are none, *why_unreachable
  /// says why. swing_hint [rad] is used when the swing is undetermined (tip on the swing axis).
  IkCandidates solve_ik(const TaskPose& pose, double swing_hint,
                        std::string* why_unreachable) const;
  /// The tip's height along the swing axis, its coordinates (x0, y0) in the zero-swing radial
  /// and tangential directions, and its distance rho from the axis: what both IK paths start
  /// from.
  std::array<double, 4> tip_in_swing_frame(const Eigen::Vector3d& p_BT) const;
  /// The solution inverse_kinematics() returns when the pose has one inside the limits, found
  /// without the transcendental calls of the candidates the limits reject: every candidate's
  /// joint directions (cosine, sine) come from products, a candidate whose direction is clearly
  /// outside a joint's limits is dropped before any atan2 or acos, and the survivors are
  /// computed, wrapped and ranked with exactly the expressions of the general path. False
  /// (nothing written) when the pose is unreachable, the swing is free or no survivor is inside
  /// the limits: the general path then decides and explains.
  bool solve_ik_within_limits(const TaskPose& pose, const Eigen::Vector4d& ref,
                              Eigen::Vector4d* q) const;
  void compute_limit_cones();

  std::string name_;
  std::string source_;
  std::string urdf_xml_;
  std::array<std::string, kNumLinks> link_names_;
  std::array<std::string, kNumJoints> joint_names_;
  std::array<JointLimits, kNumJoints> limits_{};
  std::array<LinkInertial, kNumLinks> inertials_{};
  std::array<Joint, kNumJoints> joints_{};
  Eigen::Isometry3d X_BucketTip_ = Eigen::Isometry3d::Identity();  ///< tip frame in bucket frame
  std::vector<LinkShape> shapes_;

  // Planar model derived at load time from the zero configuration (see compute_planar_model).
  Eigen::Vector3d swing_point_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d swing_axis_ = Eigen::Vector3d::UnitZ();
  double swing_sign_ = 1.0;
  Eigen::Vector3d e_r0_ = Eigen::Vector3d::UnitX();  ///< arm-plane forward direction at q = 0
  Eigen::Vector3d e_a0_ = Eigen::Vector3d::UnitY();  ///< boom axis at q = 0 (positive psi about it)
  double lateral_offset_ = 0.0;                      ///< constant offset of the arm plane along e_a
  Eigen::Vector2d p2_ = Eigen::Vector2d::Zero();     ///< boom pivot (r, h) in the arm plane
  std::array<double, 3> len_{};                      ///< boom, stick, bucket (pivot to tip) lengths
  std::array<double, 3> alpha0_{};                   ///< link directions in the arm plane at q = 0
  Eigen::Vector4d psi_coeff_ = Eigen::Vector4d::Zero();
  double psi_offset_ = 0.0;
  /// Joint limits as cones of directions: the angle a is inside [lower, upper] (modulo 2 pi,
  /// with a margin) when (cos a, sin a) . (cos mid, sin mid) >= cos_min; `all` when the limits
  /// span a full turn.
  struct LimitCone {
    double cos_mid = 1.0, sin_mid = 0.0, cos_min = -1.0;
    bool all = true;
    bool single_turn = false;  ///< upper - lower (with the tolerance) is less than a turn
  };
  std::array<LimitCone, kNumJoints> limit_cones_{};
  /// Constant rotations of the fast IK: unit(-alpha0[0]), unit(alpha0[0] - alpha0[1]),
  /// unit(alpha0[1] - alpha0[2]) as (cos, sin).
  std::array<double, 2> rot_boom_{}, rot_stick_{}, rot_bucket_{};
};

/// Wraps an angle to (-pi, pi].
double wrap_angle(double angle_rad);

}  // namespace backhoe
