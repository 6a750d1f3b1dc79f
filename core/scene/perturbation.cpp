#include "core/scene/perturbation.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

#include "core/scene/seed.h"

namespace backhoe {
namespace {

void check_knob(const char* what, const PerturbationKnob& k) {
  for (const double v : {k.xy_m, k.yaw_rad, k.height_m}) {
    if (!std::isfinite(v) || v < 0.0) {
      throw std::invalid_argument(std::string("perturbation of ") + what + ": spread " +
                                  std::to_string(v) + " must be finite and >= 0");
    }
  }
}

// One draw with the knob's distribution and spread `a` (half-width or standard deviation).
double draw(std::mt19937_64* rng, PerturbationDistribution d, double a) {
  if (a == 0.0) return 0.0;
  if (d == PerturbationDistribution::kUniform) {
    return std::uniform_real_distribution<double>(-a, a)(*rng);
  }
  const double v = std::normal_distribution<double>(0.0, a)(*rng);
  return std::clamp(v, -3.0 * a, 3.0 * a);
}

Eigen::Isometry3d moved(const Eigen::Isometry3d& X, double dx, double dy, double dyaw) {
  Eigen::Isometry3d out = X;
  out.linear() = Eigen::AngleAxisd(dyaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * X.linear();
  out.translation() += Eigen::Vector3d(dx, dy, 0.0);
  return out;
}

}  // namespace

const char* to_string(PerturbationDistribution d) {
  switch (d) {
    case PerturbationDistribution::kNone:
      return "none";
    case PerturbationDistribution::kUniform:
      return "uniform";
    case PerturbationDistribution::kGaussian:
      return "gaussian";
  }
  return "none";
}

PerturbationDistribution perturbation_distribution_from_string(const std::string& text) {
  if (text == "none") return PerturbationDistribution::kNone;
  if (text == "uniform") return PerturbationDistribution::kUniform;
  if (text == "gaussian") return PerturbationDistribution::kGaussian;
  throw std::invalid_argument("perturbation distribution '" + text +
                              "': expected none, uniform or gaussian");
}

PerturbationSample perturb_scene(Scene* scene, const PerturbationSpec& spec, uint64_t trial_seed) {
  check_knob("truck", spec.truck);
  check_knob("pile", spec.pile);
  check_knob("obstacles", spec.obstacles);
  PerturbationSample sample;
  if (spec.truck.active() && scene->truck) {
    std::mt19937_64 rng(derive_seed(trial_seed, "perturbation/truck"));
    const double dx = draw(&rng, spec.truck.distribution, spec.truck.xy_m);
    const double dy = draw(&rng, spec.truck.distribution, spec.truck.xy_m);
    const double dyaw = draw(&rng, spec.truck.distribution, spec.truck.yaw_rad);
    scene->truck->X_WK = moved(scene->truck->X_WK, dx, dy, dyaw);
    sample.emplace_back("truck dx", dx);
    sample.emplace_back("truck dy", dy);
    sample.emplace_back("truck dyaw", dyaw);
  }
  if (spec.pile.active()) {
    for (Pile& pile : scene->terrain.piles) {
      std::mt19937_64 rng(derive_seed(trial_seed, "perturbation/pile/" + pile.name));
      const double dx = draw(&rng, spec.pile.distribution, spec.pile.xy_m);
      const double dy = draw(&rng, spec.pile.distribution, spec.pile.xy_m);
      double dh = draw(&rng, spec.pile.distribution, spec.pile.height_m);
      dh = std::max(dh, 0.05 - pile.height_m);
      pile.center_xy += Eigen::Vector2d(dx, dy);
      pile.height_m += dh;
      sample.emplace_back("pile " + pile.name + " dx", dx);
      sample.emplace_back("pile " + pile.name + " dy", dy);
      sample.emplace_back("pile " + pile.name + " dheight", dh);
    }
  }
  if (spec.obstacles.active()) {
    for (Obstacle& o : scene->obstacles) {
      std::mt19937_64 rng(derive_seed(trial_seed, "perturbation/obstacle/" + o.name));
      const double dx = draw(&rng, spec.obstacles.distribution, spec.obstacles.xy_m);
      const double dy = draw(&rng, spec.obstacles.distribution, spec.obstacles.xy_m);
      const double dyaw = draw(&rng, spec.obstacles.distribution, spec.obstacles.yaw_rad);
      const Eigen::Vector3d was = o.X_WO.translation();
      o.X_WO = moved(o.X_WO, dx, dy, dyaw);
      if (o.motion) {  // its walk moves and turns with it, about its start
        o.motion->to_W = o.X_WO.translation() +
                         Eigen::AngleAxisd(dyaw, Eigen::Vector3d::UnitZ()) * (o.motion->to_W - was);
      }
      sample.emplace_back("obstacle " + o.name + " dx", dx);
      sample.emplace_back("obstacle " + o.name + " dy", dy);
      sample.emplace_back("obstacle " + o.name + " dyaw", dyaw);
    }
  }
  return sample;
}

}  // namespace backhoe
