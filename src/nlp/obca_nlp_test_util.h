// Helpers of the OBCA NLP tests (nlp/obca_nlp_test.cc, control/risk_obca_nlp_test.cc): a random
// well-scaled OCP and the finite-difference derivatives of an evaluator at a random point.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <random>

#include "swarmpc/common/finite_difference.h"
#include "swarmpc/common/types.h"
#include "swarmpc/qp/ocp_qp.h"

namespace swarmpc::testing {

/// A random OCP of horizon `n_h` with 12 states and 4 inputs, well scaled (objective of order
/// 10) so that IPOPT's forward differences are accurate: PD state cost (none at stage 0),
/// near-identity dynamics, input box ±3, state box ±10 with one one-sided row each way, soft
/// state rows (w_l2 100, w_l1 10) except row 3, which is hard. Draws from Eigen's Random
/// (std::rand): seed it with std::srand for a repeatable problem.
inline OcpQp RandomWellScaledQp(int n_h) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  OcpQp qp;
  qp.Resize(n_h, kNx, kNu, 0);
  for (int k = 0; k <= n_h; ++k) {
    OcpQpStage& st = qp.stages[static_cast<size_t>(k)];
    const Eigen::MatrixXd q = 0.3 * Eigen::MatrixXd::Random(kNx, kNx);
    st.Q = k == 0 ? Eigen::MatrixXd::Zero(kNx, kNx)
                  : Eigen::MatrixXd(q * q.transpose() + Eigen::MatrixXd::Identity(kNx, kNx));
    st.q = 0.3 * Eigen::VectorXd::Random(kNx);
    if (k < n_h) {
      st.A = Eigen::MatrixXd::Identity(kNx, kNx) + 0.1 * Eigen::MatrixXd::Random(kNx, kNx);
      st.B = 0.3 * Eigen::MatrixXd::Random(kNx, kNu);
      st.c = 0.1 * Eigen::VectorXd::Random(kNx);
      st.R = Eigen::VectorXd::Constant(kNu, 2.0).asDiagonal();
      st.r = Eigen::VectorXd::Random(kNu);
      st.u_lo = Eigen::VectorXd::Constant(kNu, -3);
      st.u_hi = Eigen::VectorXd::Constant(kNu, 3);
    }
    if (k > 0) {
      st.x_lo = Eigen::VectorXd::Constant(kNx, -10);
      st.x_hi = Eigen::VectorXd::Constant(kNx, 10);
      st.x_hi[5] = kInf;  // one-sided
      st.x_lo[7] = -kInf;
      st.x_soft_l2 = Eigen::VectorXd::Constant(kNx, 100);
      st.x_soft_l1 = Eigen::VectorXd::Constant(kNx, 10);
      st.x_soft_l2[3] = 0;  // hard
      st.x_soft_l1[3] = 0;
    }
  }
  qp.x0 = 0.3 * Eigen::VectorXd::Random(kNx);
  return qp;
}

/// An evaluator's derivatives by finite differences (`NumericalJacobian`) at a random point.
struct NumericalDerivatives {
  Eigen::VectorXd z;         ///< the point, entries uniform in [0.1, 1.5]
  Eigen::VectorXd y;         ///< constraint multipliers, entries uniform in [−0.7, 0.7]
  Eigen::MatrixXd gradient;  ///< 1 × n, of the objective
  Eigen::MatrixXd jacobian;  ///< m × n, of the constraints
  Eigen::MatrixXd hessian;   ///< n × n, of the Lagrangian σ f + yᵀ g
};

/// The finite-difference derivatives of `eval` (an OBCA or risk-OBCA evaluator: Objective,
/// Gradient, Constraints, DenseJacobian) at a point drawn from std::mt19937(11), with objective
/// factor `sigma`.
template <class Evaluator>
NumericalDerivatives NumericalDerivativesAtRandomPoint(const Evaluator& eval, double sigma) {
  NumericalDerivatives d;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0.1, 1.5);
  d.z.resize(eval.num_variables());
  for (int i = 0; i < d.z.size(); ++i) d.z[i] = u(rng);
  d.y.resize(eval.num_constraints());
  for (int i = 0; i < d.y.size(); ++i) d.y[i] = u(rng) - 0.8;
  d.gradient = NumericalJacobian(
      [&](const Eigen::VectorXd& v) { return Eigen::VectorXd::Constant(1, eval.Objective(v)); },
      d.z);
  d.jacobian =
      NumericalJacobian([&](const Eigen::VectorXd& v) { return eval.Constraints(v); }, d.z);
  d.hessian = NumericalJacobian(
      [&](const Eigen::VectorXd& v) {
        return Eigen::VectorXd(sigma * eval.Gradient(v) + eval.DenseJacobian(v).transpose() * d.y);
      },
      d.z);
  return d;
}

}  // namespace swarmpc::testing
