// The command-line tool, run as a user would: exit codes, messages, and what it writes.

#include "wingflock/scenario_io.hpp"

#include "test_support.hpp"

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <sys/wait.h>

namespace wingflock {
namespace {

namespace fs = std::filesystem;

struct Outcome {
  int code;
  std::string out;
  std::string err;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           (std::string("wingflock-cli-") +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  Outcome run(const std::string& args) const {
    const std::string cmd = std::string("cd '") + dir_.string() + "' && '" + WINGFLOCK_CLI +
                            "' " + args + " > out.txt 2> err.txt < /dev/null";
    const int status = std::system(cmd.c_str());
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(dir_ / "out.txt"),
            slurp(dir_ / "err.txt")};
  }
  std::string write(const std::string& name, const std::string& text) const {
    std::ofstream(dir_ / name) << text;
    return (dir_ / name).string();
  }
  std::string case1() const { return test::paper_scenario("case1").string(); }

  fs::path dir_;
};

TEST_F(Cli, RunWritesTheFolderAndPrintsMetrics) {
  const Outcome o = run("run " + case1() + " --method normal --seed 3 --set simulation.duration=2");
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_NE(o.out.find("kappa_bar"), std::string::npos);
  const fs::path folder = dir_ / "runs" / "case1-normal-seed3";
  for (const char* f : {"summary.json", "timeseries.csv", "states.csv", "scenario.yaml"}) {
    EXPECT_TRUE(fs::exists(folder / f)) << f;
  }
  EXPECT_NE(slurp(folder / "scenario.yaml").find("flocking: normal"), std::string::npos);
  EXPECT_TRUE(o.err.empty()) << "no progress on a non-terminal stderr: " << o.err;
}

TEST_F(Cli, RejectedScenarioExitsThreeAndWritesNothing) {
  const std::string bad = write("bad.yaml", "vehicle:\n  tau_vv: 3\n");
  const Outcome o = run("run " + bad + " --out result");
  EXPECT_EQ(o.code, 3);
  EXPECT_NE(o.err.find("bad.yaml:2:3: vehicle.tau_vv: unknown key"), std::string::npos) << o.err;
  EXPECT_FALSE(fs::exists(dir_ / "result"));
  EXPECT_FALSE(fs::exists(dir_ / "runs"));

  const Outcome set = run("run " + case1() + " --set swarm.n_uav=0 --out result");
  EXPECT_EQ(set.code, 3);
  EXPECT_NE(set.err.find("--set swarm.n_uav=0: swarm.n_uav: 0 is out of range"), std::string::npos)
      << set.err;
  EXPECT_FALSE(fs::exists(dir_ / "result"));
}

TEST_F(Cli, RepeatedSetFlagsTakeOneValueEach) {
  const Outcome o = run("check --set swarm.n_uav=7 --set control.d=10 " + case1());
  EXPECT_EQ(o.code, 0) << o.err;
  EXPECT_NE(o.out.find("7 UAVs"), std::string::npos) << o.out;
}

TEST_F(Cli, CheckValidatesOnly) {
  const Outcome ok = run("check " + case1());
  EXPECT_EQ(ok.code, 0) << ok.err;
  EXPECT_NE(ok.out.find("ok"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir_ / "runs"));
  const Outcome missing = run("check nowhere.yaml");
  EXPECT_EQ(missing.code, 3);
  EXPECT_NE(missing.err.find("nowhere.yaml: cannot read the file"), std::string::npos);
}

TEST_F(Cli, ExistingOutputFolderExitsFour) {
  fs::create_directories(dir_ / "taken");
  const Outcome o = run("run " + case1() + " --set simulation.duration=1 --out taken");
  EXPECT_EQ(o.code, 4);
  EXPECT_NE(o.err.find("exists already"), std::string::npos) << o.err;
}

TEST_F(Cli, ReproduceWritesTablesRunsAndFiguresTheSameForAnyJobCount) {
  // The paper cases shortened to 8 s, so that a tiny reproduction is quick.
  fs::create_directories(dir_ / "short");
  for (const char* name : {"case1", "case2"}) {
    std::ofstream(dir_ / "short" / (std::string(name) + ".yaml"))
        << to_yaml(load_scenario_file(test::paper_scenario(name), {{"simulation.duration", "8"}}));
  }
  const Outcome one = run("reproduce --seeds 3 --jobs 1 --scenarios short --out one");
  ASSERT_EQ(one.code, 0) << one.err;
  const Outcome two = run("reproduce --seeds 3 --jobs 2 --scenarios short --out two --no-figures");
  ASSERT_EQ(two.code, 0) << two.err;
  for (const char* f : {"table3.csv", "table3_paired.csv", "table3.md", "ablation.csv", "ablation.md"}) {
    EXPECT_TRUE(fs::exists(dir_ / "one" / f)) << f;
    EXPECT_EQ(slurp(dir_ / "one" / f), slurp(dir_ / "two" / f)) << f;
  }
  EXPECT_NE(one.out.find("| case1 | normal |"), std::string::npos) << one.out;
  std::size_t runs = 0;
  for (const auto& e : fs::directory_iterator(dir_ / "one" / "runs")) {
    EXPECT_TRUE(fs::exists(e.path() / "summary.json")) << e.path();
    ++runs;
  }
  EXPECT_EQ(runs, 4u);  // one representative seed per case, both methods
  for (const char* c : {"case1", "case2"}) {
    for (const char* fig : {"snapshots.png", "states.svg", "errors.png", "lambda2.svg"}) {
      EXPECT_TRUE(fs::exists(dir_ / "one" / "figures" / c / fig)) << c << "/" << fig;
    }
  }
  EXPECT_FALSE(fs::exists(dir_ / "two" / "figures"));
  // An existing output folder is refused before any run.
  EXPECT_EQ(run("reproduce --seeds 1 --scenarios short --out one").code, 4);
}

TEST_F(Cli, UsageErrorsExitTwoAndHelpExitsZero) {
  EXPECT_EQ(run("run " + case1() + " --method bogus").code, 2);
  EXPECT_EQ(run("frobnicate").code, 2);
  EXPECT_EQ(run("").code, 2);
  const Outcome help = run("run --help");
  EXPECT_EQ(help.code, 0);
  EXPECT_NE(help.out.find("--avoidance"), std::string::npos);
}

}  // namespace
}  // namespace wingflock
