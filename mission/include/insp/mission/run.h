// A simulated mission in process (no sockets): the executive and the simulator in the loop of
// SPEC §2 at the controller's period h, each command applied after its measured solve time,
// obstacles reported as they come within sensor range, photos taken on the true world. The
// report holds the metrics of the thesis' §6-3 and Chapter 7 and writes report.json.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "insp/mission/executive.h"
#include "insp/mission/simulator.h"

namespace insp::mission {

struct RunOptions {
  ExecutiveOptions executive;
  SimulatorOptions simulator;
  double sample_period_s = 0.5;    // of the timeline
  bool latency_from_solve = true;  // apply each command after its measured solve time
  bool IsValid(std::string* why) const;
};

struct MissionSample {
  double time_s = 0.0;
  double coverage_gp_pct = 0.0;
  double score = 0.0;
  double mesh_clearance_m = 0.0;      // drone sphere to the mesh (truth)
  double obstacle_clearance_m = 0.0;  // drone sphere to the nearest true obstacle
  double solve_ms = 0.0;              // the longest solve since the previous sample
  int segment = 0;
  Vec3 position = Vec3::Zero();
};

struct SolveStats {
  double median_ms = 0.0, p99_ms = 0.0, max_ms = 0.0;
  int count = 0, fallbacks = 0;
};

struct MissionReport {
  std::string scene, method, end;
  bool complete = false;  // every feasible triangle of M_gp covered
  double coverage_gp_pct = 0.0, coverage_feasible_pct = 0.0, coverage_mesh_pct = 0.0;
  int infeasible_triangles = 0;
  double duration_s = 0.0;  // simulated time to the end of the mission (its last photo)
  int collisions = 0, ground_contacts = 0;
  double min_obstacle_clearance_m = 0.0, min_mesh_clearance_m = 0.0;
  double score = 0.0;  // accumulated (4-20)
  SolveStats solve;
  int photos = 0, segments = 0, obstacles_learned = 0, repairs = 0;
  double settling_rmse_m = 0.0;  // RMS distance from the photo position over the window before
  double wall_time_s = 0.0;
  std::vector<MissionSample> timeline;
  std::vector<Event> events;
  std::vector<InfeasibleTriangle> infeasible;
  std::vector<int> solve_us;  // every solve time (µs), for box plots
};

/// Runs the mission from rest at the plan's home. `truth`: the real world (all obstacles);
/// `model`: what the executive knows at the start. `progress` (optional) is called every
/// sample period. Throws std::invalid_argument for bad options.
MissionReport RunSimulatedMission(std::shared_ptr<const geometry::World> truth,
                                  const geometry::World& model, const planner::Plan& plan,
                                  const RunOptions& options,
                                  const std::function<void(const MissionReport&)>& progress = {});

/// report.json: every field of MissionReport (timeline as columns).
std::string ReportToJson(const MissionReport& report);

}  // namespace insp::mission
