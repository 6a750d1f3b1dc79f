#pragma once
/// @file
/// The scene model: terrain, dump truck, obstacles, the robot's placement, the sensor rig and the
/// tasks, loaded from YAML (format documented in scenes/README.md).
///
/// Frames: W is the world frame (z up, ground level at z = terrain.base_height), B the robot base.
/// All lengths are metres; angles in the YAML are degrees (keys end in `_deg`) and radians here.
#include <Eigen/Geometry>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace backhoe {

/// Thrown for a scene that cannot be read or is invalid. The message has the form
/// "<file>:<line>:<column>: <key path>: <what was found>, expected <what was expected>".
class SceneError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A soil pile: a smooth mound h(r) = height * (1 - (r/radius)^2)^2 around `center_xy`.
struct Pile {
  std::string name;
  Eigen::Vector2d center_xy = Eigen::Vector2d::Zero();
  double radius_m = 0.0;
  double height_m = 0.0;
};

/// A trench along the segment start -> end, `width_m` wide and `depth_m` deep with vertical walls.
struct Trench {
  std::string name;
  Eigen::Vector2d start_xy = Eigen::Vector2d::Zero();
  Eigen::Vector2d end_xy = Eigen::Vector2d::Zero();
  double width_m = 0.0;
  double depth_m = 0.0;
};

/// A planar slope over the axis-aligned rectangle [min_xy, max_xy]: height grows by `grade`
/// (rise over run) along the unit direction `direction_xy`, from zero at the rectangle's low edge.
struct Slope {
  std::string name;
  Eigen::Vector2d min_xy = Eigen::Vector2d::Zero();
  Eigen::Vector2d max_xy = Eigen::Vector2d::Zero();
  Eigen::Vector2d direction_xy = Eigen::Vector2d::UnitX();
  double grade = 0.0;
};

/// A regular grid of heights: heights(ix, iy) at (origin_xy + resolution * (ix, iy)).
struct Heightfield {
  Eigen::Vector2d origin_xy = Eigen::Vector2d::Zero();
  double resolution_m = 0.0;
  int nx = 0;                   ///< samples along x
  int ny = 0;                   ///< samples along y
  std::vector<double> heights;  ///< row-major in y: heights[iy * nx + ix]
  double at(int ix, int iy) const { return heights[static_cast<size_t>(iy) * nx + ix]; }
  /// Bilinear height at a world (x, y); clamps to the grid edge outside it.
  double height_at(double x, double y) const;
};

struct Terrain {
  Eigen::Vector2d origin_xy = Eigen::Vector2d::Zero();  ///< lower-left corner of the site [m]
  Eigen::Vector2d size_xy = Eigen::Vector2d::Zero();    ///< extent of the site [m]
  double resolution_m = 0.2;
  double base_height_m = 0.0;
  std::vector<Pile> piles;
  std::vector<Trench> trenches;
  std::vector<Slope> slopes;
  /// Analytic height of the terrain at (x, y): base + slopes + piles - trenches.
  double height_at(double x, double y) const;
  /// Samples height_at on the grid of `resolution_m` covering the site.
  Heightfield sample() const;
};

/// A rear-dump truck. Frame K: origin on the ground under the centre of the bed, x forward
/// (towards the cab), z up. The bed is a box open at the top; the cab sits in front of it.
struct Truck {
  std::string name = "truck";
  Eigen::Isometry3d X_WK = Eigen::Isometry3d::Identity();
  double bed_length_m = 0.0;
  double bed_width_m = 0.0;
  double bed_floor_height_m = 0.0;  ///< top of the bed floor above the ground
  double wall_height_m = 0.0;       ///< wall height above the bed floor
  double wall_thickness_m = 0.1;
  double cab_length_m = 0.0;
  double cab_width_m = 0.0;
  double cab_height_m = 0.0;  ///< top of the cab above the ground
  double cab_gap_m = 0.3;     ///< gap between the front wall of the bed and the cab
};

/// How an obstacle moves during a trial (issue 20: a worker walking into the swing path). The
/// time is the task's clock: trajectory time, 0 when the first phase starts (the scan before the
/// task, and the planners' view of the scene, see every obstacle at its start pose X_WO). One
/// path so far, kStraight: from X_WO's origin in a straight line to `to_W` at `speed_mps`,
/// starting at `start_s`, then standing at `to_W`; the orientation stays. Where an obstacle is at
/// a time is obstacle_pose_at (core/scene/obstacle_motion.h), for every user.
struct ObstacleMotion {
  enum class Path { kStraight };
  Path path = Path::kStraight;
  Eigen::Vector3d to_W = Eigen::Vector3d::Zero();  ///< where the shape's centre ends [m]
  double speed_mps = 0.0;                          ///< > 0
  /// The start time is drawn per trial, uniformly in [start_min_s, start_max_s] (>= 0), by
  /// draw_obstacle_motions; `start_s` holds the draw (start_min_s until one is made) [s].
  double start_min_s = 0.0;
  double start_max_s = 0.0;
  double start_s = 0.0;
};

/// A scene obstacle, static unless it has a `motion`. `category` is semantic ("pole", "fence",
/// "worker", "power_line", "box", ...) and is used by reports and no-go constraints; `shape`
/// decides the geometry.
struct Obstacle {
  enum class Shape { kBox, kCylinder, kSphere };
  std::string name;
  std::string category;
  Shape shape = Shape::kBox;
  /// Box: full extents (x, y, z). Cylinder: (radius, length, 0), axis along the obstacle's z.
  /// Sphere: (radius, 0, 0).
  Eigen::Vector3d size = Eigen::Vector3d::Zero();
  Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();  ///< its start pose when it moves
  std::optional<ObstacleMotion> motion;                    ///< none: static
  /// Site infrastructure (a retaining wall, a hopper): a `scaled_to_machine` layout scales its
  /// size and height with the site, as it does the truck's. Otherwise an obstacle keeps its size
  /// on every layout (a pole is a pole, a worker a worker).
  bool scales_with_site = false;
  bool moves() const { return motion.has_value(); }
};

struct RobotPlacement {
  std::string urdf_path;  ///< resolved against the scene file's folder
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
  Eigen::Vector4d initial_q = Eigen::Vector4d::Zero();  ///< [rad]
};

/// A scanning 3D laser range finder mounted on the upper structure (frame U, the swing link).
struct LaserSpec {
  std::string name;
  Eigen::Isometry3d X_US = Eigen::Isometry3d::Identity();  ///< sensor frame S in U, x forward
  int beams = 0;                                           ///< vertical beams per step
  int steps = 0;                                           ///< horizontal steps per scan
  double vertical_min_rad = 0.0, vertical_max_rad = 0.0;
  double horizontal_min_rad = 0.0, horizontal_max_rad = 0.0;
  double min_range_m = 0.0, max_range_m = 0.0;
  double range_noise_std_m = 0.0;
};

/// A rectified stereo pair mounted on the upper structure; S is the left camera (x right,
/// y down, z forward, the OpenCV convention); the right camera is at +baseline along x.
struct StereoSpec {
  std::string name;
  Eigen::Isometry3d X_US = Eigen::Isometry3d::Identity();
  int width_px = 0, height_px = 0;
  double focal_px = 0.0;
  double baseline_m = 0.0;
  double image_noise_std = 0.0;  ///< grey levels
  int num_disparities = 64;      ///< multiple of 16
  int block_size = 11;           ///< odd, >= 5
  double max_range_m = 0.0;
};

struct SensorRig {
  std::vector<LaserSpec> lasers;
  std::optional<StereoSpec> stereo;
};

/// A named constraint that task phases refer to.
struct ConstraintSpec {
  enum class Type { kBucketAngleBand, kMinClearance, kNoGoZone };
  std::string name;
  Type type = Type::kMinClearance;
  double psi_ref_rad = 0.0;        ///< kBucketAngleBand
  double psi_tolerance_rad = 0.0;  ///< kBucketAngleBand: |psi - psi_ref| <= tolerance
  double min_distance_m = 0.0;     ///< kMinClearance
  /// kNoGoZone: an axis-aligned box in W that no part of the arm may enter.
  Eigen::Vector3d zone_min_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d zone_max_W = Eigen::Vector3d::Zero();
};

/// A task-space target given relative to a scene object: the world point of `anchor`
/// (see Scene::anchor_point) plus `offset_W`, with bucket angle `psi_rad`.
struct AnchoredPose {
  std::string anchor;
  Eigen::Vector3d offset_W = Eigen::Vector3d::Zero();
  double psi_rad = 0.0;
  int line = 0;  ///< line in the scene file, for error messages
};

enum class PhaseKind { kDig, kCarry, kDump, kReturn };
const char* to_string(PhaseKind kind);

struct PhaseSpec {
  std::string name;
  PhaseKind kind = PhaseKind::kCarry;
  AnchoredPose goal;
  std::vector<AnchoredPose> via;         ///< operator via points, in order, before the goal
  std::vector<std::string> constraints;  ///< names into Scene::constraints
  bool loaded = false;                   ///< the bucket carries material during this phase
};

struct TaskSpec {
  std::string name;
  std::vector<PhaseSpec> phases;
};

struct Scene {
  std::string name;
  std::string description;
  std::string source_path;  ///< the YAML file this came from ("<string>" when parsed from text)
  RobotPlacement robot;
  Terrain terrain;
  std::optional<Truck> truck;
  std::vector<Obstacle> obstacles;
  SensorRig sensors;
  std::map<std::string, ConstraintSpec> constraints;
  std::vector<TaskSpec> tasks;

  /// World point of a named anchor. Anchors: "<truck>.bed_center" (top of the bed floor, centre),
  /// "<truck>.rim_center" (centre of the bed at wall-top height), "<truck>.cab_top",
  /// "<pile>.top", "<pile>.base", "<trench>.start" / ".end" / ".center" (on the trench floor),
  /// "<obstacle>.center" / ".top", "robot.base". Throws SceneError for an unknown anchor.
  Eigen::Vector3d anchor_point(const std::string& anchor) const;
  /// The task called `name`; throws SceneError listing the known tasks otherwise.
  const TaskSpec& task(const std::string& name) const;
};

/// Loads and validates a scene file. The robot URDF path is resolved against the file's folder
/// (the URDF itself is not loaded here). Throws SceneError (see its format) on any problem.
Scene load_scene(const std::string& path);
/// Same as load_scene from YAML text; `source_name` appears in messages, relative paths resolve
/// against `base_dir`.
Scene parse_scene(const std::string& yaml_text, const std::string& source_name,
                  const std::string& base_dir);
/// The scene as YAML text in the format load_scene reads (format_version 1), every key written
/// out, defaults included. parse_scene of the result gives back the same scene: lengths exactly,
/// angles to within the rounding of the degree conversion (~1e-15 rad). The URDF path is written
/// as stored, i.e. already resolved. For saving perturbed scenes and failure repros.
std::string scene_to_yaml(const Scene& scene);

}  // namespace backhoe
