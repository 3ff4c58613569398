#include <cmath>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "insp/planner/planner.h"

namespace insp::planner {
namespace {

using nlohmann::json;
constexpr double kDeg = 180.0 / M_PI;

// One scalar option: its JSON key, where it lives, and the factor from the struct's unit.
struct Field {
  const char* key;
  double PlannerOptions::*member;
  double factor;
};

std::vector<Field> Scalars() {
  return {{"max_incidence_deg", &PlannerOptions::max_incidence, kDeg},
          {"d_min_m", &PlannerOptions::d_min, 1.0},
          {"d_max_m", &PlannerOptions::d_max, 1.0},
          {"cell_m", &PlannerOptions::cell, 1.0},
          {"yaw_min_deg", &PlannerOptions::yaw_min, kDeg},
          {"yaw_max_deg", &PlannerOptions::yaw_max, kDeg},
          {"yaw_step_deg", &PlannerOptions::yaw_step, kDeg},
          {"pitch_min_deg", &PlannerOptions::pitch_min, kDeg},
          {"pitch_max_deg", &PlannerOptions::pitch_max, kDeg},
          {"pitch_step_deg", &PlannerOptions::pitch_step, kDeg},
          {"drone_radius_m", &PlannerOptions::drone_radius, 1.0},
          {"clearance_margin_m", &PlannerOptions::clearance_margin, 1.0},
          {"inward_pull", &PlannerOptions::inward_pull, 1.0},
          {"w_distance", &PlannerOptions::w_distance, 1.0},
          {"w_altitude", &PlannerOptions::w_altitude, 1.0},
          {"w_collision", &PlannerOptions::w_collision, 1.0},
          {"time_budget_s", &PlannerOptions::time_budget_s, 1.0}};
}

json Point(const Vec3& v) { return {v.x(), v.y(), v.z()}; }

Vec3 PointFrom(const json& j, const std::string& key) {
  if (!j.is_array() || j.size() != 3)
    throw std::invalid_argument("planner options JSON: " + key + " must be [x, y, z]");
  return Vec3(j[0].get<double>(), j[1].get<double>(), j[2].get<double>());
}

}  // namespace

std::string PlannerOptionsToJson(const PlannerOptions& o) {
  json j = {{"camera",
             {{"vertical_fov_deg", o.camera.vertical_fov * kDeg},
              {"aspect", o.camera.aspect},
              {"near_m", o.camera.near},
              {"far_m", o.camera.far}}},
            {"candidates", o.sampling == CandidateSampling::kGrid ? "grid" : "surface"},
            {"min_views", o.min_views},
            {"scoring_triangles", o.scoring_triangles},
            {"selection", o.selection}};
  for (const Field& f : Scalars()) j[f.key] = o.*(f.member) * f.factor;
  j["home"] = o.home ? Point(*o.home) : json(nullptr);
  j["selection_box"] = o.selection_box ? json{{"min", Point(o.selection_box->min)},
                                              {"max", Point(o.selection_box->max)}}
                                       : json(nullptr);
  return j.dump();
}

PlannerOptions PlannerOptionsFromJson(const std::string& text) {
  PlannerOptions o;
  try {
    const json j = json::parse(text);
    if (!j.is_object()) throw std::invalid_argument("planner options JSON: not an object");
    std::map<std::string, const Field*> scalars;
    const std::vector<Field> fields = Scalars();
    for (const Field& f : fields) scalars[f.key] = &f;
    for (const auto& [key, value] : j.items()) {
      if (const auto it = scalars.find(key); it != scalars.end()) {
        o.*(it->second->member) = value.get<double>() / it->second->factor;
      } else if (key == "camera") {
        for (const auto& [ck, cv] : value.items()) {
          if (ck == "vertical_fov_deg")
            o.camera.vertical_fov = cv.get<double>() / kDeg;
          else if (ck == "aspect")
            o.camera.aspect = cv.get<double>();
          else if (ck == "near_m")
            o.camera.near = cv.get<double>();
          else if (ck == "far_m")
            o.camera.far = cv.get<double>();
          else
            throw std::invalid_argument("planner options JSON: unknown camera key '" + ck + "'");
        }
      } else if (key == "candidates") {
        const std::string v = value.get<std::string>();
        if (v == "surface")
          o.sampling = CandidateSampling::kSurface;
        else if (v == "grid")
          o.sampling = CandidateSampling::kGrid;
        else
          throw std::invalid_argument(
              "planner options JSON: candidates must be \"surface\" or "
              "\"grid\", not '" +
              v + "'");
      } else if (key == "min_views") {
        o.min_views = value.get<int>();
      } else if (key == "scoring_triangles") {
        if (!value.is_number_integer() || value.get<int64_t>() < 0 ||
            value.get<int64_t>() > std::numeric_limits<int>::max())
          throw std::invalid_argument(
              "planner options JSON: scoring_triangles must be an integer from 0 to 2^31 - 1");
        o.scoring_triangles = value.get<int>();
      } else if (key == "selection") {
        o.selection = value.get<std::vector<int>>();
      } else if (key == "home") {
        if (!value.is_null()) o.home = PointFrom(value, "home");
      } else if (key == "selection_box") {
        if (!value.is_null())
          o.selection_box = geometry::Box{PointFrom(value.at("min"), "selection_box.min"),
                                          PointFrom(value.at("max"), "selection_box.max")};
      } else {
        throw std::invalid_argument("planner options JSON: unknown key '" + key + "'");
      }
    }
  } catch (const json::exception& e) {
    throw std::invalid_argument(std::string("planner options JSON: ") + e.what());
  }
  std::string why;
  if (!o.IsValid(&why)) throw std::invalid_argument("planner options: " + why);
  return o;
}

}  // namespace insp::planner
