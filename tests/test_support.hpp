#pragma once
// Helpers shared by the tests: central finite differences and hand-made swarms.

#include "wingflock/math.hpp"
#include "wingflock/metrics.hpp"
#include "wingflock/neighbors.hpp"
#include "wingflock/scenario.hpp"
#include "wingflock/scenario_io.hpp"
#include "wingflock/vehicle.hpp"

#include "../src/checkpoint.hpp"
#include "../src/parallel.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <numbers>
#include <random>
#include <span>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

namespace wingflock::test {

/// The message that refuses a minimal document (a two-point leader, no obstacles: lines 1-2)
/// followed by `extra`, as "t.yaml"; "(accepted)" if none does.
inline std::string error_of_document(const std::string& extra) {
  try {
    (void)load_scenario_text("leader: {type: polyline, waypoints: [[0, 0], [100, 0]]}\nobstacles: []\n" + extra,
                             "t.yaml");
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "(accepted)";
}

/// Runs the rest of the scope with this many OpenMP threads, then restores the count it found
/// (also when an assertion leaves the scope early).
using Threads = detail::ScopedThreads;

/// The state as a checkpoint file carries it: written and read back.
inline SwarmState through_checkpoint(const SwarmState& state) {
  detail::CheckpointFile file;
  file.run.state = state;
  return detail::decode_checkpoint(detail::encode_checkpoint(file)).run.state;
}

/// The hash of the state `steps` steps from the initial draw of `seed`, on `threads` threads.
inline std::uint64_t hash_after(const Scenario& scenario, std::uint64_t seed, int steps, int threads) {
  const Threads use(threads);
  SwarmState state = initial_state(scenario, seed);
  Workspace ws = make_workspace(scenario);
  for (int k = 0; k < steps; ++k) step(scenario, state, ws);
  return hash_state(state);
}

/// Runs `steps` steps from the initial draw of `seed` and checks the run's determinism: 1 and
/// 2 threads end on the same hash, and so does the state at step `split` copied, or written
/// as a checkpoint and read back, then stepped on with a fresh workspace. Returns the state at
/// `split`.
inline SwarmState expect_the_same_bits_on_threads_and_resume(const Scenario& scenario, std::uint64_t seed,
                                                             int split, int steps) {
  const std::uint64_t one = hash_after(scenario, seed, steps, 1);
  EXPECT_EQ(hash_after(scenario, seed, steps, 2), one) << "1 and 2 threads";
  SwarmState state = initial_state(scenario, seed);
  Workspace ws = make_workspace(scenario);
  for (int k = 0; k < split; ++k) step(scenario, state, ws);
  const SwarmState at_split = state;
  SwarmState copy = through_checkpoint(state);
  Workspace fresh = make_workspace(scenario);
  for (int k = split; k < steps; ++k) {
    step(scenario, state, ws);
    step(scenario, copy, fresh);
  }
  EXPECT_EQ(hash_state(state), one) << "copied at step " << split;
  EXPECT_EQ(hash_state(copy), one) << "through a checkpoint at step " << split;
  return at_split;
}

inline std::filesystem::path source_dir() { return WINGFLOCK_SOURCE_DIR; }

/// The registered laws' names as messages list them: "normal, altitude-consensus, ...".
template <class Law>
std::string names_of(std::span<const Law* const> laws) {
  std::string out;
  for (const Law* law : laws) out += (out.empty() ? "" : ", ") + std::string(law->name);
  return out;
}
inline std::filesystem::path paper_scenario(const std::string& name) {
  return source_dir() / "scenarios" / "paper" / (name + ".yaml");
}

/// Each vertex's smallest squared_distance to a neighbour in the graph, infinity for none:
/// the nearest neighbours the grid's search leaves, by brute force.
inline std::vector<double> nearest_of(std::span<const Vec3> q, const NeighborGraph& graph) {
  std::vector<double> nearest2(q.size(), std::numeric_limits<double>::infinity());
  for (std::size_t i = 0; i < q.size(); ++i) {
    for (const std::int32_t j : graph.of(i)) {
      nearest2[i] = std::min(nearest2[i], squared_distance(q[i], q[static_cast<std::size_t>(j)]));
    }
  }
  return nearest2;
}

/// Positions rounded to float, as the grid keeps its anchors (NeighborGrid::anchor).
inline std::vector<Eigen::Vector3f> floats_of(std::span<const Vec3> q) {
  std::vector<Eigen::Vector3f> f;
  f.reserve(q.size());
  for (const Vec3& p : q) f.push_back(p.cast<float>());
  return f;
}

/// The bits of every number in a step's metrics, in order.
inline std::vector<std::uint64_t> bits_of(const StepMetrics& m) {
  std::vector<std::uint64_t> bits;
  for (const double x : {m.t, m.e_q, m.e_h, m.kappa, m.lambda2, m.lambda2_largest,
                         m.min_separation, m.min_clearance, m.leader.x(), m.leader.y(),
                         m.leader.z(), m.leader_velocity.x(), m.leader_velocity.y(),
                         m.leader_velocity.z()}) {
    bits.push_back(std::bit_cast<std::uint64_t>(x));
  }
  for (const std::int64_t x : {std::int64_t{m.connected}, m.components, m.inside, m.degree_sum}) {
    bits.push_back(static_cast<std::uint64_t>(x));
  }
  return bits;
}

/// A fresh, empty folder for the current test, named after it and the process, removed at
/// the end: two suites (say release and sanitize) may run the same test at the same time.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = std::filesystem::temp_directory_path() /
            (std::string("wingflock-") + info->test_suite_name() + "-" + info->name() + "-" +
             std::to_string(::getpid()));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  ~TempDir() { std::filesystem::remove_all(path_); }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

/// The whole content of a file ("" when it cannot be read).
inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Constraints (2) and (4) and the heading range hold for a state: V in [v_min, v_max], hdot in
/// [glide, climb], psi in (-pi, pi].
inline ::testing::AssertionResult within_bands(const VehicleParams& vp, const VehicleState& v) {
  if (v.V < vp.v_min || v.V > vp.v_max) {
    return ::testing::AssertionFailure() << "V = " << v.V << " outside [" << vp.v_min << ", " << vp.v_max << "]";
  }
  if (v.hdot < vp.glide_max || v.hdot > vp.climb_max) {
    return ::testing::AssertionFailure() << "hdot = " << v.hdot << " outside [" << vp.glide_max << ", " << vp.climb_max << "]";
  }
  if (!(v.psi > -std::numbers::pi && v.psi <= std::numbers::pi)) {
    return ::testing::AssertionFailure() << "psi = " << v.psi << " outside (-pi, pi]";
  }
  return ::testing::AssertionSuccess();
}

/// Central-difference gradient of a scalar field.
inline Vec3 fd_gradient(const std::function<double(const Vec3&)>& f, const Vec3& x, double h) {
  Vec3 g;
  for (int k = 0; k < 3; ++k) {
    Vec3 a = x, b = x;
    a(k) += h;
    b(k) -= h;
    g(k) = (f(a) - f(b)) / (2.0 * h);
  }
  return g;
}

/// Central-difference Jacobian of a vector field (the Hessian when it is a gradient).
inline Mat3 fd_jacobian(const std::function<Vec3(const Vec3&)>& f, const Vec3& x, double h) {
  Mat3 J;
  for (int k = 0; k < 3; ++k) {
    Vec3 a = x, b = x;
    a(k) += h;
    b(k) -= h;
    J.col(k) = (f(a) - f(b)) / (2.0 * h);
  }
  return J;
}

/// max |a - b| <= tol * max(1, max |b|): a relative tolerance with an absolute floor.
template <class A, class B>
::testing::AssertionResult near_rel(const A& a, const B& b, double tol) {
  const double scale = std::max(1.0, b.cwiseAbs().maxCoeff());
  const double err = (a - b).cwiseAbs().maxCoeff();
  if (err <= tol * scale) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "error " << err << " > " << tol << " x " << scale
                                       << "\nactual\n" << a << "\nexpected\n" << b;
}

}  // namespace wingflock::test
