// Names of enumeration values from one table per enumeration (both directions), instead of a
// switch per direction.
#pragma once

#include <cstddef>
#include <optional>
#include <string_view>

namespace swarmpc {

/// One enumeration value and its name.
template <typename Enum>
struct EnumName {
  Enum value;
  const char* name;
};

/// The name `table` gives `value`, or `fallback` when the table does not list it.
template <typename Enum, std::size_t N>
constexpr const char* NameIn(const EnumName<Enum> (&table)[N], Enum value, const char* fallback) {
  for (const EnumName<Enum>& entry : table) {
    if (entry.value == value) return entry.name;
  }
  return fallback;
}

/// The value `table` names `name`, if any.
template <typename Enum, std::size_t N>
constexpr std::optional<Enum> ValueIn(const EnumName<Enum> (&table)[N], std::string_view name) {
  for (const EnumName<Enum>& entry : table) {
    if (name == entry.name) return entry.value;
  }
  return std::nullopt;
}

}  // namespace swarmpc
