#include "insp/planner/fleet.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <set>

#include "insp/geometry/scenes.h"
#include "insp/planner/planner.h"

namespace insp::planner {
namespace {

// Pads first, then the viewpoints: the straight-line lengths between them.
Eigen::MatrixXd Lengths(const std::vector<Vec3>& pads, const std::vector<Vec3>& views) {
  std::vector<Vec3> all = pads;
  all.insert(all.end(), views.begin(), views.end());
  const int n = static_cast<int>(all.size());
  Eigen::MatrixXd l(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      l(i, j) = (all[static_cast<size_t>(i)] - all[static_cast<size_t>(j)]).norm();
  return l;
}

// A reference written apart from the solver: the time and energy of flying `views` (nodes of
// `l`) from `pad` as the sorties that `cuts` (a bit per gap between two viewpoints) start.
struct Reference {
  double time = 0.0;
  bool feasible = true;
};
Reference FlyWithCuts(const Eigen::MatrixXd& l, int pad, const std::vector<int>& views,
                      unsigned cuts, const FleetOptions& o) {
  Reference r;
  // What a sortie is planned to: the battery less the reserve, less the planning margin.
  const double battery_s = 60.0 * o.battery_min * (1.0 - o.reserve) * (1.0 - o.planning_margin);
  size_t begin = 0;
  for (size_t end = 1; end <= views.size(); ++end) {
    const bool last = end == views.size();
    if (!last && !((cuts >> (end - 1)) & 1u)) continue;
    double metres = l(pad, views[begin]) + l(views[end - 1], pad);
    for (size_t q = begin + 1; q < end; ++q) metres += l(views[q - 1], views[q]);
    const double flight_s = metres / o.speed,
                 hover_s = o.view_time_s * static_cast<double>(end - begin);
    // Energy in hover-seconds: flight costs the power ratio, hovering 1.
    if (flight_s * o.FlightPowerRatio() + hover_s > battery_s + 1e-9) r.feasible = false;
    r.time += flight_s + hover_s + (begin > 0 ? o.swap_time_s : 0.0);
    begin = end;
  }
  return r;
}

double BestSplitByEnumeration(const Eigen::MatrixXd& l, int pad, const std::vector<int>& views,
                              const FleetOptions& o) {
  double best = std::numeric_limits<double>::infinity();
  if (views.empty()) return 0.0;
  for (unsigned cuts = 0; cuts < (1u << (views.size() - 1)); ++cuts) {
    const Reference r = FlyWithCuts(l, pad, views, cuts, o);
    if (r.feasible) best = std::min(best, r.time);
  }
  return best;
}

TEST(FleetEnergy, HoverEmptiesTheBatteryInItsMinutesAndDragCostsThrustToTheThreeHalves) {
  FleetOptions o;
  o.battery_min = 20.0;
  EXPECT_DOUBLE_EQ(o.EnergyFraction(0.0, 1200.0), 1.0);  // 20 min of hover is a full battery
  o.speed = 0.0 + 1e-12;
  EXPECT_NEAR(o.FlightPowerRatio(), 1.0, 1e-15);
  // Drag equal to the weight: thrust √2 W, power (√2)^1.5 = 2^¾ of hover.
  o.speed = 10.0;
  o.mass_kg = 1.0;
  o.drag_area_m2 = 2.0 * 9.80665 / (1.225 * 100.0);  // ½ ρ C_dA v² = m g
  EXPECT_NEAR(o.FlightPowerRatio(), std::pow(2.0, 0.75), 1e-12);
  // The defaults: at 1.7 m/s the thrust is within 0.1 % of the weight.
  EXPECT_LT(FleetOptions{}.FlightPowerRatio() - 1.0, 1e-3);
}

TEST(FleetSorties, TheSplitIsTheBestOfEveryCutSet) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-40.0, 40.0);
  FleetOptions o;
  o.speed = 2.0;
  o.view_time_s = 3.0;
  o.swap_time_s = 60.0;
  o.battery_min = 1.5;  // 90 s, 72 s usable: a few viewpoints per sortie
  int compared = 0, multi = 0;
  for (int instance = 0; instance < 20; ++instance) {
    std::vector<Vec3> views;
    for (int i = 0; i < 10; ++i) views.emplace_back(u(rng) * 0.5, u(rng) * 0.5, 2.0);
    const Eigen::MatrixXd l = Lengths({Vec3(0, 0, 2)}, views);
    std::vector<int> route(views.size());
    std::iota(route.begin(), route.end(), 1);
    const double reference = BestSplitByEnumeration(l, 0, route, o);
    ASSERT_TRUE(std::isfinite(reference));
    const DroneRoute r = SplitIntoSorties(l, 0, route, o);
    EXPECT_NEAR(r.duration_s, reference, 1e-9) << "instance " << instance;
    // The sorties fly the route in its order, each within the battery.
    std::vector<int> flown;
    double sum = 0.0;
    for (const Sortie& s : r.sorties) {
      EXPECT_LE(s.energy_fraction, (1.0 - o.reserve) * (1.0 - o.planning_margin) + 1e-12);
      flown.insert(flown.end(), s.viewpoints.begin(), s.viewpoints.end());
      sum += s.duration_s;
    }
    std::vector<int> expected(views.size());
    std::iota(expected.begin(), expected.end(), 0);
    EXPECT_EQ(flown, expected);
    EXPECT_NEAR(sum + o.swap_time_s * static_cast<double>(r.sorties.size() - 1), r.duration_s,
                1e-9);
    ++compared;
    multi += r.sorties.size() > 1 ? 1 : 0;
  }
  EXPECT_EQ(compared, 20);
  EXPECT_GE(multi, 15);  // the battery binds in most instances
}

// Times by hand: 1 m/s, no view time, no reserve or planning margin, flight at exactly hover
// power (no drag), so a sortie of L metres takes L seconds of a battery.
FleetOptions HandWorkedOptions() {
  FleetOptions o;
  o.speed = 1.0;
  o.view_time_s = 0.0;
  o.reserve = 0.0;
  o.planning_margin = 0.0;
  o.drag_area_m2 = 0.0;
  return o;
}

TEST(FleetSorties, AViewpointBeyondTheBatteryIsNamed) {
  // Hand-worked: pad at 0, viewpoints 10 m and 20 m out at 1 m/s, no view time: the far one's
  // round trip is 40 s, a 35 s battery cannot do it, a 45 s one flies both in one 40 s sortie.
  FleetOptions o = HandWorkedOptions();
  o.battery_min = 45.0 / 60.0;
  const Eigen::MatrixXd l = Lengths({Vec3::Zero()}, {Vec3(10, 0, 0), Vec3(20, 0, 0)});
  const DroneRoute r = SplitIntoSorties(l, 0, {1, 2}, o);
  ASSERT_EQ(r.sorties.size(), 1u);
  EXPECT_NEAR(r.duration_s, 40.0, 1e-12);
  EXPECT_NEAR(r.sorties[0].energy_fraction, 40.0 / 45.0, 1e-12);
  o.battery_min = 35.0 / 60.0;
  try {
    SplitIntoSorties(l, 0, {1, 2}, o);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("viewpoint 1 cannot be reached within the battery"),
              std::string::npos)
        << e.what();
  }
}

// Every assignment of viewpoints to two drones, each flown in its best order with its best
// sorties: the min–max optimum (7 viewpoints: 2^7 assignments × ≤ 7! orders).
double BruteForceMinMax(const Eigen::MatrixXd& l, const FleetOptions& o) {
  const int n = static_cast<int>(l.rows()) - 2;
  auto best_route = [&](int pad, std::vector<int> views) {
    std::sort(views.begin(), views.end());
    double best = std::numeric_limits<double>::infinity();
    do best = std::min(best, BestSplitByEnumeration(l, pad, views, o));
    while (std::next_permutation(views.begin(), views.end()));
    return best;
  };
  double best = std::numeric_limits<double>::infinity();
  for (unsigned mask = 0; mask < (1u << n); ++mask) {
    std::vector<int> a, b;
    for (int v = 0; v < n; ++v) ((mask >> v) & 1u ? a : b).push_back(2 + v);
    best = std::min(best, std::max(best_route(0, a), best_route(1, b)));
  }
  return best;
}

TEST(Fleet, TwoDronesWithinTenPercentOfTheBruteForceMinMax) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-30.0, 30.0);
  FleetOptions o;
  o.drones = 2;
  o.speed = 2.0;
  o.view_time_s = 4.0;
  o.swap_time_s = 30.0;
  const std::vector<Vec3> pads = {Vec3(0, -1.5, 1.5), Vec3(0, 1.5, 1.5)};
  double worst_ratio = 0.0;
  int compared = 0;
  for (const double battery_min : {30.0, 1.2}) {  // no sortie binds / several sorties
    o.battery_min = battery_min;
    for (int instance = 0; instance < 4; ++instance) {
      std::vector<Vec3> views;
      for (int i = 0; i < 7; ++i) views.emplace_back(u(rng), u(rng), 3.0);
      const Eigen::MatrixXd l = Lengths(pads, views);
      const double optimum = BruteForceMinMax(l, o);
      const FleetPlan fleet = SolveFleet(l, pads, o);
      EXPECT_GE(fleet.fleet_duration_s, optimum - 1e-9);  // cannot beat the optimum
      worst_ratio = std::max(worst_ratio, fleet.fleet_duration_s / optimum);
      std::multiset<int> seen;
      for (const DroneRoute& d : fleet.drones)
        for (const Sortie& s : d.sorties) seen.insert(s.viewpoints.begin(), s.viewpoints.end());
      EXPECT_EQ(seen, (std::multiset<int>{0, 1, 2, 3, 4, 5, 6}));  // each exactly once
      ++compared;
    }
  }
  EXPECT_EQ(compared, 8);
  EXPECT_LE(worst_ratio, 1.10);
  RecordProperty("worst_ratio_to_optimum", std::to_string(worst_ratio));
}

TEST(Fleet, TwoClustersGoOneToEachDrone) {
  // Two rings of 8 viewpoints, 60 m east and 60 m west of two pads 3 m apart; the tour visits
  // the east ring, then the west. Each drone takes one ring: the fleet time is one ring's
  // (a ring of radius 5 flown from a pad: out ~55 m, round ~8 chords, back ~55 m).
  std::vector<Vec3> views;
  for (const double cx : {60.0, -60.0})
    for (int i = 0; i < 8; ++i)
      views.emplace_back(cx + 5.0 * std::cos(i * M_PI / 4), 5.0 * std::sin(i * M_PI / 4), 3.0);
  const std::vector<Vec3> pads = {Vec3(0, -1.5, 1.5), Vec3(0, 1.5, 1.5)};
  FleetOptions o;
  o.drones = 2;
  const Eigen::MatrixXd l = Lengths(pads, views);
  const FleetPlan fleet = SolveFleet(l, pads, o);
  ASSERT_EQ(fleet.drones.size(), 2u);
  std::vector<std::set<int>> of(2);
  for (size_t d = 0; d < 2; ++d)
    for (const Sortie& s : fleet.drones[d].sorties)
      of[d].insert(s.viewpoints.begin(), s.viewpoints.end());
  const std::set<int> east = {0, 1, 2, 3, 4, 5, 6, 7}, west = {8, 9, 10, 11, 12, 13, 14, 15};
  EXPECT_TRUE((of[0] == east && of[1] == west) || (of[0] == west && of[1] == east));
  // One ring flown from a pad: in at some vertex, round the octagon (7 chords of 2 · 5 sin(π/8))
  // and back from the vertex next to it — the best of those 16 ways, at the default speed and
  // time per view. Either pad, either ring: the same time (the scene is mirror-symmetric in x and
  // y).
  const double chord = 2.0 * 5.0 * std::sin(M_PI / 8.0);
  double ring_s = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 8; ++i) {
    for (const int step : {1, 7}) {
      const double trip = (views[static_cast<size_t>(i)] - pads[1]).norm() +
                          (views[static_cast<size_t>((i + step) % 8)] - pads[1]).norm();
      ring_s = std::min(ring_s, (7.0 * chord + trip) / o.speed + 8 * o.view_time_s);
    }
  }
  EXPECT_NEAR(fleet.fleet_duration_s, ring_s, 1e-6);
  EXPECT_NEAR(fleet.drones[0].duration_s, fleet.drones[1].duration_s, 1e-6);
  EXPECT_LE(fleet.fleet_duration_s, 1.25 * fleet.single_duration_s / 2.0);
}

// More drones than viewpoints, and a viewpoint only the far pad reaches: each viewpoint is
// flown once, by a drone that can, and T₁ is the best pad's.
TEST(Fleet, MoreDronesThanViewpointsAndAViewpointOnlyOnePadReaches) {
  FleetOptions o = HandWorkedOptions();
  o.drones = 3;
  o.battery_min = 50.0 / 60.0;  // 50 s: a round trip of at most 50 m
  const std::vector<Vec3> pads = {Vec3(0, 0, 0), Vec3(40, 0, 0), Vec3(0, 40, 0)};
  const Eigen::MatrixXd l = Lengths(pads, {Vec3(10, 0, 0), Vec3(60, 0, 0)});
  // Hand-worked: viewpoint 1 at x = 60 is 60 m from pad 0 (120 m round trip: no), 20 m from
  // pad 1 (40 m: yes) and √(60² + 40²) = 72.1 m from pad 2.
  const FleetPlan fleet = SolveFleet(l, pads, o);
  std::multiset<int> seen;
  for (size_t d = 0; d < 3; ++d) {
    for (const Sortie& s : fleet.drones[d].sorties) {
      seen.insert(s.viewpoints.begin(), s.viewpoints.end());
      for (int v : s.viewpoints) {
        if (v == 1) {
          EXPECT_EQ(d, 1u) << "only pad 1 reaches viewpoint 1";
        }
      }
    }
  }
  EXPECT_EQ(seen, (std::multiset<int>{0, 1}));
  EXPECT_NEAR(fleet.fleet_duration_s, 40.0, 1e-9);   // pad 1's 20 m out and back; pad 0's 20 m
  EXPECT_TRUE(std::isinf(fleet.single_duration_s));  // no one pad flies both
  o.battery_min = 30.0 / 60.0;  // now no pad reaches viewpoint 1 (its best trip is 40 m)
  try {
    SolveFleet(l, pads, o);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("viewpoint 1 cannot be reached within the battery from "
                                         "any pad"),
              std::string::npos)
        << e.what();
  }
}

TEST(Fleet, BadOptionsAreNamed) {
  std::string why;
  FleetOptions o;
  o.drones = 0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "drones (0) must be 1 … 64");
  o = {};
  o.reserve = 1.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "reserve (1.000000) must be in [0, 1)");
  o = {};
  o.drones = 2;
  o.pads = {Vec3::Zero()};
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "pads: 1 given for 2 drones (one each, or none for the default row)");
}

TEST(Fleet, TheCubeSharedByTwoDronesFliesCollisionFreeSortiesFromTheirPads) {
  const geometry::World cube = geometry::MakeBuiltinScene("cube");
  const Plan plan = PlanInspection(cube, PlannerOptions{});
  FleetOptions o;
  o.drones = 2;
  o.battery_min = 0.8;  // 30.7 s planned a sortie: the farthest viewpoint takes 25.3 s alone
  const FleetPlan fleet = PlanFleet(cube, plan, o);
  const std::vector<std::vector<Plan>> sorties = SortiePlans(cube, plan, fleet);
  ASSERT_EQ(sorties.size(), 2u);
  std::multiset<int> seen;
  size_t count = 0;
  for (size_t d = 0; d < 2; ++d) {
    EXPECT_NEAR((fleet.drones[d].pad - plan.home).norm(), 1.5, 1e-12);  // the default row
    ASSERT_EQ(sorties[d].size(), fleet.drones[d].sorties.size());
    for (size_t s = 0; s < sorties[d].size(); ++s) {
      const Plan& p = sorties[d][s];
      EXPECT_EQ(p.home, fleet.drones[d].pad);
      EXPECT_TRUE(p.all_edges_collision_free);
      EXPECT_EQ(p.edges.size(), p.viewpoints.size() + 1);
      EXPECT_LE(fleet.drones[d].sorties[s].energy_fraction, 0.8 * 0.8 + 1e-12);  // planned
      for (int v : fleet.drones[d].sorties[s].viewpoints) seen.insert(v);
      ++count;
    }
  }
  EXPECT_GT(count, 2u);
  std::multiset<int> all;
  for (int v = 0; v < static_cast<int>(plan.viewpoints.size()); ++v) all.insert(v);
  EXPECT_EQ(seen, all);
  // A pad inside the cube is refused by name.
  o.pads = {Vec3(0, 0, 2.5), plan.home};
  try {
    PlanFleet(cube, plan, o);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("pad 0 at"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace insp::planner
