#include "wingflock/batch.hpp"

#include "wingflock/scenario_io.hpp"

#include "test_support.hpp"

namespace wingflock {
namespace {

std::vector<Scenario> jobs() {
  std::vector<Scenario> out;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    Scenario s = load_scenario_file(test::paper_scenario(seed % 2 ? "case1" : "case2"),
                                    {{"simulation.duration", "5"}});
    s.simulation.seed = seed;
    out.push_back(s);
  }
  return out;
}

TEST(Batch, ResultsAreTheSameForAnyThreadCount) {
  const std::vector<Scenario> j = jobs();
  const auto one = run_batch(j, 1);
  const auto two = run_batch(j, 2);
  const auto four = run_batch(j, 4);
  ASSERT_EQ(one.size(), j.size());
  for (std::size_t k = 0; k < j.size(); ++k) {
    EXPECT_EQ(one[k].e_q_bar, two[k].e_q_bar) << k;
    EXPECT_EQ(one[k].kappa_bar, four[k].kappa_bar) << k;
    EXPECT_EQ(one[k].e_q_bar, simulate(j[k]).metrics.e_q_bar) << k;  // in job order
  }
  EXPECT_NE(one[0].e_q_bar, one[2].e_q_bar);
}

TEST(Batch, FirstFailureIsRethrown) {
  std::vector<Scenario> j = jobs();
  j[3].vehicle.tau_v = std::numeric_limits<double>::quiet_NaN();  // diverges at once
  EXPECT_THROW((void)run_batch(j, 2), NumericalError);
}

TEST(Batch, ProgressReachesTheTotal) {
  std::int64_t last = -1, total = 0;
  (void)run_batch(jobs(), 2, [&](std::int64_t done, std::int64_t of) {
    last = done;
    total = of;
  });
  EXPECT_EQ(last, 6);
  EXPECT_EQ(total, 6);
}

}  // namespace
}  // namespace wingflock
