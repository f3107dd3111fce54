// The replay payload of `wingflock view`: what it keeps of a run, within its size budget, and
// how it refuses folders that are not complete runs.

#include "wingflock/replay.hpp"

#include "wingflock/leader.hpp"
#include "wingflock/run_folder.hpp"
#include "wingflock/scenario_io.hpp"

#include "test_support.hpp"

#include <nlohmann/json.hpp>

#include <cstring>
#include <fstream>

namespace wingflock {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

/// Reference decoder of base64 float32 arrays (the viewer's decodeFloats, in C++).
std::vector<float> floats(const std::string& b64) {
  std::string bytes;
  std::uint32_t acc = 0;
  int bits = 0;
  for (const char c : b64) {
    if (c == '=') break;
    const char* alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    acc = acc << 6 | static_cast<std::uint32_t>(std::strchr(alphabet, c) - alphabet);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      bytes.push_back(static_cast<char>((acc >> bits) & 0xffu));
    }
  }
  std::vector<float> out(bytes.size() / sizeof(float));
  std::memcpy(out.data(), bytes.data(), out.size() * sizeof(float));
  return out;
}

/// states.csv parsed whole: rows[frame][uav] = {t, x, y, h, psi}.
std::vector<std::vector<std::array<double, 5>>> read_states(const fs::path& file) {
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);
  std::vector<std::vector<std::array<double, 5>>> rows;
  while (std::getline(in, line)) {
    std::vector<double> v;
    std::stringstream s(line);
    for (std::string f; std::getline(s, f, ',');) v.push_back(std::stod(f));
    if (v[1] == 0) rows.emplace_back();
    rows.back().push_back({v[0], v[2], v[3], v[4], v[6]});
  }
  return rows;
}

class Replay : public ::testing::Test {
 protected:
  /// A real run of `n` UAVs for `duration` seconds, in a folder of the test's temp dir, its
  /// states at every step (a frame each).
  fs::path make_run(const std::string& name, std::int64_t n, double duration = 2.0) const {
    Scenario sc;
    sc.swarm.n_uav = n;
    sc.simulation.duration = duration;
    sc.output.states_every = 1;
    const fs::path folder = dir_ / name;
    (void)run_to_folder(sc, folder);
    return folder;
  }
  static json payload(std::span<const fs::path> runs, const ReplayOptions& options = {}) {
    return json::parse(make_replay_payload(runs, options).json);
  }

  test::TempDir tmp_;
  const fs::path& dir_ = tmp_.path();
};

TEST(Base64, MatchesRfc4648Vectors) {
  const auto b64 = [](std::string_view s) { return base64(std::as_bytes(std::span(s))); };
  EXPECT_EQ(b64(""), "");
  EXPECT_EQ(b64("f"), "Zg==");
  EXPECT_EQ(b64("fo"), "Zm8=");
  EXPECT_EQ(b64("foo"), "Zm9v");
  EXPECT_EQ(b64("foob"), "Zm9vYg==");
  EXPECT_EQ(b64("fooba"), "Zm9vYmE=");
  EXPECT_EQ(b64("foobar"), "Zm9vYmFy");
  const std::array<unsigned char, 3> high = {0xff, 0xfe, 0xfd};
  EXPECT_EQ(base64(std::as_bytes(std::span(high))), "//79");
}

TEST_F(Replay, KeepsEveryFrameAndUavOfASmallRunExactly) {
  const fs::path folder = make_run("small", 30);
  const json j = payload(std::span(&folder, 1));
  ASSERT_EQ(j["format"], "wingflock-replay");
  ASSERT_EQ(j["runs"].size(), 1u);
  const json& run = j["runs"][0];
  EXPECT_EQ(run["n_uav"], 30);
  EXPECT_EQ(run["shown_uav"], 30);
  EXPECT_EQ(run["frame_stride"], 1);

  const auto states = read_states(folder / "states.csv");
  const std::vector<float> t = floats(run["frames"]["t"]);
  const std::vector<float> q = floats(run["frames"]["positions"]);
  const std::vector<float> psi = floats(run["frames"]["headings"]);
  const std::vector<float> mean = floats(run["frames"]["mean"]);
  const std::vector<float> leader = floats(run["frames"]["leader"]);
  ASSERT_EQ(t.size(), states.size());  // 80 steps + t = 0 + t = T: 81 frames
  ASSERT_EQ(t.size(), 81u);
  ASSERT_EQ(q.size(), t.size() * 30 * 3);
  ASSERT_EQ(psi.size(), t.size() * 30);
  const Scenario sc = load_scenario_file(folder / "scenario.yaml");
  for (std::size_t f = 0; f < t.size(); ++f) {
    EXPECT_EQ(t[f], static_cast<float>(states[f][0][0]));
    Vec3 sum = Vec3::Zero();
    for (std::size_t i = 0; i < 30; ++i) {
      const auto& row = states[f][i];
      for (std::size_t c = 0; c < 3; ++c) {
        ASSERT_EQ(q[(f * 30 + i) * 3 + c], static_cast<float>(row[1 + c])) << f << " " << i;
      }
      ASSERT_EQ(psi[f * 30 + i], static_cast<float>(row[4]));
      sum += Vec3{row[1], row[2], row[3]};
    }
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(mean[f * 3 + static_cast<std::size_t>(c)], sum[c] / 30.0, 1e-3);
    }
    const LeaderSample l = sample_leader(sc.leader, states[f][0][0]);
    EXPECT_NEAR(leader[f * 4], l.q.x(), 1e-3);
    EXPECT_NEAR(leader[f * 4 + 2], l.q.z(), 1e-3);
    EXPECT_NEAR(leader[f * 4 + 3], std::atan2(l.p.y(), l.p.x()), 1e-6);
  }
  // The plotted metrics: every step of timeseries.csv.
  EXPECT_EQ(floats(run["series"]["e_q"]).size(), 80u);
  EXPECT_EQ(floats(run["series"]["t"]).back(), static_cast<float>(79 * sc.simulation.dt));
  EXPECT_EQ(run["obstacles"].size(), 2u);
  EXPECT_EQ(run["obstacles"][0]["type"], "cylinder");
  EXPECT_TRUE(run["obstacles"][0]["top"].is_null());
  EXPECT_EQ(run["metrics"], json::parse(test::slurp(folder / "summary.json"))["metrics"]);
  // Bounds hold every UAV and the leader's path.
  const std::vector<float> path = floats(run["leader_path"]);
  for (std::size_t k = 0; k < q.size(); ++k) {
    EXPECT_GE(q[k], run["bounds"]["min"][k % 3].get<double>() - 1e-3);
    EXPECT_LE(q[k], run["bounds"]["max"][k % 3].get<double>() + 1e-3);
  }
  EXPECT_EQ(path.size(), 5000u * 3);
}

TEST_F(Replay, AUavLostLeavesTheFramesAndTheirMean) {
  // UAV 3 of 10 lost at 1 s: its rows of states.csv are NaN from the first frame at 1 s on, its
  // positions in the payload too (the viewer hides them), and the frames' means are the others'.
  Scenario sc;
  sc.swarm.n_uav = 10;
  sc.simulation.duration = 2.0;
  sc.output.states_every = 1;
  sc.failures.emplace();
  sc.failures->events = {{3, 1.0, FailureMode::lost}};
  const fs::path folder = dir_ / "lost";
  (void)run_to_folder(sc, folder);
  const json run = payload(std::span(&folder, 1))["runs"][0];
  const std::vector<float> t = floats(run["frames"]["t"]);
  const std::vector<float> q = floats(run["frames"]["positions"]);
  const std::vector<float> mean = floats(run["frames"]["mean"]);
  const auto states = read_states(folder / "states.csv");
  ASSERT_EQ(t.size(), 81u);
  for (std::size_t f = 0; f < t.size(); ++f) {
    const bool lost = states[f][0][0] >= 1.0;
    ASSERT_EQ(std::isnan(q[(f * 10 + 3) * 3]), lost) << "t = " << t[f];
    ASSERT_EQ(std::isnan(states[f][3][1]), lost);
    double x = 0.0;
    for (std::size_t i = 0; i < 10; ++i) {
      if (!(lost && i == 3)) x += states[f][i][1];
    }
    EXPECT_NEAR(mean[f * 3], x / (lost ? 9.0 : 10.0), 1e-3) << "t = " << t[f];
  }
}

TEST_F(Replay, ThinsFramesToTheBudgetKeepingFirstAndLast) {
  const fs::path folder = make_run("long", 20, 10.0);  // 401 frames
  ReplayOptions options;
  options.max_series_points = 100;
  options.max_path_points = 100;
  for (const double budget : {100e3, 150e3, 250e3}) {
    options.max_bytes = budget;
    const ReplayPayload p = make_replay_payload(std::span(&folder, 1), options);
    EXPECT_LE(static_cast<double>(p.json.size()), budget) << budget;
    const json run = json::parse(p.json)["runs"][0];
    const std::vector<float> t = floats(run["frames"]["t"]);
    EXPECT_EQ(static_cast<std::int64_t>(t.size()), p.runs[0].frames);
    EXPECT_LT(p.runs[0].frames, 401);
    EXPECT_EQ(p.runs[0].frames_in_run, 401);
    EXPECT_EQ(t.front(), 0.0f);
    EXPECT_EQ(t.back(), 10.0f);
    for (std::size_t f = 1; f < t.size(); ++f) EXPECT_GT(t[f], t[f - 1]);
    EXPECT_EQ(floats(run["frames"]["positions"]).size(), t.size() * 20 * 3);
    EXPECT_LE(floats(run["series"]["t"]).size(), 100u);
  }
  options.max_bytes = 80e3;  // not even two frames after the fixed parts
  EXPECT_THROW((void)make_replay_payload(std::span(&folder, 1), options), std::length_error);
}

TEST_F(Replay, ShowsAnEvenSampleOfALargeSwarm) {
  const fs::path folder = make_run("sample", 30, 0.5);
  ReplayOptions options;
  options.max_uav = 7;
  const json run = payload(std::span(&folder, 1), options)["runs"][0];
  EXPECT_EQ(run["shown_uav"], 7);
  const auto ids = run["uav_ids"].get<std::vector<std::int64_t>>();
  EXPECT_EQ(ids, (std::vector<std::int64_t>{0, 4, 8, 12, 17, 21, 25}));
  const auto states = read_states(folder / "states.csv");
  const std::vector<float> q = floats(run["frames"]["positions"]);
  ASSERT_EQ(q.size(), states.size() * 7 * 3);
  for (std::size_t f = 0; f < states.size(); ++f) {
    for (std::size_t k = 0; k < 7; ++k) {
      const auto& row = states[f][static_cast<std::size_t>(ids[k])];
      EXPECT_EQ(q[(f * 7 + k) * 3 + 1], static_cast<float>(row[2]));
    }
  }
  // The mean is still over all 30.
  Vec3 sum = Vec3::Zero();
  for (const auto& row : states[0]) sum += Vec3{row[1], row[2], row[3]};
  EXPECT_NEAR(floats(run["frames"]["mean"])[0], sum.x() / 30.0, 1e-3);
}

TEST_F(Replay, TwoRunsShareTheBudget) {
  const std::array<fs::path, 2> runs = {make_run("a", 20, 1.0), make_run("b", 25, 1.0)};
  const json j = payload(runs);
  ASSERT_EQ(j["runs"].size(), 2u);
  EXPECT_EQ(j["runs"][0]["folder"], "a");
  EXPECT_EQ(j["runs"][1]["n_uav"], 25);

  // A budget that holds all 401 frames of one run but not of two: the pair is thinned, and
  // the whole still fits.
  const std::array<fs::path, 2> long_runs = {make_run("c", 20, 10.0), make_run("d", 20, 10.0)};
  ReplayOptions options;
  options.max_series_points = 100;
  options.max_path_points = 100;
  options.max_bytes = 300e3;
  EXPECT_EQ(make_replay_payload(std::span(long_runs.data(), 1), options).runs[0].frames, 401);
  const ReplayPayload pair = make_replay_payload(long_runs, options);
  EXPECT_LT(pair.runs[0].frames, 401);
  EXPECT_EQ(pair.runs[0].frames, pair.runs[1].frames);
  EXPECT_LE(static_cast<double>(pair.json.size()), options.max_bytes);
}

TEST_F(Replay, EscapesScriptEndTags) {
  // A name cannot hold them (it names a folder); a description can.
  Scenario sc;
  sc.description = "x</script><b>";
  sc.swarm.n_uav = 3;
  sc.simulation.duration = 0.1;
  const fs::path folder = dir_ / "esc";
  (void)run_to_folder(sc, folder);
  const std::string text = make_replay_payload(std::span(&folder, 1), {}).json;
  EXPECT_EQ(text.find("</"), std::string::npos);
  EXPECT_EQ(json::parse(text)["runs"][0]["description"], "x</script><b>");
}

/// Expects make_replay_payload to throw RunFolderError of `kind` whose message holds `text`.
void expect_refused(const fs::path& folder, RunFolderError::Kind kind, const std::string& text) {
  try {
    (void)make_replay_payload(std::span(&folder, 1), {});
    ADD_FAILURE() << folder << " was accepted";
  } catch (const RunFolderError& e) {
    EXPECT_EQ(e.kind(), kind) << e.what();
    EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
  }
}

TEST_F(Replay, RefusesWhatIsNotACompleteRun) {
  using Kind = RunFolderError::Kind;
  expect_refused(dir_ / "nothing", Kind::missing, "no such run folder");
  fs::create_directories(dir_ / "empty");
  expect_refused(dir_ / "empty", Kind::missing, "no summary.json");
  std::ofstream(dir_ / "empty" / "failed.json") << "{}";
  expect_refused(dir_ / "empty", Kind::missing, "failed.json says the run failed");

  const fs::path run = make_run("run", 4, 0.1);
  const std::string states = test::slurp(run / "states.csv");
  const auto rewrite = [&](const std::string& file, const std::string& text) {
    std::ofstream(run / file, std::ios::trunc) << text;
  };
  rewrite("summary.json", "{\"metrics\": ");
  expect_refused(run, Kind::malformed, "summary.json: not valid JSON");
  rewrite("summary.json", "[1]");
  expect_refused(run, Kind::malformed, "no \"metrics\" object");
  rewrite("summary.json", "{\"metrics\": {}}");

  // Rows out of order: swap UAV 1 and 2 of the first frame (lines 3 and 4).
  std::vector<std::string> lines;
  std::stringstream s(states);
  for (std::string l; std::getline(s, l);) lines.push_back(l);
  std::swap(lines[2], lines[3]);
  std::string swapped;
  for (const auto& l : lines) swapped += l + "\n";
  rewrite("states.csv", swapped);
  expect_refused(run, Kind::malformed, "states.csv:3: uav 2 where uav 1 was expected");

  rewrite("states.csv", states.substr(0, states.rfind('\n', states.size() - 2) + 1));
  expect_refused(run, Kind::malformed, "the last frame ends at uav 3 of 4");
  std::string bad = states;
  bad.replace(bad.find(",0,") + 3, 1, "x");
  rewrite("states.csv", bad);
  expect_refused(run, Kind::malformed, "states.csv:2: `x");
  rewrite("states.csv", "t,uav,x,y\n");
  expect_refused(run, Kind::malformed, "states.csv:1: no column `h`");
  rewrite("states.csv", states);
  const std::string series = test::slurp(run / "timeseries.csv");
  rewrite("timeseries.csv", series.substr(0, series.rfind('\n', series.size() - 2) + 1));
  expect_refused(run, Kind::malformed, "timeseries.csv:4: 3 rows; the scenario has 4 steps");
  rewrite("timeseries.csv", series);
  EXPECT_NO_THROW((void)make_replay_payload(std::span(&run, 1), {}));

  fs::remove(run / "states.csv");
  expect_refused(run, Kind::missing, "output.states_max_uav");
}

TEST(ReplayTemplate, FillsItsOnePlaceholder) {
  EXPECT_EQ(fill_replay_template("<a>__WINGFLOCK_DATA__</a>", "{}"), "<a>{}</a>");
  EXPECT_THROW((void)fill_replay_template("<a></a>", "{}"), std::invalid_argument);
  EXPECT_THROW((void)fill_replay_template("__WINGFLOCK_DATA____WINGFLOCK_DATA__", "{}"),
               std::invalid_argument);
}

}  // namespace
}  // namespace wingflock
