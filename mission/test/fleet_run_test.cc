#include "insp/mission/fleet_run.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>

#include "insp/geometry/scenes.h"

namespace insp::mission {
namespace {

// The cube shared by two drones with a 48 s battery (several sorties, a swap on the pad):
// every sortie complete, no collision, the fleet's photos cover M_gp, each sortie within its
// battery, and the drones never closer than 2 r_drone + 0.5 m — checked against the report's
// own minimum by brute force over the timelines, sampled every period.
TEST(FleetRun, TwoDronesShareTheCubeApartWithinTheirBatteries) {
  auto truth = std::make_shared<geometry::World>(geometry::MakeBuiltinScene("cube"));
  const geometry::World& model = *truth;
  FleetRunOptions o;
  o.run.latency_s = 0.003;                               // the same flight on a busy machine
  o.run.executive.mpc.time_budget_s = 5.0;               // no solve stopped by the clock
  o.run.sample_period_s = o.run.executive.mpc.params.h;  // a timeline sample every period
  const planner::Plan plan = planner::PlanInspection(model, o.run.executive.planner);
  planner::FleetOptions f;
  f.drones = 2;
  f.battery_min = 0.8;
  f.swap_time_s = o.swap_time_s;
  const planner::FleetPlan fleet = planner::PlanFleet(model, plan, f);
  const auto sorties = planner::SortiePlans(model, plan, fleet);
  const FleetReport r = RunSimulatedFleet(truth, model, plan, fleet, sorties, o);

  EXPECT_EQ(r.drones, 2);
  EXPECT_GT(r.sorties, 2);  // a battery swap happened
  EXPECT_TRUE(r.complete);
  EXPECT_EQ(r.collisions, 0);
  EXPECT_DOUBLE_EQ(r.coverage_feasible_pct, 100.0);
  const double separation = 2 * o.run.executive.mpc.params.drone_radius + 0.5;
  EXPECT_GE(r.min_separation_m, separation);
  for (const FleetDroneReport& d : r.per_drone) {
    for (double s : d.sortie_flight_s) EXPECT_LE(s, 0.8 * 60.0 * f.battery_min) << "a sortie";
  }
  // Brute force: at every period both drones flew, their distance from the timelines; while
  // one stands on its pad (between sorties, or done), its pad.
  std::vector<std::map<long, Eigen::Vector3d>> at(2);
  const double h = o.run.executive.mpc.params.h;
  for (size_t d = 0; d < 2; ++d)
    for (const MissionReport& s : r.per_drone[d].sorties)
      for (const MissionSample& m : s.timeline) at[d][std::lround(m.time_s / h)] = m.position;
  double closest = std::numeric_limits<double>::infinity();
  int compared = 0;
  for (size_t d = 0; d < 2; ++d) {  // every period either flew; the other there or on its pad
    for (const auto& [step, p] : at[d]) {
      const auto it = at[1 - d].find(step);
      const Eigen::Vector3d q = it != at[1 - d].end() ? it->second : fleet.drones[1 - d].pad;
      closest = std::min(closest, (p - q).norm());
      ++compared;
    }
  }
  EXPECT_GT(compared, 500);
  EXPECT_GE(closest, separation);
  EXPECT_GE(closest, r.min_separation_m - 1e-9);  // the report saw at least as close a moment
  // The same run again gives the same flight, event for event, whatever the threads' timing
  // (each drone sees the earlier drones' predictions from the same period).
  const FleetReport again = RunSimulatedFleet(truth, model, plan, fleet, sorties, o);
  ASSERT_EQ(again.per_drone.size(), 2u);
  for (size_t d = 0; d < 2; ++d) {
    ASSERT_EQ(again.per_drone[d].sorties.size(), r.per_drone[d].sorties.size());
    for (size_t q = 0; q < r.per_drone[d].sorties.size(); ++q) {
      const std::vector<Event>& a = r.per_drone[d].sorties[q].events;
      const std::vector<Event>& b = again.per_drone[d].sorties[q].events;
      ASSERT_EQ(a.size(), b.size()) << "drone " << d << " sortie " << q;
      for (size_t e = 0; e < a.size(); ++e) {
        EXPECT_EQ(a[e].type, b[e].type);
        EXPECT_EQ(a[e].time_s, b[e].time_s);
        EXPECT_EQ(a[e].triangles, b[e].triangles);
      }
    }
  }
  EXPECT_EQ(again.min_separation_m, r.min_separation_m);
  RecordProperty("min_separation_m", std::to_string(r.min_separation_m));
  RecordProperty("fleet_duration_s", std::to_string(r.fleet_duration_s));
}

TEST(FleetRun, SortiePlansMustMatchTheFleet) {
  auto truth = std::make_shared<geometry::World>(geometry::MakeBuiltinScene("cube"));
  planner::FleetPlan fleet;
  fleet.drones.resize(2);
  try {
    RunSimulatedFleet(truth, *truth, planner::Plan{}, fleet, {{}}, FleetRunOptions{});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "fleet run: sortie plans for 1 drones, the fleet has 2");
  }
  FleetRunOptions bad;
  bad.separation_margin = -1.0;
  try {
    RunSimulatedFleet(truth, *truth, planner::Plan{}, fleet, {{}, {}}, bad);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "fleet run options: separation_margin must be finite and >= 0");
  }
}

}  // namespace
}  // namespace insp::mission
