#include "wingflock/scenario_io.hpp"

#include <fmt/format.h>
#include <yaml-cpp/depthguard.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <any>
#include <array>
#include <charconv>
#include <cmath>
#include <concepts>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <variant>

namespace wingflock {

std::string did_you_mean(std::string_view word, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_distance = std::max<std::size_t>(2, word.size() / 3) + 1;
  for (const std::string& c : candidates) {
    const std::size_t dist = edit_distance(word, c);
    if (dist < best_distance) {
      best_distance = dist;
      best = c;
    }
  }
  return best.empty() ? "" : fmt::format("; did you mean `{}`?", best);
}

namespace {

// ---------------------------------------------------------------------------------------------
// Value checks attached to fields. Each knows what it expects, for the message.

using checks::any_number;
using checks::at_least_one;
using checks::nonnegative;
using checks::open_unit;
using checks::positive;
constexpr Check grid_skin_range{[](double x) { return x >= 0.0 && x <= 10.0; },
                                "a number in [0, 10]"};
constexpr Check negative{[](double x) { return x < 0.0; }, "a number < 0"};
constexpr Check low_altitude{[](double x) { return x >= 3.0 && x <= 305.0; },
                             "a number in [3, 305] (MIL-F-8785C's low-altitude forms, 10 to 1000 ft)"};
constexpr Check probability_below_one{[](double x) { return x >= 0.0 && x < 1.0; }, "a number in [0, 1)"};
constexpr Check swarm_size{[](double x) { return x >= 1.0 && x <= 1e7; },
                           "an integer in [1, 10000000]"};

// Names of enumerations as they appear in files.
template <class E>
struct EnumNames;
template <>
struct EnumNames<Integrator> {
  static constexpr std::array<std::pair<const char*, Integrator>, 2> values{
      {{"rk4", Integrator::rk4}, {"euler", Integrator::euler}}};
};
template <>
struct EnumNames<RateTermReading> {
  static constexpr std::array<std::pair<const char*, RateTermReading>, 3> values{
      {{"exact", RateTermReading::exact}, {"one", RateTermReading::one}, {"none", RateTermReading::none}}};
};
template <>
struct EnumNames<KappaReading> {
  static constexpr std::array<std::pair<const char*, KappaReading>, 4> values{
      {{"mean", KappaReading::mean}, {"uav-sum", KappaReading::uav_sum},
       {"time-sum", KappaReading::time_sum}, {"printed", KappaReading::printed}}};
};
template <>
struct EnumNames<LossModel> {
  static constexpr std::array<std::pair<const char*, LossModel>, 2> values{
      {{"independent", LossModel::independent}, {"range-power", LossModel::range_power}}};
};
template <>
struct EnumNames<Turbulence> {
  static constexpr std::array<std::pair<const char*, Turbulence>, 4> values{
      {{"none", Turbulence::none}, {"light", Turbulence::light}, {"moderate", Turbulence::moderate},
       {"severe", Turbulence::severe}}};
};
template <>
struct EnumNames<FailureMode> {
  static constexpr std::array<std::pair<const char*, FailureMode>, 3> values{
      {{"silent", FailureMode::silent}, {"frozen", FailureMode::frozen}, {"lost", FailureMode::lost}}};
};
template <>
struct EnumNames<HarmonicTerm::Fn> {
  static constexpr std::array<std::pair<const char*, HarmonicTerm::Fn>, 2> values{
      {{"sin", HarmonicTerm::Fn::sin}, {"cos", HarmonicTerm::Fn::cos}}};
};

// Names of the alternatives of a variant, in index order, under its `type` key.
template <class V>
struct VariantNames;
template <>
struct VariantNames<Trajectory> {
  static constexpr std::array<const char*, 2> names{"polyline", "harmonic"};
};
template <>
struct VariantNames<Obstacle> {
  static constexpr std::array<const char*, 2> names{"sphere", "cylinder"};
};

/// The laws of a kind a file can name.
template <class Law>
std::span<const Law* const> registered_laws() {
  if constexpr (std::is_same_v<Law, FlockingLaw>) {
    return flocking_laws();
  } else {
    return avoidance_laws();
  }
}

template <class E>
const char* enum_name(E value) {
  for (const auto& [name, v] : EnumNames<E>::values) {
    if (v == value) return name;
  }
  return "?";
}

std::string join(const std::vector<std::string>& words) {
  std::string out;
  for (const std::string& w : words) out += (out.empty() ? "" : ", ") + w;
  return out;
}

std::string child_path(const std::string& parent, std::string_view key) {
  return parent.empty() ? std::string(key) : fmt::format("{}.{}", parent, key);
}

// ---------------------------------------------------------------------------------------------
// Where a value came from, for messages: file:line:column, or the --set that gave it.

/// What gave an override, as messages name it.
std::string override_source(const Override& o) {
  return o.flag.empty() ? fmt::format("--set {}={}", o.path, o.value) : o.flag;
}

class Context {
 public:
  Context(std::string origin, std::vector<Override> overrides)
      : origin_(std::move(origin)), overrides_(std::move(overrides)) {}

  /// Records where a key's value is written; nodes made by overrides have no mark.
  void remember(const std::string& path, const YAML::Mark& mark) {
    if (!mark.is_null()) marks_.emplace(path, mark);
  }

  [[noreturn]] void fail(const std::string& path, const std::string& what) const {
    const Place at = where(path);
    throw ScenarioError(at.source, at.line, at.column, path, what);
  }
  [[noreturn]] void fail_at(const YAML::Mark& mark, const std::string& path,
                            const std::string& what) const {
    const Place at = where(path, &mark);
    throw ScenarioError(at.source, at.line, at.column, path, what);
  }

 private:
  struct Place {
    std::string source;
    std::int64_t line = 0, column = 0;
  };

  Place where(const std::string& path, const YAML::Mark* mark = nullptr) const {
    // A value at or under an override's path came from the command line. The last override
    // of a path wins, as when they are applied.
    for (auto it = overrides_.rbegin(); it != overrides_.rend(); ++it) {
      if (path == it->path || path.starts_with(it->path + ".")) return flag(*it);
    }
    // A section that only an override created (the file has no mark for it) is the flag's.
    if (!mark && !marks_.contains(path)) {
      for (auto it = overrides_.rbegin(); it != overrides_.rend(); ++it) {
        if (it->path.starts_with(path + ".")) return flag(*it);
      }
    }
    // Without a mark of its own (a default value), a path takes its nearest ancestor's.
    for (std::string p = path; !mark && !p.empty();) {
      const auto found = marks_.find(p);
      if (found != marks_.end()) mark = &found->second;
      const std::size_t dot = p.rfind('.');
      p = dot == std::string::npos ? "" : p.substr(0, dot);
    }
    if (mark && !mark->is_null()) return {origin_, mark->line + 1, mark->column + 1};
    return {origin_};
  }

  static Place flag(const Override& o) { return {override_source(o)}; }

  std::string origin_;
  std::vector<Override> overrides_;
  std::map<std::string, YAML::Mark> marks_;
};

// ---------------------------------------------------------------------------------------------
// Scalars.

std::string shown(const YAML::Node& node) {
  if (node.IsScalar()) return fmt::format("`{}`", node.Scalar());
  if (node.IsSequence()) return "a list";
  if (node.IsMap()) return "a map";
  return "nothing";
}

/// Parses a plain YAML scalar as a finite double, or says why not.
std::optional<std::string> parse_double(const YAML::Node& node, double& out) {
  if (!node.IsScalar()) return fmt::format("{} is not a number", shown(node));
  if (node.Tag() == "!") return fmt::format("{} is a quoted string, not a number", shown(node));
  std::string text = node.Scalar();
  std::string lowered = text;
  std::transform(lowered.begin(), lowered.end(), lowered.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  for (const char* special : {".inf", "+.inf", "-.inf", ".nan", "inf", "-inf", "+inf", "nan",
                              "infinity", "-infinity"}) {
    if (lowered == special) return fmt::format("{} is not finite", shown(node));
  }
  std::string_view view = text;
  if (view.starts_with('+')) view.remove_prefix(1);
  const auto [end, ec] = std::from_chars(view.data(), view.data() + view.size(), out);
  if (ec == std::errc::result_out_of_range) {
    return fmt::format("{} is out of the range of a double", shown(node));
  }
  if (ec != std::errc() || end != view.data() + view.size() || view.empty()) {
    return fmt::format("{} is not a number", shown(node));
  }
  if (!std::isfinite(out)) return fmt::format("{} is not finite", shown(node));
  return std::nullopt;
}

// ---------------------------------------------------------------------------------------------
// The reader: one map node at a key path. Fields are optional unless said otherwise; keys it
// was not asked for are reported by finish().

class Reader {
 public:
  Reader(Context& ctx, const YAML::Node& node, std::string path)
      : ctx_(ctx), node_(node), path_(std::move(path)) {
    if (!node_.IsMap()) {
      ctx_.fail_at(node_.Mark(), path_.empty() ? "(document)" : path_,
                   fmt::format("{} where a map of keys belongs (expected `key: value` lines)",
                               shown(node_)));
    }
    std::map<std::string, int> first_line;
    for (const auto& kv : node_) {
      if (!kv.first.IsScalar()) {
        ctx_.fail_at(kv.first.Mark(), path_, "a key must be a word");
      }
      const std::string key = kv.first.Scalar();
      const auto [it, fresh] = first_line.emplace(key, kv.first.Mark().line + 1);
      if (!fresh) {
        ctx_.fail_at(kv.first.Mark(), child_path(path_, key),
                     fmt::format("duplicate key (first given on line {})", it->second));
      }
      ctx_.remember(child_path(path_, key), kv.second.Mark());
    }
  }

  const std::string& path() const { return path_; }
  Context& context() { return ctx_; }

  /// The node under key, or an invalid node; marks the key as known. (The lookup goes through
  /// a const node: yaml-cpp's non-const operator[] would insert the key.)
  YAML::Node take(const char* key) {
    known_.emplace_back(key);
    return node_[key];
  }

  void doc(const char*, const char*) {}
  void required(const char* key, const char* expected) {
    if (!node_[key]) missing(key, expected);
  }

  [[noreturn]] void missing(const char* key, const char* expected) {
    // A key spelt nearly so is the likelier mistake: it is named first, where it is.
    if (node_.IsMap()) {
      for (const auto& kv : node_) {
        const std::string other = kv.first.Scalar();
        const std::string meant = did_you_mean(other, {key});
        if (other != key && !meant.empty()) {
          ctx_.fail_at(kv.first.Mark(), child_path(path_, other),
                       fmt::format("unknown key{} ({} is missing: expected {})", meant,
                                   child_path(path_, key), expected));
        }
      }
    }
    ctx_.fail_at(node_.Mark(), child_path(path_, key),
                 fmt::format("missing key (expected {})", expected));
  }

  void field(const char* key, double& value, Check check = any_number) {
    const YAML::Node n = take(key);
    if (n) value = read_number(n, child_path(path_, key), check);
  }
  void field(const char* key, std::optional<double>& value, Check check = any_number) {
    const YAML::Node n = take(key);
    if (!n) return;
    if (n.IsNull()) {
      value.reset();
    } else {
      value = read_number(n, child_path(path_, key), check);
    }
  }
  void field(const char* key, std::int64_t& value, Check check = any_number) {
    const YAML::Node n = take(key);
    if (n) value = read_integer(n, child_path(path_, key), check);
  }
  void field(const char* key, int& value, Check check = any_number) {
    const YAML::Node n = take(key);
    if (!n) return;
    const std::string path = child_path(path_, key);
    const std::int64_t v = read_integer(n, path, check);
    if (v > std::numeric_limits<int>::max()) {
      ctx_.fail(path, fmt::format("{} is too large (expected at most {})", v,
                                  std::numeric_limits<int>::max()));
    }
    value = static_cast<int>(v);
  }
  void field(const char* key, std::uint64_t& value, Check = any_number) {
    const YAML::Node n = take(key);
    if (!n) return;
    const std::string path = child_path(path_, key);
    const std::string text = n.IsScalar() ? n.Scalar() : "";
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (!n.IsScalar() || n.Tag() == "!" || ec != std::errc() || end != text.data() + text.size() ||
        text.empty()) {
      ctx_.fail(path, fmt::format("{} is not an integer in [0, 2^64) (expected a seed)", shown(n)));
    }
  }
  void field(const char* key, bool& value, Check = any_number) {
    const YAML::Node n = take(key);
    if (!n) return;
    if (n.IsScalar() && n.Tag() != "!" && (n.Scalar() == "true" || n.Scalar() == "false")) {
      value = n.Scalar() == "true";
      return;
    }
    ctx_.fail(child_path(path_, key), fmt::format("{} is not a boolean (expected true or false)",
                                                  shown(n)));
  }
  void field(const char* key, std::string& value, Check = any_number) {
    const YAML::Node n = take(key);
    if (!n) return;
    if (!n.IsScalar()) {
      ctx_.fail(child_path(path_, key), fmt::format("{} is not text (expected a string)", shown(n)));
    }
    value = n.Scalar();
  }
  template <int N>
  void field(const char* key, Eigen::Matrix<double, N, 1>& value, Check check = any_number) {
    const YAML::Node n = take(key);
    if (n) value = read_vector<N>(n, child_path(path_, key), check);
  }
  void field(const char* key, std::vector<Vec2>& value, Check check = any_number) {
    const YAML::Node n = take(key);
    if (!n) return;
    const std::string path = child_path(path_, key);
    if (!n.IsSequence()) {
      ctx_.fail(path, fmt::format("{} is not a list (expected a list of [x, y] points)", shown(n)));
    }
    value.clear();
    for (std::size_t k = 0; k < n.size(); ++k) {
      const std::string item = fmt::format("{}.{}", path, k);
      ctx_.remember(item, n[k].Mark());
      value.push_back(read_vector<2>(n[k], item, check));
    }
  }
  template <class E>
    requires std::is_enum_v<E>
  void field(const char* key, E& value, Check = any_number) {
    const YAML::Node n = take(key);
    if (!n) return;
    std::vector<std::string> names;
    for (const auto& [name, v] : EnumNames<E>::values) {
      names.emplace_back(name);
      if (n.IsScalar() && n.Scalar() == name) {
        value = v;
        return;
      }
    }
    const std::string word = n.IsScalar() ? n.Scalar() : "";
    ctx_.fail(child_path(path_, key), fmt::format("{} is not a choice here (expected one of {}{})",
                                                  shown(n), join(names), did_you_mean(word, names)));
  }

  /// A law, by name: one of those registered (a flocking law may also be `external`).
  template <class Law>
    requires std::derived_from<Law, LawDeclaration>
  void field(const char* key, const Law*& value, Check = any_number) {
    const YAML::Node n = take(key);
    if (!n) return;
    const std::string word = n.IsScalar() ? n.Scalar() : "";
    if constexpr (std::is_same_v<Law, FlockingLaw>) {
      if (word == external_law().name) {
        value = &external_law();
        return;
      }
    }
    std::vector<std::string> names;
    for (const Law* law : registered_laws<Law>()) {
      if (word == law->name) {
        value = law;
        return;
      }
      names.emplace_back(law->name);
    }
    ctx_.fail(child_path(path_, key), fmt::format("{} is not a choice here (expected one of {}{})",
                                                  shown(n), join(names), did_you_mean(word, names)));
  }

  /// A nested map read by the struct's field list.
  template <class T>
  void section(const char* key, T& value) {
    const YAML::Node n = take(key);
    if (!n) return;
    Reader child(ctx_, n, child_path(path_, key));
    io_fields(child, value);
    child.finish();
  }
  /// A nested map that is there or not: given (even as `{}`), it holds its defaults and what
  /// the map sets.
  template <class T>
  void section(const char* key, std::optional<T>& value) {
    const YAML::Node n = take(key);
    if (!n) return;
    if (n.IsNull()) {
      value.reset();
      return;
    }
    value.emplace();
    Reader child(ctx_, n, child_path(path_, key));
    io_fields(child, *value);
    child.finish();
  }

  /// A list of maps (or of variants with a `type` key).
  template <class T>
  void list(const char* key, std::vector<T>& value, bool required = false) {
    const YAML::Node n = take(key);
    if (!n) {
      if (required) missing(key, "a list; write [] for none");
      return;
    }
    const std::string path = child_path(path_, key);
    if (!n.IsSequence()) {
      ctx_.fail_at(n.Mark(), path, fmt::format("{} is not a list (expected a list of maps)", shown(n)));
    }
    value.assign(n.size(), T{});
    for (std::size_t k = 0; k < n.size(); ++k) {
      Reader item(ctx_, n[k], fmt::format("{}.{}", path, k));
      item.read(value[k]);
      item.finish();
    }
  }

  /// A variant in a nested map, its alternative named by a `type` key.
  template <class... Alts>
  void section(const char* key, std::variant<Alts...>& value, bool required) {
    const YAML::Node n = take(key);
    if (!n) {
      if (required) missing(key, "a map with a `type` key");
      return;
    }
    Reader child(ctx_, n, child_path(path_, key));
    child.read(value);
    child.finish();
  }

  template <class T>
  void read(T& value) { io_fields(*this, value); }

  template <class... Alts>
  void read(std::variant<Alts...>& value) {
    using V = std::variant<Alts...>;
    const YAML::Node n = take("type");
    std::vector<std::string> names(VariantNames<V>::names.begin(), VariantNames<V>::names.end());
    const std::string path = child_path(path_, "type");
    if (!n) missing("type", fmt::format("one of {}", join(names)).c_str());
    const std::string word = n.IsScalar() ? n.Scalar() : "";
    const auto it = std::find(names.begin(), names.end(), word);
    if (it == names.end()) {
      ctx_.fail(path, fmt::format("{} is not a known type (expected one of {}{})", shown(n),
                                  join(names), did_you_mean(word, names)));
    }
    emplace_by_index(value, static_cast<std::size_t>(it - names.begin()),
                     std::index_sequence_for<Alts...>{});
    std::visit([this](auto& alt) { io_fields(*this, alt); }, value);
  }

  /// Reports the first key nobody asked for.
  void finish() {
    for (const auto& kv : node_) {
      const std::string key = kv.first.Scalar();
      if (std::find(known_.begin(), known_.end(), key) != known_.end()) continue;
      ctx_.fail_at(kv.first.Mark(), child_path(path_, key),
                   fmt::format("unknown key (expected one of {}{})", join(known_),
                               did_you_mean(key, known_)));
    }
  }

 private:
  template <class V, std::size_t... I>
  static void emplace_by_index(V& v, std::size_t index, std::index_sequence<I...>) {
    ((index == I ? (void)v.template emplace<I>() : (void)0), ...);
  }

  double read_number(const YAML::Node& n, const std::string& path, Check check) {
    double v = 0.0;
    if (const auto err = parse_double(n, v)) {
      ctx_.fail(path, fmt::format("{} (expected {})", *err, check.expected));
    }
    if (check.ok && !check.ok(v)) {
      ctx_.fail(path, fmt::format("{} is out of range (expected {})", n.Scalar(), check.expected));
    }
    return v;
  }

  std::int64_t read_integer(const YAML::Node& n, const std::string& path, Check check) {
    const char* expected = check.ok ? check.expected : "an integer";
    double v = 0.0;
    if (const auto err = parse_double(n, v)) {
      ctx_.fail(path, fmt::format("{} (expected {})", *err, expected));
    }
    // Integers may be written 1e6; they must be whole and fit in 64 bits.
    if (v != std::floor(v) || std::abs(v) >= 9.2e18) {
      ctx_.fail(path, fmt::format("{} is not an integer (expected {})", n.Scalar(), expected));
    }
    if (check.ok && !check.ok(v)) {
      ctx_.fail(path, fmt::format("{} is out of range (expected {})", n.Scalar(), expected));
    }
    return static_cast<std::int64_t>(v);
  }

  template <int N>
  Eigen::Matrix<double, N, 1> read_vector(const YAML::Node& n, const std::string& path,
                                          Check check) {
    const char* expected = N == 2 ? "a list of 2 numbers [x, y]" : "a list of 3 numbers [x, y, h]";
    if (!n.IsSequence() || n.size() != static_cast<std::size_t>(N)) {
      ctx_.fail_at(n.Mark(), path,
                   fmt::format("{} given (expected {})",
                               n.IsSequence() ? fmt::format("a list of {}", n.size()) : shown(n),
                               expected));
    }
    Eigen::Matrix<double, N, 1> v;
    for (int k = 0; k < N; ++k) {
      v(k) = read_number(n[static_cast<std::size_t>(k)], path, check);
    }
    return v;
  }

  Context& ctx_;
  const YAML::Node node_;
  std::string path_;
  std::vector<std::string> known_;
};

// ---------------------------------------------------------------------------------------------
// The writer: the same field lists, as YAML text. Block style for sections, flow style
// (`{key: value, ...}`) for list items. Numbers in shortest round-trip form.

class Writer {
 public:
  void field(const char* key, double value, Check = any_number) { put(key, number(value)); }
  void field(const char* key, const std::optional<double>& value, Check = any_number) {
    if (value) put(key, number(*value));
  }
  void field(const char* key, std::int64_t value, Check = any_number) { put(key, fmt::format("{}", value)); }
  void field(const char* key, int value, Check = any_number) { put(key, fmt::format("{}", value)); }
  void field(const char* key, std::uint64_t value, Check = any_number) { put(key, fmt::format("{}", value)); }
  void field(const char* key, bool value, Check = any_number) { put(key, value ? "true" : "false"); }
  void field(const char* key, const std::string& value, Check = any_number) { put(key, quoted(value)); }
  template <int N>
  void field(const char* key, const Eigen::Matrix<double, N, 1>& value, Check = any_number) {
    put(key, vector(value));
  }
  void field(const char* key, const std::vector<Vec2>& value, Check = any_number) {
    std::string text = "[";
    for (std::size_t k = 0; k < value.size(); ++k) text += (k ? ", " : "") + vector(value[k]);
    put(key, text + "]");
  }
  template <class E>
    requires std::is_enum_v<E>
  void field(const char* key, E value, Check = any_number) { put(key, enum_name(value)); }
  template <class Law>
    requires std::derived_from<Law, LawDeclaration>
  void field(const char* key, const Law* value, Check = any_number) { put(key, value->name); }

  template <class T>
  void section(const char* key, T& value) {
    open(key);
    io_fields(*this, value);
    indent_ -= 2;
  }
  template <class T>
  void section(const char* key, std::optional<T>& value) {
    if (value) section(key, *value);
  }
  template <class... Alts>
  void section(const char* key, std::variant<Alts...>& value, bool) {
    open(key);
    write(value);
    indent_ -= 2;
  }
  template <class T>
  void list(const char* key, std::vector<T>& value, bool = false) {
    if (value.empty()) {
      put(key, "[]");
      return;
    }
    open(key);
    for (T& item : value) {
      out_ += fmt::format("{:{}}- {{", "", indent_);
      flow_ = true;
      first_ = true;
      write(item);
      flow_ = false;
      out_ += "}\n";
    }
    indent_ -= 2;
  }

  void doc(const char*, const char*) {}
  void required(const char*, const char*) {}

  template <class T>
  void write(T& value) { io_fields(*this, value); }
  template <class... Alts>
  void write(std::variant<Alts...>& value) {
    put("type", VariantNames<std::variant<Alts...>>::names[value.index()]);
    std::visit([this](auto& alt) { io_fields(*this, alt); }, value);
  }

  const std::string& text() const { return out_; }

 private:
  static std::string number(double v) { return fmt::format("{}", v); }
  template <int N>
  static std::string vector(const Eigen::Matrix<double, N, 1>& v) {
    std::string text = "[";
    for (int k = 0; k < N; ++k) text += (k ? ", " : "") + number(v(k));
    return text + "]";
  }
  static std::string quoted(const std::string& s) {
    std::string out = "\"";
    for (const char c : s) {
      switch (c) {
        case '"': out += "\\\""; break;
        case '\\': out += "\\\\"; break;
        case '\n': out += "\\n"; break;
        case '\t': out += "\\t"; break;
        default: out += c;
      }
    }
    return out + "\"";
  }
  void open(const char* key) {
    out_ += fmt::format("{:{}}{}:\n", "", indent_, key);
    indent_ += 2;
  }
  void put(const char* key, const std::string& value) {
    if (flow_) {
      out_ += fmt::format("{}{}: {}", first_ ? "" : ", ", key, value);
      first_ = false;
    } else {
      out_ += fmt::format("{:{}}{}: {}\n", "", indent_, key, value);
    }
  }

  std::string out_;
  int indent_ = 0;
  bool flow_ = false;
  bool first_ = true;
};

// ---------------------------------------------------------------------------------------------
// The checker: the same field lists once more, applying each field's Check to a scenario that
// did not come through the reader (one built in code). Values read from a file were checked
// as they were read, so for them it finds nothing.

class Checker {
 public:
  Checker(const Context& ctx, std::string path) : ctx_(ctx), path_(std::move(path)) {}

  template <class T>
  void field(const char* key, const T& value, Check check = any_number) {
    const std::string path = child_path(path_, key);
    if constexpr (std::is_same_v<T, double> || std::is_same_v<T, int> ||
                  std::is_same_v<T, std::int64_t>) {
      number(path, static_cast<double>(value), check);
    } else if constexpr (std::is_same_v<T, std::optional<double>>) {
      if (value) number(path, *value, check);
    } else if constexpr (std::is_same_v<T, Vec2> || std::is_same_v<T, Vec3>) {
      for (Eigen::Index k = 0; k < value.size(); ++k) number(path, value(k), check);
    } else if constexpr (std::is_same_v<T, std::vector<Vec2>>) {
      for (std::size_t k = 0; k < value.size(); ++k) {
        for (Eigen::Index c = 0; c < 2; ++c) number(fmt::format("{}.{}", path, k), value[k](c), check);
      }
    }
    // Text, booleans, seeds and choices cannot be out of range once they are in a Scenario.
  }
  void doc(const char*, const char*) {}
  void required(const char*, const char*) {}

  template <class T>
  void section(const char* key, T& value) {
    Checker child(ctx_, child_path(path_, key));
    child.write(value);
  }
  template <class T>
  void section(const char* key, std::optional<T>& value) {
    if (value) section(key, *value);
  }
  template <class... Alts>
  void section(const char* key, std::variant<Alts...>& value, bool) {
    Checker child(ctx_, child_path(path_, key));
    child.write(value);
  }
  template <class T>
  void list(const char* key, std::vector<T>& value, bool = false) {
    for (std::size_t k = 0; k < value.size(); ++k) {
      Checker item(ctx_, fmt::format("{}.{}", child_path(path_, key), k));
      item.write(value[k]);
    }
  }

  template <class T>
  void write(T& value) { io_fields(*this, value); }
  template <class... Alts>
  void write(std::variant<Alts...>& value) {
    std::visit([this](auto& alt) { io_fields(*this, alt); }, value);
  }

 private:
  void number(const std::string& path, double v, Check check) const {
    if (!std::isfinite(v)) {
      ctx_.fail(path, fmt::format("{} is not finite (expected {})", v, check.expected));
    }
    if (check.ok && !check.ok(v)) {
      ctx_.fail(path, fmt::format("{} is out of range (expected {})", v, check.expected));
    }
  }

  const Context& ctx_;
  std::string path_;
};

// ---------------------------------------------------------------------------------------------
// The describer: a law's parameter block as `wingflock laws` and the docs list it, from the
// same field list, at its default values.

class Describer {
 public:
  explicit Describer(std::string path) : path_(std::move(path)) {}

  template <class T>
    requires std::is_arithmetic_v<T>
  void field(const char* key, T value, Check check = any_number) {
    rows_.push_back({child_path(path_, key), check.expected, fmt::format("{}", value), "", ""});
  }
  void doc(const char* unit, const char* text) {
    rows_.back().unit = unit;
    rows_.back().doc = text;
  }
  [[nodiscard]] std::vector<LawParameter> rows() && { return std::move(rows_); }

 private:
  std::string path_;
  std::vector<LawParameter> rows_;
};

template <class T>
std::vector<LawParameter> describe(const char* path) {
  T defaults;
  Describer describer(path);
  io_fields(describer, defaults);
  return std::move(describer).rows();
}

// ---------------------------------------------------------------------------------------------
// Field lists: the one place that names the keys of each struct (docs/scenario-format.md
// mirrors them). The checks here are per-field; relations between fields are in validate().

template <class IO>
void io_fields(IO& io, SimulationParams& s) {
  io.field("dt", s.dt, positive);
  io.field("duration", s.duration, positive);
  io.field("integrator", s.integrator);
  io.field("seed", s.seed);
  io.field("max_distance", s.max_distance, positive);
  io.field("grid_skin", s.grid_skin, grid_skin_range);
}

template <class IO>
void io_fields(IO& io, InitialDraw& d) {
  io.field("box_min", d.box_min);
  io.field("box_max", d.box_max);
  io.field("speed_min", d.speed_min, positive);
  io.field("speed_max", d.speed_max, positive);
  io.field("heading_min", d.heading_min);
  io.field("heading_max", d.heading_max);
  io.field("climb_rate", d.climb_rate);
}

template <class IO>
void io_fields(IO& io, SwarmParams& s) {
  io.field("n_uav", s.n_uav, swarm_size);
  io.section("init", s.init);
  io.field("scale_from_n_uav", s.scale_from_n_uav, nonnegative);
}

template <class IO>
void io_fields(IO& io, VehicleParams& v) {
  io.field("tau_v", v.tau_v, positive);
  io.field("tau_psi", v.tau_psi, positive);
  io.field("tau_hd", v.tau_hd, positive);
  io.field("tau_h", v.tau_h, positive);
  io.field("v_min", v.v_min, positive);
  io.field("v_max", v.v_max, positive);
  io.field("n_max", v.n_max, positive);
  io.field("climb_max", v.climb_max, positive);
  io.field("glide_max", v.glide_max, negative);
  io.field("g", v.g, positive);
  io.field("eq16_rate_term", v.eq16_rate_term);
}

/// A law's parameter block as the field lists see it: its declaration and its struct.
struct BlockRef {
  const ParamBlock& declared;
  void* data;
};

// A law's fields, from its declaration (ParamBlock). Each field's unit and meaning (io.doc) are
// what `wingflock laws` and docs/scenario-format.md show.
template <class IO>
void io_fields(IO& io, BlockRef& block) {
  for (const ParamField& f : block.declared.fields) {
    if (f.integer) {
      int value = static_cast<int>(f.get(block.data));
      io.field(f.key, value, f.check);
      f.set(block.data, value);
    } else {
      double value = f.get(block.data);
      io.field(f.key, value, f.check);
      f.set(block.data, value);
    }
    io.doc(f.unit, f.doc);
  }
}

template <class IO>
void io_fields(IO& io, ObstaclePotentialParams& p) {
  io.field("eta", p.eta, positive);
  io.doc("m^4/s^2", "scale eta of the repulsive potential U_o (eq. 11)");
  io.field("rho0", p.rho0, positive);
  io.doc("m", "detection range rho_0: U_o = 0 beyond it (eq. 11)");
  io.field("rho_min", p.rho_min, positive);
  io.doc("m", "U_o continues linearly below this distance, a guard not in the paper (below rho0)");
}

template <class IO>
void io_fields(IO& io, ControlParams& c) {
  io.field("flocking", c.flocking);
  io.field("avoidance", c.avoidance);
  io.field("r", c.r, positive);
  io.field("d", c.d, positive);
  io.field("s_min", c.s_min, positive);
  io.field("leader_saturation", c.leader_saturation, nonnegative);
  // The laws' blocks in param_blocks()' order: the flocking laws', then the avoidance laws'.
  std::size_t k = 0;
  const auto blocks = [&](const auto& laws) {
    for (const auto* law : laws) {
      if (!law->block) continue;
      BlockRef ref{*law->block, law->block->data(c.laws.block(k++))};
      io.section(law->block->section, ref);
    }
  };
  blocks(flocking_laws());
  io.section("potential", c.potential);
  blocks(avoidance_laws());
}

template <class IO>
void io_fields(IO& io, AltitudeStep& s) {
  io.field("t", s.t, nonnegative);
  io.field("h", s.h);
}

template <class IO>
void io_fields(IO& io, PolylineTrajectory& t) {
  io.required("waypoints", "a list of [x, y] points");
  io.field("waypoints", t.waypoints);
  io.field("closed", t.closed);
  io.field("speed", t.speed, positive);
  io.field("altitude", t.altitude);
  io.list("altitude_steps", t.altitude_steps);
}

template <class IO>
void io_fields(IO& io, HarmonicTerm& t) {
  io.field("fn", t.fn);
  io.field("amp", t.amp);
  io.field("omega", t.omega);
  io.field("phase", t.phase);
}

template <class IO>
void io_fields(IO& io, HarmonicAxis& a) {
  io.field("offset", a.offset);
  io.field("rate", a.rate);
  io.list("terms", a.terms);
}

template <class IO>
void io_fields(IO& io, HarmonicTrajectory& t) {
  io.section("x", t.x);
  io.section("y", t.y);
  io.section("h", t.h);
}

template <class IO>
void io_fields(IO& io, Sphere& s) {
  io.field("center", s.center);
  io.field("radius", s.radius, positive);
}

template <class IO>
void io_fields(IO& io, Cylinder& c) {
  io.field("axis", c.axis);
  io.field("radius", c.radius, positive);
  io.field("bottom", c.bottom);
  io.field("top", c.top);
}

template <class IO>
void io_fields(IO& io, MetricsParams& m) {
  io.field("kappa", m.kappa);
  io.field("collision_radius", m.collision_radius, positive);
  io.field("lambda2_max_n", m.lambda2_max_n, nonnegative);
  io.field("lambda2_sparse_every", m.lambda2_sparse_every, nonnegative);
}

template <class IO>
void io_fields(IO& io, OutputParams& o) {
  io.field("states_every", o.states_every, nonnegative);
  io.field("states_max_uav", o.states_max_uav, nonnegative);
}

template <class IO>
void io_fields(IO& io, WindParams& w) {
  io.field("mean", w.mean);
  io.field("turbulence", w.turbulence);
  io.field("altitude", w.altitude, low_altitude);
  io.field("airspeed", w.airspeed, positive);
}

template <class IO>
void io_fields(IO& io, EnvironmentParams& e) {
  io.section("wind", e.wind);
}

template <class IO>
void io_fields(IO& io, FailureEvent& e) {
  io.required("uav", "the UAV's index, 0 .. n_uav - 1");
  io.field("uav", e.uav, nonnegative);
  io.required("t", "when it fails [s]");
  io.field("t", e.t, nonnegative);
  io.required("mode", "silent, frozen or lost");
  io.field("mode", e.mode);
}

template <class IO>
void io_fields(IO& io, RandomFailures& r) {
  io.required("mode", "silent, frozen or lost");
  io.field("mode", r.mode);
  io.required("rate", "failures per UAV and second");
  io.field("rate", r.rate, nonnegative);
}

template <class IO>
void io_fields(IO& io, FailureParams& f) {
  io.list("events", f.events);
  io.list("random", f.random);
}

template <class IO>
void io_fields(IO& io, GpsParams& g) {
  io.field("noise", g.noise, nonnegative);
  io.field("bias", g.bias, nonnegative);
  io.field("bias_time", g.bias_time, positive);
}

template <class IO>
void io_fields(IO& io, CommsParams& c) {
  io.field("period", c.period, nonnegative);
  io.field("delay", c.delay, nonnegative);
  io.field("jitter", c.jitter, nonnegative);
  io.field("timeout", c.timeout, positive);
  io.field("extrapolate", c.extrapolate);
  io.field("loss", c.loss, probability_below_one);
  io.field("loss_model", c.loss_model);
  io.field("loss_exponent", c.loss_exponent, positive);
  io.field("position_noise", c.position_noise, nonnegative);
  io.field("velocity_noise", c.velocity_noise, nonnegative);
  io.section("gps", c.gps);
}

template <class IO>
void io_fields(IO& io, Scenario& s) {
  io.field("name", s.name);
  io.field("description", s.description);
  io.section("simulation", s.simulation);
  io.section("swarm", s.swarm);
  io.section("vehicle", s.vehicle);
  io.section("control", s.control);
  io.section("leader", s.leader, true);
  io.list("obstacles", s.obstacles, true);
  io.section("metrics", s.metrics);
  io.section("comms", s.comms);
  io.section("environment", s.environment);
  io.section("failures", s.failures);
  io.section("output", s.output);
}

// ---------------------------------------------------------------------------------------------
// Relations between fields.

std::string num(double v) { return fmt::format("{}", v); }

/// A character a scenario's name may hold: it names a folder.
bool name_char(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
         c == '_' || c == '-';
}

/// Whether a scenario's name can name a folder as it is: 1 to 64 name_chars, the first not a
/// '.' (so no "..", no hidden folder, no path separator).
bool is_folder_name(std::string_view name) {
  return !name.empty() && name.size() <= 64 && name.front() != '.' &&
         std::all_of(name.begin(), name.end(), name_char);
}

/// A file's stem as a scenario's name: each character no name holds becomes '-'.
std::string safe_name_of(std::string stem) {
  std::replace_if(stem.begin(), stem.end(), [](char c) { return !name_char(c); }, '-');
  stem.erase(0, stem.find_first_not_of('.'));
  if (stem.size() > 64) stem.resize(64);
  return stem.empty() ? "scenario" : stem;
}

void validate(const Scenario& s, const Context& ctx) {
  const VehicleParams& v = s.vehicle;
  const auto require = [&](bool ok, const std::string& path, const std::string& what) {
    if (!ok) ctx.fail(path, what);
  };
  // Each field's own range, by the field lists (a no-op for values read from a file).
  Scenario copy = s;  // the field lists take non-const references
  Checker checker(ctx, "");
  checker.write(copy);

  // A law given in code has no parameters in the file; a file can name it, not give it.
  require((s.control.flocking == &external_law()) == (s.control.external != nullptr),
          "control.flocking",
          s.control.external ? "a law is given in code, so the flocking law must be `external`"
                             : "`external` is a law given in code (from Python: "
                               "wingflock.run(..., flocking=a_function)), and none is given");

  if (s.comms) {
    const CommsParams& cp = *s.comms;
    const double every = cp.period / s.simulation.dt;
    require(std::abs(every - std::round(every)) <= 1e-9 * std::max(1.0, every), "comms.period",
            fmt::format("{} s is not a whole number of steps of simulation.dt = {} s", num(cp.period),
                        num(s.simulation.dt)));
    const double period = std::max(cp.period, s.simulation.dt);
    require(!cp.timeout || *cp.timeout + 1e-9 >= period, "comms.timeout",
            fmt::format("{} s is shorter than the broadcast period, {} s (expected timeout >= period: "
                        "else every neighbour is dropped between two broadcasts)",
                        num(cp.timeout.value_or(0.0)), num(period)));
  }
  if (s.comms || s.failures) {
    const char* block = s.comms ? "comms" : "failures";
    require(s.control.flocking != &external_law(), block,
            fmt::format("a law given in code sees the true states; it cannot yet act on what the links "
                        "deliver (remove the {} block, or use a built-in law)", block));
  }

  if (s.failures) {
    std::vector<std::int64_t> seen;
    for (std::size_t k = 0; k < s.failures->events.size(); ++k) {
      const FailureEvent& e = s.failures->events[k];
      const std::string at = fmt::format("failures.events.{}", k);
      require(e.uav < s.swarm.n_uav, at + ".uav",
              fmt::format("{} is not a UAV of this swarm (expected 0 .. {})", e.uav, s.swarm.n_uav - 1));
      require(e.t <= s.simulation.duration, at + ".t",
              fmt::format("{} s is after the run's end, simulation.duration = {} s", num(e.t),
                          num(s.simulation.duration)));
      require(std::find(seen.begin(), seen.end(), e.uav) == seen.end(), at + ".uav",
              fmt::format("UAV {} fails twice (a UAV fails once)", e.uav));
      seen.push_back(e.uav);
    }
  }

  // The name becomes the name of a folder (runs/<name>-<variant>-seed<N>, reproduce's case
  // folders): a scenario from elsewhere must not choose where files go.
  require(is_folder_name(s.name), "name",
          fmt::format("`{}` is not a name for a folder (expected 1 to 64 letters, digits, '.', "
                      "'_' or '-', not starting with '.'; no '/' or spaces)", s.name));

  require(v.v_min < v.v_max, "vehicle.v_min",
          fmt::format("{} is not below vehicle.v_max = {} (expected v_min < v_max) [m/s]",
                      num(v.v_min), num(v.v_max)));

  // Time grid.
  const SimulationParams& sim = s.simulation;
  const double steps = std::round(sim.duration / sim.dt);
  require(steps >= 1.0 && steps <= 1e9, "simulation.duration",
          fmt::format("{} s is {} steps of dt = {} s (expected 1 to 10^9 steps)",
                      num(sim.duration), num(steps), num(sim.dt)));
  require(std::abs(steps * sim.dt - sim.duration) <= 1e-9 * sim.duration, "simulation.duration",
          fmt::format("{} is not a whole number of steps of simulation.dt = {} (expected a "
                      "multiple of dt)", num(sim.duration), num(sim.dt)));

  // Initial draw.
  const InitialDraw& init = s.swarm.init;
  for (int k = 0; k < 3; ++k) {
    require(init.box_min(k) <= init.box_max(k), "swarm.init.box_min",
            fmt::format("component {} = {} exceeds swarm.init.box_max's {} (expected box_min <= "
                        "box_max)", k, num(init.box_min(k)), num(init.box_max(k))));
  }
  require(init.speed_min <= init.speed_max, "swarm.init.speed_min",
          fmt::format("{} exceeds swarm.init.speed_max = {} (expected speed_min <= speed_max)",
                      num(init.speed_min), num(init.speed_max)));
  require(init.speed_min >= v.v_min, "swarm.init.speed_min",
          fmt::format("{} is below vehicle.v_min = {} (expected initial speeds within "
                      "[vehicle.v_min, vehicle.v_max]) [m/s]", num(init.speed_min), num(v.v_min)));
  require(init.speed_max <= v.v_max, "swarm.init.speed_max",
          fmt::format("{} exceeds vehicle.v_max = {} (expected initial speeds within "
                      "[vehicle.v_min, vehicle.v_max]) [m/s]", num(init.speed_max), num(v.v_max)));
  require(init.heading_min <= init.heading_max, "swarm.init.heading_min",
          fmt::format("{} exceeds swarm.init.heading_max = {} (expected heading_min <= "
                      "heading_max) [rad]", num(init.heading_min), num(init.heading_max)));
  require(init.climb_rate >= v.glide_max && init.climb_rate <= v.climb_max,
          "swarm.init.climb_rate",
          fmt::format("{} leaves the climb band (expected within [vehicle.glide_max, "
                      "vehicle.climb_max] = [{}, {}] m/s)", num(init.climb_rate),
                      num(v.glide_max), num(v.climb_max)));

  // Control.
  const ControlParams& c = s.control;
  require(c.d < c.r, "control.d",
          fmt::format("{} is not below control.r = {} (expected d < r) [m]", num(c.d), num(c.r)));
  require(c.s_min < c.d, "control.s_min",
          fmt::format("{} is not below control.d = {} (expected s_min < d) [m]", num(c.s_min),
                      num(c.d)));
  // Each law's relations between its fields.
  for (std::size_t k = 0; k < param_blocks().size(); ++k) {
    const ParamBlock& block = *param_blocks()[k];
    if (!block.relations) continue;
    // Through the checker's copy: a block's data is reached through its non-const any.
    const BlockProblem problem = block.relations(block.data(copy.control.laws.block(k)));
    if (problem.key) ctx.fail(fmt::format("control.{}.{}", block.section, problem.key), problem.what);
  }
  require(c.potential.rho_min < c.potential.rho0, "control.potential.rho_min",
          fmt::format("{} is not below control.potential.rho0 = {} (expected rho_min < rho0) [m]",
                      num(c.potential.rho_min), num(c.potential.rho0)));
  require(s.metrics.collision_radius <= c.r, "metrics.collision_radius",
          fmt::format("{} exceeds control.r = {} (expected collision_radius <= r) [m]",
                      num(s.metrics.collision_radius), num(c.r)));

  // Leader.
  if (const auto* poly = std::get_if<PolylineTrajectory>(&s.leader)) {
    require(poly->waypoints.size() >= 2, "leader.waypoints",
            fmt::format("{} waypoint(s) given (expected at least 2)", poly->waypoints.size()));
    const std::size_t n = poly->waypoints.size();
    const std::size_t legs = poly->closed ? n : n - 1;
    for (std::size_t k = 0; k < legs; ++k) {
      const Vec2& a = poly->waypoints[k];
      const Vec2& b = poly->waypoints[(k + 1) % n];
      require(a != b, fmt::format("leader.waypoints.{}", (k + 1) % n),
              fmt::format("repeats the waypoint before it: leg {} has zero length (expected "
                          "distinct consecutive waypoints{})", k,
                          poly->closed ? "; a closed polyline returns to its first point by "
                                         "itself" : ""));
    }
    for (std::size_t k = 0; k + 1 < poly->altitude_steps.size(); ++k) {
      require(poly->altitude_steps[k].t < poly->altitude_steps[k + 1].t,
              fmt::format("leader.altitude_steps.{}.t", k + 1),
              fmt::format("{} is not after the step before it at t = {} (expected steps in "
                          "increasing time)", num(poly->altitude_steps[k + 1].t),
                          num(poly->altitude_steps[k].t)));
    }
  }

  // Obstacles, and the leader's start outside them.
  for (std::size_t k = 0; k < s.obstacles.size(); ++k) {
    if (const auto* cyl = std::get_if<Cylinder>(&s.obstacles[k])) {
      require(!cyl->bottom || !cyl->top || *cyl->bottom < *cyl->top,
              fmt::format("obstacles.{}.bottom", k),
              fmt::format("{} is not below obstacles.{}.top = {} (expected bottom < top) [m]",
                          num(cyl->bottom.value_or(0.0)), k, num(cyl->top.value_or(0.0))));
    }
  }
  const LeaderSample start = sample_leader(s.leader, 0.0);
  for (std::size_t k = 0; k < s.obstacles.size(); ++k) {
    const double rho = surface_distance(s.obstacles[k], start.q).rho;
    require(rho > 0.0, "leader",
            fmt::format("the leader starts at [{}, {}, {}], inside obstacles.{} (expected a start "
                        "outside every obstacle)", num(start.q.x()), num(start.q.y()),
                        num(start.q.z()), k));
  }
}

// ---------------------------------------------------------------------------------------------
// Overrides.

std::vector<std::string> split_path(const std::string& path) {
  std::vector<std::string> parts;
  std::stringstream stream(path);
  std::string part;
  while (std::getline(stream, part, '.')) parts.push_back(part);
  return parts;
}

void apply_override(YAML::Node root, const Override& o) {
  const auto fail = [&o](const std::string& path, const std::string& what) {
    throw ScenarioError(override_source(o), 0, 0, path, what);
  };
  YAML::Node value;
  if (o.value.find('\0') != std::string::npos) fail(o.path, "the value holds a NUL byte");
  try {
    value = YAML::Load(o.value);
  } catch (const YAML::Exception& e) {
    fail(o.path, fmt::format("the value is not valid YAML: {}", e.msg));
  }
  const std::vector<std::string> parts = split_path(o.path);
  YAML::Node node = root;
  std::string walked;
  for (std::size_t k = 0; k < parts.size(); ++k) {
    const std::string& part = parts[k];
    if (part.empty()) fail(o.path, "empty key in the path (expected key.path=value)");
    const bool last = k + 1 == parts.size();
    if (node.IsSequence()) {
      std::size_t index = 0;
      const auto [end, ec] = std::from_chars(part.data(), part.data() + part.size(), index);
      if (ec != std::errc() || end != part.data() + part.size() || index >= node.size()) {
        fail(child_path(walked, part),
                 fmt::format("`{}` is not an index of the list {} (it has {} items)", part,
                             walked, node.size()));
      }
      if (last) {
        node[index] = value;
        return;
      }
      YAML::Node next = node[index];
      node.reset(next);
    } else {
      if (!node.IsMap() && !node.IsNull()) {
        fail(walked, fmt::format("holds {}, not a map, so it has no key `{}`", shown(node),
                                     part));
      }
      if (last) {
        node[part] = value;
        return;
      }
      // A section the file leaves out is created, so --set can fill in any default.
      if (!node[part] || node[part].IsNull()) node[part] = YAML::Node(YAML::NodeType::Map);
      YAML::Node next = node[part];
      node.reset(next);
    }
    walked = child_path(walked, part);
  }
}

Scenario load(const YAML::Node& root, Context& ctx, const std::string& default_name) {
  if (!root || root.IsNull()) {
    ctx.fail_at(root.Mark(), "(document)",
                "the scenario is empty (expected a map of scenario keys, see "
                "docs/scenario-format.md)");
  }
  Scenario s;
  s.name = default_name;
  Reader reader(ctx, root, "");
  io_fields(reader, s);
  reader.finish();
  if (s.swarm.scale_from_n_uav > 0 && s.swarm.n_uav >= 1) {
    scale_geometry(s, std::sqrt(static_cast<double>(s.swarm.n_uav) /
                                static_cast<double>(s.swarm.scale_from_n_uav)));
    s.swarm.scale_from_n_uav = 0;  // the resolved scenario holds the scaled geometry
  }
  validate(s, ctx);
  return s;
}

/// Scenario files are small; anything larger is not one (and would only cost memory).
constexpr std::size_t max_scenario_bytes = 16u << 20;

/// Rejects what is not a YAML text before the parser sees it: too large, or binary.
void check_text(std::string_view text, const std::string& origin) {
  if (text.size() > max_scenario_bytes) {
    throw ScenarioError(origin, 0, 0, "",
                        fmt::format("{} bytes is too large for a scenario (expected at most {} MiB)",
                                    text.size(), max_scenario_bytes >> 20));
  }
  const std::size_t nul = text.find('\0');
  if (nul != std::string_view::npos) {
    throw ScenarioError(origin, 0, 0, "",
                        fmt::format("a NUL byte at offset {}: this is not a text file (expected "
                                    "a YAML scenario)", nul));
  }
}

Scenario load_with_overrides(const std::string& text, const std::string& origin,
                             const std::vector<Override>& overrides,
                             const std::string& default_name) {
  check_text(text, origin);
  Context ctx(origin, overrides);
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::DeepRecursion& e) {
    throw ScenarioError(origin, e.mark.line + 1, e.mark.column + 1, "",
                        fmt::format("syntax error: nested {} levels deep, past the parser's "
                                    "limit (expected a scenario, a few levels deep)", e.depth()));
  } catch (const YAML::ParserException& e) {
    throw ScenarioError(origin, e.mark.line + 1, e.mark.column + 1, "", "syntax error: " + e.msg);
  }
  if (!overrides.empty()) {
    if (!root || root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
    for (const Override& o : overrides) apply_override(root, o);
  }
  return load(root, ctx, default_name);
}

}  // namespace

ScenarioError::ScenarioError(std::string source_, std::int64_t line_, std::int64_t column_,
                             std::string key_, std::string problem_)
    : std::runtime_error(fmt::format("{}{}{}{}{}",
                                     source_,
                                     line_ > 0 ? fmt::format(":{}:{}", line_, column_) : "",
                                     source_.empty() ? "" : ": ",
                                     key_.empty() ? "" : key_ + ": ", problem_)),
      source(std::move(source_)), line(line_), column(column_), key(std::move(key_)),
      problem(std::move(problem_)) {}

std::vector<Override> method_overrides(std::string_view method) {
  if (method == "normal") return {{"control.flocking", "normal"}, {"control.avoidance", "apf"}};
  if (method == "proposed") {
    return {{"control.flocking", "altitude-consensus"}, {"control.avoidance", "lm-apf"}};
  }
  throw ScenarioError("method", 0, 0, "",
                      fmt::format("`{}` is not one of normal, proposed{}", method,
                                  did_you_mean(method, {"normal", "proposed"})));
}

Override parse_override(std::string_view text) {
  const std::size_t eq = text.find('=');
  if (eq == std::string_view::npos || eq == 0) {
    throw ScenarioError(fmt::format("--set {}", text), 0, 0, "", "expected key.path=value");
  }
  return {std::string(text.substr(0, eq)), std::string(text.substr(eq + 1))};
}

Scenario load_scenario_text(std::string_view yaml, const std::string& origin,
                            const std::vector<Override>& overrides) {
  return load_with_overrides(std::string(yaml), origin, overrides, Scenario{}.name);
}

Scenario load_scenario_file(const std::filesystem::path& path,
                            const std::vector<Override>& overrides) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw ScenarioFileError(path.string(), 0, 0, "", "is a folder (expected a scenario file)");
  }
  const auto size = std::filesystem::file_size(path, ec);
  if (!ec && size > max_scenario_bytes) {
    throw ScenarioError(path.string(), 0, 0, "",
                        fmt::format("{} bytes is too large for a scenario (expected at most {} MiB)",
                                    size, max_scenario_bytes >> 20));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw ScenarioFileError(path.string(), 0, 0, "",
                            fmt::format("cannot read the file: {}",
                                        std::filesystem::exists(path, ec) ? "permission denied"
                                                                          : "no such file"));
  }
  std::stringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw ScenarioFileError(path.string(), 0, 0, "", "cannot read the file");
  return load_with_overrides(buffer.str(), path.string(), overrides, safe_name_of(path.stem().string()));
}

void validate_scenario(const Scenario& scenario) { validate(scenario, Context("", {})); }

bool is_safe_name(std::string_view name) { return is_folder_name(name); }

std::string to_yaml(const Scenario& scenario) {
  Writer writer;
  Scenario copy = scenario;  // the field lists take non-const references
  io_fields(writer, copy);
  return "# wingflock resolved scenario (every key; see docs/scenario-format.md)\n" +
         writer.text();
}

const std::vector<LawInfo>& laws() {
  static const std::vector<LawInfo> all = [] {
    const auto describe_block = [](const ParamBlock& block) {
      std::any defaults = block.defaults();
      BlockRef ref{block, block.data(defaults)};
      Describer describer(fmt::format("control.{}", block.section));
      io_fields(describer, ref);
      return std::move(describer).rows();
    };
    // What a law may read besides its own block: the shared potential, or another's keys.
    std::vector<LawParameter> every = describe<ObstaclePotentialParams>("control.potential");
    for (const ParamBlock* block : param_blocks()) {
      for (LawParameter& p : describe_block(*block)) every.push_back(std::move(p));
    }
    const auto info = [&](const LawDeclaration& law, LawKind kind) {
      LawInfo out{law.name, kind, law.summary, {}};
      if (law.block) out.parameters = describe_block(*law.block);
      for (const std::string_view also : law.also) {
        for (const LawParameter& p : every) {
          if (p.key == also || (p.key.starts_with(also) && p.key[also.size()] == '.')) {
            out.parameters.push_back(p);
          }
        }
      }
      return out;
    };
    std::vector<LawInfo> v;
    for (const FlockingLaw* law : flocking_laws()) v.push_back(info(*law, LawKind::flocking));
    for (const AvoidanceLaw* law : avoidance_laws()) v.push_back(info(*law, LawKind::avoidance));
    return v;
  }();
  return all;
}

std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

}  // namespace wingflock
