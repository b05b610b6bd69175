#include "swarmpc/dynamics/vehicle.h"

#include <Eigen/LU>
#include <cmath>
#include <numbers>
#include <sstream>

#include "swarmpc/dynamics/mixer.h"

namespace swarmpc {
namespace {

bool Fail(std::string* error, const std::string& message) {
  if (error != nullptr) *error = message;
  return false;
}

bool IsFinite(const Vec3& v) { return v.allFinite(); }

// det(S Sᵀ) of the allocation matrix S with rows scaled to unit norm: 1 when the rows are
// orthogonal (all presets), 0 when rank deficient, and by Hadamard's inequality never above 1.
// Row scaling makes the test independent of the different units of the thrust and moment rows
// (N vs N m, and k_F spans 4 orders of magnitude between presets).
double NormalizedGramDeterminant(const Eigen::MatrixXd& allocation) {
  Eigen::MatrixXd scaled = allocation;
  for (Eigen::Index i = 0; i < scaled.rows(); ++i) {
    const double norm = scaled.row(i).norm();
    if (!(norm > 0.0)) return 0.0;
    scaled.row(i) /= norm;
  }
  const Eigen::Matrix4d gram = scaled * scaled.transpose();
  return gram.determinant();
}

}  // namespace

double VehicleParams::arm_length() const {
  if (rotors.empty()) return 0.0;
  double sum = 0.0;
  for (const Rotor& rotor : rotors) sum += rotor.position.norm();
  return sum / static_cast<double>(rotors.size());
}

double VehicleParams::thrust_to_weight() const {
  const double max_thrust =
      static_cast<double>(rotors.size()) * force_constant * max_rotor_speed * max_rotor_speed;
  return max_thrust / hover_thrust();
}

bool VehicleParams::IsValid(std::string* error) const {
  const std::string where = "vehicle '" + name + "': ";
  if (!(std::isfinite(mass) && mass > 0.0)) return Fail(error, where + "mass must be > 0 kg");
  if (!(IsFinite(inertia) && (inertia.array() > 0.0).all())) {
    return Fail(error, where + "inertia entries must be > 0 kg m^2");
  }
  if (!(std::isfinite(force_constant) && force_constant > 0.0)) {
    return Fail(error, where + "force_constant must be > 0 N/(rad/s)^2");
  }
  if (!(std::isfinite(moment_constant) && moment_constant > 0.0)) {
    return Fail(error, where + "moment_constant must be > 0 m");
  }
  if (!(std::isfinite(motor_time_constant) && motor_time_constant >= 0.0)) {
    return Fail(error, where + "motor_time_constant must be >= 0 s");
  }
  if (!(std::isfinite(max_rotor_speed) && max_rotor_speed > 0.0)) {
    return Fail(error, where + "max_rotor_speed must be > 0 rad/s");
  }
  if (!(std::isfinite(min_rotor_speed) && min_rotor_speed >= 0.0 &&
        min_rotor_speed < max_rotor_speed)) {
    return Fail(error, where + "min_rotor_speed must satisfy 0 <= min < max_rotor_speed");
  }
  if (!(std::isfinite(body_radius) && body_radius > 0.0)) {
    return Fail(error, where + "body_radius must be > 0 m");
  }
  if (!(IsFinite(drag) && (drag.array() >= 0.0).all())) {
    return Fail(error, where + "drag coefficients must be >= 0 N/(m/s)");
  }
  if (rotors.size() < 4) {
    return Fail(error, where + "needs at least 4 rotors, has " + std::to_string(rotors.size()));
  }
  for (std::size_t i = 0; i < rotors.size(); ++i) {
    if (!IsFinite(rotors[i].position)) {
      return Fail(error, where + "rotor " + std::to_string(i) + " position is not finite");
    }
    if (rotors[i].direction != 1 && rotors[i].direction != -1) {
      return Fail(error, where + "rotor " + std::to_string(i) + " direction must be +1 or -1");
    }
  }
  const double gram_determinant = NormalizedGramDeterminant(AllocationMatrix(*this));
  if (!(gram_determinant > 1e-9)) {
    std::ostringstream message;
    message << where << "allocation matrix is rank deficient (det of the row-normalised Gram "
            << "matrix " << gram_determinant << " <= 1e-9): the rotor layout cannot produce "
            << "every thrust/moment combination (check positions and spin directions)";
    return Fail(error, message.str());
  }
  if (!(thrust_to_weight() > 1.0)) {
    return Fail(error, where + "cannot hover: thrust-to-weight " +
                           std::to_string(thrust_to_weight()) + " <= 1");
  }
  const double min_thrust =
      static_cast<double>(rotors.size()) * force_constant * min_rotor_speed * min_rotor_speed;
  if (!(min_thrust < hover_thrust())) {
    return Fail(error, where + "cannot hover: thrust at min_rotor_speed exceeds the weight");
  }
  return true;
}

Vec3 VehicleParams::max_angular_acceleration() const {
  const double high = force_constant * max_rotor_speed * max_rotor_speed;
  const double low = force_constant * min_rotor_speed * min_rotor_speed;
  // Torque about x from rotor i: y_i F_i; about y: −x_i F_i; about z: −direction_i c F_i.
  Vec3 plus = Vec3::Zero(), minus = Vec3::Zero();
  for (const Rotor& r : rotors) {
    const Vec3 arm(r.position.y(), -r.position.x(), -r.direction * moment_constant);
    for (int a = 0; a < 3; ++a) {
      plus[a] += arm[a] * (arm[a] > 0 ? high : low);
      minus[a] += arm[a] * (arm[a] < 0 ? high : low);
    }
  }
  return plus.cwiseMax(-minus).cwiseQuotient(inertia);
}

std::vector<Rotor> RotorRing(int count, double arm_length, double first_angle_rad,
                             int first_direction) {
  std::vector<Rotor> rotors;
  if (count <= 0) return rotors;
  rotors.reserve(static_cast<std::size_t>(count));
  for (int k = 0; k < count; ++k) {
    const double angle = first_angle_rad + 2.0 * std::numbers::pi * k / count;
    Rotor rotor;
    rotor.position = Vec3(arm_length * std::cos(angle), arm_length * std::sin(angle), 0.0);
    rotor.direction = (k % 2 == 0) ? first_direction : -first_direction;
    rotors.push_back(rotor);
  }
  return rotors;
}

VehicleParams FireflyParams() {
  VehicleParams params;
  params.name = "firefly";
  params.mass = 1.5;
  params.inertia = Vec3(0.0347563, 0.0458929, 0.0977);
  params.force_constant = 8.54858e-6;
  params.moment_constant = 0.016;
  params.motor_time_constant = 0.025;
  params.max_rotor_speed = 838.0;
  params.min_rotor_speed = 0.0;
  params.body_radius = 0.32;
  params.drag = Vec3(0.1, 0.1, 0.05);
  params.rotors = RotorRing(6, 0.215, std::numbers::pi / 6.0, 1);
  return params;
}

VehicleParams CrazyflieParams() {
  VehicleParams params;
  params.name = "crazyflie";
  params.mass = 0.027;
  params.inertia = Vec3(1.4e-5, 1.4e-5, 2.17e-5);
  params.force_constant = 2.88e-8;
  params.moment_constant = 0.0251;
  params.motor_time_constant = 0.02;  // assumption, see the header
  const double kThrustToWeight = 2.25;
  params.max_rotor_speed =
      std::sqrt(kThrustToWeight * params.hover_thrust() / (4.0 * params.force_constant));
  params.min_rotor_speed = 0.0;
  params.body_radius = 0.07;
  // gym-pybullet-drones rotor drag: −k_drag · ΣΩ_i · v, evaluated at hover (assumption).
  const double hover_speed_sum =
      4.0 * std::sqrt(params.hover_thrust() / (4.0 * params.force_constant));
  params.drag = hover_speed_sum * Vec3(9.1785e-7, 9.1785e-7, 10.311e-7);
  const double h = 0.028;
  params.rotors = {
      {Vec3(h, -h, 0.0), 1}, {Vec3(-h, -h, 0.0), -1}, {Vec3(-h, h, 0.0), 1}, {Vec3(h, h, 0.0), -1}};
  return params;
}

std::optional<VehicleParams> VehiclePreset(const std::string& name) {
  if (name == "firefly") return FireflyParams();
  if (name == "crazyflie") return CrazyflieParams();
  return std::nullopt;
}

std::vector<std::string> VehiclePresetNames() { return {"firefly", "crazyflie"}; }

}  // namespace swarmpc
