#include "bench/experiment/experiment_spec.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "bench/results/experiment_identity.h"
#include "bench/trial/perturbation_json.h"
#include "bench/trial/run_trial.h"
#include "core/scene/yaml_limits.h"
#include "planners/registry.h"

namespace fs = std::filesystem;

namespace backhoe {
namespace {

using json = nlohmann::json;

std::string where(const std::string& file, const YAML::Node& node) {
  return file + ":" + std::to_string(node.Mark().line + 1);
}

[[noreturn]] void fail(const std::string& file, const YAML::Node& node, const std::string& what) {
  throw std::invalid_argument(where(file, node) + ": " + what);
}

template <typename T>
T as(const std::string& file, const YAML::Node& node, const std::string& key, const char* type) {
  try {
    return node.as<T>();
  } catch (const YAML::Exception&) {
    fail(file, node,
         key + ": got '" + (node.IsScalar() ? node.Scalar() : std::string("a list/map")) +
             "', expected " + type);
  }
}

void check_keys(const std::string& file, const YAML::Node& map,
                const std::vector<std::string>& allowed, const std::string& what) {
  if (!map.IsMap()) fail(file, map, what + ": expected a map");
  for (const auto& kv : map) {
    const std::string key = kv.first.as<std::string>();
    if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      fail(file, kv.first, what + ": unknown key '" + key + "' (expected one of: " + list + ")");
    }
  }
}

std::string safe_name(std::string s) {
  for (char& c : s) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '.' || c == '_')) {
      c = '-';
    }
  }
  return s;
}

json yaml_to_json(const YAML::Node& node) {
  if (node.IsMap()) {
    json j = json::object();
    for (const auto& kv : node) j[kv.first.as<std::string>()] = yaml_to_json(kv.second);
    return j;
  }
  if (node.IsSequence()) {
    json j = json::array();
    for (const auto& v : node) j.push_back(yaml_to_json(v));
    return j;
  }
  if (node.IsNull()) return nullptr;
  const std::string s = node.Scalar();
  try {
    size_t used = 0;
    const double d = std::stod(s, &used);
    if (used == s.size()) return d;
  } catch (const std::exception&) {
  }
  return s;
}

}  // namespace

std::string full_number(double v) {
  std::ostringstream os;
  os << std::setprecision(17) << v;
  return os.str();
}

std::string number_text(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

std::string CollisionSetting::label() const {
  if (!uses_map(backend)) return to_text(backend);
  const std::string scan = scan_sweep_deg > 0.0 ? "-scan" + number_text(scan_sweep_deg) + "x" +
                                                      std::to_string(scan_frames)
                                                : "";
  const std::string loop =
      in_loop_hz > 0.0 ? "-loop" + number_text(in_loop_hz) + "hz" + (monitor ? "-monitor" : "")
                       : "";
  const std::string goal = goals == GoalSource::kPerceived ? "-goals-perceived" : "";
  const std::string unknown_space =
      unknown != UnknownPolicy::kFree ? "-unknown-" + to_text(unknown) : "";
  return to_text(backend) + "-" + to_text(map_source) + "-" + number_text(map_resolution_m) + scan +
         loop + goal + unknown_space;
}

double ExperimentSpec::resolved_wall_s() const {
  return limits.wall_s > 0.0 ? limits.wall_s : 2.0 * 4.0 * time_limit_s + 120.0;
}
double ExperimentSpec::resolved_cpu_s() const {
  return limits.cpu_s > 0.0 ? limits.cpu_s : resolved_wall_s() + 10.0;
}

namespace {

void read_scenes(const std::string& path, const YAML::Node& root, const std::string& scenes_dir,
                 ExperimentSpec* out) {
  ExperimentSpec& spec = *out;
  const fs::path base = fs::path(path).parent_path();
  const YAML::Node scenes = root["scenes"];
  if (!scenes.IsSequence() || scenes.size() == 0) fail(path, scenes, "scenes: expected a list");
  for (const auto& s : scenes) {
    const std::string name = as<std::string>(path, s, "scenes", "a scene file");
    fs::path p = base / name;
    if (!fs::is_regular_file(p)) p = fs::path(scenes_dir) / name;
    if (!fs::is_regular_file(p)) {
      fail(path, s,
           "scene '" + name + "': not found next to the experiment file or in " + scenes_dir);
    }
    const std::string resolved = fs::weakly_canonical(p).string();
    // Trial ids and OMPL experiment names use the file's stem: two scenes with one stem would
    // run into the same trial folders.
    const std::string stem = fs::path(resolved).stem().string();
    for (const std::string& other : spec.scene_files) {
      if (fs::path(other).stem().string() == stem) {
        fail(path, s,
             "scene '" + name + "': " +
                 (other == resolved ? std::string("listed twice")
                                    : "has the same file name as " + other +
                                          " (trial ids use the file name; rename one)"));
      }
    }
    spec.scene_files.push_back(resolved);
  }
}

// Each planner with its label and parameters, checked against the registry.
void read_planners(const std::string& path, const YAML::Node& root, ExperimentSpec* out) {
  ExperimentSpec& spec = *out;
  const YAML::Node planners = root["planners"];
  if (!planners.IsSequence() || planners.size() == 0) {
    fail(path, planners, "planners: expected a list");
  }
  for (const auto& p : planners) {
    PlannerSetting setting;
    if (p.IsScalar()) {
      setting.name = p.Scalar();
    } else {
      check_keys(path, p, {"name", "label", "params"}, "planner");
      if (!p["name"]) fail(path, p, "planner: missing 'name'");
      setting.name = as<std::string>(path, p["name"], "name", "a planner name");
      if (p["label"]) setting.label = as<std::string>(path, p["label"], "label", "a label");
      if (p["params"]) {
        if (!p["params"].IsMap()) fail(path, p["params"], "params: expected a map");
        for (const auto& kv : p["params"]) {
          setting.params.emplace_back(kv.first.as<std::string>(),
                                      as<std::string>(path, kv.second, "param", "a value"));
        }
      }
    }
    if (setting.label.empty()) setting.label = setting.name;
    if (safe_name(setting.label) != setting.label) {
      fail(path, p, "planner label '" + setting.label + "': expected letters, digits, - . _");
    }
    try {
      auto planner = make_planner(setting.name);
      for (const auto& [k, v] : setting.params) planner->params().set(k, v);
    } catch (const std::exception& e) {
      fail(path, p, e.what());
    }
    for (const PlannerSetting& other : spec.planners) {
      if (other.label == setting.label) {
        fail(path, p, "planner label '" + setting.label + "' used twice (give a 'label')");
      }
    }
    spec.planners.push_back(setting);
  }
}

// A collision setting's `scan: {sweep_deg: D, frames: N}`: only for a perceived map (the exact
// scene and the oracle map see everything without one).
void read_scan(const std::string& path, const YAML::Node& n, CollisionSetting* setting) {
  if (!n.IsMap()) fail(path, n, "scan: expected {sweep_deg: DEG, frames: N}");
  check_keys(path, n, {"sweep_deg", "frames"}, "scan");
  if (setting->map_source != MapSource::kPerceived) {
    fail(path, n,
         "scan: a scan before the task needs map: perceived (with backend octree or fast)");
  }
  if (!n["sweep_deg"]) fail(path, n, "scan: sweep_deg missing (the swing sweep in degrees)");
  setting->scan_sweep_deg = as<double>(path, n["sweep_deg"], "sweep_deg", "degrees");
  if (!(setting->scan_sweep_deg > 0.0) || !(setting->scan_sweep_deg <= 360.0)) {
    fail(path, n["sweep_deg"],
         "scan: sweep_deg " + number_text(setting->scan_sweep_deg) +
             ", expected more than 0 and at most 360 degrees (leave scan out for one frame)");
  }
  if (n["frames"]) {
    setting->scan_frames = as<int>(path, n["frames"], "frames", "a whole number");
    if (setting->scan_frames < 2 || setting->scan_frames > 1000) {
      fail(path, n["frames"],
           "scan: frames " + std::to_string(setting->scan_frames) + ", expected 2 to 1000");
    }
  }
}

// A collision setting's `in_loop: {hz: H}`: perception in the loop, only for a perceived map.
void read_in_loop(const std::string& path, const YAML::Node& n, CollisionSetting* setting) {
  if (!n.IsMap()) fail(path, n, "in_loop: expected {hz: FRAMES_PER_SECOND, monitor: BOOL}");
  check_keys(path, n, {"hz", "monitor"}, "in_loop");
  if (setting->map_source != MapSource::kPerceived) {
    fail(path, n, "in_loop: frames in the loop update a perceived map: needs map: perceived");
  }
  if (!n["hz"]) fail(path, n, "in_loop: hz missing (the sensor rate in frames per second)");
  setting->in_loop_hz = as<double>(path, n["hz"], "hz", "frames per second");
  if (!(setting->in_loop_hz > 0.0) || !(setting->in_loop_hz <= kMaxInLoopHz)) {
    fail(path, n["hz"],
         "in_loop: hz " + number_text(setting->in_loop_hz) + ", expected more than 0 and at most " +
             number_text(kMaxInLoopHz) + " frames per second (leave in_loop out for none)");
  }
  if (n["monitor"]) setting->monitor = as<bool>(path, n["monitor"], "monitor", "true or false");
}

// A collision setting's `unknown: free | occupied | near-arm`: only for a perceived map.
void read_unknown(const std::string& path, const YAML::Node& n, CollisionSetting* setting) {
  const std::string text = as<std::string>(path, n, "unknown", "text");
  const std::optional<UnknownPolicy> policy = unknown_policy_from_text(text);
  if (!policy) fail(path, n, "unknown '" + text + "': expected free, occupied or near-arm");
  if (*policy != UnknownPolicy::kFree && setting->map_source != MapSource::kPerceived) {
    fail(path, n,
         "unknown: " + text +
             ": unknown space is the cells the sensors did not see (an oracle map has none); "
             "expected map: perceived (with backend octree or fast)");
  }
  setting->unknown = *policy;
}

void read_collision(const std::string& path, const YAML::Node& root, ExperimentSpec* out) {
  ExperimentSpec& spec = *out;
  if (root["collision"]) {
    const YAML::Node c = root["collision"];
    if (!c.IsSequence() || c.size() == 0) fail(path, c, "collision: expected a list");
    for (const auto& e : c) {
      check_keys(path, e, {"backend", "map", "resolution", "scan", "in_loop", "goals", "unknown"},
                 "collision");
      CollisionSetting setting;
      const std::string backend =
          e["backend"] ? as<std::string>(path, e["backend"], "backend", "text") : "exact";
      const std::string map = e["map"] ? as<std::string>(path, e["map"], "map", "text") : "oracle";
      if (e["resolution"]) {
        setting.map_resolution_m = as<double>(path, e["resolution"], "resolution", "metres");
      }
      const std::optional<CollisionBackend> parsed_backend = backend_from_text(backend);
      if (!parsed_backend) {
        fail(path, e, "backend '" + backend + "': expected exact, fast-exact, octree or fast");
      }
      setting.backend = *parsed_backend;
      if (setting.backend == CollisionBackend::kFastExact && map != "oracle") {
        fail(path, e, "backend fast-exact: map '" + map + "', expected oracle");
      }
      const std::optional<MapSource> parsed_map = map_source_from_text(map);
      if (!parsed_map) fail(path, e, "map '" + map + "': expected oracle or perceived");
      setting.map_source = *parsed_map;
      if (setting.backend == CollisionBackend::kExact && e["map"]) {
        fail(path, e,
             "map '" + map +
                 "' with backend exact: the exact backend plans on the scene itself, not on a "
                 "map; expected backend octree or fast with a map");
      }
      if (!(setting.map_resolution_m >= kMinMapResolutionM) ||
          !(setting.map_resolution_m <= kMaxMapResolutionM)) {
        fail(path, e["resolution"] ? e["resolution"] : e,
             "resolution: got " + number_text(setting.map_resolution_m) +
                 " m, expected a voxel size in metres from " + number_text(kMinMapResolutionM) +
                 " to " + number_text(kMaxMapResolutionM));
      }
      if (e["scan"]) read_scan(path, e["scan"], &setting);
      if (e["in_loop"]) read_in_loop(path, e["in_loop"], &setting);
      if (e["goals"]) {
        const std::string goals = as<std::string>(path, e["goals"], "goals", "text");
        const std::optional<GoalSource> parsed_goals = goal_source_from_text(goals);
        if (!parsed_goals)
          fail(path, e["goals"], "goals '" + goals + "': expected scene or perceived");
        setting.goals = *parsed_goals;
        if (setting.goals == GoalSource::kPerceived &&
            setting.map_source != MapSource::kPerceived) {
          fail(path, e["goals"],
               "goals: perceived goals are found in the perceived map: expected map: perceived "
               "(with backend octree or fast)");
        }
      }
      if (e["unknown"]) read_unknown(path, e["unknown"], &setting);
      if (!uses_map(setting.backend)) setting = CollisionSetting{};  // map settings unused
      for (const CollisionSetting& other : spec.collision) {
        if (other.label() == setting.label()) {
          fail(path, e,
               "collision: '" + setting.label() + "' given twice" +
                   (other.map_resolution_m != setting.map_resolution_m
                        ? " (resolutions " + full_number(other.map_resolution_m) + " and " +
                              full_number(setting.map_resolution_m) +
                              " m have one trial id; give resolutions that differ in their "
                              "first 6 digits)"
                        : ""));
        }
      }
      spec.collision.push_back(setting);
    }
  } else {
    spec.collision.push_back(CollisionSetting{});
  }
}

void read_seeds(const std::string& path, const YAML::Node& root, ExperimentSpec* out) {
  ExperimentSpec& spec = *out;
  const YAML::Node seeds = root["seeds"];
  if (seeds.IsSequence()) {
    if (seeds.size() > kMaxSeeds) {
      fail(path, seeds,
           "seeds: got " + std::to_string(seeds.size()) + " seeds, expected at most " +
               std::to_string(kMaxSeeds));
    }
    std::map<uint64_t, int> lines;
    for (const auto& s : seeds) {
      const uint64_t seed = as<uint64_t>(path, s, "seeds", "a seed");
      const auto [it, added] = lines.emplace(seed, s.Mark().line + 1);
      if (!added) {
        fail(path, s,
             "seeds: " + std::to_string(seed) + " given twice (also at line " +
                 std::to_string(it->second) + "); each seed is one trial id");
      }
      spec.seeds.push_back(seed);
    }
  } else if (seeds.IsMap()) {
    check_keys(path, seeds, {"first", "count"}, "seeds");
    const uint64_t first =
        seeds["first"] ? as<uint64_t>(path, seeds["first"], "first", "a seed") : 1;
    if (!seeds["count"]) fail(path, seeds, "seeds: missing 'count'");
    const int64_t count = as<int64_t>(path, seeds["count"], "count", "a positive integer");
    if (count < 1 || static_cast<uint64_t>(count) > kMaxSeeds) {
      fail(path, seeds["count"],
           "count: got " + std::to_string(count) + ", expected 1 to " + std::to_string(kMaxSeeds) +
               " seeds");
    }
    if (first > std::numeric_limits<uint64_t>::max() - static_cast<uint64_t>(count - 1)) {
      fail(path, seeds, "seeds: first + count - 1 exceeds the largest seed (2^64 - 1)");
    }
    for (int64_t i = 0; i < count; ++i) spec.seeds.push_back(first + static_cast<uint64_t>(i));
  } else {
    fail(path, seeds, "seeds: expected a list or {first, count}");
  }
  if (spec.seeds.empty()) fail(path, seeds, "seeds: expected at least one");
}

// time_limit, hydraulics, dig, execute.
void read_run_settings(const std::string& path, const YAML::Node& root, ExperimentSpec* out) {
  ExperimentSpec& spec = *out;
  if (root["time_limit"]) {
    spec.time_limit_s = as<double>(path, root["time_limit"], "time_limit", "seconds");
    if (!(spec.time_limit_s > 0.0) || !(spec.time_limit_s <= kMaxPhaseTimeLimitS)) {
      fail(path, root["time_limit"],
           "time_limit: got " + number_text(spec.time_limit_s) +
               " s, expected a positive number of seconds per phase, at most " +
               number_text(kMaxPhaseTimeLimitS) + " s");
    }
  }
  if (root["hydraulics"]) {
    spec.hydraulics.clear();
    const YAML::Node h = root["hydraulics"];
    if (h.IsSequence()) {
      for (const auto& v : h) {
        const bool value = as<bool>(path, v, "hydraulics", "bool");
        if (std::find(spec.hydraulics.begin(), spec.hydraulics.end(), value) !=
            spec.hydraulics.end()) {
          fail(path, v,
               std::string("hydraulics: ") + (value ? "true" : "false") +
                   " given twice; each value is one trial id");
        }
        spec.hydraulics.push_back(value);
      }
      if (spec.hydraulics.empty()) fail(path, h, "hydraulics: expected true, false or both");
    } else {
      spec.hydraulics.push_back(as<bool>(path, h, "hydraulics", "true or false"));
    }
  }
  if (root["dig"]) {
    spec.dig.clear();
    const YAML::Node d = root["dig"];
    const auto add = [&](const YAML::Node& v) {
      const std::string text = as<std::string>(path, v, "dig", "filled or soil");
      if (text != "filled" && text != "soil") {
        fail(path, v, "dig: '" + text + "', expected filled or soil");
      }
      if (std::find(spec.dig.begin(), spec.dig.end(), text) != spec.dig.end()) {
        fail(path, v, "dig: '" + text + "' given twice");
      }
      spec.dig.push_back(text);
    };
    if (d.IsSequence()) {
      for (const auto& v : d) add(v);
    } else {
      add(d);
    }
    if (spec.dig.empty()) fail(path, d, "dig: expected filled, soil or a list of them");
  }
  if (root["execute"]) spec.execute = as<bool>(path, root["execute"], "execute", "true or false");
}

void read_perturbation(const std::string& path, const YAML::Node& root, ExperimentSpec* out) {
  ExperimentSpec& spec = *out;
  if (root["perturbation"]) {
    // Each entry alone first, so an error names the line of the entry at fault.
    const YAML::Node p = root["perturbation"];
    if (p.IsMap()) {
      for (const auto& element : p) {
        if (!element.first.IsScalar()) continue;  // reported below, by the whole map
        const std::string name = element.first.Scalar();
        if (element.second.IsMap()) {
          for (const auto& field : element.second) {
            if (!field.first.IsScalar()) continue;
            perturbation_from_json({{name, {{field.first.Scalar(), yaml_to_json(field.second)}}}},
                                   where(path, field.first) + ": perturbation");
          }
        }
        perturbation_from_json({{name, yaml_to_json(element.second)}},
                               where(path, element.first) + ": perturbation");
      }
    }
    spec.perturbation = perturbation_from_json(yaml_to_json(p), where(path, p) + ": perturbation");
  }
}

// budget: {checks: N, cpu_s: S}, the load-independent planning budget of every phase.
void read_budget(const std::string& path, const YAML::Node& root, ExperimentSpec* out) {
  if (!root["budget"]) return;
  const YAML::Node b = root["budget"];
  if (!b.IsMap()) fail(path, b, "budget: expected a map {checks: N, cpu_s: S}");
  check_keys(path, b, {"checks", "cpu_s"}, "budget");
  if (b["checks"]) {
    const double n = as<double>(path, b["checks"], "checks", "a number of collision checks");
    if (!(n >= 1.0) || !std::isfinite(n) || n != std::floor(n) || n > 1e15) {
      fail(path, b["checks"], "budget: checks: expected a whole number of collision checks >= 1");
    }
    out->budget.checks = static_cast<uint64_t>(n);
  }
  if (b["cpu_s"]) {
    out->budget.cpu_s = as<double>(path, b["cpu_s"], "cpu_s", "seconds");
    if (!(out->budget.cpu_s > 0.0) || !std::isfinite(out->budget.cpu_s)) {
      fail(path, b["cpu_s"], "budget: cpu_s: expected a positive number of seconds");
    }
  }
  if (!out->budget.any()) fail(path, b, "budget: expected checks, cpu_s or both");
}

void read_limits(const std::string& path, const YAML::Node& root, ExperimentSpec* out) {
  ExperimentSpec& spec = *out;
  if (root["limits"]) {
    const YAML::Node l = root["limits"];
    check_keys(path, l, {"memory_mb", "cpu_s", "wall_s"}, "limits");
    // Each in the range the child's limits can hold (rlim_t, seconds the runner waits).
    const auto read = [&](const char* key, const char* unit, double lo, double hi, double* v) {
      if (!l[key]) return;
      *v = as<double>(path, l[key], key, unit);
      if (!(*v == 0.0 || (*v >= lo && *v <= hi))) {
        fail(path, l[key],
             std::string(key) + ": got " + number_text(*v) + " " + unit + ", expected 0 (" +
                 (std::string(key) == "memory_mb" ? "no limit" : "derived from time_limit") +
                 ") or " + std::to_string(static_cast<long long>(lo)) + " to " +
                 std::to_string(static_cast<long long>(hi)) + " " + unit);
      }
    };
    read("memory_mb", "MB", kMinMemoryMb, kMaxMemoryMb, &spec.limits.memory_mb);
    read("cpu_s", "s", 1.0, kMaxTrialSeconds, &spec.limits.cpu_s);
    read("wall_s", "s", 1.0, kMaxTrialSeconds, &spec.limits.wall_s);
  }
}

ExperimentSpec load_experiment_yaml(const std::string& path, const std::string& scenes_dir) {
  if (!fs::is_regular_file(path)) {
    throw std::invalid_argument("experiment file " + path + ": not found");
  }
  // The checks every YAML loader shares (core/scene/yaml_limits.h): size, binary data, the node
  // budget that refuses alias bombs, quotes never closed.
  const auto refuse = [&](const YamlProblem& p) {
    throw std::invalid_argument(path + (p.line >= 0 ? ":" + std::to_string(p.line + 1) : "") +
                                ": got " + p.got + ", expected " + p.expected);
  };
  std::error_code ec;
  const auto bytes = fs::file_size(path, ec);
  if (!ec && bytes > kMaxYamlBytes) {
    refuse({-1, "a file of " + std::to_string(bytes) + " bytes",
            "an experiment file of at most " + std::to_string(kMaxYamlBytes) + " bytes"});
  }
  std::ifstream in(path, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (!in && !in.eof()) throw std::invalid_argument("experiment file " + path + ": cannot be read");
  if (const auto p = yaml_text_problem(text)) refuse(*p);
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(path + ":" + std::to_string(yaml_parse_error_line(text, e) + 1) +
                                ": " + e.msg);
  }
  if (const auto p = yaml_document_problem(text, root)) refuse(*p);
  ExperimentSpec spec;
  spec.source_path = path;
  check_keys(path, root,
             {"name", "description", "scenes", "task", "planners", "collision", "seeds",
              "time_limit", "budget", "hydraulics", "dig", "execute", "perturbation", "limits"},
             "experiment");
  for (const char* key : {"name", "scenes", "planners", "seeds"}) {
    if (!root[key]) fail(path, root, std::string("missing required key '") + key + "'");
  }
  spec.name = as<std::string>(path, root["name"], "name", "a name");
  if (spec.name.empty() || safe_name(spec.name) != spec.name) {
    fail(path, root["name"], "name '" + spec.name + "': expected letters, digits, - . _");
  }
  if (root["description"]) {
    spec.description = as<std::string>(path, root["description"], "description", "text");
  }
  if (root["task"]) spec.task = as<std::string>(path, root["task"], "task", "a task name");

  read_scenes(path, root, scenes_dir, &spec);
  read_planners(path, root, &spec);
  read_collision(path, root, &spec);
  read_seeds(path, root, &spec);
  read_run_settings(path, root, &spec);
  read_budget(path, root, &spec);
  read_perturbation(path, root, &spec);
  read_limits(path, root, &spec);
  if (!spec.execute) {
    for (size_t i = 0; i < spec.collision.size(); ++i) {
      if (spec.collision[i].in_loop_hz > 0.0) {
        fail(path, root["collision"][i]["in_loop"],
             "in_loop with execute: false: the in-loop frames are taken from the executed arm");
      }
    }
  }
  // The expansion's size before it is built (each trial is a struct and a folder).
  const double trials = static_cast<double>(spec.scene_files.size()) * spec.collision.size() *
                        spec.hydraulics.size() * spec.dig.size() * spec.planners.size() *
                        spec.seeds.size();
  if (trials > static_cast<double>(kMaxTrials)) {
    fail(path, root,
         "the experiment expands to " + number_text(trials) + " trials, expected at most " +
             std::to_string(kMaxTrials));
  }
  return spec;
}

}  // namespace

ExperimentSpec load_experiment(const std::string& path, const std::string& scenes_dir) {
  try {
    return load_experiment_yaml(path, scenes_dir);
  } catch (const YAML::Exception& e) {
    // What yaml-cpp refuses to convert (a list or a map used as a key, ...): file and line.
    throw std::invalid_argument(
        path + (e.mark.is_null() ? "" : ":" + std::to_string(e.mark.line + 1)) + ": " + e.msg);
  }
}

json experiment_identity(const ExperimentSpec& spec) {
  json scenes = json::array(), digests = json::object();
  for (const std::string& file : spec.scene_files) {
    std::ifstream in(file, std::ios::binary);
    if (!in) throw std::invalid_argument("scene file " + file + ": cannot be read");
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::string stem = fs::path(file).stem().string();
    scenes.push_back(stem);
    digests[stem] = fnv1a_hex(text);
  }
  json planners = json::array();
  for (const PlannerSetting& p : spec.planners) {
    planners.push_back({{"name", p.name}, {"label", p.label}, {"params", p.params}});
  }
  json collision = json::array();
  for (const CollisionSetting& c : spec.collision) {
    collision.push_back(!uses_map(c.backend) ? json{{"backend", to_text(c.backend)}}
                                             : json{{"backend", to_text(c.backend)},
                                                    {"map", to_text(c.map_source)},
                                                    {"resolution_m", c.map_resolution_m}});
    if (c.scan_sweep_deg > 0.0) {
      collision.back()["scan"] = {{"sweep_deg", c.scan_sweep_deg}, {"frames", c.scan_frames}};
    }
    if (c.in_loop_hz > 0.0) {
      collision.back()["in_loop"] = {{"hz", c.in_loop_hz}};
      if (c.monitor) collision.back()["in_loop"]["monitor"] = true;
    }
    // Named only where perceived (older experiments keep their identity).
    if (c.goals == GoalSource::kPerceived) collision.back()["goals"] = to_text(c.goals);
    if (c.unknown != UnknownPolicy::kFree) collision.back()["unknown"] = to_text(c.unknown);
  }
  // Consecutive seeds (the {first, count} form) stay two numbers however many there are.
  json seeds;
  bool consecutive = true;
  for (size_t i = 1; i < spec.seeds.size(); ++i) consecutive &= spec.seeds[i] == spec.seeds[0] + i;
  if (consecutive && spec.seeds.size() > 1) {
    seeds = {{"first", spec.seeds.front()}, {"count", spec.seeds.size()}};
  } else {
    seeds = spec.seeds;
  }
  const size_t trials = spec.scene_files.size() * spec.collision.size() * spec.hydraulics.size() *
                        spec.dig.size() * spec.planners.size() * spec.seeds.size();
  return {{"name", spec.name},
          {"task", spec.task},
          {"scenes", scenes},
          {"scene_digests", digests},
          {"planners", planners},
          {"collision", collision},
          {"hydraulics", spec.hydraulics},
          {"dig", spec.dig},
          {"seeds", seeds},
          {"time_limit_s", spec.time_limit_s},
          {"budget", {{"checks", spec.budget.checks}, {"cpu_s", spec.budget.cpu_s}}},
          {"execute", spec.execute},
          {"perturbation", perturbation_to_json(spec.perturbation)},
          {"limits",
           {{"memory_mb", spec.limits.memory_mb},
            {"cpu_s", spec.resolved_cpu_s()},
            {"wall_s", spec.resolved_wall_s()}}},
          {"trials", trials}};
}

std::vector<TrialSpec> expand_trials(const ExperimentSpec& spec) {
  std::vector<TrialSpec> out;
  for (const std::string& scene_file : spec.scene_files) {
    const std::string stem = fs::path(scene_file).stem().string();
    for (const CollisionSetting& c : spec.collision) {
      for (const bool h : spec.hydraulics) {
        for (const std::string& dig : spec.dig) {
          // A filled run keeps the key it had before the dig axis existed.
          const std::string hyd =
              std::string(h ? "hydraulics" : "ideal") + (dig == "soil" ? "-soil" : "");
          for (const PlannerSetting& p : spec.planners) {
            for (const uint64_t seed : spec.seeds) {
              TrialSpec t;
              t.index = out.size();
              t.scene_file = scene_file;
              t.scene_stem = stem;
              t.collision = c;
              t.hydraulics = h;
              t.soil = dig == "soil";
              t.planner = p;
              t.seed = seed;
              t.experiment_key = stem + "/" + c.label() + "/" + hyd;
              t.id = stem + "__" + c.label() + "__" + hyd + "__" + p.label + "__s" +
                     std::to_string(seed);
              out.push_back(t);
            }
          }
        }
      }
    }
  }
  std::map<std::string, size_t> ids;
  for (const TrialSpec& t : out) {
    if (!ids.emplace(t.id, t.index).second) {
      throw std::logic_error("expand_trials: trial id " + t.id + " twice (trials " +
                             std::to_string(ids[t.id]) + " and " + std::to_string(t.index) + ")");
    }
  }
  return out;
}

std::pair<int, int> parse_shard(const std::string& text) {
  const auto slash = text.find('/');
  try {
    if (slash != std::string::npos) {
      size_t a = 0, b = 0;
      const int k = std::stoi(text.substr(0, slash), &a);
      const int n = std::stoi(text.substr(slash + 1), &b);
      if (a == slash && b == text.size() - slash - 1 && n >= 1 && k >= 1 && k <= n) return {k, n};
    }
  } catch (const std::exception&) {
  }
  throw std::invalid_argument("--shard '" + text + "': expected K/N with 1 <= K <= N");
}

std::vector<TrialSpec> shard_trials(const std::vector<TrialSpec>& trials, int k, int n) {
  std::vector<TrialSpec> out;
  for (const TrialSpec& t : trials) {
    if (static_cast<int>(t.index % static_cast<size_t>(n)) == k - 1) out.push_back(t);
  }
  return out;
}
}  // namespace backhoe
