#include "wingflock/stats.hpp"

#include "wingflock/rng.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace wingflock {
namespace {

TEST(Stats, SummaryOfOneToTen) {
  // mean 5.5, sd sqrt(55/6) = 3.0276504, t(0.975, 9) = 2.2621572; half width 2.1658506.
  const std::vector<double> x{1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
  const SampleSummary s = summarize(x);
  EXPECT_EQ(s.n, 10u);
  EXPECT_DOUBLE_EQ(s.mean, 5.5);
  EXPECT_NEAR(s.sd, 3.0276503540974917, 1e-12);
  EXPECT_NEAR(s.ci_low, 5.5 - 2.2621571627409915 * 3.0276503540974917 / std::sqrt(10.0), 1e-9);
  EXPECT_NEAR(s.ci_high - s.mean, 2.16585, 1e-5);
}

TEST(Stats, LargeSampleIntervalApproachesTheNormal) {
  // t(0.975, 999) = 1.962341: within 0.1% of the normal 1.959964.
  std::vector<double> x(1000);
  for (std::size_t k = 0; k < x.size(); ++k) x[k] = (k % 2) ? 1.0 : -1.0;
  const SampleSummary s = summarize(x);
  EXPECT_NEAR((s.ci_high - s.mean) / (s.sd / std::sqrt(1000.0)), 1.9623, 1e-4);
}

TEST(Stats, DegenerateSamples) {
  EXPECT_EQ(summarize(std::vector<double>{}).n, 0u);
  const SampleSummary one = summarize(std::vector<double>{4.0});
  EXPECT_EQ(one.mean, 4.0);
  EXPECT_EQ(one.sd, 0.0);
  EXPECT_EQ(one.ci_low, 4.0);
  const SampleSummary same = summarize(std::vector<double>{2.0, 2.0, 2.0});
  EXPECT_EQ(same.sd, 0.0);
  EXPECT_EQ(same.ci_high, 2.0);
}

TEST(Stats, BootstrapIntervalsStayWithinTheDomain) {
  // A count that one seed in twenty has: the t interval goes below 0, the bootstrap does not.
  std::vector<double> count(20, 0.0);
  count[7] = 20.0;
  EXPECT_LT(summarize(count).ci_low, 0.0);
  const SampleSummary c = summarize_bootstrap(count);
  EXPECT_EQ(c.mean, 1.0);
  EXPECT_EQ(c.ci_low, 0.0);
  EXPECT_GT(c.ci_high, 1.0);
  EXPECT_LT(c.ci_high, 20.0);
  // Shares near 1: the t interval passes 1, the bootstrap does not.
  std::vector<double> share(20, 1.0);
  share[3] = 0.95;
  share[11] = 0.97;
  EXPECT_GT(summarize(share).ci_high, 1.0);
  const SampleSummary sh = summarize_bootstrap(share);
  EXPECT_LE(sh.ci_high, 1.0);
  EXPECT_LT(sh.ci_low, sh.mean);
  // The same interval on every call.
  EXPECT_EQ(summarize_bootstrap(share).ci_low, sh.ci_low);
}

TEST(Stats, BootstrapIntervalOfALargeSymmetricSampleIsTheNormalOne) {
  std::vector<double> x(1000);
  for (std::size_t k = 0; k < x.size(); ++k) x[k] = (k % 2) ? 1.0 : -1.0;
  const SampleSummary t = summarize(x);
  const SampleSummary b = summarize_bootstrap(x);
  EXPECT_NEAR((b.ci_high - b.ci_low) / (t.ci_high - t.ci_low), 1.0, 0.05);
  EXPECT_NEAR(b.ci_low + b.ci_high, 0.0, 0.01);
}

TEST(Stats, BootstrapIntervalsCoverTheMeanAtLeastAsOftenAsTheT) {
  // 1000 samples of 20 from a skewed count (0 with probability 0.8, else 1 .. 10; mean 1.1).
  // So small and skewed a sample defeats both intervals a little: over 4000 samples the 95 %
  // bootstrap held the mean in 89.9 % of them, the t interval in 87.9 %.
  Rng rng(42);
  int bootstrap = 0, t = 0;
  const int trials = 1000;
  const auto holds = [](const SampleSummary& s) { return s.ci_low <= 1.1 && 1.1 <= s.ci_high ? 1 : 0; };
  for (int k = 0; k < trials; ++k) {
    std::vector<double> x(20);
    for (double& v : x) v = rng.uniform01() < 0.8 ? 0.0 : std::floor(rng.uniform(1.0, 11.0));
    bootstrap += holds(summarize_bootstrap(x, 0.95, 2000));
    t += holds(summarize(x));
  }
  EXPECT_GE(bootstrap, static_cast<int>(0.87 * trials));
  EXPECT_LE(bootstrap, static_cast<int>(0.985 * trials));
  EXPECT_GE(bootstrap, t);
}

TEST(Stats, PairedTTestKnownAnswer) {
  // Differences 1..5: mean 3, sd sqrt(2.5), t = 3 / (sqrt(2.5) / sqrt(5)) = 4.2426, df 4,
  // two-sided p = 0.0132356 (by numerical integration of the t density).
  const std::vector<double> a{10, 10, 10, 10, 10};
  const std::vector<double> b{11, 12, 13, 14, 15};
  const PairedComparison c = paired_t_test(a, b);
  EXPECT_EQ(c.n, 5u);
  EXPECT_DOUBLE_EQ(c.mean_diff, 3.0);
  EXPECT_NEAR(c.t, 4.242640687119285, 1e-12);
  EXPECT_NEAR(c.p_value, 0.0132356, 1e-6);
  EXPECT_TRUE(c.significant);
  EXPECT_EQ(c.b_lower, 0u);
  EXPECT_EQ(c.a_lower, 5u);
  EXPECT_GT(c.ci_low, 0.0);  // the interval excludes 0, as p < 0.05 says
}

TEST(Stats, PairedTTestNoDifferenceAndConstantShift) {
  const std::vector<double> a{1, 5, 2, 8};
  const std::vector<double> noisy{1.5, 4.5, 2.5, 7.5};  // differences +-0.5, mean 0
  const PairedComparison none = paired_t_test(a, noisy);
  EXPECT_NEAR(none.mean_diff, 0.0, 1e-15);
  EXPECT_NEAR(none.p_value, 1.0, 1e-12);
  EXPECT_FALSE(none.significant);
  const std::vector<double> shifted{0, 4, 1, 7};
  const PairedComparison shift = paired_t_test(a, shifted);
  EXPECT_EQ(shift.p_value, 0.0);
  EXPECT_TRUE(shift.significant);
  EXPECT_EQ(shift.b_lower, 4u);
  EXPECT_EQ(paired_t_test(a, a).p_value, 1.0);
}

}  // namespace
}  // namespace wingflock
