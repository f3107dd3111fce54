#include "wingflock/neighbors.hpp"

#include "parallel.hpp"

#include <algorithm>
#include <cmath>
#include <array>
#include <numeric>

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

void find_neighbors_grid(std::span<const Vec3> q, double r, NeighborGraph& graph,
                         NeighborGrid& grid) {
  const std::size_t n = q.size();
  const double r2 = r * r;
  graph.offsets.assign(n + 1, 0);
  graph.indices.clear();
  if (n == 0) return;

  // Cells a hair wider than r: with |dx| <= r the two cell indices differ by at most 1 even
  // after the rounding of (x - x_min) / h (its error is ~1e-16 relative; the margin 1e-9).
  const double h = r * (1.0 + 1e-9);
  Vec3 lo = q[0];
  for (const Vec3& p : q) lo = lo.cwiseMin(p);
  std::array<std::uint64_t, 3> dims{1, 1, 1};
  const auto coord = [&](const Vec3& p, int k) {
    return static_cast<std::uint64_t>(std::floor((p(k) - lo(k)) / h)) + 1;  // >= 1: room for -1
  };
  for (const Vec3& p : q) {
    for (int k = 0; k < 3; ++k) dims[static_cast<std::size_t>(k)] = std::max(dims[static_cast<std::size_t>(k)], coord(p, k) + 2);
  }
  const auto key = [&](std::uint64_t cx, std::uint64_t cy, std::uint64_t cz) {
    return (cx * dims[1] + cy) * dims[2] + cz;
  };

  // Sort UAVs by (cell key, index): by counting into a dense cell table when the bounding box
  // holds few cells per UAV, else by a comparison sort searched with binary searches.
  grid.cell.resize(n);
  grid.order.resize(n);
  detail::parallel_for(n, [&](std::size_t i) { grid.cell[i] = key(coord(q[i], 0), coord(q[i], 1), coord(q[i], 2)); });
  const double cells = static_cast<double>(dims[0]) * static_cast<double>(dims[1]) * static_cast<double>(dims[2]);
  const bool dense = cells <= 4.0 * static_cast<double>(n) + 1024.0;
  if (dense) {
    grid.cell_start.assign(static_cast<std::size_t>(cells) + 1, 0);
    for (std::size_t i = 0; i < n; ++i) ++grid.cell_start[grid.cell[i] + 1];
    for (std::size_t c = 1; c < grid.cell_start.size(); ++c) grid.cell_start[c] += grid.cell_start[c - 1];
    std::vector<std::int64_t>& fill = grid.cell_start;  // advanced per cell, then restored
    for (std::size_t i = 0; i < n; ++i) {
      grid.order[static_cast<std::size_t>(fill[grid.cell[i]]++)] = static_cast<std::int32_t>(i);
    }
    for (std::size_t c = grid.cell_start.size() - 1; c > 0; --c) grid.cell_start[c] = grid.cell_start[c - 1];
    grid.cell_start[0] = 0;
  } else {
    grid.sorted_cell.resize(n);
    std::iota(grid.order.begin(), grid.order.end(), 0);
    std::sort(grid.order.begin(), grid.order.end(), [&](std::int32_t a, std::int32_t b) {
      const auto ua = static_cast<std::size_t>(a), ub = static_cast<std::size_t>(b);
      return grid.cell[ua] != grid.cell[ub] ? grid.cell[ua] < grid.cell[ub] : a < b;
    });
    for (std::size_t k = 0; k < n; ++k) grid.sorted_cell[k] = grid.cell[static_cast<std::size_t>(grid.order[k])];
  }

  // Positions in cell order (exact copies), so a cell's candidates lie next to each other.
  grid.sorted_q.resize(n);
  detail::parallel_for(n, [&](std::size_t k) { grid.sorted_q[k] = q[static_cast<std::size_t>(grid.order[k])]; });

  // Visits the candidates of UAV i: the 3 x 3 columns of cells around its own, each a
  // contiguous key range [z - 1, z + 1], hence a contiguous stretch of `order`.
  const auto visit = [&](std::size_t i, auto&& take) {
    const std::uint64_t cx = coord(q[i], 0), cy = coord(q[i], 1), cz = coord(q[i], 2);
    for (std::uint64_t x = cx - 1; x <= cx + 1; ++x) {
      for (std::uint64_t y = cy - 1; y <= cy + 1; ++y) {
        std::size_t first = 0, last = 0;
        if (dense) {
          first = static_cast<std::size_t>(grid.cell_start[key(x, y, cz - 1)]);
          last = static_cast<std::size_t>(grid.cell_start[key(x, y, cz + 1) + 1]);
        } else {
          const auto begin = grid.sorted_cell.begin();
          const auto at = std::lower_bound(begin, grid.sorted_cell.end(), key(x, y, cz - 1));
          first = static_cast<std::size_t>(at - begin);
          last = static_cast<std::size_t>(std::upper_bound(at, grid.sorted_cell.end(), key(x, y, cz + 1)) - begin);
        }
        for (std::size_t k = first; k < last; ++k) {
          const auto j = static_cast<std::size_t>(grid.order[k]);
          if (j != i && (q[i] - grid.sorted_q[k]).squaredNorm() <= r2) take(j);
        }
      }
    }
  };

  // One search per UAV, in cell order (consecutive queries scan the same cells), in fixed
  // chunks of `order` whatever the thread count: each chunk collects its rows, sorted
  // ascending as brute force leaves them; then the offsets; then the rows move into place.
  constexpr std::size_t chunk = 512;
  const std::size_t chunks = (n + chunk - 1) / chunk;
  if (grid.rows.size() < chunks) grid.rows.resize(chunks);
  const auto chunk_end = [&](std::size_t c) { return std::min(n, (c + 1) * chunk); };
  detail::parallel_for(chunks, [&](std::size_t c) {
    std::vector<std::int32_t>& rows = grid.rows[c];
    rows.clear();
    for (std::size_t k = c * chunk; k < chunk_end(c); ++k) {
      const auto i = static_cast<std::size_t>(grid.order[k]);
      const std::size_t start = rows.size();
      visit(i, [&](std::size_t j) { rows.push_back(static_cast<std::int32_t>(j)); });
      std::sort(rows.begin() + static_cast<std::ptrdiff_t>(start), rows.end());
      graph.offsets[i + 1] = static_cast<std::int64_t>(rows.size() - start);
    }
  }, detail::parallel_min_chunks);
  for (std::size_t i = 0; i < n; ++i) graph.offsets[i + 1] += graph.offsets[i];
  graph.indices.resize(static_cast<std::size_t>(graph.offsets[n]));
  detail::parallel_for(chunks, [&](std::size_t c) {
    const std::int32_t* from = grid.rows[c].data();
    for (std::size_t k = c * chunk; k < chunk_end(c); ++k) {
      const auto i = static_cast<std::size_t>(grid.order[k]);
      const auto degree = static_cast<std::size_t>(graph.offsets[i + 1] - graph.offsets[i]);
      std::copy(from, from + degree, graph.indices.begin() + graph.offsets[i]);
      from += degree;
    }
  }, detail::parallel_min_chunks);
}

}  // namespace wingflock
