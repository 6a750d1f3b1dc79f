// Ground-truth meshes: closed, outward-oriented solids with the right volumes and bounds.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <utility>

#include "core/scene/scene.h"
#include "core/scene/scene_mesh.h"

namespace backhoe {
namespace {

constexpr double kPi = 3.14159265358979323846;

/// Signed volume by the divergence theorem: positive for a closed mesh whose triangles are
/// counter-clockwise seen from outside.
double signed_volume(const TriangleMesh& m) {
  double v = 0.0;
  for (const Eigen::Vector3i& t : m.triangles) {
    v += m.vertices[t[0]].dot(m.vertices[t[1]].cross(m.vertices[t[2]]));
  }
  return v / 6.0;
}

/// Closed and consistently oriented: every directed edge appears exactly once and its reverse
/// exactly once (so every undirected edge is shared by exactly two triangles, which traverse it
/// in opposite directions). Also checks indices and that no triangle is degenerate.
::testing::AssertionResult is_closed_and_oriented(const TriangleMesh& m) {
  std::map<std::pair<int, int>, int> directed;
  const int n = static_cast<int>(m.vertices.size());
  for (size_t i = 0; i < m.triangles.size(); ++i) {
    const Eigen::Vector3i& t = m.triangles[i];
    for (int k = 0; k < 3; ++k) {
      if (t[k] < 0 || t[k] >= n) {
        return ::testing::AssertionFailure() << "triangle " << i << " has index " << t[k];
      }
      ++directed[{t[k], t[(k + 1) % 3]}];
    }
    const Eigen::Vector3d normal =
        (m.vertices[t[1]] - m.vertices[t[0]]).cross(m.vertices[t[2]] - m.vertices[t[0]]);
    if (!(normal.norm() > 1e-12)) {
      return ::testing::AssertionFailure() << "triangle " << i << " is degenerate";
    }
  }
  for (const auto& [edge, count] : directed) {
    if (count != 1) {
      return ::testing::AssertionFailure()
             << "directed edge " << edge.first << "->" << edge.second << " used " << count
             << " times (inconsistent orientation)";
    }
    if (directed.count({edge.second, edge.first}) == 0) {
      return ::testing::AssertionFailure()
             << "edge " << edge.first << "-" << edge.second << " has only one triangle (open)";
    }
  }
  return ::testing::AssertionSuccess();
}

/// For a convex solid: every face normal points away from `center`.
void expect_outward(const TriangleMesh& m, const Eigen::Vector3d& center) {
  for (const Eigen::Vector3i& t : m.triangles) {
    const Eigen::Vector3d a = m.vertices[t[0]], b = m.vertices[t[1]], c = m.vertices[t[2]];
    const Eigen::Vector3d normal = (b - a).cross(c - a);
    EXPECT_GT(normal.dot((a + b + c) / 3.0 - center), 0.0);
  }
}

Eigen::Isometry3d some_pose() {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  X.translation() = Eigen::Vector3d(3, -2, 1.5);
  return X;
}

void expect_box(const Eigen::AlignedBox3d& box, const Eigen::Vector3d& lo,
                const Eigen::Vector3d& hi, double tol = 1e-12) {
  EXPECT_LE((box.min() - lo).cwiseAbs().maxCoeff(), tol) << box.min().transpose();
  EXPECT_LE((box.max() - hi).cwiseAbs().maxCoeff(), tol) << box.max().transpose();
}

TEST(PrimitiveMeshes, Box) {
  const Eigen::Vector3d size(1.0, 2.0, 3.0);
  const TriangleMesh m = box_mesh(size, Eigen::Isometry3d::Identity());
  EXPECT_EQ(m.vertices.size(), 8u);
  EXPECT_EQ(m.triangles.size(), 12u);
  EXPECT_TRUE(is_closed_and_oriented(m));
  EXPECT_NEAR(signed_volume(m), 6.0, 1e-12);
  expect_outward(m, Eigen::Vector3d::Zero());
  expect_box(m.bounds(), -0.5 * size, 0.5 * size);

  const Eigen::Isometry3d X = some_pose();
  const TriangleMesh moved = box_mesh(size, X);
  EXPECT_TRUE(is_closed_and_oriented(moved));
  EXPECT_NEAR(signed_volume(moved), 6.0, 1e-12);
  expect_outward(moved, X.translation());
  for (size_t i = 0; i < m.vertices.size(); ++i) {
    EXPECT_LE((moved.vertices[i] - X * m.vertices[i]).norm(), 1e-12);
  }
  EXPECT_THROW(box_mesh(Eigen::Vector3d(1, 0, 1), X), std::invalid_argument);
}

TEST(PrimitiveMeshes, Cylinder) {
  const double r = 0.5, L = 2.0;
  const int n = 24;
  const TriangleMesh m = cylinder_mesh(r, L, Eigen::Isometry3d::Identity(), n);
  EXPECT_EQ(m.vertices.size(), static_cast<size_t>(2 * n + 2));
  EXPECT_EQ(m.triangles.size(), static_cast<size_t>(4 * n));
  EXPECT_TRUE(is_closed_and_oriented(m));
  expect_outward(m, Eigen::Vector3d::Zero());
  // The inscribed n-gon prism exactly; the analytic cylinder within the polygon's deficit.
  const double prism = 0.5 * n * r * r * std::sin(2 * kPi / n) * L;
  EXPECT_NEAR(signed_volume(m), prism, 1e-12);
  EXPECT_NEAR(signed_volume(m), kPi * r * r * L, 0.012 * kPi * r * r * L);
  expect_box(m.bounds(), {-r, -r, -L / 2}, {r, r, L / 2}, 1e-12);

  const TriangleMesh fine = cylinder_mesh(r, L, some_pose(), 128);
  EXPECT_TRUE(is_closed_and_oriented(fine));
  EXPECT_NEAR(signed_volume(fine), kPi * r * r * L, 0.001 * kPi * r * r * L);
  EXPECT_THROW(cylinder_mesh(r, L, some_pose(), 2), std::invalid_argument);
  EXPECT_THROW(cylinder_mesh(-r, L, some_pose()), std::invalid_argument);
}

TEST(PrimitiveMeshes, Sphere) {
  const double r = 0.75;
  const double exact = 4.0 / 3.0 * kPi * r * r * r;
  const TriangleMesh m = sphere_mesh(r, some_pose());
  EXPECT_TRUE(is_closed_and_oriented(m));
  expect_outward(m, some_pose().translation());
  // An inscribed polyhedron: a little smaller than the sphere.
  EXPECT_LT(signed_volume(m), exact);
  EXPECT_GT(signed_volume(m), 0.93 * exact);
  for (const Eigen::Vector3d& v : m.vertices) {
    EXPECT_NEAR((v - some_pose().translation()).norm(), r, 1e-12);
  }
  const TriangleMesh fine = sphere_mesh(r, Eigen::Isometry3d::Identity(), 96);
  EXPECT_TRUE(is_closed_and_oriented(fine));
  EXPECT_NEAR(signed_volume(fine), exact, 0.003 * exact);
  expect_box(fine.bounds(), Eigen::Vector3d::Constant(-r), Eigen::Vector3d::Constant(r), 1e-12);
  const TriangleMesh coarse = sphere_mesh(r, Eigen::Isometry3d::Identity(), 4);
  EXPECT_TRUE(is_closed_and_oriented(coarse));
  EXPECT_THROW(sphere_mesh(r, some_pose(), 3), std::invalid_argument);
  EXPECT_THROW(sphere_mesh(0.0, some_pose()), std::invalid_argument);
}

TEST(TriangleMeshTest, BoundsAndAppend) {
  TriangleMesh empty;
  expect_box(empty.bounds(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = Eigen::Vector3d(10, 0, 0);
  TriangleMesh a = box_mesh(Eigen::Vector3d(1, 1, 1), Eigen::Isometry3d::Identity());
  const TriangleMesh b = box_mesh(Eigen::Vector3d(2, 2, 2), X);
  a.append(b);
  EXPECT_EQ(a.vertices.size(), 16u);
  ASSERT_EQ(a.triangles.size(), 24u);
  EXPECT_EQ(a.triangles[12], b.triangles[0] + Eigen::Vector3i::Constant(8));
  EXPECT_TRUE(is_closed_and_oriented(a));
  EXPECT_NEAR(signed_volume(a), 1.0 + 8.0, 1e-12);
  expect_box(a.bounds(), {-0.5, -1, -1}, {11, 1, 1});
  empty.append(b);
  EXPECT_EQ(empty.triangles, b.triangles);
}

Terrain test_terrain() {
  Terrain t;
  t.origin_xy = Eigen::Vector2d(-4, -3);
  t.size_xy = Eigen::Vector2d(8, 6);
  t.resolution_m = 0.25;
  t.base_height_m = 0.5;
  return t;
}

TEST(TerrainMesh, FlatTerrainIsAClosedSlab) {
  const Terrain t = test_terrain();
  const TriangleMesh m = terrain_mesh(t, 1.0);
  EXPECT_EQ(m.name, "terrain");
  EXPECT_EQ(m.category, "terrain");
  const int nx = 33, ny = 25, rim = 2 * (nx - 1) + 2 * (ny - 1);
  EXPECT_EQ(m.vertices.size(), static_cast<size_t>(nx * ny + rim + 1));
  EXPECT_EQ(m.triangles.size(), static_cast<size_t>(2 * (nx - 1) * (ny - 1) + 3 * rim));
  EXPECT_TRUE(is_closed_and_oriented(m));
  EXPECT_NEAR(signed_volume(m), 8.0 * 6.0 * 1.0, 1e-9);
  expect_box(m.bounds(), {-4, -3, -0.5}, {4, 3, 0.5}, 1e-12);
}

TEST(TerrainMesh, FeaturesKeepItClosedAndFollowTheHeights) {
  Terrain t = test_terrain();
  t.piles.push_back({"pile", Eigen::Vector2d(1.5, 0.5), 1.5, 1.0});
  // Deeper than the skirt: the bottom must go under the trench floor.
  t.trenches.push_back({"trench", Eigen::Vector2d(-3, -2), Eigen::Vector2d(-1, -2), 0.5, 1.5});
  t.slopes.push_back(
      {"ramp", Eigen::Vector2d(-4, 1), Eigen::Vector2d(0, 3), Eigen::Vector2d(0, 1), 0.2});
  const double skirt = 0.5;
  const TriangleMesh m = terrain_mesh(t, skirt);
  EXPECT_TRUE(is_closed_and_oriented(m));
  const double bottom = t.base_height_m - 1.5 - skirt;
  expect_box(m.bounds(), {-4, -3, bottom}, {4, 3, t.base_height_m + 1.0}, 1e-12);
  // The top surface is the sampled heightfield.
  const Heightfield hf = t.sample();
  for (int i = 0; i < hf.nx * hf.ny; ++i) {
    const Eigen::Vector3d& v = m.vertices[i];
    EXPECT_EQ(v.z(), t.height_at(v.x(), v.y()));
  }
  // Volume: the slab under the base height plus the pile's analytic volume pi R^2 h / 3, within
  // the grid's sampling error.
  Terrain pile_only = test_terrain();
  pile_only.piles = t.piles;
  const double slab = 8.0 * 6.0 * skirt;
  const double pile = kPi * 1.5 * 1.5 * 1.0 / 3.0;
  EXPECT_NEAR(signed_volume(terrain_mesh(pile_only, skirt)), slab + pile, 0.01 * pile);
  EXPECT_THROW(terrain_mesh(t, 0.0), std::invalid_argument);
}

Truck test_truck() {
  Truck k;
  k.name = "hauler";
  k.bed_length_m = 5.0;
  k.bed_width_m = 2.4;
  k.bed_floor_height_m = 1.6;
  k.wall_height_m = 0.9;
  k.wall_thickness_m = 0.1;
  k.cab_length_m = 2.0;
  k.cab_width_m = 2.2;
  k.cab_height_m = 3.0;
  k.cab_gap_m = 0.3;
  return k;
}

TEST(TruckMesh, PartsBoundsAndVolume) {
  const Truck k = test_truck();
  const TriangleMesh m = truck_mesh(k);
  EXPECT_EQ(m.name, "hauler");
  EXPECT_EQ(m.category, "truck");
  // Floor slab, chassis, four walls and the cab: seven closed boxes.
  EXPECT_EQ(m.triangles.size(), 7u * 12u);
  EXPECT_TRUE(is_closed_and_oriented(m));
  expect_box(m.bounds(), {-2.5, -1.2, 0}, {2.5 + 0.3 + 2.0, 1.2, 3.0}, 1e-12);
  const double floor_and_chassis = 5.0 * 2.4 * 1.6;
  const double walls = 0.9 * (2 * 0.1 * 2.4 + 2 * 0.1 * (5.0 - 0.2));
  const double cab = 2.0 * 2.2 * 3.0;
  EXPECT_NEAR(signed_volume(m), floor_and_chassis + walls + cab, 1e-9);
  // The inside of the bed is empty down to the floor: no vertex strictly inside it.
  for (const Eigen::Vector3d& v : m.vertices) {
    const bool inside =
        std::abs(v.x()) < 2.4 - 1e-9 && std::abs(v.y()) < 1.1 - 1e-9 && v.z() > 1.6 + 1e-9;
    EXPECT_FALSE(inside) << v.transpose();
  }
}

TEST(TruckMesh, PlacedByItsPose) {
  Truck k = test_truck();
  k.X_WK.linear() = Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  k.X_WK.translation() = Eigen::Vector3d(0.5, -6.0, 0.0);
  const TriangleMesh m = truck_mesh(k);
  EXPECT_TRUE(is_closed_and_oriented(m));
  // Yaw 180: the cab is towards world -x.
  expect_box(m.bounds(), {0.5 - 4.8, -7.2, 0}, {0.5 + 2.5, -4.8, 3.0}, 1e-9);
  k.bed_floor_height_m = 0.1;  // no room left for the chassis
  EXPECT_THROW(truck_mesh(k), std::invalid_argument);
}

TEST(SceneMeshes, ShippedClutteredSite) {
  const Scene s = load_scene(std::string(BACKHOE_SCENES_DIR) + "/cluttered_site.yaml");
  const std::vector<TriangleMesh> meshes = scene_meshes(s);
  ASSERT_EQ(meshes.size(), 2u + s.obstacles.size());
  EXPECT_EQ(meshes[0].name, "terrain");
  EXPECT_EQ(meshes[1].name, "truck");
  EXPECT_EQ(meshes[1].category, "truck");
  for (size_t i = 0; i < s.obstacles.size(); ++i) {
    EXPECT_EQ(meshes[i + 2].name, s.obstacles[i].name);
    EXPECT_EQ(meshes[i + 2].category, s.obstacles[i].category);
  }
  for (const TriangleMesh& m : meshes) {
    EXPECT_TRUE(is_closed_and_oriented(m)) << m.name;
    EXPECT_GT(signed_volume(m), 0.0) << m.name;
  }
  // Terrain bounds: the 30 x 30 m site, 1 m skirt; the pile's 1.2 m apex falls between samples.
  expect_box(meshes[0].bounds(), {-15, -15, -1.0}, {15, 15, 1.2}, 0.01);
  // The truck: bed centre (0.5, -6.5), yaw -90 (backed up to the machine), the 3 m high cab
  // beyond the bed towards -y.
  expect_box(meshes[1].bounds(), {0.5 - 1.2, -6.5 - 4.8, 0}, {0.5 + 1.2, -6.5 + 2.5, 3.0}, 1e-9);
  // The pole: r 0.15, 9 m tall, standing on the ground at (6, -3.5).
  const auto pole = std::find_if(meshes.begin(), meshes.end(),
                                 [](const TriangleMesh& m) { return m.name == "pole"; });
  ASSERT_NE(pole, meshes.end());
  expect_box(pole->bounds(), {6.0 - 0.15, -3.5 - 0.15, 0}, {6.0 + 0.15, -3.5 + 0.15, 9.0}, 1e-9);
  // The power line runs along y across the whole site.
  const auto line = std::find_if(meshes.begin(), meshes.end(),
                                 [](const TriangleMesh& m) { return m.category == "power_line"; });
  ASSERT_NE(line, meshes.end());
  EXPECT_NEAR(line->bounds().sizes().y(), 30.0, 1e-9);
  EXPECT_NEAR(line->bounds().center().z(), 8.5, 1e-9);
}

TEST(SceneMeshes, EveryShippedSceneGivesClosedMeshes) {
  for (const char* name : {"truck_loading", "trench_digging"}) {
    const Scene s = load_scene(std::string(BACKHOE_SCENES_DIR) + "/" + name + ".yaml");
    for (const TriangleMesh& m : scene_meshes(s)) {
      EXPECT_TRUE(is_closed_and_oriented(m)) << name << " " << m.name;
      EXPECT_GT(signed_volume(m), 0.0) << name << " " << m.name;
    }
  }
}

}  // namespace
}  // namespace backhoe
