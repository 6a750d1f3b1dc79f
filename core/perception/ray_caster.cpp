#include "core/perception/ray_caster.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace backhoe {

struct RayCaster::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::vector<int> mesh_of_geometry;  // Embree geometry id -> mesh index
  bool empty = true;                  // no geometry: nothing to intersect
  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
  /// Casts the rays into this scene only. hits[i] holds the base's answer (or no hit): a ray
  /// that hit already ends there, and hits[i] changes only where this scene has a nearer hit.
  void cast_into(const Eigen::Vector3f& origin_W, const std::vector<Eigen::Vector3f>& directions_W,
                 float t_min, float t_max, std::vector<RayHit>& hits, RayBatchMode mode) const;
};

RayCaster::RayCaster(const std::vector<TriangleMesh>& meshes) : impl_(std::make_unique<Impl>()) {
  // One thread: sensor simulation must not compete with the other benchmark processes, and a
  // single-threaded build is deterministic and comparable across machines.
  impl_->device = rtcNewDevice("threads=1");
  if (!impl_->device) throw std::runtime_error("Embree: rtcNewDevice failed");
  build(meshes, 0);
}

RayCaster::RayCaster(std::shared_ptr<const RayCaster> base, const std::vector<TriangleMesh>& meshes)
    : base_(std::move(base)), impl_(std::make_unique<Impl>()) {
  if (!base_) throw std::invalid_argument("RayCaster: the base caster of a layer is null");
  // The base's device (reference counted): a new device per frame costs more than the layer.
  impl_->device = base_->impl_->device;
  rtcRetainDevice(impl_->device);
  categories_ = base_->categories_;
  build(meshes, base_->num_meshes());
}

void RayCaster::build(const std::vector<TriangleMesh>& meshes, int first_mesh) {
  impl_->scene = rtcNewScene(impl_->device);
  rtcSetSceneBuildQuality(impl_->scene, RTC_BUILD_QUALITY_MEDIUM);
  for (size_t m = 0; m < meshes.size(); ++m) {
    categories_.push_back(meshes[m].category);
    const TriangleMesh& mesh = meshes[m];
    if (mesh.triangles.empty()) continue;
    RTCGeometry geom = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0,
                                                          RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                          mesh.vertices.size()));
    for (size_t i = 0; i < mesh.vertices.size(); ++i) {
      for (int k = 0; k < 3; ++k) v[3 * i + k] = static_cast<float>(mesh.vertices[i][k]);
    }
    auto* t = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0,
                                                             RTC_FORMAT_UINT3, 3 * sizeof(unsigned),
                                                             mesh.triangles.size()));
    for (size_t i = 0; i < mesh.triangles.size(); ++i) {
      for (int k = 0; k < 3; ++k) t[3 * i + k] = static_cast<unsigned>(mesh.triangles[i][k]);
    }
    rtcCommitGeometry(geom);
    const unsigned id = rtcAttachGeometry(impl_->scene, geom);
    rtcReleaseGeometry(geom);
    if (impl_->mesh_of_geometry.size() <= id) impl_->mesh_of_geometry.resize(id + 1, -1);
    impl_->mesh_of_geometry[id] = first_mesh + static_cast<int>(m);
    impl_->empty = false;
  }
  rtcCommitScene(impl_->scene);
}

RayCaster::~RayCaster() = default;

namespace {

// One ray's fields, for a single ray (RTCRayHit, `lane` returns the field) and for a lane of a
// packet (RTCRayHit8, `lane` returns the field's element of that lane).
template <typename RayHitT, typename Lane>
void fill_ray(const Eigen::Vector3f& o, const Eigen::Vector3f& d, float t_min, float t_max,
              RayHitT& rh, Lane lane) {
  lane(rh.ray.org_x) = o.x();
  lane(rh.ray.org_y) = o.y();
  lane(rh.ray.org_z) = o.z();
  lane(rh.ray.dir_x) = d.x();
  lane(rh.ray.dir_y) = d.y();
  lane(rh.ray.dir_z) = d.z();
  lane(rh.ray.tnear) = t_min;
  lane(rh.ray.tfar) = t_max;
  lane(rh.ray.time) = 0.0f;
  lane(rh.ray.mask) = 0xFFFFFFFFu;
  lane(rh.ray.id) = 0;
  lane(rh.ray.flags) = 0;
  lane(rh.hit.geomID) = RTC_INVALID_GEOMETRY_ID;
  lane(rh.hit.primID) = RTC_INVALID_GEOMETRY_ID;
  lane(rh.hit.instID[0]) = RTC_INVALID_GEOMETRY_ID;
}

void fill_ray(const Eigen::Vector3f& o, const Eigen::Vector3f& d, float t_min, float t_max,
              RTCRayHit& rh) {
  fill_ray(
      o, d, t_min, t_max, rh, [](auto& field) -> auto& { return field; });
}

RayHit to_hit(unsigned geom_id, float tfar, float ng_x, float ng_y, float ng_z,
              const Eigen::Vector3f& direction, const std::vector<int>& mesh_of_geometry) {
  RayHit out;
  if (geom_id == RTC_INVALID_GEOMETRY_ID) return out;
  out.hit = true;
  out.distance_m = tfar;
  out.mesh = mesh_of_geometry[geom_id];
  Eigen::Vector3f n(ng_x, ng_y, ng_z);
  const float len = n.norm();
  if (len > 0.0f) n /= len;
  if (n.dot(direction) > 0.0f) n = -n;
  out.normal_W = n;
  return out;
}

}  // namespace

void RayCaster::cast_batch(const Eigen::Vector3f& origin_W,
                           const std::vector<Eigen::Vector3f>& directions_W, float t_min,
                           float t_max, std::vector<RayHit>& hits, RayBatchMode mode) const {
  if (base_) {
    base_->cast_batch(origin_W, directions_W, t_min, t_max, hits, mode);
  } else {
    hits.assign(directions_W.size(), RayHit{});
  }
  if (!impl_->empty) impl_->cast_into(origin_W, directions_W, t_min, t_max, hits, mode);
}

RayHit RayCaster::cast(const Eigen::Vector3f& origin_W, const Eigen::Vector3f& direction_W,
                       float t_min, float t_max) const {
  RayHit best = base_ ? base_->cast(origin_W, direction_W, t_min, t_max) : RayHit{};
  if (impl_->empty) return best;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh;
  fill_ray(origin_W, direction_W, t_min, best.hit ? best.distance_m : t_max, rh);
  rtcIntersect1(impl_->scene, &context, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return best;
  return to_hit(rh.hit.geomID, rh.ray.tfar, rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z, direction_W,
                impl_->mesh_of_geometry);
}

void RayCaster::Impl::cast_into(const Eigen::Vector3f& origin_W,
                                const std::vector<Eigen::Vector3f>& directions_W, float t_min,
                                float t_max, std::vector<RayHit>& hits, RayBatchMode mode) const {
  const size_t n = directions_W.size();
  // Where each ray ends: at t_max, or at the hit it already has (nothing behind it counts).
  auto far = [&](size_t i) { return hits[i].hit ? hits[i].distance_m : t_max; };
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  switch (mode) {
    case RayBatchMode::kSingle:
      for (size_t i = 0; i < n; ++i) {
        RTCRayHit rh;
        fill_ray(origin_W, directions_W[i], t_min, far(i), rh);
        rtcIntersect1(scene, &context, &rh);
        if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
        hits[i] = to_hit(rh.hit.geomID, rh.ray.tfar, rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z,
                         directions_W[i], mesh_of_geometry);
      }
      return;
    case RayBatchMode::kPacket8: {
      context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
      for (size_t i0 = 0; i0 < n; i0 += 8) {
        alignas(32) RTCRayHit8 p;
        alignas(32) int valid[8];
        for (size_t k = 0; k < 8; ++k) {
          const size_t i = std::min(i0 + k, n - 1);
          valid[k] = i0 + k < n ? -1 : 0;
          fill_ray(
              origin_W, directions_W[i], t_min, far(i),
              p, [k](auto& field) -> auto& { return field[k]; });
        }
        rtcIntersect8(valid, scene, &context, &p);
        for (size_t k = 0; k < 8 && i0 + k < n; ++k) {
          if (p.hit.geomID[k] == RTC_INVALID_GEOMETRY_ID) continue;
          hits[i0 + k] = to_hit(p.hit.geomID[k], p.ray.tfar[k], p.hit.Ng_x[k], p.hit.Ng_y[k],
                                p.hit.Ng_z[k], directions_W[i0 + k], mesh_of_geometry);
        }
      }
      return;
    }
    case RayBatchMode::kStream: {
      context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
      // One buffer per thread, reused: a frame casts ~1000 streams.
      thread_local std::vector<RTCRayHit> rays;
      rays.resize(n);
      for (size_t i = 0; i < n; ++i) fill_ray(origin_W, directions_W[i], t_min, far(i), rays[i]);
      rtcIntersect1M(scene, &context, rays.data(), static_cast<unsigned>(n), sizeof(RTCRayHit));
      for (size_t i = 0; i < n; ++i) {
        if (rays[i].hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
        hits[i] = to_hit(rays[i].hit.geomID, rays[i].ray.tfar, rays[i].hit.Ng_x, rays[i].hit.Ng_y,
                         rays[i].hit.Ng_z, directions_W[i], mesh_of_geometry);
      }
      return;
    }
  }
}

}  // namespace backhoe
