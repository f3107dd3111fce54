#pragma once
/// Scenario files in YAML: strict loading with located errors, `--set` overrides, and the
/// resolved form that a run folder keeps (docs/scenario-format.md lists every key).

#include "wingflock/scenario.hpp"

#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace wingflock {

/// A rejected scenario. what() is one line:
/// `file:line:column: key.path: what is wrong (expected ...)`, or for an override
/// `--set key.path=value: key.path: what is wrong (expected ...)`.
/// Its parts are kept apart as well, for programs that point at the place (the Python package).
class ScenarioError : public std::runtime_error {
 public:
  ScenarioError(std::string source, std::int64_t line, std::int64_t column, std::string key,
                std::string problem);
  std::string source;       ///< the file, or the `--set key.path=value` or flag that gave the value; empty: a scenario built in code
  std::int64_t line = 0;    ///< 1-based line in the file; 0: not known (a default, an override)
  std::int64_t column = 0;  ///< 1-based column; 0: not known
  std::string key;          ///< dotted key path; empty: the file as a whole
  std::string problem;      ///< what is wrong, with what was expected
};

/// The scenario file is missing, a folder, or cannot be read (a ScenarioError too).
class ScenarioFileError : public ScenarioError {
 public:
  using ScenarioError::ScenarioError;
};

/// One `--set key.path=value` override; value is YAML (a number, a word, `[1, 2]`, ...).
struct Override {
  std::string path;   ///< dotted key path, list items by index: `obstacles.0.radius`
  std::string value;  ///< YAML text of the new value
  /// The command-line words that gave it, for messages (`--seed -1`); empty: `--set path=value`.
  std::string flag = {};
};

/// Levenshtein's distance between two words: the edits a misspelling is away (for the
/// did-you-mean of scenario keys and command-line flags).
[[nodiscard]] std::size_t edit_distance(std::string_view a, std::string_view b);

/// "; did you mean `x`?" for the candidate closest to `word` within a third of its letters
/// (two at least), or "": the suggestion every message for a misspelt name ends with.
[[nodiscard]] std::string did_you_mean(std::string_view word, const std::vector<std::string>& candidates);

/// One parameter of a law, as a scenario file holds it.
struct LawParameter {
  std::string key;            ///< its path, e.g. "control.normal.c1"
  std::string expected;       ///< its valid values, e.g. "a number >= 0"
  std::string default_value;  ///< as a scenario file writes it
  std::string unit;           ///< e.g. "1/s"; empty: none
  std::string doc;            ///< what it does
};

enum class LawKind { flocking, avoidance };

/// A law a scenario can pick by name (`control.flocking`, `control.avoidance`), with its
/// parameters: those the loader reads and checks, listed from the same field list.
struct LawInfo {
  std::string name;      ///< as the scenario names it
  LawKind kind;
  std::string summary;   ///< one line
  std::vector<LawParameter> parameters;  ///< its own in file order, then those it reads besides
};

/// Every law, the flocking laws first.
[[nodiscard]] const std::vector<LawInfo>& laws();

/// The overrides that pick one of the paper's pairings, `normal` (normal flocking + basic
/// APF) or `proposed` (altitude consensus + improved APF). Throws ScenarioError for another
/// name.
[[nodiscard]] std::vector<Override> method_overrides(std::string_view method);

/// Parses `key.path=value` (throws ScenarioError when there is no `=` or the path is empty).
[[nodiscard]] Override parse_override(std::string_view text);

/// Loads a scenario from YAML text; `origin` names it in messages (the file path). Every
/// override replaces the value at its path before validation. Throws ScenarioError.
[[nodiscard]] Scenario load_scenario_text(std::string_view yaml, const std::string& origin,
                                          const std::vector<Override>& overrides = {});

/// Loads a scenario file; a name-less file takes its file stem as name. Throws
/// ScenarioFileError when it cannot be read, ScenarioError when its content is rejected.
[[nodiscard]] Scenario load_scenario_file(const std::filesystem::path& path,
                                          const std::vector<Override>& overrides = {});

/// Checks a scenario built in code with the same rules as a file (messages name key paths
/// only). Throws ScenarioError.
void validate_scenario(const Scenario& scenario);

/// Whether a name can name a folder as it is (a scenario's, a sweep's): 1 to 64 letters,
/// digits, '.', '_' or '-', the first not a '.'.
[[nodiscard]] bool is_safe_name(std::string_view name);

/// The resolved scenario as YAML: every key, defaults filled in. Loading it gives back the
/// same Scenario, bit for bit (numbers in shortest round-trip form).
[[nodiscard]] std::string to_yaml(const Scenario& scenario);

}  // namespace wingflock
