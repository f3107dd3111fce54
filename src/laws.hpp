#pragma once
// Internal: the laws beyond the paper's two, each in a file of its own, registered in
// flocking_law() (src/flocking.cpp) under its FlockingMethod (docs/laws.md: adding a law).

#include "wingflock/flocking.hpp"

namespace wingflock::detail {

[[nodiscard]] const FlockingLaw& reynolds_law();      ///< src/reynolds.cpp
[[nodiscard]] const FlockingLaw& olfati_saber_law();  ///< src/olfati_saber.cpp

}  // namespace wingflock::detail
