#pragma once
/// @file
/// Where a dump's soil leaves the bucket and where it lands, predicted from the bucket's geometry
/// alone (the bucket link's collision plates, core/sim/bucket_geometry.h), for any robot and scene:
/// what `backhoe-bench scene check` uses to tell whether a dump puts its load on its target.
///
/// The model, per joint sample along the dump's path (frames as in core/robot/backhoe.h: W world,
/// B base, L the bucket link):
/// - The mouth is an edge of the bucket's convex profile; the soil pours over its lower end (the
///   rim). The soil stands at up to its friction angle atan(`friction`) above the rim, rising into
///   the bucket, so the bucket holds the profile below that line through the rim, times the inner
///   width.
/// - The load starts at `fill_fraction` of the struck volume (at most what the first pose holds);
///   where the held volume drops below the load, the difference pours over that rim, across the
///   inner width. It leaves horizontally, out over the rim, at any speed from 0 (creeping over
///   it) to that of a lossless fall from the held soil's surface to the rim (the bound: the
///   flow loses some of it to friction), and falls ballistically onto what is below it: the
///   truck's bed floor within the bed's outline, else the terrain. Each pour point's landing
///   region is that range of throws, as parcels.
/// It leaves out the bucket's own speed (the path's timing is the planner's) and how soil runs
/// on where it lands; dump_target_verdict() judges the landing points by where soil rests:
/// on a bed floor inside its walls, or on a heap within its radius where the heap is no steeper
/// than the soil's friction angle (steeper, it runs down the flank and off the toe).
#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/robot/backhoe.h"
#include "core/scene/scene.h"

namespace backhoe {

/// One parcel of the load: where it leaves the bucket and where it lands, in W [m].
struct DumpParcel {
  Eigen::Vector3d lip_W = Eigen::Vector3d::Zero();      ///< on the rim it pours over
  Eigen::Vector3d landing_W = Eigen::Vector3d::Zero();  ///< on the bed floor or the terrain
  double fraction = 0.0;                                ///< of the load
  double psi_rad = 0.0;  ///< the bucket angle of the sample it leaves at
  int sample = 0;        ///< index into the path
};

struct DumpLanding {
  std::vector<DumpParcel> parcels;  ///< in the order they leave
  /// Of the load, what the bucket still holds at the path's last sample (a dump that does not
  /// open the bucket far enough keeps it).
  double retained_fraction = 1.0;
  double load_m3 = 0.0;  ///< the load at the path's start [m^3]
  /// Weighted median of the landing points (x, y) and its height, W [m]; the first parcel's
  /// bucket angle [rad]. Zero when nothing pours.
  Eigen::Vector3d median_landing_W = Eigen::Vector3d::Zero();
  double first_pour_psi_rad = 0.0;
};

/// Pours the load along the joint samples `path_q` (the dump phase from its start, dense enough
/// for the pour: a few degrees of psi per sample). fill_fraction: load over the struck volume,
/// (0, 1.2]; friction: the soil's Coulomb coefficient (SoilSettings::friction). Throws
/// RobotModelError when the bucket has no cavity (as the harness does),
/// std::invalid_argument for an empty path or a fill fraction out of range.
DumpLanding predict_dump_landing(const Backhoe& robot, const Scene& scene,
                                 const std::vector<Eigen::Vector4d>& path_q,
                                 double fill_fraction = 0.5, double friction = 0.6);

/// Whether the landing points are on the target, and by how much the median one misses.
struct DumpTargetVerdict {
  std::string target;               ///< "truck 'NAME' bed" or "heap 'NAME'"
  double on_target_fraction = 0.0;  ///< of the load, landing where the target keeps soil
  /// Horizontal distance [m] from the median landing point to the target's centre (the heap's
  /// apex, the bed's centre) and how far it lies outside the target's outline (the heap's radius,
  /// the bed's inner walls; 0 inside it).
  double median_from_center_m = 0.0;
  double median_outside_m = 0.0;
  std::string median;  ///< the median landing point in words, with the numbers
};

/// Judges `landing` against the dump's target: the pile named `pile` (a spoil heap; its footprint
/// where the surface slope is at most atan(friction)), or, when `pile` is empty, the scene's truck
/// (its bed floor inside the walls, less `particle_radius_m`). Throws std::invalid_argument when
/// the scene has no such pile, or no truck for an empty name.
DumpTargetVerdict dump_target_verdict(const Scene& scene, const std::string& pile,
                                      const DumpLanding& landing, double friction = 0.6,
                                      double particle_radius_m = 0.08);

}  // namespace backhoe
