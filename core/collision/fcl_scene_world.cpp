#include "core/collision/fcl_scene_world.h"

#include "core/collision/obstacle_field.h"
#include "core/collision/voxel_map.h"

#include <fcl/fcl.h>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "core/collision/fcl_shape_queries.h"

namespace backhoe {

struct FclSceneWorld::Impl {
  struct EnvObject {
    std::string name;
    std::shared_ptr<fcl::BVHModel<fcl::OBBRSSd>> bvh;
  };
  explicit Impl(const Backhoe& robot) : queries(robot) {}

  std::vector<EnvObject> env;
  std::vector<TriangleMesh> meshes;             // for the obstacle field, voxelised on first use
  collision_internal::FclShapeQueries queries;  // the robot's shapes against env's meshes
};

FclSceneWorld::FclSceneWorld(const Backhoe& robot, const Eigen::Isometry3d& X_WB,
                             const std::vector<TriangleMesh>& meshes)
    : CollisionWorld(robot, X_WB), impl_(std::make_unique<Impl>(robot)) {
  for (const TriangleMesh& mesh : meshes) {
    if (mesh.triangles.empty()) continue;
    Impl::EnvObject obj;
    obj.name = mesh.name;
    obj.bvh = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
    std::vector<fcl::Triangle> triangles;
    triangles.reserve(mesh.triangles.size());
    for (const Eigen::Vector3i& t : mesh.triangles) triangles.emplace_back(t(0), t(1), t(2));
    obj.bvh->beginModel(static_cast<int>(triangles.size()), static_cast<int>(mesh.vertices.size()));
    obj.bvh->addSubModel(mesh.vertices, triangles);
    obj.bvh->endModel();
    obj.bvh->computeLocalAABB();
    impl_->queries.add_obstacle(
        {mesh.name, mesh.category == "terrain", obj.bvh.get(), mesh.bounds()});
    impl_->env.push_back(std::move(obj));
    impl_->meshes.push_back(mesh);
  }
}

FclSceneWorld::FclSceneWorld(const Backhoe& robot, const Scene& scene)
    : FclSceneWorld(robot, scene.robot.X_WB, scene_meshes(scene)) {}

FclSceneWorld::~FclSceneWorld() = default;

std::vector<std::string> FclSceneWorld::object_names() const {
  std::vector<std::string> names;
  for (const auto& obj : impl_->env) names.push_back(obj.name);
  return names;
}

bool FclSceneWorld::do_is_valid(const Eigen::Vector4d& q, const ContactAllowance& allow) const {
  return impl_->queries.is_valid(impl_->queries.shape_poses(robot(), X_WB(), q), allow);
}

void FclSceneWorld::do_check(const Eigen::Vector4d& q, const ContactAllowance& allow,
                             CollisionResult* out) const {
  impl_->queries.check(impl_->queries.shape_poses(robot(), X_WB(), q), allow, out);
}

double FclSceneWorld::do_clearance(const Eigen::Vector4d& q, const ContactAllowance& allow) const {
  return impl_->queries.clearance(impl_->queries.shape_poses(robot(), X_WB(), q), allow);
}

PointProximity FclSceneWorld::do_nearest_obstacle(const Eigen::Vector3d& p_W) const {
  PointProximity out;
  out.distance_m = std::numeric_limits<double>::infinity();
  // A point as a tiny sphere: FCL has no point primitive; 1 micrometre is far below any
  // tolerance we use and keeps the GJK well conditioned.
  constexpr double kPointRadius = 1e-6;
  const fcl::Sphered point(kPointRadius);
  fcl::Transform3d X_WP = fcl::Transform3d::Identity();
  X_WP.translation() = p_W;
  fcl::DistanceRequestd request(true);
  for (const auto& obj : impl_->env) {
    fcl::DistanceResultd result;
    // Mesh first: FCL 0.7 then reports nearest_points[0] on the mesh in W (the sphere's point
    // comes back in the sphere's own frame, a known FCL inconsistency we do not rely on).
    fcl::distance(obj.bvh.get(), fcl::Transform3d::Identity(), &point, X_WP, request, result);
    const double d = std::max(0.0, result.min_distance + kPointRadius);
    if (d < out.distance_m) {
      out.distance_m = d;
      out.nearest_W = result.nearest_points[0];
      out.object = obj.name;
      const Eigen::Vector3d away = p_W - out.nearest_W;
      out.gradient_W =
          away.norm() > 1e-9 ? Eigen::Vector3d(away.normalized()) : Eigen::Vector3d::Zero();
    }
  }
  return out;
}

std::shared_ptr<const ObstacleField> FclSceneWorld::do_make_obstacle_field() const {
  // Voxelised only in the box around the arm's reach sphere, then cropped to the sphere.
  const Eigen::Vector3d c_W = X_WB() * robot().swing_axis_point();
  const Eigen::Vector3d r = Eigen::Vector3d::Constant(robot().max_reach() + kObstacleFieldMargin);
  const Eigen::AlignedBox3d box(c_W - r, c_W + r);
  return std::make_shared<const ObstacleField>(
      crop_to_reach(sampled_voxel_map(impl_->meshes, kObstacleFieldResolution, box), robot(),
                    X_WB(), kObstacleFieldMargin));
}

}  // namespace backhoe
