#include "wingflock/run_folder.hpp"

#include "wingflock/reproduce.hpp"
#include "wingflock/scenario_io.hpp"

#include "test_support.hpp"
#include "../src/checkpoint.hpp"

#include <fstream>
#include <sstream>

namespace wingflock {
namespace {

namespace fs = std::filesystem;

using test::TempDir;

std::string read(const fs::path& p) { return test::slurp(p); }

std::string first_line(const fs::path& p) {
  std::ifstream in(p);
  std::string line;
  std::getline(in, line);
  return line;
}

Scenario short_case(const char* name, double duration) {
  return load_scenario_file(test::paper_scenario(name),
                            {{"simulation.duration", std::to_string(duration)}});
}

TEST(RunFolder, SameScenarioAndSeedGiveByteIdenticalFolders) {
  TempDir tmp;
  const Scenario sc = load_scenario_file(test::paper_scenario("case1"));
  (void)run_to_folder(sc, tmp.path() / "a");
  (void)run_to_folder(sc, tmp.path() / "b");
  // Every file but resources.json (memory and wall times) the same bytes.
  for (const char* file : {"scenario.yaml", "states.csv", "timeseries.csv", "summary.json"}) {
    EXPECT_EQ(read(tmp.path() / "a" / file), read(tmp.path() / "b" / file)) << file;
  }
  EXPECT_EQ(read(tmp.path() / "a" / "summary.json").find("wall_time_s"), std::string::npos);
}

TEST(RunFolder, ResolvedScenarioReproducesTheFolder) {
  TempDir tmp;
  const Scenario sc = load_scenario_file(test::paper_scenario("case2"),
                                         {{"swarm.n_uav", "9"}, {"simulation.seed", "77"},
                                          {"simulation.duration", "12"}});
  (void)run_to_folder(sc, tmp.path() / "first");
  const Scenario again = load_scenario_file(tmp.path() / "first" / "scenario.yaml");
  (void)run_to_folder(again, tmp.path() / "again");
  for (const char* file : {"scenario.yaml", "states.csv", "timeseries.csv"}) {
    EXPECT_EQ(read(tmp.path() / "first" / file), read(tmp.path() / "again" / file)) << file;
  }
}

TEST(RunFolder, FilesHaveTheSpecColumnsAndRows) {
  TempDir tmp;
  const Scenario sc = short_case("case1", 2.0);  // 80 steps
  const RunResult r = run_to_folder(sc, tmp.path() / "run");
  const fs::path dir = tmp.path() / "run";
  EXPECT_TRUE(first_line(dir / "timeseries.csv")
                  .starts_with("t,e_q,e_h,kappa,lambda2,connected,components,min_separation,"));
  EXPECT_NE(first_line(dir / "timeseries.csv").find(",x_L,y_L,h_L"), std::string::npos);
  EXPECT_TRUE(first_line(dir / "states.csv").starts_with("t,uav,x,y,h,V,psi,hdot,V_c,psi_c,h_c"));
  const std::string series = read(dir / "timeseries.csv");
  EXPECT_EQ(std::count(series.begin(), series.end(), '\n'), 1 + 80);
  const std::string states = read(dir / "states.csv");
  EXPECT_EQ(std::count(states.begin(), states.end(), '\n'), 1 + 20 * 21);  // t_0, t_4 .. t_80
  const std::string summary = read(dir / "summary.json");
  for (const char* key : {"\"schema\": 2", "\"scenario\": \"case1\"", "\"kappa_bar\"",
                          "\"Lambda\"", "\"clamps\"", "\"steps\": 80", "\"state_hash\""}) {
    EXPECT_NE(summary.find(key), std::string::npos) << key;
  }
  const std::string resources = read(dir / "resources.json");
  for (const char* key : {"\"wall_time_s\"", "\"state_B_per_uav\"", "\"workspace_B_per_uav\"",
                          "\"graph_B_per_uav\"", "\"setup_wall_s\"", "\"lambda2_sample_wall_s\"",
                          "\"agent_steps_per_s\"", "\"first_step\": 0"}) {
    EXPECT_NE(resources.find(key), std::string::npos) << key;
  }
  EXPECT_EQ(r.metrics.steps, 80);
}

TEST(RunFolder, NumbersReadBackExactly) {
  TempDir tmp;
  const Scenario sc = short_case("case1", 1.0);
  (void)run_to_folder(sc, tmp.path() / "run");
  const RunResult r = simulate(sc);  // the same run, its series kept in memory
  ASSERT_EQ(r.series.size(), 40u);
  std::ifstream in(tmp.path() / "run" / "timeseries.csv");
  std::string line;
  std::getline(in, line);
  for (const StepMetrics& m : r.series) {
    std::getline(in, line);
    std::stringstream row(line);
    std::string t, e_q;
    std::getline(row, t, ',');
    std::getline(row, e_q, ',');
    EXPECT_EQ(std::stod(t), m.t);
    EXPECT_EQ(std::stod(e_q), m.e_q);
  }
}

TEST(RunFolder, ExistingFolderIsNeverOverwritten) {
  TempDir tmp;
  const Scenario sc = short_case("case1", 0.5);
  fs::create_directories(tmp.path() / "taken");
  std::ofstream(tmp.path() / "taken" / "keep.txt") << "precious";
  EXPECT_THROW((void)run_to_folder(sc, tmp.path() / "taken"), OutputError);
  EXPECT_EQ(read(tmp.path() / "taken" / "keep.txt"), "precious");
  EXPECT_FALSE(fs::exists(tmp.path() / "taken" / "summary.json"));

  const fs::path first = default_run_folder(tmp.path(), sc);
  EXPECT_EQ(first.filename(), "case1-proposed-seed1");
  (void)run_to_folder(sc, first);
  EXPECT_EQ(default_run_folder(tmp.path(), sc).filename(), "case1-proposed-seed1-2");
}

TEST(RunFolder, APairingHasOneNameInTheFolderTheSummaryAndReproduce) {
  TempDir tmp;
  Scenario sc = short_case("case1", 0.25);
  sc.control.flocking = &flocking_law("altitude-consensus");
  sc.control.avoidance = &avoidance_law("apf");
  const fs::path folder = default_run_folder(tmp.path(), sc);
  EXPECT_EQ(folder.filename(), "case1-altitude-consensus+apf-seed1");
  (void)run_to_folder(sc, folder);
  const std::string summary = read(folder / "summary.json");
  for (const char* key : {"\"flocking\": \"altitude-consensus\"", "\"avoidance\": \"apf\"",
                          "\"preset\": null", "\"variant\": \"altitude-consensus+apf\""}) {
    EXPECT_NE(summary.find(key), std::string::npos) << key;
  }
  EXPECT_EQ(summary.find("\"method\""), std::string::npos);
  // reproduce's rows carry the same names.
  std::vector<std::string> names;
  for (const Variant& v : ablation_variants()) names.push_back(v.name);
  EXPECT_EQ(names, (std::vector<std::string>{"normal", "normal+lm-apf", "altitude-consensus+apf",
                                             "proposed", "altitude-consensus+apf/B", "proposed/B"}));
  sc.control.avoidance = &avoidance_law("lm-apf");
  (void)run_to_folder(sc, tmp.path() / "p");
  EXPECT_NE(read(tmp.path() / "p" / "summary.json").find("\"preset\": \"proposed\""),
            std::string::npos);
}

TEST(RunFolder, StatesAreDecimatedOrLeftOut) {
  TempDir tmp;
  Scenario sc = short_case("case1", 1.0);  // 40 steps
  sc.output.states_every = 10;
  (void)run_to_folder(sc, tmp.path() / "every10");
  const std::string states = read(tmp.path() / "every10" / "states.csv");
  EXPECT_EQ(std::count(states.begin(), states.end(), '\n'), 1 + 20 * 5);  // t = 0, .25, .5, .75, 1
  sc.output.states_max_uav = 10;
  (void)run_to_folder(sc, tmp.path() / "none");
  EXPECT_FALSE(fs::exists(tmp.path() / "none" / "states.csv"));
  EXPECT_TRUE(fs::exists(tmp.path() / "none" / "summary.json"));
}

TEST(RunFolder, StatesOfASortedSwarmAreInUavOrder) {
  // 5000 UAVs: the run keeps them in cell order; states.csv still lists UAV 0, 1, 2, ...
  TempDir tmp;
  Scenario sc = load_scenario_file(test::source_dir() / "scenarios" / "scale" / "case1.yaml",
                                   {{"swarm.n_uav", "5000"}, {"simulation.duration", "0.05"},
                                    {"output.states_every", "2"}, {"output.states_max_uav", "5000"}});
  const RunResult r = run_to_folder(sc, tmp.path() / "run");
  std::ifstream in(tmp.path() / "run" / "states.csv");
  std::string line;
  std::getline(in, line);
  std::size_t rows = 0;
  while (std::getline(in, line)) {
    std::stringstream row(line);
    std::string t, uav, x;
    std::getline(row, t, ',');
    std::getline(row, uav, ',');
    std::getline(row, x, ',');
    const std::size_t i = rows % 5000;
    ASSERT_EQ(std::stoul(uav), i) << line;
    if (rows >= 5000) {  // the last snapshot
      EXPECT_EQ(std::stod(x), r.final_state.uav[i].x) << line;
    }
    ++rows;
  }
  EXPECT_EQ(rows, 2u * 5000u);  // t = 0 and t = 0.05
}

}  // namespace
}  // namespace wingflock

namespace wingflock {
namespace {

TEST(Checkpoint, ReadsBackWhatItWroteAndRefusesWhatNoRunLeaves) {
  // A mid-run state of a sorted swarm (ids, anchors) with metrics that have collisions.
  const Scenario sc = load_scenario_file(test::source_dir() / "scenarios" / "scale" / "case1.yaml",
                                         {{"swarm.n_uav", "300"}});
  detail::CheckpointFile file;
  file.scenario_key = 42;
  file.every = 40;
  file.run.state = initial_state(sc, 1);
  Workspace ws = make_workspace(sc);
  for (int k = 0; k < 5; ++k) step(sc, file.run.state, ws);
  ASSERT_EQ(file.run.state.anchor.size(), 300u);
  file.run.metrics.sum.steps = 5;
  file.run.metrics.sum.kappa_bar = 0.5;
  file.run.metrics.degree_sum = 1234.0;
  file.run.metrics.pairs = {{1, 7}, {3, 4}};
  file.timeseries_bytes = 999;
  file.states_bytes = 12345;
  const detail::CheckpointFile back = detail::decode_checkpoint(detail::encode_checkpoint(file));
  EXPECT_EQ(back.scenario_key, 42u);
  EXPECT_EQ(back.every, 40);
  EXPECT_EQ(hash_state(back.run.state), hash_state(file.run.state));
  EXPECT_EQ(back.run.state.step, 5);
  EXPECT_EQ(back.run.state.id, file.run.state.id);
  EXPECT_EQ(back.run.state.anchor, file.run.state.anchor);
  EXPECT_EQ(back.run.state.anchor_key, file.run.state.anchor_key);
  EXPECT_EQ(back.run.metrics.sum.kappa_bar, 0.5);
  EXPECT_EQ(back.run.metrics.degree_sum, 1234.0);
  EXPECT_EQ(back.run.metrics.pairs, file.run.metrics.pairs);
  EXPECT_EQ(back.timeseries_bytes, 999u);
  EXPECT_EQ(back.states_bytes, 12345u);

  // Well-formed bytes of a state no run leaves: two slots holding one UAV.
  detail::CheckpointFile twice = file;
  twice.run.state.id[1] = twice.run.state.id[0];
  EXPECT_THROW((void)detail::decode_checkpoint(detail::encode_checkpoint(twice)), detail::CheckpointFormatError);
  detail::CheckpointFile short_anchors = file;
  short_anchors.run.state.anchor.pop_back();
  EXPECT_THROW((void)detail::decode_checkpoint(detail::encode_checkpoint(short_anchors)),
               detail::CheckpointFormatError);
}

}  // namespace
}  // namespace wingflock
