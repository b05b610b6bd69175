// Always-on checks of internal invariants (the middle of Drake's three tiers: a debug assert is
// for the hot paths' own bookkeeping, this for invariants that must hold whatever the input, and
// a thrown `ScenarioError` / `std::invalid_argument` for bad user input).
#pragma once

#include <stdexcept>
#include <string>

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
}  // namespace internal

}  // namespace swarmpc

/// Checks `condition` in every build type; on failure throws `swarmpc::InternalError` naming the
/// condition, the file, the line and `message` (a string). Costs one predictable branch.
#define SWARMPC_CHECK(condition, message)                                        \
  do {                                                                           \
    if (!(condition)) {                                                          \
      ::swarmpc::internal::FailCheck(#condition, __FILE__, __LINE__, (message)); \
    }                                                                            \
  } while (false)
