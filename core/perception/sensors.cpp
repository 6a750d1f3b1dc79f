#include "core/perception/sensors.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include <boost/random/normal_distribution.hpp>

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

// The procedural texture: value noise (a hash of each integer lattice point -> [0, 1], smooth
// trilinear interpolation between them) in four octaves, from 3.5 cm (a few pixels at the
// stereo's near range) to 0.7 m: wavelength [m] (times the surface's scale), weight and
// lattice offset.
constexpr int kOctaves = 4;
const float kWavelength_m[kOctaves] = {0.035f, 0.1f, 0.3f, 0.7f};
const Eigen::Array4f kWeight(0.4f, 0.3f, 0.2f, 0.1f);
const Eigen::Array4f kOffsetX(0.0f, 17.1f, -4.2f, 8.8f), kOffsetY(0.0f, 3.3f, 9.9f, -2.5f),
    kOffsetZ(0.0f, 5.7f, 1.3f, 6.1f);

// The value of lattice point (x, y, z), in [0, 1).
float lattice(int32_t x, int32_t y, int32_t z) {
  const uint64_t h =
      splitmix64(static_cast<uint64_t>(static_cast<uint32_t>(x)) * 0x9E3779B97F4A7C15ull +
                 static_cast<uint64_t>(static_cast<uint32_t>(y)) * 0xC2B2AE3D27D4EB4Full +
                 static_cast<uint64_t>(static_cast<uint32_t>(z)) * 0x165667B19E3779F9ull);
  return static_cast<float>(h >> 40) * (1.0f / 16777216.0f);
}

// A surface's texture, by mesh category: mean albedo, and each octave's lattice frequency
// 1 / (wavelength * scale).
struct Surface {
  float base = 0.6f;
  Eigen::Array4f frequency;
  explicit Surface(const std::string& category) {
    float scale = 1.0f;
    if (category == "terrain") {
      base = 0.55f;
    } else if (category == "truck") {
      base = 0.7f;
      scale = 0.8f;
    } else if (category == "robot") {
      base = 0.5f;
      scale = 1.2f;
    }
    for (int k = 0; k < kOctaves; ++k) frequency[k] = 1.0f / (kWavelength_m[k] * scale);
  }
};

// The texture of one image, its four octaves evaluated side by side (one SIMD lane each). Each
// octave keeps the eight lattice values of the cell it last fell in: neighbouring pixels mostly
// fall in the same cell of every octave (the finest spans a few pixels within the stereo's
// range), so a lattice point is hashed only when an octave enters a new cell.
class Texture {
 public:
  /// Albedo in [0, 1] of a world point: fixed in W, so both cameras see the same pattern.
  float albedo(const Eigen::Vector3f& p_W, const Surface& s) {
    // Lattice coordinates, kept where a 32-bit cell index cannot overflow.
    const Eigen::Array4f x = (p_W.x() * s.frequency + kOffsetX).max(-1e9f).min(1e9f);
    const Eigen::Array4f y = (p_W.y() * s.frequency + kOffsetY).max(-1e9f).min(1e9f);
    const Eigen::Array4f z = (p_W.z() * s.frequency + kOffsetZ).max(-1e9f).min(1e9f);
    const Eigen::Array4i ix = floor_int(x), iy = floor_int(y), iz = floor_int(z);
    for (int k = 0; k < kOctaves; ++k) {
      if (ix[k] != ix_[k] || iy[k] != iy_[k] || iz[k] != iz_[k]) enter(k, ix[k], iy[k], iz[k]);
    }
    const Eigen::Array4f tx = smooth(x - ix.cast<float>()), ty = smooth(y - iy.cast<float>()),
                         tz = smooth(z - iz.cast<float>());
    // corner_[(b * 2 + a) * 2 + c]: the lattice value at offset (c, a, b) of each octave's cell.
    Eigen::Array4f along_x[4];
    for (int i = 0; i < 4; ++i) {
      along_x[i] = corner_[2 * i] + tx * (corner_[2 * i + 1] - corner_[2 * i]);
    }
    const Eigen::Array4f along_y0 = along_x[0] + ty * (along_x[1] - along_x[0]);
    const Eigen::Array4f along_y1 = along_x[2] + ty * (along_x[3] - along_x[2]);
    const float n = (kWeight * (along_y0 + tz * (along_y1 - along_y0))).sum();
    return std::clamp(s.base * (0.25f + 1.5f * n), 0.0f, 1.0f);
  }

 private:
  static Eigen::Array4i floor_int(const Eigen::Array4f& v) {
    const Eigen::Array4i i = v.cast<int>();  // towards zero
    return (v < i.cast<float>()).select(i - 1, i);
  }
  static Eigen::Array4f smooth(const Eigen::Array4f& t) { return t * t * (3.0f - 2.0f * t); }
  void enter(int k, int32_t x, int32_t y, int32_t z) {
    ix_[k] = x;
    iy_[k] = y;
    iz_[k] = z;
    for (int b = 0; b < 2; ++b) {
      for (int a = 0; a < 2; ++a) {
        for (int c = 0; c < 2; ++c) corner_[(b * 2 + a) * 2 + c][k] = lattice(x + c, y + a, z + b);
      }
    }
  }
  Eigen::Array4i ix_ = Eigen::Array4i::Constant(std::numeric_limits<int32_t>::min()),
                 iy_ = Eigen::Array4i::Zero(), iz_ = Eigen::Array4i::Zero();
  Eigen::Array4f corner_[8];
};

// Image noise: Boost's normal_distribution (the ziggurat of Marsaglia and Tsang, exact N(0, 1))
// on the 64-bit Mersenne twister seeded from the frame's seed; libstdc++'s polar method spent
// more time in its rejection loop and log than the texture. One draw per pixel, in row order.
void render_image(const RayCaster& caster, const StereoSpec& spec, const Eigen::Isometry3d& X_WC,
                  uint64_t seed, GreyImage& image) {
  image.width = spec.width_px;
  image.height = spec.height_px;
  image.pixels.resize(static_cast<size_t>(spec.width_px) * spec.height_px);
  std::mt19937_64 rng(seed);
  boost::random::normal_distribution<double> noise(0.0, 1.0);
  const double cx = 0.5 * (spec.width_px - 1), cy = 0.5 * (spec.height_px - 1);
  const Eigen::Vector3f o = X_WC.translation().cast<float>();
  const Eigen::Matrix3d R = X_WC.linear();
  const Eigen::Vector3f sun = Eigen::Vector3f(0.3f, 0.2f, 1.0f).normalized();
  const float far = static_cast<float>(std::max(spec.max_range_m, 1.0) * 4.0);
  std::vector<Surface> surfaces;
  for (int m = 0; m < caster.num_meshes(); ++m) surfaces.emplace_back(caster.category(m));
  Texture texture;
  std::vector<Eigen::Vector3f> dirs(static_cast<size_t>(spec.width_px));
  std::vector<RayHit> hits;
  for (int v = 0; v < spec.height_px; ++v) {
    // One ray stream per image row (coherent rays: Embree's fastest path, see RayCaster).
    for (int u = 0; u < spec.width_px; ++u) {
      const Eigen::Vector3d d_C((u - cx) / spec.focal_px, (v - cy) / spec.focal_px, 1.0);
      dirs[static_cast<size_t>(u)] = (R * d_C.normalized()).cast<float>();
    }
    caster.cast_batch(o, dirs, 0.05f, far, hits);
    uint8_t* row = image.pixels.data() + static_cast<size_t>(v) * spec.width_px;
    for (int u = 0; u < spec.width_px; ++u) {
      const Eigen::Vector3f& d_W = dirs[static_cast<size_t>(u)];
      const RayHit& hit = hits[static_cast<size_t>(u)];
      float grey = 190.0f;  // sky: flat, nothing to match
      if (hit.hit) {
        const Eigen::Vector3f p = o + hit.distance_m * d_W;
        const float shade = 0.35f + 0.65f * std::max(0.0f, hit.normal_W.dot(sun));
        grey = 255.0f * texture.albedo(p, surfaces[static_cast<size_t>(hit.mesh)]) * shade;
      }
      grey += static_cast<float>(spec.image_noise_std * noise(rng));
      // Rounds half away from zero, as std::lround did, after the clamp.
      row[u] = static_cast<uint8_t>(std::clamp(grey, 0.0f, 255.0f) + 0.5f);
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
    : scene_(scene),
      robot_(robot),
      laser_(laser),
      static_meshes_(static_scene_meshes(scene)),
      static_caster_(std::make_shared<const RayCaster>(static_meshes_)) {}

SensorFrame SensorSimulator::simulate(const Eigen::Vector4d& q, uint64_t seed, double t_s) const {
  // Only what moves is built per frame, layered over the static scene's caster (built once).
  std::vector<TriangleMesh> moving = moving_obstacle_meshes(scene_, t_s);
  for (TriangleMesh& m : robot_meshes(robot_, scene_.robot.X_WB, q)) moving.push_back(std::move(m));
  const RayCaster caster(static_caster_, moving);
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
