#include "wingflock/neighbors.hpp"

#include "parallel.hpp"
#include "simd.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>
#include <utility>

#ifdef WINGFLOCK_AVX512_LANES
#include <immintrin.h>
#endif

namespace wingflock {

void find_neighbors_brute_force(std::span<const Vec3> q, double r, NeighborGraph& graph) {
  const std::size_t n = q.size();
  const double r2 = r * r;
  graph.offsets.assign(n + 1, 0);
  graph.indices.clear();
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < n; ++j) {
      if (j != i && squared_distance(q[i], q[j]) <= r2) {
        graph.indices.push_back(static_cast<std::int32_t>(j));
      }
    }
    graph.offsets[i + 1] = static_cast<std::int64_t>(graph.indices.size());
  }
}

void graph_from_bits(const BitGraph& bits, NeighborGraph& graph) {
  const std::size_t n = bits.n;
  std::size_t entries = 0;
  for (const std::uint64_t word : bits.bits) {
    entries += static_cast<std::size_t>(std::popcount(word));
  }
  graph.offsets.resize(n + 1);
  graph.offsets[0] = 0;
  graph.indices.resize(entries);
  std::int32_t* const first = graph.indices.data();
  std::int32_t* row = first;
  for (std::size_t i = 0; i < n; ++i) {
    bits.for_each_neighbour(i, [&row](std::int32_t j) { *row++ = j; });
    graph.offsets[i + 1] = row - first;
  }
}

BitGraph bit_graph_of(const NeighborGraph& graph) {
  BitGraph bits;
  bits.n = graph.size();
  const std::size_t words = bits.words();
  bits.bits.assign(bits.n * words, 0);
  for (std::size_t i = 0; i < bits.n; ++i) {
    for (const std::int32_t j : graph.of(i)) {
      const auto uj = static_cast<std::size_t>(j);
      bits.bits[i * words + uj / 64] |= std::uint64_t{1} << (uj % 64);
    }
  }
  return bits;
}

namespace {

/// Two doubles in the lanes of a SIMD register (SSE2's on x86-64; simd.hpp), and the mask of a
/// comparison of two.
using detail::Pair;
using PairMask = decltype(Pair{} < Pair{});

/// Writes order[k] for each candidate k of [first, last) to out[filled ..] and keeps those
/// within sqrt(r2) of qi (squared_distance, the test of brute force): returns the new
/// `filled`; `nearest` falls to the smallest squared distance kept. Every candidate is
/// written and kept only if it passes: no branch on the distance test, which a branch
/// predictor could not guess. Two candidates at a time, one per lane: their six coordinates
/// are three registers, [x0, y0], [z0, x1], [y1, z1], and each lane takes squared_distance's
/// operations in its order, so the same bits.
std::size_t append_within(const Vec3& qi, double r2, const Vec3* sorted_q,
                          const std::int32_t* order, std::size_t first, std::size_t last,
                          std::size_t self, std::int32_t* out, std::size_t filled,
                          double& nearest) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3s lie in memory as x, y, z, x, ...");
  const Pair xy{qi.x(), qi.y()}, zx{qi.z(), qi.x()}, yz{qi.y(), qi.z()}, within{r2, r2};
  std::size_t k = first;
  for (; k + 1 < last; k += 2) {
    Pair a, b, c;
    const double* const at = sorted_q[k].data();
    std::memcpy(&a, at, sizeof a);
    std::memcpy(&b, at + 2, sizeof b);
    std::memcpy(&c, at + 4, sizeof c);
    a -= xy;  // [-dx0, -dy0] (squared below: the same bits as dx0, dy0)
    b -= zx;  // [-dz0, -dx1]
    c -= yz;  // [-dy1, -dz1]
    a *= a;
    b *= b;
    c *= c;
    const Pair s = (__builtin_shufflevector(a, b, 0, 3) + __builtin_shufflevector(a, c, 1, 2)) +
                   __builtin_shufflevector(b, c, 0, 3);
    const PairMask near = s <= within;  // -1 (kept) or 0 per lane
    const bool keep0 = near[0] != 0 && k != self, keep1 = near[1] != 0 && k + 1 != self;
    out[filled] = order[k];
    filled += static_cast<std::size_t>(keep0);
    out[filled] = order[k + 1];
    filled += static_cast<std::size_t>(keep1);
    nearest = std::min(nearest, std::min(keep0 ? s[0] : inf, keep1 ? s[1] : inf));
  }
  if (k < last) {
    const double s = squared_distance(qi, sorted_q[k]);
    const bool keep = k != self && s <= r2;
    out[filled] = order[k];
    filled += static_cast<std::size_t>(keep);
    nearest = std::min(nearest, keep ? s : inf);
  }
  return filled;
}

/// The stretches [first, last) of grid.order that hold one UAV's candidates, ascending: one
/// per column of cells in a flat grid (3), else one per column and row (9).
struct Stretches {
  std::size_t first[9];  // left uninitialised: written before read, a UAV at a time
  std::size_t last[9];
  std::size_t count = 0;
  std::size_t candidates = 0;  ///< their UAVs in all

  void add(std::pair<std::size_t, std::size_t> stretch) {
    first[count] = stretch.first;
    last[count++] = stretch.second;
    candidates += stretch.second - stretch.first;
  }
};

#ifdef WINGFLOCK_AVX512_LANES
/// For m = 0 .. 8 candidates, the lanes that hold their 3 m coordinates in the three registers
/// of eight candidates' (bits 0 .. 7 of entries 0, 1, 2), and their own lanes (entry 3).
constexpr auto lane_masks = [] {
  std::array<std::array<std::uint8_t, 4>, 9> mask{};
  const auto lowest = [](std::size_t count) {
    return static_cast<std::uint8_t>((1u << std::min<std::size_t>(count, 8)) - 1);
  };
  for (std::size_t m = 0; m <= 8; ++m) {
    const std::size_t doubles = 3 * m;
    mask[m] = {lowest(doubles), lowest(doubles > 8 ? doubles - 8 : 0),
               lowest(doubles > 16 ? doubles - 16 : 0), lowest(m)};
  }
  return mask;
}();

/// Eight candidates of a stretch in AVX-512's lanes: their x, y and z, their UAV indices,
/// the place of the first in grid.order, and which lanes hold one (a stretch's last m < 8).
struct Eight {
  __m512d x, y, z;
  __m256i index;
  std::size_t place;
  __mmask8 valid;
};

/// The candidates at places [k, min(k + 8, last)): three masked loads take their 24
/// coordinates (or the 3 m of a stretch's last m), two permutations each sort them into x, y
/// and z lanes.
[[gnu::target("avx512f,avx512vl"), gnu::always_inline]] inline Eight load_eight(
    const Vec3* sorted_q, const std::int32_t* order, std::size_t k, std::size_t last) {
  // Of the three registers [a | b | c] of 8 candidates' x, y, z, x, ...: the first five or six
  // of a coordinate from a and b, then the rest from c.
  const __m512i x_ab = _mm512_setr_epi64(0, 3, 6, 9, 12, 15, 0, 0);
  const __m512i x_c = _mm512_setr_epi64(0, 1, 2, 3, 4, 5, 10, 13);
  const __m512i y_ab = _mm512_setr_epi64(1, 4, 7, 10, 13, 0, 0, 0);
  const __m512i y_c = _mm512_setr_epi64(0, 1, 2, 3, 4, 8, 11, 14);
  const __m512i z_ab = _mm512_setr_epi64(2, 5, 8, 11, 14, 0, 0, 0);
  const __m512i z_c = _mm512_setr_epi64(0, 1, 2, 3, 4, 9, 12, 15);
  const std::array<std::uint8_t, 4>& mask = lane_masks[std::min<std::size_t>(8, last - k)];
  const double* const at = sorted_q[k].data();
  const __m512d a = _mm512_maskz_loadu_pd(mask[0], at);
  const __m512d b = _mm512_maskz_loadu_pd(mask[1], at + 8);
  const __m512d c = _mm512_maskz_loadu_pd(mask[2], at + 16);
  return {_mm512_permutex2var_pd(_mm512_permutex2var_pd(a, x_ab, b), x_c, c),
          _mm512_permutex2var_pd(_mm512_permutex2var_pd(a, y_ab, b), y_c, c),
          _mm512_permutex2var_pd(_mm512_permutex2var_pd(a, z_ab, b), z_c, c),
          _mm256_maskz_loadu_epi32(mask[3], order + k), k, mask[3]};
}

/// append_within on eight candidates for the UAV at place `self`, at (xi, yi, zi): each lane
/// takes squared_distance's operations in its order (the same bits: the build never contracts
/// them into FMAs), and the comparison's mask, less the UAV itself, compresses the candidates
/// kept into the row, with no branch on the distance test. Writes 8 entries from
/// out[filled] on, of which it keeps those that pass; the lanes of `nearest` fall to the
/// squared distances kept in them.
[[gnu::target("avx512f,avx512vl"), gnu::always_inline]] inline std::size_t append_eight(
    const Eight& e, __m512d xi, __m512d yi, __m512d zi, __m512d within, std::size_t self,
    std::int32_t* out, std::size_t filled, __m512d& nearest) {
  const __m512d dx = _mm512_sub_pd(e.x, xi), dy = _mm512_sub_pd(e.y, yi), dz = _mm512_sub_pd(e.z, zi);
  const __m512d s = _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)),
                                  _mm512_mul_pd(dz, dz));
  unsigned kept = _mm512_mask_cmp_pd_mask(e.valid, s, within, _CMP_LE_OQ);
  if (self - e.place < 8) kept &= ~(1u << (self - e.place));
  nearest = _mm512_mask_min_pd(nearest, static_cast<__mmask8>(kept), s, nearest);
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + filled),
                      _mm256_maskz_compress_epi32(static_cast<__mmask8>(kept), e.index));
  return filled + static_cast<std::size_t>(std::popcount(kept));
}

/// The smallest of the eight lanes (a minimum, exact in any order).
[[gnu::target("avx512f,avx512vl"), gnu::always_inline]] inline double smallest(__m512d lanes) {
  const __m256d half = _mm256_min_pd(_mm512_maskz_extractf64x4_pd(0xf, lanes, 0),
                                     _mm512_maskz_extractf64x4_pd(0xf, lanes, 1));
  const __m128d quarter = _mm_min_pd(_mm256_castpd256_pd128(half), _mm256_extractf128_pd(half, 1));
  return _mm_cvtsd_f64(_mm_min_sd(quarter, _mm_unpackhi_pd(quarter, quarter)));
}

/// append_cell_by_8's rows for a cell whose candidates fill sizeof...(e) eights, loaded.
template <std::size_t... e>
[[gnu::target("avx512f,avx512vl"), gnu::always_inline]] inline std::size_t append_cell_by_eights(
    const Eight* eights, __m512d within, const Vec3* sorted_q, std::size_t self,
    std::size_t end, std::int32_t* out, std::size_t filled, std::size_t* ends, double* nearest,
    std::index_sequence<e...>) {
  for (std::size_t k = self; k < end; ++k) {
    const __m512d xi = _mm512_set1_pd(sorted_q[k].x()), yi = _mm512_set1_pd(sorted_q[k].y()),
                  zi = _mm512_set1_pd(sorted_q[k].z());
    __m512d lanes = _mm512_set1_pd(std::numeric_limits<double>::infinity());
    ((filled = append_eight(eights[e], xi, yi, zi, within, k, out, filled, lanes)), ...);
    ends[k - self] = filled;
    nearest[k - self] = smallest(lanes);
  }
  return filled;
}

/// append_cell_by_eights for the cells of 1 to sizeof...(counts) eights: returns whether
/// `count` is one of them (then `filled` has moved on).
template <std::size_t... counts>
[[gnu::target("avx512f,avx512vl"), gnu::always_inline]] inline bool append_cell_by_count(
    std::size_t count, const Eight* eights, __m512d within, const Vec3* sorted_q,
    std::size_t self, std::size_t end, std::int32_t* out, std::size_t& filled, std::size_t* ends,
    double* nearest, std::index_sequence<counts...>) {
  return ((count == counts + 1 &&
           (filled = append_cell_by_eights(eights, within, sorted_q, self, end, out, filled, ends,
                                           nearest, std::make_index_sequence<counts + 1>{}),
            true)) ||
          ...);
}

/// The rows of the UAVs at places [self, end), which share a cell and so the stretches, eight
/// candidates at a time in AVX-512's lanes; ends[u] is where the row of UAV self + u ends,
/// nearest[u] its smallest squared distance kept (a minimum, exact in any order). The
/// candidates are loaded into lanes once for all the cell's UAVs, unless the cell's
/// stretches hold more than 16 registers' worth (a crowded cell), which reloads them for each
/// UAV. A stretch of up to eight candidates, the most common (about six in the scale
/// family), is one register. The search, compiled for any x86-64, cannot inline AVX-512 code:
/// one call per cell.
[[gnu::target("avx512f,avx512vl")]] std::size_t append_cell_by_8(
    double r2, const Vec3* sorted_q, const std::int32_t* order, const Stretches& stretches,
    std::size_t self, std::size_t end, std::int32_t* out, std::size_t filled, std::size_t* ends,
    double* nearest) {
  constexpr std::size_t most = 16;
  std::array<Eight, most> eights;  // uninitialised: written before read
  std::size_t count = 0;
  for (std::size_t s = 0; s < stretches.count; ++s) {
    count += (stretches.last[s] - stretches.first[s] + 7) / 8;
  }
  const bool shared = count <= most;
  if (shared) {
    count = 0;
    for (std::size_t s = 0; s < stretches.count; ++s) {
      for (std::size_t k = stretches.first[s]; k < stretches.last[s]; k += 8) {
        eights[count++] = load_eight(sorted_q, order, k, stretches.last[s]);
      }
    }
  }
  const __m512d within = _mm512_set1_pd(r2);
  // The common counts by a loop of that many tests each: unrolled, the eights stay in
  // registers, and the loop's exit, a different count from cell to cell, is one branch a cell
  // instead of one a UAV.
  if (shared && append_cell_by_count(count, eights.data(), within, sorted_q, self, end, out,
                                     filled, ends, nearest, std::make_index_sequence<6>{})) {
    return filled;
  }
  for (std::size_t k = self; k < end; ++k) {
    const __m512d xi = _mm512_set1_pd(sorted_q[k].x()), yi = _mm512_set1_pd(sorted_q[k].y()),
                  zi = _mm512_set1_pd(sorted_q[k].z());
    __m512d lanes = _mm512_set1_pd(std::numeric_limits<double>::infinity());
    if (shared) {
      for (std::size_t e = 0; e < count; ++e) {
        filled = append_eight(eights[e], xi, yi, zi, within, k, out, filled, lanes);
      }
    } else {
      for (std::size_t s = 0; s < stretches.count; ++s) {
        for (std::size_t c = stretches.first[s]; c < stretches.last[s]; c += 8) {
          filled = append_eight(load_eight(sorted_q, order, c, stretches.last[s]), xi, yi, zi,
                                within, k, out, filled, lanes);
        }
      }
    }
    ends[k - self] = filled;
    nearest[k - self] = smallest(lanes);
  }
  return filled;
}
#endif

/// Sizes v to hold `entries`, each of which the caller writes, keeping its capacity within
/// [entries, 1.25 entries]: a vector outside that band is reallocated with an eighth to
/// spare. A swarm's neighbour count drifts a little every step: reallocated at every rise, the
/// graph's indices at 10^6 UAVs would be 22 MB of fresh pages each step, faulted in and
/// zero-filled on one thread; grown from its size, a vector doubles, and could hold twice the
/// memory.
///
/// The first `keep` entries (at most v.size()) are kept, also through a reallocation; that one
/// then holds both blocks for a moment.
void size_for(std::vector<std::int32_t>& v, std::size_t entries, std::size_t keep = 0) {
  if (v.capacity() < entries || v.capacity() > entries + entries / 4) {
    if (keep == 0) std::vector<std::int32_t>().swap(v);  // the old block freed before the new one is taken
    std::vector<std::int32_t> fresh;
    fresh.reserve(entries + entries / 8);
    fresh.assign(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(keep));
    v = std::move(fresh);
  }
  v.resize(entries);
}

/// Where the grid search writes a chunk's rows: into the chunk's buffer, which only grows, or
/// straight into the graph's indices while they have room (the chunks that follow the rows
/// before them there).
class RowsOut {
 public:
  explicit RowsOut(std::vector<std::int32_t>& buffer)
      : buffer_(buffer), data_(buffer.data()), room_(buffer.size()) {}
  RowsOut(std::vector<std::int32_t>& buffer, std::int32_t* graph, std::size_t room)
      : buffer_(buffer), data_(graph), room_(room), direct_(true) {}

  /// The rows, with room for `entries` from the start; the first `filled` are kept.
  [[nodiscard]] std::int32_t* room_for(std::size_t entries, std::size_t filled) {
    if (entries > room_) {
      if (direct_) {
        buffer_.assign(data_, data_ + filled);
        direct_ = false;
      }
      buffer_.resize(2 * entries);
      data_ = buffer_.data();
      room_ = buffer_.size();
    }
    return data_;
  }
  [[nodiscard]] std::int32_t* data() const { return data_; }
  /// Whether the rows are in the graph's indices.
  [[nodiscard]] bool direct() const { return direct_; }

 private:
  std::vector<std::int32_t>& buffer_;
  std::int32_t* data_;
  std::size_t room_;
  bool direct_ = false;
};

/// The uniform grid of one search: cells a hair wider than r, keyed (x, y, z) with a margin of
/// one empty cell on every side, and the UAVs sorted by (cell key, index) into grid.order.
class Cells {
 public:
  /// Builds the cells of q; with `anchor` (and a skin) q becomes the grid's anchors, else
  /// the anchors wait for adopt_cell_order.
  Cells(std::span<const Vec3> q, double r, NeighborGrid& grid, bool anchor) : grid_(grid) {
    const std::size_t n = q.size();
    grid.geometry.valid = false;
    // With |dx| <= r the two cell indices differ by at most 1 even after the rounding of
    // (x - x_min) / h (its error is ~1e-16 relative; the margin 1e-9). With a skin, two UAVs
    // within r now, each within half the skin of its anchor (within_skin, whose rounded test
    // the same margin covers), were within r + skin of each other at the build.
    const double skin = grid.skin;
    if (!(skin >= 0.0) || !std::isfinite(skin)) {
      throw std::invalid_argument("find_neighbors_grid: the grid's skin is " + std::to_string(skin) +
                                  " m; expected a finite number >= 0");
    }
    h_ = (r + skin) * (1.0 + 1e-9);
    // Bounds by chunks in parallel, with each chunk's first position that is not finite (a
    // UAV with no cell): minima, maxima and the first are exact in any order.
    struct Box {
      Vec3 lo, hi;
      std::size_t not_finite;
    };
    lo_ = q[0];
    Vec3 hi = q[0];
    for (const Box& box : detail::parallel_chunks<Box>(n, [&](std::size_t b, std::size_t e) {
           Box box{q[b], q[b], n};  // n: none
           for (std::size_t i = b; i < e; ++i) {
             box.lo = box.lo.cwiseMin(q[i]);
             box.hi = box.hi.cwiseMax(q[i]);
             if (box.not_finite == n && !q[i].allFinite()) box.not_finite = i;
           }
           return box;
         })) {
      if (box.not_finite < n) {
        throw std::invalid_argument("find_neighbors_grid: the position of UAV " +
                                    std::to_string(box.not_finite) + " is not finite");
      }
      lo_ = lo_.cwiseMin(box.lo);
      hi = hi.cwiseMax(box.hi);
    }
    // coord() never decreases with the position, so the highest corner has the largest cells.
    for (std::size_t k = 0; k < 3; ++k) dims_[k] = coord(hi, k) + 2;
    grid.cell.resize(n);
    grid.order.resize(n);
    // The keys, and whether they ascend: UAVs already in cell order (as the step keeps them at
    // scale) need no sort and no copy. A chunk compares its first key with the key of the UAV
    // before it, taken again.
    // With a skin the positions are the anchors too, copied in the same pass, unless the
    // caller moves the UAVs and adopt_cell_order brings the anchors in their new places.
    std::uint64_t* const cell = grid.cell.data();
    Eigen::Vector3f* anchors = nullptr;
    if (skin > 0.0 && anchor) {
      grid.anchor.resize(n);
      anchors = grid.anchor.data();
    } else if (skin == 0.0) {
      grid.anchor.clear();
    }
    const auto sorted = detail::parallel_chunks<char>(n, [&](std::size_t b, std::size_t e) {
      std::uint64_t before = b == 0 ? 0 : key(q[b - 1]);
      bool ascending = true;
      for (std::size_t i = b; i < e; ++i) {
        cell[i] = key(q[i]);
        ascending = ascending && before <= cell[i];
        before = cell[i];
      }
      if (anchors != nullptr) {
        for (std::size_t i = b; i < e; ++i) anchors[i] = q[i].cast<float>();
      }
      return static_cast<char>(ascending);
    });
    in_order_ = std::all_of(sorted.begin(), sorted.end(), [](char c) { return c != 0; });
    const double cells = static_cast<double>(dims_[0]) * static_cast<double>(dims_[1]) *
                         static_cast<double>(dims_[2]);
    dense_ = cells <= 4.0 * static_cast<double>(n) + 1024.0;
    if (dense_) {
      count_into_table(static_cast<std::size_t>(cells));
    } else {
      sort_keys();
    }
    grid.geometry = {true, n, r, skin, anchors != nullptr, h_, lo_, dims_, in_order_, dense_};
  }

  /// The cells of the grid's last build.
  explicit Cells(NeighborGrid& grid)
      : grid_(grid), h_(grid.geometry.h), lo_(grid.geometry.lo), dims_(grid.geometry.dims),
        in_order_(grid.geometry.in_order), dense_(grid.geometry.dense) {}

  [[nodiscard]] std::uint64_t coord(const Vec3& p, std::size_t k) const {
    return index_of((p(static_cast<Eigen::Index>(k)) - lo_(static_cast<Eigen::Index>(k))) / h_);
  }
  [[nodiscard]] std::uint64_t key(std::uint64_t cx, std::uint64_t cy, std::uint64_t cz) const {
    return (cx * dims_[1] + cy) * dims_[2] + cz;
  }
  /// key(coord(p, 0), coord(p, 1), coord(p, 2)), x and y divided in the two lanes of one
  /// division (each lane coord's operations, so the same bits): the three divisions were most
  /// of the time of a swarm's keys.
  [[nodiscard]] std::uint64_t key(const Vec3& p) const {
    Pair xy;
    std::memcpy(&xy, p.data(), sizeof xy);
    const Pair cells = (xy - Pair{lo_.x(), lo_.y()}) / Pair{h_, h_};
    return key(index_of(cells[0]), index_of(cells[1]), coord(p, 2));
  }
  [[nodiscard]] bool in_order() const { return in_order_; }
  [[nodiscard]] std::uint64_t height() const { return dims_[2]; }  ///< cells along z, margins included

  /// The cell index of (p - lo) / h >= 0, whose truncation is its floor; + 1 leaves room for
  /// the cell below.
  [[nodiscard]] static std::uint64_t index_of(double cells) {
    return static_cast<std::uint64_t>(static_cast<std::int64_t>(cells)) + 1;
  }

  /// The key of the cell of the UAV at place k of grid.order.
  [[nodiscard]] std::uint64_t cell_at(std::size_t k) const {
    if (!dense_) return grid_.sorted_cell[k];
    // The last cell that starts at k or before: the one that holds k (those after it start
    // past k, empty ones included).
    const auto& start = grid_.cell_start;
    return static_cast<std::uint64_t>(
        std::upper_bound(start.begin(), start.end(), static_cast<std::int32_t>(k)) - start.begin() - 1);
  }
  /// The same, given the key `before` of the cell of a place before k: a walk along the table.
  [[nodiscard]] std::uint64_t cell_at(std::size_t k, std::uint64_t before) const {
    if (!dense_) return grid_.sorted_cell[k];
    while (grid_.cell_start[before + 1] <= static_cast<std::int32_t>(k)) ++before;
    return before;
  }

  /// The end of the places of grid.order in the cell `own`, which holds place k.
  [[nodiscard]] std::size_t cell_end(std::uint64_t own, std::size_t k) const {
    if (dense_) return static_cast<std::size_t>(grid_.cell_start[own + 1]);
    std::size_t end = k + 1;
    while (end < grid_.sorted_cell.size() && grid_.sorted_cell[end] == own) ++end;
    return end;
  }

  /// The stretch [first, last) of grid.order whose cells have keys in [from, to].
  [[nodiscard]] std::pair<std::size_t, std::size_t> range(std::uint64_t from, std::uint64_t to) const {
    if (dense_) {
      return {static_cast<std::size_t>(grid_.cell_start[from]),
              static_cast<std::size_t>(grid_.cell_start[to + 1])};
    }
    const auto begin = grid_.sorted_cell.begin();
    const auto at = std::lower_bound(begin, grid_.sorted_cell.end(), from);
    return {static_cast<std::size_t>(at - begin),
            static_cast<std::size_t>(std::upper_bound(at, grid_.sorted_cell.end(), to) - begin)};
  }

 private:
  /// Dense table: cell_start[c] is where cell c begins in order (a counting sort, O(n)). Its
  /// entries are places of grid.order, which int32 indices number (about 1.5 cells a UAV: in
  /// int64 the table would take 12 B a UAV).
  void count_into_table(std::size_t cells) {
    std::vector<std::int32_t>& start = grid_.cell_start;
    const std::vector<std::uint64_t>& cell = grid_.cell;
    const std::size_t n = cell.size();
    if (in_order_) {
      // Sorted keys: cell c starts at the first place whose key is >= c. Each place writes
      // the starts of the cells after its predecessor's up to its own, in parallel; every
      // entry is written once.
      start.resize(cells + 1);
      detail::parallel_for(n + 1, [&](std::size_t k) {
        const std::uint64_t from = k == 0 ? 0 : cell[k - 1] + 1;
        const std::uint64_t to = k == n ? cells : cell[k];
        for (std::uint64_t c = from; c <= to; ++c) start[c] = static_cast<std::int32_t>(k);
      });
      detail::parallel_for(n, [&](std::size_t k) { grid_.order[k] = static_cast<std::int32_t>(k); });
      return;
    }
    // By parts of the key range, one per thread, side by side: each part counts, numbers and
    // places the UAVs of its own cells in ascending UAV order (a stable sort), so the table
    // and the order are those of one counting sort, for any number of parts. The parts split
    // at the keys of evenly spaced UAVs, which the step's swarm keeps almost sorted: part p's
    // cells then hold almost all of the UAVs [p n / parts, (p + 1) n / parts), the part's own,
    // and the few others (strays, the UAVs that changed cells) are listed by the part that
    // owns them. Each part reads its own UAVs' keys and the lists, not every key.
    // A small swarm's sort is one part: its loops cost a few ns a UAV, less than waking a
    // thread, and a team woken at every step keeps spinning on the core the rest would use.
    const auto parts = n < detail::parallel_min_items
                           ? std::size_t{1}
                           : static_cast<std::size_t>(std::clamp(detail::max_threads(), 1, 64));
    std::vector<std::uint64_t> bound(parts + 1, cells);
    bound[0] = 0;
    for (std::size_t p = 1; p < parts; ++p) {
      bound[p] = std::min<std::uint64_t>(cell[p * n / parts], cells);
    }
    std::sort(bound.begin() + 1, bound.end() - 1);
    const auto own = [n, parts](std::size_t p) { return std::pair{p * n / parts, (p + 1) * n / parts}; };
    std::vector<std::vector<std::int32_t>>& strays = grid_.strays;
    strays.resize(parts);
    std::vector<std::int32_t> base(parts + 1, 0);  // UAVs in the cells before each part
    start.resize(cells + 1);
    // The cells' counts of the part's own UAVs, and its strays.
    detail::parallel_for(parts, [&](std::size_t p) {
      const std::uint64_t from = bound[p], to = bound[p + 1];
      for (std::uint64_t c = from; c < to; ++c) start[c] = 0;
      strays[p].clear();
      std::int32_t count = 0;
      const auto [first, last] = own(p);
      for (std::size_t i = first; i < last; ++i) {
        if (cell[i] >= from && cell[i] < to) {
          ++start[cell[i]];
          ++count;
        } else {
          strays[p].push_back(static_cast<std::int32_t>(i));
        }
      }
      base[p + 1] = count;
    }, 2);
    // The strays each part's cells hold, counted there.
    detail::parallel_for(parts, [&](std::size_t p) {
      const std::uint64_t from = bound[p], to = bound[p + 1];
      for (std::size_t other = 0; other < parts; ++other) {
        if (other == p) continue;
        for (const std::int32_t i : strays[other]) {
          const std::uint64_t c = cell[static_cast<std::size_t>(i)];
          if (c >= from && c < to) {
            ++start[c];
            ++base[p + 1];
          }
        }
      }
    }, 2);
    for (std::size_t p = 0; p < parts; ++p) base[p + 1] += base[p];
    detail::parallel_for(parts, [&](std::size_t p) {
      const std::uint64_t from = bound[p], to = bound[p + 1];
      std::int32_t at = base[p];
      for (std::uint64_t c = from; c < to; ++c) {
        const std::int32_t count = start[c];
        start[c] = at;
        at += count;
      }
      // Placed in ascending UAV order (advancing the starts to the cells' ends ...): the strays
      // of the parts before, the part's own UAVs, the strays of the parts after.
      const auto place = [&](std::size_t i) {
        grid_.order[static_cast<std::size_t>(start[cell[i]]++)] = static_cast<std::int32_t>(i);
      };
      const auto place_strays = [&](std::size_t other) {
        for (const std::int32_t i : strays[other]) {
          const std::uint64_t c = cell[static_cast<std::size_t>(i)];
          if (c >= from && c < to) place(static_cast<std::size_t>(i));
        }
      };
      for (std::size_t other = 0; other < p; ++other) place_strays(other);
      const auto [first, last] = own(p);
      for (std::size_t i = first; i < last; ++i) {
        if (cell[i] >= from && cell[i] < to) place(i);
      }
      for (std::size_t other = p + 1; other < parts; ++other) place_strays(other);
      for (std::uint64_t c = to; c > from + 1; --c) start[c - 1] = start[c - 2];  // ... and back
      if (from < to) start[from] = base[p];
    }, 2);
    // A sort from scratch (a run's first, of the draw) makes most UAVs strays; the lists keep
    // no more than a few times what the sort of a moving swarm needs.
    for (std::vector<std::int32_t>& list : strays) {
      if (list.capacity() > 4 * list.size() + 1024) std::vector<std::int32_t>().swap(list);
    }
    start[cells] = static_cast<std::int32_t>(n);
  }

  /// Sparse: keys sorted by a comparison sort, searched with binary searches.
  void sort_keys() {
    const std::vector<std::uint64_t>& cell = grid_.cell;
    std::iota(grid_.order.begin(), grid_.order.end(), 0);
    if (!in_order_) {
      std::sort(grid_.order.begin(), grid_.order.end(), [&](std::int32_t a, std::int32_t b) {
        const auto ua = static_cast<std::size_t>(a), ub = static_cast<std::size_t>(b);
        return cell[ua] != cell[ub] ? cell[ua] < cell[ub] : a < b;
      });
    }
    grid_.sorted_cell.resize(cell.size());
    for (std::size_t k = 0; k < cell.size(); ++k) {
      grid_.sorted_cell[k] = cell[static_cast<std::size_t>(grid_.order[k])];
    }
  }

  NeighborGrid& grid_;
  double h_ = 0.0;
  Vec3 lo_;
  std::array<std::uint64_t, 3> dims_{1, 1, 1};
  bool in_order_ = false;
  bool dense_ = false;
};

}  // namespace

int grid_lanes() { return detail::has_avx512_lanes() ? 8 : 2; }

bool cell_order(std::span<const Vec3> q, double r, NeighborGrid& grid) {
  grid.order.clear();
  if (q.empty()) {
    grid.geometry = {true, 0, r};
    return true;
  }
  return Cells(q, r, grid, false).in_order();
}

void adopt_cell_order(NeighborGrid& grid, std::span<const Vec3> q) {
  if (!grid.geometry.valid || grid.order.size() != grid.geometry.n) {
    throw std::logic_error("adopt_cell_order: the grid holds no cells of these UAVs");
  }
  if (q.size() != grid.geometry.n) {
    throw std::invalid_argument("adopt_cell_order: " + std::to_string(q.size()) +
                                " positions for the cells of " + std::to_string(grid.geometry.n) +
                                " UAVs");
  }
  if (grid.geometry.skin > 0.0) {
    grid.anchor.resize(q.size());
    detail::parallel_for(q.size(), [&](std::size_t k) { grid.anchor[k] = q[k].cast<float>(); });
    grid.geometry.anchored = true;
  }
  // The table's places and the sorted keys are those of the new order already.
  detail::parallel_for(grid.order.size(), [&](std::size_t k) { grid.order[k] = static_cast<std::int32_t>(k); });
  grid.geometry.in_order = true;
}

bool anchored(const NeighborGrid& grid, std::size_t n, double r) {
  const CellGeometry& built = grid.geometry;
  return built.valid && built.n == n && built.r == r && built.skin == grid.skin &&
         built.skin > 0.0 && built.anchored && grid.anchor.size() == n;
}

bool cells_hold(std::span<const Vec3> q, double r, const NeighborGrid& grid) {
  if (!anchored(grid, q.size(), r)) return false;
  const auto holds = detail::parallel_chunks<char>(q.size(), [&](std::size_t b, std::size_t e) {
    return static_cast<char>(all_within_skin(q.subspan(b, e - b),
                                             std::span(grid.anchor).subspan(b, e - b), grid.skin));
  });
  return std::all_of(holds.begin(), holds.end(), [](char c) { return c != 0; });
}

namespace {

/// find_neighbors_grid, or find_neighbors_in_cells where `same_positions`.
void search_grid(std::span<const Vec3> q, double r, NeighborGraph& graph, NeighborGrid& grid,
                 bool same_positions, std::span<double> nearest2) {
  const int lanes = grid.lanes == 0 ? grid_lanes() : grid.lanes;
  if (lanes != 2 && !(lanes == 8 && grid_lanes() == 8)) {
    throw std::invalid_argument("find_neighbors_grid: no distance test of " +
                                std::to_string(lanes) + " lanes: 2, or 8 with AVX-512; at most " +
                                std::to_string(grid_lanes()) + " on this CPU");
  }
  const std::size_t n = q.size();
  if (!nearest2.empty() && nearest2.size() != n) {
    throw std::invalid_argument("find_neighbors_grid: " + std::to_string(nearest2.size()) +
                                " nearest distances for " + std::to_string(n) + " UAVs");
  }
  const double r2 = r * r;
  // Every entry of both arrays is written below: only their size is set here (a resize
  // zero-fills only what it adds; at 10^6 UAVs a fill of both was 30 MB of stores per step).
  graph.offsets.resize(n + 1);
  graph.offsets[0] = 0;
  if (n == 0) {
    graph.indices.clear();
    return;
  }
  const bool built = same_positions && grid.geometry.valid && grid.geometry.n == n &&
                     grid.geometry.r == r && grid.geometry.skin == grid.skin;
  const Cells cells = built ? Cells(grid) : Cells(q, r, grid, true);

  // Positions in cell order (exact copies), so a cell's candidates lie next to each other.
  const Vec3* sorted_q = q.data();
  if (!cells.in_order()) {
    grid.sorted_q.resize(n);
    detail::parallel_for(n, [&](std::size_t k) { grid.sorted_q[k] = q[static_cast<std::size_t>(grid.order[k])]; });
    sorted_q = grid.sorted_q.data();
  }

  // Visits the candidates of the UAV at place `self` of `order`: the 3 x 3 columns of cells
  // around its own, each a contiguous key range [z - 1, z + 1], hence a contiguous stretch of
  // `order`, visited in ascending place. In a grid at most 4 cells tall (a swarm less than 2 r
  // deep) the cells between the three columns of one x are margin cells, which hold no UAV, so
  // the three stretches are one.
  const bool flat = cells.height() <= 4;
  const std::int32_t* order = grid.order.data();
  // Appends the rows of the UAVs at places [self, end), all in the cell `own`, to the rows
  // [0, filled) of `out`; ends[u] is where the row of UAV self + u ends. The cells around come
  // from the key `own` by the keys' strides (the margins keep every one of them inside the
  // grid).
  const std::uint64_t x_stride = cells.key(1, 0, 0), y_stride = cells.key(0, 1, 0);
  const auto visit = [&cells, flat, order, sorted_q, r2, x_stride, y_stride, lanes](
                         std::size_t self, std::size_t end, std::uint64_t own, RowsOut& out,
                         std::size_t& filled, std::size_t* ends, double* nearest) {
    Stretches stretches;
    for (std::uint64_t column = own - x_stride; column <= own + x_stride; column += x_stride) {
      if (flat) {
        stretches.add(cells.range(column - y_stride - 1, column + y_stride + 1));
        continue;
      }
      for (std::uint64_t y = column - y_stride; y <= column + y_stride; y += y_stride) {
        stretches.add(cells.range(y - 1, y + 1));
      }
    }
    // Room to write every candidate of every UAV, and 8 more for the wide test's last store.
    std::int32_t* const row = out.room_for(filled + (end - self) * stretches.candidates + 8, filled);
    if (lanes == 8) {  // only where the build has the wide test (checked above)
#ifdef WINGFLOCK_AVX512_LANES
      filled = append_cell_by_8(r2, sorted_q, order, stretches, self, end, row, filled, ends, nearest);
#endif
      return;
    }
    for (std::size_t k = self; k < end; ++k) {
      nearest[k - self] = std::numeric_limits<double>::infinity();
      for (std::size_t s = 0; s < stretches.count; ++s) {
        filled = append_within(sorted_q[k], r2, sorted_q, order, stretches.first[s],
                               stretches.last[s], k, row, filled, nearest[k - self]);
      }
      ends[k - self] = filled;
    }
  };

  // One search per cell and its UAVs, in cell order (consecutive cells scan overlapping
  // cells), in fixed chunks of `order` whatever the thread count: each chunk collects its
  // rows, ascending as brute force leaves them (UAVs stored in cell order are found in
  // ascending order, others are sorted), and their total length; then the offsets; then the
  // rows move into place.
  // A visit takes at most `per_visit` UAVs of a cell, so a crowded cell's room for every
  // candidate of every UAV stays a few rows' worth.
  constexpr std::size_t chunk = 512, per_visit = 16;
  const std::size_t chunks = (n + chunk - 1) / chunk;
  if (grid.rows.size() < chunks) grid.rows.resize(chunks);
  const auto chunk_end = [&](std::size_t c) { return std::min(n, (c + 1) * chunk); };
  std::vector<std::int64_t> chunk_start(chunks + 1, 0);  // in graph.indices, once summed
  // UAVs in cell order: the chunks from the first on, while one thread takes them in turn (the
  // first thread's share), write their rows straight into the graph's indices, where they
  // belong, as long as the last search's entries have room; the others are moved after. A
  // chunk goes straight when the chunks before it all went so and are done: `straight`
  // counts them, and `straight_entries` holds their rows' length. Where the rows go changes
  // no entry.
  std::atomic<std::size_t> straight{0};
  std::size_t straight_entries = 0;
  std::int32_t* const indices = graph.indices.data();
  const std::size_t indices_room = graph.indices.size();
  detail::parallel_for(chunks, [&](std::size_t c) {
    RowsOut rows = cells.in_order() && straight.load(std::memory_order_acquire) == c
                       ? RowsOut(grid.rows[c], indices + straight_entries, indices_room - straight_entries)
                       : RowsOut(grid.rows[c]);
    std::array<std::size_t, per_visit> ends;
    std::array<double, per_visit> nearest;
    std::size_t filled = 0;
    std::uint64_t own = cells.cell_at(c * chunk);  // the cell of place k, below
    for (std::size_t k = c * chunk; k < chunk_end(c);) {
      own = cells.cell_at(k, own);
      const std::size_t end = std::min({chunk_end(c), cells.cell_end(own, k), k + per_visit});
      const std::size_t first = k;
      std::size_t start = filled;  // of the row of place k
      visit(first, end, own, rows, filled, ends.data(), nearest.data());
      for (; k < end; ++k) {
        const std::size_t row_end = ends[k - first];
        if (!nearest2.empty()) nearest2[static_cast<std::size_t>(order[k])] = nearest[k - first];
        if (!cells.in_order()) {
          std::sort(rows.data() + start, rows.data() + row_end);
        }
        graph.offsets[static_cast<std::size_t>(order[k]) + 1] = static_cast<std::int64_t>(row_end - start);
        start = row_end;
      }
    }
    chunk_start[c + 1] = static_cast<std::int64_t>(filled);
    if (rows.direct()) {
      straight_entries += filled;
      straight.store(c + 1, std::memory_order_release);
    }
  }, detail::parallel_min_chunks);
  for (std::size_t c = 0; c < chunks; ++c) chunk_start[c + 1] += chunk_start[c];
  if (!cells.in_order()) {
    for (std::size_t i = 0; i < n; ++i) graph.offsets[i + 1] += graph.offsets[i];
  }
  const std::size_t straight_chunks = straight.load(std::memory_order_acquire);
  size_for(graph.indices, static_cast<std::size_t>(chunk_start[chunks]), straight_entries);
  detail::parallel_for(chunks, [&](std::size_t c) {
    const std::int32_t* from = grid.rows[c].data();
    if (cells.in_order()) {
      // The chunk's UAVs are consecutive, and so are their rows: its offsets run on from the
      // rows of the chunks before it, and its rows move in one copy (unless they went
      // straight).
      std::int64_t at = chunk_start[c];
      for (std::size_t i = c * chunk; i < chunk_end(c); ++i) {
        at += graph.offsets[i + 1];  // row i's length, until here
        graph.offsets[i + 1] = at;
      }
      if (c >= straight_chunks) {
        std::copy(from, from + (at - chunk_start[c]), graph.indices.begin() + chunk_start[c]);
      }
      return;
    }
    for (std::size_t k = c * chunk; k < chunk_end(c); ++k) {
      const auto i = static_cast<std::size_t>(grid.order[k]);
      const auto degree = static_cast<std::size_t>(graph.offsets[i + 1] - graph.offsets[i]);
      std::copy(from, from + degree, graph.indices.begin() + graph.offsets[i]);
      from += degree;
    }
  }, detail::parallel_min_chunks);
}

}  // namespace

void find_neighbors_grid(std::span<const Vec3> q, double r, NeighborGraph& graph,
                         NeighborGrid& grid, std::span<double> nearest2) {
  search_grid(q, r, graph, grid, false, nearest2);
}

void find_neighbors_in_cells(std::span<const Vec3> q, double r, NeighborGraph& graph,
                             NeighborGrid& grid, std::span<double> nearest2) {
  search_grid(q, r, graph, grid, true, nearest2);
}

}  // namespace wingflock
