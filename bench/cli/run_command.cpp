// `backhoe-bench run --scene F --planner P --seed N --out DIR`: one trial
// (bench/trial/run_trial.h).
#include <nlohmann/json.hpp>

#include <iostream>
#include <string>
#include <vector>

#include "bench/cli/command.h"
#include "bench/trial/perturbation_json.h"
#include "bench/trial/run_trial.h"

namespace backhoe::cli {
namespace {

class RunCommand final : public Command {
 public:
  CLI::App* add(CLI::App& app) override {
    RunOptions& o = options_;
    auto* run = app.add_subcommand("run", "Plan every phase of a scene task and write the result");
    run->add_option("--scene", o.scene_file, "Scene YAML file")->required();
    run->add_option("--planner", o.planner, "Planner name (see `planners`)")->required();
    run->add_option("--seed", o.seed, "Trial seed (every random source derives from it)")
        ->required();
    run->add_option("--out", o.out_dir, "Output folder (created if missing)")->required();
    run->add_option("--task", o.task, "Task name (default: the scene's first task)");
    run->add_option("--time-limit", o.time_limit_s, "Planning time limit per phase [s]")
        ->check(CLI::NonNegativeNumber);
    run->add_option("--cpu-time-limit", o.cpu_time_limit_s,
                    "Planning budget per phase in CPU time of the planning thread [s] (0: none; "
                    "load-independent, unlike --time-limit)")
        ->check(CLI::NonNegativeNumber);
    run->add_option("--check-limit", o.check_limit,
                    "Planning budget per phase in collision checks (0: none; the same seed "
                    "stops at the same check on any machine)");
    run->add_option("--param", params_, "Planner parameter NAME=VALUE (repeatable)");
    run->add_option("--backend", backend_text_,
                    "Collision backend to plan on: exact, fast, fast-exact (fast, confirmed by "
                    "exact) or octree (map backends use a map "
                    "voxelised from the scene); paths are always checked on the exact scene");
    run->add_option("--map-resolution", o.map_resolution_m, "Voxel size of the map backends [m]");
    run->add_flag_callback(
        "--no-execute", [&o = o] { o.execute = false; },
        "Do not execute the joined trajectory in the Bullet harness");
    run->add_flag("--hydraulics", o.hydraulics, "Execute with the hydraulic actuator model");
    run->add_flag("--dig-pile", o.dig_pile,
                  "Dig run: the dig sites' terrain is cuttable soil and the bucket starts empty; "
                  "scores the fill factor and the cut, scooped, spilled and delivered volumes");
    run->add_option("--map-source", map_source_text_,
                    "Map of the map backends: oracle (voxelised scene) or perceived (the sensor "
                    "rig and perception pipeline at the initial pose)");
    run->add_option(
        "--scan-sweep", o.scan_sweep_deg,
        "Perceived maps: swing sweep about the start pose before the task [deg] "
        "(0: one frame at the start pose; the sweep's duration counts in the cycle time)");
    run->add_option("--scan-frames", o.scan_frames, "Frames of the scan sweep fused into the map");
    run->add_option("--in-loop-hz", o.in_loop_hz,
                    "Perceived maps: perception in the loop, frames per second of execution fused "
                    "into the map from the simulated arm's joint states; each phase is planned "
                    "when it starts on the map as it stands (0: off, plan every phase first)");
    run->add_flag("--monitor", o.monitor,
                  "With --in-loop-hz: check the executing phase's remaining path on the map at "
                  "every frame; where it has become invalid, stop and replan the phase");
    run->add_option("--goals", goals_text_,
                    "Where the phase goals come from: scene (the scene file's truck, pile and "
                    "trench poses) or perceived (found by segmenting the perceived map; needs "
                    "--map-source perceived; the scene's poses then only score, and result.json "
                    "records each perceived anchor's error)");
    run->add_option("--unknown", unknown_text_,
                    "Perceived maps: the cells no sensor saw are free (default, as before), "
                    "occupied (in the arm's reach, but the arm's own volume over the scan), or "
                    "near-arm (occupied only in the task's swing sector); needs --map-source "
                    "perceived; result.json records perception.unknown");
    run->add_option("--perturbation", perturbation_text_,
                    "Scene variation as JSON, e.g. "
                    "'{\"truck\":{\"distribution\":\"gaussian\",\"xy_m\":0.2,\"yaw_deg\":3}}'");
    run->add_flag_callback(
        "--no-export-failures", [&o = o] { o.export_failures = false; },
        "Do not export a failed trial's meshes and viewer into OUT/failure/");
    run->add_option("--failure-export-slots", o.failure_export_slots,
                    "Folder of export slots shared by an experiment's trials (bounds the exports)");
    run->add_option("--world-cache", o.world_cache_dir,
                    "Folder of collision-world parts shared by a run's trials (the oracle voxel "
                    "map per distinct scene); results are the same without it");
    run->add_option("--max-failure-exports", o.max_failure_exports, "Exports per slots folder")
        ->check(CLI::NonNegativeNumber);
    run->add_flag("--force", o.force,
                  "Build a map finer than the cap (kMaxMapCells cells over the scene's bounds)");
    return run;
  }

  // The JSON and NAME=VALUE options, then the trial.
  int run() override {
    if (!perturbation_text_.empty()) {
      nlohmann::json j;
      try {
        j = nlohmann::json::parse(perturbation_text_);
      } catch (const nlohmann::json::exception& e) {
        std::cerr << "error: --perturbation '" << perturbation_text_ << "': " << e.what() << "\n";
        return 2;
      }
      options_.perturbation = perturbation_from_json(j, "--perturbation");
    }
    for (const std::string& p : params_) {
      const auto eq = p.find('=');
      if (eq == std::string::npos || eq == 0) {
        std::cerr << "error: --param '" << p << "': expected NAME=VALUE\n";
        return 2;
      }
      options_.params.emplace_back(p.substr(0, eq), p.substr(eq + 1));
    }
    options_.backend = parse_backend_flag(backend_text_);
    options_.map_source = parse_map_source_flag(map_source_text_, options_.backend);
    options_.goals = parse_goals_flag(goals_text_);
    options_.unknown = parse_unknown_flag(unknown_text_);
    const TrialSummary summary = run_trial(options_);
    std::cout << summary.text;
    return 0;
  }

 private:
  RunOptions options_;
  std::vector<std::string> params_;
  std::string perturbation_text_;
  std::string backend_text_ = "exact";
  std::string map_source_text_ = "oracle";
  std::string goals_text_ = "scene";
  std::string unknown_text_ = "free";
};

}  // namespace

std::unique_ptr<Command> make_run_command() { return std::make_unique<RunCommand>(); }

}  // namespace backhoe::cli
