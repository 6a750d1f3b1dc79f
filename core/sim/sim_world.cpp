// The Bullet world of the execution harness. This file and execution.cpp are the only places in
// the project that include Bullet.
#include <BulletCollision/CollisionShapes/btHeightfieldTerrainShape.h>
#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointLimitConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>
#include <btBulletDynamicsCommon.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cmath>
#include <optional>

#include "core/scene/scene_mesh.h"
#include "core/scene/seed.h"
#include "core/sim/bucket_geometry.h"
#include "core/sim/execution.h"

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
  std::optional<DigBed> bed;
  Heightfield terrain_hf;  // as built (the bed's pit cut in)
  std::unique_ptr<btSphereShape> particle_shape;
  std::vector<std::unique_ptr<btRigidBody>> particles;
  double particle_radius = 0.0;

  void add_particle(const Eigen::Vector3d& p_W, double mass) {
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
    body->setUserIndex(1000000 + static_cast<int>(particles.size()));
    world.addRigidBody(body.get(), kGroupSoil,
                       kGroupArm | kGroupTerrain | kGroupStatic | kGroupSoil);
    particles.push_back(std::move(body));
  }

  Impl(const Backhoe& r, const Scene& s, const SimSettings& st)
      : robot(r), scene(s), settings(st), bucket(sim_internal::bucket_geometry(r)) {}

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

  void add_static(btCollisionShape* shape, const btTransform& X_W, const std::string& name,
                  int group) {
    btRigidBody::btRigidBodyConstructionInfo info(0.0, nullptr, shape);
    info.m_startWorldTransform = X_W;
    info.m_friction = static_cast<btScalar>(settings.soil.friction);
    info.m_restitution = static_cast<btScalar>(settings.soil.restitution);
    info.m_rollingFriction = static_cast<btScalar>(settings.soil.rolling_friction);
    info.m_spinningFriction = static_cast<btScalar>(settings.soil.spinning_friction);
    auto body = std::make_unique<btRigidBody>(info);
    body->setUserIndex(static_cast<int>(static_names.size()));
    static_names.push_back(name);
    world.addRigidBody(body.get(), group, kGroupArm | kGroupSoil);
    statics.push_back(std::move(body));
  }

  void build_terrain() {
    Heightfield hf = scene.terrain.sample();
    if (bed) {
      // The pit of the dig bed: grid nodes inside its rectangle lowered by its depth (the walls
      // slope over one grid cell).
      for (int iy = 0; iy < hf.ny; ++iy) {
        for (int ix = 0; ix < hf.nx; ++ix) {
          const Eigen::Vector2d p = hf.origin_xy + hf.resolution_m * Eigen::Vector2d(ix, iy);
          if (bed->contains(p)) hf.heights[static_cast<size_t>(iy) * hf.nx + ix] -= bed->depth_m;
        }
      }
    }
    terrain_hf = hf;
    heights.assign(hf.heights.begin(), hf.heights.end());
    const auto [lo, hi] = std::minmax_element(heights.begin(), heights.end());
    // Bullet centres the heightfield's bounds on its origin; a flat field still needs a height.
    const double min_h = *lo - 0.5, max_h = *hi + 0.5;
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

  void build_static_meshes() {
    for (const TriangleMesh& mesh : scene_meshes(scene)) {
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
                   const Eigen::Vector4d& q0, const DigBed* bed)
    : impl_(std::make_unique<Impl>(robot, scene, settings)) {
  if (bed) impl_->bed = *bed;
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
  w.build_static_meshes();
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
  std::vector<Eigen::Vector2d> region = w.bucket.hull_xz;
  {
    // The lattice reaches 1.5 m above the mouth so large fills are dropped in from above.
    std::vector<Eigen::Vector2d> pts = region;
    for (const auto& p : w.bucket.hull_xz) pts.emplace_back(p.x(), p.y() - 1.5);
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
        const Eigen::Vector3d p_W = X_WL * Eigen::Vector3d(x, y, z);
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
    w.add_particle(p, mass);
  }
}

int SimWorld::spawn_dig_bed(uint64_t seed) {
  Impl& w = *impl_;
  if (!w.bed) throw std::logic_error("SimWorld::spawn_dig_bed: the world was built without a bed");
  const DigBed& bed = *w.bed;
  const SoilSettings& soil = w.settings.soil;
  const double r = soil.particle_radius_m;
  const double sphere_volume = 4.0 / 3.0 * M_PI * r * r * r;
  const double mass = soil.bulk_density_kg_m3 * sphere_volume / soil.packing_fraction;
  // Candidate centres on a cubic lattice over the pit, clear of its walls, in columns from the
  // pit floor up; ranked by height above the floor so the pit fills evenly along its slope.
  const double d = 2.0 * r + 0.01;
  const Eigen::Vector2d u = bed.axis_xy, v(-bed.axis_xy.y(), bed.axis_xy.x());
  // The walls slope over one grid cell: the lattice keeps a cell and a radius away from them.
  const double wall = w.terrain_hf.resolution_m + r;
  std::vector<std::pair<double, Eigen::Vector3d>> candidates;
  const int layers = static_cast<int>(std::ceil(2.5 * bed.depth_m / d)) + 2;
  for (double a = -0.5 * bed.length_m + wall; a <= 0.5 * bed.length_m - wall + 1e-9; a += d) {
    for (double b = -0.5 * bed.width_m + wall; b <= 0.5 * bed.width_m - wall + 1e-9; b += d) {
      const Eigen::Vector2d p = bed.center_xy + a * u + b * v;
      const double floor = w.terrain_hf.height_at(p.x(), p.y());
      for (int k = 0; k < layers; ++k) {
        const double above = r + 0.01 + k * d;
        candidates.emplace_back(above, Eigen::Vector3d(p.x(), p.y(), floor + above));
      }
    }
  }
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const auto& x, const auto& y) { return x.first < y.first; });
  const int count = std::min<int>(bed.particle_count, static_cast<int>(candidates.size()));
  Jitter jitter(derive_seed(seed, "sim.dig_bed"));
  for (int i = 0; i < count; ++i) {
    Eigen::Vector3d p = candidates[i].second;
    for (int a = 0; a < 3; ++a) p(a) += 0.004 * jitter.next();
    w.add_particle(p, mass);
  }
  return count;
}

int SimWorld::remove_particles_outside_bucket() {
  Impl& w = *impl_;
  std::vector<std::unique_ptr<btRigidBody>> kept;
  for (auto& p : w.particles) {
    if (in_bucket(eig(p->getWorldTransform().getOrigin()))) {
      p->setUserIndex(1000000 + static_cast<int>(kept.size()));
      kept.push_back(std::move(p));
    } else {
      w.world.removeRigidBody(p.get());
    }
  }
  w.particles = std::move(kept);
  return static_cast<int>(w.particles.size());
}

void SimWorld::set_bucket_terrain_collision(bool enabled) {
  Impl& w = *impl_;
  btCollisionObject* bucket = w.colliders[static_cast<int>(LinkId::kBucket) - 1].get();
  btBroadphaseProxy* proxy = bucket->getBroadphaseHandle();
  const int mask = kGroupStatic | kGroupSoil | (enabled ? kGroupTerrain : 0);
  if (proxy->m_collisionFilterMask == mask) return;
  proxy->m_collisionFilterMask = mask;
  w.broadphase.getOverlappingPairCache()->cleanProxyFromPairs(proxy, &w.dispatcher);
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
  const Eigen::Vector3d p = impl_->to_bucket(p_W);
  if (std::abs(p.y()) > impl_->bucket.half_width_outer_m) return false;
  return sim_internal::inside_distance(impl_->bucket.heaped_hull_xz, {p.x(), p.z()}) >= 0.0;
}

bool SimWorld::in_truck_bed(const Eigen::Vector3d& p_W) const {
  if (!impl_->scene.truck) return false;
  const Truck& t = *impl_->scene.truck;
  const Eigen::Vector3d p = t.X_WK.inverse() * p_W;
  return std::abs(p.x()) <= 0.5 * t.bed_length_m && std::abs(p.y()) <= 0.5 * t.bed_width_m &&
         p.z() >= t.bed_floor_height_m - 0.05 &&
         p.z() <= t.bed_floor_height_m + t.wall_height_m + 0.5;
}

void SimWorld::step(const Eigen::Vector4d& tau) {
  Impl& w = *impl_;
  for (int j = 0; j < kNumJoints; ++j) {
    // The actuator's torque within its limit, less the joint's viscous damping (URDF <dynamics>).
    const double t =
        std::clamp(tau(j), -w.effort(j), w.effort(j)) - w.damping(j) * w.arm->getJointVel(j);
    w.arm->addJointTorque(j, static_cast<btScalar>(t));
  }
  w.world.stepSimulation(static_cast<btScalar>(w.settings.time_step_s), 0);
  w.time_s += w.settings.time_step_s;
}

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

const Eigen::Vector4d& SimWorld::effort_limits() const { return impl_->effort; }
const Eigen::Vector4d& SimWorld::joint_damping() const { return impl_->damping; }

}  // namespace backhoe
