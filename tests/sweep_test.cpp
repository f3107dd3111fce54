#include "wingflock/sweep.hpp"

#include "test_support.hpp"

#include <algorithm>
#include <fstream>
#include <random>
#include <set>

namespace wingflock {
namespace {

namespace fs = std::filesystem;

class Sweep : public ::testing::Test {
 protected:
  /// A sweep file in the test's folder over the paper's case 1 (and case 2 where asked).
  fs::path write(const std::string& body, const std::string& name = "s.yaml") const {
    const fs::path path = tmp_.path() / name;
    std::ofstream(path) << "scenarios: [" << test::paper_scenario("case1").string() << "]\n" << body;
    return path;
  }
  /// The message load_sweep_file gives, or "accepted".
  std::string error_of(const std::string& body) const {
    try {
      (void)load_sweep_file(write(body));
    } catch (const ScenarioError& e) {
      return e.what();
    }
    return "accepted";
  }
  test::TempDir tmp_;
};

TEST_F(Sweep, RunsAreScenarioThenLawThenPointThenSeed) {
  const SweepPlan plan(load_sweep_file(write(
      "laws: [normal, proposed, reynolds]\nseeds: [3, 9]\n"
      "grid:\n  control.r: [30, 25]\n  control.d: {from: 10, to: 20, step: 5}\n")));
  EXPECT_EQ(plan.points(), 6u);  // 2 x 3, the last factor fastest
  EXPECT_EQ(plan.point(0), (std::vector<std::string>{"30", "10"}));
  EXPECT_EQ(plan.point(1), (std::vector<std::string>{"30", "15"}));
  EXPECT_EQ(plan.point(3), (std::vector<std::string>{"25", "10"}));
  ASSERT_EQ(plan.runs(), 3 * 6 * 2);
  const SweepPlan::Run r = plan.run(2 * 12 + 4 * 2 + 1);
  EXPECT_EQ(r.variant, 2u);
  EXPECT_EQ(r.point, 4u);
  EXPECT_EQ(r.seed, 9u);
  EXPECT_EQ(r.cell, 2 * 6 + 4);
  const Scenario sc = plan.scenario(r.index);
  EXPECT_EQ(variant_name(sc.control), "reynolds+lm-apf");
  EXPECT_EQ(sc.control.r, 25.0);
  EXPECT_EQ(sc.control.d, 15.0);
  EXPECT_EQ(sc.simulation.seed, 9u);
  EXPECT_THROW((void)plan.run(plan.runs()), std::out_of_range);
  EXPECT_EQ(plan.header().substr(0, 47), "run,cell,scenario,variant,control.r,control.d,s");
}

TEST_F(Sweep, ALatinHypercubeHasOnePointInEveryStratumOfEverySide) {
  for (const char* method : {"latin-hypercube", "random"}) {
    const std::string body = std::string("seeds: 1\nsample:\n  method: ") + method +
                             "\n  count: 40\n  seed: 7\n  box:\n    control.r: [21.0, 31.0]\n"
                             "    swarm.n_uav: [10, 14]\n";
    const SweepPlan plan(load_sweep_file(write(body)));
    ASSERT_EQ(plan.points(), 40u);
    std::set<int> strata;
    std::set<std::string> sizes;
    for (std::size_t p = 0; p < plan.points(); ++p) {
      const double r = std::stod(plan.point(p)[0]);
      EXPECT_GE(r, 21.0);
      EXPECT_LT(r, 31.0);
      strata.insert(static_cast<int>((r - 21.0) / 10.0 * 40.0));
      sizes.insert(plan.point(p)[1]);
    }
    // Whole numbers at both ends draw whole numbers, every one of the range.
    EXPECT_EQ(sizes, (std::set<std::string>{"10", "11", "12", "13", "14"})) << method;
    if (std::string(method) == "latin-hypercube") EXPECT_EQ(strata.size(), 40u);
    else EXPECT_LT(strata.size(), 40u);  // random points fall into some strata twice
    // The same file draws the same points.
    const SweepPlan again(load_sweep_file(write(body, "again.yaml")));
    for (std::size_t p = 0; p < plan.points(); ++p) EXPECT_EQ(plan.point(p), again.point(p));
  }
}

TEST_F(Sweep, ARowIsAFunctionOfItsRunAndTheTablesOfTheRows) {
  const SweepPlan plan(load_sweep_file(write(
      "seeds: 3\nset: {simulation.duration: 2}\ngrid:\n  control.lm_apf.c_o: [1, 4]\n")));
  ASSERT_EQ(plan.runs(), 12);
  std::vector<SweepPlan::Row> rows;
  for (std::int64_t i = 0; i < plan.runs(); ++i) rows.push_back(plan.compute(i));
  EXPECT_EQ(plan.compute(5).text, rows[5].text);
  EXPECT_EQ(rows[8].text.substr(0, 26), "8,2,case1,proposed,1,3,ok,");
  const SweepTables tables = sweep_tables(plan, rows);
  std::shuffle(rows.begin(), rows.end(), std::mt19937(3));
  const SweepTables shuffled = sweep_tables(plan, rows);
  EXPECT_EQ(shuffled.results_csv, tables.results_csv);
  EXPECT_EQ(shuffled.cells_csv, tables.cells_csv);
  EXPECT_EQ(shuffled.cells_markdown, tables.cells_markdown);
  EXPECT_EQ(std::count(tables.results_csv.begin(), tables.results_csv.end(), '\n'), 13);
  // Each cell summarises its three seeds.
  const std::string kappa_row = "0,case1,normal,1,kappa_bar,3,";
  ASSERT_NE(tables.cells_csv.find(kappa_row), std::string::npos) << tables.cells_csv;
}

TEST_F(Sweep, ARunThatDivergesIsARowThatSaysWhere) {
  const SweepPlan plan(load_sweep_file(write("seeds: 1\nset: {simulation.max_distance: 50}\nlaws: [normal]\n")));
  const SweepPlan::Row row = plan.compute(0);
  EXPECT_NE(row.text.find(",\"diverged at step "), std::string::npos) << row.text;
  EXPECT_NO_THROW((void)sweep_tables(plan, {row}));
}

TEST_F(Sweep, APointThatBreaksARelationBetweenKeysIsARejectedRow) {
  // d < r holds at some points of the grid and not at others: those are rows without a run.
  const SweepPlan plan(load_sweep_file(write("seeds: 1\nlaws: [normal]\nset: {simulation.duration: 1}\n"
                                             "grid:\n  control.r: [15, 30]\n")));
  EXPECT_NE(plan.compute(0).text.find(",rejected: control.d: 20 is not below control.r = 15"),
            std::string::npos) << plan.compute(0).text;
  EXPECT_NE(plan.compute(1).text.find(",ok,"), std::string::npos);
}

TEST_F(Sweep, EveryBadInputIsNamedWhereItIs) {
  const struct {
    std::string body, message;
  } cases[] = {
      {"seeds: 2\ngird: {control.r: [1]}\n", "s.yaml:3:1: gird: unknown key (expected one of name, scenarios, laws, seeds, set, grid, sample, folders); did you mean `grid`?"},
      {"seeds: 2\ngrid: {control.rr: [20]}\n", "s.yaml:3:8: grid.control.rr: `control.rr` = 20 in "},
      {"seeds: 2\ngrid: {control.r: []}\n", "s.yaml:3:19: grid.control.r: the list is empty (expected at least one value)"},
      {"seeds: 2\ngrid: {control.r: [30, abc]}\n", "s.yaml:3:8: grid.control.r: `control.r` = abc in "},
      {"seeds: 2\ngrid: {control.r: [30, 30]}\n", "grid.control.r: `30` is listed twice"},
      {"seeds: 2\ngrid: {control.r: {form: 1, to: 2, step: 1}}\n", "grid.control.r.form: unknown key (expected one of from, to, step); did you mean `from`?"},
      {"seeds: 2\ngrid: {control.r: [[1, 2], {a: 1}]}\n", "grid.control.r: expected a value (a number, a word or a list)"},
      {"seeds: 2\ngrid: {[a]: [1]}\n", "s.yaml:3:8: grid: expected a key (a word), not a list"},
      {"seeds: 1000\ngrid: {control.r: {from: 21, to: 80, step: 1}, control.d: {from: 1, to: 19, step: 0.001}}\n",
       "runs is more than a sweep takes"},
      {"seeds: 2\ngrid: {}\n", "s.yaml:3:7: grid: expected a map of key.path: values (at least one)"},
      {"seeds: 0\n", "s.yaml:2:8: seeds: 0 is out of range (expected 1 to 1000000)"},
      {"seeds: [1, 1]\n", "seeds: seed 1 is listed twice"},
      {"seeds: 2.5\n", "seeds: `2.5` is not a whole number"},
      {"seeds: 2\nsample: {count: 0, box: {control.r: [25, 30]}}\n", "sample.count: 0 is out of range (expected 1 to 1000000)"},
      {"seeds: 2\nsample: {count: 100000000, box: {control.r: [25, 30]}}\n", "sample.count: 100000000 is out of range"},
      {"seeds: 1000000\nsample: {count: 1000000, box: {control.r: [25, 30]}}\n", "runs is more than a sweep takes"},
      {"seeds: 2\nsample: {method: lhs, count: 3, box: {control.r: [25, 30]}}\n", "sample.method: `lhs` is not one of latin-hypercube, random"},
      {"seeds: 2\nsample: {count: 3, box: {control.r: [30, 25]}}\n", "sample.box.control.r: low 30 is not below high 25"},
      {"seeds: 2\nsample: {count: 3, box: {control.r: [25, 30]}}\ngrid: {control.d: [1]}\n", "a sweep has a grid or a sample, not both"},
      {"seeds: 2\nlaws: [normal, reynold]\n", "s.yaml:3:16: laws: `reynold` is not a flocking law"},
      {"seeds: 2\nset: {control.r: -1}\n", "set: in "},
      {"seeds: 2\nfolders: [4]\n", "folders: run 4 is past the sweep's 4 runs (expected 0 to 3)"},
      {"seeds: 2\nname: ../x\n", "name: `../x` is not a name for a folder"},
      {"grid: {control.r: [30]}\n", "s.yaml:1:1: seeds: missing key"},
  };
  for (const auto& c : cases) {
    const std::string e = error_of(c.body);
    EXPECT_NE(e.find(c.message), std::string::npos) << c.body << "\n -> " << e;
  }
  EXPECT_THROW((void)load_sweep_file(tmp_.path() / "none.yaml"), ScenarioFileError);
}

TEST_F(Sweep, TheRunsItNamesWriteTheirRunFolders) {
  const SweepPlan plan(load_sweep_file(write("seeds: 2\nlaws: [normal]\nset: {simulation.duration: 1}\nfolders: [1]\n")));
  const fs::path root = tmp_.path() / "runs";
  (void)plan.compute(0, root);
  const SweepPlan::Row row = plan.compute(1, root);
  ASSERT_TRUE(fs::exists(root / "run1-case1-normal-seed2" / "summary.json"));
  EXPECT_FALSE(fs::exists(root / "run0-case1-normal-seed1"));
  EXPECT_EQ(row.text, plan.compute(1).text);  // the same row with its folder or without
  EXPECT_NE(test::slurp(root / "run1-case1-normal-seed2" / "summary.json").find("\"seed\": 2"), std::string::npos);
}

TEST_F(Sweep, EveryShippedSweepFileLoads) {
  int files = 0;
  for (const auto& entry : fs::directory_iterator(test::source_dir() / "sweeps")) {
    if (entry.path().extension() != ".yaml") continue;
    const SweepPlan plan(load_sweep_file(entry.path()));
    EXPECT_GT(plan.runs(), 0) << entry.path();
    ++files;
  }
  EXPECT_GE(files, 2);
}

}  // namespace
}  // namespace wingflock
