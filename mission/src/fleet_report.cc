#include "insp/mission/fleet_report.h"

#include <cmath>
#include <nlohmann/json.hpp>

namespace insp::mission {

std::string FleetReportToJson(const FleetReport& r) {
  using nlohmann::json;
  json drones = json::array();
  for (const FleetDroneReport& d : r.per_drone) {
    json sorties = json::array();
    for (const MissionReport& s : d.sorties) {
      json j = json::parse(ReportToJson(s));
      j.erase("timeline");
      j.erase("events");
      j.erase("solve_us");
      sorties.push_back(std::move(j));
    }
    drones.push_back({{"duration_s", d.duration_s},
                      {"sortie_flight_s", d.sortie_flight_s},
                      {"photos", d.photos},
                      {"energy_fraction", d.energy_fraction},
                      {"sorties", std::move(sorties)}});
  }
  return json{{"scene", r.scene},
              {"drones", r.drones},
              {"sorties", r.sorties},
              {"fleet_duration_s", r.fleet_duration_s},
              {"min_separation_m",  // null: one drone, no pair
               std::isfinite(r.min_separation_m) ? json(r.min_separation_m) : json(nullptr)},
              {"collisions", r.collisions},
              {"complete", r.complete},
              {"coverage_gp_pct", r.coverage_gp_pct},
              {"coverage_feasible_pct", r.coverage_feasible_pct},
              {"lost_drones", r.lost_drones},
              {"per_drone", std::move(drones)}}
      .dump(2);
}

}  // namespace insp::mission
