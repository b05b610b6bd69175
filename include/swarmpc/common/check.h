// Always-on checks of internal invariants (the middle of Drake's three tiers: a debug assert is
// for the hot paths' own bookkeeping, this for invariants that must hold whatever the input, and
// a thrown `ScenarioError` / `std::invalid_argument` for bad user input), and the helpers of
// that third tier: the failure of an `IsValid(std::string* error)` and checks that throw or
// report it.
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>

namespace swarmpc {

/// A violated internal invariant: a bug in swarmpc, never the user's input. The control loops
/// catch it like any other exception of a drone's step and fly the documented fallback
/// (counted); the command-line tool reports it as an internal failure (exit 1).
class InternalError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

namespace internal {
/// Throws `InternalError("FILE:LINE: check failed: CONDITION (MESSAGE)")`.
[[noreturn]] void FailCheck(const char* condition, const char* file, int line,
                            const std::string& message);
/// Throws `std::invalid_argument("CONTEXT: ERROR")`.
[[noreturn]] void FailValidation(std::string_view context, const std::string& error);
}  // namespace internal

/// The failure of an `IsValid(std::string* error)`: `message` into `*error` (when not null);
/// returns false.
inline bool Invalid(std::string* error, const std::string& message) {
  if (error != nullptr) *error = message;
  return false;
}

/// Throws `std::invalid_argument("CONTEXT: ERROR")` when `value.IsValid(&error)` is false (bad
/// options or input of a public entry point).
template <typename Validated>
void RequireValid(const Validated& value, std::string_view context) {
  std::string error;
  if (!value.IsValid(&error)) internal::FailValidation(context, error);
}

/// Whether `value.IsValid(&error)` is false; then `*message` is `prefix` followed by the error.
template <typename Validated>
bool FailsValidation(const Validated& value, std::string_view prefix, std::string* message) {
  std::string error;
  if (value.IsValid(&error)) return false;
  message->assign(prefix);
  message->append(error);
  return true;
}

}  // namespace swarmpc

/// Checks `condition` in every build type; on failure throws `swarmpc::InternalError` naming the
/// condition, the file, the line and `message` (a string). Costs one predictable branch.
#define SWARMPC_CHECK(condition, message)                                        \
  do {                                                                           \
    if (!(condition)) {                                                          \
      ::swarmpc::internal::FailCheck(#condition, __FILE__, __LINE__, (message)); \
    }                                                                            \
  } while (false)
