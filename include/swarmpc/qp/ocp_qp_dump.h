// A plain-text file format for one `OcpQp` (docs/qp-dump-format.md): bit-exact round trips, so
// instances can be solved again by this or another solver (HPIPM, OSQP) and compared.
#pragma once

#include <istream>
#include <ostream>
#include <string>

#include "swarmpc/qp/ocp_qp.h"

namespace swarmpc {

/// Writes `qp` in the plain-text dump format of docs/qp-dump-format.md (every number %.17g,
/// so reading it back is bit-exact; ±inf as inf / -inf). `comment` lines (may be empty, may
/// contain newlines) are written first, each prefixed by "# ".
void WriteOcpQpDump(const OcpQp& qp, std::ostream& out, const std::string& comment = "");
/// Reads one dump written by `WriteOcpQpDump`. On failure returns false and says why (with the
/// line number) in `error` (may be nullptr). Checks the syntax and that each field has the size
/// its header announces, not `OcpQp::IsValid` (call it yourself).
bool ReadOcpQpDump(std::istream& in, OcpQp* qp, std::string* error);

}  // namespace swarmpc
