// The global inspection planner (Appendix A, Airviewtour, and better): candidate viewpoints
// on a grid, exact support per gimbal orientation, lazy-greedy set cover, a TSP tour from and
// back to home with collision-free edges and detours, and one segment per viewpoint.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "insp/geometry/camera.h"
#include "insp/geometry/world.h"
#include "insp/planner/plan.h"

namespace insp::planner {

/// The size a big mesh is scored at, as a fraction of PlannerOptions::scoring_triangles.
inline constexpr double kScoringFraction = 0.4;

/// Where the candidate viewpoints come from.
enum class CandidateSampling {
  kSurface,  // the surface's patches, each seen along its normal at two stand-offs (default)
  kGrid,     // every node of the workspace grid at d_min..d_max from the mesh
};

struct PlannerOptions {
  geometry::FrustumCamera camera;              // 60° vertical FOV, 16:9, near 1 m, far 10 m
  double max_incidence = 60.0 * M_PI / 180.0;  // rad
  double d_min = 1.0;                          // m, candidate distance to the mesh
  double d_max = 6.0;                          // m
  CandidateSampling sampling = CandidateSampling::kSurface;
  double cell = 1.0;  // m: the surface patches' size, the candidate grid's spacing
  double yaw_min = 0.0, yaw_max = 2.0 * M_PI, yaw_step = M_PI / 6.0;        // rad
  double pitch_min = 0.0, pitch_max = M_PI / 2.0, pitch_step = M_PI / 6.0;  // rad, down > 0
  int min_views = 1;              // distinct views per triangle
  double drone_radius = 0.375;    // m
  double clearance_margin = 0.1;  // m added to the drone radius on edges
  double inward_pull = 0.02;      // coverage truth sample pull (coverage.h)
  double w_distance = 1.0, w_altitude = 1.0, w_collision = 1000.0;  // pair cost (8)-(11)
  std::optional<Vec3> home;  // default: a free point at the workspace edge
  /// Surface selection: only these triangles need views (empty = all). Combined with the box.
  std::vector<int> selection;
  std::optional<geometry::Box> selection_box;  // triangles whose centroid lies inside
  /// Multi-resolution: a selection of more triangles than this is scored on a simplification
  /// of the mesh (geometry::SimplifyByClustering to about kScoringFraction of this many
  /// selected triangles); the chosen views' supports, coverage and M_gp are then computed on the
  /// full mesh. 0: always the full mesh.
  int scoring_triangles = 100000;
  int threads = 0;                             // 0 = all hardware threads
  double time_budget_s = 600.0;                // the planner returns its best plan by then

  bool IsValid(std::string* why) const;
};

/// The options as a JSON object (angles in degrees, `_deg`; lengths in metres, `_m`): what a
/// plan records it was planned with. `threads` is left out (it does not change the plan).
std::string PlannerOptionsToJson(const PlannerOptions& options);
/// The inverse (absent keys keep their defaults); throws std::invalid_argument for bad JSON,
/// unknown keys or options that are not valid.
PlannerOptions PlannerOptionsFromJson(const std::string& json);

/// Progress of the long stages, for a progress bar: stage name and fraction done in [0, 1].
using Progress = std::function<void(const std::string& stage, double fraction)>;

/// One candidate view: position, gimbal angles and its exact support (frustum coverage truth).
struct CandidateView {
  Vec3 position;
  double yaw = 0.0, pitch = 0.0;
  std::vector<int> support;
};

/// Every candidate view with a non-empty support (at most a few distinct orientations per
/// position, the largest supports), and per triangle the furthest test some candidate passed:
/// 0 none in range, 1 in range, 2 within incidence, 3 framed by a gimbal orientation, 4 seen.
struct CandidateSet {
  std::vector<CandidateView> views;
  int positions = 0;
  std::vector<uint8_t> stage;
  bool complete = true;  // false when the time budget stopped the evaluation
};

/// Why a triangle whose furthest passed test is `stage` (< 4) has no view.
Unobservable ReasonForStage(uint8_t stage);

/// What planning `world` with `options` takes, estimated before any of it is done.
struct WorkEstimate {
  double grid_nodes = 0.0;       // the candidate and clearance grid over the workspace at `cell`
  // Grid sampling: the grid nodes at d_min..d_max from the mesh (counted on a sample); surface
  // sampling: the surface patches times the stand-offs (before the views aimed at triangles).
  double candidates = 0.0;
  double orientations = 0.0;     // gimbal yaw/pitch orientations per candidate
  double candidate_views = 0.0;  // candidates × orientations (+1 facing the patch): supports
  double memory_bytes = 0.0;     // at the peak: the grids, orientations and kept supports
};

/// The limits PlanInspection and EvaluateCandidates refuse beyond, up front, with
/// std::invalid_argument naming the option (cell, yaw_step, pitch_step) and the limit: work that
/// cannot finish (SPEC §6: a 1M-triangle plan in ≤ 8 GB) is not started.
inline constexpr double kMaxGridNodes = 1e8;       // ≈ 1.7 GB of grids
inline constexpr double kMaxCandidateViews = 1e9;  // supports to evaluate
inline constexpr double kMaxMemoryBytes = 8e9;
inline constexpr int kWorkSamples = 8000;  // points the estimate samples (all nodes when fewer)

/// Throws std::invalid_argument for bad options or an empty selection (not for the limits).
WorkEstimate EstimateWork(const geometry::World& world, const PlannerOptions& options);

/// The first half of PlanInspection: candidates and their supports for the selection.
CandidateSet EvaluateCandidates(const geometry::World& world, const PlannerOptions& options,
                                const Progress& progress = {});

/// Plans the inspection of `world` (its mesh and known obstacles). Throws
/// std::invalid_argument for bad options (naming the field), an empty selection or work beyond
/// the limits above (naming the option and the limit).
Plan PlanInspection(const geometry::World& world, const PlannerOptions& options,
                    const Progress& progress = {});

}  // namespace insp::planner
