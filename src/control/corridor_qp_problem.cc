#include "swarmpc/control/corridor_qp_problem.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>
#include <vector>

#include "drone_problem_util.h"
#include "orca_common.h"
#include "swarmpc/nlp/qp_solvers.h"
#include "swarmpc/qp/qp_solver.h"

namespace swarmpc {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
/// Half-width of the terminal hover band: velocity [m/s], angles [rad], rates [rad/s].
constexpr double kHoverSpeed = 0.02, kHoverAngle = 0.02, kHoverRate = 0.05;

using internal::FreeRow;

}  // namespace

PositionHalfSpace PairHalfSpace(const Vec3& pi, const Vec3& pj, int self, int other, double radius,
                                double z_scale, double bias, bool reciprocal) {
  const Vec3 e(1.0, 1.0, 1.0 / z_scale);  // the diagonal of E
  const Vec3 w = e.cwiseProduct(pi - pj);
  const double dist = w.norm();
  Vec3 n = dist > 1e-9 ? Vec3(w / dist) : Vec3(self < other ? -1.0 : 1.0, 0.0, 0.0);
  // Turned by at most acos(R / ‖w‖): nᵀw = ‖w‖ cos(turn) ≥ R keeps pi on its side.
  const double turn = dist > radius ? std::min(bias, std::acos(radius / dist)) : 0.0;
  if (turn > 0.0) n = internal::TurnAboutVertical(n, std::cos(turn), std::sin(turn));
  PositionHalfSpace h;
  h.a = e.cwiseProduct(n);  // nᵀE p = (E n)ᵀ p
  h.b = reciprocal ? h.a.dot(0.5 * (pi + pj)) + 0.5 * radius : h.a.dot(pj) + radius;
  return h;
}

double InterSampleRadius(double radius, double max_step) {
  return std::sqrt(radius * radius + max_step * max_step);
}

struct CorridorQpProblem::Data final : DroneProblemData {
  OcpQp qp;
  std::unique_ptr<QpSolver> solver;
  OcpQpSolution solution;
  std::vector<Vec3> ref;  // p̄_0..p̄_N
  double violation = 0.0;
  std::vector<std::pair<double, int>> nearest;  // (reference distance², neighbour), per stage
};

CorridorQpProblem::CorridorQpProblem(const VehicleParams& vehicle, const WorldSpec& world,
                                     const CorridorMpcOptions& options)
    : options_(options), tracking_(vehicle, options.tracking) {
  obstacles_ = world.ObstacleShapes();
  moving_ = world.moving_obstacles;
  const CorridorSpec& c = options_.corridor;
  obstacle_rows_ = std::min<int>(c.max_obstacles, static_cast<int>(obstacles_.size()));
  moving_rows_ = std::min<int>(c.max_obstacles, static_cast<int>(moving_.size()));
  pair_radius_ = InterSampleRadius(options_.PairRadius(), options_.MaxStep());
  obstacle_distance_ = options_.ObstacleDistance() + 0.5 * options_.MaxStep();
  if (!MakeQpSolver(options_.tracking.solver)) {
    throw std::invalid_argument("corridor-mpc: unknown QP solver '" + options_.tracking.solver +
                                "'");
  }
  // Candidates: twice the rows, so that each stage can keep the K whose references are
  // nearest at that stage (a symmetric choice: both drones of a pair see the same distance).
  sensing_.max_neighbors = 2 * c.max_neighbors;
  sensing_.sensing_radius = c.sensing_radius;
  sensing_.approach_time_s = options_.tracking.horizon * options_.tracking.dt;
  sensing_.share_plans = true;
  sensing_.error_samples =
      options_.risk.type != RiskType::kDeterministic ? options_.risk.samples : 0;
  sensing_.obstacle_distance = obstacle_distance_;
  sensing_.max_obstacles = obstacle_rows_;
  sensing_.max_moving = moving_rows_;
  sensing_.planner = options_.MakePathPlanner(world);
  sensing_.sight_clearance = options_.ObstacleDistance();
  sensing_.plan_latency_s = 3 * options_.tracking.dt;  // off the control thread
  sensing_.detour = true;
  sensing_.detour_planner = options_.MakeDetourPlanner(world, sensing_.planner);
  sensing_.detour_radius = 1.25 * pair_radius_;  // room for the planes around the path
  sensing_.detour_z_scale = c.z_scale;
}

CorridorQpProblem::~CorridorQpProblem() = default;

std::unique_ptr<DroneProblemData> CorridorQpProblem::CreateData() const {
  auto d = std::make_unique<Data>();
  const int n_h = options_.tracking.horizon;
  const int ng = rows_per_stage();
  const double w = options_.corridor.penalty;
  d->qp = tracking_.qp();
  for (int k = 1; k <= n_h; ++k) {
    OcpQpStage& st = d->qp.stages[static_cast<size_t>(k)];
    st.C = Eigen::MatrixXd::Zero(ng, kNx);
    st.D = Eigen::MatrixXd::Zero(ng, st.nu());
    st.d_lo = Eigen::VectorXd::Constant(ng, -kInf);
    st.d_hi = Eigen::VectorXd::Constant(ng, kInf);
    // Exact penalty (l1 weight w) with a small quadratic part for the interior point.
    st.d_soft_l2 = Eigen::VectorXd::Constant(ng, 1e-2 * w);
    st.d_soft_l1 = Eigen::VectorXd::Constant(ng, w);
  }
  // The last state a hover: the shifted plan, its last point held, is again a plan.
  OcpQpStage& last = d->qp.stages.back();
  for (int i = 0; i < 3; ++i) {
    last.x_lo[kVx + i] = -kHoverSpeed;
    last.x_hi[kVx + i] = kHoverSpeed;
    last.x_lo[kRoll + i] = -kHoverAngle;
    last.x_hi[kRoll + i] = kHoverAngle;
    last.x_lo[kP + i] = -kHoverRate;
    last.x_hi[kP + i] = kHoverRate;
  }
  d->solver = MakeQpSolver(options_.tracking.solver);
  d->ref.resize(static_cast<size_t>(n_h) + 1);
  d->nearest.reserve(static_cast<size_t>(sensing_.max_neighbors));
  return d;
}

const OcpQp& CorridorQpProblem::LastQp(const DroneProblemData& data) {
  return static_cast<const Data&>(data).qp;
}

double CorridorQpProblem::LastViolation(const DroneProblemData& data) {
  return static_cast<const Data&>(data).violation;
}

DroneSolution CorridorQpProblem::Solve(const DroneSituation& s, DroneProblemData* data) const {
  Data& d = static_cast<Data&>(*data);
  ReferencePoints(s, &d);
  d.qp.x0 = s.x0;
  d.violation = 0.0;
  for (int l = 1; l <= options_.tracking.horizon; ++l) {
    OcpQpStage& st = d.qp.stages[static_cast<size_t>(l)];
    internal::TrackTarget(s.target, &st);
    NeighborRows(s, l, &d);
    ObstacleRows(s, l, &d);
    MovingRows(s, l, &d);
  }
  return SolveQp(&d);
}

void CorridorQpProblem::ReferencePoints(const DroneSituation& s, Data* d) const {
  // The previous plan (made one tick ago) shifted by one step, its last point held; without
  // one, constant velocity from the measurement. The same arithmetic as a neighbour's
  // prediction of this drone from its broadcast (`PredictNeighbor` at age 1), so both drones
  // of a pair build their planes from the same numbers.
  const int n_h = options_.tracking.horizon;
  const double dt = options_.tracking.dt;
  const Vec3 p0 = Position(s.x0), v0 = Velocity(s.x0);
  d->ref[0] = p0;
  for (int l = 1; l <= n_h; ++l) {
    const size_t ls = static_cast<size_t>(l);
    if (s.have_plan) {
      const int idx = std::min(l + 1, n_h);
      const Eigen::VectorXd& x = s.plan_x[static_cast<size_t>(idx)];
      const Vec3 v = x.segment<3>(kVx);
      d->ref[ls] = x.head<3>() + ((l + 1 - idx) * dt) * v;
    } else {
      d->ref[ls] = p0 + (l * dt) * v0;
    }
  }
}

void CorridorQpProblem::NeighborRows(const DroneSituation& s, int l, Data* d) const {
  // One plane on p_l for each of the K candidates whose references are nearest at step l
  // (z-scaled, ties by index), in ascending index; O(C log C) per stage for C = 2K candidates.
  const CorridorSpec& c = options_.corridor;
  const size_t ls = static_cast<size_t>(l);
  OcpQpStage& st = d->qp.stages[ls];
  const Vec3& own = d->ref[ls];
  const Vec3 e(1.0, 1.0, 1.0 / c.z_scale);
  d->nearest.clear();
  for (size_t k = 0; k < s.neighbors.size(); ++k) {
    const TrackedNeighbor& nb = s.neighbors[k];
    d->nearest.emplace_back(e.cwiseProduct(own - nb.pos[ls]).squaredNorm(), static_cast<int>(k));
  }
  const size_t keep = std::min(d->nearest.size(), static_cast<size_t>(c.max_neighbors));
  std::partial_sort(d->nearest.begin(), d->nearest.begin() + static_cast<long>(keep),
                    d->nearest.end(), [&](const auto& x, const auto& y) {
                      return x.first != y.first ? x.first < y.first
                                                : s.neighbors[static_cast<size_t>(x.second)].id <
                                                      s.neighbors[static_cast<size_t>(y.second)].id;
                    });
  d->nearest.resize(keep);
  std::sort(d->nearest.begin(), d->nearest.end(), [&](const auto& x, const auto& y) {
    return s.neighbors[static_cast<size_t>(x.second)].id <
           s.neighbors[static_cast<size_t>(y.second)].id;
  });
  for (int r = 0; r < c.max_neighbors; ++r) {
    if (r >= static_cast<int>(d->nearest.size())) {
      FreeRow(&st, r);
      continue;
    }
    const TrackedNeighbor& nb =
        s.neighbors[static_cast<size_t>(d->nearest[static_cast<size_t>(r)].second)];
    const Vec3& pj = nb.pos[ls];
    // Reciprocal when both plan from the same pair of references: both plans broadcast at the
    // last tick, or neither drone has one yet (both at constant velocity from what they see).
    const bool same_pair = s.have_plan ? nb.plan_age == 1 : nb.plan_age < 0;
    const bool reciprocal = same_pair && nb.silent_margin == 0.0;
    double radius = pair_radius_ + nb.silent_margin;
    // A lost newest plan: the whole avoidance (not reciprocal, age > 1) around the last plan
    // held, shifted by its age and grown by half a longest step per tick it is older than one
    // (the neighbour has replanned since). Falling back to the own shifted plan instead made
    // most ticks of a lossy link fall back (crossing-noisy: 1 304 fallbacks, 5 collisions).
    if (nb.plan_late && nb.plan_age > 1) {
      radius += 0.5 * static_cast<double>(nb.plan_age - 1) * options_.MaxStep();
    }
    if (nb.errors != nullptr) {
      const Vec3 away = own - pj;
      const double dist = away.norm();
      if (dist > 1e-9) {
        double margin = 0.0;
        radius += internal::RiskTightening(options_.risk, nb.errors, l, away / dist, &margin);
      }
    }
    const PositionHalfSpace h =
        PairHalfSpace(own, pj, s.self, nb.id, radius, c.z_scale, c.right_hand_bias, reciprocal);
    st.C.row(r).setZero();
    st.C.row(r).head<3>() = h.a.transpose();
    st.d_lo[r] = h.b;
  }
}

void CorridorQpProblem::ObstacleRows(const DroneSituation& s, int l, Data* d) const {
  // The separating plane of each polytope in reach at p̄_l: n·p_l ≥ n·c + d_min + max_step/2.
  OcpQpStage& st = d->qp.stages[static_cast<size_t>(l)];
  for (int m = 0; m < obstacle_rows_; ++m) {
    const int r = options_.corridor.max_neighbors + m;
    if (m >= static_cast<int>(s.obstacles.size())) {
      FreeRow(&st, r);
      continue;
    }
    const Polytope& poly =
        obstacles_[static_cast<size_t>(s.obstacles[static_cast<size_t>(m)].second)];
    Vec3 n;
    double offset;
    internal::SeparatingPlane(poly, d->ref[static_cast<size_t>(l)], &n, &offset);
    st.C.row(r).setZero();
    st.C.row(r).head<3>() = n.transpose();
    st.d_lo[r] = offset + obstacle_distance_;
  }
}

void CorridorQpProblem::MovingRows(const DroneSituation& s, int l, Data* d) const {
  // Moving obstacles do not cooperate: the plane of the sphere or polytope at its predicted
  // centre c_l, the whole avoidance on this drone, tightened by its risk margin.
  const size_t ls = static_cast<size_t>(l);
  OcpQpStage& st = d->qp.stages[ls];
  for (int k = 0; k < moving_rows_; ++k) {
    const int r = options_.corridor.max_neighbors + obstacle_rows_ + k;
    if (k >= static_cast<int>(s.moving.size())) {
      FreeRow(&st, r);
      continue;
    }
    const TrackedMovingObstacle& mo = s.moving[static_cast<size_t>(k)];
    Vec3 n;
    double offset;
    internal::MovingObstaclePlane(moving_[static_cast<size_t>(mo.index)], mo.pos[ls], d->ref[ls],
                                  &n, &offset);
    double margin = 0.0;
    st.C.row(r).setZero();
    st.C.row(r).head<3>() = n.transpose();
    st.d_lo[r] = offset + obstacle_distance_ +
                 internal::RiskTightening(options_.risk, mo.errors, l, n, &margin);
  }
}

DroneSolution CorridorQpProblem::SolveQp(Data* d) const {
  const size_t nh = static_cast<size_t>(options_.tracking.horizon);
  const bool good =
      internal::SolveWarmThenCold(options_.tracking.solver_options, options_.tracking.horizon,
                                  d->qp, d->solver.get(), &d->solution, &d->have_warm);
  if (good) {
    // O(N (K + M)): the largest violation of a corridor row.
    for (size_t k = 1; k <= nh; ++k) {
      const OcpQpStage& st = d->qp.stages[k];
      for (int r = 0; r < st.ng(); ++r) {
        d->violation = std::max(d->violation, st.d_lo[r] - st.C.row(r).dot(d->solution.x[k]));
      }
    }
  }
  return {good, &d->solution.x, &d->solution.u};
}

}  // namespace swarmpc
