#pragma once
/// @file
/// Ray casting of triangle meshes with Embree 3 (the scene's ground-truth meshes and the robot's
/// posed link shapes), for the simulated lasers and cameras. Embree stays behind this interface.
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "core/scene/scene_mesh.h"

namespace backhoe {

/// The first surface a ray meets.
struct RayHit {
  bool hit = false;
  float distance_m = 0.0f;                             ///< along the unit direction
  int mesh = -1;                                       ///< index into the meshes given
  Eigen::Vector3f normal_W = Eigen::Vector3f::Zero();  ///< unit geometric normal, facing the ray
};

/// How RayCaster::cast_batch hands a batch of rays to Embree: one rtcIntersect1 per ray, packets
/// of 8 (rtcIntersect8) or one ray stream (rtcIntersect1M, flagged coherent).
enum class RayBatchMode { kSingle, kPacket8, kStream };

/// An Embree scene built once from world-frame meshes; cast() is const and thread-safe.
/// A caster can be layered over a base caster: it then holds the base's meshes (indices
/// 0 .. base->num_meshes() - 1, the base's acceleration structure shared, not rebuilt) and its
/// own after them, and finds the nearer of the two hits. The sensors build the static scene
/// once and layer the arm and the moving obstacles of each frame over it.
class RayCaster {
 public:
  /// Builds the acceleration structure. Empty meshes are skipped (they can never be hit).
  explicit RayCaster(const std::vector<TriangleMesh>& meshes);
  /// `meshes` layered over `base` (not null): the same hits as one caster of the base's
  /// meshes followed by `meshes`, up to which of two surfaces at exactly the same distance wins.
  RayCaster(std::shared_ptr<const RayCaster> base, const std::vector<TriangleMesh>& meshes);
  ~RayCaster();
  RayCaster(const RayCaster&) = delete;
  RayCaster& operator=(const RayCaster&) = delete;

  /// First hit along origin + t * direction for t in [t_min, t_max]; `direction` must be unit.
  RayHit cast(const Eigen::Vector3f& origin_W, const Eigen::Vector3f& direction_W, float t_min,
              float t_max) const;
  /// Casts origin + t * directions_W[i] (unit) for t in [t_min, t_max] into hits[i] (resized),
  /// the same hits as cast() for each ray. The sensors use kStream, the fastest here
  /// (bench/micro/perception_bench BM_Sim_RayCast).
  void cast_batch(const Eigen::Vector3f& origin_W, const std::vector<Eigen::Vector3f>& directions_W,
                  float t_min, float t_max, std::vector<RayHit>& hits,
                  RayBatchMode mode = RayBatchMode::kStream) const;
  /// Category of mesh `i` as given ("terrain", "truck", "robot", an obstacle category).
  const std::string& category(int i) const { return categories_[static_cast<size_t>(i)]; }
  int num_meshes() const { return static_cast<int>(categories_.size()); }

 private:
  struct Impl;
  void build(const std::vector<TriangleMesh>& meshes, int first_mesh);
  std::shared_ptr<const RayCaster> base_;
  std::unique_ptr<Impl> impl_;
  std::vector<std::string> categories_;  // the base's first
};

}  // namespace backhoe
