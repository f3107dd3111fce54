#include "wingflock/stats.hpp"

#include <boost/math/distributions/students_t.hpp>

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
