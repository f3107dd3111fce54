// libFuzzer target: any bytes as a sweep file (beside the shipped ones, so that their relative
// scenario paths resolve). The loader must either accept them, with a plan it can build, or
// throw ScenarioError; any other exception, a crash, a hang or a sanitizer report is a finding.
//   build/fuzz/fuzz/wingflock_sweep_fuzz fuzz/corpus/sweep -max_total_time=60

#include "wingflock/sweep.hpp"

#include <cstddef>
#include <cstdint>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const wingflock::SweepPlan plan(
        wingflock::load_sweep_text(text, std::filesystem::path(WINGFLOCK_SOURCE_DIR) / "sweeps" / "fuzz.yaml"));
    if (plan.runs() <= 0) __builtin_trap();
    (void)plan.run(plan.runs() - 1);
  } catch (const wingflock::ScenarioError&) {
  }
  return 0;
}
