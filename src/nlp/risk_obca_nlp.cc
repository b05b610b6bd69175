#include "swarmpc/nlp/risk_obca_nlp.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "obca_ipopt_solve.h"
#include "swarmpc/common/check.h"
#include "swarmpc/risk/risk_measures.h"

namespace swarmpc {

// --- problem -----------------------------------------------------------------------------------

bool RiskObcaProblem::IsValid(std::string* error) const {
  std::string qp_error;
  if (!qp.IsValid(&qp_error)) return Invalid(error, "qp: " + qp_error);
  const int n_h = qp.horizon();
  if (n_h < 1) return Invalid(error, "horizon must be >= 1");
  const int nx = qp.stages[0].nx();
  const int nu = qp.stages[0].nu();
  if (nx < 3) return Invalid(error, "needs >= 3 states (the position first)");
  if (nu < 1) return Invalid(error, "needs >= 1 input");
  for (int k = 0; k <= n_h; ++k) {
    const OcpQpStage& st = qp.stages[static_cast<size_t>(k)];
    if (st.nx() != nx) return Invalid(error, "the state count must be the same on every stage");
    if (k < n_h && st.nu() != nu) {
      return Invalid(error, "the input count must be the same on every stage");
    }
    if (st.ng() != 0) return Invalid(error, "general rows are not supported");
    if (st.S.size() > 0 && st.S.cwiseAbs().maxCoeff() != 0.0) {
      return Invalid(error, "S must be zero");
    }
  }
  if (!(risk.alpha > 0.0 && risk.alpha < 1.0)) {
    return Invalid(error, "risk alpha must be in (0, 1)");
  }
  if (!(risk.theta >= 0.0) || !std::isfinite(risk.theta)) {
    return Invalid(error, "risk theta must be finite and >= 0");
  }
  if (!(risk.max_margin >= 0.0)) return Invalid(error, "risk max_margin must be >= 0");
  if (!(chance_epsilon > 0.0) || !std::isfinite(chance_epsilon)) {
    return Invalid(error, "chance_epsilon must be finite and > 0");
  }
  for (size_t j = 0; j < keep_outs.size(); ++j) {
    const RiskKeepOut& k = keep_outs[j];
    const std::string which = "keep-out " + std::to_string(j) + ": ";
    if (!k.shape) return Invalid(error, which + "no shape");
    if (k.centers.size() != static_cast<size_t>(n_h)) {
      return Invalid(error, which + "needs one center per stage");
    }
    for (const Vec3& c : k.centers) {
      if (!c.allFinite()) return Invalid(error, which + "non-finite center");
    }
    if (!k.samples.empty() && k.samples.size() != static_cast<size_t>(n_h)) {
      return Invalid(error, which + "samples must be empty or one list per stage");
    }
    for (const auto& stage : k.samples) {
      for (const Vec3& w : stage) {
        if (!w.allFinite()) return Invalid(error, which + "non-finite sample");
      }
    }
    if (!(k.d_min >= 0) || !std::isfinite(k.d_min) || !(k.slack_l2 >= 0) || !(k.slack_l1 >= 0) ||
        !std::isfinite(k.slack_l2) || !std::isfinite(k.slack_l1)) {
      return Invalid(error, which + "d_min and slack weights must be finite and >= 0");
    }
  }
  if (error != nullptr) error->clear();
  return true;
}

// --- evaluator ---------------------------------------------------------------------------------

RiskObcaEvaluator::RiskObcaEvaluator(const RiskObcaProblem& problem) : problem_(problem) {
  valid_ = problem_.IsValid(nullptr);
  if (!valid_) return;
  // Symmetric weights, so that the gradient Q x + q is exact.
  for (OcpQpStage& st : problem_.qp.stages) {
    st.Q = (0.5 * (st.Q + st.Q.transpose())).eval();
    st.R = (0.5 * (st.R + st.R.transpose())).eval();
  }
  BuildLayout();
}

void RiskObcaEvaluator::PrepareGroup(int j, int l, Group* group) const {
  const RiskKeepOut& ko = problem_.keep_outs[static_cast<size_t>(j)];
  const RiskSpec& risk = problem_.risk;
  const Eigen::MatrixX3d& G = ko.shape->A();
  const Eigen::VectorXd& h = ko.shape->b();
  const Vec3& c = ko.centers[static_cast<size_t>(l - 1)];
  group->nf = ko.shape->num_halfspaces();
  group->samples.clear();
  if (!ko.samples.empty()) {
    const double cap = risk.max_margin;
    for (const Vec3& w : ko.samples[static_cast<size_t>(l - 1)]) {
      const double norm = w.norm();
      group->samples.push_back(norm > cap ? Vec3(w * (cap / norm)) : w);
    }
  }
  const int S = static_cast<int>(group->samples.size());
  group->type =
      (risk.type == RiskType::kDeterministic || S == 0) ? RiskType::kDeterministic : risk.type;
  group->num_samples = group->type == RiskType::kDeterministic ? 0 : S;
  switch (group->type) {
    case RiskType::kDeterministic:
      group->offsets = G * c;
      group->offsets += h;
      break;
    case RiskType::kChance: {
      Vec3 mean = Vec3::Zero();
      for (const Vec3& w : group->samples) mean += w;
      mean /= S;
      Mat3 cov = Mat3::Zero();
      if (S >= 2) {
        for (const Vec3& w : group->samples) cov += (w - mean) * (w - mean).transpose();
        cov /= (S - 1);
      }
      // Cap the tightening ‖μ‖ + κ sqrt(λ_max(Σ)) at max_margin.
      if (kappa_ > 0 && std::isfinite(risk.max_margin)) {
        const double top = Eigen::SelfAdjointEigenSolver<Mat3>(cov).eigenvalues().maxCoeff();
        const double spread = kappa_ * std::sqrt(std::max(0.0, top));
        if (mean.norm() + spread > risk.max_margin && spread > 0) {
          const double f = std::max(0.0, risk.max_margin - mean.norm()) / spread;
          cov *= f * f;
        }
      }
      group->mean = mean;
      group->cov = cov;
      group->offsets = G * (c + mean) + h;
      group->gsg = G * cov * G.transpose();
      break;
    }
    case RiskType::kCvar:
    case RiskType::kDrCvar:
      group->offsets.resize(group->nf, S);
      for (int n = 0; n < S; ++n) {
        group->offsets.col(n) = G * (c + group->samples[static_cast<size_t>(n)]) + h;
      }
      break;
  }
}

void RiskObcaEvaluator::BuildLayout() {
  const OcpQp& qp = problem_.qp;
  horizon_ = qp.horizon();
  nx_ = qp.stages[0].nx();
  nu_ = qp.stages[0].nu();
  kappa_ = NormalQuantile(1.0 - problem_.risk.alpha);
  const size_t nk = problem_.keep_outs.size();
  ggt_.assign(nk, {});
  for (size_t a = 0; a < nk; ++a) {
    const Eigen::MatrixX3d& G = problem_.keep_outs[a].shape->A();
    for (int c = 0; c < G.rows(); ++c) {
      for (int r = c; r < G.rows(); ++r) {
        const double v = G.row(r).dot(G.row(c));
        if (std::abs(v) > 1e-12) ggt_[a].push_back({r, c, v});
      }
    }
  }
  blocks_.assign(static_cast<size_t>(horizon_), {});
  groups_.assign(static_cast<size_t>(horizon_), std::vector<Group>(nk));
  signature_ = {horizon_, nx_, nu_, static_cast<int>(nk)};
  n_ = 0;
  m_ = 0;
  for (int l = 1; l <= horizon_; ++l) {
    Block& b = blocks_[static_cast<size_t>(l - 1)];
    const OcpQpStage& st = qp.stages[static_cast<size_t>(l)];
    AddStageVariables(st, nx_, nu_, &b, &n_);
    AddStageRows(st, nx_, &b, &m_);
    b.nvar = n_ - b.var;
    b.nrow = m_ - b.row;
    signature_.push_back(b.nvar);
    signature_.push_back(b.nrow);
    for (size_t a = 0; a < nk; ++a) {
      Group& g = groups_[static_cast<size_t>(l - 1)][a];
      PrepareGroup(static_cast<int>(a), l, &g);
      g.var = n_;
      g.row = m_;
      if (g.type == RiskType::kDeterministic || g.type == RiskType::kChance) {
        g.lam = n_;
        n_ += g.nf;
        m_ += 2;
      } else {
        g.t = n_++;
        if (g.type == RiskType::kDrCvar) g.lam_theta = n_++;
        g.sample = n_;
        n_ += g.num_samples * (1 + g.nf);
        m_ += 1 + 2 * g.num_samples;
      }
      if (problem_.keep_outs[a].soft()) g.sigma = n_++;
      g.nvar = n_ - g.var;
      g.nrow = m_ - g.row;
      signature_.push_back(static_cast<int>(g.type));
      signature_.push_back(g.nvar);
      signature_.push_back(g.nrow);
    }
  }

  const std::vector<double> zero_n(static_cast<size_t>(n_), 0.0);
  const std::vector<double> zero_m(static_cast<size_t>(m_), 0.0);
  VisitJacobian(zero_n.data(), RecordSparsity(&jac_row_, &jac_col_));
  VisitHessian(zero_n.data(), 0.0, zero_m.data(), RecordLowerSparsity(&hess_row_, &hess_col_));
}

template <typename Fn>
void RiskObcaEvaluator::ForEachStage(Fn&& fn) const {
  for (int l = 1; l <= horizon_; ++l) {
    fn(l, blocks_[static_cast<size_t>(l - 1)], problem_.qp.stages[static_cast<size_t>(l - 1)],
       problem_.qp.stages[static_cast<size_t>(l)]);
  }
}

double RiskObcaEvaluator::Objective(const double* z) const {
  if (!valid_) return 0.0;
  double f = 0.0;
  ForEachStage([&](int l, const Block& b, const OcpQpStage& prev, const OcpQpStage& st) {
    const Eigen::Map<const Eigen::VectorXd> x(z + b.x, nx_);
    const Eigen::Map<const Eigen::VectorXd> u(z + b.u, nu_);
    f += 0.5 * x.dot(st.Q.lazyProduct(x)) + st.q.dot(x) + 0.5 * u.dot(prev.R.lazyProduct(u)) +
         prev.r.dot(u);
    for (size_t s = 0; s < b.sx_state.size(); ++s) {
      const double sv = z[b.sx_var[s]];
      f += 0.5 * st.x_soft_l2[b.sx_state[s]] * sv * sv + st.x_soft_l1[b.sx_state[s]] * sv;
    }
    for (size_t a = 0; a < problem_.keep_outs.size(); ++a) {
      const Group& g = groups_[static_cast<size_t>(l - 1)][a];
      if (g.sigma < 0) continue;
      const RiskKeepOut& ko = problem_.keep_outs[a];
      const double sv = z[g.sigma];
      f += 0.5 * ko.slack_l2 * sv * sv + ko.slack_l1 * sv;
    }
  });
  return f;
}

bool RiskObcaEvaluator::EvalGradient(const double* z, double* grad) const {
  if (!valid_) return false;
  Eigen::Map<Eigen::VectorXd> gv(grad, n_);
  gv.setZero();
  ForEachStage([&](int l, const Block& b, const OcpQpStage& prev, const OcpQpStage& st) {
    const Eigen::Map<const Eigen::VectorXd> x(z + b.x, nx_);
    const Eigen::Map<const Eigen::VectorXd> u(z + b.u, nu_);
    gv.segment(b.x, nx_).noalias() = st.Q * x;
    gv.segment(b.x, nx_) += st.q;
    gv.segment(b.u, nu_).noalias() = prev.R * u;
    gv.segment(b.u, nu_) += prev.r;
    for (size_t s = 0; s < b.sx_state.size(); ++s) {
      gv[b.sx_var[s]] = st.x_soft_l2[b.sx_state[s]] * z[b.sx_var[s]] + st.x_soft_l1[b.sx_state[s]];
    }
    for (size_t a = 0; a < problem_.keep_outs.size(); ++a) {
      const Group& g = groups_[static_cast<size_t>(l - 1)][a];
      if (g.sigma < 0) continue;
      const RiskKeepOut& ko = problem_.keep_outs[a];
      gv[g.sigma] = ko.slack_l2 * z[g.sigma] + ko.slack_l1;
    }
  });
  return true;
}

bool RiskObcaEvaluator::EvalConstraints(const double* z, double* g) const {
  if (!valid_) return false;
  Eigen::Map<Eigen::VectorXd> gv(g, m_);
  const OcpQp& qp = problem_.qp;
  const double alpha = problem_.risk.alpha;
  const double theta = problem_.risk.theta;
  const double eps2 = problem_.chance_epsilon * problem_.chance_epsilon;
  ForEachStage([&](int l, const Block& b, const OcpQpStage& prev, const OcpQpStage&) {
    const double* xp_data = l == 1 ? qp.x0.data() : z + blocks_[static_cast<size_t>(l - 2)].x;
    const Eigen::Map<const Eigen::VectorXd> xp(xp_data, nx_);
    const Eigen::Map<const Eigen::VectorXd> x(z + b.x, nx_);
    const Eigen::Map<const Eigen::VectorXd> u(z + b.u, nu_);
    auto dyn = gv.segment(b.row, nx_);
    dyn.noalias() = prev.A * xp;
    dyn.noalias() += prev.B * u;
    dyn += prev.c - x;
    for (size_t s = 0; s < b.sx_state.size(); ++s) {
      const double xs = z[b.x + b.sx_state[s]];
      const double sv = z[b.sx_var[s]];
      if (b.sx_up[s] >= 0) gv[b.sx_up[s]] = xs - sv;
      if (b.sx_lo[s] >= 0) gv[b.sx_lo[s]] = xs + sv;
    }
    const Eigen::Map<const Vec3> p(z + b.x);
    for (size_t a = 0; a < problem_.keep_outs.size(); ++a) {
      const Group& grp = groups_[static_cast<size_t>(l - 1)][a];
      const Eigen::MatrixX3d& G = problem_.keep_outs[a].shape->A();
      const int nf = grp.nf;
      const double sigma = grp.sigma >= 0 ? z[grp.sigma] : 0.0;
      if (grp.type == RiskType::kDeterministic || grp.type == RiskType::kChance) {
        const double* lam = z + grp.lam;
        double dist = 0.0;
        Vec3 n = Vec3::Zero();
        for (int k = 0; k < nf; ++k) {
          dist += (G.row(k).dot(p) - grp.offsets(k, 0)) * lam[k];
          n += lam[k] * G.row(k).transpose();
        }
        if (grp.type == RiskType::kChance) {
          dist -= kappa_ * std::sqrt(n.dot(grp.cov * n) + eps2);
        }
        gv[grp.row] = dist + sigma;
        gv[grp.row + 1] = n.squaredNorm();
      } else {
        const int S = grp.num_samples;
        const double t = z[grp.t];
        const double lam_theta = grp.lam_theta >= 0 ? z[grp.lam_theta] : 0.0;
        double sum_s = 0.0;
        for (int i = 0; i < S; ++i) {
          const int sv = grp.sample + i * (1 + nf);
          const double s = z[sv];
          const double* lam = z + sv + 1;
          sum_s += s;
          double dist = 0.0;
          Vec3 n = Vec3::Zero();
          for (int k = 0; k < nf; ++k) {
            dist += (G.row(k).dot(p) - grp.offsets(k, i)) * lam[k];
            n += lam[k] * G.row(k).transpose();
          }
          gv[grp.row + 1 + 2 * i] = dist + s - t;
          gv[grp.row + 2 + 2 * i] = n.squaredNorm() - lam_theta * lam_theta;
        }
        gv[grp.row] = theta / alpha * lam_theta - t + sum_s / (alpha * S) - sigma;
      }
    }
  });
  return true;
}

Eigen::VectorXd RiskObcaEvaluator::Gradient(const Eigen::VectorXd& z) const {
  Eigen::VectorXd g = Eigen::VectorXd::Zero(n_);
  EvalGradient(z.data(), g.data());
  return g;
}

Eigen::VectorXd RiskObcaEvaluator::Constraints(const Eigen::VectorXd& z) const {
  Eigen::VectorXd g = Eigen::VectorXd::Zero(m_);
  EvalConstraints(z.data(), g.data());
  return g;
}

template <typename Put>
void RiskObcaEvaluator::VisitJacobian(const double* z, Put&& put) const {
  const double alpha = problem_.risk.alpha;
  const double theta = problem_.risk.theta;
  const double eps2 = problem_.chance_epsilon * problem_.chance_epsilon;
  ForEachStage([&](int l, const Block& b, const OcpQpStage& prev, const OcpQpStage&) {
    VisitStageJacobian(prev, b, l > 1 ? blocks_[static_cast<size_t>(l - 2)].x : -1, nx_, nu_, put);
    const Eigen::Map<const Vec3> p(z + b.x);
    for (size_t a = 0; a < problem_.keep_outs.size(); ++a) {
      const Group& grp = groups_[static_cast<size_t>(l - 1)][a];
      const Eigen::MatrixX3d& G = problem_.keep_outs[a].shape->A();
      const int nf = grp.nf;
      if (grp.type == RiskType::kDeterministic || grp.type == RiskType::kChance) {
        const double* lam = z + grp.lam;
        Vec3 n = Vec3::Zero();
        for (int k = 0; k < nf; ++k) n += lam[k] * G.row(k).transpose();
        const int dist_row = grp.row;
        for (int d = 0; d < 3; ++d) put(dist_row, b.x + d, n[d]);
        if (grp.type == RiskType::kChance) {
          const Vec3 sn = grp.cov * n;
          const double root = std::sqrt(n.dot(sn) + eps2);
          for (int k = 0; k < nf; ++k) {
            put(dist_row, grp.lam + k,
                G.row(k).dot(p) - grp.offsets(k, 0) - kappa_ * G.row(k).dot(sn) / root);
          }
        } else {
          for (int k = 0; k < nf; ++k)
            put(dist_row, grp.lam + k, G.row(k).dot(p) - grp.offsets(k, 0));
        }
        if (grp.sigma >= 0) put(dist_row, grp.sigma, 1.0);
        for (int k = 0; k < nf; ++k) put(dist_row + 1, grp.lam + k, 2.0 * G.row(k).dot(n));
      } else {
        const int S = grp.num_samples;
        const double lam_theta = grp.lam_theta >= 0 ? z[grp.lam_theta] : 0.0;
        // Top row.
        put(grp.row, grp.t, -1.0);
        if (grp.lam_theta >= 0) put(grp.row, grp.lam_theta, theta / alpha);
        for (int i = 0; i < S; ++i) put(grp.row, grp.sample + i * (1 + nf), 1.0 / (alpha * S));
        if (grp.sigma >= 0) put(grp.row, grp.sigma, -1.0);
        for (int i = 0; i < S; ++i) {
          const int sv = grp.sample + i * (1 + nf);
          const double* lam = z + sv + 1;
          Vec3 n = Vec3::Zero();
          for (int k = 0; k < nf; ++k) n += lam[k] * G.row(k).transpose();
          const int sample_row = grp.row + 1 + 2 * i;
          for (int d = 0; d < 3; ++d) put(sample_row, b.x + d, n[d]);
          put(sample_row, grp.t, -1.0);
          put(sample_row, sv, 1.0);
          for (int k = 0; k < nf; ++k)
            put(sample_row, sv + 1 + k, G.row(k).dot(p) - grp.offsets(k, i));
          for (int k = 0; k < nf; ++k) put(sample_row + 1, sv + 1 + k, 2.0 * G.row(k).dot(n));
          if (grp.lam_theta >= 0) put(sample_row + 1, grp.lam_theta, -2.0 * lam_theta);
        }
      }
    }
  });
}

void RiskObcaEvaluator::JacobianValues(const double* z, double* values) const {
  if (!valid_) return;
  VisitJacobian(z, WriteValues(values));
}

template <typename Put>
void RiskObcaEvaluator::VisitHessian(const double* z, double sigma_f, const double* y,
                                     Put&& put) const {
  const double eps2 = problem_.chance_epsilon * problem_.chance_epsilon;
  ForEachStage([&](int l, const Block& b, const OcpQpStage& prev, const OcpQpStage& st) {
    for (int c = 0; c < nx_; ++c) {
      for (int r = c; r < nx_; ++r) {
        if (st.Q(r, c) != 0.0) put(b.x + r, b.x + c, sigma_f * st.Q(r, c));
      }
    }
    for (int c = 0; c < nu_; ++c) {
      for (int r = c; r < nu_; ++r) {
        if (prev.R(r, c) != 0.0) put(b.u + r, b.u + c, sigma_f * prev.R(r, c));
      }
    }
    for (size_t s = 0; s < b.sx_state.size(); ++s) {
      const double w = st.x_soft_l2[b.sx_state[s]];
      if (w > 0) put(b.sx_var[s], b.sx_var[s], sigma_f * w);
    }
    for (size_t a = 0; a < problem_.keep_outs.size(); ++a) {
      const Group& grp = groups_[static_cast<size_t>(l - 1)][a];
      const RiskKeepOut& ko = problem_.keep_outs[a];
      const Eigen::MatrixX3d& G = ko.shape->A();
      const int nf = grp.nf;
      if (grp.sigma >= 0 && ko.slack_l2 > 0) put(grp.sigma, grp.sigma, sigma_f * ko.slack_l2);
      if (grp.type == RiskType::kDeterministic || grp.type == RiskType::kChance) {
        const double yd = y[grp.row];
        const double yn = y[grp.row + 1];
        for (int k = 0; k < nf; ++k) {
          for (int d = 0; d < 3; ++d) put(grp.lam + k, b.x + d, yd * G(k, d));
        }
        if (grp.type == RiskType::kDeterministic) {
          for (const Pair& q : ggt_[a]) put(grp.lam + q.r, grp.lam + q.c, 2.0 * yn * q.v);
        } else {
          // −κ yd ∇²sqrt(λᵀMλ + ε²) = −κ yd (M/r − (Mλ)(Mλ)ᵀ/r³), plus the norm row.
          const double* lam = z + grp.lam;
          Vec3 n = Vec3::Zero();
          for (int k = 0; k < nf; ++k) n += lam[k] * G.row(k).transpose();
          const Vec3 sn = grp.cov * n;
          const double root = std::sqrt(n.dot(sn) + eps2);
          const double c1 = -kappa_ * yd / root;
          const double c3 = kappa_ * yd / (root * root * root);
          for (int c = 0; c < nf; ++c) {
            const double mc = G.row(c).dot(sn);
            for (int r = c; r < nf; ++r) {
              const double mr = G.row(r).dot(sn);
              put(grp.lam + r, grp.lam + c,
                  2.0 * yn * G.row(r).dot(G.row(c)) + c1 * grp.gsg(r, c) + c3 * mr * mc);
            }
          }
        }
      } else {
        double sum_yn = 0.0;
        for (int i = 0; i < grp.num_samples; ++i) {
          const int lam = grp.sample + i * (1 + nf) + 1;
          const double ys = y[grp.row + 1 + 2 * i];
          const double yn = y[grp.row + 2 + 2 * i];
          sum_yn += yn;
          for (int k = 0; k < nf; ++k) {
            for (int d = 0; d < 3; ++d) put(lam + k, b.x + d, ys * G(k, d));
          }
          for (const Pair& q : ggt_[a]) put(lam + q.r, lam + q.c, 2.0 * yn * q.v);
        }
        if (grp.lam_theta >= 0) put(grp.lam_theta, grp.lam_theta, -2.0 * sum_yn);
      }
    }
  });
}

void RiskObcaEvaluator::HessianValues(const double* z, double sigma_f, const double* y,
                                      double* values) const {
  if (!valid_) return;
  VisitHessian(z, sigma_f, y, WriteValues(values));
}

void RiskObcaEvaluator::Bounds(Eigen::VectorXd* z_lo, Eigen::VectorXd* z_hi, Eigen::VectorXd* g_lo,
                               Eigen::VectorXd* g_hi) const {
  SetUnbounded(n_, m_, z_lo, z_hi, g_lo, g_hi);
  if (!valid_) return;
  ForEachStage([&](int l, const Block& b, const OcpQpStage& prev, const OcpQpStage& st) {
    for (int s = 0; s < nx_; ++s) {
      if (st.StateBoundSoft(s)) continue;
      (*z_lo)[b.x + s] = st.x_lo[s];
      (*z_hi)[b.x + s] = st.x_hi[s];
    }
    z_lo->segment(b.u, nu_) = prev.u_lo;
    z_hi->segment(b.u, nu_) = prev.u_hi;
    g_lo->segment(b.row, nx_).setZero();
    g_hi->segment(b.row, nx_).setZero();
    for (size_t s = 0; s < b.sx_state.size(); ++s) {
      (*z_lo)[b.sx_var[s]] = 0.0;
      if (b.sx_up[s] >= 0) (*g_hi)[b.sx_up[s]] = st.x_hi[b.sx_state[s]];
      if (b.sx_lo[s] >= 0) (*g_lo)[b.sx_lo[s]] = st.x_lo[b.sx_state[s]];
    }
    for (size_t a = 0; a < problem_.keep_outs.size(); ++a) {
      const Group& grp = groups_[static_cast<size_t>(l - 1)][a];
      const double d_min = problem_.keep_outs[a].d_min;
      if (grp.sigma >= 0) (*z_lo)[grp.sigma] = 0.0;
      if (grp.type == RiskType::kDeterministic || grp.type == RiskType::kChance) {
        z_lo->segment(grp.lam, grp.nf).setZero();
        (*g_lo)[grp.row] = d_min;
        (*g_hi)[grp.row + 1] = 1.0;
      } else {
        if (grp.lam_theta >= 0) {
          (*z_lo)[grp.lam_theta] = 0.0;
          (*z_hi)[grp.lam_theta] = 1.0;
        }
        (*g_hi)[grp.row] = 0.0;
        for (int i = 0; i < grp.num_samples; ++i) {
          const int sv = grp.sample + i * (1 + grp.nf);
          z_lo->segment(sv, 1 + grp.nf).setZero();  // s_n ≥ 0, λ_n ≥ 0
          (*g_lo)[grp.row + 1 + 2 * i] = d_min;
          (*g_hi)[grp.row + 2 + 2 * i] = grp.type == RiskType::kDrCvar ? 0.0 : 1.0;
        }
      }
    }
  });
}

void RiskObcaEvaluator::EvalBounds(double* z_lo, double* z_hi, double* g_lo, double* g_hi) const {
  CopyEvaluatorBounds(*this, z_lo, z_hi, g_lo, g_hi);
}

bool RiskObcaEvaluator::EvalObjective(const double* z, double* f) const {
  *f = Objective(z);
  return std::isfinite(*f);
}

bool RiskObcaEvaluator::EvalJacobian(const double* z, double* values) const {
  JacobianValues(z, values);
  return valid_;
}

bool RiskObcaEvaluator::EvalHessian(const double* z, double sigma_f, const double* y,
                                    double* values) const {
  HessianValues(z, sigma_f, y, values);
  return valid_;
}

double RiskObcaEvaluator::ConstraintViolation(const Eigen::VectorXd& z) const {
  Eigen::VectorXd zl, zu, gl, gu;
  Bounds(&zl, &zu, &gl, &gu);
  const Eigen::VectorXd g = Constraints(z);
  double viol = 0.0;
  for (int r = 0; r < m_; ++r) viol = std::max({viol, gl[r] - g[r], g[r] - gu[r]});
  for (int i = 0; i < n_; ++i) viol = std::max({viol, zl[i] - z[i], z[i] - zu[i]});
  return viol;
}

}  // namespace swarmpc
