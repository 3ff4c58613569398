// MPC parameters (thesis §6-1, Table 1-2; SPEC §4). Every field validated by IsValid.
#pragma once

#include <string>

#include <Eigen/Core>

namespace insp::mpc {

struct MpcParameters {
  // Dynamics (1-3) and limits.
  double h = 0.05;           // s, step
  double mass = 2.5;         // kg
  double gravity = 9.81;     // m/s²
  double max_thrust = 50.0;  // N
  double max_tilt = 0.6;     // rad, |roll|, |pitch|
  double max_climb = 5.0;    // m/s
  double max_descent = 4.0;  // m/s
  double max_speed = 22.0;   // m/s
  // Geometry of inspection (§4-3, §5-3).
  double drone_radius = 0.375;                 // m
  double activation = 1.0;                     // m, a of (4-25), (4-27)
  double d_min = 1.0, d_max = 6.0;             // m
  double d_opt = 0.02;                         // fraction, (5-9), (5-10)
  double max_incidence = 60.0 * M_PI / 180.0;  // rad, δ
  double sigmoid_level = 0.99;                 // c of (5-8): ln(c / (1 − c)) = ln 99
  double occlusion_width = 0.25;               // m, distance over which occlusion sigmoids rise
  // Weights (6-1), (6-2), (6-5), (6-7).
  double w_height = 5.0, w_incidence = 1.0;
  double w_occlusion =
      5.0;  // weight of (5-36) inside (5-37) (the thesis' sum uses 1; see mpc note)
  double w_information = 1.0, w_obstacle = 5.0, w_mesh = 1.0;
  Eigen::Vector3d r_diag = Eigen::Vector3d(0.3, 0.3, 0.01);  // roll, pitch, thrust − m g
  double q = 10.0;                                           // Q = q·I6

  bool IsValid(std::string* why) const;
  /// ln(c / (1 − c)), the sigmoid exponent at the optimum (ln 99 for c = 0.99).
  double LogitLevel() const;
};

}  // namespace insp::mpc
