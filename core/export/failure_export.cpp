#include "core/export/failure_export.h"

#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>

#include "core/collision/fcl_scene_world.h"
#include "core/constraints/constraint_set.h"
#include "core/control/trajectory.h"
#include "core/export/mesh_io.h"
#include "core/export/viewer_page.h"
#include "core/io/atomic_write.h"
#include "core/perception/map_accuracy.h"
#include "core/perception/pipeline.h"
#include "core/perception/sensors.h"
#include "core/robot/backhoe.h"
#include "core/scene/scene.h"
#include "core/scene/scene_mesh.h"
#include "core/scene/seed.h"

namespace backhoe {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Colours of the layers (linear RGB), also used for the viewer's swatches.
const Rgba kTerrain(0.55f, 0.45f, 0.33f, 1.0f);
const Rgba kTruck(0.95f, 0.75f, 0.10f, 1.0f);
const Rgba kObstacle(0.55f, 0.55f, 0.62f, 1.0f);
const Rgba kWorker(0.95f, 0.45f, 0.10f, 1.0f);
const Rgba kTruePositive(0.20f, 0.70f, 0.30f, 1.0f);
const Rgba kFalsePositive(0.85f, 0.10f, 0.75f, 1.0f);
const Rgba kFalseNegative(0.15f, 0.35f, 0.95f, 1.0f);
const Rgba kOffending(0.90f, 0.02f, 0.02f, 1.0f);
const Rgba kPlanned(0.10f, 0.40f, 0.95f, 1.0f);
const Rgba kExecuted(1.00f, 0.55f, 0.00f, 1.0f);
const Rgba kBandViolation(0.90f, 0.00f, 0.00f, 1.0f);
const Rgba kInBucket(0.95f, 0.85f, 0.20f, 1.0f);
const Rgba kDelivered(0.20f, 0.80f, 0.30f, 1.0f);
const Rgba kPile(0.50f, 0.36f, 0.22f, 1.0f);
const Rgba kSpilled(1.00f, 0.05f, 0.05f, 1.0f);
const Rgba kPlannedContact(1.00f, 0.00f, 0.00f, 1.0f);
const Rgba kExecutedContact(1.00f, 0.20f, 0.80f, 1.0f);

std::string fixed(double v, int digits) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(digits) << v;
  return os.str();
}

json read_json(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path.string() + ": cannot open (is this a trial folder?)");
  try {
    return json::parse(in);
  } catch (const json::exception& e) {  // parse_error, or out_of_range for a number like 1e400
    throw std::runtime_error(path.string() + ": malformed JSON: " + e.what());
  }
}

double number_or(const json& j, const char* key, double fallback) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>() : fallback;
}

std::string string_or(const json& j, const char* key, const std::string& fallback = "") {
  const auto it = j.find(key);
  return it != j.end() && it->is_string() ? it->get<std::string>() : fallback;
}

bool less_key(const VoxelKey& a, const VoxelKey& b) {
  return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
}

// A phase of the joined trajectory: where it starts in the trajectory's time and its rules.
struct PhaseInfo {
  std::string name;
  std::string kind;
  bool loaded = false;
  std::vector<std::string> constraints;
  double start_s = 0.0;
  double duration_s = 0.0;
  bool planned = false;  // has a path in trajectory.csv
  json record;
};

std::vector<PhaseInfo> read_phases(const json& result) {
  std::vector<PhaseInfo> out;
  double t = 0.0;
  for (const json& p : result.value("phases", json::array())) {
    PhaseInfo info;
    info.name = string_or(p, "name", "phase");
    info.kind = string_or(p, "kind");
    info.loaded = p.value("loaded", false);
    for (const json& c : p.value("constraints", json::array())) {
      if (c.is_string()) info.constraints.push_back(c.get<std::string>());
    }
    info.duration_s = number_or(p, "duration_s", kNaN);
    info.planned = std::isfinite(info.duration_s);
    info.start_s = t;
    if (info.planned) t += info.duration_s;
    info.record = p;
    out.push_back(std::move(info));
  }
  return out;
}

const PhaseInfo* phase_at(const std::vector<PhaseInfo>& phases, double t) {
  const PhaseInfo* best = nullptr;
  for (const PhaseInfo& p : phases) {
    if (p.planned && t >= p.start_s - 1e-9) best = &p;
  }
  return best;
}

ContactAllowance allowance(const PhaseInfo* phase) {
  ContactAllowance allow;
  allow.bucket_terrain = phase && phase->kind == "dig";
  return allow;
}

// Samples a trajectory every dt and exactly at its end.
std::vector<double> sample_times(const Trajectory& traj, double dt) {
  std::vector<double> ts;
  if (traj.empty()) return ts;
  for (double t = traj.start_time(); t < traj.end_time(); t += dt) ts.push_back(t);
  ts.push_back(traj.end_time());
  return ts;
}

Eigen::Vector4d joints_at(const Trajectory& traj, double t) {
  const Eigen::VectorXd q = traj.position(t);
  return q.head<4>();
}

TriangleMesh shape_mesh(const LinkShape& shape, const Eigen::Isometry3d& X_WS) {
  switch (shape.type) {
    case LinkShape::Type::kBox:
      return box_mesh(shape.size, X_WS);
    case LinkShape::Type::kCylinder:
      return cylinder_mesh(shape.size.x(), shape.size.y(), X_WS, 16);
    case LinkShape::Type::kSphere:
      return sphere_mesh(shape.size.x(), X_WS, 12);
  }
  return {};
}

// A robot pose and which of its collision shapes to colour as offending.
struct KeyInstant {
  std::string name;  // "start", "first_violation", "first_contact", "end"
  std::string label;
  double t_s = 0.0;
  std::string source;  // "planned" or "executed"
  Eigen::Vector4d q = Eigen::Vector4d::Zero();
  std::set<std::string> offending;  // collision shape names
  std::string why;
  Rgba color;
};

// Shapes of a link (every shape on it).
std::set<std::string> shapes_of_link(const Backhoe& robot, LinkId link) {
  std::set<std::string> out;
  for (const LinkShape& s : robot.collision_shapes()) {
    if (s.link == link) out.insert(s.name);
  }
  return out;
}

// Shapes named by a contact's robot body: a collision shape name ("bucket_floor") or a URDF link
// name ("bucket", every shape on it).
std::set<std::string> shapes_named(const Backhoe& robot, const std::vector<std::string>& bodies) {
  std::set<std::string> out;
  for (const LinkShape& s : robot.collision_shapes()) {
    const std::string& link = robot.link_names()[static_cast<int>(s.link)];
    for (const std::string& b : bodies) {
      if (b == s.name || (!link.empty() && b == link)) out.insert(s.name);
    }
  }
  return out;
}

ColoredMesh robot_mesh(const Backhoe& robot, const Eigen::Isometry3d& X_WB,
                       const KeyInstant& instant) {
  ColoredMesh mesh;
  mesh.name = "robot_" + instant.name;
  const LinkPoses X_BL = robot.forward_kinematics(instant.q);
  for (const LinkShape& s : robot.collision_shapes()) {
    const Eigen::Isometry3d X_WS = X_WB * X_BL[static_cast<int>(s.link)] * s.X_LS;
    mesh.append(shape_mesh(s, X_WS), instant.offending.count(s.name) ? kOffending : instant.color);
  }
  return mesh;
}

Rgba obstacle_color(const std::string& category) {
  if (category == "worker" || category == "person") return kWorker;
  return kObstacle;
}

struct Particle {
  Eigen::Vector3d p_W;
  std::string state;
};

// The last frame of particles.csv (columns t,id,x,y,z,state in any order; extra columns ignored).
std::vector<Particle> read_last_particles(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path.string() + ": cannot open");
  std::string line;
  if (!std::getline(in, line)) throw std::runtime_error(path.string() + ":1: empty file");
  auto split = [](const std::string& text) {
    std::vector<std::string> cells;
    std::stringstream ss(text);
    std::string cell;
    while (std::getline(ss, cell, ',')) {
      while (!cell.empty() && (cell.back() == '\r' || cell.back() == ' ')) cell.pop_back();
      cells.push_back(cell);
    }
    return cells;
  };
  const std::vector<std::string> header = split(line);
  std::map<std::string, size_t> column;
  for (size_t i = 0; i < header.size(); ++i) column[header[i]] = i;
  for (const char* need : {"t", "x", "y", "z", "state"}) {
    if (!column.count(need)) {
      throw std::runtime_error(path.string() + ":1: header '" + line + "' has no column '" + need +
                               "', expected t,id,x,y,z,state");
    }
  }
  double last_t = -std::numeric_limits<double>::infinity();
  std::vector<Particle> frame;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line == "\r") continue;
    const std::vector<std::string> cells = split(line);
    if (cells.size() != header.size()) {
      throw std::runtime_error(path.string() + ":" + std::to_string(line_no) + ": " +
                               std::to_string(cells.size()) + " cells, expected " +
                               std::to_string(header.size()));
    }
    double t = 0, x = 0, y = 0, z = 0;
    try {
      size_t used = 0;
      const auto num = [&](const char* name) {
        const std::string& cell = cells[column[name]];
        const double v = std::stod(cell, &used);
        if (used != cell.size() || !std::isfinite(v)) throw std::invalid_argument(cell);
        return v;
      };
      t = num("t");
      x = num("x");
      y = num("y");
      z = num("z");
    } catch (const std::exception&) {
      throw std::runtime_error(path.string() + ":" + std::to_string(line_no) + ": '" + line +
                               "': expected finite numbers in t, x, y, z");
    }
    if (t > last_t) {
      last_t = t;
      frame.clear();
    }
    if (t == last_t) frame.push_back({Eigen::Vector3d(x, y, z), cells[column["state"]]});
  }
  return frame;
}

// Keeps points at least `spacing` apart (in order), so thousands of samples make a readable layer.
std::vector<Eigen::Vector3d> thin(const std::vector<Eigen::Vector3d>& points, double spacing) {
  std::vector<Eigen::Vector3d> out;
  for (const Eigen::Vector3d& p : points) {
    bool far = true;
    for (const Eigen::Vector3d& q : out) {
      if ((p - q).norm() < spacing) {
        far = false;
        break;
      }
    }
    if (far) out.push_back(p);
  }
  return out;
}

std::optional<Eigen::Vector3d> json_point(const json& j) {
  if (!j.is_array() || j.size() != 3) return std::nullopt;
  for (const json& v : j) {
    if (!v.is_number()) return std::nullopt;
  }
  Eigen::Vector3d p(j[0].get<double>(), j[1].get<double>(), j[2].get<double>());
  if (!p.allFinite()) return std::nullopt;
  return p;
}

// The bodies of a harness contact: "robot_link" and "other" (core/sim), or a "bodies" list.
std::vector<std::string> contact_bodies(const json& contact) {
  std::vector<std::string> out;
  for (const char* key : {"robot_link", "robot_part", "bodies", "body", "other"}) {
    const auto it = contact.find(key);
    if (it == contact.end()) continue;
    if (it->is_string()) out.push_back(it->get<std::string>());
    if (it->is_array()) {
      for (const json& b : *it) {
        if (b.is_string()) out.push_back(b.get<std::string>());
      }
    }
  }
  return out;
}

std::string bodies_text(const json& contact) {
  std::string text;
  for (const std::string& b : contact_bodies(contact)) text += (text.empty() ? "" : " / ") + b;
  return text;
}

// The joints of a rejected candidate path's first collision, as planners report it in their
// message ("path collides near t=1.17 s, q=[-0.42 0.49 1.23 0.51] rad: ...").
std::optional<Eigen::Vector4d> message_joints(const std::string& message) {
  const size_t at = message.find("q=[");
  if (at == std::string::npos) return std::nullopt;
  std::istringstream in(message.substr(at + 3));
  Eigen::Vector4d q;
  for (int i = 0; i < 4; ++i) {
    if (!(in >> q[i])) return std::nullopt;
  }
  if (!q.allFinite()) return std::nullopt;
  return q;
}

double contact_time(const json& contact) {
  for (const char* key : {"time", "t", "time_s", "t_s"}) {
    const double v = number_or(contact, key, kNaN);
    if (std::isfinite(v)) return v;
  }
  return kNaN;
}

}  // namespace

VoxelLayers classify_voxels(std::vector<VoxelKey> perceived, std::vector<VoxelKey> truth) {
  const auto equal = [](const VoxelKey& a, const VoxelKey& b) { return a == b; };
  for (auto* keys : {&perceived, &truth}) {
    std::sort(keys->begin(), keys->end(), less_key);
    keys->erase(std::unique(keys->begin(), keys->end(), equal), keys->end());
  }
  VoxelLayers out;
  std::set_intersection(perceived.begin(), perceived.end(), truth.begin(), truth.end(),
                        std::back_inserter(out.true_positive), less_key);
  std::set_difference(perceived.begin(), perceived.end(), truth.begin(), truth.end(),
                      std::back_inserter(out.false_positive), less_key);
  std::set_difference(truth.begin(), truth.end(), perceived.begin(), perceived.end(),
                      std::back_inserter(out.false_negative), less_key);
  return out;
}

TrialVerdict classify_trial(const std::string& trial_dir, double spill_threshold) {
  const fs::path result_path = fs::path(trial_dir) / "result.json";
  const json result = read_json(result_path);
  if (!result.is_object() || !result.contains("phases")) {
    throw std::runtime_error(result_path.string() +
                             ": no \"phases\" array: not a backhoe-bench run result");
  }
  TrialVerdict v;
  std::set<std::string> modes;
  const std::vector<PhaseInfo> phases = read_phases(result);
  for (const PhaseInfo& p : phases) {
    const std::string status = string_or(p.record, "status");
    if (status == "Not attempted") continue;
    if (status != "Exact solution") {
      modes.insert(status == "Timeout" ? "timeout" : "no plan");
      v.findings.push_back(p.name + ": " + status +
                           (string_or(p.record, "message").empty()
                                ? std::string()
                                : " (" + string_or(p.record, "message") + ")"));
      continue;
    }
    if (p.record.value("collision_free", true) == false) {
      modes.insert("collision");
      const json fc = p.record.value("first_collision", json::object());
      v.findings.push_back(p.name + ": planned path collides at t = " +
                           fixed(p.start_s + number_or(fc, "t", 0.0), 2) + " s (" +
                           string_or(fc, "reason", "contact") + ")");
    }
    for (const json& c : p.record.value("constraint_violations", json::array())) {
      const std::string name = string_or(c, "constraint");
      const double max = number_or(c, "max_violation", 0.0);
      const double first = number_or(c, "first_violation_time_s", kNaN);
      const std::string unit = string_or(c, "unit");
      std::string value = fixed(max, 3) + " " + unit;
      if (unit == "rad") value = fixed(max * 180.0 / M_PI, 1) + " deg";
      if (name == "bucket_angle_band") {
        modes.insert("tilt");
        v.findings.push_back(p.name + ": bucket angle up to " + value +
                             " outside its band from t = " + fixed(p.start_s + first, 2) + " s");
      } else if (name == "min_clearance" && p.record.value("collision_free", true) == false) {
        continue;  // a collision violates the clearance too; the collision finding says it
      } else {
        // Reported, but not one of the failure modes that make a trial failed.
        v.findings.push_back(p.name + ": " + name + " violated by up to " + value +
                             " from t = " + fixed(p.start_s + first, 2) + " s");
      }
    }
  }
  if (const auto it = result.find("execution"); it != result.end() && it->is_object()) {
    const json& ex = *it;
    const double spill = number_or(ex, "spill_fraction", kNaN);
    if (std::isfinite(spill) && spill > spill_threshold) {
      modes.insert("spill");
      v.findings.push_back("execution: " + fixed(100.0 * spill, 1) +
                           " % of the material spilled (threshold " +
                           fixed(100.0 * spill_threshold, 1) + " %)");
    }
    const std::string mode = string_or(ex, "failure_mode", "none");
    if (!mode.empty() && mode != "none") {
      const std::string m = mode == "no_plan" ? "no plan" : mode;
      if (!modes.count(m)) {
        const bool known =
            m == "no plan" || m == "timeout" || m == "collision" || m == "tilt" || m == "spill";
        modes.insert(known ? m : "execution: " + m);
      }
      std::string finding = "execution failure mode: " + mode;
      const json contacts = ex.value("contacts", json::array());
      if (contacts.is_array() && !contacts.empty()) {
        finding += ", " + std::to_string(contacts.size()) +
                   " contacts, first at t = " + fixed(contact_time(contacts[0]), 2) + " s (" +
                   bodies_text(contacts[0]) + ")";
      }
      v.findings.push_back(finding);
    }
  }
  static const std::vector<std::string> kOrder = {"no plan", "timeout", "collision", "tilt",
                                                  "spill"};
  for (const std::string& m : kOrder) {
    if (modes.count(m)) v.modes.push_back(m);
  }
  for (const std::string& m : modes) {
    if (std::find(kOrder.begin(), kOrder.end(), m) == kOrder.end()) v.modes.push_back(m);
  }
  v.failed = !v.modes.empty();
  {
    std::string modes_text;
    for (const std::string& m : v.modes) modes_text += (modes_text.empty() ? "" : ", ") + m;
    v.reason = v.failed ? modes_text : "no failure";
    if (!v.findings.empty()) v.reason += v.failed ? ": " : "; ";
    for (size_t i = 0; i < v.findings.size() && i < 3; ++i) {
      v.reason += (i ? "; " : "") + v.findings[i];
    }
    if (v.findings.size() > 3) v.reason += "; ...";
  }
  return v;
}

bool acquire_export_slot(const std::string& slots_dir, int max_exports) {
  std::error_code ec;
  fs::create_directories(slots_dir, ec);
  if (ec) throw std::runtime_error("cannot create export slots folder " + slots_dir);
  for (int i = 0; i < max_exports; ++i) {
    // O_EXCL creation is atomic across processes: exactly one trial gets each slot.
    const std::string slot = (fs::path(slots_dir) / ("slot_" + std::to_string(i))).string();
    const int fd = ::open(slot.c_str(), O_CREAT | O_EXCL | O_WRONLY, 0644);
    if (fd >= 0) {
      ::close(fd);
      return true;
    }
    if (errno != EEXIST) throw std::runtime_error("cannot create " + slot);
  }
  return false;
}

FailureExportResult export_failure(const std::string& trial_dir,
                                   const FailureExportOptions& options) {
  return export_failure(trial_dir, options, nullptr);
}

FailureExportResult export_failure(const std::string& trial_dir,
                                   const FailureExportOptions& options, const Scene* trial_scene) {
  const fs::path trial(trial_dir);
  FailureExportResult out;
  out.verdict = classify_trial(trial_dir, options.spill_threshold);
  if (options.only_if_failed && !out.verdict.failed) return out;
  if (!(options.sample_dt_s > 0.0) || !(options.tube_radius_m > 0.0) ||
      !(options.map_resolution_m > 0.0)) {
    throw std::invalid_argument(
        "export: sample_dt_s, tube_radius_m and map_resolution_m must be "
        "positive");
  }

  // Everything is read before anything is written.
  const json result = read_json(trial / "result.json");
  // The scene the trial ran on: given, or saved beside the trial (a perturbed scene), or the file.
  Scene scene;
  std::string scene_source;
  if (trial_scene) {
    scene = *trial_scene;
    scene_source = "the trial's scene (as run, perturbation applied)";
  } else if (fs::exists(trial / "scene.yaml") || fs::exists(trial / "failure" / "scene.yaml")) {
    const fs::path file =
        fs::exists(trial / "scene.yaml") ? trial / "scene.yaml" : trial / "failure" / "scene.yaml";
    scene = load_scene(file.string());
    scene_source = file.string();
  } else {
    const std::string scene_file = result.value("scene", json::object()).value("file", "");
    if (scene_file.empty()) {
      throw std::runtime_error((trial / "result.json").string() + ": no scene.file");
    }
    scene = load_scene(scene_file);
    scene_source = scene_file;
    const json perturbation = result.value("perturbation", json::object());
    if (perturbation.is_object() && !perturbation.empty()) {
      out.warnings.push_back("the trial's scene was perturbed (" + perturbation.dump() +
                             ") and no scene.yaml was saved: the export shows " + scene_file +
                             " unperturbed");
    }
  }
  const Backhoe robot = Backhoe::from_urdf_file(scene.robot.urdf_path);
  const uint64_t seed = result.value("seed", uint64_t{0});
  const std::vector<PhaseInfo> phases = read_phases(result);
  std::optional<Trajectory> planned, executed;
  if (fs::exists(trial / "trajectory.csv")) {
    planned = Trajectory::read_csv((trial / "trajectory.csv").string());
  }
  if (fs::exists(trial / "executed.csv")) {
    executed = Trajectory::read_csv((trial / "executed.csv").string());
  }
  for (const auto* t : {&planned, &executed}) {
    if (*t && (*t)->dims() != kNumJoints) {
      throw std::runtime_error(trial_dir + ": a trajectory has " + std::to_string((*t)->dims()) +
                               " joint columns, expected 4");
    }
  }
  std::vector<Particle> particles;
  const bool have_particles = fs::exists(trial / "particles.csv");
  if (have_particles) particles = read_last_particles(trial / "particles.csv");
  const json execution = result.value("execution", json::object());

  std::optional<PerceptionMap> map;
  std::string map_source;
  if (fs::exists(trial / "map.bt")) {
    map = PerceptionMap::read_bt((trial / "map.bt").string());
    map_source = "the trial's map.bt";
  } else {
    // The frame `run --map-source perceived` plans on: the rig at the initial pose, noise from
    // derive_seed(seed, "perception"), at the trial's map resolution when it had a map.
    const double trial_res = number_or(result, "map_resolution_m", 0.0);
    const double map_res = trial_res > 0.0 ? trial_res : options.map_resolution_m;
    PerceptionSettings settings;
    settings.map.resolution_m = map_res;
    settings.voxel_leaf_m = map_res;
    PerceptionPipeline pipeline(robot, scene.robot.X_WB, settings);
    const SensorSimulator sim(scene, robot);
    set_stereo_threads(1);
    pipeline.process(sim.simulate(scene.robot.initial_q, derive_seed(seed, "perception")));
    map = std::move(pipeline.map());
    map_source =
        "perceived at export time: one frame of the sensor rig at the initial pose, "
        "noise seed derive_seed(" +
        std::to_string(seed) + ", \"perception\"), as `run --map-source perceived`";
  }
  const double res = map->resolution_m();
  out.map_resolution_m = res;
  const Eigen::Isometry3d& X_WB = scene.robot.X_WB;

  std::vector<ColoredMesh>& layers = out.layers;
  std::vector<ViewerLayer> toggles;
  std::map<std::string, std::string> shows;
  auto add_layer = [&](ColoredMesh mesh, const std::string& label, const std::string& what,
                       const Rgba& swatch, bool visible = true) {
    if (mesh.empty()) {
      out.skipped.push_back(mesh.name + ": nothing to show (" + what + ")");
      return;
    }
    shows[mesh.name] = what;
    toggles.push_back({mesh.name, label, what, swatch, visible});
    layers.push_back(std::move(mesh));
  };

  // The true scene.
  {
    ColoredMesh terrain, truck, obstacles;
    terrain.name = "scene_terrain";
    truck.name = "scene_truck";
    obstacles.name = "scene_obstacles";
    for (const TriangleMesh& m : scene_meshes(scene)) {
      if (m.category == "terrain") {
        terrain.append(m, kTerrain);
      } else if (m.category == "truck") {
        truck.append(m, kTruck);
      } else {
        obstacles.append(m, obstacle_color(m.category));
      }
    }
    add_layer(std::move(terrain), "terrain (true)",
              "the true terrain heightfield, closed by its skirt", kTerrain);
    if (scene.truck) add_layer(std::move(truck), "truck (true)", "the true dump truck", kTruck);
    if (!scene.obstacles.empty()) {
      add_layer(std::move(obstacles), "obstacles (true)",
                "the true obstacles (workers orange, others grey)", kObstacle);
    } else {
      out.skipped.push_back("scene_obstacles: the scene has no obstacles");
    }
  }

  // The perceived map against the ground truth on its grid.
  out.voxels = classify_voxels(map->occupied_keys(), ground_truth_voxels(scene, res));
  {
    std::vector<VoxelKey> keys = out.voxels.true_positive;
    keys.insert(keys.end(), out.voxels.false_positive.begin(), out.voxels.false_positive.end());
    std::vector<Rgba> colors(out.voxels.true_positive.size(), kTruePositive);
    colors.resize(keys.size(), kFalsePositive);
    add_layer(voxel_surface(keys, colors, res, "map_occupied"), "perceived map",
              "occupied voxels of the perceived octree: green true positive, magenta false "
              "positive (seen but not there)",
              kTruePositive, false);
    // Missed surface far beyond the arm's reach cannot make a plan fail, and one frame misses
    // most of a site: the layer shows the arm's workspace (a cylinder about the swing axis).
    const Eigen::Vector3d axis_W = X_WB.linear() * robot.swing_axis();
    const Eigen::Vector3d on_axis_W = X_WB * robot.swing_axis_point();
    const double workspace_m = robot.max_reach() + 1.0;
    std::vector<VoxelKey> missed;
    for (const VoxelKey& k : out.voxels.false_negative) {
      const Eigen::Vector3d d = voxel_center(k, res) - on_axis_W;
      if ((d - d.dot(axis_W) * axis_W).norm() <= workspace_m) missed.push_back(k);
    }
    add_layer(voxel_surface(missed, std::vector<Rgba>(missed.size(), kFalseNegative), res,
                            "map_false_negative"),
              "missed voxels",
              "ground-truth surface voxels the map does not hold (there but not seen), within " +
                  fixed(workspace_m, 1) + " m of the swing axis (" + std::to_string(missed.size()) +
                  " of " + std::to_string(out.voxels.false_negative.size()) + ")",
              kFalseNegative, false);
  }

  // Tip paths, the psi band and contacts along the planned path.
  const FclSceneWorld world(robot, scene);
  std::vector<std::optional<BucketAngleBand>> bands;
  for (const PhaseInfo& p : phases) {
    bands.push_back(ConstraintSet::from_scene(scene, p.constraints, p.loaded).bucket_angle);
  }
  auto band_violation = [&](double t, const Eigen::Vector4d& q) {
    const PhaseInfo* p = phase_at(phases, t);
    if (!p) return 0.0;
    const auto& band = bands[static_cast<size_t>(p - phases.data())];
    return band ? band->violation(robot.task_pose(q).psi) : 0.0;
  };
  std::vector<Eigen::Vector3d> violation_points, planned_contacts;
  double first_violation_t = kNaN;
  for (const auto* traj : {&planned, &executed}) {
    const bool is_planned = traj == &planned;
    const std::string name = is_planned ? "tip_path_planned" : "tip_path_executed";
    if (!*traj) {
      out.skipped.push_back(name + ": no " +
                            std::string(is_planned ? "trajectory.csv (no phase was planned)"
                                                   : "executed.csv (the trial was not executed)"));
      continue;
    }
    std::vector<Eigen::Vector3d> points;
    std::vector<Rgba> colors;
    for (const double t : sample_times(**traj, options.sample_dt_s)) {
      const Eigen::Vector4d q = joints_at(**traj, t);
      points.push_back(X_WB * robot.tip_pose(q).translation());
      const bool violated = band_violation(t, q) > 0.0;
      colors.push_back(violated ? kBandViolation : (is_planned ? kPlanned : kExecuted));
      if (is_planned && violated) {
        violation_points.push_back(points.back());
        if (!std::isfinite(first_violation_t)) first_violation_t = t;
      }
      if (is_planned) {
        const CollisionResult r = world.check(q, allowance(phase_at(phases, t)));
        for (const Contact& c : r.contacts) planned_contacts.push_back(c.p_W);
      }
    }
    add_layer(tube_mesh(points, colors, options.tube_radius_m, name),
              is_planned ? "tip path (planned)" : "tip path (executed)",
              std::string("bucket-tip path of the ") + (is_planned ? "planned" : "executed") +
                  " trajectory (" + (is_planned ? "blue" : "orange") +
                  "), red where the bucket angle is outside its band",
              is_planned ? kPlanned : kExecuted);
  }
  if (planned) {
    add_layer(point_markers(thin(violation_points, 0.25),
                            std::vector<Rgba>(thin(violation_points, 0.25).size(), kBandViolation),
                            2.5 * options.tube_radius_m, "band_violations"),
              "psi band violations",
              "markers along the planned tip path where the loaded bucket's angle leaves its band",
              kBandViolation);
    add_layer(point_markers(thin(planned_contacts, 0.1),
                            std::vector<Rgba>(thin(planned_contacts, 0.1).size(), kPlannedContact),
                            0.12, "contacts_planned"),
              "contacts (planned)",
              "contact points of the planned path against the true scene (FCL), phase allowances "
              "applied",
              kPlannedContact);
  }

  // Contacts the harness reported.
  std::vector<Eigen::Vector3d> executed_contacts;
  double first_contact_t = kNaN;
  std::vector<std::string> first_contact_bodies;
  const json contacts = execution.value("contacts", json::array());
  if (contacts.is_array()) {
    for (const json& c : contacts) {
      for (const char* key : {"point", "p_W", "point_W"}) {
        if (const auto p = json_point(c.value(key, json()))) {
          executed_contacts.push_back(*p);
          break;
        }
      }
      const double t = contact_time(c);
      if (std::isfinite(t) && !(t >= first_contact_t)) {
        first_contact_t = t;
        first_contact_bodies = contact_bodies(c);
      }
    }
  }
  if (execution.empty()) {
    out.skipped.push_back("contacts_executed: result.json has no \"execution\" object");
  } else {
    add_layer(point_markers(executed_contacts,
                            std::vector<Rgba>(executed_contacts.size(), kExecutedContact), 0.12,
                            "contacts_executed"),
              "contacts (executed)", "contact points the Bullet execution reported",
              kExecutedContact);
  }

  // Particles' final positions.
  if (!have_particles) {
    out.skipped.push_back("particles: no particles.csv in the trial");
  } else {
    std::vector<Eigen::Vector3d> rest, spilled;
    std::vector<Rgba> rest_colors;
    for (const Particle& p : particles) {
      if (p.state == "spilled") {
        spilled.push_back(p.p_W);
        continue;
      }
      rest.push_back(p.p_W);
      rest_colors.push_back(p.state == "in_bucket"   ? kInBucket
                            : p.state == "delivered" ? kDelivered
                                                     : kPile);
    }
    add_layer(point_markers(rest, rest_colors, 0.05, "particles"), "particles",
              "soil particles at the end: yellow in the bucket, green delivered, brown in the pile",
              kInBucket);
    add_layer(point_markers(spilled, std::vector<Rgba>(spilled.size(), kSpilled), 0.06,
                            "particles_spilled"),
              "spilled particles", "soil particles spilled by the end of the execution", kSpilled);
  }

  // The robot at the key instants.
  std::vector<KeyInstant> instants;
  const Trajectory* main_traj = executed ? &*executed : (planned ? &*planned : nullptr);
  const std::string main_source = executed ? "executed" : "planned";
  auto contact_shapes = [&](const Eigen::Vector4d& q, double t, std::string* why) {
    std::set<std::string> names;
    const CollisionResult r = world.check(q, allowance(phase_at(phases, t)));
    for (const Contact& c : r.contacts) {
      names.insert(c.robot_part);
      if (c.self) names.insert(c.other);
    }
    if (!r.valid && why) *why = r.reason;
    return names;
  };
  {
    KeyInstant start;
    start.name = "start";
    start.label = "robot at start";
    start.source = main_traj ? main_source : "scene";
    start.q = main_traj ? joints_at(*main_traj, main_traj->start_time()) : scene.robot.initial_q;
    start.t_s = main_traj ? main_traj->start_time() : 0.0;
    start.offending = contact_shapes(start.q, start.t_s, &start.why);
    start.color = Rgba(0.62f, 0.68f, 0.78f, 1.0f);
    instants.push_back(start);
  }
  // First violation: the earliest recorded constraint violation of any phase.
  {
    double t_first = kNaN;
    std::string constraint;
    for (const PhaseInfo& p : phases) {
      for (const json& c : p.record.value("constraint_violations", json::array())) {
        const double t = p.start_s + number_or(c, "first_violation_time_s", kNaN);
        if (std::isfinite(t) && !(t >= t_first)) {
          t_first = t;
          constraint = string_or(c, "constraint");
        }
      }
    }
    if (!std::isfinite(t_first) && std::isfinite(first_violation_t)) {
      t_first = first_violation_t;
      constraint = "bucket_angle_band";
    }
    if (std::isfinite(t_first) && planned) {
      KeyInstant k;
      k.name = "first_violation";
      k.label = "robot at first violation";
      k.source = "planned";
      k.t_s = t_first;
      k.q = joints_at(*planned, t_first);
      k.offending = contact_shapes(k.q, t_first, nullptr);
      if (constraint == "bucket_angle_band") {
        const auto bucket = shapes_of_link(robot, LinkId::kBucket);
        k.offending.insert(bucket.begin(), bucket.end());
      } else if (constraint.rfind("no_go_zone:", 0) == 0) {
        // The shapes reaching into the zone.
        for (const NoGoZone& zone :
             ConstraintSet::from_scene(scene, {constraint.substr(11)}, false).no_go_zones) {
          const LinkPoses X_BL = robot.forward_kinematics(k.q);
          for (const LinkShape& s : robot.collision_shapes()) {
            const Eigen::Isometry3d X_WS = X_WB * X_BL[static_cast<int>(s.link)] * s.X_LS;
            if (shape_mesh(s, X_WS).bounds().intersects(zone.box_W)) k.offending.insert(s.name);
          }
        }
      }
      k.why = constraint + " first violated at t = " + fixed(t_first, 2) + " s";
      k.color = Rgba(0.95f, 0.78f, 0.55f, 1.0f);
      instants.push_back(k);
    } else {
      out.skipped.push_back("robot_first_violation: no constraint violation recorded");
    }
  }
  // First contact: from the execution when it reported contacts, else the planned path's first
  // collision.
  {
    KeyInstant k;
    k.name = "first_contact";
    k.label = "robot at first contact";
    k.color = Rgba(0.95f, 0.65f, 0.65f, 1.0f);
    bool found = false;
    if (std::isfinite(first_contact_t) && executed) {
      k.source = "executed";
      k.t_s = first_contact_t;
      k.q = joints_at(*executed, first_contact_t);
      k.offending = shapes_named(robot, first_contact_bodies);
      const auto fcl = contact_shapes(k.q, k.t_s, nullptr);
      k.offending.insert(fcl.begin(), fcl.end());
      std::string bodies;
      for (const std::string& b : first_contact_bodies) bodies += (bodies.empty() ? "" : " / ") + b;
      k.why = "first executed contact (" + bodies + ")";
      found = true;
    } else if (planned) {
      for (const PhaseInfo& p : phases) {
        const auto it = p.record.find("first_collision");
        if (it == p.record.end() || !it->is_object()) continue;
        k.source = "planned";
        k.t_s = std::min(p.start_s + number_or(*it, "t", 0.0), planned->end_time());
        k.q = joints_at(*planned, k.t_s);
        k.offending = contact_shapes(k.q, k.t_s, &k.why);
        if (k.why.empty()) k.why = string_or(*it, "reason", "contact");
        found = true;
        break;
      }
    }
    // A phase without a plan whose planner rejected a colliding candidate names where it hit.
    for (const PhaseInfo& p : phases) {
      if (found) break;
      const auto q = message_joints(string_or(p.record, "message"));
      if (!q || string_or(p.record, "status") == "Exact solution") continue;
      k.source = "rejected candidate path of phase " + p.name + " (planner message)";
      k.t_s = p.start_s;
      k.q = *q;
      const CollisionResult r = world.check(*q, allowance(&p));
      for (const Contact& c : r.contacts) {
        k.offending.insert(c.robot_part);
        if (c.self) k.offending.insert(c.other);
      }
      k.why = r.valid ? string_or(p.record, "message") : r.reason;
      found = true;
    }
    if (found) {
      instants.push_back(k);
    } else {
      out.skipped.push_back("robot_first_contact: no contact in the planned or executed path");
    }
  }
  if (main_traj) {
    KeyInstant end;
    end.name = "end";
    end.label = "robot at end";
    end.source = main_source;
    end.t_s = main_traj->end_time();
    end.q = joints_at(*main_traj, end.t_s);
    end.offending = contact_shapes(end.q, end.t_s, &end.why);
    end.color = Rgba(0.35f, 0.38f, 0.45f, 1.0f);
    instants.push_back(end);
  } else {
    out.skipped.push_back("robot_end: no trajectory");
  }
  json instants_json = json::array();
  for (const KeyInstant& k : instants) {
    std::string parts;
    for (const std::string& s : k.offending) parts += (parts.empty() ? "" : ", ") + s;
    add_layer(robot_mesh(robot, X_WB, k), k.label,
              "the arm's collision shapes at t = " + fixed(k.t_s, 2) + " s of the " + k.source +
                  " trajectory" + (parts.empty() ? "" : "; red: " + parts) +
                  (k.why.empty() ? "" : " (" + k.why + ")"),
              k.color, k.name != "end" || instants.size() <= 2);
    instants_json.push_back({{"name", k.name},
                             {"layer", "robot_" + k.name},
                             {"t_s", k.t_s},
                             {"trajectory", k.source},
                             {"q_rad", {k.q[0], k.q[1], k.q[2], k.q[3]}},
                             {"offending_shapes", k.offending},
                             {"why", k.why}});
  }

  // Write into a temporary sibling folder, then swap it in.
  const fs::path final_dir =
      options.out_dir.empty() ? trial / "failure" : fs::path(options.out_dir);
  const fs::path tmp_dir = final_dir.parent_path() / ("." + final_dir.filename().string() + ".tmp");
  std::error_code ec;
  fs::remove_all(tmp_dir, ec);
  fs::create_directories(tmp_dir, ec);
  if (ec) throw std::runtime_error("cannot create " + tmp_dir.string() + ": " + ec.message());
  try {
    const fs::path glb = tmp_dir / "failure.glb";
    write_glb(layers, glb.string());
    out.files.push_back({"failure.glb", "",
                         "every layer below as one glTF node (named as the layer), world frame z "
                         "up under a root node turning it to glTF's y up",
                         0, 0});
    for (const ColoredMesh& layer : layers) {
      write_ply(layer, (tmp_dir / (layer.name + ".ply")).string());
      out.files.push_back({layer.name + ".ply", layer.name, shows[layer.name],
                           layer.vertices.size(), layer.triangles.size()});
      out.files.front().vertices += layer.vertices.size();
      out.files.front().triangles += layer.triangles.size();
    }
    write_atomically((tmp_dir / "scene.yaml").string(), scene_to_yaml(scene));
    out.files.push_back({"scene.yaml", "",
                         "the scene the trial ran on (" + scene_source +
                             "): `backhoe-bench run --scene failure/scene.yaml` repeats it",
                         0, 0});
    map->write_bt((tmp_dir / "map.bt").string());
    out.files.push_back({"map.bt", "", "the perceived OctoMap (" + map_source + ")", 0, 0});
    for (const char* name : {"trajectory.csv", "executed.csv", "particles.csv", "result.json"}) {
      if (!fs::exists(trial / name)) continue;
      fs::copy_file(trial / name, tmp_dir / name, fs::copy_options::overwrite_existing);
      const std::string what =
          std::string(name) == "trajectory.csv"  ? "the planned joint trajectory (t, q, qd, qdd)"
          : std::string(name) == "executed.csv"  ? "the executed joint trajectory (t, q, qd, qdd)"
          : std::string(name) == "particles.csv" ? "the soil particles over the execution"
                                                 : "the trial's result";
      out.files.push_back({name, "", what, 0, 0});
    }
    if (options.write_viewer) {
      std::ifstream in(glb, std::ios::binary);
      std::ostringstream bytes;
      bytes << in.rdbuf();
      const std::string planner = result.value("planner", json::object()).value("name", "");
      const std::string title = "backhoe-bench failure: " + scene.name + " / " + planner +
                                " / seed " + std::to_string(seed);
      std::string caption =
          "<span class=\"verdict\">" + html_escape(out.verdict.reason) + "</span><br>" +
          html_escape(scene.name + ", planner " + planner + ", seed " + std::to_string(seed));
      try {
        write_viewer_page(tmp_dir.string(), viewer_package_dir(options.viewer_dir), title, caption,
                          toggles, bytes.str());
        out.files.push_back({"viewer.html", "",
                             "3D viewer (opens offline): layer toggles, the failure as caption", 0,
                             0});
        out.files.push_back({"viewer.js", "", "three.js and the viewer logic, bundled", 0, 0});
      } catch (const std::exception& e) {
        out.warnings.push_back(std::string("viewer not written: ") + e.what());
        spdlog::warn("export: viewer not written: {}", e.what());
      }
    }

    json manifest;
    manifest["scene"] = {{"name", scene.name}, {"file", scene.source_path}};
    manifest["planner"] = result.value("planner", json::object()).value("name", "");
    manifest["seed"] = seed;
    manifest["failed"] = out.verdict.failed;
    manifest["failure_modes"] = out.verdict.modes;
    manifest["reason"] = out.verdict.reason;
    manifest["findings"] = out.verdict.findings;
    manifest["frame"] = "world W, z up, metres; failure.glb turns it to y up in its root node";
    json files = json::array();
    for (const ExportedFile& f : out.files) {
      json j = {{"file", f.file}, {"shows", f.shows}};
      if (!f.layer.empty()) j["layer"] = f.layer;
      if (f.vertices) j["vertices"] = f.vertices;
      if (f.triangles) j["triangles"] = f.triangles;
      files.push_back(j);
    }
    files.push_back({{"file", "manifest.json"}, {"shows", "this list"}});
    manifest["files"] = files;
    manifest["skipped"] = out.skipped;
    manifest["warnings"] = out.warnings;
    manifest["key_instants"] = instants_json;
    manifest["voxels"] = {
        {"resolution_m", res},
        {"map_source", map_source},
        {"perceived_occupied", out.voxels.true_positive.size() + out.voxels.false_positive.size()},
        {"true_positive", out.voxels.true_positive.size()},
        {"false_positive", out.voxels.false_positive.size()},
        {"false_negative", out.voxels.false_negative.size()}};
    write_atomically((tmp_dir / "manifest.json").string(), manifest.dump(2) + "\n");
    out.files.push_back({"manifest.json", "", "this list", 0, 0});
  } catch (...) {
    fs::remove_all(tmp_dir, ec);
    throw;
  }
  fs::remove_all(final_dir, ec);
  fs::rename(tmp_dir, final_dir, ec);
  if (ec) {
    fs::remove_all(tmp_dir, ec);
    throw std::runtime_error("cannot move " + tmp_dir.string() + " to " + final_dir.string());
  }
  out.exported = true;
  out.out_dir = final_dir.string();
  return out;
}

}  // namespace backhoe
