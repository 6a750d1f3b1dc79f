#include "core/control/trajectory.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/io/atomic_write.h"
#include "core/io/text.h"

namespace backhoe {
namespace {

const char* space_name(Trajectory::Space space) {
  return space == Trajectory::Space::kJoint ? "joint" : "task";
}

// Quintic Hermite basis on s in [0, 1] and its first two derivatives with respect to s.
// Order: p0, h*v0, h^2*a0, h^2*a1, h*v1, p1.
void hermite5(double s, double b[6], double db[6], double ddb[6]) {
  const double s2 = s * s, s3 = s2 * s, s4 = s3 * s, s5 = s4 * s;
  b[0] = 1 - 10 * s3 + 15 * s4 - 6 * s5;
  b[1] = s - 6 * s3 + 8 * s4 - 3 * s5;
  b[2] = 0.5 * s2 - 1.5 * s3 + 1.5 * s4 - 0.5 * s5;
  b[3] = 0.5 * s3 - s4 + 0.5 * s5;
  b[4] = -4 * s3 + 7 * s4 - 3 * s5;
  b[5] = 10 * s3 - 15 * s4 + 6 * s5;
  db[0] = -30 * s2 + 60 * s3 - 30 * s4;
  db[1] = 1 - 18 * s2 + 32 * s3 - 15 * s4;
  db[2] = s - 4.5 * s2 + 6 * s3 - 2.5 * s4;
  db[3] = 1.5 * s2 - 4 * s3 + 2.5 * s4;
  db[4] = -12 * s2 + 28 * s3 - 15 * s4;
  db[5] = 30 * s2 - 60 * s3 + 30 * s4;
  ddb[0] = -60 * s + 180 * s2 - 120 * s3;
  ddb[1] = -36 * s + 96 * s2 - 60 * s3;
  ddb[2] = 1 - 9 * s + 18 * s2 - 10 * s3;
  ddb[3] = 3 * s - 12 * s2 + 10 * s3;
  ddb[4] = -24 * s + 84 * s2 - 60 * s3;
  ddb[5] = 60 * s - 180 * s2 + 120 * s3;
}

std::string format_value(double v) {
  std::ostringstream os;
  os << std::setprecision(17) << v;
  return os.str();
}

}  // namespace

Trajectory::Trajectory(Eigen::VectorXd ts, Eigen::MatrixXd ys, Eigen::MatrixXd yds,
                       Eigen::MatrixXd ydds, Space space)
    : ts_(std::move(ts)),
      ys_(std::move(ys)),
      yds_(std::move(yds)),
      ydds_(std::move(ydds)),
      space_(space) {
  validate("trajectory");
}

Trajectory Trajectory::from_positions(Eigen::VectorXd ts, Eigen::MatrixXd ys, Space space) {
  const Eigen::Index n = ys.rows(), d = ys.cols();
  Trajectory traj(std::move(ts), std::move(ys), Eigen::MatrixXd::Zero(n, d),
                  Eigen::MatrixXd::Zero(n, d), space);
  traj.differentiate();
  return traj;
}

void Trajectory::validate(const std::string& source) const {
  const Eigen::Index n = ts_.size();
  if (ys_.rows() != n || yds_.rows() != n || ydds_.rows() != n) {
    throw TrajectoryError(source + ": " + std::to_string(n) + " time stamps but " +
                          std::to_string(ys_.rows()) + "/" + std::to_string(yds_.rows()) + "/" +
                          std::to_string(ydds_.rows()) +
                          " rows of positions/velocities/accelerations");
  }
  if (yds_.cols() != ys_.cols() || ydds_.cols() != ys_.cols()) {
    throw TrajectoryError(source + ": positions have " + std::to_string(ys_.cols()) +
                          " columns but velocities " + std::to_string(yds_.cols()) +
                          " and accelerations " + std::to_string(ydds_.cols()));
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!std::isfinite(ts_(i))) {
      throw TrajectoryError(source + ": sample " + std::to_string(i) + ": time " +
                            format_value(ts_(i)) + " is not finite");
    }
    if (i > 0 && !(ts_(i) > ts_(i - 1))) {
      throw TrajectoryError(source + ": sample " + std::to_string(i) + ": time " +
                            format_value(ts_(i)) + " does not increase (previous " +
                            format_value(ts_(i - 1)) + ")");
    }
    for (Eigen::Index j = 0; j < ys_.cols(); ++j) {
      if (!std::isfinite(ys_(i, j)) || !std::isfinite(yds_(i, j)) || !std::isfinite(ydds_(i, j))) {
        throw TrajectoryError(source + ": sample " + std::to_string(i) + ", column " +
                              std::to_string(j) + ": value is not finite");
      }
    }
  }
}

void Trajectory::differentiate() {
  const Eigen::Index n = ts_.size(), d = ys_.cols();
  yds_ = Eigen::MatrixXd::Zero(n, d);
  ydds_ = Eigen::MatrixXd::Zero(n, d);
  if (n < 2) return;
  if (n == 2) {
    const Eigen::RowVectorXd v = (ys_.row(1) - ys_.row(0)) / (ts_(1) - ts_(0));
    yds_.row(0) = v;
    yds_.row(1) = v;
    return;
  }
  // Three-point, second-order formulas on a non-uniform grid around sample i (exact for
  // quadratics); at the ends the stencil is one-sided.
  auto stencil = [&](Eigen::Index i, Eigen::Index at) {
    const double h1 = ts_(i) - ts_(i - 1), h2 = ts_(i + 1) - ts_(i);
    const Eigen::RowVectorXd y0 = ys_.row(i - 1), y1 = ys_.row(i), y2 = ys_.row(i + 1);
    const Eigen::RowVectorXd acc =
        2.0 * (y0 / (h1 * (h1 + h2)) - y1 / (h1 * h2) + y2 / (h2 * (h1 + h2)));
    Eigen::RowVectorXd vel;
    if (at == i) {
      vel = -h2 / (h1 * (h1 + h2)) * y0 + (h2 - h1) / (h1 * h2) * y1 + h1 / (h2 * (h1 + h2)) * y2;
    } else if (at == i - 1) {
      vel = -(2 * h1 + h2) / (h1 * (h1 + h2)) * y0 + (h1 + h2) / (h1 * h2) * y1 -
            h1 / (h2 * (h1 + h2)) * y2;
    } else {
      vel = h2 / (h1 * (h1 + h2)) * y0 - (h1 + h2) / (h1 * h2) * y1 +
            (h1 + 2 * h2) / (h2 * (h1 + h2)) * y2;
    }
    yds_.row(at) = vel;
    ydds_.row(at) = acc;
  };
  stencil(1, 0);
  for (Eigen::Index i = 1; i + 1 < n; ++i) stencil(i, i);
  stencil(n - 2, n - 1);
}

void Trajectory::evaluate(double t, Eigen::VectorXd* y, Eigen::VectorXd* yd,
                          Eigen::VectorXd* ydd) const {
  if (empty()) throw TrajectoryError("evaluate: the trajectory is empty");
  const Eigen::Index n = ts_.size();
  if (n == 1) {
    if (y) *y = ys_.row(0).transpose();
    if (yd) *yd = Eigen::VectorXd::Zero(dims());
    if (ydd) *ydd = Eigen::VectorXd::Zero(dims());
    return;
  }
  t = std::clamp(t, ts_(0), ts_(n - 1));
  const double* begin = ts_.data();
  const Eigen::Index k =
      std::min<Eigen::Index>(std::upper_bound(begin, begin + n, t) - begin - 1, n - 2);
  const double h = ts_(k + 1) - ts_(k);
  const double s = (t - ts_(k)) / h;
  double b[6], db[6], ddb[6];
  hermite5(s, b, db, ddb);
  const auto p0 = ys_.row(k).transpose(), p1 = ys_.row(k + 1).transpose();
  const auto v0 = yds_.row(k).transpose(), v1 = yds_.row(k + 1).transpose();
  const auto a0 = ydds_.row(k).transpose(), a1 = ydds_.row(k + 1).transpose();
  if (y) {
    *y = b[0] * p0 + b[1] * h * v0 + b[2] * h * h * a0 + b[3] * h * h * a1 + b[4] * h * v1 +
         b[5] * p1;
  }
  if (yd) {
    *yd = (db[0] * p0 + db[1] * h * v0 + db[2] * h * h * a0 + db[3] * h * h * a1 + db[4] * h * v1 +
           db[5] * p1) /
          h;
  }
  if (ydd) {
    *ydd = (ddb[0] * p0 + ddb[1] * h * v0 + ddb[2] * h * h * a0 + ddb[3] * h * h * a1 +
            ddb[4] * h * v1 + ddb[5] * p1) /
           (h * h);
  }
}

Eigen::VectorXd Trajectory::position(double t) const {
  Eigen::VectorXd y;
  evaluate(t, &y);
  return y;
}

Trajectory Trajectory::until(double t) const {
  if (empty()) return *this;
  t = std::clamp(t, start_time(), end_time());
  Eigen::Index keep = 0;
  while (keep < size() && ts_(keep) < t) ++keep;
  Eigen::VectorXd y, yd, ydd;
  evaluate(t, &y, &yd, &ydd);
  Eigen::VectorXd ts(keep + 1);
  Eigen::MatrixXd ys(keep + 1, dims()), yds(keep + 1, dims()), ydds(keep + 1, dims());
  ts.head(keep) = ts_.head(keep);
  ys.topRows(keep) = ys_.topRows(keep);
  yds.topRows(keep) = yds_.topRows(keep);
  ydds.topRows(keep) = ydds_.topRows(keep);
  ts(keep) = t;
  ys.row(keep) = y.transpose();
  yds.row(keep) = yd.transpose();
  ydds.row(keep) = ydd.transpose();
  return Trajectory(ts, ys, yds, ydds, space_);
}

Trajectory Trajectory::resample(double dt) const {
  if (!(dt > 0.0) || !std::isfinite(dt)) {
    throw TrajectoryError("resample: time step " + format_value(dt) + " must be positive");
  }
  if (empty()) return *this;
  const double t0 = start_time(), t1 = end_time();
  const auto steps = static_cast<Eigen::Index>(std::ceil((t1 - t0) / dt - 1e-9));
  const Eigen::Index n = std::max<Eigen::Index>(steps, 0) + 1;
  Eigen::VectorXd ts(n);
  Eigen::MatrixXd ys(n, dims()), yds(n, dims()), ydds(n, dims());
  for (Eigen::Index i = 0; i < n; ++i) {
    ts(i) = (i + 1 == n) ? t1 : t0 + static_cast<double>(i) * dt;
    Eigen::VectorXd y, yd, ydd;
    evaluate(ts(i), &y, &yd, &ydd);
    ys.row(i) = y.transpose();
    yds.row(i) = yd.transpose();
    ydds.row(i) = ydd.transpose();
  }
  return Trajectory(std::move(ts), std::move(ys), std::move(yds), std::move(ydds), space_);
}

void Trajectory::append(const Trajectory& other) {
  if (other.empty()) return;
  if (empty()) {
    *this = other;
    return;
  }
  if (other.space_ != space_ || other.dims() != dims()) {
    throw TrajectoryError(std::string("append: cannot append a ") + space_name(other.space_) +
                          "-space trajectory of " + std::to_string(other.dims()) + " dims to a " +
                          space_name(space_) + "-space one of " + std::to_string(dims()));
  }
  const double shift = end_time() - other.start_time();
  Eigen::Index skip = 0;
  if ((other.ys_.row(0) - ys_.row(size() - 1)).norm() < 1e-12) skip = 1;
  const Eigen::Index extra = other.size() - skip;
  if (extra <= 0) return;
  // A sample whose time does not move forward (dropped duplicate aside) is nudged by a
  // microsecond so time stays strictly increasing; a different position then means a jump,
  // which the caller's validity checks see.
  const double nudge = skip ? 0.0 : 1e-6;
  const Eigen::Index n = size();
  ts_.conservativeResize(n + extra);
  ys_.conservativeResize(n + extra, Eigen::NoChange);
  yds_.conservativeResize(n + extra, Eigen::NoChange);
  ydds_.conservativeResize(n + extra, Eigen::NoChange);
  for (Eigen::Index i = 0; i < extra; ++i) {
    ts_(n + i) = other.ts_(skip + i) + shift + nudge;
    ys_.row(n + i) = other.ys_.row(skip + i);
    yds_.row(n + i) = other.yds_.row(skip + i);
    ydds_.row(n + i) = other.ydds_.row(skip + i);
  }
}

void Trajectory::shift_time(double dt) { ts_.array() += dt; }

double Trajectory::path_length() const {
  double length = 0.0;
  for (Eigen::Index i = 1; i < ys_.rows(); ++i) length += (ys_.row(i) - ys_.row(i - 1)).norm();
  return length;
}

std::string Trajectory::to_csv(const std::vector<std::string>& names) const {
  if (static_cast<int>(names.size()) != dims()) {
    throw TrajectoryError("to_csv: " + std::to_string(names.size()) + " column names for " +
                          std::to_string(dims()) + " dims");
  }
  std::ostringstream out;
  out << "t";
  for (const char* suffix : {"", "_d", "_dd"}) {
    for (const auto& name : names) out << ',' << name << suffix;
  }
  out << '\n' << std::setprecision(17);
  for (Eigen::Index i = 0; i < ts_.size(); ++i) {
    out << ts_(i);
    for (const Eigen::MatrixXd* m : {&ys_, &yds_, &ydds_}) {
      for (Eigen::Index j = 0; j < m->cols(); ++j) out << ',' << (*m)(i, j);
    }
    out << '\n';
  }
  return out.str();
}

void Trajectory::write_csv(const std::string& path, const std::vector<std::string>& names) const {
  if (static_cast<int>(names.size()) != dims()) {
    throw TrajectoryError("write_csv " + path + ": " + std::to_string(names.size()) +
                          " column names for " + std::to_string(dims()) + " dims");
  }
  try {
    write_atomically(path, to_csv(names));
  } catch (const std::runtime_error& e) {
    throw TrajectoryError("write_csv: " + std::string(e.what()));
  }
}

Trajectory Trajectory::read_csv(const std::string& path, Space space) {
  std::ifstream in(path);
  if (!in) throw TrajectoryError(path + ": cannot open trajectory file");
  std::string line;
  if (!getline_text(in, line)) throw TrajectoryError(path + ":1: empty file, expected a header");
  const auto split = [](const std::string& text) {
    std::vector<std::string> cells;
    std::stringstream ss(text);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    if (!text.empty() && text.back() == ',') cells.emplace_back();
    return cells;
  };
  const auto header = split(line);
  const int columns = static_cast<int>(header.size());
  if (columns < 2 || header[0] != "t") {
    throw TrajectoryError(path + ":1: header '" + line +
                          "', expected 't' followed by one column per dimension");
  }
  // Either positions only (1 + D columns) or positions, velocities, accelerations (1 + 3D).
  const bool with_derivatives = (columns - 1) % 3 == 0 && columns >= 4 &&
                                header.back().size() > 3 &&
                                header.back().compare(header.back().size() - 3, 3, "_dd") == 0;
  const int dims = with_derivatives ? (columns - 1) / 3 : columns - 1;
  std::vector<std::vector<double>> rows;
  int line_no = 1;
  while (getline_text(in, line)) {
    ++line_no;
    if (line.empty()) continue;
    const auto cells = split(line);
    if (static_cast<int>(cells.size()) != columns) {
      throw TrajectoryError(path + ":" + std::to_string(line_no) + ": " +
                            std::to_string(cells.size()) + " columns, expected " +
                            std::to_string(columns) + " as in the header");
    }
    std::vector<double> values(columns);
    for (int j = 0; j < columns; ++j) {
      size_t used = 0;
      double v = std::numeric_limits<double>::quiet_NaN();
      try {
        v = std::stod(cells[j], &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used == 0 || used != cells[j].size() || !std::isfinite(v)) {
        throw TrajectoryError(path + ":" + std::to_string(line_no) + ": column '" + header[j] +
                              "': value '" + cells[j] + "' is not a finite number");
      }
      values[j] = v;
    }
    if (!rows.empty() && !(values[0] > rows.back()[0])) {
      throw TrajectoryError(path + ":" + std::to_string(line_no) + ": time " + cells[0] +
                            " does not increase (previous " + format_value(rows.back()[0]) + ")");
    }
    rows.push_back(std::move(values));
  }
  if (rows.empty()) throw TrajectoryError(path + ": no samples after the header");
  const auto n = static_cast<Eigen::Index>(rows.size());
  Eigen::VectorXd ts(n);
  Eigen::MatrixXd ys(n, dims), yds = Eigen::MatrixXd::Zero(n, dims),
                               ydds = Eigen::MatrixXd::Zero(n, dims);
  for (Eigen::Index i = 0; i < n; ++i) {
    ts(i) = rows[i][0];
    for (int j = 0; j < dims; ++j) {
      ys(i, j) = rows[i][1 + j];
      if (with_derivatives) {
        yds(i, j) = rows[i][1 + dims + j];
        ydds(i, j) = rows[i][1 + 2 * dims + j];
      }
    }
  }
  if (!with_derivatives) return from_positions(std::move(ts), std::move(ys), space);
  return Trajectory(std::move(ts), std::move(ys), std::move(yds), std::move(ydds), space);
}

std::string Trajectory::to_json() const {
  nlohmann::json j;
  j["space"] = space_name(space_);
  j["t"] = std::vector<double>(ts_.data(), ts_.data() + ts_.size());
  const auto rows = [](const Eigen::MatrixXd& m) {
    std::vector<std::vector<double>> out(static_cast<size_t>(m.rows()));
    for (Eigen::Index i = 0; i < m.rows(); ++i) {
      for (Eigen::Index k = 0; k < m.cols(); ++k) out[i].push_back(m(i, k));
    }
    return out;
  };
  j["y"] = rows(ys_);
  j["yd"] = rows(yds_);
  j["ydd"] = rows(ydds_);
  return j.dump();
}

Trajectory Trajectory::from_json(const std::string& text, const std::string& source_name) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw TrajectoryError(source_name + ": not valid JSON: " + e.what());
  }
  const auto require = [&](const char* key) -> const nlohmann::json& {
    if (!j.is_object() || !j.contains(key)) {
      throw TrajectoryError(source_name + ": missing key '" + key + "'");
    }
    return j.at(key);
  };
  Space space = Space::kJoint;
  const auto& space_value = require("space");
  if (space_value == "task") {
    space = Space::kTask;
  } else if (space_value != "joint") {
    throw TrajectoryError(source_name + ": key 'space': got " + space_value.dump() +
                          ", expected \"joint\" or \"task\"");
  }
  try {
    const auto t = require("t").get<std::vector<double>>();
    const auto n = static_cast<Eigen::Index>(t.size());
    const auto matrix = [&](const char* key) {
      const auto rows = require(key).get<std::vector<std::vector<double>>>();
      if (static_cast<Eigen::Index>(rows.size()) != n) {
        throw TrajectoryError(source_name + ": key '" + key + "' has " +
                              std::to_string(rows.size()) + " rows, expected " + std::to_string(n) +
                              " (one per time stamp)");
      }
      const auto d = rows.empty() ? 0 : static_cast<Eigen::Index>(rows[0].size());
      Eigen::MatrixXd m(n, d);
      for (Eigen::Index i = 0; i < n; ++i) {
        if (static_cast<Eigen::Index>(rows[i].size()) != d) {
          throw TrajectoryError(source_name + ": key '" + key + "' row " + std::to_string(i) +
                                " has " + std::to_string(rows[i].size()) + " values, expected " +
                                std::to_string(d));
        }
        for (Eigen::Index k = 0; k < d; ++k) m(i, k) = rows[i][k];
      }
      return m;
    };
    Eigen::VectorXd ts = Eigen::Map<const Eigen::VectorXd>(t.data(), n);
    Trajectory traj;
    traj.ts_ = std::move(ts);
    traj.ys_ = matrix("y");
    traj.yds_ = matrix("yd");
    traj.ydds_ = matrix("ydd");
    traj.space_ = space;
    traj.validate(source_name);
    return traj;
  } catch (const nlohmann::json::exception& e) {
    throw TrajectoryError(source_name + ": wrong type: " + e.what());
  }
}

std::vector<std::string> joint_column_names() { return {"swing", "boom", "stick", "bucket"}; }
std::vector<std::string> task_column_names() { return {"x", "y", "z", "psi"}; }

void minimum_jerk(const Eigen::VectorXd& y0, const Eigen::VectorXd& y1, double duration, double t,
                  Eigen::VectorXd* y, Eigen::VectorXd* yd, Eigen::VectorXd* ydd) {
  const double s = duration > 0.0 ? std::clamp(t / duration, 0.0, 1.0) : 1.0;
  const double s2 = s * s, s3 = s2 * s, s4 = s3 * s, s5 = s4 * s;
  const Eigen::VectorXd delta = y1 - y0;
  if (y) *y = y0 + delta * (10 * s3 - 15 * s4 + 6 * s5);
  const double inside = (duration > 0.0 && t > 0.0 && t < duration) ? 1.0 : 0.0;
  if (yd) *yd = inside * delta * (30 * s2 - 60 * s3 + 30 * s4) / std::max(duration, 1e-300);
  if (ydd) {
    *ydd = inside * delta * (60 * s - 180 * s2 + 120 * s3) / std::max(duration * duration, 1e-300);
  }
}

}  // namespace backhoe
