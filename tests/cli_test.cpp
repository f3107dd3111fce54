// The command-line tool, run as a user would: exit codes, messages, and what it writes.

#include "wingflock/scenario_io.hpp"

#include "test_support.hpp"

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

namespace wingflock {
namespace {

namespace fs = std::filesystem;

struct Outcome {
  int code;
  std::string out;
  std::string err;
};

using test::slurp;

class Cli : public ::testing::Test {
 protected:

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
  /// A minimal valid scenario (lines 1-2) with `extra` from line 3 on.
  static std::string doc_with(const std::string& extra) {
    return "leader: {type: polyline, waypoints: [[0, 0], [100, 0]]}\nobstacles: []\n" + extra;
  }

  test::TempDir tmp_;
  const fs::path& dir_ = tmp_.path();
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
  EXPECT_EQ(missing.code, 4);
  EXPECT_NE(missing.err.find("nowhere.yaml: cannot read the file: no such file"), std::string::npos);
}

TEST_F(Cli, ExistingOutputFolderExitsFive) {
  fs::create_directories(dir_ / "taken");
  const Outcome o = run("run " + case1() + " --set simulation.duration=1 --out taken");
  EXPECT_EQ(o.code, 5);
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
  // The terminal gets plain text, the file Markdown.
  EXPECT_NE(one.out.find("\ncase1  normal    "), std::string::npos) << one.out;
  EXPECT_EQ(one.out.find("<br>"), std::string::npos) << one.out;
  EXPECT_EQ(one.out.find("|---"), std::string::npos) << one.out;
  EXPECT_NE(slurp(dir_ / "one" / "table3.md").find("| case1 | normal |"), std::string::npos);
  // The folder is another setup of the paper's cases: the canonical scenarios' means are beside.
  EXPECT_NE(slurp(dir_ / "one" / "table3.md").find("<br>canonical "), std::string::npos);
  EXPECT_NE(one.out.find(" / canonical "), std::string::npos) << one.out;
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
  EXPECT_EQ(run("reproduce --seeds 1 --scenarios short --out one").code, 5);
}

struct BadCall {
  const char* what;
  std::string args;   // after `wingflock`, run in the test's folder
  int code;
  std::string message;  // the exact first line on stderr
};

TEST_F(Cli, EveryClassOfBadInputHasItsMessageAndExitCode) {
  write("empty.yaml", "");
  {
    std::ofstream bin(dir_ / "binary.yaml", std::ios::binary);
    bin << "leader: x\n" << '\0' << "\x01\xff\xfe";
  }
  write("deep.yaml", std::string(3000, '[') + std::string(3000, ']'));
  write("syntax.yaml", "vehicle: [1, 2\n");
  write("huge.yaml", doc_with("swarm:\n  n_uav: 1e12\n"));
  write("long.yaml", doc_with("simulation:\n  duration: 1e9\n"));
  write("nan.yaml", doc_with("vehicle:\n  tau_v: .nan\n"));
  write("range.yaml", doc_with("vehicle:\n  g: 1e400\n"));
  fs::create_directories(dir_ / "folder.yaml");
  write("plain", "a regular file");
  const std::vector<BadCall> calls{
      {"empty file", "check empty.yaml", 3,
       "error: empty.yaml: (document): the scenario is empty (expected a map of scenario keys, "
       "see docs/scenario-format.md)"},
      {"binary file", "check binary.yaml", 3,
       "error: binary.yaml: a NUL byte at offset 10: this is not a text file (expected a YAML "
       "scenario)"},
      {"deep nesting", "check deep.yaml", 3,
       "error: deep.yaml:1:1: syntax error: nested 500 levels deep, past the parser's limit "
       "(expected a scenario, a few levels deep)"},
      {"syntax error", "check syntax.yaml", 3,
       "error: syntax.yaml:2:1: syntax error: end of sequence flow not found"},
      {"absurd swarm", "check huge.yaml", 3,
       "error: huge.yaml:4:10: swarm.n_uav: 1e12 is out of range (expected an integer in [1, "
       "10000000])"},
      {"absurd duration", "check long.yaml", 3,
       "error: long.yaml:4:13: simulation.duration: 1000000000 s is 40000000000 steps of dt = 0.025 s "
       "(expected 1 to 10^9 steps)"},
      {"NaN", "check nan.yaml", 3,
       "error: nan.yaml:4:10: vehicle.tau_v: `.nan` is not finite (expected a number > 0)"},
      {"beyond double range", "check range.yaml", 3,
       "error: range.yaml:4:6: vehicle.g: `1e400` is out of the range of a double (expected a "
       "number > 0)"},
      {"bad --set", "check " + case1() + " --set swarm.n_uav", 3,
       "error: --set swarm.n_uav: expected key.path=value"},
      {"missing file", "run nowhere.yaml", 4,
       "error: nowhere.yaml: cannot read the file: no such file"},
      {"folder for a file", "check folder.yaml", 4,
       "error: folder.yaml: is a folder (expected a scenario file)"},
      {"output under a regular file", "run " + case1() + " --out plain/run", 5,
       "error: plain/run: cannot create the run folder: Not a directory"},
      {"unknown flag", "run " + case1() + " --frobnicate", 2,
       "error: unknown flag `--frobnicate`"},
      {"bad flag value", "reproduce --seeds 0", 2,
       "--seeds: Value 0 not in range 1 to 100000"},
  };
  for (const BadCall& c : calls) {
    const Outcome o = run(c.args);
    EXPECT_EQ(o.code, c.code) << c.what << ": " << o.err;
    EXPECT_EQ(o.err.substr(0, o.err.find('\n')), c.message) << c.what;
    EXPECT_FALSE(fs::exists(dir_ / "runs")) << c.what;
  }
}

TEST_F(Cli, DivergedRunIsMarkedFailedAndKeepsItsData) {
  // The swarm passes x = 200 m at about t = 18 s: beyond the envelope.
  const Outcome o = run("run " + case1() + " --set simulation.max_distance=200 --out failed");
  EXPECT_EQ(o.code, 6);
  EXPECT_NE(o.err.find("m is beyond simulation.max_distance = 200"), std::string::npos) << o.err;
  EXPECT_FALSE(fs::exists(dir_ / "failed" / "summary.json"));
  const std::string failed = slurp(dir_ / "failed" / "failed.json");
  EXPECT_NE(failed.find("\"status\": \"failed\""), std::string::npos) << failed;
  EXPECT_NE(failed.find("\"quantity\": \"x\""), std::string::npos) << failed;
  // What was written up to the failure is kept, under names that say it is not complete.
  const std::string series = slurp(dir_ / "failed" / "timeseries.csv.partial");
  EXPECT_GT(std::count(series.begin(), series.end(), '\n'), 100);
  EXPECT_TRUE(fs::exists(dir_ / "failed" / "states.csv.partial"));
  EXPECT_FALSE(fs::exists(dir_ / "failed" / "timeseries.csv"));
}

TEST_F(Cli, ALawThatBlowsUpIsNamedWithItsUavAndStep) {
  // Reynolds' separation at 1e308 flings UAV 0 out of the envelope in the first step.
  const Outcome o = run("run " + case1() + " --flocking reynolds --set control.reynolds.separation=1e308 --out blown");
  EXPECT_EQ(o.code, 6);
  EXPECT_NE(o.err.find("error: numerical failure at step 0 (t = 0 s): UAV 0 under reynolds+lm-apf: h = "),
            std::string::npos) << o.err;
  EXPECT_FALSE(fs::exists(dir_ / "blown" / "summary.json"));
  EXPECT_NE(slurp(dir_ / "blown" / "failed.json").find("\"law\": \"reynolds+lm-apf\""), std::string::npos);
}

/// Starts `wingflock ARGS...` in dir with the environment variable `hook` set to `value`
/// (a pause hook: the run stops itself there), output to /dev/null, and waits until it has
/// stopped or exited. Returns its pid and whether it stopped.
std::pair<pid_t, bool> start_until_paused(const fs::path& dir, std::vector<std::string> args,
                                          const char* hook, std::int64_t value) {
  const pid_t pid = fork();
  if (pid == 0) {
    if (chdir(dir.c_str()) != 0) _exit(97);
    setenv(hook, std::to_string(value).c_str(), 1);
    if (freopen("/dev/null", "w", stdout) == nullptr || freopen("/dev/null", "w", stderr) == nullptr) _exit(99);
    std::vector<char*> argv{const_cast<char*>("wingflock")};
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(WINGFLOCK_CLI, argv.data());
    _exit(98);
  }
  int status = 0;
  waitpid(pid, &status, WUNTRACED);
  return {pid, WIFSTOPPED(status)};
}

/// Kills a process that start_until_paused left stopped.
void kill_stopped(pid_t pid) {
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
}

TEST_F(Cli, KilledRunNeverLeavesTheSummaryOfAnIncompleteRun) {
  // A run stopped at random steps (its pause hook) and killed there by SIGKILL: no summary,
  // and no file under its real name but scenario.yaml. Independent of the machine's speed.
  std::mt19937_64 gen(2026);
  std::uniform_int_distribution<std::int64_t> step(0, 639);
  for (int trial = 0; trial < 6; ++trial) {
    const std::string folder = "k" + std::to_string(trial);
    const auto [pid, stopped] = start_until_paused(
        dir_, {"run", case1(), "--set", "swarm.n_uav=150", "--set", "simulation.duration=16", "--out", folder},
        "WINGFLOCK_PAUSE_AT_STEP", step(gen));
    ASSERT_TRUE(stopped) << trial;
    kill_stopped(pid);
    const fs::path out = dir_ / folder;
    EXPECT_TRUE(fs::exists(out / "scenario.yaml")) << trial;
    EXPECT_FALSE(fs::exists(out / "summary.json")) << trial;
    EXPECT_FALSE(fs::exists(out / "timeseries.csv")) << trial;
    EXPECT_FALSE(fs::exists(out / "states.csv")) << trial;
  }
  // Not killed: every file complete, 640 steps, 161 snapshots of 150 UAVs (every 4th step).
  ASSERT_EQ(run("run " + case1() + " --set swarm.n_uav=150 --set simulation.duration=16 --out whole").code, 0);
  const std::string series = slurp(dir_ / "whole" / "timeseries.csv");
  EXPECT_EQ(std::count(series.begin(), series.end(), '\n'), 1 + 640);
  const std::string states = slurp(dir_ / "whole" / "states.csv");
  EXPECT_EQ(std::count(states.begin(), states.end(), '\n'), 1 + 150 * 161);
  EXPECT_NE(slurp(dir_ / "whole" / "resources.json").find("\"wall_time_s\""), std::string::npos);
}

TEST_F(Cli, AKilledRunResumesToTheBytesOfAnUninterruptedOne) {
  // Killed -9 at random steps and inside a checkpoint's writing (the new file written, not yet
  // in place), then resumed, again and again: summary.json, timeseries.csv and states.csv are
  // byte for byte those of the run never killed, at 20 UAVs (the metrics on a thread of their
  // own) and 5000 (sorted into cells, lambda2 sampled).
  const std::string scale = (test::source_dir() / "scenarios" / "scale" / "case1.yaml").string();
  struct Case {
    std::vector<std::string> args;
    std::int64_t steps;
  };
  const Case cases[] = {
      {{"run", case1(), "--set", "simulation.duration=20", "--checkpoint-every", "2"}, 800},
      {{"run", scale, "--n-uav", "5000", "--duration", "3", "--checkpoint-every", "0.5"}, 120},
  };
  std::mt19937_64 gen(7);
  int c = 0;
  for (const Case& cs : cases) {
    const std::string name = "c" + std::to_string(c++);
    std::vector<std::string> whole = cs.args;
    whole.insert(whole.end(), {"--out", name + "-whole"});
    std::string line;
    for (const std::string& a : whole) line += "'" + a + "' ";
    ASSERT_EQ(run(line).code, 0) << name;
    for (int trial = 0; trial < 3; ++trial) {
      const std::string folder = name + "-" + std::to_string(trial);
      std::vector<std::string> args = cs.args;
      args.insert(args.end(), {"--out", folder});
      std::uniform_int_distribution<std::int64_t> step(cs.steps / 8, cs.steps - 1);
      // First kill: at a random step, or (odd trials) inside the second checkpoint's write.
      auto [pid, stopped] = trial % 2 == 1
                                ? start_until_paused(dir_, args, "WINGFLOCK_PAUSE_IN_CHECKPOINT", 2)
                                : start_until_paused(dir_, args, "WINGFLOCK_PAUSE_AT_STEP", step(gen));
      ASSERT_TRUE(stopped) << folder;
      kill_stopped(pid);
      ASSERT_TRUE(fs::exists(dir_ / folder / "checkpoint.bin")) << folder;
      // Resumed, and killed again later in the resumed run, then resumed to the end.
      std::tie(pid, stopped) = start_until_paused(dir_, {"resume", folder}, "WINGFLOCK_PAUSE_AT_STEP",
                                                  cs.steps - 2);
      if (stopped) kill_stopped(pid);
      const Outcome resumed = run("resume " + folder);
      ASSERT_EQ(resumed.code, 0) << folder << ": " << resumed.err;
      for (const char* file : {"summary.json", "timeseries.csv", "states.csv"}) {
        const bool has = fs::exists(dir_ / (name + "-whole") / file);
        ASSERT_EQ(fs::exists(dir_ / folder / file), has) << folder << " " << file;
        if (has) {
          EXPECT_TRUE(slurp(dir_ / folder / file) == slurp(dir_ / (name + "-whole") / file))
              << folder << " " << file;
        }
      }
      EXPECT_FALSE(fs::exists(dir_ / folder / "checkpoint.bin")) << folder;
    }
  }
}

TEST_F(Cli, AFolderThatCannotBeResumedIsRefusedAndLeftAsItWas) {
  // Each case: a message naming the folder or file and why, the exit code of docs/cli.md, and
  // every file of the folder as it was.
  const auto listing = [&](const fs::path& folder) {
    std::map<std::string, std::string> files;
    for (const auto& e : fs::directory_iterator(folder)) files[e.path().filename().string()] = slurp(e.path());
    return files;
  };
  const auto expect_refused = [&](const std::string& folder, int code, const std::string& says) {
    const auto before = listing(dir_ / folder);
    const Outcome o = run("resume " + folder);
    EXPECT_EQ(o.code, code) << folder << ": " << o.err;
    EXPECT_NE(o.err.find(says), std::string::npos) << folder << ": " << o.err;
    EXPECT_EQ(listing(dir_ / folder), before) << folder;
  };
  // A killed run with a checkpoint, copied for each way to spoil it.
  const auto [pid, stopped] = start_until_paused(
      dir_, {"run", case1(), "--set", "simulation.duration=20", "--checkpoint-every", "2", "--out", "killed"},
      "WINGFLOCK_PAUSE_AT_STEP", 500);
  ASSERT_TRUE(stopped);
  kill_stopped(pid);
  const auto copy = [&](const std::string& to) {
    fs::copy(dir_ / "killed", dir_ / to, fs::copy_options::recursive);
    return dir_ / to;
  };
  const std::string checkpoint = slurp(dir_ / "killed" / "checkpoint.bin");
  ASSERT_GT(checkpoint.size(), 1000u);
  const auto overwrite = [](const fs::path& path, const std::string& bytes) {
    std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
  };

  EXPECT_EQ(run("resume nowhere").code, 4);
  fs::create_directories(dir_ / "empty");
  expect_refused("empty", 4, "not a run folder");
  ASSERT_EQ(run("run " + case1() + " --set simulation.duration=1 --out plain").code, 0);
  fs::remove(dir_ / "plain" / "summary.json");
  expect_refused("plain", 4, "left no checkpoint");
  ASSERT_EQ(run("run " + case1() + " --set simulation.duration=1 --out done").code, 0);
  expect_refused("done", 7, "the run is complete");

  overwrite(copy("cut") / "checkpoint.bin", checkpoint.substr(0, checkpoint.size() / 2));
  expect_refused("cut", 3, "checksum");
  std::string flipped = checkpoint;
  flipped[checkpoint.size() / 2] ^= 0x40;
  overwrite(copy("altered") / "checkpoint.bin", flipped);
  expect_refused("altered", 3, "checksum");
  std::string other = checkpoint;
  other[8] = 9;  // the version, after the magic
  overwrite(copy("version") / "checkpoint.bin", other);
  expect_refused("version", 3, "version 9");
  overwrite(copy("foreign") / "checkpoint.bin", "not a checkpoint at all");
  expect_refused("foreign", 3, "not a wingflock checkpoint");
  const fs::path edited = copy("edited");
  overwrite(edited / "scenario.yaml", slurp(edited / "scenario.yaml") + "# a comment\n");
  expect_refused("edited", 3, "edited since the checkpoint");
  const fs::path lost = copy("lost");
  overwrite(lost / "timeseries.csv.partial", "t\n");
  expect_refused("lost", 3, "lost data");

  // The spoiled copies aside, the killed run itself still resumes.
  EXPECT_EQ(run("resume killed").code, 0);
}

TEST_F(Cli, UsageErrorsExitTwoAndHelpExitsZero) {
  EXPECT_EQ(run("run " + case1() + " --method bogus").code, 2);
  EXPECT_EQ(run("frobnicate").code, 2);
  EXPECT_EQ(run("").code, 2);
  const Outcome help = run("run --help");
  EXPECT_EQ(help.code, 0);
  EXPECT_NE(help.out.find("--avoidance"), std::string::npos);
}

TEST_F(Cli, NumbersOnTheCommandLineAreCheckedLikeScenarioValues) {
  // --seed, --n-uav and --duration go through the scenario's validation: a negative seed is
  // refused (it once wrapped to 2^64 - 1), and the message names the flag; nothing is written.
  const Outcome seed = run("run " + case1() + " --seed -1 --out x");
  EXPECT_EQ(seed.code, 3);
  EXPECT_NE(seed.err.find("--seed -1: simulation.seed: `-1` is not an integer in [0, 2^64)"), std::string::npos)
      << seed.err;
  const Outcome n = run("check " + case1() + " --n-uav 0");
  EXPECT_EQ(n.code, 3);
  EXPECT_NE(n.err.find("--n-uav 0: swarm.n_uav: 0 is out of range"), std::string::npos) << n.err;
  const Outcome duration = run("check " + case1() + " --duration abc");
  EXPECT_EQ(duration.code, 3);
  EXPECT_NE(duration.err.find("--duration abc: simulation.duration: `abc` is not a number"), std::string::npos)
      << duration.err;
  EXPECT_FALSE(fs::exists(dir_ / "x"));
  const Outcome ok = run("check " + case1() + " --seed 18446744073709551615 --n-uav 30 --duration 2");
  EXPECT_EQ(ok.code, 0) << ok.err;
  EXPECT_NE(ok.out.find("30 UAVs, 80 steps"), std::string::npos) << ok.out;
}

TEST_F(Cli, ARunThatCannotFitOnTheDiskSaysSoInUnitsThatFit) {
  // 1000 UAVs' states at every step of 10^6 s: 7.6 TB, more than any disk here holds.
  const Outcome o = run("run " + case1() + " --n-uav 1000 --duration 1000000 --out big");
  EXPECT_EQ(o.code, 5);
  EXPECT_NE(o.err.find("the run would write about "), std::string::npos) << o.err;
  EXPECT_EQ(o.err.find(" 0.0 "), std::string::npos) << o.err;
  EXPECT_NE(o.err.find(" TB but only "), std::string::npos) << o.err;
  EXPECT_FALSE(fs::exists(dir_ / "big"));
}

TEST_F(Cli, AMistypedCommandOrFlagNamesTheOneMeant) {
  const Outcome command = run("runn " + case1());
  EXPECT_EQ(command.code, 2);
  EXPECT_NE(command.err.find("unknown command `runn` (did you mean `run`?)"), std::string::npos) << command.err;
  const Outcome flag = run("run " + case1() + " --methd proposed");
  EXPECT_EQ(flag.code, 2);
  EXPECT_NE(flag.err.find("unknown flag `--methd` (did you mean `--method`?)"), std::string::npos) << flag.err;
  const Outcome value = run("run " + case1() + " --method propsed");
  EXPECT_EQ(value.code, 2);
  EXPECT_NE(value.err.find("--method: `propsed` is not one of normal, proposed (did you mean `proposed`?)"),
            std::string::npos) << value.err;
  const Outcome far = run("reproduce --frobnicate");
  EXPECT_EQ(far.code, 2);
  EXPECT_NE(far.err.find("unknown flag `--frobnicate`\n"), std::string::npos) << far.err;
  EXPECT_FALSE(fs::exists(dir_ / "runs"));
}

TEST_F(Cli, ARunThroughAnObstacleWarnsAndStrictMakesItFail) {
  // A tower on the leader's path, barely repelling: UAVs fly into it.
  const std::string through = case1() + " --duration 30 --set control.potential.eta=1 "
                              "--set obstacles.0.axis=[200,0] --set obstacles.0.radius=15";
  const Outcome o = run("run " + through + " --out a");
  EXPECT_EQ(o.code, 0) << o.err;
  EXPECT_NE(o.err.find("warning: "), std::string::npos) << o.err;
  EXPECT_NE(o.err.find(" entered obstacle 0 (cylinder at (200, 0) m, radius 15 m): "), std::string::npos) << o.err;
  EXPECT_EQ(std::count(o.err.begin(), o.err.end(), '\n'), 1) << "one line a warning: " << o.err;
  const std::string summary = slurp(dir_ / "a" / "summary.json");
  EXPECT_NE(summary.find("\"warnings\": [\n    {\n      \"kind\": \"obstacle\""), std::string::npos) << summary;
  EXPECT_NE(summary.find("\"obstacles_entered\": [\n      {\n        \"obstacle\": 0,"), std::string::npos) << summary;

  const Outcome strict = run("run " + through + " --out b --strict");
  EXPECT_EQ(strict.code, 8) << strict.err;
  EXPECT_TRUE(fs::exists(dir_ / "b" / "summary.json")) << "the folder is complete all the same";
  // The paper's run has none: no warning, exit 0 under --strict, an empty list.
  const Outcome clean = run("run " + case1() + " --duration 30 --out c --strict");
  EXPECT_EQ(clean.code, 0) << clean.err;
  EXPECT_TRUE(clean.err.empty()) << clean.err;
  EXPECT_NE(slurp(dir_ / "c" / "summary.json").find("\"warnings\": []"), std::string::npos);
}

TEST_F(Cli, LawsListsEveryLawWithItsParametersAsTheDocsDo) {
  const Outcome o = run("laws");
  ASSERT_EQ(o.code, 0) << o.err;
  for (const char* text : {"Flocking laws (control.flocking: NAME)", "\n  normal\n", "\n  altitude-consensus\n",
                           "Avoidance laws (control.avoidance: NAME)", "\n  reynolds\n", "\n  olfati-saber\n", "\n  vasarhelyi\n", "\n  apf\n", "\n  lm-apf\n", "\n  olfati-saber-beta\n", "\n  shill\n",
                           "control.normal.c1  1  1/s      velocity consensus c_1 (eq. 9) (a number >= 0)",
                           "control.lm_apf.max_iterations      200           cap on Algorithm 1's steps per call (an integer >= 1)"}) {
    EXPECT_NE(o.out.find(text), std::string::npos) << text << "\n" << o.out;
  }
  // Every key the loader reads in a law's block is listed, with the loader's default: a
  // scenario written back holds each key the listing names, at that value.
  const Outcome md = run("laws --markdown");
  ASSERT_EQ(md.code, 0) << md.err;
  const std::string yaml = to_yaml(Scenario{});
  std::istringstream rows(md.out);
  std::size_t listed = 0;
  for (std::string row; std::getline(rows, row);) {
    const std::size_t tick = row.find('`');
    if (tick == std::string::npos) continue;
    const std::string key = row.substr(tick + 1, row.find('`', tick + 1) - tick - 1);
    const std::string leaf = key.substr(key.rfind('.') + 1);
    EXPECT_NE(yaml.find(leaf + ": "), std::string::npos) << key;
    ++listed;
  }
  std::size_t declared = 3;  // control.potential's, shared by the APFs
  for (const ParamBlock* block : param_blocks()) declared += block->fields.size();
  EXPECT_EQ(listed, declared);
  // docs/scenario-format.md holds the same table, so the docs cannot drift from the loader.
  EXPECT_NE(slurp(test::source_dir() / "docs" / "scenario-format.md").find(md.out), std::string::npos)
      << "docs/scenario-format.md lacks `wingflock laws --markdown`'s table:\n" << md.out;
}

TEST_F(Cli, ReproduceComparesTheLawsItIsGiven) {
  const std::string paper = (test::source_dir() / "scenarios" / "paper").string();
  const Outcome o = run("reproduce --seeds 2 --no-figures --out laws --set simulation.duration=4 "
                        "--scenarios " + paper + " --laws normal,proposed,reynolds,olfati-saber+olfati-saber-beta");
  ASSERT_EQ(o.code, 0) << o.err;
  const std::string md = slurp(dir_ / "laws" / "ablation.md");
  EXPECT_TRUE(md.starts_with("# The laws compared\n")) << md;
  for (const char* row : {"| normal |", "| proposed |", "| reynolds+lm-apf |", "| olfati-saber+olfati-saber-beta |"}) {
    EXPECT_NE(md.find(row), std::string::npos) << row;
  }
  EXPECT_TRUE(fs::exists(dir_ / "laws" / "table3.md"));
  // A representative run of every law, which scripts/plot-laws draws side by side.
  std::size_t runs = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir_ / "laws" / "runs")) ++runs;
  EXPECT_EQ(runs, 2u * 4u);
  const std::string plot_laws = (test::source_dir() / "scripts" / "plot-laws").string();
  const auto draw = [&](const std::string& args) {
    const std::string cmd = plot_laws + " " + args + " > '" + (dir_ / "plot.txt").string() + "' 2>&1";
    const int status = std::system(cmd.c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  };
  ASSERT_EQ(draw("'" + (dir_ / "laws").string() + "'"), 0) << slurp(dir_ / "plot.txt");
  for (const char* file : {"laws-case1.png", "laws-case1.svg", "laws-case2.png", "laws-case2.svg"}) {
    EXPECT_GT(fs::file_size(dir_ / "laws" / "figures" / file), 1000u) << file;
  }
  EXPECT_EQ(draw("'" + (dir_ / "nowhere").string() + "'"), 4);
  fs::create_directories(dir_ / "no-table");
  EXPECT_EQ(draw("'" + (dir_ / "no-table").string() + "'"), 3);  // no ablation.csv
  fs::remove_all(dir_ / "laws" / "runs" / "case2-reynolds+lm-apf-seed1");
  fs::remove_all(dir_ / "laws" / "runs" / "case2-reynolds+lm-apf-seed2");
  EXPECT_EQ(draw("'" + (dir_ / "laws").string() + "'"), 4) << slurp(dir_ / "plot.txt");  // a law's run gone

  // Laws without the paper's two: their comparison, its representative runs, no Table 3.
  const Outcome others = run("reproduce --seeds 2 --no-figures --out others --set simulation.duration=4 "
                             "--scenarios " + paper + " --laws reynolds,olfati-saber");
  ASSERT_EQ(others.code, 0) << others.err;
  EXPECT_NE(others.out.find("reynolds+lm-apf"), std::string::npos) << others.out;
  EXPECT_NE(slurp(dir_ / "others" / "ablation.md").find("| olfati-saber+lm-apf |"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir_ / "others" / "table3.md"));
  EXPECT_FALSE(fs::exists(dir_ / "others" / "table3.csv"));
  std::vector<std::string> shown;
  for (const auto& e : fs::directory_iterator(dir_ / "others" / "runs")) shown.push_back(e.path().filename().string());
  std::sort(shown.begin(), shown.end());
  ASSERT_EQ(shown.size(), 4u);  // two cases, two laws
  EXPECT_TRUE(shown[0].starts_with("case1-olfati-saber+lm-apf-seed")) << shown[0];
  EXPECT_TRUE(shown[1].starts_with("case1-reynolds+lm-apf-seed")) << shown[1];

  const Outcome bad = run("reproduce --seeds 2 --no-figures --out bad --scenarios " + paper +
                          " --laws normal,proposed,olfati-sabre");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--laws: `olfati-sabre` is not a flocking law"), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("did you mean `olfati-saber`?"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(dir_ / "bad"));
}

TEST_F(Cli, VersionSaysWhatTheBuildCanDo) {
  const Outcome v = run("--version");
  EXPECT_EQ(v.code, 0);
  for (const char* line : {"wingflock 0.1.0", "compiler: ", "SIMD: neighbour search ", "OpenMP: ", "MPI: no",
                           "Python module: no"}) {
    EXPECT_NE(v.out.find(line), std::string::npos) << line << "\n" << v.out;
  }
}

TEST_F(Cli, SizeAndDurationFlagsScaleTheScaleFamily) {
  const std::string family = (test::source_dir() / "scenarios" / "scale" / "case1.yaml").string();
  const Outcome o = run("run " + family + " --n-uav 80 --duration 0.5 --out s");
  ASSERT_EQ(o.code, 0) << o.err;
  const std::string yaml = slurp(dir_ / "s" / "scenario.yaml");
  for (const char* line : {"n_uav: 80", "duration: 0.5", "box_min: [-80, -80, 90]",
                           "scale_from_n_uav: 0", "axis: [400, 60], radius: 16"}) {
    EXPECT_NE(yaml.find(line), std::string::npos) << line << "\n" << yaml;
  }
  // The resolved scenario runs as it is: same size, no second scaling.
  const Outcome again = run("check s/scenario.yaml");
  EXPECT_NE(again.out.find("80 UAVs, 20 steps"), std::string::npos) << again.out;
  EXPECT_EQ(run("run " + family + " --n-uav 0").code, 3);
  EXPECT_EQ(run("run " + family + " --duration 0.01").code, 3);  // not a whole number of steps
}

TEST_F(Cli, ViewWritesOneSelfContainedPage) {
  ASSERT_EQ(run("run " + case1() + " --seed 2 --set simulation.duration=1 --out a").code, 0);
  ASSERT_EQ(run("run " + case1() + " --seed 3 --set simulation.duration=1 --out b").code, 0);
  const std::string viewer = write("viewer.html", "<html><script>__WINGFLOCK_DATA__</script></html>");
  const Outcome one = run("view a --viewer " + viewer);
  ASSERT_EQ(one.code, 0) << one.err;
  // States every 0.1 s by default: t = 0, 0.1, ..., 1.0.
  EXPECT_NE(one.out.find("a: 20 of 20 UAVs, 11 of 11 frames"), std::string::npos) << one.out;
  const std::string page = slurp(dir_ / "a" / "replay.html");
  EXPECT_EQ(page.rfind("<html><script>{\"format\":\"wingflock-replay\"", 0), 0u) << page.substr(0, 80);
  EXPECT_NE(page.find("</script></html>"), std::string::npos);

  const Outcome two = run("view a b --viewer " + viewer);
  ASSERT_EQ(two.code, 0) << two.err;
  EXPECT_TRUE(fs::exists(dir_ / "a" / "replay-vs-b.html"));
  EXPECT_EQ(run("view a b --viewer " + viewer + " -o pair.html").code, 0);
  EXPECT_TRUE(fs::exists(dir_ / "pair.html"));
}

TEST_F(Cli, ViewNamesWhatIsMissing) {
  const Outcome no_viewer = run("view . --viewer missing.html");
  EXPECT_EQ(no_viewer.code, 4);
  EXPECT_NE(no_viewer.err.find("missing.html: the 3D viewer is not built"), std::string::npos)
      << no_viewer.err;
  const std::string viewer = write("viewer.html", "__WINGFLOCK_DATA__");
  const Outcome no_run = run("view nowhere --viewer " + viewer);
  EXPECT_EQ(no_run.code, 4);
  EXPECT_NE(no_run.err.find("nowhere: no such run folder"), std::string::npos) << no_run.err;
  ASSERT_EQ(run("run " + case1() + " --set simulation.duration=1 --set output.states_every=0 "
                "--out quiet").code, 0);
  const Outcome no_states = run("view quiet --viewer " + viewer);
  EXPECT_EQ(no_states.code, 4);
  EXPECT_NE(no_states.err.find("quiet: no states.csv"), std::string::npos) << no_states.err;
  EXPECT_FALSE(fs::exists(dir_ / "quiet" / "replay.html"));
  EXPECT_EQ(run("view a b c --viewer " + viewer).code, 2);
  const std::string broken = write("broken.html", "<html></html>");
  ASSERT_EQ(run("run " + case1() + " --set simulation.duration=1 --out a").code, 0);
  EXPECT_EQ(run("view a --viewer " + broken).code, 3);
  EXPECT_EQ(run("view a --viewer " + viewer + " --max-mb 0.5").code, 2);
}

// ---------------------------------------------------------------------------------------------
// Sweeps

/// A sweep of 24 short paper runs (2 laws x 2 points x 6 seeds).
std::string sweep_file(const fs::path& dir) {
  const fs::path path = dir / "s.yaml";
  std::ofstream(path) << "name: t\nscenarios: [" << test::paper_scenario("case1").string()
                      << "]\nseeds: 6\nset: {simulation.duration: 3}\n"
                         "grid:\n  control.lm_apf.c_o: [1, 4]\n";
  return path.string();
}

/// The tables a finished sweep folder holds, by name.
std::map<std::string, std::string> sweep_tables_in(const fs::path& folder) {
  std::map<std::string, std::string> out;
  for (const char* f : {"results.csv", "results.h5", "cells.csv", "cells.md"}) out[f] = slurp(folder / f);
  return out;
}

/// `mpirun` with what it needs as root (CI runs as root), or "" where Open MPI is absent.
/// Open MPI never frees what MPI_Init allocates, in plugins it has unloaded by the time
/// LeakSanitizer looks (no suppression can name them): leak checks are off for the ranks, and
/// on for every other run of the sanitizer build.
std::string mpirun() {
  if (std::system("command -v mpirun > /dev/null 2>&1") != 0) return "";
  return "env OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 ASAN_OPTIONS=detect_leaks=0 "
         "mpirun --oversubscribe ";
}

TEST_F(Cli, ASweepWritesTheSameTablesOnAnyNumberOfThreadsAndRanks) {
  const std::string sweep = sweep_file(dir_);
  const Outcome local = run("sweep " + sweep + " -o local -j 2");
  ASSERT_EQ(local.code, 0) << local.err;
  const auto expected = sweep_tables_in(dir_ / "local");
  EXPECT_EQ(std::count(expected.at("results.csv").begin(), expected.at("results.csv").end(), '\n'), 25);
  ASSERT_EQ(run("sweep " + sweep + " -o one -j 1").code, 0);
  EXPECT_EQ(sweep_tables_in(dir_ / "one"), expected);
  const std::string mpi = mpirun();
  if (mpi.empty()) GTEST_SKIP() << "no mpirun here (openmpi-bin)";
  for (const int ranks : {1, 2, 3}) {
    const std::string folder = "mpi" + std::to_string(ranks);
    const std::string cmd = "cd '" + dir_.string() + "' && " + mpi + "-n " + std::to_string(ranks) + " '" +
                            WINGFLOCK_CLI + "' sweep " + sweep + " -o " + folder + " > mpi.txt 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << slurp(dir_ / "mpi.txt");
    EXPECT_EQ(sweep_tables_in(dir_ / folder), expected) << ranks << " ranks";
  }
}

/// Starts `cmd` (a shell line) in its own process group and waits until the sweep's log in
/// `folder` has `rows` lines (the sweep stops itself there: its pause hook), then kills the
/// group by SIGKILL. Returns whether the rows came.
bool kill_sweep_after(const fs::path& dir, const std::string& cmd, const std::string& folder, int rows) {
  const pid_t pid = fork();
  if (pid == 0) {
    setpgid(0, 0);
    setenv("WINGFLOCK_SWEEP_PAUSE_AFTER", std::to_string(rows).c_str(), 1);
    execl("/bin/sh", "sh", "-c", ("cd '" + dir.string() + "' && exec " + cmd + " > /dev/null 2>&1").c_str(),
          static_cast<char*>(nullptr));
    _exit(98);
  }
  const fs::path log = dir / folder / "rows.log";
  bool came = false;
  for (int wait = 0; wait < 6000 && !came; ++wait) {
    const std::string text = fs::exists(log) ? slurp(log) : "";
    came = std::count(text.begin(), text.end(), '\n') >= rows;
    if (!came) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(100));  // the other ranks' rows in flight
  kill(-pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  return came;
}

TEST_F(Cli, AKilledSweepResumesToTheTablesOfAnUninterruptedOne) {
  const std::string sweep = sweep_file(dir_);
  ASSERT_EQ(run("sweep " + sweep + " -o whole").code, 0);
  const auto expected = sweep_tables_in(dir_ / "whole");
  ASSERT_TRUE(kill_sweep_after(dir_, std::string("'") + WINGFLOCK_CLI + "' sweep " + sweep + " -o cut -j 2", "cut", 9));
  EXPECT_FALSE(fs::exists(dir_ / "cut" / "results.csv"));
  const Outcome again = run("sweep " + sweep + " -o cut");
  EXPECT_EQ(again.code, 5);
  EXPECT_NE(again.err.find("holds this sweep's partial results; add --resume"), std::string::npos) << again.err;
  const Outcome resumed = run("sweep " + sweep + " -o cut --resume");
  ASSERT_EQ(resumed.code, 0) << resumed.err;
  EXPECT_EQ(sweep_tables_in(dir_ / "cut"), expected);
  EXPECT_EQ(run("sweep " + sweep + " -o cut --resume").code, 7);  // complete: nothing to run

  const std::string mpi = mpirun();
  if (mpi.empty()) GTEST_SKIP() << "no mpirun here (openmpi-bin)";
  ASSERT_TRUE(kill_sweep_after(dir_, mpi + "-n 2 '" + WINGFLOCK_CLI + "' sweep " + sweep + " -o mpicut", "mpicut", 7));
  const std::string log = slurp(dir_ / "mpicut" / "rows.log");
  EXPECT_LT(std::count(log.begin(), log.end(), '\n'), 24);  // killed before the end
  EXPECT_FALSE(fs::exists(dir_ / "mpicut" / "results.csv"));
  const std::string cmd = "cd '" + dir_.string() + "' && " + mpi + "-n 3 '" + WINGFLOCK_CLI + "' sweep " +
                          sweep + " -o mpicut --resume > mpi.txt 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << slurp(dir_ / "mpi.txt");
  EXPECT_EQ(sweep_tables_in(dir_ / "mpicut"), expected);
}

TEST_F(Cli, ASweepRefusesToMixItsResultsWithAnothersAndSaysWhatItWouldRun) {
  const std::string sweep = sweep_file(dir_);
  const Outcome dry = run("sweep " + sweep + " --dry-run -j 2");
  EXPECT_EQ(dry.code, 0) << dry.err;
  EXPECT_NE(dry.out.find("24 runs (1 scenario(s) x 2 law(s) x 2 point(s) x 6 seed(s)); 24 to run"),
            std::string::npos) << dry.out;
  EXPECT_NE(dry.out.find(" s on 2 thread(s)"), std::string::npos) << dry.out;
  EXPECT_FALSE(fs::exists(dir_ / "runs"));
  ASSERT_EQ(run("sweep " + sweep).code, 0);  // runs/sweep-t
  ASSERT_TRUE(fs::exists(dir_ / "runs" / "sweep-t" / "results.h5"));
  const std::string other = write("o.yaml", slurp(sweep) + "laws: [normal]\n");
  const Outcome mixed = run("sweep " + other + " -o runs/sweep-t --resume");
  EXPECT_EQ(mixed.code, 5);
  EXPECT_NE(mixed.err.find("holds the results of another sweep"), std::string::npos) << mixed.err;
  const Outcome bad = run("sweep " + write("b.yaml", "scenarios: [" + case1() + "]\nseeds: 2\ngrid: {control.rr: [1]}\n"));
  EXPECT_EQ(bad.code, 3);
  EXPECT_NE(bad.err.find("b.yaml:3:8: grid.control.rr: "), std::string::npos) << bad.err;
  EXPECT_EQ(run("sweep missing.yaml").code, 4);

  // A program without its HDF5 plugin beside it keeps the rows and says so; the program with
  // it then finishes the tables.
  fs::copy_file(WINGFLOCK_CLI, dir_ / "alone");
  const std::string cmd = "cd '" + dir_.string() + "' && ./alone sweep " + sweep + " -o lone > out.txt 2> err.txt";
  const int status = std::system(cmd.c_str());
  EXPECT_EQ(WIFEXITED(status) ? WEXITSTATUS(status) : -1, 5);
  EXPECT_NE(slurp(dir_ / "err.txt").find("libwingflock_h5writer.so"), std::string::npos) << slurp(dir_ / "err.txt");
  EXPECT_FALSE(fs::exists(dir_ / "lone" / "results.csv"));
  const Outcome finished = run("sweep " + sweep + " -o lone --resume");
  EXPECT_EQ(finished.code, 0) << finished.err;
  EXPECT_EQ(sweep_tables_in(dir_ / "lone"), sweep_tables_in(dir_ / "runs" / "sweep-t"));
}

}  // namespace
}  // namespace wingflock
