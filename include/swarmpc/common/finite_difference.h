// The one finite-difference helper of the project: every analytic or automatically
// differentiated Jacobian is checked against `NumericalJacobian` (style rule 6).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>

namespace swarmpc {

/// Jacobian J(i, j) = ∂f_i/∂x_j of `f` at `x` by central differences,
///   J(:, j) = (f(x + h_j e_j) − f(x − h_j e_j)) / (2 h_j),  h_j = step · max(1, |x_j|).
/// `f` is any callable taking `const Eigen::VectorXd&` and returning a column vector (any
/// Eigen vector type, fixed or dynamic size). The truncation error is O(h²)·|f'''| and the
/// round-off error about ε·|f|/h, so the default step 1e-6 gives ~1e-9 accuracy for
/// well-scaled functions. Costs 2·x.size() + 1 evaluations of f. Meant for tests and checks,
/// not for the control loop (it allocates).
template <typename Function>
Eigen::MatrixXd NumericalJacobian(const Function& f, const Eigen::VectorXd& x, double step = 1e-6) {
  const Eigen::VectorXd f0 = f(x);
  Eigen::MatrixXd jacobian(f0.size(), x.size());
  Eigen::VectorXd x_perturbed = x;
  for (Eigen::Index j = 0; j < x.size(); ++j) {
    const double h = step * std::max(1.0, std::abs(x(j)));
    x_perturbed(j) = x(j) + h;
    const Eigen::VectorXd f_plus = f(x_perturbed);
    x_perturbed(j) = x(j) - h;
    const Eigen::VectorXd f_minus = f(x_perturbed);
    x_perturbed(j) = x(j);
    jacobian.col(j) = (f_plus - f_minus) / (2.0 * h);
  }
  return jacobian;
}

/// max_ij |a_ij − b_ij|; +∞ when the shapes differ (so a size mismatch never passes a
/// tolerance check).
template <typename DerivedA, typename DerivedB>
double MaxAbsDiff(const Eigen::MatrixBase<DerivedA>& a, const Eigen::MatrixBase<DerivedB>& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) {
    return std::numeric_limits<double>::infinity();
  }
  if (a.size() == 0) return 0.0;
  return (a.template cast<double>() - b.template cast<double>()).cwiseAbs().maxCoeff();
}

}  // namespace swarmpc
