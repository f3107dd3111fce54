// The command-line tool, run as a user would: exit codes, messages, and what it writes.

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
