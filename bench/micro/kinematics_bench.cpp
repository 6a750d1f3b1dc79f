// Forward and inverse kinematics of the shipped excavator. Baseline in the same run: a
// damped-least-squares numerical IK on the same poses (what a generic arm library would do),
// so the closed form's advantage is a ratio on this machine, not an absolute claim.
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "bench/micro/random_configuration.h"
#include "core/robot/backhoe.h"

namespace backhoe {
namespace {

const Backhoe& robot() {
  static const Backhoe r =
      Backhoe::from_urdf_file(std::string(BACKHOE_SCENES_DIR) + "/robots/backhoe.urdf");
  return r;
}

std::vector<Eigen::Vector4d> sample_configurations(int n) {
  std::mt19937_64 rng(5);
  std::vector<Eigen::Vector4d> qs;
  for (int i = 0; i < n; ++i) {
    qs.push_back(random_configuration(robot(), rng));
  }
  return qs;
}

// The task poses of `qs` (what the IK benchmarks solve for).
std::vector<TaskPose> task_poses(const std::vector<Eigen::Vector4d>& qs) {
  std::vector<TaskPose> poses;
  for (const auto& q : qs) poses.push_back(robot().task_pose(q));
  return poses;
}

void BM_ForwardKinematicsAllLinks(benchmark::State& state) {
  const auto qs = sample_configurations(1024);
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(robot().forward_kinematics(qs[i++ & 1023]));
  }
}
BENCHMARK(BM_ForwardKinematicsAllLinks);

void BM_ClosedFormIk(benchmark::State& state) {
  const auto qs = sample_configurations(1024);
  const std::vector<TaskPose> poses = task_poses(qs);
  size_t i = 0;
  for (auto _ : state) {
    const size_t k = i++ & 1023;
    benchmark::DoNotOptimize(robot().inverse_kinematics(poses[k], qs[(k + 1) & 1023]));
  }
}
BENCHMARK(BM_ClosedFormIk);

// Baseline: damped least squares on the task Jacobian from the reference configuration,
// stopped at 1e-9 (the closed form's accuracy) or 100 iterations.
void BM_BaselineDampedLeastSquaresIk(benchmark::State& state) {
  const auto qs = sample_configurations(1024);
  const std::vector<TaskPose> poses = task_poses(qs);
  size_t i = 0;
  int64_t iterations = 0;
  for (auto _ : state) {
    const size_t k = i++ & 1023;
    Eigen::Vector4d q = qs[(k + 1) & 1023];
    for (int it = 0; it < 100; ++it, ++iterations) {
      const TaskPose now = robot().task_pose(q);
      Eigen::Vector4d err;
      err << poses[k].p - now.p, wrap_angle(poses[k].psi - now.psi);
      if (err.norm() < 1e-9) break;
      const Eigen::Matrix4d J = robot().task_jacobian(q);
      q += J.transpose() *
           (J * J.transpose() + 1e-4 * Eigen::Matrix4d::Identity()).ldlt().solve(err);
    }
    benchmark::DoNotOptimize(q);
  }
  state.counters["iterations_per_solve"] =
      benchmark::Counter(static_cast<double>(iterations) / static_cast<double>(state.iterations()));
}
BENCHMARK(BM_BaselineDampedLeastSquaresIk);

}  // namespace
}  // namespace backhoe

BENCHMARK_MAIN();
