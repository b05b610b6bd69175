#include "swarmpc/control/risk_obca_drone_problem.h"

#include <algorithm>
#include <span>
#include <string>
#include <utility>

#include "drone_problem_util.h"
#include "swarmpc/common/log.h"

namespace swarmpc {
namespace {

/// Keep-out identities, for deciding whether last step's primal-dual solution fits: a
/// neighbour j is j, moving obstacle m is n + m, static obstacle s is −1 − s.
int StaticId(int s) { return -1 - s; }

}  // namespace

struct RiskObcaDroneProblem::Data final : DroneProblemData {
  RiskObcaProblem problem;
  RiskObcaIpoptSolver solver;
  RiskObcaSolution solution;
  std::vector<int> ids, last_ids;  // keep-out identities of this and the last solved NLP
  size_t count = 0;                // keep-outs filled so far (entries beyond are reused storage)
  long solved_tick = -1;           // the tick of the last solve, and its summary
  RiskObcaSummary summary;
};

RiskObcaDroneProblem::RiskObcaDroneProblem(const VehicleParams& vehicle, const WorldSpec& world,
                                           const ObcaRiskMpcOptions& options)
    : options_(options), tracking_(vehicle, options.tracking) {
  for (const Polytope& p : world.ObstacleShapes()) {
    obstacle_shapes_.push_back(std::make_shared<const Polytope>(p));
  }
  for (const MovingObstacleSpec& m : world.moving_obstacles) {
    // A sphere of radius r as its bounding cube (side 2r): conservative, never less safe.
    moving_shapes_.push_back(std::make_shared<const Polytope>(
        m.shape == MovingObstacleSpec::Shape::kSphere
            ? Polytope::Box(Vec3::Zero(), Vec3::Constant(2.0 * m.radius))
            : m.body));
  }
  prism_ = std::make_shared<const Polytope>(options_.prism.At(Vec3::Zero()));
  sensing_.max_neighbors = options_.max_neighbors;
  sensing_.sensing_radius = options_.sensing_radius;
  sensing_.approach_time_s = options_.tracking.horizon * options_.tracking.dt;
  sensing_.neighbors_by_index = true;  // a stable keep-out order keeps the warm start
  sensing_.share_plans = options_.share_plans;
  sensing_.error_samples =
      options_.risk.type != RiskType::kDeterministic ? options_.risk.samples : 0;
  sensing_.obstacle_distance = options_.ObstacleDistance();
  sensing_.max_obstacles = static_cast<int>(obstacle_shapes_.size());
  sensing_.obstacles_by_index = true;
  sensing_.max_moving = static_cast<int>(moving_shapes_.size());
  sensing_.moving_by_index = true;
  sensing_.planner = options_.MakePathPlanner(world);
  sensing_.sight_clearance = options_.tracking.body_radius + 0.5 * options_.obstacle_margin;
}

RiskObcaDroneProblem::~RiskObcaDroneProblem() = default;

std::unique_ptr<DroneProblemData> RiskObcaDroneProblem::CreateData() const {
  auto d = std::make_unique<Data>();
  d->problem.qp = tracking_.qp();
  d->problem.risk = options_.risk;
  d->problem.chance_epsilon = options_.chance_epsilon;
  return d;
}

const RiskObcaProblem& RiskObcaDroneProblem::LastProblem(const DroneProblemData& data) {
  return static_cast<const Data&>(data).problem;
}

bool RiskObcaDroneProblem::SolvedAt(const DroneProblemData& data, long tick, int* keep_outs,
                                    RiskObcaSummary* summary) {
  const Data& d = static_cast<const Data&>(data);
  if (d.solved_tick != tick) return false;
  *keep_outs = static_cast<int>(d.problem.keep_outs.size());
  *summary = d.summary;
  return true;
}

RiskKeepOut& RiskObcaDroneProblem::Add(int id, const std::shared_ptr<const Polytope>& shape,
                                       double d_min, const PredictionErrorTracker* errors,
                                       Data* d) const {
  const int n_h = options_.tracking.horizon;
  const size_t nh = static_cast<size_t>(n_h);
  std::vector<RiskKeepOut>& keep_outs = d->problem.keep_outs;
  if (keep_outs.size() <= d->count) keep_outs.emplace_back();
  RiskKeepOut& k = keep_outs[d->count++];
  k.shape = shape;
  k.d_min = d_min;
  k.slack_l2 = options_.collision_l2;
  k.slack_l1 = options_.collision_l1;
  k.centers.resize(nh);
  if (errors == nullptr) {
    k.samples.clear();
  } else {
    k.samples.resize(nh);
    for (int l = 1; l <= n_h; ++l) {
      const std::span<const Vec3> w = errors->Samples(l);
      k.samples[static_cast<size_t>(l - 1)].assign(w.begin(), w.end());
    }
  }
  d->ids.push_back(id);
  return k;
}

void RiskObcaDroneProblem::AddKeepOuts(const DroneSituation& s, Data* d) const {
  const size_t nh = static_cast<size_t>(options_.tracking.horizon);
  const double d_obstacle = options_.ObstacleDistance();
  d->count = 0;
  d->ids.clear();
  for (const TrackedNeighbor& nb : s.neighbors) {
    RiskKeepOut& k = Add(nb.id, prism_, options_.agent_margin, nb.errors, d);
    for (size_t l = 0; l < nh; ++l) k.centers[l] = nb.pos[l + 1];
  }
  for (const TrackedMovingObstacle& mo : s.moving) {
    RiskKeepOut& k = Add(s.num_agents + mo.index, moving_shapes_[static_cast<size_t>(mo.index)],
                         d_obstacle, mo.errors, d);
    for (size_t l = 0; l < nh; ++l) k.centers[l] = mo.pos[l + 1];
  }
  for (const auto& [dist, index] : s.obstacles) {
    RiskKeepOut& k =
        Add(StaticId(index), obstacle_shapes_[static_cast<size_t>(index)], d_obstacle, nullptr, d);
    std::fill(k.centers.begin(), k.centers.end(), Vec3::Zero());
  }
  d->problem.keep_outs.resize(d->count);
}

DroneSolution RiskObcaDroneProblem::Solve(const DroneSituation& s, DroneProblemData* data) const {
  Data& d = static_cast<Data&>(*data);
  AddKeepOuts(s, &d);
  d.solved_tick = s.tick;
  // A neighbour or moving obstacle perceived as non-finite: no NLP can be built around it, so
  // the drone takes the fallback (its last plan avoided that thing).
  bool perceived = true;
  for (const RiskKeepOut& k : d.problem.keep_outs) {
    for (const Vec3& c : k.centers) perceived = perceived && c.allFinite();
  }
  OcpQp& qp = d.problem.qp;
  qp.x0 = s.x0;
  for (int l = 1; l <= options_.tracking.horizon; ++l) {
    internal::TrackTarget(s.target, &qp.stages[static_cast<size_t>(l)]);
  }
  return SolveNlp(s, perceived, &d);
}

void RiskObcaDroneProblem::SetGuess(const DroneSituation& s, Data* d) const {
  // The previous plan shifted by one step.
  const size_t nh = static_cast<size_t>(options_.tracking.horizon);
  RiskObcaSolution& sol = d->solution;
  sol.groups.clear();
  sol.x.assign(nh + 1, s.x0);
  sol.u.assign(nh, Eigen::VectorXd::Zero(kNu));
  if (!s.have_plan) return;
  for (size_t k = 1; k <= nh; ++k) sol.x[k] = s.plan_x[std::min(k + 1, nh)];
  for (size_t k = 0; k < nh; ++k) sol.u[k] = s.plan_u[std::min(k + 1, nh - 1)];
}

DroneSolution RiskObcaDroneProblem::SolveNlp(const DroneSituation& s, bool perceived,
                                             Data* d) const {
  // From the previous plan shifted by one step, λ from the exact duals at its positions. With
  // `ipopt.warm_start`, the stored primal-dual solution (shifted one stage) is used instead
  // when the keep-outs are the same things as last step (the solver also checks the sizes).
  const size_t nh = static_cast<size_t>(options_.tracking.horizon);
  RiskObcaSolution& sol = d->solution;
  if (d->have_warm && d->ids == d->last_ids) {
    d->solver.ShiftWarmStart();
  } else {
    d->solver.ResetWarmStart();
  }
  SetGuess(s, d);
  RiskObcaIpoptOptions io = options_.ipopt;
  RiskObcaSummary summary;
  if (perceived) {
    summary = d->solver.Solve(d->problem, io, &sol);
  } else {
    summary.status = NlpStatus::kNumericalError;
    summary.message = "a neighbour or moving obstacle is perceived as non-finite";
  }
  if (perceived && !summary.ok() && summary.warm_started &&
      summary.status != NlpStatus::kTimeBudgetExceeded) {
    // A stale warm start can stall an interior point: retry once cold, within the budget.
    double left = io.time_budget_s;
    if (io.time_budget_s > 0) left -= summary.solve_time_s;
    if (io.time_budget_s <= 0 || left > 0) {
      io.time_budget_s = left;
      d->solver.ResetWarmStart();
      SetGuess(s, d);
      summary = d->solver.Solve(d->problem, io, &sol);
    }
  }
  const bool good =
      summary.ok() && sol.u.size() == nh && sol.x.size() == nh + 1 && sol.u[0].allFinite();
  d->have_warm = good;
  d->last_ids = d->ids;
  if (!good && LogEnabled(LogLevel::kDebug)) {
    Log(LogLevel::kDebug,
        "obca-risk: drone " + std::to_string(s.self) + ": " + summary.BriefReport());
  }
  d->summary = std::move(summary);
  return {good, &sol.x, &sol.u};
}

}  // namespace swarmpc
