#include "core/perception/faults.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>

#include "core/scene/seed.h"

namespace backhoe {

namespace {

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

void check_fraction(double f, const char* what) {
  if (!(f >= 0.0 && f <= 1.0)) {
    throw std::invalid_argument(std::string("sensor faults: ") + what + " = " + fmt(f) +
                                ", expected a fraction in [0, 1]");
  }
}

void check_noise(double s, const char* what) {
  if (!std::isfinite(s) || s < 0.0) {
    throw std::invalid_argument(std::string("sensor faults: ") + what + " = " + fmt(s) +
                                ", expected a finite value >= 0");
  }
}

}  // namespace

void inject_faults(SensorFrame& frame, const SensorFaults& f, uint64_t seed) {
  check_fraction(f.nan_burst_fraction, "nan_burst_fraction");
  check_fraction(f.outlier_fraction, "outlier_fraction");
  check_noise(f.range_noise_std_m, "range_noise_std_m");
  check_noise(f.image_noise_std, "image_noise_std");
  if (f.nan_burst_steps < 1) {
    throw std::invalid_argument("sensor faults: nan_burst_steps = " +
                                std::to_string(f.nan_burst_steps) + ", expected a count >= 1");
  }
  for (const std::string& name : f.dead_lasers) {
    if (std::none_of(frame.scans.begin(), frame.scans.end(),
                     [&](const LaserScan& s) { return s.spec.name == name; })) {
      throw std::invalid_argument("sensor faults: dead laser '" + name +
                                  "' is not a laser of the frame");
    }
  }
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  for (LaserScan& scan : frame.scans) {
    std::mt19937_64 rng(derive_seed(seed, "faults/" + scan.spec.name));
    if (std::find(f.dead_lasers.begin(), f.dead_lasers.end(), scan.spec.name) !=
        f.dead_lasers.end()) {
      std::fill(scan.ranges.begin(), scan.ranges.end(), kNaN);
      continue;
    }
    const int steps = scan.spec.steps, beams = scan.spec.beams;
    if (f.nan_burst_fraction > 0.0 && steps > 0 && beams > 0) {
      // Bursts at random rows and start steps until the wanted fraction of cells is covered.
      const size_t target = static_cast<size_t>(
          std::llround(f.nan_burst_fraction * static_cast<double>(scan.ranges.size())));
      std::vector<bool> lost(scan.ranges.size(), false);
      size_t n_lost = 0;
      std::uniform_int_distribution<int> row(0, beams - 1), start(0, steps - 1);
      while (n_lost < target) {
        const int b = row(rng), s0 = start(rng);
        for (int s = s0; s < std::min(steps, s0 + f.nan_burst_steps) && n_lost < target; ++s) {
          const size_t i =
              static_cast<size_t>(b) * static_cast<size_t>(steps) + static_cast<size_t>(s);
          if (!lost[i]) {
            lost[i] = true;
            ++n_lost;
          }
        }
      }
      for (size_t i = 0; i < lost.size(); ++i) {
        if (lost[i]) scan.ranges[i] = kNaN;
      }
    }
    std::normal_distribution<double> noise(0.0, 1.0);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    for (float& r : scan.ranges) {
      // Every draw for every cell, so the streams do not depend on which cells returned.
      const double n = noise(rng), u = unit(rng), v = unit(rng);
      if (!std::isfinite(r)) continue;
      if (f.range_noise_std_m > 0.0) r = static_cast<float>(r + f.range_noise_std_m * n);
      if (u < f.outlier_fraction) {
        if (u < 0.1 * f.outlier_fraction) {
          const int kind = static_cast<int>(v * 3.0);
          r = kind == 0   ? std::numeric_limits<float>::infinity()
              : kind == 1 ? -std::numeric_limits<float>::infinity()
                          : -static_cast<float>(1.0 + 10.0 * v);
        } else {
          r = static_cast<float>(scan.spec.min_range_m +
                                 v * (scan.spec.max_range_m - scan.spec.min_range_m));
        }
      }
    }
  }
  if (frame.stereo) {
    StereoPair& pair = *frame.stereo;
    if (f.black_stereo) {
      std::fill(pair.left.pixels.begin(), pair.left.pixels.end(), uint8_t{0});
      std::fill(pair.right.pixels.begin(), pair.right.pixels.end(), uint8_t{0});
    } else if (f.image_noise_std > 0.0) {
      std::mt19937_64 rng(derive_seed(seed, "faults/" + pair.spec.name));
      std::normal_distribution<double> noise(0.0, f.image_noise_std);
      for (GreyImage* image : {&pair.left, &pair.right}) {
        for (uint8_t& p : image->pixels) {
          p = static_cast<uint8_t>(std::clamp(std::lround(p + noise(rng)), 0L, 255L));
        }
      }
    }
  }
}

}  // namespace backhoe
