#pragma once
// Internal: the run folder's checkpoint.bin, a run's state between two steps in binary.
//
// Layout (version 3, the machine's byte order): the magic "WFCHECK\n", the version (u32), the
// key of the folder's scenario.yaml (u64: FNV-1a of its bytes), the checkpoint interval in
// steps (i64), the UAVs n (i64), then the SwarmState (step, t, n vehicle states of six
// doubles, n dampings, the ids and the anchors each with their count, the anchors' key, the
// seed, the turbulence filters, the failure times, modes and held commands, the GPS biases,
// each with its count, and the broadcasts kept with their count, each its
// step, positions, velocities, row offsets, senders and arrival steps, each with its count), the
// metrics' sums (RunMetrics as its bytes, the degree sum, the counts of lambda2 and of
// connected steps, the colliding pairs with their count, then the count of obstacles entered
// and for each its index, UAV-steps inside, deepest penetration, first time and its UAVs with
// their count), the bytes of timeseries.csv and states.csv that belong to the steps before,
// and last an FNV-1a hash of every byte before it. A file that is cut short, altered or of
// another version is refused whole.

#include "wingflock/run.hpp"

#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>

namespace wingflock::detail {

/// A checkpoint that cannot be read back; what() says why.
class CheckpointFormatError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct CheckpointFile {
  static constexpr std::uint32_t version = 4;
  std::uint64_t scenario_key = 0;      ///< fnv1a of the folder's scenario.yaml
  std::int64_t every = 0;              ///< steps between checkpoints
  RunCheckpoint run;                   ///< the state and the metrics so far
  std::uint64_t timeseries_bytes = 0;  ///< of timeseries.csv, the steps before included
  std::uint64_t states_bytes = 0;      ///< of states.csv (0: none recorded)
};

/// FNV-1a 64-bit hash of bytes.
[[nodiscard]] std::uint64_t fnv1a(std::string_view bytes);

[[nodiscard]] std::string encode_checkpoint(const CheckpointFile& file);
/// Throws CheckpointFormatError naming what is wrong.
[[nodiscard]] CheckpointFile decode_checkpoint(std::string_view bytes);

}  // namespace wingflock::detail
