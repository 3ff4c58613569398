// A fleet's report (issue 17), however it flew — in process (fleet_run.h) or through
// inspectord (one session per sortie): the fleet's duration, the smallest distance between any
// two drones over the whole flight, coverage of the global plan's M_gp by all photos, per drone
// its sorties' reports. Simulator clients link it (insp-sim writes the report.json).
#pragma once

#include <string>
#include <vector>

#include "insp/mission/report.h"

namespace insp::mission {

struct FleetDroneReport {
  std::vector<MissionReport> sorties;
  std::vector<double> sortie_flight_s;  // take-off to landing, each sortie (the battery's use)
  double duration_s = 0.0;  // when its last sortie ended (the fleet's clock starts at 0)
  int photos = 0;
  double energy_fraction = 0.0;  // the fleet plan's estimate of the batteries it used
};

struct FleetReport {
  std::string scene;
  int drones = 0, sorties = 0;
  double fleet_duration_s = 0.0;       // the last drone's end
  double min_separation_m = 0.0;       // centre to centre, between any two drones, at every period
  int collisions = 0;                  // with the mesh or true obstacles, all sorties
  bool complete = false;               // every sortie complete and M_gp's feasible part covered
  double coverage_gp_pct = 0.0;        // area of the union of photos' triangles ∩ M_gp / M_gp
  double coverage_feasible_pct = 0.0;  // the same without the triangles declared infeasible
  std::vector<FleetDroneReport> per_drone;
  // Drones declared lost in flight (through inspectord: no Step for its fleet_lost_after_s);
  // their viewpoints went to the others. Empty in process.
  std::vector<int> lost_drones;
};

/// The fleet's report.json: the fields above, per drone its duration, energy, photos and each
/// sortie's report fields (not its timeline).
std::string FleetReportToJson(const FleetReport& report);

}  // namespace insp::mission
