#include "insp/mpc/dynamics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <Eigen/Core>

namespace insp::mpc {
namespace {

constexpr double kMass = 2.5, kG = 9.81;

// Hand-written (1-3), independent of dynamics.cc: the thrust F acts along the body z axis,
// which the Z-Y-X attitude R = Rz(ψ) Ry(θ) Rx(φ) (SPEC §7; the thesis' printed ÿ has a sign
// typo) turns into the world; gravity pulls along −z. Each rotation is written out as a matrix.
Eigen::Vector3d ReferenceAcceleration(double thrust, double roll, double pitch, double yaw) {
  Eigen::Matrix3d rx, ry, rz;
  rx << 1, 0, 0, 0, std::cos(roll), -std::sin(roll), 0, std::sin(roll), std::cos(roll);
  ry << std::cos(pitch), 0, std::sin(pitch), 0, 1, 0, -std::sin(pitch), 0, std::cos(pitch);
  rz << std::cos(yaw), -std::sin(yaw), 0, std::sin(yaw), std::cos(yaw), 0, 0, 0, 1;
  const Eigen::Vector3d body_z(0, 0, 1);
  return thrust / kMass * (rz * ry * rx * body_z) - Eigen::Vector3d(0, 0, kG);
}

TEST(Dynamics, HoverThrustHoldsStill) {
  const Acceleration a = ComputeAcceleration(Input(HoverThrust(kMass, kG), 0, 0), 0.7, kMass, kG);
  EXPECT_LT(a.value.norm(), 1e-12);
}

// The fallback input brakes: at rest it is the hover input; moving, the acceleration it gives
// (computed by ComputeAcceleration, checked here against −v / τ by hand) opposes the velocity,
// and one too fast to stop in τ is braked at the tilt limit.
TEST(Dynamics, BrakingInputDeceleratesAndHoversAtRest) {
  State x = State::Zero();
  const Input rest = BrakingInput(x, 0.7, kMass, kG, 50.0, 0.6);
  EXPECT_NEAR(rest[0], HoverThrust(kMass, kG), 1e-12);
  EXPECT_NEAR(rest[1], 0.0, 1e-12);
  EXPECT_NEAR(rest[2], 0.0, 1e-12);
  x.tail<3>() = Eigen::Vector3d(2.0, -1.0, 0.5);
  for (const double yaw : {0.0, 0.7, -2.5}) {
    const Input u = BrakingInput(x, yaw, kMass, kG, 50.0, 0.6);
    const Eigen::Vector3d a = ComputeAcceleration(u, yaw, kMass, kG).value;
    // hand-worked: −v / 0.5 s = (−4, 2, −1) m/s², horizontally 4.47 < g tan 0.6 = 6.73.
    EXPECT_NEAR((a - Eigen::Vector3d(-4.0, 2.0, -1.0)).norm(), 0.0, 1e-9) << "yaw " << yaw;
  }
  x.tail<3>() = Eigen::Vector3d(0.0, 15.0, 0.0);  // −30 m/s² wanted: beyond the tilt
  const Input fast = BrakingInput(x, 0.3, kMass, kG, 50.0, 0.6);
  const Eigen::Vector3d a = ComputeAcceleration(fast, 0.3, kMass, kG).value;
  EXPECT_LT(a.y(), -0.9 * kG * std::tan(0.6));
  EXPECT_LE(std::max(std::abs(fast[1]), std::abs(fast[2])), 0.6 + 1e-12);
  EXPECT_NEAR(a.x(), 0.0, 0.05 * std::abs(a.y()));
  // Climbing at 6 m/s (−12 m/s² would need negative thrust): it keeps half the hover thrust,
  // upright, and slows the climb; a NaN state gets the hover input.
  x.tail<3>() = Eigen::Vector3d(1.0, 0.0, 6.0);
  const Input climb = BrakingInput(x, 0.0, kMass, kG, 50.0, 0.6);
  const Eigen::Vector3d ac = ComputeAcceleration(climb, 0.0, kMass, kG).value;
  EXPECT_GE(climb[0] * std::cos(climb[1]) * std::cos(climb[2]), 0.5 * kMass * kG - 1e-9);
  EXPECT_LE(std::max(std::abs(climb[1]), std::abs(climb[2])), 0.6 + 1e-12);
  EXPECT_LT(ac.z(), -0.4 * kG);
  EXPECT_LT(ac.x(), 0.0);
  x(0) = std::nan("");
  EXPECT_EQ(BrakingInput(x, 0.0, kMass, kG, 50.0, 0.6), Input(HoverThrust(kMass, kG), 0, 0));
}

// The braking plan and so its prediction slow the drone down and stop it; they never reverse
// it (as one input held over the horizon would): simulated step by step with Step.
TEST(Dynamics, BrakingInputsStopWithoutReversing) {
  State x = State::Zero();
  x.tail<3>() = Eigen::Vector3d(3.0, -1.0, 0.0);
  const std::vector<Input> plan = BrakingInputs(x, 40, 0.3, 0.05, kMass, kG, 50.0, 0.6);
  ASSERT_EQ(plan.size(), 40u);
  State at = x;
  for (const Input& u : plan) {
    const State next = Step(at, u, 0.3, 0.05, kMass, kG);
    EXPECT_GE(next.tail<3>().dot(x.tail<3>()), -1e-9);  // never moving backwards
    EXPECT_LE(next.tail<3>().norm(), at.tail<3>().norm() + 1e-9);
    at = next;
  }
  EXPECT_LT(at.tail<3>().norm(), 0.1 * x.tail<3>().norm());  // 2 s: five time constants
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

TEST(Dynamics, AccelerationMatchesThrustAlongTheRotatedBodyAxis) {
  // A case to see: yaw 90° (nose north) with pitch 0.3 tilts the thrust north (+y in ENU).
  const double F = 30.0;
  const Acceleration north = ComputeAcceleration(Input(F, 0, 0.3), M_PI / 2, kMass, kG);
  EXPECT_NEAR(north.value.x(), 0.0, 1e-12);
  EXPECT_NEAR(north.value.y(), F / kMass * std::sin(0.3), 1e-12);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int compared = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const double thrust = 25 + 15 * u(rng), roll = 0.6 * u(rng), pitch = 0.6 * u(rng);
    const double yaw = M_PI * u(rng);  // all headings, ψ ≠ 0
    // hand-worked from (1-3): ReferenceAcceleration above.
    const Eigen::Vector3d reference = ReferenceAcceleration(thrust, roll, pitch, yaw);
    const Eigen::Vector3d a = ComputeAcceleration(Input(thrust, roll, pitch), yaw, kMass, kG).value;
    EXPECT_LT((a - reference).norm(), 1e-12)
        << "F " << thrust << " roll " << roll << " pitch " << pitch << " yaw " << yaw;
    ++compared;
  }
  EXPECT_EQ(compared, 200);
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
  // Reference: RK4 with 1000 substeps of the continuous model ṗ = v, v̇ = a(u), with a(u)
  // hand-worked from (1-3) (ReferenceAcceleration), not from ComputeAcceleration.
  State x;
  x << 1, -2, 3, 0.5, -0.2, 1.0;
  const Input in(28.0, 0.1, -0.15);
  const double h = 0.05, yaw = 0.4;
  const Eigen::Vector3d a = ReferenceAcceleration(in[0], in[1], in[2], yaw);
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
