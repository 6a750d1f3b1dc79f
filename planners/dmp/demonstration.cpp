#include "planners/dmp/demonstration.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <random>
#include <sstream>

#include "core/control/time_parameterization.h"
#include "core/io/atomic_write.h"
#include "core/io/text.h"
#include "core/scene/seed.h"
#include "planners/task_sequencer.h"

namespace backhoe {
namespace {

namespace fs = std::filesystem;

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) out.push_back(trim(cell));
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

bool parse_double(const std::string& s, double* value) {
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  *value = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && errno == 0;
}

const char* kColumns[] = {"t", "swing", "boom", "stick", "bucket"};

}  // namespace

Demonstration read_joint_log(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw DemonstrationError(path + ": cannot open");
  Demonstration demo;
  demo.file = path;
  std::vector<double> ts;
  std::vector<Eigen::Vector4d> qs;
  std::string line;
  int line_no = 0, row = 0;
  bool header_seen = false;
  while (getline_text(in, line)) {
    ++line_no;
    const std::string t = trim(line);
    if (t.empty()) continue;
    if (t[0] == '#') {
      const auto colon = t.find(':');
      // The banner write_joint_log puts first names the format; it is not a meta entry (kept as
      // one, a read -> write -> read round trip would not give back the same meta).
      const std::string key = colon == std::string::npos ? "" : trim(t.substr(1, colon - 1));
      if (colon != std::string::npos && key != "backhoe-bench joint log (format 1)") {
        demo.meta[key] = trim(t.substr(colon + 1));
      }
      continue;
    }
    const std::vector<std::string> cells = split(t);
    const std::string where = path + ": line " + std::to_string(line_no);
    double first = 0.0;
    if (!header_seen && row == 0 && !cells.empty() && !parse_double(cells[0], &first)) {
      header_seen = true;  // a header row: t,swing,boom,stick,bucket
      if (cells.size() != 5) {
        throw DemonstrationError(where + " (header): " + std::to_string(cells.size()) +
                                 " columns, expected 5 (t,swing,boom,stick,bucket)");
      }
      continue;
    }
    ++row;
    const std::string where_row = where + " (row " + std::to_string(row) + ")";
    if (cells.size() != 5) {
      throw DemonstrationError(where_row + ": " + std::to_string(cells.size()) +
                               " columns, expected 5 (t,swing,boom,stick,bucket)");
    }
    double v[5];
    for (int c = 0; c < 5; ++c) {
      if (!parse_double(cells[c], &v[c])) {
        throw DemonstrationError(where_row + ": column '" + kColumns[c] + "': '" + cells[c] +
                                 "' is not a number");
      }
      if (!std::isfinite(v[c])) {
        throw DemonstrationError(where_row + ": column '" + kColumns[c] + "': '" + cells[c] +
                                 "' is not finite (NaN or infinite)");
      }
    }
    if (!ts.empty() && !(v[0] > ts.back())) {
      std::ostringstream os;
      os << std::setprecision(10) << where_row << ": time " << v[0]
         << " s does not increase (previous row " << ts.back() << " s)";
      throw DemonstrationError(os.str());
    }
    ts.push_back(v[0]);
    qs.emplace_back(v[1], v[2], v[3], v[4]);
  }
  if (static_cast<int>(ts.size()) < kMinDemonstrationSamples) {
    throw DemonstrationError(path + ": " + std::to_string(ts.size()) +
                             " samples, expected at least " +
                             std::to_string(kMinDemonstrationSamples));
  }
  const auto n = static_cast<Eigen::Index>(ts.size());
  Eigen::VectorXd times(n);
  Eigen::MatrixXd positions(n, kNumJoints);
  for (Eigen::Index i = 0; i < n; ++i) {
    times(i) = ts[static_cast<size_t>(i)];
    positions.row(i) = qs[static_cast<size_t>(i)].transpose();
  }
  demo.joints = Trajectory::from_positions(std::move(times), std::move(positions));
  // Skill and task from the header, else from the file name <task>_<skill>_<n>.csv.
  const std::string stem = fs::path(path).stem().string();
  if (demo.meta.count("skill")) {
    demo.skill = demo.meta["skill"];
  } else {
    const auto last = stem.rfind('_');
    const auto prev = last == std::string::npos ? std::string::npos : stem.rfind('_', last - 1);
    if (prev != std::string::npos) demo.skill = stem.substr(prev + 1, last - prev - 1);
  }
  if (demo.meta.count("task")) demo.task = demo.meta["task"];
  static const std::vector<std::string> kinds = {"dig", "carry", "dump", "return"};
  if (std::find(kinds.begin(), kinds.end(), demo.skill) == kinds.end()) {
    throw DemonstrationError(path + ": skill '" + demo.skill +
                             "': expected dig, carry, dump or return (a '# skill:' line or a "
                             "file name <task>_<skill>_<n>.csv)");
  }
  return demo;
}

void write_joint_log(const std::string& path, const Demonstration& demo) {
  std::ostringstream out;
  out << "# backhoe-bench joint log (format 1): time [s], joint angles [rad]\n";
  for (const auto& [k, v] : demo.meta) out << "# " << k << ": " << v << "\n";
  // 17 significant digits: a log read back gives the same doubles (read_joint_log round trip).
  out << "t,swing,boom,stick,bucket\n" << std::setprecision(17);
  for (int i = 0; i < demo.joints.size(); ++i) {
    out << demo.joints.ts()(i);
    for (int j = 0; j < kNumJoints; ++j) out << "," << demo.joints.ys()(i, j);
    out << "\n";
  }
  try {
    write_atomically(path, out.str());
  } catch (const std::runtime_error& e) {
    throw DemonstrationError(e.what());
  }
}

std::vector<Demonstration> load_demonstrations(const std::string& dir) {
  std::error_code ec;
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (entry.path().extension() == ".csv") files.push_back(entry.path());
  }
  if (ec) throw DemonstrationError(dir + ": cannot list demonstrations: " + ec.message());
  std::sort(files.begin(), files.end());
  std::vector<Demonstration> demos;
  for (const fs::path& f : files) demos.push_back(read_joint_log(f.string()));
  return demos;
}

std::vector<std::string> task_coordinate_names(const std::string& space) {
  if (space == "cartesian") return {"x", "y", "z", "psi"};
  return {"r", "theta", "z", "psi"};
}

std::vector<std::string> task_coordinate_units(const std::string& space) {
  if (space == "cartesian") return {"m", "m", "m", "rad"};
  return {"m", "rad", "m", "rad"};
}

Trajectory joints_to_task(const Backhoe& robot, const std::string& space,
                          const Trajectory& joints) {
  const int n = joints.size();
  Eigen::MatrixXd ys(n, 4);
  for (int i = 0; i < n; ++i) {
    Eigen::Vector4d y =
        to_task_coordinates(robot, space, robot.task_pose(joints.ys().row(i).transpose()));
    if (i > 0) {
      for (int k : {1, 3}) {
        if (space == "cartesian" && k == 1) continue;
        y(k) = ys(i - 1, k) + wrap_angle(y(k) - ys(i - 1, k));
      }
    }
    ys.row(i) = y.transpose();
  }
  return Trajectory::from_positions(joints.ts(), std::move(ys), Trajectory::Space::kTask);
}

Trajectory low_pass(const Trajectory& trajectory, double sigma_s) {
  if (!(sigma_s > 0.0) || trajectory.size() < 3) return trajectory;
  const Eigen::VectorXd& t = trajectory.ts();
  const Eigen::MatrixXd& y = trajectory.ys();
  const Eigen::Index n = t.size();
  const double t0 = t(0), t1 = t(n - 1), reach = 3.0 * sigma_s;
  Eigen::MatrixXd out(n, y.cols());
  for (Eigen::Index i = 0; i < n; ++i) {
    Eigen::RowVectorXd sum = Eigen::RowVectorXd::Zero(y.cols());
    double weights = 0.0;
    const auto add = [&](double tj, const Eigen::RowVectorXd& yj) {
      const double d = (tj - t(i)) / sigma_s;
      const double w = std::exp(-0.5 * d * d);
      sum += w * yj;
      weights += w;
    };
    for (Eigen::Index j = 0; j < n; ++j) {
      if (std::abs(t(j) - t(i)) <= reach) add(t(j), y.row(j));
      // Point reflections about the first and the last sample.
      if (j > 0 && t(i) - t0 + (t(j) - t0) <= reach) add(2 * t0 - t(j), 2 * y.row(0) - y.row(j));
      if (j < n - 1 && t1 - t(i) + (t1 - t(j)) <= reach) {
        add(2 * t1 - t(j), 2 * y.row(n - 1) - y.row(j));
      }
    }
    out.row(i) = sum / weights;
  }
  out.row(0) = y.row(0);
  out.row(n - 1) = y.row(n - 1);
  return Trajectory::from_positions(t, std::move(out), trajectory.space());
}

namespace {

// The operator's path through the way-points ys (task coordinates): one quintic Hermite segment
// per pair, passing every via point with the Catmull-Rom tangent of its neighbours (so the arm
// flows through it instead of stopping) and zero curvature, at rest at the ends. `per_segment`
// samples per segment, the last way-point included.
std::vector<Eigen::Vector4d> blended_path(const std::vector<Eigen::Vector4d>& ys, int per_segment) {
  const size_t n = ys.size();
  std::vector<Eigen::Vector4d> m(n, Eigen::Vector4d::Zero());
  for (size_t i = 1; i + 1 < n; ++i) m[i] = 0.5 * (ys[i + 1] - ys[i - 1]);
  std::vector<Eigen::Vector4d> out{ys.front()};
  for (size_t i = 0; i + 1 < n; ++i) {
    for (int k = 1; k <= per_segment; ++k) {
      const double u = static_cast<double>(k) / per_segment, u2 = u * u, u3 = u2 * u;
      const double u4 = u3 * u, u5 = u4 * u;
      const double h0 = 1 - 10 * u3 + 15 * u4 - 6 * u5, h1 = u - 6 * u3 + 8 * u4 - 3 * u5;
      const double h4 = -4 * u3 + 7 * u4 - 3 * u5, h5 = 10 * u3 - 15 * u4 + 6 * u5;
      out.push_back(h0 * ys[i] + h1 * m[i] + h4 * m[i + 1] + h5 * ys[i + 1]);
    }
  }
  return out;
}

}  // namespace

namespace {

// The operator's way-points of one phase after `from` (task coordinates of the previous
// way-point): its via points with the hand's variability, and the goal as given, each
// unwrapped next to the one before (through the IK from q_ref, which follows along).
std::vector<Eigen::Vector4d> phase_waypoints(const Backhoe& robot, const PhasePlan& phase,
                                             const Eigen::Vector4d& from, Eigen::Vector4d* q_ref,
                                             const DemoGeneratorOptions& options,
                                             std::mt19937_64* rng, const std::string& id) {
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<TaskPose> poses;
  for (TaskPose via : phase.via_B) {
    via.p += options.via_jitter_m * Eigen::Vector3d(normal(*rng), normal(*rng), normal(*rng));
    via.psi += options.via_jitter_rad * normal(*rng);
    poses.push_back(via);
  }
  poses.push_back(phase.goal_B);
  std::vector<Eigen::Vector4d> ys;
  Eigen::Vector4d previous = from;
  for (size_t i = 0; i < poses.size(); ++i) {
    const IkResult ik = robot.inverse_kinematics(poses[i], *q_ref);
    if (!ik.ok()) {
      throw DemonstrationError(id + ": way-point " + std::to_string(i + 1) + ": " + ik.message);
    }
    *q_ref = ik.q;
    Eigen::Vector4d y = to_task_coordinates(robot, "cylindrical", poses[i]);
    const Eigen::Vector4d yq = to_task_coordinates(robot, "cylindrical", robot.task_pose(ik.q));
    for (int c : {1, 3}) y(c) = previous(c) + wrap_angle(yq(c) - previous(c));
    ys.push_back(y);
    previous = y;
  }
  return ys;
}

// One phase of a demonstration: the timed piece's stretch [t0, t1] slowed by `slow`, a dump's
// shake after it, and the operator's tremor (faded in and out with sin^2, so the phase's ends are
// the path's), every sample through the IK from the one before and, with `world`, checked.
Trajectory sample_phase(const Backhoe& robot, const Trajectory& timed, double t0, double t1,
                        double slow, bool shake, const Eigen::Vector4d& q_start,
                        const PhasePlan& phase, const DemoGeneratorOptions& options,
                        std::mt19937_64* rng, const CollisionWorld* world, const std::string& id) {
  const std::string space = "cylindrical";
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const double shake_s = shake ? 2.0 : 0.0;
  const double move_s = (t1 - t0) * slow;
  const double total = move_s + shake_s;
  // Tremor: three sinusoids per coordinate (0.5 to 2.5 Hz).
  double freq[4][3], phase_rad[4][3];
  for (int c = 0; c < 4; ++c) {
    for (int m = 0; m < 3; ++m) {
      freq[c][m] = 0.5 + 2.0 * uniform(*rng);
      phase_rad[c][m] = 2.0 * M_PI * uniform(*rng);
    }
  }
  const int steps =
      std::max(kMinDemonstrationSamples, static_cast<int>(std::ceil(total / options.sample_dt_s)));
  Eigen::VectorXd ts(steps + 1);
  Eigen::MatrixXd qs(steps + 1, kNumJoints);
  Eigen::Vector4d q_prev = q_start;
  Eigen::Vector4d y_prev = to_task_coordinates(robot, space, robot.task_pose(q_start));
  for (int s = 0; s <= steps; ++s) {
    const double t = total * s / steps;
    Eigen::VectorXd q_path;
    timed.evaluate(t0 + std::min(t, move_s) / slow, &q_path);
    Eigen::Vector4d y = to_task_coordinates(robot, space, robot.task_pose(q_path));
    for (int c : {1, 3}) y(c) = y_prev(c) + wrap_angle(y(c) - y_prev(c));
    y_prev = y;
    if (shake && t > move_s) {
      // Three quick uncurl-curl strokes of 5 deg, towards less open (inside the limits).
      const double u = (t - move_s) / shake_s;
      y(3) -= 0.087 * std::pow(std::sin(3.0 * M_PI * u), 2) * std::sin(M_PI * u);
    }
    const double window = std::pow(std::sin(M_PI * t / total), 2);
    for (int c = 0; c < 4; ++c) {
      double tremor = 0.0;
      for (int m = 0; m < 3; ++m) {
        tremor += std::sin(2.0 * M_PI * freq[c][m] * t + phase_rad[c][m]) / 3.0;
      }
      const double amp = c == 3   ? options.tremor_rad
                         : c == 1 ? options.tremor_m / std::max(1.0, y(0))
                                  : options.tremor_m;
      y(c) += window * amp * tremor;
    }
    Eigen::Vector4d q = q_start;
    if (s > 0) {
      const IkResult ik = robot.inverse_kinematics(from_task_coordinates(robot, space, y), q_prev);
      if (!ik.ok()) {
        std::ostringstream os;
        os << id << ": sample at t=" << t << " s: " << ik.message;
        throw DemonstrationError(os.str());
      }
      q = ik.q;
    }
    if (world && !world->is_valid(q, phase.allow)) {
      std::ostringstream os;
      os << id << ": sample at t=" << t << " s collides (" << world->check(q, phase.allow).reason
         << "): give the phase via points around it";
      throw DemonstrationError(os.str());
    }
    ts(s) = t;
    qs.row(s) = q.transpose();
    q_prev = q;
  }
  return Trajectory::from_positions(std::move(ts), std::move(qs));
}

// One stroke from rest to rest of demonstration k: phases first..last through their via points
// and goals (the goals of all but the last passed moving), from q. *failed is the phase being
// made when a DemonstrationError is thrown.
std::vector<Demonstration> demonstrate_stroke(
    const Scene& scene, const Backhoe& robot, const TaskSequencer& sequencer,
    const std::string& prefix, int k, size_t first, size_t last, const Eigen::Vector4d& q_start,
    const std::function<bool(size_t)>& shakes, const Eigen::VectorXd& vmax,
    const Eigen::VectorXd& amax, const DemoGeneratorOptions& options, const CollisionWorld* world,
    size_t* failed) {
  constexpr int kPerSegment = 400;  // blended-path samples between two way-points
  const std::string space = "cylindrical";
  const std::vector<PhasePlan>& phases = sequencer.phases();
  std::vector<Eigen::Vector4d> ys{to_task_coordinates(robot, space, robot.task_pose(q_start))};
  std::vector<size_t> goal_at;  // way-point index of each phase's goal
  std::vector<std::string> ids;
  std::vector<std::mt19937_64> rngs;
  Eigen::Vector4d q_ref = q_start;
  for (size_t ph = first; ph <= last; ++ph) {
    *failed = ph;
    ids.push_back(prefix + "_" + phases[ph].spec.name + "_" + (k < 10 ? "0" : "") +
                  std::to_string(k));
    rngs.emplace_back(derive_seed(options.seed, "demo/" + ids.back()));
    const std::vector<Eigen::Vector4d> w =
        phase_waypoints(robot, phases[ph], ys.back(), &q_ref, options, &rngs.back(), ids.back());
    ys.insert(ys.end(), w.begin(), w.end());
    goal_at.push_back(ys.size() - 1);
  }
  // The blended path in joint space, timed as fast as the operator drives the machine
  // (operator_speed of the joint limits), then slowed by a seeded factor of the try.
  std::vector<Eigen::VectorXd> grid{q_start};
  const std::vector<Eigen::Vector4d> blended = blended_path(ys, kPerSegment);
  for (size_t i = 1; i < blended.size(); ++i) {
    const IkResult ik =
        robot.inverse_kinematics(from_task_coordinates(robot, space, blended[i]), grid.back());
    if (!ik.ok()) {
      // The phase whose way-points the sample lies between.
      const size_t wp = (i - 1) / kPerSegment + 1;
      *failed = first + static_cast<size_t>(std::lower_bound(goal_at.begin(), goal_at.end(), wp) -
                                            goal_at.begin());
      throw DemonstrationError(ids[*failed - first] +
                               ": the blended path through the way-points: " + ik.message);
    }
    grid.push_back(ik.q);
  }
  TimeParameterizationSettings timing;
  timing.sample_dt_s = options.sample_dt_s;
  std::vector<double> times;
  const Trajectory timed = time_optimal_parameterize_path(grid, vmax, amax, timing, {}, &times);
  std::normal_distribution<double> normal(0.0, 1.0);
  const double slow = 1.0 + std::abs(options.timing_variability * normal(rngs.front()));
  std::vector<Demonstration> out;
  Eigen::Vector4d q = q_start;
  double t0 = 0.0;
  for (size_t ph = first; ph <= last; ++ph) {
    *failed = ph;
    const size_t i = ph - first;
    const double t1 = times[goal_at[i] * kPerSegment];
    Demonstration demo;
    demo.file = ids[i] + ".csv";
    demo.skill = to_string(phases[ph].spec.kind);
    demo.task = sequencer.task_name();
    demo.meta["skill"] = demo.skill;
    demo.meta["task"] = demo.task;
    demo.meta["phase"] = phases[ph].spec.name;
    demo.meta["scene"] = fs::path(scene.source_path).filename().string();
    demo.meta["seed"] = std::to_string(options.seed);
    demo.meta["demonstration"] = std::to_string(k);
    demo.meta["generator"] = "backhoe-bench demo generate";
    demo.meta["robot"] = robot.name();
    demo.joints = sample_phase(robot, timed, t0, t1, slow, shakes(ph), q, phases[ph], options,
                               &rngs[i], world, ids[i]);
    q = demo.joints.ys().row(demo.joints.size() - 1).transpose();
    out.push_back(std::move(demo));
    t0 = t1;
  }
  return out;
}

}  // namespace

std::vector<Demonstration> generate_demonstrations(const Scene& scene, const Backhoe& robot,
                                                   const std::string& task_name,
                                                   const DemoGeneratorOptions& options,
                                                   const CollisionWorld* world) {
  const TaskSequencer sequencer(scene, robot, task_name);
  const std::vector<PhasePlan>& phases = sequencer.phases();
  const std::string space = "cylindrical";
  Eigen::VectorXd vmax(kNumJoints);
  for (int j = 0; j < kNumJoints; ++j) {
    vmax(j) = options.operator_speed * robot.limits()[j].velocity_rad_s;
  }
  const Eigen::VectorXd amax = options.operator_speed * robot.acceleration_limits(1.0);
  // A task of the same name on another site (cluttered_site's truck_loading) keeps its own
  // files: the site's name first.
  const std::string prefix = scene.name == sequencer.task_name()
                                 ? sequencer.task_name()
                                 : scene.name + "_" + sequencer.task_name();
  const auto shakes = [&](size_t ph) {
    return options.dump_shake && phases[ph].spec.kind == PhaseKind::kDump;
  };
  // The operator stops at the end of the task and for a dump's shake; with flow_phases every
  // other phase flows into the next one, unless flowing there cannot be done (a sample out of
  // reach or in collision): then the operator stops at that phase's goal instead.
  std::vector<bool> stops(phases.size());
  for (size_t ph = 0; ph < phases.size(); ++ph) {
    stops[ph] = !options.flow_phases || shakes(ph) || ph + 1 == phases.size();
  }
  std::vector<Demonstration> out;
  for (int k = 1; k <= options.count; ++k) {
    std::vector<bool> stop = stops;
    Eigen::Vector4d q = scene.robot.initial_q;
    for (size_t first = 0; first < phases.size();) {
      size_t last = first;
      while (!stop[last]) ++last;
      size_t failed = first;
      try {
        std::vector<Demonstration> piece =
            demonstrate_stroke(scene, robot, sequencer, prefix, k, first, last, q, shakes, vmax,
                               amax, options, world, &failed);
        q = piece.back().joints.ys().row(piece.back().joints.size() - 1).transpose();
        out.insert(out.end(), std::make_move_iterator(piece.begin()),
                   std::make_move_iterator(piece.end()));
        first = last + 1;
      } catch (const DemonstrationError&) {
        if (failed == first) throw;
        stop[failed - 1] = true;  // no flow into the phase that failed
      }
    }
  }
  return out;
}

}  // namespace backhoe
