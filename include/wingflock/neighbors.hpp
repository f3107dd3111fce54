#pragma once
/// The neighbour graph N_i(t) (eq. 6), computed once per step from the snapshot.

#include "wingflock/math.hpp"

#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

namespace wingflock {

/// Undirected neighbour graph in compressed-row form: the neighbours of UAV i are
/// indices[offsets[i] .. offsets[i+1]), ascending.
struct NeighborGraph {
  std::vector<std::int64_t> offsets;  ///< (n_uav + 1) row offsets into indices
  std::vector<std::int32_t> indices;  ///< (2 x edges) neighbour indices, ascending per row

  [[nodiscard]] std::size_t size() const { return offsets.empty() ? 0 : offsets.size() - 1; }
  [[nodiscard]] std::span<const std::int32_t> of(std::size_t i) const {
    const auto b = static_cast<std::size_t>(offsets[i]);
    const auto e = static_cast<std::size_t>(offsets[i + 1]);
    return {indices.data() + b, e - b};
  }
  [[nodiscard]] std::size_t degree(std::size_t i) const {
    return static_cast<std::size_t>(offsets[i + 1] - offsets[i]);
  }
  [[nodiscard]] std::size_t edge_count() const { return indices.size() / 2; }
};

/// N_i = { j != i : ||q_i - q_j|| <= r } (eq. 6) by testing every pair: O(n^2), the reference.
/// The test compares squared distances, which is symmetric in i and j bit for bit.
void find_neighbors_brute_force(std::span<const Vec3> q, double r, NeighborGraph& graph);

/// A neighbour graph as an n x n bit matrix: row i is words() words, and bit j % 64 of its word
/// j / 64 is set when j is a neighbour of i. What the pass over the pairs of a small swarm
/// leaves (neighbours_and_sums): at the paper's size a tenth of the rows' bytes, compared in
/// n words, its components grown a row at a time.
struct BitGraph {
  std::size_t n = 0;                ///< vertices; 0: no graph
  std::vector<std::uint64_t> bits;  ///< (n x words()) the rows

  [[nodiscard]] bool empty() const { return n == 0; }
  [[nodiscard]] std::size_t size() const { return n; }
  [[nodiscard]] std::size_t words() const { return (n + 63) / 64; }
  [[nodiscard]] std::span<const std::uint64_t> row(std::size_t i) const {
    return {bits.data() + i * words(), words()};
  }
  /// Calls f(j) for each neighbour j >= from of i, ascending.
  template <class F>
  void for_each_neighbour(std::size_t i, F&& f, std::size_t from = 0) const {
    const std::span<const std::uint64_t> words_of_i = row(i);
    for (std::size_t w = from / 64; w < words_of_i.size(); ++w) {
      std::uint64_t word = words_of_i[w];
      if (w == from / 64) word &= ~std::uint64_t{0} << (from % 64);
      for (; word != 0; word &= word - 1) {
        f(static_cast<std::int32_t>(64 * w + static_cast<std::size_t>(std::countr_zero(word))));
      }
    }
  }
  bool operator==(const BitGraph&) const = default;
};

/// The graph whose row i lists, ascending, the neighbours of i in `bits`.
void graph_from_bits(const BitGraph& bits, NeighborGraph& graph);

/// The bit matrix of a graph's rows.
[[nodiscard]] BitGraph bit_graph_of(const NeighborGraph& graph);

/// The cells of a grid search's last build, for a later search on the same positions, or on
/// positions within the build's skin of them (cells_hold).
struct CellGeometry {
  bool valid = false;          ///< false until a build completes
  std::size_t n = 0;           ///< UAVs
  double r = 0.0;              ///< the radius they were built for
  double skin = 0.0;           ///< the skin they were built with [m] (NeighborGrid::skin)
  bool anchored = false;       ///< NeighborGrid::anchor holds these cells' anchors
  double h = 0.0;              ///< cell width, a hair more than r + skin
  Vec3 lo = Vec3::Zero();      ///< the lowest corner of the UAVs' bounding box
  std::array<std::uint64_t, 3> dims{1, 1, 1};  ///< cells along x, y, z, margins included
  bool in_order = false;       ///< the UAVs were in cell order: grid.order is the identity
  bool dense = false;          ///< cells by a table (cell_start), else by sorted keys (sorted_cell)
};

/// Scratch storage of the grid search, reused from step to step.
struct NeighborGrid {
  std::vector<std::uint64_t> cell;        ///< (n_uav) cell key of each UAV
  std::vector<std::int32_t> order;        ///< (n_uav) UAV indices sorted by (cell, index)
  std::vector<std::uint64_t> sorted_cell; ///< (n_uav) cell keys in that order (sparse grids)
  std::vector<std::int32_t> cell_start;   ///< (cells + 1) start of each cell in order (dense grids)
  std::vector<Vec3> sorted_q;             ///< (n_uav) positions in that order, unless already in it
  /// (threads) the counting sort's strays: each part's UAVs whose cells another part holds
  std::vector<std::vector<std::int32_t>> strays;
  std::vector<std::vector<std::int32_t>> rows;  ///< buffers of the rows found per chunk of `order`, before they move into the graph
  CellGeometry geometry;                  ///< the cells of the last build
  /// How much wider than r the cells are built [m], >= 0. A pair within r is then found in
  /// neighbouring cells as long as neither UAV has moved more than skin / 2 along an axis
  /// from where the build saw it (cells_hold), so a moving swarm keeps its cells, and its
  /// order, for several steps. With 0 the cells are a hair wider than r and hold only for
  /// the build's own positions.
  double skin = 0.0;
  /// (n_uav, with a skin) each UAV's position when the cells were built, rounded to float (12 B
  /// a UAV; within_skin allows for the rounding), by index of q (a search's own build), or by
  /// new place (cell_order's build, once adopt_cell_order has them); the skin is measured from
  /// it. Empty without a skin.
  std::vector<Eigen::Vector3f> anchor;
  /// Candidates the distance test takes at a time: 2 (SSE2), 8 (AVX-512, where grid_lanes()
  /// is 8), or 0 for grid_lanes(). Every width finds the same graph; tests and benchmarks set it.
  int lanes = 0;
};

/// The widest distance test the grid search runs on this CPU: 8 candidates at a time with
/// AVX-512 (F and VL, in GCC's and clang's x86-64 builds), else 2.
[[nodiscard]] int grid_lanes();

/// Sorts the UAVs by the cells of the grid search below: afterwards grid.order lists the
/// indices by (cell, index), cells in (x, y, z) order. UAVs stored in that order lie near the
/// UAVs they meet, and the search then needs no sort and no copy of positions. Returns
/// whether they are in that order already. The grid keeps the cells for a search on q; with a
/// skin, their anchors come with adopt_cell_order.
/// Throws std::invalid_argument for a position that is not finite.
[[nodiscard]] bool cell_order(std::span<const Vec3> q, double r, NeighborGrid& grid);

/// Tells the grid that the positions cell_order sorted now lie in grid.order's order (the
/// caller moved position grid.order[k] to place k, for every k), as `q`: its cells then hold
/// for them, and grid.order becomes the identity. With a skin the anchors become q.
/// Throws std::invalid_argument for a q of another size.
void adopt_cell_order(NeighborGrid& grid, std::span<const Vec3> q);

/// Whether q, a UAV's position now, lies within half the skin of its position when the cells
/// were built, along every axis, given that position rounded to float (`anchor`). Each axis
/// is tested against half the skin less 2^-23 |anchor|, which bounds the float's rounding;
/// the double difference's own rounding and the test's are covered by the cells' width, which
/// keeps a margin of 1e-9 of itself beyond r + skin (find_neighbors_grid). A UAV farther out
/// than 2^23 half-skins never holds, and is sorted again at every step.
[[nodiscard]] inline bool within_skin(const Vec3& q, const Eigen::Vector3f& anchor, double skin) {
  const double half = 0.5 * skin;
  const auto near = [half](double now, float then) {
    const double at = static_cast<double>(then);
    return std::abs(now - at) <= half - 0x1p-23 * std::abs(at);
  };
  return near(q.x(), anchor.x()) && near(q.y(), anchor.y()) && near(q.z(), anchor.z());
}

/// Whether every q[k] lies within_skin of anchor[k] (spans of one length): the cells built
/// with these anchors hold for q. What the step asks of its state's anchors, and cells_hold
/// of the grid's.
[[nodiscard]] inline bool all_within_skin(std::span<const Vec3> q, std::span<const Eigen::Vector3f> anchor,
                                          double skin) {
  bool all = true;
  for (std::size_t k = 0; k < q.size(); ++k) all = all && within_skin(q[k], anchor[k], skin);
  return all;
}

/// Whether the grid's last build kept anchors for n UAVs, radius r and its present skin (> 0):
/// what cells_hold asks before it reads the positions.
[[nodiscard]] bool anchored(const NeighborGrid& grid, std::size_t n, double r);

/// Whether the cells of the grid's last build hold for positions q: built with a skin for
/// q.size() UAVs, radius r and grid.skin, and every UAV within_skin of its anchor. Then
/// find_neighbors_grid may take them (same_positions). False without a skin: the grid keeps
/// no positions then.
[[nodiscard]] bool cells_hold(std::span<const Vec3> q, double r, const NeighborGrid& grid);

/// The same graph as find_neighbors_brute_force, bit for bit (same test, same order), by a
/// uniform grid of cubic cells a little larger than r + grid.skin: a UAV's neighbours lie in
/// its own cell and the 26 around it. When the swarm's bounding box has at most a few cells per
/// UAV, the UAVs are counting-sorted into a dense cell table (O(n)); otherwise cell keys are
/// sorted and searched (O(n log n)). Parallel over UAVs. Throws std::invalid_argument for a
/// grid.lanes this CPU cannot run, and for a position that is not finite, which has no cell
/// (brute force leaves such a UAV without neighbours).
///
/// nearest2: where given (q.size() entries), each UAV's smallest squared_distance to a
/// neighbour, infinity for none, as the distance test found them (the step hands them to the
/// metrics).
void find_neighbors_grid(std::span<const Vec3> q, double r, NeighborGraph& graph,
                         NeighborGrid& grid, std::span<double> nearest2 = {});

/// find_neighbors_grid in the cells the grid holds: those of its last build, for the same
/// positions (by cell_order, adopt_cell_order or a search with the same radius), or for
/// positions each within half the skin of its anchor (cells_hold). The caller vouches for
/// that; the grid checks only the count, the radius and the skin, and builds the cells anew
/// where they differ.
void find_neighbors_in_cells(std::span<const Vec3> q, double r, NeighborGraph& graph,
                             NeighborGrid& grid, std::span<double> nearest2 = {});

}  // namespace wingflock
