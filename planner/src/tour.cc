#include "tour_internal.h"

#include <algorithm>
#include <cmath>
#include <utility>


namespace insp::planner::internal {

using geometry::World;

namespace {

constexpr int kRelocationPasses = 3;
// Per view: the candidates seeing its triangles whose edges are tested, the cheapest by the
// straight-line bound first.
constexpr int kRelocationEdgeTests = 16;

// For each triangle of interest, the candidates that see it (increasing): the sets inverted, in
// one array (the aircraft: 12M set entries, of which those of its triangles seen by one chosen
// view are a tenth).
class SeenBy {
 public:
  SeenBy(const std::vector<std::vector<int>>& sets, const std::vector<char>& of_interest)
      : of_interest_(of_interest), first_(of_interest.size() + 1, 0) {
    for (const std::vector<int>& s : sets)
      for (int t : s) first_[static_cast<size_t>(t) + 1] += of_interest_[static_cast<size_t>(t)];
    for (size_t t = 1; t < first_.size(); ++t) first_[t] += first_[t - 1];
    candidates_.resize(first_.back());
    std::vector<size_t> next(first_.begin(), first_.end() - 1);
    for (size_t c = 0; c < sets.size(); ++c)
      for (int t : sets[c])
        if (of_interest_[static_cast<size_t>(t)])
          candidates_[next[static_cast<size_t>(t)]++] = static_cast<int>(c);
  }
  bool Has(int t) const { return of_interest_[static_cast<size_t>(t)]; }
  size_t Count(int t) const {
    return first_[static_cast<size_t>(t) + 1] - first_[static_cast<size_t>(t)];
  }
  const int* Begin(int t) const { return candidates_.data() + first_[static_cast<size_t>(t)]; }
  const int* End(int t) const { return candidates_.data() + first_[static_cast<size_t>(t) + 1]; }

 private:
  std::vector<char> of_interest_;
  std::vector<size_t> first_;
  std::vector<int> candidates_;
};

}  // namespace

double StraightCost(const PlannerOptions& o, const Vec3& a, const Vec3& b) {
  return o.w_distance * (a - b).norm() + o.w_altitude * std::abs(a.z() - b.z());
}

namespace {

double CostOf(const PlannerOptions& o, const Vec3& a, const Vec3& b, bool free) {
  return StraightCost(o, a, b) + (free ? 0.0 : o.w_collision);
}

}  // namespace

double EdgeCost(const World& world, const PlannerOptions& o, const Vec3& a, const Vec3& b,
                double r_edge, bool* blocked) {
  const bool free = SegmentFree(world, a, b, r_edge);
  *blocked = !free;
  return CostOf(o, a, b, free);
}

bool TourGraph::Blocked(int a, int b) const {
  const size_t n = nodes.size();
  return blocked[static_cast<size_t>(std::min(a, b)) * n + static_cast<size_t>(std::max(a, b))];
}

TourGraph MakeTourGraph(const World& world, const PlannerOptions& o, double r_edge, int threads,
                        std::vector<Vec3> nodes) {
  TourGraph g;
  const int n = static_cast<int>(nodes.size());
  g.nodes = std::move(nodes);
  g.cost = Eigen::MatrixXd::Zero(n, n);
  g.blocked.assign(static_cast<size_t>(n) * static_cast<size_t>(n), 0);
  // SegmentFree's end tests once per node, not at each of its n − 1 edges.
  std::vector<char> node_free(static_cast<size_t>(n));
  ParallelFor(n, threads, Clock::time_point::max(), [&](int i) {
    node_free[static_cast<size_t>(i)] = NodeFree(world, g.nodes[static_cast<size_t>(i)], r_edge);
  });
  ParallelFor(n, threads, Clock::time_point::max(), [&](int i) {
    const Vec3& a = g.nodes[static_cast<size_t>(i)];
    for (int j = i + 1; j < n; ++j) {
      const Vec3& b = g.nodes[static_cast<size_t>(j)];
      const bool free = node_free[static_cast<size_t>(i)] && node_free[static_cast<size_t>(j)] &&
                        SweepFree(world, a, b, r_edge);
      g.cost(i, j) = g.cost(j, i) = CostOf(o, a, b, free);
      g.blocked[static_cast<size_t>(i) * n + static_cast<size_t>(j)] = free ? 0 : 1;
    }
  });
  return g;
}

CandidateEdges::CandidateEdges(const World& world, const PlannerOptions& o,
                               const std::vector<Vec3>& position, const Vec3& home, double r_edge)
    : world_(world),
      o_(o),
      position_(position),
      home_(home),
      r_edge_(r_edge),
      node_free_(position.size() + 1, kUnknown) {}

bool CandidateEdges::NodeFreeAt(int c) {
  int8_t& known = node_free_[static_cast<size_t>(c + 1)];
  if (known == kUnknown) known = NodeFree(world_, At(c), r_edge_) ? 1 : 0;
  return known == 1;
}

double CandidateEdges::Cost(int a, int b) {
  // The ordered pair: the sweep's test is not bit-for-bit symmetric (the capsule's pose, the
  // ellipsoids' line search), and the relocation asks for each edge in the tour's direction.
  const uint64_t key = (static_cast<uint64_t>(static_cast<uint32_t>(a + 1)) << 32) |
                       static_cast<uint32_t>(b + 1);
  const auto [it, fresh] = cost_.try_emplace(key, 0.0);
  if (fresh) {
    // SegmentFree, its end tests once per candidate.
    const bool free = NodeFreeAt(a) && NodeFreeAt(b) && SweepFree(world_, At(a), At(b), r_edge_);
    it->second = CostOf(o_, At(a), At(b), free);
  }
  return it->second;
}

bool RelocateViews(CandidateEdges* edges, const std::vector<std::vector<int>>& sets,
                   const std::vector<int>& need, Clock::time_point deadline,
                   std::vector<int>* order) {
  const PlannerOptions& o = edges->options();
  std::vector<int> views_of(need.size(), 0);
  std::vector<char> taken(sets.size(), 0);
  for (int c : *order) {
    taken[static_cast<size_t>(c)] = 1;
    for (int t : sets[static_cast<size_t>(c)]) ++views_of[static_cast<size_t>(t)];
  }
  const auto id = [&](int k) {  // the candidate at tour place k (−1 and order.size(): home)
    return k < 0 || k >= static_cast<int>(order->size()) ? CandidateEdges::kHome
                                                         : (*order)[static_cast<size_t>(k)];
  };
  const auto lower_bound = [&](const Vec3& a, const Vec3& p, const Vec3& b) {
    return StraightCost(o, a, p) + StraightCost(o, p, b);
  };
  // The candidates seeing each triangle that only its views give it its need (those a `unique`
  // below holds, but for the few a drop or a move makes so on the way: a view whose `unique`
  // has none of these waits for the next call).
  std::vector<char> needed(need.size(), 0);
  for (size_t t = 0; t < need.size(); ++t)
    needed[t] = views_of[t] > 0 && views_of[t] <= need[t] ? 1 : 0;
  const SeenBy seen_by(sets, needed);
  bool changed = false;
  std::vector<int> unique;
  std::vector<std::pair<double, int>> cheaper;
  for (int pass = 0; pass < kRelocationPasses; ++pass) {
    bool moved = false;
    // edge[k]: from place k − 1 to place k (edge[size]: back home).
    std::vector<double> edge(order->size() + 1);
    for (size_t k = 0; k < edge.size(); ++k)
      edge[k] = edges->Cost(id(static_cast<int>(k) - 1), id(static_cast<int>(k)));
    for (int k = 0; k < static_cast<int>(order->size()); ++k) {
      if (Clock::now() > deadline) return changed || moved;
      const int view = (*order)[static_cast<size_t>(k)];
      const int before = id(k - 1), after = id(k + 1);
      const Vec3 &a = edges->At(before), &b = edges->At(after);
      const double now = edge[static_cast<size_t>(k)] + edge[static_cast<size_t>(k) + 1];
      unique.clear();
      for (int t : sets[static_cast<size_t>(view)])
        if (views_of[static_cast<size_t>(t)] <= need[static_cast<size_t>(t)]) unique.push_back(t);
      if (unique.empty()) {
        const double direct = edges->Cost(before, after);
        if (direct > now + 1e-9) continue;
        for (int t : sets[static_cast<size_t>(view)]) --views_of[static_cast<size_t>(t)];
        taken[static_cast<size_t>(view)] = 0;
        order->erase(order->begin() + k);
        edge[static_cast<size_t>(k)] = direct;
        edge.erase(edge.begin() + k + 1);
        --k;
        moved = true;
        continue;
      }
      // The candidates that see every triangle of `unique` and could cost less, the cheapest
      // first: among those that see its triangle seen by the fewest.
      int rarest = -1;
      for (int t : unique)
        if (seen_by.Has(t) && (rarest < 0 || seen_by.Count(t) < seen_by.Count(rarest))) rarest = t;
      if (rarest < 0) continue;
      cheaper.clear();
      for (const int* it = seen_by.Begin(rarest); it != seen_by.End(rarest); ++it) {
        const size_t c = static_cast<size_t>(*it);
        if (taken[c]) continue;
        const double bound = lower_bound(a, edges->At(static_cast<int>(c)), b);
        if (!(bound < now - 1e-9)) continue;
        const std::vector<int>& s = sets[c];
        if (std::all_of(unique.begin(), unique.end(),
                        [&](int t) { return std::binary_search(s.begin(), s.end(), t); }))
          cheaper.push_back({bound, static_cast<int>(c)});
      }
      std::sort(cheaper.begin(), cheaper.end());
      int edge_tests = 0;
      for (const auto& [bound, c] : cheaper) {
        if (++edge_tests > kRelocationEdgeTests) break;
        const Vec3& p = edges->At(c);
        const double in = edges->Cost(before, c);
        const double rest = bound - lower_bound(a, p, p);  // p → b at best
        if (in + rest >= now - 1e-9) continue;
        const double out = edges->Cost(c, after);
        if (in + out >= now - 1e-9) continue;
        for (int t : sets[static_cast<size_t>(view)]) --views_of[static_cast<size_t>(t)];
        for (int t : sets[static_cast<size_t>(c)]) ++views_of[static_cast<size_t>(t)];
        taken[static_cast<size_t>(view)] = 0;
        taken[static_cast<size_t>(c)] = 1;
        (*order)[static_cast<size_t>(k)] = c;
        edge[static_cast<size_t>(k)] = in;
        edge[static_cast<size_t>(k) + 1] = out;
        moved = true;
        break;
      }
    }
    changed = changed || moved;
    if (!moved) break;
  }
  return changed;
}

}  // namespace insp::planner::internal
