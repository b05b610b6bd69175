// Basic types shared by every module: the 12-state / 4-input layout of the thesis (2.2).
#pragma once

#include <Eigen/Core>

namespace swarmpc {

/// Number of states of the multirotor model (2.2): x y z, ẋ ẏ ż, φ θ ψ, p q r.
inline constexpr int kNx = 12;
/// Number of inputs (2.2): u1 collective thrust [N], u2 u3 u4 body moments [N m].
inline constexpr int kNu = 4;

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
/// State vector, layout given by `StateIndex`. Units: m, m/s, rad, rad/s (body rates).
using State = Eigen::Matrix<double, kNx, 1>;
/// Input vector: [thrust N, moment_x N m, moment_y N m, moment_z N m] in the body frame.
using Input = Eigen::Matrix<double, kNu, 1>;
using MatA = Eigen::Matrix<double, kNx, kNx>;
using MatB = Eigen::Matrix<double, kNx, kNu>;

/// Offsets into `State` (2.2). Euler angles are ZXY (2.1): roll φ about x, pitch θ about y,
/// yaw ψ about z; p q r are body angular rates.
enum StateIndex : int {
  kX = 0,
  kY = 1,
  kZ = 2,
  kVx = 3,
  kVy = 4,
  kVz = 5,
  kRoll = 6,
  kPitch = 7,
  kYaw = 8,
  kP = 9,
  kQ = 10,
  kR = 11,
};

/// Standard gravity [m/s²].
inline constexpr double kGravity = 9.81;

inline Vec3 Position(const State& x) { return x.segment<3>(kX); }
inline Vec3 Velocity(const State& x) { return x.segment<3>(kVx); }

}  // namespace swarmpc
