#include "insp/mission/run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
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
                                  const std::function<void(const MissionReport&)>& progress,
                                  const StepObserver& observer) {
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
  double t0 = 0.0;
  if (options.resume) {
    executive.Restore(options.resume->progress);
    x0.head<3>() = options.resume->position;
    t0 = options.resume->time_s;
  }
  Simulator sim(truth, x0, options.simulator, t0);
  const double h = options.executive.mpc.params.h;
  const geometry::CoverageOptions coverage = PhotoCoverage(options.executive.planner);
  std::vector<double> solve_ms;
  std::deque<std::pair<double, Vec3>> recent;  // positions over the last hover window
  double squared_settle = 0.0, next_sample = t0, sample_solve = 0.0, last_photo_time = t0;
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
  bool stopped = false;
  while (true) {
    // Obstacles that came within sensor range become known.
    const std::vector<int> sensed = sim.NewlySensed();
    if (!sensed.empty()) {
      std::vector<geometry::Ellipsoid> found;
      for (int q : sensed) found.push_back(truth->obstacles[static_cast<size_t>(q)]);
      executive.ReportObstacles(found);
    }
    const Command cmd = executive.Step(sim.time(), sim.state());
    if (observer && !observer(executive, sim, cmd)) {
      stopped = true;
      break;
    }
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
  if (stopped) report.end = "stopped";
  report.infeasible = executive.infeasible();
  report.infeasible_triangles = static_cast<int>(report.infeasible.size());
  report.coverage_gp_pct = executive.coverage_gp_pct();
  report.coverage_feasible_pct = executive.coverage_feasible_pct();
  report.coverage_mesh_pct = executive.coverage_mesh_pct();
  report.complete = report.end == "complete" && report.coverage_feasible_pct >= 100.0 - 1e-9;
  report.duration_s = last_photo_time;
  AddSimulatorMetrics(sim, &report);
  report.score = executive.score();
  report.photos = executive.photos();
  const double samples = static_cast<double>(std::max(1, report.photos)) *
                         std::max(1.0, options.executive.hover_window_s / h);
  report.settling_rmse_m = std::sqrt(squared_settle / samples);
  SetSolveStats(solve_ms, &report.solve);
  report.wall_time_s = std::chrono::duration<double>(Clock::now() - wall_start).count();
  return report;
}

}  // namespace insp::mission
