#include "core/sim/dump_landing.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "core/sim/bucket_geometry.h"

namespace backhoe {
namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;
constexpr int kLateralParcels = 5;  // pour points across the inner width, per sample
constexpr int kThrowParcels = 3;    // throw speeds from 0 to the upper bound, per pour point

std::string num(double v, int precision = 2) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(precision) << v;
  return out.str();
}

// Area of the polygon `poly` (any orientation) on the side n.(p - p0) <= 0 of a line.
// *top: the highest point of that part's v coordinate (p0's when it is empty).
double area_below(const std::vector<Eigen::Vector2d>& poly, const Eigen::Vector2d& p0,
                  const Eigen::Vector2d& n, double* top) {
  std::vector<Eigen::Vector2d> clipped;
  const size_t count = poly.size();
  for (size_t i = 0; i < count; ++i) {
    const Eigen::Vector2d& a = poly[i];
    const Eigen::Vector2d& b = poly[(i + 1) % count];
    const double da = n.dot(a - p0), db = n.dot(b - p0);
    if (da <= 0.0) clipped.push_back(a);
    if ((da <= 0.0) != (db <= 0.0)) clipped.push_back(a + da / (da - db) * (b - a));
  }
  *top = p0.y();
  for (const Eigen::Vector2d& c : clipped) *top = std::max(*top, c.y());
  double twice = 0.0;
  for (size_t i = 0; i < clipped.size(); ++i) {
    const Eigen::Vector2d& a = clipped[i];
    const Eigen::Vector2d& b = clipped[(i + 1) % clipped.size()];
    twice += a.x() * b.y() - b.x() * a.y();
  }
  return 0.5 * std::abs(twice);
}

// The surface straight below p_W: the truck's bed floor within the bed's outline (when p_W is
// above it), else the terrain.
double surface_below(const Scene& scene, const Eigen::Vector3d& p_W) {
  if (scene.truck) {
    const Truck& t = *scene.truck;
    const Eigen::Vector3d p_K = t.X_WK.inverse() * p_W;
    const double floor_K = t.bed_floor_height_m;
    if (std::abs(p_K.x()) <= 0.5 * t.bed_length_m && std::abs(p_K.y()) <= 0.5 * t.bed_width_m &&
        p_K.z() >= floor_K) {
      return (t.X_WK * Eigen::Vector3d(p_K.x(), p_K.y(), floor_K)).z();
    }
  }
  return scene.terrain.height_at(p_W.x(), p_W.y());
}

// Weighted median of one coordinate of the landing points.
double weighted_median(std::vector<std::pair<double, double>> value_weight) {
  std::sort(value_weight.begin(), value_weight.end());
  double total = 0.0;
  for (const auto& vw : value_weight) total += vw.second;
  double acc = 0.0;
  for (const auto& vw : value_weight) {
    acc += vw.second;
    if (acc >= 0.5 * total) return vw.first;
  }
  return value_weight.empty() ? 0.0 : value_weight.back().first;
}

// The bucket at one joint sample, in the vertical plane of its profile (coordinates: along the
// horizontal `h` of the plane, up): the volume it holds, the rim the soil pours over and the
// soil's head above it.
struct BucketInPlane {
  double held_m3 = 0.0;
  Eigen::Vector2d rim_2d = Eigen::Vector2d::Zero();  ///< profile (e1, e2) coordinates of the rim
  Eigen::Vector3d h_W = Eigen::Vector3d::UnitX();    ///< the plane's horizontal, unit
  /// Height of the held soil's surface above the rim [m], and the horizontal direction over the
  /// rim, out of the bucket (W, unit).
  double head_m = 0.0;
  Eigen::Vector3d out_W = Eigen::Vector3d::UnitX();
};

BucketInPlane bucket_in_plane(const sim_internal::BucketGeometry& g, const Eigen::Isometry3d& X_WL,
                              double friction) {
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d h = (X_WL.linear() * g.axis_L).cross(up);
  // An axis nearly vertical (a bucket on its side) has no vertical profile plane: use e1.
  if (h.norm() < 1e-6) h = X_WL.linear() * g.e1_L;
  h.normalize();
  const auto in_plane = [&](const Eigen::Vector2d& uv) {
    const Eigen::Vector3d p_W = X_WL * g.point_L(uv.x(), uv.y(), 0.0);
    return Eigen::Vector2d(h.dot(p_W), p_W.z());
  };
  std::vector<Eigen::Vector2d> hull;
  for (const Eigen::Vector2d& c : g.hull) hull.push_back(in_plane(c));
  const Eigen::Vector2d edge = in_plane(g.cutting_edge_2d), back = in_plane(g.mouth_back_2d);
  BucketInPlane b;
  b.h_W = h;
  const bool over_edge = edge.y() <= back.y();
  b.rim_2d = over_edge ? g.cutting_edge_2d : g.mouth_back_2d;
  // The soil stands at up to its friction angle above the rim, rising into the bucket (towards
  // the mouth's other end): what lies above that line pours over the rim.
  const Eigen::Vector2d rim = over_edge ? edge : back, far = over_edge ? back : edge;
  const double into = far.x() >= rim.x() ? 1.0 : -1.0;
  const double repose = std::atan(friction);
  const Eigen::Vector2d surface_normal(-into * std::sin(repose), std::cos(repose));
  double top = rim.y();
  b.held_m3 = area_below(hull, rim, surface_normal, &top) * 2.0 * g.half_width_inner_m;
  b.head_m = top - rim.y();
  b.out_W = -into * h;
  return b;
}

constexpr double kGravity = 9.81;

// Velocity [m/s, W] of soil leaving over the rim at the most: horizontal, out over it, at the
// speed of a fall from the surface of the soil the bucket held before it poured (the head above
// the rim) without losses. The soil's flow loses some of it to friction: each pour point throws
// its soil at speeds from 0 (it creeps over the rim) to this bound, its landing region.
Eigen::Vector3d exit_velocity(const BucketInPlane& before, const BucketInPlane& now) {
  return std::sqrt(2.0 * kGravity * std::max(0.0, before.head_m)) * now.out_W;
}

// Where soil leaving p_W at v_W lands: its ballistic path down to the surface below it (the
// bed floor or the terrain), found by fixed-point iteration on the surface height.
Eigen::Vector3d ballistic_landing(const Scene& scene, const Eigen::Vector3d& p_W,
                                  const Eigen::Vector3d& v_W) {
  Eigen::Vector3d at = p_W;
  for (int it = 0; it < 8; ++it) {
    const double drop = p_W.z() - surface_below(scene, Eigen::Vector3d(at.x(), at.y(), p_W.z()));
    if (drop <= 0.0) break;
    // z(t) = z0 + vz t - g t^2 / 2 reaches the surface: the positive root.
    const double vz = v_W.z();
    const double t = (vz + std::sqrt(vz * vz + 2.0 * kGravity * drop)) / kGravity;
    at = p_W + t * v_W;
    at.z() = p_W.z() - drop;
  }
  at.z() = surface_below(scene, Eigen::Vector3d(at.x(), at.y(), p_W.z()));
  return at;
}

}  // namespace

DumpLanding predict_dump_landing(const Backhoe& robot, const Scene& scene,
                                 const std::vector<Eigen::Vector4d>& path_q, double fill_fraction,
                                 double friction) {
  if (path_q.empty()) throw std::invalid_argument("predict_dump_landing: the path has no samples");
  if (!(fill_fraction > 0.0 && fill_fraction <= 1.2)) {
    throw std::invalid_argument("predict_dump_landing: fill_fraction = " + num(fill_fraction, 3) +
                                ", expected a fraction of the struck volume in (0, 1.2]");
  }
  const sim_internal::BucketGeometry g = sim_internal::bucket_geometry(robot);
  DumpLanding out;
  double held = 0.0;
  BucketInPlane previous;
  for (size_t k = 0; k < path_q.size(); ++k) {
    const Eigen::Isometry3d X_WL =
        scene.robot.X_WB *
        robot.forward_kinematics(path_q[k])[static_cast<size_t>(LinkId::kBucket)];
    const BucketInPlane b = bucket_in_plane(g, X_WL, friction);
    const BucketInPlane before = previous;
    previous = b;
    if (k == 0) {
      held = out.load_m3 = std::min(fill_fraction * g.struck_volume_m3, b.held_m3);
      continue;
    }
    if (!(b.held_m3 < held) || out.load_m3 <= 0.0) continue;
    const double poured = (held - b.held_m3) / out.load_m3;
    held = b.held_m3;
    const double psi = robot.task_pose(path_q[k]).psi;
    const Eigen::Vector3d v_W = exit_velocity(before, b);
    for (int i = 0; i < kLateralParcels; ++i) {
      const double w = g.half_width_inner_m * (2.0 * i / (kLateralParcels - 1) - 1.0);
      for (int j = 0; j < kThrowParcels; ++j) {
        DumpParcel p;
        p.lip_W = X_WL * g.point_L(b.rim_2d.x(), b.rim_2d.y(), w);
        p.landing_W = ballistic_landing(scene, p.lip_W, v_W * (double(j) / (kThrowParcels - 1)));
        p.fraction = poured / (kLateralParcels * kThrowParcels);
        p.psi_rad = psi;
        p.sample = static_cast<int>(k);
        out.parcels.push_back(p);
      }
    }
  }
  out.retained_fraction = out.load_m3 > 0.0 ? held / out.load_m3 : 1.0;
  if (!out.parcels.empty()) {
    std::vector<std::pair<double, double>> xs, ys;
    for (const DumpParcel& p : out.parcels) {
      xs.emplace_back(p.landing_W.x(), p.fraction);
      ys.emplace_back(p.landing_W.y(), p.fraction);
    }
    const double x = weighted_median(xs), y = weighted_median(ys);
    out.median_landing_W = Eigen::Vector3d(x, y, surface_below(scene, Eigen::Vector3d(x, y, 1e9)));
    out.first_pour_psi_rad = out.parcels.front().psi_rad;
  }
  return out;
}

namespace {

// Steepest slope of the terrain at (x, y) [rad], by central differences over 2 cm.
double terrain_slope(const Terrain& terrain, double x, double y) {
  constexpr double d = 0.02;
  const double gx = (terrain.height_at(x + d, y) - terrain.height_at(x - d, y)) / (2 * d);
  const double gy = (terrain.height_at(x, y + d) - terrain.height_at(x, y - d)) / (2 * d);
  return std::atan(std::hypot(gx, gy));
}

DumpTargetVerdict heap_verdict(const Scene& scene, const Pile& pile, const DumpLanding& landing,
                               double friction, double particle_radius_m) {
  DumpTargetVerdict v;
  v.target = "heap '" + pile.name + "'";
  const double keep_radius = pile.radius_m - particle_radius_m;
  const double repose = std::atan(friction);
  for (const DumpParcel& p : landing.parcels) {
    const double r = (p.landing_W.head<2>() - pile.center_xy).norm();
    const bool rests = terrain_slope(scene.terrain, p.landing_W.x(), p.landing_W.y()) <= repose;
    if (r <= keep_radius && rests) v.on_target_fraction += p.fraction;
  }
  const Eigen::Vector3d& m = landing.median_landing_W;
  v.median_from_center_m = (m.head<2>() - pile.center_xy).norm();
  v.median_outside_m = std::max(0.0, v.median_from_center_m - pile.radius_m);
  const double slope = terrain_slope(scene.terrain, m.x(), m.y());
  v.median = "lands " + num(v.median_from_center_m) + " m from the heap's centre (" +
             num(pile.center_xy.x()) + ", " + num(pile.center_xy.y()) + ")";
  if (v.median_outside_m > 0.0) {
    v.median +=
        ", " + num(v.median_outside_m) + " m beyond its " + num(pile.radius_m) + " m radius";
  } else if (slope > repose) {
    v.median += ", inside its " + num(pile.radius_m) + " m radius on a " +
                num(slope * kRadToDeg, 0) + " deg flank, steeper than the soil's " +
                num(repose * kRadToDeg, 0) + " deg friction angle (it runs down off the heap)";
  } else {
    v.median += ", inside its " + num(pile.radius_m) + " m radius";
  }
  return v;
}

DumpTargetVerdict bed_verdict(const Truck& t, const DumpLanding& landing,
                              double particle_radius_m) {
  DumpTargetVerdict v;
  v.target = "truck '" + t.name + "' bed";
  const double hx = 0.5 * t.bed_length_m - t.wall_thickness_m - particle_radius_m;
  const double hy = 0.5 * t.bed_width_m - t.wall_thickness_m - particle_radius_m;
  const auto outside = [&](const Eigen::Vector3d& p_W) {
    const Eigen::Vector3d p_K = t.X_WK.inverse() * p_W;
    return Eigen::Vector2d(std::max(0.0, std::abs(p_K.x()) - hx),
                           std::max(0.0, std::abs(p_K.y()) - hy))
        .norm();
  };
  for (const DumpParcel& p : landing.parcels) {
    const Eigen::Vector3d p_K = t.X_WK.inverse() * p.landing_W;
    const bool on_floor = p_K.z() >= t.bed_floor_height_m - 1e-6;
    if (on_floor && outside(p.landing_W) == 0.0) v.on_target_fraction += p.fraction;
  }
  const Eigen::Vector3d& m = landing.median_landing_W;
  const Eigen::Vector3d m_K = t.X_WK.inverse() * m;
  v.median_from_center_m = m_K.head<2>().norm();
  v.median_outside_m = outside(m);
  v.median = "lands " + num(v.median_from_center_m) + " m from the bed's centre";
  v.median += v.median_outside_m > 0.0
                  ? ", " + num(v.median_outside_m) + " m outside its inner walls (" +
                        num(2 * hx, 2) + " x " + num(2 * hy, 2) + " m less a particle radius)"
                  : ", inside its walls";
  return v;
}

}  // namespace

DumpTargetVerdict dump_target_verdict(const Scene& scene, const std::string& pile,
                                      const DumpLanding& landing, double friction,
                                      double particle_radius_m) {
  if (!pile.empty()) {
    for (const Pile& p : scene.terrain.piles) {
      if (p.name == pile) return heap_verdict(scene, p, landing, friction, particle_radius_m);
    }
    throw std::invalid_argument("dump target '" + pile + "' of scene '" + scene.name +
                                "': no pile of that name");
  }
  if (!scene.truck) {
    throw std::invalid_argument("scene '" + scene.name +
                                "': a dump not anchored on a pile needs a truck to dump into");
  }
  return bed_verdict(*scene.truck, landing, particle_radius_m);
}

}  // namespace backhoe
