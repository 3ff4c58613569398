// Dynamics (1-3) in ENU with the standard Z-Y-X attitude (SPEC §7) and yaw held constant:
//   p̈ = (F/m) R(φ, θ, ψ) e_z − g e_z,  R e_z = [cψ sθ cφ + sψ sφ, sψ sθ cφ − cψ sφ, cφ cθ].
// The acceleration depends on the input only, so with the input held over a step (zero-order
// hold) the discretisation is exact: p⁺ = p + h v + h²/2 a(u), v⁺ = v + h a(u).
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>

namespace insp::mpc {

using State = Eigen::Matrix<double, 6, 1>;  // x y z vx vy vz
using Input = Eigen::Vector3d;              // F (N), roll φ, pitch θ (rad); yaw is a parameter

struct Acceleration {
  Eigen::Vector3d value;
  Eigen::Matrix3d jacobian;                // ∂a/∂u
  std::array<Eigen::Matrix3d, 3> hessian;  // ∂²a_i/∂u²
};

/// a(u) and its derivatives for yaw ψ.
Acceleration ComputeAcceleration(const Input& u, double yaw, double mass, double gravity);

/// One exact zero-order-hold step of length h.
State Step(const State& x, const Input& u, double yaw, double h, double mass, double gravity);

/// The thrust that hovers with zero roll and pitch: m g.
inline double HoverThrust(double mass, double gravity) { return mass * gravity; }

/// What to fly when there is no plan (a failed solve, a lost solver host): the input that
/// brakes — acceleration −v / time_constant_s, the vertical thrust kept within [m g / 2,
/// max_thrust] and the horizontal force within what max_tilt gives at it, the total within
/// max_thrust — with zero velocity (or a non-finite state) it is the hover input. Holding the
/// last attitude instead keeps the drone going at its speed.
Input BrakingInput(const State& x, double yaw, double mass, double gravity, double max_thrust,
                   double max_tilt, double time_constant_s = 0.5);

/// `steps` braking inputs from x, each BrakingInput of the state the ones before lead to
/// (Step with period h): what the drone flies while it has no plan, and so the prediction to
/// publish (the fleet's other drones keep clear of it).
std::vector<Input> BrakingInputs(const State& x, int steps, double yaw, double h, double mass,
                                 double gravity, double max_thrust, double max_tilt);

}  // namespace insp::mpc
