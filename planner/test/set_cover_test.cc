#include "insp/planner/set_cover.h"

#include <gtest/gtest.h>

#include <random>

namespace insp::planner {
namespace {

// Plain greedy (no laziness, each set at most once, ties to the lower index): the reference
// the lazy version must reproduce.
std::vector<int> NaiveGreedy(const std::vector<std::vector<int>>& sets, std::vector<int> need) {
  std::vector<int> chosen;
  std::vector<bool> used(sets.size(), false);
  for (;;) {
    int best = -1, best_gain = 0;
    for (int s = 0; s < static_cast<int>(sets.size()); ++s) {
      if (used[static_cast<size_t>(s)]) continue;
      int g = 0;
      for (int e : sets[static_cast<size_t>(s)]) g += need[static_cast<size_t>(e)] > 0;
      if (g > best_gain) best = s, best_gain = g;
    }
    if (best < 0) return chosen;
    chosen.push_back(best);
    used[static_cast<size_t>(best)] = true;
    for (int e : sets[static_cast<size_t>(best)])
      need[static_cast<size_t>(e)] = std::max(0, need[static_cast<size_t>(e)] - 1);
  }
}

// Exact minimum cover (min_views 1) by enumerating subsets.
int ExactCoverSize(const std::vector<std::vector<int>>& sets, int n) {
  std::vector<bool> coverable(static_cast<size_t>(n), false);
  for (const auto& s : sets)
    for (int e : s) coverable[static_cast<size_t>(e)] = true;
  const int m = static_cast<int>(sets.size());
  int best = m;
  for (int mask = 0; mask < (1 << m); ++mask) {
    std::vector<bool> hit(static_cast<size_t>(n), false);
    for (int s = 0; s < m; ++s) {
      if (mask >> s & 1)
        for (int e : sets[static_cast<size_t>(s)]) hit[static_cast<size_t>(e)] = true;
    }
    bool ok = true;
    for (int e = 0; e < n; ++e)
      ok = ok && (hit[static_cast<size_t>(e)] || !coverable[static_cast<size_t>(e)]);
    if (ok) best = std::min(best, __builtin_popcount(static_cast<unsigned>(mask)));
  }
  return best;
}

std::vector<std::vector<int>> RandomSets(std::mt19937& rng, int m, int n) {
  std::vector<std::vector<int>> sets(static_cast<size_t>(m));
  for (auto& s : sets) {
    for (int e = 0; e < n; ++e)
      if (rng() % 4 == 0) s.push_back(e);
  }
  return sets;
}

TEST(LazyGreedy, SameChoicesAsPlainGreedy) {
  std::mt19937 rng(4);
  for (int trial = 0; trial < 50; ++trial) {
    const auto sets = RandomSets(rng, 40, 60);
    const std::vector<int> need(60, 1 + trial % 3);
    EXPECT_EQ(LazyGreedyCover(sets, need), NaiveGreedy(sets, need)) << trial;
  }
}

TEST(LazyGreedy, CoversEveryCoverableElementWithTheRequiredViews) {
  std::mt19937 rng(5);
  const auto sets = RandomSets(rng, 50, 80);
  const std::vector<int> chosen = LazyGreedyCover(sets, std::vector<int>(80, 2));
  std::vector<int> have(80, 0), avail(80, 0);
  for (const auto& s : sets)
    for (int e : s) ++avail[static_cast<size_t>(e)];
  for (int c : chosen)
    for (int e : sets[static_cast<size_t>(c)]) ++have[static_cast<size_t>(e)];
  for (int e = 0; e < 80; ++e)
    EXPECT_GE(have[static_cast<size_t>(e)], std::min(2, avail[static_cast<size_t>(e)]));
}

TEST(RemoveRedundant, KeepsTheCoverAndNeverGrowsIt) {
  std::mt19937 rng(7);
  int removed = 0;
  for (int trial = 0; trial < 30; ++trial) {
    const auto sets = RandomSets(rng, 40, 60);
    const std::vector<int> need(60, 1 + trial % 2);
    const std::vector<int> greedy = LazyGreedyCover(sets, need);
    const std::vector<int> pruned = RemoveRedundant(sets, greedy, need);
    EXPECT_LE(pruned.size(), greedy.size());
    removed += static_cast<int>(greedy.size() - pruned.size());
    // Same coverage count per element, capped at the need.
    std::vector<int> a(60, 0), b(60, 0);
    for (int s : greedy)
      for (int e : sets[static_cast<size_t>(s)]) ++a[static_cast<size_t>(e)];
    for (int s : pruned)
      for (int e : sets[static_cast<size_t>(s)]) ++b[static_cast<size_t>(e)];
    for (int e = 0; e < 60; ++e) EXPECT_GE(b[e], std::min(a[e], need[e])) << "element " << e;
    // A set covering nothing extra is always dropped.
    std::vector<std::vector<int>> with_dup = sets;
    with_dup.push_back(sets[static_cast<size_t>(greedy[0])]);
    std::vector<int> chosen = greedy;
    chosen.push_back(static_cast<int>(with_dup.size()) - 1);
    EXPECT_EQ(RemoveRedundant(with_dup, chosen, std::vector<int>(60, 1)).size(),
              RemoveRedundant(sets, greedy, std::vector<int>(60, 1)).size());
  }
  RecordProperty("removed", std::to_string(removed));
}

TEST(LazyGreedy, GapToTheExactCoverIsSmallAndWithinTheLogBound) {
  std::mt19937 rng(6);
  int greedy_total = 0, exact_total = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const auto sets = RandomSets(rng, 14, 30);
    const int greedy = static_cast<int>(LazyGreedyCover(sets, std::vector<int>(30, 1)).size());
    const int exact = ExactCoverSize(sets, 30);
    EXPECT_GE(greedy, exact);
    EXPECT_LE(greedy, exact * (1.0 + std::log(30.0)));  // H(n) bound of greedy set cover
    greedy_total += greedy;
    exact_total += exact;
  }
  RecordProperty("greedy_over_exact", std::to_string(double(greedy_total) / exact_total));
  EXPECT_LE(greedy_total, 1.3 * exact_total);
}

}  // namespace
}  // namespace insp::planner
