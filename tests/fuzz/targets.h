#pragma once
/// @file
/// The fuzz targets: every file format a user hands backhoe-bench, fed from raw bytes through
/// the same loader the CLI uses. One function per format, shared by the libFuzzer harnesses
/// (tests/fuzz/harness.cpp, clang build with BACKHOE_FUZZ=ON) and the regression replay test of
/// the default suite (tests/fuzz/regression_test.cpp), so a crash input found by the fuzzer is
/// replayed through exactly the code that crashed.
///
/// The contract each target checks (beyond "no crash, no sanitizer report, no hang"):
/// - bad input is rejected only with the loader's documented exception type (SceneError,
///   RobotModelError, TrajectoryError, DemonstrationError, SkillError, std::runtime_error for
///   .bt, std::invalid_argument for experiments); any other exception escapes the target, which
///   libFuzzer reports as a crash;
/// - the rejection message names the file it came from;
/// - accepted input survives the format's own round trip (write, read back, same content).
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace backhoe::fuzz {

/// What one input did.
struct Outcome {
  bool accepted = false;  ///< the loader returned a value
  std::string error;      ///< the loader's message when it rejected the input
  /// Non-empty when the loader broke its contract (message without the file name, a round trip
  /// that fails or changes the content); the harness aborts on it, the replay test fails.
  std::string contract_violation;
};

using TargetFn = Outcome (*)(const uint8_t* data, size_t size);

struct Target {
  const char* name;  ///< also the folder under tests/data/fuzz-regressions/
  TargetFn run;
  size_t max_len;  ///< libFuzzer -max_len for this format [bytes]
};

Outcome scene_yaml(const uint8_t* data, size_t size);       ///< parse_scene (core/scene)
Outcome urdf(const uint8_t* data, size_t size);             ///< Backhoe::from_urdf_string
Outcome demo_csv(const uint8_t* data, size_t size);         ///< read_joint_log (planners/dmp)
Outcome trajectory_csv(const uint8_t* data, size_t size);   ///< Trajectory::read_csv
Outcome trajectory_json(const uint8_t* data, size_t size);  ///< Trajectory::from_json
Outcome skill_json(const uint8_t* data, size_t size);       ///< DmpSkill::from_json
Outcome octomap_bt(const uint8_t* data, size_t size);       ///< PerceptionMap::read_bt
Outcome experiment_yaml(const uint8_t* data, size_t size);  ///< load_experiment (bench)

/// Every target, in a fixed order.
const std::vector<Target>& all_targets();
/// The target called `name`; throws std::invalid_argument listing the names otherwise.
const Target& find_target(const std::string& name);

/// Seed inputs of a target made by our own writers from shipped data (a skill learned from a
/// shipped demonstration, a trajectory written by Trajectory::write_csv / to_json, a .bt map
/// written by PerceptionMap): files whose format has no checked-in example. Each is a valid input
/// the target must accept. Empty for targets whose seeds are shipped files.
std::vector<std::string> generated_seeds(const std::string& name);

}  // namespace backhoe::fuzz
