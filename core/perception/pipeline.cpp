#include "core/perception/pipeline.h"

#include <octomap/OcTree.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <unordered_set>

namespace backhoe {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

void check_resolution(double r, const char* what) {
  if (!std::isfinite(r) || r <= 0.0) {
    throw std::invalid_argument(std::string(what) + " = " + fmt(r) +
                                ", expected a positive, finite size [m]");
  }
}

octomap::Pointcloud to_octomap(const SensorCloud& cloud) {
  octomap::Pointcloud pc;
  pc.reserve(cloud.points_W.size());
  for (const Eigen::Vector3f& p : cloud.points_W) {
    if (p.allFinite()) pc.push_back(p.x(), p.y(), p.z());
  }
  return pc;
}

bool valid_origin(const SensorCloud& cloud) { return cloud.origin_W.allFinite(); }

pcl::PointCloud<pcl::PointXYZ> to_pcl(const FusedCloud& cloud) {
  pcl::PointCloud<pcl::PointXYZ> out;
  for (const SensorCloud& c : cloud) {
    for (const Eigen::Vector3f& p : c.points_W) {
      if (p.allFinite()) out.push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    }
  }
  return out;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// PerceptionMap

PerceptionMap::PerceptionMap(const MapSettings& s) {
  check_resolution(s.resolution_m, "map resolution");
  for (double p : {s.prob_hit, s.prob_miss, s.clamp_min, s.clamp_max}) {
    if (!(p > 0.0 && p < 1.0)) {
      throw std::invalid_argument("map probability " + fmt(p) + ", expected a value in (0, 1)");
    }
  }
  tree_ = std::make_unique<octomap::OcTree>(s.resolution_m);
  tree_->setProbHit(s.prob_hit);
  tree_->setProbMiss(s.prob_miss);
  tree_->setClampingThresMin(s.clamp_min);
  tree_->setClampingThresMax(s.clamp_max);
  if (!std::isfinite(s.free_space_range_m)) {
    throw std::invalid_argument("free space range " + fmt(s.free_space_range_m) +
                                ", expected a finite range or -1");
  }
  free_space_range_m_ = s.free_space_range_m;
  if (!std::isfinite(s.free_ray_leaf_m) || s.free_ray_leaf_m < 0.0) {
    throw std::invalid_argument("free ray leaf " + fmt(s.free_ray_leaf_m) +
                                ", expected a finite size >= 0 [m]");
  }
  free_ray_leaf_m_ = s.free_ray_leaf_m;
}

PerceptionMap::~PerceptionMap() = default;
PerceptionMap::PerceptionMap(PerceptionMap&&) noexcept = default;
PerceptionMap& PerceptionMap::operator=(PerceptionMap&&) noexcept = default;

void PerceptionMap::insert(const SensorCloud& cloud) {
  if (cloud.points_W.empty() || !valid_origin(cloud)) return;
  const octomap::point3d origin(static_cast<float>(cloud.origin_W.x()),
                                static_cast<float>(cloud.origin_W.y()),
                                static_cast<float>(cloud.origin_W.z()));
  octomap::OcTreeKey origin_key;
  if (!tree_->coordToKeyChecked(origin, origin_key)) return;
  const double max_range = cloud.max_range_m;
  const double free_range = free_space_range_m_;
  const double inv_leaf = free_ray_leaf_m_ > 0.0 ? 1.0 / free_ray_leaf_m_ : 0.0;

  // First pass: the end voxels (occupied, once each) and the end of each free-space ray.
  struct CellHash {
    size_t operator()(const Eigen::Vector3i& k) const {
      return static_cast<size_t>(k.x()) * 73856093u ^ static_cast<size_t>(k.y()) * 19349663u ^
             static_cast<size_t>(k.z()) * 83492791u;
    }
  };
  std::unordered_set<Eigen::Vector3i, CellHash> ray_cells;
  octomap::KeySet occupied_cells;
  std::vector<octomap::point3d> ray_ends;
  ray_ends.reserve(cloud.points_W.size());
  octomap::OcTreeKey lo = origin_key, hi = origin_key;
  auto grow = [&](const octomap::OcTreeKey& k) {
    for (int i = 0; i < 3; ++i) {
      lo[i] = std::min(lo[i], k[i]);
      hi[i] = std::max(hi[i], k[i]);
    }
  };
  for (const Eigen::Vector3f& p_W : cloud.points_W) {
    if (!p_W.allFinite()) continue;
    const octomap::point3d p(p_W.x(), p_W.y(), p_W.z());
    const octomap::point3d d = p - origin;
    const double len = d.norm();
    octomap::point3d ray_end = p;
    if (max_range > 0.0 && len > max_range) {
      ray_end = origin + d * static_cast<float>(max_range / len);
    } else {
      octomap::OcTreeKey key;
      if (tree_->coordToKeyChecked(p, key) && !occupied_cells.insert(key).second) continue;
    }
    if (free_range >= 0.0 && (ray_end - origin).norm() > free_range) {
      ray_end = origin + d * static_cast<float>(free_range / len);
    }
    if (inv_leaf > 0.0) {
      const Eigen::Vector3i cell(static_cast<int>(std::floor(ray_end.x() * inv_leaf)),
                                 static_cast<int>(std::floor(ray_end.y() * inv_leaf)),
                                 static_cast<int>(std::floor(ray_end.z() * inv_leaf)));
      if (!ray_cells.insert(cell).second) continue;
    }
    octomap::OcTreeKey end_key;
    if (!tree_->coordToKeyChecked(ray_end, end_key)) continue;
    grow(end_key);
    ray_ends.push_back(ray_end);
  }
  // Second pass: the free voxels of every ray, each once. A bit grid over the rays' bounding box
  // replaces OctoMap's hash set for the de-duplication (rays near the sensor share most voxels,
  // and hashing every step dominated the time).
  // A margin: the ray traversal may step one voxel past the box of its end points.
  constexpr int kMargin = 2;
  int box_lo[3], box_n[3];
  for (int i = 0; i < 3; ++i) {
    box_lo[i] = static_cast<int>(lo[i]) - kMargin;
    box_n[i] = static_cast<int>(hi[i]) - static_cast<int>(lo[i]) + 1 + 2 * kMargin;
  }
  const size_t nx = static_cast<size_t>(box_n[0]), ny = static_cast<size_t>(box_n[1]);
  std::vector<bool> seen(nx * ny * static_cast<size_t>(box_n[2]), false);
  octomap::KeySet outside;  // never used in practice; keeps the de-duplication exact if it is
  std::vector<octomap::OcTreeKey> free_cells;
  octomap::KeyRay ray;
  for (const octomap::point3d& end : ray_ends) {
    if (!tree_->computeRayKeys(origin, end, ray)) continue;
    for (const octomap::OcTreeKey& k : ray) {
      const int x = k[0] - box_lo[0], y = k[1] - box_lo[1], z = k[2] - box_lo[2];
      if (x < 0 || y < 0 || z < 0 || x >= box_n[0] || y >= box_n[1] || z >= box_n[2]) {
        if (!outside.insert(k).second) continue;
      } else {
        const size_t i =
            (static_cast<size_t>(z) * ny + static_cast<size_t>(y)) * nx + static_cast<size_t>(x);
        if (seen[i]) continue;
        seen[i] = true;
      }
      // An end voxel of one ray is not freed by another ray of the same scan (OctoMap's rule).
      if (!occupied_cells.count(k)) free_cells.push_back(k);
    }
  }
  for (const octomap::OcTreeKey& k : free_cells) tree_->updateNode(k, false, /*lazy_eval=*/true);
  for (const octomap::OcTreeKey& k : occupied_cells) tree_->updateNode(k, true, true);
  tree_->updateInnerOccupancy();
}

void PerceptionMap::insert_stock(const SensorCloud& cloud) {
  if (cloud.points_W.empty() || !valid_origin(cloud)) return;
  const octomap::Pointcloud pc = to_octomap(cloud);
  const octomap::point3d origin(static_cast<float>(cloud.origin_W.x()),
                                static_cast<float>(cloud.origin_W.y()),
                                static_cast<float>(cloud.origin_W.z()));
  tree_->insertPointCloud(pc, origin, cloud.max_range_m);
}

Occupancy PerceptionMap::state_at(const Eigen::Vector3d& p_W) const {
  const octomap::OcTreeNode* node = tree_->search(p_W.x(), p_W.y(), p_W.z());
  if (!node) return Occupancy::kUnknown;
  return tree_->isNodeOccupied(node) ? Occupancy::kOccupied : Occupancy::kFree;
}

std::vector<VoxelKey> PerceptionMap::occupied_keys() const {
  std::vector<VoxelKey> keys;
  const double res = tree_->getResolution();
  for (auto it = tree_->begin_leafs(), end = tree_->end_leafs(); it != end; ++it) {
    if (!tree_->isNodeOccupied(*it)) continue;
    const double size = it.getSize();
    const int n = static_cast<int>(std::lround(size / res));
    const octomap::point3d c = it.getCoordinate();
    const Eigen::Vector3d lo(c.x() - 0.5 * size, c.y() - 0.5 * size, c.z() - 0.5 * size);
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) {
        for (int k = 0; k < n; ++k) {
          keys.push_back(voxel_key(lo + res * Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5), res));
        }
      }
    }
  }
  std::sort(keys.begin(), keys.end(), [](const VoxelKey& a, const VoxelKey& b) {
    return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
  });
  return keys;
}

size_t PerceptionMap::num_leaf_nodes() const { return tree_->getNumLeafNodes(); }
double PerceptionMap::resolution_m() const { return tree_->getResolution(); }

std::string PerceptionMap::to_bt() const {
  // writeBinary converts to maximum likelihood and prunes: do it on a copy, the map keeps its
  // log-odds for the next frames.
  octomap::OcTree copy(*tree_);
  std::ostringstream os(std::ios::binary);
  copy.writeBinary(os);
  return os.str();
}

void PerceptionMap::write_bt(const std::string& path) const {
  const std::string bytes = to_bt();
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::runtime_error("cannot write the map to '" + path + "'");
}

PerceptionMap PerceptionMap::read_bt(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open the map file '" + path + "'");
  PerceptionMap map;
  if (!map.tree_->readBinary(in) || map.tree_->getResolution() <= 0.0) {
    throw std::runtime_error("'" + path + "' is not a binary OctoMap (.bt) file");
  }
  return map;
}

// ---------------------------------------------------------------------------------------------
// Voxel grid and self filter

FusedCloud voxel_grid(const FusedCloud& cloud, double leaf_m) {
  check_resolution(leaf_m, "voxel grid leaf");
  FusedCloud out;
  for (const SensorCloud& c : cloud) {
    SensorCloud reduced;
    reduced.sensor = c.sensor;
    reduced.origin_W = c.origin_W;
    reduced.max_range_m = c.max_range_m;
    pcl::PointCloud<pcl::PointXYZ>::Ptr in(new pcl::PointCloud<pcl::PointXYZ>);
    in->reserve(c.points_W.size());
    for (const Eigen::Vector3f& p : c.points_W) {
      if (p.allFinite()) in->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    }
    if (!in->empty()) {
      pcl::VoxelGrid<pcl::PointXYZ> grid;
      grid.setInputCloud(in);
      const auto leaf = static_cast<float>(leaf_m);
      grid.setLeafSize(leaf, leaf, leaf);
      pcl::PointCloud<pcl::PointXYZ> filtered;
      grid.filter(filtered);
      reduced.points_W.reserve(filtered.size());
      for (const pcl::PointXYZ& p : filtered) reduced.points_W.emplace_back(p.x, p.y, p.z);
    }
    out.push_back(std::move(reduced));
  }
  return out;
}

SelfFilter::SelfFilter(const Backhoe& robot, const Eigen::Isometry3d& X_WB, double padding_m)
    : robot_(robot), X_WB_(X_WB), padding_m_(padding_m) {
  if (!std::isfinite(padding_m) || padding_m < 0.0) {
    throw std::invalid_argument("self filter padding = " + fmt(padding_m) +
                                ", expected a finite value >= 0 [m]");
  }
}

void SelfFilter::set_state(const Eigen::Vector4d& q) {
  const LinkPoses X_BL = robot_.forward_kinematics(q);
  const auto pad = static_cast<float>(padding_m_);
  shapes_.clear();
  for (const LinkShape& shape : robot_.collision_shapes()) {
    const Eigen::Isometry3d X_WS = X_WB_ * X_BL[static_cast<size_t>(shape.link)] * shape.X_LS;
    Posed p;
    p.type = shape.type;
    p.X_SW = X_WS.inverse().cast<float>();
    p.center_W = X_WS.translation().cast<float>();
    const Eigen::Vector3f size = shape.size.cast<float>();
    switch (shape.type) {
      case LinkShape::Type::kBox:
        p.extent = 0.5f * size + Eigen::Vector3f::Constant(pad);
        p.bound_radius = p.extent.norm();
        break;
      case LinkShape::Type::kCylinder:
        p.extent = Eigen::Vector3f(size.x() + pad, 0.5f * size.y() + pad, 0.0f);
        p.bound_radius = std::hypot(p.extent.x(), p.extent.y());
        break;
      case LinkShape::Type::kSphere:
        p.extent = Eigen::Vector3f(size.x() + pad, 0.0f, 0.0f);
        p.bound_radius = p.extent.x();
        break;
    }
    shapes_.push_back(p);
  }
}

bool SelfFilter::on_robot(const Eigen::Vector3f& p_W) const {
  // Points exactly on a shape's surface must count as on the robot despite float rounding.
  constexpr float kSlack = 1e-3f;
  for (const Posed& s : shapes_) {
    if ((p_W - s.center_W).norm() > s.bound_radius + kSlack) continue;
    const Eigen::Vector3f p = s.X_SW * p_W;
    switch (s.type) {
      case LinkShape::Type::kBox:
        if ((p.cwiseAbs().array() <= s.extent.array() + kSlack).all()) return true;
        break;
      case LinkShape::Type::kCylinder: {
        const float r = s.extent.x() + kSlack;
        if (std::abs(p.z()) <= s.extent.y() + kSlack && p.head<2>().squaredNorm() <= r * r) {
          return true;
        }
        break;
      }
      case LinkShape::Type::kSphere:
        if (p.norm() <= s.extent.x() + kSlack) return true;
        break;
    }
  }
  return false;
}

size_t SelfFilter::apply(FusedCloud& cloud) const {
  size_t removed = 0;
  for (SensorCloud& c : cloud) {
    const size_t before = c.points_W.size();
    c.points_W.erase(std::remove_if(c.points_W.begin(), c.points_W.end(),
                                    [this](const Eigen::Vector3f& p) { return on_robot(p); }),
                     c.points_W.end());
    removed += before - c.points_W.size();
  }
  return removed;
}

// ---------------------------------------------------------------------------------------------
// Pipeline

PerceptionPipeline::PerceptionPipeline(const Backhoe& robot, const Eigen::Isometry3d& X_WB,
                                       const PerceptionSettings& settings)
    : settings_(settings), self_filter_(robot, X_WB, settings.self_padding_m), map_(settings.map) {
  check_resolution(settings.voxel_leaf_m, "voxel grid leaf");
  // Validates the shadow filter's settings before the first frame.
  LaserScan empty;
  shadow_filter(empty, settings.shadow);
}

FrameResult PerceptionPipeline::process(const SensorFrame& frame) {
  FrameResult result;
  const auto t_total = Clock::now();
  auto t = Clock::now();
  FusedCloud clouds;
  for (const LaserScan& scan : frame.scans) {
    LaserScan filtered = scan;
    result.shadow_removed += shadow_filter(filtered, settings_.shadow);
    clouds.push_back(laser_to_cloud(filtered));
  }
  result.times.shadow_s = seconds_since(t);
  if (frame.stereo) {
    t = Clock::now();
    const DisparityImage disparity = match_stereo(*frame.stereo);
    result.times.stereo_match_s = seconds_since(t);
    t = Clock::now();
    clouds.push_back(disparity_to_cloud(disparity, frame.stereo->spec, frame.stereo->X_WS));
    result.times.reproject_s = seconds_since(t);
  }
  t = Clock::now();
  // Fusion: every cloud is already in W; drop non-finite points so later stages never see them.
  for (SensorCloud& c : clouds) {
    c.points_W.erase(std::remove_if(c.points_W.begin(), c.points_W.end(),
                                    [](const Eigen::Vector3f& p) { return !p.allFinite(); }),
                     c.points_W.end());
    if (c.points_W.empty())
      result.warnings.push_back("sensor '" + c.sensor + "' returned no points");
  }
  result.raw = std::move(clouds);
  result.times.fuse_s = seconds_since(t);
  if (total_points(result.raw) == 0) {
    result.warnings.push_back("no sensor returned any point: the map is unchanged");
    result.times.total_s = seconds_since(t_total);
    return result;
  }
  t = Clock::now();
  result.filtered = voxel_grid(result.raw, settings_.voxel_leaf_m);
  result.times.voxel_s = seconds_since(t);
  t = Clock::now();
  self_filter_.set_state(frame.q);
  result.self_removed = self_filter_.apply(result.filtered);
  result.times.self_s = seconds_since(t);
  t = Clock::now();
  for (const SensorCloud& c : result.filtered) map_.insert(c);
  result.times.insert_s = seconds_since(t);
  result.times.total_s = seconds_since(t_total);
  return result;
}

FusedCloud raw_fused_cloud(const SensorFrame& frame) {
  FusedCloud out;
  for (const LaserScan& scan : frame.scans) out.push_back(laser_to_cloud(scan));
  if (frame.stereo) {
    out.push_back(
        disparity_to_cloud(match_stereo(*frame.stereo), frame.stereo->spec, frame.stereo->X_WS));
  }
  return out;
}

void save_pcd(const FusedCloud& cloud, const std::string& path) {
  const pcl::PointCloud<pcl::PointXYZ> pc = to_pcl(cloud);
  if (pc.empty()) {
    // PCL refuses to write an empty cloud; an empty but valid file is the honest output.
    std::ofstream out(path);
    out << "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\n"
           "TYPE F F F\nCOUNT 1 1 1\nWIDTH 0\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 0\n"
           "DATA ascii\n";
    if (!out) throw std::runtime_error("cannot write the cloud to '" + path + "'");
    return;
  }
  if (pcl::io::savePCDFileBinary(path, pc) < 0) {
    throw std::runtime_error("cannot write the cloud to '" + path + "'");
  }
}

void save_ply(const FusedCloud& cloud, const std::string& path) {
  const pcl::PointCloud<pcl::PointXYZ> pc = to_pcl(cloud);
  if (pc.empty()) {
    std::ofstream out(path);
    out << "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
           "property float z\nend_header\n";
    if (!out) throw std::runtime_error("cannot write the cloud to '" + path + "'");
    return;
  }
  if (pcl::io::savePLYFileBinary(path, pc) < 0) {
    throw std::runtime_error("cannot write the cloud to '" + path + "'");
  }
}

}  // namespace backhoe
