#pragma once
/// @file
/// Failure export: what went wrong in a trial, as meshes a user opens in a viewer.
///
/// A trial folder (written by `backhoe-bench run`) holds result.json and, when a path was
/// planned, trajectory.csv; the execution harness adds executed.csv, particles.csv and an
/// "execution" object in result.json, and perception a map.bt. export_failure() reads what is
/// there and writes <trial>/failure/: failure.glb (every layer a node), one PLY per layer, the
/// map.bt and the trajectories beside them, manifest.json (each file, what it shows, why the trial
/// failed) and viewer.html (three.js, offline). Layers whose input is absent are skipped and the
/// manifest says why. All geometry is in the world frame W (z up) [m].
#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "core/export/colored_mesh.h"
#include "core/scene/scene.h"
#include "core/scene/voxelize.h"

namespace backhoe {

/// The perceived map's occupied voxels split against the ground truth on the same grid.
struct VoxelLayers {
  std::vector<VoxelKey> true_positive;   ///< occupied in the map and in the truth
  std::vector<VoxelKey> false_positive;  ///< occupied in the map, not there (seen but not there)
  std::vector<VoxelKey> false_negative;  ///< in the truth, not occupied in the map (not seen)
};

/// Splits `perceived` (occupied map voxels) against `truth`; both in any order, duplicates
/// ignored. true_positive and false_positive partition the perceived set; each list is sorted
/// (x, then y, then z).
VoxelLayers classify_voxels(std::vector<VoxelKey> perceived, std::vector<VoxelKey> truth);

/// Why a trial counts as failed or flagged.
struct TrialVerdict {
  bool failed = false;
  /// Every mode that applies, in this order: "no plan", "timeout", "collision", "tilt",
  /// "spill", and "execution: <failure_mode>" for a harness failure mode not covered by the
  /// others (e.g. tracking). Other violated constraints (clearance, joint limits, no-go zones)
  /// are findings but do not make a trial failed.
  std::vector<std::string> modes;
  /// One line per finding, naming the phase, the time and the value ("carry: bucket angle
  /// 12.3 deg outside its band at t = 4.20 s").
  std::vector<std::string> findings;
  /// The caption: the modes ("no failure" when none) and the first three findings.
  std::string reason;
};

/// Reads <trial_dir>/result.json and decides whether the trial failed: a phase without an exact
/// solution (timeout when its status says so), a planned path that collides with the true scene,
/// a violated bucket-angle band (tilt), and, when the execution harness
/// reported, an executed failure mode or a spill fraction above `spill_threshold`.
/// Throws std::runtime_error naming the file for a missing or malformed result.json.
TrialVerdict classify_trial(const std::string& trial_dir, double spill_threshold = 0.05);

struct FailureExportOptions {
  /// Folder to write; empty: <trial_dir>/failure. Replaced as a whole (written to a temporary
  /// sibling folder, then renamed).
  std::string out_dir;
  /// true: do nothing for a trial that did not fail (what `run` does); false: export anyway.
  bool only_if_failed = false;
  double spill_threshold = 0.05;  ///< spill fraction above which a trial is flagged
  /// When the trial has no map.bt, the map is perceived at export time as `backhoe-bench perceive
  /// --seed <trial seed> --resolution <this>` does for one frame at the initial pose.
  double map_resolution_m = 0.1;
  double sample_dt_s = 0.02;  ///< sampling of the trajectories for tip paths and contacts [s]
  double tube_radius_m = 0.05;
  /// Folder of the viewer package (bench/viewer); empty: $BACKHOE_VIEWER_DIR, else the source
  /// tree's bench/viewer. Its dist/viewer.js is built with `npm ci` and `npm run build` if
  /// missing; when that fails the meshes are still written and the manifest says why.
  std::string viewer_dir;
  bool write_viewer = true;
};

/// One written file.
struct ExportedFile {
  std::string file;   ///< name inside the output folder
  std::string layer;  ///< the layer it holds (empty for non-mesh files and failure.glb)
  std::string shows;  ///< what it shows, for the manifest
  size_t vertices = 0, triangles = 0;
};

struct FailureExportResult {
  bool exported = false;  ///< false when only_if_failed and the trial did not fail
  TrialVerdict verdict;
  std::string out_dir;
  std::vector<ExportedFile> files;
  /// Layers not written and why ("particles: no particles.csv in the trial").
  std::vector<std::string> skipped;
  std::vector<std::string> warnings;
  VoxelLayers voxels;
  double map_resolution_m = 0.0;
  /// The layers as written to failure.glb (for tests and callers that want the geometry).
  std::vector<ColoredMesh> layers;
};

/// Exports the trial in `trial_dir` (see the file comment). Throws std::runtime_error or
/// std::invalid_argument naming the file for unreadable input (result.json, the scene, a
/// trajectory, particles.csv, map.bt); nothing is left in the output folder in that case.
FailureExportResult export_failure(const std::string& trial_dir,
                                   const FailureExportOptions& options = {});
/// Same, with the scene the trial ran on (perturbation applied), as `run` has it in memory;
/// nullptr: <trial>/scene.yaml, else <trial>/failure/scene.yaml, else result.json's scene file.
/// The scene is saved as failure/scene.yaml either way, so the folder is a ready repro.
FailureExportResult export_failure(const std::string& trial_dir,
                                   const FailureExportOptions& options, const Scene* trial_scene);

/// A bound on automatic exports shared by trials that run as separate processes: takes one of
/// `max_exports` slot files in `slots_dir` (created if missing) with O_EXCL, so exactly
/// `max_exports` callers get true. Throws std::runtime_error naming the folder if it cannot be
/// created.
bool acquire_export_slot(const std::string& slots_dir, int max_exports);

/// A bound on automatic exports per experiment, shared by the trials of one experiment (safe to
/// use from several threads): acquire() is true for the first `max_exports` calls.
class FailureExportBudget {
 public:
  explicit FailureExportBudget(int max_exports) : max_(max_exports) {}
  bool acquire() { return used_.fetch_add(1) < max_; }
  int max_exports() const { return max_; }

 private:
  int max_;
  std::atomic<int> used_{0};
};

}  // namespace backhoe
