#include "insp/planner/export.h"

#include "insp/planner/planner.h"

#include <GeographicLib/LocalCartesian.hpp>

#include <climits>
#include <cmath>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

namespace insp::planner {
namespace {

using nlohmann::json;

json ToJson(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

Vec3 ReadVec3(const json& j, const std::string& field) {
  if (!j.is_array() || j.size() != 3 || !j[0].is_number() || !j[1].is_number() ||
      !j[2].is_number()) {
    throw std::invalid_argument("plan JSON: " + field + " must be [x, y, z]");
  }
  const Vec3 v(j[0].get<double>(), j[1].get<double>(), j[2].get<double>());
  if (!geometry::IsFinite(v)) throw std::invalid_argument("plan JSON: " + field + " is not finite");
  return v;
}

const json& Field(const json& j, const std::string& name, const std::string& where) {
  if (!j.is_object() || !j.contains(name))
    throw std::invalid_argument("plan JSON: missing " + where + name);
  return j.at(name);
}

constexpr double kDeg = 180.0 / M_PI;

struct Waypoint {        // a flyable point of the tour, in order, with its geodetic position
  double lat, lon, alt;  // alt relative to home ground
  bool photo;
  double yaw_deg, pitch_deg;
  int viewpoint;  // -1 for a detour or home point
  Vec3 local;
};

std::vector<Waypoint> Waypoints(const Plan& plan, const GeoHome& home) {
  std::string why;
  if (!home.IsValid(&why)) throw std::invalid_argument("home: " + why);
  const GeographicLib::LocalCartesian frame(home.latitude_deg, home.longitude_deg, home.altitude_m);
  std::vector<Waypoint> out;
  auto add = [&](const Vec3& p, int viewpoint) {
    Waypoint w{};
    double h = 0.0;
    frame.Reverse(p.x(), p.y(), p.z(), w.lat, w.lon, h);
    w.alt = h - home.altitude_m;
    w.viewpoint = viewpoint;
    w.photo = viewpoint >= 0;
    if (w.photo) {
      w.yaw_deg = plan.viewpoints[static_cast<size_t>(viewpoint)].yaw * kDeg;
      w.pitch_deg = plan.viewpoints[static_cast<size_t>(viewpoint)].pitch * kDeg;
    }
    w.local = p;
    out.push_back(w);
  };
  add(plan.home, -1);
  for (const Edge& e : plan.edges) {
    for (size_t i = 1; i + 1 < e.path.size(); ++i) add(e.path[i], -1);  // detour corners
    if (e.to >= 0) add(plan.viewpoints[static_cast<size_t>(e.to)].position, e.to);
  }
  add(plan.home, -1);
  return out;
}

}  // namespace

bool GeoHome::IsValid(std::string* why) const {
  if (!(std::abs(latitude_deg) <= 90.0) || !(std::abs(longitude_deg) <= 180.0) ||
      !std::isfinite(altitude_m)) {
    *why = "latitude must be in [-90, 90], longitude in [-180, 180] and altitude finite";
    return false;
  }
  return true;
}

std::string PlanToJson(const Plan& plan) {
  json viewpoints = json::array();
  for (const Viewpoint& v : plan.viewpoints) {
    viewpoints.push_back({{"position", ToJson(v.position)},
                          {"yaw_deg", v.yaw * kDeg},
                          {"pitch_deg", v.pitch * kDeg},
                          {"support", v.support},
                          {"triangles", v.triangles}});
  }
  json edges = json::array();
  for (const Edge& e : plan.edges) {
    json path = json::array();
    for (const Vec3& p : e.path) path.push_back(ToJson(p));
    edges.push_back({{"from", e.from},
                     {"to", e.to},
                     {"path", path},
                     {"length_m", e.length_m},
                     {"detour", e.detour},
                     {"collision_free", e.collision_free}});
  }
  json unobservable = json::array();
  for (const UnobservableTriangle& u : plan.unobservable) {
    unobservable.push_back({{"triangle", u.triangle},
                            {"reason", ToString(u.reason)},
                            {"code", static_cast<int>(u.reason)}});
  }
  json j = {{"format", "insp-plan"},
            {"version", 1},
            {"scene", plan.scene},
            {"home", ToJson(plan.home)},
            {"viewpoints", viewpoints},
            {"edges", edges},
            {"m_gp", plan.m_gp},
            {"selection", plan.selection},
            {"unobservable", unobservable},
            {"coverage_mesh_pct", plan.coverage_mesh_pct},
            {"coverage_selection_pct", plan.coverage_selection_pct},
            {"tour_length_m", plan.tour_length_m},
            {"tour_cost", plan.tour_cost},
            {"candidates", plan.candidates},
            {"candidate_views", plan.candidate_views},
            {"planning_time_s", plan.planning_time_s},
            {"all_edges_collision_free", plan.all_edges_collision_free},
            {"time_budget_hit", plan.time_budget_hit}};
  if (!plan.options_json.empty()) j["options"] = json::parse(plan.options_json);
  return j.dump(1);
}

namespace {

// An integer field: a JSON integer within int's range (a float, even 1e58, is refused rather
// than converted, which would be undefined behaviour).
int ReadInt(const json& v, const std::string& what) {
  const bool fits = v.is_number_unsigned() ? v.get<uint64_t>() <= INT_MAX
                    : v.is_number_integer()
                        ? v.get<int64_t>() >= INT_MIN && v.get<int64_t>() <= INT_MAX
                        : false;
  if (!fits) throw std::invalid_argument("plan JSON: " + what + " must be an integer (int range)");
  return static_cast<int>(v.get<int64_t>());
}

std::vector<int> ReadInts(const json& object, const std::string& key) {
  if (!object.contains(key)) return {};
  const json& a = object.at(key);
  if (!a.is_array()) throw std::invalid_argument("plan JSON: " + key + " must be an array");
  std::vector<int> out;
  out.reserve(a.size());
  for (const json& v : a) out.push_back(ReadInt(v, key + "[]"));
  return out;
}

}  // namespace

Plan PlanFromJson(const std::string& text) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {  // parse_error, and out_of_range for a number like 1e9999
    throw std::invalid_argument(std::string("plan JSON: not valid JSON: ") + e.what());
  }
  if (!j.is_object() || j.value("format", "") != "insp-plan") {
    throw std::invalid_argument("plan JSON: not an insp plan (\"format\": \"insp-plan\" missing)");
  }
  try {
    Plan plan;
    plan.scene = j.value("scene", "");
    plan.home = ReadVec3(Field(j, "home", ""), "home");
    for (const json& v : Field(j, "viewpoints", "")) {
      Viewpoint vp;
      vp.position = ReadVec3(Field(v, "position", "viewpoints[]."), "viewpoint position");
      vp.yaw = Field(v, "yaw_deg", "viewpoints[].").get<double>() / kDeg;
      vp.pitch = Field(v, "pitch_deg", "viewpoints[].").get<double>() / kDeg;
      vp.support = ReadInts(v, "support");
      vp.triangles = ReadInts(v, "triangles");
      plan.viewpoints.push_back(std::move(vp));
    }
    const int p = static_cast<int>(plan.viewpoints.size());
    for (const json& e : Field(j, "edges", "")) {
      Edge edge;
      edge.from = ReadInt(Field(e, "from", "edges[]."), "edges[].from");
      edge.to = ReadInt(Field(e, "to", "edges[]."), "edges[].to");
      if (edge.from < -1 || edge.from >= p || edge.to < -1 || edge.to >= p) {
        throw std::invalid_argument("plan JSON: an edge refers to a viewpoint that does not exist");
      }
      for (const json& q : Field(e, "path", "edges[]."))
        edge.path.push_back(ReadVec3(q, "edge path point"));
      edge.length_m = e.value("length_m", 0.0);
      edge.detour = e.value("detour", false);
      edge.collision_free = e.value("collision_free", false);
      plan.edges.push_back(std::move(edge));
    }
    plan.m_gp = ReadInts(j, "m_gp");
    plan.selection = ReadInts(j, "selection");
    for (const json& u : j.value("unobservable", json::array())) {
      plan.unobservable.push_back(
          {ReadInt(u.at("triangle"), "unobservable[].triangle"),
           static_cast<Unobservable>(ReadInt(u.at("code"), "unobservable[].code"))});
    }
    plan.coverage_mesh_pct = j.value("coverage_mesh_pct", 0.0);
    plan.coverage_selection_pct = j.value("coverage_selection_pct", 0.0);
    plan.tour_length_m = j.value("tour_length_m", 0.0);
    plan.tour_cost = j.value("tour_cost", 0.0);
    plan.candidates = j.contains("candidates") ? ReadInt(j["candidates"], "candidates") : 0;
    plan.candidate_views =
        j.contains("candidate_views") ? ReadInt(j["candidate_views"], "candidate_views") : 0;
    plan.planning_time_s = j.value("planning_time_s", 0.0);
    plan.all_edges_collision_free = j.value("all_edges_collision_free", false);
    plan.time_budget_hit = j.value("time_budget_hit", false);
    if (j.contains("options")) {  // checked here: a plan whose options do not read is refused
      plan.options_json = j.at("options").dump();
      PlannerOptionsFromJson(plan.options_json);
    }
    return plan;
  } catch (const json::exception& e) {
    throw std::invalid_argument(std::string("plan JSON: a field has the wrong type: ") + e.what());
  }
}

std::string ExportQgcPlan(const Plan& plan, const GeoHome& home) {
  const std::vector<Waypoint> points = Waypoints(plan, home);
  json items = json::array();
  int id = 1;
  auto item = [&](int command, int frame, std::array<double, 7> params) {
    json p = json::array();
    for (double v : params) p.push_back(v);
    items.push_back({{"type", "SimpleItem"},
                     {"command", command},
                     {"frame", frame},
                     {"params", p},
                     {"autoContinue", true},
                     {"doJumpId", id++}});
  };
  constexpr int kNavWaypoint = 16, kMountControl = 205, kImageStartCapture = 2000;
  constexpr int kGlobalRelativeAlt = 3, kMission = 2;
  for (size_t i = 1; i < points.size(); ++i) {
    const Waypoint& w = points[i];
    // Hold 1 s at a viewpoint (the hover check of (6-3)), yaw NaN = keep the heading.
    item(kNavWaypoint, kGlobalRelativeAlt,
         {w.photo ? 1.0 : 0.0, 0.0, 0.0, NAN, w.lat, w.lon, w.alt});
    if (w.photo) {
      // MAV_CMD_DO_MOUNT_CONTROL: pitch (negative = down), roll, yaw (deg), mode 2 (MAVLink
      // targeting).
      item(kMountControl, kMission, {-w.pitch_deg, 0.0, w.yaw_deg, 0.0, 0.0, 0.0, 2.0});
      item(kImageStartCapture, kMission, {0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0});
    }
  }
  for (json& it : items) {  // QGC writes NaN params as null
    for (json& p : it["params"]) {
      if (p.is_number() && std::isnan(p.get<double>())) p = nullptr;
    }
  }
  const json doc = {
      {"fileType", "Plan"},
      {"version", 1},
      {"groundStation", "insp"},
      {"mission",
       {{"version", 2},
        {"firmwareType", 12},  // PX4
        {"vehicleType", 2},    // quadrotor
        {"cruiseSpeed", 5},
        {"hoverSpeed", 3},
        {"plannedHomePosition", {home.latitude_deg, home.longitude_deg, home.altitude_m}},
        {"items", items}}},
      {"geoFence", {{"version", 2}, {"circles", json::array()}, {"polygons", json::array()}}},
      {"rallyPoints", {{"version", 2}, {"points", json::array()}}}};
  return doc.dump(2);
}

std::string ExportWpl(const Plan& plan, const GeoHome& home) {
  const std::vector<Waypoint> points = Waypoints(plan, home);
  std::ostringstream out;
  out << std::setprecision(10) << "QGC WPL 110\n";
  int seq = 0;
  // Line: index current frame command p1 p2 p3 p4 lat lon alt autocontinue (tab separated).
  auto line = [&](int frame, int command, std::array<double, 4> p, double lat, double lon,
                  double alt) {
    out << seq << '\t' << (seq == 0 ? 1 : 0) << '\t' << frame << '\t' << command;
    for (double v : p) out << '\t' << v;
    out << '\t' << lat << '\t' << lon << '\t' << alt << "\t1\n";
    ++seq;
  };
  line(0, 16, {0, 0, 0, 0}, home.latitude_deg, home.longitude_deg, home.altitude_m);  // home, AMSL
  for (size_t i = 1; i < points.size(); ++i) {
    const Waypoint& w = points[i];
    line(3, 16, {w.photo ? 1.0 : 0.0, 0, 0, 0}, w.lat, w.lon, w.alt);
    if (w.photo) {
      line(2, 205, {-w.pitch_deg, 0.0, w.yaw_deg, 0}, 0, 0, 2);
      line(2, 2000, {0, 0, 1, 0}, 0, 0, 0);
    }
  }
  return out.str();
}

std::string ExportCsv(const Plan& plan, const GeoHome& home) {
  const std::vector<Waypoint> points = Waypoints(plan, home);
  std::ostringstream out;
  out << std::setprecision(10)
      << "index,kind,viewpoint,x_m,y_m,z_m,latitude_deg,longitude_deg,altitude_rel_m,gimbal_yaw_"
         "deg,"
         "gimbal_pitch_deg,photo,triangles\n";
  for (size_t i = 0; i < points.size(); ++i) {
    const Waypoint& w = points[i];
    const bool home_point = i == 0 || i + 1 == points.size();
    out << i << ','
        << (w.photo      ? "viewpoint"
            : home_point ? "home"
                         : "detour")
        << ',' << w.viewpoint << ',' << w.local.x() << ',' << w.local.y() << ',' << w.local.z()
        << ',' << w.lat << ',' << w.lon << ',' << w.alt << ',' << (w.photo ? w.yaw_deg : 0.0) << ','
        << (w.photo ? w.pitch_deg : 0.0) << ',' << (w.photo ? 1 : 0) << ','
        << (w.photo ? plan.viewpoints[static_cast<size_t>(w.viewpoint)].triangles.size() : 0)
        << '\n';
  }
  return out.str();
}

}  // namespace insp::planner
