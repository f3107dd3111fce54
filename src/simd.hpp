#pragma once
// Internal: which SIMD registers wider than SSE2's this build may use, whether the CPU has
// them, and the helpers of code written once for one value or several in lanes.

// Code for AVX2's four double lanes (RK4's, vehicle.cpp) is compiled beside SSE2's two in
// GCC's x86-64 builds only, in functions marked [[gnu::target("avx2")]] and called where the
// CPU has AVX2. clang checks the ABI of the always-inline helpers, which take the wide vectors
// by value, before it inlines them into such functions. The lanes take the operations of one
// at a time in the same order, and the build never contracts a multiply and an add into an
// FMA (-ffp-contract=off), so every width gives the same bits.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define WINGFLOCK_AVX2_LANES 1
#endif

// AVX-512's intrinsics (the grid's distance test, neighbors.cpp) in functions marked
// [[gnu::target("avx512f,avx512vl")]], called where the CPU has AVX-512 F and VL: in GCC's and
// clang's x86-64 builds (the fuzzing build is clang's).
#if defined(__x86_64__) && defined(__GNUC__)
#define WINGFLOCK_AVX512_LANES 1
#endif

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace wingflock::detail {

/// Whether this CPU runs the AVX2 code (false where the build has none).
inline bool has_avx2_lanes() {
#ifdef WINGFLOCK_AVX2_LANES
  static const bool has = __builtin_cpu_supports("avx2");
  return has;
#else
  return false;
#endif
}

/// Whether this CPU runs the AVX-512 code (F and VL; false where the build has none).
inline bool has_avx512_lanes() {
#ifdef WINGFLOCK_AVX512_LANES
  static const bool has = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl");
  return has;
#else
  return false;
#endif
}

/// The widest lanes of the code written for them (below) that this CPU runs: 4 where it runs
/// the AVX2 code, else 2 (SSE2's, which every x86-64 has; GCC's vector extension elsewhere).
inline int widest_lanes() { return has_avx2_lanes() ? 4 : 2; }

/// `width` lanes, 0 meaning widest_lanes(), checked: 1, 2, or 4 where the CPU runs them. Throws
/// std::invalid_argument, naming `caller`, for a width this CPU cannot run.
inline int checked_width(const char* caller, int width) {
  if (width == 0) return widest_lanes();
  if (width == 1 || width == 2 || (width == 4 && widest_lanes() >= 4)) return width;
  throw std::invalid_argument(std::string(caller) + ": no width of " + std::to_string(width) +
                              " lanes: 1, 2 or 4 (with AVX2), at most " +
                              std::to_string(widest_lanes()) + " on this CPU");
}

// Code written once for a number type T: double, one item, or W doubles, W items in the W
// lanes of a SIMD register (GCC's vector extension, which clang compiles too): 2 in SSE2's,
// which every x86-64 has, or 4 in AVX2's, in functions compiled for it. The helpers below take
// the wider vectors by value. GCC notes that their ABI would depend on AVX, but they are
// always inlined into the functions compiled for it, never called: the files that use them
// are compiled with -Wno-psabi (CMakeLists.txt; GCC 12 ignores the diagnostic pragma for it).
using Pair = double __attribute__((vector_size(16)));
using Quad = double __attribute__((vector_size(32)));

/// Items per value of T.
template <class T>
constexpr int lanes = static_cast<int>(sizeof(T) / sizeof(double));

// Lane k of a value, and of a mask (a bool for one UAV; for lanes, what their comparisons
// give: all bits set where true).
template <class T>
[[gnu::always_inline]] inline double lane(const T& x, int k) {
  if constexpr (std::is_same_v<T, double>) {
    return x;
  } else {
    return x[k];
  }
}
template <class T>
[[gnu::always_inline]] inline void set_lane(T& x, int k, double v) {
  if constexpr (std::is_same_v<T, double>) {
    x = v;
  } else {
    x[k] = v;
  }
}
template <class Mask>
[[gnu::always_inline]] inline bool holds(const Mask& m, int k) {
  if constexpr (std::is_same_v<Mask, bool>) {
    return m;
  } else {
    return m[k] != 0;
  }
}
template <class Mask>
[[gnu::always_inline]] inline bool any(const Mask& m) {
  if constexpr (std::is_same_v<Mask, bool>) {
    return m;
  } else if constexpr (lanes<Mask> == 4) {
    return any(__builtin_shufflevector(m, m, 0, 1) | __builtin_shufflevector(m, m, 2, 3));
  } else {
    return (m[0] | m[1]) != 0;
  }
}

/// x with the sign bit of `sign` (std::copysign lane by lane); |x| (std::abs) with sign 0.0.
template <class T>
[[gnu::always_inline]] inline T with_sign_of(T x, T sign) {
  if constexpr (std::is_same_v<T, double>) {
    return std::copysign(x, sign);
  } else {
    using Bits = decltype(x < x);
    const Bits sign_bit = Bits{} + std::numeric_limits<std::int64_t>::min();
    return std::bit_cast<T>((std::bit_cast<Bits>(x) & ~sign_bit) |
                            (std::bit_cast<Bits>(sign) & sign_bit));
  }
}
template <class T>
[[gnu::always_inline]] inline T magnitude(T x) {
  return with_sign_of(x, T{} + 0.0);
}
/// a where m holds, else b.
template <class Mask, class T>
[[gnu::always_inline]] inline T pick(Mask m, T a, T b) {
  return m ? a : b;
}

}  // namespace wingflock::detail
