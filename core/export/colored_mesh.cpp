#include "core/export/colored_mesh.h"

#include <array>
#include <cmath>
#include <map>
#include <set>
#include <stdexcept>
#include <tuple>

namespace backhoe {

namespace {

void require_sizes(const char* what, size_t points, size_t colors) {
  if (points != colors) {
    throw std::invalid_argument(std::string(what) + ": " + std::to_string(points) + " points but " +
                                std::to_string(colors) + " colours");
  }
}

void require_positive(const char* what, const char* name, double value) {
  if (!(value > 0.0) || !std::isfinite(value)) {
    throw std::invalid_argument(std::string(what) + ": " + name + " " + std::to_string(value) +
                                ": expected a positive finite number");
  }
}

}  // namespace

Eigen::AlignedBox3d ColoredMesh::bounds() const {
  Eigen::AlignedBox3d box;
  for (const Eigen::Vector3d& v : vertices) box.extend(v);
  return box;
}

void ColoredMesh::append(const TriangleMesh& mesh, const Rgba& color) {
  const int base = static_cast<int>(vertices.size());
  vertices.insert(vertices.end(), mesh.vertices.begin(), mesh.vertices.end());
  colors.insert(colors.end(), mesh.vertices.size(), color);
  for (const Eigen::Vector3i& t : mesh.triangles) triangles.push_back(t.array() + base);
}

void ColoredMesh::append(const ColoredMesh& other) {
  const int base = static_cast<int>(vertices.size());
  vertices.insert(vertices.end(), other.vertices.begin(), other.vertices.end());
  colors.insert(colors.end(), other.colors.begin(), other.colors.end());
  for (const Eigen::Vector3i& t : other.triangles) triangles.push_back(t.array() + base);
}

ColoredMesh voxel_surface(const std::vector<VoxelKey>& keys, const std::vector<Rgba>& colors,
                          double resolution_m, const std::string& name) {
  require_sizes("voxel_surface", keys.size(), colors.size());
  require_positive("voxel_surface", "resolution", resolution_m);
  using Key = std::array<int, 3>;
  auto to_key = [](const VoxelKey& k) { return Key{k.x(), k.y(), k.z()}; };
  std::set<Key> occupied;
  for (const VoxelKey& k : keys) occupied.insert(to_key(k));

  // Colours are interned so that a grid corner is one vertex per colour.
  std::vector<Rgba> palette;
  auto colour_index = [&](const Rgba& c) {
    for (size_t i = 0; i < palette.size(); ++i) {
      if (palette[i] == c) return static_cast<int>(i);
    }
    palette.push_back(c);
    return static_cast<int>(palette.size() - 1);
  };
  std::map<std::tuple<int, int, int, int>, int> corner_vertex;
  ColoredMesh mesh;
  mesh.name = name;
  auto vertex = [&](const Key& corner, int colour) {
    const auto key = std::make_tuple(corner[0], corner[1], corner[2], colour);
    const auto it = corner_vertex.find(key);
    if (it != corner_vertex.end()) return it->second;
    const int index = static_cast<int>(mesh.vertices.size());
    mesh.vertices.emplace_back(corner[0] * resolution_m, corner[1] * resolution_m,
                               corner[2] * resolution_m);
    mesh.colors.push_back(palette[colour]);
    corner_vertex.emplace(key, index);
    return index;
  };

  std::set<Key> done;
  for (size_t i = 0; i < keys.size(); ++i) {
    const Key k = to_key(keys[i]);
    if (!done.insert(k).second) continue;  // a repeated key would add its faces twice
    const int colour = colour_index(colors[i]);
    for (int axis = 0; axis < 3; ++axis) {
      for (int side = 0; side < 2; ++side) {
        Key neighbour = k;
        neighbour[axis] += side ? 1 : -1;
        if (occupied.count(neighbour)) continue;
        // The face's four corners, ordered counter-clockwise seen from outside (+axis side
        // looks down -axis).
        const int u = (axis + 1) % 3, v = (axis + 2) % 3;
        std::array<Key, 4> c;
        for (Key& corner : c) {
          corner = k;
          corner[axis] += side;
        }
        c[1][u] += 1;
        c[2][u] += 1;
        c[2][v] += 1;
        c[3][v] += 1;
        std::array<int, 4> id;
        for (int j = 0; j < 4; ++j) id[j] = vertex(c[j], colour);
        if (side) {
          mesh.triangles.emplace_back(id[0], id[1], id[2]);
          mesh.triangles.emplace_back(id[0], id[2], id[3]);
        } else {
          mesh.triangles.emplace_back(id[0], id[2], id[1]);
          mesh.triangles.emplace_back(id[0], id[3], id[2]);
        }
      }
    }
  }
  return mesh;
}

ColoredMesh tube_mesh(const std::vector<Eigen::Vector3d>& points, const std::vector<Rgba>& colors,
                      double radius_m, const std::string& name, int sides) {
  require_sizes("tube_mesh", points.size(), colors.size());
  require_positive("tube_mesh", "radius", radius_m);
  if (sides < 3) {
    throw std::invalid_argument("tube_mesh: sides " + std::to_string(sides) + ": expected >= 3");
  }
  std::vector<Eigen::Vector3d> p;
  std::vector<Rgba> col;
  for (size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) {
      throw std::invalid_argument("tube_mesh: point " + std::to_string(i) + " is not finite");
    }
    if (!p.empty() && (points[i] - p.back()).norm() < 1e-9) continue;
    p.push_back(points[i]);
    col.push_back(colors[i]);
  }
  ColoredMesh mesh;
  mesh.name = name;
  if (p.size() < 2) return mesh;

  // A rotation-minimising frame carried along the path (parallel transport), so the tube does
  // not twist where the path turns.
  const size_t n = p.size();
  std::vector<Eigen::Vector3d> tangent(n);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d d = p[std::min(i + 1, n - 1)] - p[i == 0 ? 0 : i - 1];
    tangent[i] = d.normalized();
  }
  Eigen::Vector3d normal = tangent[0].unitOrthogonal();
  for (size_t i = 0; i < n; ++i) {
    if (i > 0) {
      const Eigen::Quaterniond turn =
          Eigen::Quaterniond::FromTwoVectors(tangent[i - 1], tangent[i]);
      normal = (turn * normal).normalized();
      normal = (normal - normal.dot(tangent[i]) * tangent[i]).normalized();
    }
    const Eigen::Vector3d binormal = tangent[i].cross(normal);
    for (int s = 0; s < sides; ++s) {
      const double a = 2.0 * M_PI * s / sides;
      mesh.vertices.push_back(p[i] + radius_m * (std::cos(a) * normal + std::sin(a) * binormal));
      mesh.colors.push_back(col[i]);
    }
  }
  for (size_t i = 0; i + 1 < n; ++i) {
    for (int s = 0; s < sides; ++s) {
      const int a = static_cast<int>(i) * sides + s;
      const int b = static_cast<int>(i) * sides + (s + 1) % sides;
      mesh.triangles.emplace_back(a, b, b + sides);
      mesh.triangles.emplace_back(a, b + sides, a + sides);
    }
  }
  // Caps: a centre vertex at each end.
  for (const bool first : {true, false}) {
    const size_t i = first ? 0 : n - 1;
    const int centre = static_cast<int>(mesh.vertices.size());
    mesh.vertices.push_back(p[i]);
    mesh.colors.push_back(col[i]);
    const int ring = static_cast<int>(i) * sides;
    for (int s = 0; s < sides; ++s) {
      const int a = ring + s, b = ring + (s + 1) % sides;
      if (first) {
        mesh.triangles.emplace_back(centre, b, a);
      } else {
        mesh.triangles.emplace_back(centre, a, b);
      }
    }
  }
  return mesh;
}

ColoredMesh point_markers(const std::vector<Eigen::Vector3d>& points,
                          const std::vector<Rgba>& colors, double radius_m,
                          const std::string& name) {
  require_sizes("point_markers", points.size(), colors.size());
  require_positive("point_markers", "radius", radius_m);
  ColoredMesh mesh;
  mesh.name = name;
  static const std::array<Eigen::Vector3d, 6> kDirs = {
      Eigen::Vector3d::UnitX(),  -Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(),
      -Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ(),  -Eigen::Vector3d::UnitZ()};
  // Faces of the octahedron (+x, -x, +y, -y, +z, -z), counter-clockwise from outside.
  static const std::array<Eigen::Vector3i, 8> kFaces = {
      Eigen::Vector3i(0, 2, 4), Eigen::Vector3i(2, 1, 4), Eigen::Vector3i(1, 3, 4),
      Eigen::Vector3i(3, 0, 4), Eigen::Vector3i(2, 0, 5), Eigen::Vector3i(1, 2, 5),
      Eigen::Vector3i(3, 1, 5), Eigen::Vector3i(0, 3, 5)};
  for (size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) {
      throw std::invalid_argument("point_markers: point " + std::to_string(i) + " is not finite");
    }
    const int base = static_cast<int>(mesh.vertices.size());
    for (const Eigen::Vector3d& d : kDirs) {
      mesh.vertices.push_back(points[i] + radius_m * d);
      mesh.colors.push_back(colors[i]);
    }
    for (const Eigen::Vector3i& f : kFaces) mesh.triangles.push_back(f.array() + base);
  }
  return mesh;
}

}  // namespace backhoe
