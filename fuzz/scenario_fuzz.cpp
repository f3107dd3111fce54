// libFuzzer target: any bytes as a scenario file. The loader must either accept them or throw
// ScenarioError; any other exception, a crash, a hang or a sanitizer report is a finding.
//   cmake --preset fuzz && cmake --build --preset fuzz
//   build/fuzz/fuzz/wingflock_scenario_fuzz fuzz/corpus/scenario -max_total_time=60

#include "wingflock/scenario_io.hpp"

#include <cstddef>
#include <cstdint>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const wingflock::Scenario s = wingflock::load_scenario_text(text, "fuzz.yaml");
    // An accepted scenario must survive its own round trip.
    const std::string yaml = wingflock::to_yaml(s);
    if (wingflock::to_yaml(wingflock::load_scenario_text(yaml, "resolved.yaml")) != yaml) __builtin_trap();
  } catch (const wingflock::ScenarioError&) {
  }
  return 0;
}
