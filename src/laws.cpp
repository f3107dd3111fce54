// The registration of every law: the one list a law joins (docs/laws.md: adding a law), and
// the parameter blocks a scenario keeps for them.

#include "wingflock/flocking.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <stdexcept>
#include <string>

namespace wingflock {

namespace detail {
const FlockingLaw& normal_law();              // src/flocking.cpp
const FlockingLaw& altitude_consensus_law();  // src/flocking.cpp
const FlockingLaw& reynolds_law();            // src/reynolds.cpp
const FlockingLaw& olfati_saber_law();        // src/olfati_saber.cpp
const FlockingLaw& vasarhelyi_law();          // src/vasarhelyi.cpp
const AvoidanceLaw& apf_law();                // src/avoidance.cpp
const AvoidanceLaw& lm_apf_law();             // src/avoidance.cpp
const AvoidanceLaw& beta_agents_law();        // src/avoidance.cpp
const AvoidanceLaw& shill_law();              // src/avoidance.cpp
}  // namespace detail

std::span<const FlockingLaw* const> flocking_laws() {
  static const std::array all{&detail::normal_law(), &detail::altitude_consensus_law(),
                              &detail::reynolds_law(), &detail::olfati_saber_law(),
                              &detail::vasarhelyi_law()};
  return all;
}

std::span<const AvoidanceLaw* const> avoidance_laws() {
  static const std::array all{&detail::apf_law(), &detail::lm_apf_law(), &detail::beta_agents_law(),
                              &detail::shill_law()};
  return all;
}

namespace {

template <class Law>
const Law& law_named(std::span<const Law* const> all, std::string_view name, const char* kind) {
  std::string known;
  for (const Law* law : all) {
    if (law->name == name) return *law;
    known += known.empty() ? "" : ", ";
    known += law->name;
  }
  throw std::invalid_argument(fmt::format("`{}` is not {} law (expected one of {})", name, kind, known));
}

}  // namespace

const FlockingLaw& flocking_law(std::string_view name) {
  if (name == external_law().name) return external_law();
  return law_named(flocking_laws(), name, "a flocking");
}

const AvoidanceLaw& avoidance_law(std::string_view name) {
  return law_named(avoidance_laws(), name, "an avoidance");
}

std::span<const ParamBlock* const> param_blocks() {
  static const std::vector<const ParamBlock*> all = [] {
    std::vector<const ParamBlock*> v;
    for (const FlockingLaw* law : flocking_laws()) {
      if (law->block) v.push_back(law->block);
    }
    for (const AvoidanceLaw* law : avoidance_laws()) {
      if (law->block) v.push_back(law->block);
    }
    return v;
  }();
  return all;
}

LawParams::LawParams() {
  const std::span<const ParamBlock* const> blocks = param_blocks();
  blocks_.reserve(blocks.size());
  for (const ParamBlock* block : blocks) blocks_.push_back(block->defaults());
}

std::size_t LawParams::index_of(const std::type_info& type) {
  const std::span<const ParamBlock* const> blocks = param_blocks();
  const auto it = std::find_if(blocks.begin(), blocks.end(),
                               [&](const ParamBlock* b) { return *b->type == type; });
  if (it == blocks.end()) throw std::bad_any_cast();
  return static_cast<std::size_t>(it - blocks.begin());
}

}  // namespace wingflock
