// The scenario parser's YAML reading layer (private to src/scenario/): `Context` (the file name,
// the applied `--set` overrides and typed scalar readers that throw ScenarioError naming file,
// line and dotted key) and `MapReader` (one mapping: duplicate and unknown keys, required and
// optional entries). Every node is looked up by iterating its mapping once, never with
// yaml-cpp's operator[] on a missing key, so no zombie node or InvalidNode exception can slip
// through.
#pragma once

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include "swarmpc/common/text.h"
#include "swarmpc/common/types.h"
#include "swarmpc/scenario/scenario_parser.h"

namespace swarmpc::internal {

/// File name reported for errors that come from a `--set` override.
constexpr const char* kOverrideFile = "--set";

std::string FormatWhat(const std::string& file, int line, const std::string& key,
                       const std::string& message);
/// "parent.name" (or "name" at the top).
std::string ChildKey(const std::string& parent, std::string_view name);
/// "parent[index]".
std::string ItemKey(const std::string& parent, std::size_t index);
/// A number as the user would write it.
std::string Num(double value);
std::string VecStr(const Vec3& v);
std::string Join(const std::vector<std::string>& items);
/// 1-based line of a mark or node; 0 when unknown.
int LineOf(const YAML::Mark& mark);
int LineOf(const YAML::Node& node);
/// Whether a scalar was written in quotes.
bool IsQuoted(const YAML::Node& node);
/// How a node is named in error messages ("a list", "the string \"x\"").
std::string Describe(const YAML::Node& node);
/// Parses a YAML 1.2 core-schema float or integer; nullopt when `text` is not a number.
/// ".inf"/".nan" and C spellings ("inf", "nan") parse to non-finite values; out-of-range
/// magnitudes parse to ±infinity.
std::optional<double> ParseNumber(std::string_view text);
/// Whether `key` is `prefix` or lies under it ("a.b" under "a", "a[0]" under "a").
bool IsSameOrUnder(const std::string& key, const std::string& prefix);
/// Letters, digits, '_', '-', '.'; not empty.
/// Letters, digits, '_', '-' and '.', not starting with '.'.
bool IsValidName(const std::string& name);

enum class Range { kAny, kPositive, kNonNegative };

/// A `--set` override after it was applied: the dotted key in error-message form
/// ("agents[0].goal") and the text the user wrote.
struct AppliedOverride {
  std::string key;
  std::string text;
};

/// The file being parsed and typed readers for its scalars.
class Context {
 public:
  Context(std::string file, std::vector<AppliedOverride> overrides)
      : file_(std::move(file)), overrides_(std::move(overrides)) {}

  const std::string& file() const { return file_; }
  /// Whether `key` was written (or lies under a key written) by a `--set` override.
  bool FromOverride(const std::string& key) const {
    return std::any_of(overrides_.begin(), overrides_.end(),
                       [&](const AppliedOverride& o) { return IsSameOrUnder(key, o.key); });
  }

  /// Throws ScenarioError at `node`'s line. Errors at or under a key written by a `--set`
  /// override name the file "--set" (line 0) and quote the override; errors about a node that
  /// contains an overridden key keep the file and line and mention the override.
  [[noreturn]] void Fail(const YAML::Node& node, const std::string& key,
                         const std::string& message) const {
    FailAtLine(LineOf(node), key, message);
  }
  [[noreturn]] void FailAtLine(int line, const std::string& key, const std::string& message) const {
    for (auto it = overrides_.rbegin(); it != overrides_.rend(); ++it) {
      if (IsSameOrUnder(key, it->key)) {
        throw ScenarioError(kOverrideFile, 0, key, message + " (from --set " + it->text + ")");
      }
    }
    for (auto it = overrides_.rbegin(); it != overrides_.rend(); ++it) {
      if (!key.empty() && IsSameOrUnder(it->key, key)) {
        throw ScenarioError(file_, line, key, message + " (after --set " + it->text + ")");
      }
    }
    throw ScenarioError(file_, line, key, message);
  }

  double Number(const YAML::Node& node, const std::string& key, Range range = Range::kAny) const {
    std::optional<double> value;
    if (node.IsScalar() && !IsQuoted(node)) value = ParseNumber(node.Scalar());
    if (!value) {
      std::string hint;
      if (node.IsScalar() && IsQuoted(node) && ParseNumber(node.Scalar())) {
        hint = " (write numbers without quotes)";
      }
      Fail(node, key, "expected a number, got " + Describe(node) + hint);
    }
    if (!std::isfinite(*value)) Fail(node, key, "must be a finite number, got " + node.Scalar());
    if (range == Range::kPositive && !(*value > 0.0)) {
      Fail(node, key, "must be > 0, got " + Num(*value));
    }
    if (range == Range::kNonNegative && !(*value >= 0.0)) {
      Fail(node, key, "must be >= 0, got " + Num(*value));
    }
    return *value;
  }

  long long Integer(const YAML::Node& node, const std::string& key) const {
    if (node.IsScalar() && !IsQuoted(node)) {
      std::string_view text = node.Scalar();
      if (!text.empty() && text.front() == '+') text.remove_prefix(1);
      long long value = 0;
      const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
      if (ec == std::errc() && end == text.data() + text.size()) return value;
      if (ec == std::errc::result_out_of_range) Fail(node, key, "integer out of range");
    }
    Fail(node, key, "expected an integer, got " + Describe(node));
  }

  std::uint64_t Unsigned(const YAML::Node& node, const std::string& key) const {
    if (node.IsScalar() && !IsQuoted(node)) {
      std::string_view text = node.Scalar();
      if (!text.empty() && text.front() == '+') text.remove_prefix(1);
      std::uint64_t value = 0;
      const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
      if (ec == std::errc() && end == text.data() + text.size()) return value;
      if (ec == std::errc::result_out_of_range) Fail(node, key, "integer out of range");
    }
    Fail(node, key, "expected a non-negative integer, got " + Describe(node));
  }

  bool Bool(const YAML::Node& node, const std::string& key) const {
    if (node.IsScalar() && !IsQuoted(node)) {
      const std::string& text = node.Scalar();
      if (text == "true" || text == "True" || text == "TRUE") return true;
      if (text == "false" || text == "False" || text == "FALSE") return false;
    }
    Fail(node, key, "expected true or false, got " + Describe(node));
  }

  /// Any scalar, quoted or not.
  std::string String(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) Fail(node, key, "expected a string, got " + Describe(node));
    return node.Scalar();
  }

  /// A name: letters, digits, '_', '-', '.'; used in file names and reports.
  std::string Name(const YAML::Node& node, const std::string& key) const {
    std::string name = String(node, key);
    if (!IsValidName(name)) {
      Fail(node, key,
           "invalid name \"" + name +
               "\": use letters, digits, '_', '-' and '.' only, not starting with '.'");
    }
    return name;
  }

  const YAML::Node& List(const YAML::Node& node, const std::string& key,
                         const std::string& of) const {
    if (!node.IsSequence()) Fail(node, key, "expected a list of " + of + ", got " + Describe(node));
    return node;
  }

  template <int N>
  Eigen::Matrix<double, N, 1> Vector(const YAML::Node& node, const std::string& key,
                                     Range range = Range::kAny) const {
    const std::string what = "a list of " + std::to_string(N) + " numbers";
    if (!node.IsSequence()) Fail(node, key, "expected " + what + ", got " + Describe(node));
    if (node.size() != N) {
      Fail(node, key, "expected " + what + ", got " + std::to_string(node.size()) + " items");
    }
    Eigen::Matrix<double, N, 1> out;
    int i = 0;
    for (const auto& item : node) {
      out[i] = Number(item, ItemKey(key, static_cast<std::size_t>(i)), range);
      ++i;
    }
    return out;
  }

 private:
  std::string file_;
  std::vector<AppliedOverride> overrides_;
};

/// One YAML mapping: its entries in order, with duplicate keys rejected up front.
class MapReader {
 public:
  MapReader(const Context& ctx, const YAML::Node& node, std::string key,
            const std::string& expected = "a mapping")
      : ctx_(ctx), node_(node), key_(std::move(key)) {
    if (!node.IsMap()) ctx.Fail(node, key_, "expected " + expected + ", got " + Describe(node));
    for (const auto& entry : node) {
      const YAML::Node& name_node = entry.first;
      if (!name_node.IsScalar()) {
        ctx.Fail(name_node, key_, "keys must be plain names, got " + Describe(name_node));
      }
      const std::string name = name_node.Scalar();
      if (Find(name)) ctx.Fail(name_node, Key(name), "duplicate key");
      entries_.push_back({name, name_node, entry.second});
    }
  }

  /// Drops the file's entries not in `allowed` (those written by a `--set` override stay, for
  /// `Allow` to reject) and returns their keys.
  std::vector<std::string> DropFileKeysNotIn(const std::vector<std::string>& allowed) {
    std::vector<std::string> dropped;
    // Copies into a new vector, never assigns an Entry: assigning a YAML::Node writes into the
    // node it refers to (std::erase_if's moves overwrote the document's other keys, e.g. a
    // `risk:` mapping with an override's value).
    std::vector<Entry> kept;
    kept.reserve(entries_.size());
    for (const Entry& entry : entries_) {
      const std::string key = Key(entry.name);
      if (std::find(allowed.begin(), allowed.end(), entry.name) != allowed.end() ||
          ctx_.FromOverride(key)) {
        kept.push_back(entry);
      } else {
        dropped.push_back(ctx_.file() + ":" + std::to_string(LineOf(entry.name_node)) + ": " + key);
      }
    }
    entries_.swap(kept);
    return dropped;
  }

  /// Rejects every key not in `allowed`; `hint` is appended to the message.
  void Allow(const std::vector<std::string>& allowed, const std::string& hint = "") const {
    for (const Entry& entry : entries_) {
      if (std::find(allowed.begin(), allowed.end(), entry.name) != allowed.end()) continue;
      std::string message = "unknown key";
      std::string best;
      int best_distance = 3;
      for (const std::string& candidate : allowed) {
        const int distance = EditDistance(entry.name, candidate);
        if (distance < best_distance) {
          best_distance = distance;
          best = candidate;
        }
      }
      if (!best.empty()) message += " (did you mean '" + best + "'?)";
      message += "; allowed here: " + Join(allowed) + hint;
      ctx_.Fail(entry.name_node, Key(entry.name), message);
    }
  }

  const YAML::Node* Find(std::string_view name) const {
    for (const Entry& entry : entries_) {
      if (entry.name == name) return &entry.value;
    }
    return nullptr;
  }
  bool Has(std::string_view name) const { return Find(name) != nullptr; }
  /// A required entry (ScenarioError "missing required key" at the mapping's line).
  const YAML::Node& Get(std::string_view name) const {
    const YAML::Node* value = Find(name);
    if (!value) ctx_.Fail(node_, Key(name), "missing required key");
    return *value;
  }
  std::string Key(std::string_view name) const { return ChildKey(key_, name); }
  const std::string& key() const { return key_; }
  const YAML::Node& node() const { return node_; }
  std::size_t size() const { return entries_.size(); }
  const std::string& first_name() const { return entries_.front().name; }

  // Optional entries: `out` keeps its default when the key is absent.
  void Read(std::string_view name, double* out, Range range = Range::kAny) const {
    if (const YAML::Node* value = Find(name)) *out = ctx_.Number(*value, Key(name), range);
  }
  void Read(std::string_view name, bool* out) const {
    if (const YAML::Node* value = Find(name)) *out = ctx_.Bool(*value, Key(name));
  }
  void Read(std::string_view name, std::string* out) const {
    if (const YAML::Node* value = Find(name)) *out = ctx_.String(*value, Key(name));
  }
  template <int N>
  void Read(std::string_view name, Eigen::Matrix<double, N, 1>* out,
            Range range = Range::kAny) const {
    if (const YAML::Node* value = Find(name)) *out = ctx_.Vector<N>(*value, Key(name), range);
  }

 private:
  struct Entry {
    std::string name;
    YAML::Node name_node;
    YAML::Node value;
  };
  const Context& ctx_;
  YAML::Node node_;
  std::string key_;
  std::vector<Entry> entries_;
};

}  // namespace swarmpc::internal
