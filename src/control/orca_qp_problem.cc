#include "swarmpc/control/orca_qp_problem.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "drone_problem_util.h"
#include "orca_common.h"
#include "swarmpc/nlp/qp_solvers.h"
#include "swarmpc/orca/orca.h"
#include "swarmpc/qp/qp_solver.h"
#include "swarmpc/risk/risk_measures.h"

namespace swarmpc {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
using internal::FreeRow;

}  // namespace

struct OrcaQpProblem::Data final : DroneProblemData {
  OcpQp qp;
  std::unique_ptr<QpSolver> solver;
  OcpQpSolution solution;
  std::vector<Vec3> own_pos, own_vel;  // own predictions x_0..x_N
  double max_margin = 0.0;             // the largest tightening of the last QP [m]
};

OrcaQpProblem::OrcaQpProblem(const VehicleParams& vehicle, const WorldSpec& world,
                             const OrcaMpcOptions& options)
    : options_(options), tracking_(vehicle, options.tracking) {
  obstacles_ = world.ObstacleShapes();
  moving_ = world.moving_obstacles;
  const OrcaSpec& orca = options_.orca;
  obstacle_rows_ = std::min<int>(orca.max_obstacles, static_cast<int>(obstacles_.size()));
  moving_rows_ = std::min<int>(orca.max_obstacles, static_cast<int>(moving_.size()));
  pair_shape_ = options_.PairShape();
  cos_bias_ = std::cos(orca.right_hand_bias);
  sin_bias_ = std::sin(orca.right_hand_bias);
  if (!MakeQpSolver(options_.tracking.solver)) {
    throw std::invalid_argument("orca-mpc: unknown QP solver '" + options_.tracking.solver + "'");
  }
  sensing_.max_neighbors = orca.max_neighbors;
  sensing_.sensing_radius = orca.sensing_radius;
  sensing_.approach_time_s = orca.tau;
  sensing_.share_plans = orca.share_plans;
  sensing_.error_samples =
      options_.risk.type != RiskType::kDeterministic ? options_.risk.samples : 0;
  sensing_.obstacle_distance = options_.ObstacleDistance();
  sensing_.max_obstacles = obstacle_rows_;
  sensing_.max_moving = moving_rows_;
  sensing_.planner = options_.MakePathPlanner(world);
  sensing_.sight_clearance = options_.SightClearance();
}

OrcaQpProblem::~OrcaQpProblem() = default;

std::unique_ptr<DroneProblemData> OrcaQpProblem::CreateData() const {
  auto d = std::make_unique<Data>();
  const int n_h = options_.tracking.horizon;
  const int ng = rows_per_stage();
  d->qp = tracking_.qp();
  for (int k = 1; k <= n_h; ++k) {
    OcpQpStage& st = d->qp.stages[static_cast<size_t>(k)];
    st.C = Eigen::MatrixXd::Zero(ng, kNx);
    st.D = Eigen::MatrixXd::Zero(ng, st.nu());
    st.d_lo = Eigen::VectorXd::Constant(ng, -kInf);
    st.d_hi = Eigen::VectorXd::Constant(ng, kInf);
    st.d_soft_l2 = Eigen::VectorXd::Constant(ng, options_.orca.slack_l2);
    st.d_soft_l1 = Eigen::VectorXd::Constant(ng, options_.orca.slack_l1);
  }
  d->solver = MakeQpSolver(options_.tracking.solver);
  d->own_pos.resize(static_cast<size_t>(n_h) + 1);
  d->own_vel.resize(static_cast<size_t>(n_h) + 1);
  return d;
}

const OcpQp& OrcaQpProblem::LastQp(const DroneProblemData& data) {
  return static_cast<const Data&>(data).qp;
}

double OrcaQpProblem::LastMaxMargin(const DroneProblemData& data) {
  return static_cast<const Data&>(data).max_margin;
}

DroneSolution OrcaQpProblem::Solve(const DroneSituation& s, DroneProblemData* data) const {
  Data& d = static_cast<Data&>(*data);
  PredictOwn(s, &d);
  d.qp.x0 = s.x0;
  d.max_margin = 0.0;
  for (int l = 1; l <= options_.tracking.horizon; ++l) {
    OcpQpStage& st = d.qp.stages[static_cast<size_t>(l)];
    internal::TrackTarget(s.target, &st);
    NeighborRows(s, l, &d);
    ObstacleRows(s, l, &d);
    MovingRows(s, l, &d);
  }
  return SolveQp(&d);
}

void OrcaQpProblem::PredictOwn(const DroneSituation& s, Data* d) const {
  // The previous plan shifted by one step (made one step ago, its state l + 1 is the prediction
  // for step l now), else constant velocity.
  const int n_h = options_.tracking.horizon;
  const double dt = options_.tracking.dt;
  const Vec3 p0 = Position(s.x0), v0 = Velocity(s.x0);
  d->own_pos[0] = p0;
  d->own_vel[0] = v0;
  for (int l = 1; l <= n_h; ++l) {
    const size_t ls = static_cast<size_t>(l);
    if (s.have_plan) {
      const Eigen::VectorXd& x = s.plan_x[static_cast<size_t>(std::min(l + 1, n_h))];
      d->own_vel[ls] = x.segment<3>(kVx);
      d->own_pos[ls] = x.head<3>() + (l + 1 > n_h ? Vec3(dt * d->own_vel[ls]) : Vec3::Zero());
    } else {
      d->own_pos[ls] = p0 + (l * dt) * v0;
      d->own_vel[ls] = v0;
    }
  }
}

void OrcaQpProblem::NeighborRows(const DroneSituation& s, int l, Data* d) const {
  // ORCA rows on the predicted velocity v_l (problem (4.1)); O(K) per stage.
  const OrcaSpec& orca = options_.orca;
  const double dt = options_.tracking.dt;
  const size_t ls = static_cast<size_t>(l);
  OcpQpStage& st = d->qp.stages[ls];
  const double tau_l = std::max(orca.tau - l * dt, orca.tau_min);
  for (int r = 0; r < orca.max_neighbors; ++r) {
    if (r >= static_cast<int>(s.neighbors.size())) {
      FreeRow(&st, r);
      continue;
    }
    const TrackedNeighbor& nb = s.neighbors[static_cast<size_t>(r)];
    const Vec3& pj = nb.pos[ls];
    const Vec3& vj = nb.vel[ls];
    OrcaPairShape pair = pair_shape_;
    if (nb.errors != nullptr) {
      const Vec3 away = d->own_pos[ls] - pj;
      const double dist = away.norm();
      if (dist > 1e-9) {
        pair.combined_radius +=
            internal::RiskTightening(options_.risk, nb.errors, l, away / dist, &d->max_margin);
      }
    }
    // A silent neighbour no longer reciprocates: this drone takes the whole avoidance, around a
    // radius grown by its uncertainty.
    pair.combined_radius += nb.silent_margin;
    const OrcaPlaneResult orca_plane =
        ComputeOrcaPlane(pj - d->own_pos[ls], d->own_vel[ls], vj, pair, tau_l, dt,
                         nb.silent_margin > 0.0 ? 1.0 : 0.5);
    const Vec3 n = internal::TurnAboutVertical(orca_plane.plane.normal, cos_bias_, sin_bias_);
    st.C.row(r).setZero();
    st.C.row(r).segment<3>(kVx) = n.transpose();
    st.d_lo[r] = n.dot(orca_plane.plane.point);
  }
}

void OrcaQpProblem::ObstacleRows(const DroneSituation& s, int l, Data* d) const {
  // Separating planes of nearby polytopes on the predicted position p_l: n·p ≥ n·c + d_min.
  const double d_min = options_.ObstacleDistance();
  OcpQpStage& st = d->qp.stages[static_cast<size_t>(l)];
  for (int m = 0; m < obstacle_rows_; ++m) {
    const int r = options_.orca.max_neighbors + m;
    if (m >= static_cast<int>(s.obstacles.size())) {
      FreeRow(&st, r);
      continue;
    }
    const Polytope& poly =
        obstacles_[static_cast<size_t>(s.obstacles[static_cast<size_t>(m)].second)];
    Vec3 n;
    double offset;
    internal::SeparatingPlane(poly, d->own_pos[static_cast<size_t>(l)], &n, &offset);
    st.C.row(r).setZero();
    st.C.row(r).head<3>() = n.transpose();
    st.d_lo[r] = offset + d_min;
  }
}

void OrcaQpProblem::MovingRows(const DroneSituation& s, int l, Data* d) const {
  // Moving obstacles at their predicted position c_l: the separating plane of the sphere or
  // polytope moved to c_l, n·p ≥ n·(closest point) + d_min + δ. Non-cooperative: the drone
  // takes the whole avoidance on itself.
  const double d_min = options_.ObstacleDistance();
  const size_t ls = static_cast<size_t>(l);
  OcpQpStage& st = d->qp.stages[ls];
  for (int k = 0; k < moving_rows_; ++k) {
    const int r = options_.orca.max_neighbors + obstacle_rows_ + k;
    st.C.row(r).setZero();
    if (k >= static_cast<int>(s.moving.size())) {
      st.d_lo[r] = -kInf;
      continue;
    }
    const TrackedMovingObstacle& mo = s.moving[static_cast<size_t>(k)];
    Vec3 n;
    double offset;
    internal::MovingObstaclePlane(moving_[static_cast<size_t>(mo.index)], mo.pos[ls],
                                  d->own_pos[ls], &n, &offset);
    st.C.row(r).head<3>() = n.transpose();
    st.d_lo[r] =
        offset + d_min + internal::RiskTightening(options_.risk, mo.errors, l, n, &d->max_margin);
  }
}

DroneSolution OrcaQpProblem::SolveQp(Data* d) const {
  const bool good =
      internal::SolveWarmThenCold(options_.tracking.solver_options, options_.tracking.horizon,
                                  d->qp, d->solver.get(), &d->solution, &d->have_warm);
  return {good, &d->solution.x, &d->solution.u};
}

}  // namespace swarmpc
