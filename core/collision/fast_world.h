#pragma once
/// @file
/// The fast collision backend: the robot as conservative spheres (core/collision/sphere_model.h)
/// against a distance field of the map (core/collision/distance_field.h), in the manner of VAMP
/// (Thomason, Kingston, Kavraki, "Motions in microseconds via vectorized sampling-based
/// planning", ICRA 2024).
///
/// Per configuration: forward kinematics of the four joints in one pass (float link poses), then
/// every shape's sphere tree depth first (core/collision/sphere_model.h): a node certainly free
/// skips its subtree, a leaf not certainly free is a collision and ends the check (early exit).
/// Self collision (non-adjacent links, as FclSceneWorld) tests the shapes' root spheres, then
/// two boxes exactly by separating axes, other shapes by their trees.
///
/// Edges (is_motion_valid) first try certificates: one FK at the middle of the motion (and of
/// its halves), every sphere grown by a bound of how far it can move over the motion (each
/// joint's half range times the chain's offsets from that joint, whatever the configuration);
/// a shape (a pair) free so grown is free in every configuration of the motion, which can
/// clear configurations a point check would reject within its padding (never the reverse).
/// What is left open is checked 8 configurations per call, in bisection order: one FK
/// pass for the 8 (structure of arrays, lane-minor, so every product is a loop over the lanes
/// the compiler vectorises) and one walk of each tree for the packet, descending into a node
/// with the mask of the lanes in which it is not free (as a ray packet does). Consecutive
/// configurations of an edge are close, so the walk costs little more than for one.
///
/// Conservative by construction: every shape's volume is inside its leaves, every voxel's
/// content inside its box, whose distance the field bounds from below, so a configuration
/// FclSceneWorld finds in collision (on the geometry the map was made from) is never reported
/// free. A leaf the one-cell test rejects gets a second chance from the 8 cell centres around
/// it (DistanceField::sphere_free_fine()). The padding (leaf half diagonal, the centre's offset
/// in its cell) costs false positives near surfaces; on the shipped scenes about two thirds of
/// the remaining false positives are the map's own (the voxel boxes touch the robot, the meshes
/// do not: collision_crosscheck splits them). clearance() is a lower bound that saturates at
/// DistanceFieldOptions::max_distance_m.
///
/// The shape that found the last collision is tested first (a move-to-front hint; the answer
/// does not depend on the order).
///
/// Dig allowance: the bucket's spheres are tested against a second field built without the
/// map's terrain-labelled voxels (VoxelMap::terrain); contacts name "terrain" or "map".
#include <memory>
#include <string>

#include "core/collision/collision_world.h"
#include "core/collision/distance_field.h"
#include "core/collision/sphere_model.h"
#include "core/collision/voxel_map.h"

namespace backhoe {

struct FastWorldOptions {
  SphereModelOptions spheres;
  DistanceFieldOptions field;
  /// Edge certificates: 0 none (every configuration checked), 1 the whole motion, 2 the whole
  /// motion then its halves, 4 then quarters... (a power of two; pieces keep 4 configurations).
  /// Off by default: since the field is tighter (exact box distances) they cost more than they
  /// save on the carry's RRTConnect (0.65 against 0.84 ms median CPU, same checks) and on 0.2 rad
  /// edges (3.45 against 4.34 us, bench/micro planning_bench and collision_bench).
  int certificate_pieces = 0;
};

class FastWorld final : public CollisionWorld {
 public:
  /// `robot` must outlive the world. Throws std::invalid_argument for bad options or a map
  /// resolution that is not positive (see DistanceField).
  FastWorld(const Backhoe& robot, const Eigen::Isometry3d& X_WB, const VoxelMap& map,
            const FastWorldOptions& options = {});
  ~FastWorld() override;

  std::string name() const override { return "fast"; }
  const SphereModel& spheres() const;
  const DistanceField& field() const;

 protected:
  bool do_is_valid(const Eigen::Vector4d& q, const ContactAllowance& allow) const override;
  void do_check(const Eigen::Vector4d& q, const ContactAllowance& allow,
                CollisionResult* result) const override;
  double do_clearance(const Eigen::Vector4d& q, const ContactAllowance& allow) const override;
  PointProximity do_nearest_obstacle(const Eigen::Vector3d& p_W) const override;
  bool do_is_motion_valid(const Eigen::Vector4d& q0, const Eigen::Vector4d& q1, int segments,
                          const ContactAllowance& allow) const override;
  /// Shares the checker's own fields (no second distance transform).
  std::shared_ptr<const ObstacleField> do_make_obstacle_field() const override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace backhoe
