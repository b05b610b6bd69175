#include "swarmpc/geometry/polytope_dual.h"

#include <Eigen/QR>
#include <algorithm>
#include <limits>
#include <vector>

namespace swarmpc {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

PolytopeDual ComputePolytopeDual(const Polytope& shape, const Vec3& p) {
  PolytopeDual d;
  const Eigen::MatrixX3d& G = shape.A();
  const Eigen::VectorXd& h = shape.b();
  const int m = shape.num_halfspaces();
  d.lambda = Eigen::VectorXd::Zero(m);
  int worst = 0;
  double violation = -kInf;
  for (int k = 0; k < m; ++k) {
    const double v = G.row(k).dot(p) - h[k];
    if (v > violation) {
      violation = v;
      worst = k;
    }
  }
  if (violation <= 0.0) {  // inside or on the boundary
    d.distance = violation;
    d.normal = G.row(worst).transpose();
    d.offset = h[worst];
    d.closest = p;
    d.lambda[worst] = 1.0;
    return d;
  }
  d.closest = shape.ClosestPoint(p);
  const Vec3 diff = p - d.closest;
  const double dist = diff.norm();
  if (!(dist > 1e-12)) {  // numerically on the boundary
    d.distance = violation;
    d.normal = G.row(worst).transpose();
    d.offset = h[worst];
    d.lambda[worst] = 1.0;
    return d;
  }
  d.distance = dist;
  d.normal = diff / dist;
  d.offset = d.normal.dot(d.closest);
  // Rows active at the closest point; λ ≥ 0 with Σ λ_k a_k = normal.
  const double tol = 1e-7 * std::max(1.0, h.cwiseAbs().maxCoeff());
  std::vector<int> active;
  for (int k = 0; k < m; ++k) {
    if (G.row(k).dot(d.closest) - h[k] >= -tol) active.push_back(k);
  }
  if (active.empty()) active.push_back(worst);
  for (int round = 0; round < 4 && !active.empty(); ++round) {
    Eigen::MatrixXd At(3, static_cast<Eigen::Index>(active.size()));
    for (size_t j = 0; j < active.size(); ++j)
      At.col(static_cast<Eigen::Index>(j)) = G.row(active[j]).transpose();
    const Eigen::VectorXd coef = At.colPivHouseholderQr().solve(d.normal);
    std::vector<int> keep;
    for (size_t j = 0; j < active.size(); ++j) {
      if (coef[static_cast<Eigen::Index>(j)] > 1e-12) keep.push_back(active[j]);
    }
    if (keep.size() == active.size()) {
      for (size_t j = 0; j < active.size(); ++j)
        d.lambda[active[j]] = coef[static_cast<Eigen::Index>(j)];
      break;
    }
    active = keep;
  }
  if (!(d.lambda.sum() > 0)) {
    // The best single face (largest alignment with the normal).
    int best = worst;
    double align = -kInf;
    for (int k = 0; k < m; ++k) {
      if (G.row(k).dot(d.normal) > align) {
        align = G.row(k).dot(d.normal);
        best = k;
      }
    }
    d.lambda[best] = 1.0;
  }
  const double scale = (G.transpose() * d.lambda).norm();
  if (scale > 0) d.lambda /= scale;
  return d;
}

}  // namespace swarmpc
