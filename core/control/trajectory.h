#pragma once
/// @file
/// A time-stamped trajectory: samples of positions, velocities and accelerations, in joint space
/// ([rad], ordered swing, boom, stick, bucket) or task space ([x y z m, psi rad]). A value type in
/// the manner of dmpbbo's Trajectory (ts, ys, yds, ydds), with factories and CSV / JSON file IO.
#include <Eigen/Dense>
#include <stdexcept>
#include <string>
#include <vector>

namespace backhoe {

/// Thrown for a trajectory that is malformed (non-increasing time, NaN, mismatched sizes) or for
/// a trajectory file that cannot be read; the message names the file, row and value.
class TrajectoryError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Trajectory {
 public:
  enum class Space { kJoint, kTask };

  Trajectory() = default;
  /// Samples at strictly increasing times `ts` [s]; `ys`, `yds`, `ydds` have one row per sample.
  /// Throws TrajectoryError on mismatched sizes, non-finite values or non-increasing time.
  Trajectory(Eigen::VectorXd ts, Eigen::MatrixXd ys, Eigen::MatrixXd yds, Eigen::MatrixXd ydds,
             Space space = Space::kJoint);
  /// Positions only; velocities and accelerations by finite differences (see differentiate()).
  static Trajectory from_positions(Eigen::VectorXd ts, Eigen::MatrixXd ys,
                                   Space space = Space::kJoint);

  Space space() const { return space_; }
  int size() const { return static_cast<int>(ts_.size()); }
  int dims() const { return static_cast<int>(ys_.cols()); }
  bool empty() const { return ts_.size() == 0; }
  double start_time() const { return empty() ? 0.0 : ts_(0); }
  double end_time() const { return empty() ? 0.0 : ts_(ts_.size() - 1); }
  double duration() const { return end_time() - start_time(); }

  const Eigen::VectorXd& ts() const { return ts_; }
  const Eigen::MatrixXd& ys() const { return ys_; }
  const Eigen::MatrixXd& yds() const { return yds_; }
  const Eigen::MatrixXd& ydds() const { return ydds_; }

  /// Position, velocity and acceleration at time t, by quintic Hermite interpolation between the
  /// bracketing samples (exact for quintic polynomials). t is clamped to [start, end].
  void evaluate(double t, Eigen::VectorXd* y, Eigen::VectorXd* yd = nullptr,
                Eigen::VectorXd* ydd = nullptr) const;
  Eigen::VectorXd position(double t) const;

  /// Samples at start, start + dt, ..., and exactly at the end time.
  Trajectory resample(double dt) const;
  /// Recomputes velocities and accelerations from the positions by second-order finite
  /// differences on the (possibly non-uniform) time grid; exact for quadratic polynomials.
  void differentiate();
  /// Appends `other`, shifted in time so it starts where this one ends; a duplicated first
  /// sample (same time and position) is dropped. Both must have the same space and dims.
  void append(const Trajectory& other);
  /// The trajectory up to time t (clamped to [start, end]): the samples before t and a sample at
  /// t evaluated as evaluate() does, so the curve up to t is unchanged.
  Trajectory until(double t) const;
  /// Shifts all time stamps by dt.
  void shift_time(double dt);

  /// Sum of the Euclidean lengths of the segments between samples (in the trajectory's units).
  double path_length() const;

  /// CSV: header "t,<name0>,...,<nameD-1>,<name0>_d,...,<name0>_dd,..." then one row per sample,
  /// at 17 significant digits (read_csv gives the same doubles back).
  std::string to_csv(const std::vector<std::string>& names) const;
  /// Writes to_csv(names) to `path` atomically (core/io/atomic_write.h): a failed write throws
  /// TrajectoryError naming the path and leaves neither a truncated file nor a temporary one.
  void write_csv(const std::string& path, const std::vector<std::string>& names) const;
  /// Reads write_csv's format, or positions only ("t,q0,q1,..."), velocities then differentiated.
  static Trajectory read_csv(const std::string& path, Space space = Space::kJoint);
  /// JSON object {"space": "joint"|"task", "t": [...], "y": [[...]...], "yd": ..., "ydd": ...}.
  std::string to_json() const;
  static Trajectory from_json(const std::string& text, const std::string& source_name);

 private:
  void validate(const std::string& source) const;
  Eigen::VectorXd ts_;
  Eigen::MatrixXd ys_, yds_, ydds_;
  Space space_ = Space::kJoint;
};

/// Joint names used in trajectory files and reports.
std::vector<std::string> joint_column_names();
/// Task-space names used in trajectory files and reports: x, y, z, psi.
std::vector<std::string> task_column_names();

/// Minimum-jerk (quintic, zero end velocity and acceleration) interpolation from y0 to y1 over
/// `duration` [s]: position, velocity and acceleration at time t in [0, duration].
void minimum_jerk(const Eigen::VectorXd& y0, const Eigen::VectorXd& y1, double duration, double t,
                  Eigen::VectorXd* y, Eigen::VectorXd* yd, Eigen::VectorXd* ydd);

}  // namespace backhoe
