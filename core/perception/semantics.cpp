#include "core/perception/semantics.h"

#include <pcl/ModelCoefficients.h>
#include <pcl/filters/extract_indices.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <utility>

namespace backhoe {

namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

Eigen::Vector3d to_eigen(const pcl::PointXYZ& p) { return {p.x, p.y, p.z}; }

// RANSAC plane perpendicular (horizontal plane) or parallel (vertical plane) to z.
std::optional<PlaneEstimate> fit_plane(const Cloud::ConstPtr& cloud, bool horizontal,
                                       const SemanticsSettings& s, pcl::PointIndices* inliers_out) {
  if (cloud->size() < 3) return std::nullopt;
  pcl::SACSegmentation<pcl::PointXYZ> seg;
  seg.setOptimizeCoefficients(true);
  seg.setModelType(horizontal ? pcl::SACMODEL_PERPENDICULAR_PLANE : pcl::SACMODEL_PARALLEL_PLANE);
  seg.setMethodType(pcl::SAC_RANSAC);
  seg.setAxis(Eigen::Vector3f::UnitZ());
  seg.setEpsAngle(s.plane_angle_rad);
  seg.setDistanceThreshold(s.plane_distance_m);
  seg.setMaxIterations(500);
  seg.setInputCloud(cloud);
  pcl::PointIndices inliers;
  pcl::ModelCoefficients coeff;
  // SACSegmentation is deterministic: its sample consensus model seeds its generator with a
  // constant unless setRandom(true).
  seg.setProbability(0.99);
  seg.segment(inliers, coeff);
  if (inliers.indices.size() < 3 || coeff.values.size() != 4) {
    return std::nullopt;
  }
  PlaneEstimate plane;
  Eigen::Vector3d n(coeff.values[0], coeff.values[1], coeff.values[2]);
  double d = coeff.values[3];
  const double len = n.norm();
  if (len == 0.0) return std::nullopt;
  n /= len;
  d /= len;
  if (horizontal && n.z() < 0.0) {
    n = -n;
    d = -d;
  }
  plane.normal = n;
  plane.offset = d;
  plane.inliers = inliers.indices.size();
  for (int i : inliers.indices) plane.centroid_W += to_eigen((*cloud)[static_cast<size_t>(i)]);
  plane.centroid_W /= static_cast<double>(plane.inliers);
  if (inliers_out) *inliers_out = inliers;
  return plane;
}

std::vector<pcl::PointIndices> clusters(const Cloud::ConstPtr& cloud, const SemanticsSettings& s) {
  std::vector<pcl::PointIndices> out;
  if (cloud->empty()) return out;
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
  tree->setInputCloud(cloud);
  pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
  ec.setClusterTolerance(s.cluster_tolerance_m);
  ec.setMinClusterSize(s.min_cluster_points);
  ec.setMaxClusterSize(std::numeric_limits<int>::max());
  ec.setSearchMethod(tree);
  ec.setInputCloud(cloud);
  ec.extract(out);
  return out;
}

Cloud::Ptr subset(const Cloud& cloud, const std::vector<int>& indices) {
  Cloud::Ptr out(new Cloud);
  out->reserve(indices.size());
  for (int i : indices) out->push_back(cloud[static_cast<size_t>(i)]);
  return out;
}

Eigen::Vector3d centroid(const Cloud& cloud) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : cloud) c += to_eigen(p);
  return cloud.empty() ? c : c / static_cast<double>(cloud.size());
}

// Index of the cluster whose centroid is horizontally closest to xy, within radius.
int closest_cluster(const Cloud& cloud, const std::vector<pcl::PointIndices>& cl,
                    const Eigen::Vector2d& xy, double radius) {
  int best = -1;
  double best_d = radius;
  for (size_t i = 0; i < cl.size(); ++i) {
    // Distance from xy to the cluster's nearest point: big clusters (a truck) have centroids far
    // from any one anchor.
    double d = std::numeric_limits<double>::infinity();
    for (int k : cl[i].indices) {
      d = std::min(d, (to_eigen(cloud[static_cast<size_t>(k)]).head<2>() - xy).norm());
    }
    if (d <= best_d) {
      best_d = d;
      best = static_cast<int>(i);
    }
  }
  return best;
}

}  // namespace

namespace {

std::string metres(double v) {
  std::ostringstream os;
  os << v << " m";
  return os.str();
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

// The ground plane's height at (x, y) and a point's height above it along z.
double ground_z(const PlaneEstimate& g, double x, double y) {
  return -(g.offset + g.normal.x() * x + g.normal.y() * y) / g.normal.z();
}
double height_above(const PlaneEstimate& g, const Eigen::Vector3d& p) {
  return p.z() - ground_z(g, p.x(), p.y());
}

// The apex of a concave quadric h = c0 + c1 x + c2 y + c3 x^2 + c4 xy + c5 y^2 fitted (least
// squares, twice, the second time without the points beyond 3 RMS) to points (x, y, h) given
// relative to `origin`. Empty when the fit is not a cap (not concave) or its apex lies outside
// the points' footprint grown by `margin`.
std::optional<Eigen::Vector3d> quadric_apex(const std::vector<Eigen::Vector3d>& pts,
                                            double margin) {
  std::vector<bool> use(pts.size(), true);
  Eigen::Matrix<double, 6, 1> c = Eigen::Matrix<double, 6, 1>::Zero();
  for (int pass = 0; pass < 2; ++pass) {
    const long n = std::count(use.begin(), use.end(), true);
    if (n < 12) return std::nullopt;
    Eigen::MatrixXd A(n, 6);
    Eigen::VectorXd b(n);
    long row = 0;
    for (size_t i = 0; i < pts.size(); ++i) {
      if (!use[i]) continue;
      const double x = pts[i].x(), y = pts[i].y();
      A.row(row) << 1.0, x, y, x * x, x * y, y * y;
      b(row++) = pts[i].z();
    }
    c = A.colPivHouseholderQr().solve(b);
    const Eigen::VectorXd r = A * c - b;
    const double rms = std::sqrt(r.squaredNorm() / static_cast<double>(n));
    row = 0;
    for (size_t i = 0; i < pts.size(); ++i) {
      if (use[i]) use[i] = std::abs(r(row++)) <= 3.0 * rms;
    }
  }
  Eigen::Matrix2d H;
  H << 2.0 * c(3), c(4), c(4), 2.0 * c(5);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(H);
  if (!(eig.eigenvalues().maxCoeff() < 0.0)) return std::nullopt;
  const Eigen::Vector2d xy = -H.inverse() * Eigen::Vector2d(c(1), c(2));
  Eigen::AlignedBox2d box;
  for (const Eigen::Vector3d& p : pts) box.extend(Eigen::Vector2d(p.head<2>()));
  box.extend(Eigen::Vector2d(box.min() - Eigen::Vector2d::Constant(margin)));
  box.extend(Eigen::Vector2d(box.max() + Eigen::Vector2d::Constant(margin)));
  if (!box.contains(xy)) return std::nullopt;
  const double h = c(0) + c(1) * xy.x() + c(2) * xy.y() + c(3) * xy.x() * xy.x() +
                   c(4) * xy.x() * xy.y() + c(5) * xy.y() * xy.y();
  return Eigen::Vector3d(xy.x(), xy.y(), h);
}

// A pile: the cluster above the ground nearest the pile's top anchor. Its top is the apex of a
// concave quadric fitted to its cap (the points above half its height over the ground): a mound
// is quadratic about its apex, and the fit finds the apex from a partial view (the side of the
// pile facing the machine) where the highest point seen does not. Where no cap fits, the
// centroid of the points within 10 cm of the 98th percentile of height, with a warning.
void estimate_pile(const Scene& scene, const PlaneEstimate& g, const Cloud& above,
                   const std::vector<pcl::PointIndices>& above_clusters, const SemanticsSettings& s,
                   TerrainFeatureEstimate* out, std::vector<std::string>* warnings) {
  TerrainFeatureEstimate& est = *out;
  const Eigen::Vector3d top = scene.anchor_point(est.name + ".top");
  const int i = closest_cluster(above, above_clusters, top.head<2>(), s.search_radius_m);
  if (i < 0) {
    warnings->push_back("semantics: pile '" + est.name + "': nothing above the ground within " +
                        metres(s.search_radius_m) + " of where the scene file has it");
    return;
  }
  const Cloud::Ptr pile = subset(above, above_clusters[static_cast<size_t>(i)].indices);
  std::vector<double> h;
  for (const auto& p : *pile) h.push_back(height_above(g, to_eigen(p)));
  const double h_top = percentile(h, 0.98);
  // The cap, relative to its mean xy (conditioning of the quadratic terms).
  std::vector<Eigen::Vector3d> cap;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (size_t k = 0; k < pile->size(); ++k) {
    if (h[k] < 0.5 * h_top) continue;
    cap.emplace_back((*pile)[k].x, (*pile)[k].y, h[k]);
    mean += cap.back().head<2>();
  }
  if (!cap.empty()) mean /= static_cast<double>(cap.size());
  for (Eigen::Vector3d& p : cap) p.head<2>() -= mean;
  const std::optional<Eigen::Vector3d> apex = quadric_apex(cap, 0.5);
  est.found = true;
  est.points = pile->size();
  if (apex) {
    const Eigen::Vector2d xy = apex->head<2>() + mean;
    est.point_W = Eigen::Vector3d(xy.x(), xy.y(), ground_z(g, xy.x(), xy.y()) + apex->z());
  } else {
    warnings->push_back("semantics: pile '" + est.name +
                        "': no cap fits its points, its top is the centroid of its highest ones");
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    int count = 0;
    for (size_t k = 0; k < pile->size(); ++k) {
      if (h[k] >= h_top - 0.1) {
        sum += to_eigen((*pile)[k]);
        ++count;
      }
    }
    est.point_W = sum / std::max(count, 1);
    est.point_W.z() = ground_z(g, est.point_W.x(), est.point_W.y()) + h_top;
  }
  est.error_m = (est.point_W - top).norm();
}

// Vertical planes, extracted one after another (largest first) from the truck's points; the
// first one's inliers are returned in `first_inliers`.
std::vector<PlaneEstimate> vertical_planes(const Cloud::Ptr& points, const SemanticsSettings& s,
                                           Cloud* first_inliers) {
  std::vector<PlaneEstimate> walls;
  Cloud::Ptr rest = points;
  for (int w = 0; w < 5 && rest->size() >= static_cast<size_t>(s.min_cluster_points); ++w) {
    pcl::PointIndices inl;
    const std::optional<PlaneEstimate> wall = fit_plane(rest, false, s, &inl);
    if (!wall || wall->inliers < static_cast<size_t>(s.min_cluster_points)) break;
    walls.push_back(*wall);
    if (w == 0) *first_inliers = *subset(*rest, inl.indices);
    pcl::ExtractIndices<pcl::PointXYZ> extract;
    extract.setInputCloud(rest);
    extract.setIndices(pcl::PointIndices::ConstPtr(new pcl::PointIndices(inl)));
    extract.setNegative(true);
    Cloud::Ptr next(new Cloud);
    extract.filter(*next);
    rest = next;
  }
  return walls;
}

// The trench's footprint along its axis: the gap in the ground points along the axis line around
// the trench's points (axial coordinates s relative to the cluster, the line's band |l - l_c| <
// band). Each end is the ground point nearest the trench on that side; where none is seen, the
// extreme of the trench's own points on that side.
std::pair<double, double> trench_extent(const std::vector<Eigen::Vector2d>& ground_sl,
                                        const std::vector<double>& trench_s, double l_c,
                                        double band) {
  const double s_mid = percentile(trench_s, 0.5);
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector2d& sl : ground_sl) {
    if (std::abs(sl.y() - l_c) >= band) continue;
    if (sl.x() < s_mid) lo = std::max(lo, sl.x());
    if (sl.x() > s_mid) hi = std::min(hi, sl.x());
  }
  const double t_lo = percentile(trench_s, 0.0), t_hi = percentile(trench_s, 1.0);
  // A ground point beyond the trench's own points is the next edge; one inside them (a wall's
  // top, within feature height of the ground) is kept only up to the trench's extreme.
  if (!std::isfinite(lo) || lo < t_lo - 1.0) lo = t_lo;
  if (!std::isfinite(hi) || hi > t_hi + 1.0) hi = t_hi;
  return {lo, hi};
}

// A trench: the cluster below the ground nearest its center anchor. Its axis is the principal
// horizontal direction of its points, its width their lateral extent, its length the gap in the
// ground along the axis (the walls facing the machine are seen, the ones facing away are not,
// so the points alone would put the centre too far out), its floor a horizontal plane through
// its points (or their 5th percentile of height when no plane fits).
void estimate_trench(const Scene& scene, const Cloud& ground_pts, const Cloud& below,
                     const std::vector<pcl::PointIndices>& below_clusters,
                     const SemanticsSettings& s, TerrainFeatureEstimate* out,
                     std::vector<PerceivedAnchor>* anchors, std::vector<std::string>* warnings) {
  TerrainFeatureEstimate& est = *out;
  const Eigen::Vector3d center = scene.anchor_point(est.name + ".center");
  const int i = closest_cluster(below, below_clusters, center.head<2>(), s.search_radius_m);
  if (i < 0) {
    warnings->push_back("semantics: trench '" + est.name + "': nothing below the ground within " +
                        metres(s.search_radius_m) + " of where the scene file has it");
    return;
  }
  const Cloud::Ptr trench = subset(below, below_clusters[static_cast<size_t>(i)].indices);
  const Eigen::Vector3d c0 = centroid(*trench);
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const auto& p : *trench) {
    const Eigen::Vector2d d = to_eigen(p).head<2>() - c0.head<2>();
    cov += d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
  Eigen::Vector2d a = eig.eigenvectors().col(1);  // the largest eigenvalue's
  // The principal direction leans towards the part seen best; a side wall (a vertical plane
  // within 30 deg of it) gives the axis itself.
  Cloud face_pts;
  for (const PlaneEstimate& wall : vertical_planes(trench, s, &face_pts)) {
    const Eigen::Vector2d along(-wall.normal.y(), wall.normal.x());
    if (along.norm() > 1e-6 && std::abs(along.normalized().dot(a)) > std::cos(M_PI / 6)) {
      a = along.normalized();
      break;
    }
  }
  // The scene names the ends: "start" is the end its start point is on.
  const Trench& spec = *std::find_if(scene.terrain.trenches.begin(), scene.terrain.trenches.end(),
                                     [&](const Trench& t) { return t.name == est.name; });
  if (a.dot(spec.end_xy - spec.start_xy) < 0.0) a = -a;
  const Eigen::Vector2d b(-a.y(), a.x());
  std::vector<double> ts, tl;
  for (const auto& p : *trench) {
    const Eigen::Vector2d d = to_eigen(p).head<2>() - c0.head<2>();
    ts.push_back(a.dot(d));
    tl.push_back(b.dot(d));
  }
  const double l_lo = percentile(tl, 0.02), l_hi = percentile(tl, 0.98);
  const double l_c = 0.5 * (l_lo + l_hi);
  std::vector<Eigen::Vector2d> ground_sl;
  for (const auto& p : ground_pts) {
    const Eigen::Vector2d d = to_eigen(p).head<2>() - c0.head<2>();
    ground_sl.emplace_back(a.dot(d), b.dot(d));
  }
  const auto [s_lo, s_hi] = trench_extent(ground_sl, ts, l_c, 0.25 * (l_hi - l_lo));
  pcl::PointIndices floor_inliers;
  const std::optional<PlaneEstimate> floor = fit_plane(trench, true, s, &floor_inliers);
  std::vector<double> z;
  for (const auto& p : *trench) z.push_back(p.z);
  const double z_low = percentile(z, 0.05);
  auto on_floor = [&](double s_axis) {
    const Eigen::Vector2d xy = c0.head<2>() + s_axis * a + l_c * b;
    const double fz = floor ? ground_z(*floor, xy.x(), xy.y()) : z_low;
    return Eigen::Vector3d(xy.x(), xy.y(), fz);
  };
  est.found = true;
  est.points = trench->size();
  est.point_W = on_floor(0.5 * (s_lo + s_hi));
  est.error_m = (est.point_W - center).norm();
  const std::pair<const char*, Eigen::Vector3d> named[] = {
      {".center", est.point_W}, {".start", on_floor(s_lo)}, {".end", on_floor(s_hi)}};
  for (const auto& [suffix, p] : named) {
    anchors->push_back({est.name + suffix, p, scene.anchor_point(est.name + suffix)});
  }
}

// The top edge of a set of wall points: a high percentile of their heights (robust to the odd
// stray point of block matching above the edge), or NaN for none.
double top_edge(const std::vector<double>& z) {
  return z.empty() ? std::numeric_limits<double>::quiet_NaN() : percentile(z, 0.995);
}

// The truck's pose from its largest vertical face (the one facing the machine): an end face
// (about as wide as the truck) or a side face (about as long as it). The face's normal gives the
// yaw, its extent and the type's dimensions the bed centre; the higher end (the cab) its
// direction; the top edge of the bed's face points the rim height.
struct TruckPose {
  Eigen::Vector2d center_xy, x_K;  ///< bed centre; unit x of the truck frame (towards the cab)
  double rim_z = std::numeric_limits<double>::quiet_NaN();
};

std::optional<TruckPose> truck_pose(const Truck& t, const Eigen::Vector3d& robot_W,
                                    const PlaneEstimate& face, const Cloud& face_pts,
                                    const Cloud& truck) {
  Eigen::Vector2d n = face.normal.head<2>();
  if (n.norm() < 1e-6 || face_pts.empty()) return std::nullopt;
  n.normalize();
  if (n.dot(robot_W.head<2>() - face.centroid_W.head<2>()) < 0.0) n = -n;  // towards the machine
  const Eigen::Vector2d u(-n.y(), n.x());
  const Eigen::Vector2d o = face.centroid_W.head<2>();
  std::vector<double> fu;
  for (const auto& p : face_pts) fu.push_back(u.dot(to_eigen(p).head<2>() - o));
  const double lo = percentile(fu, 0.002), hi = percentile(fu, 0.998);
  const double length = t.bed_length_m + t.cab_gap_m + t.cab_length_m;
  const double width = std::max(t.bed_width_m, t.cab_width_m);
  const double rim_type = t.bed_floor_height_m + t.wall_height_m;
  // Heights of the truck's points between axial coordinates [a0, a1] along `axis` from `from`.
  auto heights = [&](const Cloud& pts, const Eigen::Vector2d& from, const Eigen::Vector2d& axis,
                     double a0, double a1) {
    std::vector<double> z;
    for (const auto& p : pts) {
      const double a = axis.dot(to_eigen(p).head<2>() - from);
      if (a >= a0 && a <= a1) z.push_back(p.z);
    }
    return z;
  };
  TruckPose pose;
  const double e = hi - lo;
  if (std::abs(e - width) <= std::abs(e - length)) {
    // An end face: the tail (the bed's back wall) or the cab's front, whichever height it has.
    const Eigen::Vector2d face_mid = o + 0.5 * (lo + hi) * u;
    std::vector<double> z;
    for (const auto& p : face_pts) z.push_back(p.z);
    const double face_top = top_edge(z);
    const bool cab_near = std::abs(face_top - t.cab_height_m) < std::abs(face_top - rim_type);
    const double to_bed = cab_near ? t.cab_length_m + t.cab_gap_m : 0.0;
    pose.x_K = cab_near ? n : Eigen::Vector2d(-n);
    pose.center_xy = face_mid - n * (to_bed + 0.5 * t.bed_length_m);
    pose.rim_z = cab_near
                     ? top_edge(heights(truck, face_mid, -n, to_bed + 0.2, to_bed + t.bed_length_m))
                     : face_top;
  } else {
    // A side face: the cab is at the end whose points reach higher.
    const double probe = std::min(1.0, 0.25 * e);
    const double z_lo = percentile(heights(truck, o, u, lo, lo + probe), 0.99);
    const double z_hi = percentile(heights(truck, o, u, hi - probe, hi), 0.99);
    const bool cab_hi = z_hi >= z_lo;
    pose.x_K = cab_hi ? u : Eigen::Vector2d(-u);
    const double tail = cab_hi ? lo : hi;
    const Eigen::Vector2d tail_W = o + tail * u;
    pose.center_xy = tail_W + 0.5 * t.bed_length_m * pose.x_K - 0.5 * t.bed_width_m * n;
    pose.rim_z = top_edge(heights(face_pts, tail_W, pose.x_K, 0.0, t.bed_length_m));
  }
  if (!std::isfinite(pose.rim_z)) return std::nullopt;
  return pose;
}

// The bed floor: a horizontal plane inside the perceived bed, below the rim (seen only from
// above the rim).
std::optional<PlaneEstimate> bed_floor(const Truck& t, const TruckPose& pose, const Cloud& truck,
                                       const SemanticsSettings& s) {
  const Eigen::Vector2d y_K(-pose.x_K.y(), pose.x_K.x());
  Cloud::Ptr inside(new Cloud);
  for (const auto& p : truck) {
    const Eigen::Vector2d d = to_eigen(p).head<2>() - pose.center_xy;
    if (std::abs(y_K.dot(d)) < 0.5 * t.bed_width_m - 0.2 &&
        std::abs(pose.x_K.dot(d)) < 0.5 * t.bed_length_m - 0.2 && p.z < pose.rim_z - 0.3) {
      inside->push_back(p);
    }
  }
  if (inside->size() < static_cast<size_t>(s.min_cluster_points)) return std::nullopt;
  return fit_plane(inside, true, s, nullptr);
}

// The truck: the cluster above the ground nearest the bed centre, its pose (truck_pose), rim,
// walls and, when seen, its bed floor; its anchors.
void estimate_truck(const Scene& scene, const Cloud& above,
                    const std::vector<pcl::PointIndices>& above_clusters,
                    const SemanticsSettings& s, TruckEstimate* truck_out,
                    std::vector<PerceivedAnchor>* anchors, std::vector<std::string>* warnings) {
  TruckEstimate& est = *truck_out;
  const Truck& t = *scene.truck;
  const Eigen::Vector3d bed_center = scene.anchor_point(t.name + ".bed_center");
  const int i = closest_cluster(above, above_clusters, bed_center.head<2>(), s.search_radius_m);
  if (i < 0) {
    warnings->push_back("semantics: truck '" + t.name + "': nothing above the ground within " +
                        metres(s.search_radius_m) + " of where the scene file has it");
    return;
  }
  const Cloud::Ptr truck = subset(above, above_clusters[static_cast<size_t>(i)].indices);
  est.points = truck->size();
  Cloud face_pts;
  est.walls = vertical_planes(truck, s, &face_pts);
  const std::optional<TruckPose> pose =
      est.walls.empty()
          ? std::nullopt
          : truck_pose(t, scene.robot.X_WB.translation(), est.walls.front(), face_pts, *truck);
  if (!pose) {
    warnings->push_back("semantics: the truck's points (" + std::to_string(truck->size()) +
                        ") show no face its pose and rim can be found from");
    return;
  }
  est.found = true;
  est.center_xy = pose->center_xy;
  est.center_error_m = (est.center_xy - bed_center.head<2>()).norm();
  est.rim_height_m = pose->rim_z;
  est.rim_height_error_m = pose->rim_z - (bed_center.z() + t.wall_height_m);
  est.yaw_rad = std::atan2(pose->x_K.y(), pose->x_K.x());
  const Eigen::Vector3d x_true = t.X_WK.linear().col(0);
  est.yaw_error_rad = std::remainder(est.yaw_rad - std::atan2(x_true.y(), x_true.x()), 2 * M_PI);
  est.floor = bed_floor(t, *pose, *truck, s);
  if (est.floor) {
    est.floor_height_error_m = est.floor->centroid_W.z() - bed_center.z();
  } else {
    warnings->push_back("semantics: the truck bed floor is not seen (hidden by the walls)");
  }
  // The bed floor, where not seen, is the rim less the type's wall height.
  const double floor_z = est.floor ? est.floor->centroid_W.z() : pose->rim_z - t.wall_height_m;
  const Eigen::Vector2d cab =
      pose->center_xy + (0.5 * t.bed_length_m + t.cab_gap_m + 0.5 * t.cab_length_m) * pose->x_K;
  const double ground_at_truck = pose->rim_z - t.bed_floor_height_m - t.wall_height_m;
  const std::pair<const char*, Eigen::Vector3d> named[] = {
      {".rim_center", {pose->center_xy.x(), pose->center_xy.y(), pose->rim_z}},
      {".bed_center", {pose->center_xy.x(), pose->center_xy.y(), floor_z}},
      {".cab_top", {cab.x(), cab.y(), ground_at_truck + t.cab_height_m}}};
  for (const auto& [suffix, p] : named) {
    anchors->push_back({t.name + suffix, p, scene.anchor_point(t.name + suffix)});
  }
}

}  // namespace

const PerceivedAnchor* SceneSemantics::anchor(const std::string& name) const {
  for (const PerceivedAnchor& a : anchors) {
    if (a.name == name) return &a;
  }
  return nullptr;
}

SceneSemantics extract_semantics(const FusedCloud& fused, const Scene& scene,
                                 const SemanticsSettings& s) {
  SceneSemantics out;
  Cloud::Ptr cloud(new Cloud);
  for (const SensorCloud& c : fused) {
    for (const Eigen::Vector3f& p : c.points_W) {
      if (p.allFinite()) cloud->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    }
  }
  for (const Pile& p : scene.terrain.piles) out.piles.push_back({p.name, false, 0, {}, 0.0});
  for (const Trench& t : scene.terrain.trenches)
    out.trenches.push_back({t.name, false, 0, {}, 0.0});
  if (cloud->size() < 3) {
    out.warnings.push_back("semantics: the cloud has " + std::to_string(cloud->size()) +
                           " points, nothing to segment");
    return out;
  }
  pcl::PointIndices ground_inliers;
  out.ground = fit_plane(cloud, true, s, &ground_inliers);
  if (!out.ground) {
    out.warnings.push_back("semantics: no ground plane found");
    return out;
  }
  const PlaneEstimate& g = *out.ground;
  auto height_above_ground = [&](const Eigen::Vector3d& p) { return g.normal.dot(p) + g.offset; };
  out.ground_height_error_m = g.centroid_W.z() - scene.terrain.base_height_m;

  Cloud::Ptr above(new Cloud), below(new Cloud), ground(new Cloud);
  for (const auto& p : *cloud) {
    const double h = height_above_ground(to_eigen(p));
    if (h > s.feature_height_m) above->push_back(p);
    if (h < -s.feature_height_m) below->push_back(p);
    if (std::abs(h) <= s.feature_height_m) ground->push_back(p);
  }
  const std::vector<pcl::PointIndices> above_clusters = clusters(above, s);
  const std::vector<pcl::PointIndices> below_clusters = clusters(below, s);

  for (TerrainFeatureEstimate& est : out.piles) {
    estimate_pile(scene, g, *above, above_clusters, s, &est, &out.warnings);
    if (!est.found) continue;
    const Eigen::Vector3d base(est.point_W.x(), est.point_W.y(),
                               ground_z(g, est.point_W.x(), est.point_W.y()));
    out.anchors.push_back({est.name + ".top", est.point_W, scene.anchor_point(est.name + ".top")});
    out.anchors.push_back({est.name + ".base", base, scene.anchor_point(est.name + ".base")});
  }
  for (TerrainFeatureEstimate& est : out.trenches) {
    estimate_trench(scene, *ground, *below, below_clusters, s, &est, &out.anchors, &out.warnings);
  }
  if (scene.truck) {
    estimate_truck(scene, *above, above_clusters, s, &out.truck, &out.anchors, &out.warnings);
  }
  return out;
}

}  // namespace backhoe
