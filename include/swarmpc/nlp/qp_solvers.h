// The OCP-QP backends by name: the structured interior point (qp/) and the IPOPT reference
// (nlp/, on the NLP driver).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "swarmpc/qp/qp_solver.h"

namespace swarmpc {

/// Backends by name: "riccati" (structured interior point, the fast default), "ipopt"
/// (reference). Returns nullptr for an unknown name.
std::unique_ptr<QpSolver> MakeQpSolver(const std::string& name);

/// The names `MakeQpSolver` knows, fastest first.
const std::vector<std::string>& QpSolverNames();

}  // namespace swarmpc
