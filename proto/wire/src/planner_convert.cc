#include "insp/wire/planner_convert.h"

#include <stdexcept>
#include <string>

#include "insp/wire/convert.h"

namespace insp::wire {

planner::PlannerOptions FromProto(const v1::PlannerOptions& m) {
  planner::PlannerOptions o;
  if (m.has_vertical_fov_rad()) o.camera.vertical_fov = m.vertical_fov_rad();
  if (m.has_aspect()) o.camera.aspect = m.aspect();
  if (m.has_near_m()) o.camera.near = m.near_m();
  if (m.has_far_m()) o.camera.far = m.far_m();
  if (m.has_max_incidence_rad()) o.max_incidence = m.max_incidence_rad();
  if (m.has_d_min_m()) o.d_min = m.d_min_m();
  if (m.has_d_max_m()) o.d_max = m.d_max_m();
  if (m.has_cell_m()) o.cell = m.cell_m();
  if (m.has_yaw_min_rad()) o.yaw_min = m.yaw_min_rad();
  if (m.has_yaw_max_rad()) o.yaw_max = m.yaw_max_rad();
  if (m.has_yaw_step_rad()) o.yaw_step = m.yaw_step_rad();
  if (m.has_pitch_min_rad()) o.pitch_min = m.pitch_min_rad();
  if (m.has_pitch_max_rad()) o.pitch_max = m.pitch_max_rad();
  if (m.has_pitch_step_rad()) o.pitch_step = m.pitch_step_rad();
  if (m.has_min_views()) o.min_views = m.min_views();
  if (m.has_scoring_triangles()) o.scoring_triangles = m.scoring_triangles();
  if (m.has_drone_radius_m()) o.drone_radius = m.drone_radius_m();
  if (m.has_clearance_margin_m()) o.clearance_margin = m.clearance_margin_m();
  if (m.has_inward_pull()) o.inward_pull = m.inward_pull();
  if (m.has_w_distance()) o.w_distance = m.w_distance();
  if (m.has_w_altitude()) o.w_altitude = m.w_altitude();
  if (m.has_w_collision()) o.w_collision = m.w_collision();
  if (m.has_home()) o.home = FromProto(m.home(), "planner options: home");
  o.selection.assign(m.selection().begin(), m.selection().end());
  if (m.has_selection_box_min() != m.has_selection_box_max())
    throw std::invalid_argument(
        "planner options: selection_box_min and selection_box_max go together");
  if (m.has_selection_box_min()) {
    o.selection_box = geometry::Box{FromProto(m.selection_box_min(), "selection_box_min"),
                                    FromProto(m.selection_box_max(), "selection_box_max")};
  }
  if (m.has_threads()) o.threads = m.threads();
  if (m.has_time_budget_s()) o.time_budget_s = m.time_budget_s();
  switch (m.candidates()) {
    case v1::CANDIDATES_DEFAULT:
      break;
    case v1::CANDIDATES_SURFACE:
      o.sampling = planner::CandidateSampling::kSurface;
      break;
    case v1::CANDIDATES_GRID:
      o.sampling = planner::CandidateSampling::kGrid;
      break;
    default:
      throw std::invalid_argument("planner options: candidates " +
                                  std::to_string(static_cast<int>(m.candidates())) +
                                  " is not a CandidateSampling");
  }
  // Every number finite (IsValid's comparisons let some infinities through).
  for (const double v :
       {o.camera.vertical_fov, o.camera.aspect, o.camera.near, o.camera.far, o.yaw_min, o.yaw_max,
        o.yaw_step, o.pitch_min, o.pitch_max, o.pitch_step, o.drone_radius, o.clearance_margin,
        o.w_distance, o.w_altitude, o.w_collision, o.time_budget_s}) {
    if (!std::isfinite(v)) throw std::invalid_argument("planner options: a value is not finite");
  }
  std::string why;
  if (!o.IsValid(&why)) throw std::invalid_argument("planner options: " + why);
  return o;
}

void ToProto(const planner::PlannerOptions& o, v1::PlannerOptions* m) {
  m->set_vertical_fov_rad(o.camera.vertical_fov);
  m->set_aspect(o.camera.aspect);
  m->set_near_m(o.camera.near);
  m->set_far_m(o.camera.far);
  m->set_max_incidence_rad(o.max_incidence);
  m->set_d_min_m(o.d_min);
  m->set_d_max_m(o.d_max);
  m->set_cell_m(o.cell);
  m->set_yaw_min_rad(o.yaw_min);
  m->set_yaw_max_rad(o.yaw_max);
  m->set_yaw_step_rad(o.yaw_step);
  m->set_pitch_min_rad(o.pitch_min);
  m->set_pitch_max_rad(o.pitch_max);
  m->set_pitch_step_rad(o.pitch_step);
  m->set_min_views(o.min_views);
  m->set_scoring_triangles(o.scoring_triangles);
  m->set_drone_radius_m(o.drone_radius);
  m->set_clearance_margin_m(o.clearance_margin);
  m->set_inward_pull(o.inward_pull);
  m->set_w_distance(o.w_distance);
  m->set_w_altitude(o.w_altitude);
  m->set_w_collision(o.w_collision);
  if (o.home) ToProto(*o.home, m->mutable_home());
  for (int t : o.selection) m->add_selection(t);
  if (o.selection_box) {
    ToProto(o.selection_box->min, m->mutable_selection_box_min());
    ToProto(o.selection_box->max, m->mutable_selection_box_max());
  }
  m->set_threads(o.threads);
  m->set_time_budget_s(o.time_budget_s);
  m->set_candidates(o.sampling == planner::CandidateSampling::kGrid ? v1::CANDIDATES_GRID
                                                                     : v1::CANDIDATES_SURFACE);
}

}  // namespace insp::wire
