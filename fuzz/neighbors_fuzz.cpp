// libFuzzer target: any bytes as a swarm's positions. The grid search must find the graph of
// brute force, bit for bit, and each UAV's nearest neighbour's squared distance, at every width
// of its distance test this CPU runs, with the UAVs as given and in cell order, and with cells
// of a skin kept for the UAVs moved within it; anything else traps.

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
  wingflock::find_neighbors_grid(q, r, grid, scratch, nearest2);
  expect(grid.offsets == brute.offsets && grid.indices == brute.indices);
  expect(nearest2 == nearest_of(q, brute));
  (void)wingflock::cell_order(q, r, scratch);
  std::vector<Vec3> arranged;
  for (const std::int32_t i : scratch.order) arranged.push_back(q[static_cast<std::size_t>(i)]);
  wingflock::adopt_cell_order(scratch, arranged);
  wingflock::find_neighbors_brute_force(arranged, r, brute);
  wingflock::find_neighbors_in_cells(arranged, r, grid, scratch, nearest2);
  expect(grid.offsets == brute.offsets && grid.indices == brute.indices);
  expect(nearest2 == nearest_of(arranged, brute));
}

/// With a skin: the cells built on q, then every UAV moved by `moves` (up to half the skin
/// along each axis, the edge included). Where cells_hold says the cells hold, the search that
/// takes them must find brute force's graph of the moved UAVs.
void check_skin(const std::vector<Vec3>& q, const std::vector<Vec3>& moves, double r, double skin,
                int lanes) {
  if (q.empty()) return;  // no cells are built for no UAVs
  NeighborGraph brute, grid;
  NeighborGrid scratch;
  scratch.lanes = lanes;
  scratch.skin = skin;
  wingflock::find_neighbors_grid(q, r, grid, scratch);
  expect(scratch.anchor.size() == q.size());
  for (std::size_t i = 0; i < q.size(); ++i) expect(scratch.anchor[i] == q[i].cast<float>());
  std::vector<Vec3> moved = q;
  bool within = true;
  for (std::size_t i = 0; i < q.size(); ++i) {
    moved[i] += moves[i];
    within = within && moves[i].cwiseAbs().maxCoeff() <= 0.5 * skin;
  }
  const bool holds = wingflock::cells_hold(moved, r, scratch);
  // A move of more than half the skin (three quarters of it at least) is more than a
  // rounding beyond it: the cells must not hold.
  expect(within || !holds);
  if (!holds) return;
  std::vector<double> nearest2(q.size());
  wingflock::find_neighbors_brute_force(moved, r, brute);
  wingflock::find_neighbors_in_cells(moved, r, grid, scratch, nearest2);
  expect(grid.offsets == brute.offsets && grid.indices == brute.indices);
  expect(nearest2 == nearest_of(moved, brute));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  // The first byte picks the radius; then every 6 bytes are a UAV: three 16-bit coordinates in
  // steps of r / 4, so pairs at r exactly, on cell borders and in one cell are common, the
  // low bit of each nudging it by a few ulps.
  constexpr double radii[] = {25.0, 12.5, 1.0, 0.1, 40.0, 3.0, 1e-3, 1e3};
  const double r = radii[data[0] % 8];
  // The skin, from the same byte: 0.1 to 0.8 of r. Each UAV's move along an axis is -1, -1/2,
  // 0, 1/2 or 1 times half the skin, from its coordinate's bits, or with the byte's bit 6 up
  // to twice that, where the cells must not hold unless every move is within half the skin.
  const double skin = r * 0.1 * static_cast<double>(1 + (data[0] / 8) % 8);
  const bool wide = (data[0] & 64) != 0;
  std::vector<Vec3> q, moves;
  for (std::size_t at = 1; at + 6 <= size && q.size() < 256; at += 6) {
    Vec3 p, move;
    for (int k = 0; k < 3; ++k) {
      std::int16_t v;
      std::memcpy(&v, data + at + 2 * static_cast<std::size_t>(k), sizeof v);
      double c = (r / 4.0) * static_cast<double>(v >> 1);
      if ((v & 1) != 0) c = c * (1.0 + 4.0 * 2.220446049250313e-16) + 1e-300;
      p(k) = c;
      const auto step = static_cast<std::uint16_t>(v) % (wide ? 9 : 5);
      move(k) = 0.25 * skin * (static_cast<double>(step) - (wide ? 4.0 : 2.0));
    }
    q.push_back(p);
    moves.push_back(move);
  }
  check(q, r, 2);
  check_skin(q, moves, r, skin, 2);
  if (wingflock::grid_lanes() == 8) {
    check(q, r, 8);
    check_skin(q, moves, r, skin, 8);
  }
  return 0;
}
