#include "swarmpc/common/check.h"

namespace swarmpc::internal {

void FailCheck(const char* condition, const char* file, int line, const std::string& message) {
  std::string what =
      std::string(file) + ":" + std::to_string(line) + ": check failed: " + condition;
  if (!message.empty()) what += " (" + message + ")";
  throw InternalError(what);
}

void FailValidation(std::string_view context, const std::string& error) {
  std::string what(context);
  what += ": ";
  what += error;
  throw std::invalid_argument(what);
}

}  // namespace swarmpc::internal
