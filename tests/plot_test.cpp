// scripts/plot, run as a user would, on real run folders.

#include "wingflock/run_folder.hpp"
#include "wingflock/scenario_io.hpp"
#include "wingflock/sweep.hpp"

#include "test_support.hpp"

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <sys/wait.h>

namespace wingflock {
namespace {

namespace fs = std::filesystem;

/// A path in single quotes for the shell.
std::string q(const fs::path& p) {
  std::string s = "'";
  s += p.string();
  s += "'";
  return s;
}

/// Words joined by spaces. (Built by appending: GCC 12 warns falsely, -Wrestrict, on
/// `const char* + std::string` chains; its PR 105651.)
std::string words(std::initializer_list<std::string> parts) {
  std::string s;
  for (const std::string& p : parts) {
    if (!s.empty()) s += ' ';
    s += p;
  }
  return s;
}

class Plot : public ::testing::Test {
 protected:

  int plot(const std::string& args, std::string* err = nullptr) const {
    const std::string cmd = words({q(test::source_dir() / "scripts" / "plot"), args, ">",
                                   q(dir_ / "out.txt"), "2>", q(dir_ / "err.txt")});
    const int status = std::system(cmd.c_str());
    if (err) {
      std::ifstream in(dir_ / "err.txt");
      std::stringstream s;
      s << in.rdbuf();
      *err = s.str();
    }
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }

  test::TempDir tmp_;
  const fs::path& dir_ = tmp_.path();
};

TEST_F(Plot, DrawsEveryFigureForTwoRuns) {
  for (const char* method : {"normal", "proposed"}) {
    const bool normal = std::string(method) == "normal";
    const Scenario s = load_scenario_file(
        test::paper_scenario("case2"),
        {{"simulation.duration", "6"},
         {"control.flocking", normal ? "normal" : "altitude-consensus"},
         {"control.avoidance", normal ? "apf" : "lm-apf"}});
    (void)run_to_folder(s, dir_ / method);
  }
  std::string err;
  ASSERT_EQ(plot(words({q(dir_ / "normal"), q(dir_ / "proposed"), "--out", q(dir_ / "fig")}), &err),
            0) << err;
  for (const char* name : {"snapshots", "states", "errors", "lambda2"}) {
    for (const char* ext : {".png", ".svg"}) {
      const fs::path f = dir_ / "fig" / (std::string(name) + ext);
      EXPECT_TRUE(fs::exists(f)) << f;
      EXPECT_GT(fs::exists(f) ? fs::file_size(f) : 0, 10000u) << f;
    }
  }
}

TEST_F(Plot, HeadingsAreUnwrappedAndTheBoxIsToScale) {
  // The script's own functions, imported: a heading that turns through +-pi stays
  // continuous, and one UAV a whole turn off the leader is drawn on the leader's line.
  std::ofstream(dir_ / "check.py") << R"(
import importlib.machinery, math, sys
import numpy as np
plot = importlib.machinery.SourceFileLoader("plot", sys.argv[1]).load_module()
t = np.linspace(0, 10, 401)
true = np.stack([0.9 * t, 0.9 * t + 2 * math.pi, -0.3 * t], axis=1)  # two turn left, one right
wrapped = np.angle(np.exp(1j * true))
psi = plot.unwrap_headings(wrapped, reference=true[-1, 0])
assert np.abs(np.diff(psi, axis=0)).max() < 0.1, "a jump left in the headings"
assert np.allclose(psi[:, 0], true[:, 0]) and np.allclose(psi[:, 1], true[:, 0]), "not on the leader's line"
assert np.allclose(psi[:, 2], true[:, 2] + 2 * math.pi * round((true[-1, 0] - true[-1, 2]) / (2 * math.pi)))
hlim, box = plot.box_to_scale((0, 300), (-50, 150), (90, 130))
assert box == [300, 200, 75] and hlim == (72.5, 147.5), (hlim, box)
hlim, box = plot.box_to_scale((0, 100), (0, 100), (0, 80))
assert box == [100, 100, 80] and hlim == (0, 80), (hlim, box)
)";
  const std::string cmd = words({"/usr/bin/python3", q(dir_ / "check.py"),
                                 q(test::source_dir() / "scripts" / "plot"), "2>", q(dir_ / "err.txt")});
  const int status = std::system(cmd.c_str());
  std::ifstream in(dir_ / "err.txt");
  std::stringstream err;
  err << in.rdbuf();
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << err.str();
}

TEST_F(Plot, FolderThatIsNotARunFailsClearly) {
  fs::create_directories(dir_ / "empty");
  std::string err;
  EXPECT_EQ(plot(q(dir_ / "empty"), &err), 3);
  EXPECT_NE(err.find("not a run folder (no summary.json"), std::string::npos) << err;
  EXPECT_EQ(plot(q(dir_ / "missing"), &err), 4);
  EXPECT_NE(err.find("not a folder"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(dir_ / "empty" / "figures"));
}

TEST_F(Plot, MalformedRunFileIsNamed) {
  const Scenario s = load_scenario_file(test::paper_scenario("case1"), {{"simulation.duration", "1"}});
  (void)run_to_folder(s, dir_ / "run");
  std::ofstream(dir_ / "run" / "timeseries.csv", std::ios::app) << "1,2,oops\n";
  std::string err;
  EXPECT_EQ(plot(q(dir_ / "run"), &err), 3);
  EXPECT_NE(err.find("timeseries.csv"), std::string::npos) << err;
}

TEST_F(Plot, ASweepsMetricAgainstAFactorOneLineALevel) {
  // A sweep's results folder from the library (as `wingflock sweep` writes it), then the plot.
  const fs::path sweep = dir_ / "s.yaml";
  std::ofstream(sweep) << "scenarios: [" << test::paper_scenario("case1").string() << ", "
                       << test::paper_scenario("case2").string()
                       << "]\nseeds: 3\nset: {simulation.duration: 2}\ngrid:\n  control.lm_apf.c_o: [1, 4]\n";
  const SweepPlan plan(load_sweep_file(sweep));
  std::vector<SweepPlan::Row> rows;
  for (std::int64_t i = 0; i < plan.runs(); ++i) rows.push_back(plan.compute(i));
  fs::create_directories(dir_ / "sweep");
  std::ofstream(dir_ / "sweep" / "cells.csv") << sweep_tables(plan, rows).cells_csv;
  const std::string script = q(test::source_dir() / "scripts" / "plot-sweep");
  const auto plot_sweep = [&](const std::string& args) {
    const int status = std::system(words({script, q(dir_ / "sweep"), args, "> /dev/null 2>", q(dir_ / "err.txt")}).c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  };
  EXPECT_EQ(plot_sweep("--metric e_q_bar --x control.lm_apf.c_o --where scenario=case1 --out " + q(dir_ / "f.png")), 0)
      << test::slurp(dir_ / "err.txt");
  EXPECT_GT(fs::exists(dir_ / "f.png") ? fs::file_size(dir_ / "f.png") : 0, 10000u);
  // Two cases at one x on one line: it says which column tells them apart.
  EXPECT_EQ(plot_sweep("--metric e_q_bar --x control.lm_apf.c_o"), 2);
  EXPECT_NE(test::slurp(dir_ / "err.txt").find("differ in scenario"), std::string::npos);
  EXPECT_EQ(plot_sweep("--metric e_q_bar --x control.r"), 3);
  EXPECT_EQ(plot_sweep("--metric nothing --x control.lm_apf.c_o --where scenario=case1"), 3);
}

TEST_F(Plot, TheRobustnessStudyWritesItsTablesAndCurves) {
  // Two seeds a cell: each of the five sweeps runs, the table names each stressor, case and law, and each
  // case has its degradation curves in PNG and SVG. Run again, it runs no sweep twice.
  const std::string cmd = words({q(test::source_dir() / "scripts" / "robustness"), "--seeds 2 --exe",
                                 q(WINGFLOCK_CLI), "-o", q(dir_ / "study"), ">", q(dir_ / "out.txt"),
                                 "2>", q(dir_ / "err.txt")});
  ASSERT_EQ(std::system(cmd.c_str()), 0) << test::slurp(dir_ / "err.txt");
  const std::string table = test::slurp(dir_ / "study" / "robustness.md");
  for (const char* part : {"## message loss (probability): case1", "## latency [s]: case2",
                           "## position noise, each axis [m]: case1", "## mean wind [m/s] (+ moderate turbulence): case2",
                           "## rate of UAVs falling silent [1/s]: case1",
                           "| proposed | e_q_bar [m] |", "| normal | colliding pairs |",
                           "| olfati-saber+olfati-saber-beta | kappa_bar |"}) {
    EXPECT_NE(table.find(part), std::string::npos) << part;
  }
  for (const char* figure : {"robustness-case1.png", "robustness-case1.svg", "robustness-case2.png", "robustness-case2.svg"}) {
    EXPECT_GT(fs::exists(dir_ / "study" / figure) ? fs::file_size(dir_ / "study" / figure) : 0, 10000u) << figure;
  }
  ASSERT_EQ(std::system(cmd.c_str()), 0) << test::slurp(dir_ / "err.txt");
  EXPECT_EQ(test::slurp(dir_ / "out.txt").find("wingflock sweep"), std::string::npos) << test::slurp(dir_ / "out.txt");
}

}  // namespace
}  // namespace wingflock
