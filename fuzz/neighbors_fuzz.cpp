// libFuzzer target: any bytes as a swarm's positions. The grid search must find the graph of
// brute force, bit for bit, and each UAV's nearest neighbour's squared distance, at every width
// of its distance test this CPU runs, with the UAVs as given and in cell order; anything else
// traps.

#include "wingflock/neighbors.hpp"

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

namespace {

using wingflock::NeighborGraph;
using wingflock::NeighborGrid;
using wingflock::Vec3;

void expect(bool holds) {
  if (!holds) __builtin_trap();
}

/// Each UAV's smallest squared distance to a neighbour in the graph, infinity for none.
std::vector<double> nearest_of(const std::vector<Vec3>& q, const NeighborGraph& graph) {
  std::vector<double> nearest2(q.size(), std::numeric_limits<double>::infinity());
  for (std::size_t i = 0; i < q.size(); ++i) {
    for (const std::int32_t j : graph.of(i)) {
      const double d2 = wingflock::squared_distance(q[i], q[static_cast<std::size_t>(j)]);
      nearest2[i] = d2 < nearest2[i] ? d2 : nearest2[i];
    }
  }
  return nearest2;
}

/// The grid's graph and nearest neighbours of q against brute force's, `lanes` candidates at
/// a time.
void check(const std::vector<Vec3>& q, double r, int lanes) {
  NeighborGraph brute, grid;
  NeighborGrid scratch;
  scratch.lanes = lanes;
  std::vector<double> nearest2(q.size());
  wingflock::find_neighbors_brute_force(q, r, brute);
  wingflock::find_neighbors_grid(q, r, grid, scratch, false, nearest2);
  expect(grid.offsets == brute.offsets && grid.indices == brute.indices);
  expect(nearest2 == nearest_of(q, brute));
  (void)wingflock::cell_order(q, r, scratch);
  std::vector<Vec3> arranged;
  for (const std::int32_t i : scratch.order) arranged.push_back(q[static_cast<std::size_t>(i)]);
  wingflock::adopt_cell_order(scratch);
  wingflock::find_neighbors_brute_force(arranged, r, brute);
  wingflock::find_neighbors_grid(arranged, r, grid, scratch, true, nearest2);
  expect(grid.offsets == brute.offsets && grid.indices == brute.indices);
  expect(nearest2 == nearest_of(arranged, brute));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  // The first byte picks the radius; then every 6 bytes are a UAV: three 16-bit coordinates in
  // steps of r / 4, so pairs at r exactly, on cell borders and in one cell are common, the
  // low bit of each nudging it by a few ulps.
  constexpr double radii[] = {25.0, 12.5, 1.0, 0.1, 40.0, 3.0, 1e-3, 1e3};
  const double r = radii[data[0] % 8];
  std::vector<Vec3> q;
  for (std::size_t at = 1; at + 6 <= size && q.size() < 256; at += 6) {
    Vec3 p;
    for (int k = 0; k < 3; ++k) {
      std::int16_t v;
      std::memcpy(&v, data + at + 2 * static_cast<std::size_t>(k), sizeof v);
      double c = (r / 4.0) * static_cast<double>(v >> 1);
      if ((v & 1) != 0) c = c * (1.0 + 4.0 * 2.220446049250313e-16) + 1e-300;
      p(k) = c;
    }
    q.push_back(p);
  }
  check(q, r, 2);
  if (wingflock::grid_lanes() == 8) check(q, r, 8);
  return 0;
}
