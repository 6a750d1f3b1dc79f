#pragma once
/// @file
/// Faults injected into a frame's raw sensor data (issue 10): what a failing driver, a covered
/// lens or a dusty site delivers. The pipeline must degrade (fewer points, a smaller map, a
/// warning in its result) and never crash.
#include <cstdint>
#include <string>
#include <vector>

#include "core/perception/sensors.h"

namespace backhoe {

struct SensorFaults {
  /// Lasers (by name) that return nothing: every range NaN, as a laser with a failed emitter.
  std::vector<std::string> dead_lasers;
  /// Both stereo images all black (a covered lens or a camera that delivers zeros).
  bool black_stereo = false;
  /// Fraction in [0, 1] of each laser's returns lost in bursts of NaN along the beam rows (dust,
  /// a dropped packet); bursts of `nan_burst_steps` consecutive steps at random places.
  double nan_burst_fraction = 0.0;
  int nan_burst_steps = 24;
  /// Extra Gaussian range noise on every laser return [m] (std dev).
  double range_noise_std_m = 0.0;
  /// Fraction in [0, 1] of laser returns replaced by a spurious range, uniform in the sensor's
  /// [min, max] range, or by a non-finite value (+inf, -inf, negative) in a tenth of them.
  double outlier_fraction = 0.0;
  /// Extra Gaussian noise on both stereo images [grey levels] (std dev).
  double image_noise_std = 0.0;
};

/// Applies `faults` to the frame in place. Every random draw comes from
/// derive_seed(seed, "faults/<sensor name>"). Throws std::invalid_argument for a fraction
/// outside [0, 1], a burst length below 1, a negative or non-finite noise, or a dead laser name
/// that is not in the frame, naming the value.
void inject_faults(SensorFrame& frame, const SensorFaults& faults, uint64_t seed);

}  // namespace backhoe
