#include "yaml_reader.h"

#include <sstream>

namespace swarmpc::internal {

std::string FormatWhat(const std::string& file, int line, const std::string& key,
                       const std::string& message) {
  std::string out = file;
  if (line > 0) {
    out += ':';  // (not ":" + …: GCC 12 warns falsely with -Wrestrict once this is inlined)
    out += std::to_string(line);
  }
  out += ": ";
  if (!key.empty()) out += key + ": ";
  return out + message;
}

std::string ChildKey(const std::string& parent, std::string_view name) {
  return parent.empty() ? std::string(name) : parent + "." + std::string(name);
}

std::string ItemKey(const std::string& parent, std::size_t index) {
  return parent + "[" + std::to_string(index) + "]";
}

std::string Num(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

std::string VecStr(const Vec3& v) {
  std::ostringstream out;  // (not "[" + …: GCC 12 warns falsely with -Wrestrict)
  out << '[' << Num(v.x()) << ", " << Num(v.y()) << ", " << Num(v.z()) << ']';
  return out.str();
}

std::string Join(const std::vector<std::string>& items) {
  std::string out;
  for (const std::string& item : items) out += (out.empty() ? "" : ", ") + item;
  return out;
}

int LineOf(const YAML::Mark& mark) { return mark.line >= 0 ? mark.line + 1 : 0; }

int LineOf(const YAML::Node& node) { return node.IsDefined() ? LineOf(node.Mark()) : 0; }

bool IsQuoted(const YAML::Node& node) {
  return node.Tag() == "!" || node.Tag() == "tag:yaml.org,2002:str";
}

std::string Describe(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Null:
      return "nothing (null)";
    case YAML::NodeType::Sequence:
      return "a list";
    case YAML::NodeType::Map:
      return "a mapping";
    case YAML::NodeType::Scalar: {
      std::string text = node.Scalar();
      if (text.size() > 40) text = text.substr(0, 37) + "...";
      return (IsQuoted(node) ? "the string \"" : "\"") + text + "\"";
    }
    case YAML::NodeType::Undefined:
      break;
  }
  return "nothing";
}

/// Parses a YAML 1.2 core-schema float or integer; nullopt when `text` is not a number.
/// ".inf"/".nan" and C spellings ("inf", "nan") parse to non-finite values; out-of-range
/// magnitudes parse to ±infinity.
std::optional<double> ParseNumber(std::string_view text) {
  std::string_view body = text;
  bool negative = false;
  if (!body.empty() && (body.front() == '+' || body.front() == '-')) {
    negative = body.front() == '-';
    body.remove_prefix(1);
  }
  if (body == ".inf" || body == ".Inf" || body == ".INF") {
    return negative ? -HUGE_VAL : HUGE_VAL;
  }
  if (body == ".nan" || body == ".NaN" || body == ".NAN") return std::nan("");
  if (body.empty() || body.front() == '+' || body.front() == '-') return std::nullopt;
  double value = 0.0;
  const auto [end, ec] = std::from_chars(body.data(), body.data() + body.size(), value);
  if (end != body.data() + body.size()) return std::nullopt;
  if (ec == std::errc::result_out_of_range) {
    value = HUGE_VAL;
  } else if (ec != std::errc()) {
    return std::nullopt;
  }
  return negative ? -value : value;
}

bool IsSameOrUnder(const std::string& key, const std::string& prefix) {
  if (key.size() < prefix.size() || key.compare(0, prefix.size(), prefix) != 0) return false;
  return key.size() == prefix.size() || key[prefix.size()] == '.' || key[prefix.size()] == '[';
}

bool IsValidName(const std::string& name) {
  // Names become file and directory names (runs/NAME, agents/NAME.log): never "." or "..",
  // which would write outside runs/, nor hidden.
  if (name.empty() || name.front() == '.') return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '-' || c == '.';
  });
}

}  // namespace swarmpc::internal
