// The `controller:` section of a scenario file: one table of keys, each with its parser and the
// controller types that accept it (docs/scenario-format.md).
#include <algorithm>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "../common/enum_names.h"
#include "scenario_sections.h"
#include "swarmpc/common/log.h"
#include "swarmpc/nlp/qp_solvers.h"

namespace swarmpc::internal {

// --- controller ----------------------------------------------------------------------------------

namespace {

constexpr EnumName<Discretization> kDiscretizations[] = {
    {Discretization::kZeroOrderHold, "zoh"},
    {Discretization::kForwardEuler, "euler"},
};

constexpr EnumName<TerminalCost> kTerminalCosts[] = {
    {TerminalCost::kLqr, "lqr"},
    {TerminalCost::kStage, "stage"},
};

/// Reads the name under `key` as the value `table` gives it; an unknown name fails, naming
/// `what` and the known names.
template <typename Enum, std::size_t N>
void ReadName(const Context& ctx, const YAML::Node& node, const std::string& key,
              const EnumName<Enum> (&table)[N], const char* what, Enum* value) {
  const std::string name = ctx.String(node, key);
  if (const std::optional<Enum> known = ValueIn(table, name)) {
    *value = *known;
    return;
  }
  std::string message = "unknown ";
  message += what;
  message += " '" + name + "'; known: ";
  for (std::size_t i = 0; i < N; ++i) {
    if (i > 0) message += ", ";
    message += table[i].name;
  }
  ctx.Fail(node, key, message);
}

/// Reads one key under `controller:` into the spec.
using ControllerKeyParser = void (*)(const Context& ctx, const YAML::Node& node,
                                     const std::string& key, ControllerSpec* spec);

struct ControllerKey {
  std::string_view name;
  ControllerKeyParser parse;
  /// Controller types that accept the key; empty: all.
  std::vector<std::string_view> types;
};

/// The keys allowed under `controller:` besides `type`. A new controller adds its keys here
/// (restricted to its types) together with the ControllerSpec fields they fill.
const std::vector<ControllerKey>& ControllerKeys() {
  static const std::vector<ControllerKey> keys = {
      {"dt",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         s->dt = ctx.Number(node, key, Range::kPositive);
       },
       {}},
      {"horizon",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         const long long horizon = ctx.Integer(node, key);
         if (horizon < 1 || horizon > 100000) {
           ctx.Fail(node, key, "must be an integer >= 1, got " + std::to_string(horizon));
         }
         s->horizon = static_cast<int>(horizon);
       },
       {}},
      {"solver",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         s->solver = ctx.Name(node, key);
         const std::vector<std::string>& known = QpSolverNames();
         if (std::find(known.begin(), known.end(), s->solver) == known.end()) {
           ctx.Fail(node, key,
                    "unknown QP solver '" + s->solver + "' (known: " + Join(known) + ")");
         }
       },
       {}},
      {"discretization",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         ReadName(ctx, node, key, kDiscretizations, "discretization", &s->discretization);
       },
       {}},
      {"terminal_cost",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         ReadName(ctx, node, key, kTerminalCosts, "terminal cost", &s->terminal_cost);
       },
       {}},
      {"time_budget",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         s->solver_time_budget_s = ctx.Number(node, key, Range::kNonNegative);
       },
       {}},
      {"weights",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         MapReader m(ctx, node, key);
         m.Allow({"Q", "R"});
         m.Read("Q", &s->q_diag, Range::kNonNegative);
         m.Read("R", &s->r_diag, Range::kPositive);
       },
       {}},
      {"limits",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         MapReader m(ctx, node, key);
         m.Allow({"velocity", "angle", "rate", "input"});
         m.Read("velocity", &s->limits.velocity, Range::kPositive);
         m.Read("angle", &s->limits.angle, Range::kPositive);
         m.Read("rate", &s->limits.rate, Range::kPositive);
         m.Read("input", &s->limits.input, Range::kPositive);
       },
       {}},
      // --- centralised OBCA MPC (docs/centralized.md) ---
      {"method",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         const std::string method = ctx.String(node, key);
         if (method == "sqp") {
           s->centralized.method = CentralizedMethod::kSqp;
         } else if (method == "ipopt") {
           s->centralized.method = CentralizedMethod::kIpopt;
         } else {
           ctx.Fail(node, key, "unknown method '" + method + "'; known: sqp, ipopt");
         }
       },
       {"centralized"}},
      {"sqp",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         MapReader m(ctx, node, key);
         m.Allow({"iterations", "tolerance"});
         if (const YAML::Node* it = m.Find("iterations")) {
           const long long n = ctx.Integer(*it, m.Key("iterations"));
           if (n < 1 || n > 1000) {
             ctx.Fail(*it, m.Key("iterations"),
                      "must be an integer in 1..1000, got " + std::to_string(n));
           }
           s->centralized.sqp_iterations = static_cast<int>(n);
         }
         m.Read("tolerance", &s->centralized.sqp_tolerance, Range::kPositive);
       },
       {"centralized"}},
      {"obstacle_margin",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         s->centralized.obstacle_margin = ctx.Number(node, key, Range::kNonNegative);
       },
       {"centralized", "centralized-joint", "obca-risk"}},
      {"agent_margin",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         s->centralized.agent_margin = ctx.Number(node, key, Range::kNonNegative);
       },
       {"centralized", "centralized-joint", "obca-risk"}},
      {"downwash",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         MapReader m(ctx, node, key);
         m.Allow({"sides", "radius", "half_height"});
         if (const YAML::Node* sides = m.Find("sides")) {
           const long long n = ctx.Integer(*sides, m.Key("sides"));
           if (n < 3 || n > 64) {
             ctx.Fail(*sides, m.Key("sides"),
                      "must be an integer in 3..64, got " + std::to_string(n));
           }
           s->centralized.prism.sides = static_cast<int>(n);
         }
         m.Read("radius", &s->centralized.prism.radius, Range::kPositive);
         m.Read("half_height", &s->centralized.prism.half_height, Range::kPositive);
       },
       {"centralized", "centralized-joint", "obca-risk"}},
      {"collision_penalty",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         MapReader m(ctx, node, key);
         m.Allow({"l2", "l1"});
         m.Read("l2", &s->centralized.collision_l2, Range::kNonNegative);
         m.Read("l1", &s->centralized.collision_l1, Range::kNonNegative);
       },
       {"centralized", "centralized-joint", "obca-risk"}},
      {"threads",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         const long long n = ctx.Integer(node, key);
         if (n < 0 || n > 1024) {
           ctx.Fail(node, key,
                    "must be an integer in 0..1024 (0: one per core), got " + std::to_string(n));
         }
         s->threads = static_cast<int>(n);
       },
       {}},
      // --- risk-aware constraints (docs/risk.md) ---
      {"risk",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         MapReader m(ctx, node, key);
         m.Allow({"type", "alpha", "theta", "samples", "max_margin"});
         RiskSpec& r = s->risk;
         if (const YAML::Node* type = m.Find("type")) {
           const std::string name = ctx.String(*type, m.Key("type"));
           if (name == "deterministic") {
             r.type = RiskType::kDeterministic;
           } else if (name == "chance") {
             r.type = RiskType::kChance;
           } else if (name == "cvar") {
             r.type = RiskType::kCvar;
           } else if (name == "dr-cvar") {
             r.type = RiskType::kDrCvar;
           } else {
             ctx.Fail(
                 *type, m.Key("type"),
                 "unknown risk type '" + name + "'; known: deterministic, chance, cvar, dr-cvar");
           }
         }
         if (const YAML::Node* alpha = m.Find("alpha")) {
           r.alpha = ctx.Number(*alpha, m.Key("alpha"));
           if (!(r.alpha > 0.0 && r.alpha < 1.0)) {
             ctx.Fail(*alpha, m.Key("alpha"), "must be in (0, 1), got " + Num(r.alpha));
           }
         }
         m.Read("theta", &r.theta, Range::kNonNegative);
         if (const YAML::Node* samples = m.Find("samples")) {
           const long long n = ctx.Integer(*samples, m.Key("samples"));
           if (n < 1 || n > 1000) {
             ctx.Fail(*samples, m.Key("samples"),
                      "must be an integer in 1..1000, got " + std::to_string(n));
           }
           r.samples = static_cast<int>(n);
         }
         m.Read("max_margin", &r.max_margin, Range::kNonNegative);
       },
       {"orca-mpc", "obca-risk"}},
      // --- decentralised ORCA controllers (docs/orca.md) ---
      {"orca",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         MapReader m(ctx, node, key);
         const std::vector<std::string> all = {
             "tau",           "tau_min",         "agent_margin",
             "z_scale",       "sensing_radius",  "max_neighbors",
             "share_plans",   "penalty",         "obstacle_margin",
             "max_obstacles", "right_hand_bias", "planner_resolution"};
         if (s->type == "obca-risk") {
           // obca-risk uses only how far a drone senses, how many neighbours and plan sharing;
           // the other ORCA settings would be silently ignored, so they are errors — unless the
           // type was changed by --controller / --set: then the file's are dropped, with a
           // warning.
           const std::vector<std::string> used = {"sensing_radius", "max_neighbors", "share_plans"};
           if (ctx.FromOverride("controller.type")) {
             for (const std::string& dropped : m.DropFileKeysNotIn(used)) {
               Log(LogLevel::kWarning, dropped +
                                           ": not used by controller type obca-risk (set by "
                                           "an override); ignored");
             }
           }
           for (const std::string& name : all) {
             if (std::find(used.begin(), used.end(), name) != used.end()) continue;
             if (const YAML::Node* v = m.Find(name)) {
               ctx.Fail(*v, m.Key(name),
                        "an ORCA setting that controller type obca-risk does not use (it reads "
                        "only orca.sensing_radius, orca.max_neighbors and orca.share_plans; its "
                        "margins are controller.agent_margin and controller.obstacle_margin)");
             }
           }
           m.Allow(used, " (for controller type obca-risk)");
         } else {
           m.Allow(all);
         }
         OrcaSpec& o = s->orca;
         m.Read("tau", &o.tau, Range::kPositive);
         m.Read("tau_min", &o.tau_min, Range::kPositive);
         if (o.tau_min > o.tau) {
           // At the key the user wrote: tau_min when given, else tau (below the default floor).
           const char* at = m.Find("tau_min") ? "tau_min" : "tau";
           ctx.Fail(*m.Find(at), m.Key(at),
                    "tau_min (" + Num(o.tau_min) + ") must be <= tau (" + Num(o.tau) + ")" +
                        (m.Find("tau_min") ? "" : "; lower tau_min too"));
         }
         m.Read("agent_margin", &o.agent_margin, Range::kNonNegative);
         if (const YAML::Node* z = m.Find("z_scale")) {
           o.z_scale = ctx.Number(*z, m.Key("z_scale"));
           if (!(o.z_scale >= 1.0 && o.z_scale <= 10.0)) {
             ctx.Fail(*z, m.Key("z_scale"), "must be in [1, 10], got " + Num(o.z_scale));
           }
         }
         m.Read("sensing_radius", &o.sensing_radius, Range::kPositive);
         auto integer = [&](const char* name, int lo, int hi, int* out) {
           if (const YAML::Node* v = m.Find(name)) {
             const long long n = ctx.Integer(*v, m.Key(name));
             if (n < lo || n > hi) {
               ctx.Fail(*v, m.Key(name),
                        "must be an integer in " + std::to_string(lo) + ".." + std::to_string(hi) +
                            ", got " + std::to_string(n));
             }
             *out = static_cast<int>(n);
           }
         };
         integer("max_neighbors", 1, 64, &o.max_neighbors);
         integer("max_obstacles", 0, 64, &o.max_obstacles);
         m.Read("share_plans", &o.share_plans);
         if (const YAML::Node* p = m.Find("penalty")) {
           MapReader pm(ctx, *p, m.Key("penalty"));
           pm.Allow({"l2", "l1"});
           pm.Read("l2", &o.slack_l2, Range::kNonNegative);
           pm.Read("l1", &o.slack_l1, Range::kNonNegative);
           if (o.slack_l2 + o.slack_l1 <= 0) {
             ctx.Fail(*p, m.Key("penalty"), "l2 and l1 must not both be 0 (ORCA rows are soft)");
           }
         }
         m.Read("obstacle_margin", &o.obstacle_margin, Range::kNonNegative);
         if (const YAML::Node* b = m.Find("right_hand_bias")) {
           o.right_hand_bias = ctx.Number(*b, m.Key("right_hand_bias"));
           if (!(o.right_hand_bias >= 0.0 && o.right_hand_bias < 0.5)) {
             ctx.Fail(*b, m.Key("right_hand_bias"),
                      "must be in [0, 0.5) rad, got " + Num(o.right_hand_bias));
           }
         }
         m.Read("planner_resolution", &o.planner_resolution, Range::kPositive);
       },
       {"orca-mpc", "orca", "obca-risk"}},
  };
  return keys;
}

}  // namespace

ControllerSpec ParseController(const Context& ctx, MapReader m) {
  ControllerSpec spec;
  if (m.Has("type")) {
    spec.type = ctx.String(m.Get("type"), m.Key("type"));
    const std::vector<std::string> known = KnownControllerTypes();
    if (std::find(known.begin(), known.end(), spec.type) == known.end()) {
      ctx.Fail(m.Get("type"), m.Key("type"),
               "unknown controller type '" + spec.type + "'; known: " + Join(known));
    }
  }
  // obca-risk predicts its neighbours from their shared plans unless `orca.share_plans` says
  // otherwise (Algorithm 1's predictions from the neighbours' last solutions): at constant
  // velocity, drones meeting head-on each plan into the gap the other is predicted to leave
  // (hexagon-swap collides).
  if (spec.type == "obca-risk") spec.orca.share_plans = true;
  std::vector<std::string> allowed = {"type"};
  for (const ControllerKey& key : ControllerKeys()) {
    if (key.types.empty() ||
        std::find(key.types.begin(), key.types.end(), spec.type) != key.types.end()) {
      allowed.emplace_back(key.name);
    }
  }
  if (m.Has("type") && ctx.FromOverride(m.Key("type"))) {
    // The type was changed by --controller / --set: the file's settings of its own type that
    // the new one does not use are dropped, with a warning (an override's are still errors).
    for (const std::string& dropped : m.DropFileKeysNotIn(allowed)) {
      Log(LogLevel::kWarning, dropped + ": not used by controller type " + spec.type +
                                  " (set by an override); ignored");
    }
  }
  m.Allow(allowed, " (for controller type " + spec.type + ")");
  for (const ControllerKey& key : ControllerKeys()) {
    if (const YAML::Node* node = m.Find(key.name)) {
      key.parse(ctx, *node, m.Key(key.name), &spec);
    }
  }
  return spec;
}

}  // namespace swarmpc::internal
