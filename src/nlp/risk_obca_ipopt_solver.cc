// The risk-aware OBCA NLP's solution mapping (guess → z, z → solution, the one-stage shift of a
// warm start) and its IPOPT solver.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "obca_ipopt_solve.h"
#include "swarmpc/common/check.h"
#include "swarmpc/geometry/polytope_dual.h"
#include "swarmpc/nlp/risk_obca_nlp.h"
#include "swarmpc/risk/risk_measures.h"

namespace swarmpc {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

bool IsCvarType(RiskType type) { return type == RiskType::kCvar || type == RiskType::kDrCvar; }

/// The warm-start shift of the keep-out groups of one stage: each group's segment of `v` (first
/// index `start`, size `count`) takes the next stage's when both stages give the group the same
/// type and size.
template <class Group>
void ShiftGroups(const std::vector<Group>& to, const std::vector<Group>& from, int Group::*start,
                 int Group::*count, Eigen::VectorXd* v) {
  for (size_t a = 0; a < to.size(); ++a) {
    const Group& gt = to[a];
    const Group& gf = from[a];
    if (gt.type != gf.type || gt.*count != gf.*count) continue;
    v->segment(gt.*start, gt.*count) = v->segment(gf.*start, gf.*count).eval();
  }
}

}  // namespace

RiskObcaSolution RiskObcaEvaluator::HoldGuess() const {
  RiskObcaSolution s;
  s.x.assign(static_cast<size_t>(horizon_) + 1, problem_.qp.x0);
  s.u.assign(static_cast<size_t>(horizon_), Eigen::VectorXd::Zero(nu_));
  return s;
}

Eigen::VectorXd RiskObcaEvaluator::Pack(const RiskObcaSolution& guess) const {
  Eigen::VectorXd z = Eigen::VectorXd::Zero(n_);
  if (!valid_) return z;
  const size_t nh = static_cast<size_t>(horizon_);
  const bool primal_ok = [&] {
    if (guess.x.size() != nh + 1 || guess.u.size() != nh) return false;
    for (const auto& v : guess.x) {
      if (v.size() != nx_ || !v.allFinite()) return false;
    }
    for (const auto& v : guess.u) {
      if (v.size() != nu_ || !v.allFinite()) return false;
    }
    return true;
  }();
  const RiskObcaSolution hold = primal_ok ? RiskObcaSolution{} : HoldGuess();
  const RiskObcaSolution& gs = primal_ok ? guess : hold;
  const double alpha = problem_.risk.alpha;
  const double theta = problem_.risk.theta;
  const double eps2 = problem_.chance_epsilon * problem_.chance_epsilon;
  for (int l = 1; l <= horizon_; ++l) {
    const Block& b = blocks_[static_cast<size_t>(l - 1)];
    const OcpQpStage& st = problem_.qp.stages[static_cast<size_t>(l)];
    const Eigen::VectorXd& x = gs.x[static_cast<size_t>(l)];
    z.segment(b.x, nx_) = x;
    z.segment(b.u, nu_) = gs.u[static_cast<size_t>(l - 1)];
    for (size_t s = 0; s < b.sx_state.size(); ++s) {
      const int k = b.sx_state[s];
      z[b.sx_var[s]] = std::max({0.0, st.x_lo[k] - x[k], x[k] - st.x_hi[k]});
    }
    const Vec3 p = x.head<3>();
    for (size_t a = 0; a < problem_.keep_outs.size(); ++a) {
      const Group& grp = groups_[static_cast<size_t>(l - 1)][a];
      const RiskKeepOut& ko = problem_.keep_outs[a];
      const Polytope& shape = *ko.shape;
      const Eigen::MatrixX3d& G = shape.A();
      const int nf = grp.nf;
      const Vec3& c = ko.centers[static_cast<size_t>(l - 1)];
      const RiskObcaGroup* old = nullptr;
      if (primal_ok && gs.groups.size() == problem_.keep_outs.size() && gs.groups[a].size() == nh) {
        const RiskObcaGroup& o = gs.groups[a][static_cast<size_t>(l - 1)];
        const size_t nl = IsCvarType(grp.type) ? static_cast<size_t>(grp.num_samples) : 1;
        bool fits = o.type == grp.type && o.lambda.size() == nl &&
                    (!IsCvarType(grp.type) || o.s.size() == nl);
        for (const auto& lam : o.lambda) fits = fits && lam.size() == nf && lam.allFinite();
        if (fits) old = &o;
      }
      double top = 0.0;  // value of the top row without σ, in "≤ 0" form
      if (grp.type == RiskType::kDeterministic || grp.type == RiskType::kChance) {
        const Vec3 shift = grp.type == RiskType::kChance ? Vec3(c + grp.mean) : c;
        const Eigen::VectorXd lam = old ? Eigen::VectorXd(old->lambda[0].cwiseMax(0.0))
                                        : ComputePolytopeDual(shape, p - shift).lambda;
        z.segment(grp.lam, nf) = lam;
        double dist = (G * p - grp.offsets.col(0)).dot(lam);
        if (grp.type == RiskType::kChance) {
          const Vec3 n = G.transpose() * lam;
          dist -= kappa_ * std::sqrt(n.dot(grp.cov * n) + eps2);
        }
        top = ko.d_min - dist;
      } else {
        const int S = grp.num_samples;
        std::vector<double> loss(static_cast<size_t>(S));
        for (int i = 0; i < S; ++i) {
          const int sv = grp.sample + i * (1 + nf);
          const Eigen::VectorXd lam =
              old ? Eigen::VectorXd(old->lambda[static_cast<size_t>(i)].cwiseMax(0.0))
                  : ComputePolytopeDual(shape, p - c - grp.samples[static_cast<size_t>(i)]).lambda;
          z.segment(sv + 1, nf) = lam;
          loss[static_cast<size_t>(i)] = ko.d_min - (G * p - grp.offsets.col(i)).dot(lam);
        }
        const double lam_theta = old ? std::clamp(old->lambda_theta, 0.0, 1.0) : 1.0;
        double t = 0.0;
        if (old) {
          t = old->t;
        } else {
          t = -EmpiricalVar(loss, alpha);
        }
        z[grp.t] = t;
        if (grp.lam_theta >= 0) z[grp.lam_theta] = lam_theta;
        double sum_s = 0.0;
        for (int i = 0; i < S; ++i) {
          const int sv = grp.sample + i * (1 + nf);
          const double s = std::max(0.0, loss[static_cast<size_t>(i)] + t);
          z[sv] = s;
          sum_s += s;
        }
        top = (grp.lam_theta >= 0 ? theta / alpha * lam_theta : 0.0) - t + sum_s / (alpha * S);
      }
      if (grp.sigma >= 0) z[grp.sigma] = std::max(0.0, top);
    }
  }
  return z;
}

void RiskObcaEvaluator::Unpack(const Eigen::VectorXd& z, RiskObcaSolution* solution) const {
  const size_t nh = static_cast<size_t>(horizon_);
  const size_t nk = problem_.keep_outs.size();
  solution->x.assign(nh + 1, problem_.qp.x0);
  solution->u.assign(nh, Eigen::VectorXd::Zero(nu_));
  solution->groups.assign(nk, std::vector<RiskObcaGroup>(nh));
  solution->objective = 0.0;
  if (!valid_ || z.size() != n_) return;
  const double alpha = problem_.risk.alpha;
  const double theta = problem_.risk.theta;
  const double eps2 = problem_.chance_epsilon * problem_.chance_epsilon;
  for (int l = 1; l <= horizon_; ++l) {
    const Block& b = blocks_[static_cast<size_t>(l - 1)];
    const size_t ls = static_cast<size_t>(l);
    solution->x[ls] = z.segment(b.x, nx_);
    solution->u[ls - 1] = z.segment(b.u, nu_);
    const Vec3 p = z.segment<3>(b.x);
    for (size_t a = 0; a < nk; ++a) {
      const Group& grp = groups_[ls - 1][a];
      const RiskKeepOut& ko = problem_.keep_outs[a];
      const Vec3& c = ko.centers[ls - 1];
      RiskObcaGroup& out = solution->groups[a][ls - 1];
      out.type = grp.type;
      out.num_samples = grp.num_samples;
      out.slack = grp.sigma >= 0 ? z[grp.sigma] : 0.0;
      out.lambda.clear();
      out.s.clear();
      const double loss0 = ko.d_min - ko.shape->SignedDistance(p - c);
      out.max_sample_loss = grp.samples.empty() ? loss0 : -kInf;
      for (const Vec3& w : grp.samples) {
        out.max_sample_loss =
            std::max(out.max_sample_loss, ko.d_min - ko.shape->SignedDistance(p - c - w));
      }
      if (grp.type == RiskType::kDeterministic || grp.type == RiskType::kChance) {
        out.lambda.push_back(z.segment(grp.lam, grp.nf));
        out.risk = loss0;
        if (grp.type == RiskType::kChance) {
          const PolytopeDual dual = ComputePolytopeDual(*ko.shape, p - c - grp.mean);
          out.risk = ko.d_min - (dual.distance -
                                 kappa_ * std::sqrt(dual.normal.dot(grp.cov * dual.normal) + eps2));
        }
      } else {
        out.t = z[grp.t];
        out.lambda_theta = grp.lam_theta >= 0 ? z[grp.lam_theta] : 0.0;
        std::vector<double> loss;
        for (int i = 0; i < grp.num_samples; ++i) {
          const int sv = grp.sample + i * (1 + grp.nf);
          out.s.push_back(z[sv]);
          out.lambda.push_back(z.segment(sv + 1, grp.nf));
          loss.push_back(ko.d_min -
                         ko.shape->SignedDistance(p - c - grp.samples[static_cast<size_t>(i)]));
        }
        out.risk =
            EmpiricalCvar(loss, alpha) + (grp.type == RiskType::kDrCvar ? theta / alpha : 0.0);
      }
    }
  }
  solution->objective = Objective(z.data());
}

void RiskObcaEvaluator::ShiftVariables(Eigen::VectorXd* z) const {
  if (!valid_ || z->size() != n_) return;
  for (int l = 1; l < horizon_; ++l) {
    const Block& to = blocks_[static_cast<size_t>(l - 1)];
    const Block& from = blocks_[static_cast<size_t>(l)];
    z->segment(to.x, nx_) = z->segment(from.x, nx_).eval();
    z->segment(to.u, nu_) = z->segment(from.u, nu_).eval();
    if (to.sx_state == from.sx_state && !to.sx_var.empty()) {
      const int count = static_cast<int>(to.sx_var.size());
      z->segment(to.sx_var[0], count) = z->segment(from.sx_var[0], count).eval();
    }
    ShiftGroups(groups_[static_cast<size_t>(l - 1)], groups_[static_cast<size_t>(l)], &Group::var,
                &Group::nvar, z);
  }
}

void RiskObcaEvaluator::ShiftRows(Eigen::VectorXd* y) const {
  if (!valid_ || y->size() != m_) return;
  for (int l = 1; l < horizon_; ++l) {
    const Block& to = blocks_[static_cast<size_t>(l - 1)];
    const Block& from = blocks_[static_cast<size_t>(l)];
    const bool same_rows = to.sx_up.size() == from.sx_up.size() &&
                           std::equal(to.sx_up.begin(), to.sx_up.end(), from.sx_up.begin(),
                                      [](int p, int q) { return (p < 0) == (q < 0); }) &&
                           std::equal(to.sx_lo.begin(), to.sx_lo.end(), from.sx_lo.begin(),
                                      [](int p, int q) { return (p < 0) == (q < 0); });
    if (same_rows && to.nrow == from.nrow) {
      y->segment(to.row, to.nrow) = y->segment(from.row, from.nrow).eval();
    } else {
      y->segment(to.row, nx_) = y->segment(from.row, nx_).eval();
    }
    ShiftGroups(groups_[static_cast<size_t>(l - 1)], groups_[static_cast<size_t>(l)], &Group::row,
                &Group::nrow, y);
  }
}

// --- IPOPT --------------------------------------------------------------------------------------

bool RiskObcaIpoptOptions::IsValid(std::string* error) const {
  if (!(tolerance > 0) || !std::isfinite(tolerance)) return Invalid(error, "tolerance must be > 0");
  if (max_iterations <= 0) return Invalid(error, "max_iterations must be > 0");
  if (std::isnan(time_budget_s)) return Invalid(error, "time_budget_s is NaN");
  if (!(warm_mu_init > 0)) return Invalid(error, "warm_mu_init must be > 0");
  if (!(bound_relax_factor >= 0) || !std::isfinite(bound_relax_factor)) {
    return Invalid(error, "bound_relax_factor must be finite and >= 0");
  }
  if (derivative_test != "none" && derivative_test != "first-order" &&
      derivative_test != "second-order") {
    return Invalid(error, "derivative_test must be none, first-order or second-order");
  }
  if (error != nullptr) error->clear();
  return true;
}

std::string RiskObcaSummary::BriefReport() const { return ObcaBriefReport("risk NLP", *this); }

// The evaluator of the last solution is kept for shifting and for checking that a new problem
// has the same layout.
struct RiskObcaIpoptSolver::Impl : ObcaIpoptDriver<RiskObcaEvaluator> {};

RiskObcaIpoptSolver::RiskObcaIpoptSolver() : impl_(std::make_unique<Impl>()) {}

RiskObcaIpoptSolver::~RiskObcaIpoptSolver() = default;

RiskObcaSummary RiskObcaIpoptSolver::Solve(const RiskObcaProblem& problem,
                                           const RiskObcaIpoptOptions& options,
                                           RiskObcaSolution* solution) {
  auto check_options = [&options](std::string* message) {
    return !FailsValidation(options, "invalid options: ", message);
  };
  auto fits = [](const RiskObcaEvaluator& eval, const ObcaWarmStart<RiskObcaEvaluator>& warm) {
    return warm.eval && warm.eval->layout_signature() == eval.layout_signature();
  };
  auto violation = [](const RiskObcaEvaluator& eval, const Eigen::VectorXd& z) {
    return eval.ConstraintViolation(z);
  };
  return impl_->Solve<RiskObcaSummary>("RiskObcaIpoptSolver", problem, options, check_options, fits,
                                       violation, solution);
}

void RiskObcaIpoptSolver::ShiftWarmStart() { impl_->warm.Shift(); }

void RiskObcaIpoptSolver::ResetWarmStart() { impl_->warm.valid = false; }

}  // namespace swarmpc
