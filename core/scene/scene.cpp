#include "core/scene/scene.h"

#include <yaml-cpp/yaml.h>

#include "core/robot/backhoe.h"
#include "core/robot/reach.h"
#include "core/scene/yaml_limits.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <utility>

namespace backhoe {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;
/// Upper bound on terrain grid samples, so a typo in `resolution` cannot exhaust memory.
constexpr double kMaxTerrainSamples = 4.0e6;
/// Numerical slack for "on the grid" and "inside the rectangle" tests [m].
constexpr double kGridEps = 1e-9;

/// The shortest text that reads back as exactly `v` ("0.2", "180", "1e-07").
std::string format_number(double v) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, res.ptr);
}

std::string format_vector(const Eigen::VectorXd& v) {
  std::string out = "[";
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    if (i > 0) out += ", ";
    out += format_number(v[i]);
  }
  return out + "]";
}

std::string join(const std::vector<std::string>& items, const std::string& sep = ", ") {
  std::string out;
  for (size_t i = 0; i < items.size(); ++i) {
    if (i > 0) out += sep;
    out += items[i];
  }
  return out;
}

/// Levenshtein distance, for "did you mean" hints on misspelt keys and values.
size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diag = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

std::string did_you_mean(const std::string& word, const std::vector<std::string>& options) {
  std::string best;
  size_t best_d = std::numeric_limits<size_t>::max();
  for (const auto& o : options) {
    const size_t d = edit_distance(word, o);
    if (d < best_d) {
      best_d = d;
      best = o;
    }
  }
  if (best.empty() || best_d > std::max<size_t>(2, word.size() / 3)) return "";
  return " (did you mean '" + best + "'?)";
}

/// R = Rz(yaw) * Ry(pitch) * Rx(roll): the fixed-axis roll-pitch-yaw of URDF and Drake.
Eigen::Matrix3d rotation_from_rpy(const Eigen::Vector3d& rpy_rad) {
  return (Eigen::AngleAxisd(rpy_rad.z(), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(rpy_rad.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy_rad.x(), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

/// An accepted interval of numbers and the words that describe it in error messages.
struct Range {
  double lo = -kInf;
  double hi = kInf;
  bool lo_open = false;
  bool hi_open = false;
  std::string expected;
  bool contains(double v) const {
    return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  }
};

Range any_coordinate() { return {-kInf, kInf, false, false, "a finite coordinate in metres"}; }
Range positive_length() { return {0.0, kInf, true, false, "a positive length in metres"}; }
Range nonnegative_length() { return {0.0, kInf, false, false, "a non-negative length in metres"}; }
/// Features smaller than a terrain cell would vanish from the sampled heightfield.
Range at_least_one_cell(double resolution_m) {
  return {resolution_m, kInf, false, false,
          "a length in metres of at least one terrain cell (resolution " +
              format_number(resolution_m) + " m)"};
}
Range nonnegative_seconds() { return {0.0, kInf, false, false, "a time in seconds >= 0"}; }
Range positive_speed() { return {0.0, kInf, true, false, "a positive speed in metres per second"}; }
Range angle_deg(double lo, double hi) {
  return {lo, hi, false, false,
          "an angle in degrees in [" + format_number(lo) + ", " + format_number(hi) + "]"};
}

/// A YAML value together with where to report problems with it.
struct Field {
  YAML::Node node;
  YAML::Mark mark;   ///< the value's position, or its key's when the value is null
  std::string path;  ///< "truck.bed.length", "obstacles[2].pose"
  /// Where the value is introduced: its key, or the list item. Problems *inside* the value that
  /// have no position of their own (a missing key) are reported here: a block mapping's own mark
  /// is its first key, one line below the key that names it.
  YAML::Mark key_mark;
};

std::string child_path(const std::string& parent, const std::string& key) {
  return parent.empty() ? key : parent + "." + key;
}

struct MapView {
  struct Item {
    std::string key;
    YAML::Node key_node;
    YAML::Mark key_mark;
    Field value;
  };
  Field self;
  std::vector<Item> items;
  const Item* find(const std::string& key) const {
    for (const Item& item : items) {
      if (item.key == key) return &item;
    }
    return nullptr;
  }
};

// --- Anchors -----------------------------------------------------------------------------------

/// Terrain height at (x, y) from base, slopes and piles only (no trenches).
double surface_without_trenches(const Terrain& t, double x, double y) {
  const Eigen::Vector2d p(x, y);
  double h = t.base_height_m;
  for (const Slope& s : t.slopes) {
    if (x < s.min_xy.x() - kGridEps || x > s.max_xy.x() + kGridEps || y < s.min_xy.y() - kGridEps ||
        y > s.max_xy.y() + kGridEps) {
      continue;
    }
    const double n = s.direction_xy.norm();
    if (!(n > 0.0)) continue;
    const Eigen::Vector2d d = s.direction_xy / n;
    // Distance along d from the rectangle's low edge: the corner that minimises d . p.
    const Eigen::Vector2d low(d.x() >= 0.0 ? s.min_xy.x() : s.max_xy.x(),
                              d.y() >= 0.0 ? s.min_xy.y() : s.max_xy.y());
    h += s.grade * std::max(0.0, d.dot(p - low));
  }
  for (const Pile& pile : t.piles) {
    if (!(pile.radius_m > 0.0)) continue;
    const double r = (p - pile.center_xy).norm();
    if (r < pile.radius_m) {
      const double u = 1.0 - (r / pile.radius_m) * (r / pile.radius_m);
      h += pile.height_m * u * u;
    }
  }
  return h;
}

struct AnchorTarget {
  std::string object;
  std::vector<std::string> points;
};

/// Every anchor the scene offers, grouped by object, in a stable order.
std::vector<AnchorTarget> anchor_targets(const Scene& s) {
  std::vector<AnchorTarget> out;
  out.push_back({"robot", {"base"}});
  if (s.truck) out.push_back({s.truck->name, {"bed_center", "rim_center", "cab_top"}});
  for (const Pile& p : s.terrain.piles) out.push_back({p.name, {"top", "base"}});
  for (const Trench& t : s.terrain.trenches) out.push_back({t.name, {"start", "end", "center"}});
  for (const Obstacle& o : s.obstacles) out.push_back({o.name, {"center", "top"}});
  return out;
}

/// Half of the world-z extent of an obstacle's shape [m].
double obstacle_half_height(const Obstacle& o) {
  const Eigen::Matrix3d& R = o.X_WO.linear();
  switch (o.shape) {
    case Obstacle::Shape::kBox:
      return 0.5 * (std::abs(R(2, 0)) * o.size.x() + std::abs(R(2, 1)) * o.size.y() +
                    std::abs(R(2, 2)) * o.size.z());
    case Obstacle::Shape::kCylinder: {
      const double c = std::abs(R(2, 2));
      return 0.5 * o.size.y() * c + o.size.x() * std::sqrt(std::max(0.0, 1.0 - c * c));
    }
    case Obstacle::Shape::kSphere:
      return o.size.x();
  }
  return 0.0;
}

/// The anchor's world point, or nullopt with `expected` describing the valid choices.
std::optional<Eigen::Vector3d> find_anchor(const Scene& s, const std::string& anchor,
                                           std::string* expected) {
  const size_t dot = anchor.rfind('.');
  const std::string object = dot == std::string::npos ? anchor : anchor.substr(0, dot);
  const std::string point = dot == std::string::npos ? "" : anchor.substr(dot + 1);
  const Terrain& t = s.terrain;

  if (object == "robot" && point == "base") return Eigen::Vector3d(s.robot.X_WB.translation());
  if (s.truck && object == s.truck->name) {
    const Truck& k = *s.truck;
    if (point == "bed_center") {
      return Eigen::Vector3d(k.X_WK * Eigen::Vector3d(0, 0, k.bed_floor_height_m));
    }
    if (point == "rim_center") {
      return Eigen::Vector3d(k.X_WK *
                             Eigen::Vector3d(0, 0, k.bed_floor_height_m + k.wall_height_m));
    }
    if (point == "cab_top") {
      const double x = 0.5 * k.bed_length_m + k.cab_gap_m + 0.5 * k.cab_length_m;
      return Eigen::Vector3d(k.X_WK * Eigen::Vector3d(x, 0, k.cab_height_m));
    }
  }
  for (const Pile& p : t.piles) {
    if (object != p.name) continue;
    const double top = t.height_at(p.center_xy.x(), p.center_xy.y());
    if (point == "top") return Eigen::Vector3d(p.center_xy.x(), p.center_xy.y(), top);
    if (point == "base") return Eigen::Vector3d(p.center_xy.x(), p.center_xy.y(), top - p.height_m);
  }
  for (const Trench& tr : t.trenches) {
    if (object != tr.name) continue;
    std::optional<Eigen::Vector2d> xy;
    if (point == "start") xy = tr.start_xy;
    if (point == "end") xy = tr.end_xy;
    if (point == "center") xy = 0.5 * (tr.start_xy + tr.end_xy);
    if (xy) {
      return Eigen::Vector3d(xy->x(), xy->y(),
                             surface_without_trenches(t, xy->x(), xy->y()) - tr.depth_m);
    }
  }
  for (const Obstacle& o : s.obstacles) {
    if (object != o.name) continue;
    const Eigen::Vector3d c = o.X_WO.translation();
    if (point == "center") return c;
    if (point == "top") return Eigen::Vector3d(c + Eigen::Vector3d(0, 0, obstacle_half_height(o)));
  }

  if (expected != nullptr) {
    const std::vector<AnchorTarget> targets = anchor_targets(s);
    for (const AnchorTarget& a : targets) {
      if (a.object != object) continue;
      std::vector<std::string> names;
      for (const auto& p : a.points) names.push_back(a.object + "." + p);
      *expected = "one of the anchors of '" + object + "': " + join(names);
      return std::nullopt;
    }
    std::vector<std::string> all;
    for (const AnchorTarget& a : targets) {
      for (const auto& p : a.points) all.push_back(a.object + "." + p);
    }
    *expected = "'<object>.<point>' naming an anchor of the scene, one of: " + join(all);
    if (std::any_of(t.slopes.begin(), t.slopes.end(),
                    [&](const Slope& sl) { return sl.name == object; })) {
      *expected += " (slopes have no anchors)";
    }
  }
  return std::nullopt;
}

// --- The loader --------------------------------------------------------------------------------

class Loader {
 public:
  Loader(std::string source, std::string base_dir)
      : source_(std::move(source)), base_dir_(std::move(base_dir)) {}

  Scene load(const YAML::Node& root) {
    Field top{root, root.Mark(), "", root.Mark()};
    if (top.mark.line < 0) top.mark = top.key_mark = YAML::Mark();
    if (!root.IsMap()) fail(top, "got " + describe(root), "a mapping of scene keys");
    const MapView m = as_map(top, "a mapping of scene keys");
    // The version first: a file of another version may well have other keys.
    const Field version = require(m, "format_version", "1");
    const int v = as_int(version, std::numeric_limits<int>::min(), std::numeric_limits<int>::max(),
                         "the integer 1");
    if (v != 1) {
      fail(version, "got " + describe(version.node), "1 (the only version this build reads)");
    }
    if (m.find("site")) return load_on_site(m);
    allow_keys(m, {"format_version", "name", "description", "robot", "terrain", "truck",
                   "obstacles", "sensors", "constraints", "tasks"});

    Scene s;
    s.source_path = source_;
    s.name = as_name(require(m, "name", "the scene's name"));
    if (auto d = optional(m, "description")) s.description = as_string(*d, "a string");
    s.robot =
        parse_robot(require(m, "robot", "a mapping with urdf, base_pose, initial_joints_deg"));
    s.terrain = parse_terrain(
        require(m, "terrain", "a mapping with origin, size, resolution, base_height, features"));
    if (auto t = optional(m, "truck")) s.truck = parse_truck(*t);
    if (auto o = optional(m, "obstacles")) {
      for (const Field& f : as_seq(*o, "a list of obstacles")) {
        s.obstacles.push_back(parse_obstacle(f));
      }
    }
    if (auto se = optional(m, "sensors")) s.sensors = parse_sensors(*se);
    if (auto c = optional(m, "constraints")) parse_constraints(*c, &s);
    if (auto t = optional(m, "tasks")) {
      std::map<std::string, int> task_lines;
      for (const Field& f : as_seq(*t, "a list of tasks")) {
        s.tasks.push_back(parse_task(f, &task_lines));
      }
    }
    check_references(s);
    return s;
  }

 private:
  // --- messages --------------------------------------------------------------------------------

  std::string location(const YAML::Mark& mark) const {
    if (mark.line < 0) return source_;
    return source_ + ":" + std::to_string(mark.line + 1) + ":" + std::to_string(mark.column + 1);
  }

  [[noreturn]] void fail_at(const YAML::Mark& mark, const std::string& path,
                            const std::string& found, const std::string& expected) const {
    throw SceneError(location(mark) + ": " + (path.empty() ? "(top level)" : path) + ": " + found +
                     ", expected " + expected);
  }

  [[noreturn]] void fail(const Field& f, const std::string& found,
                         const std::string& expected) const {
    fail_at(f.mark, f.path, found, expected);
  }

  static std::string describe(const YAML::Node& n) {
    switch (n.Type()) {
      case YAML::NodeType::Null:
      case YAML::NodeType::Undefined:
        return "null (no value)";
      case YAML::NodeType::Map:
        return "a mapping";
      case YAML::NodeType::Sequence:
        return "a list of " + std::to_string(n.size()) + " values";
      case YAML::NodeType::Scalar:
        return n.Tag() == "!" ? "the quoted string \"" + n.Scalar() + "\"" : n.Scalar();
    }
    return "?";
  }

  // --- structure -------------------------------------------------------------------------------

  MapView as_map(const Field& f, const std::string& expected) const {
    if (!f.node.IsMap()) fail(f, "got " + describe(f.node), expected);
    MapView m;
    m.self = f;
    for (auto it = f.node.begin(); it != f.node.end(); ++it) {
      const YAML::Node k = it->first;
      const YAML::Mark km = k.Mark();
      if (!k.IsScalar()) fail_at(km, f.path, "got a non-scalar key", "keys that are plain words");
      const std::string key = k.Scalar();
      if (key == "<<" && k.Tag() != "!") {
        fail_at(km, child_path(f.path, key), "got a YAML merge key",
                "plain keys (yaml-cpp does not expand '<<' merges: alias the whole value with "
                "*name instead, or repeat the keys)");
      }
      const YAML::Node v = it->second;
      const std::string path = child_path(f.path, key);
      if (const MapView::Item* first = m.find(key)) {
        fail_at(km, path, "duplicate key",
                "each key once per mapping (first given at line " +
                    std::to_string(first->key_mark.line + 1) + ")");
      }
      // A null value has no position of its own in yaml-cpp (it points at the next token).
      const YAML::Mark vm = v.IsNull() ? km : v.Mark();
      m.items.push_back({key, k, km, Field{v, vm, path, km}});
    }
    return m;
  }

  void allow_keys(const MapView& m, const std::vector<std::string>& allowed,
                  const std::string& note = "") const {
    for (const MapView::Item& item : m.items) {
      if (std::find(allowed.begin(), allowed.end(), item.key) != allowed.end()) continue;
      fail_at(item.key_mark, item.value.path, "unknown key" + did_you_mean(item.key, allowed),
              "one of: " + join(allowed) + note);
    }
  }

  Field require(const MapView& m, const std::string& key, const std::string& expected) const {
    if (const MapView::Item* item = m.find(key)) return item->value;
    const std::string parent = m.self.path.empty() ? "the top level" : "'" + m.self.path + "'";
    fail_at(m.self.key_mark, child_path(m.self.path, key), "missing required key of " + parent,
            expected.empty() ? "it to be given" : expected);
  }

  std::optional<Field> optional(const MapView& m, const std::string& key) const {
    if (const MapView::Item* item = m.find(key)) return item->value;
    return std::nullopt;
  }

  /// A list; a key given without a value (every item commented out) counts as an empty list.
  std::vector<Field> as_seq(const Field& f, const std::string& expected) const {
    std::vector<Field> out;
    if (f.node.IsNull()) return out;
    if (!f.node.IsSequence()) fail(f, "got " + describe(f.node), expected);
    for (size_t i = 0; i < f.node.size(); ++i) {
      const YAML::Node item = f.node[i];
      const YAML::Mark im = item.IsNull() ? f.mark : item.Mark();
      out.push_back(Field{item, im, f.path + "[" + std::to_string(i) + "]", im});
    }
    return out;
  }

  // --- scalars ---------------------------------------------------------------------------------

  double as_number(const Field& f, const Range& r) const {
    const YAML::Node& n = f.node;
    if (!n.IsScalar() || n.Tag() == "!") fail(f, "got " + describe(n), r.expected);
    double v = 0.0;
    try {
      v = n.as<double>();
    } catch (const YAML::Exception&) {
      fail(f, "got " + describe(n), r.expected);
    }
    if (!std::isfinite(v)) fail(f, "got " + n.Scalar() + " (not finite)", r.expected);
    if (!r.contains(v)) fail(f, "got " + n.Scalar(), r.expected);
    return v;
  }

  int as_int(const Field& f, int lo, int hi, const std::string& expected) const {
    const YAML::Node& n = f.node;
    if (!n.IsScalar() || n.Tag() == "!") fail(f, "got " + describe(n), expected);
    long long v = 0;
    try {
      v = n.as<long long>();
    } catch (const YAML::Exception&) {
      fail(f, "got " + describe(n), expected);
    }
    if (v < lo || v > hi) fail(f, "got " + n.Scalar(), expected);
    return static_cast<int>(v);
  }

  bool as_bool(const Field& f) const {
    const YAML::Node& n = f.node;
    const std::string expected = "true or false";
    if (!n.IsScalar() || n.Tag() == "!") fail(f, "got " + describe(n), expected);
    try {
      return n.as<bool>();
    } catch (const YAML::Exception&) {
      fail(f, "got " + describe(n), expected);
    }
  }

  std::string as_string(const Field& f, const std::string& expected) const {
    if (!f.node.IsScalar()) fail(f, "got " + describe(f.node), expected);
    return f.node.Scalar();
  }

  /// An object name: letters, digits, '_' and '-' (no '.', which separates anchor parts).
  std::string as_name(const Field& f) const {
    const std::string expected = "a name of letters, digits, '_' or '-'";
    const std::string s = as_string(f, expected);
    const bool ok = !s.empty() && std::all_of(s.begin(), s.end(), [](char c) {
      return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
    });
    if (!ok) fail(f, "got '" + s + "'", expected);
    return s;
  }

  template <typename E>
  E as_enum(const Field& f, const std::vector<std::pair<std::string, E>>& options) const {
    std::vector<std::string> names;
    for (const auto& o : options) names.push_back(o.first);
    const std::string expected = "one of: " + join(names);
    const std::string s = as_string(f, expected);
    for (const auto& o : options) {
      if (o.first == s) return o.second;
    }
    fail(f, "got '" + s + "'" + did_you_mean(s, names), expected);
  }

  Eigen::VectorXd as_vector(const Field& f, int n, const Range& element,
                            const std::string& shape) const {
    const std::string expected = std::to_string(n) + " values " + shape;
    if (!f.node.IsSequence()) fail(f, "got " + describe(f.node), expected);
    if (static_cast<int>(f.node.size()) != n) {
      fail(f, "got " + std::to_string(f.node.size()) + " values", expected);
    }
    Eigen::VectorXd v(n);
    const std::vector<Field> items = as_seq(f, expected);
    for (int i = 0; i < n; ++i) v[i] = as_number(items[i], element);
    return v;
  }

  Eigen::Vector2d as_xy(const Field& f) const {
    return as_vector(f, 2, any_coordinate(), "[x, y] in metres");
  }
  Eigen::Vector3d as_xyz(const Field& f) const {
    return as_vector(f, 3, any_coordinate(), "[x, y, z] in metres");
  }

  double number(const MapView& m, const std::string& key, const Range& r) const {
    return as_number(require(m, key, r.expected), r);
  }
  double number_or(const MapView& m, const std::string& key, const Range& r, double def) const {
    const auto f = optional(m, key);
    return f ? as_number(*f, r) : def;
  }

  /// {xyz: [x, y, z], rpy_deg: [roll, pitch, yaw]}; rpy_deg defaults to zero.
  Eigen::Isometry3d as_pose(const Field& f) const {
    const MapView m = as_map(f, "a pose {xyz: [x, y, z], rpy_deg: [roll, pitch, yaw]}");
    allow_keys(m, {"xyz", "rpy_deg"});
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.translation() = as_xyz(require(m, "xyz", "3 values [x, y, z] in metres"));
    if (auto r = optional(m, "rpy_deg")) {
      const Eigen::Vector3d rpy =
          as_vector(*r, 3, angle_deg(-360, 360), "[roll, pitch, yaw] in degrees");
      X.linear() = rotation_from_rpy(rpy * kDegToRad);
    }
    return X;
  }

  /// Registers an object or sensor name; names must be unique across the scene.
  void claim_name(const Field& f, const std::string& name) {
    if (name == "robot") {
      fail(f, "got 'robot'", "a name other than 'robot' (reserved for robot.base)");
    }
    auto [it, inserted] = names_.emplace(name, f.key_mark.line + 1);
    if (!inserted) {
      fail(f, "got '" + name + "' again",
           "a unique name ('" + name + "' is already used at line " + std::to_string(it->second) +
               ")");
    }
  }

  std::string claimed_name(const MapView& m, const std::string& def = "") {
    const auto f = optional(m, "name");
    if (!f && !def.empty()) {
      claim_name(m.self, def);
      return def;
    }
    const Field nf = f ? *f : require(m, "name", "a name of letters, digits, '_' or '-'");
    const std::string name = as_name(nf);
    claim_name(nf, name);
    return name;
  }

  // --- another robot on a scene's site ----------------------------------------------------------

  /// `site: FILE` with `robot`: the site (terrain, truck, obstacles, sensors, constraints, tasks)
  /// of another scene, worked by this file's robot.
  Scene load_on_site(const MapView& m) const {
    allow_keys(m, {"format_version", "name", "description", "site", "layout", "robot"});
    const Field site_f = require(m, "site", "the scene file whose site this robot works");
    std::filesystem::path site_path(as_string(site_f, "a path to a scene file"));
    if (site_path.is_relative() && !base_dir_.empty()) {
      site_path = std::filesystem::path(base_dir_) / site_path;
    }
    // A site is a scene of its own; one that is itself on a site is fine, a loop is not.
    static thread_local int depth = 0;
    if (depth >= 8) fail(site_f, "sites nested 8 deep", "a site that is not on itself (a loop)");
    Scene s;
    try {
      ++depth;
      s = load_scene(site_path.lexically_normal().string());
      --depth;
    } catch (const SceneError& e) {
      --depth;
      fail(site_f, std::string("a site that does not load (") + e.what() + ")",
           "a valid scene file");
    }
    const RobotPlacement site_robot = s.robot;
    s.source_path = source_;
    s.name = as_name(require(m, "name", "the scene's name"));
    if (auto d = optional(m, "description")) s.description = as_string(*d, "a string");
    const Field robot_f = require(
        m, "robot", "a mapping with urdf, base_pose, initial_joints_deg (optional on a site)");
    double scale = 1.0;
    bool similar = false;  // scaled_to_machine: sizes, heights and offsets scale too
    if (auto l = optional(m, "layout")) {
      const std::string layout = as_string(*l, kLayouts);
      if (layout == "scaled_to_reach" || layout == "scaled_to_machine") {
        scale = reach_ratio(robot_f, site_robot);
        similar = layout == "scaled_to_machine";
      } else if (layout != "as_given") {
        fail(*l, "got '" + layout + "'", std::string(kLayouts) + " (as_given is the default)");
      }
    }
    if (scale != 1.0) {
      scale_site(&s, site_robot, scale, similar, robot_f);
      try {  // the whole scene's checks, on the scaled site
        parse_scene(scene_to_yaml(s), source_, "");
      } catch (const SceneError& e) {
        fail(robot_f,
             "a site that does not fit when scaled by " + format_number(scale) + " (" + e.what() +
                 ")",
             "a robot whose reach fits the site, or layout: as_given");
      }
    }
    s.robot = parse_robot_on_site(robot_f, site_robot, scale, similar ? scale : 1.0,
                                  s.terrain.base_height_m);
    return s;
  }

  /// The ratio of the robot's reach (its tip's farthest distance from the swing axis within the
  /// joint limits, core/robot/reach.h) to the site robot's.
  double reach_ratio(const Field& robot_f, const RobotPlacement& site) const {
    const MapView m = as_map(robot_f, "a mapping with urdf, base_pose, initial_joints_deg");
    const Backhoe from = Backhoe::from_urdf_file(site.urdf_path);
    const Backhoe to = Backhoe::from_urdf_file(
        resolve_urdf(require(m, "urdf", "the URDF path, relative to the scene file")));
    return reach_envelope(to).max_radius_m / reach_envelope(from).max_radius_m;
  }

  /// The axis-aligned box in W around a primitive (box: full extents; cylinder: radius and
  /// length along its z; sphere: radius) posed at X_WS.
  static Eigen::AlignedBox3d world_box(bool box, bool cylinder, const Eigen::Vector3d& size,
                                       const Eigen::Isometry3d& X_WS) {
    const Eigen::Vector3d half = box        ? Eigen::Vector3d(0.5 * size)
                                 : cylinder ? Eigen::Vector3d(size.x(), size.x(), 0.5 * size.y())
                                            : Eigen::Vector3d::Constant(size.x());
    const Eigen::Vector3d h = X_WS.linear().cwiseAbs() * half;
    return Eigen::AlignedBox3d(X_WS.translation() - h, X_WS.translation() + h);
  }

  /// The site laid out for a robot `scale` times the site robot's reach: every object's
  /// position moves radially about the site robot's swing axis by `scale` (piles, trench ends,
  /// slope rectangles, the truck, obstacles, no-go zones, offsets from robot.base); sizes,
  /// heights and offsets from objects stay (a truck is a truck), so goals anchored on objects
  /// move with them. An obstacle that would then stand in the new robot's undercarriage (the
  /// boxes around its base shapes, 0.1 m apart, at its base pose) stays as far out as it must,
  /// at most where it stood on the site; a no-go zone around an obstacle moves with it. With
  /// `similar` (scaled_to_machine) the rest of the geometry scales too (scale_site_geometry) and
  /// every other no-go zone scales about its centre and the ground.
  void scale_site(Scene* s, const RobotPlacement& site, double scale, bool similar,
                  const Field& robot_f) const {
    const Backhoe robot = Backhoe::from_urdf_file(site.urdf_path);
    const Eigen::Vector2d c = (site.X_WB * robot.swing_axis_point()).head<2>();
    const auto xy = [&](const Eigen::Vector2d& p) -> Eigen::Vector2d {
      return c + scale * (p - c);
    };
    const auto move = [&](Eigen::Isometry3d* X) {
      const Eigen::Vector2d p = xy(X->translation().head<2>());
      X->translation().head<2>() = p;
    };
    const auto move_box = [&](Eigen::Vector2d* lo, Eigen::Vector2d* hi) {
      const Eigen::Vector2d half = 0.5 * (*hi - *lo);
      const Eigen::Vector2d mid = xy(0.5 * (*lo + *hi));
      *lo = mid - half;
      *hi = mid + half;
    };
    for (Pile& p : s->terrain.piles) p.center_xy = xy(p.center_xy);
    for (Trench& t : s->terrain.trenches) {
      t.start_xy = xy(t.start_xy);
      t.end_xy = xy(t.end_xy);
    }
    for (Slope& sl : s->terrain.slopes) move_box(&sl.min_xy, &sl.max_xy);
    if (s->truck) move(&s->truck->X_WK);
    // The new robot's undercarriage: boxes around its base link's shapes at its base pose.
    const MapView rm = as_map(robot_f, "a mapping with urdf, base_pose, initial_joints_deg");
    const Backhoe to = Backhoe::from_urdf_file(resolve_urdf(require(rm, "urdf", "the URDF path")));
    Eigen::Isometry3d X_WB = site.X_WB;
    if (auto b = optional(rm, "base_pose")) X_WB = as_pose(*b);
    std::vector<Eigen::AlignedBox3d> body;
    for (const LinkShape& shape : to.collision_shapes()) {
      if (shape.link != LinkId::kBase) continue;
      Eigen::AlignedBox3d b =
          world_box(shape.type == LinkShape::Type::kBox, shape.type == LinkShape::Type::kCylinder,
                    shape.size, X_WB * shape.X_LS);
      b.min().array() -= 0.1;
      b.max().array() += 0.1;
      body.push_back(b);
    }
    const auto in_body = [&](Obstacle o) {  // at the size scale_site_geometry gives it
      if (similar) scale_infrastructure(&o, s->terrain.base_height_m, scale);
      const Eigen::AlignedBox3d ob = world_box(
          o.shape == Obstacle::Shape::kBox, o.shape == Obstacle::Shape::kCylinder, o.size, o.X_WO);
      return std::any_of(body.begin(), body.end(),
                         [&](const Eigen::AlignedBox3d& b) { return b.intersects(ob); });
    };
    std::vector<Eigen::Vector3d> was;
    std::vector<Eigen::Vector2d> shift;
    for (Obstacle& o : s->obstacles) {
      const Eigen::Vector2d p0 = o.X_WO.translation().head<2>();
      const Eigen::Vector2d p1 = xy(p0);
      was.push_back(o.X_WO.translation());
      for (int k = 0; k <= 20; ++k) {  // from the scaled place back towards the site's
        o.X_WO.translation().head<2>() = p1 + (k / 20.0) * (p0 - p1);
        if (!in_body(o)) break;
      }
      shift.push_back(o.X_WO.translation().head<2>() - p0);
      // A walk keeps its course: its end moves with the site (as positions do).
      if (o.motion) o.motion->to_W.head<2>() = xy(o.motion->to_W.head<2>());
    }
    for (auto& entry : s->constraints) {
      ConstraintSpec& spec = entry.second;
      if (spec.type != ConstraintSpec::Type::kNoGoZone) continue;
      Eigen::Vector2d lo = spec.zone_min_W.head<2>(), hi = spec.zone_max_W.head<2>();
      const Eigen::AlignedBox3d zone(spec.zone_min_W, spec.zone_max_W);
      size_t i = 0;
      while (i < was.size() && !zone.contains(was[i])) ++i;
      if (i < was.size()) {  // the obstacle's zone goes where the obstacle went
        lo += shift[i];
        hi += shift[i];
      } else {
        move_box(&lo, &hi);
      }
      spec.zone_min_W.head<2>() = lo;
      spec.zone_max_W.head<2>() = hi;
      if (similar && i == was.size()) {  // about its (moved) centre and the ground
        const double ground = s->terrain.base_height_m;
        const Eigen::Vector3d mid = 0.5 * (spec.zone_min_W + spec.zone_max_W);
        const Eigen::Vector3d half = 0.5 * scale * (spec.zone_max_W - spec.zone_min_W);
        const Eigen::Vector3d centre(mid.x(), mid.y(), ground + scale * (mid.z() - ground));
        spec.zone_min_W = centre - half;
        spec.zone_max_W = centre + half;
      }
    }
    if (similar) scale_site_geometry(s, c, scale);
    for (TaskSpec& task : s->tasks) {
      for (PhaseSpec& phase : task.phases) {
        if (phase.goal.anchor == "robot.base") phase.goal.offset_W.head<2>() *= scale;
        for (AnchoredPose& v : phase.via) {
          if (v.anchor == "robot.base") v.offset_W.head<2>() *= scale;
        }
      }
    }
  }

  static constexpr const char* kLayouts = "as_given, scaled_to_reach or scaled_to_machine";

  /// Site infrastructure (`scales_with_site`) made `scale` times its size about its centre's
  /// horizontal place and the ground at `ground_m`; any other obstacle keeps its size.
  static void scale_infrastructure(Obstacle* o, double ground_m, double scale) {
    if (!o->scales_with_site) return;
    o->size *= scale;
    double& z = o->X_WO.translation().z();
    z = ground_m + scale * (z - ground_m);
  }

  /// What `scaled_to_machine` adds to scale_site: the site made geometrically similar about the
  /// swing axis on the ground, so that a robot `scale` times the site robot's reach meets every
  /// task point where the site robot met it, at the same bucket angle. Heights about the ground
  /// and sizes scale with positions: the terrain rectangle, piles (radius, height), trenches
  /// (width, depth), slope rectangles (grades stay: a similar slope), the truck's every dimension,
  /// every goal and via offset (all three axes, from objects and from robot.base); no-go zones
  /// are scale_site's. Obstacles keep their size (a pole is a pole, a worker a worker) and their
  /// height, having moved with the site, except site infrastructure (`scales_with_site`), which
  /// scales as the truck does. Clearances and bucket angles are physical and stay.
  /// `c`: the swing axis in W (xy).
  static void scale_site_geometry(Scene* s, const Eigen::Vector2d& c, double scale) {
    // scale_site moved centres already; here the extents about the (moved) centres scale.
    Terrain& t = s->terrain;
    const Eigen::Vector2d lo = c + scale * (t.origin_xy - c);
    t.size_xy *= scale;
    t.origin_xy = lo;
    for (Pile& p : t.piles) {
      p.radius_m *= scale;
      p.height_m *= scale;
    }
    for (Trench& tr : t.trenches) {
      tr.width_m *= scale;
      tr.depth_m *= scale;
    }
    for (Slope& sl : t.slopes) {
      const Eigen::Vector2d mid = 0.5 * (sl.min_xy + sl.max_xy);
      const Eigen::Vector2d half = 0.5 * scale * (sl.max_xy - sl.min_xy);
      sl.min_xy = mid - half;
      sl.max_xy = mid + half;
    }
    if (s->truck) {
      Truck& k = *s->truck;
      for (double* d :
           {&k.bed_length_m, &k.bed_width_m, &k.bed_floor_height_m, &k.wall_height_m,
            &k.wall_thickness_m, &k.cab_length_m, &k.cab_width_m, &k.cab_height_m, &k.cab_gap_m}) {
        *d *= scale;
      }
    }
    for (Obstacle& o : s->obstacles) scale_infrastructure(&o, t.base_height_m, scale);
    for (TaskSpec& task : s->tasks) {
      for (PhaseSpec& phase : task.phases) {
        // robot.base offsets had their horizontal part scaled by scale_site.
        const auto offset = [&](AnchoredPose* a) {
          if (a->anchor == "robot.base") {
            a->offset_W.z() *= scale;
          } else {
            a->offset_W *= scale;
          }
        };
        offset(&phase.goal);
        for (AnchoredPose& v : phase.via) offset(&v);
      }
    }
  }

  /// The robot of a `site:` scene: `urdf` required; `base_pose` defaults to the site's;
  /// `initial_joints_deg` to the site robot's start carried over by its tip pose (the same tip
  /// position in W, moved with the site, and psi; IK nearest the middle of the joint limits).
  /// `scale` moves the tip radially about the swing axis, `height_scale` about the ground.
  RobotPlacement parse_robot_on_site(const Field& f, const RobotPlacement& site, double scale,
                                     double height_scale, double ground_z) const {
    const MapView m = as_map(f, "a mapping with urdf, base_pose, initial_joints_deg");
    allow_keys(m, {"urdf", "base_pose", "initial_joints_deg"});
    RobotPlacement r;
    r.urdf_path = resolve_urdf(require(m, "urdf", "the URDF path, relative to the scene file"));
    r.X_WB = site.X_WB;
    if (auto b = optional(m, "base_pose")) r.X_WB = as_pose(*b);
    if (auto q = optional(m, "initial_joints_deg")) {
      r.initial_q =
          as_vector(*q, 4, angle_deg(-360, 360), "[swing, boom, stick, bucket] in degrees") *
          kDegToRad;
      return r;
    }
    const Backhoe from = Backhoe::from_urdf_file(site.urdf_path);
    const Backhoe to = Backhoe::from_urdf_file(r.urdf_path);
    TaskPose pose = from.task_pose(site.initial_q);
    // The start moves with the site: radially about the site robot's swing axis.
    const Eigen::Vector3d c = site.X_WB * from.swing_axis_point();
    Eigen::Vector3d p_W = site.X_WB * pose.p;
    p_W.head<2>() = c.head<2>() + scale * (p_W - c).head<2>();
    p_W.z() = ground_z + height_scale * (p_W.z() - ground_z);
    pose.p = r.X_WB.inverse() * p_W;
    const IkResult ik = to.inverse_kinematics(pose);
    if (!ik.ok()) {
      fail(f,
           "no initial_joints_deg, and the site robot's start (tip " + format_vector(pose.p) +
               " m, psi " + format_number(pose.psi / kDegToRad) + " deg) is out of reach of '" +
               to.name() + "' (" + ik.message + ")",
           "initial_joints_deg for this robot");
    }
    r.initial_q = ik.q;
    return r;
  }

  // --- sections --------------------------------------------------------------------------------

  std::string resolve_urdf(const Field& urdf) const {
    const std::string rel = as_string(urdf, "a path to the robot's URDF file");
    if (rel.empty()) fail(urdf, "got an empty path", "a path to the robot's URDF file");
    std::filesystem::path p(rel);
    if (p.is_relative() && !base_dir_.empty()) p = std::filesystem::path(base_dir_) / p;
    return p.lexically_normal().string();
  }

  RobotPlacement parse_robot(const Field& f) const {
    const MapView m = as_map(f, "a mapping with urdf, base_pose, initial_joints_deg");
    allow_keys(m, {"urdf", "base_pose", "initial_joints_deg"});
    RobotPlacement r;
    r.urdf_path =
        resolve_urdf(require(m, "urdf", "the URDF path, relative to the scene file's folder"));
    if (auto b = optional(m, "base_pose")) r.X_WB = as_pose(*b);
    r.initial_q =
        as_vector(require(m, "initial_joints_deg", "4 angles [swing, boom, stick, bucket]"), 4,
                  angle_deg(-360, 360), "[swing, boom, stick, bucket] in degrees") *
        kDegToRad;
    return r;
  }

  Terrain parse_terrain(const Field& f) {
    const MapView m = as_map(f, "a mapping with origin, size, resolution, base_height, features");
    allow_keys(m, {"origin", "size", "resolution", "base_height", "features"});
    Terrain t;
    t.origin_xy = as_xy(require(m, "origin", "2 values [x, y]: the site's lower-left corner"));
    const Field size_f = require(m, "size", "2 positive lengths [x, y] in metres");
    t.size_xy = as_vector(size_f, 2, positive_length(), "[x, y], each a positive length in metres");
    const Field res_f = require(m, "resolution", "a positive grid spacing in metres");
    t.resolution_m =
        as_number(res_f, {0.0, kInf, true, false, "a positive grid spacing in metres"});
    if (t.resolution_m > t.size_xy.minCoeff()) {
      fail(size_f, "got " + format_vector(t.size_xy) + ", smaller than one cell",
           "a site at least one cell (resolution " + format_number(t.resolution_m) +
               " m) long along each axis");
    }
    const double samples = (std::ceil(t.size_xy.x() / t.resolution_m - kGridEps) + 1) *
                           (std::ceil(t.size_xy.y() / t.resolution_m - kGridEps) + 1);
    if (samples > kMaxTerrainSamples) {
      fail(res_f, "got " + res_f.node.Scalar() + " (" + format_number(samples) + " grid samples)",
           "a resolution giving at most " + format_number(kMaxTerrainSamples) + " samples");
    }
    t.base_height_m = number_or(m, "base_height", any_coordinate(), 0.0);
    if (auto feats = optional(m, "features")) {
      for (const Field& ff : as_seq(*feats, "a list of terrain features")) parse_feature(ff, &t);
    }
    return t;
  }

  void check_inside_site(const Field& f, const Eigen::Vector2d& p, const Terrain& t) const {
    const Eigen::Vector2d hi = t.origin_xy + t.size_xy;
    if ((p.array() < t.origin_xy.array() - kGridEps).any() ||
        (p.array() > hi.array() + kGridEps).any()) {
      fail(f, "got " + format_vector(p) + ", outside the site",
           "a point in [" + format_number(t.origin_xy.x()) + ", " + format_number(hi.x()) +
               "] x [" + format_number(t.origin_xy.y()) + ", " + format_number(hi.y()) + "]");
    }
  }

  void parse_feature(const Field& f, Terrain* t) {
    const MapView m = as_map(f, "a terrain feature {type: pile | trench | slope, ...}");
    enum class Type { kPile, kTrench, kSlope };
    const Type type =
        as_enum<Type>(require(m, "type", "one of: pile, trench, slope"),
                      {{"pile", Type::kPile}, {"trench", Type::kTrench}, {"slope", Type::kSlope}});
    switch (type) {
      case Type::kPile: {
        allow_keys(m, {"type", "name", "center", "radius", "height"}, " (for type pile)");
        Pile p;
        p.name = claimed_name(m);
        const Field c = require(m, "center", "2 values [x, y] in metres");
        p.center_xy = as_xy(c);
        check_inside_site(c, p.center_xy, *t);
        p.radius_m = number(m, "radius", at_least_one_cell(t->resolution_m));
        p.height_m = number(m, "height", positive_length());
        t->piles.push_back(p);
        break;
      }
      case Type::kTrench: {
        allow_keys(m, {"type", "name", "start", "end", "width", "depth"}, " (for type trench)");
        Trench tr;
        tr.name = claimed_name(m);
        const Field s = require(m, "start", "2 values [x, y] in metres");
        const Field e = require(m, "end", "2 values [x, y] in metres");
        tr.start_xy = as_xy(s);
        tr.end_xy = as_xy(e);
        check_inside_site(s, tr.start_xy, *t);
        check_inside_site(e, tr.end_xy, *t);
        if ((tr.end_xy - tr.start_xy).norm() < t->resolution_m) {
          fail(e,
               "got " + format_vector(tr.end_xy) + ", within one cell of start " +
                   format_vector(tr.start_xy),
               "an end at least one terrain cell (" + format_number(t->resolution_m) +
                   " m) from start");
        }
        tr.width_m = number(m, "width", at_least_one_cell(t->resolution_m));
        tr.depth_m = number(m, "depth", positive_length());
        t->trenches.push_back(tr);
        break;
      }
      case Type::kSlope: {
        allow_keys(m, {"type", "name", "min", "max", "direction", "grade"}, " (for type slope)");
        Slope sl;
        sl.name = claimed_name(m);
        sl.min_xy = as_xy(require(m, "min", "2 values [x, y] in metres"));
        const Field mx = require(m, "max", "2 values [x, y] in metres");
        sl.max_xy = as_xy(mx);
        if ((sl.max_xy.array() <= sl.min_xy.array()).any()) {
          fail(mx, "got " + format_vector(sl.max_xy),
               "each component greater than min " + format_vector(sl.min_xy));
        }
        const Field d = require(m, "direction", "2 values [dx, dy], not both zero");
        const Eigen::Vector2d dir = as_vector(d, 2, {-kInf, kInf, false, false, "a finite number"},
                                              "[dx, dy], not both zero");
        if (!(dir.norm() > 1e-12)) {
          fail(d, "got " + format_vector(dir), "a non-zero direction [dx, dy]");
        }
        sl.direction_xy = dir.normalized();
        sl.grade =
            number(m, "grade", {0.0, 1.0, false, false, "a grade (rise over run) in [0, 1]"});
        t->slopes.push_back(sl);
        break;
      }
    }
  }

  Truck parse_truck(const Field& f) {
    const MapView m = as_map(f, "a mapping with name, pose, bed, cab");
    allow_keys(m, {"name", "pose", "bed", "cab"});
    Truck k;
    k.name = claimed_name(m, "truck");
    k.X_WK = as_pose(require(m, "pose", "a pose {xyz: [x, y, z], rpy_deg: [roll, pitch, yaw]}"));

    const MapView bed =
        as_map(require(m, "bed",
                       "a mapping with length, width, floor_height, wall_height, wall_thickness"),
               "a mapping with length, width, floor_height, wall_height, wall_thickness");
    allow_keys(bed, {"length", "width", "floor_height", "wall_height", "wall_thickness"});
    k.bed_length_m = number(bed, "length", positive_length());
    k.bed_width_m = number(bed, "width", positive_length());
    const Field floor_f = require(bed, "floor_height", "a positive length in metres");
    k.bed_floor_height_m = as_number(floor_f, positive_length());
    k.wall_height_m = number(bed, "wall_height", positive_length());
    const auto thick_f = optional(bed, "wall_thickness");
    if (thick_f) k.wall_thickness_m = as_number(*thick_f, positive_length());
    const double max_thick = 0.5 * std::min(k.bed_length_m, k.bed_width_m);
    if (k.wall_thickness_m >= max_thick) {
      fail(thick_f ? *thick_f : bed.self, "got " + format_number(k.wall_thickness_m),
           "a wall thickness below half the bed's length and width (" + format_number(max_thick) +
               " m)");
    }
    if (k.bed_floor_height_m <= k.wall_thickness_m) {
      fail(floor_f, "got " + floor_f.node.Scalar(),
           "a floor height above the floor slab's thickness (wall_thickness " +
               format_number(k.wall_thickness_m) + " m), to leave room for the chassis");
    }

    const MapView cab = as_map(require(m, "cab", "a mapping with length, width, height, gap"),
                               "a mapping with length, width, height, gap");
    allow_keys(cab, {"length", "width", "height", "gap"});
    k.cab_length_m = number(cab, "length", positive_length());
    k.cab_width_m = number(cab, "width", positive_length());
    k.cab_height_m = number(cab, "height", positive_length());
    k.cab_gap_m = number_or(cab, "gap", nonnegative_length(), k.cab_gap_m);
    return k;
  }

  Obstacle parse_obstacle(const Field& f) {
    const MapView m = as_map(f, "an obstacle {name, category, shape, ..., pose}");
    Obstacle o;
    o.shape = as_enum<Obstacle::Shape>(require(m, "shape", "one of: box, cylinder, sphere"),
                                       {{"box", Obstacle::Shape::kBox},
                                        {"cylinder", Obstacle::Shape::kCylinder},
                                        {"sphere", Obstacle::Shape::kSphere}});
    switch (o.shape) {
      case Obstacle::Shape::kBox:
        allow_keys(m, {"name", "category", "shape", "size", "pose", "motion", "scales_with_site"},
                   " (for shape box)");
        break;
      case Obstacle::Shape::kCylinder:
        allow_keys(
            m,
            {"name", "category", "shape", "radius", "length", "pose", "motion", "scales_with_site"},
            " (for shape cylinder)");
        break;
      case Obstacle::Shape::kSphere:
        allow_keys(m, {"name", "category", "shape", "radius", "pose", "motion", "scales_with_site"},
                   " (for shape sphere)");
        break;
    }
    o.name = claimed_name(m);
    o.category = "obstacle";
    if (auto c = optional(m, "category")) o.category = as_name(*c);
    switch (o.shape) {
      case Obstacle::Shape::kBox:
        o.size = as_vector(require(m, "size", "3 positive lengths [x, y, z] in metres"), 3,
                           positive_length(), "[x, y, z], each a positive length in metres");
        break;
      case Obstacle::Shape::kCylinder:
        o.size = Eigen::Vector3d(number(m, "radius", positive_length()),
                                 number(m, "length", positive_length()), 0.0);
        break;
      case Obstacle::Shape::kSphere:
        o.size = Eigen::Vector3d(number(m, "radius", positive_length()), 0.0, 0.0);
        break;
    }
    o.X_WO = as_pose(require(m, "pose", "a pose {xyz: [x, y, z], rpy_deg: [roll, pitch, yaw]}"));
    if (auto mf = optional(m, "motion")) o.motion = parse_motion(*mf);
    if (auto sc = optional(m, "scales_with_site")) o.scales_with_site = as_bool(*sc);
    return o;
  }

  /// {path: straight, to: [x, y, z], speed_mps, start_s: {min, max} or a number of seconds}.
  ObstacleMotion parse_motion(const Field& f) const {
    const MapView m =
        as_map(f, "a motion {path: straight, to: [x, y, z], speed_mps, start_s: {min, max}}");
    allow_keys(m, {"path", "to", "speed_mps", "start_s"});
    ObstacleMotion motion;
    if (auto p = optional(m, "path")) {
      motion.path =
          as_enum<ObstacleMotion::Path>(*p, {{"straight", ObstacleMotion::Path::kStraight}});
    }
    motion.to_W = as_xyz(require(m, "to", "3 values [x, y, z] in metres: where it walks to"));
    motion.speed_mps = number(m, "speed_mps", positive_speed());
    const std::string start_expected =
        "a start time in seconds >= 0, or {min, max} to draw it per trial seed";
    const Field start = require(m, "start_s", start_expected);
    if (start.node.IsMap()) {
      const MapView sm = as_map(start, start_expected);
      allow_keys(sm, {"min", "max"});
      motion.start_min_s = number(sm, "min", nonnegative_seconds());
      const Field max_f = require(sm, "max", "a time in seconds >= min");
      motion.start_max_s = as_number(max_f, nonnegative_seconds());
      if (motion.start_max_s < motion.start_min_s) {
        fail(max_f, "got " + max_f.node.Scalar(),
             "a time in seconds >= min (" + format_number(motion.start_min_s) + " s)");
      }
    } else {
      motion.start_min_s = motion.start_max_s = as_number(start, nonnegative_seconds());
    }
    motion.start_s = motion.start_min_s;
    return motion;
  }

  SensorRig parse_sensors(const Field& f) {
    const MapView m = as_map(f, "a mapping with lasers, stereo");
    allow_keys(m, {"lasers", "stereo"});
    SensorRig rig;
    if (auto l = optional(m, "lasers")) {
      for (const Field& lf : as_seq(*l, "a list of lasers")) rig.lasers.push_back(parse_laser(lf));
    }
    if (auto s = optional(m, "stereo")) rig.stereo = parse_stereo(*s);
    return rig;
  }

  /// [min, max] with min < max inside `r`.
  Eigen::Vector2d as_interval(const Field& f, const Range& r, const std::string& what) const {
    const Eigen::Vector2d v = as_vector(f, 2, r, "[min, max], " + what);
    if (!(v[0] < v[1])) {
      fail(f, "got " + format_vector(v) + " (min >= max)", "[min, max] with min < max, " + what);
    }
    return v;
  }

  LaserSpec parse_laser(const Field& f) {
    const MapView m = as_map(f, "a laser {name, mount, beams, steps, ...}");
    allow_keys(m, {"name", "mount", "beams", "steps", "vertical_fov_deg", "horizontal_fov_deg",
                   "range", "range_noise_std"});
    LaserSpec l;
    l.name = claimed_name(m);
    l.X_US = as_pose(require(m, "mount", "a pose relative to the upper structure"));
    l.beams =
        as_int(require(m, "beams", "an integer in [1, 4096]"), 1, 4096, "an integer in [1, 4096]");
    l.steps = as_int(require(m, "steps", "an integer in [1, 100000]"), 1, 100000,
                     "an integer in [1, 100000]");
    const Eigen::Vector2d v = as_interval(require(m, "vertical_fov_deg", "[min, max] in degrees"),
                                          angle_deg(-90, 90), "in degrees in [-90, 90]");
    const Eigen::Vector2d h = as_interval(require(m, "horizontal_fov_deg", "[min, max] in degrees"),
                                          angle_deg(-180, 180), "in degrees in [-180, 180]");
    const Eigen::Vector2d r = as_interval(require(m, "range", "[min, max] in metres"),
                                          nonnegative_length(), "non-negative lengths in metres");
    l.vertical_min_rad = v[0] * kDegToRad;
    l.vertical_max_rad = v[1] * kDegToRad;
    l.horizontal_min_rad = h[0] * kDegToRad;
    l.horizontal_max_rad = h[1] * kDegToRad;
    l.min_range_m = r[0];
    l.max_range_m = r[1];
    l.range_noise_std_m = number_or(m, "range_noise_std", nonnegative_length(), 0.0);
    return l;
  }

  StereoSpec parse_stereo(const Field& f) {
    const MapView m = as_map(f, "a stereo camera {name, mount, width, height, focal_px, ...}");
    allow_keys(m, {"name", "mount", "width", "height", "focal_px", "baseline", "image_noise_std",
                   "num_disparities", "block_size", "max_range"});
    StereoSpec s;
    s.name = claimed_name(m, "stereo");
    s.X_US = as_pose(require(m, "mount", "a pose relative to the upper structure"));
    s.width_px = as_int(require(m, "width", "an image width in pixels"), 16, 8192,
                        "an image width in pixels in [16, 8192]");
    s.height_px = as_int(require(m, "height", "an image height in pixels"), 16, 8192,
                         "an image height in pixels in [16, 8192]");
    s.focal_px =
        number(m, "focal_px", {0.0, kInf, true, false, "a positive focal length in pixels"});
    s.baseline_m = number(m, "baseline", positive_length());
    s.image_noise_std =
        number_or(m, "image_noise_std", {0.0, 255.0, false, false, "grey levels in [0, 255]"}, 0.0);
    if (auto nd = optional(m, "num_disparities")) {
      const std::string expected =
          "a positive multiple of 16 smaller than width (" + std::to_string(s.width_px) + ")";
      s.num_disparities = as_int(*nd, 1, s.width_px - 1, expected);
      if (s.num_disparities % 16 != 0) fail(*nd, "got " + nd->node.Scalar(), expected);
    }
    if (auto bs = optional(m, "block_size")) {
      const int limit = std::min({255, s.width_px, s.height_px});
      const std::string expected = "an odd block size in [5, " + std::to_string(limit) + "] pixels";
      s.block_size = as_int(*bs, 5, limit, expected);
      if (s.block_size % 2 == 0) fail(*bs, "got " + bs->node.Scalar(), expected);
    }
    s.max_range_m = number(m, "max_range", positive_length());
    return s;
  }

  void parse_constraints(const Field& f, Scene* s) const {
    if (f.node.IsNull()) return;
    const MapView m = as_map(f, "a mapping from constraint names to {type: ..., ...}");
    for (const MapView::Item& item : m.items) {
      as_name(Field{item.key_node, item.key_mark, item.value.path, item.key_mark});
      ConstraintSpec c;
      c.name = item.key;
      c.type = parse_constraint(item.value, &c);
      s->constraints.emplace(item.key, c);
    }
  }

  ConstraintSpec::Type parse_constraint(const Field& f, ConstraintSpec* c) const {
    const MapView m = as_map(f, "a constraint {type: ..., ...}");
    c->type = as_enum<ConstraintSpec::Type>(
        require(m, "type", "one of: bucket_angle_band, min_clearance, no_go_zone"),
        {{"bucket_angle_band", ConstraintSpec::Type::kBucketAngleBand},
         {"min_clearance", ConstraintSpec::Type::kMinClearance},
         {"no_go_zone", ConstraintSpec::Type::kNoGoZone}});
    switch (c->type) {
      case ConstraintSpec::Type::kBucketAngleBand:
        allow_keys(m, {"type", "psi_ref_deg", "tolerance_deg"}, " (for type bucket_angle_band)");
        c->psi_ref_rad = number(m, "psi_ref_deg", angle_deg(-180, 180)) * kDegToRad;
        c->psi_tolerance_rad =
            number(m, "tolerance_deg",
                   {0.0, 180.0, true, false, "a positive angle in degrees, at most 180"}) *
            kDegToRad;
        break;
      case ConstraintSpec::Type::kMinClearance:
        allow_keys(m, {"type", "distance"}, " (for type min_clearance)");
        c->min_distance_m = number(m, "distance", nonnegative_length());
        break;
      case ConstraintSpec::Type::kNoGoZone: {
        allow_keys(m, {"type", "min", "max"}, " (for type no_go_zone)");
        c->zone_min_W = as_xyz(require(m, "min", "3 values [x, y, z] in metres"));
        const Field mx = require(m, "max", "3 values [x, y, z] in metres");
        c->zone_max_W = as_xyz(mx);
        if ((c->zone_max_W.array() <= c->zone_min_W.array()).any()) {
          fail(mx, "got " + format_vector(c->zone_max_W),
               "each component greater than min " + format_vector(c->zone_min_W));
        }
        break;
      }
    }
    return c->type;
  }

  AnchoredPose parse_anchored(const Field& f) {
    const MapView m = as_map(f, "an anchored pose {anchor: <object>.<point>, offset, psi_deg}");
    allow_keys(m, {"anchor", "offset", "psi_deg"});
    AnchoredPose a;
    const Field anchor = require(m, "anchor", "an anchor '<object>.<point>'");
    a.anchor = as_string(anchor, "an anchor '<object>.<point>'");
    pending_anchors_.push_back({anchor, a.anchor});
    if (auto o = optional(m, "offset")) a.offset_W = as_xyz(*o);
    a.psi_rad = number(m, "psi_deg", angle_deg(-180, 180)) * kDegToRad;
    a.line = f.mark.line + 1;
    return a;
  }

  PhaseSpec parse_phase(const Field& f, std::map<std::string, int>* phase_lines) {
    const MapView m = as_map(f, "a phase {name, kind, goal, ...}");
    allow_keys(m, {"name", "kind", "loaded", "via", "goal", "constraints"});
    PhaseSpec p;
    const Field name_field = require(m, "name", "the phase's name");
    p.name = as_name(name_field);
    auto [first, inserted] = phase_lines->emplace(p.name, name_field.mark.line + 1);
    if (!inserted) {
      fail(name_field, "got '" + p.name + "' again",
           "a phase name unique within the task ('" + p.name + "' is already used at line " +
               std::to_string(first->second) + ")");
    }
    p.kind = as_enum<PhaseKind>(require(m, "kind", "one of: dig, carry, dump, return"),
                                {{"dig", PhaseKind::kDig},
                                 {"carry", PhaseKind::kCarry},
                                 {"dump", PhaseKind::kDump},
                                 {"return", PhaseKind::kReturn}});
    p.loaded = p.kind == PhaseKind::kCarry || p.kind == PhaseKind::kDump;
    if (auto l = optional(m, "loaded")) p.loaded = as_bool(*l);
    if (auto v = optional(m, "via")) {
      for (const Field& vf : as_seq(*v, "a list of anchored poses")) {
        p.via.push_back(parse_anchored(vf));
      }
    }
    p.goal = parse_anchored(require(m, "goal", "an anchored pose {anchor, offset, psi_deg}"));
    if (auto c = optional(m, "constraints")) {
      for (const Field& cf : as_seq(*c, "a list of constraint names")) {
        const std::string name = as_string(cf, "a constraint name");
        if (std::find(p.constraints.begin(), p.constraints.end(), name) != p.constraints.end()) {
          fail(cf, "got '" + name + "' twice", "each constraint listed once");
        }
        p.constraints.push_back(name);
        pending_constraints_.push_back({cf, name});
      }
    }
    return p;
  }

  TaskSpec parse_task(const Field& f, std::map<std::string, int>* task_lines) {
    const MapView m = as_map(f, "a task {name, phases}");
    allow_keys(m, {"name", "phases"});
    TaskSpec t;
    const Field name_field = require(m, "name", "the task's name");
    t.name = as_name(name_field);
    auto [first, inserted] = task_lines->emplace(t.name, name_field.mark.line + 1);
    if (!inserted) {
      fail(name_field, "got '" + t.name + "' again",
           "a unique task name ('" + t.name + "' is already used at line " +
               std::to_string(first->second) + ")");
    }
    const Field phases = require(m, "phases", "a non-empty list of phases");
    std::map<std::string, int> lines;
    for (const Field& pf : as_seq(phases, "a non-empty list of phases")) {
      t.phases.push_back(parse_phase(pf, &lines));
    }
    if (t.phases.empty()) fail(phases, "got no phases", "a non-empty list of phases");
    return t;
  }

  /// Anchors and constraint names may refer to things defined later in the file.
  void check_references(const Scene& s) const {
    for (const auto& [field, anchor] : pending_anchors_) {
      std::string expected;
      if (!find_anchor(s, anchor, &expected)) fail(field, "got '" + anchor + "'", expected);
    }
    std::vector<std::string> defined;
    for (const auto& kv : s.constraints) defined.push_back(kv.first);
    for (const auto& [field, name] : pending_constraints_) {
      if (s.constraints.count(name) != 0) continue;
      fail(field, "got '" + name + "'" + did_you_mean(name, defined),
           defined.empty() ? "a constraint defined under 'constraints' (none are defined)"
                           : "a constraint defined under 'constraints': " + join(defined));
    }
  }

  std::string source_;
  std::string base_dir_;
  std::map<std::string, int> names_;  ///< object and sensor names -> line of definition
  std::vector<std::pair<Field, std::string>> pending_anchors_;
  std::vector<std::pair<Field, std::string>> pending_constraints_;
};

// --- The writer --------------------------------------------------------------------------------

/// Degrees with 15 significant digits: enough to give back the radians to ~1e-15, few enough
/// that 100 deg read and written stays "100" rather than "100.00000000000001".
std::string format_degrees(double rad) {
  double deg = rad / kDegToRad;
  // Rounding noise of a rotation matrix (1e-16 deg) and -0 read back as the same angle as 0.
  if (std::abs(deg) < 1e-9) deg = 0.0;
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof(buf), deg, std::chars_format::general, 15);
  return std::string(buf, res.ptr);
}

/// Roll-pitch-yaw [rad] of R = Rz(yaw) Ry(pitch) Rx(roll); at pitch = +-90 deg, roll is 0.
Eigen::Vector3d rpy_from_rotation(const Eigen::Matrix3d& R) {
  const double pitch = std::atan2(-R(2, 0), std::hypot(R(0, 0), R(1, 0)));
  if (std::hypot(R(0, 0), R(1, 0)) < 1e-12) {
    return Eigen::Vector3d(0.0, pitch, std::atan2(-R(0, 1), R(1, 1)));
  }
  return Eigen::Vector3d(std::atan2(R(2, 1), R(2, 2)), pitch, std::atan2(R(1, 0), R(0, 0)));
}

class Writer {
 public:
  std::string write(const Scene& s) {
    out_ << YAML::BeginMap;
    out_ << YAML::Key << "format_version" << YAML::Value << 1;
    out_ << YAML::Key << "name" << YAML::Value << s.name;
    out_ << YAML::Key << "description" << YAML::Value << s.description;
    robot(s.robot);
    terrain(s.terrain);
    if (s.truck) truck(*s.truck);
    obstacles(s.obstacles);
    sensors(s.sensors);
    constraints(s.constraints);
    tasks(s.tasks);
    out_ << YAML::EndMap;
    if (!out_.good()) {
      throw SceneError(s.source_path + ": writing YAML: got " + out_.GetLastError() +
                       ", expected a well-formed document");
    }
    return std::string(out_.c_str()) + "\n";
  }

 private:
  void robot(const RobotPlacement& r) {
    out_ << YAML::Key << "robot" << YAML::Value << YAML::BeginMap;
    out_ << YAML::Key << "urdf" << YAML::Value << r.urdf_path;
    pose("base_pose", r.X_WB);
    degrees("initial_joints_deg", r.initial_q);
    out_ << YAML::EndMap;
  }

  void terrain(const Terrain& t) {
    using YAML::BeginMap;
    using YAML::EndMap;
    using YAML::Key;
    using YAML::Value;
    out_ << Key << "terrain" << Value << BeginMap;
    numbers("origin", t.origin_xy);
    numbers("size", t.size_xy);
    number("resolution", t.resolution_m);
    number("base_height", t.base_height_m);
    out_ << Key << "features" << Value;
    if (t.piles.empty() && t.trenches.empty() && t.slopes.empty()) out_ << YAML::Flow;
    out_ << YAML::BeginSeq;
    for (const Pile& p : t.piles) {
      out_ << YAML::Flow << BeginMap << Key << "type" << Value << "pile" << Key << "name" << Value
           << p.name;
      numbers("center", p.center_xy);
      number("radius", p.radius_m);
      number("height", p.height_m);
      out_ << EndMap;
    }
    for (const Trench& tr : t.trenches) {
      out_ << YAML::Flow << BeginMap << Key << "type" << Value << "trench" << Key << "name" << Value
           << tr.name;
      numbers("start", tr.start_xy);
      numbers("end", tr.end_xy);
      number("width", tr.width_m);
      number("depth", tr.depth_m);
      out_ << EndMap;
    }
    for (const Slope& sl : t.slopes) {
      out_ << YAML::Flow << BeginMap << Key << "type" << Value << "slope" << Key << "name" << Value
           << sl.name;
      numbers("min", sl.min_xy);
      numbers("max", sl.max_xy);
      numbers("direction", sl.direction_xy);
      number("grade", sl.grade);
      out_ << EndMap;
    }
    out_ << YAML::EndSeq << EndMap;
  }

  void truck(const Truck& k) {
    using YAML::BeginMap;
    using YAML::EndMap;
    using YAML::Key;
    using YAML::Value;
    out_ << Key << "truck" << Value << BeginMap;
    out_ << Key << "name" << Value << k.name;
    pose("pose", k.X_WK);
    out_ << Key << "bed" << Value << YAML::Flow << BeginMap;
    number("length", k.bed_length_m);
    number("width", k.bed_width_m);
    number("floor_height", k.bed_floor_height_m);
    number("wall_height", k.wall_height_m);
    number("wall_thickness", k.wall_thickness_m);
    out_ << EndMap;
    out_ << Key << "cab" << Value << YAML::Flow << BeginMap;
    number("length", k.cab_length_m);
    number("width", k.cab_width_m);
    number("height", k.cab_height_m);
    number("gap", k.cab_gap_m);
    out_ << EndMap << EndMap;
  }

  void obstacles(const std::vector<Obstacle>& obstacles) {
    using YAML::Key;
    using YAML::Value;
    out_ << Key << "obstacles" << Value;
    if (obstacles.empty()) out_ << YAML::Flow;
    out_ << YAML::BeginSeq;
    for (const Obstacle& o : obstacles) {
      out_ << YAML::BeginMap << Key << "name" << Value << o.name << Key << "category" << Value
           << o.category;
      switch (o.shape) {
        case Obstacle::Shape::kBox:
          out_ << Key << "shape" << Value << "box";
          numbers("size", o.size);
          break;
        case Obstacle::Shape::kCylinder:
          out_ << Key << "shape" << Value << "cylinder";
          number("radius", o.size.x());
          number("length", o.size.y());
          break;
        case Obstacle::Shape::kSphere:
          out_ << Key << "shape" << Value << "sphere";
          number("radius", o.size.x());
          break;
      }
      pose("pose", o.X_WO);
      if (o.motion) motion(*o.motion);
      if (o.scales_with_site) out_ << Key << "scales_with_site" << Value << true;
      out_ << YAML::EndMap;
    }
    out_ << YAML::EndSeq;
  }

  void motion(const ObstacleMotion& m) {
    using YAML::Key;
    using YAML::Value;
    out_ << Key << "motion" << Value << YAML::Flow << YAML::BeginMap;
    out_ << Key << "path" << Value << "straight";
    numbers("to", m.to_W);
    number("speed_mps", m.speed_mps);
    out_ << Key << "start_s" << Value << YAML::Flow << YAML::BeginMap;
    number("min", m.start_min_s);
    number("max", m.start_max_s);
    out_ << YAML::EndMap << YAML::EndMap;
  }

  void sensors(const SensorRig& rig) {
    using YAML::BeginMap;
    using YAML::EndMap;
    using YAML::Key;
    using YAML::Value;
    out_ << Key << "sensors" << Value << BeginMap;
    out_ << Key << "lasers" << Value;
    if (rig.lasers.empty()) out_ << YAML::Flow;
    out_ << YAML::BeginSeq;
    for (const LaserSpec& l : rig.lasers) {
      out_ << BeginMap << Key << "name" << Value << l.name;
      pose("mount", l.X_US);
      out_ << Key << "beams" << Value << l.beams << Key << "steps" << Value << l.steps;
      degrees("vertical_fov_deg", Eigen::Vector2d(l.vertical_min_rad, l.vertical_max_rad));
      degrees("horizontal_fov_deg", Eigen::Vector2d(l.horizontal_min_rad, l.horizontal_max_rad));
      numbers("range", Eigen::Vector2d(l.min_range_m, l.max_range_m));
      number("range_noise_std", l.range_noise_std_m);
      out_ << EndMap;
    }
    out_ << YAML::EndSeq;
    if (rig.stereo) {
      const StereoSpec& st = *rig.stereo;
      out_ << Key << "stereo" << Value << BeginMap << Key << "name" << Value << st.name;
      pose("mount", st.X_US);
      out_ << Key << "width" << Value << st.width_px << Key << "height" << Value << st.height_px;
      number("focal_px", st.focal_px);
      number("baseline", st.baseline_m);
      number("image_noise_std", st.image_noise_std);
      out_ << Key << "num_disparities" << Value << st.num_disparities;
      out_ << Key << "block_size" << Value << st.block_size;
      number("max_range", st.max_range_m);
      out_ << EndMap;
    }
    out_ << EndMap;
  }

  void constraints(const std::map<std::string, ConstraintSpec>& constraints) {
    using YAML::Key;
    using YAML::Value;
    out_ << Key << "constraints" << Value;
    if (constraints.empty()) out_ << YAML::Flow;
    out_ << YAML::BeginMap;
    for (const auto& [name, c] : constraints) {
      out_ << Key << name << Value << YAML::Flow << YAML::BeginMap;
      switch (c.type) {
        case ConstraintSpec::Type::kBucketAngleBand:
          out_ << Key << "type" << Value << "bucket_angle_band";
          degree("psi_ref_deg", c.psi_ref_rad);
          degree("tolerance_deg", c.psi_tolerance_rad);
          break;
        case ConstraintSpec::Type::kMinClearance:
          out_ << Key << "type" << Value << "min_clearance";
          number("distance", c.min_distance_m);
          break;
        case ConstraintSpec::Type::kNoGoZone:
          out_ << Key << "type" << Value << "no_go_zone";
          numbers("min", c.zone_min_W);
          numbers("max", c.zone_max_W);
          break;
      }
      out_ << YAML::EndMap;
    }
    out_ << YAML::EndMap;
  }

  void tasks(const std::vector<TaskSpec>& tasks) {
    using YAML::Key;
    using YAML::Value;
    out_ << Key << "tasks" << Value;
    if (tasks.empty()) out_ << YAML::Flow;
    out_ << YAML::BeginSeq;
    for (const TaskSpec& task : tasks) {
      out_ << YAML::BeginMap << Key << "name" << Value << task.name;
      out_ << Key << "phases" << Value << YAML::BeginSeq;
      for (const PhaseSpec& p : task.phases) {
        out_ << YAML::BeginMap << Key << "name" << Value << p.name;
        out_ << Key << "kind" << Value << to_string(p.kind);
        out_ << Key << "loaded" << Value << p.loaded;
        if (!p.via.empty()) {
          out_ << Key << "via" << Value << YAML::BeginSeq;
          for (const AnchoredPose& v : p.via) anchored(v);
          out_ << YAML::EndSeq;
        }
        out_ << Key << "goal" << Value;
        anchored(p.goal);
        out_ << Key << "constraints" << Value << YAML::Flow << p.constraints;
        out_ << YAML::EndMap;
      }
      out_ << YAML::EndSeq << YAML::EndMap;
    }
    out_ << YAML::EndSeq;
  }

  // Numbers go out as their shortest round-trip text, which yaml-cpp writes as a plain scalar.
  void number(const char* key, double v) {
    out_ << YAML::Key << key << YAML::Value << format_number(v == 0.0 ? 0.0 : v);
  }
  void degree(const char* key, double rad) {
    out_ << YAML::Key << key << YAML::Value << format_degrees(rad);
  }
  template <typename V>
  void numbers(const char* key, const V& v) {
    out_ << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (Eigen::Index i = 0; i < v.size(); ++i) out_ << format_number(v[i] == 0.0 ? 0.0 : v[i]);
    out_ << YAML::EndSeq;
  }
  template <typename V>
  void degrees(const char* key, const V& rad) {
    out_ << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (Eigen::Index i = 0; i < rad.size(); ++i) out_ << format_degrees(rad[i]);
    out_ << YAML::EndSeq;
  }
  void pose(const char* key, const Eigen::Isometry3d& X) {
    out_ << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginMap;
    numbers("xyz", X.translation());
    degrees("rpy_deg", rpy_from_rotation(X.linear()));
    out_ << YAML::EndMap;
  }
  void anchored(const AnchoredPose& a) {
    out_ << YAML::Flow << YAML::BeginMap << YAML::Key << "anchor" << YAML::Value << a.anchor;
    numbers("offset", a.offset_W);
    degree("psi_deg", a.psi_rad);
    out_ << YAML::EndMap;
  }

  YAML::Emitter out_;
};

}  // namespace

const char* to_string(PhaseKind kind) {
  switch (kind) {
    case PhaseKind::kDig:
      return "dig";
    case PhaseKind::kCarry:
      return "carry";
    case PhaseKind::kDump:
      return "dump";
    case PhaseKind::kReturn:
      return "return";
  }
  return "?";
}

double Heightfield::height_at(double x, double y) const {
  if (nx <= 0 || ny <= 0 || heights.size() != static_cast<size_t>(nx) * ny ||
      !(resolution_m > 0.0)) {
    throw std::invalid_argument("Heightfield::height_at: empty or inconsistent heightfield (nx " +
                                std::to_string(nx) + ", ny " + std::to_string(ny) + ")");
  }
  // Grid coordinates, clamped to the grid; snapped to a sample when within rounding of one so
  // that queries on the grid return the sample exactly.
  auto grid = [&](double v, double origin, int n, int* i, double* t) {
    double g = std::clamp((v - origin) / resolution_m, 0.0, static_cast<double>(n - 1));
    const double r = std::round(g);
    if (std::abs(g - r) < 1e-9) g = r;
    *i = std::min(static_cast<int>(std::floor(g)), std::max(0, n - 2));
    *t = g - *i;
  };
  int ix = 0, iy = 0;
  double tx = 0.0, ty = 0.0;
  grid(x, origin_xy.x(), nx, &ix, &tx);
  grid(y, origin_xy.y(), ny, &iy, &ty);
  const int ix1 = std::min(ix + 1, nx - 1);
  const int iy1 = std::min(iy + 1, ny - 1);
  if (tx == 0.0 && ty == 0.0) return at(ix, iy);
  const double h0 = (1.0 - tx) * at(ix, iy) + tx * at(ix1, iy);
  const double h1 = (1.0 - tx) * at(ix, iy1) + tx * at(ix1, iy1);
  return (1.0 - ty) * h0 + ty * h1;
}

double Terrain::height_at(double x, double y) const {
  const Eigen::Vector2d p(x, y);
  double trench_depth = 0.0;
  for (const Trench& t : trenches) {
    const Eigen::Vector2d d = t.end_xy - t.start_xy;
    const double len = d.norm();
    if (!(len > 0.0)) continue;
    const Eigen::Vector2d u = d / len;
    const Eigen::Vector2d q = p - t.start_xy;
    const double along = u.dot(q);
    const double across = u.x() * q.y() - u.y() * q.x();
    if (along >= -kGridEps && along <= len + kGridEps &&
        std::abs(across) <= 0.5 * t.width_m + kGridEps) {
      // Overlapping trenches do not add up: the deepest one wins.
      trench_depth = std::max(trench_depth, t.depth_m);
    }
  }
  return surface_without_trenches(*this, x, y) - trench_depth;
}

Heightfield Terrain::sample() const {
  if (!(resolution_m > 0.0) || !std::isfinite(resolution_m) || !(size_xy.minCoeff() > 0.0) ||
      !size_xy.allFinite()) {
    throw SceneError("Terrain::sample: resolution " + format_number(resolution_m) + " and size " +
                     format_vector(size_xy) + ", expected positive finite values");
  }
  Heightfield hf;
  hf.origin_xy = origin_xy;
  hf.resolution_m = resolution_m;
  // Enough cells to cover the site; the last one may overhang it by less than one cell.
  hf.nx = static_cast<int>(std::ceil(size_xy.x() / resolution_m - kGridEps)) + 1;
  hf.ny = static_cast<int>(std::ceil(size_xy.y() / resolution_m - kGridEps)) + 1;
  hf.heights.resize(static_cast<size_t>(hf.nx) * hf.ny);
  for (int iy = 0; iy < hf.ny; ++iy) {
    for (int ix = 0; ix < hf.nx; ++ix) {
      hf.heights[static_cast<size_t>(iy) * hf.nx + ix] =
          height_at(origin_xy.x() + resolution_m * ix, origin_xy.y() + resolution_m * iy);
    }
  }
  return hf;
}

Eigen::Vector3d Scene::anchor_point(const std::string& anchor) const {
  std::string expected;
  if (auto p = find_anchor(*this, anchor, &expected)) return *p;
  throw SceneError(source_path + ": anchor: got '" + anchor + "', expected " + expected);
}

const TaskSpec& Scene::task(const std::string& task_name) const {
  std::vector<std::string> names;
  for (const TaskSpec& t : tasks) {
    if (t.name == task_name) return t;
    names.push_back(t.name);
  }
  throw SceneError(source_path + ": task: got '" + task_name + "', expected " +
                   (names.empty() ? std::string("a task, but the scene defines none")
                                  : "one of: " + join(names)));
}

Scene parse_scene(const std::string& yaml_text, const std::string& source_name,
                  const std::string& base_dir) {
  // The checks every YAML loader shares (core/scene/yaml_limits.h): size, binary data, the node
  // budget that refuses alias bombs, quotes never closed.
  const auto refuse = [&](const YamlProblem& p) {
    throw SceneError(source_name + (p.line >= 0 ? ":" + std::to_string(p.line + 1) : "") +
                     ": (syntax): got " + p.got + ", expected " + p.expected);
  };
  if (const auto p = yaml_text_problem(yaml_text)) refuse(*p);
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::ParserException& e) {
    const int line = yaml_parse_error_line(yaml_text, e);
    throw SceneError(source_name + ":" + std::to_string(line + 1) +
                     (line == e.mark.line ? ":" + std::to_string(e.mark.column + 1) : "") +
                     ": (syntax): got invalid YAML (" + e.msg + "), expected well-formed YAML");
  } catch (const YAML::Exception& e) {
    throw SceneError(source_name + ": (syntax): got invalid YAML (" + e.msg +
                     "), expected well-formed YAML");
  }
  if (const auto p = yaml_document_problem(yaml_text, root)) refuse(*p);
  Loader loader(source_name, base_dir);
  try {
    return loader.load(root);
  } catch (const YAML::Exception& e) {
    // Anything yaml-cpp throws past our own checks is still the file's fault: report it as such.
    throw SceneError(source_name + ":" + std::to_string(e.mark.line + 1) + ":" +
                     std::to_string(e.mark.column + 1) + ": (document): got " + e.msg +
                     ", expected a valid scene");
  }
}

std::string scene_to_yaml(const Scene& scene) { return Writer().write(scene); }

Scene load_scene(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw SceneError(path + ": (file): got a directory, expected a readable YAML scene file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw SceneError(path + ": (file): got a file that cannot be opened (" +
                     (std::filesystem::exists(path) ? std::string("permission denied or not a file")
                                                    : std::string("no such file")) +
                     "), expected a readable YAML scene file");
  }
  // A file too large to be a scene is refused before it is read (yaml_limits.h).
  const auto size = std::filesystem::file_size(path, ec);
  if (!ec && size > kMaxYamlBytes) {
    throw SceneError(path + ": (file): got a file of " + std::to_string(size) +
                     " bytes, expected a YAML scene file of at most " +
                     std::to_string(kMaxYamlBytes) + " bytes");
  }
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) {
    throw SceneError(path + ": (file): got a read error, expected a readable YAML scene file");
  }
  const std::filesystem::path p(path);
  return parse_scene(text.str(), path, p.parent_path().string());
}

}  // namespace backhoe
