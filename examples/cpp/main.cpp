// Loads a scenario, steps its swarm for 10 s of flight and prints where the UAVs are: the
// library's three calls (initial_state, make_workspace, step) and the state they evolve.

#include <wingflock/run.hpp>
#include <wingflock/scenario_io.hpp>

#include <cstdio>
#include <exception>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s SCENARIO.yaml\n", argv[0]);
    return 2;
  }
  try {
    const wingflock::Scenario scenario = wingflock::load_scenario_file(argv[1]);
    wingflock::SwarmState state = wingflock::initial_state(scenario, scenario.simulation.seed);
    wingflock::Workspace workspace = wingflock::make_workspace(scenario);
    const auto steps = static_cast<int>(10.0 / scenario.simulation.dt);
    for (int k = 0; k < steps; ++k) wingflock::step(scenario, state, workspace);

    // The slots may be in the grid's order: state.uav_id(k) is the UAV in slot k.
    double x = 0.0, y = 0.0, h = 0.0;
    for (const wingflock::VehicleState& v : state.uav) {
      x += v.x;
      y += v.y;
      h += v.h;
    }
    const double n = static_cast<double>(state.uav.size());
    std::printf("t = %.2f s, %zu UAVs, mean position (%.2f, %.2f, %.2f) m, state hash %016llx\n",
                state.t, state.uav.size(), x / n, y / n, h / n,
                static_cast<unsigned long long>(wingflock::hash_state(state)));
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
