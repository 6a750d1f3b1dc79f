#pragma once
/// @file
/// Simulated sensors of the rig (scanning lasers and a stereo pair, ray cast against the
/// ground-truth scene meshes plus the robot's own posed link shapes) and the first, per-sensor
/// stage of perception: the laser shadow filter and stereo block matching, each giving a cloud of
/// world-frame points with its sensor origin.
///
/// Frames: W world, B robot base, U the upper structure (swing link), S a sensor. A laser's S has
/// x forward, z up; the stereo S is the left camera in the OpenCV convention (x right, y down,
/// z forward), the right camera at +baseline along x.
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/perception/ray_caster.h"
#include "core/robot/backhoe.h"
#include "core/scene/scene.h"

namespace backhoe {

/// The robot's collision shapes at joint state q as closed meshes in W, category "robot".
std::vector<TriangleMesh> robot_meshes(const Backhoe& robot, const Eigen::Isometry3d& X_WB,
                                       const Eigen::Vector4d& q);
/// X_WS = X_WB * X_BU(q) * X_US: the pose of a sensor mounted on the upper structure.
Eigen::Isometry3d sensor_pose(const Backhoe& robot, const Eigen::Isometry3d& X_WB,
                              const Eigen::Vector4d& q, const Eigen::Isometry3d& X_US);

/// Points of one sensor in W, all seen from `origin_W` (the ray-casting origin for the map).
struct SensorCloud {
  std::string sensor;
  Eigen::Vector3d origin_W = Eigen::Vector3d::Zero();
  double max_range_m = -1.0;  ///< the sensor's range, for the map's ray casting (-1: unlimited)
  /// The range's standard deviation at range r, range_sigma_m + r^2 * range_sigma_per_m2
  /// (laser: its range noise; stereo: r^2 sigma_d / (f b)): the self filter's shadow test
  /// looks that much past a point (it may be the arm's surface, measured nearer).
  double range_sigma_m = 0.0;
  double range_sigma_per_m2 = 0.0;
  std::vector<Eigen::Vector3f> points_W;
  /// Points the self filter found on the robot: their rays still clear free space up to them
  /// (the sensor saw through that space to the arm), but they mark nothing occupied.
  std::vector<Eigen::Vector3f> free_ends_W;
};
/// The clouds of every sensor of one frame, fused in W (each keeps its own origin).
using FusedCloud = std::vector<SensorCloud>;
size_t total_points(const FusedCloud& cloud);

// ---------------------------------------------------------------------------------------------
// Laser

/// One scan of a scanning laser: `beams` rows (vertical angles, ascending) by `steps` columns
/// (horizontal angles, ascending), ranges [m] row-major (ranges[beam * steps + step]); NaN is
/// "no return" (nothing within max range) or a return removed by a filter.
struct LaserScan {
  LaserSpec spec;
  Eigen::Isometry3d X_WS = Eigen::Isometry3d::Identity();
  std::vector<float> ranges;
  float& at(int beam, int step) { return ranges[static_cast<size_t>(beam) * spec.steps + step]; }
  float at(int beam, int step) const {
    return ranges[static_cast<size_t>(beam) * spec.steps + step];
  }
  double horizontal_increment_rad() const;
  double vertical_increment_rad() const;
  /// Unit beam direction in S (x forward, y left, z up).
  Eigen::Vector3d direction_S(int beam, int step) const;
};

struct LaserSimSettings {
  /// Simulate mixed ("veiling") returns: each beam's footprint spans to the next horizontal step;
  /// when the two directions hit surfaces more than `mixed_gap_m` apart, the return lies between
  /// them (a real time-of-flight sensor averages the two echoes), a point on no surface.
  bool mixed_pixels = true;
  double mixed_gap_m = 0.3;
};

/// Casts every beam of `spec` from X_WS. Range noise ~ N(0, spec.range_noise_std_m) from
/// derive_seed(seed, "laser/<name>"). Throws std::invalid_argument for a spec with no beams or
/// steps, a negative or non-finite range, min_range >= max_range, or a negative noise, naming the
/// sensor and the value.
LaserScan simulate_laser(const RayCaster& caster, const LaserSpec& spec,
                         const Eigen::Isometry3d& X_WS, uint64_t seed,
                         const LaserSimSettings& settings = {});

/// ROS laser_filters ScanShadowsFilter, applied to every beam row (the scan direction):
/// a point i is a shadow start when, for a neighbour j within `window` steps, the angle between
/// the ray to i and the line from i to j is below min_angle or above max_angle; then every point
/// within `neighbors` of i that is farther than i is removed (and i itself when
/// remove_shadow_start_point).
struct ShadowFilterSettings {
  double min_angle_rad = 10.0 * 3.14159265358979323846 / 180.0;
  double max_angle_rad = 170.0 * 3.14159265358979323846 / 180.0;
  int window = 1;
  int neighbors = 1;
  bool remove_shadow_start_point = false;
};
/// Sets the removed ranges to NaN; returns how many were removed. Throws std::invalid_argument
/// for angles outside (0, pi) with min < max, or a negative window / neighbours.
size_t shadow_filter(LaserScan& scan, const ShadowFilterSettings& settings = {});
/// The finite ranges of the scan as world points, origin = the sensor origin.
SensorCloud laser_to_cloud(const LaserScan& scan);

// ---------------------------------------------------------------------------------------------
// Stereo

/// An 8-bit grey image, row-major.
struct GreyImage {
  int width = 0, height = 0;
  std::vector<uint8_t> pixels;
  uint8_t at(int u, int v) const { return pixels[static_cast<size_t>(v) * width + u]; }
};

/// A rectified stereo pair with the left camera pose.
struct StereoPair {
  StereoSpec spec;
  Eigen::Isometry3d X_WS = Eigen::Isometry3d::Identity();  ///< left camera
  GreyImage left, right;
};

/// Checks a stereo spec: positive size, focal length and baseline, num_disparities a positive
/// multiple of 16, odd block size in [5, 255], positive max range. Throws std::invalid_argument
/// naming the sensor, the key and the value.
void validate_stereo_spec(const StereoSpec& spec);

/// Renders both images by ray casting: pinhole with principal point at the image centre, pixel
/// (u, v) looking along ((u - cx) / f, (v - cy) / f, 1). Surfaces carry a procedural texture fixed
/// in the world (so both cameras see the same pattern) with Lambertian shading; the sky is a flat
/// grey. Noise ~ N(0, image_noise_std) per pixel from derive_seed(seed,
/// "stereo/<name>/left|right").
StereoPair render_stereo(const RayCaster& caster, const StereoSpec& spec,
                         const Eigen::Isometry3d& X_WS, uint64_t seed);

/// Disparity [px] per left pixel; negative where block matching found no match.
struct DisparityImage {
  int width = 0, height = 0;
  std::vector<float> disparity_px;
};
/// The disparities block matching searches: [min_px, min_px + count).
struct DisparitySearch {
  int min_px = 0;
  int count = 0;  ///< a multiple of 16 (OpenCV's StereoBM)
};
/// Which disparities match_stereo searches.
enum class DisparityRange {
  /// Only those the sensor's range can produce: min_px = floor(f b / max_range) - 1 (a smaller
  /// disparity lies beyond max_range, and disparity_to_cloud drops it; the one below is the
  /// bound where a surface beyond the range lands, and is dropped too, rather than matched at
  /// the range's edge), count the largest multiple of 16 within the spec's [0, num_disparities)
  /// from there (at least 16). The search stays inside the spec's and is shorter by up to
  /// min_px; OpenCV's multiple of 16 can cut up to 15 disparities at the near end
  /// (truck_loading's camera, f b = 150 px m, 64 disparities: [9, 57) instead of [0, 64),
  /// nearest depth 2.68 m instead of 2.38 m).
  kSensorRange,
  kSpec,  ///< the spec's [0, num_disparities)
};
/// The search of `range` for `spec` (validated by the caller).
DisparitySearch disparity_search(const StereoSpec& spec, DisparityRange range);
/// OpenCV StereoBM (Konolige's block matcher) with the spec's block size over the disparities
/// of `range`. Uses OpenCV's thread pool (see set_stereo_threads).
DisparityImage match_stereo(const StereoPair& pair,
                            DisparityRange range = DisparityRange::kSensorRange);
/// Threads of OpenCV's pool for block matching (cv::setNumThreads); 1 for one-core timing.
void set_stereo_threads(int threads);
/// Standard deviation of a block matcher's disparity on textured surfaces [px]: the quarter
/// pixel usually quoted for block matching's sub-pixel refinement (an assumption of the sensor
/// model, not measured here). It sets a stereo cloud's range sigma, r^2 * sigma_d / (f b).
inline constexpr double kStereoDisparitySigmaPx = 0.25;
/// Reprojects valid disparities to W (z = f * baseline / d), keeping depths up to max_range;
/// every `pixel_step`-th pixel of every `pixel_step`-th row (>= 1). Throws std::invalid_argument
/// for a step below 1.
SensorCloud disparity_to_cloud(const DisparityImage& disparity, const StereoSpec& spec,
                               const Eigen::Isometry3d& X_WS, int pixel_step = 1);

// ---------------------------------------------------------------------------------------------
// The whole rig

/// Raw sensor data of one frame, as the robot's drivers would deliver it.
struct SensorFrame {
  Eigen::Vector4d q = Eigen::Vector4d::Zero();  ///< joint state when the frame was taken
  std::vector<LaserScan> scans;
  std::optional<StereoPair> stereo;
};

/// Simulates the scene's rig: the static scene meshes and their ray caster are built once; the
/// moving obstacles where they are at each frame's task time and the robot's own shapes at its q
/// (so the sensors see the arm, which the self filter must remove) are layered over it per frame
/// (RayCaster's layer: the same hits as one caster of all of them). simulate() is const and may
/// run on several threads at once.
class SensorSimulator {
 public:
  SensorSimulator(const Scene& scene, const Backhoe& robot, LaserSimSettings laser = {});
  /// One frame at joint state q, taken at task time t_s (core/scene/obstacle_motion.h: a moving
  /// obstacle is rendered at obstacle_pose_at(o, t_s); at t_s <= 0, before the task, every one
  /// stands at its start pose). Noise streams derive from `seed` and the sensor names.
  SensorFrame simulate(const Eigen::Vector4d& q, uint64_t seed, double t_s = 0.0) const;
  /// The scene's meshes without its moving obstacles (static_scene_meshes).
  const std::vector<TriangleMesh>& static_meshes() const { return static_meshes_; }

 private:
  const Scene& scene_;
  const Backhoe& robot_;
  LaserSimSettings laser_;
  std::vector<TriangleMesh> static_meshes_;
  std::shared_ptr<const RayCaster> static_caster_;
};

}  // namespace backhoe
