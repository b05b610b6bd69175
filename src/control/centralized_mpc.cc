#include "swarmpc/control/centralized_mpc.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "keep_out_checks.h"
#include "swarm_commands.h"
#include "swarmpc/common/check.h"
#include "swarmpc/common/log.h"
#include "swarmpc/common/timing.h"
#include "swarmpc/geometry/polytope_dual.h"
#include "swarmpc/nlp/qp_solvers.h"

namespace swarmpc {
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

bool CentralizedMpcOptions::IsValid(std::string* error) const {
  if (!tracking.IsValid(error)) return false;
  if (sqp_iterations < 1) return Invalid(error, "sqp_iterations must be >= 1");
  if (!(sqp_tolerance > 0)) return Invalid(error, "sqp_tolerance must be > 0");
  if (!KeepOutSettingsValid(*this, error)) return false;
  if (std::isnan(time_budget_s)) return Invalid(error, "time budget is NaN");
  if (!qp_options.IsValid(error)) return false;
  return true;
}

std::string CentralizedMpcOptions::ResolvedQpSolver() const {
  if (qp_solver != "auto") return qp_solver;
  return MakeQpSolver("riccati") != nullptr ? "riccati" : "ipopt";
}

CentralizedMpc::CentralizedMpc(const VehicleParams& vehicle, const std::vector<Polytope>& obstacles,
                               int num_agents, const CentralizedMpcOptions& options)
    : vehicle_(vehicle), num_agents_(num_agents), options_(options) {
  if (num_agents < 1) throw std::invalid_argument("centralized MPC: needs at least one agent");
  RequireValid(options, "centralized MPC");
  const std::string backend = options.ResolvedQpSolver();
  options_.tracking.solver = backend;
  for (const Polytope& p : obstacles) obstacles_.push_back(std::make_shared<const Polytope>(p));
  prism_ = std::make_shared<const Polytope>(options.prism.At(Vec3::Zero()));
  const int n_h = options.tracking.horizon;
  for (int i = 0; i < num_agents; ++i) {
    tracking_.emplace_back(vehicle, options_.tracking);
    if (options.method == CentralizedMethod::kSqp) {
      qp_solvers_.push_back(MakeQpSolver(backend));
      if (!qp_solvers_.back()) {
        throw std::invalid_argument("centralized MPC: unknown QP solver '" + backend + "'");
      }
    }
  }
  qp_warm_.resize(static_cast<size_t>(num_agents));
  have_qp_warm_.assign(static_cast<size_t>(num_agents), 0);
  plan_x_.assign(static_cast<size_t>(num_agents),
                 std::vector<Eigen::VectorXd>(static_cast<size_t>(n_h) + 1, State::Zero()));
  plan_u_.assign(static_cast<size_t>(num_agents),
                 std::vector<Eigen::VectorXd>(static_cast<size_t>(n_h), Input::Zero()));
  plan_valid_.assign(static_cast<size_t>(num_agents), 0);
  consecutive_fallbacks_.assign(static_cast<size_t>(num_agents), 0);
}

int CentralizedMpc::rows_per_stage() const {
  return static_cast<int>(obstacles_.size()) + num_agents_ - 1;
}

std::vector<std::vector<Vec3>> CentralizedMpc::Predictions(
    const std::vector<State>& measured) const {
  const int n_h = options_.tracking.horizon;
  std::vector<std::vector<Vec3>> pred(static_cast<size_t>(num_agents_));
  for (int j = 0; j < num_agents_; ++j) {
    auto& pj = pred[static_cast<size_t>(j)];
    pj.resize(static_cast<size_t>(n_h));
    for (int l = 1; l <= n_h; ++l) {
      if (plan_valid_[static_cast<size_t>(j)]) {
        // The plan was made one step ago: its state l + 1 is the prediction for step l now.
        const int idx = std::min(l + 1, n_h);
        pj[static_cast<size_t>(l - 1)] =
            plan_x_[static_cast<size_t>(j)][static_cast<size_t>(idx)].head<3>();
      } else {
        pj[static_cast<size_t>(l - 1)] = Position(measured[static_cast<size_t>(j)]);
      }
    }
  }
  return pred;
}

ObcaNlpProblem CentralizedMpc::BuildProblem(const std::vector<State>& measured,
                                            const std::vector<Vec3>& goals,
                                            const std::vector<std::vector<Vec3>>& predictions,
                                            CentralizedCoupling coupling) const {
  const int n_h = options_.tracking.horizon;
  ObcaNlpProblem problem;
  problem.agents.resize(static_cast<size_t>(num_agents_));
  const double d_obstacle = options_.tracking.body_radius + options_.obstacle_margin;
  for (int i = 0; i < num_agents_; ++i) {
    ObcaNlpAgent& agent = problem.agents[static_cast<size_t>(i)];
    agent.qp = tracking_[static_cast<size_t>(i)].qp();
    agent.qp.x0 = measured[static_cast<size_t>(i)];
    State x_ref = State::Zero();
    x_ref.head<3>() = goals[static_cast<size_t>(i)];
    for (int k = 1; k <= n_h; ++k) {
      OcpQpStage& st = agent.qp.stages[static_cast<size_t>(k)];
      st.q = -st.Q * x_ref;
    }
    for (const auto& obstacle : obstacles_) {
      ObcaAvoidance av;
      av.shape = obstacle;
      av.offsets.assign(static_cast<size_t>(n_h), Vec3::Zero());
      av.d_min = d_obstacle;
      av.slack_l2 = options_.collision_l2;
      av.slack_l1 = options_.collision_l1;
      agent.avoid.push_back(std::move(av));
    }
    for (int j = 0; j < num_agents_; ++j) {
      if (j == i) continue;
      ObcaAvoidance av;
      av.shape = prism_;
      if (coupling == CentralizedCoupling::kJoint) {
        av.other_agent = j;
      } else {
        av.offsets = predictions[static_cast<size_t>(j)];
      }
      av.d_min = options_.agent_margin;
      av.slack_l2 = options_.collision_l2;
      av.slack_l1 = options_.collision_l1;
      agent.avoid.push_back(std::move(av));
    }
  }
  return problem;
}

CentralizedMpc::SqpResult CentralizedMpc::SolveSqp(const ObcaNlpAgent& agent,
                                                   const std::vector<Eigen::VectorXd>& initial,
                                                   int max_iterations, double tolerance,
                                                   int solver_index, double deadline_s) {
  const Clock::time_point start = Clock::now();
  SqpResult result;
  const int n_h = agent.qp.horizon();
  const int ng = static_cast<int>(agent.avoid.size());
  OcpQp& qp = result.qp;
  qp = agent.qp;
  for (int k = 1; k <= n_h; ++k) {
    OcpQpStage& st = qp.stages[static_cast<size_t>(k)];
    st.C = Eigen::MatrixXd::Zero(ng, kNx);
    st.D = Eigen::MatrixXd::Zero(ng, st.nu());
    st.d_lo = Eigen::VectorXd::Constant(ng, -kInf);
    st.d_hi = Eigen::VectorXd::Constant(ng, kInf);
    st.d_soft_l2.resize(ng);
    st.d_soft_l1.resize(ng);
    for (int a = 0; a < ng; ++a) {
      st.d_soft_l2[a] = agent.avoid[static_cast<size_t>(a)].slack_l2;
      st.d_soft_l1[a] = agent.avoid[static_cast<size_t>(a)].slack_l1;
    }
  }
  std::vector<Vec3> lin(static_cast<size_t>(n_h) + 1);
  for (int k = 0; k <= n_h; ++k)
    lin[static_cast<size_t>(k)] = initial[static_cast<size_t>(k)].head<3>();

  QpSolver& solver = *qp_solvers_[static_cast<size_t>(solver_index)];
  OcpQpSolution& sol = qp_warm_[static_cast<size_t>(solver_index)];
  OcpQpSolution best;
  for (int it = 0; it < max_iterations; ++it) {
    if (it > 0 && deadline_s > 0 && SecondsSince(start) > deadline_s) break;
    // Linearise every keep-out constraint at the current points: n·p ≥ n·c + d_min (exact dual).
    for (int k = 1; k <= n_h; ++k) {
      OcpQpStage& st = qp.stages[static_cast<size_t>(k)];
      for (int a = 0; a < ng; ++a) {
        const ObcaAvoidance& av = agent.avoid[static_cast<size_t>(a)];
        const Vec3 c = av.offsets[static_cast<size_t>(k - 1)];
        const PolytopeDual dual = ComputePolytopeDual(*av.shape, lin[static_cast<size_t>(k)] - c);
        st.C.row(a).head<3>() = dual.normal.transpose();
        st.d_lo[a] = dual.offset + dual.normal.dot(c) + av.d_min;
      }
    }
    QpSolverOptions qo = options_.qp_options;
    qo.warm_start = have_qp_warm_[static_cast<size_t>(solver_index)] != 0;
    QpSummary summary = solver.Solve(qp, qo, &sol);
    if (!summary.ok() && qo.warm_start) {
      // A warm start can stall an interior-point backend: retry once from its cold start.
      qo.warm_start = false;
      summary = solver.Solve(qp, qo, &sol);
    }
    result.last_summary = summary;
    const bool good = summary.ok() && sol.u.size() == static_cast<size_t>(n_h) &&
                      sol.x.size() == static_cast<size_t>(n_h) + 1 && sol.u[0].allFinite();
    if (!good) {
      if (LogEnabled(LogLevel::kDebug)) {
        Log(LogLevel::kDebug, "centralized SQP: drone " + std::to_string(solver_index) +
                                  ", iteration " + std::to_string(it) + ": " +
                                  summary.BriefReport());
      }
      have_qp_warm_[static_cast<size_t>(solver_index)] = 0;
      break;
    }
    have_qp_warm_[static_cast<size_t>(solver_index)] = 1;
    result.ok = true;
    result.iterations = it + 1;
    best = sol;
    double step = 0.0;
    for (int k = 1; k <= n_h; ++k) {
      const Vec3 p = sol.x[static_cast<size_t>(k)].head<3>();
      step = std::max(step, (p - lin[static_cast<size_t>(k)]).norm());
      lin[static_cast<size_t>(k)] = p;
    }
    result.last_step = step;
    if (step <= tolerance) break;
  }
  if (result.ok) {
    result.qp_solution = std::move(best);
    // Keep the accepted iterate as the next warm start.
    sol = result.qp_solution;
  }
  return result;
}

void CentralizedMpc::StoreSolution(int i, const std::vector<Eigen::VectorXd>& x,
                                   const std::vector<Eigen::VectorXd>& u) {
  plan_x_[static_cast<size_t>(i)] = x;
  plan_u_[static_cast<size_t>(i)] = u;
  plan_valid_[static_cast<size_t>(i)] = 1;
  consecutive_fallbacks_[static_cast<size_t>(i)] = 0;
}

void CentralizedMpc::ApplyFallback(int i, const State& measured, CentralizedMpcResult* result) {
  const size_t is = static_cast<size_t>(i);
  const int n_h = options_.tracking.horizon;
  const TrackingMpc& tracking = tracking_[is];
  ++result->failures;
  result->fallback[is] = 1;
  ++consecutive_fallbacks_[is];
  if (plan_valid_[is] && consecutive_fallbacks_[is] < n_h) {
    // The previous plan shifted by one step: what the neighbours were told to expect.
    auto& px = plan_x_[is];
    auto& pu = plan_u_[is];
    for (int k = 0; k < n_h; ++k) {
      px[static_cast<size_t>(k)] = px[static_cast<size_t>(k) + 1];
      if (k + 1 < n_h) pu[static_cast<size_t>(k)] = pu[static_cast<size_t>(k) + 1];
    }
    pu[static_cast<size_t>(n_h) - 1].setZero();
    const Input du = Input(pu[0])
                         .cwiseMax(-options_.tracking.limits.input)
                         .cwiseMin(options_.tracking.limits.input);
    result->wrenches[is] = tracking.model().u_eq + du;
    result->predicted[is].clear();
    for (int k = 1; k <= n_h; ++k)
      result->predicted[is].push_back(px[static_cast<size_t>(k)].head<3>());
    if (!result->wrenches[is].allFinite()) {
      plan_valid_[is] = 0;
      result->wrenches[is] = tracking.FallbackWrench(measured);
    }
    return;
  }
  plan_valid_[is] = 0;
  result->wrenches[is] = tracking.FallbackWrench(measured);
  result->predicted[is].clear();
}

CentralizedMpcResult CentralizedMpc::Step(const std::vector<State>& measured,
                                          const std::vector<Vec3>& goals) {
  const Clock::time_point start = Clock::now();
  const int n_h = options_.tracking.horizon;
  const size_t na = static_cast<size_t>(num_agents_);
  CentralizedMpcResult result;
  result.wrenches.assign(na, Input::Zero());
  result.fallback.assign(na, 0);
  result.predicted.assign(na, {});
  if (measured.size() != na || goals.size() != na) {
    for (size_t i = 0; i < na; ++i) {
      result.wrenches[i] = tracking_[i].model().u_eq;
      result.fallback[i] = 1;
    }
    result.failures = num_agents_;
    return result;
  }
  try {
    const std::vector<std::vector<Vec3>> pred = Predictions(measured);
    const ObcaNlpProblem problem = BuildProblem(measured, goals, pred, options_.coupling);
    // The shifted previous plan of each drone (hover at the measurement without one).
    std::vector<std::vector<Eigen::VectorXd>> guess_x(na), guess_u(na);
    for (size_t i = 0; i < na; ++i) {
      guess_x[i].assign(static_cast<size_t>(n_h) + 1, measured[i]);
      guess_u[i].assign(static_cast<size_t>(n_h), Input::Zero());
      if (plan_valid_[i]) {
        for (int k = 1; k < n_h; ++k) {
          guess_x[i][static_cast<size_t>(k)] = plan_x_[i][static_cast<size_t>(k) + 1];
          guess_u[i][static_cast<size_t>(k) - 1] = plan_u_[i][static_cast<size_t>(k)];
        }
        guess_x[i][static_cast<size_t>(n_h)] = plan_x_[i][static_cast<size_t>(n_h)];
        guess_u[i][static_cast<size_t>(n_h) - 1] = plan_u_[i][static_cast<size_t>(n_h) - 1];
      }
    }

    if (options_.method == CentralizedMethod::kSqp) {
      for (size_t i = 0; i < na; ++i) {
        const Clock::time_point t0 = Clock::now();
        if (have_qp_warm_[i]) {
          ShiftOcpQpSolution(measured[i], &qp_warm_[i]);
        }
        double remaining = 0.0;
        if (options_.time_budget_s > 0) {
          remaining = std::max(1e-9, options_.time_budget_s - SecondsSince(start));
        }
        SqpResult r = SolveSqp(problem.agents[i], guess_x[i], options_.sqp_iterations,
                               options_.sqp_tolerance, static_cast<int>(i), remaining);
        result.solve_times_s.push_back(SecondsSince(t0));
        result.sqp_iterations = std::max(result.sqp_iterations, r.iterations);
        if (!r.ok) {
          ApplyFallback(static_cast<int>(i), measured[i], &result);
          continue;
        }
        StoreSolution(static_cast<int>(i), r.qp_solution.x, r.qp_solution.u);
        result.wrenches[i] = tracking_[i].model().u_eq + Input(r.qp_solution.u[0]);
        for (int k = 1; k <= n_h; ++k) {
          result.predicted[i].push_back(r.qp_solution.x[static_cast<size_t>(k)].head<3>());
        }
      }
    } else {
      ObcaNlpSolution sol;
      sol.x = guess_x;
      sol.u = guess_u;
      nlp_solver_.ShiftWarmStart();
      ObcaIpoptOptions io = options_.ipopt;
      result.nlp_summary = nlp_solver_.Solve(problem, io, &sol);
      result.solve_times_s.push_back(result.nlp_summary.solve_time_s);
      bool ok = result.nlp_summary.ok() && sol.x.size() == na && sol.u.size() == na;
      for (size_t i = 0; ok && i < na; ++i) ok = sol.u[i][0].allFinite();
      for (size_t i = 0; i < na; ++i) {
        if (!ok) {
          ApplyFallback(static_cast<int>(i), measured[i], &result);
          continue;
        }
        StoreSolution(static_cast<int>(i), sol.x[i], sol.u[i]);
        const Input du = Input(sol.u[i][0])
                             .cwiseMax(-options_.tracking.limits.input)
                             .cwiseMin(options_.tracking.limits.input);
        result.wrenches[i] = tracking_[i].model().u_eq + du;
        for (int k = 1; k <= n_h; ++k) {
          result.predicted[i].push_back(sol.x[i][static_cast<size_t>(k)].head<3>());
        }
      }
    }
  } catch (const std::exception& e) {
    // Allocation failure or a violated invariant (a bug): brake every drone.
    Log(LogLevel::kError, std::string("centralized: step failed, braking: ") + e.what());
    result.failures = 0;
    for (size_t i = 0; i < na; ++i) {
      plan_valid_[i] = 0;
      result.fallback[i] = 1;
      result.wrenches[i] = tracking_[i].FallbackWrench(measured[i]);
      ++result.failures;
    }
  }
  for (size_t i = 0; i < na; ++i) {
    if (!result.wrenches[i].allFinite()) {
      plan_valid_[i] = 0;
      result.wrenches[i] = tracking_[i].model().u_eq;
      if (!result.fallback[i]) ++result.failures;
      result.fallback[i] = 1;
    }
  }
  return result;
}

// --- swarm controller --------------------------------------------------------------------------

namespace {

class CentralizedSwarmController final : public SwarmController {
 public:
  CentralizedSwarmController(std::string type, const ControllerSetup& setup,
                             const CentralizedMpcOptions& options)
      : type_(std::move(type)),
        mpc_(setup.vehicle, setup.world.ObstacleShapes(), setup.num_agents, options) {}
  std::string name() const override { return type_; }

  void Compute(const SwarmObservation& observation, std::vector<AgentCommand>* commands,
               ControlStepStats* stats) override {
    const Clock::time_point start = Clock::now();
    const size_t n = static_cast<size_t>(mpc_.num_agents());
    commands->resize(n);
    stats->solve_times_s.clear();
    stats->solver_failures = 0;
    internal::MeasuredAndGoals(observation, n, &measured_, &goals_, State::Zero());
    CentralizedMpcResult r = mpc_.Step(measured_, goals_);
    internal::MoveToCommands(&r, commands, stats);
    stats->wall_time_s = SecondsSince(start);
  }

 private:
  std::string type_;
  CentralizedMpc mpc_;
  std::vector<State> measured_;
  std::vector<Vec3> goals_;
};

}  // namespace

std::unique_ptr<SwarmController> MakeCentralizedController(const ControllerSetup& setup,
                                                           const CentralizedMpcOptions& options) {
  const std::string type =
      options.coupling == CentralizedCoupling::kJoint ? "centralized-joint" : "centralized";
  RequireValid(options, "controller '" + type + "'");
  const std::string backend = options.ResolvedQpSolver();
  if (options.method == CentralizedMethod::kSqp && !MakeQpSolver(backend)) {
    throw std::invalid_argument(std::string("controller '") + type + "': unknown QP solver '" +
                                backend + "'");
  }
  return std::make_unique<CentralizedSwarmController>(type, setup, options);
}

double MaxPrismPenetration(const DownwashPrism& prism, const std::vector<Vec3>& positions) {
  const Polytope shape = prism.At(Vec3::Zero());
  double worst = -kInf;
  for (size_t j = 0; j < positions.size(); ++j) {
    for (size_t i = 0; i < positions.size(); ++i) {
      if (i == j) continue;
      worst = std::max(worst, -shape.SignedDistance(positions[i] - positions[j]));
    }
  }
  return worst;
}

}  // namespace swarmpc
