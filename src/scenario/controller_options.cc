#include "swarmpc/scenario/controller_options.h"

#include "swarmpc/common/random.h"

namespace swarmpc {
namespace {

/// The keep-out settings the polyhedral controllers (`centralized*`, `obca-risk`) share: the
/// margins to obstacles and neighbours' prisms, the prism, the penalty on a violation.
template <class Options>
void SetKeepOuts(const CentralizedSpec& cs, Options* o) {
  o->obstacle_margin = cs.obstacle_margin;
  o->agent_margin = cs.agent_margin;
  o->prism = cs.prism;
  o->collision_l2 = cs.collision_l2;
  o->collision_l1 = cs.collision_l1;
}

}  // namespace

ControllerSetup ControllerSetupFor(const Scenario& scenario) {
  ControllerSetup setup;
  setup.vehicle = scenario.vehicle;
  setup.world = scenario.world;
  setup.num_agents = static_cast<int>(scenario.agents.size());
  return setup;
}

TrackingMpcOptions TrackingMpcOptionsFor(const Scenario& scenario) {
  const ControllerSpec& c = scenario.controller;
  TrackingMpcOptions o;
  o.dt = c.dt;
  o.horizon = c.horizon;
  o.discretization = c.discretization;
  o.q_diag = c.q_diag;
  o.r_diag = c.r_diag;
  o.limits = c.limits;
  o.terminal_cost = c.terminal_cost;
  o.bounds_min = scenario.world.bounds_min;
  o.bounds_max = scenario.world.bounds_max;
  o.body_radius = scenario.vehicle.body_radius;
  o.solver = c.solver;
  o.solver_options.time_budget_s = c.solver_time_budget_s;
  return o;
}

CentralizedMpcOptions CentralizedMpcOptionsFor(const Scenario& scenario) {
  const ControllerSpec& c = scenario.controller;
  const CentralizedSpec& cs = c.centralized;
  CentralizedMpcOptions o;
  o.tracking = TrackingMpcOptionsFor(scenario);
  o.method = cs.method;
  o.coupling = CentralizedCoupling::kFixedPrisms;
  if (c.type == "centralized-joint") {
    o.coupling = CentralizedCoupling::kJoint;
    o.method = CentralizedMethod::kIpopt;
  }
  o.qp_solver = c.solver;
  o.sqp_iterations = cs.sqp_iterations;
  o.sqp_tolerance = cs.sqp_tolerance;
  SetKeepOuts(cs, &o);
  o.time_budget_s = c.solver_time_budget_s;
  o.ipopt.time_budget_s = c.solver_time_budget_s;
  return o;
}

OrcaMpcOptions OrcaMpcOptionsFor(const Scenario& scenario) {
  OrcaMpcOptions o;
  o.tracking = TrackingMpcOptionsFor(scenario);
  o.orca = scenario.controller.orca;
  o.risk = scenario.controller.risk;
  o.threads = scenario.controller.threads;
  return o;
}

CorridorMpcOptions CorridorMpcOptionsFor(const Scenario& scenario) {
  CorridorMpcOptions o;
  o.tracking = TrackingMpcOptionsFor(scenario);
  o.corridor = CorridorSpecForVehicle(scenario.controller.corridor, scenario.vehicle);
  o.risk = scenario.controller.risk;
  o.threads = scenario.controller.threads;
  return o;
}

ObcaRiskMpcOptions ObcaRiskMpcOptionsFor(const Scenario& scenario) {
  const ControllerSpec& c = scenario.controller;
  ObcaRiskMpcOptions o;
  o.tracking = TrackingMpcOptionsFor(scenario);
  o.risk = c.risk;
  o.sensing_radius = c.orca.sensing_radius;
  o.max_neighbors = c.orca.max_neighbors;
  o.share_plans = c.orca.share_plans;
  o.planner_resolution = c.orca.planner_resolution;
  SetKeepOuts(c.centralized, &o);
  o.ipopt.time_budget_s = c.solver_time_budget_s;
  return o;
}

Perception PerceptionFor(const Scenario& scenario) {
  return Perception(scenario.simulation.observation_noise, scenario.simulation.communication,
                    scenario.controller.dt, DeriveSeed(scenario.simulation.seed, 3));
}

bool SharesPlans(const Scenario& scenario) {
  return scenario.controller.type == "corridor-mpc" || scenario.controller.orca.share_plans;
}

}  // namespace swarmpc
