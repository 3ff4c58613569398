#include "insp/perception/obstacle_fit.h"

#include <gtest/gtest.h>

#include <random>

namespace insp::perception {
namespace {

using geometry::Vec3;

// brute force: p ⊕ ball(m) ⊂ E, checked on 200 directions of the ball's surface.
int CountBallOutside(const geometry::Ellipsoid& e, const Vec3& p, double m, std::mt19937_64* rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  int outside = 0;
  for (int k = 0; k < 200; ++k) {
    const Vec3 dir = Vec3(g(*rng), g(*rng), g(*rng)).normalized();
    if (e.Level(p + m * dir) > 1.0 + 1e-9) ++outside;
  }
  return outside;
}

TEST(ObstacleFit, DefaultOptionsAreValidAndBadOnesThrow) {
  std::string why;
  EXPECT_TRUE(ObstacleFitOptions{}.IsValid(&why)) << why;
  ObstacleFitOptions bad;
  bad.min_radius_m = 0.0;
  try {
    FitObstacleEllipsoid({Vec3::Zero()}, bad);
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "obstacle fit options: min_radius_m must be finite and > 0");
  }
  EXPECT_THROW(FitObstacleEllipsoid({}), std::invalid_argument);
  EXPECT_THROW(FitObstacleEllipsoid({Vec3(0, std::nan(""), 0)}), std::invalid_argument);
}

// hand-worked: one point is thickened along all three axes to the octahedron of radius
// min_radius, whose MVEE is the ball of that radius; inflation adds the margin exactly.
TEST(ObstacleFit, OnePointIsABallOfMinRadius) {
  ObstacleFitOptions o;
  o.min_radius_m = 0.2;
  o.inflation_m = 0.1;
  o.mvee.tolerance = 1e-9;
  const ObstacleFit fit = FitObstacleEllipsoid({Vec3(1, 2, 3)}, o);
  EXPECT_NEAR((fit.core.centre - Vec3(1, 2, 3)).norm(), 0.0, 1e-9);
  EXPECT_NEAR((fit.core.radii - Vec3::Constant(0.2)).norm(), 0.0, 1e-7);
  EXPECT_NEAR((fit.inflated.radii - Vec3::Constant(0.3)).norm(), 0.0, 1e-7);
}

TEST(ObstacleFit, AFlatPatchBecomesASlabThatEnclosesItWithTheMargin) {
  std::vector<Vec3> patch;
  for (int i = 0; i <= 20; ++i)
    for (int j = 0; j <= 10; ++j) patch.emplace_back(0.1 * i, 4.0 + 0.1 * j, 1.5);  // 2 × 1 m
  ObstacleFitOptions o;
  const ObstacleFit fit = FitObstacleEllipsoid(patch, o);
  EXPECT_GE(fit.core.radii.minCoeff(), o.min_radius_m - 1e-12);
  std::mt19937_64 rng(6);
  int compared = 0, outside = 0;
  for (const Vec3& p : patch) {
    EXPECT_LE(fit.core.Level(p), 1.0 + 1e-9);
    outside += CountBallOutside(fit.inflated, p, o.inflation_m, &rng);
    compared += 200;
  }
  EXPECT_EQ(outside, 0);
  EXPECT_EQ(compared, 231 * 200);
  // Not absurd: the slab is no thicker than the points forced it to be, give or take the MVEE
  // of a rectangle (its circumscribed ellipse has semi-axes √2 times the half sides).
  EXPECT_LT(fit.core.radii.maxCoeff(), 1.0 * std::sqrt(3.0));
}

TEST(ObstacleFit, ABlobIsEnclosedAndInflated) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g(0.0, 0.4);
  std::vector<Vec3> blob;
  for (int i = 0; i < 800; ++i) blob.emplace_back(3.0 + 2.0 * g(rng), g(rng), 1.0 + g(rng));
  ObstacleFitOptions o;
  o.inflation_m = 0.2;
  const ObstacleFit fit = FitObstacleEllipsoid(blob, o);
  EXPECT_NE(fit.termination, geometry::MveeResult::Termination::kDegenerate);
  int outside = 0;
  for (const Vec3& p : blob) {
    EXPECT_LE(fit.core.Level(p), 1.0 + 1e-9);
    outside += CountBallOutside(fit.inflated, p, o.inflation_m, &rng);
  }
  EXPECT_EQ(outside, 0);
}

}  // namespace
}  // namespace insp::perception
