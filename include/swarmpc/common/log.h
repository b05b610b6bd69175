// The library never prints: it reports through this facade, which the CLI configures.
#pragma once

#include <functional>
#include <string_view>

namespace swarmpc {

enum class LogLevel { kDebug = 0, kInfo = 1, kWarning = 2, kError = 3, kOff = 4 };

/// Receives every message at or above the configured level. The default sink discards all.
using LogSink = std::function<void(LogLevel, std::string_view)>;

/// Installs `sink` (thread-safe; pass nullptr to silence) and the minimum level.
void SetLogSink(LogSink sink, LogLevel min_level = LogLevel::kInfo);
/// True when a message of `level` would reach the sink (use to skip formatting work).
bool LogEnabled(LogLevel level);
/// Sends one message to the sink; safe to call from any thread.
void Log(LogLevel level, std::string_view message);

}  // namespace swarmpc
