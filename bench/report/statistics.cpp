#include "bench/report/statistics.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

namespace backhoe {

Interval wilson_interval(size_t successes, size_t trials, double z) {
  if (trials == 0 || successes > trials) {
    throw std::invalid_argument(
        "wilson_interval: expected 0 <= successes <= trials and trials > 0, "
        "got " +
        std::to_string(successes) + " of " + std::to_string(trials));
  }
  const double n = static_cast<double>(trials);
  const double p = static_cast<double>(successes) / n;
  const double z2 = z * z;
  const double centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
  const double half = z / (1.0 + z2 / n) * std::sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n));
  // At p = 0 or 1 the bound is exactly 0 or 1 (the formula's rounding would leave 1e-17).
  return {successes == 0 ? 0.0 : std::max(0.0, centre - half),
          successes == trials ? 1.0 : std::min(1.0, centre + half)};
}

Interval paired_difference_interval(size_t both, size_t only_a, size_t only_b, size_t neither,
                                    double z) {
  const size_t pairs = both + only_a + only_b + neither;
  if (pairs == 0) throw std::invalid_argument("paired_difference_interval: no pairs");
  const double n = static_cast<double>(pairs);
  const double p1 = static_cast<double>(both + only_a) / n;
  const double p2 = static_cast<double>(both + only_b) / n;
  const Interval w1 = wilson_interval(both + only_a, pairs, z);
  const Interval w2 = wilson_interval(both + only_b, pairs, z);
  const double margins = static_cast<double>(both + only_a) *
                         static_cast<double>(only_b + neither) *
                         static_cast<double>(both + only_b) * static_cast<double>(only_a + neither);
  const double cross = static_cast<double>(both) * static_cast<double>(neither) -
                       static_cast<double>(only_a) * static_cast<double>(only_b);
  const double corrected = cross > n / 2.0 ? cross - n / 2.0 : cross < 0.0 ? cross : 0.0;
  const double phi = margins > 0.0 ? corrected / std::sqrt(margins) : 0.0;
  const double d = p1 - p2;
  const double lo =
      d - std::sqrt((p1 - w1.lo) * (p1 - w1.lo) - 2.0 * phi * (p1 - w1.lo) * (w2.hi - p2) +
                    (w2.hi - p2) * (w2.hi - p2));
  const double hi =
      d + std::sqrt((p2 - w2.lo) * (p2 - w2.lo) - 2.0 * phi * (p2 - w2.lo) * (w1.hi - p1) +
                    (w1.hi - p1) * (w1.hi - p1));
  return {std::max(-1.0, lo), std::min(1.0, hi)};
}

double quantile(std::vector<double> values, double q) {
  if (values.empty()) throw std::invalid_argument("quantile: no values");
  std::sort(values.begin(), values.end());
  const double h = q * static_cast<double>(values.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(h));
  const size_t hi = std::min(lo + 1, values.size() - 1);
  return values[lo] + (h - static_cast<double>(lo)) * (values[hi] - values[lo]);
}

double median(std::vector<double> values) { return quantile(std::move(values), 0.5); }

Interval bootstrap_median_interval(const std::vector<double>& values, uint64_t seed,
                                   size_t resamples, double level) {
  if (values.empty() || resamples == 0) {
    throw std::invalid_argument("bootstrap_median_interval: expected values and resamples > 0");
  }
  // Indices are drawn as rng() % n rather than through std::uniform_int_distribution, whose
  // algorithm the standard leaves to the library: the interval is the same with any compiler.
  std::mt19937_64 rng(seed);
  const uint64_t n = values.size();
  std::vector<double> medians(resamples), sample(values.size());
  for (size_t b = 0; b < resamples; ++b) {
    for (double& s : sample) s = values[rng() % n];
    medians[b] = median(sample);
  }
  std::sort(medians.begin(), medians.end());
  return {quantile(medians, (1.0 - level) / 2.0), quantile(medians, (1.0 + level) / 2.0)};
}

double mcnemar_exact_p(size_t only_a, size_t only_b) {
  const size_t n = only_a + only_b;
  if (n == 0) return 1.0;
  const size_t k = std::min(only_a, only_b);
  // P(X <= k) for X ~ Bin(n, 1/2), summed in log space (n may exceed what 2^n holds exactly).
  double tail = 0.0;
  for (size_t i = 0; i <= k; ++i) {
    tail += std::exp(std::lgamma(n + 1.0) - std::lgamma(i + 1.0) - std::lgamma(n - i + 1.0) -
                     static_cast<double>(n) * std::log(2.0));
  }
  return std::min(1.0, 2.0 * tail);
}

WilcoxonResult wilcoxon_signed_rank(const std::vector<double>& x, const std::vector<double>& y) {
  if (x.size() != y.size()) {
    throw std::invalid_argument("wilcoxon_signed_rank: " + std::to_string(x.size()) + " and " +
                                std::to_string(y.size()) + " values are not pairs");
  }
  std::vector<double> d;
  size_t zeros = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    const double v = x[i] - y[i];
    if (v == 0.0) {
      ++zeros;
    } else {
      d.push_back(v);
    }
  }
  WilcoxonResult r;
  r.n = d.size();
  if (d.empty()) return r;
  // Average ranks of |d| (scipy.stats.rankdata); tie group sizes for the variance correction.
  std::vector<size_t> order(d.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(),
            [&](size_t a, size_t b) { return std::abs(d[a]) < std::abs(d[b]); });
  std::vector<double> rank(d.size());
  double tie_term = 0.0;
  for (size_t i = 0; i < order.size();) {
    size_t j = i;
    while (j + 1 < order.size() && std::abs(d[order[j + 1]]) == std::abs(d[order[i]])) ++j;
    const double avg = (static_cast<double>(i) + static_cast<double>(j)) / 2.0 + 1.0;
    for (size_t k = i; k <= j; ++k) rank[order[k]] = avg;
    const double t = static_cast<double>(j - i + 1);
    tie_term += t * (t * t - 1.0);
    i = j + 1;
  }
  double r_plus = 0.0, r_minus = 0.0;
  for (size_t i = 0; i < d.size(); ++i) (d[i] > 0 ? r_plus : r_minus) += rank[i];
  r.statistic = std::min(r_plus, r_minus);
  r.rank_biserial = (r_plus - r_minus) / (r_plus + r_minus);
  const double n = static_cast<double>(d.size());
  r.exact = x.size() <= 50 && zeros == 0 && tie_term == 0.0;
  if (r.exact) {
    // Number of subsets of the ranks 1..n with each sum: the null distribution of R+.
    const size_t max_sum = d.size() * (d.size() + 1) / 2;
    std::vector<double> count(max_sum + 1, 0.0);
    count[0] = 1.0;
    for (size_t k = 1; k <= d.size(); ++k) {
      for (size_t s = max_sum; s >= k; --s) count[s] += count[s - k];
    }
    const size_t rp = static_cast<size_t>(std::lround(r_plus));
    if (rp == max_sum / 2) {  // the centre, as scipy has it
      r.p = 1.0;
      return r;
    }
    double less = 0.0, greater = 0.0;
    for (size_t s = 0; s <= max_sum; ++s) {
      if (s <= rp) less += count[s];
      if (s >= rp) greater += count[s];
    }
    const double total = std::ldexp(1.0, static_cast<int>(d.size()));
    r.p = std::clamp(2.0 * std::min(less, greater) / total, 0.0, 1.0);
    return r;
  }
  const double mean = n * (n + 1.0) / 4.0;
  const double sd = std::sqrt((n * (n + 1.0) * (2.0 * n + 1.0) - 0.5 * tie_term) / 24.0);
  const double diff = r.statistic - mean;
  const double correction = diff > 0 ? 0.5 : (diff < 0 ? -0.5 : 0.0);
  const double z = (diff - correction) / sd;
  r.p = std::min(1.0, std::erfc(std::abs(z) / std::sqrt(2.0)));
  return r;
}

}  // namespace backhoe
