#include "swarmpc/nlp/obca_nlp.h"

#include <Eigen/QR>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <coin/IpIpoptApplication.hpp>
#include <coin/IpSolveStatistics.hpp>
#include <coin/IpTNLP.hpp>
#include <cstdio>
#include <limits>
#include <mutex>
#include <optional>
#include <sstream>

#include "swarmpc/common/log.h"
#include "swarmpc/qp/ipopt_qp_solver.h"

namespace swarmpc {
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kIpoptInf = 1e20;

double ToIpopt(double bound) { return std::clamp(bound, -kIpoptInf, kIpoptInf); }

bool HasFiniteBound(double lo, double hi) { return lo > -kInf || hi < kInf; }

}  // namespace

// --- PolytopeDual ------------------------------------------------------------------------------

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

// --- problem -----------------------------------------------------------------------------------

bool ObcaNlpProblem::IsValid(std::string* error) const {
  auto fail = [error](const std::string& message) {
    if (error != nullptr) *error = message;
    return false;
  };
  if (agents.empty()) return fail("no agents");
  const int n_h = agents[0].qp.horizon();
  if (n_h < 1) return fail("horizon must be >= 1");
  for (size_t i = 0; i < agents.size(); ++i) {
    const ObcaNlpAgent& a = agents[i];
    const std::string who = "agent " + std::to_string(i) + ": ";
    std::string qp_error;
    if (!a.qp.IsValid(&qp_error)) return fail(who + qp_error);
    if (a.qp.horizon() != n_h) return fail(who + "horizon differs");
    for (int k = 0; k <= n_h; ++k) {
      const OcpQpStage& st = a.qp.stages[static_cast<size_t>(k)];
      if (st.nx() != kNx) return fail(who + "needs 12 states on every stage");
      if (k < n_h && st.nu() != kNu) return fail(who + "needs 4 inputs on every stage");
      if (st.ng() != 0) return fail(who + "general rows are not supported");
      if (st.S.size() > 0 && st.S.cwiseAbs().maxCoeff() != 0.0) {
        return fail(who + "S must be zero");
      }
    }
    for (size_t j = 0; j < a.avoid.size(); ++j) {
      const ObcaAvoidance& av = a.avoid[j];
      const std::string which = who + "avoidance " + std::to_string(j) + ": ";
      if (!av.shape) return fail(which + "no shape");
      if (av.other_agent >= static_cast<int>(agents.size()) ||
          av.other_agent == static_cast<int>(i)) {
        return fail(which + "other_agent out of range");
      }
      if (av.other_agent < 0 && av.offsets.size() != static_cast<size_t>(n_h)) {
        return fail(which + "needs one offset per stage");
      }
      if (!(av.d_min >= 0) || !(av.slack_l2 >= 0) || !(av.slack_l1 >= 0)) {
        return fail(which + "d_min and slack weights must be >= 0");
      }
    }
  }
  if (error != nullptr) error->clear();
  return true;
}

// --- evaluator ---------------------------------------------------------------------------------

ObcaNlpEvaluator::ObcaNlpEvaluator(const ObcaNlpProblem& problem) : problem_(problem) {
  BuildStructure();
}

void ObcaNlpEvaluator::BuildStructure() {
  horizon_ = problem_.agents.empty() ? 0 : problem_.agents[0].qp.horizon();
  const int na = static_cast<int>(problem_.agents.size());
  blocks_.assign(static_cast<size_t>(na), {});
  n_ = 0;
  m_ = 0;
  for (int i = 0; i < na; ++i) {
    const ObcaNlpAgent& agent = problem_.agents[static_cast<size_t>(i)];
    auto& blocks = blocks_[static_cast<size_t>(i)];
    blocks.resize(static_cast<size_t>(horizon_));
    for (int l = 1; l <= horizon_; ++l) {
      Block& b = blocks[static_cast<size_t>(l - 1)];
      const OcpQpStage& st = agent.qp.stages[static_cast<size_t>(l)];
      b.var = n_;
      b.row = m_;
      b.x = n_;
      n_ += kNx;
      b.u = n_;
      n_ += kNu;
      for (int s = 0; s < kNx; ++s) {
        if (!st.StateBoundSoft(s) || !HasFiniteBound(st.x_lo[s], st.x_hi[s])) continue;
        b.sx_state.push_back(s);
        b.sx_var.push_back(n_++);
      }
      for (const ObcaAvoidance& av : agent.avoid) {
        b.lam.push_back(n_);
        n_ += av.shape->num_halfspaces();
        b.slack.push_back(av.soft() ? n_++ : -1);
      }
      m_ += kNx;  // dynamics
      for (int s : b.sx_state) {
        b.sx_up.push_back(st.x_hi[s] < kInf ? m_++ : -1);
        b.sx_lo.push_back(st.x_lo[s] > -kInf ? m_++ : -1);
      }
      for (size_t a = 0; a < agent.avoid.size(); ++a) {
        b.dist_row.push_back(m_++);
        b.norm_row.push_back(m_++);
      }
      b.nvar = n_ - b.var;
      b.nrow = m_ - b.row;
      if (l > 1) {
        const Block& first = blocks[0];
        if (b.nvar != first.nvar || b.nrow != first.nrow) uniform_ = false;
      }
    }
  }

  // Jacobian structure (same loops as JacobianValues).
  jac_row_.clear();
  jac_col_.clear();
  hess_row_.clear();
  hess_col_.clear();
  auto jac = [this](int r, int c) {
    jac_row_.push_back(r);
    jac_col_.push_back(c);
  };
  auto hess = [this](int r, int c) {
    hess_row_.push_back(std::max(r, c));
    hess_col_.push_back(std::min(r, c));
  };
  for (int i = 0; i < na; ++i) {
    const ObcaNlpAgent& agent = problem_.agents[static_cast<size_t>(i)];
    for (int l = 1; l <= horizon_; ++l) {
      const Block& b = block(i, l);
      const OcpQpStage& prev = agent.qp.stages[static_cast<size_t>(l - 1)];
      const OcpQpStage& st = agent.qp.stages[static_cast<size_t>(l)];
      for (int r = 0; r < kNx; ++r) {
        const int row = b.row + r;
        if (l > 1) {
          const int xp = block(i, l - 1).x;
          for (int j = 0; j < kNx; ++j) {
            if (prev.A(r, j) != 0.0) jac(row, xp + j);
          }
        }
        for (int j = 0; j < kNu; ++j) {
          if (prev.B(r, j) != 0.0) jac(row, b.u + j);
        }
        jac(row, b.x + r);
      }
      for (size_t s = 0; s < b.sx_state.size(); ++s) {
        if (b.sx_up[s] >= 0) {
          jac(b.sx_up[s], b.x + b.sx_state[s]);
          jac(b.sx_up[s], b.sx_var[s]);
        }
        if (b.sx_lo[s] >= 0) {
          jac(b.sx_lo[s], b.x + b.sx_state[s]);
          jac(b.sx_lo[s], b.sx_var[s]);
        }
      }
      for (size_t a = 0; a < agent.avoid.size(); ++a) {
        const ObcaAvoidance& av = agent.avoid[a];
        const int nf = av.shape->num_halfspaces();
        for (int d = 0; d < 3; ++d) jac(b.dist_row[a], b.x + d);
        for (int k = 0; k < nf; ++k) jac(b.dist_row[a], b.lam[a] + k);
        if (b.slack[a] >= 0) jac(b.dist_row[a], b.slack[a]);
        if (av.other_agent >= 0) {
          const int xo = block(av.other_agent, l).x;
          for (int d = 0; d < 3; ++d) jac(b.dist_row[a], xo + d);
        }
        for (int k = 0; k < nf; ++k) jac(b.norm_row[a], b.lam[a] + k);
      }

      // Hessian structure (lower triangle).
      for (int c = 0; c < kNx; ++c) {
        for (int r = c; r < kNx; ++r) {
          if (st.Q(r, c) != 0.0 || st.Q(c, r) != 0.0) hess(b.x + r, b.x + c);
        }
      }
      for (int c = 0; c < kNu; ++c) {
        for (int r = c; r < kNu; ++r) {
          if (prev.R(r, c) != 0.0 || prev.R(c, r) != 0.0) hess(b.u + r, b.u + c);
        }
      }
      for (size_t s = 0; s < b.sx_state.size(); ++s) {
        if (st.x_soft_l2[b.sx_state[s]] > 0) hess(b.sx_var[s], b.sx_var[s]);
      }
      for (size_t a = 0; a < agent.avoid.size(); ++a) {
        const ObcaAvoidance& av = agent.avoid[a];
        const int nf = av.shape->num_halfspaces();
        if (b.slack[a] >= 0 && av.slack_l2 > 0) hess(b.slack[a], b.slack[a]);
        for (int k = 0; k < nf; ++k) {
          for (int d = 0; d < 3; ++d) hess(b.lam[a] + k, b.x + d);
        }
        if (av.other_agent >= 0) {
          const int xo = block(av.other_agent, l).x;
          for (int k = 0; k < nf; ++k) {
            for (int d = 0; d < 3; ++d) hess(b.lam[a] + k, xo + d);
          }
        }
        for (int c = 0; c < nf; ++c) {
          for (int r = c; r < nf; ++r) hess(b.lam[a] + r, b.lam[a] + c);
        }
      }
    }
  }
}

double ObcaNlpEvaluator::Objective(const Eigen::VectorXd& z) const {
  double f = 0.0;
  for (size_t i = 0; i < problem_.agents.size(); ++i) {
    const ObcaNlpAgent& agent = problem_.agents[i];
    for (int l = 1; l <= horizon_; ++l) {
      const Block& b = block(static_cast<int>(i), l);
      const OcpQpStage& prev = agent.qp.stages[static_cast<size_t>(l - 1)];
      const OcpQpStage& st = agent.qp.stages[static_cast<size_t>(l)];
      const auto x = z.segment<kNx>(b.x);
      const auto u = z.segment<kNu>(b.u);
      f += 0.5 * x.dot(st.Q * x) + st.q.dot(x) + 0.5 * u.dot(prev.R * u) + prev.r.dot(u);
      for (size_t s = 0; s < b.sx_state.size(); ++s) {
        const double sv = z[b.sx_var[s]];
        f += 0.5 * st.x_soft_l2[b.sx_state[s]] * sv * sv + st.x_soft_l1[b.sx_state[s]] * sv;
      }
      for (size_t a = 0; a < agent.avoid.size(); ++a) {
        if (b.slack[a] < 0) continue;
        const double sv = z[b.slack[a]];
        f += 0.5 * agent.avoid[a].slack_l2 * sv * sv + agent.avoid[a].slack_l1 * sv;
      }
    }
  }
  return f;
}

Eigen::VectorXd ObcaNlpEvaluator::Gradient(const Eigen::VectorXd& z) const {
  Eigen::VectorXd g = Eigen::VectorXd::Zero(n_);
  for (size_t i = 0; i < problem_.agents.size(); ++i) {
    const ObcaNlpAgent& agent = problem_.agents[i];
    for (int l = 1; l <= horizon_; ++l) {
      const Block& b = block(static_cast<int>(i), l);
      const OcpQpStage& prev = agent.qp.stages[static_cast<size_t>(l - 1)];
      const OcpQpStage& st = agent.qp.stages[static_cast<size_t>(l)];
      g.segment<kNx>(b.x) = 0.5 * (st.Q + st.Q.transpose()) * z.segment<kNx>(b.x) + st.q;
      g.segment<kNu>(b.u) = 0.5 * (prev.R + prev.R.transpose()) * z.segment<kNu>(b.u) + prev.r;
      for (size_t s = 0; s < b.sx_state.size(); ++s) {
        g[b.sx_var[s]] = st.x_soft_l2[b.sx_state[s]] * z[b.sx_var[s]] + st.x_soft_l1[b.sx_state[s]];
      }
      for (size_t a = 0; a < agent.avoid.size(); ++a) {
        if (b.slack[a] < 0) continue;
        g[b.slack[a]] = agent.avoid[a].slack_l2 * z[b.slack[a]] + agent.avoid[a].slack_l1;
      }
    }
  }
  return g;
}

Eigen::VectorXd ObcaNlpEvaluator::Constraints(const Eigen::VectorXd& z) const {
  Eigen::VectorXd g = Eigen::VectorXd::Zero(m_);
  for (size_t i = 0; i < problem_.agents.size(); ++i) {
    const ObcaNlpAgent& agent = problem_.agents[i];
    for (int l = 1; l <= horizon_; ++l) {
      const Block& b = block(static_cast<int>(i), l);
      const OcpQpStage& prev = agent.qp.stages[static_cast<size_t>(l - 1)];
      const Eigen::Matrix<double, kNx, 1> xp =
          l == 1
              ? Eigen::Matrix<double, kNx, 1>(agent.qp.x0)
              : Eigen::Matrix<double, kNx, 1>(z.segment<kNx>(block(static_cast<int>(i), l - 1).x));
      g.segment<kNx>(b.row) =
          prev.A * xp + prev.B * z.segment<kNu>(b.u) + prev.c - z.segment<kNx>(b.x);
      for (size_t s = 0; s < b.sx_state.size(); ++s) {
        const double xs = z[b.x + b.sx_state[s]];
        const double sv = z[b.sx_var[s]];
        if (b.sx_up[s] >= 0) g[b.sx_up[s]] = xs - sv;
        if (b.sx_lo[s] >= 0) g[b.sx_lo[s]] = xs + sv;
      }
      const Vec3 p = z.segment<3>(b.x);
      for (size_t a = 0; a < agent.avoid.size(); ++a) {
        const ObcaAvoidance& av = agent.avoid[a];
        const Eigen::MatrixX3d& G = av.shape->A();
        const Eigen::VectorXd& h = av.shape->b();
        const int nf = av.shape->num_halfspaces();
        const Vec3 c = av.other_agent >= 0 ? Vec3(z.segment<3>(block(av.other_agent, l).x))
                                           : av.offsets[static_cast<size_t>(l - 1)];
        const auto lam = z.segment(b.lam[a], nf);
        double v = (G * (p - c) - h).dot(lam);
        if (b.slack[a] >= 0) v += z[b.slack[a]];
        g[b.dist_row[a]] = v;
        g[b.norm_row[a]] = (G.transpose() * lam).squaredNorm();
      }
    }
  }
  return g;
}

void ObcaNlpEvaluator::JacobianValues(const Eigen::VectorXd& z, double* values) const {
  size_t e = 0;
  auto put = [&](double v) { values[e++] = v; };
  for (size_t i = 0; i < problem_.agents.size(); ++i) {
    const ObcaNlpAgent& agent = problem_.agents[i];
    for (int l = 1; l <= horizon_; ++l) {
      const Block& b = block(static_cast<int>(i), l);
      const OcpQpStage& prev = agent.qp.stages[static_cast<size_t>(l - 1)];
      for (int r = 0; r < kNx; ++r) {
        if (l > 1) {
          for (int j = 0; j < kNx; ++j) {
            if (prev.A(r, j) != 0.0) put(prev.A(r, j));
          }
        }
        for (int j = 0; j < kNu; ++j) {
          if (prev.B(r, j) != 0.0) put(prev.B(r, j));
        }
        put(-1.0);
      }
      for (size_t s = 0; s < b.sx_state.size(); ++s) {
        if (b.sx_up[s] >= 0) {
          put(1.0);
          put(-1.0);
        }
        if (b.sx_lo[s] >= 0) {
          put(1.0);
          put(1.0);
        }
      }
      const Vec3 p = z.segment<3>(b.x);
      for (size_t a = 0; a < agent.avoid.size(); ++a) {
        const ObcaAvoidance& av = agent.avoid[a];
        const Eigen::MatrixX3d& G = av.shape->A();
        const Eigen::VectorXd& h = av.shape->b();
        const int nf = av.shape->num_halfspaces();
        const Vec3 c = av.other_agent >= 0 ? Vec3(z.segment<3>(block(av.other_agent, l).x))
                                           : av.offsets[static_cast<size_t>(l - 1)];
        const Eigen::VectorXd lam = z.segment(b.lam[a], nf);
        const Vec3 gt_lam = G.transpose() * lam;
        const Eigen::VectorXd resid = G * (p - c) - h;
        for (int d = 0; d < 3; ++d) put(gt_lam[d]);
        for (int k = 0; k < nf; ++k) put(resid[k]);
        if (b.slack[a] >= 0) put(1.0);
        if (av.other_agent >= 0) {
          for (int d = 0; d < 3; ++d) put(-gt_lam[d]);
        }
        const Eigen::VectorXd ggl = 2.0 * (G * gt_lam);
        for (int k = 0; k < nf; ++k) put(ggl[k]);
      }
    }
  }
}

void ObcaNlpEvaluator::HessianValues(const Eigen::VectorXd& z, double sigma,
                                     const Eigen::VectorXd& y, double* values) const {
  (void)z;  // the Hessian of the Lagrangian does not depend on z (bilinear and quadratic terms)
  size_t e = 0;
  auto put = [&](double v) { values[e++] = v; };
  for (size_t i = 0; i < problem_.agents.size(); ++i) {
    const ObcaNlpAgent& agent = problem_.agents[i];
    for (int l = 1; l <= horizon_; ++l) {
      const Block& b = block(static_cast<int>(i), l);
      const OcpQpStage& prev = agent.qp.stages[static_cast<size_t>(l - 1)];
      const OcpQpStage& st = agent.qp.stages[static_cast<size_t>(l)];
      for (int c = 0; c < kNx; ++c) {
        for (int r = c; r < kNx; ++r) {
          if (st.Q(r, c) != 0.0 || st.Q(c, r) != 0.0) put(sigma * 0.5 * (st.Q(r, c) + st.Q(c, r)));
        }
      }
      for (int c = 0; c < kNu; ++c) {
        for (int r = c; r < kNu; ++r) {
          if (prev.R(r, c) != 0.0 || prev.R(c, r) != 0.0) {
            put(sigma * 0.5 * (prev.R(r, c) + prev.R(c, r)));
          }
        }
      }
      for (size_t s = 0; s < b.sx_state.size(); ++s) {
        if (st.x_soft_l2[b.sx_state[s]] > 0) put(sigma * st.x_soft_l2[b.sx_state[s]]);
      }
      for (size_t a = 0; a < agent.avoid.size(); ++a) {
        const ObcaAvoidance& av = agent.avoid[a];
        const Eigen::MatrixX3d& G = av.shape->A();
        const int nf = av.shape->num_halfspaces();
        const double yd = y[b.dist_row[a]];
        const double yn = y[b.norm_row[a]];
        if (b.slack[a] >= 0 && av.slack_l2 > 0) put(sigma * av.slack_l2);
        for (int k = 0; k < nf; ++k) {
          for (int d = 0; d < 3; ++d) put(yd * G(k, d));
        }
        if (av.other_agent >= 0) {
          for (int k = 0; k < nf; ++k) {
            for (int d = 0; d < 3; ++d) put(-yd * G(k, d));
          }
        }
        for (int c = 0; c < nf; ++c) {
          for (int r = c; r < nf; ++r) put(2.0 * yn * G.row(r).dot(G.row(c)));
        }
      }
    }
  }
}

Eigen::MatrixXd ObcaNlpEvaluator::DenseJacobian(const Eigen::VectorXd& z) const {
  std::vector<double> v(jac_row_.size());
  JacobianValues(z, v.data());
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(m_, n_);
  for (size_t e = 0; e < v.size(); ++e) J(jac_row_[e], jac_col_[e]) += v[e];
  return J;
}

Eigen::MatrixXd ObcaNlpEvaluator::DenseHessian(const Eigen::VectorXd& z, double sigma,
                                               const Eigen::VectorXd& y) const {
  std::vector<double> v(hess_row_.size());
  HessianValues(z, sigma, y, v.data());
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n_, n_);
  for (size_t e = 0; e < v.size(); ++e) {
    H(hess_row_[e], hess_col_[e]) += v[e];
    if (hess_row_[e] != hess_col_[e]) H(hess_col_[e], hess_row_[e]) += v[e];
  }
  return H;
}

void ObcaNlpEvaluator::Bounds(Eigen::VectorXd* z_lo, Eigen::VectorXd* z_hi, Eigen::VectorXd* g_lo,
                              Eigen::VectorXd* g_hi) const {
  z_lo->setConstant(n_, -kInf);
  z_hi->setConstant(n_, kInf);
  g_lo->setConstant(m_, -kInf);
  g_hi->setConstant(m_, kInf);
  for (size_t i = 0; i < problem_.agents.size(); ++i) {
    const ObcaNlpAgent& agent = problem_.agents[i];
    for (int l = 1; l <= horizon_; ++l) {
      const Block& b = block(static_cast<int>(i), l);
      const OcpQpStage& prev = agent.qp.stages[static_cast<size_t>(l - 1)];
      const OcpQpStage& st = agent.qp.stages[static_cast<size_t>(l)];
      for (int s = 0; s < kNx; ++s) {
        if (st.StateBoundSoft(s)) continue;
        (*z_lo)[b.x + s] = st.x_lo[s];
        (*z_hi)[b.x + s] = st.x_hi[s];
      }
      z_lo->segment<kNu>(b.u) = prev.u_lo;
      z_hi->segment<kNu>(b.u) = prev.u_hi;
      g_lo->segment<kNx>(b.row).setZero();
      g_hi->segment<kNx>(b.row).setZero();
      for (size_t s = 0; s < b.sx_state.size(); ++s) {
        (*z_lo)[b.sx_var[s]] = 0.0;
        if (b.sx_up[s] >= 0) (*g_hi)[b.sx_up[s]] = st.x_hi[b.sx_state[s]];
        if (b.sx_lo[s] >= 0) (*g_lo)[b.sx_lo[s]] = st.x_lo[b.sx_state[s]];
      }
      for (size_t a = 0; a < agent.avoid.size(); ++a) {
        const int nf = agent.avoid[a].shape->num_halfspaces();
        z_lo->segment(b.lam[a], nf).setZero();
        if (b.slack[a] >= 0) (*z_lo)[b.slack[a]] = 0.0;
        (*g_lo)[b.dist_row[a]] = agent.avoid[a].d_min;
        (*g_hi)[b.norm_row[a]] = 1.0;
      }
    }
  }
}

ObcaNlpSolution ObcaNlpEvaluator::HoldGuess() const {
  ObcaNlpSolution s;
  for (const ObcaNlpAgent& agent : problem_.agents) {
    s.x.emplace_back(static_cast<size_t>(horizon_) + 1, agent.qp.x0);
    s.u.emplace_back(static_cast<size_t>(horizon_), Eigen::VectorXd::Zero(kNu));
  }
  return s;
}

Eigen::VectorXd ObcaNlpEvaluator::Pack(const ObcaNlpSolution& guess) const {
  const size_t na = problem_.agents.size();
  const bool primal_ok = [&] {
    if (guess.x.size() != na || guess.u.size() != na) return false;
    for (size_t i = 0; i < na; ++i) {
      if (guess.x[i].size() != static_cast<size_t>(horizon_) + 1 ||
          guess.u[i].size() != static_cast<size_t>(horizon_)) {
        return false;
      }
      for (const auto& v : guess.x[i]) {
        if (v.size() != kNx || !v.allFinite()) return false;
      }
      for (const auto& v : guess.u[i]) {
        if (v.size() != kNu || !v.allFinite()) return false;
      }
    }
    return true;
  }();
  const ObcaNlpSolution hold = primal_ok ? ObcaNlpSolution{} : HoldGuess();
  const ObcaNlpSolution& g = primal_ok ? guess : hold;
  Eigen::VectorXd z = Eigen::VectorXd::Zero(n_);
  for (size_t i = 0; i < na; ++i) {
    const ObcaNlpAgent& agent = problem_.agents[i];
    for (int l = 1; l <= horizon_; ++l) {
      const Block& b = block(static_cast<int>(i), l);
      const OcpQpStage& st = agent.qp.stages[static_cast<size_t>(l)];
      const Eigen::VectorXd& x = g.x[i][static_cast<size_t>(l)];
      z.segment<kNx>(b.x) = x;
      z.segment<kNu>(b.u) = g.u[i][static_cast<size_t>(l - 1)];
      for (size_t s = 0; s < b.sx_state.size(); ++s) {
        const int k = b.sx_state[s];
        z[b.sx_var[s]] = std::max({0.0, st.x_lo[k] - x[k], x[k] - st.x_hi[k]});
      }
      for (size_t a = 0; a < agent.avoid.size(); ++a) {
        const ObcaAvoidance& av = agent.avoid[a];
        const int nf = av.shape->num_halfspaces();
        const Vec3 p = x.head<3>();
        const Vec3 c =
            av.other_agent >= 0
                ? Vec3(g.x[static_cast<size_t>(av.other_agent)][static_cast<size_t>(l)].head<3>())
                : av.offsets[static_cast<size_t>(l - 1)];
        Eigen::VectorXd lam;
        const bool have_lambda =
            g.lambda.size() == na && g.lambda[i].size() == static_cast<size_t>(horizon_) &&
            g.lambda[i][static_cast<size_t>(l - 1)].size() == agent.avoid.size() &&
            g.lambda[i][static_cast<size_t>(l - 1)][a].size() == nf &&
            g.lambda[i][static_cast<size_t>(l - 1)][a].allFinite();
        if (have_lambda) {
          lam = g.lambda[i][static_cast<size_t>(l - 1)][a].cwiseMax(0.0);
        } else {
          lam = ComputePolytopeDual(*av.shape, p - c).lambda;
        }
        z.segment(b.lam[a], nf) = lam;
        if (b.slack[a] >= 0) {
          const double value = (av.shape->A() * (p - c) - av.shape->b()).dot(lam);
          z[b.slack[a]] = std::max(0.0, av.d_min - value);
        }
      }
    }
  }
  return z;
}

void ObcaNlpEvaluator::Unpack(const Eigen::VectorXd& z, ObcaNlpSolution* solution) const {
  const size_t na = problem_.agents.size();
  const size_t nh = static_cast<size_t>(horizon_);
  solution->x.assign(na, {});
  solution->u.assign(na, {});
  solution->lambda.assign(na, {});
  solution->slack.assign(na, {});
  for (size_t i = 0; i < na; ++i) {
    const ObcaNlpAgent& agent = problem_.agents[i];
    solution->x[i].resize(nh + 1);
    solution->u[i].resize(nh);
    solution->lambda[i].resize(nh);
    solution->slack[i].resize(nh);
    solution->x[i][0] = agent.qp.x0;
    for (int l = 1; l <= horizon_; ++l) {
      const Block& b = block(static_cast<int>(i), l);
      const size_t ls = static_cast<size_t>(l);
      solution->x[i][ls] = z.segment<kNx>(b.x);
      solution->u[i][ls - 1] = z.segment<kNu>(b.u);
      auto& lam = solution->lambda[i][ls - 1];
      auto& sl = solution->slack[i][ls - 1];
      lam.resize(agent.avoid.size());
      sl.assign(agent.avoid.size(), 0.0);
      for (size_t a = 0; a < agent.avoid.size(); ++a) {
        lam[a] = z.segment(b.lam[a], agent.avoid[a].shape->num_halfspaces());
        if (b.slack[a] >= 0) sl[a] = z[b.slack[a]];
      }
    }
  }
  solution->objective = Objective(z);
}

void ObcaNlpEvaluator::ShiftVariables(Eigen::VectorXd* z) const {
  if (!uniform_ || z->size() != n_) return;
  for (size_t i = 0; i < blocks_.size(); ++i) {
    for (int l = 1; l < horizon_; ++l) {
      const Block& to = block(static_cast<int>(i), l);
      const Block& from = block(static_cast<int>(i), l + 1);
      z->segment(to.var, to.nvar) = z->segment(from.var, from.nvar).eval();
    }
  }
}

void ObcaNlpEvaluator::ShiftRows(Eigen::VectorXd* y) const {
  if (!uniform_ || y->size() != m_) return;
  for (size_t i = 0; i < blocks_.size(); ++i) {
    for (int l = 1; l < horizon_; ++l) {
      const Block& to = block(static_cast<int>(i), l);
      const Block& from = block(static_cast<int>(i), l + 1);
      y->segment(to.row, to.nrow) = y->segment(from.row, from.nrow).eval();
    }
  }
}

// --- IPOPT --------------------------------------------------------------------------------------

std::string ObcaNlpSummary::BriefReport() const {
  char buffer[320];
  std::snprintf(buffer, sizeof(buffer),
                "NLP %s: %d iterations, objective %.9e, violation %.2e, %.3f ms, %d variables, "
                "%d constraints, %d + %d nonzeros",
                ToString(status), iterations, objective, constraint_violation, solve_time_s * 1e3,
                num_variables, num_constraints, jacobian_nonzeros, hessian_nonzeros);
  std::string report(buffer);
  if (!message.empty()) report += std::string(" (") + message + ")";
  return report;
}

namespace {

using Ipopt::Index;
using Ipopt::Number;

class ObcaTnlp final : public Ipopt::TNLP {
 public:
  const ObcaNlpEvaluator* eval = nullptr;
  Eigen::VectorXd start_z, start_zl, start_zu, start_y;
  bool have_duals = false;
  std::optional<Clock::time_point> deadline;
  bool budget_hit = false;
  int iterations = 0;
  bool have_result = false;
  Eigen::VectorXd res_z, res_zl, res_zu, res_y;
  double res_obj = 0.0;

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    n = eval->num_variables();
    m = eval->num_constraints();
    nnz_jac_g = eval->jacobian_nonzeros();
    nnz_h_lag = eval->hessian_nonzeros();
    index_style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Index n, Number* xl, Number* xu, Index m, Number* gl, Number* gu) override {
    Eigen::VectorXd zl, zu, glo, ghi;
    eval->Bounds(&zl, &zu, &glo, &ghi);
    for (Index i = 0; i < n; ++i) {
      xl[i] = ToIpopt(zl[i]);
      xu[i] = ToIpopt(zu[i]);
    }
    for (Index i = 0; i < m; ++i) {
      gl[i] = ToIpopt(glo[i]);
      gu[i] = ToIpopt(ghi[i]);
    }
    return true;
  }
  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number* z_L, Number* z_U,
                          Index m, bool init_lambda, Number* lambda) override {
    if ((init_z || init_lambda) && !have_duals) return false;
    if (init_x) std::copy(start_z.data(), start_z.data() + n, x);
    if (init_z) {
      std::copy(start_zl.data(), start_zl.data() + n, z_L);
      std::copy(start_zu.data(), start_zu.data() + n, z_U);
    }
    if (init_lambda) std::copy(start_y.data(), start_y.data() + m, lambda);
    return true;
  }
  bool eval_f(Index n, const Number* x, bool, Number& obj_value) override {
    obj_value = eval->Objective(Eigen::Map<const Eigen::VectorXd>(x, n));
    return std::isfinite(obj_value);
  }
  bool eval_grad_f(Index n, const Number* x, bool, Number* grad_f) override {
    Eigen::Map<Eigen::VectorXd>(grad_f, n) =
        eval->Gradient(Eigen::Map<const Eigen::VectorXd>(x, n));
    return true;
  }
  bool eval_g(Index n, const Number* x, bool, Index m, Number* g) override {
    Eigen::Map<Eigen::VectorXd>(g, m) = eval->Constraints(Eigen::Map<const Eigen::VectorXd>(x, n));
    return true;
  }
  bool eval_jac_g(Index n, const Number* x, bool, Index, Index, Index* iRow, Index* jCol,
                  Number* values) override {
    if (values == nullptr) {
      std::copy(eval->jacobian_rows().begin(), eval->jacobian_rows().end(), iRow);
      std::copy(eval->jacobian_cols().begin(), eval->jacobian_cols().end(), jCol);
    } else {
      eval->JacobianValues(Eigen::Map<const Eigen::VectorXd>(x, n), values);
    }
    return true;
  }
  bool eval_h(Index n, const Number* x, bool, Number obj_factor, Index m, const Number* lambda,
              bool, Index, Index* iRow, Index* jCol, Number* values) override {
    if (values == nullptr) {
      std::copy(eval->hessian_rows().begin(), eval->hessian_rows().end(), iRow);
      std::copy(eval->hessian_cols().begin(), eval->hessian_cols().end(), jCol);
    } else {
      const Eigen::VectorXd z =
          x ? Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(x, n)) : Eigen::VectorXd::Zero(n);
      const Eigen::VectorXd y = lambda
                                    ? Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(lambda, m))
                                    : Eigen::VectorXd::Zero(m);
      eval->HessianValues(z, obj_factor, y, values);
    }
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number* z_L,
                         const Number* z_U, Index m, const Number*, const Number* lambda,
                         Number obj_value, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    res_z = Eigen::Map<const Eigen::VectorXd>(x, n);
    res_zl = Eigen::Map<const Eigen::VectorXd>(z_L, n);
    res_zu = Eigen::Map<const Eigen::VectorXd>(z_U, n);
    res_y = Eigen::Map<const Eigen::VectorXd>(lambda, m);
    res_obj = obj_value;
    have_result = true;
  }
  bool intermediate_callback(Ipopt::AlgorithmMode, Index iter, Number, Number, Number, Number,
                             Number, Number, Number, Number, Index, const Ipopt::IpoptData*,
                             Ipopt::IpoptCalculatedQuantities*) override {
    iterations = iter;
    if (deadline && Clock::now() > *deadline) {
      budget_hit = true;
      return false;
    }
    return true;
  }
};

}  // namespace

struct ObcaIpoptSolver::Impl {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app;
  bool initialized = false;
  std::string output_file_open;
  // Last solution (primal-dual) and the evaluator it belongs to (for shifting).
  std::unique_ptr<ObcaNlpEvaluator> last_eval;
  Eigen::VectorXd z, zl, zu, y;
  bool have_previous = false;
};

ObcaIpoptSolver::ObcaIpoptSolver() : impl_(std::make_unique<Impl>()) {
  try {
    impl_->app = new Ipopt::IpoptApplication(/*create_console_out=*/false);
    Ipopt::SmartPtr<Ipopt::OptionsList> o = impl_->app->Options();
    bool ok = o->SetIntegerValue("print_level", 0) && o->SetStringValue("sb", "yes") &&
              o->SetStringValue("print_user_options", "no") &&
              o->SetStringValue("linear_solver", "mumps") &&
              o->SetStringValue("hessian_approximation", "exact");
    std::istringstream no_options;
    impl_->initialized = ok && impl_->app->Initialize(no_options) == Ipopt::Solve_Succeeded;
  } catch (...) {
    impl_->initialized = false;
  }
}

ObcaIpoptSolver::~ObcaIpoptSolver() = default;

void ObcaIpoptSolver::ShiftWarmStart() {
  if (!impl_->have_previous || !impl_->last_eval) return;
  impl_->last_eval->ShiftVariables(&impl_->z);
  impl_->last_eval->ShiftVariables(&impl_->zl);
  impl_->last_eval->ShiftVariables(&impl_->zu);
  impl_->last_eval->ShiftRows(&impl_->y);
}

void ObcaIpoptSolver::ResetWarmStart() { impl_->have_previous = false; }

ObcaNlpSummary ObcaIpoptSolver::Solve(const ObcaNlpProblem& problem,
                                      const ObcaIpoptOptions& options, ObcaNlpSolution* solution) {
  const Clock::time_point start = Clock::now();
  ObcaNlpSummary summary;
  std::string error;
  if (solution == nullptr) {
    summary.message = "solution is null";
    return summary;
  }
  if (!impl_->initialized) {
    summary.message = "IPOPT initialisation failed";
    return summary;
  }
  if (!problem.IsValid(&error)) {
    summary.message = "invalid problem: " + error;
    return summary;
  }
  if (!(options.tolerance > 0) || options.max_iterations <= 0) {
    summary.message = "invalid options";
    return summary;
  }
  try {
    auto eval = std::make_unique<ObcaNlpEvaluator>(problem);
    summary.num_variables = eval->num_variables();
    summary.num_constraints = eval->num_constraints();
    summary.jacobian_nonzeros = eval->jacobian_nonzeros();
    summary.hessian_nonzeros = eval->hessian_nonzeros();

    Ipopt::SmartPtr<ObcaTnlp> tnlp = new ObcaTnlp();
    tnlp->eval = eval.get();
    const bool warm =
        options.warm_start && impl_->have_previous && impl_->z.size() == eval->num_variables() &&
        impl_->y.size() == eval->num_constraints() && impl_->z.allFinite() && impl_->y.allFinite();
    if (warm) {
      tnlp->start_z = impl_->z;
      tnlp->start_zl = impl_->zl;
      tnlp->start_zu = impl_->zu;
      tnlp->start_y = impl_->y;
      tnlp->have_duals = true;
    } else {
      tnlp->start_z = eval->Pack(*solution);
      tnlp->have_duals = false;
    }
    if (options.time_budget_s > 0 && std::isfinite(options.time_budget_s)) {
      tnlp->deadline = start + std::chrono::duration_cast<Clock::duration>(
                                   std::chrono::duration<double>(options.time_budget_s));
    }

    Ipopt::SmartPtr<Ipopt::OptionsList> o = impl_->app->Options();
    o->SetNumericValue("tol", options.tolerance);
    o->SetNumericValue("acceptable_tol", 100 * options.tolerance);
    o->SetIntegerValue("max_iter", options.max_iterations);
    o->SetStringValue("derivative_test", options.derivative_test);
    if (options.derivative_test != "none") {
      // The checker evaluates at a random point around the start (radius 10 by default), where
      // a quadratic objective is ~1e4 and forward differences lose ~1e-3 to round-off.
      o->SetNumericValue("point_perturbation_radius", 1.0);
      o->SetNumericValue("derivative_test_perturbation", 1e-7);
    }
    o->SetStringValue("warm_start_init_point", warm ? "yes" : "no");
    if (warm) {
      o->SetNumericValue("mu_init", options.warm_mu_init);
      o->SetNumericValue("warm_start_bound_push", 1e-6);
      o->SetNumericValue("warm_start_bound_frac", 1e-6);
      o->SetNumericValue("warm_start_slack_bound_push", 1e-6);
      o->SetNumericValue("warm_start_slack_bound_frac", 1e-6);
      o->SetNumericValue("warm_start_mult_bound_push", 1e-6);
    } else {
      o->SetNumericValue("mu_init", 0.1);
    }
    Ipopt::ApplicationReturnStatus status;
    {
      std::lock_guard lock(IpoptProcessLock());  // shared with the QP backend
      if (!options.output_file.empty() && options.output_file != impl_->output_file_open) {
        impl_->app->OpenOutputFile(options.output_file,
                                   static_cast<Ipopt::EJournalLevel>(options.file_print_level));
        impl_->output_file_open = options.output_file;
      }
      status = impl_->app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(GetRawPtr(tnlp)));
    }
    summary.iterations = tnlp->iterations;
    Ipopt::SmartPtr<Ipopt::SolveStatistics> stats = impl_->app->Statistics();
    if (Ipopt::IsValid(stats)) summary.iterations = stats->IterationCount();
    switch (status) {
      case Ipopt::Solve_Succeeded:
      case Ipopt::Solved_To_Acceptable_Level:
        summary.status = NlpStatus::kSolved;
        break;
      case Ipopt::Maximum_Iterations_Exceeded:
        summary.status = NlpStatus::kMaxIterations;
        break;
      case Ipopt::Infeasible_Problem_Detected:
        summary.status = NlpStatus::kInfeasible;
        break;
      case Ipopt::Maximum_CpuTime_Exceeded:
        summary.status = NlpStatus::kTimeBudgetExceeded;
        break;
      case Ipopt::User_Requested_Stop:
        summary.status =
            tnlp->budget_hit ? NlpStatus::kTimeBudgetExceeded : NlpStatus::kNumericalError;
        break;
      default:
        summary.status = NlpStatus::kNumericalError;
        break;
    }
    summary.message = "IPOPT status " + std::to_string(static_cast<int>(status));
    if (tnlp->have_result && tnlp->res_z.allFinite()) {
      eval->Unpack(tnlp->res_z, solution);
      summary.objective = solution->objective;
      Eigen::VectorXd zl, zu, glo, ghi;
      eval->Bounds(&zl, &zu, &glo, &ghi);
      const Eigen::VectorXd g = eval->Constraints(tnlp->res_z);
      double viol = 0.0;
      for (int r = 0; r < g.size(); ++r) viol = std::max({viol, glo[r] - g[r], g[r] - ghi[r]});
      summary.constraint_violation = viol;
      if (summary.ok()) {
        impl_->z = tnlp->res_z;
        impl_->zl = tnlp->res_zl;
        impl_->zu = tnlp->res_zu;
        impl_->y = tnlp->res_y;
        impl_->have_previous = true;
        impl_->last_eval = std::move(eval);
      } else {
        impl_->have_previous = false;
      }
    } else {
      if (summary.ok()) summary.status = NlpStatus::kNumericalError;
      impl_->have_previous = false;
    }
  } catch (const std::exception& e) {
    summary.status = NlpStatus::kNumericalError;
    summary.message = std::string("exception: ") + e.what();
    impl_->have_previous = false;
  } catch (...) {
    summary.status = NlpStatus::kNumericalError;
    summary.message = "unknown exception";
    impl_->have_previous = false;
  }
  summary.solve_time_s = std::chrono::duration<double>(Clock::now() - start).count();
  if (!summary.ok() && LogEnabled(LogLevel::kDebug)) {
    Log(LogLevel::kDebug, "ObcaIpoptSolver: " + summary.BriefReport());
  }
  return summary;
}

}  // namespace swarmpc
