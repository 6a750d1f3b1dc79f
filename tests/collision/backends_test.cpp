// The octree and fast backends against the exact scene (FclSceneWorld) on the same geometry.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <map>
#include <memory>
#include <random>

#include <octomap/OcTree.h>
#include "core/collision/confirmed_world.h"
#include "core/collision/distance_field.h"
#include "core/collision/fast_math.h"
#include "core/collision/fast_world.h"
#include "core/collision/fcl_scene_world.h"
#include "core/collision/obstacle_field.h"
#include "core/collision/octree_world.h"
#include "core/collision/sphere_model.h"
#include "core/collision/voxel_map.h"
#include "core/scene/scene_mesh.h"
#include "core/scene/seed.h"
#include "tests/support/test_worlds.h"

namespace backhoe {
namespace {

using ::testing::HasSubstr;

constexpr double kDeg = M_PI / 180.0;
constexpr double kRes = 0.1;
const Eigen::Vector4d kRaised(0.0, 30 * kDeg, 90 * kDeg, 30 * kDeg);

const Backhoe& robot() {
  static const Backhoe r =
      Backhoe::from_urdf_file(std::string(BACKHOE_SCENES_DIR) + "/robots/backhoe.urdf");
  return r;
}

Eigen::Vector4d random_q(std::mt19937_64& rng) {
  Eigen::Vector4d q;
  for (int j = 0; j < kNumJoints; ++j) {
    q(j) = std::uniform_real_distribution<double>(robot().limits()[j].lower_rad,
                                                  robot().limits()[j].upper_rad)(rng);
  }
  return q;
}

std::vector<TriangleMesh> flat_ground_with(const std::vector<TriangleMesh>& extra = {}) {
  Terrain terrain;
  terrain.origin_xy = Eigen::Vector2d(-15, -15);
  terrain.size_xy = Eigen::Vector2d(30, 30);
  terrain.resolution_m = 0.5;
  std::vector<TriangleMesh> meshes{terrain_mesh(terrain)};
  meshes.front().name = "terrain";
  meshes.front().category = "terrain";
  meshes.insert(meshes.end(), extra.begin(), extra.end());
  return meshes;
}

// The three backends on one geometry: exact meshes, and the oracle map made from them.
struct Backends {
  std::unique_ptr<FclSceneWorld> exact;
  std::unique_ptr<OctreeWorld> octree;
  std::unique_ptr<FastWorld> fast;
  std::unique_ptr<FastWorld> certified;  // with edge certificates (whole motion and halves)
  Backends(const Eigen::Isometry3d& X_WB, const std::vector<TriangleMesh>& meshes) {
    const VoxelMap map = oracle_voxel_map(meshes, kRes);
    exact = std::make_unique<FclSceneWorld>(robot(), X_WB, meshes);
    octree = std::make_unique<OctreeWorld>(robot(), X_WB, map);
    fast = std::make_unique<FastWorld>(robot(), X_WB, map);
    FastWorldOptions options;
    options.certificate_pieces = 2;
    certified = std::make_unique<FastWorld>(robot(), X_WB, map, options);
  }
  std::vector<const CollisionWorld*> all() const { return {exact.get(), octree.get(), fast.get()}; }
};

const Backends& flat_backends() {
  static const Backends b(Eigen::Isometry3d::Identity(), flat_ground_with());
  return b;
}

const Scene& shipped(const std::string& name) {
  static std::map<std::string, Scene> scenes;
  auto it = scenes.find(name);
  if (it == scenes.end()) {
    it = scenes.emplace(name, load_scene(std::string(BACKHOE_SCENES_DIR) + "/" + name + ".yaml"))
             .first;
  }
  return it->second;
}

const Backends& scene_backends(const std::string& name) {
  static std::map<std::string, std::unique_ptr<Backends>> cache;
  auto& slot = cache[name];
  if (!slot) {
    const Scene& scene = shipped(name);
    slot = std::make_unique<Backends>(scene.robot.X_WB, scene_meshes(scene));
  }
  return *slot;
}

// ---------------------------------------------------------------------------------------------
// Sphere model

std::vector<Eigen::Vector3d> surface_samples_S(const LinkShape& shape, std::mt19937_64& rng,
                                               int n) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Eigen::Vector3d> out;
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d p(u(rng), u(rng), u(rng));
    switch (shape.type) {
      case LinkShape::Type::kBox: {
        const int axis = i % 3;
        p(axis) = (i / 3) % 2 ? 1.0 : -1.0;  // on a face; corners and edges come with u = +-1
        if (i < 8) p = Eigen::Vector3d(i & 1 ? 1 : -1, i & 2 ? 1 : -1, i & 4 ? 1 : -1);
        out.push_back(0.5 * shape.size.cwiseProduct(p));
        break;
      }
      case LinkShape::Type::kCylinder: {
        const double a = M_PI * u(rng), R = shape.size.x(), L = shape.size.y();
        if (i % 3 == 0) {  // a cap, rim included
          const double rho = R * std::sqrt(std::abs(u(rng)));
          out.emplace_back(rho * std::cos(a), rho * std::sin(a), (i % 2 ? 0.5 : -0.5) * L);
        } else {
          out.emplace_back(R * std::cos(a), R * std::sin(a), 0.5 * L * u(rng));
        }
        break;
      }
      case LinkShape::Type::kSphere:
        out.push_back(shape.size.x() * p.normalized());
        break;
    }
  }
  return out;
}

// True when p_L lies in node n and, below it, in some leaf whose every ancestor holds p_L too
// (what the checker's pruning relies on); counts the leaves reached.
bool covered_by_tree(const SphereModel& m, int n, const Eigen::Vector3f& p_L, int shape) {
  EXPECT_EQ(m.node_shape[n], shape);
  if ((p_L - Eigen::Vector3f(m.x[n], m.y[n], m.z[n])).norm() > m.r[n]) return false;
  if (m.is_leaf(n)) return true;
  for (int c = n + 1; c < m.skip[n]; c = m.skip[c]) {
    if (covered_by_tree(m, c, p_L, shape)) return true;
  }
  return false;
}

TEST(FastMath, SinCosLanesIsWithinItsStatedError) {
  // Every float in a fine sweep of [-20, 20] rad (the joints and their interpolations stay far
  // inside), compared with the double sine and cosine of the same float.
  std::vector<float> x;
  for (int i = -400000; i <= 400000; ++i) x.push_back(static_cast<float>(i * 5e-5));
  x.push_back(1000.0f);
  x.push_back(-1000.0f);
  std::vector<float> s(x.size()), c(x.size());
  sincos_lanes(x.data(), s.data(), c.data(), static_cast<int>(x.size()));
  double worst = 0.0;
  for (size_t i = 0; i < x.size(); ++i) {
    worst = std::max({worst, std::abs(s[i] - std::sin(static_cast<double>(x[i]))),
                      std::abs(c[i] - std::cos(static_cast<double>(x[i])))});
  }
  EXPECT_LE(worst, kSinCosMaxError);
  std::cout << "sincos_lanes: worst error " << worst << "\n";
}

TEST(SphereModel, EveryLinkSurfaceSampleIsInsideALeafOfItsShape) {
  const SphereModel model = make_sphere_model(robot().collision_shapes());
  ASSERT_EQ(model.shapes.size(), robot().collision_shapes().size());
  std::mt19937_64 rng(11);
  int samples = 0;
  for (size_t s = 0; s < model.shapes.size(); ++s) {
    const LinkShape& shape = robot().collision_shapes()[s];
    const SphereModel::Shape& entry = model.shapes[s];
    EXPECT_EQ(entry.link, shape.link);
    ASSERT_LT(entry.root, entry.end);
    EXPECT_EQ(model.skip[entry.root], entry.end) << shape.name;
    for (const Eigen::Vector3d& p_S : surface_samples_S(shape, rng, 3000)) {
      const Eigen::Vector3f p_L = (shape.X_LS * p_S).cast<float>();
      EXPECT_TRUE(covered_by_tree(model, entry.root, p_L, static_cast<int>(s)))
          << shape.name << " sample " << p_S.transpose();
      ++samples;
    }
  }
  EXPECT_EQ(samples, 3000 * static_cast<int>(model.shapes.size()));
  // Leaves are cells of at most 0.1 m per side: radius <= half the diagonal (+ float pad).
  for (size_t i = 0; i < model.num_nodes(); ++i) {
    if (model.is_leaf(static_cast<int>(i))) {
      EXPECT_LE(model.r[i], 0.5 * std::sqrt(3.0) * 0.1 + 1e-4);
    }
  }
}

TEST(SphereModel, CoversCylindersAndSpheresAndRejectsBadBounds) {
  std::vector<LinkShape> shapes(2);
  shapes[0].type = LinkShape::Type::kCylinder;
  shapes[0].size = Eigen::Vector3d(0.3, 1.7, 0);
  shapes[0]
      .X_LS.translate(Eigen::Vector3d(1, 2, 3))
      .rotate(Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 1, 0).normalized()));
  shapes[1].type = LinkShape::Type::kSphere;
  shapes[1].size = Eigen::Vector3d(0.25, 0, 0);
  const SphereModel model = make_sphere_model(shapes);
  EXPECT_EQ(model.shapes[1].end - model.shapes[1].root, 1) << "a sphere is one exact leaf";
  std::mt19937_64 rng(3);
  for (size_t s = 0; s < shapes.size(); ++s) {
    for (const Eigen::Vector3d& p_S : surface_samples_S(shapes[s], rng, 2000)) {
      const Eigen::Vector3f p = (shapes[s].X_LS * p_S).cast<float>();
      EXPECT_TRUE(covered_by_tree(model, model.shapes[s].root, p, static_cast<int>(s)))
          << s << ": " << p_S.transpose();
    }
  }
  SphereModelOptions bad;
  bad.max_leaf_m = 0.0;
  EXPECT_THAT([&] { make_sphere_model(shapes, bad); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("sphere bound 0")));
}

// ---------------------------------------------------------------------------------------------
// Distance field

TEST(DistanceField, IsALowerBoundAndFindsTheNearestVoxel) {
  std::mt19937_64 rng(5);
  std::uniform_int_distribution<int> key(-20, 20);
  std::vector<VoxelKey> occupied;
  for (int i = 0; i < 150; ++i) occupied.emplace_back(key(rng), key(rng), key(rng) / 2);
  sort_unique(&occupied);
  DistanceFieldOptions options;
  options.max_distance_m = 1.0;
  const DistanceField field(occupied, kRes, options);
  std::uniform_real_distribution<double> coord(-3.5, 3.5);
  double worst_nearest_error = 0.0;
  int far = 0;
  for (int i = 0; i < 3000; ++i) {
    const Eigen::Vector3d p(coord(rng), coord(rng), coord(rng));
    double truth = INFINITY;
    for (const VoxelKey& k : occupied) {
      const Eigen::Vector3d lo = k.cast<double>() * kRes;
      const Eigen::Vector3d c = p.cwiseMax(lo).cwiseMin(lo + Eigen::Vector3d::Constant(kRes));
      truth = std::min(truth, (p - c).norm());
    }
    ASSERT_LE(field.lower_bound(static_cast<float>(p.x()), static_cast<float>(p.y()),
                                static_cast<float>(p.z())),
              truth + 1e-5)
        << p.transpose();
    const PointProximity near = field.nearest(p);
    if (near.far) {
      // Beyond the cap: a lower bound, never below the cap less a voxel diagonal.
      ++far;
      EXPECT_LE(near.distance_m, truth + 1e-5) << p.transpose();
      EXPECT_GE(near.distance_m, options.max_distance_m - std::sqrt(3.0) * kRes - 1e-5);
      EXPECT_EQ(near.gradient_W.norm(), 0.0);
      continue;
    }
    EXPECT_LT(truth, options.max_distance_m + 1e-9) << p.transpose();
    EXPECT_GE(near.distance_m, truth - 1e-9);
    EXPECT_NEAR((p - near.nearest_W).norm(), near.distance_m, 1e-9);
    worst_nearest_error = std::max(worst_nearest_error, near.distance_m - truth);
  }
  // The transform picks the nearest voxel by centre; its box is within a voxel of the truth.
  EXPECT_LE(worst_nearest_error, std::sqrt(3.0) * kRes);
  EXPECT_GT(far, 100);  // the test reaches beyond the cap
}

// Without nearest() the field skips the centre transform; its bounds are the same bit for bit.
TEST(DistanceField, WithoutNearestTheSameBounds) {
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<int> key(-15, 15);
  std::vector<VoxelKey> occupied;
  for (int i = 0; i < 100; ++i) occupied.emplace_back(key(rng), key(rng), key(rng) / 2);
  sort_unique(&occupied);
  DistanceFieldOptions options;
  options.max_distance_m = 1.0;
  const DistanceField with(occupied, kRes, options);
  options.store_nearest = false;
  const DistanceField without(occupied, kRes, options);
  std::uniform_real_distribution<float> coord(-2.5f, 2.5f);
  for (int i = 0; i < 5000; ++i) {
    const float x = coord(rng), y = coord(rng), z = coord(rng);
    ASSERT_EQ(with.lower_bound(x, y, z), without.lower_bound(x, y, z)) << x << " " << y << " " << z;
    ASSERT_EQ(with.sphere_state(x, y, z, 0.3f, 50), without.sphere_state(x, y, z, 0.3f, 50));
  }
  EXPECT_TRUE(without.nearest(Eigen::Vector3d::Zero()).far);
}

// The field's value at a cell centre is the exact distance to the nearest voxel box (rounded
// down to a millimetre), not a centre distance less a voxel bound: the bound the fast checker's
// leaves are tested against.
TEST(DistanceField, CellCentresHoldTheExactDistanceToTheNearestVoxelBox) {
  std::mt19937_64 rng(11);
  std::uniform_int_distribution<int> key(-12, 12);
  std::vector<VoxelKey> occupied;
  for (int i = 0; i < 60; ++i) occupied.emplace_back(key(rng), key(rng), key(rng));
  sort_unique(&occupied);
  DistanceFieldOptions options;
  options.max_distance_m = 2.0;
  const DistanceField field(occupied, kRes, options);
  std::uniform_int_distribution<int> cell(-16, 16);
  int below_old_bound = 0;
  for (int i = 0; i < 2000; ++i) {
    const VoxelKey c(cell(rng), cell(rng), cell(rng));
    const Eigen::Vector3d p = (c.cast<double>() + Eigen::Vector3d::Constant(0.5)) * kRes;
    double truth = INFINITY, centre = INFINITY;
    for (const VoxelKey& k : occupied) {
      const Eigen::Vector3d lo = k.cast<double>() * kRes;
      const Eigen::Vector3d q = p.cwiseMax(lo).cwiseMin(lo + Eigen::Vector3d::Constant(kRes));
      truth = std::min(truth, (p - q).norm());
      centre = std::min(centre, (p - lo - Eigen::Vector3d::Constant(0.5 * kRes)).norm());
    }
    const double f = field.lower_bound(static_cast<float>(p.x()), static_cast<float>(p.y()),
                                       static_cast<float>(p.z()));
    ASSERT_LE(f, truth + 1e-5) << c.transpose();
    ASSERT_GE(f, truth - 0.0011) << c.transpose();  // a millimetre of rounding, float offsets
    // The old field's value there (centre distance less half a voxel diagonal) is lower.
    if (centre - std::sqrt(3.0) / 2.0 * kRes < f - 0.01) ++below_old_bound;
  }
  EXPECT_GT(below_old_bound, 1000);
}

// The dual cell's second chance (sphere_free_fine) never frees a sphere that reaches a voxel
// box, and frees spheres near surfaces that the one-cell test rejects.
TEST(DistanceField, SecondChanceOfTheDualCellIsConservativeAndTighter) {
  std::mt19937_64 rng(13);
  std::uniform_int_distribution<int> key(-12, 12);
  std::vector<VoxelKey> occupied;
  for (int i = 0; i < 80; ++i) occupied.emplace_back(key(rng), key(rng), key(rng));
  sort_unique(&occupied);
  const DistanceField field(occupied, kRes);
  std::uniform_real_distribution<double> coord(-1.6, 1.6), radius(0.0, 0.3);
  int freed_more = 0;
  for (int i = 0; i < 4000; ++i) {
    const Eigen::Vector3d p(coord(rng), coord(rng), coord(rng));
    const float r = static_cast<float>(radius(rng));
    double truth = INFINITY;
    for (const VoxelKey& k : occupied) {
      const Eigen::Vector3d lo = k.cast<double>() * kRes;
      const Eigen::Vector3d q = p.cwiseMax(lo).cwiseMin(lo + Eigen::Vector3d::Constant(kRes));
      truth = std::min(truth, (p - q).norm());
    }
    const float x = static_cast<float>(p.x()), y = static_cast<float>(p.y()),
                z = static_cast<float>(p.z());
    const bool fine = field.sphere_free_fine(x, y, z, r);
    if (fine) {
      ASSERT_GT(truth, r - 1e-5) << p.transpose() << " r " << r;
    }
    if (field.sphere_free(x, y, z, r)) {
      EXPECT_TRUE(fine) << p.transpose() << " r " << r;
    } else if (fine) {
      ++freed_more;
    }
  }
  EXPECT_GT(freed_more, 50);
}

TEST(ObstacleField, FarQueriesAreAnsweredWithoutASearchAndTerrainCanBeIgnored) {
  // Flat ground (terrain) and a pole on it; the field is capped at 1 m.
  VoxelMap map;
  map.resolution_m = kRes;
  for (int x = -30; x < 30; ++x) {
    for (int y = -30; y < 30; ++y) map.occupied.emplace_back(x, y, -1);
  }
  map.terrain = map.occupied;
  for (int z = 0; z < 20; ++z) map.occupied.emplace_back(10, 0, z);
  sort_unique(&map.occupied);
  sort_unique(&map.terrain);
  DistanceFieldOptions options;
  options.max_distance_m = 1.0;
  const ObstacleField field(map, options);
  const PointProximity ground = field.nearest(Eigen::Vector3d(-2.0, 0.05, 0.55), false);
  EXPECT_FALSE(ground.far);
  EXPECT_EQ(ground.object, "terrain");
  EXPECT_NEAR(ground.distance_m, 0.55, 1e-9);
  EXPECT_NEAR(ground.gradient_W.z(), 1.0, 1e-9);
  // The same point with the terrain ignored: the pole is 3 m away, beyond the cap.
  const PointProximity no_terrain = field.nearest(Eigen::Vector3d(-2.0, 0.05, 0.55), true);
  EXPECT_TRUE(no_terrain.far);
  EXPECT_GE(no_terrain.distance_m, 1.0 - std::sqrt(3.0) * kRes);
  const PointProximity pole = field.nearest(Eigen::Vector3d(0.5, 0.05, 0.55), true);
  EXPECT_FALSE(pole.far);
  EXPECT_EQ(pole.object, "map");
  EXPECT_NEAR(pole.distance_m, 0.5, 1e-9);
  EXPECT_NEAR(pole.gradient_W.x(), -1.0, 1e-9);
  // Far away (outside the grid): far, a lower bound, counted.
  const uint64_t far_before = field.far_queries();
  const PointProximity away = field.nearest(Eigen::Vector3d(100.0, 100.0, 50.0), false);
  EXPECT_TRUE(away.far);
  EXPECT_GT(away.distance_m, 50.0);
  EXPECT_EQ(field.far_queries(), far_before + 1);
  EXPECT_EQ(field.queries(), 4u);
  // An empty map: everything is far.
  const ObstacleField empty(VoxelMap{});
  EXPECT_TRUE(empty.nearest(Eigen::Vector3d::Zero(), false).far);
}

TEST(DistanceField, EmptyAndBadInput) {
  const DistanceField empty({}, kRes);
  EXPECT_TRUE(empty.empty());
  EXPECT_TRUE(empty.sphere_free(0, 0, 0, 100.0f));
  EXPECT_TRUE(std::isinf(empty.nearest(Eigen::Vector3d::Zero()).distance_m));
  for (double res : {0.0, -0.1, std::nan("")}) {
    EXPECT_THAT([&] { DistanceField f({VoxelKey(0, 0, 0)}, res); },
                ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("resolution")));
  }
  DistanceFieldOptions tiny;
  tiny.max_cells = 1000;
  EXPECT_THAT(
      [&] {
        DistanceField f({VoxelKey(0, 0, 0), VoxelKey(500, 0, 0)}, kRes, tiny);
      },
      ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("exceeds the limit")));
}

// ---------------------------------------------------------------------------------------------
// Hand-made cases: the three backends agree

TEST(Backends, BucketInsideTheTruckWall) {
  const Scene& scene = shipped("truck_loading");
  const Backends& b = scene_backends("truck_loading");
  // The bucket's tip inside the bed's side wall (x = rim.x + 1.15 .. 1.25), below the rim.
  const Eigen::Vector3d rim = scene.anchor_point("truck.rim_center");
  TaskPose pose;
  pose.p = scene.robot.X_WB.inverse() * Eigen::Vector3d(rim.x() + 1.15, rim.y(), rim.z() - 0.3);
  IkResult ik;
  for (double psi_deg = 60; psi_deg <= 150 && !ik.ok(); psi_deg += 10) {
    pose.psi = psi_deg * kDeg;
    ik = robot().inverse_kinematics(pose);
  }
  ASSERT_TRUE(ik.ok()) << ik.message;
  const CollisionResult exact = b.exact->check(ik.q);
  ASSERT_FALSE(exact.valid);
  EXPECT_THAT(exact.reason, HasSubstr("touches truck"));
  for (const CollisionWorld* w : b.all()) {
    EXPECT_FALSE(w->is_valid(ik.q)) << w->name();
    const CollisionResult r = w->check(ik.q);
    EXPECT_FALSE(r.valid) << w->name();
    EXPECT_THAT(r.reason, HasSubstr("bucket")) << w->name();
    EXPECT_EQ(w->clearance(ik.q), 0.0) << w->name();
  }
  // The dig allowance is for terrain, not for the truck.
  ContactAllowance dig;
  dig.bucket_terrain = true;
  for (const CollisionWorld* w : b.all()) EXPECT_FALSE(w->is_valid(ik.q, dig)) << w->name();
  // The initial pose is free everywhere.
  for (const CollisionWorld* w : b.all()) EXPECT_TRUE(w->is_valid(kRaised)) << w->name();
}

TEST(Backends, BucketTouchingAPole) {
  const Eigen::Vector3d tip_W = robot().task_pose(kRaised).p;
  Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();
  X_WO.translation() = tip_W + Eigen::Vector3d(0, 0, 1.0);
  TriangleMesh pole = cylinder_mesh(0.15, 6.0, X_WO);
  pole.name = "pole";
  pole.category = "pole";
  const Backends b(Eigen::Isometry3d::Identity(), flat_ground_with({pole}));
  for (const CollisionWorld* w : b.all()) {
    const CollisionResult r = w->check(kRaised);
    EXPECT_FALSE(r.valid) << w->name();
    ASSERT_FALSE(r.contacts.empty()) << w->name();
    EXPECT_FALSE(r.contacts.front().self) << w->name();
    EXPECT_NE(r.contacts.front().other, "terrain") << w->name();
  }
  // Swung away by 60 degrees the pole is far: free everywhere.
  Eigen::Vector4d away = kRaised;
  away(0) += 60 * kDeg;
  for (const CollisionWorld* w : b.all()) EXPECT_TRUE(w->is_valid(away)) << w->name();
  // The motion through the pole is invalid, the one away from it valid.
  Eigen::Vector4d other_side = kRaised;
  other_side(0) -= 60 * kDeg;
  for (const CollisionWorld* w : b.all()) {
    EXPECT_FALSE(w->is_motion_valid(away, other_side, 0.01)) << w->name();
    Eigen::Vector4d further = away;
    further(0) += 30 * kDeg;
    EXPECT_TRUE(w->is_motion_valid(away, further, 0.01)) << w->name();
  }
}

TEST(Backends, ArmFoldedIntoItself) {
  const Backends b(Eigen::Isometry3d::Identity(), {});
  std::mt19937_64 rng(7);
  int found = 0;
  for (int i = 0; i < 50000 && found < 5; ++i) {
    const Eigen::Vector4d q = random_q(rng);
    const CollisionResult exact = b.exact->check(q);
    if (exact.valid) continue;
    // Deeply folded (not grazing) so every backend must see it.
    bool deep = true;
    for (double d : {-0.03, 0.03}) {
      Eigen::Vector4d qq = q;
      qq(3) += d;
      qq(2) += d;
      deep = deep && robot().within_limits(qq) && !b.exact->is_valid(qq);
    }
    if (!deep) continue;
    ++found;
    for (const CollisionWorld* w : b.all()) {
      const CollisionResult r = w->check(q);
      EXPECT_FALSE(r.valid) << w->name() << " q " << q.transpose();
      ASSERT_FALSE(r.contacts.empty()) << w->name();
      EXPECT_TRUE(r.contacts.front().self) << w->name() << ": " << r.reason;
    }
  }
  EXPECT_EQ(found, 5);
  for (const CollisionWorld* w : b.all()) EXPECT_TRUE(w->is_valid(kRaised)) << w->name();
}

TEST(Backends, DigAllowanceLetsTheBucketIntoTheTerrainOnly) {
  const Backends& b = flat_backends();
  TaskPose pose;
  pose.p = Eigen::Vector3d(7.0, 0.0, -0.4);
  pose.psi = 95 * kDeg;
  const IkResult ik = robot().inverse_kinematics(pose);
  ASSERT_TRUE(ik.ok());
  ContactAllowance dig;
  dig.bucket_terrain = true;
  for (const CollisionWorld* w : b.all()) {
    const CollisionResult r = w->check(ik.q);
    EXPECT_FALSE(r.valid) << w->name();
    ASSERT_FALSE(r.contacts.empty());
    EXPECT_EQ(r.contacts.front().other, "terrain") << w->name();
    EXPECT_TRUE(w->is_valid(ik.q, dig)) << w->name() << ": " << w->check(ik.q, dig).reason;
  }
}

TEST(Backends, DigZoneAllowsTerrainContactOnlyWhileTheTipIsInside) {
  const Backends& b = flat_backends();
  TaskPose pose;
  pose.p = Eigen::Vector3d(7.0, 0.0, -0.4);
  pose.psi = 95 * kDeg;
  const IkResult ik = robot().inverse_kinematics(pose);
  ASSERT_TRUE(ik.ok());
  ContactAllowance inside, elsewhere;
  inside.bucket_terrain_zone_W =
      Eigen::AlignedBox3d(Eigen::Vector3d(6, -1, -1), Eigen::Vector3d(8, 1, 0.5));
  elsewhere.bucket_terrain_zone_W =
      Eigen::AlignedBox3d(Eigen::Vector3d(-8, -1, -1), Eigen::Vector3d(-6, 1, 0.5));
  for (const CollisionWorld* w : b.all()) {
    EXPECT_TRUE(w->is_valid(ik.q, inside)) << w->name() << ": " << w->check(ik.q, inside).reason;
    EXPECT_FALSE(w->is_valid(ik.q, elsewhere)) << w->name();
    EXPECT_THAT(w->check(ik.q, elsewhere).reason, HasSubstr("terrain")) << w->name();
  }
  // A dig stroke swinging out of the zone: the edge check (8 configurations per call on the
  // fast backend, the zone resolved per configuration) agrees with the point checks.
  pose.p = Eigen::Vector3d(7.0, 0.0, -0.1);
  const IkResult shallow = robot().inverse_kinematics(pose);
  ASSERT_TRUE(shallow.ok());
  for (double swing_deg : {3.0, 8.0, 20.0, 40.0}) {
    Eigen::Vector4d q1 = shallow.q;
    q1(0) += swing_deg * kDeg;
    for (const CollisionWorld* w : b.all()) {
      bool expected = true;
      const int segments = static_cast<int>(std::ceil(swing_deg * kDeg / 0.01));
      for (int k = 0; k <= segments && expected; ++k) {
        expected =
            w->is_valid(shallow.q + (static_cast<double>(k) / segments) * (q1 - shallow.q), inside);
      }
      EXPECT_EQ(w->is_motion_valid(shallow.q, q1, 0.01, inside), expected)
          << w->name() << " swing " << swing_deg;
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Cross-check on random configurations (the 100,000-configuration sweep is
// bench/micro/collision_crosscheck).

class CrossCheck : public ::testing::TestWithParam<std::string> {};

TEST_P(CrossCheck, FastHasNoFalseNegativesAndOctreeDiffersOnlyNearSurfaces) {
  const Backends& b = scene_backends(GetParam());
  std::mt19937_64 rng(derive_seed(2024, "collision_crosscheck/" + GetParam()));
  int exact_collisions = 0, fast_fp = 0, octree_fp = 0;
  for (int i = 0; i < 5000; ++i) {
    const Eigen::Vector4d q = random_q(rng);
    ContactAllowance allow;
    allow.bucket_terrain = i % 2 == 1;
    const bool exact = b.exact->is_valid(q, allow);
    const bool fast = b.fast->is_valid(q, allow);
    const bool octree = b.octree->is_valid(q, allow);
    exact_collisions += !exact;
    ASSERT_FALSE(fast && !exact) << "fast false negative at q " << q.transpose() << " dig "
                                 << allow.bucket_terrain;
    ASSERT_FALSE(octree && !exact) << "octree misses a collision at q " << q.transpose();
    if (exact && !fast) ++fast_fp;
    if (exact && !octree) {
      ++octree_fp;
      // Voxels cover the surfaces: the octree can only add collisions within a voxel diagonal.
      EXPECT_LE(b.exact->clearance(q, allow), std::sqrt(3.0) * kRes + 1e-6) << q.transpose();
    }
  }
  const int free = 5000 - exact_collisions;
  RecordProperty("exact_collisions", exact_collisions);
  RecordProperty("fast_false_positives", fast_fp);
  RecordProperty("octree_false_positives", octree_fp);
  std::cout << GetParam() << ": exact collisions " << exact_collisions << "/5000, fast FP "
            << fast_fp << "/" << free << ", octree FP " << octree_fp << "/" << free << "\n";
  EXPECT_GT(exact_collisions, 0);
  EXPECT_GT(free, 0);
}

INSTANTIATE_TEST_SUITE_P(ShippedScenes, CrossCheck,
                         ::testing::ValuesIn(backhoe::testing::shipped_scene_names()));

// The fast checker confirmed by the exact scene answers as the exact scene does, with the same
// check counts for the same queries, and asks the exact scene about few of them.
TEST(Backends, FastConfirmedByExactAnswersAsExactWithTheSameCounts) {
  const Backends& b = scene_backends("truck_loading");
  const ConfirmedWorld confirmed(
      *b.exact, std::shared_ptr<const CollisionWorld>(b.fast.get(), [](const CollisionWorld*) {}));
  EXPECT_EQ(confirmed.name(), "fast-exact");
  std::mt19937_64 rng(derive_seed(7, "confirmed_world"));
  ContactAllowance dig;
  dig.bucket_terrain = true;
  uint64_t queries = 0, to_exact = 0;  // checks of the confirmed world, and those it passed on
  const auto confirmed_call = [&](const auto& call) {
    const uint64_t before = b.exact->check_count();
    const bool ok = call();
    to_exact += b.exact->check_count() - before;
    return ok;
  };
  const uint64_t start = confirmed.check_count();
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector4d q = random_q(rng);
    const ContactAllowance& allow = i % 3 == 0 ? dig : ContactAllowance{};
    const bool c = confirmed_call([&] { return confirmed.is_valid(q, allow); });
    ASSERT_EQ(c, b.exact->is_valid(q, allow)) << q.transpose();
    ++queries;
  }
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector4d q0 = random_q(rng);
    Eigen::Vector4d dq(unit(rng), unit(rng), unit(rng), unit(rng));
    const Eigen::Vector4d q1 = q0 + 0.3 * dq;
    const uint64_t before_c = confirmed.check_count();
    const bool c = confirmed_call([&] { return confirmed.is_motion_valid(q0, q1, 0.01); });
    const uint64_t used_c = confirmed.check_count() - before_c;
    const uint64_t before_e = b.exact->check_count();
    const bool e = b.exact->is_motion_valid(q0, q1, 0.01);
    ASSERT_EQ(c, e) << q0.transpose() << " -> " << q1.transpose();
    ASSERT_EQ(used_c, b.exact->check_count() - before_e);
    queries += used_c;
  }
  EXPECT_EQ(confirmed.check_count() - start, queries);
  // The exact scene answered only the fast checker's positives.
  EXPECT_LT(to_exact, queries);
  std::cout << "fast-exact: " << to_exact << " of " << queries
            << " checks went to the exact scene\n";
}

// 100,000 configurations over the shipped scenes (an equal share each), fast against exact
// only: no false negative, and every false positive within the fast model's stated padding of
// the exact scene. The padding follows from the construction: a leaf sphere reaches at most its
// half diagonal sqrt(3)/2 max_leaf beyond its shape; a cell stores the distance F from its
// centre c to the nearest occupied voxel's box (the voxel's content may be anywhere in it), and
// a sphere at p is free when F exceeds r + |p - c|; so a sphere the field rejects is within
// 2 |p - c| <= sqrt(3) res of a voxel box, and the surface that made the voxel within sqrt(3) res
// of any point of it: 2 sqrt(3) res; plus the field's millimetre rounding. Self collision pads
// both shapes' leaves (sqrt(3) max_leaf).
TEST(CrossCheck, HundredThousandConfigurationsFastFalsePositivesWithinThePadding) {
  const std::vector<std::string> scenes = backhoe::testing::shipped_scene_names();
  ASSERT_FALSE(scenes.empty());
  const double leaf = SphereModelOptions{}.max_leaf_m;
  const double padding =
      std::max(std::sqrt(3.0) / 2.0 * leaf + 2.0 * std::sqrt(3.0) * kRes, std::sqrt(3.0) * leaf) +
      0.002;
  const int per_scene =
      (100000 + static_cast<int>(scenes.size()) - 1) / static_cast<int>(scenes.size());
  int total = 0, false_positives = 0, collisions = 0;
  double worst_fp_clearance = 0.0;
  for (const std::string& name : scenes) {
    const Backends& b = scene_backends(name);
    std::mt19937_64 rng(derive_seed(2024, "collision_crosscheck_100k/" + name));
    for (int i = 0; i < per_scene; ++i, ++total) {
      const Eigen::Vector4d q = random_q(rng);
      ContactAllowance allow;
      allow.bucket_terrain = i % 2 == 1;
      const bool exact = b.exact->is_valid(q, allow);
      const bool fast = b.fast->is_valid(q, allow);
      collisions += !exact;
      ASSERT_FALSE(fast && !exact) << name << ": fast false negative at q " << q.transpose()
                                   << " dig " << allow.bucket_terrain;
      if (exact && !fast) {
        ++false_positives;
        const double c = b.exact->clearance(q, allow);
        worst_fp_clearance = std::max(worst_fp_clearance, c);
        ASSERT_LE(c, padding) << name << ": fast false positive " << c << " m clear at q "
                              << q.transpose() << " dig " << allow.bucket_terrain;
      }
    }
  }
  std::cout << total << " configurations: exact collisions " << collisions
            << ", fast false positives " << false_positives << " of " << total - collisions
            << " free, the clearest " << worst_fp_clearance << " m (padding bound " << padding
            << " m)\n";
  EXPECT_GE(total, 100000);
  EXPECT_GT(false_positives, 0);  // the padding is real: some free configurations are rejected
}

// ---------------------------------------------------------------------------------------------
// Queries, edges, depth, bad input

TEST(Backends, NearestObstacleAndClearanceOnFlatGround) {
  const Backends& b = flat_backends();
  const double exact = b.exact->clearance(kRaised);
  for (const CollisionWorld* w : {static_cast<const CollisionWorld*>(b.octree.get()),
                                  static_cast<const CollisionWorld*>(b.fast.get())}) {
    const PointProximity near = w->nearest_obstacle(Eigen::Vector3d(3.0, 2.0, 0.9));
    // Flat ground at z = 0 is a voxel boundary: the layer [0, 0.1) touches it too, so the map's
    // surface is at z = 0.1.
    EXPECT_FALSE(near.far) << w->name();
    EXPECT_NEAR(near.distance_m, 0.8, 1e-6) << w->name();
    EXPECT_NEAR(near.gradient_W.z(), 1.0, 1e-6) << w->name();
    EXPECT_EQ(near.object, "terrain") << w->name();
    // 2.4 m above the map: the octree searches; the fast field's grid ends 1 m beyond the map,
    // so there it answers "far" with a lower bound (O(1), no search).
    const PointProximity high = w->nearest_obstacle(Eigen::Vector3d(3.0, 2.0, 2.5));
    if (high.far) {
      EXPECT_EQ(w->name(), "fast");
      EXPECT_GE(high.distance_m, 1.0);
      EXPECT_LE(high.distance_m, 2.4 + 1e-6);
    } else {
      EXPECT_NEAR(high.distance_m, 2.4, 1e-6) << w->name();
    }
    const double c = w->clearance(kRaised);
    EXPECT_GT(c, 0.0) << w->name();
    EXPECT_LE(c, exact + 1e-6) << w->name();
  }
  // The octree's clearance is the exact one to the voxels, within a voxel of the surfaces.
  EXPECT_NEAR(b.octree->clearance(kRaised), exact, std::sqrt(3.0) * kRes);
  // The fast lower bound is within its padding (leaf half diagonal + field bound).
  EXPECT_GT(b.fast->clearance(kRaised), exact - 0.45);
}

TEST(Backends, FastEdgeCheckMatchesItsPointChecks) {
  const Backends& b = scene_backends("truck_loading");
  std::mt19937_64 rng(17);
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector4d q0 = random_q(rng), q1 = random_q(rng);
    const double res = 0.02;
    const int segments =
        std::max(1, static_cast<int>(std::ceil((q1 - q0).cwiseAbs().maxCoeff() / res)));
    bool expected = true;
    for (int k = 1; k <= segments && expected; ++k) {
      expected = b.fast->is_valid(q0 + (static_cast<double>(k) / segments) * (q1 - q0));
    }
    b.fast->reset_check_count();
    EXPECT_EQ(b.fast->is_motion_valid(q0, q1, res), expected) << i;
    EXPECT_GE(b.fast->check_count(), 1u);
    EXPECT_LE(b.fast->check_count(), static_cast<uint64_t>(segments));
    if (expected) {
      EXPECT_EQ(b.fast->check_count(), static_cast<uint64_t>(segments));
    }
  }
}

// Short edges as planners make them (0.2 rad, half of them from free configurations): the
// fast edge check clears whole motions by certificates (spheres grown by how far they can
// move) before it checks configurations; it must never pass an edge the exact scene rejects
// at the same resolution, and never reject one its own point checks all pass.
TEST(Backends, FastEdgeCertificatesHaveNoFalseNegatives) {
  for (const std::string& name : backhoe::testing::shipped_scene_names()) {
    const Backends& b = scene_backends(name);
    std::mt19937_64 rng(derive_seed(31, "fast_edge_certificates/" + name));
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    int valid = 0, tested = 0;
    while (tested < 600) {
      const Eigen::Vector4d q0 = random_q(rng);
      if (tested % 2 == 0 && !b.exact->is_valid(q0)) continue;
      Eigen::Vector4d dq(unit(rng), unit(rng), unit(rng), unit(rng));
      const Eigen::Vector4d q1 = q0 + dq * (0.2 / dq.cwiseAbs().maxCoeff());
      if (!robot().within_limits(q1)) continue;
      ++tested;
      const double res = 0.01;
      const bool fast = b.certified->is_motion_valid(q0, q1, res);
      valid += fast;
      if (fast) {
        ASSERT_TRUE(b.exact->is_motion_valid(q0, q1, res))
            << name << ": fast edge false negative " << q0.transpose() << " -> " << q1.transpose();
      } else {
        const int segments =
            std::max(1, static_cast<int>(std::ceil((q1 - q0).cwiseAbs().maxCoeff() / res)));
        bool points = true;
        for (int k = 1; k <= segments && points; ++k) {
          points = b.fast->is_valid(q0 + (static_cast<double>(k) / segments) * (q1 - q0));
        }
        EXPECT_FALSE(points) << name << ": edge rejected though every point passes "
                             << q0.transpose() << " -> " << q1.transpose();
      }
    }
    EXPECT_GT(valid, 0) << name;
    EXPECT_LT(valid, tested) << name;
  }
}

// check() (the contacts) and is_valid() of the fast checker agree: both skip what the
// configuration cells certify and report the same early contacts.
TEST(Backends, FastCheckAgreesWithIsValid) {
  const Backends& b = scene_backends("truck_loading");
  std::mt19937_64 rng(derive_seed(5, "fast_check_agrees"));
  ContactAllowance dig;
  dig.bucket_terrain = true;
  for (int i = 0; i < 3000; ++i) {
    const Eigen::Vector4d q = random_q(rng);
    const ContactAllowance& allow = i % 2 == 0 ? dig : ContactAllowance{};
    const CollisionResult result = b.fast->check(q, allow);
    ASSERT_EQ(result.valid, b.fast->is_valid(q, allow))
        << q.transpose() << " dig " << allow.bucket_terrain << ": " << result.reason;
  }
}

TEST(Backends, CoarserOctreeDepthIsConservative) {
  const Scene& scene = shipped("truck_loading");
  const VoxelMap map = oracle_voxel_map(scene, kRes);
  const Backends& b = scene_backends("truck_loading");
  OctreeWorldOptions coarse;
  coarse.depth = 14;
  const OctreeWorld world(robot(), scene.robot.X_WB, map, coarse);
  EXPECT_NEAR(world.query_resolution_m(), 0.4, 1e-12);
  EXPECT_LT(world.num_voxels(), b.octree->num_voxels());
  std::mt19937_64 rng(19);
  int more = 0;
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector4d q = random_q(rng);
    const bool fine = b.octree->is_valid(q);
    const bool coarse_ok = world.is_valid(q);
    EXPECT_FALSE(coarse_ok && !fine) << q.transpose();
    more += fine && !coarse_ok;
  }
  EXPECT_GT(more, 0) << "a 0.4 m map should reject some configurations the 0.1 m map accepts";
  coarse.depth = 0;
  EXPECT_THAT([&] { OctreeWorld w(robot(), scene.robot.X_WB, map, coarse); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("depth 0")));
}

TEST(Backends, BadInput) {
  const Backends& b = flat_backends();
  Eigen::Vector4d q = kRaised;
  q(1) = std::nan("");
  for (const CollisionWorld* w : b.all()) {
    EXPECT_FALSE(w->is_valid(q)) << w->name();
    EXPECT_THAT(w->check(q).reason, HasSubstr("joint 'boom' is not finite")) << w->name();
    EXPECT_TRUE(std::isnan(w->clearance(q))) << w->name();
    EXPECT_FALSE(w->is_motion_valid(kRaised, q, 0.01)) << w->name();
    EXPECT_FALSE(w->is_motion_valid(q, kRaised, 0.01)) << w->name();
    EXPECT_FALSE(w->is_motion_valid(kRaised, kRaised, -1.0)) << w->name();
    EXPECT_TRUE(std::isnan(w->nearest_obstacle(Eigen::Vector3d(0, 0, NAN)).distance_m));
  }
  // Zero or negative map resolution.
  for (double res : {0.0, -0.1}) {
    EXPECT_THAT([&] { oracle_voxel_map(flat_ground_with(), res); },
                ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("resolution")));
    VoxelMap map;
    map.resolution_m = res;
    map.occupied = {VoxelKey(0, 0, 0)};
    EXPECT_THAT([&] { FastWorld w(robot(), Eigen::Isometry3d::Identity(), map); },
                ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("resolution")));
    EXPECT_THAT([&] { OctreeWorld w(robot(), Eigen::Isometry3d::Identity(), map); },
                ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("resolution")));
  }
  {
    VoxelMap map;
    map.occupied = {VoxelKey(0, 0, 0)};
    FastWorldOptions options;
    options.certificate_pieces = -1;
    EXPECT_THAT(
        [&] { FastWorld w(robot(), Eigen::Isometry3d::Identity(), map, options); },
        ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("certificate_pieces -1")));
  }
  // An empty map: only self collision remains.
  const VoxelMap empty;
  const FastWorld fast_empty(robot(), Eigen::Isometry3d::Identity(), empty);
  const OctreeWorld octree_empty(robot(), Eigen::Isometry3d::Identity(), empty);
  for (const CollisionWorld* w : {static_cast<const CollisionWorld*>(&fast_empty),
                                  static_cast<const CollisionWorld*>(&octree_empty)}) {
    EXPECT_TRUE(w->is_valid(kRaised)) << w->name();
    EXPECT_TRUE(std::isinf(w->nearest_obstacle(Eigen::Vector3d::Zero()).distance_m));
  }
  // A map with no free space around the machine: every configuration is invalid, with a reason.
  VoxelMap full;
  full.resolution_m = 0.5;
  for (int x = -30; x < 30; ++x) {
    for (int y = -30; y < 30; ++y) {
      for (int z = -2; z < 30; ++z) full.occupied.emplace_back(x, y, z);
    }
  }
  const FastWorld fast_full(robot(), Eigen::Isometry3d::Identity(), full);
  const OctreeWorld octree_full(robot(), Eigen::Isometry3d::Identity(), full);
  std::mt19937_64 rng(23);
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector4d qr = random_q(rng);
    for (const CollisionWorld* w : {static_cast<const CollisionWorld*>(&fast_full),
                                    static_cast<const CollisionWorld*>(&octree_full)}) {
      const CollisionResult r = w->check(qr);
      EXPECT_FALSE(r.valid) << w->name();
      EXPECT_THAT(r.reason, HasSubstr("touches map")) << w->name();
      EXPECT_EQ(w->clearance(qr), 0.0) << w->name();
    }
  }
  EXPECT_EQ(fast_full.nearest_obstacle(Eigen::Vector3d(1, 1, 1)).distance_m, 0.0);
  EXPECT_EQ(octree_full.nearest_obstacle(Eigen::Vector3d(1, 1, 1)).distance_m, 0.0);
}

// Perceived soil on a pile's flank: a surface point may lie anywhere in its voxel, so a voxel
// whose footprint reaches the surface is soil even when the surface under its centre is more
// than a voxel below it; a voxel floating above the pile is not, nor one outside the zones.
TEST(VoxelMap, PerceivedSoilOnAFlankIsLabelledByTheVoxelsFootprint) {
  Terrain terrain;
  terrain.origin_xy = Eigen::Vector2d(-10, -10);
  terrain.size_xy = Eigen::Vector2d(20, 20);
  Pile pile;
  pile.center_xy = Eigen::Vector2d(0, 0);
  pile.height_m = 2.0;
  pile.radius_m = 2.0;
  terrain.piles.push_back(pile);
  // On the flank the surface falls 1 m per metre: find a voxel whose centre is 0.13 m above
  // the surface under it and whose footprint corner reaches below the surface + one voxel.
  std::vector<VoxelKey> flank, floating;
  for (int i = 0; i < 20; ++i) {
    const VoxelKey k(i, 0, 0);
    const Eigen::Vector3d c = voxel_center(k, kRes);
    const double h = terrain.height_at(c.x(), c.y());
    if (h < 0.3 || h > 1.7) continue;  // on the flank
    const VoxelKey at(i, 0, static_cast<int>(std::floor((h + 0.13) / kRes)));
    flank.push_back(at);
    floating.push_back(at + VoxelKey(0, 0, 5));
  }
  ASSERT_FALSE(flank.empty());
  int above_a_voxel = 0;  // those the centre alone would have rejected
  for (const VoxelKey& k : flank) {
    const Eigen::Vector3d c = voxel_center(k, kRes);
    const std::vector<VoxelKey> one{k};
    if (c.z() > terrain.height_at(c.x(), c.y()) + kRes) {
      ++above_a_voxel;
      EXPECT_EQ(terrain_voxels_near_surface(one, kRes, terrain, kRes).size(), 1u)
          << "flank voxel at " << c.transpose();
    }
  }
  EXPECT_GT(above_a_voxel, 0);
  EXPECT_TRUE(terrain_voxels_near_surface(floating, kRes, terrain, kRes).empty());
  const Eigen::AlignedBox3d far(Eigen::Vector3d(5, 5, -1), Eigen::Vector3d(6, 6, 3));
  EXPECT_TRUE(terrain_voxels_near_surface(flank, kRes, terrain, kRes, {far}).empty());
  const Eigen::AlignedBox3d around(Eigen::Vector3d(-3, -3, -1), Eigen::Vector3d(3, 3, 3));
  EXPECT_EQ(terrain_voxels_near_surface(flank, kRes, terrain, kRes, {far, around}).size(),
            flank.size());
}

TEST(VoxelMap, FromAnOctreeAndTerrainLabels) {
  const VoxelMap oracle = oracle_voxel_map(flat_ground_with(), kRes);
  ASSERT_FALSE(oracle.occupied.empty());
  // Round trip through an OctoMap tree (pruned leaves expand back to voxels).
  octomap::OcTree tree(kRes);
  fill_octree(oracle.occupied, &tree);
  const VoxelMap back = voxel_map_from_octree(tree, oracle.terrain);
  EXPECT_EQ(back.occupied, oracle.occupied);
  EXPECT_EQ(back.terrain, oracle.terrain);
  // The tree itself is a backend input and answers like the map.
  const OctreeWorld from_tree(robot(), Eigen::Isometry3d::Identity(), tree, oracle.terrain);
  EXPECT_EQ(from_tree.num_voxels(), oracle.occupied.size());
  EXPECT_TRUE(from_tree.is_valid(kRaised));
  EXPECT_EQ(oracle.terrain.size(), oracle.occupied.size()) << "only terrain in this map";
  Terrain terrain;
  terrain.origin_xy = Eigen::Vector2d(-15, -15);
  terrain.size_xy = Eigen::Vector2d(30, 30);
  terrain.resolution_m = 0.5;
  const std::vector<VoxelKey> labels =
      terrain_voxels_near_surface(oracle.occupied, kRes, terrain, kRes);
  // Every voxel of the ground layers (z = 0 is a voxel boundary: both layers touch it) and of
  // the skirt is within a voxel of, or below, the surface.
  EXPECT_EQ(labels.size(), oracle.occupied.size());
  const std::vector<VoxelKey> in_zone = terrain_voxels_near_surface(
      oracle.occupied, kRes, terrain, kRes,
      {Eigen::AlignedBox3d(Eigen::Vector3d(5, -2, -0.5), Eigen::Vector3d(9, 2, 1))});
  EXPECT_EQ(in_zone.size(), 2u * 40u * 40u);
  EXPECT_THAT([&] { terrain_voxels_near_surface(oracle.occupied, kRes, terrain, -1.0); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("band -1")));
}

// Unknown cells an unknown-space policy made obstacles (VoxelMap::unknown): both map backends
// see them and name their contacts "unknown"; the same voxels seen are "map", and unknown soil
// labelled terrain stays diggable.
TEST(VoxelMap, UnknownVoxelsAreObstaclesNamedUnknownByBothBackends) {
  const Eigen::Vector3d tip_W = robot().task_pose(kRaised).p;
  Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();
  X_WO.translation() = tip_W + Eigen::Vector3d(0, 0, 1.0);
  TriangleMesh pole = cylinder_mesh(0.15, 6.0, X_WO);
  pole.name = "pole";
  pole.category = "pole";
  const VoxelMap ground = oracle_voxel_map(flat_ground_with(), kRes);
  VoxelMap seen = oracle_voxel_map(flat_ground_with({pole}), kRes);
  VoxelMap unseen = seen;
  std::set_difference(
      seen.occupied.begin(), seen.occupied.end(), ground.occupied.begin(), ground.occupied.end(),
      std::back_inserter(unseen.unknown), [](const VoxelKey& a, const VoxelKey& b) {
        return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
      });
  ASSERT_FALSE(unseen.unknown.empty());
  for (const VoxelMap* map : {&seen, &unseen}) {
    const std::string expected = map == &seen ? "map" : "unknown";
    const OctreeWorld octree(robot(), Eigen::Isometry3d::Identity(), *map);
    const FastWorld fast(robot(), Eigen::Isometry3d::Identity(), *map);
    EXPECT_EQ(octree.num_voxels(), map->occupied.size());
    for (const CollisionWorld* w :
         {static_cast<const CollisionWorld*>(&octree), static_cast<const CollisionWorld*>(&fast)}) {
      const CollisionResult r = w->check(kRaised);
      EXPECT_FALSE(r.valid) << w->name();
      ASSERT_FALSE(r.contacts.empty()) << w->name();
      for (const Contact& c : r.contacts) EXPECT_EQ(c.other, expected) << w->name();
      EXPECT_THAT(r.reason, HasSubstr("touches " + expected)) << w->name();
      Eigen::Vector4d away = kRaised;
      away(0) += 60 * kDeg;
      EXPECT_TRUE(w->is_valid(away)) << w->name();
    }
  }
  // Unknown voxels labelled terrain (the dig zone's unseen soil) are terrain: the bucket digs
  // into them with the dig allowance, nowhere else.
  VoxelMap soil = ground;
  soil.unknown = ground.terrain;
  const OctreeWorld octree(robot(), Eigen::Isometry3d::Identity(), soil);
  const FastWorld fast(robot(), Eigen::Isometry3d::Identity(), soil);
  TaskPose in_soil;
  in_soil.p = Eigen::Vector3d(7.0, 0.0, -0.4);
  in_soil.psi = 95 * kDeg;
  const IkResult ik = robot().inverse_kinematics(in_soil);
  ASSERT_TRUE(ik.ok());
  ContactAllowance dig;
  dig.bucket_terrain = true;
  for (const CollisionWorld* w :
       {static_cast<const CollisionWorld*>(&octree), static_cast<const CollisionWorld*>(&fast)}) {
    const CollisionResult r = w->check(ik.q);
    ASSERT_FALSE(r.valid) << w->name();
    for (const Contact& c : r.contacts) EXPECT_EQ(c.other, "terrain") << w->name();
    EXPECT_TRUE(w->is_valid(ik.q, dig)) << w->name() << ": " << w->check(ik.q, dig).reason;
  }
}

}  // namespace
}  // namespace backhoe
