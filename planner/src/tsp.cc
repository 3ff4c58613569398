#include "insp/planner/tsp.h"

#include <algorithm>
#include <array>
#include <limits>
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

void LocalSearch(const Eigen::MatrixXd& cost, std::vector<int>& tour) {
  for (int round = 0; round < 1000; ++round) {
    const bool a = TwoOpt(cost, tour);
    const bool b = OrOpt(cost, tour);
    if (!a && !b) break;
  }
}

}  // namespace

std::vector<int> SolveTsp(const Eigen::MatrixXd& cost) {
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
  // Iterated local search: a seeded double-bridge kick (a move 2-opt and Or-opt cannot undo
  // one step at a time), local search again, keep the better tour. Fewer kicks for big tours.
  std::mt19937 rng(12345);
  // (each local search is O(n²) per pass, so large tours get no kicks: 2000 nodes stay ~2 s).
  const int kicks = n < 8 || n > 150 ? 0 : 200;
  double best_cost = TourCost(cost, tour);
  for (int k = 0; k < kicks; ++k) {
    std::vector<int> cand = tour;
    std::uniform_int_distribution<int> pick(1, n - 1);
    std::array<int, 3> cut = {pick(rng), pick(rng), pick(rng)};
    std::sort(cut.begin(), cut.end());
    if (cut[0] == cut[1] || cut[1] == cut[2]) continue;
    // tour = A B C D with A = [0, c0), B = [c0, c1), C = [c1, c2), D = [c2, n) -> A C B D.
    std::vector<int> kicked(cand.begin(), cand.begin() + cut[0]);
    kicked.insert(kicked.end(), cand.begin() + cut[1], cand.begin() + cut[2]);
    kicked.insert(kicked.end(), cand.begin() + cut[0], cand.begin() + cut[1]);
    kicked.insert(kicked.end(), cand.begin() + cut[2], cand.end());
    LocalSearch(cost, kicked);
    const double c = TourCost(cost, kicked);
    if (c < best_cost - 1e-10) {
      best_cost = c;
      tour = std::move(kicked);
    }
  }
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
