// `wingflock view`: a self-contained 3D replay of one or two run folders, for the browser.

#include "cli.hpp"

#include "wingflock/replay.hpp"
#include "wingflock/run_folder.hpp"

#include <fmt/format.h>

#include <filesystem>
#include <optional>
#include <fstream>
#include <sstream>
#include <system_error>

namespace wingflock::cli {
namespace {

namespace fs = std::filesystem;

std::string default_output(const std::vector<std::string>& runs) {
  const fs::path first = fs::path(runs.front()).lexically_normal();
  if (runs.size() == 1) return (first / "replay.html").string();
  fs::path second = fs::path(runs[1]).lexically_normal();
  if (!second.has_filename()) second = second.parent_path();
  return (first / fmt::format("replay-vs-{}.html", second.filename().string())).string();
}

}  // namespace

fs::path viewer_path(const std::string& given) {
  if (!given.empty()) return given;
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path("viewer.html") : self.parent_path() / "viewer.html";
}

std::optional<std::string> load_viewer(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

ReplayPayload write_replay(const std::string& page_template, std::span<const fs::path> runs,
                           const fs::path& out, const ReplayOptions& options) {
  ReplayPayload payload = make_replay_payload(runs, options, page_template.size());
  write_text_file(out, fill_replay_template(page_template, payload.json));
  payload.json.clear();
  return payload;
}

int run_view(const ViewOptions& options) {
  const fs::path viewer = viewer_path(options.viewer);
  const std::optional<std::string> page_template = load_viewer(viewer);
  if (!page_template) {
    fmt::print(stderr, "error: {}: {}\n", viewer.string(), viewer_missing);
    return exit_missing;
  }
  const std::vector<fs::path> folders(options.runs.begin(), options.runs.end());
  ReplayOptions replay;
  replay.max_uav = options.max_uav;
  replay.max_bytes = options.max_mb * 1e6;
  const std::string out = options.out.empty() ? default_output(options.runs) : options.out;
  ReplayPayload payload;
  try {
    payload = write_replay(*page_template, folders, out, replay);  // OutputError: exit 5
  } catch (const RunFolderError& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return e.kind() == RunFolderError::Kind::missing ? exit_missing : exit_data;
  } catch (const std::length_error& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return exit_usage;
  } catch (const std::invalid_argument& e) {
    fmt::print(stderr, "error: {}: {}\n", viewer.string(), e.what());
    return exit_data;
  }

  for (std::size_t k = 0; k < folders.size(); ++k) {
    const ReplayRunInfo& r = payload.runs[k];
    fmt::print("{}: {} of {} UAVs, {} of {} frames\n", folders[k].string(), r.shown_uav,
               r.n_uav, r.frames, r.frames_in_run);
  }
  fmt::print("replay: {} ({:.1f} MB); open it in a browser\n", out,
             static_cast<double>(fs::file_size(out)) / 1e6);
  return exit_ok;
}

}  // namespace wingflock::cli
