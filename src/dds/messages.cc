#include "swarmpc/dds/messages.h"

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>

#include "swarmpc/dynamics/multirotor_model.h"
#include "wire.h"

namespace swarmpc::dds {

TimeStamp TimeStamp::FromSeconds(double t) {
  TimeStamp stamp;
  if (!(t > 0.0)) return stamp;  // negative, zero or NaN
  constexpr double kMaxSeconds = std::numeric_limits<std::int32_t>::max();
  if (t >= kMaxSeconds) {
    stamp.sec = std::numeric_limits<std::int32_t>::max();
    stamp.nanosec = 999'999'999;
    return stamp;
  }
  const std::int64_t ns = std::llround(t * 1e9);
  stamp.sec = static_cast<std::int32_t>(ns / 1'000'000'000);
  stamp.nanosec = static_cast<std::uint32_t>(ns % 1'000'000'000);
  return stamp;
}

// nanosec / 1e9 is the correctly rounded quotient of two exact numbers, so a stamp of a whole
// number of nanoseconds below 1 s (a control period such as 0.05 s) comes back as the same double.
double TimeStamp::Seconds() const { return sec + nanosec / 1e9; }

std::int64_t TimeStamp::Nanoseconds() const {
  return static_cast<std::int64_t>(sec) * 1'000'000'000 + nanosec;
}

std::string StatusMsg::Value(const std::string& key) const {
  for (const auto& [k, v] : values) {
    if (k == key) return v;
  }
  return "";
}

namespace wire {
namespace {

constexpr char kWorld[] = "world";
constexpr std::string_view kBaseLink = "/base_link";

char* Chars(const std::string& s) { return const_cast<char*>(s.c_str()); }
char* Chars(const char* s) { return const_cast<char*>(s); }
std::string String(const char* s) { return s ? std::string(s) : std::string(); }

// The drone of frame "<drone>/base_link"; any other frame is returned whole (and then fails the
// reader's name check).
std::string DroneOfBodyFrame(const char* frame) {
  std::string name = String(frame);
  if (name.size() > kBaseLink.size() &&
      std::string_view(name).substr(name.size() - kBaseLink.size()) == kBaseLink) {
    name.resize(name.size() - kBaseLink.size());
  }
  return name;
}

builtin_interfaces_msg_dds__Time_ ToWire(const TimeStamp& t) { return {t.sec, t.nanosec}; }

bool FromWire(const builtin_interfaces_msg_dds__Time_& t, const char* field, TimeStamp* out,
              std::string* why) {
  if (t.sec < 0) {
    *why = std::string(field) + ".sec is negative (" + std::to_string(t.sec) + ")";
    return false;
  }
  if (t.nanosec >= 1'000'000'000u) {
    *why = std::string(field) + ".nanosec is " + std::to_string(t.nanosec) + " (not < 10^9)";
    return false;
  }
  out->sec = t.sec;
  out->nanosec = t.nanosec;
  return true;
}

// The index of the first non-finite of v[0..n), or -1. Field paths are only formatted when a
// check fails.
int FirstNonFinite(const double* v, int n) {
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) return i;
  }
  return -1;
}

std::string NotFinite(std::string field, double v) {
  return field + (std::isnan(v) ? " is NaN" : v > 0 ? " is inf" : " is -inf");
}

bool Finite3(const double* v, const char* field, std::string* why) {
  const int i = FirstNonFinite(v, 3);
  if (i < 0) return true;
  *why = NotFinite(std::string(field) + "[" + std::to_string(i) + "]", v[i]);
  return false;
}

// x, y, z of `field` finite; on failure `why` names prefix + field + ".x" (or .y, .z).
bool FiniteXyz(double x, double y, double z, const char* field, std::string* why,
               const std::string& prefix = "") {
  const double v[3] = {x, y, z};
  const int i = FirstNonFinite(v, 3);
  if (i < 0) return true;
  static const char* const kAxis[3] = {".x", ".y", ".z"};
  *why = NotFinite(prefix + field + kAxis[i], v[i]);
  return false;
}

template <class Xyz>
bool FiniteXyz(const Xyz& v, const char* field, std::string* why) {
  return FiniteXyz(v.x, v.y, v.z, field, why);
}

// The unit quaternion of `q` (field `field`), false when it is not finite or has zero norm.
bool Orientation(const geometry_msgs_msg_dds__Quaternion_& q, const char* field,
                 Eigen::Quaterniond* out, std::string* why) {
  const double c[4] = {q.x, q.y, q.z, q.w};
  if (const int i = FirstNonFinite(c, 4); i >= 0) {
    static const char* const kPart[4] = {".x", ".y", ".z", ".w"};
    *why = NotFinite(std::string(field) + kPart[i], c[i]);
    return false;
  }
  *out = Eigen::Quaterniond(q.w, q.x, q.y, q.z);
  const double norm = out->norm();
  if (!(norm > 1e-9)) {
    *why = std::string(field) + " has zero norm";
    return false;
  }
  out->coeffs() /= norm;
  return true;
}

bool IsIdentity(const geometry_msgs_msg_dds__Quaternion_& q) {
  return q.x == 0.0 && q.y == 0.0 && q.z == 0.0 && q.w == 1.0;
}

// time_from_start of plan point k for a spacing of `dt_ns` nanoseconds.
builtin_interfaces_msg_dds__Duration_ PointTime(std::int64_t k, std::int64_t dt_ns) {
  const std::int64_t ns = k * dt_ns;
  return {static_cast<std::int32_t>(ns / 1'000'000'000),
          static_cast<std::uint32_t>(ns % 1'000'000'000)};
}

double Seconds(const builtin_interfaces_msg_dds__Duration_& d) { return d.sec + d.nanosec / 1e9; }

}  // namespace

// ---- DroneStateMsg <-> swarmpc_msgs/DroneState --------------------------------------------------

void Encode(const DroneStateMsg& msg, NoBuffers*, swarmpc_msgs_msg_dds__DroneState_* sample) {
  sample->header.stamp = ToWire(msg.stamp);
  sample->header.frame_id = Chars(kWorld);
  sample->child_frame_id = Chars(msg.drone);
  for (int i = 0; i < 3; ++i) {
    sample->position[i] = msg.x[kX + i];
    sample->velocity[i] = msg.x[kVx + i];
    sample->euler_zxy[i] = msg.x[kRoll + i];
    sample->body_rates[i] = msg.x[kP + i];
  }
}

bool Decode(const swarmpc_msgs_msg_dds__DroneState_& s, DroneStateMsg* msg, std::string* why) {
  if (!FromWire(s.header.stamp, "header.stamp", &msg->stamp, why) ||
      !Finite3(s.position, "position", why) || !Finite3(s.velocity, "velocity", why) ||
      !Finite3(s.euler_zxy, "euler_zxy", why) || !Finite3(s.body_rates, "body_rates", why)) {
    return false;
  }
  msg->drone = String(s.child_frame_id);
  for (int i = 0; i < 3; ++i) {
    msg->x[kX + i] = s.position[i];
    msg->x[kVx + i] = s.velocity[i];
    msg->x[kRoll + i] = s.euler_zxy[i];
    msg->x[kP + i] = s.body_rates[i];
  }
  return true;
}

// ---- OdometryMsg <-> nav_msgs/Odometry (body-frame twist, REP 105) ------------------------------

void Encode(const OdometryMsg& msg, FrameBuffer* buffers, nav_msgs_msg_dds__Odometry_* sample) {
  const State& x = msg.x;
  // (2.1): body → world, R = Rz(ψ) Rx(φ) Ry(θ), the simulator's convention.
  const Mat3 r = RotationZXY(x[kRoll], x[kPitch], x[kYaw]);
  Eigen::Quaterniond q(r);
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();  // the same rotation, w ≥ 0
  const Vec3 v_body = r.transpose() * Velocity(x);
  buffers->frame.assign(msg.drone).append(kBaseLink);
  sample->header.stamp = ToWire(msg.stamp);
  sample->header.frame_id = Chars(kWorld);
  sample->child_frame_id = Chars(buffers->frame);
  sample->pose.pose.position = {x[kX], x[kY], x[kZ]};
  sample->pose.pose.orientation = {q.x(), q.y(), q.z(), q.w()};
  sample->twist.twist.linear = {v_body.x(), v_body.y(), v_body.z()};
  sample->twist.twist.angular = {x[kP], x[kQ], x[kR]};
}

bool Decode(const nav_msgs_msg_dds__Odometry_& s, OdometryMsg* msg, std::string* why) {
  Eigen::Quaterniond q;
  if (!FromWire(s.header.stamp, "header.stamp", &msg->stamp, why) ||
      !FiniteXyz(s.pose.pose.position, "pose.pose.position", why) ||
      !Orientation(s.pose.pose.orientation, "pose.pose.orientation", &q, why) ||
      !FiniteXyz(s.twist.twist.linear, "twist.twist.linear", why) ||
      !FiniteXyz(s.twist.twist.angular, "twist.twist.angular", why)) {
    return false;
  }
  const Mat3 r = q.toRotationMatrix();
  const auto& lin = s.twist.twist.linear;
  const Vec3 v_world = r * Vec3(lin.x, lin.y, lin.z);
  msg->drone = DroneOfBodyFrame(s.child_frame_id);
  const auto& p = s.pose.pose.position;
  msg->x.segment<3>(kX) = Vec3(p.x, p.y, p.z);
  msg->x.segment<3>(kVx) = v_world;
  msg->x.segment<3>(kRoll) = EulerZXYFromRotation(r);
  const auto& w = s.twist.twist.angular;
  msg->x.segment<3>(kP) = Vec3(w.x, w.y, w.z);
  return true;
}

// ---- CommandMsg <-> geometry_msgs/WrenchStamped -------------------------------------------------

void Encode(const CommandMsg& msg, FrameBuffer* buffers,
            geometry_msgs_msg_dds__WrenchStamped_* sample) {
  buffers->frame.assign(msg.drone).append(kBaseLink);
  sample->header.stamp = ToWire(msg.stamp);
  sample->header.frame_id = Chars(buffers->frame);
  sample->wrench.force = {0.0, 0.0, msg.u[0]};
  sample->wrench.torque = {msg.u[1], msg.u[2], msg.u[3]};
}

bool Decode(const geometry_msgs_msg_dds__WrenchStamped_& s, CommandMsg* msg, std::string* why) {
  if (!FromWire(s.header.stamp, "header.stamp", &msg->stamp, why) ||
      !FiniteXyz(s.wrench.force, "wrench.force", why) ||
      !FiniteXyz(s.wrench.torque, "wrench.torque", why)) {
    return false;
  }
  // The thrust acts along body z; a lateral force is not something a multirotor can apply.
  if (s.wrench.force.x != 0.0 || s.wrench.force.y != 0.0) {
    *why = "wrench.force has a lateral part (" + std::to_string(s.wrench.force.x) + ", " +
           std::to_string(s.wrench.force.y) + "); thrust acts along body z only";
    return false;
  }
  msg->drone = DroneOfBodyFrame(s.header.frame_id);
  msg->u = Input(s.wrench.force.z, s.wrench.torque.x, s.wrench.torque.y, s.wrench.torque.z);
  return true;
}

// ---- PlanMsg <-> trajectory_msgs/MultiDOFJointTrajectory ----------------------------------------

void Encode(const PlanMsg& msg, PlanBuffers* buffers,
            trajectory_msgs_msg_dds__MultiDOFJointTrajectory_* sample) {
  // A malformed plan (positions and velocities of different lengths) is written as it is, the
  // missing entries as empty sequences: the reader rejects it, which is its job, not the writer's.
  const std::size_t n = std::max(msg.pos.size(), msg.vel.size());
  buffers->points.resize(n);
  buffers->transforms.resize(n);
  buffers->velocities.resize(n);
  const std::int64_t dt_ns = msg.dt > 0.0 && msg.dt < 1e9 ? std::llround(msg.dt * 1e9) : 0;
  for (std::size_t k = 0; k < n; ++k) {
    auto& transform = buffers->transforms[k];
    auto& twist = buffers->velocities[k];
    const bool has_pos = k < msg.pos.size(), has_vel = k < msg.vel.size();
    if (has_pos) transform.translation = {msg.pos[k].x(), msg.pos[k].y(), msg.pos[k].z()};
    transform.rotation = {0.0, 0.0, 0.0, 1.0};
    if (has_vel) twist.linear = {msg.vel[k].x(), msg.vel[k].y(), msg.vel[k].z()};
    twist.angular = {0.0, 0.0, 0.0};
    auto& point = buffers->points[k];
    const std::uint32_t n_pos = has_pos ? 1 : 0, n_vel = has_vel ? 1 : 0;
    point.transforms = {n_pos, n_pos, &transform, false};
    point.velocities = {n_vel, n_vel, &twist, false};
    point.accelerations = {0, 0, nullptr, false};
    point.time_from_start = PointTime(static_cast<std::int64_t>(k), dt_ns);
  }
  buffers->joint_name = Chars(msg.drone);
  sample->header.stamp = ToWire(msg.stamp);
  sample->header.frame_id = Chars(kWorld);
  sample->joint_names = {1, 1, &buffers->joint_name, false};
  sample->points = {static_cast<std::uint32_t>(n), static_cast<std::uint32_t>(n),
                    buffers->points.data(), false};
}

bool Decode(const trajectory_msgs_msg_dds__MultiDOFJointTrajectory_& s, PlanMsg* msg,
            std::string* why) {
  if (!FromWire(s.header.stamp, "header.stamp", &msg->stamp, why)) return false;
  if (s.joint_names._length == 0) {
    *why = "joint_names is empty (it names the drone)";
    return false;
  }
  const std::uint32_t n = s.points._length;
  msg->pos.clear();
  msg->vel.clear();
  msg->pos.reserve(n);
  msg->vel.reserve(n);
  msg->dt = 0.0;  // a plan of fewer than two points has no spacing
  for (std::uint32_t k = 0; k < n; ++k) {
    const auto& point = s.points._buffer[k];
    const auto at = [k] { return "points[" + std::to_string(k) + "]"; };
    if (point.transforms._length == 0 || point.velocities._length == 0) {
      std::uint32_t n_pos = 0, n_vel = 0;
      for (std::uint32_t j = 0; j < n; ++j) {
        n_pos += s.points._buffer[j].transforms._length > 0;
        n_vel += s.points._buffer[j].velocities._length > 0;
      }
      *why = at() + (point.transforms._length == 0 ? ".transforms" : ".velocities") +
             " is empty (" + std::to_string(n_pos) + " positions, " + std::to_string(n_vel) +
             " velocities)";
      return false;
    }
    const auto& t = point.transforms._buffer[0].translation;
    const auto& v = point.velocities._buffer[0].linear;
    if (!FiniteXyz(t.x, t.y, t.z, ".transforms[0].translation", why, at()) ||
        !FiniteXyz(v.x, v.y, v.z, ".velocities[0].linear", why, at())) {
      return false;
    }
    if (point.time_from_start.sec < 0 || point.time_from_start.nanosec >= 1'000'000'000u) {
      *why = at() + ".time_from_start is not a valid duration";
      return false;
    }
    msg->pos.emplace_back(t.x, t.y, t.z);
    msg->vel.emplace_back(v.x, v.y, v.z);
  }
  if (n >= 2) {
    msg->dt = Seconds(s.points._buffer[1].time_from_start);
    if (!(msg->dt > 0.0)) {
      *why = "points[1].time_from_start is 0 (dt must be > 0)";
      return false;
    }
    // Points are x_0..x_N at k·dt; anything else is not a plan of this form.
    for (std::uint32_t k = 0; k < n; ++k) {
      const double t = Seconds(s.points._buffer[k].time_from_start);
      if (std::abs(t - k * msg->dt) > 1e-6) {
        *why = "points[" + std::to_string(k) + "].time_from_start is " + std::to_string(t) +
               " s, not k·dt = " + std::to_string(k * msg->dt) + " s";
        return false;
      }
    }
  }
  msg->drone = String(s.joint_names._buffer[0]);
  return true;
}

// ---- ObstacleMsg <-> nav_msgs/Odometry ----------------------------------------------------------

void Encode(const ObstacleMsg& msg, NoBuffers*, nav_msgs_msg_dds__Odometry_* sample) {
  sample->header.stamp = ToWire(msg.stamp);
  sample->header.frame_id = Chars(kWorld);
  sample->child_frame_id = Chars(msg.name);
  sample->pose.pose.position = {msg.position.x(), msg.position.y(), msg.position.z()};
  sample->pose.pose.orientation = {0.0, 0.0, 0.0, 1.0};
  sample->twist.twist.linear = {msg.velocity.x(), msg.velocity.y(), msg.velocity.z()};
  sample->twist.twist.angular = {0.0, 0.0, 0.0};
}

bool Decode(const nav_msgs_msg_dds__Odometry_& s, ObstacleMsg* msg, std::string* why) {
  Eigen::Quaterniond q;
  if (!FromWire(s.header.stamp, "header.stamp", &msg->stamp, why) ||
      !FiniteXyz(s.pose.pose.position, "pose.pose.position", why) ||
      !Orientation(s.pose.pose.orientation, "pose.pose.orientation", &q, why) ||
      !FiniteXyz(s.twist.twist.linear, "twist.twist.linear", why)) {
    return false;
  }
  const auto& p = s.pose.pose.position;
  const auto& lin = s.twist.twist.linear;
  msg->name = String(s.child_frame_id);
  msg->position = Vec3(p.x, p.y, p.z);
  // Body and world axes coincide for swarmpc's obstacles (copied exactly); a rotated body frame
  // from another publisher is honoured.
  msg->velocity = IsIdentity(s.pose.pose.orientation) ? Vec3(lin.x, lin.y, lin.z)
                                                      : Vec3(q * Vec3(lin.x, lin.y, lin.z));
  return true;
}

// ---- ClockMsg <-> rosgraph_msgs/Clock -----------------------------------------------------------

void Encode(const ClockMsg& msg, NoBuffers*, rosgraph_msgs_msg_dds__Clock_* sample) {
  sample->clock = ToWire(msg.clock);
}

bool Decode(const rosgraph_msgs_msg_dds__Clock_& s, ClockMsg* msg, std::string* why) {
  return FromWire(s.clock, "clock", &msg->clock, why);
}

// ---- StatusMsg <-> diagnostic_msgs/DiagnosticStatus ---------------------------------------------

void Encode(const StatusMsg& msg, StatusBuffers* buffers,
            diagnostic_msgs_msg_dds__DiagnosticStatus_* sample) {
  buffers->values.resize(msg.values.size());
  for (std::size_t i = 0; i < msg.values.size(); ++i) {
    buffers->values[i] = {Chars(msg.values[i].first), Chars(msg.values[i].second)};
  }
  sample->level = msg.level;
  sample->name = Chars(msg.name);
  sample->message = Chars(msg.message);
  sample->hardware_id = Chars(msg.hardware_id);
  const auto n = static_cast<std::uint32_t>(buffers->values.size());
  sample->values = {n, n, buffers->values.data(), false};
}

bool Decode(const diagnostic_msgs_msg_dds__DiagnosticStatus_& s, StatusMsg* msg, std::string*) {
  msg->level = s.level;
  msg->name = String(s.name);
  msg->message = String(s.message);
  msg->hardware_id = String(s.hardware_id);
  msg->values.clear();
  msg->values.reserve(s.values._length);
  for (std::uint32_t i = 0; i < s.values._length; ++i) {
    msg->values.emplace_back(String(s.values._buffer[i].key), String(s.values._buffer[i].value));
  }
  return true;
}

}  // namespace wire
}  // namespace swarmpc::dds
