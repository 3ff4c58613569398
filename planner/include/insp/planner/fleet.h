// A fleet (issue 17): the global plan's viewpoints shared among k drones so that the longest
// drone's time is smallest, each drone's route split into sorties that leave from and return to
// its take-off pad within a battery. Route first, cluster second: the plan's tour is cut into k
// contiguous pieces (spatially coherent, so the drones mostly work apart) by a binary search on
// the fleet time, pieces are matched to pads by a bottleneck assignment, each piece is re-toured
// from its pad, and viewpoints move from the longest drone to the others while that shortens
// the longest. A drone's sorties are the optimal split of its route for its order (a shortest
// path over the cut points, Beasley 1983).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "insp/geometry/world.h"
#include "insp/planner/plan.h"

namespace insp::planner {

/// Flight time and energy. Power in momentum theory grows as thrust^1.5; flying at `speed` the
/// thrust is √(W² + D²) with weight W = m g and drag D = ½ ρ C_dA v², so the power is
/// P_hover (1 + (D/W)²)^¾ (at inspection speeds within 0.1 % of hovering). A full battery
/// hovers `battery_min` minutes; a sortie may use all but `reserve` of it.
struct FleetOptions {
  int drones = 1;
  /// One take-off pad per drone (free points); empty = `drones` pads 3 m apart in a row along y
  /// centred on the plan's home.
  std::vector<Vec3> pads;
  double battery_min = 20.0;  // minutes of hover on a full battery
  double reserve = 0.2;       // fraction of the battery a sortie must leave unused
  // Of what a sortie may use, the fraction the plan leaves for the flight model's error (the
  // cube's sorties flew from −19 % to +21 % of the model's time): sorties are planned to
  // (1 − reserve)(1 − planning_margin) of a battery.
  double planning_margin = 0.2;
  // The executive's pace along the edges, fitted to two flown missions (docs/experiments.md,
  // in process, online: the cube, 70.5 s for a 59.3 m tour of 5 viewpoints, and the aircraft
  // of the earlier planner, 2,606.8 s for 663.5 m and 309 viewpoints), and the time at each
  // viewpoint refitted at that speed to the sorties of the aircraft's fleets (k = 1 and 2, 8
  // sorties of 51 to 92 viewpoints, bench/fleet_curve.py) on the planner's views of today,
  // which are nearer the structure and each other: they flew 1.18 to 1.61 × the model with
  // 7.2 s a viewpoint (a sortie of 0.64 of a battery planned flew 0.96 of one), 0.87 to 1.20 ×
  // with 10.2 s. The cube's missions now fly below the model: on the safe side.
  double speed = 1.7;          // m/s, mean speed along the edges
  double view_time_s = 10.2;   // s at each viewpoint (approach, settle, photos)
  double swap_time_s = 120.0;  // s on the pad between two sorties (land, swap, take off)
  double mass_kg = 1.5;
  double drag_area_m2 = 0.05;  // C_d A
  double pad_spacing = 3.0;    // m, between the default pads

  bool IsValid(std::string* why) const;
  /// P(speed) / P_hover.
  double FlightPowerRatio() const;
  /// Fraction of a full battery used by `flight_s` seconds at `speed` and `hover_s` hovering.
  double EnergyFraction(double flight_s, double hover_s) const;
};

struct Sortie {
  std::vector<int> viewpoints;   // indices into Plan::viewpoints, in flight order
  double length_m = 0.0;         // pad → viewpoints → pad
  double duration_s = 0.0;       // flight and views, not the swap before it
  double energy_fraction = 0.0;  // of a full battery; ≤ 1 − reserve
};

struct DroneRoute {
  Vec3 pad = Vec3::Zero();
  std::vector<Sortie> sorties;
  double duration_s = 0.0;       // the sorties and the swaps between them
  double energy_fraction = 0.0;  // summed over its sorties (batteries' worth)
  int views = 0;
};

struct FleetPlan {
  std::vector<DroneRoute> drones;
  double fleet_duration_s = 0.0;   // the longest drone's
  double single_duration_s = 0.0;  // one drone from the best pad, same model (T₁; +∞: none can)
  double battery_budget = 0.0;     // the energy fraction a sortie may use (1 − reserve)
  double planned_budget = 0.0;     // what the sorties were planned to (less the margin)
};

/// The combinatorial core on a travel-length matrix: nodes 0 … k−1 are the pads, k … k+n−1
/// the viewpoints in the order of a good single tour (the cutting order). Throws
/// std::invalid_argument for bad options or a viewpoint no sortie can reach within the battery
/// (naming it and what the round trip needs).
FleetPlan SolveFleet(const Eigen::MatrixXd& length, const std::vector<Vec3>& pads,
                     const FleetOptions& options);

/// The optimal sorties of one drone for a fixed order: the split of `route` (viewpoint nodes
/// of `length`) minimising its total time with every sortie within the battery. Throws like
/// SolveFleet.
DroneRoute SplitIntoSorties(const Eigen::MatrixXd& length, int pad, const std::vector<int>& route,
                            const FleetOptions& options);

/// The fleet for `plan` in `world`: travel lengths are straight where the swept drone sphere
/// (radius `drone_radius` + `clearance_margin`) is free, the collision-free detour between a
/// pad and a viewpoint, and a straight length + 1000 m penalty between blocked viewpoints
/// (like the planner's pair cost). Pads are validated (free, above ground).
FleetPlan PlanFleet(const geometry::World& world, const Plan& plan, const FleetOptions& options,
                    double drone_radius = 0.375, double clearance_margin = 0.1);

/// Each sortie as a plan of its own that the executive flies unchanged: home = its drone's pad,
/// its viewpoints in order (with their m_k), collision-free edges with detours.
std::vector<std::vector<Plan>> SortiePlans(const geometry::World& world, const Plan& plan,
                                           const FleetPlan& fleet, double drone_radius = 0.375,
                                           double clearance_margin = 0.1);

/// The fleet as JSON: drones with their pad, duration, energy and sorties (viewpoint indices
/// into the plan, length, duration, energy fraction), the fleet and single-drone durations.
std::string FleetToJson(const FleetPlan& fleet);

}  // namespace insp::planner
