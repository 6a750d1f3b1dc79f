#include "bench/cli/execute_command.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "bench/cli/command.h"
#include "bench/trial/perturbation_json.h"
#include "bench/trial/trial_execution.h"
#include "core/control/trajectory.h"
#include "core/io/atomic_write.h"
#include "core/io/text.h"
#include "core/scene/obstacle_motion.h"
#include "core/scene/perturbation.h"

namespace fs = std::filesystem;

namespace backhoe {
namespace {

using json = nlohmann::json;

// Joint or task space from the CSV header (the names trajectory.csv files carry).
Trajectory::Space space_of(const std::string& path) {
  std::ifstream in(path);
  std::string header;
  if (!in || !getline_text(in, header)) return Trajectory::Space::kJoint;
  const std::vector<std::string> task = task_column_names();
  std::string prefix = "t";
  for (const std::string& n : task) prefix += "," + n;
  return header.rfind(prefix, 0) == 0 ? Trajectory::Space::kTask : Trajectory::Space::kJoint;
}

// A `run` result.json given as --phases, decoded; every problem is named with the file.
TrialResult read_phases_file(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw std::invalid_argument(file + ": cannot open the phases file");
  json doc;
  try {
    doc = json::parse(in);
  } catch (const json::exception& e) {
    throw std::invalid_argument(file + ": not JSON: " + e.what());
  }
  // The codec names the file and what is missing ("no \"phases\" array: not a backhoe-bench
  // run result").
  return trial_result_from_json(doc, file);
}

// Perturbs `scene` as the trial did (its spec and seed) and checks the offsets repeat.
void repeat_perturbation(const TrialResult& trial, const std::string& scene_file, Scene* scene) {
  if (trial.perturbation.empty()) return;
  if (trial.perturbation_spec.is_null() || trial.perturbation_spec.empty()) {
    throw std::invalid_argument(
        "the trial's scene was perturbed (\"perturbation\") but the file has no "
        "\"perturbation_spec\" to repeat it; rerun the trial with this version");
  }
  const PerturbationSample sample = perturb_scene(
      scene, perturbation_from_json(trial.perturbation_spec, "perturbation_spec"), trial.seed);
  for (const auto& [name, value] : sample) {
    const std::string& key = name;  // C++17 lambdas cannot capture a structured binding
    const auto it = std::find_if(trial.perturbation.begin(), trial.perturbation.end(),
                                 [&](const auto& p) { return p.first == key; });
    if (it == trial.perturbation.end() || it->second != value) {
      throw std::invalid_argument("perturbation '" + name + "' repeats as " +
                                  std::to_string(value) + ", not as recorded (scene " + scene_file +
                                  " is not the trial's scene?)");
    }
  }
}

}  // namespace

int run_execute(const ExecuteOptions& options, std::ostream& out) {
  // Everything that can be wrong is found before anything is written.
  Scene scene = load_scene(options.scene_file);
  const Backhoe robot = Backhoe::from_urdf_file(scene.robot.urdf_path);
  // The cost before the work: a trajectory file too large to hold, or one that would simulate
  // for too long, is refused with its estimate unless --force.
  std::error_code size_ec;
  const auto bytes = fs::file_size(options.trajectory_file, size_ec);
  if (!size_ec && bytes > kMaxTrajectoryBytes && !options.force) {
    throw std::invalid_argument(
        options.trajectory_file + ": a trajectory file of " + std::to_string(bytes) +
        " bytes (about " + std::to_string(bytes / 60) + " rows, held in memory several times " +
        "over), above the cap of " + std::to_string(kMaxTrajectoryBytes) +
        " bytes; give --force to execute it anyway");
  }
  const Trajectory raw =
      Trajectory::read_csv(options.trajectory_file, space_of(options.trajectory_file));
  const Trajectory trajectory = validate_trajectory(robot, raw, options.trajectory_file);
  if (trajectory.duration() > kMaxExecuteSeconds && !options.force) {
    throw std::invalid_argument(
        options.trajectory_file + ": the trajectory lasts " +
        std::to_string(trajectory.duration()) + " s, about " +
        std::to_string(static_cast<long long>(trajectory.duration() * 120.0)) +
        " Bullet steps at 120 Hz, above the cap of " + std::to_string(kMaxExecuteSeconds) +
        " s; give --force to execute it anyway");
  }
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
    const TrialResult trial = read_phases_file(options.phases_file);
    if (!options.seed) seed = trial.seed;
    if (trial.execution) {
      if (!options.seed) seed = trial.execution->seed;
      hydraulics = hydraulics || trial.execution->hydraulics;
      dig_pile =
          dig_pile || (trial.execution->soil_start != "none" &&
                       soil_start_from_string(trial.execution->soil_start) == SoilStart::kSoil);
    }
    try {
      repeat_perturbation(trial, options.scene_file, &scene);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(options.phases_file + ": " + e.what());
    }
    phases = execution_phases(scene, trial.task, trial.phases, options.phases_file);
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
  draw_obstacle_motions(&scene, seed);  // a moving obstacle starts when the trial's did
  SimSettings settings;
  settings.hydraulics.enabled = hydraulics;
  settings.soil.start = dig_pile ? SoilStart::kSoil : SoilStart::kFilled;
  settings.record_hz = options.record_hz;
  spdlog::info("execute: {} on scene {} ({} s, {} phases), seed {}{}", options.trajectory_file,
               scene.name, trajectory.duration(), phases.size(), seed,
               std::string(hydraulics ? ", hydraulics" : "") + (dig_pile ? ", dig in soil" : ""));
  const ExecutionResult result = execute(robot, scene, trajectory, phases, settings, seed);
  const TrialExecution execution = trial_execution(result, settings, seed);
  json doc = to_json(execution);
  doc["scene"] = scene.source_path;
  doc["trajectory"] = options.trajectory_file;
  write_execution_files(dir, result);
  write_atomically(dir / "execution.json", doc.dump(2) + "\n");
  out << execution_summary_line(execution) << "\nsimulated " << result.report.simulated_time_s
      << " s in " << result.wall_time_s << " s wall ("
      << result.report.simulated_time_s / std::max(result.wall_time_s, 1e-9)
      << "x real time)\nresult: " << (dir / "execution.json").string() << "\n";
  return 0;
}

namespace cli {
namespace {

class ExecuteCommand final : public Command {
 public:
  CLI::App* add(CLI::App& app) override {
    ExecuteOptions& o = options_;
    auto* cmd = app.add_subcommand(
        "execute",
        "Execute a trajectory in the Bullet harness; write execution.json, executed.csv "
        "and particles.csv");
    cmd->add_option("--scene", o.scene_file, "Scene YAML file")->required();
    cmd->add_option("--trajectory", o.trajectory_file,
                    "Trajectory CSV (trajectory.csv of `run`, joint or task space)")
        ->required();
    cmd->add_option("--phases", o.phases_file,
                    "result.json of `run`: phase kinds, loaded flags, bands and time spans");
    cmd->add_option("--out", o.out_dir, "Output folder (created if missing)")->required();
    cmd->add_flag("--hydraulics", o.hydraulics,
                  "Hydraulic actuator model (flow-limited rates, first-order lag)");
    cmd->add_flag("--dig-pile", o.dig_pile,
                  "Dig run: cuttable soil at the dig sites, the bucket empty; measures the "
                  "fill factor and volumes (needs a dig phase, from --phases)");
    cmd->add_option("--seed", o.seed,
                    "Seed of the soil particles (default: the --phases result's seed, else 1)");
    cmd->add_option("--record-hz", o.record_hz,
                    "Particle frames per second in particles.csv (0: first and last)");
    cmd->add_flag("--force", o.force,
                  "Execute a trajectory above the caps (file size, simulated duration)");
    return cmd;
  }
  int run() override { return run_execute(options_, std::cout); }

 private:
  ExecuteOptions options_;
};

}  // namespace

std::unique_ptr<Command> make_execute_command() { return std::make_unique<ExecuteCommand>(); }

}  // namespace cli
}  // namespace backhoe
