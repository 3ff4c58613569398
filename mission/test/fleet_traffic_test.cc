// The fleet's clock and deconfliction rule (fleet_traffic.h), hand-worked on two drones with a
// horizon of 3 stages: who waits for whom, which moving spheres each gets, and a lost drone.
#include "insp/mission/fleet_traffic.h"

#include <gtest/gtest.h>

#include <chrono>

namespace insp::mission {
namespace {

constexpr double kH = 0.05;
constexpr std::chrono::milliseconds kNoWait{0};

mpc::State At(double x) {
  mpc::State s = mpc::State::Zero();
  s.x() = x;
  return s;
}

// Predictions at x = first, first + 1, … (one per stage).
std::vector<mpc::State> Ramp(double first, int n) {
  std::vector<mpc::State> out;
  for (int i = 0; i < n; ++i) out.push_back(At(first + i));
  return out;
}

TEST(FleetTraffic, TheLaterDroneWaitsForTheEarlierOnesPeriodAndKeepsClearOfItsPrediction) {
  const Vec3 pad0(0, -5, 0), pad1(0, 5, 0);
  FleetTraffic traffic({pad0, pad1}, kH, 3);
  std::vector<mpc::MovingSphere> spheres;
  std::vector<int> blocking;
  // t 0: both there. Drone 1 may step (drone 0 has not flown yet: it is on its pad).
  ASSERT_TRUE(traffic.Turn(1, 0.0, 1.0, kNoWait, &spheres, &blocking));
  ASSERT_EQ(spheres.size(), 1u);
  ASSERT_EQ(spheres[0].centres.size(), 4u);  // horizon + 1
  for (const Vec3& c : spheres[0].centres) EXPECT_EQ(c, pad0);
  EXPECT_DOUBLE_EQ(spheres[0].radius, 1.0);
  traffic.Flew(1, 0.0, At(100), {});
  // Drone 0 steps t 0: drone 1 flies (after it in the priority: it yields, no sphere).
  ASSERT_TRUE(traffic.Turn(0, 0.0, 1.0, kNoWait, &spheres, &blocking));
  EXPECT_TRUE(spheres.empty());
  traffic.Flew(0, 0.0, At(0), Ramp(0, 4));
  // t h: drone 1 must wait for drone 0 to reach and fly it.
  EXPECT_FALSE(traffic.Turn(1, kH, 1.0, kNoWait, &spheres, &blocking));
  EXPECT_EQ(blocking, std::vector<int>{0});
  ASSERT_TRUE(traffic.Turn(0, kH, 1.0, kNoWait, &spheres, &blocking));  // drone 1 reached t h
  traffic.Flew(0, kH, At(1), Ramp(10, 2));  // a short prediction: its last stage held
  ASSERT_TRUE(traffic.Turn(1, kH, 1.0, kNoWait, &spheres, &blocking));
  ASSERT_EQ(spheres.size(), 1u);
  // Hand-worked: drone 1's stage k at t h + k h is drone 0's stage k (predicted at t h), held
  // at its last (x = 11) past its end.
  const double x[] = {10, 11, 11, 11};
  for (int k = 0; k < 4; ++k)
    EXPECT_EQ(spheres[0].centres[static_cast<size_t>(k)], Vec3(x[k], 0, 0));
  // Separation at t h: drone 1 at x 4 against drone 0's x 1 → 3 m; at t 0, 100 m.
  traffic.Flew(1, kH, At(4), {});
  EXPECT_DOUBLE_EQ(traffic.min_separation(), 3.0);
}

TEST(FleetTraffic, ADroneOnItsPadOrRemovedIsNeverWaitedForAndARemovedOneIsNoSphere) {
  FleetTraffic traffic({Vec3(0, 0, 0), Vec3(0, 3, 0)}, kH, 2);
  std::vector<mpc::MovingSphere> spheres;
  std::vector<int> blocking;
  traffic.OnPad(0, 10.0);  // swapping its battery until t 10
  ASSERT_TRUE(traffic.Turn(1, 5.0, 1.0, kNoWait, &spheres, &blocking));
  ASSERT_EQ(spheres.size(), 1u);  // it stands on its pad meanwhile
  EXPECT_EQ(spheres[0].centres[0], Vec3(0, 0, 0));
  EXPECT_FALSE(traffic.Turn(1, 10.1, 1.0, kNoWait, &spheres, &blocking));  // past its swap
  EXPECT_EQ(blocking, std::vector<int>{0});
  traffic.Remove(0);  // lost: not waited for, nowhere
  ASSERT_TRUE(traffic.Turn(1, 10.1, 1.0, kNoWait, &spheres, &blocking));
  EXPECT_TRUE(spheres.empty());
  EXPECT_EQ(traffic.time(0), -FleetTraffic::kForever);
  traffic.OnPad(0, 20.0);  // back (a sortie again): on its pad, a sphere again
  ASSERT_TRUE(traffic.Turn(1, 10.15, 1.0, kNoWait, &spheres, &blocking));
  EXPECT_EQ(spheres.size(), 1u);
}

TEST(FleetTraffic, CoverageOfTheFeasibleSetLeavesOutOnlyTheInfeasibleNotCovered) {
  // Hand-worked: M_gp = {0, 1, 2, 3} with areas 1, 2, 3, 4; covered 0 and 3; 2 infeasible,
  // 3 infeasible but covered (it counts).
  const FleetCoverage c =
      CoverageOf({1, 2, 3, 4, 100}, {0, 1, 2, 3}, {1, 0, 0, 1, 1}, {0, 0, 1, 1, 0});
  EXPECT_DOUBLE_EQ(c.gp_pct, 100.0 * 5 / 10);
  EXPECT_DOUBLE_EQ(c.feasible_pct, 100.0 * 5 / 7);
}

}  // namespace
}  // namespace insp::mission
