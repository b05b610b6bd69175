#include "swarmpc/nlp/qp_solvers.h"

#include <memory>
#include <new>
#include <string>
#include <vector>

#include "swarmpc/nlp/ipopt_qp_solver.h"
#include "swarmpc/qp/riccati_qp_solver.h"

namespace swarmpc {

std::unique_ptr<QpSolver> MakeQpSolver(const std::string& name) {
  try {
    if (name == "ipopt") return std::make_unique<IpoptQpSolver>();
    if (name == "riccati") return std::make_unique<RiccatiQpSolver>();
  } catch (const std::bad_alloc&) {
    return nullptr;
  }
  return nullptr;
}

const std::vector<std::string>& QpSolverNames() {
  static const std::vector<std::string> names = {"riccati", "ipopt"};
  return names;
}

}  // namespace swarmpc
