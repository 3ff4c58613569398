#include "insp/planner/tsp.h"

#include <algorithm>
#include <array>
#include <limits>
#include <optional>
#include <random>
#include <stdexcept>

namespace insp::planner {

double TourCost(const Eigen::MatrixXd& cost, const std::vector<int>& tour) {
  double c = 0.0;
  for (size_t i = 0; i < tour.size(); ++i) c += cost(tour[i], tour[(i + 1) % tour.size()]);
  return c;
}

namespace {

// 2-opt: reverse tour[i..j] when that shortens the tour; node 0 stays first.
bool TwoOpt(const Eigen::MatrixXd& c, std::vector<int>& t) {
  const int n = static_cast<int>(t.size());
  bool improved = false;
  for (int i = 1; i < n - 1; ++i) {
    for (int j = i + 1; j < n; ++j) {
      const int a = t[static_cast<size_t>(i - 1)], b = t[static_cast<size_t>(i)];
      const int d = t[static_cast<size_t>(j)], e = t[static_cast<size_t>((j + 1) % n)];
      const double delta = c(a, d) + c(b, e) - c(a, b) - c(d, e);
      if (delta < -1e-10) {
        std::reverse(t.begin() + i, t.begin() + j + 1);
        improved = true;
      }
    }
  }
  return improved;
}

// Or-opt: move a run of 1–3 nodes (either direction) to the best other place.
bool OrOpt(const Eigen::MatrixXd& c, std::vector<int>& t) {
  const int n = static_cast<int>(t.size());
  bool improved = false;
  for (int len = 1; len <= 3; ++len) {
    for (int i = 1; i + len <= n; ++i) {
      const int prev = t[static_cast<size_t>(i - 1)];
      const int first = t[static_cast<size_t>(i)], last = t[static_cast<size_t>(i + len - 1)];
      const int next = t[static_cast<size_t>((i + len) % n)];
      const double removed = c(prev, first) + c(last, next) - c(prev, next);
      double best = -1e-10;
      int best_pos = -1;
      bool best_rev = false;
      for (int j = 0; j < n; ++j) {  // insert between t[j] and t[j+1], outside the run
        if (j >= i - 1 && j < i + len) continue;
        const int u = t[static_cast<size_t>(j)], v = t[static_cast<size_t>((j + 1) % n)];
        const double fwd = c(u, first) + c(last, v) - c(u, v) - removed;
        const double rev = c(u, last) + c(first, v) - c(u, v) - removed;
        if (fwd < best) best = fwd, best_pos = j, best_rev = false;
        if (rev < best) best = rev, best_pos = j, best_rev = true;
      }
      if (best_pos < 0) continue;
      std::vector<int> run(t.begin() + i, t.begin() + i + len);
      if (best_rev) std::reverse(run.begin(), run.end());
      std::vector<int> rest;
      rest.reserve(static_cast<size_t>(n));
      for (int k = 0; k < n; ++k) {
        if (k < i || k >= i + len) rest.push_back(t[static_cast<size_t>(k)]);
      }
      const int after = t[static_cast<size_t>(best_pos)];
      const auto at = std::find(rest.begin(), rest.end(), after) + 1;
      rest.insert(at, run.begin(), run.end());
      t = rest;
      improved = true;
    }
  }
  return improved;
}

// The same two moves restricted to each node's kNeighbours cheapest partners (a tour's good
// edges are almost always among them), with the node positions kept: a pass costs O(n k), not
// O(n²), which is what lets the kicks below reach tours of hundreds of nodes.
constexpr int kNeighbours = 8;
constexpr int kKicks = 3000;
constexpr int kKickSpan = 60;

class NeighbourSearch {
 public:
  explicit NeighbourSearch(const Eigen::MatrixXd& c) : c_(c), n_(static_cast<int>(c.rows())) {
    near_.resize(static_cast<size_t>(n_));
    for (int a = 0; a < n_; ++a) {
      std::vector<int>& list = near_[static_cast<size_t>(a)];
      for (int b = 0; b < n_; ++b)
        if (b != a) list.push_back(b);
      const int k = std::min(kNeighbours, n_ - 1);
      std::partial_sort(list.begin(), list.begin() + k, list.end(),
                        [&](int x, int y) { return c(a, x) < c(a, y); });
      list.resize(static_cast<size_t>(k));
      list.shrink_to_fit();  // k, not n - 1, per node
    }
  }

  /// Improves `t` by the moves at the nodes of `active` (don't-look bits: a node is looked at
  /// again only when a move changed one of its edges) until none shortens it.
  void Improve(std::vector<int>& t, std::vector<int> active) const {
    std::vector<int> pos(static_cast<size_t>(n_));
    for (int i = 0; i < n_; ++i) pos[static_cast<size_t>(t[static_cast<size_t>(i)])] = i;
    const auto at = [&](int i) { return t[static_cast<size_t>((i % n_ + n_) % n_)]; };
    std::vector<char> queued(static_cast<size_t>(n_), 0);
    std::vector<int> queue;
    const auto wake = [&](int node) {
      if (!queued[static_cast<size_t>(node)]) {
        queued[static_cast<size_t>(node)] = 1;
        queue.push_back(node);
      }
    };
    for (int node : active) wake(node);
    const auto reindex = [&](int lo, int hi) {
      for (int k = lo; k <= hi; ++k) pos[static_cast<size_t>(t[static_cast<size_t>(k)])] = k;
    };
    // 2-opt on the tour edge leaving position i, with a near partner x of its tail a.
    const auto two_opt = [&](int i) {
      const int a = at(i), b = at(i + 1);
      for (int x : near_[static_cast<size_t>(a)]) {
        if (c_(a, x) >= c_(a, b) - 1e-10) break;
        const int j = pos[static_cast<size_t>(x)];
        const int y = at(j + 1);
        if (x == b || y == a) continue;
        if (c_(a, x) + c_(b, y) - c_(a, b) - c_(x, y) >= -1e-10) continue;
        // Reverse the part between the two edges that does not hold position 0.
        const int lo = std::min(i, j) + 1, hi = std::max(i, j);
        std::reverse(t.begin() + lo, t.begin() + hi + 1);
        reindex(lo, hi);
        for (int node : {a, b, x, y}) wake(node);
        return true;
      }
      return false;
    };
    // Or-opt of the run of `len` nodes from position i, next to a near partner of its ends.
    const auto or_opt = [&](int i, int len) {
      if (i < 1 || i + len > n_) return false;
      const int prev = at(i - 1), first = at(i), last = at(i + len - 1), next = at(i + len);
      const double removed = c_(prev, first) + c_(last, next) - c_(prev, next);
      double best = -1e-10;
      int best_u = -1;
      bool best_rev = false;
      for (int end : {first, last}) {
        for (int w : near_[static_cast<size_t>(end)]) {
          const int pw = pos[static_cast<size_t>(w)];
          if (pw >= i && pw < i + len) continue;
          for (int u : {w, at(pw - 1)}) {  // between w and its successor, or before w
            const int pu = pos[static_cast<size_t>(u)];
            if (pu >= i - 1 && pu < i + len) continue;
            const int v = at(pu + 1);
            const double fwd = c_(u, first) + c_(last, v) - c_(u, v) - removed;
            const double rev = c_(u, last) + c_(first, v) - c_(u, v) - removed;
            if (fwd < best) best = fwd, best_u = u, best_rev = false;
            if (rev < best) best = rev, best_u = u, best_rev = true;
          }
        }
      }
      if (best_u < 0) return false;
      const int v = at(pos[static_cast<size_t>(best_u)] + 1);
      std::vector<int> run(t.begin() + i, t.begin() + i + len);
      if (best_rev) std::reverse(run.begin(), run.end());
      t.erase(t.begin() + i, t.begin() + i + len);
      const auto after = std::find(t.begin(), t.end(), best_u) + 1;
      t.insert(after, run.begin(), run.end());
      reindex(0, n_ - 1);
      for (int node : {prev, first, last, next, best_u, v}) wake(node);
      return true;
    };
    for (size_t q = 0; q < queue.size(); ++q) {
      const int a = queue[q];
      queued[static_cast<size_t>(a)] = 0;
      bool moved = false;
      for (int tries = 0; tries < 2 && !moved; ++tries) {
        const int i = pos[static_cast<size_t>(a)];
        moved = two_opt(i) || two_opt(i - 1 < 0 ? n_ - 1 : i - 1);
        for (int len = 1; len <= 3 && !moved; ++len)
          moved = or_opt(i, len) || or_opt(i - len + 1, len);
      }
      if (moved) wake(a);
      if (q > 64 * static_cast<size_t>(n_)) break;  // (a bound: each move shortens the tour)
    }
  }

 private:
  const Eigen::MatrixXd& c_;
  int n_;
  std::vector<std::vector<int>> near_;
};

void LocalSearch(const Eigen::MatrixXd& cost, std::vector<int>& tour) {
  for (int round = 0; round < 1000; ++round) {
    const bool a = TwoOpt(cost, tour);
    const bool b = OrOpt(cost, tour);
    if (!a && !b) break;
  }
}

}  // namespace

std::vector<int> SolveTsp(const Eigen::MatrixXd& cost, int kicks) {
  const int n = static_cast<int>(cost.rows());
  if (n != cost.cols()) throw std::invalid_argument("TSP cost matrix must be square");
  if (n <= 3) {
    std::vector<int> t(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) t[static_cast<size_t>(i)] = i;
    return t;
  }
  // Nearest neighbour from home.
  std::vector<int> tour = {0};
  std::vector<bool> used(static_cast<size_t>(n), false);
  used[0] = true;
  for (int k = 1; k < n; ++k) {
    const int last = tour.back();
    int best = -1;
    for (int j = 0; j < n; ++j) {
      if (!used[static_cast<size_t>(j)] && (best < 0 || cost(last, j) < cost(last, best))) best = j;
    }
    used[static_cast<size_t>(best)] = true;
    tour.push_back(best);
  }
  LocalSearch(cost, tour);
  // Iterated local search: a seeded local double-bridge kick (a move 2-opt and Or-opt cannot
  // undo one step at a time), the neighbour-list search from the kick's edges, keep the better
  // tour. (insp-bench-planner, the aircraft's 325 nodes: 728.9 m without kicks; 705.6 m with 50
  // kicks of the full search, +0.25 s; 698.4 m with these 3,000, +0.15 s; 6,000 or a span of 30
  // within 0.05 %.)
  std::mt19937 rng(12345);
  if (kicks < 0) kicks = n <= 1000 ? kKicks : 0;
  if (n < 8) kicks = 0;
  // The neighbour lists only when there are kicks (they take O(n^2) time to make).
  const std::optional<NeighbourSearch> search =
      kicks > 0 ? std::optional<NeighbourSearch>(std::in_place, cost) : std::nullopt;
  double best_cost = TourCost(cost, tour);
  for (int k = 0; k < kicks; ++k) {
    const std::vector<int>& cand = tour;
    // A local double bridge: three cuts within kKickSpan positions of each other (moves of far
    // parts of the tour are nearly always undone or worse).
    const int span = std::min(kKickSpan, n - 2);
    std::uniform_int_distribution<int> start(1, n - 2), step(1, std::max(1, span / 2));
    std::array<int, 3> cut;
    cut[0] = start(rng);
    cut[1] = cut[0] + step(rng);
    cut[2] = cut[1] + step(rng);
    if (cut[2] >= n) continue;
    // tour = A B C D with A = [0, c0), B = [c0, c1), C = [c1, c2), D = [c2, n) -> A C B D.
    std::vector<int> kicked(cand.begin(), cand.begin() + cut[0]);
    kicked.insert(kicked.end(), cand.begin() + cut[1], cand.begin() + cut[2]);
    kicked.insert(kicked.end(), cand.begin() + cut[0], cand.begin() + cut[1]);
    kicked.insert(kicked.end(), cand.begin() + cut[2], cand.end());
    // The nodes at the four edges the kick made.
    std::vector<int> ends;
    for (int c : {cut[0], cut[1], cut[2]})
      for (int d : {c - 1, c}) ends.push_back(cand[static_cast<size_t>(d)]);
    ends.push_back(cand.back());
    search->Improve(kicked, ends);
    const double c = TourCost(cost, kicked);
    if (c < best_cost - 1e-10) {
      best_cost = c;
      tour = std::move(kicked);
    }
  }
  LocalSearch(cost, tour);  // the full neighbourhoods once more
  return tour;
}

std::vector<int> SolveTspExact(const Eigen::MatrixXd& cost) {
  const int n = static_cast<int>(cost.rows());
  if (n > 16) throw std::invalid_argument("Held-Karp is limited to 16 nodes");
  if (n <= 2) return n == 2 ? std::vector<int>{0, 1} : std::vector<int>{0};
  const int m = n - 1;  // nodes 1..n-1 as bits 0..m-1
  const size_t full = size_t{1} << m;
  std::vector<double> dp(full * static_cast<size_t>(m), std::numeric_limits<double>::infinity());
  std::vector<int> parent(full * static_cast<size_t>(m), -1);
  for (int j = 0; j < m; ++j)
    dp[(size_t{1} << j) * static_cast<size_t>(m) + static_cast<size_t>(j)] = cost(0, j + 1);
  for (size_t s = 1; s < full; ++s) {
    for (int j = 0; j < m; ++j) {
      if (!(s >> j & 1)) continue;
      const double here = dp[s * static_cast<size_t>(m) + static_cast<size_t>(j)];
      if (!(here < std::numeric_limits<double>::infinity())) continue;
      for (int k = 0; k < m; ++k) {
        if (s >> k & 1) continue;
        const size_t t = s | (size_t{1} << k);
        const double v = here + cost(j + 1, k + 1);
        if (v < dp[t * static_cast<size_t>(m) + static_cast<size_t>(k)]) {
          dp[t * static_cast<size_t>(m) + static_cast<size_t>(k)] = v;
          parent[t * static_cast<size_t>(m) + static_cast<size_t>(k)] = j;
        }
      }
    }
  }
  int last = 0;
  double best = std::numeric_limits<double>::infinity();
  for (int j = 0; j < m; ++j) {
    const double v =
        dp[(full - 1) * static_cast<size_t>(m) + static_cast<size_t>(j)] + cost(j + 1, 0);
    if (v < best) best = v, last = j;
  }
  std::vector<int> rev;
  size_t s = full - 1;
  for (int j = last; j >= 0;) {
    rev.push_back(j + 1);
    const int p = parent[s * static_cast<size_t>(m) + static_cast<size_t>(j)];
    s &= ~(size_t{1} << j);
    j = p;
  }
  std::vector<int> tour = {0};
  tour.insert(tour.end(), rev.rbegin(), rev.rend());
  return tour;
}

}  // namespace insp::planner
