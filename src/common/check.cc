#include "swarmpc/common/check.h"

namespace swarmpc::internal {

void FailCheck(const char* condition, const char* file, int line, const std::string& message) {
  std::string what =
      std::string(file) + ":" + std::to_string(line) + ": check failed: " + condition;
  if (!message.empty()) what += " (" + message + ")";
  throw InternalError(what);
}

}  // namespace swarmpc::internal
