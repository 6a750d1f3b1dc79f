#include "core/robot/backhoe.h"

#include <console_bridge/console.h>
#include <tinyxml.h>
#include <urdf_parser/urdf_parser.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <map>
#include <mutex>
#include <sstream>
#include <utility>

namespace backhoe {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2.0 * kPi;
constexpr double kRadToDeg = 180.0 / kPi;

/// Largest sine of the misalignment angle accepted for "vertical", "horizontal" and "parallel"
/// axes. The planar model treats accepted axes as exact, so a misalignment of e [rad] shows up as
/// IK errors of about e * reach.
constexpr double kAxisTolerance = 1e-6;

/// Relative slack on the law of cosines at full extension / full fold, so poses computed by FK at
/// a singular configuration stay reachable despite rounding.
constexpr double kCosineSlack = 1e-12;

std::string fmt(double value, int precision = 6) {
  std::ostringstream out;
  out << std::setprecision(precision) << value;
  return out.str();
}

std::string fmt(const Eigen::Vector3d& v, int precision = 6) {
  return "(" + fmt(v.x(), precision) + ", " + fmt(v.y(), precision) + ", " + fmt(v.z(), precision) +
         ")";
}

std::string fmt_deg(double angle_rad) { return fmt(angle_rad * kRadToDeg, 6) + " deg"; }

std::string fmt_pose(const TaskPose& pose) {
  // Full precision so a failure report is a ready regression test.
  return "p_BT = " + fmt(pose.p, 17) + " m, psi = " + fmt(pose.psi, 17) + " rad";
}

/// "file:line: what", or "file: what" when the line is unknown.
[[noreturn]] void fail(const std::string& source, int line, const std::string& what) {
  std::string where = source;
  if (line > 0) where += ":" + std::to_string(line);
  throw RobotModelError(where + ": " + what);
}

Eigen::Isometry3d to_isometry(const urdf::Pose& pose) {
  Eigen::Quaterniond q(pose.rotation.w, pose.rotation.x, pose.rotation.y, pose.rotation.z);
  q.normalize();
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = q.toRotationMatrix();
  X.translation() = Eigen::Vector3d(pose.position.x, pose.position.y, pose.position.z);
  return X;
}

const char* joint_type_name(int type) {
  switch (type) {
    case urdf::Joint::REVOLUTE:
      return "revolute";
    case urdf::Joint::CONTINUOUS:
      return "continuous";
    case urdf::Joint::PRISMATIC:
      return "prismatic";
    case urdf::Joint::FLOATING:
      return "floating";
    case urdf::Joint::PLANAR:
      return "planar";
    case urdf::Joint::FIXED:
      return "fixed";
    default:
      return "unknown";
  }
}

/// Collects what urdfdom reports through console_bridge while parsing, so parse failures can say
/// why instead of printing to stderr.
class ConsoleCapture : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char* /*filename*/,
           int /*line*/) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_WARN) messages_.push_back(text);
  }
  std::string joined() const {
    std::string out;
    for (const std::string& m : messages_) {
      if (!out.empty()) out += "; ";
      out += m;
    }
    return out;
  }

 private:
  std::vector<std::string> messages_;
};

/// console_bridge has one global output handler; loading from several threads swaps it in turn.
std::mutex& console_mutex() {
  static std::mutex mutex;
  return mutex;
}

/// Line numbers of the <joint> and <link> elements, for error messages.
struct XmlLines {
  std::map<std::string, int> joint;
  std::map<std::string, int> link;
  std::map<std::string, double> acceleration;  ///< <limit acceleration="..."> per joint
  double acceleration_of(const std::string& name) const {
    auto it = acceleration.find(name);
    return it == acceleration.end() ? 0.0 : it->second;
  }
  int of_joint(const std::string& name) const {
    auto it = joint.find(name);
    return it == joint.end() ? 0 : it->second;
  }
  int of_link(const std::string& name) const {
    auto it = link.find(name);
    return it == link.end() ? 0 : it->second;
  }
};

// ---- Every number of the URDF, checked where the file states it (urdfdom reads "nan" and "inf"
// as numbers, and a NaN mass surfaced only in the Bullet execution or as another complaint).

/// The numbers of attribute `attr` of `e` (space separated), or nothing when it is absent.
/// Fails naming the element, its line and the text when one is not a finite number or the count
/// is not `count`.
std::vector<double> numbers_of(const TiXmlElement* e, const char* attr, size_t count,
                               const std::string& owner, const std::string& source) {
  const char* text = e->Attribute(attr);
  if (text == nullptr) return {};
  std::vector<double> out;
  const char* p = text;
  for (;;) {
    while (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r') ++p;
    if (*p == '\0') break;
    char* end = nullptr;
    const double v = std::strtod(p, &end);
    if (end == p || !std::isfinite(v)) {
      fail(source, e->Row(),
           owner + " <" + e->Value() + " " + attr + "=\"" + text + "\">: expected " +
               std::to_string(count) + " finite number" + (count > 1 ? "s" : ""));
    }
    out.push_back(v);
    p = end;
  }
  if (out.size() != count) {
    fail(source, e->Row(),
         owner + " <" + e->Value() + " " + attr + "=\"" + text + "\">: got " +
             std::to_string(out.size()) + " numbers, expected " + std::to_string(count));
  }
  return out;
}

/// One number that must be > 0 (`positive`) or >= 0, with its unit in the message.
void check_physical(const TiXmlElement* e, const char* attr, bool positive, const char* what,
                    const std::string& owner, const std::string& source) {
  const std::vector<double> v = numbers_of(e, attr, 1, owner, source);
  if (!v.empty() && !(positive ? v[0] > 0.0 : v[0] >= 0.0)) {
    fail(source, e->Row(),
         owner + " <" + e->Value() + " " + attr + "=\"" + e->Attribute(attr) + "\">: expected " +
             what + (positive ? " > 0" : " >= 0"));
  }
}

void check_origin(const TiXmlElement* parent, const std::string& owner, const std::string& source) {
  if (const TiXmlElement* o = parent->FirstChildElement("origin")) {
    numbers_of(o, "xyz", 3, owner, source);
    numbers_of(o, "rpy", 3, owner, source);
  }
}

void check_link_numbers(const TiXmlElement* link, const std::string& source) {
  const std::string owner =
      std::string("link '") + (link->Attribute("name") ? link->Attribute("name") : "?") + "'";
  if (const TiXmlElement* in = link->FirstChildElement("inertial")) {
    check_origin(in, owner, source);
    if (const TiXmlElement* m = in->FirstChildElement("mass")) {
      check_physical(m, "value", true, "a mass [kg]", owner, source);
    }
    if (const TiXmlElement* i = in->FirstChildElement("inertia")) {
      double v[6] = {};
      const char* names[6] = {"ixx", "ixy", "ixz", "iyy", "iyz", "izz"};
      for (int k = 0; k < 6; ++k) {
        const std::vector<double> x = numbers_of(i, names[k], 1, owner, source);
        if (!x.empty()) v[k] = x[0];
      }
      Eigen::Matrix3d I;
      I << v[0], v[1], v[2], v[1], v[3], v[4], v[2], v[4], v[5];
      // A rigid body's inertia is positive definite and its principal moments obey the triangle
      // inequality (each at most the sum of the other two).
      const Eigen::Vector3d moments =
          Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(I).eigenvalues();
      const double tol = 1e-9 * std::max(1.0, moments.cwiseAbs().maxCoeff());
      if (!(moments.minCoeff() > 0.0) || moments[2] > moments[0] + moments[1] + tol) {
        fail(source, i->Row(),
             owner + " <inertia>: principal moments " + fmt(moments, 6) +
                 " kg m^2, expected a positive definite inertia whose moments obey the "
                 "triangle inequality");
      }
    }
  }
  for (const char* kind : {"collision", "visual"}) {
    for (const TiXmlElement* c = link->FirstChildElement(kind); c != nullptr;
         c = c->NextSiblingElement(kind)) {
      check_origin(c, owner, source);
      const TiXmlElement* g = c->FirstChildElement("geometry");
      if (g == nullptr) continue;
      if (const TiXmlElement* b = g->FirstChildElement("box")) {
        const std::vector<double> size = numbers_of(b, "size", 3, owner, source);
        if (!size.empty() && !(std::min({size[0], size[1], size[2]}) > 0.0)) {
          fail(source, b->Row(),
               owner + " <box size=\"" + b->Attribute("size") +
                   "\">: expected three lengths > 0 [m]");
        }
      }
      if (const TiXmlElement* cy = g->FirstChildElement("cylinder")) {
        check_physical(cy, "radius", true, "a radius [m]", owner, source);
        check_physical(cy, "length", true, "a length [m]", owner, source);
      }
      if (const TiXmlElement* sp = g->FirstChildElement("sphere")) {
        check_physical(sp, "radius", true, "a radius [m]", owner, source);
      }
    }
  }
}

void check_joint_numbers(const TiXmlElement* joint, const std::string& source) {
  const std::string owner =
      std::string("joint '") + (joint->Attribute("name") ? joint->Attribute("name") : "?") + "'";
  check_origin(joint, owner, source);
  if (const TiXmlElement* a = joint->FirstChildElement("axis"))
    numbers_of(a, "xyz", 3, owner, source);
  if (const TiXmlElement* l = joint->FirstChildElement("limit")) {
    numbers_of(l, "lower", 1, owner, source);
    numbers_of(l, "upper", 1, owner, source);
    numbers_of(l, "velocity", 1, owner, source);  // > 0 checked with the chain's joints
    check_physical(l, "effort", true, "an effort [N m]", owner, source);
  }
  if (const TiXmlElement* d = joint->FirstChildElement("dynamics")) {
    check_physical(d, "damping", false, "a damping [N m s/rad]", owner, source);
    check_physical(d, "friction", false, "a friction [N m]", owner, source);
  }
}

/// Parses the raw XML (for syntax errors with line numbers and checks urdfdom reports poorly).
XmlLines scan_xml(const std::string& xml, const std::string& source) {
  TiXmlDocument doc;
  doc.Parse(xml.c_str());
  if (doc.Error()) {
    fail(source, doc.ErrorRow(), std::string("XML parse error: ") + doc.ErrorDesc());
  }
  const TiXmlElement* robot = doc.RootElement();
  if (robot == nullptr) fail(source, 0, "XML parse error: no root element");
  if (std::string(robot->Value()) != "robot") {
    fail(source, robot->Row(),
         std::string("root element is <") + robot->Value() + ">, expected <robot>");
  }
  XmlLines lines;
  for (const TiXmlElement* e = robot->FirstChildElement("link"); e != nullptr;
       e = e->NextSiblingElement("link")) {
    if (const char* name = e->Attribute("name")) lines.link.emplace(name, e->Row());
    check_link_numbers(e, source);
  }
  for (const TiXmlElement* e = robot->FirstChildElement("joint"); e != nullptr;
       e = e->NextSiblingElement("joint")) {
    const char* name = e->Attribute("name");
    const char* type = e->Attribute("type");
    if (name == nullptr) continue;  // urdfdom reports it
    lines.joint.emplace(name, e->Row());
    check_joint_numbers(e, source);
    const std::string type_str = type ? type : "";
    if ((type_str == "revolute" || type_str == "prismatic") &&
        e->FirstChildElement("limit") == nullptr) {
      fail(source, e->Row(),
           std::string("joint '") + name + "' (type " + type_str +
               ") has no <limit> element; expected <limit lower=\"...\" upper=\"...\" "
               "velocity=\"...\" effort=\"...\"/> in radians and rad/s");
    }
    const TiXmlElement* limit = e->FirstChildElement("limit");
    if (const char* acc = limit ? limit->Attribute("acceleration") : nullptr) {
      char* end = nullptr;
      const double a = std::strtod(acc, &end);
      if (end == acc || *end != '\0' || !std::isfinite(a) || !(a > 0.0)) {
        fail(source, limit->Row(),
             std::string("joint '") + name + "' has acceleration limit \"" + acc +
                 "\"; expected a number > 0 [rad/s^2]");
      }
      lines.acceleration.emplace(name, a);
    }
  }
  return lines;
}

urdf::ModelInterfaceSharedPtr parse_urdf(const std::string& xml, const std::string& source) {
  std::lock_guard<std::mutex> lock(console_mutex());
  ConsoleCapture capture;
  console_bridge::useOutputHandler(&capture);
  urdf::ModelInterfaceSharedPtr model;
  std::string exception_text;
  try {
    model = urdf::parseURDF(xml);
  } catch (const std::exception& e) {
    exception_text = e.what();
  }
  console_bridge::restorePreviousOutputHandler();
  if (!model) {
    std::string why = capture.joined();
    if (!exception_text.empty()) why += (why.empty() ? "" : "; ") + exception_text;
    if (why.empty()) why = "urdfdom gave no reason";
    fail(source, 0, "URDF parse failed: " + why);
  }
  return model;
}

/// urdfdom accepts links whose parent chain is a loop when the loop is not reachable from the
/// root (found by fuzz_urdf: every walk up such a chain would never end). Rejects them, naming
/// one link of the loop.
void check_parent_chains(const urdf::ModelInterface& model, const std::string& source) {
  const size_t n = model.links_.size();
  for (const auto& [name, link] : model.links_) {
    size_t steps = 0;
    for (urdf::LinkConstSharedPtr l = link; l; l = l->getParent()) {
      if (++steps > n) {
        fail(source, 0,
             "link '" + name + "': its parent links form a loop (a URDF must be a tree)");
      }
    }
  }
}

int link_depth(const urdf::LinkConstSharedPtr& link) {
  int depth = 0;
  for (auto l = link->getParent(); l; l = l->getParent()) ++depth;
  return depth;
}

/// True when `ancestor` is `link` or one of its ancestors.
bool is_ancestor_or_self(const urdf::LinkConstSharedPtr& ancestor,
                         const urdf::LinkConstSharedPtr& link) {
  for (urdf::LinkConstSharedPtr l = link; l; l = l->getParent()) {
    if (l == ancestor) return true;
  }
  return false;
}

/// Pose of `link` in `ancestor`, composing the (fixed) joint origins in between.
Eigen::Isometry3d pose_in_ancestor(const urdf::LinkConstSharedPtr& ancestor,
                                   const urdf::LinkConstSharedPtr& link) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  for (urdf::LinkConstSharedPtr l = link; l && l != ancestor; l = l->getParent()) {
    X = to_isometry(l->parent_joint->parent_to_joint_origin_transform) * X;
  }
  return X;
}

LinkInertial to_inertial(const urdf::Inertial& in) {
  LinkInertial out;
  out.mass_kg = in.mass;
  const Eigen::Isometry3d X_LI = to_isometry(in.origin);
  out.p_LCom = X_LI.translation();
  Eigen::Matrix3d I_I;
  I_I << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
  out.I_Com = X_LI.linear() * I_I * X_LI.linear().transpose();
  return out;
}

/// Adds `b` (expressed in a's link frame) to `a`, with the parallel axis theorem.
LinkInertial lump(const LinkInertial& a, const LinkInertial& b) {
  const double m = a.mass_kg + b.mass_kg;
  if (m <= 0.0) return a;
  LinkInertial out;
  out.mass_kg = m;
  out.p_LCom = (a.mass_kg * a.p_LCom + b.mass_kg * b.p_LCom) / m;
  auto shifted = [&](const LinkInertial& part) {
    const Eigen::Vector3d d = part.p_LCom - out.p_LCom;
    return Eigen::Matrix3d(part.I_Com +
                           part.mass_kg *
                               (d.squaredNorm() * Eigen::Matrix3d::Identity() - d * d.transpose()));
  };
  out.I_Com = shifted(a) + shifted(b);
  return out;
}

Eigen::Vector2d unit(double angle) { return Eigen::Vector2d(std::cos(angle), std::sin(angle)); }

// The wrapped IK solutions of one query, as a range over a fixed array.
struct IkSpan {
  const std::pair<Eigen::Vector4d, bool>* first;
  const std::pair<Eigen::Vector4d, bool>* last;
  const std::pair<Eigen::Vector4d, bool>* begin() const { return first; }
  const std::pair<Eigen::Vector4d, bool>* end() const { return last; }
  const std::pair<Eigen::Vector4d, bool>& front() const { return *first; }
  size_t size() const { return static_cast<size_t>(last - first); }
};

}  // namespace

const char* to_string(IkStatus status) {
  switch (status) {
    case IkStatus::kOk:
      return "ok";
    case IkStatus::kUnreachable:
      return "unreachable";
    case IkStatus::kOutOfLimits:
      return "out_of_limits";
    case IkStatus::kInvalidInput:
      return "invalid_input";
  }
  return "unknown";
}

double wrap_angle(double angle_rad) {
  // Already in (-pi, pi]: std::remainder would return it unchanged (n = 0; -pi is mapped below),
  // so the library call (a third of the closed-form IK's time) is skipped.
  if (angle_rad > -kPi && angle_rad <= kPi) return angle_rad;
  if (!std::isfinite(angle_rad)) return angle_rad;
  double a = std::remainder(angle_rad, kTwoPi);  // [-pi, pi]
  if (a <= -kPi) a += kTwoPi;
  return a;
}

namespace {

urdf::LinkConstSharedPtr child_of(const urdf::ModelInterface& model,
                                  const urdf::JointConstSharedPtr& j) {
  return urdf::LinkConstSharedPtr(model.getLink(j->child_link_name));
}
urdf::LinkConstSharedPtr parent_of(const urdf::ModelInterface& model,
                                   const urdf::JointConstSharedPtr& j) {
  return urdf::LinkConstSharedPtr(model.getLink(j->parent_link_name));
}

/// The four actuated joints, in chain order; fails unless there are exactly four in one chain.
std::vector<urdf::JointConstSharedPtr> actuated_chain(const urdf::ModelInterface& model,
                                                      const urdf::LinkConstSharedPtr& root,
                                                      const XmlLines& lines,
                                                      const std::string& src) {
  std::vector<urdf::JointConstSharedPtr> moving;
  for (const auto& [name, joint] : model.joints_) {
    if (joint->type != urdf::Joint::FIXED) moving.push_back(joint);
  }
  // Chain order; ties (only possible on a branched tree) in document order, for stable messages.
  std::sort(moving.begin(), moving.end(), [&](const auto& a, const auto& b) {
    const int da = link_depth(child_of(model, a)), db = link_depth(child_of(model, b));
    if (da != db) return da < db;
    const int la = lines.of_joint(a->name), lb = lines.of_joint(b->name);
    return la != lb ? la < lb : a->name < b->name;
  });
  if (moving.size() != static_cast<size_t>(kNumJoints)) {
    std::string names;
    for (const auto& j : moving) names += (names.empty() ? "" : ", ") + ("'" + j->name + "'");
    fail(src, 0,
         "found " + std::to_string(moving.size()) + " non-fixed joints (" +
             (names.empty() ? std::string("none") : names) +
             "); a backhoe needs exactly 4 (swing, boom, stick, bucket) in a single chain from "
             "the root link '" +
             root->name + "'");
  }
  for (int k = 1; k < kNumJoints; ++k) {
    if (!is_ancestor_or_self(child_of(model, moving[k - 1]), parent_of(model, moving[k]))) {
      fail(src, lines.of_joint(moving[k]->name),
           "joints '" + moving[k - 1]->name + "' and '" + moving[k]->name +
               "' are on different branches; the 4 non-fixed joints must form a single chain "
               "from the root link '" +
               root->name + "'");
    }
  }
  return moving;
}

/// What the model keeps of one actuated joint.
struct ActuatedJoint {
  JointLimits limits;
  Eigen::Isometry3d X_PJ = Eigen::Isometry3d::Identity();  ///< in the previous moving link
  Eigen::Vector3d axis_J = Eigen::Vector3d::UnitZ();       ///< unit
};

/// Joint k of the chain, checked: revolute, limits lower < upper, velocity > 0, a non-zero axis.
ActuatedJoint read_actuated_joint(const urdf::ModelInterface& model,
                                  const std::vector<urdf::JointConstSharedPtr>& moving, int k,
                                  const urdf::LinkConstSharedPtr& root, const XmlLines& lines,
                                  const std::string& src) {
  const urdf::JointConstSharedPtr& j = moving[k];
  const int line = lines.of_joint(j->name);
  if (j->type != urdf::Joint::REVOLUTE) {
    fail(src, line,
         "joint '" + j->name + "' is " + joint_type_name(j->type) +
             "; every actuated joint (swing, boom, stick, bucket) must be revolute");
  }
  if (!j->limits) fail(src, line, "joint '" + j->name + "' has no <limit> element");
  const urdf::JointLimits& lim = *j->limits;
  if (!std::isfinite(lim.lower) || !std::isfinite(lim.upper) || !(lim.lower < lim.upper)) {
    fail(src, line,
         "joint '" + j->name + "' has lower limit " + fmt(lim.lower) + " rad (" +
             fmt_deg(lim.lower) + ") >= upper limit " + fmt(lim.upper) + " rad (" +
             fmt_deg(lim.upper) + "); expected lower < upper, in radians");
  }
  if (!std::isfinite(lim.velocity) || !(lim.velocity > 0.0)) {
    fail(
        src, line,
        "joint '" + j->name + "' has velocity limit " + fmt(lim.velocity) + " rad/s; expected > 0");
  }
  const Eigen::Vector3d axis(j->axis.x, j->axis.y, j->axis.z);
  if (!(axis.norm() > 1e-12)) fail(src, line, "joint '" + j->name + "' has a zero axis");
  ActuatedJoint out;
  out.limits =
      JointLimits{lim.lower, lim.upper, lim.velocity, lim.effort, lines.acceleration_of(j->name)};
  const urdf::LinkConstSharedPtr previous = k == 0 ? root : child_of(model, moving[k - 1]);
  out.X_PJ = pose_in_ancestor(previous, parent_of(model, j)) *
             to_isometry(j->parent_to_joint_origin_transform);
  out.axis_J = axis.normalized();
  return out;
}

/// The six link frames: root, the child of each actuated joint, and `bucket_tip` (a fixed
/// descendant of the bucket link).
std::array<urdf::LinkConstSharedPtr, kNumLinks> link_frames(
    const urdf::ModelInterface& model, const std::vector<urdf::JointConstSharedPtr>& moving,
    const urdf::LinkConstSharedPtr& root, const XmlLines& lines, const std::string& src) {
  std::array<urdf::LinkConstSharedPtr, kNumLinks> links;
  links[0] = root;
  for (int k = 0; k < kNumJoints; ++k) links[k + 1] = child_of(model, moving[k]);
  const urdf::LinkConstSharedPtr bucket = links[static_cast<int>(LinkId::kBucket)];
  const urdf::LinkConstSharedPtr tip = model.getLink("bucket_tip");
  if (!tip) {
    fail(src, 0,
         "no link named 'bucket_tip'; the bucket link '" + bucket->name +
             "' needs a 'bucket_tip' frame (cutting edge) attached by a fixed joint");
  }
  if (tip == bucket || !is_ancestor_or_self(bucket, tip)) {
    const std::string parent = tip->getParent() ? tip->getParent()->name : std::string("none");
    fail(src, lines.of_link("bucket_tip"),
         "link 'bucket_tip' is not attached to the bucket link '" + bucket->name +
             "' by a fixed joint (its parent link is '" + parent + "')");
  }
  links[static_cast<int>(LinkId::kBucketTip)] = tip;
  return links;
}

/// The swing axis vertical, the boom axis horizontal, stick and bucket parallel to the boom;
/// `axes_B` are the joint axes in the base frame at q = 0.
void check_joint_axes(const std::array<Eigen::Vector3d, kNumJoints>& axes_B,
                      const std::array<std::string, kNumJoints>& names,
                      const std::string& root_name, const XmlLines& lines, const std::string& src) {
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d a_swing = axes_B[0];
  if (a_swing.cross(up).norm() > kAxisTolerance) {
    fail(src, lines.of_joint(names[0]),
         "joint '" + names[0] + "' axis in the base frame '" + root_name + "' at q = 0 is " +
             fmt(a_swing, 9) +
             "; the first (swing) joint must turn about a vertical axis, parallel to the base "
             "z axis");
  }
  const Eigen::Vector3d a_boom = axes_B[1];
  if (std::abs(a_boom.dot(up)) > kAxisTolerance) {
    fail(src, lines.of_joint(names[1]),
         "joint '" + names[1] + "' axis in the base frame at q = 0 is " + fmt(a_boom, 9) +
             ", which is not horizontal; the boom axis must be perpendicular "
             "to the swing axis");
  }
  for (int k = 2; k < kNumJoints; ++k) {
    const Eigen::Vector3d a = axes_B[k];
    if (a.cross(a_boom).norm() > kAxisTolerance) {
      fail(src, lines.of_joint(names[k]),
           "joint '" + names[k] + "' axis in the base frame at q = 0 is " + fmt(a, 9) +
               ", not parallel to the boom axis " + fmt(a_boom, 9) +
               " (antiparallel is fine); boom, stick and bucket must turn about parallel "
               "horizontal axes");
    }
  }
}

/// One URDF <collision> as a primitive on its body (`X_BodyL`: the URDF link in the body).
LinkShape to_shape(const urdf::Collision& col, const urdf::Link& l, size_t index, int body,
                   const Eigen::Isometry3d& X_BodyL, const XmlLines& lines,
                   const std::string& src) {
  LinkShape shape;
  shape.link = static_cast<LinkId>(body);
  shape.name = col.name.empty() ? l.name + "_" + std::to_string(index) : col.name;
  shape.X_LS = X_BodyL * to_isometry(col.origin);
  if (!col.geometry) {
    fail(src, lines.of_link(l.name),
         "link '" + l.name + "' collision '" + shape.name + "' has no geometry");
  }
  switch (col.geometry->type) {
    case urdf::Geometry::BOX: {
      const auto& box = static_cast<const urdf::Box&>(*col.geometry);
      shape.type = LinkShape::Type::kBox;
      shape.size = Eigen::Vector3d(box.dim.x, box.dim.y, box.dim.z);
      break;
    }
    case urdf::Geometry::CYLINDER: {
      const auto& cyl = static_cast<const urdf::Cylinder&>(*col.geometry);
      shape.type = LinkShape::Type::kCylinder;
      shape.size = Eigen::Vector3d(cyl.radius, cyl.length, 0.0);
      break;
    }
    case urdf::Geometry::SPHERE: {
      const auto& sphere = static_cast<const urdf::Sphere&>(*col.geometry);
      shape.type = LinkShape::Type::kSphere;
      shape.size = Eigen::Vector3d(sphere.radius, 0.0, 0.0);
      break;
    }
    case urdf::Geometry::MESH: {
      const auto& mesh = static_cast<const urdf::Mesh&>(*col.geometry);
      fail(src, lines.of_link(l.name),
           "link '" + l.name + "' collision '" + shape.name + "' is a mesh ('" + mesh.filename +
               "'); mesh collision geometry is unsupported, use box, cylinder or sphere "
               "primitives");
    }
  }
  return shape;
}

/// Every URDF link's inertial and collisions on the frame it rides on (the nearest of the six
/// at or above it; fixed links are lumped in), in document order.
void read_bodies(const urdf::ModelInterface& model,
                 const std::array<urdf::LinkConstSharedPtr, kNumLinks>& links,
                 const XmlLines& lines, const std::string& src,
                 std::array<LinkInertial, kNumLinks>* inertials, std::vector<LinkShape>* shapes) {
  auto body_of = [&](urdf::LinkConstSharedPtr l) {
    for (; l; l = l->getParent()) {
      for (int i = kNumLinks - 1; i >= 0; --i) {
        if (links[i] == l) return std::make_pair(i, l);
      }
    }
    return std::make_pair(0, links[0]);  // unreachable: every link descends from the root
  };
  std::vector<urdf::LinkSharedPtr> all_links;
  model.getLinks(all_links);
  std::sort(all_links.begin(), all_links.end(), [&](const auto& a, const auto& b) {
    const int la = lines.of_link(a->name), lb = lines.of_link(b->name);
    return la != lb ? la < lb : a->name < b->name;
  });
  for (int i = 0; i < kNumLinks; ++i) {
    if (links[i]->inertial) (*inertials)[i] = to_inertial(*links[i]->inertial);
  }
  for (const urdf::LinkSharedPtr& l : all_links) {
    // Above the base there is only the massless, shapeless dummy root (from_urdf_string).
    if (!is_ancestor_or_self(links[0], l)) continue;
    const auto [body, body_link] = body_of(l);
    const Eigen::Isometry3d X_BodyL = pose_in_ancestor(body_link, l);
    if (body_link != l && l->inertial) {
      LinkInertial part = to_inertial(*l->inertial);
      part.p_LCom = X_BodyL * part.p_LCom;
      part.I_Com = X_BodyL.linear() * part.I_Com * X_BodyL.linear().transpose();
      (*inertials)[body] = lump((*inertials)[body], part);
    }
    std::vector<urdf::CollisionSharedPtr> collisions = l->collision_array;
    if (collisions.empty() && l->collision) collisions.push_back(l->collision);
    for (size_t c = 0; c < collisions.size(); ++c) {
      shapes->push_back(to_shape(*collisions[c], *l, c, body, X_BodyL, lines, src));
    }
  }
}

/// Every moving link (upper structure to bucket, the tip's shapes counting for the bucket)
/// needs a collision shape.
void check_moving_links_have_shapes(const std::vector<LinkShape>& shapes,
                                    const std::array<urdf::LinkConstSharedPtr, kNumLinks>& links,
                                    const std::array<std::string, kNumJoints>& joint_names,
                                    const XmlLines& lines, const std::string& src) {
  for (int i = static_cast<int>(LinkId::kUpper); i <= static_cast<int>(LinkId::kBucket); ++i) {
    const bool has_shape = std::any_of(shapes.begin(), shapes.end(), [&](const LinkShape& s) {
      return static_cast<int>(s.link) == i ||
             (i == static_cast<int>(LinkId::kBucket) && s.link == LinkId::kBucketTip);
    });
    if (!has_shape) {
      fail(src, lines.of_link(links[i]->name),
           "link '" + links[i]->name + "' (moved by joint '" + joint_names[i - 1] +
               "') has no collision geometry; every moving link needs at least one <collision> "
               "box, cylinder or sphere");
    }
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Loading

Backhoe Backhoe::from_urdf_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    fail(path, 0, "cannot read URDF file: it is a directory");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, 0, std::string("cannot open URDF file: ") + std::strerror(errno));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) fail(path, 0, std::string("cannot read URDF file: ") + std::strerror(errno));
  return from_urdf_string(text.str(), path);
}

Backhoe Backhoe::from_urdf_string(const std::string& xml, const std::string& source_name) {
  const std::string& src = source_name;
  const XmlLines lines = scan_xml(xml, src);
  const urdf::ModelInterfaceSharedPtr model = parse_urdf(xml, src);
  check_parent_chains(*model, src);

  Backhoe robot;
  robot.name_ = model->getName();
  robot.source_ = source_name;
  robot.urdf_xml_ = xml;

  urdf::LinkConstSharedPtr root = model->getRoot();
  if (!root) fail(src, 0, "URDF has no root link");
  // A massless, shapeless root fixed to the base at the identity (the dummy root link KDL asks
  // for, since it takes no inertia on the root) is not the base: its one child is.
  if (!root->inertial && root->collision_array.empty() && root->child_joints.size() == 1) {
    const urdf::JointConstSharedPtr j = root->child_joints.front();
    const urdf::Pose& X = j->parent_to_joint_origin_transform;
    double qx, qy, qz, qw;
    X.rotation.getQuaternion(qx, qy, qz, qw);
    if (j->type == urdf::Joint::FIXED && X.position.x == 0 && X.position.y == 0 &&
        X.position.z == 0 && qw == 1) {
      root = model->getLink(j->child_link_name);
    }
  }
  const std::vector<urdf::JointConstSharedPtr> moving = actuated_chain(*model, root, lines, src);
  for (int k = 0; k < kNumJoints; ++k) {
    const ActuatedJoint joint = read_actuated_joint(*model, moving, k, root, lines, src);
    robot.joint_names_[k] = moving[k]->name;
    robot.limits_[k] = joint.limits;
    robot.joints_[k].X_PJ = joint.X_PJ;
    robot.joints_[k].axis_J = joint.axis_J;
  }
  const std::array<urdf::LinkConstSharedPtr, kNumLinks> links =
      link_frames(*model, moving, root, lines, src);
  robot.X_BucketTip_ = pose_in_ancestor(links[static_cast<int>(LinkId::kBucket)],
                                        links[static_cast<int>(LinkId::kBucketTip)]);
  for (int i = 0; i < kNumLinks; ++i) robot.link_names_[i] = links[i]->name;

  // Axis directions at q = 0, in the base frame.
  const LinkPoses X0 = robot.forward_kinematics(Eigen::Vector4d::Zero());
  std::array<Eigen::Vector3d, kNumJoints> axes_B;
  for (int k = 0; k < kNumJoints; ++k) axes_B[k] = X0[k + 1].linear() * robot.joints_[k].axis_J;
  check_joint_axes(axes_B, robot.joint_names_, root->name, lines, src);

  read_bodies(*model, links, lines, src, &robot.inertials_, &robot.shapes_);
  check_moving_links_have_shapes(robot.shapes_, links, robot.joint_names_, lines, src);

  robot.compute_planar_model();
  robot.compute_limit_cones();
  return robot;
}

void Backhoe::compute_planar_model() {
  const LinkPoses X0 = forward_kinematics(Eigen::Vector4d::Zero());
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  auto axis_B = [&](int k) { return Eigen::Vector3d(X0[k + 1].linear() * joints_[k].axis_J); };

  swing_point_ = X0[static_cast<int>(LinkId::kUpper)].translation();
  swing_axis_ = up;
  swing_sign_ = axis_B(0).dot(up) > 0.0 ? 1.0 : -1.0;

  // The loader accepted the axes within kAxisTolerance; the model uses the exact directions.
  Eigen::Vector3d a2 = axis_B(1);
  a2 -= up * up.dot(a2);
  e_a0_ = a2.normalized();
  e_r0_ = up.cross(e_a0_);
  // "Forward" is towards the arm (the boom's far end, the stick pivot, at q = 0), whichever way
  // the boom joint's axis is declared: a reversed boom axis must not mirror the arm plane (psi
  // would read pi - psi and every reach would be "backward"). e_a0 stays the pitch axis that
  // makes psi grow rotating up.
  const Eigen::Vector3d to_stick =
      X0[static_cast<int>(LinkId::kStick)].translation() - swing_point_;
  if (to_stick.dot(e_r0_) < -1e-6) {
    e_a0_ = -e_a0_;
    e_r0_ = -e_r0_;
  }

  auto in_plane = [&](LinkId id) {
    const Eigen::Vector3d d = X0[static_cast<int>(id)].translation() - swing_point_;
    return Eigen::Vector2d(d.dot(e_r0_), d.dot(up));
  };
  p2_ = in_plane(LinkId::kBoom);
  const Eigen::Vector2d p3 = in_plane(LinkId::kStick);
  const Eigen::Vector2d p4 = in_plane(LinkId::kBucket);
  const Eigen::Vector2d pt = in_plane(LinkId::kBucketTip);
  lateral_offset_ =
      (X0[static_cast<int>(LinkId::kBucketTip)].translation() - swing_point_).dot(e_a0_);

  const std::array<Eigen::Vector2d, 3> segments = {p3 - p2_, p4 - p3, pt - p4};
  for (int i = 0; i < 3; ++i) {
    len_[i] = segments[i].norm();
    alpha0_[i] = len_[i] > 0.0 ? std::atan2(segments[i].y(), segments[i].x()) : 0.0;
  }
  for (int i = 0; i < 2; ++i) {
    if (len_[i] < 1e-6) {
      fail(source_, 0,
           std::string(i == 0 ? "boom" : "stick") + " length (joint '" + joint_names_[i + 1] +
               "' to joint '" + joint_names_[i + 2] + "', in the arm plane) is " + fmt(len_[i]) +
               " m; expected a positive length");
    }
  }

  psi_coeff_ = Eigen::Vector4d::Zero();
  for (int k = 1; k < kNumJoints; ++k) psi_coeff_[k] = axis_B(k).dot(e_a0_) > 0.0 ? 1.0 : -1.0;

  // psi is the bucket's own angle: that of the chord from the bucket tip (the cutting edge, the
  // bucket_tip frame's origin) to the bucket pivot, whatever the tip frame's orientation.
  const Eigen::Vector2d chord = p4 - pt;
  if (chord.norm() < 1e-6) {
    fail(source_, 0,
         "the bucket_tip frame's origin " +
             fmt(X0[static_cast<int>(LinkId::kBucketTip)].translation(), 9) +
             " lies on the bucket joint's axis in the arm plane, so the bucket angle psi (the "
             "angle of the chord from the tip to the bucket pivot) is undefined");
  }
  psi_offset_ = wrap_angle(std::atan2(chord.y(), chord.x()));
}

// ---------------------------------------------------------------------------------------------
// Queries

Eigen::Vector4d Backhoe::acceleration_limits(double cap_rad_s2) const {
  Eigen::Vector4d a;
  for (int j = 0; j < kNumJoints; ++j) {
    const double given = limits_[j].acceleration_rad_s2;
    a(j) = given > 0.0 ? std::min(given, cap_rad_s2) : cap_rad_s2;
  }
  return a;
}

bool Backhoe::within_limits(const Eigen::Vector4d& q, double tol_rad) const {
  for (int i = 0; i < kNumJoints; ++i) {
    if (!std::isfinite(q[i])) return false;
    if (q[i] < limits_[i].lower_rad - tol_rad || q[i] > limits_[i].upper_rad + tol_rad) {
      return false;
    }
  }
  return true;
}

LinkPoses Backhoe::forward_kinematics(const Eigen::Vector4d& q) const {
  LinkPoses X;
  X[0] = Eigen::Isometry3d::Identity();
  for (int k = 0; k < kNumJoints; ++k) {
    X[k + 1] = X[k] * joints_[k].X_PJ * Eigen::AngleAxisd(q[k], joints_[k].axis_J);
  }
  X[static_cast<int>(LinkId::kBucketTip)] = X[static_cast<int>(LinkId::kBucket)] * X_BucketTip_;
  return X;
}

Eigen::Isometry3d Backhoe::tip_pose(const Eigen::Vector4d& q) const {
  return forward_kinematics(q)[static_cast<int>(LinkId::kBucketTip)];
}

TaskPose Backhoe::task_pose(const Eigen::Vector4d& q) const {
  TaskPose pose;
  pose.p = tip_pose(q).translation();
  pose.psi = psi_offset_ + psi_coeff_.dot(q);
  return pose;
}

double Backhoe::max_reach() const {
  const double r = std::abs(p2_.x()) + len_[0] + len_[1] + len_[2];
  return std::hypot(r, lateral_offset_);
}

Eigen::Matrix<double, 6, 4> Backhoe::geometric_jacobian(const Eigen::Vector4d& q, LinkId link,
                                                        const Eigen::Vector3d& p_L) const {
  return geometric_jacobian(forward_kinematics(q), link, p_L);
}

Eigen::Matrix<double, 6, 4> Backhoe::geometric_jacobian(const LinkPoses& X, LinkId link,
                                                        const Eigen::Vector3d& p_L) const {
  const int index = static_cast<int>(link);
  const Eigen::Vector3d p = X[index] * p_L;
  Eigen::Matrix<double, 6, 4> J = Eigen::Matrix<double, 6, 4>::Zero();
  // Joint k moves link frames k + 1 and later (the tip frame rides on the bucket).
  for (int k = 0; k < kNumJoints && k + 1 <= index; ++k) {
    const Eigen::Vector3d z = X[k + 1].linear() * joints_[k].axis_J;
    const Eigen::Vector3d o = X[k + 1].translation();
    J.block<3, 1>(0, k) = z.cross(p - o);
    J.block<3, 1>(3, k) = z;
  }
  return J;
}

Eigen::Matrix4d Backhoe::task_jacobian(const Eigen::Vector4d& q) const {
  return task_jacobian(forward_kinematics(q));
}

Eigen::Matrix4d Backhoe::task_jacobian(const LinkPoses& X) const {
  Eigen::Matrix4d J;
  J.topRows<3>() = geometric_jacobian(X, LinkId::kBucketTip).topRows<3>();
  J.row(3) = psi_coeff_.transpose();
  return J;
}

// ---------------------------------------------------------------------------------------------
// Inverse kinematics

std::vector<Eigen::Vector4d> Backhoe::inverse_kinematics_all(const TaskPose& pose) const {
  std::vector<Eigen::Vector4d> out;
  if (!pose.p.allFinite() || !std::isfinite(pose.psi)) return out;
  std::string why;
  for (const auto& s : solve_ik(pose, 0.0, &why)) {
    Eigen::Vector4d q = s.q;
    for (int i = 0; i < kNumJoints; ++i) q[i] = wrap_angle(q[i]);
    out.push_back(q);
  }
  return out;
}

std::array<double, 4> Backhoe::tip_in_swing_frame(const Eigen::Vector3d& p_BT) const {
  const Eigen::Vector3d up = swing_axis_;
  const Eigen::Vector3d e_t0 = up.cross(e_r0_);  // = -e_a0_
  const Eigen::Vector3d d = p_BT - swing_point_;
  const double x0 = d.dot(e_r0_);
  const double y0 = d.dot(e_t0);
  // sqrt, not hypot: a tip position in metres neither overflows nor underflows, and hypot's
  // care costs a fifth of the IK.
  return {d.dot(up), x0, y0, std::sqrt(x0 * x0 + y0 * y0)};
}

Backhoe::IkCandidates Backhoe::solve_ik(const TaskPose& pose, double swing_hint,
                                        std::string* why_unreachable) const {
  const std::array<double, 4> tip = tip_in_swing_frame(pose.p);
  const double h = tip[0], x0 = tip[1], y0 = tip[2], rho = tip[3];
  const double lat = lateral_offset_;
  const double L1 = len_[0], L2 = len_[1], L3 = len_[2];

  IkCandidates out;
  if (rho < std::abs(lat) * (1.0 - kCosineSlack)) {
    *why_unreachable = "the tip is " + fmt(rho) +
                       " m from the swing axis, closer than the lateral offset " +
                       fmt(std::abs(lat)) + " m of the arm plane";
    return out;
  }
  const double rr = std::sqrt(std::max(0.0, rho * rho - lat * lat));
  // On the swing axis with no lateral offset every swing angle works: keep the hint.
  const bool swing_free = rho < 1e-12 && std::abs(lat) < 1e-12;
  const double beta = alpha0_[2] + (pose.psi - psi_offset_);
  const double c1 = psi_coeff_[1], c2 = psi_coeff_[2], c3 = psi_coeff_[3];
  const Eigen::Vector2d bucket_chord = L3 * unit(beta);  // the one sine and cosine of psi

  // Angle differences as one atan2 of the cross and dot products (angle(a) - angle(b) =
  // atan2(b x a, b . a), modulo 2 pi), and the elbow's sine from its cosine: per reach branch
  // one atan2 for the swing, one acos for the elbow and one atan2 per elbow sign.
  std::array<double, 2> wrist_distance{};
  for (int branch = 0; branch < 2; ++branch) {
    const double r = branch == 0 ? rr : -rr;
    // Swing phi turns (r, -lat) in the (e_r, e_t) frame onto (x0, y0).
    double phi = std::atan2(r * y0 + lat * x0, r * x0 - lat * y0);
    if (swing_free) phi = swing_hint * swing_sign_ + (branch == 0 ? 0.0 : kPi);
    const double q0 = swing_sign_ * phi;

    const Eigen::Vector2d w = Eigen::Vector2d(r, h) - bucket_chord;
    const Eigen::Vector2d dw = w - p2_;
    const double D2 = dw.squaredNorm();
    wrist_distance[branch] = std::sqrt(D2);
    double c = (D2 - L1 * L1 - L2 * L2) / (2.0 * L1 * L2);
    if (c > 1.0 + kCosineSlack || c < -1.0 - kCosineSlack) continue;
    c = std::clamp(c, -1.0, 1.0);
    const double g = std::acos(c);
    const double s = std::sqrt(std::max(0.0, 1.0 - c * c));  // sin(g), g in [0, pi]
    for (const double sign : {1.0, -1.0}) {
      const double gamma = sign * g;
      // a1 = angle(dw) - angle(v), v = (L1 + L2 cos gamma, L2 sin gamma).
      const double vx = L1 + L2 * c, vy = sign * L2 * s;
      const double a1 = std::atan2(vx * dw.y() - vy * dw.x(), vx * dw.x() + vy * dw.y());
      IkCandidate cand;
      cand.backward = branch == 1;
      cand.q[0] = q0;
      cand.q[1] = c1 * (a1 - alpha0_[0]);
      cand.q[2] = c2 * (gamma - (alpha0_[1] - alpha0_[0]));
      cand.q[3] = c3 * (pose.psi - psi_offset_ - c1 * cand.q[1] - c2 * cand.q[2]);
      const bool duplicate = std::any_of(out.begin(), out.end(), [&](const IkCandidate& o) {
        for (int i = 0; i < kNumJoints; ++i) {
          if (std::abs(wrap_angle(o.q[i] - cand.q[i])) > 1e-12) return false;
        }
        return true;
      });
      if (!duplicate) out.items[out.size++] = cand;
    }
  }
  if (out.empty()) {
    const double d_max = L1 + L2, d_min = std::abs(L1 - L2);
    const double d_near = std::min(wrist_distance[0], wrist_distance[1]);
    const double d_far = std::max(wrist_distance[0], wrist_distance[1]);
    const char* which = d_near > d_max  ? "too far from"
                        : d_far < d_min ? "too close to"
                                        : "out of range of";
    std::string why = "the bucket pivot (tip minus bucket length " + fmt(L3) +
                      " m along psi) would be " + fmt(wrist_distance[0]) +
                      " m (forward reach) or " + fmt(wrist_distance[1]) +
                      " m (backward reach) from the boom pivot: " + which +
                      " it, the boom + stick span " + fmt(d_min) + " .. " + fmt(d_max) + " m";
    if (rho > max_reach()) {
      why = "the tip is " + fmt(rho) + " m from the swing axis, beyond the maximum reach " +
            fmt(max_reach()) + " m; " + why;
    }
    *why_unreachable = why;
  }
  return out;
}

void Backhoe::compute_limit_cones() {
  // The margin keeps the cone test conservative: the directions it reads are products of the
  // pose's coordinates, good to ~1e-15 rad, and a direction within the margin of a limit goes
  // on to the exact test (within_limits()'s 1e-9 rad tolerance included).
  constexpr double kConeMargin = 1e-7;
  for (int j = 0; j < kNumJoints; ++j) {
    const double lo = limits_[j].lower_rad, hi = limits_[j].upper_rad;
    const double mid = 0.5 * (lo + hi);
    const double half_width = 0.5 * (hi - lo) + 1e-9 + kConeMargin;
    LimitCone& cone = limit_cones_[j];
    cone.cos_mid = std::cos(mid);
    cone.sin_mid = std::sin(mid);
    cone.all = half_width >= kPi;
    // Margin for the rounding of (limit + 1e-9 - a) / 2 pi in the general choice.
    cone.single_turn = (hi - lo) + 2e-9 < kTwoPi - 1e-12;
    cone.cos_min = cone.all ? -1.0 : std::cos(half_width);
  }
  rot_boom_ = {std::cos(alpha0_[0]), -std::sin(alpha0_[0])};
  rot_stick_ = {std::cos(alpha0_[0] - alpha0_[1]), std::sin(alpha0_[0] - alpha0_[1])};
  rot_bucket_ = {std::cos(alpha0_[1] - alpha0_[2]), std::sin(alpha0_[1] - alpha0_[2])};
}

namespace {

/// The direction (x, y) (any length) is inside the cone, or too short to tell: the angle of
/// (x, y) is within the cone's half width of its middle, i.e. (x, y) . mid >= cos_min |(x, y)|,
/// compared squared (no square root).
bool in_cone(double x, double y, double cos_mid, double sin_mid, double cos_min) {
  const double dot = x * cos_mid + y * sin_mid;
  const double bound2 = cos_min * cos_min * (x * x + y * y);
  return cos_min >= 0.0 ? dot >= 0.0 && dot * dot >= bound2 : dot >= 0.0 || dot * dot <= bound2;
}

/// (a) times (b) as complex numbers: the direction of the sum of their angles.
std::array<double, 2> rotate(double ax, double ay, double bx, double by) {
  return {ax * bx - ay * by, ax * by + ay * bx};
}

}  // namespace

bool Backhoe::solve_ik_within_limits(const TaskPose& pose, const Eigen::Vector4d& ref,
                                     Eigen::Vector4d* q_out) const {
  // The candidates, the order and every expression that gives an angle are solve_ik()'s, and
  // the wrapping and ranking inverse_kinematics()'s, so the answer is theirs to the last bit;
  // what differs is that a candidate's joints are first checked as directions.
  const std::array<double, 4> tip = tip_in_swing_frame(pose.p);
  const double h = tip[0], x0 = tip[1], y0 = tip[2], rho = tip[3];
  const double lat = lateral_offset_;
  const double L1 = len_[0], L2 = len_[1], L3 = len_[2];
  if (rho < std::abs(lat) * (1.0 - kCosineSlack)) return false;
  if (rho < 1e-12 && std::abs(lat) < 1e-12) return false;  // the swing is free
  const double rr = std::sqrt(std::max(0.0, rho * rho - lat * lat));
  const double beta = alpha0_[2] + (pose.psi - psi_offset_);
  const Eigen::Vector2d u_beta = unit(beta);
  const Eigen::Vector2d bucket_chord = L3 * u_beta;
  const double c1 = psi_coeff_[1], c2 = psi_coeff_[2], c3 = psi_coeff_[3];
  const auto inside = [&](int j, double x, double y) {
    const LimitCone& cone = limit_cones_[j];
    return cone.all || in_cone(x, y, cone.cos_mid, cone.sin_mid, cone.cos_min);
  };

  std::array<Eigen::Vector4d, 4> kept;  // survivors, raw (before wrapping)
  int num_kept = 0;
  for (int branch = 0; branch < 2; ++branch) {
    const double r = branch == 0 ? rr : -rr;
    const double sx = r * x0 - lat * y0, sy = r * y0 + lat * x0;  // direction of the swing phi
    if (!inside(0, sx, swing_sign_ * sy)) continue;
    const Eigen::Vector2d w = Eigen::Vector2d(r, h) - bucket_chord;
    const Eigen::Vector2d dw = w - p2_;
    const double D2 = dw.squaredNorm();
    double c = (D2 - L1 * L1 - L2 * L2) / (2.0 * L1 * L2);
    if (c > 1.0 + kCosineSlack || c < -1.0 - kCosineSlack) continue;
    c = std::clamp(c, -1.0, 1.0);
    const double s = std::sqrt(std::max(0.0, 1.0 - c * c));
    double q0 = 0.0, g = 0.0;
    bool angles = false;  // q0 and g computed (once per branch, for its first survivor)
    for (const double sign : {1.0, -1.0}) {
      const double gy = sign * s;  // (c, gy): direction of the elbow gamma
      const auto stick = rotate(c, gy, rot_stick_[0], rot_stick_[1]);
      if (!inside(2, stick[0], c2 * stick[1])) continue;
      const double vx = L1 + L2 * c, vy = sign * L2 * s;
      const double ax = vx * dw.x() + vy * dw.y(), ay = vx * dw.y() - vy * dw.x();  // a1
      const auto boom = rotate(ax, ay, rot_boom_[0], rot_boom_[1]);
      if (!inside(1, boom[0], c1 * boom[1])) continue;
      // bucket: beta - a1 - gamma + alpha0[1] - alpha0[2]
      const auto b1 = rotate(u_beta.x(), u_beta.y(), ax, -ay);
      const auto b2 = rotate(b1[0], b1[1], c, -gy);
      const auto bucket = rotate(b2[0], b2[1], rot_bucket_[0], rot_bucket_[1]);
      if (!inside(3, bucket[0], c3 * bucket[1])) continue;
      if (!angles) {
        q0 = swing_sign_ * std::atan2(sy, sx);
        g = std::acos(c);
        angles = true;
      }
      const double gamma = sign * g;
      const double a1 = std::atan2(vx * dw.y() - vy * dw.x(), vx * dw.x() + vy * dw.y());
      Eigen::Vector4d q;
      q[0] = q0;
      q[1] = c1 * (a1 - alpha0_[0]);
      q[2] = c2 * (gamma - (alpha0_[1] - alpha0_[0]));
      q[3] = c3 * (pose.psi - psi_offset_ - c1 * q[1] - c2 * q[2]);
      const bool duplicate =
          std::any_of(kept.begin(), kept.begin() + num_kept, [&](const Eigen::Vector4d& o) {
            for (int i = 0; i < kNumJoints; ++i) {
              if (std::abs(wrap_angle(o[i] - q[i])) > 1e-12) return false;
            }
            return true;
          });
      if (!duplicate) kept[num_kept++] = q;
    }
  }

  bool found = false;
  double best_distance = 0.0;
  for (int k = 0; k < num_kept; ++k) {
    Eigen::Vector4d q;
    for (int i = 0; i < kNumJoints; ++i) {
      const double lo = limits_[i].lower_rad, hi = limits_[i].upper_rad;
      const double a = wrap_angle(kept[k][i]);
      // Limits narrower than a turn, a inside them: a is the one multiple (the general choice
      // below would find k_lo = k_hi = 0 with three divisions).
      if (limit_cones_[i].single_turn && a >= lo - 1e-9 && a <= hi + 1e-9) {
        q[i] = a;
        continue;
      }
      const double k_lo = std::ceil((lo - 1e-9 - a) / kTwoPi);
      const double k_hi = std::floor((hi + 1e-9 - a) / kTwoPi);
      q[i] =
          k_lo > k_hi ? a : a + std::clamp(std::round((ref[i] - a) / kTwoPi), k_lo, k_hi) * kTwoPi;
    }
    if (!within_limits(q)) continue;
    double distance = 0.0;
    for (int i = 0; i < kNumJoints; ++i) {
      const double dq = i == 0 ? wrap_angle(q[i] - ref[i]) : q[i] - ref[i];
      const double t = dq / limits_[i].velocity_rad_s;
      distance += t * t;
    }
    if (!found || distance < best_distance) {
      found = true;
      best_distance = distance;
      *q_out = q;
    }
  }
  return found;
}

IkResult Backhoe::inverse_kinematics(const TaskPose& pose,
                                     const std::optional<Eigen::Vector4d>& q_ref) const {
  IkResult result;
  {
    static const char* kNames[] = {"p.x", "p.y", "p.z", "psi"};
    const std::array<double, 4> values = {pose.p.x(), pose.p.y(), pose.p.z(), pose.psi};
    for (int i = 0; i < 4; ++i) {
      if (!std::isfinite(values[i])) {
        result.status = IkStatus::kInvalidInput;
        result.message = std::string("invalid IK input: ") + kNames[i] + " = " + fmt(values[i]) +
                         " is not finite (" + fmt_pose(pose) + ")";
        return result;
      }
    }
    if (q_ref && !q_ref->allFinite()) {
      for (int i = 0; i < kNumJoints; ++i) {
        if (!std::isfinite((*q_ref)[i])) {
          result.status = IkStatus::kInvalidInput;
          result.message = "invalid IK input: q_ref[" + std::to_string(i) + "] ('" +
                           joint_names_[i] + "') = " + fmt((*q_ref)[i]) + " is not finite";
          return result;
        }
      }
    }
  }

  Eigen::Vector4d ref;
  for (int i = 0; i < kNumJoints; ++i) {
    ref[i] = q_ref ? (*q_ref)[i] : 0.5 * (limits_[i].lower_rad + limits_[i].upper_rad);
  }
  if (solve_ik_within_limits(pose, ref, &result.q)) {
    result.status = IkStatus::kOk;
    return result;
  }
  std::string why;
  const IkCandidates raw = solve_ik(pose, ref[0], &why);
  if (raw.empty()) {
    result.status = IkStatus::kUnreachable;
    result.message = "pose " + fmt_pose(pose) + " is unreachable: " + why;
    return result;
  }

  // Joint distances weighted by the time each joint needs at its velocity limit.
  auto distance = [&](const Eigen::Vector4d& q) {
    double sum = 0.0;
    for (int i = 0; i < kNumJoints; ++i) {
      const double dq = i == 0 ? wrap_angle(q[i] - ref[i]) : q[i] - ref[i];
      const double t = dq / limits_[i].velocity_rad_s;
      sum += t * t;
    }
    return sum;
  };
  // Sum of limit violations [rad], for choosing which failing candidate to describe.
  auto violation = [&](const Eigen::Vector4d& q) {
    double sum = 0.0;
    for (int i = 0; i < kNumJoints; ++i) {
      sum +=
          std::max(0.0, limits_[i].lower_rad - q[i]) + std::max(0.0, q[i] - limits_[i].upper_rad);
    }
    return sum;
  };

  std::array<std::pair<Eigen::Vector4d, bool>, 4> wrapped_items;  // (q, backward)
  int wrapped_size = 0;
  for (const IkCandidate& c : raw) {
    Eigen::Vector4d q;
    for (int i = 0; i < kNumJoints; ++i) {
      const double lo = limits_[i].lower_rad, hi = limits_[i].upper_rad;
      double a = wrap_angle(c.q[i]);
      // Of the 2 pi multiples that land inside the limits, the one nearest the reference: the
      // distance is convex in the multiple k, so the nearest integer clamped into the range.
      const double k_lo = std::ceil((lo - 1e-9 - a) / kTwoPi);
      const double k_hi = std::floor((hi + 1e-9 - a) / kTwoPi);
      q[i] =
          k_lo > k_hi ? a : a + std::clamp(std::round((ref[i] - a) / kTwoPi), k_lo, k_hi) * kTwoPi;
    }
    wrapped_items[wrapped_size++] = {q, c.backward};
  }
  const auto wrapped = IkSpan{wrapped_items.data(), wrapped_items.data() + wrapped_size};

  const std::pair<Eigen::Vector4d, bool>* best = nullptr;
  for (const auto& w : wrapped) {
    if (!within_limits(w.first)) continue;
    if (best == nullptr || distance(w.first) < distance(best->first)) best = &w;
  }
  if (best != nullptr) {
    result.status = IkStatus::kOk;
    result.q = best->first;
    return result;
  }

  const std::pair<Eigen::Vector4d, bool>* nearest = &wrapped.front();
  for (const auto& w : wrapped) {
    if (violation(w.first) < violation(nearest->first)) nearest = &w;
  }
  std::string violated;
  for (int i = 0; i < kNumJoints; ++i) {
    const double v = nearest->first[i];
    const JointLimits& lim = limits_[i];
    std::string part;
    if (v < lim.lower_rad) {
      part = "joint '" + joint_names_[i] + "' = " + fmt_deg(v) + " is below its lower limit " +
             fmt_deg(lim.lower_rad);
    } else if (v > lim.upper_rad) {
      part = "joint '" + joint_names_[i] + "' = " + fmt_deg(v) + " is above its upper limit " +
             fmt_deg(lim.upper_rad);
    }
    if (!part.empty()) violated += (violated.empty() ? "" : ", ") + part;
  }
  result.status = IkStatus::kOutOfLimits;
  result.message = "pose " + fmt_pose(pose) +
                   " is reachable but not within the joint limits: " + "of " +
                   std::to_string(wrapped.size()) + " solutions the nearest (" +
                   (nearest->second ? "backward" : "forward") + " reach) violates " + violated;
  return result;
}

}  // namespace backhoe
