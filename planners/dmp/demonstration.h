#pragma once
/// @file
/// Demonstrations for the DMP skills: the joint-log CSV format (time and four joint angles, what a
/// real machine's logger records), its conversion to task coordinates with forward kinematics,
/// and the generator of operator-like demonstrations from a scene's operator via points (one
/// blended path through them, timed near the joint limits, with seeded human-like variability).
/// Format: scenes/demos/README.md.
#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/collision/collision_world.h"
#include "core/control/trajectory.h"
#include "core/robot/backhoe.h"
#include "core/robot/task_coordinates.h"
#include "core/scene/scene.h"

namespace backhoe {

/// Thrown for a demonstration file that cannot be used; names the file, line and row.
class DemonstrationError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Fewest samples a demonstration may have.
inline constexpr int kMinDemonstrationSamples = 5;

struct Demonstration {
  std::string file;   ///< where it was read from (or will be written to)
  std::string skill;  ///< phase kind it demonstrates: dig, carry, dump, return
  std::string task;   ///< scene task it was recorded in ("" when unknown)
  /// "# key: value" header lines (skill, task, phase, seed, generator, ...).
  std::map<std::string, std::string> meta;
  Trajectory joints;  ///< joint space [rad], time [s]
};

/// Reads a joint log: optional "# key: value" comment lines, an optional header row
/// (t,swing,boom,stick,bucket), then rows "t,q_swing,q_boom,q_stick,q_bucket" [s, rad].
/// The skill comes from "# skill:" or, failing that, the file name's "<task>_<skill>_<n>.csv".
/// Throws DemonstrationError naming the file and the line (row) for a wrong number of columns,
/// a value that is not a finite number, non-increasing time or fewer than
/// kMinDemonstrationSamples samples.
Demonstration read_joint_log(const std::string& path);
/// Writes read_joint_log's format (meta as comment lines), full precision.
void write_joint_log(const std::string& path, const Demonstration& demo);
/// Every *.csv file of `dir`, sorted by name. Throws DemonstrationError for an unreadable folder.
std::vector<Demonstration> load_demonstrations(const std::string& dir);

/// Task coordinates of the DMP: to_task_coordinates / from_task_coordinates
/// (core/robot/task_coordinates.h), "cartesian" or "cylindrical".
/// Names and units of the coordinates of `space`.
std::vector<std::string> task_coordinate_names(const std::string& space);
std::vector<std::string> task_coordinate_units(const std::string& space);
/// Forward kinematics of every sample; angles (theta, psi) unwrapped to be continuous.
/// Velocities and accelerations by finite differences (Trajectory::from_positions).
Trajectory joints_to_task(const Backhoe& robot, const std::string& space, const Trajectory& joints);

/// Zero-phase Gaussian low-pass of the positions (standard deviation sigma_s [s]), for logs with
/// sensor noise or an operator's tremor: every sample becomes the Gaussian-weighted mean of the
/// samples within 3 sigma, the log extended beyond its ends by point reflection (so the start
/// and end positions stay exact, but a log at rest at its ends no longer is: the smoothed
/// velocity there is not zero); velocities and accelerations by finite differences again.
/// sigma_s <= 0 returns the input.
Trajectory low_pass(const Trajectory& trajectory, double sigma_s);

struct DemoGeneratorOptions {
  int count = 3;              ///< demonstrations per phase
  uint64_t seed = 1;          ///< every random draw derives from it (derive_seed)
  double sample_dt_s = 0.01;  ///< logging period
  /// Fraction of the joint velocity and acceleration limits the operator's fastest stroke uses
  /// (a skilled operator drives near the limits).
  double operator_speed = 0.85;
  double timing_variability = 0.1;  ///< std of the relative slow-down of a try (|N|, >= 1)
  double via_jitter_m = 0.03;       ///< std of the via-point position change
  double via_jitter_rad = 0.02;     ///< std of the via-point bucket-angle change
  double tremor_m = 0.004;          ///< tremor amplitude (position)
  double tremor_rad = 0.004;        ///< tremor amplitude (bucket angle)
  bool dump_shake = true;           ///< dumps end with a shake to empty the bucket
  /// Phases flow into each other as an operator's do: one stroke through the via points and
  /// goals of consecutive phases, passing each goal moving, with a stop only for a dump's shake
  /// and at the end of the task (false: every phase from rest to rest).
  bool flow_phases = true;
};

/// Demonstrations of every phase of `task_name` of the scene (first task when empty), `count`
/// per phase. Demonstration k runs the whole task from the scene's initial joints, each phase
/// starting where its previous one ended. File names: "<task>_<phase>_<k>.csv" (k from 1), or
/// "<scene>_<task>_<phase>_<k>.csv" when the scene's name is not the task's.
/// Throws DemonstrationError when a via point or a sample cannot be reached, or, with `world`
/// (the scene's collision world), when a sample collides (an operator does not demonstrate a
/// collision: the scene's via points must route around what is there).
std::vector<Demonstration> generate_demonstrations(const Scene& scene, const Backhoe& robot,
                                                   const std::string& task_name,
                                                   const DemoGeneratorOptions& options,
                                                   const CollisionWorld* world = nullptr);

}  // namespace backhoe
