#pragma once
/// What a law declares of its parameters, and where a scenario keeps them: a law's parameter
/// block is a struct of numbers with a field list (key, values, unit, meaning), from which the
/// loader reads and checks it, the writer writes it back, and `wingflock laws` and
/// docs/scenario-format.md list it (docs/laws.md: adding a law).

#include <any>
#include <cstddef>
#include <span>
#include <string>
#include <type_traits>
#include <typeinfo>
#include <vector>

namespace wingflock {

/// The values a number takes, and how a message names them.
struct Check {
  bool (*ok)(double) = nullptr;  ///< null: any finite number
  const char* expected = "a finite number";
};

/// The checks the laws' parameters use.
namespace checks {
inline constexpr Check any_number{};
inline constexpr Check positive{[](double x) { return x > 0.0; }, "a number > 0"};
inline constexpr Check nonnegative{[](double x) { return x >= 0.0; }, "a number >= 0"};
inline constexpr Check open_unit{[](double x) { return x > 0.0 && x < 1.0; }, "a number in (0, 1)"};
inline constexpr Check at_least_one{[](double x) { return x >= 1.0; }, "an integer >= 1"};
}  // namespace checks

/// One parameter of a block, its member reached through get and set.
struct ParamField {
  const char* key;   ///< under the block's section, e.g. "c1"
  Check check;
  const char* unit;  ///< e.g. "1/s"; "" for none
  const char* doc;   ///< what it does
  bool integer;      ///< an int member: read as an integer
  double (*get)(const void* block);
  void (*set)(void* block, double value);
};

namespace detail {
template <class M>
struct MemberOf;
template <class Block, class Value>
struct MemberOf<Value Block::*> {
  using block = Block;
  using value = Value;
};
}  // namespace detail

/// The field of `member` (a double or int member of the block's struct).
template <auto member>
constexpr ParamField param(const char* key, Check check, const char* unit, const char* doc) {
  using M = detail::MemberOf<decltype(member)>;
  using Block = typename M::block;
  using Value = typename M::value;
  static_assert(std::is_same_v<Value, double> || std::is_same_v<Value, int>);
  return {key, check, unit, doc, std::is_integral_v<Value>,
          [](const void* b) { return static_cast<double>(static_cast<const Block*>(b)->*member); },
          [](void* b, double v) { static_cast<Block*>(b)->*member = static_cast<Value>(v); }};
}

/// What is wrong with a block's values taken together: the key at fault and why, or nothing
/// (key null).
struct BlockProblem {
  const char* key = nullptr;
  std::string what;
};

/// A law's parameters: the struct, its section under `control`, and its fields in file order.
struct ParamBlock {
  const char* section;                  ///< e.g. "normal": the keys control.normal.*
  const std::type_info* type;           ///< the struct
  std::any (*defaults)();               ///< the struct at its defaults
  void* (*data)(std::any& block);       ///< the struct a block of this type holds
  std::span<const ParamField> fields;
  /// The relations between fields that a field's own check cannot see; null: none.
  BlockProblem (*relations)(const void* block);
};

/// The block of struct P (its default member values are the defaults), with the relations
/// between its fields that `relations` checks, if any.
template <class P, BlockProblem (*relations)(const P&) = nullptr>
constexpr ParamBlock param_block(const char* section, std::span<const ParamField> fields) {
  static_assert(std::is_trivially_copyable_v<P>);
  BlockProblem (*related)(const void*) = nullptr;
  if constexpr (relations != nullptr) {
    related = [](const void* block) { return relations(*static_cast<const P*>(block)); };
  }
  return {section, &typeid(P), [] { return std::any(P{}); },
          [](std::any& block) -> void* { return std::any_cast<P>(&block); }, fields, related};
}

/// Every law's parameter block, in the order a scenario file lists them.
[[nodiscard]] std::span<const ParamBlock* const> param_blocks();

/// Every registered law's parameters, by block (param_blocks()), at their defaults until set.
class LawParams {
 public:
  LawParams();

  /// The block of struct P; P must be a registered law's (std::bad_any_cast otherwise).
  template <class P>
  [[nodiscard]] const P& get() const {
    return *std::any_cast<P>(&blocks_[index<P>()]);
  }
  template <class P>
  [[nodiscard]] P& get() {
    return *std::any_cast<P>(&blocks_[index<P>()]);
  }

  /// Block k of param_blocks(), type-erased for the field lists.
  [[nodiscard]] std::any& block(std::size_t k) { return blocks_[k]; }

 private:
  /// Out of line and cold: found once a type, its search kept out of the laws' loops.
  [[nodiscard, gnu::noinline, gnu::cold]] static std::size_t index_of(const std::type_info& type);
  template <class P>
  static std::size_t index() {
    static const std::size_t k = index_of(typeid(P));
    return k;
  }

  std::vector<std::any> blocks_;
};

}  // namespace wingflock
