#include "core/collision/fast_world.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "core/collision/link_shapes_fcl.h"

namespace backhoe {
namespace {

// A rigid transform in float, rotation row-major: the fused FK's output.
struct Pose3f {
  float r[9];
  float t[3];
  void apply(const Eigen::Vector3f& p, float* out) const {
    out[0] = r[0] * p.x() + r[1] * p.y() + r[2] * p.z() + t[0];
    out[1] = r[3] * p.x() + r[4] * p.y() + r[5] * p.z() + t[1];
    out[2] = r[6] * p.x() + r[7] * p.y() + r[8] * p.z() + t[2];
  }
  // Structure-of-arrays transform of n points (a loop the compiler vectorises).
  void apply(const float* x, const float* y, const float* z, int n, float* ox, float* oy,
             float* oz) const {
    for (int i = 0; i < n; ++i) {
      ox[i] = r[0] * x[i] + r[1] * y[i] + r[2] * z[i] + t[0];
      oy[i] = r[3] * x[i] + r[4] * y[i] + r[5] * z[i] + t[1];
      oz[i] = r[6] * x[i] + r[7] * y[i] + r[8] * z[i] + t[2];
    }
  }
};

Pose3f to_pose3f(const Eigen::Isometry3d& X) {
  Pose3f p;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) p.r[3 * i + j] = static_cast<float>(X.linear()(i, j));
    p.t[i] = static_cast<float>(X.translation()(i));
  }
  return p;
}

using LinkPoses3f = std::array<Pose3f, kNumLinks>;

using collision_internal::adjacent;

float dist2(const float* a, const float* b) {
  const float dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
  return dx * dx + dy * dy + dz * dz;
}

constexpr int kChunk = 64;

// Oriented box in W: centre, axes (columns of a row-major rotation), half extents.
struct Obb {
  float c[3];
  float r[9];
  float e[3];
};

// Separating-axis test of two oriented boxes (Gottschalk, Lin, Manocha, "OBBTree", SIGGRAPH
// 1996): true unless one of the 15 axes separates them by more than `slack_m`.
bool obb_overlap(const Obb& a, const Obb& b, float slack_m) {
  float R[3][3], AR[3][3], t[3];
  const float d[3] = {b.c[0] - a.c[0], b.c[1] - a.c[1], b.c[2] - a.c[2]};
  for (int i = 0; i < 3; ++i) {
    // a's axis i is column i of a.r.
    t[i] = a.r[i] * d[0] + a.r[3 + i] * d[1] + a.r[6 + i] * d[2];
    for (int j = 0; j < 3; ++j) {
      R[i][j] = a.r[i] * b.r[j] + a.r[3 + i] * b.r[3 + j] + a.r[6 + i] * b.r[6 + j];
      AR[i][j] = std::abs(R[i][j]) + 1e-6f;
    }
  }
  for (int i = 0; i < 3; ++i) {
    const float rb = b.e[0] * AR[i][0] + b.e[1] * AR[i][1] + b.e[2] * AR[i][2];
    if (std::abs(t[i]) > a.e[i] + rb + slack_m) return false;
  }
  for (int j = 0; j < 3; ++j) {
    const float ra = a.e[0] * AR[0][j] + a.e[1] * AR[1][j] + a.e[2] * AR[2][j];
    const float tj = t[0] * R[0][j] + t[1] * R[1][j] + t[2] * R[2][j];
    if (std::abs(tj) > ra + b.e[j] + slack_m) return false;
  }
  for (int i = 0; i < 3; ++i) {
    const int i1 = (i + 1) % 3, i2 = (i + 2) % 3;
    for (int j = 0; j < 3; ++j) {
      const int j1 = (j + 1) % 3, j2 = (j + 2) % 3;
      const float ra = a.e[i1] * AR[i2][j] + a.e[i2] * AR[i1][j];
      const float rb = b.e[j1] * AR[i][j2] + b.e[j2] * AR[i][j1];
      const float tl = t[i2] * R[i1][j] - t[i1] * R[i2][j];
      if (std::abs(tl) > ra + rb + slack_m) return false;
    }
  }
  return true;
}

// Leaves of one block in W, structure of arrays.
struct LeafBuffer {
  std::vector<float> x, y, z;
  void fill(const SphereModel& m, const Pose3f& X, const SphereModel::Node& block) {
    x.resize(block.count);
    y.resize(block.count);
    z.resize(block.count);
    X.apply(&m.x[block.first], &m.y[block.first], &m.z[block.first], block.count, x.data(),
            y.data(), z.data());
  }
};

}  // namespace

struct FastWorld::Impl {
  const Backhoe* robot = nullptr;
  SphereModel model;
  std::unique_ptr<DistanceField> all;
  std::unique_ptr<DistanceField> obstacles;  // without the terrain labels; null when unlabelled
  std::vector<VoxelKey> terrain;
  Eigen::Isometry3d X_WL0 = Eigen::Isometry3d::Identity();  // base link in W
  std::array<Eigen::Isometry3d, kNumLinks> X_PJ;            // joint frame of link i in its parent
  std::array<Eigen::Vector3d, kNumLinks> axis_J;
  Pose3f X_WL0_f;
  float joint_r[kNumLinks][9], joint_t[kNumLinks][3], axis_f[kNumLinks][3];
  std::vector<int> env_shapes;  // shapes tested against the map (not the undercarriage)
  std::vector<std::pair<int, int>> self_pairs;
  std::vector<char> bucket;
  // Box shapes in their link frame (self collision of two boxes is an exact OBB test).
  std::vector<char> is_box;
  std::vector<Pose3f> X_LS;
  std::vector<std::array<float, 3>> half;

  Obb world_box(const LinkPoses3f& X, int s) const {
    const Pose3f& P = X[static_cast<int>(model.shapes[s].link)];
    const Pose3f& S = X_LS[s];
    Obb o;
    for (int r = 0; r < 3; ++r) {
      for (int k = 0; k < 3; ++k) {
        o.r[3 * r + k] =
            P.r[3 * r] * S.r[k] + P.r[3 * r + 1] * S.r[3 + k] + P.r[3 * r + 2] * S.r[6 + k];
      }
      o.c[r] = P.r[3 * r] * S.t[0] + P.r[3 * r + 1] * S.t[1] + P.r[3 * r + 2] * S.t[2] + P.t[r];
      o.e[r] = half[s][r];
    }
    return o;
  }

  // Fused FK in float: X_WL(i) = X_WL(i - 1) X_PJ(i) Rot(axis_J(i), q(i - 1)), Rodrigues.
  void fk(const Eigen::Vector4d& q, LinkPoses3f* X) const {
    (*X)[0] = X_WL0_f;
    for (int i = 1; i < kNumLinks; ++i) {
      float m[9];  // R_PJ * Rot(axis, q)
      const float* a = joint_r[i];
      if (i <= kNumJoints) {
        const float qi = static_cast<float>(q(i - 1));
        const float s = std::sin(qi), c = std::cos(qi), t = 1.0f - c;
        const float x = axis_f[i][0], y = axis_f[i][1], z = axis_f[i][2];
        const float rot[9] = {t * x * x + c,     t * x * y - s * z, t * x * z + s * y,
                              t * x * y + s * z, t * y * y + c,     t * y * z - s * x,
                              t * x * z - s * y, t * y * z + s * x, t * z * z + c};
        for (int r = 0; r < 3; ++r) {
          for (int k = 0; k < 3; ++k) {
            m[3 * r + k] =
                a[3 * r] * rot[k] + a[3 * r + 1] * rot[3 + k] + a[3 * r + 2] * rot[6 + k];
          }
        }
      } else {
        std::copy(a, a + 9, m);
      }
      const Pose3f& P = (*X)[i - 1];
      Pose3f& O = (*X)[i];
      for (int r = 0; r < 3; ++r) {
        for (int k = 0; k < 3; ++k) {
          O.r[3 * r + k] =
              P.r[3 * r] * m[k] + P.r[3 * r + 1] * m[3 + k] + P.r[3 * r + 2] * m[6 + k];
        }
        O.t[r] = P.r[3 * r] * joint_t[i][0] + P.r[3 * r + 1] * joint_t[i][1] +
                 P.r[3 * r + 2] * joint_t[i][2] + P.t[r];
      }
    }
  }

  const DistanceField& field_for(int s, const ContactAllowance& allow) const {
    return (allow.bucket_terrain && bucket[s] && obstacles) ? *obstacles : *all;
  }

  // First leaf of shape s not certainly free in f, or -1.
  int shape_hit(const Pose3f& X, int s, const DistanceField& f) const {
    const SphereModel::Node& shape = model.shapes[s];
    float c[3];
    X.apply(shape.c_L, c);
    if (f.sphere_free(c[0], c[1], c[2], shape.radius)) return -1;
    float wx[kChunk], wy[kChunk], wz[kChunk];
    for (int b = shape.first; b < shape.first + shape.count; ++b) {
      const SphereModel::Node& block = model.blocks[b];
      X.apply(block.c_L, c);
      if (f.sphere_free(c[0], c[1], c[2], block.radius)) continue;
      const int end = block.first + block.count;
      for (int start = block.first; start < end; start += kChunk) {
        const int n = std::min(kChunk, end - start);
        X.apply(&model.x[start], &model.y[start], &model.z[start], n, wx, wy, wz);
        for (int i = 0; i < n; ++i) {
          if (!f.sphere_free(wx[i], wy[i], wz[i], model.r[start + i])) return start + i;
        }
      }
    }
    return -1;
  }

  // Lower bound of the distance between shape s and f's content, or `best` if that is lower.
  float shape_clearance(const Pose3f& X, int s, const DistanceField& f, float best) const {
    const SphereModel::Node& shape = model.shapes[s];
    float c[3];
    X.apply(shape.c_L, c);
    if (f.lower_bound(c[0], c[1], c[2]) - shape.radius >= best) return best;
    float wx[kChunk], wy[kChunk], wz[kChunk];
    for (int b = shape.first; b < shape.first + shape.count; ++b) {
      const SphereModel::Node& block = model.blocks[b];
      X.apply(block.c_L, c);
      if (f.lower_bound(c[0], c[1], c[2]) - block.radius >= best) continue;
      const int end = block.first + block.count;
      for (int start = block.first; start < end; start += kChunk) {
        const int n = std::min(kChunk, end - start);
        X.apply(&model.x[start], &model.y[start], &model.z[start], n, wx, wy, wz);
        for (int i = 0; i < n; ++i) {
          best = std::min(best, f.lower_bound(wx[i], wy[i], wz[i]) - model.r[start + i]);
        }
      }
    }
    return best;
  }

  // Self distance lower bound between shapes a and b (leaf spheres), or `best` if lower; with
  // stop_at_contact it returns as soon as two leaves overlap (value <= 0).
  float pair_clearance(const LinkPoses3f& X, int a, int b, float best, bool stop_at_contact) const {
    const SphereModel::Node& sa = model.shapes[a];
    const SphereModel::Node& sb = model.shapes[b];
    const Pose3f& Xa = X[static_cast<int>(sa.link)];
    const Pose3f& Xb = X[static_cast<int>(sb.link)];
    float ca[3], cb[3];
    Xa.apply(sa.c_L, ca);
    Xb.apply(sb.c_L, cb);
    if (std::sqrt(dist2(ca, cb)) - sa.radius - sb.radius >= best) return best;
    thread_local LeafBuffer la, lb;
    for (int i = sa.first; i < sa.first + sa.count; ++i) {
      const SphereModel::Node& ba = model.blocks[i];
      Xa.apply(ba.c_L, ca);
      bool filled = false;
      for (int j = sb.first; j < sb.first + sb.count; ++j) {
        const SphereModel::Node& bb = model.blocks[j];
        Xb.apply(bb.c_L, cb);
        if (std::sqrt(dist2(ca, cb)) - ba.radius - bb.radius >= best) continue;
        if (!filled) {
          la.fill(model, Xa, ba);
          filled = true;
        }
        lb.fill(model, Xb, bb);
        for (int u = 0; u < ba.count; ++u) {
          const float pu[3] = {la.x[u], la.y[u], la.z[u]};
          const float ru = model.r[ba.first + u];
          // A leaf of a farther than `best` from b's block sphere cannot lower it.
          const float reach = best + ru + bb.radius;
          if (reach > 0.0f && dist2(pu, cb) >= reach * reach) continue;
          for (int v = 0; v < bb.count; ++v) {
            const float lim = best + ru + model.r[bb.first + v];
            const float dx = pu[0] - lb.x[v], dy = pu[1] - lb.y[v], dz = pu[2] - lb.z[v];
            const float d2 = dx * dx + dy * dy + dz * dz;
            if (lim > 0.0f && d2 >= lim * lim) continue;
            best = std::min(best, std::sqrt(d2) - ru - model.r[bb.first + v]);
            if (stop_at_contact && best <= 0.0f) return best;
          }
        }
      }
    }
    return best;
  }

  // Shapes a and b may touch: two boxes by the exact separating-axis test (with 10 um of
  // slack, so rounding never hides a contact FCL reports), anything else by their leaves.
  bool pair_touches(const LinkPoses3f& X, int a, int b) const {
    constexpr float kTouch_m = 1e-5f;
    const SphereModel::Node& sa = model.shapes[a];
    const SphereModel::Node& sb = model.shapes[b];
    float ca[3], cb[3];
    X[static_cast<int>(sa.link)].apply(sa.c_L, ca);
    X[static_cast<int>(sb.link)].apply(sb.c_L, cb);
    const float reach = sa.radius + sb.radius + kTouch_m;
    if (dist2(ca, cb) >= reach * reach) return false;
    if (is_box[a] && is_box[b]) return obb_overlap(world_box(X, a), world_box(X, b), 1e-5f);
    return pair_clearance(X, a, b, kTouch_m, true) < kTouch_m;
  }

  bool valid(const Eigen::Vector4d& q, const ContactAllowance& allow) const {
    LinkPoses3f X;
    fk(q, &X);
    for (int s : env_shapes) {
      if (shape_hit(X[static_cast<int>(model.shapes[s].link)], s, field_for(s, allow)) >= 0) {
        return false;
      }
    }
    for (const auto& [a, b] : self_pairs) {
      if (pair_touches(X, a, b)) return false;
    }
    return true;
  }
};

FastWorld::FastWorld(const Backhoe& robot, const Eigen::Isometry3d& X_WB, const VoxelMap& map,
                     const FastWorldOptions& options)
    : CollisionWorld(robot, X_WB), impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.robot = &robot;
  m.model = make_sphere_model(robot.collision_shapes(), options.spheres);
  m.all = std::make_unique<DistanceField>(map.occupied, map.resolution_m, options.field);
  m.terrain = map.terrain;
  sort_unique(&m.terrain);
  if (!m.terrain.empty()) {
    std::vector<VoxelKey> rest;
    std::vector<VoxelKey> occupied = map.occupied;
    sort_unique(&occupied);
    std::set_difference(occupied.begin(), occupied.end(), m.terrain.begin(), m.terrain.end(),
                        std::back_inserter(rest), [](const VoxelKey& a, const VoxelKey& b) {
                          return std::lexicographical_compare(a.data(), a.data() + 3, b.data(),
                                                              b.data() + 3);
                        });
    DistanceFieldOptions field = options.field;
    field.store_nearest = false;
    m.obstacles = std::make_unique<DistanceField>(rest, map.resolution_m, field);
  }
  // The fused FK's joint frames and axes, recovered from the model at q = 0 (URDF: a child
  // link's frame is its joint's frame, rotated about the joint axis by q).
  const LinkPoses X_BL0 = robot.forward_kinematics(Eigen::Vector4d::Zero());
  m.X_WL0 = X_WB * X_BL0[0];
  for (int i = 1; i < kNumLinks; ++i) {
    m.X_PJ[i] = X_BL0[i - 1].inverse() * X_BL0[i];
    m.axis_J[i] = Eigen::Vector3d::UnitZ();
    if (i <= kNumJoints) {
      const Eigen::Vector3d w_B =
          robot.geometric_jacobian(Eigen::Vector4d::Zero(), static_cast<LinkId>(i))
              .block<3, 1>(3, i - 1);
      m.axis_J[i] = X_BL0[i].linear().transpose() * w_B.normalized();
    }
  }
  m.X_WL0_f = to_pose3f(m.X_WL0);
  for (int i = 1; i < kNumLinks; ++i) {
    const Pose3f p = to_pose3f(m.X_PJ[i]);
    std::copy(p.r, p.r + 9, m.joint_r[i]);
    std::copy(p.t, p.t + 3, m.joint_t[i]);
    for (int k = 0; k < 3; ++k) m.axis_f[i][k] = static_cast<float>(m.axis_J[i](k));
  }
  // A broken FK here would make every answer wrong: check it against the model and stop.
  for (const Eigen::Vector4d& q :
       {Eigen::Vector4d(0.3, 0.2, 1.1, 0.7), Eigen::Vector4d(-2.0, -0.4, 2.0, -0.5)}) {
    LinkPoses3f X;
    m.fk(q, &X);
    const LinkPoses ref = robot.forward_kinematics(q);
    for (int i = 0; i < kNumLinks; ++i) {
      const Eigen::Isometry3d X_WL = X_WB * ref[i];
      for (int k = 0; k < 3; ++k) {
        if (std::abs(X[i].t[k] - X_WL.translation()(k)) > 1e-3) {
          throw std::logic_error(
              "FastWorld: fused forward kinematics disagrees with the model of " + robot.source() +
              " at link " + robot.link_names()[i]);
        }
      }
    }
  }
  m.bucket.resize(m.model.shapes.size());
  for (const LinkShape& shape : robot.collision_shapes()) {
    m.is_box.push_back(shape.type == LinkShape::Type::kBox);
    m.X_LS.push_back(to_pose3f(shape.X_LS));
    m.half.push_back({static_cast<float>(0.5 * shape.size.x()),
                      static_cast<float>(0.5 * shape.size.y()),
                      static_cast<float>(0.5 * shape.size.z())});
  }
  for (size_t s = 0; s < m.model.shapes.size(); ++s) {
    const LinkId link = m.model.shapes[s].link;
    m.bucket[s] = link == LinkId::kBucket;
    if (link != LinkId::kBase) m.env_shapes.push_back(static_cast<int>(s));
    for (size_t t = s + 1; t < m.model.shapes.size(); ++t) {
      if (!adjacent(link, m.model.shapes[t].link)) {
        m.self_pairs.emplace_back(static_cast<int>(s), static_cast<int>(t));
      }
    }
  }
  // Env shapes from the bucket back to the house: the bucket meets obstacles most often, so
  // configurations in collision exit early.
  std::stable_sort(m.env_shapes.begin(), m.env_shapes.end(),
                   [&](int a, int b) { return m.model.shapes[a].link > m.model.shapes[b].link; });
}

FastWorld::~FastWorld() = default;

const SphereModel& FastWorld::spheres() const { return impl_->model; }
const DistanceField& FastWorld::field() const { return *impl_->all; }

bool FastWorld::do_is_valid(const Eigen::Vector4d& q, const ContactAllowance& allow) const {
  return impl_->valid(q, allow);
}

void FastWorld::do_check(const Eigen::Vector4d& q, const ContactAllowance& allow,
                         CollisionResult* out) const {
  const Impl& m = *impl_;
  LinkPoses3f X;
  m.fk(q, &X);
  const auto& shapes = robot().collision_shapes();
  for (int s : m.env_shapes) {
    const Pose3f& Xs = X[static_cast<int>(m.model.shapes[s].link)];
    const int leaf = m.shape_hit(Xs, s, m.field_for(s, allow));
    if (leaf < 0) continue;
    Contact contact;
    contact.robot_part = shapes[s].name;
    float c[3];
    Xs.apply(Eigen::Vector3f(m.model.x[leaf], m.model.y[leaf], m.model.z[leaf]), c);
    contact.p_W = Eigen::Vector3d(c[0], c[1], c[2]);
    const bool terrain_only =
        m.obstacles && m.obstacles->sphere_free(c[0], c[1], c[2], m.model.r[leaf]);
    contact.other = terrain_only ? "terrain" : "map";
    out->contacts.push_back(std::move(contact));
  }
  for (const auto& [a, b] : m.self_pairs) {
    if (!m.pair_touches(X, a, b)) continue;
    Contact contact;
    contact.robot_part = shapes[a].name;
    contact.other = shapes[b].name;
    contact.self = true;
    float c[3];
    X[static_cast<int>(m.model.shapes[a].link)].apply(m.model.shapes[a].c_L, c);
    contact.p_W = Eigen::Vector3d(c[0], c[1], c[2]);
    out->contacts.push_back(std::move(contact));
  }
  out->valid = out->contacts.empty();
  if (!out->valid) {
    std::ostringstream os;
    for (size_t c = 0; c < out->contacts.size(); ++c) {
      os << (c ? ", " : "") << out->contacts[c].robot_part << " touches " << out->contacts[c].other;
    }
    out->reason = os.str();
  }
}

double FastWorld::do_clearance(const Eigen::Vector4d& q, const ContactAllowance& allow) const {
  const Impl& m = *impl_;
  LinkPoses3f X;
  m.fk(q, &X);
  float best = std::numeric_limits<float>::infinity();
  for (int s : m.env_shapes) {
    best = m.shape_clearance(X[static_cast<int>(m.model.shapes[s].link)], s, m.field_for(s, allow),
                             best);
    if (best <= 0.0f) return 0.0;
  }
  for (const auto& [a, b] : m.self_pairs) {
    best = m.pair_clearance(X, a, b, best, true);
    if (best <= 0.0f) return 0.0;
  }
  return best;
}

PointProximity FastWorld::do_nearest_obstacle(const Eigen::Vector3d& p_W) const {
  VoxelKey key = VoxelKey::Zero();
  PointProximity out = impl_->all->nearest(p_W, &key);
  if (std::isfinite(out.distance_m)) {
    out.object = std::binary_search(impl_->terrain.begin(), impl_->terrain.end(), key,
                                    [](const VoxelKey& a, const VoxelKey& b) {
                                      return std::lexicographical_compare(a.data(), a.data() + 3,
                                                                          b.data(), b.data() + 3);
                                    })
                     ? "terrain"
                     : "map";
  }
  return out;
}

bool FastWorld::do_is_motion_valid(const Eigen::Vector4d& q0, const Eigen::Vector4d& q1,
                                   int segments, const ContactAllowance& allow) const {
  // q1 first, then midpoints of ever finer halves, in one call and without the per-check
  // overhead of is_valid (limits hold on the whole segment: they are a box).
  uint64_t checks = 1;
  bool ok = impl_->valid(q1, allow);
  if (ok && segments >= 2) {
    const Eigen::Vector4d dq = (q1 - q0) / segments;
    // Bisection order without a queue: at level L the odd multiples of segments / 2^L.
    std::vector<char> done(static_cast<size_t>(segments) + 1, 0);
    done[0] = done[segments] = 1;
    for (int step = segments; step > 1 && ok;) {
      const int half = step / 2;
      for (int lo = 0; lo < segments && ok; lo += step) {
        const int mid = std::min(lo + half, segments);
        if (done[mid]) continue;
        done[mid] = 1;
        ++checks;
        ok = impl_->valid(q0 + mid * dq, allow);
      }
      step = half;
    }
    for (int i = 1; i < segments && ok; ++i) {
      if (done[i]) continue;
      ++checks;
      ok = impl_->valid(q0 + i * dq, allow);
    }
  }
  count_checks(checks);
  return ok;
}

}  // namespace backhoe
