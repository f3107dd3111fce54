#include "wingflock/stats.hpp"

#include <boost/math/distributions/normal.hpp>
#include <boost/math/distributions/students_t.hpp>

#include <algorithm>
#include <cstdint>
#include <random>

#include <cassert>
#include <cmath>
#include <limits>
#include <vector>

namespace wingflock {

namespace {

/// Two-sided Student-t critical value for n - 1 degrees of freedom.
double t_critical(std::size_t n, double confidence) {
  const boost::math::students_t dist(static_cast<double>(n - 1));
  return boost::math::quantile(dist, 0.5 + 0.5 * confidence);
}

}  // namespace

SampleSummary summarize(std::span<const double> x, double confidence) {
  SampleSummary s;
  s.n = x.size();
  if (s.n == 0) return s;
  double sum = 0.0;
  for (const double v : x) sum += v;
  s.mean = sum / static_cast<double>(s.n);
  s.ci_low = s.ci_high = s.mean;
  if (s.n < 2) return s;
  double squares = 0.0;
  for (const double v : x) squares += (v - s.mean) * (v - s.mean);
  s.sd = std::sqrt(squares / static_cast<double>(s.n - 1));
  const double half = t_critical(s.n, confidence) * s.sd / std::sqrt(static_cast<double>(s.n));
  s.ci_low = s.mean - half;
  s.ci_high = s.mean + half;
  return s;
}

SampleSummary summarize_bootstrap(std::span<const double> x, double confidence, int resamples) {
  SampleSummary s = summarize(x, confidence);
  if (s.n < 2 || resamples < 1) return s;
  // Two indices from each 64-bit draw, each half mapped onto [0, n) by a multiply and a shift
  // (Lemire 2019; the bias, n / 2^32, is negligible): a quarter of the work of a double a
  // draw, where a table of the reproduction takes some 40 intervals of 10^6 draws each.
  std::mt19937_64 engine(0x5eed'b007);
  const auto index = [&](std::uint64_t half) {
    return static_cast<std::size_t>((half * static_cast<std::uint64_t>(s.n)) >> 32);
  };
  std::vector<double> means(static_cast<std::size_t>(resamples));
  const auto n = static_cast<double>(s.n);
  for (double& mean : means) {
    double even = 0.0, odd = 0.0;  // two sums: two chains of additions, not one
    std::size_t k = 0;
    for (; k + 1 < s.n; k += 2) {
      const std::uint64_t draw = engine();
      even += x[index(draw >> 32)];
      odd += x[index(draw & 0xffff'ffffu)];
    }
    if (k < s.n) even += x[index(engine() >> 32)];
    mean = (even + odd) / n;
  }
  std::sort(means.begin(), means.end());
  // The expanded percentile interval (Hesterberg 2015): the plain one is as narrow as the
  // normal interval with the sample's biased sd, too narrow for small samples; its tails are
  // taken at the normal probability of the t quantile widened by sqrt(n / (n - 1)).
  const boost::math::normal normal;
  const double widened = std::sqrt(n / (n - 1.0)) * t_critical(s.n, confidence);
  const double tail = boost::math::cdf(normal, -widened) * static_cast<double>(resamples);
  const auto low = static_cast<std::size_t>(std::floor(tail));
  const auto high = static_cast<std::size_t>(std::ceil(static_cast<double>(resamples) - tail)) - 1;
  s.ci_low = std::min(means[low], s.mean);
  s.ci_high = std::max(means[std::min(high, means.size() - 1)], s.mean);
  return s;
}

PairedComparison paired_t_test(std::span<const double> a, std::span<const double> b,
                               double confidence) {
  assert(a.size() == b.size());
  std::vector<double> d(a.size());
  PairedComparison c;
  for (std::size_t k = 0; k < a.size(); ++k) {
    d[k] = b[k] - a[k];
    if (b[k] < a[k]) ++c.b_lower;
    if (a[k] < b[k]) ++c.a_lower;
  }
  const SampleSummary s = summarize(d, confidence);
  c.n = s.n;
  c.mean_diff = s.mean;
  c.ci_low = s.ci_low;
  c.ci_high = s.ci_high;
  if (c.n < 2) {
    c.p_value = std::numeric_limits<double>::quiet_NaN();
    return c;
  }
  if (s.sd == 0.0) {
    // Every pair differs by the same amount: no spread to test against.
    c.t = s.mean == 0.0 ? 0.0 : std::copysign(std::numeric_limits<double>::infinity(), s.mean);
    c.p_value = s.mean == 0.0 ? 1.0 : 0.0;
  } else {
    c.t = s.mean / (s.sd / std::sqrt(static_cast<double>(c.n)));
    const boost::math::students_t dist(static_cast<double>(c.n - 1));
    c.p_value = 2.0 * boost::math::cdf(boost::math::complement(dist, std::abs(c.t)));
  }
  c.significant = c.p_value < 1.0 - confidence;
  return c;
}

}  // namespace wingflock
