#include "wingflock/neighbors.hpp"

#include "test_support.hpp"

namespace wingflock {
namespace {

TEST(Neighbors, PairsExactlyAtRadiusAreNeighbours) {
  const std::vector<Vec3> q{{0, 0, 0}, {25, 0, 0}, {0, 25.000000000001, 0}, {15, 20, 0}};
  NeighborGraph g;
  find_neighbors_brute_force(q, 25.0, g);
  ASSERT_EQ(g.size(), 4u);
  EXPECT_EQ(std::vector<std::int32_t>(g.of(0).begin(), g.of(0).end()),
            (std::vector<std::int32_t>{1, 3}));  // (0,25.000000000001) is just beyond r
  EXPECT_EQ(std::vector<std::int32_t>(g.of(1).begin(), g.of(1).end()),
            (std::vector<std::int32_t>{0, 3}));
  EXPECT_EQ(g.degree(2), 1u);  // only (15, 20): distance sqrt(225 + 25) < 25
  EXPECT_EQ(g.edge_count(), 4u);
}

TEST(Neighbors, GraphIsSymmetricAndSorted) {
  std::vector<Vec3> q;
  for (int k = 0; k < 60; ++k) q.emplace_back(7.0 * (k % 8), 5.0 * (k / 8), 3.0 * (k % 5));
  NeighborGraph g;
  find_neighbors_brute_force(q, 12.0, g);
  for (std::size_t i = 0; i < g.size(); ++i) {
    const auto row = g.of(i);
    EXPECT_TRUE(std::is_sorted(row.begin(), row.end()));
    for (const std::int32_t j : row) {
      EXPECT_NE(static_cast<std::size_t>(j), i);
      const auto back = g.of(static_cast<std::size_t>(j));
      EXPECT_TRUE(std::binary_search(back.begin(), back.end(), static_cast<std::int32_t>(i)));
      EXPECT_LE((q[i] - q[static_cast<std::size_t>(j)]).norm(), 12.0);
    }
  }
}

}  // namespace
}  // namespace wingflock
