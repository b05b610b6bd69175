#include "swarmpc/nlp/obca_nlp.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "obca_ipopt_solve.h"
#include "swarmpc/common/check.h"

namespace swarmpc {
namespace {

/// The warm-start shift along each agent's horizon: every block's segment of `v` (first index
/// `start`, size `count`) takes the next block's; the last is kept.
template <class Block>
void ShiftBlocks(const std::vector<std::vector<Block>>& blocks, int Block::*start,
                 int Block::*count, Eigen::VectorXd* v) {
  for (const std::vector<Block>& agent : blocks) {
    for (size_t k = 0; k + 1 < agent.size(); ++k) {
      v->segment(agent[k].*start, agent[k].*count) =
          v->segment(agent[k + 1].*start, agent[k + 1].*count).eval();
    }
  }
}

}  // namespace

// --- problem -----------------------------------------------------------------------------------

bool ObcaNlpProblem::IsValid(std::string* error) const {
  if (agents.empty()) return Invalid(error, "no agents");
  const int n_h = agents[0].qp.horizon();
  if (n_h < 1) return Invalid(error, "horizon must be >= 1");
  for (size_t i = 0; i < agents.size(); ++i) {
    const ObcaNlpAgent& a = agents[i];
    const std::string who = "agent " + std::to_string(i) + ": ";
    std::string qp_error;
    if (!a.qp.IsValid(&qp_error)) return Invalid(error, who + qp_error);
    if (a.qp.horizon() != n_h) return Invalid(error, who + "horizon differs");
    for (int k = 0; k <= n_h; ++k) {
      const OcpQpStage& st = a.qp.stages[static_cast<size_t>(k)];
      if (st.nx() != kNx) return Invalid(error, who + "needs 12 states on every stage");
      if (k < n_h && st.nu() != kNu) return Invalid(error, who + "needs 4 inputs on every stage");
      if (st.ng() != 0) return Invalid(error, who + "general rows are not supported");
      if (st.S.size() > 0 && st.S.cwiseAbs().maxCoeff() != 0.0) {
        return Invalid(error, who + "S must be zero");
      }
    }
    for (size_t j = 0; j < a.avoid.size(); ++j) {
      const ObcaAvoidance& av = a.avoid[j];
      const std::string which = who + "avoidance " + std::to_string(j) + ": ";
      if (!av.shape) return Invalid(error, which + "no shape");
      if (av.other_agent >= static_cast<int>(agents.size()) ||
          av.other_agent == static_cast<int>(i)) {
        return Invalid(error, which + "other_agent out of range");
      }
      if (av.other_agent < 0 && av.offsets.size() != static_cast<size_t>(n_h)) {
        return Invalid(error, which + "needs one offset per stage");
      }
      if (!(av.d_min >= 0) || !(av.slack_l2 >= 0) || !(av.slack_l1 >= 0)) {
        return Invalid(error, which + "d_min and slack weights must be >= 0");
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
      AddStageVariables(st, kNx, kNu, &b, &n_);
      for (const ObcaAvoidance& av : agent.avoid) {
        b.lam.push_back(n_);
        n_ += av.shape->num_halfspaces();
        b.slack.push_back(av.soft() ? n_++ : -1);
      }
      AddStageRows(st, kNx, &b, &m_);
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

  jac_row_.clear();
  jac_col_.clear();
  hess_row_.clear();
  hess_col_.clear();
  const Eigen::VectorXd zero_n = Eigen::VectorXd::Zero(n_);
  const Eigen::VectorXd zero_m = Eigen::VectorXd::Zero(m_);
  VisitJacobian(zero_n, RecordSparsity(&jac_row_, &jac_col_));
  VisitHessian(0.0, zero_m, RecordLowerSparsity(&hess_row_, &hess_col_));
}

template <typename Fn>
void ObcaNlpEvaluator::ForEachStage(Fn&& fn) const {
  for (size_t i = 0; i < problem_.agents.size(); ++i) {
    const ObcaNlpAgent& agent = problem_.agents[i];
    for (int l = 1; l <= horizon_; ++l) {
      fn(static_cast<int>(i), l, agent, block(static_cast<int>(i), l),
         agent.qp.stages[static_cast<size_t>(l - 1)], agent.qp.stages[static_cast<size_t>(l)]);
    }
  }
}

Vec3 ObcaNlpEvaluator::Center(const ObcaAvoidance& av, int l, const Eigen::VectorXd& z) const {
  return av.other_agent >= 0 ? Vec3(z.segment<3>(block(av.other_agent, l).x))
                             : av.offsets[static_cast<size_t>(l - 1)];
}

template <typename Put>
void ObcaNlpEvaluator::VisitJacobian(const Eigen::VectorXd& z, Put&& put) const {
  ForEachStage([&](int i, int l, const ObcaNlpAgent& agent, const Block& b, const OcpQpStage& prev,
                   const OcpQpStage&) {
    VisitStageJacobian(prev, b, l > 1 ? block(i, l - 1).x : -1, kNx, kNu, put);
    const Vec3 p = z.segment<3>(b.x);
    for (size_t a = 0; a < agent.avoid.size(); ++a) {
      const ObcaAvoidance& av = agent.avoid[a];
      const Eigen::MatrixX3d& G = av.shape->A();
      const int nf = av.shape->num_halfspaces();
      const Eigen::VectorXd lam = z.segment(b.lam[a], nf);
      const Vec3 gt_lam = G.transpose() * lam;
      const Vec3 c = Center(av, l, z);
      const Eigen::VectorXd resid = G * (p - c) - av.shape->b();
      for (int d = 0; d < 3; ++d) put(b.dist_row[a], b.x + d, gt_lam[d]);
      for (int k = 0; k < nf; ++k) put(b.dist_row[a], b.lam[a] + k, resid[k]);
      if (b.slack[a] >= 0) put(b.dist_row[a], b.slack[a], 1.0);
      if (av.other_agent >= 0) {
        const int xo = block(av.other_agent, l).x;
        for (int d = 0; d < 3; ++d) put(b.dist_row[a], xo + d, -gt_lam[d]);
      }
      const Eigen::VectorXd ggl = 2.0 * (G * gt_lam);
      for (int k = 0; k < nf; ++k) put(b.norm_row[a], b.lam[a] + k, ggl[k]);
    }
  });
}

template <typename Put>
void ObcaNlpEvaluator::VisitHessian(double sigma, const Eigen::VectorXd& y, Put&& put) const {
  ForEachStage([&](int, int l, const ObcaNlpAgent& agent, const Block& b, const OcpQpStage& prev,
                   const OcpQpStage& st) {
    for (int c = 0; c < kNx; ++c) {
      for (int r = c; r < kNx; ++r) {
        if (st.Q(r, c) != 0.0 || st.Q(c, r) != 0.0) {
          put(b.x + r, b.x + c, sigma * 0.5 * (st.Q(r, c) + st.Q(c, r)));
        }
      }
    }
    for (int c = 0; c < kNu; ++c) {
      for (int r = c; r < kNu; ++r) {
        if (prev.R(r, c) != 0.0 || prev.R(c, r) != 0.0) {
          put(b.u + r, b.u + c, sigma * 0.5 * (prev.R(r, c) + prev.R(c, r)));
        }
      }
    }
    for (size_t s = 0; s < b.sx_state.size(); ++s) {
      const double w = st.x_soft_l2[b.sx_state[s]];
      if (w > 0) put(b.sx_var[s], b.sx_var[s], sigma * w);
    }
    for (size_t a = 0; a < agent.avoid.size(); ++a) {
      const ObcaAvoidance& av = agent.avoid[a];
      const Eigen::MatrixX3d& G = av.shape->A();
      const int nf = av.shape->num_halfspaces();
      const double yd = y[b.dist_row[a]];
      const double yn = y[b.norm_row[a]];
      if (b.slack[a] >= 0 && av.slack_l2 > 0) put(b.slack[a], b.slack[a], sigma * av.slack_l2);
      for (int k = 0; k < nf; ++k) {
        for (int d = 0; d < 3; ++d) put(b.lam[a] + k, b.x + d, yd * G(k, d));
      }
      if (av.other_agent >= 0) {
        const int xo = block(av.other_agent, l).x;
        for (int k = 0; k < nf; ++k) {
          for (int d = 0; d < 3; ++d) put(b.lam[a] + k, xo + d, -yd * G(k, d));
        }
      }
      for (int c = 0; c < nf; ++c) {
        for (int r = c; r < nf; ++r) {
          put(b.lam[a] + r, b.lam[a] + c, 2.0 * yn * G.row(r).dot(G.row(c)));
        }
      }
    }
  });
}

double ObcaNlpEvaluator::Objective(const Eigen::VectorXd& z) const {
  double f = 0.0;
  ForEachStage([&](int, int, const ObcaNlpAgent& agent, const Block& b, const OcpQpStage& prev,
                   const OcpQpStage& st) {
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
  });
  return f;
}

Eigen::VectorXd ObcaNlpEvaluator::Gradient(const Eigen::VectorXd& z) const {
  Eigen::VectorXd g = Eigen::VectorXd::Zero(n_);
  ForEachStage([&](int, int, const ObcaNlpAgent& agent, const Block& b, const OcpQpStage& prev,
                   const OcpQpStage& st) {
    g.segment<kNx>(b.x) = 0.5 * (st.Q + st.Q.transpose()) * z.segment<kNx>(b.x) + st.q;
    g.segment<kNu>(b.u) = 0.5 * (prev.R + prev.R.transpose()) * z.segment<kNu>(b.u) + prev.r;
    for (size_t s = 0; s < b.sx_state.size(); ++s) {
      g[b.sx_var[s]] = st.x_soft_l2[b.sx_state[s]] * z[b.sx_var[s]] + st.x_soft_l1[b.sx_state[s]];
    }
    for (size_t a = 0; a < agent.avoid.size(); ++a) {
      if (b.slack[a] < 0) continue;
      g[b.slack[a]] = agent.avoid[a].slack_l2 * z[b.slack[a]] + agent.avoid[a].slack_l1;
    }
  });
  return g;
}

Eigen::VectorXd ObcaNlpEvaluator::Constraints(const Eigen::VectorXd& z) const {
  Eigen::VectorXd g = Eigen::VectorXd::Zero(m_);
  ForEachStage([&](int i, int l, const ObcaNlpAgent& agent, const Block& b, const OcpQpStage& prev,
                   const OcpQpStage&) {
    const Eigen::Matrix<double, kNx, 1> xp =
        l == 1 ? Eigen::Matrix<double, kNx, 1>(agent.qp.x0)
               : Eigen::Matrix<double, kNx, 1>(z.segment<kNx>(block(i, l - 1).x));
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
      const auto lam = z.segment(b.lam[a], av.shape->num_halfspaces());
      const Vec3 c = Center(av, l, z);
      double v = (av.shape->A() * (p - c) - av.shape->b()).dot(lam);
      if (b.slack[a] >= 0) v += z[b.slack[a]];
      g[b.dist_row[a]] = v;
      g[b.norm_row[a]] = (av.shape->A().transpose() * lam).squaredNorm();
    }
  });
  return g;
}

void ObcaNlpEvaluator::JacobianValues(const Eigen::VectorXd& z, double* values) const {
  VisitJacobian(z, WriteValues(values));
}

void ObcaNlpEvaluator::HessianValues(const Eigen::VectorXd& z, double sigma,
                                     const Eigen::VectorXd& y, double* values) const {
  (void)z;  // the Hessian of the Lagrangian does not depend on z (bilinear and quadratic terms)
  VisitHessian(sigma, y, WriteValues(values));
}

void ObcaNlpEvaluator::Bounds(Eigen::VectorXd* z_lo, Eigen::VectorXd* z_hi, Eigen::VectorXd* g_lo,
                              Eigen::VectorXd* g_hi) const {
  SetUnbounded(n_, m_, z_lo, z_hi, g_lo, g_hi);
  ForEachStage([&](int, int, const ObcaNlpAgent& agent, const Block& b, const OcpQpStage& prev,
                   const OcpQpStage& st) {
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
  });
}

void ObcaNlpEvaluator::EvalBounds(double* z_lo, double* z_hi, double* g_lo, double* g_hi) const {
  CopyEvaluatorBounds(*this, z_lo, z_hi, g_lo, g_hi);
}

bool ObcaNlpEvaluator::EvalObjective(const double* z, double* f) const {
  *f = Objective(Eigen::Map<const Eigen::VectorXd>(z, n_));
  return std::isfinite(*f);
}

bool ObcaNlpEvaluator::EvalGradient(const double* z, double* grad) const {
  Eigen::Map<Eigen::VectorXd>(grad, n_) = Gradient(Eigen::Map<const Eigen::VectorXd>(z, n_));
  return true;
}

bool ObcaNlpEvaluator::EvalConstraints(const double* z, double* g) const {
  Eigen::Map<Eigen::VectorXd>(g, m_) = Constraints(Eigen::Map<const Eigen::VectorXd>(z, n_));
  return true;
}

bool ObcaNlpEvaluator::EvalJacobian(const double* z, double* values) const {
  JacobianValues(Eigen::Map<const Eigen::VectorXd>(z, n_), values);
  return true;
}

bool ObcaNlpEvaluator::EvalHessian(const double* z, double sigma, const double* y,
                                   double* values) const {
  HessianValues(Eigen::Map<const Eigen::VectorXd>(z, n_), sigma,
                Eigen::Map<const Eigen::VectorXd>(y, m_), values);
  return true;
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
  ShiftBlocks(blocks_, &Block::var, &Block::nvar, z);
}

void ObcaNlpEvaluator::ShiftRows(Eigen::VectorXd* y) const {
  if (!uniform_ || y->size() != m_) return;
  ShiftBlocks(blocks_, &Block::row, &Block::nrow, y);
}

// --- IPOPT --------------------------------------------------------------------------------------

std::string ObcaNlpSummary::BriefReport() const { return ObcaBriefReport("NLP", *this); }

struct ObcaIpoptSolver::Impl : ObcaIpoptDriver<ObcaNlpEvaluator> {};

ObcaIpoptSolver::ObcaIpoptSolver() : impl_(std::make_unique<Impl>()) {}

ObcaIpoptSolver::~ObcaIpoptSolver() = default;

ObcaNlpSummary ObcaIpoptSolver::Solve(const ObcaNlpProblem& problem,
                                      const ObcaIpoptOptions& options, ObcaNlpSolution* solution) {
  auto check_options = [&options](std::string* message) {
    if (options.tolerance > 0 && options.max_iterations > 0) return true;
    *message = "invalid options";
    return false;
  };
  // The stored point fits when the sizes agree.
  auto fits = [](const ObcaNlpEvaluator& eval, const ObcaWarmStart<ObcaNlpEvaluator>& warm) {
    return warm.point.z.size() == eval.num_variables() &&
           warm.point.y.size() == eval.num_constraints();
  };
  // Largest row violation.
  auto violation = [](const ObcaNlpEvaluator& eval, const Eigen::VectorXd& z) {
    Eigen::VectorXd zl, zu, glo, ghi;
    eval.Bounds(&zl, &zu, &glo, &ghi);
    const Eigen::VectorXd g = eval.Constraints(z);
    double viol = 0.0;
    for (int r = 0; r < g.size(); ++r) viol = std::max({viol, glo[r] - g[r], g[r] - ghi[r]});
    return viol;
  };
  return impl_->Solve<ObcaNlpSummary>("ObcaIpoptSolver", problem, options, check_options, fits,
                                      violation, solution);
}

void ObcaIpoptSolver::ShiftWarmStart() { impl_->warm.Shift(); }

void ObcaIpoptSolver::ResetWarmStart() { impl_->warm.valid = false; }

}  // namespace swarmpc
