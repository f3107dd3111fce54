#include "wingflock/reproduce.hpp"

#include "test_support.hpp"

#include <fmt/format.h>

#include <fstream>
#include <sstream>
#include <unistd.h>

namespace wingflock {
namespace {

/// A tiny reproduction: 3 seeds, every variant, the two paper cases shortened to 10 s.
const Reproduction& tiny() {
  static const Reproduction r = [] {
    namespace fs = std::filesystem;
    // One folder per process: CTest runs the tests of this file in parallel processes.
    const fs::path dir =
        fs::temp_directory_path() / ("wingflock-reproduce-test-" + std::to_string(getpid()));
    fs::create_directories(dir);
    std::vector<fs::path> files;
    for (const char* name : {"case1", "case2"}) {
      const Scenario s = load_scenario_file(test::paper_scenario(name), {{"simulation.duration", "10"}});
      files.push_back(dir / (std::string(name) + ".yaml"));
      std::ofstream(files.back()) << to_yaml(s);
    }
    Reproduction runs = run_reproduction(files, ablation_variants(), 3, 11, 2);
    fs::remove_all(dir);
    return runs;
  }();
  return r;
}

std::size_t lines(const std::string& s) { return static_cast<std::size_t>(std::count(s.begin(), s.end(), '\n')); }

TEST(Reproduce, RunsEveryCaseVariantAndSeed) {
  const Reproduction& r = tiny();
  EXPECT_EQ(r.cases, (std::vector<std::string>{"case1", "case2"}));
  EXPECT_EQ(r.variants.size(), 6u);
  EXPECT_EQ(r.seeds, (std::vector<std::uint64_t>{11, 12, 13}));
  EXPECT_EQ(r.runs.size(), 2u * 6u * 3u);
  // The variants really differ, and seeds within a variant too.
  EXPECT_NE(r.at(0, r.variant("normal"), 0).e_q_bar, r.at(0, r.variant("proposed"), 0).e_q_bar);
  EXPECT_NE(r.at(0, r.variant("proposed"), 0).kappa_bar,
            r.at(0, r.variant("proposed/B"), 0).kappa_bar);
  EXPECT_NE(r.at(1, 0, 0).e_q_bar, r.at(1, 0, 1).e_q_bar);
}

TEST(Reproduce, Table3FilesAreWellFormed) {
  const Reproduction& r = tiny();
  const std::string csv = table3_csv(r);
  EXPECT_TRUE(csv.starts_with("case,variant,metric,paper,n,mean,sd,ci95_low,ci95_high\n"));
  EXPECT_EQ(lines(csv), 1u + 2 * 2 * 4);
  EXPECT_NE(csv.find("case1,normal,e_q_bar,4.57,3,"), std::string::npos);
  EXPECT_NE(csv.find("case2,proposed,Lambda,0.9909,3,"), std::string::npos);
  // Each row's interval contains its mean.
  std::stringstream rows(csv);
  std::string line;
  std::getline(rows, line);
  while (std::getline(rows, line)) {
    std::vector<std::string> cells;
    std::stringstream cs(line);
    for (std::string cell; std::getline(cs, cell, ',');) cells.push_back(cell);
    ASSERT_EQ(cells.size(), 9u) << line;
    EXPECT_LE(std::stod(cells[7]), std::stod(cells[5])) << line;
    EXPECT_GE(std::stod(cells[8]), std::stod(cells[5])) << line;
  }
  const std::string paired = table3_paired_csv(r);
  EXPECT_EQ(lines(paired), 1u + 2 * 4);
  const std::string md = table3_markdown(r);
  EXPECT_NE(md.find("| case1 | normal |"), std::string::npos);
  EXPECT_NE(md.find("paper 4.57"), std::string::npos);
  EXPECT_NE(md.find("| case2 | Lambda [%] |"), std::string::npos);
  EXPECT_EQ(md.find("canonical"), std::string::npos);
  // Beside another reproduction of the same cases, each cell shows that one's mean too.
  const std::string beside = table3_markdown(r, &r);
  const SampleSummary mean = r.summary(0, r.variant("normal"), table3_metrics()[1]);
  EXPECT_NE(beside.find(fmt::format("<br>canonical {:.2f}<br>paper 4.57", mean.mean)), std::string::npos) << beside;
}

TEST(Reproduce, AblationFilesAreWellFormed) {
  const Reproduction& r = tiny();
  const std::string csv = ablation_csv(r);
  EXPECT_EQ(lines(csv), 1u + 2 * 6 * ablation_metrics().size());
  EXPECT_NE(csv.find("case2,proposed/B,kappa_bar,3,"), std::string::npos);
  const std::string md = ablation_markdown(r);
  EXPECT_NE(md.find("**case1**"), std::string::npos);
  EXPECT_NE(md.find("| altitude-consensus+apf/B |"), std::string::npos);
}

TEST(Reproduce, IntervalsOfSharesAndCountsStayInTheirRange) {
  const Reproduction& r = tiny();
  std::stringstream rows(ablation_csv(r));
  std::string line;
  std::getline(rows, line);
  int bounded = 0;
  while (std::getline(rows, line)) {
    std::vector<std::string> cells;
    std::stringstream cs(line);
    for (std::string cell; std::getline(cs, cell, ',');) cells.push_back(cell);
    if (line.back() == ',') cells.emplace_back();  // getline drops a last empty cell
    ASSERT_EQ(cells.size(), 8u) << line;
    const std::string& metric = cells[2];
    if (metric == "spacing" || metric == "spacing_cv") {
      EXPECT_TRUE(cells[6].empty()) << "runs shorter than steady_from_s have no spacing: " << line;
      continue;
    }
    const double low = std::stod(cells[6]), high = std::stod(cells[7]);
    if (metric == "Lambda") {
      EXPECT_GE(low, 0.0) << line;
      EXPECT_LE(high, 1.0) << line;
      ++bounded;
    } else if (metric == "steps_inside_obstacles" || metric == "turn_rate_clamps") {
      EXPECT_GE(low, 0.0) << line;
      ++bounded;
    }
  }
  EXPECT_EQ(bounded, 2 * 6 * 3);
  // One seed in ten connected half the time, the others always: the t interval passes 1.
  std::vector<double> lambda(10, 1.0);
  lambda[4] = 0.5;
  const MetricColumn& share = table3_metrics()[3];
  ASSERT_EQ(std::string(share.key), "Lambda");
  EXPECT_GT(summarize(lambda).ci_high, 1.0);
  EXPECT_LE(summarize(share, lambda).ci_high, 1.0);
  EXPECT_EQ(summarize(table3_metrics()[1], lambda).ci_high, summarize(lambda).ci_high);  // e_q_bar: t
}

TEST(Reproduce, ThePairedTableSaysWhichIsBetterOnce) {
  const std::string paired = table3_paired_csv(tiny());
  EXPECT_TRUE(paired.starts_with("case,metric,n,mean_diff_proposed_minus_normal,ci95_low,ci95_high,t,"
                                 "p_value,proposed_lower_seeds,normal_lower_seeds,significant,better\n"))
      << paired;
  EXPECT_NE(table3_markdown(tiny()).find("| proposed lower on | better (5% level) |\n"), std::string::npos);
}

TEST(Reproduce, LawsAreNamedAsPairingsAndCheckedByName) {
  const std::vector<Variant> v = law_variants({"normal", "proposed", "reynolds", "olfati-saber+olfati-saber-beta"});
  std::vector<std::string> names;
  for (const Variant& x : v) names.push_back(x.name);
  EXPECT_EQ(names, (std::vector<std::string>{"normal", "proposed", "reynolds+lm-apf",
                                             "olfati-saber+olfati-saber-beta"}));
  // Each variant makes the pairing its name says, as run folders name it.
  for (const Variant& x : v) {
    const Scenario sc = load_scenario_file(test::paper_scenario("case1"), x.overrides);
    EXPECT_EQ(variant_name(sc.control), x.name);
  }
  const auto refused = [](std::vector<std::string> list) {
    try {
      (void)law_variants(list);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(refused({"normal", "proposed", "reynold"}),
            "`reynold` is not a flocking law (expected one of " + test::names_of(flocking_laws()) +
                "); did you mean `reynolds`?");
  EXPECT_EQ(refused({"normal", "proposed", "reynolds+apff"}),
            "`apff` is not an avoidance law (expected one of " + test::names_of(avoidance_laws()) +
                "); did you mean `apf`?");
  EXPECT_EQ(refused({"normal", "reynolds"}), "accepted");  // Table 3 is then left out
  EXPECT_EQ(refused({"normal", "proposed", "normal"}), "`normal` is named twice");

  // A reproduction of them: every variant's row in the tables, Table 3 as before.
  const std::vector<std::filesystem::path> files{test::paper_scenario("case1")};
  const Reproduction r = run_reproduction(files, v, 2, 1, 2, {},
                                          {{"simulation.duration", "5"}});
  EXPECT_EQ(r.runs.size(), 4u * 2u);
  const std::string md = ablation_markdown(r);
  for (const std::string& name : names) EXPECT_NE(md.find("| " + name + " |"), std::string::npos) << name;
  EXPECT_NE(table3_csv(r).find("case1,proposed,Lambda,"), std::string::npos);
  EXPECT_TRUE(r.has_paper_methods());
  EXPECT_EQ(r.shown(), std::pair(r.variant("normal"), r.variant("proposed")));
  EXPECT_NE(r.at(0, 2, 0).e_q_bar, r.at(0, 3, 0).e_q_bar);  // the laws really differ
}

TEST(Reproduce, RepresentativeSeedIsOneOfTheSeeds) {
  const Reproduction& r = tiny();
  for (std::size_t c = 0; c < r.cases.size(); ++c) {
    const std::uint64_t s = representative_seed(r, c);
    EXPECT_TRUE(std::find(r.seeds.begin(), r.seeds.end(), s) != r.seeds.end());
  }
}

TEST(Reproduce, VariantsAreThePairingsAndTheGainReadings) {
  const auto v = ablation_variants();
  ASSERT_EQ(v.size(), 6u);
  EXPECT_EQ(v[0].name, "normal");
  EXPECT_EQ(v[3].name, "proposed");
  EXPECT_EQ(v[5].overrides.size(), 4u);  // the pairing and c_ql, c_pl
}

TEST(Reproduce, TablesForTheTerminalArePlainText) {
  const std::string md =
      "Intro **bold**.\n\n| case | e_q_bar [m] |\n|---|---|\n| case1 | 3.47 [3.35, 3.59]<br>paper 4.57 |\n"
      "| c2 | 1.7 |\n\nAfter.\n";
  EXPECT_EQ(plain_text(md),
            "Intro bold.\n\ncase   e_q_bar [m]\n-----  " + std::string(30, '-') + "\n"
            "case1  3.47 [3.35, 3.59] / paper 4.57\nc2     1.7\n\nAfter.\n");
  // Columns line up by characters, not bytes: ± and − are two and three bytes in UTF-8.
  EXPECT_EQ(plain_text("| a | b |\n|---|---|\n| ± | x |\n| −− | y |\n"),
            "a   b\n--  -\n±   x\n−−  y\n");
}

}  // namespace
}  // namespace wingflock
