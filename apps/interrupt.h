// SIGINT and SIGTERM as a request to stop (docs/cli.md, exit codes): the first one sets a flag
// that `run` and `montecarlo` poll after each control tick, so they finish the current step,
// write what is done (marked interrupted) and exit 130; a second one ends the process at once.
#pragma once

namespace swarmpc::cli {

constexpr int kExitInterrupted = 130;  ///< 128 + SIGINT, as a shell reports it

/// Installs the handlers (idempotent).
void CatchInterrupts();
/// True once SIGINT or SIGTERM arrived. Async-signal-safe to set, thread-safe to read.
bool Interrupted();

}  // namespace swarmpc::cli
