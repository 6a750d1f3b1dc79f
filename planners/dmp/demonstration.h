#pragma once
/// @file
/// Demonstrations for the DMP skills: the joint-log CSV format (time and four joint angles, what a
/// real machine's logger records), its conversion to task coordinates with forward kinematics,
/// and the generator of operator-like demonstrations from a scene's operator via points
/// (minimum-jerk segments with seeded human-like variability). Format: scenes/demos/README.md.
#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/control/trajectory.h"
#include "core/robot/backhoe.h"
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

/// Task coordinates of the DMP: "cartesian" (x, y, z, psi) or "cylindrical" about the swing axis
/// (r, theta, z, psi), in the robot base frame [m, rad].
Eigen::Vector4d to_task_coordinates(const Backhoe& robot, const std::string& space,
                                    const TaskPose& pose);
TaskPose from_task_coordinates(const Backhoe& robot, const std::string& space,
                               const Eigen::Vector4d& y);
/// Names and units of the coordinates of `space`.
std::vector<std::string> task_coordinate_names(const std::string& space);
std::vector<std::string> task_coordinate_units(const std::string& space);
/// Forward kinematics of every sample; angles (theta, psi) unwrapped to be continuous.
/// Velocities and accelerations by finite differences (Trajectory::from_positions).
Trajectory joints_to_task(const Backhoe& robot, const std::string& space, const Trajectory& joints);

struct DemoGeneratorOptions {
  int count = 3;                    ///< demonstrations per phase
  uint64_t seed = 1;                ///< every random draw derives from it (derive_seed)
  double sample_dt_s = 0.01;        ///< logging period
  double operator_speed = 0.5;      ///< fraction of the joint rate limits the operator uses
  double timing_variability = 0.1;  ///< std of the relative segment-duration change
  double via_jitter_m = 0.03;       ///< std of the via-point position change
  double via_jitter_rad = 0.02;     ///< std of the via-point bucket-angle change
  double tremor_m = 0.004;          ///< tremor amplitude (position)
  double tremor_rad = 0.004;        ///< tremor amplitude (bucket angle)
  bool dump_shake = true;           ///< dumps end with a shake to empty the bucket
};

/// Demonstrations of every phase of `task_name` of the scene (first task when empty), `count`
/// per phase. Demonstration k runs the whole task from the scene's initial joints, each phase
/// starting where its previous one ended. File names: "<task>_<phase>_<k>.csv" (k from 1).
/// Throws DemonstrationError when a via point or a sample cannot be reached.
std::vector<Demonstration> generate_demonstrations(const Scene& scene, const Backhoe& robot,
                                                   const std::string& task_name,
                                                   const DemoGeneratorOptions& options);

}  // namespace backhoe
