#include "swarmpc/distributed/node.h"

namespace swarmpc::distributed {
namespace {

/// A name as a ROS 2 topic token: letters, digits and underscores, not starting with a digit
/// (so "walker-a" is "walker_a" on the wire; the message itself carries the real name).
std::string Token(const std::string& name) {
  std::string t;
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9');
    t += ok ? c : '_';
  }
  if (t.empty() || (t[0] >= '0' && t[0] <= '9')) t = "_" + t;
  return t;
}

}  // namespace

const char* TimeModeName(TimeMode mode) {
  return mode == TimeMode::kLockStep ? "lockstep" : "realtime";
}

std::string EstimateTopic(const std::string& drone) { return "rt/" + Token(drone) + "/estimate"; }
std::string OdomTopic(const std::string& drone) { return "rt/" + Token(drone) + "/odom"; }
std::string StateTopic(const std::string& drone) { return "rt/" + Token(drone) + "/state"; }
std::string CommandTopic(const std::string& drone) { return "rt/" + Token(drone) + "/cmd"; }
std::string PlanTopic(const std::string& drone) { return "rt/" + Token(drone) + "/plan"; }
std::string DiagnosticsTopic(const std::string& drone) {
  return "rt/" + Token(drone) + "/diagnostics";
}
std::string ObstacleTopic(const std::string& name) {
  return "rt/obstacles/" + Token(name) + "/odom";
}

}  // namespace swarmpc::distributed
