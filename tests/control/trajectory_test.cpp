#include "core/control/trajectory.h"
#include "core/io/text.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace backhoe {
namespace {

using ::testing::HasSubstr;

// A known quintic per dimension, with exact derivatives.
struct Quintic {
  Eigen::Matrix<double, 6, 2> c;  // coefficients c(k, d) of t^k
  Eigen::Vector2d y(double t) const { return eval(t, 0); }
  Eigen::Vector2d yd(double t) const { return eval(t, 1); }
  Eigen::Vector2d ydd(double t) const { return eval(t, 2); }
  Eigen::Vector2d eval(double t, int derivative) const {
    Eigen::Vector2d out = Eigen::Vector2d::Zero();
    for (int k = derivative; k < 6; ++k) {
      double factor = 1.0;
      for (int m = 0; m < derivative; ++m) factor *= (k - m);
      out += factor * std::pow(t, k - derivative) * c.row(k).transpose();
    }
    return out;
  }
};

Quintic example_quintic() {
  Quintic q;
  q.c << 0.3, -1.0, 1.2, 0.5, -0.7, 0.25, 0.11, -0.05, -0.03, 0.02, 0.004, -0.001;
  return q;
}

Trajectory sample_exact(const Quintic& poly, const Eigen::VectorXd& ts) {
  Eigen::MatrixXd ys(ts.size(), 2), yds(ts.size(), 2), ydds(ts.size(), 2);
  for (Eigen::Index i = 0; i < ts.size(); ++i) {
    ys.row(i) = poly.y(ts(i)).transpose();
    yds.row(i) = poly.yd(ts(i)).transpose();
    ydds.row(i) = poly.ydd(ts(i)).transpose();
  }
  return Trajectory(ts, ys, yds, ydds);
}

TEST(Trajectory, QuinticHermiteInterpolationIsExactForQuintics) {
  const Quintic poly = example_quintic();
  Eigen::VectorXd ts(4);
  ts << 0.0, 0.7, 1.9, 3.0;  // deliberately non-uniform
  const Trajectory traj = sample_exact(poly, ts);
  for (double t = 0.0; t <= 3.0; t += 0.013) {
    Eigen::VectorXd y, yd, ydd;
    traj.evaluate(t, &y, &yd, &ydd);
    EXPECT_LT((y - poly.y(t)).norm(), 1e-10) << "t=" << t;
    EXPECT_LT((yd - poly.yd(t)).norm(), 1e-9) << "t=" << t;
    EXPECT_LT((ydd - poly.ydd(t)).norm(), 1e-8) << "t=" << t;
  }
}

TEST(Trajectory, FiniteDifferencesAreExactForQuadratics) {
  Eigen::VectorXd ts(7);
  ts << 0.0, 0.1, 0.25, 0.3, 0.6, 0.65, 1.0;
  Eigen::MatrixXd ys(7, 1);
  for (int i = 0; i < 7; ++i) ys(i, 0) = 2.0 - 3.0 * ts(i) + 4.0 * ts(i) * ts(i);
  const Trajectory traj = Trajectory::from_positions(ts, ys);
  for (int i = 0; i < 7; ++i) {
    EXPECT_NEAR(traj.yds()(i, 0), -3.0 + 8.0 * ts(i), 1e-9) << "sample " << i;
    EXPECT_NEAR(traj.ydds()(i, 0), 8.0, 1e-8) << "sample " << i;
  }
}

TEST(Trajectory, FiniteDifferencesConvergeAtSecondOrderOnAQuintic) {
  const Quintic poly = example_quintic();
  double previous_error = 0.0;
  for (int n : {50, 100, 200}) {
    Eigen::VectorXd ts = Eigen::VectorXd::LinSpaced(n + 1, 0.0, 2.0);
    Eigen::MatrixXd ys(n + 1, 2);
    for (int i = 0; i <= n; ++i) ys.row(i) = poly.y(ts(i)).transpose();
    const Trajectory traj = Trajectory::from_positions(ts, ys);
    double error = 0.0;
    for (int i = 1; i < n; ++i) {
      error = std::max(error, (traj.yds().row(i).transpose() - poly.yd(ts(i))).norm());
    }
    if (previous_error > 0.0) {
      EXPECT_NEAR(previous_error / error, 4.0, 0.3) << "n=" << n;
    }
    previous_error = error;
  }
}

TEST(Trajectory, ResampleKeepsEndpointsAndValues) {
  const Quintic poly = example_quintic();
  Eigen::VectorXd ts(3);
  ts << 0.0, 1.0, 2.05;
  const Trajectory traj = sample_exact(poly, ts);
  const Trajectory dense = traj.resample(0.1);
  ASSERT_EQ(dense.size(), 22);
  EXPECT_DOUBLE_EQ(dense.ts()(21), 2.05);
  EXPECT_NEAR(dense.ts()(20), 2.0, 1e-12);
  for (int i = 0; i < dense.size(); ++i) {
    EXPECT_LT((dense.ys().row(i).transpose() - poly.y(dense.ts()(i))).norm(), 1e-10);
  }
  EXPECT_THROW(traj.resample(0.0), TrajectoryError);
}

// The part up to t is the same curve: a cut between samples keeps every value before it (the
// quintic between the last sample and the cut matches the old one's ends), and ends at t.
TEST(Trajectory, UntilKeepsTheCurveUpToTheCut) {
  Eigen::VectorXd ts(5);
  ts << 0.0, 0.4, 1.1, 1.5, 2.0;
  Eigen::MatrixXd ys(5, 2);
  ys << 0.0, 1.0, 0.3, 0.7, -0.2, 0.9, 0.5, 0.1, 0.4, -0.3;
  const Trajectory traj = Trajectory::from_positions(ts, ys);
  const Trajectory cut = traj.until(1.3);
  ASSERT_EQ(cut.size(), 4);
  EXPECT_DOUBLE_EQ(cut.end_time(), 1.3);
  for (double t = 0.0; t <= 1.3; t += 0.01) {
    Eigen::VectorXd a, ad, add, b, bd, bdd;
    traj.evaluate(t, &a, &ad, &add);
    cut.evaluate(t, &b, &bd, &bdd);
    EXPECT_LT((a - b).norm(), 1e-12) << t;
    EXPECT_LT((ad - bd).norm(), 1e-10) << t;
    EXPECT_LT((add - bdd).norm(), 1e-8) << t;
  }
  EXPECT_EQ(traj.until(5.0).size(), traj.size());  // clamped: the whole trajectory
  EXPECT_DOUBLE_EQ(traj.until(5.0).end_time(), 2.0);
  EXPECT_EQ(traj.until(-1.0).size(), 1);
}

TEST(Trajectory, RejectsNonIncreasingTimeAndNaN) {
  Eigen::VectorXd ts(3);
  ts << 0.0, 0.5, 0.5;
  try {
    Trajectory::from_positions(ts, Eigen::MatrixXd::Zero(3, 4));
    FAIL() << "expected TrajectoryError";
  } catch (const TrajectoryError& e) {
    EXPECT_THAT(e.what(), HasSubstr("sample 2"));
    EXPECT_THAT(e.what(), HasSubstr("does not increase"));
  }
  ts << 0.0, 0.5, 1.0;
  Eigen::MatrixXd ys = Eigen::MatrixXd::Zero(3, 4);
  ys(1, 2) = std::nan("");
  EXPECT_THROW(Trajectory::from_positions(ts, ys), TrajectoryError);
  EXPECT_THROW(Trajectory(ts, Eigen::MatrixXd::Zero(2, 4), Eigen::MatrixXd::Zero(3, 4),
                          Eigen::MatrixXd::Zero(3, 4)),
               TrajectoryError);
}

TEST(Trajectory, AppendShiftsTimeAndDropsTheDuplicateJoint) {
  Eigen::VectorXd ts(3);
  ts << 0.0, 1.0, 2.0;
  Eigen::MatrixXd a(3, 1), b(3, 1);
  a << 0.0, 1.0, 2.0;
  b << 2.0, 3.0, 5.0;
  Trajectory first = Trajectory::from_positions(ts, a);
  first.append(Trajectory::from_positions(ts, b));
  ASSERT_EQ(first.size(), 5);
  EXPECT_DOUBLE_EQ(first.end_time(), 4.0);
  EXPECT_DOUBLE_EQ(first.ys()(4, 0), 5.0);
  EXPECT_DOUBLE_EQ(first.path_length(), 5.0);
}

class TrajectoryFiles : public ::testing::Test {
 protected:
  // One folder per test: ctest runs the tests of this fixture in parallel processes.
  std::filesystem::path dir_ =
      std::filesystem::temp_directory_path() /
      ("backhoe_trajectory_test_" +
       std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
  void SetUp() override { std::filesystem::create_directories(dir_); }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& text) {
    const auto path = dir_ / name;
    std::ofstream(path) << text;
    return path.string();
  }
};

TEST_F(TrajectoryFiles, CsvRoundTripIsExact) {
  const Quintic poly = example_quintic();
  Eigen::VectorXd ts = Eigen::VectorXd::LinSpaced(11, 0.0, 1.0);
  const Trajectory traj = sample_exact(poly, ts);
  const std::string path = (dir_ / "traj.csv").string();
  traj.write_csv(path, {"a", "b"});
  const Trajectory back = Trajectory::read_csv(path);
  EXPECT_EQ(back.ts(), traj.ts());
  EXPECT_EQ(back.ys(), traj.ys());
  EXPECT_EQ(back.yds(), traj.yds());
  EXPECT_EQ(back.ydds(), traj.ydds());
}

TEST_F(TrajectoryFiles, CsvWithWindowsLineEndingsAndAByteOrderMarkReadsTheSame) {
  // What a spreadsheet program saves: CRLF line endings and a UTF-8 BOM before the header.
  const Quintic poly = example_quintic();
  const Trajectory traj = sample_exact(poly, Eigen::VectorXd::LinSpaced(11, 0.0, 1.0));
  const std::string path = (dir_ / "traj.csv").string();
  traj.write_csv(path, {"a", "b"});
  std::string text;
  for (const char c : read_text(path)) text += c == '\n' ? std::string("\r\n") : std::string(1, c);
  const Trajectory back = Trajectory::read_csv(write("crlf_bom.csv", "\xEF\xBB\xBF" + text));
  EXPECT_EQ(back.ts(), traj.ts());
  EXPECT_EQ(back.ys(), traj.ys());
  EXPECT_EQ(back.yds(), traj.yds());
  EXPECT_EQ(back.ydds(), traj.ydds());
}

TEST_F(TrajectoryFiles, CsvIsWrittenWholeOrNotAtAll) {
  const Trajectory traj = sample_exact(example_quintic(), Eigen::VectorXd::LinSpaced(5, 0.0, 1.0));
  const std::string path = (dir_ / "whole.csv").string();
  traj.write_csv(path, {"a", "b"});
  std::ifstream in(path);
  std::ostringstream text;
  text << in.rdbuf();
  EXPECT_EQ(text.str(), traj.to_csv({"a", "b"}));
  // Into a folder that does not exist: an error naming the file, and nothing written.
  const std::string missing = (dir_ / "no_such_folder" / "t.csv").string();
  try {
    traj.write_csv(missing, {"a", "b"});
    FAIL() << "no error";
  } catch (const TrajectoryError& e) {
    EXPECT_NE(std::string(e.what()).find(missing), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(dir_ / "no_such_folder"));
  EXPECT_THROW(traj.to_csv({"a"}), TrajectoryError);
}

TEST_F(TrajectoryFiles, CsvWithPositionsOnlyIsDifferentiated) {
  const std::string path =
      write("pos.csv", "t,swing,boom,stick,bucket\n0,0,0,0,0\n1,1,0,0,0\n2,4,0,0,0\n");
  const Trajectory traj = Trajectory::read_csv(path);
  ASSERT_EQ(traj.dims(), 4);
  EXPECT_NEAR(traj.yds()(1, 0), 2.0, 1e-12);
  EXPECT_NEAR(traj.ydds()(1, 0), 2.0, 1e-12);
}

TEST_F(TrajectoryFiles, CsvErrorsNameFileRowAndValue) {
  struct Case {
    std::string text, expected_row, expected_detail;
  };
  const std::vector<Case> cases = {
      {"t,a\n0,1\n1,nan\n", ":3:", "'nan' is not a finite number"},
      {"t,a\n0,1\n1,2,3\n", ":3:", "3 columns, expected 2"},
      {"t,a\n0,1\n0,2\n", ":3:", "does not increase"},
      {"time,a\n0,1\n", ":1:", "expected 't'"},
      {"t,a\n0,abc\n", ":2:", "'abc'"},
  };
  for (size_t i = 0; i < cases.size(); ++i) {
    const std::string path = write("bad" + std::to_string(i) + ".csv", cases[i].text);
    try {
      Trajectory::read_csv(path);
      ADD_FAILURE() << "case " << i << " did not throw";
    } catch (const TrajectoryError& e) {
      EXPECT_THAT(e.what(), HasSubstr("bad" + std::to_string(i) + ".csv" + cases[i].expected_row));
      EXPECT_THAT(e.what(), HasSubstr(cases[i].expected_detail));
    }
  }
}

TEST(TrajectoryJson, RoundTripAndErrors) {
  const Quintic poly = example_quintic();
  const Trajectory traj = sample_exact(poly, Eigen::VectorXd::LinSpaced(5, 0.0, 1.0));
  const Trajectory back = Trajectory::from_json(traj.to_json(), "mem");
  EXPECT_EQ(back.ys(), traj.ys());
  EXPECT_EQ(back.ts(), traj.ts());
  try {
    Trajectory::from_json(R"({"space":"joint","t":[0,1],"y":[[0]],"yd":[[0],[0]],"ydd":[[0],[0]]})",
                          "bad.json");
    FAIL();
  } catch (const TrajectoryError& e) {
    EXPECT_THAT(e.what(), HasSubstr("bad.json"));
    EXPECT_THAT(e.what(), HasSubstr("'y' has 1 rows, expected 2"));
  }
  EXPECT_THROW(Trajectory::from_json("{", "x.json"), TrajectoryError);
  EXPECT_THROW(Trajectory::from_json(R"({"space":"polar"})", "x.json"), TrajectoryError);
}

TEST(MinimumJerk, BoundaryConditionsAndSymmetry) {
  Eigen::VectorXd y0(2), y1(2), y, yd, ydd;
  y0 << 0.0, 1.0;
  y1 << 2.0, -1.0;
  minimum_jerk(y0, y1, 2.0, 0.0, &y, &yd, &ydd);
  EXPECT_EQ(y, y0);
  EXPECT_EQ(yd.norm(), 0.0);
  minimum_jerk(y0, y1, 2.0, 2.0, &y, &yd, &ydd);
  EXPECT_LT((y - y1).norm(), 1e-15);
  minimum_jerk(y0, y1, 2.0, 1.0, &y, &yd, &ydd);
  EXPECT_LT((y - 0.5 * (y0 + y1)).norm(), 1e-15);
  // Peak speed of minimum jerk is 1.875 times the mean speed, at mid-time.
  EXPECT_NEAR(yd(0), 1.875 * 2.0 / 2.0, 1e-12);
  EXPECT_NEAR(ydd(0), 0.0, 1e-12);
}

}  // namespace
}  // namespace backhoe
