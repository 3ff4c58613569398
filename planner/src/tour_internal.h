// The tour's graph and the tour-aware relocation of the chosen views (internal: not part of
// the API; planner.cc uses them, tour_test.cc tests them).
#pragma once

#include <vector>

#include <Eigen/Core>

#include "insp/geometry/world.h"
#include "insp/planner/planner.h"
#include "path_internal.h"

namespace insp::planner::internal {

/// Cost (8)–(11) of the straight edge a–b; `*blocked` says whether it is not free (the swept
/// sphere of radius r_edge touches the structure or a known obstacle).
double EdgeCost(const geometry::World& world, const PlannerOptions& o, const Vec3& a,
                const Vec3& b, double r_edge, bool* blocked);

/// The tour's nodes — home, then views — and their pair costs with the straight-edge test.
struct TourGraph {
  std::vector<Vec3> nodes;
  Eigen::MatrixXd cost;
  std::vector<char> blocked;  // [i · n + j], i < j
  bool Blocked(int a, int b) const;
};

/// The graph of `nodes` (every pair's edge tested, on `threads` threads).
TourGraph MakeTourGraph(const geometry::World& world, const PlannerOptions& o, double r_edge,
                        int threads, std::vector<Vec3> nodes);

/// Tour-aware relocation. The set cover chose its views without the tour: a view may move to
/// another candidate that sees every triangle it alone gives its needed views (`need[t]` views
/// of triangle t), where that costs less between its two neighbours on the tour; a view no
/// triangle needs any more is dropped where that does not cost more. Each pass follows the tour
/// once (kRelocationPasses at most). Every triangle keeps min(its views, its need) views: what
/// the views covered of what is needed stays covered.
///  - `position[c]`, `sets[c]`: candidate c's position and support (sorted triangle ids);
///  - `order`: the candidates of the tour after home, in its order; changed in place.
/// Returns whether anything moved or was dropped. Stops at `deadline` (what moved until then
/// is kept).
bool RelocateViews(const geometry::World& world, const PlannerOptions& o,
                   const std::vector<Vec3>& position, const std::vector<std::vector<int>>& sets,
                   const std::vector<int>& need, const Vec3& home, double r_edge,
                   Clock::time_point deadline, std::vector<int>* order);

}  // namespace insp::planner::internal
