#include "insp/mpc/dynamics.h"

#include <gtest/gtest.h>

#include <random>

namespace insp::mpc {
namespace {

constexpr double kMass = 2.5, kG = 9.81;

TEST(Dynamics, HoverThrustHoldsStill) {
  const Acceleration a = ComputeAcceleration(Input(HoverThrust(kMass, kG), 0, 0), 0.7, kMass, kG);
  EXPECT_LT(a.value.norm(), 1e-12);
}

TEST(Dynamics, ZyxConventionOfSpecSection7) {
  // Yaw 0: positive pitch tilts the thrust towards +x, positive roll towards −y.
  const double F = 30.0;
  const Acceleration pitch = ComputeAcceleration(Input(F, 0, 0.2), 0.0, kMass, kG);
  EXPECT_NEAR(pitch.value.x(), F / kMass * std::sin(0.2), 1e-12);
  EXPECT_NEAR(pitch.value.y(), 0.0, 1e-12);
  const Acceleration roll = ComputeAcceleration(Input(F, 0.2, 0), 0.0, kMass, kG);
  EXPECT_NEAR(roll.value.y(), -F / kMass * std::sin(0.2), 1e-12);
  EXPECT_NEAR(roll.value.z(), F / kMass * std::cos(0.2) - kG, 1e-12);
}

TEST(Dynamics, DerivativesMatchFiniteDifferences) {
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  for (int trial = 0; trial < 50; ++trial) {
    const Input in(25 + 20 * u(rng), u(rng), u(rng));
    const double yaw = 6 * u(rng);
    const Acceleration a = ComputeAcceleration(in, yaw, kMass, kG);
    const double step = 1e-6;
    for (int j = 0; j < 3; ++j) {
      Input plus = in, minus = in;
      plus[j] += step;
      minus[j] -= step;
      const Acceleration ap = ComputeAcceleration(plus, yaw, kMass, kG),
                         am = ComputeAcceleration(minus, yaw, kMass, kG);
      const Eigen::Vector3d fd = (ap.value - am.value) / (2 * step);
      EXPECT_LT((fd - a.jacobian.col(j)).norm(), 1e-7);
      for (int i = 0; i < 3; ++i) {
        const Eigen::Vector3d fd2 =
            (ap.jacobian.row(i) - am.jacobian.row(i)).transpose() / (2 * step);
        EXPECT_LT((fd2 - a.hessian[static_cast<size_t>(i)].col(j)).norm(), 1e-6);
      }
    }
  }
}

TEST(Dynamics, ZeroOrderHoldStepIsExact) {
  // Reference: RK4 of the continuous model ṗ = v, v̇ = a(u) with 1000 substeps.
  State x;
  x << 1, -2, 3, 0.5, -0.2, 1.0;
  const Input in(28.0, 0.1, -0.15);
  const double h = 0.05, yaw = 0.4;
  const Eigen::Vector3d a = ComputeAcceleration(in, yaw, kMass, kG).value;
  State r = x;
  const int n = 1000;
  const double dt = h / n;
  auto f = [&](const State& s) {
    State d;
    d.head<3>() = s.tail<3>();
    d.tail<3>() = a;
    return d;
  };
  for (int i = 0; i < n; ++i) {
    const State k1 = f(r), k2 = f(r + 0.5 * dt * k1), k3 = f(r + 0.5 * dt * k2),
                k4 = f(r + dt * k3);
    r += dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  EXPECT_LT((Step(x, in, yaw, h, kMass, kG) - r).norm(), 1e-12);
}

}  // namespace
}  // namespace insp::mpc
