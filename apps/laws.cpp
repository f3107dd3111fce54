// `wingflock laws`: the laws a scenario can pick and their parameters, from the loader's own
// field lists; `--markdown` prints the table docs/scenario-format.md holds (a test keeps the two
// the same).

#include "cli.hpp"

#include "wingflock/scenario_io.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <set>
#include <string>
#include <vector>

namespace wingflock::cli {

namespace {

const char* kind_key(LawKind kind) {
  return kind == LawKind::flocking ? "control.flocking" : "control.avoidance";
}

std::string with_unit(const LawParameter& p) {
  return p.unit.empty() ? p.doc : fmt::format("{} [{}]", p.doc, p.unit);
}

/// The laws that read the parameter `key`, e.g. "apf, lm-apf".
std::string users(const std::string& key) {
  std::string out;
  for (const LawInfo& law : laws()) {
    const bool uses = std::any_of(law.parameters.begin(), law.parameters.end(),
                                  [&](const LawParameter& p) { return p.key == key; });
    if (uses) out += (out.empty() ? "" : ", ") + law.name;
  }
  return out;
}

std::string markdown() {
  std::string out = "| law | key | valid values | default | meaning |\n|---|---|---|---|---|\n";
  std::set<std::string> shown;
  for (const LawInfo& law : laws()) {
    for (const LawParameter& p : law.parameters) {
      if (!shown.insert(p.key).second) continue;  // a block shared by several laws, once
      out += fmt::format("| {} | `{}` | {} | {} | {} |\n", users(p.key), p.key, p.expected,
                         p.default_value, with_unit(p));
    }
  }
  return out;
}

std::string plain() {
  std::string out;
  for (const LawKind kind : {LawKind::flocking, LawKind::avoidance}) {
    out += fmt::format("{} laws ({}: NAME):\n", kind == LawKind::flocking ? "Flocking" : "Avoidance",
                       kind_key(kind));
    for (const LawInfo& law : laws()) {
      if (law.kind != kind) continue;
      out += fmt::format("\n  {}\n    {}\n", law.name, law.summary);
      std::size_t key = 0, value = 0, unit = 0;
      for (const LawParameter& p : law.parameters) {
        key = std::max(key, p.key.size());
        value = std::max(value, p.default_value.size());
        unit = std::max(unit, p.unit.size());
      }
      for (const LawParameter& p : law.parameters) {
        out += fmt::format("    {:<{}}  {:>{}}  {:<{}}  {} ({})\n", p.key, key, p.default_value, value,
                           p.unit, unit, p.doc, p.expected);
      }
    }
    out += "\n";
  }
  return out + "The shared keys (control.r, d, s_min, leader_saturation) are in docs/scenario-format.md.\n";
}

}  // namespace

int run_laws(bool as_markdown) {
  fmt::print("{}", as_markdown ? markdown() : plain());
  return exit_ok;
}

}  // namespace wingflock::cli
