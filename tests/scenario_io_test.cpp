#include "wingflock/scenario_io.hpp"

#include "wingflock/run.hpp"

#include "test_support.hpp"

#include <fmt/format.h>

#include <fstream>

#include <filesystem>
#include <limits>

namespace wingflock {
namespace {

/// A minimal valid document (lines 1-2) followed by `extra` from line 3 on.
std::string doc(const std::string& extra, const std::string& obstacles = "[]") {
  return "leader: {type: polyline, waypoints: [[0, 0], [100, 0]]}\nobstacles: " + obstacles +
         "\n" + extra;
}

std::string error_of(const std::string& yaml, const std::vector<Override>& overrides = {}) {
  try {
    (void)load_scenario_text(yaml, "t.yaml", overrides);
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(ScenarioIo, MinimalDocumentTakesThePaperDefaults) {
  const Scenario s = load_scenario_text(doc(""), "t.yaml");
  EXPECT_EQ(s.vehicle.tau_v, 5.0);
  EXPECT_EQ(s.control.law<AltitudeConsensusParams>().c_ql, 2.0);
  EXPECT_EQ(s.simulation.steps(), 3200);
  EXPECT_TRUE(s.obstacles.empty());
  EXPECT_EQ(std::get<PolylineTrajectory>(s.leader).waypoints.size(), 2u);
}

struct BadInput {
  const char* what;
  std::string yaml;
  std::string message;
};

TEST(ScenarioIo, EveryBadInputGivesItsLocatedMessage) {
  const std::vector<BadInput> cases{
      {"unknown key", doc("vehicle:\n  tau_vv: 3\n"),
       "t.yaml:4:3: vehicle.tau_vv: unknown key (expected one of tau_v, tau_psi, tau_hd, tau_h, "
       "v_min, v_max, n_max, climb_max, glide_max, g, eq16_rate_term; did you mean `tau_v`?)"},
      {"duplicate key", doc("vehicle:\n  tau_v: 3\n  tau_v: 4\n"),
       "t.yaml:5:3: vehicle.tau_v: duplicate key (first given on line 4)"},
      {"wrong type", doc("swarm:\n  n_uav: abc\n"),
       "t.yaml:4:10: swarm.n_uav: `abc` is not a number (expected an integer in [1, 10000000])"},
      {"quoted number", doc("swarm:\n  n_uav: \"20\"\n"),
       "t.yaml:4:10: swarm.n_uav: `20` is a quoted string, not a number (expected an integer in "
       "[1, 10000000])"},
      {"fraction for an integer", doc("swarm:\n  n_uav: 2.5\n"),
       "t.yaml:4:10: swarm.n_uav: 2.5 is not an integer (expected an integer in [1, 10000000])"},
      {"NaN", doc("simulation:\n  dt: .nan\n"),
       "t.yaml:4:7: simulation.dt: `.nan` is not finite (expected a number > 0)"},
      {"infinity", doc("vehicle:\n  g: -.inf\n"),
       "t.yaml:4:6: vehicle.g: `-.inf` is not finite (expected a number > 0)"},
      {"beyond double range", doc("vehicle:\n  g: 1e400\n"),
       "t.yaml:4:6: vehicle.g: `1e400` is out of the range of a double (expected a number > 0)"},
      {"dt zero", doc("simulation:\n  dt: 0\n"),
       "t.yaml:4:7: simulation.dt: 0 is out of range (expected a number > 0)"},
      {"negative grid skin", doc("simulation:\n  grid_skin: -0.1\n"),
       "t.yaml:4:14: simulation.grid_skin: -0.1 is out of range (expected a number in [0, 10])"},
      {"v_min >= v_max", doc("vehicle:\n  v_min: 15\n"),
       "t.yaml:4:10: vehicle.v_min: 15 is not below vehicle.v_max = 15 (expected v_min < v_max) "
       "[m/s]"},
      {"r <= 0", doc("control:\n  r: -1\n"),
       "t.yaml:4:6: control.r: -1 is out of range (expected a number > 0)"},
      {"d >= r", doc("control:\n  d: 30\n"),
       "t.yaml:4:6: control.d: 30 is not below control.r = 25 (expected d < r) [m]"},
      {"separation radius not positive", doc("control:\n  reynolds:\n    separation_radius: 0\n"),
       "t.yaml:5:24: control.reynolds.separation_radius: 0 is out of range (expected a number > 0)"},
      {"a law misspelt", doc("control:\n  flocking: reynold\n"),
       "t.yaml:4:13: control.flocking: `reynold` is not a choice here (expected one of " +
           test::names_of(flocking_laws()) + "; did you mean `reynolds`?)"},
      {"a > b", doc("control:\n  olfati_saber:\n    a: 6\n"),
       "t.yaml:5:8: control.olfati_saber.a: 6 exceeds control.olfati_saber.b = 5 (expected 0 < a "
       "<= b) [m/s^2]"},
      {"d' beyond r'", doc("control:\n  olfati_saber_beta:\n    d_beta: 20\n"),
       "t.yaml:5:13: control.olfati_saber_beta.d_beta: 20 is not below "
       "control.olfati_saber_beta.r_beta = 14.4 (expected d_beta < r_beta) [m]"},
      {"h outside (0, 1)", doc("control:\n  olfati_saber:\n    h: 1\n"),
       "t.yaml:5:8: control.olfati_saber.h: 1 is out of range (expected a number in (0, 1))"},
      {"a gain of another law", doc("control:\n  reynolds:\n    c1: 1\n"),
       "t.yaml:5:5: control.reynolds.c1: unknown key (expected one of separation, "
       "separation_radius, alignment, cohesion, leader_position, leader_velocity)"},
      {"n_uav < 1", doc("swarm:\n  n_uav: 0\n"),
       "t.yaml:4:10: swarm.n_uav: 0 is out of range (expected an integer in [1, 10000000])"},
      {"absurd n_uav", doc("swarm:\n  n_uav: 1e12\n"),
       "t.yaml:4:10: swarm.n_uav: 1e12 is out of range (expected an integer in [1, 10000000])"},
      {"leader inside an obstacle", doc("", "[{type: sphere, center: [50, 0, 100], radius: 60}]"),
       "t.yaml:1:9: leader: the leader starts at [0, 0, 100], inside obstacles.0 (expected a "
       "start outside every obstacle)"},
      {"unknown choice", doc("control:\n  flocking: altitude_consensus\n"),
       "t.yaml:4:13: control.flocking: `altitude_consensus` is not a choice here (expected one of " +
           test::names_of(flocking_laws()) + "; did you mean `altitude-consensus`?)"},
      {"unknown kappa reading", doc("metrics:\n  kappa: sum\n"),
       "t.yaml:4:10: metrics.kappa: `sum` is not a choice here (expected one of mean, uav-sum, "
       "time-sum, printed)"},
      {"unknown type", "leader: {type: polyfine, waypoints: [[0, 0], [1, 0]]}\nobstacles: []\n",
       "t.yaml:1:16: leader.type: `polyfine` is not a known type (expected one of polyline, "
       "harmonic; did you mean `polyline`?)"},
      {"missing leader", "obstacles: []\n",
       "t.yaml:1:1: leader: missing key (expected a map with a `type` key)"},
      {"missing obstacles", "leader: {type: polyline, waypoints: [[0, 0], [1, 0]]}\n",
       "t.yaml:1:1: obstacles: missing key (expected a list; write [] for none)"},
      {"missing waypoints", "leader: {type: polyline}\nobstacles: []\n",
       "t.yaml:1:9: leader.waypoints: missing key (expected a list of [x, y] points)"},
      {"wrong vector length", doc("", "[{type: cylinder, axis: [1, 2, 3], radius: 2}]"),
       "t.yaml:2:36: obstacles.0.axis: a list of 3 given (expected a list of 2 numbers [x, y])"},
      {"duration off the grid", doc("simulation:\n  duration: 80.01\n"),
       "t.yaml:4:13: simulation.duration: 80.01 is not a whole number of steps of simulation.dt "
       "= 0.025 (expected a multiple of dt)"},
      {"zero-length leg", "leader: {type: polyline, waypoints: [[0, 0], [0, 0]]}\nobstacles: []\n",
       "t.yaml:1:46: leader.waypoints.1: repeats the waypoint before it: leg 0 has zero length "
       "(expected distinct consecutive waypoints; a closed polyline returns to its first point "
       "by itself)"},
      {"altitude steps out of order",
       "leader:\n  type: polyline\n  waypoints: [[0, 0], [9, 0]]\n  altitude_steps: [{t: 5, h: 1}, "
       "{t: 5, h: 2}]\nobstacles: []\n",
       "t.yaml:4:38: leader.altitude_steps.1.t: 5 is not after the step before it at t = 5 "
       "(expected steps in increasing time)"},
      {"cylinder upside down", doc("", "[{type: cylinder, axis: [50, 50], radius: 2, bottom: 9, top: 3}]"),
       "t.yaml:2:65: obstacles.0.bottom: 9 is not below obstacles.0.top = 3 (expected bottom < "
       "top) [m]"},
      {"nu_init out of bounds", doc("control:\n  lm_apf:\n    nu_init: 1e9\n"),
       "t.yaml:5:14: control.lm_apf.nu_init: 1000000000 is outside [control.lm_apf.nu_min, "
       "control.lm_apf.nu_max] = [1e-06, 1000000] (expected nu_min <= nu_init <= nu_max)"},
      {"collision radius beyond r", doc("metrics:\n  collision_radius: 30\n"),
       "t.yaml:4:21: metrics.collision_radius: 30 exceeds control.r = 25 (expected "
       "collision_radius <= r) [m]"},
      {"initial speed outside the band", doc("swarm:\n  init:\n    speed_max: 20\n"),
       "t.yaml:5:16: swarm.init.speed_max: 20 exceeds vehicle.v_max = 15 (expected initial speeds "
       "within [vehicle.v_min, vehicle.v_max]) [m/s]"},
      {"section not a map", doc("vehicle: 5\n"),
       "t.yaml:3:10: vehicle: `5` where a map of keys belongs (expected `key: value` lines)"},
      {"document not a map", "- 1\n- 2\n",
       "t.yaml:1:1: (document): a list where a map of keys belongs (expected `key: value` lines)"},
      {"empty document", "",
       "t.yaml: (document): the scenario is empty (expected a map of scenario keys, see "
       "docs/scenario-format.md)"},
      {"boolean", "leader: {type: polyline, waypoints: [[0, 0], [1, 0]], closed: yes}\nobstacles: []\n",
       "t.yaml:1:63: leader.closed: `yes` is not a boolean (expected true or false)"},
      {"a required key misspelt", "leader: {type: polyline, waypoints: [[0, 0], [1, 0]]}\nobstacle: []\n",
       "t.yaml:2:1: obstacle: unknown key; did you mean `obstacles`? (obstacles is missing: expected "
       "a list; write [] for none)"},
      {"a name that climbs out of runs/", doc("name: ../../../somewhere/x\n"),
       "t.yaml:3:7: name: `../../../somewhere/x` is not a name for a folder (expected 1 to 64 "
       "letters, digits, '.', '_' or '-', not starting with '.'; no '/' or spaces)"},
      {"an absolute name", doc("name: /some/absolute/path\n"),
       "t.yaml:3:7: name: `/some/absolute/path` is not a name for a folder (expected 1 to 64 "
       "letters, digits, '.', '_' or '-', not starting with '.'; no '/' or spaces)"},
      {"a hidden name", doc("name: .x\n"),
       "t.yaml:3:7: name: `.x` is not a name for a folder (expected 1 to 64 letters, digits, '.', "
       "'_' or '-', not starting with '.'; no '/' or spaces)"},
  };
  for (const BadInput& c : cases) EXPECT_EQ(error_of(c.yaml), c.message) << c.what;
}

TEST(ScenarioIo, ANameLessFileIsNamedAfterItsStemMadeSafe) {
  test::TempDir tmp;
  const auto path = tmp.path() / "my first scenario!.yaml";
  std::ofstream(path) << doc("");
  EXPECT_EQ(load_scenario_file(path).name, "my-first-scenario-");
  EXPECT_EQ(error_of(doc("name: a.b_c-9\n")), "(accepted)");
}

TEST(ScenarioIo, SyntaxErrorsNameLineAndColumn) {
  const std::string message = error_of(doc("vehicle: [1, 2\n"));
  EXPECT_TRUE(message.starts_with("t.yaml:4:1: syntax error: ")) << message;
}

TEST(ScenarioIo, OverridesApplyAndTheirErrorsNameTheFlag) {
  const Scenario s = load_scenario_text(
      doc("", "[{type: sphere, center: [50, 50, 100], radius: 3}]"), "t.yaml",
      {{"swarm.n_uav", "7"}, {"obstacles.0.radius", "4.5"}, {"control.flocking", "normal"},
       {"leader.waypoints", "[[0, 0], [10, 0], [10, 10]]"}});
  EXPECT_EQ(s.swarm.n_uav, 7);
  EXPECT_EQ(std::get<Sphere>(s.obstacles[0]).radius, 4.5);
  EXPECT_EQ(s.control.flocking, &flocking_law("normal"));
  EXPECT_EQ(std::get<PolylineTrajectory>(s.leader).waypoints.size(), 3u);

  EXPECT_EQ(error_of(doc(""), {{"vehicle.tau_vv", "3"}}),
            "--set vehicle.tau_vv=3: vehicle.tau_vv: unknown key (expected one of tau_v, tau_psi, "
            "tau_hd, tau_h, v_min, v_max, n_max, climb_max, glide_max, g, eq16_rate_term; did you mean `tau_v`?)");
  EXPECT_EQ(error_of(doc(""), {{"swarm.n_uav", "abc"}}),
            "--set swarm.n_uav=abc: swarm.n_uav: `abc` is not a number (expected an integer in "
            "[1, 10000000])");
  EXPECT_EQ(error_of(doc(""), {{"obstacles.2.radius", "3"}}),
            "--set obstacles.2.radius=3: obstacles.2: `2` is not an index of the list obstacles "
            "(it has 0 items)");
  EXPECT_EQ(error_of(doc(""), {{"vehicle.tau_v.x", "3"}}),
            "--set vehicle.tau_v.x=3: vehicle.tau_v: a map is not a number (expected a number > 0)");
  EXPECT_EQ(error_of(doc("vehicle:\n  tau_v: 5\n"), {{"vehicle.tau_v.x", "3"}}),
            "--set vehicle.tau_v.x=3: vehicle.tau_v: holds `5`, not a map, so it has no key `x`");
  EXPECT_EQ(error_of(doc(""), {{"vehicle.v_min", "20"}}),
            "--set vehicle.v_min=20: vehicle.v_min: 20 is not below vehicle.v_max = 15 (expected "
            "v_min < v_max) [m/s]");
  try {
    (void)parse_override("swarm.n_uav");
    FAIL();
  } catch (const ScenarioError& e) {
    EXPECT_STREQ(e.what(), "--set swarm.n_uav: expected key.path=value");
  }
}

TEST(ScenarioIo, ScenariosBuiltInCodeGetEveryFieldCheck) {
  const auto error_of_code = [](Scenario s) {
    try {
      validate_scenario(s);
    } catch (const ScenarioError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  EXPECT_EQ(error_of_code(Scenario{}), "(accepted)");
  Scenario gain;
  gain.control.law<NormalFlockingParams>().c1 = -1.0;
  EXPECT_EQ(error_of_code(gain), "control.normal.c1: -1 is out of range (expected a number >= 0)");
  Scenario nan;
  nan.vehicle.tau_v = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(error_of_code(nan), "vehicle.tau_v: nan is not finite (expected a number > 0)");
  Scenario radius;
  radius.obstacles = {Sphere{{0, 50, 100}, 4}, Cylinder{{9, 9}, -2, {}, {}}};
  EXPECT_EQ(error_of_code(radius), "obstacles.1.radius: -2 is out of range (expected a number > 0)");
  Scenario point;
  std::get<PolylineTrajectory>(point.leader).waypoints[2].x() = std::numeric_limits<double>::infinity();
  EXPECT_EQ(error_of_code(point), "leader.waypoints.2: inf is not finite (expected a finite number)");
}

TEST(ScenarioIo, EveryLawParameterIsReadCheckedAndWrittenBack) {
  // Each field a law declares: a value set in the file reaches the law's struct, survives the
  // resolved scenario.yaml, and one out of its range is refused at its key.
  const std::string base = to_yaml(Scenario{});
  std::size_t fields = 0;
  for (std::size_t k = 0; k < param_blocks().size(); ++k) {
    const ParamBlock& block = *param_blocks()[k];
    for (const ParamField& f : block.fields) {
      ++fields;
      const std::string key = std::string("control.") + block.section + "." + f.key;
      std::any defaults = block.defaults();
      const double was = f.get(block.data(defaults));
      // Another value the field and its block's relations take.
      double value = was;
      for (const double v : {f.integer ? was + 1.0 : (was == 0.0 ? 0.5 : 0.9 * was), 1.1 * was}) {
        std::any trial = block.defaults();
        f.set(block.data(trial), v);
        if ((!f.check.ok || f.check.ok(v)) && (!block.relations || !block.relations(block.data(trial)).key)) {
          value = v;
          break;
        }
      }
      ASSERT_NE(value, was) << key;
      Scenario s = load_scenario_text(base, "t.yaml", {{key, fmt::format("{}", value)}});
      ControlParams& cp = s.control;
      EXPECT_EQ(f.get(block.data(cp.laws.block(k))), value) << key;
      const Scenario back = load_scenario_text(to_yaml(s), "resolved.yaml");
      ControlParams read_back = back.control;
      EXPECT_EQ(f.get(block.data(read_back.laws.block(k))), value) << key;
      ControlParams copy = cp;  // a copy holds blocks of its own
      f.set(block.data(copy.laws.block(k)), was);
      EXPECT_EQ(f.get(block.data(cp.laws.block(k))), value) << key;
      if (f.check.ok && !f.check.ok(-1.0)) {
        try {
          (void)load_scenario_text(base, "t.yaml", {{key, "-1"}});
          ADD_FAILURE() << key << " took -1";
        } catch (const ScenarioError& e) {
          EXPECT_EQ(std::string(e.what()),
                    fmt::format("--set {0}=-1: {0}: -1 is out of range (expected {1})", key, f.check.expected));
        }
      }
    }
  }
  EXPECT_GT(fields, 50u);
}

TEST(ScenarioIo, MissingFileIsNamed) {
  try {
    (void)load_scenario_file("/nonexistent/x.yaml");
    FAIL();
  } catch (const ScenarioFileError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/x.yaml: cannot read the file: no such file");
  }
}

/// Every shipped scenario file, recursively.
std::vector<std::filesystem::path> shipped_scenarios() {
  std::vector<std::filesystem::path> out;
  for (const auto& e : std::filesystem::recursive_directory_iterator(test::source_dir() / "scenarios")) {
    if (e.path().extension() == ".yaml") out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

TEST(ScenarioIo, ResolvedYamlReadsBackBitForBit) {
  std::vector<Scenario> scenarios{Scenario{}};
  for (const auto& path : shipped_scenarios()) scenarios.push_back(load_scenario_file(path));
  Scenario odd;  // values without short decimal forms, optional fields set, other variants
  odd.simulation.dt = 0.1 / 3.0;
  odd.simulation.duration = 10.0 * odd.simulation.dt;
  odd.vehicle.tau_psi = 0.7000000000000001;
  odd.obstacles = {Cylinder{{1.0 / 3.0, 2e-300}, 1.5, -7.25, 1e10}, Sphere{{1, 2, 3}, 4}};
  odd.description = "quotes \" and \\ backslashes\nand lines";
  odd.leader = paper_case2_trajectory();
  scenarios.push_back(odd);
  for (const Scenario& s : scenarios) {
    const std::string yaml = to_yaml(s);
    const Scenario back = load_scenario_text(yaml, "resolved.yaml");
    EXPECT_EQ(to_yaml(back), yaml);
    EXPECT_EQ(back.simulation.dt, s.simulation.dt);
    EXPECT_EQ(back.vehicle.tau_psi, s.vehicle.tau_psi);
    EXPECT_EQ(back.description, s.description);
  }
}

TEST(ScenarioIo, ScaleFamilyKeepsTheDensityAndNeverScalesTwice) {
  const std::filesystem::path file = test::source_dir() / "scenarios" / "scale" / "case1.yaml";
  const Scenario base = load_scenario_file(file);
  EXPECT_EQ(base.swarm.scale_from_n_uav, 0);  // consumed
  EXPECT_EQ(base.swarm.init.box_max, Vec3(40, 40, 110));  // N = 20: as written
  const Scenario big = load_scenario_file(file, {{"swarm.n_uav", "2000"}});  // factor 10
  EXPECT_EQ(big.swarm.init.box_min, Vec3(-400, -400, 90));
  EXPECT_EQ(big.swarm.init.box_max, Vec3(400, 400, 110));
  const auto& path = std::get<PolylineTrajectory>(big.leader);
  EXPECT_EQ(path.waypoints[1], Vec2(2700, 0));
  EXPECT_EQ(path.speed, 10.0);
  EXPECT_EQ(path.altitude_steps[0].t, 250.0);
  EXPECT_EQ(path.altitude_steps[0].h, 120.0);
  const auto& tower = std::get<Cylinder>(big.obstacles[0]);
  EXPECT_EQ(tower.axis, Vec2(2000, 300));
  EXPECT_EQ(tower.radius, 80.0);
  // Density: UAVs per square metre of the initial box stays 20 / 80^2.
  const Vec3 side = big.swarm.init.box_max - big.swarm.init.box_min;
  EXPECT_DOUBLE_EQ(2000.0 / (side.x() * side.y()), 20.0 / (80.0 * 80.0));
  // The resolved form holds the scaled geometry: loading it again changes nothing.
  const std::string yaml = to_yaml(big);
  EXPECT_EQ(to_yaml(load_scenario_text(yaml, "resolved.yaml")), yaml);

  // A harmonic leader keeps its speed on the larger path: q(t) of the scaled one at factor t
  // is factor q(t) horizontally, and its velocity is the same.
  Scenario h;
  h.leader = paper_case2_trajectory();
  Scenario h4 = h;
  scale_geometry(h4, 4.0);
  for (const double t : {0.0, 7.5, 31.0}) {
    const LeaderSample a = sample_leader(h.leader, t);
    const LeaderSample b = sample_leader(h4.leader, 4.0 * t);
    EXPECT_NEAR(b.q.x(), 4.0 * a.q.x(), 1e-9);
    EXPECT_NEAR(b.q.y(), 4.0 * a.q.y(), 1e-9);
    EXPECT_NEAR(b.p.x(), a.p.x(), 1e-12);
    EXPECT_NEAR(b.p.y(), a.p.y(), 1e-12);
  }
}

TEST(ScenarioIo, EveryShippedScenarioLoadsAndRuns) {
  const auto files = shipped_scenarios();
  ASSERT_GE(files.size(), 2u);
  for (const auto& path : files) {
    const Scenario s = load_scenario_file(path);
    const RunResult r = simulate(s);
    EXPECT_EQ(r.metrics.steps, s.simulation.steps()) << path;
    EXPECT_TRUE(std::isfinite(r.metrics.e_q_bar)) << path;
  }
}

TEST(ScenarioIo, PaperScenariosAreTheSpecsSetUp) {
  const Scenario c1 = load_scenario_file(test::paper_scenario("case1"));
  const Scenario c2 = load_scenario_file(test::paper_scenario("case2"));
  // Case 1 is the default-constructed scenario (the paper's setup), field for field.
  EXPECT_EQ(to_yaml(c1).substr(to_yaml(c1).find("simulation:")),
            to_yaml(Scenario{}).substr(to_yaml(Scenario{}).find("simulation:")));
  Scenario expected2;
  expected2.name = "case2";
  expected2.leader = paper_case2_trajectory();
  expected2.obstacles = {Cylinder{{305.0, 0.0}, 8.0, {}, {}}, Cylinder{{375.0, 0.0}, 8.0, {}, {}}};
  EXPECT_EQ(to_yaml(c2).substr(to_yaml(c2).find("simulation:")),
            to_yaml(expected2).substr(to_yaml(expected2).find("simulation:")));
}

}  // namespace
}  // namespace wingflock
