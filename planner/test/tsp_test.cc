#include "insp/planner/tsp.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>

namespace insp::planner {
namespace {

Eigen::MatrixXd RandomEuclidean(int n, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.0, 100.0);
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i < n; ++i) p.emplace_back(u(rng), u(rng), 0.3 * u(rng));
  Eigen::MatrixXd c(n, n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) c(i, j) = (p[i] - p[j]).norm() + std::abs(p[i].z() - p[j].z());
  }
  return c;
}

bool IsTour(const std::vector<int>& t, int n) {
  std::vector<int> s = t;
  std::sort(s.begin(), s.end());
  std::vector<int> all(static_cast<size_t>(n));
  std::iota(all.begin(), all.end(), 0);
  return !t.empty() && t[0] == 0 && s == all;
}

TEST(Tsp, HeldKarpMatchesEnumeration) {
  std::mt19937 rng(1);
  for (int trial = 0; trial < 10; ++trial) {
    const int n = 4 + trial % 5;  // 4..8
    const Eigen::MatrixXd c = RandomEuclidean(n, rng);
    std::vector<int> perm(static_cast<size_t>(n - 1));
    std::iota(perm.begin(), perm.end(), 1);
    double best = 1e300;
    do {
      std::vector<int> t = {0};
      t.insert(t.end(), perm.begin(), perm.end());
      best = std::min(best, TourCost(c, t));
    } while (std::next_permutation(perm.begin(), perm.end()));
    const std::vector<int> exact = SolveTspExact(c);
    EXPECT_TRUE(IsTour(exact, n));
    EXPECT_NEAR(TourCost(c, exact), best, 1e-9);
  }
}

TEST(Tsp, HeuristicWithinTwoPercentOfOptimumUpToTwelveNodes) {
  std::mt19937 rng(2);
  double worst = 0.0;
  for (int trial = 0; trial < 60; ++trial) {
    const int n = 5 + trial % 8;  // 5..12
    const Eigen::MatrixXd c = RandomEuclidean(n, rng);
    const std::vector<int> h = SolveTsp(c);
    ASSERT_TRUE(IsTour(h, n));
    const double gap = TourCost(c, h) / TourCost(c, SolveTspExact(c)) - 1.0;
    worst = std::max(worst, gap);
  }
  EXPECT_LE(worst, 0.02) << "worst gap " << worst;
}

TEST(Tsp, TwoThousandNodesGiveAValidTourBetterThanNearestNeighbour) {
  std::mt19937 rng(3);
  const int n = 2000;
  const Eigen::MatrixXd c = RandomEuclidean(n, rng);
  const std::vector<int> t = SolveTsp(c);
  ASSERT_TRUE(IsTour(t, n));
  // Reference: the nearest-neighbour tour from node 0, built here independently.
  std::vector<int> nn = {0};
  std::vector<bool> used(n, false);
  used[0] = true;
  for (int k = 1; k < n; ++k) {
    int best = -1;
    for (int j = 0; j < n; ++j) {
      if (!used[j] && (best < 0 || c(nn.back(), j) < c(nn.back(), best))) best = j;
    }
    used[best] = true;
    nn.push_back(best);
  }
  // Local search removes the long closing jumps of nearest neighbour: typically 10–20 % shorter.
  EXPECT_LT(TourCost(c, t), 0.95 * TourCost(c, nn));
}

}  // namespace
}  // namespace insp::planner
