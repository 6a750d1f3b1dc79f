// The report's statistics against scipy 1.10's values (Debian's python3-scipy): Wilson intervals
// (binomtest(k, n).proportion_ci(method="wilson")), McNemar's exact test (binomtest on the
// discordant pairs), Wilcoxon's signed-rank test (wilcoxon, exact and mode="approx" with
// correction=True), and the percentile bootstrap of the median.
#include "bench/report/statistics.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <stdexcept>
#include <vector>

namespace backhoe {
namespace {

TEST(ReportStatistics, WilsonIntervalMatchesScipy) {
  struct Case {
    size_t k, n;
    double lo, hi;
  };
  for (const Case& c : {Case{17, 20, 0.6395811352592431, 0.9476312541037835},
                        Case{0, 3, 0.0, 0.5614970317550454}, Case{3, 3, 0.4385029682449546, 1.0},
                        Case{1, 10, 0.017876213095072896, 0.4041500267952385}}) {
    const Interval i = wilson_interval(c.k, c.n);
    EXPECT_NEAR(i.lo, c.lo, 1e-12) << c.k << " of " << c.n;
    EXPECT_NEAR(i.hi, c.hi, 1e-12) << c.k << " of " << c.n;
  }
  EXPECT_THAT([] { wilson_interval(4, 3); },
              testing::ThrowsMessage<std::invalid_argument>(testing::HasSubstr("4 of 3")));
  EXPECT_THROW(wilson_interval(0, 0), std::invalid_argument);
}

TEST(ReportStatistics, McNemarExactMatchesScipyBinomtest) {
  EXPECT_NEAR(mcnemar_exact_p(1, 8), 0.0390625, 1e-12);
  EXPECT_NEAR(mcnemar_exact_p(8, 1), 0.0390625, 1e-12);
  EXPECT_NEAR(mcnemar_exact_p(0, 5), 0.0625, 1e-12);
  EXPECT_NEAR(mcnemar_exact_p(2, 10), 0.03857421875, 1e-12);
  EXPECT_DOUBLE_EQ(mcnemar_exact_p(3, 3), 1.0);
  EXPECT_DOUBLE_EQ(mcnemar_exact_p(0, 0), 1.0);  // no discordant pair: no evidence
}

TEST(ReportStatistics, WilcoxonExactMatchesTheTextbookAndScipy) {
  // Hollander and Wolfe's depression scale data ("Nonparametric Statistical Methods", 1973,
  // p. 29; the example of R's wilcox.test): V = 40, so min(R+, R-) = 5, exact p = 0.03906.
  // scipy.stats.wilcoxon(x, y): statistic 5.0, pvalue 0.0390625.
  const std::vector<double> x = {1.83, 0.50, 1.62, 2.48, 1.68, 1.88, 1.55, 3.06, 1.30};
  const std::vector<double> y = {0.878, 0.647, 0.598, 2.05, 1.06, 1.29, 1.06, 3.14, 1.29};
  const WilcoxonResult r = wilcoxon_signed_rank(x, y);
  EXPECT_TRUE(r.exact);
  EXPECT_EQ(r.n, 9u);
  EXPECT_DOUBLE_EQ(r.statistic, 5.0);
  EXPECT_NEAR(r.p, 0.0390625, 1e-12);
  // Swapping the samples changes nothing two-sided.
  EXPECT_NEAR(wilcoxon_signed_rank(y, x).p, r.p, 1e-15);
  // The effect size: R+ = 40, R- = 5, (40 - 5) / 45; swapped, its negative.
  EXPECT_NEAR(r.rank_biserial, 35.0 / 45.0, 1e-15);
  EXPECT_NEAR(wilcoxon_signed_rank(y, x).rank_biserial, -35.0 / 45.0, 1e-15);
}

TEST(ReportStatistics, PairedDifferenceIntervalIsNewcombesMethod10) {
  // Newcombe (1998), paired data, example (a): 36 pairs both, 12 only A, 2 only B, 0 neither;
  // difference 0.2, method 10: 0.0569 to 0.3404.
  const Interval a = paired_difference_interval(36, 12, 2, 0);
  EXPECT_NEAR(a.lo, 0.0569, 5e-5);
  EXPECT_NEAR(a.hi, 0.3404, 5e-5);
  // A and B swapped: the interval of the negative difference.
  const Interval b = paired_difference_interval(36, 2, 12, 0);
  EXPECT_NEAR(b.lo, -a.hi, 1e-12);
  EXPECT_NEAR(b.hi, -a.lo, 1e-12);
  // Every pair concordant: centred on 0; every pair A only: up to 1, and above 0.
  const Interval same = paired_difference_interval(5, 0, 0, 0);
  EXPECT_NEAR(same.lo, -same.hi, 1e-12);
  EXPECT_GT(same.hi, 0.0);
  const Interval only_a = paired_difference_interval(0, 5, 0, 0);
  EXPECT_DOUBLE_EQ(only_a.hi, 1.0);
  EXPECT_GT(only_a.lo, 0.0);
  EXPECT_THROW(paired_difference_interval(0, 0, 0, 0), std::invalid_argument);
}

TEST(ReportStatistics, WilcoxonNormalApproximationWithTiesZerosAndContinuityMatchesScipy) {
  // Differences -1 1 2 -2 2 3 -2 4 5 6 5 0: one zero (dropped) and tied |d|.
  // scipy.stats.wilcoxon(x, y, correction=True, mode="approx"): 10.5, 0.04909798160926559.
  const std::vector<double> x = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};
  const std::vector<double> y = {2, 1, 1, 6, 3, 3, 9, 4, 4, 4, 6, 12};
  const WilcoxonResult r = wilcoxon_signed_rank(x, y);
  EXPECT_FALSE(r.exact);
  EXPECT_EQ(r.n, 11u);
  EXPECT_DOUBLE_EQ(r.statistic, 10.5);
  EXPECT_NEAR(r.p, 0.04909798160926559, 1e-12);
}

TEST(ReportStatistics, WilcoxonLargeSampleMatchesScipy) {
  // 60 pairs (more than the exact limit of 50), values to 0.1 with ties and zeros.
  // scipy.stats.wilcoxon(a, b, correction=True, mode="approx"): 455.0, 0.00518326851740858.
  const std::vector<double> a = {
      27.6, 26.0, 29.3, 31.3, 33.4, 30.3, 28.3, 27.6, 32.2, 34.9, 30.8, 26.3, 27.1, 34.8, 30.6,
      24.8, 29.7, 26.5, 28.1, 28.5, 27.9, 31.7, 29.8, 28.2, 31.2, 32.5, 25.1, 29.2, 27.1, 29.5,
      26.1, 30.1, 29.9, 29.1, 26.9, 28.8, 26.7, 25.9, 30.7, 26.7, 33.5, 32.1, 24.0, 30.8, 26.7,
      30.1, 30.1, 24.0, 29.3, 29.2, 32.9, 26.5, 32.2, 26.7, 29.0, 27.5, 34.3, 31.7, 37.3, 31.9};
  const std::vector<double> b = {
      28.9, 27.3, 29.2, 31.7, 35.3, 30.4, 29.0, 28.1, 33.3, 35.0, 31.1, 27.0, 27.7, 34.4, 32.0,
      24.0, 29.0, 25.7, 29.6, 28.6, 27.4, 31.1, 30.7, 27.6, 30.4, 33.6, 24.4, 29.4, 27.6, 29.6,
      26.5, 31.9, 29.9, 28.3, 25.6, 29.1, 26.8, 26.7, 30.7, 26.7, 33.3, 32.1, 24.7, 30.9, 27.3,
      32.5, 31.1, 22.9, 31.5, 30.0, 32.5, 27.9, 32.7, 26.6, 28.9, 27.0, 34.8, 33.3, 37.5, 32.8};
  const WilcoxonResult r = wilcoxon_signed_rank(a, b);
  EXPECT_FALSE(r.exact);
  EXPECT_DOUBLE_EQ(r.statistic, 455.0);
  EXPECT_NEAR(r.p, 0.00518326851740858, 1e-12);
}

TEST(ReportStatistics, WilcoxonWithoutDifferencesHasNoEvidence) {
  const WilcoxonResult r = wilcoxon_signed_rank({1, 2, 3}, {1, 2, 3});
  EXPECT_EQ(r.n, 0u);
  EXPECT_DOUBLE_EQ(r.p, 1.0);
  EXPECT_THROW(wilcoxon_signed_rank({1, 2}, {1}), std::invalid_argument);
}

TEST(ReportStatistics, QuantileInterpolatesAsNumpy) {
  // numpy.quantile([1, 2, 4, 8], [0.25, 0.5, 0.975]) = 1.75, 3.0, 7.7
  EXPECT_DOUBLE_EQ(quantile({8, 1, 4, 2}, 0.25), 1.75);
  EXPECT_DOUBLE_EQ(median({8, 1, 4, 2}), 3.0);
  EXPECT_NEAR(quantile({8, 1, 4, 2}, 0.975), 7.7, 1e-12);
}

TEST(ReportStatistics, BootstrapMedianIntervalIsSeededAndBracketsTheMedian) {
  const std::vector<double> v = {0.21, 0.25, 0.26, 0.24, 0.31, 0.45, 0.22, 0.27, 0.29, 0.23,
                                 0.28, 0.35, 0.25, 0.26, 0.30, 0.24, 0.27, 0.33, 0.22, 0.26};
  const Interval a = bootstrap_median_interval(v, 7);
  const Interval b = bootstrap_median_interval(v, 7);
  EXPECT_EQ(a.lo, b.lo);  // same seed, same interval
  EXPECT_EQ(a.hi, b.hi);
  const double m = median(v);
  EXPECT_LE(a.lo, m);
  EXPECT_GE(a.hi, m);
  EXPECT_GT(a.hi, a.lo);
  // Medians of resamples are medians of the sample's values, so the interval lies within them.
  EXPECT_GE(a.lo, 0.21);
  EXPECT_LE(a.hi, 0.45);
  // One value or identical values: the interval is that value.
  const Interval one = bootstrap_median_interval({3.5}, 1);
  EXPECT_DOUBLE_EQ(one.lo, 3.5);
  EXPECT_DOUBLE_EQ(one.hi, 3.5);
  const Interval same = bootstrap_median_interval({2, 2, 2, 2}, 1);
  EXPECT_DOUBLE_EQ(same.lo, 2.0);
  EXPECT_DOUBLE_EQ(same.hi, 2.0);
  EXPECT_THROW(bootstrap_median_interval({}, 1), std::invalid_argument);
}

}  // namespace
}  // namespace backhoe
