#include "core/perception/ray_caster.h"

#include <embree3/rtcore.h>

#include <cmath>
#include <limits>
#include <stdexcept>

namespace backhoe {

struct RayCaster::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::vector<int> mesh_of_geometry;  // Embree geometry id -> mesh index
  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

RayCaster::RayCaster(const std::vector<TriangleMesh>& meshes) : impl_(std::make_unique<Impl>()) {
  // One thread: sensor simulation must not compete with the other benchmark processes, and a
  // single-threaded build is deterministic and comparable across machines.
  impl_->device = rtcNewDevice("threads=1");
  if (!impl_->device) throw std::runtime_error("Embree: rtcNewDevice failed");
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
    impl_->mesh_of_geometry[id] = static_cast<int>(m);
  }
  rtcCommitScene(impl_->scene);
}

RayCaster::~RayCaster() = default;

RayHit RayCaster::cast(const Eigen::Vector3f& origin_W, const Eigen::Vector3f& direction_W,
                       float t_min, float t_max) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh;
  rh.ray.org_x = origin_W.x();
  rh.ray.org_y = origin_W.y();
  rh.ray.org_z = origin_W.z();
  rh.ray.dir_x = direction_W.x();
  rh.ray.dir_y = direction_W.y();
  rh.ray.dir_z = direction_W.z();
  rh.ray.tnear = t_min;
  rh.ray.tfar = t_max;
  rh.ray.time = 0.0f;
  rh.ray.mask = 0xFFFFFFFFu;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &context, &rh);
  RayHit out;
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return out;
  out.hit = true;
  out.distance_m = rh.ray.tfar;
  out.mesh = impl_->mesh_of_geometry[rh.hit.geomID];
  Eigen::Vector3f n(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
  const float len = n.norm();
  if (len > 0.0f) n /= len;
  if (n.dot(direction_W) > 0.0f) n = -n;
  out.normal_W = n;
  return out;
}

}  // namespace backhoe
