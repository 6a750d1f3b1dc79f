#pragma once
/// @file
/// Scene variations in the style of MotionBenchMaker (Chamzas, Quintero-Pena, Kingston, Orthey,
/// Rakita, Gleicher, Toussaint, Kavraki, "MotionBenchMaker: A Tool to Generate and Benchmark
/// Motion Planning Datasets", RA-L 2022, doi:10.1109/LRA.2021.3133603): the truck pose, the pile
/// and the obstacle poses are moved by offsets drawn per trial seed from a uniform or Gaussian
/// distribution. Goals anchored to the truck or the pile move with them; a moving obstacle's
/// walk (its end point) moves and turns with its start pose.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "core/scene/scene.h"

namespace backhoe {

enum class PerturbationDistribution { kNone, kUniform, kGaussian };
const char* to_string(PerturbationDistribution d);
/// "none", "uniform" or "gaussian"; throws std::invalid_argument naming the value otherwise.
PerturbationDistribution perturbation_distribution_from_string(const std::string& text);

/// How one kind of scene element is varied. For kUniform the numbers are half-widths (offset in
/// [-a, a]), for kGaussian standard deviations (offsets clipped at 3 sigma so a sample never
/// lands far outside the stated spread).
struct PerturbationKnob {
  PerturbationDistribution distribution = PerturbationDistribution::kNone;
  double xy_m = 0.0;      ///< offset along world x and y [m]
  double yaw_rad = 0.0;   ///< rotation about world z through the element's origin [rad]
  double height_m = 0.0;  ///< pile height change [m] (piles only; the height stays >= 0.05 m)
  bool active() const { return distribution != PerturbationDistribution::kNone; }
};

struct PerturbationSpec {
  PerturbationKnob truck;
  PerturbationKnob pile;       ///< every pile of the terrain, each with its own draw
  PerturbationKnob obstacles;  ///< every obstacle, each with its own draw
  bool any() const { return truck.active() || pile.active() || obstacles.active(); }
};

/// The sampled values, in draw order, named as OMPL run properties without the type
/// ("truck dx" [m], "truck dyaw" [rad], "pile <name> dheight" [m], "obstacle <name> dy" [m]).
using PerturbationSample = std::vector<std::pair<std::string, double>>;

/// Moves the elements of `scene` by offsets drawn from derive_seed(trial_seed,
/// "perturbation/<element>"), so each element's draw is independent of the others and of the
/// planner's random stream. Returns the sampled values. Throws std::invalid_argument on a
/// negative or non-finite spread.
PerturbationSample perturb_scene(Scene* scene, const PerturbationSpec& spec, uint64_t trial_seed);

}  // namespace backhoe
