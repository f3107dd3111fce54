#pragma once
/// The replay payload of `wingflock view`: one or two run folders (docs/cli.md) read, sampled and
/// decimated to a size budget, for the browser viewer (docs/replay.md gives the format).

#include <cstdint>
#include <filesystem>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace wingflock {

/// A run folder cannot be replayed. what() names the file (and line) and what is wrong.
class RunFolderError : public std::runtime_error {
 public:
  enum class Kind {
    missing,    ///< the folder or one of its files is missing or unreadable
    malformed,  ///< a file is there but its content is not what a run writes
  };
  RunFolderError(Kind kind, const std::string& what) : std::runtime_error(what), kind_(kind) {}
  [[nodiscard]] Kind kind() const { return kind_; }

 private:
  Kind kind_;
};

struct ReplayOptions {
  std::int64_t max_uav = 1000;            ///< UAVs drawn per run; more are an even sample
  double max_bytes = 48e6;                ///< size budget of the whole page [bytes]
  std::int64_t max_series_points = 5000;  ///< samples per plotted metric and run
  std::int64_t max_path_points = 5000;    ///< points of the leader's path
};

/// What the budget kept of one run: the numbers the viewer states on screen.
struct ReplayRunInfo {
  std::int64_t n_uav = 0;         ///< UAVs in the run
  std::int64_t shown_uav = 0;     ///< UAVs in the replay (all, or an even sample)
  std::int64_t frames_in_run = 0; ///< recorded times in states.csv
  std::int64_t frames = 0;        ///< recorded times in the replay (every k-th, and the last)
};

struct ReplayPayload {
  std::string json;                ///< the payload, safe to embed in an HTML <script> element
  std::vector<ReplayRunInfo> runs; ///< per run, in order
};

/// Reads the run folders (each must hold a complete run: summary.json, scenario.yaml,
/// timeseries.csv and states.csv) and builds the payload within options.max_bytes, less
/// `page_bytes` for the viewer itself. Throws RunFolderError, or ScenarioError for a bad
/// scenario.yaml.
[[nodiscard]] ReplayPayload make_replay_payload(std::span<const std::filesystem::path> runs,
                                                const ReplayOptions& options,
                                                std::size_t page_bytes = 0);

/// The viewer template with its one data placeholder `__WINGFLOCK_DATA__` replaced by the
/// payload. Throws std::invalid_argument when the template does not hold exactly one.
[[nodiscard]] std::string fill_replay_template(std::string_view template_html,
                                               std::string_view payload_json);

/// Base64 (RFC 4648, padded) of raw bytes.
[[nodiscard]] std::string base64(std::span<const std::byte> bytes);

}  // namespace wingflock
