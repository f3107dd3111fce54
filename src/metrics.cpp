#include "wingflock/metrics.hpp"

#include "parallel.hpp"
#include "simd.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/OrderingMethods>
#include <Eigen/SparseCholesky>
#include <Spectra/SymEigsSolver.h>

#include <algorithm>
#include <array>
#include <bit>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>

#if defined(WINGFLOCK_AVX2_LANES) || defined(WINGFLOCK_AVX512_LANES)
#include <immintrin.h>
#endif

namespace wingflock {

namespace {

/// The symmetric tridiagonal T (diagonal a, couplings c_i = b_(i-1)^2 with c_0 = 0) seen from a
/// point x through the pivots of T - x I, whose product is det(T - x I). Over T's eigenvalues:
/// slope = (ln |det(T - x I)|)' = sum 1 / (x - lambda), curvature = -(ln |det|)'' =
/// sum 1 / (x - lambda)^2.
struct SturmPoint {
  int below = 0;           ///< eigenvalues of T below x: the negative pivots (Sturm count)
  double slope = 0.0;
  double curvature = 0.0;
  bool singular = false;   ///< a pivot was 0 (x an eigenvalue of a leading block): slope unusable
};

template <class Vector>
SturmPoint sturm_point(const Vector& a, const Vector& coupling, double x) {
  // The pivots are d_i = a_i - x - c_i / d_(i-1), so d_i' = -1 + c_i d_(i-1)' / d_(i-1)^2 and
  // d_i'' = c_i (d_(i-1)'' d_(i-1) - 2 d_(i-1)'^2) / d_(i-1)^3: one division a row, on the
  // chain of pivots; the derivatives hang off it.
  SturmPoint p;
  double inverse = 0.0;  // 1 / d_(i-1)
  double first = 0.0;    // d_(i-1)'
  double second = 0.0;   // d_(i-1)''
  for (Eigen::Index i = 0; i < a.size(); ++i) {
    double pivot = a(i) - x - coupling(i) * inverse;
    if (pivot == 0.0) {  // count it as below, as the eigenvalue it is of the leading block
      pivot = -1e-300;
      p.singular = true;
    }
    const double previous = first * inverse;  // d_(i-1)' / d_(i-1)
    second = coupling(i) * (second * inverse - 2.0 * previous * previous) * inverse;
    first = -1.0 + coupling(i) * previous * inverse;
    inverse = 1.0 / pivot;
    const double ratio = first * inverse;  // d_i' / d_i
    p.slope += ratio;
    p.curvature += ratio * ratio - second * inverse;
    p.below += pivot < 0.0 ? 1 : 0;
  }
  return p;
}

/// Laguerre's step from x towards a root of det(T - x I) / x, whose roots are the eigenvalues of
/// a connected graph's Laplacian but lambda_1 = 0 (m = n - 1 of them, all real). From x in
/// (0, lambda_2), below them all once 0 is taken out, it rises monotonically to the smallest,
/// lambda_2, converging cubically to a simple one.
double laguerre_step(const SturmPoint& p, double x, double m) {
  const double g = p.slope - 1.0 / x;
  const double h = p.curvature - 1.0 / (x * x);
  const double root = std::sqrt(std::max(0.0, (m - 1.0) * (m * h - g * g)));
  return -m / (g < 0.0 ? g - root : g + root);
}

/// lambda2 of the graph's Laplacian from a tridiagonal matrix T with its eigenvalues: the
/// diagonal a and the off-diagonal b (b(i) couples rows i and i + 1; b(n - 1) is not read).
template <class Vector>
double second_smallest_eigenvalue(const Vector& a, const Vector& b) {
  const Eigen::Index n = a.size();
  Vector coupling(n);
  coupling(0) = 0.0;
  for (Eigen::Index i = 1; i < n; ++i) coupling(i) = b(i - 1) * b(i - 1);

  // Gershgorin: every eigenvalue lies below hi (and L is positive semidefinite).
  double hi = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double r = (i > 0 ? std::abs(b(i - 1)) : 0.0) + (i + 1 < n ? std::abs(b(i)) : 0.0);
    hi = std::max(hi, a(i) + r);
  }
  const double tolerance = 4.0 * std::numeric_limits<double>::epsilon() * std::max(hi, 1.0);
  hi += tolerance;  // open: lambda2 may be the bound itself

  // A connected graph's lambda2 is at least 4 / (n diameter) > 4 / n^2, a disconnected graph's
  // is 0, which round-off leaves far below: two eigenvalues below 2 / n^2, and it is 0.
  const auto size = static_cast<double>(n);
  double x = 2.0 / (size * size);
  SturmPoint p = sturm_point(a, coupling, x);
  if (p.below >= 2) return 0.0;

  // Keep (lo, hi] around lambda2: fewer than 2 eigenvalues below lo, at least 2 below hi, and
  // rise by Laguerre's steps from below it. A step is trusted from below (x = lo) or once
  // lambda2 is the only eigenvalue left in (lo, hi] (2 below hi), and if it stays inside;
  // else bisect. A multiple lambda2, never alone, is reached from below.
  double lo = 0.0;
  int below_hi = static_cast<int>(n);
  for (int iteration = 0;; ++iteration) {
    if (p.below >= 2) {
      hi = x;
      below_hi = p.below;
    } else {
      lo = x;
    }
    const double step = laguerre_step(p, x, size - 1.0);
    const double next = x + step;
    const bool trusted = !p.singular && next >= lo && next <= hi && (below_hi == 2 || x == lo);
    if (trusted && std::abs(step) <= tolerance) return next;
    if (iteration == 200 || hi - lo <= tolerance) return 0.5 * (lo + hi);
    // A converged step may round onto an end of the interval (x + step == x == lo).
    x = trusted && next != lo && next != hi ? next : 0.5 * (lo + hi);
    p = sturm_point(a, coupling, x);
    if (p.singular) {  // x is an eigenvalue of a leading block, maybe lambda2: look from below
      x -= 0.25 * tolerance;
      p = sturm_point(a, coupling, x);
    }
  }
}

/// Calls f(j) for each neighbour j of vertex i, ascending: the same for rows and bits.
template <class F>
void for_each_neighbour(const NeighborGraph& graph, std::size_t i, F&& f) {
  for (const std::int32_t j : graph.of(i)) f(j);
}
template <class F>
void for_each_neighbour(const BitGraph& graph, std::size_t i, F&& f) {
  graph.for_each_neighbour(i, f);
}
/// The neighbours j > i of vertex i, ascending (the end of its row): each edge once, from its
/// smaller end.
std::span<const std::int32_t> later_neighbours(const NeighborGraph& graph, std::size_t i) {
  const std::span<const std::int32_t> row = graph.of(i);
  return {std::upper_bound(row.begin(), row.end(), static_cast<std::int32_t>(i)), row.end()};
}
/// Calls f(j) for each neighbour j > i of vertex i, ascending.
template <class F>
void for_each_later_neighbour(const NeighborGraph& graph, std::size_t i, F&& f) {
  for (const std::int32_t j : later_neighbours(graph, i)) f(j);
}
template <class F>
void for_each_later_neighbour(const BitGraph& graph, std::size_t i, F&& f) {
  graph.for_each_neighbour(i, f, i + 1);
}

/// The metrics' walk over the edges: f(j) for the neighbours j of vertex i it takes. Rows give
/// every neighbour, each edge from both ends: at the scale family's six neighbours, walking
/// the whole row costs less than the binary search for the later ones, whose branches
/// mispredict. Bits give the later ones, each edge from its smaller end: for the paper's dense
/// rows that halves the walk.
template <class F>
void walk_edges(const NeighborGraph& graph, std::size_t i, F&& f) {
  for_each_neighbour(graph, i, f);
}
template <class F>
void walk_edges(const BitGraph& graph, std::size_t i, F&& f) {
  for_each_later_neighbour(graph, i, f);
}

/// The sum of the degrees, 2 |E|.
std::int64_t degree_sum(const NeighborGraph& graph) {
  return static_cast<std::int64_t>(graph.indices.size());
}
std::int64_t degree_sum(const BitGraph& graph) {
  std::int64_t ends = 0;
  for (const std::uint64_t word : graph.bits) ends += std::popcount(word);
  return ends;
}

/// Swarms up to this size keep their Laplacian in fixed storage and tridiagonalise it here.
constexpr std::size_t small_swarm = 32;

/// Householder's reduction of the symmetric n x n matrix A (n <= small_swarm, full storage,
/// rows small_swarm apart; destroyed) to the tridiagonal T = Q^T A Q, whose diagonal goes to a
/// and off-diagonal to b. Eigen's Tridiagonalization is built for large matrices; these plain
/// loops over the whole trailing block take fewer instructions on the paper's 20 x 20
/// Laplacians (BM_Lambda2/20 guards it). Tested against Eigen's eigenvalues.
template <class Vector>
void tridiagonalise_small(std::array<double, small_swarm * small_swarm>& A, std::size_t n,
                          Vector& a, Vector& b) {
  const auto at = [&A](std::size_t i, std::size_t j) -> double& { return A[i * small_swarm + j]; };
  const auto index = [](std::size_t i) { return static_cast<Eigen::Index>(i); };
  std::array<double, small_swarm> v{}, w{};
  for (std::size_t k = 0; k + 2 < n; ++k) {
    // The reflection H = I - tau v v^T that maps x = A[k + 1 .., k] onto alpha e_1.
    const std::size_t first = k + 1, m = n - first;
    double tail = 0.0;  // |x|^2 without its first entry
    for (std::size_t r = 1; r < m; ++r) tail += at(k, first + r) * at(k, first + r);
    a(index(k)) = at(k, k);
    const double x0 = at(k, first);
    if (tail == 0.0) {  // already tridiagonal in this column
      b(index(k)) = x0;
      continue;
    }
    const double mu = std::sqrt(x0 * x0 + tail);
    const double alpha = x0 <= 0.0 ? mu : -mu;  // keeps v_0 = x0 - alpha from cancelling
    b(index(k)) = alpha;
    v[0] = x0 - alpha;
    for (std::size_t r = 1; r < m; ++r) v[r] = at(k, first + r);
    const double tau = 2.0 / (v[0] * v[0] + tail);
    // The trailing block B becomes H B H = B - v w^T - w v^T, w = p - (tau / 2)(p^T v) v with
    // p = tau B v, formed as a sum of B's columns (= rows): loops without a reduction.
    std::fill(w.begin(), w.begin() + static_cast<std::ptrdiff_t>(m), 0.0);
    for (std::size_t c = 0; c < m; ++c) {
      const double vc = tau * v[c];
      const double* const column = &at(first + c, first);
      for (std::size_t r = 0; r < m; ++r) w[r] += vc * column[r];
    }
    double pv = 0.0;
    for (std::size_t r = 0; r < m; ++r) pv += w[r] * v[r];
    const double half = 0.5 * tau * pv;
    for (std::size_t r = 0; r < m; ++r) w[r] -= half * v[r];
    for (std::size_t r = 0; r < m; ++r) {
      double* const row = &at(first + r, first);
      for (std::size_t c = 0; c < m; ++c) row[c] -= v[r] * w[c] + w[r] * v[c];
    }
  }
  if (n >= 2) {
    a(index(n - 2)) = at(n - 2, n - 2);
    b(index(n - 2)) = at(n - 1, n - 2);
  }
  a(index(n - 1)) = at(n - 1, n - 1);
  b(index(n - 1)) = 0.0;
}

/// lambda2 of a small swarm's Laplacian: fixed storage, no heap.
template <class Graph>
double small_laplacian_lambda2(const Graph& graph) {
  const std::size_t n = graph.size();
  std::array<double, small_swarm * small_swarm> L;
  for (std::size_t i = 0; i < n; ++i) {
    double* const row = &L[i * small_swarm];
    std::fill(row, row + n, 0.0);
    double degree = 0.0;
    for_each_neighbour(graph, i, [&](std::int32_t j) {
      row[j] = -1.0;
      degree += 1.0;
    });
    row[i] = degree;
  }
  using Vector = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, small_swarm, 1>;
  Vector a(static_cast<Eigen::Index>(n)), b(static_cast<Eigen::Index>(n));
  tridiagonalise_small(L, n, a, b);
  return second_smallest_eigenvalue(a, b);
}

/// lambda2 of a larger swarm's Laplacian, tridiagonalised by Eigen (Householder, blocked).
template <class Graph>
double laplacian_lambda2(const Graph& graph) {
  const auto n = static_cast<Eigen::Index>(graph.size());
  Eigen::MatrixXd L = Eigen::MatrixXd::Zero(n, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    double degree = 0.0;
    for_each_neighbour(graph, static_cast<std::size_t>(i), [&](std::int32_t j) {
      L(i, j) = -1.0;
      degree += 1.0;
    });
    L(i, i) = degree;
  }
  // Householder to tridiagonal T (same eigenvalues), then Laguerre's steps and bisection on
  // T's Sturm sequence for its second-smallest eigenvalue alone: cheaper than every
  // eigenvalue by QR.
  const Eigen::Tridiagonalization<Eigen::MatrixXd> tri(L);
  const Eigen::VectorXd a = tri.diagonal();
  Eigen::VectorXd b(n);
  b.head(n - 1) = tri.subDiagonal();
  b(n - 1) = 0.0;
  return second_smallest_eigenvalue(a, b);
}

template <class Graph>
double dense_lambda2(const Graph& graph) {
  const std::size_t n = graph.size();
  if (n < 2) return 0.0;
  return n <= small_swarm ? small_laplacian_lambda2(graph) : laplacian_lambda2(graph);
}

}  // namespace

double algebraic_connectivity(const NeighborGraph& graph) { return dense_lambda2(graph); }
double algebraic_connectivity(const BitGraph& graph) { return dense_lambda2(graph); }

namespace {

/// y = P (L + eps I)^-1 P x, P = I - 1 1^T / n: Spectra's operator for the sparse lambda2, on
/// the vertices renumbered once into the factor's fill-reducing order. Renumbering Q changes
/// no eigenvalue (the operator becomes Q M Q^T, and Q 1 = 1 keeps P as it is), so the Lanczos
/// iteration runs in that order throughout and a product is the factor's two triangular
/// solves: no vector is permuted in and out of the order (at 10^6 vertices two scattered
/// passes over 8 MB in every product, which the factorisation's own order needed).
class DeflatedInverseLaplacian {
 public:
  using Scalar = double;
  DeflatedInverseLaplacian(const NeighborGraph& graph, double eps) : n_(static_cast<Eigen::Index>(graph.size())) {
    // The lower triangle of L + eps I column by column (column i: the diagonal, then the
    // neighbours after i, the end of row i), inserted in ascending row order into reserved
    // room: the matrix setFromTriplets would build, without its sort (2 s at 10^6 UAVs).
    Eigen::SparseMatrix<double> lower(n_, n_);
    Eigen::VectorXi room(n_);
    for (std::size_t i = 0; i < graph.size(); ++i) {
      room(static_cast<Eigen::Index>(i)) = static_cast<int>(later_neighbours(graph, i).size()) + 1;
    }
    lower.reserve(room);
    for (std::size_t i = 0; i < graph.size(); ++i) {
      const auto col = static_cast<Eigen::Index>(i);
      lower.insert(col, col) = static_cast<double>(graph.degree(i)) + eps;
      for (const std::int32_t j : later_neighbours(graph, i)) lower.insert(j, col) = -1.0;
    }
    lower.makeCompressed();
    // AMD's order, as SimplicialLDLT would choose it (it returns the inverse permutation),
    // applied once: the upper triangle of the renumbered matrix, which the factorisation in
    // natural order takes as it is.
    Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> inverse_order;
    Eigen::AMDOrdering<int>()(lower.selfadjointView<Eigen::Lower>(), inverse_order);
    Eigen::SparseMatrix<double> renumbered(n_, n_);
    renumbered.selfadjointView<Eigen::Upper>() =
        lower.selfadjointView<Eigen::Lower>().twistedBy(inverse_order.inverse());
    lower = Eigen::SparseMatrix<double>();  // freed before the factor is built
    cholesky_.compute(renumbered);
    if (cholesky_.info() != Eigen::Success) {
      throw std::runtime_error("sparse lambda2: the Cholesky factorisation failed");
    }
  }
  [[nodiscard]] Eigen::Index rows() const { return n_; }
  [[nodiscard]] Eigen::Index cols() const { return n_; }
  void perform_op(const double* x_in, double* y_out) const {
    Eigen::Map<const Eigen::VectorXd> x(x_in, n_);
    Eigen::Map<Eigen::VectorXd> y(y_out, n_);
    y = cholesky_.solve((x.array() - x.mean()).matrix());
    y.array() -= y.mean();
  }

 private:
  Eigen::Index n_;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Upper, Eigen::NaturalOrdering<int>> cholesky_;
};

}  // namespace

double algebraic_connectivity_sparse(const NeighborGraph& graph) {
  const std::size_t n = graph.size();
  if (n < 2) return 0.0;
  if (n < 8) return algebraic_connectivity(graph);  // Lanczos needs room for its basis
  // The shift keeps L + eps I positive definite; its condition number stays about 1e8.
  constexpr double eps = 1e-6;
  DeflatedInverseLaplacian op(graph, eps);
  const auto ni = static_cast<Eigen::Index>(n);
  // A small basis: each product is orthogonalised against the basis, which at 10^6 vertices is
  // read twice a product (80 MB for 10 vectors), and a larger one did not save products.
  constexpr Eigen::Index basis = 10;
  Spectra::SymEigsSolver<DeflatedInverseLaplacian> eigs(op, 1, std::min(basis, ni - 1));
  eigs.init();
  eigs.compute(Spectra::SortRule::LargestAlge, 1000, 1e-12);
  if (eigs.info() != Spectra::CompInfo::Successful) {
    throw std::runtime_error("sparse lambda2: the Lanczos iteration did not converge");
  }
  return std::max(1.0 / eigs.eigenvalues()(0) - eps, 0.0);
}

namespace {

/// Union-find forest in which every tree's root is its smallest vertex: a union links the
/// larger root under the smaller.
class MinRootForest {
 public:
  explicit MinRootForest(std::vector<std::int32_t>& parent) : parent_(parent) {}
  [[nodiscard]] std::int32_t find(std::int32_t v) {
    while (parent_[static_cast<std::size_t>(v)] != v) {  // path halving
      const std::int32_t up = parent_[static_cast<std::size_t>(parent_[static_cast<std::size_t>(v)])];
      parent_[static_cast<std::size_t>(v)] = up;
      v = up;
    }
    return v;
  }
  /// Joins the trees of the roots a and b; returns the root of the joined tree.
  std::int32_t link(std::int32_t a, std::int32_t b) {
    if (a == b) return a;
    parent_[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
    return std::min(a, b);
  }
  /// Joins the trees of a and b; returns whether they were two.
  bool unite(std::int32_t a, std::int32_t b) {
    a = find(a);
    b = find(b);
    if (a == b) return false;
    parent_[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
    return true;
  }
  /// The root of v, without changing the forest (safe beside other readers).
  [[nodiscard]] std::int32_t root(std::int32_t v) const {
    while (parent_[static_cast<std::size_t>(v)] != v) v = parent_[static_cast<std::size_t>(v)];
    return v;
  }

 private:
  std::vector<std::int32_t>& parent_;
};

/// Components of a bit matrix: each grows by whole rows at a time, from its smallest vertex.
void label_components(const BitGraph& graph, ComponentSearch& c) {
  const std::size_t n = graph.n, words = graph.words();
  c.label.assign(n, -1);
  c.size.clear();
  // The component's bits (reached) and its frontier (reached, rows not yet added); up to 256
  // vertices, as the swarms measured beside their steps, without the heap.
  std::array<std::uint64_t, 8> few;
  std::vector<std::uint64_t> many(words > few.size() / 2 ? 2 * words : 0);
  std::uint64_t* const component = many.empty() ? few.data() : many.data();
  std::uint64_t* const frontier = component + words;
  for (std::size_t start = 0; start < n; ++start) {
    if (c.label[start] >= 0) continue;  // numbered in the order of their smallest vertex
    std::fill(component, component + words, 0);
    component[start / 64] = std::uint64_t{1} << (start % 64);
    std::copy(component, component + words, frontier);
    for (std::size_t w = start / 64; w < words;) {
      if (frontier[w] == 0) {
        ++w;
        continue;
      }
      const std::size_t v = 64 * w + static_cast<std::size_t>(std::countr_zero(frontier[w]));
      frontier[w] &= frontier[w] - 1;
      const std::span<const std::uint64_t> row = graph.row(v);
      for (std::size_t u = 0; u < words; ++u) {
        const std::uint64_t reached = row[u] & ~component[u];
        component[u] |= reached;
        frontier[u] |= reached;
      }
      w = 0;  // the row may reach words before w
    }
    const auto number = static_cast<std::int32_t>(c.size.size());
    std::size_t size = 0;
    for (std::size_t w = 0; w < words; ++w) {
      for (std::uint64_t left = component[w]; left != 0; left &= left - 1, ++size) {
        c.label[64 * w + static_cast<std::size_t>(std::countr_zero(left))] = number;
      }
    }
    c.size.push_back(size);
  }
}

/// Unites vertex v of the block [first, ...) with its smaller neighbours, in the forest of the
/// block's vertices; its edges to earlier blocks go to `crossing` (each edge once, from its
/// later end: the rows are ascending).
[[gnu::always_inline]] inline void unite_row(MinRootForest& forest, const NeighborGraph& graph,
                                             std::size_t v, std::size_t first,
                                             std::vector<std::pair<std::int32_t, std::int32_t>>& crossing) {
  const auto self = static_cast<std::int32_t>(v);
  // v's root, found once: v itself until its first union (the vertices before it united only
  // with smaller ones), then the smaller root of each union.
  std::int32_t root = self;
  const std::int32_t* const row_end = graph.indices.data() + graph.offsets[v + 1];
  for (const std::int32_t* w = graph.indices.data() + graph.offsets[v]; w != row_end && *w < self; ++w) {
    if (static_cast<std::size_t>(*w) < first) {
      crossing.emplace_back(self, *w);
    } else {
      root = forest.link(root, forest.find(*w));
    }
  }
}

#ifdef WINGFLOCK_AVX2_LANES
/// unite_row for the vertices [first, last) of a block, the first eight entries of each row in
/// AVX2's lanes. Most rows need no loop: when v's smaller neighbours (at most seven, all in the
/// block) share one parent, they are in one tree, and v, a root until now, goes under that
/// parent (smaller than v, as every parent). The other rows (about one in eight in the scale
/// family: unions of two trees, neighbours at other depths, long rows, edges to earlier
/// blocks) take unite_row. Its loop over a row's smaller neighbours, a few of them and rarely
/// the same number twice running, missed its exit branch nearly once a row: most of the
/// search's time.
[[gnu::target("avx2")]] void unite_block_by_8(const NeighborGraph& graph, std::size_t first,
                                             std::size_t last, std::vector<std::int32_t>& parent,
                                             std::vector<std::pair<std::int32_t, std::int32_t>>& crossing) {
  MinRootForest forest(parent);
  std::int32_t* const part = parent.data();
  const std::int64_t* const offsets = graph.offsets.data();
  const std::int32_t* const indices = graph.indices.data();
  const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  const __m256i before_block = _mm256_set1_epi32(static_cast<std::int32_t>(first) - 1);
  for (std::size_t v = first; v < last; ++v) {
    const auto self = static_cast<std::int32_t>(v);
    const auto length = static_cast<std::int32_t>(std::min<std::int64_t>(offsets[v + 1] - offsets[v], 8));
    const __m256i in_row = _mm256_cmpgt_epi32(_mm256_set1_epi32(length), lane);
    const __m256i entry = _mm256_maskload_epi32(indices + offsets[v], in_row);  // 0 beyond the row
    const __m256i smaller = _mm256_and_si256(in_row, _mm256_cmpgt_epi32(_mm256_set1_epi32(self), entry));
    const int smaller_bits = _mm256_movemask_ps(_mm256_castsi256_ps(smaller));
    // The row's smallest neighbour; v itself where it has no smaller one, or where that one
    // lies in an earlier block, whose forest another thread may be writing.
    const std::int32_t lowest = _mm256_cvtsi256_si32(entry);
    const bool in_block = smaller_bits == 0 || lowest >= static_cast<std::int32_t>(first);
    const std::int32_t up = part[smaller_bits != 0 && in_block ? lowest : self];
    // Every smaller neighbour's parent (those of the block only: the gather reads no other).
    const __m256i inside = _mm256_and_si256(smaller, _mm256_cmpgt_epi32(entry, before_block));
    const __m256i parents =
        _mm256_mask_i32gather_epi32(_mm256_set1_epi32(up), part, entry, inside, sizeof(std::int32_t));
    const __m256i same = _mm256_cmpeq_epi32(parents, _mm256_set1_epi32(up));
    const int shared = _mm256_movemask_ps(_mm256_castsi256_ps(same));
    if (in_block && smaller_bits != 0xff && shared == 0xff) {
      part[v] = up;  // `up` is v itself where it has no smaller neighbour
      continue;
    }
    unite_row(forest, graph, v, first, crossing);
  }
}
#endif

/// The components of the graph as c.parent's forest, each tree's root its smallest vertex;
/// returns their number (the roots). Linear in the edges and parallel: blocks of vertices are
/// united at the same time, each by a union-find over its inner edges (each edge once, from
/// its later end: the rows are ascending); then the edges between blocks, found on the way,
/// unite the parts in block order. The partition, and with the smallest vertex as each tree's
/// root the numbering, is the same whatever the blocks and the order of the unions, so the
/// result is the same for any number of threads, and the blocks are as many as the threads or
/// a multiple of them. (Not a depth-first search per block: each of its steps waits on the
/// vertex just pushed, where the unions of consecutive edges overlap.)
std::size_t unite_components(const NeighborGraph& graph, ComponentSearch& c) {
  const int widest = detail::has_avx2_lanes() ? 8 : 1;
  const int lanes = c.lanes == 0 ? widest : c.lanes;
  if (lanes != 1 && !(lanes == 8 && widest == 8)) {
    throw std::invalid_argument("component search: no row search of " + std::to_string(lanes) +
                                " lanes: 1, or 8 with AVX2; at most " + std::to_string(widest) +
                                " on this CPU");
  }
  const std::size_t n = graph.size();
  constexpr std::size_t most = std::size_t{1} << 16;  // UAVs stored in cell order keep most edges inside
  const auto threads = static_cast<std::size_t>(std::max(1, detail::max_threads()));
  std::size_t blocks = (n + most - 1) / most;
  if (blocks > 0 && n >= detail::parallel_min_items) blocks = (blocks + threads - 1) / threads * threads;
  const std::size_t block = blocks == 0 ? 0 : (n + blocks - 1) / blocks;
  std::vector<std::int32_t>& parent = c.parent;
  parent.resize(n);  // every entry is written below
  auto& crossing = c.crossing;
  crossing.resize(blocks);
  std::vector<std::size_t> roots(blocks, 0);  // of each block's own forest
  detail::parallel_for(blocks, [&](std::size_t b) {
    crossing[b].clear();
    const std::size_t first = b * block, last = std::min(n, first + block);
    // A block's unions read and write its own vertices only (every parent is a smaller vertex
    // of the same block), beside the other blocks'.
    std::int32_t* const part = parent.data();
    for (std::size_t v = first; v < last; ++v) part[v] = static_cast<std::int32_t>(v);
    if (lanes == 8) {  // only where the build has the AVX2 code (checked above)
#ifdef WINGFLOCK_AVX2_LANES
      unite_block_by_8(graph, first, last, parent, crossing[b]);
#endif
    } else {
      MinRootForest forest(parent);
      for (std::size_t v = first; v < last; ++v) unite_row(forest, graph, v, first, crossing[b]);
    }
    // Every vertex straight to its root: ascending, a parent is done before its children.
    for (std::size_t v = first; v < last; ++v) {
      part[v] = part[static_cast<std::size_t>(part[v])];
      roots[b] += static_cast<std::size_t>(part[v] == static_cast<std::int32_t>(v));
    }
  }, detail::parallel_min_chunks);
  std::size_t components = 0;
  for (const std::size_t r : roots) components += r;
  MinRootForest forest(parent);
  for (const auto& edges : crossing) {
    for (const auto& [v, w] : edges) components -= static_cast<std::size_t>(forest.unite(v, w));
  }
  return components;
}

/// c.label and c.size from the forest unite_components left in c.parent.
void label_united(ComponentSearch& c) {
  const std::size_t n = c.parent.size();
  constexpr std::size_t block = std::size_t{1} << 16;
  const MinRootForest forest(c.parent);
  // Roots are the components' smallest vertices: number them in vertex order.
  c.label.resize(n);
  detail::parallel_for(n, [&](std::size_t v) { c.label[v] = forest.root(static_cast<std::int32_t>(v)); }, block);
  std::vector<std::int32_t>& number = c.parent;  // the forest is done with: a root's number
  std::int32_t components = 0;
  for (std::size_t v = 0; v < n; ++v) {
    if (c.label[v] == static_cast<std::int32_t>(v)) number[v] = components++;
  }
  detail::parallel_for(n, [&](std::size_t v) { c.label[v] = number[static_cast<std::size_t>(c.label[v])]; }, block);
  c.size.assign(static_cast<std::size_t>(components), 0);
  for (const std::int32_t l : c.label) ++c.size[static_cast<std::size_t>(l)];
}

void label_components(const NeighborGraph& graph, ComponentSearch& c) {
  unite_components(graph, c);
  label_united(c);
}

/// The number of components; finish_labels(graph, c) then leaves in c what label_components
/// does. A bit matrix (a small swarm's) is labelled at once; a graph's rows leave the forest,
/// labelled only when asked: most steps of a large swarm need the number alone.
std::size_t count_components(const BitGraph& graph, ComponentSearch& c) {
  label_components(graph, c);
  return c.size.size();
}
std::size_t count_components(const NeighborGraph& graph, ComponentSearch& c) {
  return unite_components(graph, c);
}
void finish_labels(const BitGraph&, ComponentSearch&) {}
void finish_labels(const NeighborGraph&, ComponentSearch& c) { label_united(c); }

/// The subgraph induced by the largest component (the first among equals), its vertices
/// renumbered in ascending order, so rows stay sorted.
NeighborGraph largest_of(const NeighborGraph& graph, const ComponentSearch& c) {
  const std::size_t n = graph.size();
  NeighborGraph sub;
  sub.offsets.assign(1, 0);
  if (c.size.empty()) return sub;
  const auto best = static_cast<std::int32_t>(
      std::max_element(c.size.begin(), c.size.end()) - c.size.begin());
  std::vector<std::int32_t> index(n, -1);
  std::int32_t next = 0;
  for (std::size_t v = 0; v < n; ++v) {
    if (c.label[v] == best) index[v] = next++;
  }
  for (std::size_t v = 0; v < n; ++v) {
    if (c.label[v] != best) continue;
    for (const std::int32_t w : graph.of(v)) sub.indices.push_back(index[static_cast<std::size_t>(w)]);
    sub.offsets.push_back(static_cast<std::int64_t>(sub.indices.size()));
  }
  return sub;
}

/// The same for a bit matrix.
BitGraph largest_of(const BitGraph& graph, const ComponentSearch& c) {
  BitGraph sub;
  if (c.size.empty()) return sub;
  const auto best = static_cast<std::int32_t>(
      std::max_element(c.size.begin(), c.size.end()) - c.size.begin());
  std::vector<std::int32_t> index(graph.n, -1);
  std::int32_t next = 0;
  for (std::size_t v = 0; v < graph.n; ++v) {
    if (c.label[v] == best) index[v] = next++;
  }
  sub.n = c.size[static_cast<std::size_t>(best)];
  const std::size_t words = sub.words();
  sub.bits.assign(sub.n * words, 0);
  for (std::size_t v = 0; v < graph.n; ++v) {
    if (c.label[v] != best) continue;
    std::uint64_t* const row = &sub.bits[static_cast<std::size_t>(index[v]) * words];
    graph.for_each_neighbour(v, [&](std::int32_t w) {
      const auto j = static_cast<std::size_t>(index[static_cast<std::size_t>(w)]);
      row[j / 64] |= std::uint64_t{1} << (j % 64);
    });
  }
  return sub;
}

template <class Graph>
Graph largest_component_of(const Graph& graph) {
  ComponentSearch c;
  label_components(graph, c);
  return largest_of(graph, c);
}

template <class Graph>
std::size_t components_of(const Graph& graph) {
  ComponentSearch c;
  return count_components(graph, c);
}

}  // namespace

NeighborGraph largest_component(const NeighborGraph& graph) { return largest_component_of(graph); }
BitGraph largest_component(const BitGraph& graph) { return largest_component_of(graph); }

std::size_t connected_components(const NeighborGraph& graph) { return components_of(graph); }
std::size_t connected_components(const BitGraph& graph) { return components_of(graph); }
std::size_t connected_components(const NeighborGraph& graph, ComponentSearch& search) {
  return count_components(graph, search);
}

namespace {

/// kappa's two normalisers, 1 / (n_max g dt) and 1 / (climb_max dt), taken once per step.
struct KappaScale {
  KappaScale(const VehicleParams& vehicle, double dt)
      : turn(1.0 / (vehicle.n_max * vehicle.g * dt)), climb(1.0 / (vehicle.climb_max * dt)) {}
  double turn, climb;
};

/// UAV i's term of the maneuvering index (eq. 26): |dpsi| / ((n_max g / V) dt) + |dh| / (climb_max dt).
double kappa_term(const KappaScale& scale, const VehicleState& now, const VehicleState& next) {
  const double turn = std::abs(wrap_angle(next.psi - now.psi));
  const double climb = std::abs(next.h - now.h);
  return turn * now.V * scale.turn + climb * scale.climb;
}

/// What one chunk of UAVs contributes to a step's metrics (all but the graph's).
struct ChunkMetrics {
  Vec3 position_sum = Vec3::Zero();
  double kappa_sum = 0.0;
  double min2 = std::numeric_limits<double>::infinity();  ///< smallest squared edge length
  double spacing_sum = 0.0;   ///< nearest-neighbour distances of the UAVs that have one
  double spacing2_sum = 0.0;  ///< and their squares
  std::int64_t spaced = 0;    ///< those UAVs
  double min_clearance = std::numeric_limits<double>::infinity();
  std::int64_t inside = 0;
  std::vector<std::pair<std::int32_t, std::int32_t>> collisions;
  std::vector<Incursion> incursions;
};

}  // namespace

double maneuvering_index(const VehicleParams& vehicle, double dt,
                         std::span<const VehicleState> now, std::span<const VehicleState> next) {
  if (now.empty()) return 0.0;
  double sum = 0.0;
  const KappaScale scale(vehicle, dt);
  for (std::size_t i = 0; i < now.size(); ++i) sum += kappa_term(scale, now[i], next[i]);
  return sum / static_cast<double>(now.size());
}

std::uint64_t Lambda2Memo::hash_graph(const BitGraph& graph) {
  std::uint64_t h = graph.n;
  for (const std::uint64_t word : graph.bits) h = (h ^ word) * 0x9e3779b97f4a7c15ull;
  return h;
}

std::size_t Lambda2Memo::bytes_of(const BitGraph& graph) {
  return graph.bits.size() * sizeof(std::uint64_t);
}

const double* Lambda2Memo::find_last(const BitGraph& graph) {
  if (last_ == none) return nullptr;
  Entry& e = entries_[last_];
  if (e.graph != graph) return nullptr;
  e.used = ++clock_;
  ++hits_;
  return &e.value;
}

const double* Lambda2Memo::find(std::uint64_t hash, const BitGraph& graph) {
  ++clock_;
  const auto it = slots_.find(hash);
  if (it == slots_.end()) return nullptr;
  Entry& e = entries_[it->second];
  if (e.graph != graph) return nullptr;
  e.used = clock_;
  last_ = it->second;
  ++hits_;
  return &e.value;
}

std::size_t Lambda2Memo::least_recently_used() const {
  std::size_t oldest = none;
  for (std::size_t k = 0; k < entries_.size(); ++k) {
    if (!entries_[k].graph.empty() &&
        (oldest == none || entries_[k].used < entries_[oldest].used)) {
      oldest = k;
    }
  }
  return oldest;
}

void Lambda2Memo::forget(std::size_t slot) {
  Entry& e = entries_[slot];
  slots_.erase(e.hash);
  bytes_ -= bytes_of(e.graph);
  e.graph = {};  // frees its rows
  free_.push_back(slot);
  if (last_ == slot) last_ = none;
}

void Lambda2Memo::remember(std::uint64_t hash, const BitGraph& graph, double value) {
  ++solves_;
  const std::size_t size = bytes_of(graph);
  if (size > max_bytes || graph.empty()) return;
  // Another graph of the same hash gives way; then the least recently used ones, for room.
  if (const auto it = slots_.find(hash); it != slots_.end()) forget(it->second);
  while (bytes_ + size > max_bytes) forget(least_recently_used());
  if (free_.empty() && entries_.size() >= capacity) forget(least_recently_used());
  std::size_t slot = entries_.size();
  if (free_.empty()) {
    entries_.emplace_back();
  } else {
    slot = free_.back();
    free_.pop_back();
  }
  entries_[slot] = {hash, graph, value, clock_};
  slots_.emplace(hash, slot);
  bytes_ += size;
  last_ = slot;
}

namespace {

/// A graph's rows: the graph itself, or those of its bit matrix.
NeighborGraph rows_of(const NeighborGraph& graph) { return graph; }
NeighborGraph rows_of(const BitGraph& graph) {
  NeighborGraph rows;
  graph_from_bits(graph, rows);
  return rows;
}

/// algebraic_connectivity_sparse of a graph as rows, or as bits (it needs the rows).
double sparse_lambda2(const NeighborGraph& graph) { return algebraic_connectivity_sparse(graph); }
double sparse_lambda2(const BitGraph& graph) { return algebraic_connectivity_sparse(rows_of(graph)); }

/// The memo's key: a graph's bit matrix.
const BitGraph& bits_for_memo(const BitGraph& graph) { return graph; }
BitGraph bits_for_memo(const NeighborGraph& graph) { return bit_graph_of(graph); }

/// The nearest-neighbour distances of UAVs that have one (squared distances below infinity),
/// summed with their squares, and counted.
struct SpacingSums {
  double sum = 0.0, sum2 = 0.0;
  std::int64_t count = 0;
};

/// The spacing's sums in eight lanes, UAV k into lane k mod 8, folded in a fixed order.
struct SpacingLanes {
  std::array<double, 8> sum{}, sum2{}, count{};

  /// UAVs [from, n) of `nearest2`, one at a time.
  void add(const double* nearest2, std::size_t from, std::size_t n) {
    for (std::size_t i = from; i < n; ++i) {
      const double d2 = nearest2[i];
      const bool has = d2 < std::numeric_limits<double>::infinity();
      sum[i % 8] += has ? std::sqrt(d2) : 0.0;
      sum2[i % 8] += has ? d2 : 0.0;
      count[i % 8] += has ? 1.0 : 0.0;
    }
  }
  [[nodiscard]] SpacingSums folded() const {
    SpacingSums out;
    for (std::size_t k = 0; k < 8; ++k) {
      out.sum += sum[k];
      out.sum2 += sum2[k];
      out.count += static_cast<std::int64_t>(count[k]);
    }
    return out;
  }
};

#ifdef WINGFLOCK_AVX512_LANES
/// SpacingLanes' sums eight UAVs at a time: the square roots are the spacing's cost. A lane
/// without a neighbour is left as it is where the one-at-a-time sum adds zero: the same bits.
[[gnu::target("avx512f,avx512vl")]] SpacingSums spacing_in_avx512(const double* nearest2, std::size_t n) {
  const __m512d inf = _mm512_set1_pd(std::numeric_limits<double>::infinity()), one = _mm512_set1_pd(1.0);
  __m512d sum = _mm512_setzero_pd(), sum2 = _mm512_setzero_pd(), count = _mm512_setzero_pd();
  std::size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    const __m512d d2 = _mm512_loadu_pd(nearest2 + i);
    const __mmask8 has = _mm512_cmp_pd_mask(d2, inf, _CMP_LT_OQ);
    sum = _mm512_mask_add_pd(sum, has, sum, _mm512_maskz_sqrt_pd(has, d2));
    sum2 = _mm512_mask_add_pd(sum2, has, sum2, d2);
    count = _mm512_mask_add_pd(count, has, count, one);
  }
  SpacingLanes lanes;
  _mm512_storeu_pd(lanes.sum.data(), sum);
  _mm512_storeu_pd(lanes.sum2.data(), sum2);
  _mm512_storeu_pd(lanes.count.data(), count);
  lanes.add(nearest2, i, n);
  return lanes.folded();
}
#endif

/// The spacing's sums of these UAVs (SpacingLanes), eight at a time where the CPU can.
SpacingSums spacing_sums(std::span<const double> nearest2) {
#ifdef WINGFLOCK_AVX512_LANES
  if (detail::has_avx512_lanes()) return spacing_in_avx512(nearest2.data(), nearest2.size());
#endif
  SpacingLanes lanes;
  lanes.add(nearest2.data(), 0, nearest2.size());
  return lanes.folded();
}

/// measure_step on the graph as rows or as bits (Graph: NeighborGraph or BitGraph).
template <class Graph>
StepMetrics measure_graph_step(const Scenario& scenario, double t,
                               std::span<const VehicleState> now, const Graph& graph,
                               const LeaderSample& leader, std::span<const VehicleState> next,
                               StepEvents& events, Lambda2Memo* memo, ComponentSearch* search, Lambda2Sample* defer,
                               std::span<const double> nearest2, std::vector<double>& found) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  const std::size_t n = now.size();
  StepMetrics m;
  m.t = t;
  m.uavs = static_cast<std::int64_t>(n);
  m.leader = leader.q;
  m.leader_velocity = leader.p;

  // Each UAV's nearest neighbour: as the step left it, or found here for a caller that gives
  // none. The walk meets each pair once; UAV i's own minimum stays in a register.
  if (nearest2.empty()) {
    found.assign(n, inf);
    for (std::size_t i = 0; i < n; ++i) {
      const Vec3 q = now[i].position();
      double near_i = found[i];
      walk_edges(graph, i, [&](std::int32_t jj) {
        const auto j = static_cast<std::size_t>(jj);
        const double d2 = squared_distance(q, now[j].position());
        near_i = std::min(near_i, d2);
        found[j] = std::min(found[j], d2);
      });
      found[i] = near_i;
    }
    nearest2 = found;
  }

  // Every per-UAV quantity by chunks of UAVs in parallel, folded in chunk order (the same bits
  // for any thread count; one chunk up to 4096 UAVs, the order of a serial loop): position
  // and kappa sums, the shortest edge and the collisions, the spacing, the obstacle clearance.
  const double collide2 = scenario.metrics.collision_radius * scenario.metrics.collision_radius;
  const KappaScale kappa_scale(scenario.vehicle, scenario.simulation.dt);
  const auto chunks = detail::parallel_chunks<ChunkMetrics>(n, [&](std::size_t begin, std::size_t end) {
    ChunkMetrics c;
    ClearanceFold clearance(scenario.obstacles);
    // The folds in locals, which stay in registers: c's fields would be stored and loaded
    // again at every edge, since the collision list's growth might write them.
    const double within2 = collide2;
    Vec3 position_sum = Vec3::Zero();
    double kappa_sum = 0.0, min2 = inf;
    for (std::size_t i = begin; i < end; ++i) {
      const Vec3 q = now[i].position();
      position_sum += q;
      kappa_sum += kappa_term(kappa_scale, now[i], next[i]);
      // The shortest edge from the nearest neighbours; the rows of those UAVs alone are walked
      // for collisions, since a pair closer than the collision radius has both UAVs' nearest
      // neighbour that close (and a bit graph's walk meets the pair from its lower UAV).
      min2 = std::min(min2, nearest2[i]);
      if (nearest2[i] < within2) [[unlikely]] {
        walk_edges(graph, i, [&](std::int32_t j) {
          const double d2 = squared_distance(q, now[static_cast<std::size_t>(j)].position());
          if (d2 < within2 && j > static_cast<std::int32_t>(i)) c.collisions.emplace_back(static_cast<std::int32_t>(i), j);
        });
      }
    }
    const SpacingSums spacing = spacing_sums(nearest2.subspan(begin, end - begin));
    c.spacing_sum = spacing.sum;
    c.spacing2_sum = spacing.sum2;
    c.spaced = spacing.count;
    clearance.add(now.subspan(begin, end - begin));
    if (clearance.inside() > 0) [[unlikely]] {  // which UAVs, in which obstacles, how deep
      for (std::size_t i = begin; i < end; ++i) {
        for (std::size_t k = 0; k < scenario.obstacles.size(); ++k) {
          const double rho = signed_distance(scenario.obstacles[k], now[i].position());
          if (rho <= 0.0) {
            c.incursions.push_back({static_cast<std::int32_t>(i), static_cast<std::int32_t>(k), -rho});
          }
        }
      }
    }
    c.position_sum = position_sum;
    c.kappa_sum = kappa_sum;
    c.min2 = min2;
    c.min_clearance = clearance.min();
    c.inside = clearance.inside();
    return c;
  });
  Vec3 mean = Vec3::Zero();
  double kappa_sum = 0.0;
  double min2 = inf, spacing_sum = 0.0, spacing2_sum = 0.0;
  std::int64_t spaced = 0;
  m.min_clearance = inf;
  for (const ChunkMetrics& c : chunks) {
    mean += c.position_sum;
    kappa_sum += c.kappa_sum;
    min2 = std::min(min2, c.min2);
    spacing_sum += c.spacing_sum;
    spacing2_sum += c.spacing2_sum;
    spaced += c.spaced;
    m.min_clearance = std::min(m.min_clearance, c.min_clearance);
    m.inside += c.inside;
    events.collisions.insert(events.collisions.end(), c.collisions.begin(), c.collisions.end());
    events.incursions.insert(events.incursions.end(), c.incursions.begin(), c.incursions.end());
  }
  m.degree_sum = degree_sum(graph);

  // Tracking errors of the swarm mean (docs/model.md §6).
  mean /= static_cast<double>(n);
  m.e_q = std::hypot(mean.x() - leader.q.x(), mean.y() - leader.q.y());
  m.e_h = std::abs(mean.z() - leader.q.z());
  const bool over_uavs = scenario.metrics.kappa == KappaReading::mean ||
                         scenario.metrics.kappa == KappaReading::time_sum;
  m.kappa = n == 0 ? 0.0 : over_uavs ? kappa_sum / static_cast<double>(n) : kappa_sum;

  // Spacing: the nearest-neighbour distances' mean and coefficient of variation (population).
  if (spaced > 0) {
    const double count = static_cast<double>(spaced);
    m.spacing = spacing_sum / count;
    const double variance = std::max(0.0, spacing2_sum / count - m.spacing * m.spacing);
    m.spacing_cv = std::sqrt(variance) / m.spacing;
  } else {
    m.spacing = m.spacing_cv = std::numeric_limits<double>::quiet_NaN();
  }

  // Graph: algebraic connectivity and exact connectivity by search.
  ComponentSearch own;
  ComponentSearch& components = search ? *search : own;
  m.components = static_cast<std::int64_t>(count_components(graph, components));
  m.connected = m.components == 1;
  // lambda2 = 0 exactly when the graph is disconnected; only a connected graph needs a solver:
  // the dense one up to lambda2_max_n UAVs (memory N^2, time N^3) at every step, above it the
  // sparse one every lambda2_sparse_every-th step. The largest component gets the same.
  const MetricsParams& mp = scenario.metrics;
  const auto solve = [&](const auto& g) {
    if (static_cast<std::int64_t>(g.size()) > mp.lambda2_max_n) return sparse_lambda2(g);
    if (!memo) return algebraic_connectivity(g);
    const auto dense_solve = [](const BitGraph& b) { return algebraic_connectivity(b); };
    return memo->lambda2(bits_for_memo(g), dense_solve);
  };
  const bool dense = static_cast<std::int64_t>(n) <= mp.lambda2_max_n;
  const std::int64_t k = std::llround(t / scenario.simulation.dt);
  if (!dense && (mp.lambda2_sparse_every == 0 || k % mp.lambda2_sparse_every != 0)) {
    m.lambda2 = m.lambda2_largest = std::numeric_limits<double>::quiet_NaN();
  } else if (!dense && defer) {
    using Clock = std::chrono::steady_clock;
    const Clock::time_point began = Clock::now();
    defer->taken = true;
    defer->connected = m.connected;
    defer->dense_max_n = mp.lambda2_max_n;
    if (m.connected) {
      defer->graph = rows_of(graph);
    } else {
      finish_labels(graph, components);
      defer->graph = rows_of(largest_of(graph, components));
    }
    m.lambda2 = m.lambda2_largest = std::numeric_limits<double>::quiet_NaN();
    defer->extract_wall_s = std::chrono::duration<double>(Clock::now() - began).count();
  } else {
    using Clock = std::chrono::steady_clock;
    const Clock::time_point began = dense ? Clock::time_point{} : Clock::now();
    if (!m.connected) {
      m.lambda2 = 0.0;
      finish_labels(graph, components);
      m.lambda2_largest = solve(largest_of(graph, components));
    } else {
      m.lambda2 = m.lambda2_largest = solve(graph);
    }
    if (!dense) {
      m.lambda2_sample_wall_s = std::chrono::duration<double>(Clock::now() - began).count();
    }
  }

  // Separation. Every pair closer than r is an edge of the graph, so the closest pair is an
  // edge whenever there is one (found above, with the collisions).
  if (m.degree_sum == 0 && n >= 2) {
    // No pair within r: find the closest by the grid at radius 2r, 4r, ... The first radius
    // that links some pair holds the closest pair among its edges (exact), in O(n) per try.
    // A position that is not finite (no cell of a grid) makes the separation NaN.
    std::vector<Vec3> q(n);
    for (std::size_t i = 0; i < n; ++i) q[i] = now[i].position();
    if (!std::all_of(q.begin(), q.end(), [](const Vec3& p) { return p.allFinite(); })) {
      m.min_separation = std::numeric_limits<double>::quiet_NaN();
      return m;
    }
    NeighborGraph wide;
    NeighborGrid grid;
    for (double radius = 2.0 * scenario.control.r; wide.indices.empty(); radius *= 2.0) {
      find_neighbors_grid(q, radius, wide, grid);
    }
    for (std::size_t i = 0; i < n; ++i) {
      for (const std::int32_t j : wide.of(i)) {
        min2 = std::min(min2, (q[i] - q[static_cast<std::size_t>(j)]).squaredNorm());
      }
    }
  }
  m.min_separation = std::sqrt(min2);
  return m;
}

}  // namespace

StepView view_of_step(const Workspace& ws, double t, std::span<const VehicleState> next) {
  StepView view;
  view.t = t;
  view.now = ws.next;
  view.next = next;
  if (ws.graph_bits.empty()) {
    view.graph = &ws.graph;
  } else {
    view.graph = &ws.graph_bits;
  }
  view.leader = ws.leader;
  view.nearest2 = ws.nearest2;
  return view;
}

StepMetrics measure_step(const Scenario& scenario, const StepView& step, MeasureScratch& scratch) {
  scratch.events.collisions.clear();
  scratch.events.incursions.clear();
  return std::visit(
      [&](const auto* graph) {
        return measure_graph_step(scenario, step.t, step.now, *graph, step.leader, step.next,
                                  scratch.events, &scratch.memo, &scratch.components,
                                  scratch.defer, step.nearest2, scratch.nearest2);
      },
      step.graph);
}

void solve_sample(const Lambda2Sample& sample, StepMetrics& m) {
  const auto began = std::chrono::steady_clock::now();
  // The solver measure_step would have chosen for this graph (a small largest component is
  // solved densely, as in line).
  const double value = static_cast<std::int64_t>(sample.graph.size()) > sample.dense_max_n
                           ? algebraic_connectivity_sparse(sample.graph)
                           : algebraic_connectivity(bit_graph_of(sample.graph));  // as the memo's
  m.lambda2_largest = value;
  m.lambda2 = sample.connected ? value : 0.0;
  m.lambda2_sample_wall_s =
      sample.extract_wall_s +
      std::chrono::duration<double>(std::chrono::steady_clock::now() - began).count();
}

RunMetricsAccumulator::RunMetricsAccumulator(const Sums& sums)
    : sum_(sums.sum),
      degree_sum_(sums.degree_sum),
      lambda2_steps_(sums.lambda2_steps),
      connected_steps_(sums.connected_steps),
      pairs_(sums.pairs.begin(), sums.pairs.end()),
      incursions_(sums.incursions) {}

RunMetricsAccumulator::Sums RunMetricsAccumulator::sums() const {
  return {sum_, degree_sum_, lambda2_steps_, connected_steps_, {pairs_.begin(), pairs_.end()},
          incursions_};
}

void RunMetricsAccumulator::add(const StepMetrics& m, const StepEvents& events,
                                const ClampCounts& clamps, const LinkCounts& links) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  if (sum_.steps == 0) {
    sum_.lambda2_min = inf;
    sum_.min_separation = inf;
    sum_.min_obstacle_clearance = inf;
  }
  ++sum_.steps;
  sum_.uav_steps += m.uavs;
  sum_.kappa_bar += m.kappa;
  sum_.e_q_bar += m.e_q;
  sum_.e_h_bar += m.e_h;
  if (!std::isnan(m.lambda2)) {
    ++lambda2_steps_;
    sum_.lambda2_mean += m.lambda2;
    sum_.lambda2_min = std::min(sum_.lambda2_min, m.lambda2);
    sum_.lambda2_largest_mean += m.lambda2_largest;
  }
  if (m.connected) {
    ++connected_steps_;
    sum_.last_connected_t = m.t;
  }
  if (m.t >= steady_from_s && !std::isnan(m.spacing)) {
    ++sum_.spacing_steps;
    sum_.spacing += m.spacing;
    sum_.spacing_cv += m.spacing_cv;
  }
  sum_.min_separation = std::min(sum_.min_separation, m.min_separation);
  sum_.min_obstacle_clearance = std::min(sum_.min_obstacle_clearance, m.min_clearance);
  sum_.steps_inside_obstacles += m.inside;
  sum_.max_components = std::max(sum_.max_components, m.components);
  degree_sum_ += static_cast<double>(m.degree_sum);
  if (!events.collisions.empty()) ++sum_.collision_steps;
  pairs_.insert(events.collisions.begin(), events.collisions.end());
  for (const Incursion& in : events.incursions) {
    auto at = std::lower_bound(incursions_.begin(), incursions_.end(), in.obstacle,
                               [](const ObstacleIncursions& o, std::int32_t k) { return o.obstacle < k; });
    if (at == incursions_.end() || at->obstacle != in.obstacle) {
      at = incursions_.insert(at, ObstacleIncursions{in.obstacle, 0, 0.0, m.t, {}});
    }
    ++at->uav_steps;
    at->deepest = std::max(at->deepest, in.depth);
    const auto uav = std::lower_bound(at->uavs.begin(), at->uavs.end(), in.uav);
    if (uav == at->uavs.end() || *uav != in.uav) at->uavs.insert(uav, in.uav);
  }
  sum_.clamps += clamps;
  sum_.links += links;
}

RunMetrics RunMetricsAccumulator::result(KappaReading kappa) const {
  RunMetrics r = sum_;
  if (r.steps == 0) return r;
  const auto steps = static_cast<double>(r.steps);
  if (kappa == KappaReading::mean || kappa == KappaReading::uav_sum) r.kappa_bar /= steps;
  r.e_q_bar /= steps;
  r.e_h_bar /= steps;
  r.lambda2_samples = lambda2_steps_;
  if (lambda2_steps_ > 0) {
    r.lambda2_mean /= static_cast<double>(lambda2_steps_);
    r.lambda2_largest_mean /= static_cast<double>(lambda2_steps_);
  } else {
    r.lambda2_mean = r.lambda2_min = r.lambda2_largest_mean =
        std::numeric_limits<double>::quiet_NaN();
  }
  if (r.spacing_steps > 0) {
    r.spacing /= static_cast<double>(r.spacing_steps);
    r.spacing_cv /= static_cast<double>(r.spacing_steps);
  } else {
    r.spacing = r.spacing_cv = std::numeric_limits<double>::quiet_NaN();
  }
  r.Lambda = static_cast<double>(connected_steps_) / steps;
  r.collisions = static_cast<std::int64_t>(pairs_.size());
  r.mean_neighbors = degree_sum_ / static_cast<double>(r.uav_steps);
  return r;
}

}  // namespace wingflock
