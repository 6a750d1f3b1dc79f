#include "core/collision/fast_world.h"

#include "core/collision/obstacle_field.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "core/collision/fast_math.h"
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

// Link poses of W configurations, structure of arrays (lane-minor), the packet FK's output.
template <int W>
struct PosesW {
  float r[kNumLinks][9][W];
  float t[kNumLinks][3][W];
  Pose3f lane(int link, int l) const {
    Pose3f p;
    for (int k = 0; k < 9; ++k) p.r[k] = r[link][k][l];
    for (int k = 0; k < 3; ++k) p.t[k] = t[link][k][l];
    return p;
  }
};

// Lanes of a packet as a bit mask.
using Mask = uint32_t;

}  // namespace

struct FastWorld::Impl {
  const Backhoe* robot = nullptr;
  SphereModel model;
  std::shared_ptr<const DistanceField> all;
  std::shared_ptr<const DistanceField> obstacles;  // without the terrain labels; null if unlabelled
  std::vector<VoxelKey> terrain;
  std::vector<VoxelKey> unknown;       // sorted: the voxels an unknown-space policy added
  std::vector<VoxelKey> occupied;      // sorted, for do_make_obstacle_field()
  DistanceFieldOptions field_options;  // of `all`
  Eigen::Isometry3d X_WL0 = Eigen::Isometry3d::Identity();  // base link in W
  std::array<Eigen::Isometry3d, kNumLinks> X_PJ;            // joint frame of link i in its parent
  std::array<Eigen::Vector3d, kNumLinks> axis_J;
  Pose3f X_WL0_f;
  float joint_r[kNumLinks][9], joint_t[kNumLinks][3];
  // R_PJ K and R_PJ K^2 (K the cross-product matrix of the joint axis), row-major.
  float joint_rk[kNumLinks][9], joint_rkk[kNumLinks][9];
  // Link 1 in W: R = link1_r0 + sin q0 link1_r1 + (1 - cos q0) link1_r2, t = link1_t.
  float link1_r0[9], link1_r1[9], link1_r2[9], link1_t[3];
  // Bound [m] of the float FK's position error (sincos_lanes, products), added to every
  // sphere's radius so the float poses never make a sphere look free that is not.
  float fk_pad = 0.0f;
  std::vector<float> centre_norm;  // |c_L| of every sphere node [m]
  // A node whose centre is inside its shape is a contact when the field stores at most this
  // [mm] in the centre's cell: then some occupied voxel's box is within
  // near_mm + 1 mm + sqrt(3)/2 res (the centre's offset in its cell) of the centre, with
  // near_mm = sqrt(3)/2 max_leaf less 2 mm; a leaf the field rejects can be as far as
  // sqrt(3)/2 max_leaf + sqrt(3) res from a box, so contacts found early are no farther than
  // those found at the leaves.
  uint16_t near_mm = 0;
  int certificate_pieces = 0;  // FastWorldOptions::certificate_pieces
  // Index into live_shapes of the shape that found the last collision (invalid_lanes()).
  mutable std::atomic<int> last_hit{0};
  // Certificates of configuration cells, built once: the joint-limit box of the joints that
  // move a shape (the house: the swing; the boom: swing and boom) or that set a self pair's
  // relative pose (those between the two links) cut into cells; a cell's bit k is set when
  // item k (a shape or a pair) is free in every configuration of the cell (certify_motion over
  // the cell). A check skips the items its cell clears.
  struct CellTable {
    int first = 0, dims = 0;  // joints first .. first + dims - 1
    int n[kNumJoints] = {}, stride[kNumJoints] = {};
    float lo[kNumJoints] = {}, inv_w[kNumJoints] = {};
    bool pairs = false;      // items are self pairs, else shapes
    bool live = true;        // some item is not certified in every cell
    std::vector<int> items;  // at most 16
    std::vector<uint16_t> bits;
    int cell(const float* q) const {  // q: one float per joint
      int index = 0;
      for (int d = 0; d < dims; ++d) {
        const int c = static_cast<int>((q[first + d] - lo[d]) * inv_w[d]);
        index += std::clamp(c, 0, n[d] - 1) * stride[d];
      }
      return index;
    }
  };
  std::vector<CellTable> tables;  // at most kMaxTables
  // The table and bit that certify each shape and self pair (-1: none).
  std::vector<int8_t> shape_table, shape_bit, pair_table, pair_bit;
  // True when the cell of q (one float per joint) certifies shape `item` (self pair with
  // `pair`): what invalid_lanes() skips, so check() reports the contacts is_valid() sees.
  bool table_clears(const float* q, int item, bool pair) const {
    const std::vector<int8_t>& table = pair ? pair_table : shape_table;
    if (tables.empty() || table[item] < 0) return false;
    const CellTable& t = tables[table[item]];
    return ((t.bits[t.cell(q)] >> (pair ? pair_bit : shape_bit)[item]) & 1u) != 0;
  }
  void build_tables();
  void precompute_fk_bounds();
  // lever[link][j]: the sum of the joint origins' offsets from joint j's origin to the link's
  // origin along the chain [m] (0 for joints after the link).
  double lever[kNumLinks][kNumJoints + 1] = {};
  std::vector<int> env_shapes;  // shapes tested against the map (not the undercarriage)
  // The env shapes a check tests, in their order: those the cell tables do not certify in
  // every cell (clearance() still bounds every env shape).
  std::vector<int> live_shapes;
  std::vector<std::pair<int, int>> self_pairs;
  // The self pairs a check tests: those the cell tables do not certify in every cell (a pair
  // free whatever the configuration is never tested; all pairs without tables).
  std::vector<int> live_pairs;
  std::vector<char> bucket;
  float tip_L[3] = {0, 0, 0};  // bucket tip in the bucket link frame
  // Box shapes in their link frame (self collision of two boxes is an exact OBB test).
  std::vector<char> is_box;
  std::vector<Pose3f> X_LS;
  std::vector<std::array<float, 3>> half;

  int link_of(int s) const { return static_cast<int>(model.shapes[s].link); }

  Obb world_box(const Pose3f& P, int s) const {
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

  // Fused FK of W configurations in float: X_WL(i) = X_WL(i - 1) X_PJ(i) Rot(axis_J(i), q),
  // Rodrigues; every product is a loop over the lanes (vectorised). q[j][l]: joint j, lane l.
  //
  // Link 1 comes straight from the products with the base pose folded in (link1_*). The
  // bucket_tip frame (no shape on it) is computed only with `tip`; otherwise it holds the
  // bucket's pose.
  template <int W>
  void fk(const float (&q)[kNumJoints][W], PosesW<W>* X, bool tip = false) const {
    for (int k = 0; k < 9; ++k) {
      for (int l = 0; l < W; ++l) X->r[0][k][l] = X_WL0_f.r[k];
    }
    for (int k = 0; k < 3; ++k) {
      for (int l = 0; l < W; ++l) X->t[0][k][l] = X_WL0_f.t[k];
    }
    // Every joint's sine and cosine in one pass (4 W lanes: vectorised even for W = 1).
    float sin_q[kNumJoints][W], cos_q[kNumJoints][W];
    sincos_lanes(&q[0][0], &sin_q[0][0], &cos_q[0][0], kNumJoints * W);
    {
      const float* s = sin_q[0];
      const float* c = cos_q[0];
      for (int k = 0; k < 9; ++k) {
        for (int l = 0; l < W; ++l) {
          X->r[1][k][l] = link1_r0[k] + s[l] * link1_r1[k] + (1.0f - c[l]) * link1_r2[k];
        }
      }
      for (int k = 0; k < 3; ++k) {
        for (int l = 0; l < W; ++l) X->t[1][k][l] = link1_t[k];
      }
    }
    for (int i = 2; i < kNumLinks; ++i) {
      if (i > kNumJoints && !tip) {
        for (int k = 0; k < 9; ++k) {
          for (int l = 0; l < W; ++l) X->r[i][k][l] = X->r[i - 1][k][l];
        }
        for (int k = 0; k < 3; ++k) {
          for (int l = 0; l < W; ++l) X->t[i][k][l] = X->t[i - 1][k][l];
        }
        continue;
      }
      float m[9][W];  // R_PJ * Rot(axis, q) = R_PJ (I + sin q K + (1 - cos q) K^2), Rodrigues
      const float* a = joint_r[i];
      if (i <= kNumJoints) {
        const float* s = sin_q[i - 1];
        const float* c = cos_q[i - 1];
        const float* p1 = joint_rk[i];
        const float* p2 = joint_rkk[i];
        for (int k = 0; k < 9; ++k) {
          for (int l = 0; l < W; ++l) m[k][l] = a[k] + s[l] * p1[k] + (1.0f - c[l]) * p2[k];
        }
      } else {
        for (int k = 0; k < 9; ++k) {
          for (int l = 0; l < W; ++l) m[k][l] = a[k];
        }
      }
      const auto& Pr = X->r[i - 1];
      const auto& Pt = X->t[i - 1];
      auto& Or = X->r[i];
      auto& Ot = X->t[i];
      for (int r = 0; r < 3; ++r) {
        for (int k = 0; k < 3; ++k) {
          for (int l = 0; l < W; ++l) {
            Or[3 * r + k][l] = Pr[3 * r][l] * m[k][l] + Pr[3 * r + 1][l] * m[3 + k][l] +
                               Pr[3 * r + 2][l] * m[6 + k][l];
          }
        }
        for (int l = 0; l < W; ++l) {
          Ot[r][l] = Pr[3 * r][l] * joint_t[i][0] + Pr[3 * r + 1][l] * joint_t[i][1] +
                     Pr[3 * r + 2][l] * joint_t[i][2] + Pt[r][l];
        }
      }
    }
  }

  void fk1(const Eigen::Vector4d& q, LinkPoses3f* out) const {
    float qf[kNumJoints][1];
    for (int j = 0; j < kNumJoints; ++j) qf[j][0] = static_cast<float>(q(j));
    PosesW<1> X;
    fk<1>(qf, &X, true);
    for (int i = 0; i < kNumLinks; ++i) (*out)[i] = X.lane(i, 0);
  }

  // "unknown" when the voxel nearest p_W is one an unknown-space policy added, else "map".
  std::string object_at(const Eigen::Vector3d& p_W) const {
    if (unknown.empty()) return "map";
    VoxelKey key = VoxelKey::Zero();
    if (all->nearest(p_W, &key).far) return "map";
    return std::binary_search(unknown.begin(), unknown.end(), key, voxel_key_less) ? "unknown"
                                                                                   : "map";
  }

  const DistanceField& field_for(int s, const ContactAllowance& allow) const {
    return (allow.bucket_terrain && bucket[s] && obstacles) ? *obstacles : *all;
  }

  // Shape s in the lanes of `mask` against f, walking its sphere tree depth first: a node free
  // in every lane skips its subtree; the lanes where it is not descend. Returns the lanes in
  // which some leaf is not certainly free (stopping at the first such leaf: early exit), and
  // that leaf in *leaf_hit when given.
  //
  // grow_m + grow_per_m * |c_L| is added to every node's radius (c_L its centre in the link
  // frame): a motion's bound of the node's displacement (motion_growth()), 0 for a single
  // configuration.
  template <int W>
  Mask shape_hits(const PosesW<W>& X, int s, const DistanceField& f, Mask mask,
                  int* leaf_hit = nullptr, float grow_m = 0.0f, float grow_per_m = 0.0f,
                  int max_nodes = std::numeric_limits<int>::max()) const {
    const auto& R = X.r[link_of(s)];
    const auto& T = X.t[link_of(s)];
    const SphereModel::Shape& shape = model.shapes[s];
    struct Frame {
      int end;
      Mask mask;
    };
    Frame stack[64];
    int top = 0;
    Mask cur = mask;
    const float* mx = model.x.data();
    const float* my = model.y.data();
    const float* mz = model.z.data();
    const bool grown = grow_m != 0.0f || grow_per_m != 0.0f;
    for (int i = shape.root; i < shape.end;) {
      while (top > 0 && i >= stack[top - 1].end) cur = stack[--top].mask;
      if (--max_nodes < 0) return cur;  // out of budget: the lanes left are not known free
      float wx[W], wy[W], wz[W];
      for (int l = 0; l < W; ++l) {
        wx[l] = R[0][l] * mx[i] + R[1][l] * my[i] + R[2][l] * mz[i] + T[0][l];
        wy[l] = R[3][l] * mx[i] + R[4][l] * my[i] + R[5][l] * mz[i] + T[1][l];
        wz[l] = R[6][l] * mx[i] + R[7][l] * my[i] + R[8][l] * mz[i] + T[2][l];
      }
      Mask hit = 0, near = 0;
      const float radius = model.r[i] + fk_pad + grow_m + grow_per_m * centre_norm[i];
      for (int l = 0; l < W; ++l) {
        if ((cur >> l) & 1u) {
          const int state = f.sphere_state(wx[l], wy[l], wz[l], radius, near_mm);
          hit |= state != 0 ? (1u << l) : 0u;
          near |= state == 2 ? (1u << l) : 0u;
        }
      }
      const int next = model.skip[i];
      if (hit != 0 && next == i + 1) {
        // A leaf: the second chance of the dual cell's 8 centres (sphere_free_fine()).
        for (int l = 0; l < W; ++l) {
          if (((hit >> l) & 1u) && f.sphere_free_fine(wx[l], wy[l], wz[l], radius)) {
            hit &= ~(1u << l);
          }
        }
      }
      if (hit == 0) {
        i = next;
      } else if (next == i + 1) {
        if (leaf_hit != nullptr) *leaf_hit = i;
        return hit;
      } else if (near != 0 && model.inside[i] && !grown) {
        // Occupied content this close to a point of the shape is within the padding a leaf
        // would report (near_mm): a contact, without descending to the leaf.
        if (leaf_hit != nullptr) *leaf_hit = i;
        return near;
      } else {
        stack[top++] = {next, cur};
        cur = hit;
        ++i;
      }
    }
    return 0;
  }

  // Lower bound of the distance between shape s and f's content, or `best` if that is lower.
  float shape_clearance(const Pose3f& X, int s, const DistanceField& f, float best) const {
    const SphereModel::Shape& shape = model.shapes[s];
    for (int i = shape.root; i < shape.end;) {
      float c[3];
      X.apply(Eigen::Vector3f(model.x[i], model.y[i], model.z[i]), c);
      const float lb = f.lower_bound(c[0], c[1], c[2]) - model.r[i] - fk_pad;
      if (lb >= best) {
        i = model.skip[i];
      } else {
        if (model.is_leaf(i)) best = lb;
        ++i;
      }
    }
    return best;
  }

  // Self distance lower bound between shapes a and b (leaf spheres), or `best` if lower; with
  // stop_at_contact it returns as soon as two leaves overlap (value <= 0). Descends both trees
  // together, always into the larger of the two spheres.
  float pair_clearance(const LinkPoses3f& X, int a, int b, float best, bool stop_at_contact) const {
    const Pose3f& Xa = X[link_of(a)];
    const Pose3f& Xb = X[link_of(b)];
    std::pair<int, int> stack[256];
    int top = 0;
    stack[top++] = {model.shapes[a].root, model.shapes[b].root};
    while (top > 0) {
      const auto [na, nb] = stack[--top];
      float ca[3], cb[3];
      Xa.apply(Eigen::Vector3f(model.x[na], model.y[na], model.z[na]), ca);
      Xb.apply(Eigen::Vector3f(model.x[nb], model.y[nb], model.z[nb]), cb);
      const float d = std::sqrt(dist2(ca, cb)) - model.r[na] - model.r[nb] - 2.0f * fk_pad;
      if (d >= best) continue;
      const bool leaf_a = model.is_leaf(na), leaf_b = model.is_leaf(nb);
      if (leaf_a && leaf_b) {
        best = d;
        if (stop_at_contact && best <= 0.0f) return best;
        continue;
      }
      const bool split_a = !leaf_a && (leaf_b || model.r[na] >= model.r[nb]);
      const int n = split_a ? na : nb;
      if (top + 2 > 256) {
        // Deeper than the stack: refine the other way round at most once more (never with
        // these shapes, whose trees are shallow); fall back to the bound at hand.
        best = std::min(best, d);
        continue;
      }
      const int first = n + 1, second = model.skip[first];
      if (second < model.skip[n])
        stack[top++] = split_a ? std::make_pair(second, nb) : std::make_pair(na, second);
      stack[top++] = split_a ? std::make_pair(first, nb) : std::make_pair(na, first);
    }
    return best;
  }

  // Shapes a and b may touch: two boxes by the exact separating-axis test (with 10 um of
  // slack, so rounding never hides a contact FCL reports), anything else by their leaves.
  bool pair_touches(const LinkPoses3f& X, int a, int b) const {
    if (is_box[a] && is_box[b]) {
      return obb_overlap(world_box(X[link_of(a)], a), world_box(X[link_of(b)], b),
                         1e-5f + 2.0f * fk_pad);
    }
    constexpr float kTouch_m = 1e-5f;
    return pair_clearance(X, a, b, kTouch_m, true) < kTouch_m;
  }

  // Self collision of the lanes in `mask`: the shapes' root spheres of every lane in one
  // vectorised pass, per pair their distance, the exact test only in the lanes where they
  // overlap.
  template <int W>
  Mask self_hits(const PosesW<W>& X, Mask mask, const Mask* pair_masks = nullptr) const {
    constexpr float kTouch_m = 1e-5f;
    constexpr int kMaxShapes = 32;
    float c[kMaxShapes][3][W];
    const int shapes = std::min<int>(kMaxShapes, static_cast<int>(model.shapes.size()));
    // Root centres only of the shapes of pairs still open.
    uint32_t need = 0;
    for (int p : live_pairs) {
      if (pair_masks != nullptr && (mask & pair_masks[p]) == 0) continue;
      const auto [a, b] = self_pairs[p];
      if (a < shapes) need |= 1u << a;
      if (b < shapes) need |= 1u << b;
    }
    for (int s = 0; s < shapes; ++s) {
      if (!((need >> s) & 1u)) continue;
      const int link = link_of(s), root = model.shapes[s].root;
      for (int k = 0; k < 3; ++k) {
        for (int l = 0; l < W; ++l) {
          c[s][k][l] = X.r[link][3 * k][l] * model.x[root] +
                       X.r[link][3 * k + 1][l] * model.y[root] +
                       X.r[link][3 * k + 2][l] * model.z[root] + X.t[link][k][l];
        }
      }
    }
    for (int p : live_pairs) {
      const Mask pair_mask = pair_masks != nullptr ? mask & pair_masks[p] : mask;
      if (pair_mask == 0) continue;
      const auto [a, b] = self_pairs[p];
      const float reach =
          model.r[model.shapes[a].root] + model.r[model.shapes[b].root] + kTouch_m + 2.0f * fk_pad;
      Mask near = 0;
      for (int l = 0; l < W; ++l) {
        float d2 = 0.0f;
        if (a < shapes && b < shapes) {
          for (int k = 0; k < 3; ++k) d2 += (c[a][k][l] - c[b][k][l]) * (c[a][k][l] - c[b][k][l]);
        }
        near |= d2 < reach * reach ? (1u << l) : 0u;
      }
      near &= pair_mask;
      for (int l = 0; near != 0 && l < W; ++l) {
        if (!((near >> l) & 1u)) continue;
        LinkPoses3f lane;
        lane[link_of(a)] = X.lane(link_of(a), l);
        lane[link_of(b)] = X.lane(link_of(b), l);
        if (pair_touches(lane, a, b)) return 1u << l;
      }
    }
    return 0;
  }

  // The lanes of `mask` that are not valid (0: all valid), exiting at the first found. The
  // bucket's shapes go against the field without terrain in the lanes where the allowance
  // (its zone resolved per lane at the lane's tip) lets the bucket touch the terrain.
  //
  // With shape_masks / pair_masks (indexed by shape and self pair), shape s is tested only in
  // the lanes of mask & shape_masks[s] (the others are known free), pair p likewise.
  template <int W>
  Mask invalid_lanes(const float (&q)[kNumJoints][W], Mask mask, const ContactAllowance& allow,
                     const Mask* shape_masks = nullptr, const Mask* pair_masks = nullptr) const {
    PosesW<W> X;
    fk<W>(q, &X);
    Mask dig = allow.bucket_terrain ? mask : 0u;
    if (allow.bucket_terrain_zone_W && !allow.bucket_terrain) {
      const int b = static_cast<int>(LinkId::kBucket);
      for (int l = 0; l < W; ++l) {
        Eigen::Vector3d p;
        for (int k = 0; k < 3; ++k) {
          p(k) = X.r[b][3 * k][l] * tip_L[0] + X.r[b][3 * k + 1][l] * tip_L[1] +
                 X.r[b][3 * k + 2][l] * tip_L[2] + X.t[b][k][l];
        }
        if (allow.bucket_terrain_zone_W->contains(p)) dig |= 1u << l;
      }
      dig &= mask;
    }
    // The lanes' cells (CellTable) and the lanes in which they clear an item.
    uint16_t cell_bits[kMaxTables][W];
    for (size_t t = 0; t < tables.size(); ++t) {
      // A table whose items the caller's masks already close in every lane is not read.
      const Mask* item_masks = tables[t].pairs ? pair_masks : shape_masks;
      bool needed = tables[t].live && item_masks == nullptr;
      for (size_t k = 0; tables[t].live && !needed && k < tables[t].items.size(); ++k) {
        needed = (mask & item_masks[tables[t].items[k]]) != 0;
      }
      if (!needed) {
        std::fill(cell_bits[t], cell_bits[t] + W, uint16_t{0});
        continue;
      }
      // CellTable::cell() of every lane, the same arithmetic in loops over the lanes.
      const CellTable& table = tables[t];
      int32_t index[W] = {};
      for (int d = 0; d < table.dims; ++d) {
        const float* qd = q[table.first + d];
        const float lo = table.lo[d], inv_w = table.inv_w[d];
        const int top = table.n[d] - 1, stride = table.stride[d];
        for (int l = 0; l < W; ++l) {
          const int c = static_cast<int>((qd[l] - lo) * inv_w);
          index[l] += std::min(std::max(c, 0), top) * stride;
        }
      }
      for (int l = 0; l < W; ++l) cell_bits[t][l] = table.bits[index[l]];
    }
    const auto cleared = [&](int8_t table, int8_t bit) {
      Mask lanes = 0;
      if (table < 0) return lanes;
      for (int l = 0; l < W; ++l) lanes |= ((cell_bits[table][l] >> bit) & 1u) << l;
      return lanes;
    };
    // The shape that last found a collision first (a move-to-front hint, learnt from the
    // checks: consecutive checks of a planner are close), then the others in their order. The
    // answer does not depend on the order, only the time to the first hit.
    const int num_env = static_cast<int>(live_shapes.size());
    const int first = std::min(last_hit.load(std::memory_order_relaxed), num_env - 1);
    for (int k = -1; k < num_env; ++k) {
      if (k == first) continue;
      const int s = live_shapes[k < 0 ? first : k];
      Mask lanes = shape_masks != nullptr ? mask & shape_masks[s] : mask;
      if (!tables.empty()) lanes &= ~cleared(shape_table[s], shape_bit[s]);
      if (lanes == 0) continue;
      const Mask digging = dig & lanes;
      Mask hit = 0;
      if (bucket[s] && obstacles && digging != 0) {
        hit = shape_hits<W>(X, s, *obstacles, digging);
        if (hit == 0 && (lanes & ~digging) != 0) hit = shape_hits<W>(X, s, *all, lanes & ~digging);
      } else {
        hit = shape_hits<W>(X, s, *all, lanes);
      }
      if (hit != 0) {
        if (k >= 0) last_hit.store(k, std::memory_order_relaxed);
        return hit;
      }
    }
    if (tables.empty()) return self_hits<W>(X, mask, pair_masks);
    Mask pairs_open[kMaxTablePairs];
    for (int p : live_pairs) {
      pairs_open[p] =
          (pair_masks != nullptr ? pair_masks[p] : ~0u) & ~cleared(pair_table[p], pair_bit[p]);
    }
    return self_hits<W>(X, mask, pairs_open);
  }

  bool valid(const Eigen::Vector4d& q, const ContactAllowance& allow) const {
    float qf[kNumJoints][1];
    for (int j = 0; j < kNumJoints; ++j) qf[j][0] = static_cast<float>(q(j));
    return invalid_lanes<1>(qf, 1u, allow) == 0;
  }

  // How far a point of link `link` can move while the joints go from qa to qb along the
  // straight line, from the configuration halfway: each joint j turns by at most h_j = |qb_j -
  // qa_j| / 2 from there, and moves a point at most h_j times its distance from the joint's
  // axis, which is at most lever[link][j] + |p_L| (the joint origins' offsets along the chain,
  // whatever the configuration, plus the point's distance from its link origin). Returns
  // (grow_m, grow_per_m): the bound is grow_m + grow_per_m |p_L|.
  // With `from` > 0, the motion relative to link `from` (joints up to `from` move both alike).
  std::pair<float, float> motion_growth(int link, const Eigen::Vector4d& qa,
                                        const Eigen::Vector4d& qb, int from = 0) const {
    double grow = 0.0, per = 0.0;
    for (int j = from + 1; j <= std::min(link, kNumJoints); ++j) {
      const double h = 0.5 * std::abs(qb(j - 1) - qa(j - 1));
      grow += h * lever[link][j];
      per += h;
    }
    // Rounded up so float never shrinks the bound.
    return {static_cast<float>(grow * (1.0 + 1e-6)), static_cast<float>(per * (1.0 + 1e-6))};
  }

  // Which shapes and self pairs are free in every configuration of the straight motion qa ->
  // qb: one FK at the middle, every sphere grown by its displacement bound (motion_growth()),
  // boxes of a pair separated by more than both displacements. Only the shapes and pairs still
  // set in *shape_open / *pair_open are tried; the certified ones are cleared. The bucket is
  // held against the field with terrain unless the allowance lets it dig everywhere (a zone
  // is resolved per configuration, so its certificate must hold without the allowance).
  // Nodes a shape's certificate may visit: near a surface the grown spheres are not free and
  // a deeper walk would cost more than the checks it saves.
  static constexpr int kCertifyNodes = 8;
  static constexpr int kMaxTableItems = 32;  // shapes with tables: index below this
  static constexpr int kMaxTablePairs = 64;  // tables are built only if pairs fit
  static constexpr int kMaxTables = 16;
  void certify_motion(const Eigen::Vector4d& qa, const Eigen::Vector4d& qb,
                      const ContactAllowance& allow, char* shape_open, char* pair_open,
                      int max_nodes = kCertifyNodes) const {
    const Eigen::Vector4d qm = 0.5 * (qa + qb);
    float qf[kNumJoints][1];
    for (int j = 0; j < kNumJoints; ++j) qf[j][0] = static_cast<float>(qm(j));
    PosesW<1> X;
    fk<1>(qf, &X);
    std::array<std::pair<float, float>, kNumLinks> growth;
    for (int link = 0; link < kNumLinks; ++link) growth[link] = motion_growth(link, qa, qb);
    for (int s : env_shapes) {
      if (!shape_open[s]) continue;
      const DistanceField& f = (allow.bucket_terrain && bucket[s] && obstacles) ? *obstacles : *all;
      const auto [grow, per] = growth[link_of(s)];
      if (shape_hits<1>(X, s, f, 1u, nullptr, grow, per, max_nodes) == 0) shape_open[s] = 0;
    }
    LinkPoses3f poses;
    bool have_poses = false;
    for (size_t p = 0; p < self_pairs.size(); ++p) {
      if (!pair_open[p]) continue;
      const auto [a, b] = self_pairs[p];
      const int ra = model.shapes[a].root, rb = model.shapes[b].root;
      // The pair's distance only depends on the joints between the two links: in the frame of
      // the nearer link the other one moves by at most d (every point within its root sphere).
      const int la = link_of(a), lb = link_of(b);
      const int near_link = std::min(la, lb), far_link = std::max(la, lb);
      const int far_root = la < lb ? rb : ra;
      const auto [g, per] = motion_growth(far_link, qa, qb, near_link);
      const float d = g + per * (centre_norm[far_root] + model.r[far_root]);
      constexpr float kTouch_m = 1e-5f;
      const float slack = kTouch_m + 2.0f * fk_pad + d;
      if (!have_poses) {
        for (int i = 0; i < kNumLinks; ++i) poses[i] = X.lane(i, 0);
        have_poses = true;
      }
      float ca[3], cb[3];
      poses[link_of(a)].apply(Eigen::Vector3f(model.x[ra], model.y[ra], model.z[ra]), ca);
      poses[link_of(b)].apply(Eigen::Vector3f(model.x[rb], model.y[rb], model.z[rb]), cb);
      const float reach = model.r[ra] + model.r[rb] + slack;
      bool free = dist2(ca, cb) >= reach * reach;
      if (!free && is_box[a] && is_box[b]) {
        free =
            !obb_overlap(world_box(poses[link_of(a)], a), world_box(poses[link_of(b)], b), slack);
      }
      if (free) pair_open[p] = 0;
    }
  }
};

// The float FK's precomputed products for link 1, its error bound (fk_pad), and the levers
// and node distances of the motion bounds (motion_growth()).
void FastWorld::Impl::precompute_fk_bounds() {
  {
    const Eigen::Matrix3d R0 = X_WL0.linear() * X_PJ[1].linear();
    const Eigen::Vector3d& w = axis_J[1];
    Eigen::Matrix3d K;
    K << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
    const Eigen::Matrix3d R1 = R0 * K, R2 = R1 * K;
    const Eigen::Vector3d t1 = X_WL0 * X_PJ[1].translation();
    for (int r = 0; r < 3; ++r) {
      for (int k = 0; k < 3; ++k) {
        link1_r0[3 * r + k] = static_cast<float>(R0(r, k));
        link1_r1[3 * r + k] = static_cast<float>(R1(r, k));
        link1_r2[3 * r + k] = static_cast<float>(R2(r, k));
      }
      link1_t[r] = static_cast<float>(t1(r));
    }
  }
  {
    // Every FK position is within `reach` of W's origin; each joint's sine and cosine are off
    // by at most kSinCosMaxError and each of the ~16 float operations on a chain by an epsilon,
    // relative to that reach.
    double reach = X_WL0.translation().norm();
    for (int i = 1; i < kNumLinks; ++i) reach += X_PJ[i].translation().norm();
    double node = 0.0;
    for (size_t n = 0; n < model.num_nodes(); ++n) {
      node =
          std::max(node, Eigen::Vector3d(model.x[n], model.y[n], model.z[n]).norm() + model.r[n]);
    }
    reach += node;
    centre_norm.resize(model.num_nodes());
    for (size_t n = 0; n < model.num_nodes(); ++n) {
      centre_norm[n] = static_cast<float>(
          Eigen::Vector3d(model.x[n], model.y[n], model.z[n]).norm() * (1.0 + 1e-6));
    }
    for (int link = 1; link < kNumLinks; ++link) {
      for (int j = 1; j <= std::min(link, kNumJoints); ++j) {
        double sum = 0.0;
        for (int k = j + 1; k <= link; ++k) sum += X_PJ[k].translation().norm();
        lever[link][j] = sum;
      }
    }
    fk_pad = static_cast<float>((kNumJoints * static_cast<double>(kSinCosMaxError) +
                                 16.0 * std::numeric_limits<float>::epsilon()) *
                                reach);
  }
}

FastWorld::FastWorld(const Backhoe& robot, const Eigen::Isometry3d& X_WB, const VoxelMap& map,
                     const FastWorldOptions& options)
    : CollisionWorld(robot, X_WB), impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.robot = &robot;
  if (options.certificate_pieces < 0) {
    throw std::invalid_argument("FastWorld: certificate_pieces " +
                                std::to_string(options.certificate_pieces) +
                                ", expected 0 (none) or more");
  }
  m.certificate_pieces = options.certificate_pieces;
  m.model = make_sphere_model(robot.collision_shapes(), options.spheres);
  m.all = std::make_shared<const DistanceField>(map.occupied, map.resolution_m, options.field);
  m.field_options = options.field;
  m.terrain = map.terrain;
  sort_unique(&m.terrain);
  m.unknown = map.unknown;
  sort_unique(&m.unknown);
  if (!m.terrain.empty()) {
    std::vector<VoxelKey> rest;
    m.occupied = map.occupied;
    sort_unique(&m.occupied);
    const std::vector<VoxelKey>& occupied = m.occupied;
    std::set_difference(occupied.begin(), occupied.end(), m.terrain.begin(), m.terrain.end(),
                        std::back_inserter(rest), [](const VoxelKey& a, const VoxelKey& b) {
                          return std::lexicographical_compare(a.data(), a.data() + 3, b.data(),
                                                              b.data() + 3);
                        });
    DistanceFieldOptions field = options.field;
    field.store_nearest = false;
    m.obstacles = std::make_shared<const DistanceField>(rest, map.resolution_m, field);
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
    const Eigen::Vector3d& w = m.axis_J[i];
    Eigen::Matrix3d K;
    K << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
    const Eigen::Matrix3d RK = m.X_PJ[i].linear() * K, RKK = RK * K;
    for (int r = 0; r < 3; ++r) {
      for (int k = 0; k < 3; ++k) {
        m.joint_rk[i][3 * r + k] = static_cast<float>(RK(r, k));
        m.joint_rkk[i][3 * r + k] = static_cast<float>(RKK(r, k));
      }
    }
  }
  m.precompute_fk_bounds();
  // A broken FK here would make every answer wrong: check it against the model and stop.
  for (const Eigen::Vector4d& q :
       {Eigen::Vector4d(0.3, 0.2, 1.1, 0.7), Eigen::Vector4d(-2.0, -0.4, 2.0, -0.5)}) {
    LinkPoses3f X;
    m.fk1(q, &X);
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
  {
    const Eigen::Vector3d tip_L = X_BL0[static_cast<int>(LinkId::kBucket)].inverse() *
                                  robot.task_pose(Eigen::Vector4d::Zero()).p;
    for (int k = 0; k < 3; ++k) m.tip_L[k] = static_cast<float>(tip_L(k));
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
  {
    const double near_m = std::sqrt(3.0) / 2.0 * options.spheres.max_leaf_m;
    m.near_mm = static_cast<uint16_t>(std::clamp(std::floor(near_m * 1000.0) - 2.0, 0.0, 60000.0));
  }
  for (size_t p = 0; p < m.self_pairs.size(); ++p) m.live_pairs.push_back(static_cast<int>(p));
  m.live_shapes = m.env_shapes;
  m.build_tables();
}

void FastWorld::Impl::build_tables() {
  if (model.shapes.size() > static_cast<size_t>(kMaxTableItems) ||
      self_pairs.size() > static_cast<size_t>(kMaxTablePairs)) {
    return;
  }
  // Cells per joint by the number of joints (at most 4096 cells a table); a cell is widened by
  // kMargin so float rounding of q never puts a configuration outside the cell it reads.
  constexpr double kMargin = 1e-4;
  constexpr int kCellsPerJoint[] = {0, 1024, 64, 16};
  constexpr int kTableNodes = 256;  // node budget of a cell's certificate (built once)
  shape_table.assign(model.shapes.size(), -1);
  shape_bit.assign(model.shapes.size(), 0);
  pair_table.assign(self_pairs.size(), -1);
  pair_bit.assign(self_pairs.size(), 0);
  const auto& limits = robot->limits();
  const auto make = [&](int first, int dims, bool pairs, const std::vector<int>& items) {
    for (size_t start = 0; start < items.size(); start += 16) {
      CellTable t;
      t.first = first;
      t.dims = dims;
      t.pairs = pairs;
      t.items.assign(items.begin() + start, items.begin() + std::min(items.size(), start + 16));
      int total = 1;
      double lo[kNumJoints], w[kNumJoints];
      for (int d = 0; d < dims; ++d) {
        const JointLimits& lim = limits[first + d];
        t.n[d] = kCellsPerJoint[dims];
        t.stride[d] = total;
        total *= t.n[d];
        lo[d] = lim.lower_rad;
        w[d] = (lim.upper_rad - lim.lower_rad) / t.n[d];
        t.lo[d] = static_cast<float>(lo[d]);
        t.inv_w[d] = static_cast<float>(1.0 / w[d]);
      }
      t.bits.assign(static_cast<size_t>(total), 0);
      std::vector<char> shape_open(model.shapes.size()), pair_open(self_pairs.size());
      for (int cell = 0; cell < total; ++cell) {
        Eigen::Vector4d qa, qb;
        for (int j = 0; j < kNumJoints; ++j) {
          qa(j) = qb(j) = 0.5 * (limits[j].lower_rad + limits[j].upper_rad);
        }
        for (int d = 0; d < dims; ++d) {
          const int c = (cell / t.stride[d]) % t.n[d];
          qa(first + d) = lo[d] + c * w[d] - kMargin;
          qb(first + d) = lo[d] + (c + 1) * w[d] + kMargin;
        }
        std::fill(shape_open.begin(), shape_open.end(), 0);
        std::fill(pair_open.begin(), pair_open.end(), 0);
        for (int item : t.items) (pairs ? pair_open : shape_open)[item] = 1;
        certify_motion(qa, qb, ContactAllowance{}, shape_open.data(), pair_open.data(),
                       kTableNodes);
        for (size_t k = 0; k < t.items.size(); ++k) {
          if (!(pairs ? pair_open : shape_open)[t.items[k]]) t.bits[cell] |= 1u << k;
        }
      }
      if (tables.size() >= static_cast<size_t>(kMaxTables)) return;
      for (size_t k = 0; k < t.items.size(); ++k) {
        (pairs ? pair_table : shape_table)[t.items[k]] = static_cast<int8_t>(tables.size());
        (pairs ? pair_bit : shape_bit)[t.items[k]] = static_cast<int8_t>(k);
      }
      tables.push_back(std::move(t));
    }
  };
  // Shapes moved by one or two joints (the house by the swing, the boom by swing and boom).
  for (int link = 1; link <= 2; ++link) {
    std::vector<int> items;
    for (int s : env_shapes) {
      if (link_of(s) == link) items.push_back(s);
    }
    if (!items.empty()) make(0, link, false, items);
  }
  // Self pairs whose relative pose depends on at most three joints, by pair of links.
  for (int near = 0; near < kNumLinks; ++near) {
    for (int far = near + 1; far < kNumLinks && far - near <= 3; ++far) {
      std::vector<int> items;
      for (size_t p = 0; p < self_pairs.size(); ++p) {
        const int la = link_of(self_pairs[p].first), lb = link_of(self_pairs[p].second);
        if (std::min(la, lb) == near && std::max(la, lb) == far)
          items.push_back(static_cast<int>(p));
      }
      if (!items.empty()) make(near, far - near, true, items);
    }
  }
  // Items certified in every cell of their table are free whatever the configuration: they
  // leave the lists a check walks, and a table with nothing else is not read.
  for (CellTable& t : tables) {
    uint16_t always = 0xffff;
    for (uint16_t b : t.bits) always &= b;
    t.live = false;
    for (size_t k = 0; k < t.items.size(); ++k) {
      if ((always >> k) & 1u) {
        if (t.pairs) {
          live_pairs.erase(std::remove(live_pairs.begin(), live_pairs.end(), t.items[k]),
                           live_pairs.end());
        } else {
          live_shapes.erase(std::remove(live_shapes.begin(), live_shapes.end(), t.items[k]),
                            live_shapes.end());
        }
      } else {
        t.live = true;
      }
    }
  }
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
  float qf[kNumJoints][1];
  for (int j = 0; j < kNumJoints; ++j) qf[j][0] = static_cast<float>(q(j));
  PosesW<1> X1;
  m.fk<1>(qf, &X1, true);
  LinkPoses3f X;
  for (int i = 0; i < kNumLinks; ++i) X[i] = X1.lane(i, 0);
  const auto& shapes = robot().collision_shapes();
  const float qv[kNumJoints] = {qf[0][0], qf[1][0], qf[2][0], qf[3][0]};
  for (int s : m.env_shapes) {
    int leaf = -1;
    if (m.table_clears(qv, s, false)) continue;
    if (m.shape_hits<1>(X1, s, m.field_for(s, allow), 1u, &leaf) == 0) continue;
    Contact contact;
    contact.robot_part = shapes[s].name;
    float c[3];
    X[m.link_of(s)].apply(Eigen::Vector3f(m.model.x[leaf], m.model.y[leaf], m.model.z[leaf]), c);
    contact.p_W = Eigen::Vector3d(c[0], c[1], c[2]);
    const bool terrain_only =
        m.obstacles && m.obstacles->sphere_free(c[0], c[1], c[2], m.model.r[leaf]);
    contact.other = terrain_only ? "terrain" : m.object_at(contact.p_W);
    out->contacts.push_back(std::move(contact));
  }
  for (size_t p = 0; p < m.self_pairs.size(); ++p) {
    const auto [a, b] = m.self_pairs[p];
    if (m.table_clears(qv, static_cast<int>(p), true) || !m.pair_touches(X, a, b)) continue;
    Contact contact;
    contact.robot_part = shapes[a].name;
    contact.other = shapes[b].name;
    contact.self = true;
    const int root = m.model.shapes[a].root;
    float c[3];
    X[m.link_of(a)].apply(Eigen::Vector3f(m.model.x[root], m.model.y[root], m.model.z[root]), c);
    contact.p_W = Eigen::Vector3d(c[0], c[1], c[2]);
    out->contacts.push_back(std::move(contact));
  }
  conclude_from_contacts(out);
}

double FastWorld::do_clearance(const Eigen::Vector4d& q, const ContactAllowance& allow) const {
  const Impl& m = *impl_;
  LinkPoses3f X;
  m.fk1(q, &X);
  float best = std::numeric_limits<float>::infinity();
  for (int s : m.env_shapes) {
    best = m.shape_clearance(X[m.link_of(s)], s, m.field_for(s, allow), best);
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
  if (!out.far) {
    const auto& m = *impl_;
    out.object =
        std::binary_search(m.terrain.begin(), m.terrain.end(), key, voxel_key_less)   ? "terrain"
        : std::binary_search(m.unknown.begin(), m.unknown.end(), key, voxel_key_less) ? "unknown"
                                                                                      : "map";
  }
  return out;
}

namespace {

// 1 .. segments in bisection order (segments, then the midpoints of ever finer halves), built
// once per segment count and thread (planners use a few counts over and over).
const std::vector<int>& bisection_order(int segments) {
  constexpr int kCached = 4096;
  thread_local std::vector<std::vector<int>> cache(kCached + 1);
  thread_local std::vector<int> uncached;
  std::vector<int>& order = segments <= kCached ? cache[segments] : uncached;
  if (!order.empty() && segments <= kCached) return order;
  order.clear();
  order.push_back(segments);
  if (segments >= 2) {
    std::vector<char> done(static_cast<size_t>(segments) + 1, 0);
    done[0] = done[segments] = 1;
    // Without a queue: at level L the odd multiples of segments / 2^L.
    for (int step = segments; step > 1;) {
      const int half = step / 2;
      for (int lo = 0; lo < segments; lo += step) {
        const int mid = std::min(lo + half, segments);
        if (done[mid]) continue;
        done[mid] = 1;
        order.push_back(mid);
      }
      step = half;
    }
    for (int i = 1; i < segments; ++i) {
      if (!done[i]) order.push_back(i);
    }
  }
  return order;
}

}  // namespace

bool FastWorld::do_is_motion_valid(const Eigen::Vector4d& q0, const Eigen::Vector4d& q1,
                                   int segments, const ContactAllowance& allow) const {
  // The configurations q0 + i / segments (q1 - q0), i = 1 .. segments, in bisection order (q1,
  // then the midpoints of ever finer halves), checked kPacket at a time in one fused FK and
  // sphere-tree pass (VAMP's several configurations per call), without the per-check overhead
  // of is_valid (limits hold on the whole segment: they are a box). A packet with a lane in
  // collision ends the check.
  constexpr int kPacket = 8;
  const std::vector<int>& order = bisection_order(segments);
  // Certificates first: the shapes and self pairs free over the whole motion (their spheres
  // grown by how far they can move, Impl::certify_motion), then, for what is still open, over
  // its halves (when each keeps at least two configurations). A packet tests
  // a shape or pair only in the lanes whose piece did not clear it, and a packet with nothing
  // open is not computed. In the open a whole edge costs one FK and a few lookups.
  const Impl& m = *impl_;
  const int num_shapes = static_cast<int>(m.model.shapes.size());
  const int num_pairs = static_cast<int>(m.self_pairs.size());
  thread_local std::vector<char> shape_open, pair_open, next_shape, next_pair;
  shape_open.assign(static_cast<size_t>(num_shapes), 0);
  for (int s : m.env_shapes) shape_open[s] = 1;
  pair_open.assign(static_cast<size_t>(num_pairs), 1);
  if (m.certificate_pieces > 0)
    m.certify_motion(q0, q1, allow, shape_open.data(), pair_open.data());
  int pieces = 1;
  const auto any_open = [&](int k) {
    return std::any_of(shape_open.begin() + k * num_shapes,
                       shape_open.begin() + (k + 1) * num_shapes, [](char c) { return c; }) ||
           std::any_of(pair_open.begin() + k * num_pairs, pair_open.begin() + (k + 1) * num_pairs,
                       [](char c) { return c; });
  };
  bool open = any_open(0);
  while (open && 2 * pieces <= m.certificate_pieces && 4 * pieces <= segments) {
    next_shape.resize(static_cast<size_t>(2 * pieces * num_shapes));
    next_pair.resize(static_cast<size_t>(2 * pieces * num_pairs));
    open = false;
    for (int k = 0; k < 2 * pieces; ++k) {
      std::copy_n(shape_open.begin() + (k / 2) * num_shapes, num_shapes,
                  next_shape.begin() + k * num_shapes);
      std::copy_n(pair_open.begin() + (k / 2) * num_pairs, num_pairs,
                  next_pair.begin() + k * num_pairs);
    }
    shape_open.swap(next_shape);
    pair_open.swap(next_pair);
    pieces *= 2;
    for (int k = 0; k < pieces; ++k) {
      if (!any_open(k)) continue;
      const Eigen::Vector4d qa = q0 + (static_cast<double>(k) / pieces) * (q1 - q0);
      const Eigen::Vector4d qb =
          k + 1 == pieces ? q1
                          : Eigen::Vector4d(q0 + (static_cast<double>(k + 1) / pieces) * (q1 - q0));
      m.certify_motion(qa, qb, allow, shape_open.data() + k * num_shapes,
                       pair_open.data() + k * num_pairs);
      open = open || any_open(k);
    }
  }
  if (!open) {
    count_checks(static_cast<uint64_t>(segments));
    return true;
  }
  thread_local std::vector<Mask> shape_masks, pair_masks;
  shape_masks.resize(static_cast<size_t>(num_shapes));
  pair_masks.resize(static_cast<size_t>(num_pairs));

  const Eigen::Vector4d dq = (q1 - q0) / segments;
  uint64_t checks = 0;
  bool ok = true;
  for (size_t first = 0; first < order.size() && ok; first += kPacket) {
    const int n = static_cast<int>(std::min<size_t>(kPacket, order.size() - first));
    // The piece of configuration i (i / segments in [k / pieces, (k + 1) / pieces]).
    const Mask mask = n == 32 ? ~0u : (1u << n) - 1u;
    float q[kNumJoints][kPacket];
    for (int l = 0; l < kPacket; ++l) {
      const int i = order[first + std::min(l, n - 1)];
      const Eigen::Vector4d qi = i == segments ? q1 : Eigen::Vector4d(q0 + i * dq);
      for (int j = 0; j < kNumJoints; ++j) q[j][l] = static_cast<float>(qi(j));
    }
    checks += static_cast<uint64_t>(n);
    if (m.certificate_pieces == 0) {
      // Nothing certified: every shape and pair in every lane.
      ok = m.invalid_lanes<kPacket>(q, mask, allow) == 0;
      continue;
    }
    std::fill(shape_masks.begin(), shape_masks.end(), 0u);
    std::fill(pair_masks.begin(), pair_masks.end(), 0u);
    Mask any = 0;
    for (int l = 0; l < n; ++l) {
      const int i = order[first + l];
      const int k =
          std::min(pieces - 1, static_cast<int>(static_cast<int64_t>(i) * pieces / segments));
      for (int s = 0; s < num_shapes; ++s) {
        if (shape_open[k * num_shapes + s]) shape_masks[s] |= 1u << l;
      }
      for (int p = 0; p < num_pairs; ++p) {
        if (pair_open[k * num_pairs + p]) pair_masks[p] |= 1u << l;
      }
    }
    for (Mask s : shape_masks) any |= s;
    for (Mask p : pair_masks) any |= p;
    if (any == 0) continue;
    ok = m.invalid_lanes<kPacket>(q, mask, allow, shape_masks.data(), pair_masks.data()) == 0;
  }
  count_checks(checks);
  return ok;
}

std::shared_ptr<const ObstacleField> FastWorld::do_make_obstacle_field() const {
  // The checker's terrain-free field keeps no nearest voxels (it only bounds spheres), so that
  // one is built again with them; the field of every voxel is shared.
  std::shared_ptr<const DistanceField> obstacles;
  if (!impl_->terrain.empty()) {
    std::vector<VoxelKey> rest;
    std::set_difference(
        impl_->occupied.begin(), impl_->occupied.end(), impl_->terrain.begin(),
        impl_->terrain.end(), std::back_inserter(rest), [](const VoxelKey& a, const VoxelKey& b) {
          return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
        });
    obstacles = std::make_shared<const DistanceField>(rest, impl_->all->resolution_m(),
                                                      impl_->field_options);
  }
  return std::make_shared<const ObstacleField>(impl_->all, obstacles, impl_->terrain);
}

}  // namespace backhoe
