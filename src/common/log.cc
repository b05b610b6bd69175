#include "swarmpc/common/log.h"

#include <atomic>
#include <mutex>

namespace swarmpc {
namespace {

std::mutex& SinkMutex() {
  static std::mutex mutex;
  return mutex;
}
LogSink& Sink() {
  static LogSink sink;
  return sink;
}
std::atomic<int> g_min_level{static_cast<int>(LogLevel::kOff)};

}  // namespace

void SetLogSink(LogSink sink, LogLevel min_level) {
  std::lock_guard lock(SinkMutex());
  Sink() = std::move(sink);
  g_min_level = Sink() ? static_cast<int>(min_level) : static_cast<int>(LogLevel::kOff);
}

bool LogEnabled(LogLevel level) { return static_cast<int>(level) >= g_min_level.load(); }

void Log(LogLevel level, std::string_view message) {
  if (!LogEnabled(level)) return;
  std::lock_guard lock(SinkMutex());
  if (Sink()) Sink()(level, message);
}

}  // namespace swarmpc
