// The tour's graph and the tour-aware relocation of the chosen views (internal: not part of
// the API; planner.cc uses them, tour_test.cc tests them).
#pragma once

#include <cstdint>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>

#include "insp/geometry/world.h"
#include "insp/planner/planner.h"
#include "path_internal.h"

namespace insp::planner::internal {

/// Cost (8)–(9) of the straight line a–b, w_distance·|a − b| + w_altitude·|Δz|: EdgeCost without
/// its collision term, and a lower bound of it.
double StraightCost(const PlannerOptions& o, const Vec3& a, const Vec3& b);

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

/// EdgeCost between candidates, each pair computed once: the relocation's passes and rounds ask
/// for the same edges again (a view whose neighbours did not change tests the same candidates).
class CandidateEdges {
 public:
  static constexpr int kHome = -1;
  /// `position[c]`: candidate c's position; kHome stands for `home`. The references are kept.
  CandidateEdges(const geometry::World& world, const PlannerOptions& o,
                 const std::vector<Vec3>& position, const Vec3& home, double r_edge);
  CandidateEdges(const geometry::World&, const PlannerOptions&, std::vector<Vec3>&&, const Vec3&,
                 double) = delete;  // the positions are kept by reference
  const Vec3& At(int c) const { return c == kHome ? home_ : position_[static_cast<size_t>(c)]; }
  const PlannerOptions& options() const { return o_; }
  /// EdgeCost(At(a), At(b)), computed the first time (a, b) is asked for in that order.
  double Cost(int a, int b);

 private:
  static constexpr int8_t kUnknown = -1;
  bool NodeFreeAt(int c);

  const geometry::World& world_;
  const PlannerOptions& o_;
  const std::vector<Vec3>& position_;
  Vec3 home_;
  double r_edge_;
  std::unordered_map<uint64_t, double> cost_;
  std::vector<int8_t> node_free_;  // [c + 1]: NodeFree at At(c), 1 or 0 (kUnknown: not yet)
};

/// Tour-aware relocation. The set cover chose its views without the tour: a view may move to
/// another candidate that sees every triangle it alone gives its needed views (`need[t]` views
/// of triangle t), where that costs less between its two neighbours on the tour; a view no
/// triangle needs any more is dropped where that does not cost more. Each pass follows the tour
/// once (kRelocationPasses at most). Every triangle keeps min(its views, its need) views: what
/// the views covered of what is needed stays covered.
///  - `edges`: the candidates' positions, home and their edge costs;
///  - `sets[c]`: candidate c's support (sorted triangle ids);
///  - `order`: the candidates of the tour after home, in its order; changed in place.
/// Returns whether anything moved or was dropped. Stops at `deadline` (what moved until then
/// is kept).
bool RelocateViews(CandidateEdges* edges, const std::vector<std::vector<int>>& sets,
                   const std::vector<int>& need, Clock::time_point deadline,
                   std::vector<int>* order);

}  // namespace insp::planner::internal
