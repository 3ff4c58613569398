#include "insp/perception/clustering.h"

#include <gtest/gtest.h>

#include <numeric>
#include <random>

namespace insp::perception {
namespace {

using geometry::Vec3;

// brute force: O(n²) flood fill over all pairs within the tolerance.
std::vector<std::vector<int>> BruteForceClusters(const std::vector<Vec3>& p, double tol) {
  const int n = static_cast<int>(p.size());
  std::vector<int> label(p.size(), -1);
  std::vector<std::vector<int>> out;
  for (int s = 0; s < n; ++s) {
    if (label[s] >= 0) continue;
    std::vector<int> stack = {s}, members;
    label[s] = static_cast<int>(out.size());
    while (!stack.empty()) {
      const int i = stack.back();
      stack.pop_back();
      members.push_back(i);
      for (int j = 0; j < n; ++j) {
        if (label[j] < 0 && (p[i] - p[j]).norm() <= tol) {
          label[j] = label[s];
          stack.push_back(j);
        }
      }
    }
    std::sort(members.begin(), members.end());
    out.push_back(members);
  }
  return out;
}

TEST(EuclideanClusters, TwoWellSeparatedBlobs) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0.0, 0.15);
  std::vector<Vec3> points;
  for (int i = 0; i < 400; ++i) {
    const Vec3 centre = i % 2 == 0 ? Vec3(0, 0, 1) : Vec3(5, 1, 1);  // 5.1 m apart
    points.push_back(centre + Vec3(g(rng), g(rng), g(rng)));
  }
  const auto clusters = EuclideanClusters(points, 0.5);
  ASSERT_EQ(clusters.size(), 2u);
  // by construction: the even indices are one blob, the odd the other.
  for (size_t c = 0; c < 2; ++c) {
    ASSERT_EQ(clusters[c].size(), 200u);
    for (int i : clusters[c]) EXPECT_EQ(i % 2, static_cast<int>(c));
  }
}

TEST(EuclideanClusters, ChainsAreOneClusterAndSmallClustersAreDropped) {
  std::vector<Vec3> points;
  for (int i = 0; i < 20; ++i) points.emplace_back(0.45 * i, 0.0, 0.0);  // steps of 0.45 m
  points.emplace_back(30.0, 0.0, 0.0);                                   // a lone outlier
  const auto all = EuclideanClusters(points, 0.5, 1);
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].size(), 20u);
  EXPECT_EQ(all[1], std::vector<int>{20});
  const auto big = EuclideanClusters(points, 0.5, 2);
  ASSERT_EQ(big.size(), 1u);
  EXPECT_EQ(big[0].size(), 20u);
  // hand-worked: with a tolerance below the 0.45 m step every point is its own cluster.
  EXPECT_EQ(EuclideanClusters(points, 0.44, 1).size(), 21u);
}

TEST(EuclideanClusters, MatchesBruteForceOnRandomPoints) {
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(0.0, 6.0);
  int compared = 0;
  for (int trial = 0; trial < 5; ++trial) {
    std::vector<Vec3> points;
    for (int i = 0; i < 600; ++i) points.emplace_back(u(rng), u(rng), 0.3 * u(rng));
    const auto want = BruteForceClusters(points, 0.3);
    const auto got = EuclideanClusters(points, 0.3, 1);
    ASSERT_EQ(got, want);
    compared += static_cast<int>(want.size());
  }
  EXPECT_GT(compared, 50);
}

TEST(EuclideanClusters, BadArgumentsThrow) {
  try {
    EuclideanClusters({Vec3::Zero()}, 0.0);
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "clustering tolerance 0.000000 must be finite and > 0");
  }
  EXPECT_THROW(EuclideanClusters({Vec3::Zero()}, 0.5, 0), std::invalid_argument);
  EXPECT_TRUE(EuclideanClusters({}, 0.5).empty());
}

}  // namespace
}  // namespace insp::perception
