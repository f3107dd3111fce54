#include "wingflock/neighbors.hpp"

#include "test_support.hpp"

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <numeric>
#include <string>
#include <random>
#include <stdexcept>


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

/// The distance tests this CPU runs: 2 lanes everywhere, 8 with AVX-512.
std::vector<int> lane_widths() {
  if (grid_lanes() == 8) return {2, 8};
  std::cout << "[ NOTE     ] no AVX-512 on this CPU: the 8-lane distance test is not run\n";
  return {2};
}

/// The grid's graph must equal brute force's exactly: offsets and indices, element for element,
/// and each UAV's nearest neighbour; for the swarm as given and stored in cell order (the
/// search's other path: no sort, no copy), with the cells built for the search, taken from an
/// earlier build and adopted from the sort; with every distance test this CPU runs.
void expect_same_graph(const std::vector<Vec3>& q, double r, const char* what, int lanes) {
  NeighborGraph brute, grid;
  NeighborGrid scratch;
  scratch.lanes = lanes;
  std::vector<double> nearest2(q.size(), -1.0);
  const auto expect_brute = [&](const std::vector<Vec3>& at, const char* cells) {
    EXPECT_EQ(grid.offsets, brute.offsets) << what << ", " << cells << lanes << " lanes";
    EXPECT_EQ(grid.indices, brute.indices) << what << ", " << cells << lanes << " lanes";
    EXPECT_EQ(nearest2, test::nearest_of(at, brute)) << what << ", " << cells << lanes << " lanes";
    std::fill(nearest2.begin(), nearest2.end(), -1.0);
  };
  find_neighbors_brute_force(q, r, brute);
  find_neighbors_grid(q, r, grid, scratch, nearest2);
  expect_brute(q, "");
  find_neighbors_in_cells(q, r, grid, scratch, nearest2);  // the cells of the search before
  expect_brute(q, "cells reused, ");

  (void)cell_order(q, r, scratch);
  std::vector<Vec3> arranged;
  for (const std::int32_t i : scratch.order) arranged.push_back(q[static_cast<std::size_t>(i)]);
  // The cells of the sort, adopted for the positions in their new order.
  adopt_cell_order(scratch, arranged);
  find_neighbors_brute_force(arranged, r, brute);
  find_neighbors_in_cells(arranged, r, grid, scratch, nearest2);
  expect_brute(arranged, "cells of the sort adopted, ");
  EXPECT_TRUE(cell_order(arranged, r, scratch)) << what;
  find_neighbors_grid(arranged, r, grid, scratch, nearest2);
  expect_brute(arranged, "in cell order, ");
}

void expect_same_graph(const std::vector<Vec3>& q, double r, const char* what) {
  for (const int lanes : lane_widths()) expect_same_graph(q, r, what, lanes);
}

TEST(NeighborsGrid, CellOrderSortsByCellAndIndex) {
  // Cells are r (1 + 1e-9) wide from the smallest coordinates, keyed x, then y, then z.
  const std::vector<Vec3> q{{60, 0, 0}, {0, 30, 0}, {1, 1, 0}, {0, 0, 30}, {2, 2, 1}, {30, 0, 0}};
  NeighborGrid grid;
  EXPECT_FALSE(cell_order(q, 25.0, grid));
  EXPECT_EQ(grid.order, (std::vector<std::int32_t>{2, 4, 3, 1, 5, 0}));
  EXPECT_TRUE(cell_order(std::vector<Vec3>{{1, 1, 0}, {2, 2, 1}, {0, 0, 30}}, 25.0, grid));
  EXPECT_EQ(grid.order, (std::vector<std::int32_t>{0, 1, 2}));
  EXPECT_TRUE(cell_order({}, 25.0, grid));
}

TEST(NeighborsGrid, CountingSortByPartsIsOneStableSortForAnyThreadCount) {
  // A compact swarm (the dense cell table): the counting sort runs in parts of the key range,
  // one per thread, each reading its own UAVs and the others' strays; order and table must be
  // those of one stable sort. In random order (almost every UAV a stray), and in cell order
  // with a few UAVs moved across the swarm, as a step leaves it (few strays, some of them
  // into every other part, several in one cell).
  std::mt19937_64 gen(9);
  std::uniform_real_distribution<double> uni(-600.0, 600.0);
  std::vector<Vec3> random;
  for (int k = 0; k < 30000; ++k) random.emplace_back(uni(gen), uni(gen), 100.0 + 0.02 * uni(gen));
  std::vector<Vec3> stirred;
  {
    NeighborGrid grid;
    (void)cell_order(random, 25.0, grid);
    for (const std::int32_t i : grid.order) stirred.push_back(random[static_cast<std::size_t>(i)]);
    for (std::size_t k = 0; k < 300; ++k) {
      const std::size_t from = gen() % stirred.size(), to = gen() % stirred.size();
      stirred[from] = k % 3 == 0 ? stirred[to] : Vec3(uni(gen), uni(gen), 100.0);
    }
  }
  for (const auto* q : {&random, &stirred}) {
    for (const int threads : {1, 2, 3, 4}) {
      const test::Threads use(threads);
      NeighborGrid grid;
      EXPECT_FALSE(cell_order(*q, 25.0, grid));
      std::vector<std::int32_t> reference(q->size());
      std::iota(reference.begin(), reference.end(), 0);
      std::stable_sort(reference.begin(), reference.end(), [&](std::int32_t a, std::int32_t b) {
        return grid.cell[static_cast<std::size_t>(a)] < grid.cell[static_cast<std::size_t>(b)];
      });
      const char* what = q == &random ? "random order" : "stirred cell order";
      EXPECT_EQ(grid.order, reference) << what << ", " << threads << " threads";
      ASSERT_FALSE(grid.cell_start.empty());
      std::vector<std::uint64_t> sorted(grid.cell);
      std::sort(sorted.begin(), sorted.end());
      for (std::size_t c = 0; c < grid.cell_start.size(); ++c) {
        const auto before = std::lower_bound(sorted.begin(), sorted.end(), c) - sorted.begin();
        ASSERT_EQ(grid.cell_start[c], before) << "cell " << c << ", " << what << ", " << threads << " threads";
      }
    }
  }
}

TEST(NeighborsGrid, MatchesBruteForceOnRandomSwarms) {
  std::mt19937_64 gen(4);
  for (const double extent : {10.0, 80.0, 400.0, 2e6}) {
    std::uniform_real_distribution<double> uni(-extent, extent);
    std::vector<Vec3> q;
    for (int k = 0; k < 700; ++k) q.emplace_back(uni(gen), uni(gen), 100.0 + 0.1 * uni(gen));
    expect_same_graph(q, 25.0, "random");
  }
}

TEST(NeighborsGrid, PairsExactlyAtRadiusAndOnCellBorders) {
  // A lattice of spacing exactly r: every axis neighbour sits at distance r, on a cell border
  // (cells are r (1 + 1e-9) wide); diagonal ones at r sqrt(2) are out.
  std::vector<Vec3> q;
  for (int x = -3; x <= 3; ++x) {
    for (int y = -3; y <= 3; ++y) {
      for (int z = 0; z < 3; ++z) q.emplace_back(25.0 * x, 25.0 * y, 100.0 + 25.0 * z);
    }
  }
  expect_same_graph(q, 25.0, "lattice at r");
  NeighborGraph g;
  NeighborGrid scratch;
  find_neighbors_grid(q, 25.0, g, scratch);
  EXPECT_EQ(g.degree(3 * (3 * 7 + 3) + 1), 6u);  // an inner point: its 6 axis neighbours
  // Points straddling cell borders by an ulp, and at exactly r across a border.
  const double b = 25.0 * (1.0 + 1e-9);
  expect_same_graph({{0, 0, 0}, {std::nextafter(b, 0.0), 0, 0}, {b, 0, 0}, {b + 25.0, 0, 0},
                     {-25.0, 0, 0}, {0, 25.0, 0}, {0, 0, -25.0}},
                    25.0, "borders");
}

TEST(NeighborsGrid, PairsAtRadiusByTheUlpInAnyDirection) {
  // Pairs a distance r apart in random directions near the origin, the far point moved by up
  // to two ulps in each coordinate, so that the squared distances straddle r^2 at the last
  // bit, where another order of the sum of squares would decide otherwise (counted below: the
  // test would see such a change). Up to two more UAVs near the first put the pair's
  // candidates in either lane of the grid's two-at-a-time test and in its odd tail.
  std::mt19937_64 gen(11);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> uni(-10.0, 10.0), near(-1.0, 1.0);
  std::uniform_int_distribution<int> ulps(-2, 2), extra(0, 2);
  const double r = 25.0, r2 = r * r;
  int decided_otherwise = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    const Vec3 centre(uni(gen), uni(gen), uni(gen));
    const Vec3 direction = Vec3(normal(gen), normal(gen), normal(gen)).normalized();
    Vec3 far = centre + r * direction;
    for (Eigen::Index k = 0; k < 3; ++k) {
      for (int step = ulps(gen); step != 0; step += step > 0 ? -1 : 1) {
        far(k) = std::nextafter(far(k), step > 0 ? HUGE_VAL : -HUGE_VAL);
      }
    }
    const Vec3 d = centre - far;
    const double other_order = d.x() * d.x() + (d.y() * d.y() + d.z() * d.z());
    decided_otherwise += (squared_distance(centre, far) <= r2) != (other_order <= r2);
    std::vector<Vec3> q{centre, far};
    for (int k = extra(gen); k > 0; --k) {
      q.insert(q.begin(), centre + Vec3(near(gen), near(gen), near(gen)));
    }
    expect_same_graph(q, r, "a pair at r by the ulp");
    if (HasFailure()) break;
  }
  EXPECT_GT(decided_otherwise, 20);
}

TEST(NeighborsGrid, GraphReusedFromALargerOrSmallerSwarm) {
  // The search writes every entry of the graph it is given, whatever that graph held.
  std::mt19937_64 gen(5);
  std::uniform_real_distribution<double> uni(-100.0, 100.0);
  NeighborGraph graph, brute;
  NeighborGrid scratch;
  for (const int n : {900, 300, 1200, 0, 500}) {
    std::vector<Vec3> q;
    for (int k = 0; k < n; ++k) q.emplace_back(uni(gen), uni(gen), 100.0 + 0.1 * uni(gen));
    find_neighbors_grid(q, 25.0, graph, scratch);
    find_neighbors_brute_force(q, 25.0, brute);
    EXPECT_EQ(graph.offsets, brute.offsets) << n;
    EXPECT_EQ(graph.indices, brute.indices) << n;
  }
}

TEST(NeighborsGrid, IndicesKeptAsTheCountDriftsAndBoundedWhenItFalls) {
  // As a run's swarm contracts its neighbour count rises a little each step: the indices keep
  // their block (no reallocation, no fresh pages) while the count stays within their spare
  // eighth, and hold at most 1.25 x the count once it falls.
  std::mt19937_64 gen(8);
  std::uniform_real_distribution<double> uni(-150.0, 150.0);
  std::vector<Vec3> q;
  for (int k = 0; k < 3000; ++k) q.emplace_back(uni(gen), uni(gen), 100.0 + 0.05 * uni(gen));
  NeighborGraph graph, brute;
  NeighborGrid scratch;
  find_neighbors_grid(q, 25.0, graph, scratch);
  const std::int32_t* const block = graph.indices.data();
  const std::size_t first = graph.indices.size();
  for (int step = 1; step <= 5; ++step) {
    for (Vec3& p : q) p.head<2>() *= 0.997;  // about 0.6 % more pairs within r a step
    find_neighbors_grid(q, 25.0, graph, scratch);
    find_neighbors_brute_force(q, 25.0, brute);
    ASSERT_EQ(graph.indices, brute.indices) << step;
    ASSERT_GT(graph.indices.size(), first);
    EXPECT_LE(graph.indices.size(), first + first / 8);
    EXPECT_EQ(graph.indices.data(), block) << step;
  }
  for (Vec3& p : q) p.head<2>() *= 2.0;  // a quarter of the pairs
  find_neighbors_grid(q, 25.0, graph, scratch);
  find_neighbors_brute_force(q, 25.0, brute);
  EXPECT_EQ(graph.indices, brute.indices);
  EXPECT_LE(static_cast<double>(graph.indices.capacity()),
            1.25 * static_cast<double>(graph.indices.size()));
}

TEST(NeighborsGrid, RowsStraightIntoTheGraphForAnyThreadCountAndRoomLeft) {
  // UAVs in cell order, as the step keeps them: the first chunks' rows go straight into the
  // graph's indices while the last search's entries have room, the others are moved after.
  // The same graph as brute force for every room: the same entries again, fewer than the
  // first thread's rows (the room runs out inside a chunk), and many more (the indices are
  // reallocated, the rows written straight into them kept).
  std::mt19937_64 gen(12);
  const auto swarm_in_cell_order = [&gen](double half) {
    std::uniform_real_distribution<double> uni(-half, half);
    std::vector<Vec3> q;
    for (int k = 0; k < 3000; ++k) q.emplace_back(uni(gen), uni(gen), 100.0 + 0.01 * uni(gen));
    NeighborGrid cells;
    (void)cell_order(q, 25.0, cells);
    std::vector<Vec3> sorted;
    for (const std::int32_t i : cells.order) sorted.push_back(q[static_cast<std::size_t>(i)]);
    return sorted;
  };
  const std::vector<Vec3> dense = swarm_in_cell_order(150.0), sparse = swarm_in_cell_order(900.0);
  NeighborGraph dense_brute, sparse_brute;
  find_neighbors_brute_force(dense, 25.0, dense_brute);
  find_neighbors_brute_force(sparse, 25.0, sparse_brute);
  ASSERT_GT(dense_brute.indices.size(), 20 * sparse_brute.indices.size());
  for (const int threads : {1, 2, 3, 4}) {
    const test::Threads use(threads);
    NeighborGraph graph;
    NeighborGrid scratch;
    for (const bool is_dense : {true, true, false, true, false, false}) {
      find_neighbors_grid(is_dense ? dense : sparse, 25.0, graph, scratch);
      const NeighborGraph& brute = is_dense ? dense_brute : sparse_brute;
      ASSERT_EQ(graph.offsets, brute.offsets) << threads << " threads";
      ASSERT_EQ(graph.indices, brute.indices) << threads << " threads";
    }
  }
}

TEST(NeighborsGrid, DenseAndSparseTablesAgree) {
  // A compact swarm takes the dense cell table, a widely spread one the sorted keys; both
  // must match brute force (MatchesBruteForceOnRandomSwarms covers both extents too).
  std::vector<Vec3> compact, spread;
  for (int k = 0; k < 400; ++k) {
    compact.emplace_back(3.0 * (k % 20), 3.0 * (k / 20), 100.0);
    spread.emplace_back(1e5 * (k % 20), 1e5 * (k / 20) + (k % 3), 100.0 + 7.0 * (k % 2));
  }
  expect_same_graph(compact, 25.0, "dense table");
  expect_same_graph(spread, 25.0, "sorted keys");
  NeighborGraph g;
  NeighborGrid scratch;
  find_neighbors_grid(compact, 25.0, g, scratch);
  EXPECT_FALSE(scratch.cell_start.empty());
}

TEST(NeighborsGrid, CellsAreReusedOnlyForTheSameCountAndRadius) {
  std::mt19937_64 gen(8);
  std::uniform_real_distribution<double> uni(-100.0, 100.0);
  std::vector<Vec3> q;
  for (int k = 0; k < 600; ++k) q.emplace_back(uni(gen), uni(gen), 0.1 * uni(gen));
  NeighborGrid scratch;
  NeighborGraph grid, brute;
  EXPECT_THROW(adopt_cell_order(scratch, q), std::logic_error);  // no cells yet
  find_neighbors_grid(q, 25.0, grid, scratch);
  // Another radius, then fewer UAVs: the cells are built anew, whatever the caller says.
  find_neighbors_in_cells(q, 12.0, grid, scratch);
  find_neighbors_brute_force(q, 12.0, brute);
  EXPECT_EQ(grid.indices, brute.indices);
  q.resize(300);
  find_neighbors_in_cells(q, 12.0, grid, scratch);
  find_neighbors_brute_force(q, 12.0, brute);
  EXPECT_EQ(grid.offsets, brute.offsets);
  EXPECT_EQ(grid.indices, brute.indices);
}

TEST(NeighborsGrid, CellsWithASkinHoldWhileEveryUavStaysWithinIt) {
  // A swarm, flat and deep, built once with a skin of 10 m; then every UAV moved anywhere
  // within half the skin of where the build saw it (a few to the edge, +-5 m less the
  // anchors' float rounding): the cells hold, and the search that takes them gives brute
  // force's graph, bit for bit, with every distance test.
  constexpr double r = 25.0, skin = 10.0;
  for (const double depth : {0.02, 1.0}) {
    std::mt19937_64 gen(21);
    std::uniform_real_distribution<double> uni(-300.0, 300.0), move(-0.5 * skin, 0.5 * skin);
    std::vector<Vec3> anchor;
    for (int k = 0; k < 3000; ++k) anchor.emplace_back(uni(gen), uni(gen), 100.0 + depth * uni(gen));
    for (const int lanes : lane_widths()) {
      NeighborGrid scratch;
      scratch.lanes = lanes;
      scratch.skin = skin;
      NeighborGraph grid, brute;
      EXPECT_FALSE(cells_hold(anchor, r, scratch));  // no cells yet
      find_neighbors_grid(anchor, r, grid, scratch);
      ASSERT_EQ(scratch.anchor, test::floats_of(anchor));
      EXPECT_TRUE(cells_hold(anchor, r, scratch));
      for (int round = 0; round < 12; ++round) {
        std::vector<Vec3> q = anchor;
        for (std::size_t i = 0; i < q.size(); ++i) {
          for (Eigen::Index a = 0; a < 3; ++a) {
            q[i](a) += i % 97 == 0 ? (gen() % 2 == 0 ? 0.4999 : -0.4999) * skin : move(gen);
          }
        }
        ASSERT_TRUE(cells_hold(q, r, scratch)) << "depth " << depth << ", round " << round;
        std::vector<double> nearest2(q.size(), -1.0);
        find_neighbors_in_cells(q, r, grid, scratch, nearest2);
        find_neighbors_brute_force(q, r, brute);
        EXPECT_EQ(grid.offsets, brute.offsets) << "depth " << depth << ", " << lanes << " lanes";
        EXPECT_EQ(grid.indices, brute.indices) << "depth " << depth << ", " << lanes << " lanes";
        EXPECT_EQ(nearest2, test::nearest_of(q, brute)) << "depth " << depth << ", " << lanes << " lanes";
        EXPECT_EQ(scratch.anchor, test::floats_of(anchor));  // the cells were not built again
      }
      // One UAV half the skin from its float anchor, on the side away from where it was: a
      // hair (the float's rounding) beyond half the skin, and they no longer hold.
      std::vector<Vec3> q = anchor;
      const double rounded = static_cast<double>(scratch.anchor[1234].y());
      ASSERT_NE(rounded, anchor[1234].y());
      q[1234].y() = rounded + std::copysign(0.5 * skin, rounded - anchor[1234].y());
      ASSERT_GT(std::abs(q[1234].y() - anchor[1234].y()), 0.5 * skin);
      EXPECT_FALSE(cells_hold(q, r, scratch));
    }
  }
}

TEST(NeighborsGrid, CellsWithASkinFailAsSoonAsAPairCouldSlipBetweenThem) {
  // Cells 35 m wide (r + skin; from x = 0, the first UAV). UAVs 1 and 2 lie in cells two
  // apart, 35.2 m from each other. Each may move 5 m (half the skin) towards the other and
  // stay out of range (25.2 m; 4.999 m, as the anchors' float rounding allows); at 6 m each
  // they are within r (23.2 m), and the cells must not hold, since the search would not pair
  // UAVs two cells apart.
  constexpr double r = 25.0, skin = 10.0;
  const std::vector<Vec3> anchor{{0, 0, 100}, {34.9, 0, 100}, {70.1, 0, 100}, {200, 0, 100}};
  NeighborGrid scratch;
  scratch.skin = skin;
  NeighborGraph grid, brute;
  find_neighbors_grid(anchor, r, grid, scratch);
  for (const double by : {4.999, 6.0}) {
    std::vector<Vec3> q = anchor;
    q[1].x() += by;
    q[2].x() -= by;
    find_neighbors_brute_force(q, r, brute);
    EXPECT_EQ(brute.degree(1), by == 6.0 ? 1u : 0u);
    EXPECT_EQ(cells_hold(q, r, scratch), by < 5.0) << by << " m";
    if (by < 5.0) {
      find_neighbors_in_cells(q, r, grid, scratch);
      EXPECT_EQ(grid.indices, brute.indices);
    }
  }
  // Cells of another radius or skin, or of another count, never hold.
  EXPECT_FALSE(cells_hold(anchor, 20.0, scratch));
  scratch.skin = 5.0;
  EXPECT_FALSE(cells_hold(anchor, r, scratch));
  scratch.skin = skin;
  EXPECT_FALSE(cells_hold(std::vector<Vec3>(anchor.begin(), anchor.end() - 1), r, scratch));
  EXPECT_TRUE(cells_hold(anchor, r, scratch));
  // cell_order's cells have their anchors only once adopt_cell_order brings them.
  (void)cell_order(anchor, r, scratch);
  EXPECT_FALSE(cells_hold(anchor, r, scratch));
  std::vector<Vec3> arranged;
  for (const std::int32_t i : scratch.order) arranged.push_back(anchor[static_cast<std::size_t>(i)]);
  adopt_cell_order(scratch, arranged);
  EXPECT_TRUE(cells_hold(arranged, r, scratch));
  EXPECT_EQ(scratch.anchor, test::floats_of(arranged));
  // Without a skin the grid keeps no anchors, and cells_hold is false.
  scratch.skin = 0.0;
  find_neighbors_grid(anchor, r, grid, scratch);
  EXPECT_TRUE(scratch.anchor.empty());
  EXPECT_FALSE(cells_hold(anchor, r, scratch));
  scratch.skin = -1.0;
  EXPECT_THROW(find_neighbors_grid(anchor, r, grid, scratch), std::invalid_argument);
}

TEST(NeighborsGrid, EveryoneInOneCellAndEdgeCases) {
  std::vector<Vec3> q;
  for (int k = 0; k < 50; ++k) q.emplace_back(0.01 * k, 0.02 * k, 100.0);
  expect_same_graph(q, 25.0, "one cell");
  expect_same_graph({}, 25.0, "empty");
  expect_same_graph({{1, 2, 3}}, 25.0, "one UAV");
  expect_same_graph({{1, 2, 3}, {1, 2, 3}}, 25.0, "coincident");
}

TEST(NeighborsGrid, EveryDistanceTestFindsTheSameGraphOnStretchesOfEveryLength) {
  // Columns of 0 to 20 UAVs a cell apart in x (so a UAV's three stretches differ in length,
  // across the 8-lane test's full registers, its partial last one and none), each a random
  // cluster inside its cell, with a UAV at the lower corner of every third column's cell, and
  // the UAV itself at every lane; at three radii.
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> in_cell(0.0, 24.0);
  std::vector<Vec3> q;
  for (int column = 0; column <= 20; ++column) {
    for (int k = 0; k < column; ++k) {
      q.emplace_back(25.0 * column + in_cell(rng), in_cell(rng), 100.0 + in_cell(rng) / 4.0);
    }
    if (column % 3 == 0) q.emplace_back(25.0 * column, 0.0, 100.0);
  }
  for (const double r : {25.0, 12.5, 40.0}) expect_same_graph(q, r, "columns of 0 to 20");
}

TEST(NeighborsGrid, RefusesAPositionThatIsNotFinite) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<Vec3> q;
  for (int k = 0; k < 300; ++k) q.emplace_back(10.0 * k, 0.0, 100.0);
  for (const Vec3& bad : {Vec3(nan, 0, 100), Vec3(0, inf, 100), Vec3(0, 0, -inf)}) {
    std::vector<Vec3> with = q;
    with[257] = bad;
    NeighborGraph g;
    NeighborGrid grid;
    try {
      find_neighbors_grid(with, 25.0, g, grid);
      ADD_FAILURE() << "no throw for " << bad.transpose();
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("UAV 257 is not finite"), std::string::npos) << e.what();
    }
    EXPECT_THROW((void)cell_order(with, 25.0, grid), std::invalid_argument);
  }
}

TEST(NeighborsGrid, RefusesADistanceTestThisCpuCannotRun) {
  const std::vector<Vec3> q{{0, 0, 0}, {1, 0, 0}};
  NeighborGraph g;
  NeighborGrid grid;
  for (const int lanes : {1, 3, 4, 16, -2}) {
    grid.lanes = lanes;
    EXPECT_THROW(find_neighbors_grid(q, 25.0, g, grid), std::invalid_argument) << lanes;
  }
  grid.lanes = 8;
  if (grid_lanes() == 8) {
    EXPECT_NO_THROW(find_neighbors_grid(q, 25.0, g, grid));
  } else {
    EXPECT_THROW(find_neighbors_grid(q, 25.0, g, grid), std::invalid_argument);
  }
  grid.lanes = 0;
  find_neighbors_grid(q, 25.0, g, grid);
  EXPECT_EQ(g.edge_count(), 1u);
}

}  // namespace
}  // namespace wingflock
