// The primitive alone: learning, reproduction, generalisation, the degenerate goal == start case
// and the skill file format.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <nlohmann/json.hpp>
#include <tuple>
#include <utility>
#include <vector>

#include "planners/dmp/dmp.h"

namespace backhoe {
namespace {

using ::testing::HasSubstr;

// A 4-D demonstration: minimum-jerk from x0 to g plus a bump 16 u^2 (1 - u)^2 of `bump`
// (so it is not a straight line), sampled every dt over T seconds.
Trajectory demo(const Eigen::Vector4d& x0, const Eigen::Vector4d& g, const Eigen::Vector4d& bump,
                double T = 4.0, double dt = 0.004) {
  const int n = static_cast<int>(std::round(T / dt)) + 1;
  Eigen::VectorXd ts(n);
  Eigen::MatrixXd ys(n, 4);
  for (int i = 0; i < n; ++i) {
    const double t = T * i / (n - 1), u = t / T;
    Eigen::VectorXd y;
    minimum_jerk(x0, g, T, t, &y, nullptr, nullptr);
    ts(i) = t;
    ys.row(i) = (y + bump * 16.0 * u * u * (1 - u) * (1 - u)).transpose();
  }
  return Trajectory::from_positions(ts, ys, Trajectory::Space::kTask);
}

const Eigen::Vector4d kX0(5.0, 0.0, 2.0, 0.3);
const Eigen::Vector4d kG(6.0, -1.5, 1.0, 1.6);
const Eigen::Vector4d kBump(0.3, 0.2, 1.2, -0.4);

// RMS over time of the rollout against the demonstration, per dimension, as a fraction of the
// dimension's amplitude (max - min); the worst dimension.
double relative_rms(const Trajectory& ref, const Trajectory& out) {
  double worst = 0.0;
  for (int d = 0; d < ref.dims(); ++d) {
    double sq = 0.0;
    for (int i = 0; i < ref.size(); ++i) {
      const double e = out.position(ref.ts()(i))(d) - ref.ys()(i, d);
      sq += e * e;
    }
    const double amplitude = ref.ys().col(d).maxCoeff() - ref.ys().col(d).minCoeff();
    worst = std::max(worst, std::sqrt(sq / ref.size()) / amplitude);
  }
  return worst;
}

DmpSkill learn(const Trajectory& d, int num_basis, const std::string& regression = "lwr") {
  DmpLearnSettings s;
  s.meta.num_basis = num_basis;
  s.meta.regression = regression;
  return learn_skill({d}, s, "test");
}

TEST(DmpPrimitive, ReproducesADemonstrationWithin1PercentRms) {
  const Trajectory d = demo(kX0, kG, kBump);
  for (const char* regression : {"lwr", "least_squares"}) {
    const DmpSkill skill = learn(d, std::string(regression) == "lwr" ? 80 : 40, regression);
    const Trajectory out = rollout(skill, kX0, kG, d.duration());
    EXPECT_LT(relative_rms(d, out), 0.01) << regression;
  }
}

TEST(DmpPrimitive, ReproductionErrorFallsWithTheNumberOfBasisFunctions) {
  const Trajectory d = demo(kX0, kG, kBump);
  std::cout << "| basis functions | RMS / amplitude (lwr) | RMS / amplitude (least squares) |\n"
               "|---|---|---|\n";
  double previous = 1e9;
  for (int n : {5, 10, 20, 40, 80}) {
    const double lwr = relative_rms(d, rollout(learn(d, n), kX0, kG, d.duration()));
    const double ls = relative_rms(d, rollout(learn(d, n, "least_squares"), kX0, kG, d.duration()));
    std::cout << "| " << n << " | " << lwr << " | " << ls << " |\n";
    EXPECT_LT(lwr, previous * 1.05) << n;
    previous = lwr;
  }
  EXPECT_LT(previous, 0.005);
}

TEST(DmpPrimitive, AMovedGoalIsReachedWithin1Millimetre) {
  const Trajectory d = demo(kX0, kG, kBump);
  const DmpSkill skill = learn(d, 40);
  const Eigen::Vector4d moved = kG + Eigen::Vector4d(0.5, -0.3, 0.4, 0.2);
  const Trajectory out =
      rollout(skill, kX0 + Eigen::Vector4d(0.2, 0.1, 0, 0), moved, d.duration(), 1e-3, 3.0, 1e-5);
  const Eigen::Vector4d end = out.ys().row(out.size() - 1).transpose();
  std::cout << "goal error for a moved goal: " << (end - moved).head<3>().norm() * 1e3 << " mm, "
            << std::abs(end(3) - moved(3)) << " rad\n";
  EXPECT_LT((end - moved).head<3>().norm(), 1e-3);
  EXPECT_LT(std::abs(end(3) - moved(3)), 1e-3);
  // Shape similarity: correlation of the velocity profiles with the demonstration's.
  double worst = 1.0;
  for (int k = 0; k < 4; ++k) {
    Eigen::VectorXd a(d.size()), b(d.size());
    for (int i = 0; i < d.size(); ++i) {
      a(i) = d.yds()(i, k);
      Eigen::VectorXd yd;
      Eigen::VectorXd y;
      out.evaluate(d.ts()(i), &y, &yd);
      b(i) = yd(k);
    }
    a.array() -= a.mean();
    b.array() -= b.mean();
    worst = std::min(worst, a.dot(b) / (a.norm() * b.norm()));
  }
  std::cout << "shape similarity (worst velocity correlation) for the moved goal: " << worst
            << "\n";
  EXPECT_GT(worst, 0.8);
}

// An independent rollout of the learned skill, written from the equations of Pastor et al. 2009
// in the form movement_primitives uses (physical time, scaled velocity z = tau dy/dt):
//   tau dz/dt = K (g - y) - D z - K (g - y0) s + K f(s),  tau dy/dt = z,  s = exp(-alpha t / tau),
//   f(s) = s sum_i psi_i(s) w_i / sum_i psi_i(s),  psi_i(s) = exp(-h_i (s - c_i)^2),
// integrated either by semi-implicit Euler (the scheme of DmpIntegrator, so the two agree to
// rounding) or by classical Runge-Kutta 4 (another scheme: agreement within the Euler error).
struct ReferenceDmp {
  const DmpSkill& skill;
  Eigen::Vector4d y0, g;
  double tau;
  Eigen::Vector4d forcing(double t) const {
    const double s = std::exp(-skill.canonical.alpha * t / tau);
    Eigen::Vector4d num = Eigen::Vector4d::Zero();
    double den = 0.0;
    for (Eigen::Index i = 0; i < skill.model.centers.size(); ++i) {
      const double psi = std::exp(-skill.model.widths(i) * (s - skill.model.centers(i)) *
                                  (s - skill.model.centers(i)));
      num += psi * skill.model.weights.row(i).transpose().head<4>();
      den += psi;
    }
    return den > 1e-300 ? Eigen::Vector4d(s * num / den) : Eigen::Vector4d::Zero();
  }
  // d/dt of (y, z).
  std::pair<Eigen::Vector4d, Eigen::Vector4d> derivative(double t, const Eigen::Vector4d& y,
                                                         const Eigen::Vector4d& z) const {
    const double K = skill.stiffness, D = skill.damping;
    const double s = std::exp(-skill.canonical.alpha * t / tau);
    const Eigen::Vector4d zd = (K * (g - y) - D * z - K * (g - y0) * s + K * forcing(t)) / tau;
    return {z / tau, zd};
  }
  std::vector<Eigen::Vector4d> euler(double dt, int steps) const {
    std::vector<Eigen::Vector4d> out{y0};
    Eigen::Vector4d y = y0, z = Eigen::Vector4d::Zero();
    for (int k = 0; k < steps; ++k) {
      z += dt * derivative(k * dt, y, z).second;
      y += dt / tau * z;
      out.push_back(y);
    }
    return out;
  }
  std::vector<Eigen::Vector4d> rk4(double dt, int steps) const {
    std::vector<Eigen::Vector4d> out{y0};
    Eigen::Vector4d y = y0, z = Eigen::Vector4d::Zero();
    for (int k = 0; k < steps; ++k) {
      const double t = k * dt;
      const auto [a1, b1] = derivative(t, y, z);
      const auto [a2, b2] = derivative(t + dt / 2, y + dt / 2 * a1, z + dt / 2 * b1);
      const auto [a3, b3] = derivative(t + dt / 2, y + dt / 2 * a2, z + dt / 2 * b2);
      const auto [a4, b4] = derivative(t + dt, y + dt * a3, z + dt * b3);
      y += dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4);
      z += dt / 6 * (b1 + 2 * b2 + 2 * b3 + b4);
      out.push_back(y);
    }
    return out;
  }
};

TEST(DmpPrimitive, RolloutsMatchAnIndependentPastor2009Implementation) {
  const Trajectory d = demo(kX0, kG, kBump);
  for (const char* regression : {"lwr", "least_squares"}) {
    const DmpSkill skill = learn(d, 40, regression);
    // The demonstrated start and goal, then a moved start and goal with another duration.
    const std::vector<std::tuple<Eigen::Vector4d, Eigen::Vector4d, double>> cases = {
        {kX0, kG, d.duration()},
        {kX0 + Eigen::Vector4d(0.2, 0.1, 0, 0), kG + Eigen::Vector4d(0.5, -0.3, 0.4, 0.2), 6.5}};
    for (const auto& [x0, g, tau] : cases) {
      const double dt = 1e-3;
      const int steps = static_cast<int>(std::round(1.5 * tau / dt));
      const ReferenceDmp ref{skill, x0, g, tau};
      DmpIntegrator ours(skill, x0, g, tau);
      const std::vector<Eigen::Vector4d> euler = ref.euler(dt, steps);
      double same_scheme = 0.0;
      for (int k = 0; k < steps; ++k) {
        ours.step(dt);
        same_scheme = std::max(same_scheme, (ours.x() - euler[k + 1]).cwiseAbs().maxCoeff());
      }
      EXPECT_LT(same_scheme, 1e-10) << regression << ", tau " << tau;
      // Another integrator of the same equations: both converge to one solution.
      const double fine = 1e-4;
      const int fine_steps = static_cast<int>(std::round(1.5 * tau / fine));
      const std::vector<Eigen::Vector4d> rk = ref.rk4(fine, fine_steps);
      DmpIntegrator fine_ours(skill, x0, g, tau);
      double other_scheme = 0.0;
      for (int k = 0; k < fine_steps; ++k) {
        fine_ours.step(fine);
        other_scheme = std::max(other_scheme, (fine_ours.x() - rk[k + 1]).cwiseAbs().maxCoeff());
      }
      std::cout << regression << ", tau " << tau << " s: against the reference's Euler "
                << same_scheme << ", against its RK4 " << other_scheme << "\n";
      EXPECT_LT(other_scheme, 5e-4) << regression << ", tau " << tau;
    }
  }
}

TEST(DmpPrimitive, DoublingTauDoublesTheDuration) {
  const Trajectory d = demo(kX0, kG, kBump);
  const DmpSkill skill = learn(d, 30);
  const Trajectory a = rollout(skill, kX0, kG, 3.0, 1e-3, 3.0, 1e-5);
  const Trajectory b = rollout(skill, kX0, kG, 6.0, 1e-3, 3.0, 1e-5);
  EXPECT_NEAR(b.duration() / a.duration(), 2.0, 0.02);
  // And the same path: the slow one at 2t is where the fast one is at t.
  for (double t : {0.5, 1.0, 2.0, 2.9}) {
    EXPECT_LT((b.position(2 * t) - a.position(t)).norm(), 2e-3) << t;
  }
}

TEST(DmpPrimitive, GoalEqualToStartKeepsTheShape) {
  // A closed motion (out and back): the Ijspeert formulation scales f by (g - x0) = 0 and
  // loses it; this one reproduces it, and translates it to a new start.
  const Eigen::Vector4d x0(5, 0, 2, 0.5);
  const Trajectory d = demo(x0, x0, kBump);
  const DmpSkill skill = learn(d, 80);
  const Trajectory out = rollout(skill, x0, x0, d.duration());
  EXPECT_TRUE(out.ys().allFinite());
  EXPECT_LT(relative_rms(d, out), 0.01);
  const Eigen::Vector4d shift(0.5, 0.3, -0.2, 0.1);
  const Trajectory moved = rollout(skill, x0 + shift, x0 + shift, d.duration());
  for (double t : {1.0, 2.0, 3.0}) {
    EXPECT_LT((moved.position(t) - out.position(t) - shift).norm(), 1e-6) << t;
  }
}

TEST(DmpPrimitive, SeveralDemonstrationsAreFittedTogether) {
  const Trajectory a = demo(kX0, kG, kBump, 4.0);
  const Trajectory b = demo(kX0, kG, kBump * 1.1, 5.0);
  DmpLearnSettings s;
  s.meta.num_basis = 40;
  const DmpSkill skill = learn_skill({a, b}, s, "two");
  EXPECT_NEAR(skill.tau_s, 4.5, 1e-9);
  const Trajectory out = rollout(skill, kX0, kG, 4.0);
  // Between the two: closer to either than they are to each other.
  EXPECT_LT(relative_rms(a, out), 0.06);
  EXPECT_GT(relative_rms(a, out), 0.001);
}

TEST(DmpSkillFile, RoundTripsThroughJson) {
  const DmpSkill skill = learn(demo(kX0, kG, kBump), 25, "least_squares");
  DmpSkill named = skill;
  named.kind = "carry";
  named.dimensions = {"r", "theta", "z", "psi"};
  named.units = {"m", "rad", "m", "rad"};
  named.demonstrations = {"a.csv", "b.csv"};
  const std::string path = ::testing::TempDir() + "/skill.json";
  named.save(path);
  const DmpSkill back = DmpSkill::load(path);
  EXPECT_EQ(back.name, named.name);
  EXPECT_EQ(back.kind, "carry");
  EXPECT_EQ(back.demonstrations, named.demonstrations);
  EXPECT_EQ(back.units, named.units);
  EXPECT_EQ(back.meta.regression, "least_squares");
  EXPECT_EQ(back.meta.num_basis, 25);
  EXPECT_DOUBLE_EQ(back.tau_s, named.tau_s);
  EXPECT_EQ(back.model.weights, named.model.weights);
  EXPECT_EQ(back.model.centers, named.model.centers);
  EXPECT_EQ(back.model.widths, named.model.widths);
  EXPECT_EQ(rollout(back, kX0, kG, 4.0).ys(), rollout(named, kX0, kG, 4.0).ys());
  // A changed weight gives a different rollout (the file is what is used).
  nlohmann::json j = nlohmann::json::parse(named.to_json());
  j["weights"][3][2] = j["weights"][3][2].get<double>() + 0.5;
  const DmpSkill mutated = DmpSkill::from_json(j.dump(), "mutated.json");
  EXPECT_NE(rollout(mutated, kX0, kG, 4.0).ys(), rollout(named, kX0, kG, 4.0).ys());
}

TEST(DmpSkillFile, WrongVersionAndMissingKeysAreClearErrors) {
  const DmpSkill skill = learn(demo(kX0, kG, kBump), 10);
  nlohmann::json j = nlohmann::json::parse(skill.to_json());
  const auto expect_error = [](const nlohmann::json& doc, const std::string& detail) {
    try {
      DmpSkill::from_json(doc.dump(), "skills/dig.json");
      ADD_FAILURE() << "accepted: " << detail;
    } catch (const SkillError& e) {
      EXPECT_THAT(e.what(), HasSubstr("skills/dig.json"));
      EXPECT_THAT(e.what(), HasSubstr(detail));
    }
  };
  nlohmann::json wrong = j;
  wrong["version"] = 2;
  expect_error(wrong, "key 'version': 2, expected 1");
  for (const char* key : {"weights", "centers", "tau_s", "alpha", "demonstrations"}) {
    nlohmann::json missing = j;
    missing.erase(key);
    expect_error(missing, std::string("key '") + key + "': missing");
  }
  nlohmann::json short_rows = j;
  short_rows["weights"].erase(0);
  expect_error(short_rows, "key 'weights'");
  try {
    DmpSkill::load("/no/such/skill.json");
    FAIL();
  } catch (const SkillError& e) {
    EXPECT_THAT(e.what(), HasSubstr("/no/such/skill.json"));
  }
}

}  // namespace
}  // namespace backhoe
