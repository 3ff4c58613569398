// What viewers see of a mission (MissionView), from the executive as it flies or from the
// mission log.
#include "mission_view.h"

#include <algorithm>
#include <utility>

#include "insp/v1/mission.pb.h"

namespace insp::service {

void Refresh(const mission::Executive& e, MissionView* v) {
  v->segment = e.segment();
  v->segments = e.segments();
  // A sensed obstacle's refit changes a shape, not the count.
  const std::vector<geometry::Ellipsoid>& known = e.known_obstacles();
  if (!std::equal(known.begin(), known.end(), v->known_obstacles.begin(),
                  v->known_obstacles.end(),
                  [](const auto& a, const auto& b) { return a.SameShapeAs(b); }))
    v->known_obstacles = known;
  const geometry::RangeScan& scan = e.last_scan();
  if (scan.index != v->scan_index) {
    v->scan_index = scan.index;
    v->scan_origin = scan.origin;
    const size_t step = (scan.points.size() + kViewScanPoints - 1) / kViewScanPoints;
    v->scan.clear();
    for (size_t k = 0; k < scan.points.size(); k += std::max<size_t>(step, 1))
      v->scan.push_back(scan.points[k]);
  }
  if (v->triangles_version != 0 && e.photos() == v->photos &&
      e.infeasible().size() == v->infeasible.size())
    return;  // coverage and score move only with these (each sum is over every triangle)
  v->coverage_gp_pct = e.coverage_gp_pct();
  v->coverage_feasible_pct = e.coverage_feasible_pct();
  v->coverage_mesh_pct = e.coverage_mesh_pct();
  v->score = e.score();
  v->photos = e.photos();
  const std::vector<char>& covered = e.covered();
  std::vector<char> states(covered.size(), static_cast<char>(v1::UNOBSERVABLE));
  for (int t : e.plan().m_gp) states[static_cast<size_t>(t)] = static_cast<char>(v1::TO_DO);
  for (const mission::InfeasibleTriangle& f : e.infeasible())
    states[static_cast<size_t>(f.triangle)] = static_cast<char>(v1::INFEASIBLE);
  for (size_t t = 0; t < covered.size(); ++t)
    if (covered[t]) states[t] = static_cast<char>(v1::COVERED);
  v->triangle_states = std::move(states);
  v->infeasible = e.infeasible();
  ++v->triangles_version;
}

void Observe(const mission::Executive& e, double t, const mpc::State& x,
             const mission::Command& cmd, const std::vector<mission::Event>& events,
             MissionView* v) {
  Refresh(e, v);
  v->time_s = t;
  v->state = x;
  v->solve_time_s = cmd.solve.solve_time_s;
  v->solve_status = cmd.solve.message;
  v->predicted.clear();
  for (const mpc::State& p : e.predicted_states()) v->predicted.push_back(p.head<3>());
  for (const mission::Event& ev : events) {
    if (ev.type == mission::Event::Type::kPhoto && mission::PhotoTaken(ev))
      v->photo_poses.emplace_back(ev.time_s, ev.pose);
    if (ev.type == mission::Event::Type::kMissionDone) v->end = ev.detail;
  }
  constexpr double kSamplePeriod = 0.5;
  if (v->timeline.empty() || t >= v->timeline.back().first + kSamplePeriod || cmd.done)
    v->timeline.emplace_back(t, v->coverage_gp_pct);
  v->done = cmd.done;
}

void ViewFromLog(const mission::LoggedMission& m, const planner::Plan* plan, MissionView* v) {
  v->method = m.record.method;
  v->scene = m.record.scene;
  v->simulated = m.record.simulated;
  v->time_s = m.time_s;
  v->state.head<3>() = m.resume_position;
  v->segment = m.progress.segment;
  v->segments = m.record.segments;
  v->photos = m.progress.photos;
  v->coverage_gp_pct = m.totals.coverage_gp_pct;
  v->coverage_feasible_pct = m.totals.coverage_feasible_pct;
  v->coverage_mesh_pct = m.totals.coverage_mesh_pct;
  v->score = m.totals.score;
  v->done = m.done;
  v->end = m.done ? m.end : "interrupted";
  v->photo_poses = m.photos;
  v->infeasible = m.progress.infeasible;
  v->known_obstacles = m.progress.obstacles;
  if (!plan) return;
  std::vector<char> states(static_cast<size_t>(m.record.triangles),
                           static_cast<char>(v1::UNOBSERVABLE));
  for (int t : plan->m_gp)
    if (t >= 0 && t < m.record.triangles)
      states[static_cast<size_t>(t)] = static_cast<char>(v1::TO_DO);
  for (const mission::InfeasibleTriangle& f : m.progress.infeasible)
    states[static_cast<size_t>(f.triangle)] = static_cast<char>(v1::INFEASIBLE);
  for (int t : m.progress.covered) states[static_cast<size_t>(t)] = static_cast<char>(v1::COVERED);
  v->triangle_states = std::move(states);
  v->triangles_version = 1;
}

}  // namespace insp::service
