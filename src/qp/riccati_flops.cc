// The work count of one interior-point iteration of `RiccatiQpSolver`, from the problem's sizes
// only (nothing of the solver's state): the benchmarks put it next to measured times.
#include <cstddef>

#include "swarmpc/qp/riccati_qp_solver.h"

namespace swarmpc {

double RiccatiFlopsPerIteration(const OcpQp& qp) {
  const int n = qp.horizon();
  double flops = 0.0;
  for (int k = 0; k <= n; ++k) {
    const OcpQpStage& st = qp.stages[static_cast<size_t>(k)];
    const double nx = st.nx(), nu = st.nu(), ng = st.ng();
    const double nxn = k < n ? qp.stages[static_cast<size_t>(k) + 1].nx() : 0.0;
    const double nw = nx + nu;
    // Row terms of the Hessian: diag(d)C, Cᵀ(dC), ... (ng (nx+nu)² multiply-adds).
    double madds = ng * nw * nw;
    if (k < n) {
      madds += nxn * nxn * nw;                           // P [A B]
      madds += k >= 1 ? nw * nw * nxn : nu * nu * nxn;   // [A B]ᵀ P [A B]
      madds += nu * nu * nu / 6.0;                       // Cholesky of R̃
      if (k >= 1) madds += nu * nu * nx + nx * nx * nu;  // K and P update
    }
    // Two vector sweeps (predictor, corrector): P c̃, Bᵀ pc, Aᵀ pc, Kᵀ re, triangular solves,
    // forward sweep, row products, residuals (≈ 6 matrix-vector products of the stage blocks).
    madds += 2.0 * (nxn * nxn + nxn * nw + nu * nu + nu * nx + nxn * nw + nxn * nxn);
    madds += 3.0 * ng * nw + 2.0 * nw * nw;  // row values/transposes, residual products
    flops += 2.0 * madds;
  }
  return flops;
}

}  // namespace swarmpc
