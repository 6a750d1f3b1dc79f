#include "bench/trial/trial_result.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <set>
#include <sstream>
#include <stdexcept>

#include "core/io/atomic_write.h"

namespace fs = std::filesystem;

namespace backhoe {
namespace {

using json = nlohmann::json;

constexpr const char* kNotAttempted = "Not attempted";

std::string fixed(double v, int digits) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(digits) << v;
  return os.str();
}

json finite_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
json vec_json(const Eigen::Vector4d& v) { return json::array({v(0), v(1), v(2), v(3)}); }
json pose_json(const TaskPose& pose) {
  return {{"p", json::array({pose.p.x(), pose.p.y(), pose.p.z()})}, {"psi", pose.psi}};
}

// A reader of one JSON object: a key that is missing or null keeps the field's default, a value
// of another type throws naming the source and the key.
class Reader {
 public:
  Reader(const json& j, std::string where) : j_(j), where_(std::move(where)) {
    if (!j_.is_object()) throw std::invalid_argument(where_ + ": expected an object");
  }
  bool has(const char* key) const {
    const auto it = j_.find(key);
    return it != j_.end() && !it->is_null();
  }
  const json& at(const char* key) const { return j_.at(key); }
  std::string where(const std::string& key) const { return where_ + "." + key; }
  template <typename T>
  void get(const char* key, T* field) const {
    if (!has(key)) return;
    try {
      *field = j_.at(key).get<T>();
    } catch (const json::exception& e) {
      throw std::invalid_argument(where(key) + ": " + j_.at(key).dump() +
                                  " is not of the expected type (" + e.what() + ")");
    }
  }
  void get(const char* key, Eigen::Vector4d* field) const {
    if (!has(key)) return;
    const json& v = j_.at(key);
    if (!v.is_array() || v.size() != 4) {
      throw std::invalid_argument(where(key) + ": expected 4 numbers, got " + v.dump());
    }
    for (int i = 0; i < 4; ++i) {
      if (!v[i].is_number() && !v[i].is_null()) {
        throw std::invalid_argument(where(key) + ": expected 4 numbers, got " + v.dump());
      }
      (*field)(i) = v[i].is_null() ? std::numeric_limits<double>::quiet_NaN() : v[i].get<double>();
    }
  }
  void get(const char* key, TaskPose* pose) const {
    if (!has(key)) return;
    const Reader r(j_.at(key), where(key));
    r.get("psi", &pose->psi);
    if (r.has("p")) {
      const json& p = r.at("p");
      if (!p.is_array() || p.size() != 3 || !p[0].is_number() || !p[1].is_number() ||
          !p[2].is_number()) {
        throw std::invalid_argument(r.where("p") + ": expected 3 numbers, got " + p.dump());
      }
      pose->p = Eigen::Vector3d(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
    }
  }

 private:
  const json& j_;
  std::string where_;
};

// The writing side of a fields() list: each field under its key, a joint vector as 4 numbers.
class Writer {
 public:
  explicit Writer(json* j) : j_(j) {}
  template <typename T>
  void operator()(const char* key, const T& field) const {
    (*j_)[key] = field;
  }
  void operator()(const char* key, const Eigen::Vector4d& field) const {
    (*j_)[key] = vec_json(field);
  }

 private:
  json* j_;
};

PlannerStatus parse_status(const std::string& text, const std::string& where) {
  for (int i = 0; i <= static_cast<int>(PlannerStatus::kNoSolution); ++i) {
    if (text == to_string(static_cast<PlannerStatus>(i))) return static_cast<PlannerStatus>(i);
  }
  throw std::invalid_argument(where + ": unknown planner status '" + text + "'");
}

TrialFailure parse_failure(const std::string& text, const std::string& where) {
  const auto f = parse_trial_failure(text);
  if (!f) {
    std::string names;
    for (const std::string& n : trial_failure_names()) names += (names.empty() ? "" : ", ") + n;
    throw std::invalid_argument(where + ": unknown failure mode '" + text + "', expected one of " +
                                names);
  }
  return *f;
}

json phase_to_json(const PhaseResult& p) {
  json j = {{"name", p.name},
            {"kind", p.kind},
            {"loaded", p.loaded},
            {"constraints", p.constraints},
            {"start_q", vec_json(p.start_q)},
            {"goal", pose_json(p.goal)},
            {"status", p.attempted ? to_string(p.status) : kNotAttempted},
            {"message", p.message}};
  if (!p.attempted) return j;
  j["seed"] = p.seed;
  j["planning_time_s"] = p.planning_time_s;
  j["planning_cpu_s"] = p.planning_cpu_s;
  j["collision_checks"] = p.collision_checks;
  j["graph_states"] = p.graph_states;
  j["iterations"] = p.iterations;
  j["properties"] = p.properties;
  if (!p.planned) return j;
  j["duration_s"] = p.duration_s;
  j["path_length_rad"] = p.path_length_rad;
  j["solution_smoothness"] = p.solution_smoothness;
  j["end_q"] = vec_json(p.end_q);
  j["reached"] = pose_json(p.reached);
  j["goal_error_m"] = p.goal_error_m;
  j["goal_psi_error_rad"] = p.goal_psi_error_rad;
  j["collision_free"] = p.collision_free;
  if (!p.collision_free) {
    j["first_collision"] = {{"t", p.first_collision_t_s}, {"reason", p.first_collision_reason}};
  }
  j["min_clearance_m"] = finite_or_null(p.min_clearance_m);
  j["max_joint_rate_ratio"] = p.max_joint_rate_ratio;
  json violations = json::array();
  for (const ConstraintViolation& v : p.constraint_violations) {
    violations.push_back({{"constraint", v.constraint},
                          {"unit", v.unit},
                          {"max_violation", v.max_violation},
                          {"violation_integral", v.violation_integral},
                          {"first_violation_time_s", finite_or_null(v.first_violation_time_s)}});
  }
  j["constraint_violations"] = violations;
  j["max_band_violation_rad"] = p.max_band_violation_rad;
  return j;
}

PhaseResult phase_from_json(const json& j, const std::string& where) {
  const Reader r(j, where);
  PhaseResult p;
  r.get("name", &p.name);
  r.get("kind", &p.kind);
  r.get("loaded", &p.loaded);
  r.get("constraints", &p.constraints);
  r.get("start_q", &p.start_q);
  r.get("goal", &p.goal);
  std::string status = kNotAttempted;
  r.get("status", &status);
  r.get("message", &p.message);
  p.attempted = status != kNotAttempted;
  if (!p.attempted) return p;
  p.status = parse_status(status, r.where("status"));
  r.get("seed", &p.seed);
  r.get("planning_time_s", &p.planning_time_s);
  if (r.has("planning_cpu_s")) r.get("planning_cpu_s", &p.planning_cpu_s);  // absent before
  r.get("collision_checks", &p.collision_checks);
  r.get("graph_states", &p.graph_states);
  r.get("iterations", &p.iterations);
  r.get("properties", &p.properties);
  p.planned = solved(p.status) && r.has("duration_s");
  if (!p.planned) return p;
  r.get("duration_s", &p.duration_s);
  r.get("path_length_rad", &p.path_length_rad);
  r.get("solution_smoothness", &p.solution_smoothness);
  r.get("end_q", &p.end_q);
  r.get("reached", &p.reached);
  r.get("goal_error_m", &p.goal_error_m);
  r.get("goal_psi_error_rad", &p.goal_psi_error_rad);
  r.get("collision_free", &p.collision_free);
  if (r.has("first_collision")) {
    const Reader fc(r.at("first_collision"), r.where("first_collision"));
    fc.get("t", &p.first_collision_t_s);
    fc.get("reason", &p.first_collision_reason);
  }
  r.get("min_clearance_m", &p.min_clearance_m);
  r.get("max_joint_rate_ratio", &p.max_joint_rate_ratio);
  if (r.has("constraint_violations")) {
    const json& list = r.at("constraint_violations");
    if (!list.is_array()) {
      throw std::invalid_argument(r.where("constraint_violations") + ": expected an array");
    }
    for (size_t i = 0; i < list.size(); ++i) {
      const Reader c(list[i], r.where("constraint_violations[" + std::to_string(i) + "]"));
      ConstraintViolation v;
      c.get("constraint", &v.constraint);
      c.get("unit", &v.unit);
      c.get("max_violation", &v.max_violation);
      c.get("violation_integral", &v.violation_integral);
      c.get("first_violation_time_s", &v.first_violation_time_s);
      p.constraint_violations.push_back(v);
    }
  }
  r.get("max_band_violation_rad", &p.max_band_violation_rad);
  return p;
}

// The fields of PerceptionResult under their result.json keys, for writing (P const) and reading.
template <typename P, typename Visit>
void perception_fields(P& p, Visit&& visit) {
  visit("time_s", p.time_s);
  visit("scan_frames", p.scan_frames);
  visit("scan_time_s", p.scan_time_s);
  visit("map_iou", p.map_iou);
  visit("precision", p.precision);
  visit("recall", p.recall);
  visit("occupied_voxels", p.occupied_voxels);
  visit("robot_leak_voxels", p.robot_leak_voxels);
  visit("warnings", p.warnings);
}

template <typename U, typename Visit>
void unknown_space_fields(U& u, Visit&& visit) {
  visit("policy", u.policy);
  visit("added_voxels", u.added_voxels);
  visit("terrain_voxels", u.terrain_voxels);
  visit("volume_voxels", u.volume_voxels);
  visit("unknown_voxels", u.unknown_voxels);
  visit("arm_free_voxels", u.arm_free_voxels);
  visit("outside_band_voxels", u.outside_band_voxels);
  visit("volume_radius_m", u.volume_radius_m);
  visit("volume_top_m", u.volume_top_m);
  visit("sector_from_deg", u.sector_from_deg);
  visit("sector_to_deg", u.sector_to_deg);
  visit("band_m", u.band_m);
  visit("time_s", u.time_s);
}

template <typename M, typename Visit>
void map_state_fields(M& m, Visit&& visit) {
  visit("phase", m.phase);
  visit("frames", m.frames);
  visit("occupied_voxels", m.occupied_voxels);
  visit("map_iou", m.map_iou);
  visit("precision", m.precision);
  visit("recall", m.recall);
}

template <typename L, typename Visit>
void in_loop_fields(L& l, Visit&& visit) {
  visit("frame_hz", l.frame_hz);
  visit("frames", l.frames);
  visit("time_s", l.time_s);
  visit("sensor_sim_s", l.sensor_sim_s);
  visit("map_update_s", l.map_update_s);
  visit("arm_cleared_voxels", l.arm_cleared_voxels);
  visit("stops", l.stops);
  visit("replans", l.replans);
  visit("stop_time_s", l.stop_time_s);
  visit("replan_time_s", l.replan_time_s);
  visit("wall_s", l.wall_s);
  visit("real_time_factor", l.real_time_factor);
}

json map_state_to_json(const MapState& m) {
  json j = json::object();
  map_state_fields(m, Writer(&j));
  return j;
}

MapState map_state_from_json(const json& j, const std::string& where) {
  const Reader r(j, where);
  MapState m;
  map_state_fields(m, [&r](const char* key, auto& field) { r.get(key, &field); });
  return m;
}

json perception_to_json(const PerceptionResult& p) {
  json j = json::object();
  perception_fields(p, Writer(&j));
  if (p.in_loop) {  // only in-loop runs have the key
    json l = json::object();
    in_loop_fields(*p.in_loop, Writer(&l));
    json phases = json::array();
    for (const MapState& m : p.in_loop->phases) phases.push_back(map_state_to_json(m));
    l["phases"] = phases;
    l["end"] = map_state_to_json(p.in_loop->end);
    j["in_loop"] = l;
  }
  if (p.unknown) {  // only with a policy other than free
    json u = json::object();
    unknown_space_fields(*p.unknown, Writer(&u));
    j["unknown"] = u;
  }
  return j;
}

PerceptionResult perception_from_json(const json& j, const std::string& where) {
  const Reader r(j, where);
  PerceptionResult p;
  perception_fields(p, [&r](const char* key, auto& field) { r.get(key, &field); });
  if (r.has("in_loop")) {
    const Reader l(r.at("in_loop"), r.where("in_loop"));
    InLoopMapping m;
    in_loop_fields(m, [&l](const char* key, auto& field) { l.get(key, &field); });
    if (l.has("phases")) {
      const json& list = l.at("phases");
      if (!list.is_array()) throw std::invalid_argument(l.where("phases") + ": expected a list");
      for (size_t i = 0; i < list.size(); ++i) {
        m.phases.push_back(
            map_state_from_json(list[i], l.where("phases[" + std::to_string(i) + "]")));
      }
    }
    if (l.has("end")) m.end = map_state_from_json(l.at("end"), l.where("end"));
    p.in_loop = m;
  }
  if (r.has("unknown")) {
    const Reader u(r.at("unknown"), r.where("unknown"));
    UnknownSpaceResult unknown;
    unknown_space_fields(unknown, [&u](const char* key, auto& field) { u.get(key, &field); });
    p.unknown = unknown;
  }
  return p;
}

json vec3_json(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

Eigen::Vector3d vec3_from_json(const Reader& r, const char* key) {
  if (!r.has(key)) return Eigen::Vector3d::Zero();
  const json& v = r.at(key);
  if (!v.is_array() || v.size() != 3 || !v[0].is_number() || !v[1].is_number() ||
      !v[2].is_number()) {
    throw std::invalid_argument(r.where(key) + ": " + v.dump() + ", expected 3 numbers");
  }
  return Eigen::Vector3d(v[0].get<double>(), v[1].get<double>(), v[2].get<double>());
}

// "goals": where the phase goals came from and, when perceived, every anchor with its error.
json goals_to_json(const TrialResult& t) {
  json j = {{"source", t.goal_source}};
  if (!t.perceived_goals) return j;
  const PerceivedGoalsResult& g = *t.perceived_goals;
  json anchors = json::array();
  for (const GoalAnchorResult& a : g.anchors) {
    anchors.push_back({{"name", a.name},
                       {"perceived_W", vec3_json(a.perceived_W)},
                       {"truth_W", vec3_json(a.truth_W)},
                       {"error_m", a.error_m}});
  }
  j["anchors"] = anchors;
  j["failure"] = g.failure;
  j["warnings"] = g.warnings;
  j["time_s"] = g.time_s;
  return j;
}

void goals_from_json(const Reader& r, TrialResult* t) {
  r.get("source", &t->goal_source);
  if (t->goal_source != "scene" && t->goal_source != "perceived") {
    throw std::invalid_argument(r.where("source") + ": '" + t->goal_source +
                                "', expected scene or perceived");
  }
  if (t->goal_source != "perceived") return;
  PerceivedGoalsResult g;
  if (r.has("anchors")) {
    const json& list = r.at("anchors");
    if (!list.is_array()) throw std::invalid_argument(r.where("anchors") + ": expected an array");
    for (size_t i = 0; i < list.size(); ++i) {
      const Reader a(list[i], r.where("anchors[" + std::to_string(i) + "]"));
      GoalAnchorResult anchor;
      a.get("name", &anchor.name);
      anchor.perceived_W = vec3_from_json(a, "perceived_W");
      anchor.truth_W = vec3_from_json(a, "truth_W");
      a.get("error_m", &anchor.error_m);
      g.anchors.push_back(anchor);
    }
  }
  r.get("failure", &g.failure);
  r.get("warnings", &g.warnings);
  r.get("time_s", &g.time_s);
  t->perceived_goals = g;
}

json verdict_to_json(const Verdict& v) {
  std::vector<std::string> modes;
  for (const TrialFailure m : v.modes) modes.emplace_back(to_string(m));
  return {{"failed", v.failed()},
          {"failure_mode", to_string(v.failure_mode)},
          {"modes", modes},
          {"findings", v.findings},
          {"reason", v.reason()}};
}

Verdict verdict_from_json(const json& j, const std::string& where) {
  const Reader r(j, where);
  Verdict v;
  std::string mode = "none";
  r.get("failure_mode", &mode);
  v.failure_mode = parse_failure(mode, r.where("failure_mode"));
  std::vector<std::string> modes;
  r.get("modes", &modes);
  for (const std::string& m : modes) v.modes.push_back(parse_failure(m, r.where("modes")));
  r.get("findings", &v.findings);
  return v;
}

// Planned-path findings of one phase: no plan, collision, constraint violations.
void phase_findings(const PhaseResult& p, double start_s, std::set<TrialFailure>* modes,
                    std::vector<std::string>* findings) {
  if (!p.attempted) return;
  if (!solved(p.status)) {
    modes->insert(p.status == PlannerStatus::kTimeout ? TrialFailure::kTimeout
                                                      : TrialFailure::kNoPlan);
    findings->push_back(p.name + ": " + to_string(p.status) +
                        (p.message.empty() ? std::string() : " (" + p.message + ")"));
    return;
  }
  if (!p.collision_free) {
    modes->insert(TrialFailure::kCollision);
    const double t = std::isfinite(p.first_collision_t_s) ? p.first_collision_t_s : 0.0;
    findings->push_back(
        p.name + ": planned path collides at t = " + fixed(start_s + t, 2) + " s (" +
        (p.first_collision_reason.empty() ? "contact" : p.first_collision_reason) + ")");
  }
  for (const ConstraintViolation& c : p.constraint_violations) {
    std::string value = fixed(c.max_violation, 3) + " " + c.unit;
    if (c.unit == "rad") value = fixed(c.max_violation * 180.0 / M_PI, 1) + " deg";
    const std::string from = fixed(start_s + c.first_violation_time_s, 2);
    if (c.constraint == "bucket_angle_band") {
      modes->insert(TrialFailure::kTilt);
      findings->push_back(p.name + ": bucket angle up to " + value +
                          " outside its band from t = " + from + " s");
    } else if (c.constraint == "min_clearance" && !p.collision_free) {
      continue;  // a collision violates the clearance too; the collision finding says it
    } else {
      // Reported, but not one of the failure modes that make a trial failed.
      findings->push_back(p.name + ": " + c.constraint + " violated by up to " + value +
                          " from t = " + from + " s");
    }
  }
}

void execution_findings(const TrialExecution& ex, double spill_threshold,
                        std::set<TrialFailure>* modes, std::vector<std::string>* findings) {
  if (std::isfinite(ex.spill_fraction) && ex.spill_fraction > spill_threshold) {
    modes->insert(TrialFailure::kSpill);
    findings->push_back("execution: " + fixed(100.0 * ex.spill_fraction, 1) +
                        " % of the material spilled (threshold " +
                        fixed(100.0 * spill_threshold, 1) + " %)");
  }
  if (ex.failure == TrialFailure::kNone) return;
  modes->insert(ex.failure);
  std::string finding = std::string("execution failure mode: ") + to_string(ex.failure);
  if (!ex.contacts.empty()) {
    const ExecutedContact& c = ex.contacts.front();
    finding += ", " + std::to_string(ex.contacts.size()) +
               " contacts, first at t = " + fixed(c.t_s, 2) + " s (" + c.robot_link +
               (c.other.empty() ? std::string() : " / " + c.other) + ")";
  }
  if (ex.failure == TrialFailure::kNotDelivered && std::isfinite(ex.delivered_fraction)) {
    finding += ", " + fixed(100.0 * ex.delivered_fraction, 1) + " % of the load delivered";
  }
  findings->push_back(finding);
}

}  // namespace

const char* to_string(TrialFailure failure) {
  switch (failure) {
    case TrialFailure::kNone:
      return "none";
    case TrialFailure::kNoPlan:
      return "no plan";
    case TrialFailure::kTimeout:
      return "timeout";
    case TrialFailure::kCollision:
      return "collision";
    case TrialFailure::kTilt:
      return "tilt";
    case TrialFailure::kSpill:
      return "spill";
    case TrialFailure::kTracking:
      return "tracking";
    case TrialFailure::kEmptyBucket:
      return "empty bucket";
    case TrialFailure::kNotDelivered:
      return "not delivered";
  }
  return "unknown";
}

const std::vector<std::string>& trial_failure_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> v;
    for (int i = 0; i <= static_cast<int>(TrialFailure::kNotDelivered); ++i) {
      v.emplace_back(to_string(static_cast<TrialFailure>(i)));
    }
    return v;
  }();
  return names;
}

std::optional<TrialFailure> parse_trial_failure(const std::string& text) {
  std::string spaced = text;
  std::replace(spaced.begin(), spaced.end(), '_', ' ');
  for (int i = 0; i <= static_cast<int>(TrialFailure::kNotDelivered); ++i) {
    if (spaced == to_string(static_cast<TrialFailure>(i))) return static_cast<TrialFailure>(i);
  }
  return std::nullopt;
}

std::string Verdict::reason() const {
  std::string text;
  for (const TrialFailure m : modes) text += (text.empty() ? "" : ", ") + std::string(to_string(m));
  if (!failed()) text = "no failure";
  if (!findings.empty()) text += failed() ? ": " : "; ";
  for (size_t i = 0; i < findings.size() && i < 3; ++i) text += (i ? "; " : "") + findings[i];
  if (findings.size() > 3) text += "; ...";
  return text;
}

PlannerStatus TrialResult::status() const {
  for (const PhaseResult& p : phases) {
    if (p.attempted && !backhoe::solved(p.status)) return p.status;
  }
  return PlannerStatus::kExactSolution;
}

std::string MovingObstacleResult::outcome() const {
  if (!executed) return "not_executed";
  if (executed_through) return "executed_through";
  if (stops == 0) return "clear";
  return replans_solved > 0 ? "avoided" : "stopped";
}

namespace {

// A moving obstacle the arm touched: the execution's contacts say so when there is an execution
// record; an in-loop run that stopped unsolved has none, and the finding is made here.
void moving_obstacle_findings(const TrialResult& result, std::set<TrialFailure>* modes,
                              std::vector<std::string>* findings) {
  for (const MovingObstacleResult& m : result.moving_obstacles) {
    if (!m.executed_through || result.execution) continue;
    modes->insert(TrialFailure::kCollision);
    findings->push_back("the arm touched moving obstacle " + m.name + " at t = " +
                        fixed(m.first_contact_t_s, 2) + " s (the run stopped unsolved)");
  }
}

template <typename M, typename Visit>
void moving_obstacle_fields(M& m, Visit&& visit) {
  visit("name", m.name);
  visit("category", m.category);
  visit("start_s", m.start_s);
  visit("arrival_s", m.arrival_s);
  visit("stop_margin_m", m.stop_margin_m);
  visit("stops", m.stops);
  visit("replans", m.replans);
  visit("replans_solved", m.replans_solved);
  visit("executed", m.executed);
  visit("executed_through", m.executed_through);
}

json moving_obstacle_to_json(const MovingObstacleResult& m) {
  json j = json::object();
  moving_obstacle_fields(m, Writer(&j));
  j["first_stop_t_s"] = finite_or_null(m.first_stop_t_s);
  j["min_distance_m"] = finite_or_null(m.min_distance_m);
  j["min_distance_t_s"] = finite_or_null(m.min_distance_t_s);
  j["first_contact_t_s"] = finite_or_null(m.first_contact_t_s);
  j["contact_arm_speed_rad_s"] = finite_or_null(m.contact_arm_speed_rad_s);
  j["outcome"] = m.outcome();
  return j;
}

MovingObstacleResult moving_obstacle_from_json(const json& j, const std::string& where) {
  const Reader r(j, where);
  MovingObstacleResult m;
  moving_obstacle_fields(m, [&r](const char* key, auto& field) { r.get(key, &field); });
  r.get("first_stop_t_s", &m.first_stop_t_s);
  r.get("min_distance_m", &m.min_distance_m);
  r.get("min_distance_t_s", &m.min_distance_t_s);
  r.get("first_contact_t_s", &m.first_contact_t_s);
  r.get("contact_arm_speed_rad_s", &m.contact_arm_speed_rad_s);
  return m;
}

}  // namespace

Verdict compute_verdict(const TrialResult& result, double spill_threshold) {
  Verdict v;
  std::set<TrialFailure> modes;
  double start_s = 0.0;  // each phase's start on the joined trajectory's time axis
  for (const PhaseResult& p : result.phases) {
    phase_findings(p, start_s, &modes, &v.findings);
    if (p.planned) start_s += p.duration_s;
  }
  if (result.execution) execution_findings(*result.execution, spill_threshold, &modes, &v.findings);
  moving_obstacle_findings(result, &modes, &v.findings);
  // Perceived goals that could not be set: nothing was planned.
  const bool no_goals = result.perceived_goals && !result.perceived_goals->failure.empty();
  if (no_goals) {
    modes.insert(TrialFailure::kNoPlan);
    v.findings.insert(v.findings.begin(), "goals: " + result.perceived_goals->failure);
  }
  v.modes.assign(modes.begin(), modes.end());  // std::set orders them as the enum
  const PlannerStatus status = result.status();
  if (no_goals) {
    v.failure_mode = TrialFailure::kNoPlan;
  } else if (result.execution) {
    v.failure_mode = result.execution->failure;
  } else if (!solved(status)) {
    v.failure_mode =
        status == PlannerStatus::kTimeout ? TrialFailure::kTimeout : TrialFailure::kNoPlan;
  } else if (result.solved && !result.path_valid) {
    v.failure_mode = TrialFailure::kCollision;  // the planned path already hits the true scene
  }
  return v;
}

// The plain fields of TrialExecution under their result.json keys, for writing (E const) and
// reading; min_clearance_m (null when infinite), failure_mode and contacts are written apart.
template <typename E, typename Visit>
void execution_fields(E& e, Visit&& visit) {
  visit("spill_fraction", e.spill_fraction);
  visit("delivered_fraction", e.delivered_fraction);
  visit("fill_factor", e.fill_factor);
  visit("cut_volume_m3", e.cut_volume_m3);
  visit("in_bucket_volume_m3", e.in_bucket_volume_m3);
  visit("spilled_volume_m3", e.spilled_volume_m3);
  visit("delivered_volume_m3", e.delivered_volume_m3);
  visit("left_volume_m3", e.left_volume_m3);
  visit("productivity_m3_h", e.productivity_m3_h);
  visit("max_tilt_violation_rad", e.max_tilt_violation_rad);
  visit("tilt_violation_integral_rad_s", e.tilt_violation_integral_rad_s);
  visit("tracking_rms_rad", e.tracking_rms_rad);
  visit("tracking_max_rad", e.tracking_max_rad);
  visit("tracking_max_joint_rad", e.tracking_max_joint_rad);
  visit("tracking_max_time_s", e.tracking_max_time_s);
  visit("saturation_fraction", e.saturation_fraction);
  visit("peak_torque_ratio", e.peak_torque_ratio);
  visit("cycle_time_s", e.cycle_time_s);
  visit("energy_J", e.energy_j);
  visit("executed_collision", e.executed_collision);
  visit("particle_count", e.particle_count);
  visit("soil_start", e.soil_start);
  visit("pile_particle_count", e.pile_particle_count);
  visit("dig_site", e.dig_site);
  visit("particle_radius_m", e.particle_radius_m);
  visit("simulated_time_s", e.simulated_time_s);
  visit("steps", e.steps);
  visit("seed", e.seed);
  visit("time_step_s", e.time_step_s);
  visit("solver_iterations", e.solver_iterations);
  visit("hydraulics", e.hydraulics);
  visit("wall_time_s", e.wall_time_s);
  visit("cpu_time_s", e.cpu_time_s);
  visit("real_time_factor", e.real_time_factor);
  visit("cpu_profile_s", e.cpu_profile_s);
}

json to_json(const TrialExecution& e) {
  json contacts = json::array();
  for (const ExecutedContact& c : e.contacts) {
    contacts.push_back({{"t_s", c.t_s},
                        {"robot_link", c.robot_link},
                        {"other", c.other},
                        {"p_W", {c.p_W.x(), c.p_W.y(), c.p_W.z()}},
                        {"depth_m", c.depth_m}});
  }
  json j = json::object();
  execution_fields(e, Writer(&j));
  j["min_clearance_m"] = finite_or_null(e.min_clearance_m);
  j["failure_mode"] = to_string(e.failure);
  j["contacts"] = contacts;
  return j;
}

TrialExecution trial_execution_from_json(const json& j, const std::string& where) {
  const Reader r(j, where);
  TrialExecution e;
  execution_fields(e, [&r](const char* key, auto& field) { r.get(key, &field); });
  r.get("min_clearance_m", &e.min_clearance_m);
  std::string failure = "none";
  r.get("failure_mode", &failure);
  e.failure = parse_failure(failure, r.where("failure_mode"));
  if (r.has("contacts")) {
    const json& list = r.at("contacts");
    if (!list.is_array()) throw std::invalid_argument(r.where("contacts") + ": expected an array");
    for (size_t i = 0; i < list.size(); ++i) {
      const Reader c(list[i], r.where("contacts[" + std::to_string(i) + "]"));
      ExecutedContact contact;
      c.get("t_s", &contact.t_s);
      c.get("robot_link", &contact.robot_link);
      c.get("other", &contact.other);
      c.get("depth_m", &contact.depth_m);
      if (c.has("p_W")) {
        const std::vector<double> p = c.at("p_W").get<std::vector<double>>();
        if (p.size() != 3) throw std::invalid_argument(c.where("p_W") + ": expected 3 numbers");
        contact.p_W = Eigen::Vector3d(p[0], p[1], p[2]);
      }
      e.contacts.push_back(contact);
    }
  }
  return e;
}

json to_json(const TrialResult& t) {
  json phases = json::array();
  for (const PhaseResult& p : t.phases) phases.push_back(phase_to_json(p));
  json sampled = json::object();
  for (const auto& [name, value] : t.perturbation) sampled[name] = value;
  json j = {
      {"format_version", t.format_version},
      {"backhoe_bench_version", t.backhoe_bench_version},
      {"scene", {{"name", t.scene_name}, {"file", t.scene_file}}},
      {"robot", {{"name", t.robot_name}, {"file", t.robot_file}}},
      {"task", t.task},
      {"planner", {{"name", t.planner}, {"params", t.planner_params}}},
      {"collision_backend", t.collision_backend},
      {"map_resolution_m", t.map_resolution_m},
      {"map_source", t.map_source},
      {"perception", t.perception ? perception_to_json(*t.perception) : json(nullptr)},
      {"goals", goals_to_json(t)},
      {"seed", t.seed},
      {"time_limit_s", t.time_limit_s},
      {"cpu_time_limit_s", t.cpu_time_limit_s},
      {"check_limit", t.check_limit},
      {"solved", t.solved},
      {"path_valid", t.path_valid},
      {"planning_time_s", t.planning_time_s},
      {"planning_cpu_s", t.planning_cpu_s},
      {"setup_time_s", t.setup_time_s},
      {"cycle_time_s", t.cycle_time_s},
      {"phases", phases},
      {"perturbation", sampled},
      {"perturbation_spec", t.perturbation_spec},
      {"verdict", verdict_to_json(t.verdict)},
  };
  if (!t.trajectory_file.empty()) j["trajectory_file"] = t.trajectory_file;
  if (t.execution) {
    j["execution"] = to_json(*t.execution);
    j["executed_file"] = t.executed_file;
    j["particles_file"] = t.particles_file;
  }
  if (!t.moving_obstacles.empty()) {  // only scenes with a moving obstacle have the key
    json list = json::array();
    for (const MovingObstacleResult& m : t.moving_obstacles) {
      list.push_back(moving_obstacle_to_json(m));
    }
    j["moving_obstacles"] = list;
  }
  return j;
}

TrialResult trial_result_from_json(const json& j, const std::string& source) {
  if (!j.is_object() || !j.contains("phases") || !j["phases"].is_array()) {
    throw std::invalid_argument(source + ": no \"phases\" array: not a backhoe-bench run result");
  }
  const Reader r(j, source);
  TrialResult t;
  t.format_version = 1;  // files written before the typed model carry no version
  r.get("format_version", &t.format_version);
  if (t.format_version < 1 || t.format_version > kTrialResultFormatVersion) {
    throw std::invalid_argument(source + ": format_version " + std::to_string(t.format_version) +
                                ", this build reads 1 to " +
                                std::to_string(kTrialResultFormatVersion));
  }
  r.get("backhoe_bench_version", &t.backhoe_bench_version);
  if (r.has("scene")) {
    const Reader s(r.at("scene"), r.where("scene"));
    s.get("name", &t.scene_name);
    s.get("file", &t.scene_file);
  }
  if (r.has("robot")) {
    const Reader s(r.at("robot"), r.where("robot"));
    s.get("name", &t.robot_name);
    s.get("file", &t.robot_file);
  }
  r.get("task", &t.task);
  if (r.has("planner")) {
    const Reader p(r.at("planner"), r.where("planner"));
    p.get("name", &t.planner);
    if (p.has("params")) {
      for (const auto& [k, v] : p.at("params").items()) {
        t.planner_params[k] = v.is_string() ? v.get<std::string>() : v.dump();
      }
    }
  }
  r.get("collision_backend", &t.collision_backend);
  r.get("map_resolution_m", &t.map_resolution_m);
  r.get("map_source", &t.map_source);
  if (r.has("perception"))
    t.perception = perception_from_json(r.at("perception"), r.where("perception"));
  if (r.has("goals")) goals_from_json(Reader(r.at("goals"), r.where("goals")), &t);
  r.get("seed", &t.seed);
  r.get("time_limit_s", &t.time_limit_s);
  r.get("cpu_time_limit_s", &t.cpu_time_limit_s);
  r.get("check_limit", &t.check_limit);
  r.get("solved", &t.solved);
  r.get("path_valid", &t.path_valid);
  r.get("planning_time_s", &t.planning_time_s);
  if (r.has("planning_cpu_s")) r.get("planning_cpu_s", &t.planning_cpu_s);
  r.get("setup_time_s", &t.setup_time_s);
  r.get("cycle_time_s", &t.cycle_time_s);
  const json& phases = j["phases"];
  for (size_t i = 0; i < phases.size(); ++i) {
    t.phases.push_back(phase_from_json(phases[i], source + ": phases[" + std::to_string(i) + "]"));
  }
  if (r.has("perturbation")) {
    for (const auto& [k, v] : r.at("perturbation").items()) {
      if (!v.is_number()) {
        throw std::invalid_argument(r.where("perturbation." + k) + ": expected a number");
      }
      t.perturbation.emplace_back(k, v.get<double>());
    }
  }
  if (r.has("perturbation_spec")) t.perturbation_spec = r.at("perturbation_spec");
  r.get("trajectory_file", &t.trajectory_file);
  if (r.has("execution")) {
    t.execution = trial_execution_from_json(r.at("execution"), r.where("execution"));
    r.get("executed_file", &t.executed_file);
    r.get("particles_file", &t.particles_file);
  }
  if (r.has("moving_obstacles")) {
    const json& list = r.at("moving_obstacles");
    if (!list.is_array()) {
      throw std::invalid_argument(r.where("moving_obstacles") + ": expected an array");
    }
    for (size_t i = 0; i < list.size(); ++i) {
      t.moving_obstacles.push_back(moving_obstacle_from_json(
          list[i], r.where("moving_obstacles[" + std::to_string(i) + "]")));
    }
  }
  t.verdict = r.has("verdict") ? verdict_from_json(r.at("verdict"), r.where("verdict"))
                               : compute_verdict(t);
  return t;
}

TrialResult read_trial_result(const std::string& trial_dir) {
  const fs::path path = fs::path(trial_dir) / "result.json";
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path.string() + ": cannot open (is this a trial folder?)");
  json j;
  try {
    j = json::parse(in);
  } catch (const json::exception& e) {  // parse_error, or out_of_range for a number like 1e400
    throw std::runtime_error(path.string() + ": malformed JSON: " + e.what());
  }
  try {
    return trial_result_from_json(j, path.string());
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(e.what());
  }
}

void write_trial_result(const std::string& trial_dir, const TrialResult& result) {
  write_atomically(fs::path(trial_dir) / "result.json", to_json(result).dump(2) + "\n");
}

}  // namespace backhoe
