// MotionBenchMaker-style scene perturbations: seeded, independent per element, within spread.
#include "core/scene/perturbation.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "core/scene/scene.h"

namespace backhoe {
namespace {

using ::testing::HasSubstr;

Scene truck_loading() {
  return load_scene(std::string(BACKHOE_SCENES_DIR) + "/truck_loading.yaml");
}

PerturbationSpec spec(PerturbationDistribution d) {
  PerturbationSpec s;
  s.truck = {d, 0.2, 0.05, 0.0};
  s.pile = {d, 0.3, 0.0, 0.1};
  s.obstacles = {d, 0.1, 0.1, 0.0};
  return s;
}

TEST(Perturbation, SameSeedSameSceneOtherSeedOtherScene) {
  Scene a = truck_loading(), b = truck_loading(), c = truck_loading();
  const auto sa = perturb_scene(&a, spec(PerturbationDistribution::kGaussian), 7);
  const auto sb = perturb_scene(&b, spec(PerturbationDistribution::kGaussian), 7);
  const auto sc = perturb_scene(&c, spec(PerturbationDistribution::kGaussian), 8);
  EXPECT_EQ(sa, sb);
  EXPECT_NE(sa, sc);
  EXPECT_TRUE(a.truck->X_WK.isApprox(b.truck->X_WK));
  EXPECT_FALSE(a.truck->X_WK.isApprox(c.truck->X_WK));
}

TEST(Perturbation, UniformStaysWithinHalfWidthAndMovesTheElements) {
  const Scene original = truck_loading();
  for (uint64_t seed = 1; seed <= 50; ++seed) {
    Scene s = truck_loading();
    const auto sample = perturb_scene(&s, spec(PerturbationDistribution::kUniform), seed);
    for (const auto& [name, v] : sample) {
      const double bound = name.rfind("truck dyaw", 0) == 0            ? 0.05
                           : name.find("dheight") != std::string::npos ? 0.1
                           : name.rfind("truck", 0) == 0               ? 0.2
                           : name.rfind("pile", 0) == 0                ? 0.3
                           : name.find("dyaw") != std::string::npos    ? 0.1
                                                                       : 0.1;
      EXPECT_LE(std::abs(v), bound + 1e-12) << name;
    }
    const Eigen::Vector3d moved = s.truck->X_WK.translation() - original.truck->X_WK.translation();
    EXPECT_NEAR(moved.x(), sample.at(0).second, 1e-12);
    EXPECT_NEAR(moved.y(), sample.at(1).second, 1e-12);
    EXPECT_NEAR(s.terrain.piles[0].center_xy.x() - original.terrain.piles[0].center_xy.x(),
                sample.at(3).second, 1e-12);
  }
}

TEST(Perturbation, GoalsAnchoredToTheTruckMoveWithIt) {
  const Scene original = truck_loading();
  Scene s = truck_loading();
  PerturbationSpec only_truck;
  only_truck.truck = {PerturbationDistribution::kUniform, 0.3, 0.0, 0.0};
  const auto sample = perturb_scene(&s, only_truck, 3);
  ASSERT_EQ(sample.size(), 3u);
  const Eigen::Vector3d d =
      s.anchor_point("truck.bed_center") - original.anchor_point("truck.bed_center");
  EXPECT_NEAR(d.x(), sample[0].second, 1e-9);
  EXPECT_NEAR(d.y(), sample[1].second, 1e-9);
}

TEST(Perturbation, NoneLeavesTheSceneAndBadSpreadThrows) {
  Scene s = truck_loading();
  EXPECT_TRUE(perturb_scene(&s, PerturbationSpec{}, 1).empty());
  EXPECT_TRUE(s.truck->X_WK.isApprox(truck_loading().truck->X_WK));
  PerturbationSpec bad;
  bad.pile = {PerturbationDistribution::kGaussian, -1.0, 0.0, 0.0};
  EXPECT_THAT([&] { perturb_scene(&s, bad, 1); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("pile")));
  EXPECT_THAT([] { perturbation_distribution_from_string("normal"); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("'normal'")));
}

}  // namespace
}  // namespace backhoe
