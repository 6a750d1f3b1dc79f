#include "bench/execute_command.h"

#include <spdlog/spdlog.h>

#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "bench/experiment.h"
#include "core/constraints/constraint_set.h"
#include "core/control/trajectory.h"
#include "core/io/atomic_write.h"
#include "core/scene/perturbation.h"

namespace fs = std::filesystem;

namespace backhoe {
namespace {

using json = nlohmann::json;

json finite_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// Joint or task space from the CSV header (the names trajectory.csv files carry).
Trajectory::Space space_of(const std::string& path) {
  std::ifstream in(path);
  std::string header;
  if (!in || !std::getline(in, header)) return Trajectory::Space::kJoint;
  const std::vector<std::string> task = task_column_names();
  std::string prefix = "t";
  for (const std::string& n : task) prefix += "," + n;
  return header.rfind(prefix, 0) == 0 ? Trajectory::Space::kTask : Trajectory::Space::kJoint;
}

PhaseKind phase_kind(const std::string& text, const std::string& where) {
  for (const PhaseKind k :
       {PhaseKind::kDig, PhaseKind::kCarry, PhaseKind::kDump, PhaseKind::kReturn}) {
    if (text == to_string(k)) return k;
  }
  throw std::invalid_argument(where + ": kind '" + text + "', expected dig, carry, dump or return");
}

}  // namespace

std::vector<ExecutionPhase> execution_phases(const Scene& scene, const json& records,
                                             const std::string& source) {
  if (!records.is_array()) throw std::invalid_argument(source + ": \"phases\" is not an array");
  std::vector<ExecutionPhase> phases;
  double t = 0.0;
  for (size_t i = 0; i < records.size(); ++i) {
    const json& r = records[i];
    const std::string where = source + ": phases[" + std::to_string(i) + "]";
    if (!r.is_object() || !r.contains("kind") || !r.contains("loaded") ||
        !r.contains("duration_s") || !r["duration_s"].is_number()) {
      throw std::invalid_argument(where +
                                  ": expected an object with \"kind\", \"loaded\" and "
                                  "\"duration_s\" (a phase that was planned)");
    }
    ExecutionPhase p;
    p.name = r.value("name", "phase" + std::to_string(i));
    p.kind = phase_kind(r["kind"].get<std::string>(), where);
    p.loaded = r["loaded"].get<bool>();
    const double duration = r["duration_s"].get<double>();
    if (!(duration >= 0.0) || !std::isfinite(duration)) {
      throw std::invalid_argument(where + ": duration_s " + std::to_string(duration) +
                                  ", expected a finite number >= 0");
    }
    std::vector<std::string> names;
    if (r.contains("constraints")) names = r["constraints"].get<std::vector<std::string>>();
    const ConstraintSet set = ConstraintSet::from_scene(scene, names, p.loaded);
    if (set.bucket_angle) {
      p.band_psi_ref_tol_rad =
          std::make_pair(set.bucket_angle->psi_ref_rad, set.bucket_angle->tolerance_rad);
    }
    p.bucket_terrain_allowed = p.kind == PhaseKind::kDig;
    p.t_start_s = t;
    t += duration;
    p.t_end_s = t;
    phases.push_back(p);
  }
  return phases;
}

json execution_json(const ExecutionReport& report, const SimSettings& settings, uint64_t seed) {
  // Swing, boom, stick, bucket.
  const auto per_joint = [](const Eigen::Vector4d& v) { return json{v(0), v(1), v(2), v(3)}; };
  json contacts = json::array();
  for (const SimContact& c : report.contacts) {
    contacts.push_back({{"t_s", c.t_s},
                        {"robot_link", c.robot_link},
                        {"other", c.other},
                        {"p_W", {c.p_W.x(), c.p_W.y(), c.p_W.z()}},
                        {"depth_m", c.depth_m}});
  }
  return {{"spill_fraction", report.spill_fraction},
          {"delivered_fraction", report.delivered_fraction},
          {"fill_factor", finite_or_null(report.fill_factor)},
          {"max_tilt_violation_rad", report.max_tilt_violation_rad},
          {"tilt_violation_integral_rad_s", report.tilt_violation_integral_rad_s},
          {"tracking_rms_rad", report.tracking_rms_rad},
          {"tracking_max_rad", report.tracking_max_rad},
          {"tracking_max_joint_rad", per_joint(report.tracking_max_joint_rad)},
          {"tracking_max_time_s", per_joint(report.tracking_max_time_s)},
          {"saturation_fraction", per_joint(report.saturation_fraction)},
          {"peak_torque_ratio", per_joint(report.peak_torque_ratio)},
          {"cycle_time_s", report.cycle_time_s},
          {"energy_J", report.energy_j},
          {"min_clearance_m", finite_or_null(report.min_clearance_m)},
          {"executed_collision", report.executed_collision},
          {"failure_mode", to_string(report.failure)},
          {"contacts", contacts},
          {"particle_count", report.particle_count},
          {"soil_start", report.soil_start},
          {"pile_particle_count", report.pile_particle_count},
          {"dig_site", report.dig_site},
          {"particle_radius_m", report.particle_radius_m},
          {"simulated_time_s", report.simulated_time_s},
          {"steps", report.steps},
          {"seed", seed},
          {"time_step_s", settings.time_step_s},
          {"solver_iterations", settings.solver_iterations},
          {"hydraulics", settings.hydraulics.enabled}};
}

void write_execution_files(const fs::path& dir, const ExecutionResult& result) {
  result.executed.write_csv((dir / "executed.csv").string(), joint_column_names());
  std::ostringstream csv;
  csv << "t,id,x,y,z,state\n" << std::setprecision(7);
  for (const ParticleFrame& f : result.particles) {
    for (size_t i = 0; i < f.p_W.size(); ++i) {
      csv << f.t_s << ',' << (f.id.empty() ? static_cast<int>(i) : f.id[i]) << ',' << f.p_W[i].x()
          << ',' << f.p_W[i].y() << ',' << f.p_W[i].z() << ','
          << to_string(static_cast<ParticleState>(f.state[i])) << '\n';
    }
  }
  write_atomically(dir / "particles.csv", csv.str());
}

std::string execution_summary_line(const ExecutionReport& r) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(3) << "executed in Bullet (" << r.particle_count
     << " soil particles): spill " << r.spill_fraction << ", delivered " << r.delivered_fraction
     << ", max tilt violation " << r.max_tilt_violation_rad * 180.0 / M_PI << " deg, tracking rms "
     << r.tracking_rms_rad << " rad (max " << r.tracking_max_rad << "), cycle time "
     << std::setprecision(2) << r.cycle_time_s << " s, energy " << std::setprecision(0)
     << r.energy_j / 1000.0 << " kJ, contacts " << r.contacts.size() << ", failure "
     << to_string(r.failure);
  return os.str();
}

int run_execute(const ExecuteOptions& options, std::ostream& out) {
  // Everything that can be wrong is found before anything is written.
  Scene scene = load_scene(options.scene_file);
  const Backhoe robot = Backhoe::from_urdf_file(scene.robot.urdf_path);
  const Trajectory raw =
      Trajectory::read_csv(options.trajectory_file, space_of(options.trajectory_file));
  const Trajectory trajectory = validate_trajectory(robot, raw, options.trajectory_file);
  if (!(options.record_hz >= 0.0) || !std::isfinite(options.record_hz)) {
    throw std::invalid_argument("--record-hz " + std::to_string(options.record_hz) +
                                ": expected a finite rate >= 0");
  }
  std::vector<ExecutionPhase> phases;
  // With a run's result.json, the execution repeats the in-run one: its seed, its settings and
  // the scene as the trial perturbed it (perturbation spec and seed as recorded).
  uint64_t seed = options.seed.value_or(1);
  bool hydraulics = options.hydraulics, dig_pile = options.dig_pile;
  if (!options.phases_file.empty()) {
    std::ifstream in(options.phases_file);
    if (!in) throw std::invalid_argument(options.phases_file + ": cannot open the phases file");
    json doc;
    try {
      doc = json::parse(in);
    } catch (const json::exception& e) {
      throw std::invalid_argument(options.phases_file + ": not JSON: " + e.what());
    }
    if (!doc.contains("phases")) {
      throw std::invalid_argument(options.phases_file +
                                  ": no \"phases\" (expected a run result.json)");
    }
    try {
      if (!options.seed) seed = doc.at("seed").get<uint64_t>();
      if (doc.contains("execution") && doc["execution"].is_object()) {
        const json& ex = doc["execution"];
        if (!options.seed && ex.contains("seed")) seed = ex["seed"].get<uint64_t>();
        hydraulics = hydraulics || ex.value("hydraulics", false);
        dig_pile = dig_pile || ex.value("soil_start", std::string("filled")) == "dig_pile";
      }
      const json& sampled = doc.value("perturbation", json::object());
      if (sampled.is_object() && !sampled.empty()) {
        if (!doc.contains("perturbation_spec")) {
          throw std::invalid_argument(
              "the trial's scene was perturbed (\"perturbation\") but the file has no "
              "\"perturbation_spec\" to repeat it; rerun the trial with this version");
        }
        const PerturbationSample sample =
            perturb_scene(&scene,
                          perturbation_from_json(doc["perturbation_spec"],
                                                 options.phases_file + ": perturbation_spec"),
                          doc.at("seed").get<uint64_t>());
        for (const auto& [name, value] : sample) {
          if (!sampled.contains(name) || sampled[name].get<double>() != value) {
            throw std::invalid_argument("perturbation '" + name + "' repeats as " +
                                        std::to_string(value) + ", not as recorded (scene " +
                                        options.scene_file + " is not the trial's scene?)");
          }
        }
      }
    } catch (const json::exception& e) {
      throw std::invalid_argument(options.phases_file + ": " + e.what());
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(options.phases_file + ": " + e.what());
    }
    phases = execution_phases(scene, doc["phases"], options.phases_file);
    const double end = phases.empty() ? 0.0 : phases.back().t_end_s;
    if (std::abs(end - trajectory.duration()) > 1e-3) {
      throw std::invalid_argument(options.phases_file + ": the phases last " + std::to_string(end) +
                                  " s but the trajectory " + std::to_string(trajectory.duration()) +
                                  " s");
    }
    for (ExecutionPhase& p : phases) {
      p.t_start_s += trajectory.start_time();
      p.t_end_s += trajectory.start_time();
    }
  }
  const fs::path dir(options.out_dir);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    throw std::runtime_error("output folder " + dir.string() +
                             " cannot be created: " + (ec ? ec.message() : "not a directory"));
  }
  SimSettings settings;
  settings.hydraulics.enabled = hydraulics;
  settings.soil.start = dig_pile ? SoilStart::kDigPile : SoilStart::kFilled;
  settings.record_hz = options.record_hz;
  spdlog::info("execute: {} on scene {} ({} s, {} phases), seed {}{}", options.trajectory_file,
               scene.name, trajectory.duration(), phases.size(), seed,
               std::string(hydraulics ? ", hydraulics" : "") + (dig_pile ? ", dig pile" : ""));
  const ExecutionResult result = execute(robot, scene, trajectory, phases, settings, seed);
  json doc = execution_json(result.report, settings, seed);
  doc["scene"] = scene.source_path;
  doc["trajectory"] = options.trajectory_file;
  doc["wall_time_s"] = result.wall_time_s;  // not part of the report: differs between runs
  write_execution_files(dir, result);
  write_atomically(dir / "execution.json", doc.dump(2) + "\n");
  out << execution_summary_line(result.report) << "\nsimulated " << result.report.simulated_time_s
      << " s in " << result.wall_time_s << " s wall ("
      << result.report.simulated_time_s / std::max(result.wall_time_s, 1e-9)
      << "x real time)\nresult: " << (dir / "execution.json").string() << "\n";
  return 0;
}

}  // namespace backhoe
