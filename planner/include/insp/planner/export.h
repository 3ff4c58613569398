// Plan exporters: JSON (and back), QGroundControl `.plan`, `QGC WPL 110` and CSV, with the
// local ENU frame placed at a geodetic home (GeographicLib LocalCartesian).
#pragma once

#include <string>

#include "insp/planner/plan.h"

namespace insp::planner {

struct GeoHome {
  double latitude_deg = 52.0;  // default: an airfield-like spot (Delft); set your own
  double longitude_deg = 4.37;
  double altitude_m = 0.0;  // of the ENU origin (ground), metres above the ellipsoid
  bool IsValid(std::string* why) const;
};

std::string PlanToJson(const Plan& plan);
/// Throws std::invalid_argument naming the field when the JSON is not a plan.
Plan PlanFromJson(const std::string& json);

std::string ExportQgcPlan(const Plan& plan, const GeoHome& home);
std::string ExportWpl(const Plan& plan, const GeoHome& home);
std::string ExportCsv(const Plan& plan, const GeoHome& home);

}  // namespace insp::planner
