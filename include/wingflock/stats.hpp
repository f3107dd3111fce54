#pragma once
/// Statistics over seeds: mean, standard deviation and a confidence interval of the mean
/// (Student t, or bootstrap for bounded quantities); a paired comparison of two methods run on
/// the same seeds.

#include <cstddef>
#include <span>

namespace wingflock {

/// A sample summarised.
struct SampleSummary {
  std::size_t n = 0;       ///< sample size
  double mean = 0.0;       ///< sample mean
  double sd = 0.0;         ///< sample standard deviation (n - 1 in the denominator); 0 if n < 2
  double ci_low = 0.0;     ///< lower end of the confidence interval of the mean
  double ci_high = 0.0;    ///< upper end; both equal the mean if n < 2
};

/// Mean, standard deviation and the two-sided Student-t interval of the mean at `confidence`.
[[nodiscard]] SampleSummary summarize(std::span<const double> x, double confidence = 0.95);

/// The same, with the expanded percentile-bootstrap interval of the mean (Hesterberg 2015):
/// quantiles of the means of `resamples` resamples of x (drawn with replacement from a fixed
/// seed, so the same interval on every run), at tails widened for a small sample's
/// narrowness (stats.cpp). Every resampled mean lies within x's range, so the interval
/// of a mean of counts never goes below 0, nor one of shares past [0, 1], where the
/// symmetric t interval of a skewed sample near its bound does.
[[nodiscard]] SampleSummary summarize_bootstrap(std::span<const double> x, double confidence = 0.95,
                                                int resamples = 10000);

/// Paired comparison of b against a on the same seeds: d_k = b_k - a_k.
struct PairedComparison {
  std::size_t n = 0;          ///< number of pairs
  double mean_diff = 0.0;     ///< mean of b - a
  double ci_low = 0.0;        ///< confidence interval of the mean difference
  double ci_high = 0.0;
  double t = 0.0;             ///< paired t statistic (+-inf when every difference is equal)
  double p_value = 1.0;       ///< two-sided p-value of the paired t-test
  std::size_t b_lower = 0;    ///< pairs with b < a
  std::size_t a_lower = 0;    ///< pairs with a < b
  bool significant = false;   ///< p_value < alpha
};

/// The paired t-test of mean(b - a) = 0. Differences that are all equal give p = 0 when
/// nonzero and p = 1 when zero. Needs a.size() == b.size().
[[nodiscard]] PairedComparison paired_t_test(std::span<const double> a, std::span<const double> b,
                                             double confidence = 0.95);

}  // namespace wingflock
