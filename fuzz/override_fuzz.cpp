// libFuzzer target: any bytes as `--set` overrides (one per line) on a valid scenario. The
// parser and loader must accept them or throw ScenarioError; nothing else.

#include "wingflock/scenario_io.hpp"

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace {
constexpr std::string_view base =
    "leader: {type: polyline, waypoints: [[0, 0], [100, 0]]}\n"
    "obstacles: [{type: sphere, center: [50, 50, 100], radius: 5}]\n"
    "swarm: {n_uav: 5}\n";
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    std::vector<wingflock::Override> overrides;
    std::size_t start = 0;
    while (start <= text.size() && overrides.size() < 8) {
      const std::size_t end = std::min(text.find('\n', start), text.size());
      overrides.push_back(wingflock::parse_override(text.substr(start, end - start)));
      start = end + 1;
    }
    (void)wingflock::load_scenario_text(base, "base.yaml", overrides);
  } catch (const wingflock::ScenarioError&) {
  }
  return 0;
}
