#pragma once
// Internal: which SIMD registers wider than SSE2's this build may use, and whether the CPU has
// them.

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

}  // namespace wingflock::detail
