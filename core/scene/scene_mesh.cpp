#include "core/scene/scene_mesh.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "core/scene/obstacle_motion.h"

namespace backhoe {

namespace {

constexpr double kPi = 3.14159265358979323846;

std::string full_precision(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

void require_positive(const char* function, const char* what, double v) {
  if (!(v > 0.0) || !std::isfinite(v)) {
    throw std::invalid_argument(std::string(function) + ": " + what + " " + full_precision(v) +
                                ", expected a positive finite value");
  }
}

int add_vertex(TriangleMesh* mesh, const Eigen::Isometry3d& X_WS, const Eigen::Vector3d& p_S) {
  mesh->vertices.push_back(X_WS * p_S);
  return static_cast<int>(mesh->vertices.size()) - 1;
}

/// Two triangles for the quad a, b, c, d, counter-clockwise seen from outside.
void add_quad(TriangleMesh* mesh, int a, int b, int c, int d) {
  mesh->triangles.emplace_back(a, b, c);
  mesh->triangles.emplace_back(a, c, d);
}

/// An axis-aligned box [lo, hi] in frame S, appended to `mesh` in W.
void append_box(TriangleMesh* mesh, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                const Eigen::Isometry3d& X_WS) {
  // Corner i has coordinate k at hi when bit k of i is set.
  int v[8];
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d p((i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(),
                            (i & 4) ? hi.z() : lo.z());
    v[i] = add_vertex(mesh, X_WS, p);
  }
  for (int a = 0; a < 3; ++a) {
    // (a, b, c) cyclic, so e_b x e_c = e_a: walking (0,0) -> (1,0) -> (1,1) -> (0,1) in (b, c)
    // is counter-clockwise seen from +a.
    const int b = (a + 1) % 3;
    const int c = (a + 2) % 3;
    auto corner = [&](int side, int ub, int uc) { return v[(side << a) | (ub << b) | (uc << c)]; };
    add_quad(mesh, corner(1, 0, 0), corner(1, 1, 0), corner(1, 1, 1), corner(1, 0, 1));
    add_quad(mesh, corner(0, 0, 0), corner(0, 0, 1), corner(0, 1, 1), corner(0, 1, 0));
  }
}

}  // namespace

Eigen::AlignedBox3d TriangleMesh::bounds() const {
  if (vertices.empty()) {
    return Eigen::AlignedBox3d(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  }
  Eigen::AlignedBox3d box;
  for (const Eigen::Vector3d& v : vertices) box.extend(v);
  return box;
}

void TriangleMesh::append(const TriangleMesh& other) {
  const int shift = static_cast<int>(vertices.size());
  vertices.insert(vertices.end(), other.vertices.begin(), other.vertices.end());
  triangles.reserve(triangles.size() + other.triangles.size());
  for (const Eigen::Vector3i& t : other.triangles) {
    triangles.push_back(t + Eigen::Vector3i::Constant(shift));
  }
}

TriangleMesh box_mesh(const Eigen::Vector3d& size, const Eigen::Isometry3d& X_WS) {
  for (int i = 0; i < 3; ++i) require_positive("box_mesh", "size component", size[i]);
  TriangleMesh mesh;
  append_box(&mesh, -0.5 * size, 0.5 * size, X_WS);
  return mesh;
}

TriangleMesh cylinder_mesh(double radius, double length, const Eigen::Isometry3d& X_WS,
                           int segments) {
  require_positive("cylinder_mesh", "radius", radius);
  require_positive("cylinder_mesh", "length", length);
  if (segments < 3) {
    throw std::invalid_argument("cylinder_mesh: segments " + std::to_string(segments) +
                                ", expected at least 3");
  }
  TriangleMesh mesh;
  const double h = 0.5 * length;
  std::vector<int> bottom(segments), top(segments);
  for (int i = 0; i < segments; ++i) {
    const double a = 2.0 * kPi * i / segments;
    const double x = radius * std::cos(a), y = radius * std::sin(a);
    bottom[i] = add_vertex(&mesh, X_WS, Eigen::Vector3d(x, y, -h));
    top[i] = add_vertex(&mesh, X_WS, Eigen::Vector3d(x, y, h));
  }
  const int bottom_c = add_vertex(&mesh, X_WS, Eigen::Vector3d(0, 0, -h));
  const int top_c = add_vertex(&mesh, X_WS, Eigen::Vector3d(0, 0, h));
  for (int i = 0; i < segments; ++i) {
    const int j = (i + 1) % segments;
    // Side: along the ring (counter-clockwise about z), then up: the normal points outwards.
    add_quad(&mesh, bottom[i], bottom[j], top[j], top[i]);
    mesh.triangles.emplace_back(top_c, top[i], top[j]);
    mesh.triangles.emplace_back(bottom_c, bottom[j], bottom[i]);
  }
  return mesh;
}

TriangleMesh sphere_mesh(double radius, const Eigen::Isometry3d& X_WS, int segments) {
  require_positive("sphere_mesh", "radius", radius);
  if (segments < 4) {
    throw std::invalid_argument("sphere_mesh: segments " + std::to_string(segments) +
                                ", expected at least 4");
  }
  const int n_lon = segments;
  const int n_lat = std::max(2, segments / 2);
  TriangleMesh mesh;
  const int north = add_vertex(&mesh, X_WS, Eigen::Vector3d(0, 0, radius));
  const int south = add_vertex(&mesh, X_WS, Eigen::Vector3d(0, 0, -radius));
  // Rings k = 1 .. n_lat - 1 from north to south; ring(k, i) is vertex index.
  std::vector<int> ring(static_cast<size_t>(n_lat - 1) * n_lon);
  auto at = [&](int k, int i) -> int& { return ring[static_cast<size_t>(k - 1) * n_lon + i]; };
  for (int k = 1; k < n_lat; ++k) {
    const double polar = kPi * k / n_lat;
    for (int i = 0; i < n_lon; ++i) {
      const double az = 2.0 * kPi * i / n_lon;
      at(k, i) =
          add_vertex(&mesh, X_WS,
                     radius * Eigen::Vector3d(std::sin(polar) * std::cos(az),
                                              std::sin(polar) * std::sin(az), std::cos(polar)));
    }
  }
  for (int i = 0; i < n_lon; ++i) {
    const int j = (i + 1) % n_lon;
    mesh.triangles.emplace_back(north, at(1, i), at(1, j));
    for (int k = 1; k + 1 < n_lat; ++k) {
      add_quad(&mesh, at(k, i), at(k + 1, i), at(k + 1, j), at(k, j));
    }
    mesh.triangles.emplace_back(south, at(n_lat - 1, j), at(n_lat - 1, i));
  }
  return mesh;
}

TriangleMesh terrain_mesh(const Terrain& terrain, double skirt_depth_m) {
  require_positive("terrain_mesh", "skirt_depth_m", skirt_depth_m);
  const Heightfield hf = terrain.sample();
  TriangleMesh mesh;
  mesh.name = "terrain";
  mesh.category = "terrain";
  const int nx = hf.nx, ny = hf.ny;
  mesh.vertices.reserve(static_cast<size_t>(nx) * ny + 2 * (nx + ny) + 1);
  double lowest = terrain.base_height_m;
  for (int iy = 0; iy < ny; ++iy) {
    for (int ix = 0; ix < nx; ++ix) {
      const double z = hf.at(ix, iy);
      lowest = std::min(lowest, z);
      mesh.vertices.emplace_back(hf.origin_xy.x() + hf.resolution_m * ix,
                                 hf.origin_xy.y() + hf.resolution_m * iy, z);
    }
  }
  auto top = [nx](int ix, int iy) { return iy * nx + ix; };
  mesh.triangles.reserve(static_cast<size_t>(2) * (nx - 1) * (ny - 1) + 6 * (nx + ny));
  for (int iy = 0; iy + 1 < ny; ++iy) {
    for (int ix = 0; ix + 1 < nx; ++ix) {
      add_quad(&mesh, top(ix, iy), top(ix + 1, iy), top(ix + 1, iy + 1), top(ix, iy + 1));
    }
  }

  // The boundary samples, counter-clockwise seen from above.
  std::vector<int> rim;
  for (int ix = 0; ix < nx - 1; ++ix) rim.push_back(top(ix, 0));
  for (int iy = 0; iy < ny - 1; ++iy) rim.push_back(top(nx - 1, iy));
  for (int ix = nx - 1; ix > 0; --ix) rim.push_back(top(ix, ny - 1));
  for (int iy = ny - 1; iy > 0; --iy) rim.push_back(top(0, iy));

  // A trench may go below the base height: keep the bottom under every sample.
  const double z_bottom = lowest - skirt_depth_m;
  std::vector<int> below(rim.size());
  for (size_t i = 0; i < rim.size(); ++i) {
    const Eigen::Vector3d& p = mesh.vertices[rim[i]];
    mesh.vertices.emplace_back(p.x(), p.y(), z_bottom);
    below[i] = static_cast<int>(mesh.vertices.size()) - 1;
  }
  const Eigen::Vector2d mid =
      hf.origin_xy + 0.5 * hf.resolution_m * Eigen::Vector2d(nx - 1, ny - 1);
  mesh.vertices.emplace_back(mid.x(), mid.y(), z_bottom);
  const int bottom_c = static_cast<int>(mesh.vertices.size()) - 1;
  for (size_t i = 0; i < rim.size(); ++i) {
    const size_t j = (i + 1) % rim.size();
    add_quad(&mesh, below[i], below[j], rim[j], rim[i]);
    mesh.triangles.emplace_back(bottom_c, below[j], below[i]);
  }
  return mesh;
}

TriangleMesh truck_mesh(const Truck& k) {
  require_positive("truck_mesh", "bed_length_m", k.bed_length_m);
  require_positive("truck_mesh", "bed_width_m", k.bed_width_m);
  require_positive("truck_mesh", "wall_height_m", k.wall_height_m);
  require_positive("truck_mesh", "wall_thickness_m", k.wall_thickness_m);
  require_positive("truck_mesh", "bed_floor_height_m - wall_thickness_m (chassis height)",
                   k.bed_floor_height_m - k.wall_thickness_m);
  require_positive("truck_mesh", "cab_length_m", k.cab_length_m);
  require_positive("truck_mesh", "cab_width_m", k.cab_width_m);
  require_positive("truck_mesh", "cab_height_m", k.cab_height_m);
  TriangleMesh mesh;
  mesh.name = k.name;
  mesh.category = "truck";
  const double L = 0.5 * k.bed_length_m, W = 0.5 * k.bed_width_m, t = k.wall_thickness_m;
  const double floor = k.bed_floor_height_m, rim = floor + k.wall_height_m;
  using V = Eigen::Vector3d;
  // Floor slab (its top is the bed floor) and the chassis block under it, down to the ground.
  append_box(&mesh, V(-L, -W, floor - t), V(L, W, floor), k.X_WK);
  append_box(&mesh, V(-L, -W, 0.0), V(L, W, floor - t), k.X_WK);
  // Front (+x) and back walls span the full width; side walls fit between them.
  append_box(&mesh, V(L - t, -W, floor), V(L, W, rim), k.X_WK);
  append_box(&mesh, V(-L, -W, floor), V(-L + t, W, rim), k.X_WK);
  append_box(&mesh, V(-L + t, W - t, floor), V(L - t, W, rim), k.X_WK);
  append_box(&mesh, V(-L + t, -W, floor), V(L - t, -W + t, rim), k.X_WK);
  const double cab_x = L + k.cab_gap_m;
  append_box(&mesh, V(cab_x, -0.5 * k.cab_width_m, 0.0),
             V(cab_x + k.cab_length_m, 0.5 * k.cab_width_m, k.cab_height_m), k.X_WK);
  return mesh;
}

TriangleMesh obstacle_mesh(const Obstacle& o) {
  TriangleMesh mesh;
  switch (o.shape) {
    case Obstacle::Shape::kBox:
      mesh = box_mesh(o.size, o.X_WO);
      break;
    case Obstacle::Shape::kCylinder:
      mesh = cylinder_mesh(o.size.x(), o.size.y(), o.X_WO);
      break;
    case Obstacle::Shape::kSphere:
      mesh = sphere_mesh(o.size.x(), o.X_WO);
      break;
  }
  mesh.name = o.name;
  mesh.category = o.category;
  return mesh;
}

std::vector<TriangleMesh> scene_meshes(const Scene& scene) {
  std::vector<TriangleMesh> meshes;
  meshes.push_back(terrain_mesh(scene.terrain));
  if (scene.truck) meshes.push_back(truck_mesh(*scene.truck));
  for (const Obstacle& o : scene.obstacles) meshes.push_back(obstacle_mesh(o));
  return meshes;
}

std::vector<TriangleMesh> static_scene_meshes(const Scene& scene) {
  std::vector<TriangleMesh> meshes;
  meshes.push_back(terrain_mesh(scene.terrain));
  if (scene.truck) meshes.push_back(truck_mesh(*scene.truck));
  for (const Obstacle& o : scene.obstacles) {
    if (!o.moves()) meshes.push_back(obstacle_mesh(o));
  }
  return meshes;
}

std::vector<TriangleMesh> moving_obstacle_meshes(const Scene& scene, double t_s) {
  std::vector<TriangleMesh> meshes;
  for (const Obstacle& o : scene.obstacles) {
    if (o.moves()) meshes.push_back(obstacle_mesh(obstacle_at(o, t_s)));
  }
  return meshes;
}

}  // namespace backhoe
