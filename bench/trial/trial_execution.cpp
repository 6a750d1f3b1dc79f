#include "bench/trial/trial_execution.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include "bench/trial/report_volume.h"
#include "core/constraints/constraint_set.h"
#include "core/io/atomic_write.h"

namespace fs = std::filesystem;

namespace backhoe {
namespace {

PhaseKind phase_kind(const std::string& text, const std::string& where) {
  for (const PhaseKind k :
       {PhaseKind::kDig, PhaseKind::kCarry, PhaseKind::kDump, PhaseKind::kReturn}) {
    if (text == to_string(k)) return k;
  }
  throw std::invalid_argument(where + ": kind '" + text + "', expected dig, carry, dump or return");
}

}  // namespace

std::vector<ExecutionPhase> execution_phases(const Scene& scene, const std::string& task,
                                             const std::vector<PhaseResult>& records,
                                             const std::string& source) {
  const auto spec = std::find_if(scene.tasks.begin(), scene.tasks.end(),
                                 [&](const TaskSpec& t) { return t.name == task; });
  std::vector<ExecutionPhase> phases;
  double t = 0.0;
  for (size_t i = 0; i < records.size(); ++i) {
    const PhaseResult& r = records[i];
    const std::string where = source + ": phases[" + std::to_string(i) + "]";
    if (!r.planned) {
      throw std::invalid_argument(where + " (" + r.name +
                                  "): not planned; expected a trial whose every phase was planned");
    }
    ExecutionPhase p;
    p.name = r.name.empty() ? "phase" + std::to_string(i) : r.name;
    p.kind = phase_kind(r.kind, where);
    p.loaded = r.loaded;
    if (!(r.duration_s >= 0.0) || !std::isfinite(r.duration_s)) {
      throw std::invalid_argument(where + ": duration_s " + std::to_string(r.duration_s) +
                                  ", expected a finite number >= 0");
    }
    const ConstraintSet set = ConstraintSet::from_scene(scene, r.constraints, p.loaded);
    if (set.bucket_angle) {
      p.band_psi_ref_tol_rad =
          std::make_pair(set.bucket_angle->psi_ref_rad, set.bucket_angle->tolerance_rad);
    }
    p.bucket_terrain_allowed = p.kind == PhaseKind::kDig;
    if (p.kind == PhaseKind::kDump && spec != scene.tasks.end()) {
      for (const PhaseSpec& ps : spec->phases) {
        if (ps.name == r.name) p.deliver_to = delivery_target(scene, ps);
      }
    }
    p.t_start_s = t;
    t += r.duration_s;
    p.t_end_s = t;
    phases.push_back(p);
  }
  return phases;
}

namespace {

// Delivered volume per hour of cycle [m^3/h]; 0 without a cycle.
double productivity_m3_h(double delivered_m3, double cycle_s) {
  return cycle_s > 0.0 ? delivered_m3 / (cycle_s / 3600.0) : 0.0;
}

}  // namespace

void count_scan_in_cycle(double scan_time_s, TrialExecution* e) {
  if (!(scan_time_s > 0.0)) return;
  e->cycle_time_s += scan_time_s;
  e->productivity_m3_h = productivity_m3_h(e->delivered_volume_m3, e->cycle_time_s);
}

TrialExecution trial_execution(const ExecutionResult& result, const SimSettings& settings,
                               uint64_t seed) {
  const ExecutionReport& report = result.report;
  TrialExecution e;
  e.spill_fraction = report.spill_fraction;
  e.delivered_fraction = report.delivered_fraction;
  e.fill_factor = std::isfinite(report.fill_factor) ? report.fill_factor : 0.0;
  e.cut_volume_m3 = report_volume::cut(report);
  e.in_bucket_volume_m3 = report_volume::in_bucket(report);
  e.spilled_volume_m3 = report_volume::spilled(report);
  e.delivered_volume_m3 = report_volume::delivered(report);
  e.left_volume_m3 = report_volume::left(report);
  e.productivity_m3_h = productivity_m3_h(e.delivered_volume_m3, report.cycle_time_s);
  e.max_tilt_violation_rad = report.max_tilt_violation_rad;
  e.tilt_violation_integral_rad_s = report.tilt_violation_integral_rad_s;
  e.tracking_rms_rad = report.tracking_rms_rad;
  e.tracking_max_rad = report.tracking_max_rad;
  e.tracking_max_joint_rad = report.tracking_max_joint_rad;
  e.tracking_max_time_s = report.tracking_max_time_s;
  e.saturation_fraction = report.saturation_fraction;
  e.peak_torque_ratio = report.peak_torque_ratio;
  e.cycle_time_s = report.cycle_time_s;
  e.energy_j = report.energy_j;
  e.min_clearance_m = report.min_clearance_m;
  e.executed_collision = report.executed_collision;
  const auto failure = parse_trial_failure(to_string(report.failure));
  if (!failure) {
    throw std::logic_error(std::string("core/sim failure mode '") + to_string(report.failure) +
                           "' is not in the trial failure taxonomy (bench/trial/trial_result.h)");
  }
  e.failure = *failure;
  for (const SimContact& c : report.contacts) {
    e.contacts.push_back({c.t_s, c.robot_link, c.other, c.p_W, c.depth_m});
  }
  e.particle_count = report.particle_count;
  e.soil_start = report.soil_start;
  e.pile_particle_count = report.pile_particle_count;
  e.dig_site = report.dig_site;
  e.particle_radius_m = report.particle_radius_m;
  e.simulated_time_s = report.simulated_time_s;
  e.steps = report.steps;
  e.seed = seed;
  e.time_step_s = settings.time_step_s;
  e.solver_iterations = settings.solver_iterations;
  e.hydraulics = settings.hydraulics.enabled;
  e.wall_time_s = result.wall_time_s;
  const ExecutionProfile& p = result.profile;
  e.cpu_time_s = p.execution_s();
  e.real_time_factor = e.cpu_time_s > 0.0 ? report.simulated_time_s / e.cpu_time_s : 0.0;
  e.cpu_profile_s = {{"setup", p.setup_s},
                     {"physics", p.physics_s},
                     {"soil", p.soil_s},
                     {"control", p.control_s},
                     {"contacts", p.contacts_s},
                     {"clearance", p.clearance_s},
                     {"particles", p.particles_s},
                     {"loop", p.loop_s},
                     {"clearance_queries", p.clearance_queries},
                     {"clearance_skipped", p.clearance_skipped}};
  return e;
}

void write_execution_files(const fs::path& dir, const ExecutionResult& result) {
  result.executed.write_csv((dir / "executed.csv").string(), joint_column_names());
  std::ostringstream csv;
  csv << "t,id,x,y,z,state\n" << std::setprecision(7);
  for (const ParticleFrame& f : result.particles) {
    for (size_t i = 0; i < f.p_W.size(); ++i) {
      csv << f.t_s << ',' << (f.id.empty() ? static_cast<int>(i) : f.id[i]) << ',' << f.p_W[i].x()
          << ',' << f.p_W[i].y() << ',' << f.p_W[i].z() << ','
          << to_string(static_cast<ParticleState>(f.state[i])) << '\n';
    }
  }
  write_atomically(dir / "particles.csv", csv.str());
}

std::string execution_summary_line(const TrialExecution& r) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(3) << "executed in Bullet (" << r.particle_count
     << " soil particles): spill " << r.spill_fraction << ", delivered " << r.delivered_fraction
     << ", max tilt violation " << r.max_tilt_violation_rad * 180.0 / M_PI << " deg, tracking rms "
     << r.tracking_rms_rad << " rad (max " << r.tracking_max_rad << "), cycle time "
     << std::setprecision(2) << r.cycle_time_s << " s, energy " << std::setprecision(0)
     << r.energy_j / 1000.0 << " kJ, contacts " << r.contacts.size() << ", failure "
     << to_string(r.failure);
  return os.str();
}

}  // namespace backhoe
