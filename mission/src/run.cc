#include "insp/mission/run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace insp::mission {

bool RunOptions::IsValid(std::string* why) const {
  if (!executive.IsValid(why) || !simulator.IsValid(why)) return false;
  if (!(sample_period_s > 0.0) || !std::isfinite(sample_period_s)) {
    *why = "sample_period_s must be finite and > 0";
    return false;
  }
  return true;
}

MissionReport RunSimulatedMission(std::shared_ptr<const geometry::World> truth,
                                  const geometry::World& model, const planner::Plan& plan,
                                  const RunOptions& options,
                                  const std::function<void(const MissionReport&)>& progress) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("mission run options: " + why);
  using Clock = std::chrono::steady_clock;
  const auto wall_start = Clock::now();
  MissionReport report;
  report.scene = plan.scene;
  report.method = ToString(options.executive.method);
  report.segments = static_cast<int>(plan.viewpoints.size());
  Executive executive(model, plan, options.executive);
  mpc::State x0 = mpc::State::Zero();
  x0.head<3>() = plan.home;
  Simulator sim(truth, x0, options.simulator);
  const double h = options.executive.mpc.params.h;
  const geometry::CoverageOptions coverage = [&] {
    geometry::CoverageOptions c;
    c.camera = geometry::CameraModel::kFrustum;
    c.frustum = options.executive.planner.camera;
    c.observability.max_incidence = options.executive.planner.max_incidence;
    c.inward_pull = options.executive.planner.inward_pull;
    return c;
  }();
  std::vector<double> solve_ms;
  std::deque<std::pair<double, Vec3>> recent;  // positions over the last hover window
  double squared_settle = 0.0, next_sample = 0.0, sample_solve = 0.0, last_photo_time = 0.0;
  auto sample = [&](int segment) {
    MissionSample s;
    s.time_s = sim.time();
    s.coverage_gp_pct = executive.coverage_gp_pct();
    s.score = executive.score();
    s.mesh_clearance_m = sim.mesh_clearance();
    s.obstacle_clearance_m = std::min(sim.obstacle_clearance(), 1e3);
    s.solve_ms = sample_solve;
    s.segment = segment;
    s.position = sim.state().head<3>();
    report.timeline.push_back(s);
    sample_solve = 0.0;
  };
  while (true) {
    // Obstacles that came within sensor range become known.
    const std::vector<int> sensed = sim.NewlySensed();
    if (!sensed.empty()) {
      std::vector<geometry::Ellipsoid> found;
      for (int q : sensed) found.push_back(truth->obstacles[static_cast<size_t>(q)]);
      executive.ReportObstacles(found);
    }
    const Command cmd = executive.Step(sim.time(), sim.state());
    if (cmd.done) break;
    const double ms = 1e3 * cmd.solve.solve_time_s;
    solve_ms.push_back(ms);
    report.solve_us.push_back(static_cast<int>(std::lround(1e3 * ms)));
    if (cmd.solve.fallback) ++report.solve.fallbacks;
    sample_solve = std::max(sample_solve, ms);
    if (cmd.photo) {
      executive.ReportPhoto(sim.TakePhoto(*cmd.photo, coverage));
      for (const auto& [t, p] : recent) squared_settle += (p - cmd.photo->position).squaredNorm();
      last_photo_time = sim.time();
    }
    sim.Command(cmd.input, options.latency_from_solve ? cmd.solve.solve_time_s : 0.0);
    sim.Advance(h);
    recent.emplace_back(sim.time(), sim.state().head<3>());
    while (!recent.empty() && recent.front().first < sim.time() - options.executive.hover_window_s)
      recent.pop_front();
    if (sim.time() >= next_sample) {
      sample(executive.segment());
      next_sample += options.sample_period_s;
      if (progress) {
        report.coverage_gp_pct = executive.coverage_gp_pct();
        report.duration_s = sim.time();
        report.photos = executive.photos();
        progress(report);
      }
    }
  }
  sample(executive.segment());
  report.events = executive.TakeEvents();
  for (const Event& e : report.events) {
    if (e.type == Event::Type::kObstacleLearned) ++report.obstacles_learned;
    if (e.type == Event::Type::kRepairPlanned) ++report.repairs;
    if (e.type == Event::Type::kMissionDone) report.end = e.detail;
  }
  report.infeasible = executive.infeasible();
  report.infeasible_triangles = static_cast<int>(report.infeasible.size());
  report.coverage_gp_pct = executive.coverage_gp_pct();
  report.coverage_feasible_pct = executive.coverage_feasible_pct();
  report.coverage_mesh_pct = executive.coverage_mesh_pct();
  report.complete = report.end == "complete" && report.coverage_feasible_pct >= 100.0 - 1e-9;
  report.duration_s = last_photo_time;
  report.collisions = sim.collisions();
  report.ground_contacts = sim.ground_contacts();
  report.min_mesh_clearance_m = sim.min_mesh_clearance();
  report.min_obstacle_clearance_m = std::min(sim.min_obstacle_clearance(), 1e3);
  report.score = executive.score();
  report.photos = executive.photos();
  const double samples = static_cast<double>(std::max(1, report.photos)) *
                         std::max(1.0, options.executive.hover_window_s / h);
  report.settling_rmse_m = std::sqrt(squared_settle / samples);
  if (!solve_ms.empty()) {
    std::vector<double> sorted = solve_ms;
    std::sort(sorted.begin(), sorted.end());
    auto at = [&](double q) {
      return sorted[std::min(sorted.size() - 1, static_cast<size_t>(q * sorted.size()))];
    };
    report.solve.median_ms = at(0.5);
    report.solve.p99_ms = at(0.99);
    report.solve.max_ms = sorted.back();
    report.solve.count = static_cast<int>(sorted.size());
  }
  report.wall_time_s = std::chrono::duration<double>(Clock::now() - wall_start).count();
  return report;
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
                    {"settling_rmse_m", r.settling_rmse_m},
                    {"wall_time_s", r.wall_time_s},
                    {"timeline", timeline},
                    {"events", events},
                    {"infeasible", infeasible},
                    {"solve_us", r.solve_us}};
  return out.dump(1) + "\n";
}

}  // namespace insp::mission
