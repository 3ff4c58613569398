// The report of a mission (thesis §6-3, Chapter 7): coverage, duration, collisions,
// clearances, score (4-20), solve times, events and a timeline; written as report.json.
#pragma once

#include <string>
#include <vector>

#include "insp/mission/events.h"
#include "insp/mission/simulator.h"

namespace insp::mission {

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
  // How the mission learned its obstacles ("oracle" or "sensed") and, sensed, the scans sent
  // and what perception made of them against the truth (AddSensingMetrics).
  std::string obstacles = "oracle";
  int scans = 0;
  long scan_points = 0;
  int obstacles_seen = 0;    // true obstacles the sensor returned points of
  int obstacles_fitted = 0;  // sensed obstacles the executive holds at the end
  int false_obstacles = 0;   // of them, those containing no true obstacle's return
  // Over the true obstacles a fitted one contains returns of: the smallest share (%) of such an
  // obstacle's returns inside the fitted obstacles (100 when there is none).
  double sensed_containment_pct = 100.0;
  /// Per true obstacle the sensor returned points of (World::obstacles, then World::solids):
  /// its name, its returns (5 cm voxels, those perception can tell from the known world) and
  /// how many of them the fitted obstacles contain.
  struct SensedTruth {
    std::string name;
    int points_seen = 0, points_contained = 0;
  };
  std::vector<SensedTruth> sensed_by_obstacle;
  double settling_rmse_m = 0.0;  // RMS distance from the photo position over the window before
  double wall_time_s = 0.0;
  std::vector<MissionSample> timeline;
  std::vector<Event> events;
  std::vector<InfeasibleTriangle> infeasible;
  std::vector<int> solve_us;  // every solve time (µs), for box plots
};

/// The simulator's part of a report: collisions, ground contacts, minimum clearances.
void AddSimulatorMetrics(const Simulator& sim, MissionReport* report);
/// The sensed part of a report: the fitted obstacles — the last shape of each "sensed-<n>" in
/// the report's obstacle_learned events, whichever way the executive was reached — against
/// the simulator's true obstacle returns. Returns within 0.25 m of the ground or the structure
/// are left out of the reference: perception drops them as the known world, by design.
void AddSensingMetrics(const Simulator& sim, MissionReport* report);
/// Median, p99, max and count of the solve times (ms); keeps `fallbacks`.
void SetSolveStats(std::vector<double> solve_ms, SolveStats* stats);

/// report.json: every field of MissionReport (timeline as columns).
std::string ReportToJson(const MissionReport& report);

}  // namespace insp::mission
