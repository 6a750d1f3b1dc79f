// The Bullet world of the execution harness. This file and execution.cpp are the only places in
// the project that include Bullet.
//
// Cuttable soil (soil runs) follows the heightfield-plus-particles split of real-time
// earthmoving simulators (AGX Dynamics Terrain: M. Servin, T. Berglund, S. Nystedt, "A
// multiscale model of terrain dynamics for real-time earthmoving simulation", Advanced Modeling
// and Simulation in Engineering Sciences 8, 11 (2021), doi:10.1186/s40323-021-00196-3; Vortex
// Studio's earthmoving does the same): resting soil is the terrain heightfield, soil the
// cutting edge passes through becomes dynamic particles, and the soil ahead of the edge resists
// the cut with the fundamental earth-moving equation (soil_cutting.h). Simplifications, stated
// in core/sim/README.md: the resistance acts against the edge's motion only (the FEE's
// resultant direction is not resolved), and particles that come to rest stay particles (no
// merging back into the heightfield).
#include <BulletCollision/CollisionShapes/btHeightfieldTerrainShape.h>
#include <BulletCollision/NarrowPhaseCollision/btGjkEpaPenetrationDepthSolver.h>
#include <BulletCollision/NarrowPhaseCollision/btGjkPairDetector.h>
#include <BulletCollision/NarrowPhaseCollision/btPointCollector.h>
#include <BulletCollision/NarrowPhaseCollision/btVoronoiSimplexSolver.h>
#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointLimitConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>
#include <btBulletDynamicsCommon.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>

#include "core/scene/obstacle_motion.h"
#include "core/scene/scene_mesh.h"
#include "core/scene/seed.h"
#include "core/sim/bucket_geometry.h"
#include "core/sim/execution.h"
#include "core/sim/soil_cutting.h"

namespace backhoe {
namespace {

// Collision groups: the arm, the terrain, other static scene bodies, soil particles.
constexpr int kGroupArm = 1 << 6;
constexpr int kGroupTerrain = 1 << 7;
constexpr int kGroupStatic = 1 << 8;
constexpr int kGroupSoil = 1 << 9;

btVector3 bt(const Eigen::Vector3d& v) {
  return btVector3(static_cast<btScalar>(v.x()), static_cast<btScalar>(v.y()),
                   static_cast<btScalar>(v.z()));
}
Eigen::Vector3d eig(const btVector3& v) { return Eigen::Vector3d(v.x(), v.y(), v.z()); }
btTransform bt(const Eigen::Isometry3d& X) {
  const Eigen::Quaterniond q(X.linear());
  return btTransform(btQuaternion(static_cast<btScalar>(q.x()), static_cast<btScalar>(q.y()),
                                  static_cast<btScalar>(q.z()), static_cast<btScalar>(q.w())),
                     bt(Eigen::Vector3d(X.translation())));
}
Eigen::Isometry3d eig(const btTransform& X) {
  const btQuaternion q = X.getRotation();
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()).normalized().toRotationMatrix();
  out.translation() = eig(X.getOrigin());
  return out;
}

// Deterministic uniform numbers in [-1, 1) from a seed (SplitMix64 stream), identical on every
// platform (std:: distributions are not).
class Jitter {
 public:
  explicit Jitter(uint64_t seed) : state_(seed) {}
  double next() {
    state_ = splitmix64(state_);
    return static_cast<double>(state_ >> 11) * (2.0 / 9007199254740992.0) - 1.0;
  }

 private:
  uint64_t state_;
};

}  // namespace

struct SimWorld::Impl {
  const Backhoe& robot;
  const Scene& scene;
  const Pile* delivery_pile = nullptr;  // set_delivery_target: a spoil pile; null: the truck
  SimSettings settings;
  sim_internal::BucketGeometry bucket;
  Eigen::Vector4d effort = Eigen::Vector4d::Zero();
  Eigen::Vector4d damping = Eigen::Vector4d::Zero();
  std::array<Eigen::Vector3d, kNumLinks> p_LCom;  // COM of each link in its frame
  Eigen::Isometry3d X_BucketTip = Eigen::Isometry3d::Identity();
  double time_s = 0.0;

  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher{&config};
  btDbvtBroadphase broadphase;
  btMultiBodyConstraintSolver solver;
  btMultiBodyDynamicsWorld world{&dispatcher, &broadphase, &solver, &config};

  btMultiBody* arm = nullptr;
  std::vector<std::unique_ptr<btCollisionShape>> shapes;
  std::vector<std::unique_ptr<btMultiBodyLinkCollider>> colliders;  // index = joint (link - 1)
  std::vector<std::unique_ptr<btMultiBodyJointLimitConstraint>> limit_constraints;
  std::vector<std::unique_ptr<btTriangleMesh>> meshes;
  std::vector<float> heights;
  std::vector<std::unique_ptr<btRigidBody>> statics;
  std::vector<std::string> static_names;  // user index of a static body -> scene object name
  BucketCavity cavity;
  Heightfield terrain_hf;        // as it stands, cuts included (heights mirrors it for Bullet)
  double terrain_floor_m = 0.0;  // lowest height the Bullet heightfield's bounds allow
  std::unique_ptr<btSphereShape> particle_shape;
  std::vector<std::unique_ptr<btRigidBody>> particles;
  std::vector<double> particle_volume;  // bulk volume each particle carries [m^3]
  double particle_radius = 0.0;

  // Soil runs: zone index + 1 of every heightfield node (0: not soil), the zones' names, the
  // spawn sites in the bucket frame (the cavity, then ahead of the mouth) and the cut so far.
  bool soil_run = false;
  bool cutting = false;
  std::vector<uint8_t> zone_of_node;
  std::vector<std::string> zone_names;
  std::vector<Eigen::Vector3d> cavity_sites_L, ahead_sites_L;
  double cut_volume = 0.0, pending_volume = 0.0;
  int cut_particles = 0;
  std::string first_cut_site;
  double cutting_force = 0.0, peak_cutting_force = 0.0;
  uint64_t jitter_seed = 0;
  double soil_cpu_s = 0.0;  // thread CPU time of the soil's part of step()

  void add_particle(const Eigen::Vector3d& p_W, double mass, double volume_m3,
                    const Eigen::Vector3d& v_W = Eigen::Vector3d::Zero()) {
    const SoilSettings& soil = settings.soil;
    if (!particle_shape) {
      particle_radius = soil.particle_radius_m;
      particle_shape = std::make_unique<btSphereShape>(static_cast<btScalar>(particle_radius));
    }
    btVector3 inertia(0, 0, 0);
    particle_shape->calculateLocalInertia(static_cast<btScalar>(mass), inertia);
    btRigidBody::btRigidBodyConstructionInfo info(static_cast<btScalar>(mass), nullptr,
                                                  particle_shape.get(), inertia);
    btTransform X = btTransform::getIdentity();
    X.setOrigin(bt(p_W));
    info.m_startWorldTransform = X;
    info.m_friction = static_cast<btScalar>(soil.friction);
    info.m_rollingFriction = static_cast<btScalar>(soil.rolling_friction);
    info.m_spinningFriction = static_cast<btScalar>(soil.spinning_friction);
    info.m_restitution = static_cast<btScalar>(soil.restitution);
    auto body = std::make_unique<btRigidBody>(info);
    if (!settings.sleeping) body->setActivationState(DISABLE_DEACTIVATION);
    body->setLinearVelocity(bt(v_W));
    body->setUserIndex(1000000 + static_cast<int>(particles.size()));
    particle_volume.push_back(volume_m3);
    world.addRigidBody(body.get(), kGroupSoil,
                       kGroupArm | kGroupTerrain | kGroupStatic | kGroupSoil);
    particles.push_back(std::move(body));
  }

  Impl(const Backhoe& r, const Scene& s, const SimSettings& st)
      : robot(r),
        scene(s),
        settings(st),
        bucket(sim_internal::bucket_geometry(r)),
        cavity(bucket_cavity(r)) {}

  ~Impl() {
    for (auto& p : particles) world.removeRigidBody(p.get());
    for (auto& b : statics) world.removeRigidBody(b.get());
    for (auto& c : limit_constraints) world.removeMultiBodyConstraint(c.get());
    for (auto& c : colliders) world.removeCollisionObject(c.get());
    if (arm) {
      world.removeMultiBody(arm);
      delete arm;
    }
  }

  btCollisionShape* keep(btCollisionShape* shape) {
    shapes.emplace_back(shape);
    return shape;
  }

  /// A body of the scene (mass 0); `kinematic`: one that set_task_time moves.
  void add_static(btCollisionShape* shape, const btTransform& X_W, const std::string& name,
                  int group, bool kinematic = false) {
    btRigidBody::btRigidBodyConstructionInfo info(0.0, nullptr, shape);
    info.m_startWorldTransform = X_W;
    info.m_friction = static_cast<btScalar>(settings.soil.friction);
    info.m_restitution = static_cast<btScalar>(settings.soil.restitution);
    info.m_rollingFriction = static_cast<btScalar>(settings.soil.rolling_friction);
    info.m_spinningFriction = static_cast<btScalar>(settings.soil.spinning_friction);
    auto body = std::make_unique<btRigidBody>(info);
    body->setUserIndex(static_cast<int>(static_names.size()));
    if (kinematic) {  // before it joins the world, which keeps its kinematic bodies apart
      body->setCollisionFlags(body->getCollisionFlags() | btCollisionObject::CF_KINEMATIC_OBJECT);
      body->setActivationState(DISABLE_DEACTIVATION);
    }
    static_names.push_back(name);
    world.addRigidBody(body.get(), group, kGroupArm | kGroupSoil);
    statics.push_back(std::move(body));
  }

  void build_terrain() {
    Heightfield hf = scene.terrain.sample();
    terrain_hf = hf;
    heights.assign(hf.heights.begin(), hf.heights.end());
    const auto [lo, hi] = std::minmax_element(heights.begin(), heights.end());
    // Bullet centres the heightfield's bounds on its origin; a flat field still needs a height.
    // Soil runs leave room below for the cuts (Bullet reads `heights` in place, so lowering a
    // node is seen at the next step; the bounds are fixed at construction).
    const double min_h = *lo - 0.5 - (soil_run ? kMaxCutBelowLowest_m : 0.0), max_h = *hi + 0.5;
    terrain_floor_m = min_h + 0.01;
    auto* shape =
        new btHeightfieldTerrainShape(hf.nx, hf.ny, heights.data(), static_cast<btScalar>(min_h),
                                      static_cast<btScalar>(max_h), 2, false);
    shape->setLocalScaling(btVector3(static_cast<btScalar>(hf.resolution_m),
                                     static_cast<btScalar>(hf.resolution_m), 1));
    keep(shape);
    btTransform X_W = btTransform::getIdentity();
    X_W.setOrigin(
        btVector3(static_cast<btScalar>(hf.origin_xy.x() + 0.5 * (hf.nx - 1) * hf.resolution_m),
                  static_cast<btScalar>(hf.origin_xy.y() + 0.5 * (hf.ny - 1) * hf.resolution_m),
                  static_cast<btScalar>(0.5 * (min_h + max_h))));
    add_static(shape, X_W, "terrain", kGroupTerrain);
  }

  static constexpr double kMaxCutBelowLowest_m = 6.0;

  // The soil zones: every pile's disc and every trench's rectangle (as a capsule around its
  // centre line), grown by zone_margin_m; only the named site's with settings.soil.dig_site.
  void build_soil_zones() {
    const SoilSettings& st = settings.soil;
    if (!(st.zone_margin_m >= 0.0) || !std::isfinite(st.zone_margin_m)) {
      throw std::invalid_argument("soil zone margin " + std::to_string(st.zone_margin_m) +
                                  " m: expected a finite number >= 0");
    }
    struct Zone {
      std::string name;
      Eigen::Vector2d a, b;  // centre line (a == b for a pile)
      double radius;
    };
    std::vector<Zone> zones;
    std::string names;
    for (const Pile& p : scene.terrain.piles) {
      zones.push_back({p.name, p.center_xy, p.center_xy, p.radius_m + st.zone_margin_m});
    }
    for (const Trench& t : scene.terrain.trenches) {
      zones.push_back({t.name, t.start_xy, t.end_xy, 0.5 * t.width_m + st.zone_margin_m});
    }
    for (const Zone& z : zones) names += (names.empty() ? "" : ", ") + z.name;
    if (!st.dig_site.empty()) {
      std::vector<Zone> named;
      for (const Zone& z : zones) {
        if (z.name == st.dig_site) named.push_back(z);
      }
      if (named.empty()) {
        throw std::invalid_argument("soil run on scene '" + scene.name +
                                    "': no pile or trench named '" + st.dig_site +
                                    "' (the scene has: " + (names.empty() ? "none" : names) + ")");
      }
      zones = named;
    }
    if (zones.empty()) {
      throw std::invalid_argument("soil run on scene '" + scene.name +
                                  "': the scene has no pile or trench to dig");
    }
    if (zones.size() > 250) {
      throw std::invalid_argument("soil run on scene '" + scene.name +
                                  "': " + std::to_string(zones.size()) + " dig sites, at most 250");
    }
    const Heightfield& hf = terrain_hf;
    zone_of_node.assign(hf.heights.size(), 0);
    for (int iy = 0; iy < hf.ny; ++iy) {
      for (int ix = 0; ix < hf.nx; ++ix) {
        const Eigen::Vector2d p = hf.origin_xy + hf.resolution_m * Eigen::Vector2d(ix, iy);
        for (size_t k = 0; k < zones.size(); ++k) {
          const Zone& z = zones[k];
          const Eigen::Vector2d ab = z.b - z.a;
          const double t = ab.squaredNorm() > 0
                               ? std::clamp((p - z.a).dot(ab) / ab.squaredNorm(), 0.0, 1.0)
                               : 0.0;
          if ((z.a + t * ab - p).norm() <= z.radius) {
            zone_of_node[static_cast<size_t>(iy) * hf.nx + ix] = static_cast<uint8_t>(k + 1);
            break;
          }
        }
      }
    }
    for (const Zone& z : zones) zone_names.push_back(z.name);
  }

  // Lattice sites, in the bucket frame, where cut soil becomes particles: the heaped cavity
  // (clear of the plates by a radius), then a band ahead of the mouth for a full bucket.
  void build_spawn_sites() {
    const double r = settings.soil.particle_radius_m;
    const double d = 2.0 * r + 0.01;
    const double clear = r + 0.5 * bucket.plate_thickness_m + 0.005;
    const double half_y = bucket.half_width_inner_m - r - 0.005;
    const auto lattice = [&](const std::vector<Eigen::Vector2d>& region,
                             std::vector<Eigen::Vector3d>* out) {
      double u0 = 1e9, u1 = -1e9, v0 = 1e9, v1 = -1e9;
      for (const auto& p : region) {
        u0 = std::min(u0, p.x());
        u1 = std::max(u1, p.x());
        v0 = std::min(v0, p.y());
        v1 = std::max(v1, p.y());
      }
      for (double u = u0 + clear; u <= u1 - clear; u += d) {
        for (double v = v0 + clear; v <= v1 - clear; v += d) {
          if (sim_internal::inside_distance(region, {u, v}) < clear) continue;
          for (double y = -half_y; y <= half_y + 1e-9; y += d) {
            out->push_back(bucket.point_L(u, v, y));
          }
        }
      }
    };
    lattice(bucket.heaped_hull, &cavity_sites_L);
    // Ahead of the heap: the mouth moved out along the opening normal by the heap and 3 layers.
    const Eigen::Vector2d n = bucket.heap_direction_2d;
    const Eigen::Vector2d m0 = bucket.cutting_edge_2d, m1 = bucket.mouth_back_2d;
    std::vector<Eigen::Vector2d> band{m0 + 0.4 * n, m1 + 0.4 * n, m0 + (0.4 + 3 * d) * n,
                                      m1 + (0.4 + 3 * d) * n};
    lattice(sim_internal::convex_hull(band), &ahead_sites_L);
  }

  // The cutting edge in W: its centre, unit lateral axis and velocity of the centre.
  struct Edge {
    Eigen::Vector3d c_W, axis_W, v_W, lip_W, opening_W;
    Eigen::Matrix<double, 3, 4> J_W;  // d c_W / dq
  };
  Edge edge_state() const {
    Edge e;
    const Eigen::Isometry3d X = X_WL(static_cast<int>(LinkId::kBucket));
    e.c_W = X * cavity.cutting_edge_L;
    e.axis_W = X.linear() * cavity.lateral_axis_L;
    e.lip_W = X.linear() * cavity.lip_direction_L;
    e.opening_W = X.linear() * cavity.opening_normal_L;
    Eigen::Vector4d q, qd;
    for (int j = 0; j < kNumJoints; ++j) {
      q(j) = arm->getJointPos(j);
      qd(j) = arm->getJointVel(j);
    }
    e.J_W = scene.robot.X_WB.linear() *
            robot.geometric_jacobian(q, LinkId::kBucket, cavity.cutting_edge_L).topRows<3>();
    e.v_W = e.J_W * qd;
    return e;
  }

  size_t node_index(int ix, int iy) const { return static_cast<size_t>(iy) * terrain_hf.nx + ix; }
  // Zone (index + 1) of the node nearest (x, y), 0 outside the grid or any zone.
  int zone_at(double x, double y) const {
    const Heightfield& hf = terrain_hf;
    const int ix = static_cast<int>(std::lround((x - hf.origin_xy.x()) / hf.resolution_m));
    const int iy = static_cast<int>(std::lround((y - hf.origin_xy.y()) / hf.resolution_m));
    if (ix < 0 || iy < 0 || ix >= hf.nx || iy >= hf.ny) return 0;
    return zone_of_node[node_index(ix, iy)];
  }

  // The FEE resistance of the soil ahead of the edge, applied as joint torques against the
  // edge's predicted motion and never more than what stops it within the step (an implicit,
  // Coulomb-like resistance: it can stall the arm, never push it back). tau_applied: the
  // actuator torques of this step, less damping.
  void apply_cutting_resistance(const Eigen::Vector4d& tau_applied) {
    cutting_force = 0.0;
    const Edge e = edge_state();
    const double res = terrain_hf.resolution_m;
    // The motion this step would have without the soil: v + dt J M^-1 (tau - g).
    Eigen::Vector4d q, qd;
    for (int j = 0; j < kNumJoints; ++j) {
      q(j) = arm->getJointPos(j);
      qd(j) = arm->getJointVel(j);
    }
    const Eigen::Matrix4d M = mass_matrix(robot, q);
    const Eigen::Matrix4d M_inv = M.inverse();
    const Eigen::Vector4d qdd_free =
        M_inv * (tau_applied - gravity_torques(robot, scene.robot.X_WB, q));
    const double dt = settings.time_step_s;
    const Eigen::Vector3d v_pred = e.v_W + dt * e.J_W * qdd_free;
    // Ahead: the horizontal direction of motion (the mouth's when the edge barely moves).
    Eigen::Vector3d ahead(v_pred.x(), v_pred.y(), 0.0);
    if (ahead.norm() < 0.01) ahead = Eigen::Vector3d(e.opening_W.x(), e.opening_W.y(), 0.0);
    if (ahead.norm() < 1e-6) return;
    ahead.normalize();
    // Depth of soil above the edge one cell ahead, across the edge (3 samples).
    const double half = 0.5 * cavity.cutting_edge_width_m;
    double depth = 0.0;
    for (double s : {-0.5, 0.0, 0.5}) {
      const Eigen::Vector3d p = e.c_W + s * half * e.axis_W + res * ahead;
      if (zone_at(p.x(), p.y()) == 0) continue;
      depth += std::max(0.0, terrain_hf.height_at(p.x(), p.y()) - p.z()) / 3.0;
    }
    if (depth <= 0.0 || v_pred.norm() < 1e-9) return;
    const Eigen::Vector3d dir = v_pred.normalized();
    // Rake: between the lip (from the edge into the bucket) and the direction opposite to
    // travel; buckets cut at 20..120 deg.
    const double rake = std::clamp(std::acos(std::clamp(e.lip_W.dot(-dir), -1.0, 1.0)),
                                   20.0 * M_PI / 180.0, 120.0 * M_PI / 180.0);
    SoilStrength strength;
    strength.bulk_density_kg_m3 = settings.soil.bulk_density_kg_m3;
    strength.internal_friction = settings.soil.friction;
    strength.tool_friction = settings.soil.tool_friction;
    strength.cohesion_pa = settings.soil.cohesion_pa;
    strength.adhesion_pa = settings.soil.adhesion_pa;
    const double fee =
        cutting_resistance(depth, cavity.cutting_edge_width_m, rake, strength).force_n;
    // The force that would stop the edge within the step: m_eff |v_pred| / dt.
    const double inv_m_eff = dir.dot(e.J_W * M_inv * e.J_W.transpose() * dir);
    const double stop = inv_m_eff > 0 ? v_pred.norm() / (dt * inv_m_eff) : fee;
    cutting_force = std::min(fee, stop);
    peak_cutting_force = std::max(peak_cutting_force, cutting_force);
    const Eigen::Vector4d tau = e.J_W.transpose() * (-cutting_force * dir);
    for (int j = 0; j < kNumJoints; ++j) arm->addJointTorque(j, static_cast<btScalar>(tau(j)));
  }

  // Lowers the soil nodes the cutting edge is below to the edge (nodes within half a cell of
  // the edge's horizontal line, across its width) and adds the volume to the pending cut.
  void cut_terrain() {
    const Edge e = edge_state();
    Heightfield& hf = terrain_hf;
    const double res = hf.resolution_m;
    const double half = 0.5 * cavity.cutting_edge_width_m;
    const Eigen::Vector3d e0 = e.c_W - half * e.axis_W, e1 = e.c_W + half * e.axis_W;
    const Eigen::Vector2d a = e0.head<2>(), ab = (e1 - e0).head<2>();
    if (ab.squaredNorm() < 1e-12) return;
    const int ix0 = std::max(
        0, static_cast<int>(std::floor((std::min(e0.x(), e1.x()) - res - hf.origin_xy.x()) / res)));
    const int ix1 = std::min(
        hf.nx - 1,
        static_cast<int>(std::ceil((std::max(e0.x(), e1.x()) + res - hf.origin_xy.x()) / res)));
    const int iy0 = std::max(
        0, static_cast<int>(std::floor((std::min(e0.y(), e1.y()) - res - hf.origin_xy.y()) / res)));
    const int iy1 = std::min(
        hf.ny - 1,
        static_cast<int>(std::ceil((std::max(e0.y(), e1.y()) + res - hf.origin_xy.y()) / res)));
    Eigen::AlignedBox2d changed;
    for (int iy = iy0; iy <= iy1; ++iy) {
      for (int ix = ix0; ix <= ix1; ++ix) {
        const size_t k = node_index(ix, iy);
        const int zone = zone_of_node[k];
        if (zone == 0) continue;
        const Eigen::Vector2d p = hf.origin_xy + res * Eigen::Vector2d(ix, iy);
        const double t = (p - a).dot(ab) / ab.squaredNorm();
        if (t < 0.0 || t > 1.0 || (a + t * ab - p).norm() > 0.5 * res) continue;
        const double z = std::max(e0.z() + t * (e1.z() - e0.z()), terrain_floor_m);
        if (hf.heights[k] <= z) continue;
        const double dv = (hf.heights[k] - z) * res * res;
        hf.heights[k] = z;
        heights[k] = static_cast<float>(z);
        cut_volume += dv;
        pending_volume += dv;
        changed.extend(p);
        if (first_cut_site.empty()) first_cut_site = zone_names[zone - 1];
      }
    }
    if (changed.isEmpty()) return;
    // Particles resting where the ground dropped must fall with it.
    changed.extend(changed.min() - Eigen::Vector2d::Constant(res));
    changed.extend(changed.max() + Eigen::Vector2d::Constant(res));
    for (auto& p : particles) {
      const btVector3& o = p->getWorldTransform().getOrigin();
      if (changed.contains(Eigen::Vector2d(o.x(), o.y()))) p->activate(true);
    }
  }

  // Makes the pending cut into particles: each at the lowest free cavity site above the
  // terrain, or ahead of the mouth when the bucket is full, moving with the bucket.
  void spawn_cut_particles() {
    const SoilSettings& st = settings.soil;
    const double r = st.particle_radius_m;
    const double v_p = 4.0 / 3.0 * M_PI * r * r * r / st.packing_fraction;
    if (pending_volume < v_p || cut_particles >= st.max_soil_particles) return;
    const Eigen::Isometry3d X = X_WL(static_cast<int>(LinkId::kBucket));
    // Particles near the bucket (the sites' bounding sphere) to test against.
    std::vector<Eigen::Vector3d> near;
    const Eigen::Vector3d centre = X * bucket.cutting_edge_L;
    for (const auto& p : particles) {
      const Eigen::Vector3d o = eig(p->getWorldTransform().getOrigin());
      if ((o - centre).norm() < 4.0) near.push_back(o);
    }
    Eigen::Vector4d q, qd;
    for (int j = 0; j < kNumJoints; ++j) {
      q(j) = arm->getJointPos(j);
      qd(j) = arm->getJointVel(j);
    }
    const auto free_at = [&](const Eigen::Vector3d& p_W) {
      if (p_W.z() - r < terrain_hf.height_at(p_W.x(), p_W.y())) return false;
      for (const Eigen::Vector3d& o : near) {
        if ((o - p_W).squaredNorm() < 3.6 * r * r) return false;  // (1.9 r)^2
      }
      return true;
    };
    for (const std::vector<Eigen::Vector3d>* sites : {&cavity_sites_L, &ahead_sites_L}) {
      std::vector<std::pair<double, int>> order;
      order.reserve(sites->size());
      for (size_t i = 0; i < sites->size(); ++i) {
        order.emplace_back((X * (*sites)[i]).z(), static_cast<int>(i));
      }
      std::stable_sort(order.begin(), order.end());
      for (const auto& [z, i] : order) {
        if (pending_volume < v_p || cut_particles >= st.max_soil_particles) return;
        Eigen::Vector3d p_L = (*sites)[i];
        Jitter jitter(derive_seed(jitter_seed, "sim.cut." + std::to_string(cut_particles)));
        for (int c = 0; c < 3; ++c) p_L(c) += 0.004 * jitter.next();
        const Eigen::Vector3d p_W = X * p_L;
        if (!free_at(p_W)) continue;
        const Eigen::Vector3d v_W =
            scene.robot.X_WB.linear() *
            (robot.geometric_jacobian(q, LinkId::kBucket, p_L).topRows<3>() * qd);
        add_particle(p_W, st.bulk_density_kg_m3 * v_p, v_p, v_W);
        near.push_back(p_W);
        pending_volume -= v_p;
        ++cut_particles;
      }
    }
  }

  void build_static_meshes() {
    for (const TriangleMesh& mesh : static_scene_meshes(scene)) {
      if (mesh.category == "terrain") continue;  // the heightfield above
      auto tm = std::make_unique<btTriangleMesh>();
      for (const Eigen::Vector3i& t : mesh.triangles) {
        tm->addTriangle(bt(mesh.vertices[t(0)]), bt(mesh.vertices[t(1)]), bt(mesh.vertices[t(2)]));
      }
      auto* shape = new btBvhTriangleMeshShape(tm.get(), true);
      keep(shape);
      meshes.push_back(std::move(tm));
      add_static(shape, btTransform::getIdentity(), mesh.name, kGroupStatic);
    }
  }

  // Moving obstacles: kinematic bodies of their primitive shape, moved by set_task_time. In the
  // static group, so they meet the arm and the soil (Bullet pairs no kinematic with static body).
  struct MovingBody {
    const Obstacle* obstacle = nullptr;
    btRigidBody* body = nullptr;
    btConvexShape* shape = nullptr;
  };
  std::vector<MovingBody> moving;

  void build_moving_obstacles() {
    for (const Obstacle& o : scene.obstacles) {
      if (!o.moves()) continue;
      btConvexShape* shape = nullptr;
      switch (o.shape) {
        case Obstacle::Shape::kBox:
          shape = new btBoxShape(bt(Eigen::Vector3d(0.5 * o.size)));
          break;
        case Obstacle::Shape::kCylinder:
          shape =
              new btCylinderShapeZ(bt(Eigen::Vector3d(o.size.x(), o.size.x(), 0.5 * o.size.y())));
          break;
        case Obstacle::Shape::kSphere:
          shape = new btSphereShape(static_cast<btScalar>(o.size.x()));
          break;
      }
      keep(shape);
      add_static(shape, bt(o.X_WO), o.name, kGroupStatic, true);
      moving.push_back({&o, statics.back().get(), shape});
    }
  }

  void read_dynamics() {
    const urdf::ModelInterfaceSharedPtr model = urdf::parseURDF(robot.urdf_xml());
    for (int j = 0; j < kNumJoints; ++j) {
      effort(j) = robot.limits()[j].effort_nm;
      if (!(effort(j) > 0.0)) {
        throw RobotModelError(robot.source() + ": joint '" + robot.joint_names()[j] +
                              "' has no positive effort limit; the controller needs one [N m]");
      }
      if (model) {
        const urdf::JointConstSharedPtr joint = model->getJoint(robot.joint_names()[j]);
        if (joint && joint->dynamics) damping(j) = std::max(0.0, joint->dynamics->damping);
      }
    }
  }

  void build_arm(const Eigen::Vector4d& q0) {
    const Eigen::Isometry3d& X_WB = scene.robot.X_WB;
    for (int k = 0; k < kNumLinks; ++k) p_LCom[k] = robot.inertials()[k].p_LCom;
    const LinkPoses X0 = robot.forward_kinematics(Eigen::Vector4d::Zero());
    X_BucketTip =
        X0[static_cast<int>(LinkId::kBucket)].inverse() * X0[static_cast<int>(LinkId::kBucketTip)];
    const LinkInertial& base = robot.inertials()[0];
    arm = new btMultiBody(kNumJoints, static_cast<btScalar>(std::max(base.mass_kg, 1.0)),
                          bt(Eigen::Vector3d(base.I_Com.diagonal())), true, false);
    Eigen::Isometry3d X_WBaseCom = X_WB;
    X_WBaseCom.translate(p_LCom[0]);
    arm->setBaseWorldTransform(bt(X_WBaseCom));
    for (int j = 0; j < kNumJoints; ++j) {
      const int parent = j, child = j + 1;
      // The joint frame is the child frame at q = 0; its axis from a small motion of the joint.
      const Eigen::Isometry3d X_PC = X0[parent].inverse() * X0[child];
      Eigen::Vector4d q_eps = Eigen::Vector4d::Zero();
      q_eps(j) = 1e-3;
      const Eigen::Matrix3d R_rel =
          X0[child].linear().transpose() * robot.forward_kinematics(q_eps)[child].linear();
      const Eigen::AngleAxisd aa(R_rel);
      const Eigen::Vector3d axis_C = (aa.angle() >= 0 ? 1.0 : -1.0) * aa.axis();
      const LinkInertial& in = robot.inertials()[child];
      const Eigen::Quaterniond R_PC(X_PC.linear());
      arm->setupRevolute(
          j, static_cast<btScalar>(in.mass_kg), bt(Eigen::Vector3d(in.I_Com.diagonal())), j - 1,
          btQuaternion(static_cast<btScalar>(R_PC.x()), static_cast<btScalar>(R_PC.y()),
                       static_cast<btScalar>(R_PC.z()), static_cast<btScalar>(R_PC.w()))
              .inverse(),
          bt(axis_C), bt(Eigen::Vector3d(X_PC.translation() - p_LCom[parent])), bt(p_LCom[child]),
          true);
    }
    arm->finalizeMultiDof();
    arm->setHasSelfCollision(false);
    arm->setLinearDamping(0);
    arm->setAngularDamping(0);
    arm->setUseGyroTerm(true);
    arm->setCanSleep(false);
    // Default 1000 N s caps contact and limit impulses far below what a 20 t arm needs.
    arm->setMaxAppliedImpulse(1e7);
    arm->setMaxCoordinateVelocity(20);
    world.addMultiBody(arm);
    for (int j = 0; j < kNumJoints; ++j) {
      arm->setJointPos(j, static_cast<btScalar>(q0(j)));
      arm->setJointVel(j, 0);
      auto* compound = new btCompoundShape();
      keep(compound);
      const int link = j + 1;
      for (const LinkShape& s : robot.collision_shapes()) {
        if (static_cast<int>(s.link) != link) continue;
        btCollisionShape* child = nullptr;
        switch (s.type) {
          case LinkShape::Type::kBox:
            child = new btBoxShape(bt(Eigen::Vector3d(0.5 * s.size)));
            break;
          case LinkShape::Type::kCylinder:
            child =
                new btCylinderShapeZ(bt(Eigen::Vector3d(s.size.x(), s.size.x(), 0.5 * s.size.y())));
            break;
          case LinkShape::Type::kSphere:
            child = new btSphereShape(static_cast<btScalar>(s.size.x()));
            break;
        }
        keep(child);
        Eigen::Isometry3d X_ComS = s.X_LS;
        X_ComS.pretranslate(-p_LCom[link]);
        compound->addChildShape(bt(X_ComS), child);
      }
      auto collider = std::make_unique<btMultiBodyLinkCollider>(arm, j);
      collider->setCollisionShape(compound);
      collider->setFriction(static_cast<btScalar>(settings.soil.friction));
      collider->setRollingFriction(static_cast<btScalar>(settings.soil.rolling_friction));
      collider->setSpinningFriction(static_cast<btScalar>(settings.soil.spinning_friction));
      collider->setRestitution(static_cast<btScalar>(settings.soil.restitution));
      collider->setUserIndex(-1 - link);
      world.addCollisionObject(collider.get(), kGroupArm,
                               kGroupTerrain | kGroupStatic | kGroupSoil);
      arm->getLink(j).m_collider = collider.get();
      colliders.push_back(std::move(collider));
      const JointLimits& lim = robot.limits()[j];
      auto limit = std::make_unique<btMultiBodyJointLimitConstraint>(
          arm, j, static_cast<btScalar>(lim.lower_rad), static_cast<btScalar>(lim.upper_rad));
      limit->setMaxAppliedImpulse(1e7);
      world.addMultiBodyConstraint(limit.get());
      limit_constraints.push_back(std::move(limit));
    }
    update_transforms();
  }

  void update_transforms() {
    btAlignedObjectArray<btQuaternion> rot;
    btAlignedObjectArray<btVector3> pos;
    arm->forwardKinematics(rot, pos);
    arm->updateCollisionObjectWorldTransforms(rot, pos);
  }

  Eigen::Isometry3d X_WL(int link) const {
    if (link == 0) return scene.robot.X_WB;
    Eigen::Isometry3d X = eig(colliders[link - 1]->getWorldTransform());
    X.translate(-p_LCom[link]);
    return X;
  }

  /// Point in the bucket link frame.
  Eigen::Vector3d to_bucket(const Eigen::Vector3d& p_W) const {
    return X_WL(static_cast<int>(LinkId::kBucket)).inverse() * p_W;
  }
};

SimWorld::SimWorld(const Backhoe& robot, const Scene& scene, const SimSettings& settings,
                   const Eigen::Vector4d& q0, uint64_t seed)
    : impl_(std::make_unique<Impl>(robot, scene, settings)) {
  impl_->soil_run = settings.soil.start == SoilStart::kSoil;
  impl_->jitter_seed = seed;
  if (!(settings.time_step_s > 0.0) || settings.time_step_s > 0.05) {
    throw std::invalid_argument("time step " + std::to_string(settings.time_step_s) +
                                " s: expected (0, 0.05]");
  }
  if (settings.solver_iterations < 1) {
    throw std::invalid_argument("solver iterations " + std::to_string(settings.solver_iterations) +
                                ": expected >= 1");
  }
  Impl& w = *impl_;
  w.world.setGravity(btVector3(0, 0, -9.81f));
  w.world.getSolverInfo().m_numIterations = settings.solver_iterations;
  w.world.getDispatchInfo().m_deterministicOverlappingPairs = true;
  w.read_dynamics();
  w.build_terrain();
  if (w.soil_run) {
    const double r = settings.soil.particle_radius_m;
    if (!(r > 0.0) || !(settings.soil.packing_fraction > 0.0) ||
        settings.soil.packing_fraction > 0.74 || !(settings.soil.bulk_density_kg_m3 > 0.0)) {
      throw std::invalid_argument(
          "soil settings: radius " + std::to_string(r) + " m, packing " +
          std::to_string(settings.soil.packing_fraction) + ", bulk density " +
          std::to_string(settings.soil.bulk_density_kg_m3) +
          " kg/m^3: expected radius > 0, packing in (0, 0.74], density > 0");
    }
    w.build_soil_zones();
    w.build_spawn_sites();
  }
  w.build_static_meshes();
  w.build_moving_obstacles();
  w.build_arm(q0);
}

SimWorld::~SimWorld() = default;

Eigen::Vector4d SimWorld::q() const {
  Eigen::Vector4d q;
  for (int j = 0; j < kNumJoints; ++j) q(j) = impl_->arm->getJointPos(j);
  return q;
}

Eigen::Vector4d SimWorld::qd() const {
  Eigen::Vector4d qd;
  for (int j = 0; j < kNumJoints; ++j) qd(j) = impl_->arm->getJointVel(j);
  return qd;
}

LinkPoses SimWorld::link_poses_W() const {
  LinkPoses X;
  for (int k = 0; k <= static_cast<int>(LinkId::kBucket); ++k) X[k] = impl_->X_WL(k);
  X[static_cast<int>(LinkId::kBucketTip)] =
      X[static_cast<int>(LinkId::kBucket)] * impl_->X_BucketTip;
  return X;
}

void SimWorld::fill_bucket(uint64_t seed, int count) {
  Impl& w = *impl_;
  const SoilSettings& soil = w.settings.soil;
  const double r = soil.particle_radius_m;
  if (!(r > 0.0) || !(soil.fill_level > 0.0) || soil.fill_level > 1.2 ||
      !(soil.packing_fraction > 0.0) || soil.packing_fraction > 0.74) {
    throw std::invalid_argument("soil settings: radius " + std::to_string(r) + " m, fill level " +
                                std::to_string(soil.fill_level) + ", packing " +
                                std::to_string(soil.packing_fraction) +
                                ": expected radius > 0, fill in (0, 1.2], packing in (0, 0.74]");
  }
  const double soil_volume = soil.fill_level * w.bucket.struck_volume_m3;
  const double sphere_volume = 4.0 / 3.0 * M_PI * r * r * r;
  if (count <= 0) count = soil.particle_count;
  if (count <= 0) {
    count = std::max(
        1, static_cast<int>(std::lround(soil.packing_fraction * soil_volume / sphere_volume)));
  }
  const double mass = soil.bulk_density_kg_m3 * soil_volume / count;
  // Candidate centres on a cubic lattice over the heaped container, clear of the plates by the
  // radius; the lowest in W are used, so the bucket fills from its floor.
  const double d = 2.0 * r + 0.01;
  const double clear = r + 0.5 * w.bucket.plate_thickness_m + 0.005;
  std::vector<Eigen::Vector2d> region = w.bucket.hull;
  {
    // The lattice reaches 1.5 m out of the mouth so large fills are dropped in from above.
    std::vector<Eigen::Vector2d> pts = region;
    for (const auto& p : w.bucket.hull) pts.push_back(p + 1.5 * w.bucket.heap_direction_2d);
    region = sim_internal::convex_hull(pts);
  }
  double x0 = 1e9, x1 = -1e9, z0 = 1e9, z1 = -1e9;
  for (const auto& p : region) {
    x0 = std::min(x0, p.x());
    x1 = std::max(x1, p.x());
    z0 = std::min(z0, p.y());
    z1 = std::max(z1, p.y());
  }
  const Eigen::Isometry3d X_WL = w.X_WL(static_cast<int>(LinkId::kBucket));
  std::vector<std::pair<double, Eigen::Vector3d>> candidates;
  const double half_y = w.bucket.half_width_inner_m - r - 0.005;
  for (double x = x0 + clear; x <= x1 - clear; x += d) {
    for (double z = z0 + clear; z <= z1 - clear; z += d) {
      // The region's boundary is the floor, back and lip plates' mid-surfaces (and the open
      // side above the mouth), so this keeps every sphere clear of the plates.
      if (sim_internal::inside_distance(region, {x, z}) < clear) continue;
      for (double y = -half_y; y <= half_y + 1e-9; y += d) {
        const Eigen::Vector3d p_W = X_WL * w.bucket.point_L(x, z, y);
        candidates.emplace_back(p_W.z(), p_W);
      }
    }
  }
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  if (static_cast<int>(candidates.size()) < count) {
    throw std::invalid_argument("soil: " + std::to_string(count) + " particles of radius " +
                                std::to_string(r) + " m do not fit in the bucket (room for " +
                                std::to_string(candidates.size()) + ")");
  }
  Jitter jitter(derive_seed(seed, "sim.soil"));
  for (int i = 0; i < count; ++i) {
    Eigen::Vector3d p = candidates[i].second;
    for (int a = 0; a < 3; ++a) p(a) += 0.004 * jitter.next();
    w.add_particle(p, mass, soil_volume / count);
  }
}

int SimWorld::remove_particles_outside_bucket() {
  Impl& w = *impl_;
  std::vector<std::unique_ptr<btRigidBody>> kept;
  std::vector<double> kept_volume;
  for (size_t i = 0; i < w.particles.size(); ++i) {
    auto& p = w.particles[i];
    if (in_bucket(eig(p->getWorldTransform().getOrigin()))) {
      p->setUserIndex(1000000 + static_cast<int>(kept.size()));
      kept.push_back(std::move(p));
      kept_volume.push_back(w.particle_volume[i]);
    } else {
      w.world.removeRigidBody(p.get());
    }
  }
  w.particles = std::move(kept);
  w.particle_volume = std::move(kept_volume);
  return static_cast<int>(w.particles.size());
}

void SimWorld::set_bucket_terrain_collision(bool enabled) {
  Impl& w = *impl_;
  btCollisionObject* bucket = w.colliders[static_cast<int>(LinkId::kBucket) - 1].get();
  btBroadphaseProxy* proxy = bucket->getBroadphaseHandle();
  const int mask = kGroupStatic | kGroupSoil | (enabled ? kGroupTerrain : 0);
  if (proxy->m_collisionFilterMask == mask) return;
  proxy->m_collisionFilterMask = mask;
  // The pair with the terrain exists from the proxy's creation (the broadphase pairs a new
  // proxy at once) and cleaning it only drops its manifold: the proxy is re-created with the
  // new mask, which removes the pair or pairs it again.
  w.world.refreshBroadphaseProxy(bucket);
}

int SimWorld::particle_count() const { return static_cast<int>(impl_->particles.size()); }
double SimWorld::particle_radius() const { return impl_->particle_radius; }

std::vector<Eigen::Vector3d> SimWorld::particle_positions() const {
  std::vector<Eigen::Vector3d> out;
  out.reserve(impl_->particles.size());
  for (const auto& p : impl_->particles) out.push_back(eig(p->getWorldTransform().getOrigin()));
  return out;
}

bool SimWorld::in_bucket(const Eigen::Vector3d& p_W) const {
  const sim_internal::BucketGeometry& g = impl_->bucket;
  const Eigen::Vector3d p = impl_->to_bucket(p_W);
  if (std::abs(g.lateral(p)) > g.half_width_outer_m) return false;
  return sim_internal::inside_distance(g.heaped_hull, g.profile(p)) >= 0.0;
}

bool SimWorld::in_truck_bed(const Eigen::Vector3d& p_W) const {
  if (!impl_->scene.truck) return false;
  const Truck& t = *impl_->scene.truck;
  const Eigen::Vector3d p = t.X_WK.inverse() * p_W;
  return std::abs(p.x()) <= 0.5 * t.bed_length_m && std::abs(p.y()) <= 0.5 * t.bed_width_m &&
         p.z() >= t.bed_floor_height_m - 0.05 &&
         p.z() <= t.bed_floor_height_m + t.wall_height_m + 0.5;
}

std::string delivery_target(const Scene& scene, const PhaseSpec& phase) {
  if (phase.kind != PhaseKind::kDump) return "";
  const std::string object = phase.goal.anchor.substr(0, phase.goal.anchor.rfind('.'));
  for (const Pile& p : scene.terrain.piles) {
    if (p.name == object) return object;
  }
  return "";
}

void SimWorld::set_delivery_target(const std::string& object) {
  impl_->delivery_pile = nullptr;
  if (object.empty() || (impl_->scene.truck && object == impl_->scene.truck->name)) return;
  for (const Pile& p : impl_->scene.terrain.piles) {
    if (p.name == object) {
      impl_->delivery_pile = &p;
      return;
    }
  }
  throw std::invalid_argument("dump target '" + object + "' of scene '" + impl_->scene.name +
                              "': expected the truck or a pile (the object a dump phase's goal "
                              "is anchored on)");
}

bool SimWorld::in_delivery_zone(const Eigen::Vector3d& p_W) const {
  const Pile* pile = impl_->delivery_pile;
  if (!pile) return in_truck_bed(p_W);
  const double ground = impl_->scene.terrain.base_height_m;
  return (p_W.head<2>() - pile->center_xy).norm() <= pile->radius_m && p_W.z() >= ground - 0.05 &&
         p_W.z() <= ground + pile->height_m + 1.0;
}

void SimWorld::step(const Eigen::Vector4d& tau) {
  Impl& w = *impl_;
  Eigen::Vector4d applied;
  for (int j = 0; j < kNumJoints; ++j) {
    // The actuator's torque within its limit, less the joint's viscous damping (URDF <dynamics>).
    const double t =
        std::clamp(tau(j), -w.effort(j), w.effort(j)) - w.damping(j) * w.arm->getJointVel(j);
    w.arm->addJointTorque(j, static_cast<btScalar>(t));
    applied(j) = t;
  }
  w.cutting_force = 0.0;
  const bool cutting = w.soil_run && w.cutting;
  double t0 = cutting ? thread_cpu_seconds() : 0.0;
  if (cutting) w.apply_cutting_resistance(applied);
  if (cutting) w.soil_cpu_s += thread_cpu_seconds() - t0;
  w.world.stepSimulation(static_cast<btScalar>(w.settings.time_step_s), 0);
  w.time_s += w.settings.time_step_s;
  if (cutting) {
    t0 = thread_cpu_seconds();
    w.cut_terrain();
    w.spawn_cut_particles();
    w.soil_cpu_s += thread_cpu_seconds() - t0;
  }
}

double SimWorld::soil_cpu_s() const { return impl_->soil_cpu_s; }

void SimWorld::set_soil_cutting(bool enabled) { impl_->cutting = enabled; }
double SimWorld::cut_volume_m3() const { return impl_->cut_volume; }
double SimWorld::pending_volume_m3() const { return impl_->pending_volume; }
double SimWorld::particle_bulk_volume_m3(int particle) const {
  return impl_->particle_volume.at(static_cast<size_t>(particle));
}
int SimWorld::cut_particle_count() const { return impl_->cut_particles; }
const std::string& SimWorld::first_cut_site() const { return impl_->first_cut_site; }
double SimWorld::cutting_force_n() const { return impl_->cutting_force; }
double SimWorld::peak_cutting_force_n() const { return impl_->peak_cutting_force; }
const Heightfield& SimWorld::terrain() const { return impl_->terrain_hf; }
const BucketCavity& SimWorld::cavity() const { return impl_->cavity; }

double SimWorld::time() const { return impl_->time_s; }

std::vector<SimWorld::LinkContact> SimWorld::arm_contacts() const {
  std::vector<LinkContact> out;
  btCollisionDispatcher& d = impl_->dispatcher;
  for (int m = 0; m < d.getNumManifolds(); ++m) {
    const btPersistentManifold* manifold = d.getManifoldByIndexInternal(m);
    const btCollisionObject* a = manifold->getBody0();
    const btCollisionObject* b = manifold->getBody1();
    const bool a_arm = a->getUserIndex() < 0, b_arm = b->getUserIndex() < 0;
    if (a_arm == b_arm) continue;
    const btCollisionObject* other = a_arm ? b : a;
    const int other_index = other->getUserIndex();
    if (other_index >= static_cast<int>(impl_->static_names.size())) continue;  // soil
    const int link = -1 - (a_arm ? a : b)->getUserIndex();
    for (int i = 0; i < manifold->getNumContacts(); ++i) {
      const btManifoldPoint& pt = manifold->getContactPoint(i);
      if (pt.getDistance() >= 0) continue;
      LinkContact c;
      c.link = link;
      c.other = impl_->static_names[other_index];
      c.p_W = eig(a_arm ? pt.getPositionWorldOnA() : pt.getPositionWorldOnB());
      c.depth_m = -pt.getDistance();
      out.push_back(c);
    }
  }
  return out;
}

void SimWorld::set_task_time(double t_s) {
  for (const Impl::MovingBody& m : impl_->moving) {
    m.body->setWorldTransform(bt(obstacle_pose_at(*m.obstacle, t_s)));
  }
}

double SimWorld::arm_distance_to(const std::string& name) const {
  const Impl& w = *impl_;
  const auto it = std::find_if(w.moving.begin(), w.moving.end(),
                               [&](const Impl::MovingBody& m) { return m.obstacle->name == name; });
  if (it == w.moving.end()) {
    throw std::invalid_argument("scene '" + w.scene.name + "' has no moving obstacle '" + name +
                                "'");
  }
  double best = std::numeric_limits<double>::infinity();
  for (const auto& collider : w.colliders) {
    const auto* compound = static_cast<const btCompoundShape*>(collider->getCollisionShape());
    for (int i = 0; i < compound->getNumChildShapes(); ++i) {
      btVoronoiSimplexSolver simplex;
      btGjkEpaPenetrationDepthSolver epa;
      btGjkPairDetector gjk(static_cast<const btConvexShape*>(compound->getChildShape(i)),
                            it->shape, &simplex, &epa);
      btGjkPairDetector::ClosestPointInput input;
      input.m_transformA = collider->getWorldTransform() * compound->getChildTransform(i);
      input.m_transformB = it->body->getWorldTransform();
      btPointCollector result;
      gjk.getClosestPoints(input, result, nullptr);
      if (result.m_hasResult) best = std::min(best, std::max(0.0, double(result.m_distance)));
    }
  }
  return best;
}

const Eigen::Vector4d& SimWorld::effort_limits() const { return impl_->effort; }
const Eigen::Vector4d& SimWorld::joint_damping() const { return impl_->damping; }

}  // namespace backhoe
