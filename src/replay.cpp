#include "wingflock/replay.hpp"

#include "wingflock/leader.hpp"
#include "wingflock/scenario_io.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <bit>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <vector>

namespace wingflock {
namespace {

namespace fs = std::filesystem;
using Kind = RunFolderError::Kind;
using json = nlohmann::json;

static_assert(std::endian::native == std::endian::little,
              "the replay payload holds little-endian float32; add a byte swap for this host");

constexpr std::string_view placeholder = "__WINGFLOCK_DATA__";

/// Streams a CSV file of numbers one row at a time; the header names the columns, and only the
/// wanted ones are parsed. Errors name the file and line.
class CsvReader {
 public:
  CsvReader(fs::path path, std::span<const std::string_view> wanted)
      : path_(std::move(path)), in_(path_, std::ios::binary), values_(wanted.size()) {
    if (!in_) {
      throw RunFolderError(Kind::missing, fmt::format("{}: missing or unreadable", path_.string()));
    }
    if (!std::getline(in_, text_)) fail("empty file (expected a header line)");
    line_ = 1;
    std::vector<std::string_view> names = split(text_);
    for (std::string_view w : wanted) {
      const auto it = std::find(names.begin(), names.end(), w);
      if (it == names.end()) fail(fmt::format("no column `{}` in the header", w));
      columns_.push_back(static_cast<std::size_t>(it - names.begin()));
    }
    width_ = names.size();
  }

  /// Reads the next row; false at the end of the file.
  bool next() {
    if (!std::getline(in_, text_)) {
      if (in_.bad()) fail("read error");
      return false;
    }
    ++line_;
    fields_ = split(text_);
    if (fields_.size() != width_) {
      fail(fmt::format("{} fields, the header has {}", fields_.size(), width_));
    }
    for (std::size_t k = 0; k < columns_.size(); ++k) {
      const std::string_view f = fields_[columns_[k]];
      double v = 0.0;
      const auto [end, ec] = std::from_chars(f.data(), f.data() + f.size(), v);
      if (ec != std::errc{} || end != f.data() + f.size()) {
        fail(fmt::format("`{}` is not a number", f));
      }
      values_[k] = v;
    }
    return true;
  }

  [[nodiscard]] double operator[](std::size_t k) const { return values_[k]; }
  [[noreturn]] void fail(const std::string& what) const {
    throw RunFolderError(Kind::malformed, fmt::format("{}:{}: {}", path_.string(), line_, what));
  }

 private:
  static std::vector<std::string_view> split(std::string_view line) {
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    std::vector<std::string_view> out;
    std::size_t start = 0;
    for (std::size_t i = 0; i <= line.size(); ++i) {
      if (i == line.size() || line[i] == ',') {
        out.push_back(line.substr(start, i - start));
        start = i + 1;
      }
    }
    return out;
  }

  fs::path path_;
  std::ifstream in_;
  std::string text_;
  std::vector<std::string_view> fields_;
  std::vector<std::size_t> columns_;
  std::vector<double> values_;
  std::size_t width_ = 0;
  std::int64_t line_ = 0;
};

std::string encode(const std::vector<float>& values) {
  return base64(std::as_bytes(std::span(values)));
}

/// Every k-th of n items and the last, at most `budget` of them (budget >= 2).
struct Decimation {
  std::int64_t stride = 1;
  std::int64_t n = 0;
  [[nodiscard]] bool keeps(std::int64_t i) const { return i % stride == 0 || i == n - 1; }
  [[nodiscard]] std::int64_t kept() const {
    return n == 0 ? 0 : (n - 1) / stride + 1 + ((n - 1) % stride != 0 ? 1 : 0);
  }
};

Decimation decimate(std::int64_t n, std::int64_t budget) {
  Decimation d{1, n};
  if (n <= budget) return d;
  d.stride = budget <= 2 ? std::max<std::int64_t>(n - 1, 1)
                         : (n - 1 + budget - 3) / (budget - 2);  // ceil((n-1)/(budget-2))
  return d;
}

std::string folder_name(const fs::path& folder) {
  const fs::path clean = folder.lexically_normal();
  const fs::path name = clean.has_filename() ? clean.filename() : clean.parent_path().filename();
  return name.string();
}

json read_summary(const fs::path& folder) {
  const fs::path path = folder / "summary.json";
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    const bool failed = fs::exists(folder / "failed.json");
    throw RunFolderError(
        Kind::missing,
        fmt::format("{}: not a complete run folder (no summary.json{})", folder.string(),
                    failed ? "; failed.json says the run failed" : ""));
  }
  std::stringstream text;
  text << in.rdbuf();
  try {
    json j = json::parse(text.str());
    if (!j.is_object() || !j.contains("metrics") || !j["metrics"].is_object()) {
      throw RunFolderError(Kind::malformed,
                           fmt::format("{}: no \"metrics\" object (not a wingflock summary)",
                                       path.string()));
    }
    return j;
  } catch (const json::parse_error& e) {
    throw RunFolderError(Kind::malformed,
                         fmt::format("{}: not valid JSON (byte {})", path.string(), e.byte));
  }
}

json obstacle_json(const Obstacle& obstacle) {
  const auto optional = [](const std::optional<double>& v) { return v ? json(*v) : json(nullptr); };
  if (const auto* c = std::get_if<Cylinder>(&obstacle)) {
    return {{"type", "cylinder"}, {"x", c->axis.x()}, {"y", c->axis.y()},
            {"radius", c->radius}, {"bottom", optional(c->bottom)}, {"top", optional(c->top)}};
  }
  const auto& s = std::get<Sphere>(obstacle);
  return {{"type", "sphere"}, {"x", s.center.x()}, {"y", s.center.y()}, {"h", s.center.z()},
          {"radius", s.radius}};
}

/// Frames of states.csv: how many, and the bounding box of every UAV at every one. Checks that
/// each frame lists UAVs 0..n-1 in order, as a run writes them.
struct StatesScan {
  std::int64_t frames = 0;
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  Vec3 hi = -Vec3::Constant(std::numeric_limits<double>::infinity());
};

constexpr std::array<std::string_view, 6> state_columns = {"t", "uav", "x", "y", "h", "psi"};

StatesScan scan_states(const fs::path& path, std::int64_t n_uav) {
  CsvReader csv(path, state_columns);
  StatesScan scan;
  std::int64_t expected = 0;
  double t = std::numeric_limits<double>::quiet_NaN();
  while (csv.next()) {
    const auto uav = static_cast<std::int64_t>(csv[1]);
    if (uav != expected || static_cast<double>(uav) != csv[1]) {
      csv.fail(fmt::format("uav {} where uav {} was expected (rows go by time, then UAV 0..{})",
                           csv[1], expected, n_uav - 1));
    }
    if (uav == 0) {
      if (scan.frames > 0 && !(csv[0] > t)) csv.fail("time does not increase");
      t = csv[0];
      ++scan.frames;
    } else if (csv[0] != t) {
      csv.fail(fmt::format("t = {} inside the frame of t = {}", csv[0], t));
    }
    const Vec3 q{csv[2], csv[3], csv[4]};
    expected = uav + 1 == n_uav ? 0 : uav + 1;
    if (q.array().isNaN().all()) continue;  // a UAV lost (failures)
    if (!q.allFinite()) csv.fail("a position is not finite");
    scan.lo = scan.lo.cwiseMin(q);
    scan.hi = scan.hi.cwiseMax(q);
  }
  if (expected != 0) csv.fail(fmt::format("the last frame ends at uav {} of {}", expected, n_uav));
  if (scan.frames == 0) csv.fail("no rows");
  return scan;
}

}  // namespace

std::string base64(std::span<const std::byte> bytes) {
  static constexpr char alphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const auto v = std::to_integer<std::uint32_t>(bytes[i]) << 16 |
                   std::to_integer<std::uint32_t>(bytes[i + 1]) << 8 |
                   std::to_integer<std::uint32_t>(bytes[i + 2]);
    for (int s = 18; s >= 0; s -= 6) out.push_back(alphabet[(v >> s) & 63u]);
  }
  if (const std::size_t rest = bytes.size() - i; rest > 0) {
    std::uint32_t v = std::to_integer<std::uint32_t>(bytes[i]) << 16;
    if (rest == 2) v |= std::to_integer<std::uint32_t>(bytes[i + 1]) << 8;
    out.push_back(alphabet[(v >> 18) & 63u]);
    out.push_back(alphabet[(v >> 12) & 63u]);
    out.push_back(rest == 2 ? alphabet[(v >> 6) & 63u] : '=');
    out.push_back('=');
  }
  return out;
}

ReplayPayload make_replay_payload(std::span<const fs::path> runs, const ReplayOptions& options,
                                  std::size_t page_bytes) {
  if (runs.empty()) throw std::invalid_argument("make_replay_payload: no run folder");
  if (options.max_uav < 1 || options.max_series_points < 2 || options.max_path_points < 2) {
    throw std::invalid_argument("make_replay_payload: max_uav >= 1, point limits >= 2");
  }
  const auto n_runs = static_cast<double>(runs.size());
  // Bytes of raw floats each run may use; base64 makes 4 characters of every 3 bytes.
  const double fixed = 64e3 + 4.0 * (5.0 * static_cast<double>(options.max_series_points) +
                                     3.0 * static_cast<double>(options.max_path_points));
  const double per_run =
      ((options.max_bytes - static_cast<double>(page_bytes)) * 0.75) / n_runs - fixed;

  ReplayPayload payload;
  json out_runs = json::array();
  for (const fs::path& folder : runs) {
    if (!fs::is_directory(folder)) {
      throw RunFolderError(Kind::missing,
                           fmt::format("{}: no such run folder", folder.string()));
    }
    const json summary = read_summary(folder);
    const Scenario sc = load_scenario_file(folder / "scenario.yaml");
    const std::int64_t n = sc.swarm.n_uav;
    const fs::path states_path = folder / "states.csv";
    if (!fs::exists(states_path)) {
      throw RunFolderError(
          Kind::missing,
          fmt::format("{}: no states.csv, so no flight to show (states are off when "
                      "output.states_every = 0 or n_uav > output.states_max_uav = {}); rerun "
                      "with --set output.states_max_uav={} (and output.states_every=K to keep "
                      "every K-th step)",
                      folder.string(), sc.output.states_max_uav, n));
    }

    // Pass 1: frames and bounds. Then the budget: the sample of UAVs and the frame stride.
    const StatesScan scan = scan_states(states_path, n);
    ReplayRunInfo info;
    info.n_uav = n;
    info.shown_uav = std::min(n, options.max_uav);
    info.frames_in_run = scan.frames;
    const double frame_bytes = 16.0 * static_cast<double>(info.shown_uav) + 32.0;
    const auto affordable = static_cast<std::int64_t>(std::floor(per_run / frame_bytes));
    if (affordable < 2) {
      throw std::length_error(fmt::format(
          "the size budget of {:.1f} MB cannot hold two frames of {} UAVs; raise it or show "
          "fewer UAVs",
          options.max_bytes / 1e6, info.shown_uav));
    }
    const Decimation frames = decimate(scan.frames, affordable);
    info.frames = frames.kept();

    // The shown UAVs: indices spread evenly over 0..n-1. The initial draw is independent per
    // UAV, so this is a random sample in space.
    std::vector<std::int64_t> ids(static_cast<std::size_t>(info.shown_uav));
    std::vector<std::int64_t> slot(static_cast<std::size_t>(n), -1);
    for (std::int64_t k = 0; k < info.shown_uav; ++k) {
      ids[static_cast<std::size_t>(k)] = k * n / info.shown_uav;
      slot[static_cast<std::size_t>(ids[static_cast<std::size_t>(k)])] = k;
    }

    // Pass 2: the kept frames.
    const auto shown = static_cast<std::size_t>(info.shown_uav);
    const auto kept = static_cast<std::size_t>(info.frames);
    std::vector<float> times, positions(kept * shown * 3), headings(kept * shown), mean, leader;
    times.reserve(kept);
    {
      CsvReader csv(states_path, state_columns);
      std::int64_t frame = -1;
      Vec3 sum = Vec3::Zero();
      std::int64_t flying = 0;  // UAVs not lost
      const auto close_frame = [&] {
        if (frame < 0 || !frames.keeps(frame)) return;
        const Vec3 m = sum / static_cast<double>(flying);
        mean.insert(mean.end(), {float(m.x()), float(m.y()), float(m.z())});
      };
      while (csv.next()) {
        const auto uav = static_cast<std::int64_t>(csv[1]);
        if (uav == 0) {
          close_frame();
          ++frame;
          sum.setZero();
          flying = 0;
          if (frames.keeps(frame)) {
            const double t = csv[0];
            times.push_back(static_cast<float>(t));
            const LeaderSample l = sample_leader(sc.leader, t);
            leader.insert(leader.end(), {float(l.q.x()), float(l.q.y()), float(l.q.z()),
                                         float(std::atan2(l.p.y(), l.p.x()))});
          }
        }
        if (!frames.keeps(frame)) continue;
        // A UAV lost has NaN rows: left out of the mean, NaN in the payload (the viewer hides it).
        if (const Vec3 q{csv[2], csv[3], csv[4]}; !q.array().isNaN().all()) {
          sum += q;
          ++flying;
        }
        const std::int64_t k = slot[static_cast<std::size_t>(uav)];
        if (k < 0) continue;
        const std::size_t at = (times.size() - 1) * shown + static_cast<std::size_t>(k);
        positions[3 * at] = static_cast<float>(csv[2]);
        positions[3 * at + 1] = static_cast<float>(csv[3]);
        positions[3 * at + 2] = static_cast<float>(csv[4]);
        headings[at] = static_cast<float>(csv[5]);
      }
      close_frame();
      if (times.size() != kept) csv.fail("states.csv changed while it was read");
    }

    // The plotted metrics, every k-th step.
    constexpr std::array<std::string_view, 5> series_names = {"t", "e_q", "e_h", "lambda2",
                                                              "min_separation"};
    const std::int64_t steps = sc.simulation.steps();
    const Decimation rows = decimate(steps, options.max_series_points);
    std::array<std::vector<float>, series_names.size()> series;
    {
      CsvReader csv(folder / "timeseries.csv", series_names);
      std::int64_t row = 0;
      while (csv.next()) {
        if (row < steps && rows.keeps(row)) {
          for (std::size_t c = 0; c < series.size(); ++c) {
            series[c].push_back(static_cast<float>(csv[c]));
          }
        }
        ++row;
      }
      if (row != steps) {
        csv.fail(fmt::format("{} rows; the scenario has {} steps", row, steps));
      }
    }

    // The leader's whole path, and the scene's bounds: the swarm at every frame and the path.
    const double duration = sc.simulation.duration;
    std::vector<float> path;
    Vec3 lo = scan.lo;
    Vec3 hi = scan.hi;
    for (std::int64_t k = 0; k < options.max_path_points; ++k) {
      const double t = duration * static_cast<double>(k) /
                       static_cast<double>(options.max_path_points - 1);
      const Vec3 q = sample_leader(sc.leader, t).q;
      path.insert(path.end(), {float(q.x()), float(q.y()), float(q.z())});
      lo = lo.cwiseMin(q);
      hi = hi.cwiseMax(q);
    }

    json run;
    run["label"] = fmt::format("{} · {} · seed {}", sc.name, variant_name(sc.control),
                               sc.simulation.seed);
    run["folder"] = folder_name(folder);
    run["scenario"] = sc.name;
    run["description"] = sc.description;
    run["flocking"] = sc.control.flocking->name;
    run["avoidance"] = sc.control.avoidance->name;
    run["variant"] = variant_name(sc.control);
    run["seed"] = sc.simulation.seed;
    run["n_uav"] = n;
    run["shown_uav"] = info.shown_uav;
    run["uav_ids"] = ids;
    run["r"] = sc.control.r;
    run["d"] = sc.control.d;
    run["dt"] = sc.simulation.dt;
    run["frames_in_run"] = info.frames_in_run;
    run["frame_stride"] = frames.stride;
    run["frames"] = {{"t", encode(times)},         {"positions", encode(positions)},
                     {"headings", encode(headings)}, {"mean", encode(mean)},
                     {"leader", encode(leader)}};
    run["leader_path"] = encode(path);
    json s = json::object();
    for (std::size_t c = 0; c < series.size(); ++c) {
      s[std::string(series_names[c])] = encode(series[c]);
    }
    run["series"] = std::move(s);
    run["series_stride"] = rows.stride;
    json obstacles = json::array();
    for (const Obstacle& o : sc.obstacles) obstacles.push_back(obstacle_json(o));
    run["obstacles"] = std::move(obstacles);
    run["bounds"] = {{"min", {lo.x(), lo.y(), lo.z()}}, {"max", {hi.x(), hi.y(), hi.z()}}};
    run["metrics"] = summary["metrics"];
    out_runs.push_back(std::move(run));
    payload.runs.push_back(info);
  }

  const json doc = {{"format", "wingflock-replay"}, {"version", 1}, {"runs", std::move(out_runs)}};
  std::string text = doc.dump();
  // Inside <script>, "</" could close the element; "<\/" is the same JSON string.
  for (std::size_t at = text.find("</"); at != std::string::npos; at = text.find("</", at + 3)) {
    text.replace(at, 2, "<\\/");
  }
  payload.json = std::move(text);
  return payload;
}

std::string fill_replay_template(std::string_view template_html, std::string_view payload_json) {
  const std::size_t at = template_html.find(placeholder);
  if (at == std::string_view::npos ||
      template_html.find(placeholder, at + placeholder.size()) != std::string_view::npos) {
    throw std::invalid_argument(
        fmt::format("the viewer template must hold the placeholder {} exactly once", placeholder));
  }
  std::string page;
  page.reserve(template_html.size() + payload_json.size());
  page.append(template_html.substr(0, at));
  page.append(payload_json);
  page.append(template_html.substr(at + placeholder.size()));
  return page;
}

}  // namespace wingflock
