// What viewers see of a mission (Watch, List, Status, Report) and how it is brought up to date:
// from the executive after every step, or from the mission log for a mission of an earlier run.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "insp/geometry/world.h"
#include "insp/mission/executive.h"
#include "insp/mission/log.h"
#include "insp/planner/plan.h"

namespace insp::service {

/// What viewers see of a mission (Watch, List, Status, Report): written after every step by
/// whoever drives it, a client's Step or the server's simulator thread.
struct MissionView {
  std::string method, scene;
  bool simulated = false;
  double time_s = 0.0;
  mpc::State state = mpc::State::Zero();
  int segment = 0, segments = 0, photos = 0;
  double coverage_gp_pct = 0.0, coverage_feasible_pct = 0.0, coverage_mesh_pct = 0.0;
  double score = 0.0, solve_time_s = 0.0;
  std::string solve_status;
  std::vector<geometry::Vec3> predicted;
  bool done = false;
  std::string end;
  std::vector<std::pair<double, geometry::CameraPose>> photo_poses;
  uint64_t triangles_version = 0;
  std::vector<char> triangle_states;  // v1::TriangleState per triangle
  std::vector<mission::InfeasibleTriangle> infeasible;
  std::vector<std::pair<double, double>> timeline;  // (time, coverage of M_gp) every 0.5 s
  std::vector<geometry::Ellipsoid> known_obstacles, truth_obstacles;
  // Sensed missions: the executive's last range scan, every k-th return so that at most
  // kViewScanPoints remain (a viewer draws it, it need not be whole).
  int64_t scan_index = -1;
  geometry::Vec3 scan_origin = geometry::Vec3::Zero();
  std::vector<geometry::Vec3> scan;
};
inline constexpr size_t kViewScanPoints = 4096;

// The coverage part of a view, from the executive; coverage, score and triangle states are
// recomputed (and the version moves) only when a photo or an infeasible declaration may have
// changed them.
void Refresh(const mission::Executive& e, MissionView* v);

// A view after one control step at time t from state x, with the step's events.
void Observe(const mission::Executive& e, double t, const mpc::State& x,
             const mission::Command& cmd, const std::vector<mission::Event>& events,
             MissionView* v);

// A mission's view from its log alone (an earlier run of the server); the triangle states
// only with its plan (List needs none).
void ViewFromLog(const mission::LoggedMission& m, const planner::Plan* plan, MissionView* v);

}  // namespace insp::service
