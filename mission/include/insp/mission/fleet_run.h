// A fleet flown in process (issue 17): every drone flies its sorties (planner::SortiePlans),
// one simulator and one executive per sortie, all drones in step on one clock, a battery swap
// on the pad between two sorties. Each drone's MPC keeps clear of the drones before it in a
// fixed priority (drone 0 first) as moving spheres along their latest predicted paths — the
// later drone yields, which settles head-on conflicts — and of every drone standing on its pad.
// The report measures what the issue asks: the fleet's duration, the smallest distance between
// any two drones over the whole flight, coverage of the global plan's M_gp by all photos.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "insp/mission/fleet_report.h"
#include "insp/mission/report.h"
#include "insp/mission/run.h"
#include "insp/planner/fleet.h"

namespace insp::mission {

struct FleetRunOptions {
  RunOptions run;  // every sortie's (a resume is refused; the time budget is per sortie)
  // Kept between two drone spheres (the MPC keeps 5 cm more for its tracking error).
  double separation_margin = 0.5;
  double swap_time_s = 120.0;  // on the pad between two sorties (planner::FleetOptions)
  bool IsValid(std::string* why) const;
};

/// Flies `fleet` (with the sortie plans SortiePlans made of `plan`). `truth`: the real world;
/// `model`: what every executive knows at the start. Throws std::invalid_argument for bad
/// options or sortie plans that do not match the fleet.
FleetReport RunSimulatedFleet(std::shared_ptr<const geometry::World> truth,
                              const geometry::World& model, const planner::Plan& plan,
                              const planner::FleetPlan& fleet,
                              const std::vector<std::vector<planner::Plan>>& sortie_plans,
                              const FleetRunOptions& options);

}  // namespace insp::mission
