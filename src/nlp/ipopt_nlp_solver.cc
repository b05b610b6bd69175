#include "swarmpc/nlp/ipopt_nlp_solver.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <coin/IpIpoptApplication.hpp>
#include <coin/IpSolveStatistics.hpp>
#include <coin/IpTNLP.hpp>
#include <exception>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "../common/enum_names.h"

namespace swarmpc {
namespace {

using Clock = std::chrono::steady_clock;
using Ipopt::Index;
using Ipopt::Number;

/// What IPOPT reads as "no bound" (its nlp_lower/upper_bound_inf default to ∓1e19).
constexpr double kIpoptInf = 1e20;

double ToIpopt(double bound) { return std::clamp(bound, -kIpoptInf, kIpoptInf); }

constexpr EnumName<Ipopt::ApplicationReturnStatus> kIpoptStatusNames[] = {
    {Ipopt::Solve_Succeeded, "Solve_Succeeded"},
    {Ipopt::Solved_To_Acceptable_Level, "Solved_To_Acceptable_Level"},
    {Ipopt::Infeasible_Problem_Detected, "Infeasible_Problem_Detected"},
    {Ipopt::Search_Direction_Becomes_Too_Small, "Search_Direction_Becomes_Too_Small"},
    {Ipopt::Diverging_Iterates, "Diverging_Iterates"},
    {Ipopt::User_Requested_Stop, "User_Requested_Stop"},
    {Ipopt::Feasible_Point_Found, "Feasible_Point_Found"},
    {Ipopt::Maximum_Iterations_Exceeded, "Maximum_Iterations_Exceeded"},
    {Ipopt::Restoration_Failed, "Restoration_Failed"},
    {Ipopt::Error_In_Step_Computation, "Error_In_Step_Computation"},
    {Ipopt::Maximum_CpuTime_Exceeded, "Maximum_CpuTime_Exceeded"},
    {Ipopt::Not_Enough_Degrees_Of_Freedom, "Not_Enough_Degrees_Of_Freedom"},
    {Ipopt::Invalid_Problem_Definition, "Invalid_Problem_Definition"},
    {Ipopt::Invalid_Option, "Invalid_Option"},
    {Ipopt::Invalid_Number_Detected, "Invalid_Number_Detected"},
    {Ipopt::Unrecoverable_Exception, "Unrecoverable_Exception"},
    {Ipopt::NonIpopt_Exception_Thrown, "NonIpopt_Exception_Thrown"},
    {Ipopt::Insufficient_Memory, "Insufficient_Memory"},
    {Ipopt::Internal_Error, "Internal_Error"},
};

const char* IpoptStatusName(Ipopt::ApplicationReturnStatus status) {
  return NameIn(kIpoptStatusNames, status, "unknown IPOPT status");
}

NlpStatus ToNlpStatus(Ipopt::ApplicationReturnStatus status, bool budget_hit) {
  switch (status) {
    case Ipopt::Solve_Succeeded:
    case Ipopt::Solved_To_Acceptable_Level:
      return NlpStatus::kSolved;
    case Ipopt::Maximum_Iterations_Exceeded:
      return NlpStatus::kMaxIterations;
    case Ipopt::Infeasible_Problem_Detected:
      return NlpStatus::kInfeasible;
    case Ipopt::Maximum_CpuTime_Exceeded:
      return NlpStatus::kTimeBudgetExceeded;
    case Ipopt::User_Requested_Stop:
      return budget_hit ? NlpStatus::kTimeBudgetExceeded : NlpStatus::kNumericalError;
    default:
      return NlpStatus::kNumericalError;
  }
}

/// The one IPOPT adapter: forwards to a `SparseNlp`, serves the start, keeps the returned point
/// and stops at the deadline. An exception of an evaluation is caught here (IPOPT must not see
/// it), remembered, and stops the run at the next iteration.
class SparseNlpTnlp final : public Ipopt::TNLP {
 public:
  // --- one run, set by the driver ---
  const SparseNlp* nlp = nullptr;
  const IpoptNlpStart* start = nullptr;
  std::optional<Clock::time_point> deadline;
  // --- outcome ---
  bool budget_hit = false;
  int last_iteration = 0;
  std::string error;  // message of the first exception thrown by an evaluation
  IpoptNlpResult* result = nullptr;

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    return Guard("sizes", [&] {
      n = nlp->num_variables();
      m = nlp->num_constraints();
      nnz_jac_g = static_cast<Index>(nlp->jacobian_rows().size());
      nnz_h_lag = static_cast<Index>(nlp->hessian_rows().size());
      index_style = C_STYLE;
      return true;
    });
  }

  bool get_bounds_info(Index n, Number* xl, Number* xu, Index m, Number* gl, Number* gu) override {
    return Guard("bounds", [&] {
      nlp->EvalBounds(xl, xu, gl, gu);
      std::transform(xl, xl + n, xl, ToIpopt);
      std::transform(xu, xu + n, xu, ToIpopt);
      std::transform(gl, gl + m, gl, ToIpopt);
      std::transform(gu, gu + m, gu, ToIpopt);
      return true;
    });
  }

  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number* z_L, Number* z_U,
                          Index m, bool init_lambda, Number* lambda) override {
    if ((init_z || init_lambda) && !start->has_duals()) return false;
    if (init_x && !Fill(start->z, n, x)) return false;
    if (init_z && !(Fill(start->z_lo_mult, n, z_L) && Fill(start->z_hi_mult, n, z_U))) {
      return false;
    }
    return !init_lambda || Fill(start->y, m, lambda);
  }

  bool eval_f(Index, const Number* x, bool, Number& obj_value) override {
    return Guard("objective", [&] { return nlp->EvalObjective(x, &obj_value); });
  }
  bool eval_grad_f(Index, const Number* x, bool, Number* grad_f) override {
    return Guard("gradient", [&] { return nlp->EvalGradient(x, grad_f); });
  }
  bool eval_g(Index, const Number* x, bool, Index, Number* g) override {
    return Guard("constraints", [&] { return nlp->EvalConstraints(x, g); });
  }

  bool eval_jac_g(Index, const Number* x, bool, Index, Index nele_jac, Index* iRow, Index* jCol,
                  Number* values) override {
    return Guard("Jacobian", [&] {
      if (values != nullptr) return nlp->EvalJacobian(x, values);
      return CopyStructure(nlp->jacobian_rows(), nlp->jacobian_cols(), nele_jac, iRow, jCol);
    });
  }

  bool eval_h(Index n, const Number* x, bool, Number obj_factor, Index m, const Number* lambda,
              bool, Index nele_hess, Index* iRow, Index* jCol, Number* values) override {
    return Guard("Hessian", [&] {
      if (values == nullptr) {
        return CopyStructure(nlp->hessian_rows(), nlp->hessian_cols(), nele_hess, iRow, jCol);
      }
      if (x != nullptr && lambda != nullptr) return nlp->EvalHessian(x, obj_factor, lambda, values);
      const Eigen::VectorXd z =
          x ? Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(x, n)) : Eigen::VectorXd::Zero(n);
      const Eigen::VectorXd y = lambda
                                    ? Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(lambda, m))
                                    : Eigen::VectorXd::Zero(m);
      return nlp->EvalHessian(z.data(), obj_factor, y.data(), values);
    });
  }

  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number* z_L,
                         const Number* z_U, Index m, const Number*, const Number* lambda,
                         Number obj_value, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    result->z = Eigen::Map<const Eigen::VectorXd>(x, n);
    result->z_lo_mult = Eigen::Map<const Eigen::VectorXd>(z_L, n);
    result->z_hi_mult = Eigen::Map<const Eigen::VectorXd>(z_U, n);
    result->y = Eigen::Map<const Eigen::VectorXd>(lambda, m);
    result->objective = obj_value;
    result->has_point = true;
  }

  bool intermediate_callback(Ipopt::AlgorithmMode, Index iter, Number, Number, Number, Number,
                             Number, Number, Number, Number, Index, const Ipopt::IpoptData*,
                             Ipopt::IpoptCalculatedQuantities*) override {
    last_iteration = iter;
    if (!error.empty()) return false;
    if (deadline && Clock::now() > *deadline) {
      budget_hit = true;
      return false;
    }
    return true;
  }

 private:
  template <typename F>
  bool Guard(const char* what, F&& f) {
    try {
      return f();
    } catch (const std::exception& e) {
      if (error.empty()) error = std::string("exception in the NLP's ") + what + ": " + e.what();
      return false;
    }
  }

  static bool Fill(const Eigen::VectorXd& from, Index size, Number* to) {
    if (from.size() == 0) {
      std::fill(to, to + size, 0.0);
      return true;
    }
    if (from.size() != size) return false;
    std::copy(from.data(), from.data() + size, to);
    return true;
  }

  static bool CopyStructure(const std::vector<int>& rows, const std::vector<int>& cols, Index count,
                            Index* iRow, Index* jCol) {
    if (rows.size() != static_cast<size_t>(count) || cols.size() != rows.size()) return false;
    std::copy(rows.begin(), rows.end(), iRow);
    std::copy(cols.begin(), cols.end(), jCol);
    return true;
  }
};

std::optional<Clock::time_point> Deadline(const IpoptNlpOptions& options, Clock::time_point now) {
  if (!(options.time_budget_s > 0.0) || !std::isfinite(options.time_budget_s)) return {};
  return options.budget_start.value_or(now) +
         std::chrono::duration_cast<Clock::duration>(
             std::chrono::duration<double>(options.time_budget_s));
}

}  // namespace

Eigen::MatrixXd SparseNlp::DenseJacobian(const Eigen::VectorXd& z) const {
  const std::vector<int>& rows = jacobian_rows();
  const std::vector<int>& cols = jacobian_cols();
  std::vector<double> v(rows.size());
  EvalJacobian(z.data(), v.data());
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(num_constraints(), num_variables());
  for (size_t e = 0; e < v.size(); ++e) J(rows[e], cols[e]) += v[e];
  return J;
}

Eigen::MatrixXd SparseNlp::DenseHessian(const Eigen::VectorXd& z, double sigma,
                                        const Eigen::VectorXd& y) const {
  const std::vector<int>& rows = hessian_rows();
  const std::vector<int>& cols = hessian_cols();
  std::vector<double> v(rows.size());
  EvalHessian(z.data(), sigma, y.data(), v.data());
  const int n = num_variables();
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n);
  for (size_t e = 0; e < v.size(); ++e) {
    H(rows[e], cols[e]) += v[e];
    if (rows[e] != cols[e]) H(cols[e], rows[e]) += v[e];
  }
  return H;
}

struct IpoptNlpSolver::Impl {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app;
  SparseNlpTnlp* tnlp = nullptr;  // owned by tnlp_ref
  Ipopt::SmartPtr<Ipopt::TNLP> tnlp_ref;
  std::string init_error;  // empty when IPOPT is ready
  std::string output_file_open;

  void SetOptions(const IpoptNlpOptions& options, bool warm);
  void Run(const SparseNlp& nlp, const IpoptNlpStart& start, const IpoptNlpOptions& options,
           Clock::time_point now, IpoptNlpResult* result);
};

IpoptNlpSolver::IpoptNlpSolver(const IpoptNlpSettings& settings) : impl_(std::make_unique<Impl>()) {
  try {
    // No console journal: IPOPT has nowhere to print to.
    impl_->app = new Ipopt::IpoptApplication(/*create_console_out=*/false);
    impl_->tnlp = new SparseNlpTnlp();
    impl_->tnlp_ref = impl_->tnlp;
    Ipopt::SmartPtr<Ipopt::OptionsList> o = impl_->app->Options();
    bool ok = o->SetIntegerValue("print_level", 0) && o->SetStringValue("sb", "yes") &&
              o->SetStringValue("print_user_options", "no") &&
              o->SetStringValue("linear_solver", "mumps") &&
              o->SetStringValue("hessian_approximation", "exact");
    if (settings.constant_derivatives) {
      ok = ok && o->SetStringValue("hessian_constant", "yes") &&
           o->SetStringValue("jac_c_constant", "yes") && o->SetStringValue("jac_d_constant", "yes");
    }
    if (settings.fixed_variables_as_constraints) {
      ok = ok && o->SetStringValue("fixed_variable_treatment", "make_constraint");
    }
    if (settings.mehrotra_algorithm) ok = ok && o->SetStringValue("mehrotra_algorithm", "yes");
    // Read options from an empty stream: never from an ipopt.opt in the working directory.
    std::istringstream no_options;
    if (!ok || impl_->app->Initialize(no_options) != Ipopt::Solve_Succeeded) {
      impl_->init_error = "IPOPT initialisation failed";
    }
  } catch (const std::exception& e) {
    impl_->init_error = std::string("IPOPT initialisation threw: ") + e.what();
  } catch (const Ipopt::IpoptException& e) {
    impl_->init_error = "IPOPT initialisation threw: " + e.Message();
  }
}

IpoptNlpSolver::~IpoptNlpSolver() = default;

void IpoptNlpSolver::Impl::SetOptions(const IpoptNlpOptions& options, bool warm) {
  Ipopt::SmartPtr<Ipopt::OptionsList> o = app->Options();
  const double tol = options.tolerance;
  o->SetNumericValue("tol", tol);
  o->SetNumericValue("acceptable_tol", options.acceptable_tolerance);
  if (options.unscaled_tolerances) {
    o->SetNumericValue("dual_inf_tol", tol);
    o->SetNumericValue("constr_viol_tol", tol);
    o->SetNumericValue("compl_inf_tol", tol);
  }
  o->SetIntegerValue("max_iter", options.max_iterations);
  o->SetNumericValue("bound_relax_factor", options.bound_relax_factor);
  o->SetStringValue("derivative_test", options.derivative_test);
  if (options.derivative_test != "none") {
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
}

void IpoptNlpSolver::Impl::Run(const SparseNlp& nlp, const IpoptNlpStart& start,
                               const IpoptNlpOptions& options, Clock::time_point now,
                               IpoptNlpResult* result) {
  if (!init_error.empty()) {
    result->message = init_error;
    return;
  }
  if (!(options.tolerance > 0.0) || options.max_iterations <= 0) {
    result->message = "invalid IPOPT options: tolerance and max_iterations must be > 0";
    return;
  }
  SetOptions(options, start.has_duals());
  SparseNlpTnlp& t = *tnlp;
  t.nlp = &nlp;
  t.start = &start;
  t.deadline = Deadline(options, now);
  t.budget_hit = false;
  t.last_iteration = 0;
  t.error.clear();
  t.result = result;
  Ipopt::ApplicationReturnStatus status;
  {
    std::lock_guard lock(IpoptProcessLock());
    if (!options.output_file.empty() && options.output_file != output_file_open) {
      app->OpenOutputFile(options.output_file,
                          static_cast<Ipopt::EJournalLevel>(options.file_print_level));
      output_file_open = options.output_file;
    }
    status = app->OptimizeTNLP(tnlp_ref);
  }
  t.nlp = nullptr;
  t.start = nullptr;
  t.result = nullptr;
  result->iterations = t.last_iteration;
  Ipopt::SmartPtr<Ipopt::SolveStatistics> stats = app->Statistics();
  if (Ipopt::IsValid(stats)) result->iterations = stats->IterationCount();
  result->status = ToNlpStatus(status, t.budget_hit);
  result->acceptable = status == Ipopt::Solved_To_Acceptable_Level ||
                       status == Ipopt::Search_Direction_Becomes_Too_Small;
  result->message = std::string("IPOPT ") + IpoptStatusName(status);
  if (!t.error.empty()) {
    result->status = NlpStatus::kNumericalError;
    result->acceptable = false;
    result->message += "; " + t.error;
  }
}

IpoptNlpResult IpoptNlpSolver::Solve(const SparseNlp& nlp, const IpoptNlpStart& start,
                                     const IpoptNlpOptions& options) {
  const Clock::time_point begin = Clock::now();
  IpoptNlpResult result;
  try {
    impl_->Run(nlp, start, options, begin, &result);
  } catch (const std::exception& e) {
    result.status = NlpStatus::kNumericalError;
    result.acceptable = false;
    result.message = std::string("exception: ") + e.what();
  } catch (const Ipopt::IpoptException& e) {
    result.status = NlpStatus::kNumericalError;
    result.acceptable = false;
    result.message = "IPOPT exception: " + e.Message();
  }
  result.solve_time_s = std::chrono::duration<double>(Clock::now() - begin).count();
  return result;
}

std::mutex& IpoptProcessLock() {
  static std::mutex mutex;
  return mutex;
}

}  // namespace swarmpc
