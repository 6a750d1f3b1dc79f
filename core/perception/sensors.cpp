#include "core/perception/sensors.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>

#include "core/scene/seed.h"

namespace backhoe {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

[[noreturn]] void bad_spec(const std::string& sensor, const std::string& key, double value,
                           const std::string& expected) {
  throw std::invalid_argument("sensor '" + sensor + "': " + key + " = " + fmt(value) +
                              ", expected " + expected);
}

void validate_laser_spec(const LaserSpec& s) {
  if (s.beams <= 0) bad_spec(s.name, "beams", s.beams, "a positive count");
  if (s.steps <= 0) bad_spec(s.name, "steps", s.steps, "a positive count");
  if (!std::isfinite(s.min_range_m) || s.min_range_m < 0.0) {
    bad_spec(s.name, "min_range", s.min_range_m, "a finite range >= 0");
  }
  if (!std::isfinite(s.max_range_m) || s.max_range_m <= s.min_range_m) {
    bad_spec(s.name, "max_range", s.max_range_m, "a finite range > min_range");
  }
  if (!std::isfinite(s.range_noise_std_m) || s.range_noise_std_m < 0.0) {
    bad_spec(s.name, "range_noise_std", s.range_noise_std_m, "a finite value >= 0");
  }
  for (double a :
       {s.vertical_min_rad, s.vertical_max_rad, s.horizontal_min_rad, s.horizontal_max_rad}) {
    if (!std::isfinite(a)) bad_spec(s.name, "field of view", a, "finite angles");
  }
}

// Value noise on the integer lattice (hash -> [0, 1]) with smooth trilinear interpolation.
double lattice(int64_t x, int64_t y, int64_t z) {
  const uint64_t h = splitmix64(static_cast<uint64_t>(x) * 0x9E3779B97F4A7C15ull ^
                                splitmix64(static_cast<uint64_t>(y) * 0xC2B2AE3D27D4EB4Full ^
                                           splitmix64(static_cast<uint64_t>(z))));
  return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0);
}

double value_noise(const Eigen::Vector3d& p) {
  const double fx = std::floor(p.x()), fy = std::floor(p.y()), fz = std::floor(p.z());
  const auto ix = static_cast<int64_t>(fx), iy = static_cast<int64_t>(fy),
             iz = static_cast<int64_t>(fz);
  auto smooth = [](double t) { return t * t * (3.0 - 2.0 * t); };
  const double tx = smooth(p.x() - fx), ty = smooth(p.y() - fy), tz = smooth(p.z() - fz);
  double c[2][2];
  for (int a = 0; a < 2; ++a) {
    for (int b = 0; b < 2; ++b) {
      c[a][b] = lattice(ix, iy + a, iz + b) * (1 - tx) + lattice(ix + 1, iy + a, iz + b) * tx;
    }
  }
  const double c0 = c[0][0] * (1 - ty) + c[1][0] * ty;
  const double c1 = c[0][1] * (1 - ty) + c[1][1] * ty;
  return c0 * (1 - tz) + c1 * tz;
}

// Albedo in [0, 1] of a world point: a three-octave texture fixed in W so both cameras see it.
double albedo(const Eigen::Vector3d& p_W, const std::string& category) {
  double base = 0.6;
  double scale = 1.0;
  if (category == "terrain") {
    base = 0.55;
  } else if (category == "truck") {
    base = 0.7;
    scale = 0.8;
  } else if (category == "robot") {
    base = 0.5;
    scale = 1.2;
  }
  // Octaves from 3.5 cm (a few pixels at the stereo's near range) to 0.7 m.
  const double n = 0.4 * value_noise(p_W / (0.035 * scale)) +
                   0.3 * value_noise(p_W / (0.1 * scale) + Eigen::Vector3d(17.1, 3.3, 5.7)) +
                   0.2 * value_noise(p_W / (0.3 * scale) + Eigen::Vector3d(-4.2, 9.9, 1.3)) +
                   0.1 * value_noise(p_W / (0.7 * scale) + Eigen::Vector3d(8.8, -2.5, 6.1));
  return std::clamp(base * (0.25 + 1.5 * n), 0.0, 1.0);
}

void render_image(const RayCaster& caster, const StereoSpec& spec, const Eigen::Isometry3d& X_WC,
                  uint64_t seed, GreyImage& image) {
  image.width = spec.width_px;
  image.height = spec.height_px;
  image.pixels.assign(static_cast<size_t>(spec.width_px) * spec.height_px, 0);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  const double cx = 0.5 * (spec.width_px - 1), cy = 0.5 * (spec.height_px - 1);
  const Eigen::Vector3f o = X_WC.translation().cast<float>();
  const Eigen::Matrix3d R = X_WC.linear();
  const Eigen::Vector3d sun = Eigen::Vector3d(0.3, 0.2, 1.0).normalized();
  const float far = static_cast<float>(std::max(spec.max_range_m, 1.0) * 4.0);
  std::vector<Eigen::Vector3f> dirs(static_cast<size_t>(spec.width_px));
  std::vector<RayHit> hits;
  for (int v = 0; v < spec.height_px; ++v) {
    // One ray stream per image row (coherent rays: Embree's fastest path, see RayCaster).
    for (int u = 0; u < spec.width_px; ++u) {
      const Eigen::Vector3d d_C((u - cx) / spec.focal_px, (v - cy) / spec.focal_px, 1.0);
      dirs[static_cast<size_t>(u)] = (R * d_C.normalized()).cast<float>();
    }
    caster.cast_batch(o, dirs, 0.05f, far, hits);
    for (int u = 0; u < spec.width_px; ++u) {
      const Eigen::Vector3f& d_W = dirs[static_cast<size_t>(u)];
      const RayHit& hit = hits[static_cast<size_t>(u)];
      double grey = 190.0;  // sky: flat, nothing to match
      if (hit.hit) {
        const Eigen::Vector3d p = (o + hit.distance_m * d_W).cast<double>();
        const double shade = 0.35 + 0.65 * std::max(0.0, hit.normal_W.cast<double>().dot(sun));
        grey = 255.0 * albedo(p, caster.category(hit.mesh)) * shade;
      }
      grey += spec.image_noise_std * noise(rng);
      image.pixels[static_cast<size_t>(v) * spec.width_px + u] =
          static_cast<uint8_t>(std::clamp(std::lround(grey), 0L, 255L));
    }
  }
}

}  // namespace

size_t total_points(const FusedCloud& cloud) {
  size_t n = 0;
  for (const SensorCloud& c : cloud) n += c.points_W.size();
  return n;
}

std::vector<TriangleMesh> robot_meshes(const Backhoe& robot, const Eigen::Isometry3d& X_WB,
                                       const Eigen::Vector4d& q) {
  const LinkPoses X_BL = robot.forward_kinematics(q);
  std::vector<TriangleMesh> out;
  for (const LinkShape& shape : robot.collision_shapes()) {
    const Eigen::Isometry3d X_WS = X_WB * X_BL[static_cast<size_t>(shape.link)] * shape.X_LS;
    TriangleMesh mesh;
    switch (shape.type) {
      case LinkShape::Type::kBox:
        mesh = box_mesh(shape.size, X_WS);
        break;
      case LinkShape::Type::kCylinder:
        mesh = cylinder_mesh(shape.size.x(), shape.size.y(), X_WS);
        break;
      case LinkShape::Type::kSphere:
        mesh = sphere_mesh(shape.size.x(), X_WS);
        break;
    }
    mesh.name = shape.name;
    mesh.category = "robot";
    out.push_back(std::move(mesh));
  }
  return out;
}

Eigen::Isometry3d sensor_pose(const Backhoe& robot, const Eigen::Isometry3d& X_WB,
                              const Eigen::Vector4d& q, const Eigen::Isometry3d& X_US) {
  return X_WB * robot.forward_kinematics(q)[static_cast<size_t>(LinkId::kUpper)] * X_US;
}

double LaserScan::horizontal_increment_rad() const {
  return spec.steps > 1 ? (spec.horizontal_max_rad - spec.horizontal_min_rad) / (spec.steps - 1)
                        : 0.0;
}

double LaserScan::vertical_increment_rad() const {
  return spec.beams > 1 ? (spec.vertical_max_rad - spec.vertical_min_rad) / (spec.beams - 1) : 0.0;
}

Eigen::Vector3d LaserScan::direction_S(int beam, int step) const {
  const double v = spec.vertical_min_rad + beam * vertical_increment_rad();
  const double h = spec.horizontal_min_rad + step * horizontal_increment_rad();
  return {std::cos(v) * std::cos(h), std::cos(v) * std::sin(h), std::sin(v)};
}

LaserScan simulate_laser(const RayCaster& caster, const LaserSpec& spec,
                         const Eigen::Isometry3d& X_WS, uint64_t seed,
                         const LaserSimSettings& settings) {
  validate_laser_spec(spec);
  LaserScan scan;
  scan.spec = spec;
  scan.X_WS = X_WS;
  scan.ranges.assign(static_cast<size_t>(spec.beams) * spec.steps, kNaN);
  std::mt19937_64 rng(derive_seed(seed, "laser/" + spec.name));
  std::normal_distribution<double> noise(0.0, 1.0);
  std::uniform_real_distribution<double> mix(0.2, 0.8);
  const Eigen::Vector3f o = X_WS.translation().cast<float>();
  const Eigen::Matrix3d R = X_WS.linear();
  const auto far = static_cast<float>(spec.max_range_m);
  std::vector<float> hit_range(static_cast<size_t>(spec.steps));
  std::vector<Eigen::Vector3f> dirs(static_cast<size_t>(spec.steps));
  std::vector<RayHit> hits;
  for (int b = 0; b < spec.beams; ++b) {
    // One ray stream per beam row.
    for (int s = 0; s < spec.steps; ++s) {
      dirs[static_cast<size_t>(s)] = (R * scan.direction_S(b, s)).cast<float>();
    }
    caster.cast_batch(o, dirs, 0.0f, far, hits);
    for (int s = 0; s < spec.steps; ++s) {
      const RayHit& hit = hits[static_cast<size_t>(s)];
      hit_range[s] = hit.hit ? hit.distance_m : kNaN;
    }
    for (int s = 0; s < spec.steps; ++s) {
      // Draw every random number for every beam so the streams do not depend on the scene.
      const double n = noise(rng);
      const double u = mix(rng);
      if (std::isnan(hit_range[s])) continue;
      double range = hit_range[s];
      // The beam's footprint spans to the next step: when that direction meets a surface more
      // than the gap away, the sensor averages the two echoes into a point on neither.
      if (settings.mixed_pixels && s + 1 < spec.steps && !std::isnan(hit_range[s + 1]) &&
          std::abs(hit_range[s + 1] - hit_range[s]) > settings.mixed_gap_m) {
        range = hit_range[s] + u * (hit_range[s + 1] - hit_range[s]);
      }
      range += spec.range_noise_std_m * n;
      if (range < spec.min_range_m || range > spec.max_range_m) continue;
      scan.at(b, s) = static_cast<float>(range);
    }
  }
  return scan;
}

size_t shadow_filter(LaserScan& scan, const ShadowFilterSettings& f) {
  const double pi = 3.14159265358979323846;
  if (!(f.min_angle_rad > 0.0 && f.max_angle_rad < pi && f.min_angle_rad < f.max_angle_rad)) {
    throw std::invalid_argument("shadow filter: angles min " + fmt(f.min_angle_rad) + ", max " +
                                fmt(f.max_angle_rad) + " rad, expected 0 < min < max < pi");
  }
  if (f.window < 0 || f.neighbors < 0) {
    throw std::invalid_argument("shadow filter: window " + std::to_string(f.window) +
                                ", neighbors " + std::to_string(f.neighbors) +
                                ", expected counts >= 0");
  }
  const double min_tan = std::tan(f.min_angle_rad), max_tan = std::tan(f.max_angle_rad);
  const double inc = scan.horizontal_increment_rad();
  const int steps = scan.spec.steps;
  std::vector<double> sin_y(2 * f.window + 1), cos_y(2 * f.window + 1);
  for (int y = -f.window; y <= f.window; ++y) {
    sin_y[y + f.window] = std::sin(y * inc);
    cos_y[y + f.window] = std::cos(y * inc);
  }
  // laser_filters' ShadowDetector::isShadow: the angle at point 1 between its ray and the line to
  // point 2 is outside [min, max].
  auto is_shadow = [&](double r1, double r2, int y) {
    const double py = r2 * sin_y[y + f.window];
    const double px = r1 - r2 * cos_y[y + f.window];
    const double t = std::abs(py) / px;
    return t > 0.0 ? t < min_tan : t > max_tan;
  };
  size_t removed = 0;
  std::vector<float> row(static_cast<size_t>(steps));
  for (int b = 0; b < scan.spec.beams; ++b) {
    for (int s = 0; s < steps; ++s) row[s] = scan.at(b, s);
    for (int i = 0; i < steps; ++i) {
      if (std::isnan(row[i])) continue;
      for (int y = std::max(-i, -f.window); y <= std::min(steps - 1 - i, f.window); ++y) {
        if (y == 0 || std::isnan(row[i + y])) continue;
        if (!is_shadow(row[i], row[i + y], y)) continue;
        for (int k = std::max(i - f.neighbors, 0); k <= std::min(i + f.neighbors, steps - 1); ++k) {
          if (row[i] < row[k] && !std::isnan(scan.at(b, k))) {
            scan.at(b, k) = kNaN;
            ++removed;
          }
        }
        if (f.remove_shadow_start_point && !std::isnan(scan.at(b, i))) {
          scan.at(b, i) = kNaN;
          ++removed;
        }
        break;
      }
    }
  }
  return removed;
}

SensorCloud laser_to_cloud(const LaserScan& scan) {
  SensorCloud cloud;
  cloud.sensor = scan.spec.name;
  cloud.origin_W = scan.X_WS.translation();
  cloud.max_range_m = scan.spec.max_range_m;
  cloud.range_sigma_m = scan.spec.range_noise_std_m;
  for (int b = 0; b < scan.spec.beams; ++b) {
    for (int s = 0; s < scan.spec.steps; ++s) {
      const float r = scan.at(b, s);
      if (!std::isfinite(r)) continue;
      cloud.points_W.push_back((scan.X_WS * (r * scan.direction_S(b, s))).cast<float>());
    }
  }
  return cloud;
}

void validate_stereo_spec(const StereoSpec& s) {
  if (s.width_px <= 0) bad_spec(s.name, "width", s.width_px, "a positive size in pixels");
  if (s.height_px <= 0) bad_spec(s.name, "height", s.height_px, "a positive size in pixels");
  if (!std::isfinite(s.focal_px) || s.focal_px <= 0.0) {
    bad_spec(s.name, "focal_px", s.focal_px, "a positive focal length");
  }
  if (!std::isfinite(s.baseline_m) || s.baseline_m <= 0.0) {
    bad_spec(s.name, "baseline", s.baseline_m, "a positive baseline (zero gives no depth)");
  }
  if (s.num_disparities <= 0 || s.num_disparities % 16 != 0) {
    bad_spec(s.name, "num_disparities", s.num_disparities, "a positive multiple of 16");
  }
  if (s.block_size < 5 || s.block_size > 255 || s.block_size % 2 == 0) {
    bad_spec(s.name, "block_size", s.block_size, "an odd size in [5, 255]");
  }
  if (!std::isfinite(s.max_range_m) || s.max_range_m <= 0.0) {
    bad_spec(s.name, "max_range", s.max_range_m, "a positive range");
  }
  if (!std::isfinite(s.image_noise_std) || s.image_noise_std < 0.0) {
    bad_spec(s.name, "image_noise_std", s.image_noise_std, "a finite value >= 0");
  }
}

StereoPair render_stereo(const RayCaster& caster, const StereoSpec& spec,
                         const Eigen::Isometry3d& X_WS, uint64_t seed) {
  validate_stereo_spec(spec);
  StereoPair pair;
  pair.spec = spec;
  pair.X_WS = X_WS;
  Eigen::Isometry3d X_WR = X_WS;
  X_WR.translation() = X_WS * Eigen::Vector3d(spec.baseline_m, 0.0, 0.0);
  render_image(caster, spec, X_WS, derive_seed(seed, "stereo/" + spec.name + "/left"), pair.left);
  render_image(caster, spec, X_WR, derive_seed(seed, "stereo/" + spec.name + "/right"), pair.right);
  return pair;
}

DisparitySearch disparity_search(const StereoSpec& spec, DisparityRange range) {
  DisparitySearch search{0, spec.num_disparities};
  if (range == DisparityRange::kSpec) return search;
  // One below the range's: a surface beyond max_range then matches at the search's lower bound
  // (StereoBM does not reject a minimum there), a depth disparity_to_cloud drops, instead of
  // being pulled to the range's edge.
  const double farthest = std::floor(spec.focal_px * spec.baseline_m / spec.max_range_m) - 1.0;
  search.min_px =
      static_cast<int>(std::clamp(farthest, 0.0, static_cast<double>(spec.num_disparities)));
  search.count = std::max(16, (spec.num_disparities - search.min_px) / 16 * 16);
  return search;
}

DisparityImage match_stereo(const StereoPair& pair, DisparityRange range) {
  validate_stereo_spec(pair.spec);
  const int w = pair.spec.width_px, h = pair.spec.height_px;
  const size_t n = static_cast<size_t>(w) * h;
  if (pair.left.pixels.size() != n || pair.right.pixels.size() != n || pair.left.width != w ||
      pair.right.width != w) {
    throw std::invalid_argument(
        "stereo '" + pair.spec.name + "': images are " + std::to_string(pair.left.width) + "x" +
        std::to_string(pair.left.height) + " and " + std::to_string(pair.right.width) + "x" +
        std::to_string(pair.right.height) + ", expected " + std::to_string(w) + "x" +
        std::to_string(h));
  }
  const cv::Mat left(h, w, CV_8UC1, const_cast<uint8_t*>(pair.left.pixels.data()));
  const cv::Mat right(h, w, CV_8UC1, const_cast<uint8_t*>(pair.right.pixels.data()));
  const DisparitySearch search = disparity_search(pair.spec, range);
  cv::Ptr<cv::StereoBM> bm = cv::StereoBM::create(search.count, pair.spec.block_size);
  bm->setMinDisparity(search.min_px);
  bm->setUniquenessRatio(10);
  bm->setSpeckleWindowSize(100);
  bm->setSpeckleRange(2 * 16);
  cv::Mat disp16;
  bm->compute(left, right, disp16);
  DisparityImage out;
  out.width = w;
  out.height = h;
  out.disparity_px.resize(n);
  // StereoBM marks a pixel without a match (min_px - 1) * 16; a disparity of 0 is no depth.
  const int valid_from = std::max(search.min_px * 16, 1);
  for (int v = 0; v < h; ++v) {
    const auto* row = disp16.ptr<int16_t>(v);
    for (int u = 0; u < w; ++u) {
      out.disparity_px[static_cast<size_t>(v) * w + u] =
          row[u] >= valid_from ? static_cast<float>(row[u]) / 16.0f : -1.0f;
    }
  }
  return out;
}

void set_stereo_threads(int threads) { cv::setNumThreads(threads); }

SensorCloud disparity_to_cloud(const DisparityImage& disparity, const StereoSpec& spec,
                               const Eigen::Isometry3d& X_WS, int pixel_step) {
  validate_stereo_spec(spec);
  if (pixel_step < 1) bad_spec(spec.name, "pixel step", pixel_step, "a step >= 1");
  SensorCloud cloud;
  cloud.sensor = spec.name;
  cloud.origin_W = X_WS.translation();
  cloud.max_range_m = spec.max_range_m;
  cloud.range_sigma_per_m2 = kStereoDisparitySigmaPx / (spec.focal_px * spec.baseline_m);
  const double cx = 0.5 * (spec.width_px - 1), cy = 0.5 * (spec.height_px - 1);
  const double fb = spec.focal_px * spec.baseline_m;
  const Eigen::Matrix3f R = X_WS.linear().cast<float>();
  const Eigen::Vector3f t = X_WS.translation().cast<float>();
  for (int v = 0; v < disparity.height; v += pixel_step) {
    for (int u = 0; u < disparity.width; u += pixel_step) {
      const float d = disparity.disparity_px[static_cast<size_t>(v) * disparity.width + u];
      if (!(d > 0.0f)) continue;
      const double z = fb / d;
      if (z > spec.max_range_m) continue;
      const Eigen::Vector3f p_S(static_cast<float>((u - cx) * z / spec.focal_px),
                                static_cast<float>((v - cy) * z / spec.focal_px),
                                static_cast<float>(z));
      cloud.points_W.push_back(R * p_S + t);
    }
  }
  return cloud;
}

SensorSimulator::SensorSimulator(const Scene& scene, const Backhoe& robot, LaserSimSettings laser)
    : scene_(scene), robot_(robot), laser_(laser), static_meshes_(static_scene_meshes(scene)) {}

SensorFrame SensorSimulator::simulate(const Eigen::Vector4d& q, uint64_t seed, double t_s) const {
  std::vector<TriangleMesh> meshes = static_meshes_;
  for (TriangleMesh& m : moving_obstacle_meshes(scene_, t_s)) meshes.push_back(std::move(m));
  for (TriangleMesh& m : robot_meshes(robot_, scene_.robot.X_WB, q)) meshes.push_back(std::move(m));
  const RayCaster caster(meshes);
  SensorFrame frame;
  frame.q = q;
  for (const LaserSpec& spec : scene_.sensors.lasers) {
    frame.scans.push_back(simulate_laser(
        caster, spec, sensor_pose(robot_, scene_.robot.X_WB, q, spec.X_US), seed, laser_));
  }
  if (scene_.sensors.stereo) {
    const StereoSpec& spec = *scene_.sensors.stereo;
    frame.stereo =
        render_stereo(caster, spec, sensor_pose(robot_, scene_.robot.X_WB, q, spec.X_US), seed);
  }
  return frame;
}

}  // namespace backhoe
