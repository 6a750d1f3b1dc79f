// Injected sensor faults (issue 10): a dead laser, a black stereo image, bursts of NaN ranges,
// range noise and spurious or non-finite returns. The pipeline degrades (a smaller map, a warning
// in its result) and never throws or crashes.
#include "core/perception/faults.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstring>

#include "core/perception/pipeline.h"
#include "core/perception/sensors.h"

namespace backhoe {
namespace {

using ::testing::Contains;
using ::testing::HasSubstr;

struct Fixture {
  Scene scene = load_scene(std::string(BACKHOE_SCENES_DIR) + "/truck_loading.yaml");
  Backhoe robot = Backhoe::from_urdf_file(scene.robot.urdf_path);
  SensorFrame frame;
  size_t healthy_voxels = 0;
  Fixture() {
    set_stereo_threads(1);
    frame = SensorSimulator(scene, robot).simulate(scene.robot.initial_q, 3);
    PerceptionPipeline pipeline(robot, scene.robot.X_WB);
    const FrameResult r = pipeline.process(frame);
    EXPECT_TRUE(r.warnings.empty()) << r.warnings.front();
    healthy_voxels = pipeline.map().occupied_keys().size();
  }
};
const Fixture& fx() {
  static const Fixture f;
  return f;
}

struct Outcome {
  FrameResult result;
  size_t voxels = 0;
};

Outcome run(const SensorFaults& faults, uint64_t seed = 11) {
  SensorFrame frame = fx().frame;
  inject_faults(frame, faults, seed);
  PerceptionPipeline pipeline(fx().robot, fx().scene.robot.X_WB);
  Outcome o;
  o.result = pipeline.process(frame);
  o.voxels = pipeline.map().occupied_keys().size();
  for (const SensorCloud& c : o.result.filtered) {
    for (const Eigen::Vector3f& p : c.points_W) EXPECT_TRUE(p.allFinite());
  }
  return o;
}

const SensorReport& report(const FrameResult& r, const std::string& sensor) {
  for (const SensorReport& s : r.sensors) {
    if (s.sensor == sensor) return s;
  }
  ADD_FAILURE() << "no report for " << sensor;
  return r.sensors.front();
}

TEST(Faults, ADeadLaserGivesASmallerMapAndAWarning) {
  SensorFaults f;
  f.dead_lasers = {"laser_left"};
  const Outcome o = run(f);
  EXPECT_THAT(o.result.warnings, Contains(HasSubstr("sensor 'laser_left' returned no points")));
  EXPECT_EQ(report(o.result, "laser_left").returns, 0u);
  EXPECT_GT(report(o.result, "laser_right").points, 1000u);
  EXPECT_LT(o.voxels, fx().healthy_voxels);
  EXPECT_GT(o.voxels, fx().healthy_voxels / 4);
}

TEST(Faults, ABlackStereoImageGivesASmallerMapAndAWarning) {
  SensorFaults f;
  f.black_stereo = true;
  const Outcome o = run(f);
  EXPECT_THAT(o.result.warnings, Contains(HasSubstr("the left image has no contrast")));
  EXPECT_THAT(o.result.warnings, Contains(HasSubstr("sensor 'stereo' returned no points")));
  EXPECT_EQ(report(o.result, "stereo").points, 0u);
  EXPECT_LT(o.voxels, fx().healthy_voxels);
  EXPECT_GT(o.voxels, 0u);
}

TEST(Faults, BurstsOfNanRangesGiveASmallerMapAndAWarning) {
  SensorFaults f;
  f.nan_burst_fraction = 0.5;
  const Outcome o = run(f);
  EXPECT_THAT(o.result.warnings, Contains(HasSubstr("laser 'laser_left': only")));
  EXPECT_THAT(o.result.warnings, Contains(HasSubstr("laser 'laser_right': only")));
  const Outcome healthy = run({});
  EXPECT_LT(report(o.result, "laser_left").returns,
            0.6 * static_cast<double>(report(healthy.result, "laser_left").returns));
  EXPECT_LT(o.voxels, fx().healthy_voxels);
  EXPECT_GT(o.voxels, 0u);
}

TEST(Faults, RangeNoiseIsReportedAndSurvived) {
  SensorFaults f;
  f.range_noise_std_m = 0.3;
  const Outcome o = run(f);
  EXPECT_THAT(o.result.warnings, Contains(HasSubstr("the shadow filter removed")));
  EXPECT_GT(o.voxels, 0u);
}

TEST(Faults, SpuriousAndNonFiniteReturnsAreDroppedWithAWarning) {
  SensorFaults f;
  f.outlier_fraction = 0.2;
  f.image_noise_std = 20.0;
  const Outcome o = run(f);
  EXPECT_THAT(o.result.warnings,
              Contains(HasSubstr("not finite or outside [0.5, 40] m were dropped")));
  EXPECT_GT(report(o.result, "laser_left").dropped, 0u);
  EXPECT_GT(o.voxels, 0u);
}

TEST(Faults, EverySensorDeadLeavesTheMapUnchanged) {
  SensorFaults f;
  f.dead_lasers = {"laser_left", "laser_right"};
  f.black_stereo = true;
  const Outcome o = run(f);
  EXPECT_THAT(o.result.warnings, Contains(HasSubstr("no sensor returned any point")));
  EXPECT_EQ(o.voxels, 0u);
}

TEST(Faults, MalformedFramesAreSkippedWithAWarning) {
  SensorFrame frame = fx().frame;
  frame.stereo->right.pixels.resize(100);
  frame.scans[0].ranges.resize(10);
  PerceptionPipeline pipeline(fx().robot, fx().scene.robot.X_WB);
  FrameResult r = pipeline.process(frame);
  EXPECT_THAT(r.warnings, Contains(HasSubstr("stereo pair skipped")));
  EXPECT_THAT(r.warnings, Contains(HasSubstr("10 ranges for 32 x 360 beams: scan skipped")));
  EXPECT_GT(pipeline.map().occupied_keys().size(), 0u);  // the other laser still counts

  frame = fx().frame;
  frame.q[1] = std::nan("");
  PerceptionPipeline fresh(fx().robot, fx().scene.robot.X_WB);
  r = fresh.process(frame);
  EXPECT_THAT(r.warnings, Contains(HasSubstr("is not finite: frame skipped")));
  EXPECT_EQ(fresh.map().num_leaf_nodes(), 0u);
}

TEST(Faults, InjectionIsDeterministicAndChecksItsArguments) {
  SensorFaults f;
  f.nan_burst_fraction = 0.2;
  f.range_noise_std_m = 0.05;
  f.outlier_fraction = 0.01;
  f.image_noise_std = 5.0;
  SensorFrame a = fx().frame, b = fx().frame, c = fx().frame;
  inject_faults(a, f, 5);
  inject_faults(b, f, 5);
  inject_faults(c, f, 6);
  for (size_t i = 0; i < a.scans.size(); ++i) {
    // NaN != NaN: compare bit patterns.
    EXPECT_EQ(0, std::memcmp(a.scans[i].ranges.data(), b.scans[i].ranges.data(),
                             a.scans[i].ranges.size() * sizeof(float)));
    EXPECT_NE(0, std::memcmp(a.scans[i].ranges.data(), c.scans[i].ranges.data(),
                             a.scans[i].ranges.size() * sizeof(float)));
  }
  EXPECT_EQ(a.stereo->left.pixels, b.stereo->left.pixels);
  EXPECT_NE(a.stereo->left.pixels, c.stereo->left.pixels);

  SensorFrame frame = fx().frame;
  SensorFaults bad;
  bad.nan_burst_fraction = 1.5;
  EXPECT_THAT([&] { inject_faults(frame, bad, 1); },
              testing::ThrowsMessage<std::invalid_argument>(HasSubstr("nan_burst_fraction = 1.5")));
  bad = {};
  bad.dead_lasers = {"laser_top"};
  EXPECT_THAT([&] { inject_faults(frame, bad, 1); },
              testing::ThrowsMessage<std::invalid_argument>(HasSubstr("'laser_top'")));
  bad = {};
  bad.range_noise_std_m = -1.0;
  EXPECT_THAT([&] { inject_faults(frame, bad, 1); },
              testing::ThrowsMessage<std::invalid_argument>(HasSubstr("range_noise_std_m = -1")));
}

}  // namespace
}  // namespace backhoe
