#include "insp/planner/planner.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <map>
#include <mutex>
#include <queue>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "insp/geometry/coverage.h"
#include "insp/planner/set_cover.h"
#include "insp/planner/tsp.h"
#include "path_internal.h"

namespace insp::planner {

using internal::Clearance;
using internal::ClearanceGrid;
using internal::Clock;
using internal::Detour;
using internal::Grid;
using internal::MakeGrid;
using internal::ParallelFor;
using internal::PolylineLength;
using internal::SegmentFree;

using geometry::Box;
using geometry::Ellipsoid;
using geometry::MeshIndex;
using geometry::Triangle;
using geometry::World;

const char* ToString(Unobservable reason) {
  switch (reason) {
    case Unobservable::kNoCandidateInRange:
      return "no free-space candidate within the camera's near..far range";
    case Unobservable::kIncidence:
      return "every candidate in range is outside the incidence angle";
    case Unobservable::kGimbalLimits:
      return "no gimbal orientation within the limits frames it";
    case Unobservable::kOccluded:
      return "occluded by the mesh or a known obstacle from every framing candidate";
  }
  return "unknown";
}

Unobservable ReasonForStage(uint8_t stage) {
  return stage == 0   ? Unobservable::kNoCandidateInRange
         : stage == 1 ? Unobservable::kIncidence
         : stage == 2 ? Unobservable::kGimbalLimits
                      : Unobservable::kOccluded;
}

bool PlannerOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& text) {
    *why = text;
    return false;
  };
  if (!camera.IsValid(why)) return false;
  if (!(max_incidence > 0.0 && max_incidence < M_PI / 2))
    return fail("max_incidence must be in (0, 90) deg");
  if (!(std::isfinite(d_min) && d_min >= 0.0))
    return fail("d_min (" + std::to_string(d_min) + ") must be >= 0");
  if (!(std::isfinite(d_max) && d_max > d_min)) {
    return fail("d_min (" + std::to_string(d_min) + ") must be below d_max (" +
                std::to_string(d_max) + ")");
  }
  if (!(std::isfinite(cell) && cell > 0.0))
    return fail("cell (" + std::to_string(cell) + ") must be > 0");
  if (!(yaw_step > 0.0) || !(yaw_max >= yaw_min))
    return fail("yaw range/step: step must be > 0 and max >= min");
  if (!(pitch_step > 0.0) || !(pitch_max >= pitch_min) || pitch_min < -M_PI / 2 ||
      pitch_max > M_PI / 2) {
    return fail("pitch range/step: step > 0, -90 <= min <= max <= 90 deg");
  }
  if (min_views < 1) return fail("min_views (" + std::to_string(min_views) + ") must be >= 1");
  if (!(drone_radius > 0.0) || !(clearance_margin >= 0.0))
    return fail("drone_radius must be > 0, clearance_margin >= 0");
  if (d_min < drone_radius) {
    return fail("d_min (" + std::to_string(d_min) + ") must be at least drone_radius (" +
                std::to_string(drone_radius) + ")");
  }
  if (!(inward_pull > 0.0 && inward_pull < 1.0)) return fail("inward_pull must be in (0, 1)");
  if (!(w_distance >= 0.0 && w_altitude >= 0.0 && w_collision >= 0.0))
    return fail("pair cost weights must be >= 0");
  if (home && !geometry::IsFinite(*home)) return fail("home is not finite");
  if (threads < 0) return fail("threads must be >= 0");
  if (!(time_budget_s > 0.0)) return fail("time_budget_s must be > 0");
  return true;
}

namespace {

// Gimbal orientations of the options' yaw/pitch grid, counted as Orientations() makes them
// (arithmetic: a tiny step must be refused before the list is built).
double OrientationCount(const PlannerOptions& o) {
  const double n_yaw = std::max(1.0, std::floor((o.yaw_max - o.yaw_min) / o.yaw_step + 1e-9));
  const bool full_circle = o.yaw_max - o.yaw_min >= 2.0 * M_PI - 1e-9;
  const double yaws = full_circle ? n_yaw : n_yaw + 1;
  const double pitches = std::floor((o.pitch_max - o.pitch_min) / o.pitch_step + 1e-9) + 1;
  const double last = o.pitch_min + (pitches - 1) * o.pitch_step;
  const bool down = std::abs(last - M_PI / 2) < 1e-9;  // straight down: one yaw
  return down ? (pitches - 1) * yaws + 1 : pitches * yaws;
}

struct Orientation {
  double yaw, pitch;
  geometry::Mat3 rotation;  // columns forward, left, up
};

std::vector<Orientation> Orientations(const PlannerOptions& o) {
  std::vector<Orientation> out;
  const int n_yaw =
      std::max(1, static_cast<int>(std::floor((o.yaw_max - o.yaw_min) / o.yaw_step + 1e-9)));
  const bool full_circle = o.yaw_max - o.yaw_min >= 2.0 * M_PI - 1e-9;
  const int yaws = full_circle ? n_yaw : n_yaw + 1;
  for (double pitch = o.pitch_min; pitch <= o.pitch_max + 1e-9; pitch += o.pitch_step) {
    for (int k = 0; k < yaws; ++k) {
      const double yaw = o.yaw_min + k * o.yaw_step;
      out.push_back({yaw, pitch, geometry::RotationFromRollPitchYaw(0.0, pitch, yaw)});
      if (std::abs(pitch - M_PI / 2) < 1e-9) break;  // straight down: yaw only turns the image
    }
  }
  return out;
}

// What a candidate position contributes: its best orientations' supports, and how far each
// triangle got through the tests (for the reasons of unobservable triangles).
struct CandidateResult {
  std::vector<std::pair<int, std::vector<int>>> views;  // (orientation, support)
};

constexpr int kMaxViewsPerPosition = 6;

// The candidate evaluation on a precomputed clearance grid (shared with the detour search).
CandidateSet Evaluate(const World& world, const PlannerOptions& options,
                      const std::vector<int>& selection, const Grid& grid,
                      const std::vector<float>& clearance, int threads, Clock::time_point deadline,
                      const Progress& progress) {
  const auto report = [&](const std::string& stage_name, double f) {
    if (progress) progress(stage_name, f);
  };
  const geometry::TriangleMesh& mesh = *world.mesh;
  const MeshIndex& index = *world.index;
  const int n_tri = mesh.num_triangles();
  CandidateSet out;
  // Candidate positions: grid points in free space at d_min..d_max from the mesh.
  std::vector<Vec3> positions;
  for (int i = 0; i < grid.size(); ++i) {
    const Vec3 p = grid.Point(i);
    const double d = index.ObstacleDistance(p);
    if (d < options.d_min || d > options.d_max) continue;
    if (clearance[static_cast<size_t>(i)] <= options.drone_radius) continue;
    positions.push_back(p);
  }
  out.positions = static_cast<int>(positions.size());

  // Support of every (position, orientation): exact coverage truth of the frustum camera.
  const std::vector<Orientation> orientations = Orientations(options);
  std::vector<double> reach(static_cast<size_t>(n_tri));
  for (int t = 0; t < n_tri; ++t) {
    const Triangle& tri = mesh.triangle(t);
    reach[static_cast<size_t>(t)] =
        std::max({(tri.a - tri.centroid).norm(), (tri.b - tri.centroid).norm(),
                  (tri.c - tri.centroid).norm()});
  }
  const double tan_v = std::tan(0.5 * options.camera.vertical_fov);
  const double tan_h = options.camera.aspect * tan_v;
  std::vector<CandidateResult> results(positions.size());
  std::vector<uint8_t>& stage = out.stage;
  stage.assign(static_cast<size_t>(n_tri), 0);
  std::mutex stage_mutex;
  std::atomic<int> done{0};
  const bool finished =
      ParallelFor(static_cast<int>(positions.size()), threads, deadline, [&](int pi) {
        const Vec3& p = positions[static_cast<size_t>(pi)];
        std::vector<std::vector<int>> support(orientations.size());
        std::vector<std::pair<int, uint8_t>> local_stage;
        for (int t : selection) {
          const Triangle& tri = mesh.triangle(t);
          const double dc = (tri.centroid - p).norm();
          if (dc > options.camera.far + reach[static_cast<size_t>(t)]) continue;
          const std::array<const Vec3*, 3> v = {&tri.a, &tri.b, &tri.c};
          bool in_range = true;
          for (const Vec3* q : v) {
            const double d = (*q - p).norm();
            in_range = in_range && d >= options.camera.near && d <= options.camera.far;
          }
          if (!in_range) continue;
          uint8_t s = 1;
          if (geometry::WithinIncidence(tri, p, options.max_incidence)) {
            s = 2;
            std::vector<int> framing;
            for (size_t o = 0; o < orientations.size(); ++o) {
              const geometry::Mat3& r = orientations[o].rotation;
              bool inside = true;
              for (const Vec3* q : v) {
                const Vec3 l = r.transpose() * (*q - p);
                inside = inside && l.x() >= options.camera.near && l.x() <= options.camera.far &&
                         std::abs(l.y()) <= l.x() * tan_h && std::abs(l.z()) <= l.x() * tan_v;
              }
              if (inside) framing.push_back(static_cast<int>(o));
            }
            if (!framing.empty()) {
              s = 3;
              if (geometry::TriangleVisible(index, world.obstacles, t, p, options.inward_pull)) {
                s = 4;
                for (int o : framing) support[static_cast<size_t>(o)].push_back(t);
              }
            }
          }
          local_stage.push_back({t, s});
        }
        // Keep the orientations with the largest supports (distinct ones).
        std::vector<int> order(orientations.size());
        for (size_t o = 0; o < order.size(); ++o) order[o] = static_cast<int>(o);
        std::stable_sort(order.begin(), order.end(), [&](int x, int y) {
          return support[static_cast<size_t>(x)].size() > support[static_cast<size_t>(y)].size();
        });
        CandidateResult& kept_views = results[static_cast<size_t>(pi)];
        for (int o : order) {
          auto& s = support[static_cast<size_t>(o)];
          if (s.empty() || static_cast<int>(kept_views.views.size()) >= kMaxViewsPerPosition) break;
          bool duplicate = false;
          for (const auto& kept : kept_views.views) duplicate = duplicate || kept.second == s;
          if (!duplicate) kept_views.views.push_back({o, std::move(s)});
        }
        {
          std::lock_guard<std::mutex> lock(stage_mutex);
          for (const auto& [t, s] : local_stage) {
            uint8_t& dst = stage[static_cast<size_t>(t)];
            dst = std::max(dst, s);
          }
        }
        const int k = ++done;
        if (k % 64 == 0)
          report("support", static_cast<double>(k) / static_cast<double>(positions.size()));
      });
  report("support", 1.0);

  for (size_t pi = 0; pi < results.size(); ++pi) {
    for (auto& [o, s] : results[pi].views) {
      const Orientation& orientation = orientations[static_cast<size_t>(o)];
      out.views.push_back({positions[pi], orientation.yaw, orientation.pitch, std::move(s)});
    }
  }
  out.complete = finished;
  return out;
}

int ThreadCount(const PlannerOptions& o) {
  return o.threads > 0 ? o.threads
                       : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

std::vector<int> Selection(const geometry::TriangleMesh& mesh, const PlannerOptions& options) {
  const int n_tri = mesh.num_triangles();
  std::vector<char> selected(static_cast<size_t>(n_tri), options.selection.empty() ? 1 : 0);
  for (int id : options.selection) {
    if (id < 0 || id >= n_tri) {
      throw std::invalid_argument("selection: triangle " + std::to_string(id) +
                                  " is not in the mesh (" + std::to_string(n_tri) + " triangles)");
    }
    selected[static_cast<size_t>(id)] = 1;
  }
  if (options.selection_box) {
    for (int t = 0; t < n_tri; ++t) {
      if (!options.selection_box->Contains(mesh.triangle(t).centroid))
        selected[static_cast<size_t>(t)] = 0;
    }
  }
  std::vector<int> out;
  for (int t = 0; t < n_tri; ++t) {
    if (selected[static_cast<size_t>(t)]) out.push_back(t);
  }
  if (out.empty()) throw std::invalid_argument("selection: no triangle is selected");
  return out;
}

}  // namespace

WorkEstimate EstimateWork(const World& world, const PlannerOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("planner options: " + why);
  const std::vector<int> selection = Selection(*world.mesh, options);
  WorkEstimate w;
  const Box& box = world.workspace;
  w.grid_nodes = internal::GridNodes(box, options.cell);
  w.orientations = OrientationCount(options);
  if (w.grid_nodes <= kMaxGridNodes) {
    // Candidates: the grid nodes at d_min..d_max from the mesh with the drone's clearance,
    // counted on every node of a small grid, else on a regular sample of the workspace.
    const Grid grid = MakeGrid(box, options.cell);
    const bool exact = grid.size() <= kWorkSamples;
    const int side = static_cast<int>(std::cbrt(static_cast<double>(kWorkSamples)));
    const int samples = exact ? grid.size() : side * side * side;
    int in_shell = 0;
    for (int i = 0; i < samples; ++i) {
      const Vec3 at(i % side + 0.5, (i / side) % side + 0.5, i / (side * side) + 0.5);
      const Vec3 p = exact ? grid.Point(i) : Vec3(box.min + box.Size().cwiseProduct(at / side));
      const double d = world.index->ObstacleDistance(p);
      if (d < options.d_min || d > options.d_max) continue;
      if (std::min(Clearance(world, p), p.z() - world.ground_z) <= options.drone_radius) continue;
      ++in_shell;  // the planner's test of a candidate position
    }
    w.candidates = w.grid_nodes * in_shell / samples;
  } else {
    w.candidates = w.grid_nodes;  // an upper bound; the grid is refused anyway
  }
  w.candidate_views = w.candidates * w.orientations;
  // Memory at the peak (bytes): per grid node the clearance (float) and a detour search's cost,
  // parent and goal mark; the orientation list and a support list per orientation per thread;
  // per candidate its position and result and up to kMaxViewsPerPosition kept views, each a
  // CandidateView and a support of about the selected triangles in the frustum's footprint at
  // the middle distance (its area times their density), held twice (the views and the set
  // cover's index).
  double selected_area = 0.0;
  for (int t : selection) selected_area += world.mesh->triangle(t).area;
  const double d = 0.5 * (options.d_min + options.d_max);
  const double height = 2.0 * d * std::tan(0.5 * options.camera.vertical_fov);
  const double footprint = height * height * options.camera.aspect;
  const double n_sel = static_cast<double>(selection.size());
  const double support =
      selected_area > 0.0 ? std::min(n_sel, n_sel * footprint / selected_area) : n_sel;
  const double views = std::min(static_cast<double>(kMaxViewsPerPosition), w.orientations);
  w.memory_bytes =
      w.grid_nodes * (sizeof(float) + sizeof(double) + sizeof(int) + 1) +
      w.orientations * (sizeof(Orientation) + ThreadCount(options) * sizeof(std::vector<int>)) +
      w.candidates * (sizeof(Vec3) + sizeof(CandidateResult) +
                      views * (sizeof(CandidateView) + sizeof(std::vector<int>) +
                               2.0 * sizeof(int) * support));
  return w;
}

namespace {

// Refuses, before any of it is done, work that cannot finish (see planner.h).
void CheckWork(const World& world, const PlannerOptions& options) {
  internal::CheckGrid(world.workspace, options.cell);
  const WorkEstimate w = EstimateWork(world, options);
  std::ostringstream s;
  s << std::setprecision(3);
  if (w.candidate_views > kMaxCandidateViews) {
    s << "cell (" << options.cell << " m) and the gimbal grid (yaw_step " << options.yaw_step
      << " rad, pitch_step " << options.pitch_step << " rad: " << w.orientations
      << " orientations) make about " << w.candidates << " candidates x " << w.orientations << " = "
      << w.candidate_views << " candidate views, above the limit of " << kMaxCandidateViews
      << ": use a larger cell or coarser gimbal steps";
    throw std::invalid_argument(s.str());
  }
  if (w.memory_bytes > kMaxMemoryBytes) {
    s << "cell (" << options.cell << " m) with " << w.orientations
      << " gimbal orientations would need about " << w.memory_bytes / 1e9
      << " GB for the candidates, above the limit of " << kMaxMemoryBytes / 1e9
      << " GB: use a larger cell or coarser gimbal steps";
    throw std::invalid_argument(s.str());
  }
}

}  // namespace

CandidateSet EvaluateCandidates(const World& world, const PlannerOptions& options,
                                const Progress& progress) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("planner options: " + why);
  CheckWork(world, options);
  const int threads = ThreadCount(options);
  const Grid grid = MakeGrid(world.workspace, options.cell);
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                           std::chrono::duration<double>(options.time_budget_s));
  return Evaluate(world, options, Selection(*world.mesh, options), grid,
                  ClearanceGrid(world, grid, threads), threads, deadline, progress);
}

Plan PlanInspection(const World& world, const PlannerOptions& options, const Progress& progress) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("planner options: " + why);
  CheckWork(world, options);
  const auto start = Clock::now();
  const auto deadline = start + std::chrono::duration_cast<Clock::duration>(
                                    std::chrono::duration<double>(options.time_budget_s));
  const auto report = [&](const std::string& stage, double f) {
    if (progress) progress(stage, f);
  };
  const int threads = options.threads > 0
                          ? options.threads
                          : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  const geometry::TriangleMesh& mesh = *world.mesh;
  const int n_tri = mesh.num_triangles();

  Plan plan;
  plan.scene = world.name;
  plan.options_json = PlannerOptionsToJson(options);
  plan.selection = Selection(mesh, options);

  const Grid grid = MakeGrid(world.workspace, options.cell);
  const std::vector<float> clearance = ClearanceGrid(world, grid, threads);
  report("candidates", 1.0);
  CandidateSet candidates =
      Evaluate(world, options, plan.selection, grid, clearance, threads, deadline, progress);
  const bool finished = candidates.complete;
  const std::vector<uint8_t>& stage = candidates.stage;
  plan.candidates = candidates.positions;
  plan.candidate_views = static_cast<int>(candidates.views.size());
  std::vector<std::vector<int>> sets;
  sets.reserve(candidates.views.size());
  for (CandidateView& v : candidates.views) sets.push_back(std::move(v.support));
  std::vector<int> need(static_cast<size_t>(n_tri), 0);
  for (int t : plan.selection) need[static_cast<size_t>(t)] = options.min_views;
  const std::vector<int> chosen = RemoveRedundant(sets, LazyGreedyCover(sets, need), need);
  report("selection", 1.0);

  std::vector<int> views_of(static_cast<size_t>(n_tri), 0);
  std::vector<Viewpoint> selected_views;
  for (int s : chosen) {
    Viewpoint v;
    v.position = candidates.views[static_cast<size_t>(s)].position;
    v.yaw = candidates.views[static_cast<size_t>(s)].yaw;
    v.pitch = candidates.views[static_cast<size_t>(s)].pitch;
    v.support = sets[static_cast<size_t>(s)];
    v.triangles = v.support;  // m_k: everything this view sees of the selection (§4-2)
    for (int t : v.support) ++views_of[static_cast<size_t>(t)];
    selected_views.push_back(std::move(v));
  }
  double mesh_area_seen = 0.0, selection_area = 0.0, selection_area_seen = 0.0;
  for (int t = 0; t < n_tri; ++t) {
    if (views_of[static_cast<size_t>(t)] > 0) {
      plan.m_gp.push_back(t);
      mesh_area_seen += mesh.triangle(t).area;
    }
  }
  for (int t : plan.selection) {
    selection_area += mesh.triangle(t).area;
    if (views_of[static_cast<size_t>(t)] > 0) {
      selection_area_seen += mesh.triangle(t).area;
    } else {
      plan.unobservable.push_back({t, ReasonForStage(stage[static_cast<size_t>(t)])});
    }
  }
  plan.coverage_mesh_pct = 100.0 * mesh_area_seen / mesh.surface_area();
  plan.coverage_selection_pct = 100.0 * selection_area_seen / selection_area;

  // Home: the requested point, or the free grid point nearest the middle of the workspace's
  // west edge at 1.5 m.
  const double r_edge = options.drone_radius + options.clearance_margin;
  if (options.home) {
    plan.home = *options.home;
    if (Clearance(world, plan.home) <= options.drone_radius ||
        plan.home.z() - options.drone_radius < world.ground_z) {
      throw std::invalid_argument("home " + geometry::ToString(plan.home) +
                                  " is not in free space");
    }
  } else {
    const Vec3 wanted(world.workspace.min.x() + options.cell, world.workspace.Centre().y(),
                      world.ground_z + 1.5);
    double best = geometry::kInfinity;
    for (int i = 0; i < grid.size(); ++i) {
      if (clearance[static_cast<size_t>(i)] <= r_edge + options.cell) continue;
      const double d = (grid.Point(i) - wanted).norm();
      if (d < best) best = d, plan.home = grid.Point(i);
    }
    if (!(best < geometry::kInfinity))
      throw std::invalid_argument("no free point for home in the workspace");
  }

  // Pair costs (8)–(11) with the straight-edge collision test.
  const int n = static_cast<int>(selected_views.size()) + 1;
  auto node = [&](int k) {
    return k == 0 ? plan.home : selected_views[static_cast<size_t>(k - 1)].position;
  };
  Eigen::MatrixXd cost = Eigen::MatrixXd::Zero(n, n);
  std::vector<char> blocked(static_cast<size_t>(n) * static_cast<size_t>(n), 0);
  ParallelFor(n, threads, Clock::time_point::max(), [&](int i) {
    for (int j = i + 1; j < n; ++j) {
      const Vec3 a = node(i), b = node(j);
      const bool free = SegmentFree(world, a, b, r_edge);
      const double c = options.w_distance * (a - b).norm() +
                       options.w_altitude * std::abs(a.z() - b.z()) +
                       (free ? 0.0 : options.w_collision);
      cost(i, j) = cost(j, i) = c;
      blocked[static_cast<size_t>(i) * n + static_cast<size_t>(j)] = free ? 0 : 1;
    }
  });
  report("edges", 1.0);
  const std::vector<int> tour = SolveTsp(cost);
  report("tour", 1.0);

  // Viewpoints in tour order; edges with detours where the straight line is blocked.
  for (size_t k = 1; k < tour.size(); ++k) {
    plan.viewpoints.push_back(selected_views[static_cast<size_t>(tour[k] - 1)]);
  }
  plan.all_edges_collision_free = true;
  for (size_t k = 0; k < tour.size(); ++k) {
    const int a = tour[k], b = tour[(k + 1) % tour.size()];
    Edge e;
    e.from = static_cast<int>(k) - 1;
    e.to = k + 1 < tour.size() ? static_cast<int>(k) : -1;
    const int lo = std::min(a, b), hi = std::max(a, b);
    if (blocked[static_cast<size_t>(lo) * n + static_cast<size_t>(hi)]) {
      e.detour = true;
      e.path = Detour(world, grid, clearance, node(a), node(b), r_edge);
    }
    if (e.path.empty()) e.path = {node(a), node(b)};
    e.collision_free = true;
    for (size_t s = 1; s < e.path.size(); ++s) {
      e.collision_free =
          e.collision_free && SegmentFree(world, e.path[s - 1], e.path[s], options.drone_radius);
    }
    e.length_m = PolylineLength(e.path);
    plan.tour_length_m += e.length_m;
    plan.tour_cost += options.w_distance * e.length_m +
                      options.w_altitude * std::abs(node(a).z() - node(b).z()) +
                      (e.collision_free ? 0.0 : options.w_collision);
    plan.all_edges_collision_free = plan.all_edges_collision_free && e.collision_free;
    plan.edges.push_back(std::move(e));
    report("detours", static_cast<double>(k + 1) / static_cast<double>(tour.size()));
  }
  plan.time_budget_hit = !finished;
  plan.planning_time_s = std::chrono::duration<double>(Clock::now() - start).count();
  return plan;
}

}  // namespace insp::planner
