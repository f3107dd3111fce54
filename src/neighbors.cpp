#include "wingflock/neighbors.hpp"

namespace wingflock {

void find_neighbors_brute_force(std::span<const Vec3> q, double r, NeighborGraph& graph) {
  const std::size_t n = q.size();
  const double r2 = r * r;
  graph.offsets.assign(n + 1, 0);
  graph.indices.clear();
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < n; ++j) {
      if (j != i && (q[i] - q[j]).squaredNorm() <= r2) {
        graph.indices.push_back(static_cast<std::int32_t>(j));
      }
    }
    graph.offsets[i + 1] = static_cast<std::int64_t>(graph.indices.size());
  }
}

}  // namespace wingflock
