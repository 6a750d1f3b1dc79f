#pragma once
/// @file
/// The statistics of the experiment report (bench/report/report.cpp): 95 % Wilson score intervals
/// of success rates, percentile-bootstrap intervals of medians, and the paired tests between two
/// planners on the same seeds: McNemar's exact test on success, Wilcoxon's signed-rank test on
/// times. The tests match scipy 1.10 (`scipy.stats.binomtest`, `scipy.stats.wilcoxon` with
/// `correction=True`); tests/bench/report_statistics_test.cpp checks them against scipy's values.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace backhoe {

/// A two-sided confidence interval [lo, hi].
struct Interval {
  double lo = 0.0, hi = 0.0;
};

/// The two-sided 95 % normal quantile (scipy.stats.norm.ppf(0.975)).
constexpr double kZ95 = 1.959963984540054;

/// Wilson's score interval of a binomial proportion with `successes` of `trials` (E. B. Wilson,
/// "Probable inference, the law of succession, and statistical inference", JASA 22, 1927).
/// Requires trials > 0 and successes <= trials; throws std::invalid_argument otherwise.
Interval wilson_interval(size_t successes, size_t trials, double z = kZ95);

/// The sample median (mean of the two middle values for an even count). Requires values.
double median(std::vector<double> values);

/// The q-quantile (0 <= q <= 1) of `values` with linear interpolation between order statistics
/// (numpy's default, "type 7"). Requires values.
double quantile(std::vector<double> values, double q);

/// Percentile-bootstrap interval of the median (Efron and Tibshirani, "An Introduction to the
/// Bootstrap", 1993, ch. 13): `resamples` resamples with replacement drawn by a std::mt19937_64
/// seeded with `seed` (so the same data and seed give the same interval on every machine), the
/// (1-level)/2 and (1+level)/2 quantiles of their medians. Requires values and resamples > 0.
Interval bootstrap_median_interval(const std::vector<double>& values, uint64_t seed,
                                   size_t resamples = 2000, double level = 0.95);

/// Newcombe's interval of the difference of two paired proportions, p_A - p_B (R. G. Newcombe,
/// "Improved confidence intervals for the difference between binomial proportions based on
/// paired data", Statistics in Medicine 17, 1998, method 10): the Wilson intervals of both
/// marginal proportions combined through the pairs' correlation phi (continuity-corrected: phi's
/// numerator both*neither - only_a*only_b less n/2 when above n/2, 0 between 0 and n/2; phi 0 when
/// a margin is empty). `both` pairs where A and B succeeded, `only_a` where only A did, `only_b`
/// where only B did, `neither` where both failed; their sum must be positive (throws
/// std::invalid_argument otherwise). Newcombe's example 36, 12, 2, 0 gives 0.0569 to 0.3404.
Interval paired_difference_interval(size_t both, size_t only_a, size_t only_b, size_t neither,
                                    double z = kZ95);

/// McNemar's exact test on paired successes: the two-sided binomial test (p = 1/2) on the
/// discordant pairs, `only_a` pairs where A succeeded and B failed and `only_b` the reverse.
/// p = min(1, 2 * P(X <= min(only_a, only_b))), X ~ Bin(only_a + only_b, 1/2); 1 with no
/// discordant pair. Equals scipy.stats.binomtest(only_a, only_a + only_b).pvalue.
double mcnemar_exact_p(size_t only_a, size_t only_b);

/// Wilcoxon's signed-rank test of paired samples (F. Wilcoxon, "Individual comparisons by ranking
/// methods", Biometrics Bulletin 1, 1945).
struct WilcoxonResult {
  size_t n = 0;            ///< pairs with a nonzero difference (zero differences are dropped)
  double statistic = 0.0;  ///< min(R+, R-), scipy's two-sided statistic
  double p = 1.0;          ///< two-sided p-value
  bool exact = false;      ///< exact null distribution (else the normal approximation)
  /// The matched-pairs rank-biserial correlation (R+ - R-) / (R+ + R-) of x - y, in [-1, 1]: the
  /// effect size beside p (Kerby, "The simple difference formula", Comprehensive Psychology 3,
  /// 2014); -1 when every x is below its y. 0 with no nonzero difference.
  double rank_biserial = 0.0;
};
/// Exact when there are at most 50 pairs, no zero and no tied |difference| (scipy's "exact"
/// mode); otherwise the normal approximation on the nonzero differences with the tie correction
/// of the variance and a continuity correction (scipy's "approx" mode with correction=True).
/// x and y must have the same size; with no nonzero difference the result is n = 0, p = 1.
WilcoxonResult wilcoxon_signed_rank(const std::vector<double>& x, const std::vector<double>& y);

}  // namespace backhoe
