#include "insp/mpc/dynamics.h"

#include <algorithm>
#include <cmath>

namespace insp::mpc {

Acceleration ComputeAcceleration(const Input& u, double yaw, double mass, double gravity) {
  const double f = u[0] / mass, phi = u[1], theta = u[2];
  const double cf = std::cos(phi), sf = std::sin(phi), ct = std::cos(theta), st = std::sin(theta);
  const double cy = std::cos(yaw), sy = std::sin(yaw);
  // Direction of thrust d(φ, θ) = R e_z and its derivatives.
  const Eigen::Vector3d d(cy * st * cf + sy * sf, sy * st * cf - cy * sf, cf * ct);
  const Eigen::Vector3d d_phi(-cy * st * sf + sy * cf, -sy * st * sf - cy * cf, -sf * ct);
  const Eigen::Vector3d d_theta(cy * ct * cf, sy * ct * cf, -cf * st);
  const Eigen::Vector3d d_phiphi(-cy * st * cf - sy * sf, -sy * st * cf + cy * sf, -cf * ct);
  const Eigen::Vector3d d_thetatheta(-cy * st * cf, -sy * st * cf, -cf * ct);
  const Eigen::Vector3d d_phitheta(-cy * ct * sf, -sy * ct * sf, sf * st);
  Acceleration a;
  a.value = f * d - Eigen::Vector3d(0, 0, gravity);
  a.jacobian.col(0) = d / mass;
  a.jacobian.col(1) = f * d_phi;
  a.jacobian.col(2) = f * d_theta;
  for (int i = 0; i < 3; ++i) {
    Eigen::Matrix3d& H = a.hessian[static_cast<size_t>(i)];
    H.setZero();
    H(0, 1) = H(1, 0) = d_phi[i] / mass;
    H(0, 2) = H(2, 0) = d_theta[i] / mass;
    H(1, 1) = f * d_phiphi[i];
    H(2, 2) = f * d_thetatheta[i];
    H(1, 2) = H(2, 1) = f * d_phitheta[i];
  }
  return a;
}

State Step(const State& x, const Input& u, double yaw, double h, double mass, double gravity) {
  const Eigen::Vector3d a = ComputeAcceleration(u, yaw, mass, gravity).value;
  State next;
  next.head<3>() = x.head<3>() + h * x.tail<3>() + 0.5 * h * h * a;
  next.tail<3>() = x.tail<3>() + h * a;
  return next;
}

Input BrakingInput(const State& x, double yaw, double mass, double gravity, double max_thrust,
                   double max_tilt, double time_constant_s) {
  const double hover = HoverThrust(mass, gravity);
  if (!x.allFinite()) return Input(hover, 0.0, 0.0);
  const Eigen::Vector3d a = -x.tail<3>() / time_constant_s;
  // The thrust vector m (a + g e_z): its vertical part within [m g / 2, max_thrust] (never
  // falling out of the sky to stop a climb), its horizontal part within f_z tan(max_tilt).
  Eigen::Vector3d f = mass * (a + Eigen::Vector3d(0, 0, gravity));
  f.z() = std::clamp(f.z(), 0.5 * hover, std::max(0.5 * hover, max_thrust));
  const double horizontal = f.head<2>().norm(), reach = f.z() * std::tan(max_tilt);
  if (horizontal > reach) f.head<2>() *= reach / horizontal;
  if (f.norm() > max_thrust) f *= max_thrust / f.norm();
  const double norm = f.norm();
  // d = R e_z in the yawed frame is (sθ cφ, −sφ, cφ cθ): φ = −asin(d_y), θ = atan2(d_x, d_z).
  const double cy = std::cos(yaw), sy = std::sin(yaw);
  const Eigen::Vector3d d(cy * f.x() / norm + sy * f.y() / norm,
                          -sy * f.x() / norm + cy * f.y() / norm, f.z() / norm);
  const double phi = std::clamp(-std::asin(std::clamp(d.y(), -1.0, 1.0)), -max_tilt, max_tilt);
  const double theta = std::clamp(std::atan2(d.x(), d.z()), -max_tilt, max_tilt);
  return Input(norm, phi, theta);
}

std::vector<Input> BrakingInputs(const State& x, int steps, double yaw, double h, double mass,
                                 double gravity, double max_thrust, double max_tilt) {
  std::vector<Input> out;
  State at = x;
  for (int k = 0; k < steps; ++k) {
    out.push_back(BrakingInput(at, yaw, mass, gravity, max_thrust, max_tilt));
    at = Step(at, out.back(), yaw, h, mass, gravity);
  }
  return out;
}

}  // namespace insp::mpc
