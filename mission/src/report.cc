#include "insp/mission/report.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>

namespace insp::mission {

void AddSimulatorMetrics(const Simulator& sim, MissionReport* r) {
  r->collisions = sim.collisions();
  r->ground_contacts = sim.ground_contacts();
  r->min_mesh_clearance_m = sim.min_mesh_clearance();
  r->min_obstacle_clearance_m = std::min(sim.min_obstacle_clearance(), 1e3);  // 1e3: none
}

void AddSensingMetrics(const Simulator& sim, MissionReport* r) {
  std::map<std::string, geometry::Ellipsoid> fitted;  // the latest shape of each
  int n = 0;
  for (const Event& e : r->events) {
    if (e.type == Event::Type::kObstacleLearned && ParseSensedName(e.obstacle.name, &n))
      fitted[e.obstacle.name] = e.obstacle;
  }
  constexpr double kKnownWorld = 0.25;
  const geometry::World& truth = sim.truth();
  std::map<int, std::pair<int, int>> per_obstacle;  // returns inside a fitted one, all
  std::map<std::string, bool> holds_truth;
  for (const auto& [name, e] : fitted) holds_truth[name] = false;
  for (const Simulator::SeenPoint& s : sim.seen_obstacle_points()) {
    auto& [inside, all] = per_obstacle[s.obstacle];
    if (s.point.z() - truth.ground_z < kKnownWorld ||
        truth.index->ObstacleDistance(s.point) < kKnownWorld)
      continue;
    ++all;
    bool in = false;
    for (const auto& [name, e] : fitted) {
      if (!e.Contains(s.point)) continue;
      in = true;
      holds_truth[name] = true;
    }
    inside += in ? 1 : 0;
  }
  r->obstacles_seen = static_cast<int>(per_obstacle.size());
  r->obstacles_fitted = static_cast<int>(fitted.size());
  r->false_obstacles = 0;
  for (const auto& [name, holds] : holds_truth) r->false_obstacles += holds ? 0 : 1;
  r->sensed_containment_pct = 100.0;
  r->sensed_by_obstacle.clear();
  const size_t ellipsoids = truth.obstacles.size();
  for (const auto& [q, counts] : per_obstacle) {
    const size_t i = static_cast<size_t>(q);
    r->sensed_by_obstacle.push_back(
        {i < ellipsoids ? truth.obstacles[i].name : truth.solids[i - ellipsoids].name,
         counts.second, counts.first});
  }
  for (const auto& [q, counts] : per_obstacle) {
    if (counts.first > 0)
      r->sensed_containment_pct =
          std::min(r->sensed_containment_pct, 100.0 * counts.first / counts.second);
  }
}

void SetSolveStats(std::vector<double> ms, SolveStats* s) {
  if (ms.empty()) return;
  std::sort(ms.begin(), ms.end());
  auto at = [&](double q) {
    return ms[std::min(ms.size() - 1, static_cast<size_t>(q * ms.size()))];
  };
  s->median_ms = at(0.5);
  s->p99_ms = at(0.99);
  s->max_ms = ms.back();
  s->count = static_cast<int>(ms.size());
}

std::string ReportToJson(const MissionReport& r) {
  using nlohmann::json;
  json timeline = {{"time_s", json::array()},
                   {"coverage_gp_pct", json::array()},
                   {"score", json::array()},
                   {"mesh_clearance_m", json::array()},
                   {"obstacle_clearance_m", json::array()},
                   {"solve_ms", json::array()},
                   {"segment", json::array()},
                   {"position", json::array()}};
  for (const MissionSample& s : r.timeline) {
    timeline["time_s"].push_back(s.time_s);
    timeline["coverage_gp_pct"].push_back(s.coverage_gp_pct);
    timeline["score"].push_back(s.score);
    timeline["mesh_clearance_m"].push_back(s.mesh_clearance_m);
    timeline["obstacle_clearance_m"].push_back(s.obstacle_clearance_m);
    timeline["solve_ms"].push_back(s.solve_ms);
    timeline["segment"].push_back(s.segment);
    timeline["position"].push_back({s.position.x(), s.position.y(), s.position.z()});
  }
  json events = json::array();
  for (const Event& e : r.events) {
    json j = {{"type", ToString(e.type)}, {"time_s", e.time_s}, {"segment", e.segment}};
    if (!e.triangles.empty()) j["triangles"] = e.triangles;
    if (!e.detail.empty()) j["detail"] = e.detail;
    if (e.type == Event::Type::kPhoto) {
      j["pose"] = {{"position", {e.pose.position.x(), e.pose.position.y(), e.pose.position.z()}},
                   {"yaw_deg", e.pose.yaw * 180.0 / M_PI},
                   {"pitch_deg", e.pose.pitch * 180.0 / M_PI}};
    }
    events.push_back(j);
  }
  json infeasible = json::array();
  for (const InfeasibleTriangle& t : r.infeasible)
    infeasible.push_back({{"triangle", t.triangle}, {"reason", t.reason}});
  json sensed_by_obstacle = json::array();
  for (const MissionReport::SensedTruth& t : r.sensed_by_obstacle)
    sensed_by_obstacle.push_back({{"name", t.name},
                                  {"points_seen", t.points_seen},
                                  {"points_contained", t.points_contained}});
  const json out = {{"scene", r.scene},
                    {"method", r.method},
                    {"end", r.end},
                    {"complete", r.complete},
                    {"coverage_gp_pct", r.coverage_gp_pct},
                    {"coverage_feasible_pct", r.coverage_feasible_pct},
                    {"coverage_mesh_pct", r.coverage_mesh_pct},
                    {"infeasible_triangles", r.infeasible_triangles},
                    {"duration_s", r.duration_s},
                    {"collisions", r.collisions},
                    {"ground_contacts", r.ground_contacts},
                    {"min_obstacle_clearance_m", r.min_obstacle_clearance_m},
                    {"min_mesh_clearance_m", r.min_mesh_clearance_m},
                    {"score", r.score},
                    {"solve_ms",
                     {{"median", r.solve.median_ms},
                      {"p99", r.solve.p99_ms},
                      {"max", r.solve.max_ms},
                      {"count", r.solve.count},
                      {"fallbacks", r.solve.fallbacks}}},
                    {"photos", r.photos},
                    {"segments", r.segments},
                    {"obstacles_learned", r.obstacles_learned},
                    {"repairs", r.repairs},
                    {"obstacles", r.obstacles},
                    {"scans", r.scans},
                    {"scan_points", r.scan_points},
                    {"obstacles_seen", r.obstacles_seen},
                    {"obstacles_fitted", r.obstacles_fitted},
                    {"false_obstacles", r.false_obstacles},
                    {"sensed_containment_pct", r.sensed_containment_pct},
                    {"sensed_by_obstacle", sensed_by_obstacle},
                    {"settling_rmse_m", r.settling_rmse_m},
                    {"wall_time_s", r.wall_time_s},
                    {"timeline", timeline},
                    {"events", events},
                    {"infeasible", infeasible},
                    {"solve_us", r.solve_us}};
  return out.dump(1) + "\n";
}

}  // namespace insp::mission
