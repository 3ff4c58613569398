#include "insp/geometry/observability.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace insp::geometry {
namespace {

Triangle MakeTriangle(const Vec3& a, const Vec3& b, const Vec3& c) {
  const TriangleMesh mesh({a, b, c}, {Face{0, 1, 2}});
  return mesh.triangle(0);
}

// Points t of the triangle on a barycentric grid (vertices and edges included).
std::vector<Vec3> SampleTriangle(const Triangle& t, int n) {
  std::vector<Vec3> samples;
  for (int i = 0; i <= n; ++i) {
    for (int j = 0; j <= n - i; ++j) {
      const double u = static_cast<double>(i) / n, v = static_cast<double>(j) / n;
      samples.push_back(t.a + u * (t.b - t.a) + v * (t.c - t.a));
    }
  }
  return samples;
}

// Brute force of §1-3-2 at every sample point: height in (d_min, d_max) and the 3-D
// incidence angle between P − t and n at most δ. Returns the smallest slack (rad or m).
double StrictSlack(const Triangle& tri, const std::vector<Vec3>& samples, const Vec3& p,
                   const ObservabilityOptions& o) {
  const double h = (p - tri.a).dot(tri.normal);
  double slack = std::min(h - o.d_min, o.d_max - h);
  for (const Vec3& t : samples) {
    const Vec3 d = p - t;
    const double angle = std::acos(std::clamp(d.normalized().dot(tri.normal), -1.0, 1.0));
    slack = std::min(slack, o.max_incidence - angle);
  }
  return slack;
}

// Brute force of what the six planes of (4-7) bound: for each edge, the incidence angle
// measured in the plane spanned by n and the edge's in-plane normal, at every sample point.
double PlanarSlack(const Triangle& tri, const std::vector<Vec3>& samples, const Vec3& p,
                   const ObservabilityOptions& o) {
  const double h = (p - tri.a).dot(tri.normal);
  double slack = std::min(h - o.d_min, o.d_max - h);
  const std::array<Vec3, 3> v = {tri.a, tri.b, tri.c};
  for (int k = 0; k < 3; ++k) {
    const Vec3 m = tri.normal.cross((v[(k + 1) % 3] - v[k]).normalized());
    for (const Vec3& t : samples) {
      const Vec3 d = p - t;
      const double angle = std::atan2(std::abs(d.dot(m)), d.dot(tri.normal));
      slack = std::min(slack, o.max_incidence - angle);
    }
  }
  return slack;
}

TEST(ObservabilityOptions, DefaultsAreValidAndBadValuesNamed) {
  std::string why;
  EXPECT_TRUE(ObservabilityOptions{}.IsValid(&why)) << why;
  ObservabilityOptions o;
  o.d_min = 2.0;
  o.d_max = 1.5;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("d_min (2.000000) must be below d_max (1.500000)"), std::string::npos) << why;
  o = {};
  o.max_incidence = M_PI / 2;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("max_incidence"), std::string::npos);
}

TEST(Observability, GridMatchesBruteForceOverPointsOfTheTriangle) {
  // A tilted scalene triangle, so no axis alignment hides a sign error.
  const Triangle tri = MakeTriangle(Vec3(0.3, -0.2, 1.0), Vec3(2.9, 0.4, 1.6), Vec3(0.8, 2.2, 0.7));
  ObservabilityOptions o;
  o.d_min = 1.0;
  o.d_max = 4.0;
  o.max_incidence = 50.0 * M_PI / 180.0;
  const std::vector<Vec3> samples = SampleTriangle(tri, 24);
  int strict_in = 0, planar_in = 0, compared = 0;
  const double step = 0.25;
  for (double x = -6; x <= 9; x += step) {
    for (double y = -6; y <= 9; y += step) {
      for (double z = -2; z <= 7; z += step) {
        const Vec3 p(x, y, z);
        const double strict = StrictSlack(tri, samples, p, o);
        const double planar = PlanarSlack(tri, samples, p, o);
        // Skip points within sampling/rounding error of a boundary.
        if (std::abs(strict) > 2e-3) {
          EXPECT_EQ(IsObservableStrict(tri, p, o), strict > 0) << ToString(p);
          ++compared;
        }
        if (std::abs(planar) > 2e-3) {
          EXPECT_EQ(IsObservable(tri, p, o), planar > 0) << ToString(p);
        }
        strict_in += IsObservableStrict(tri, p, o) ? 1 : 0;
        planar_in += IsObservable(tri, p, o) ? 1 : 0;
        if (IsObservableStrict(tri, p, o)) {
          EXPECT_TRUE(IsObservable(tri, p, o)) << ToString(p);
        }
      }
    }
  }
  EXPECT_GT(compared, 100000);
  EXPECT_GT(strict_in, 500);
  // The planar region is a little larger (corners), never smaller.
  EXPECT_GE(planar_in, strict_in);
  EXPECT_LT(planar_in, 2 * strict_in);
}

TEST(Observability, AboveTheCentroidBetweenDistanceLimits) {
  const Triangle tri = MakeTriangle(Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0));
  const ObservabilityOptions o;  // d_min 1, d_max 6, δ 60°
  EXPECT_FALSE(IsObservable(tri, tri.centroid + Vec3(0, 0, 0.99), o));
  EXPECT_TRUE(IsObservable(tri, tri.centroid + Vec3(0, 0, 1.01), o));
  EXPECT_TRUE(IsObservable(tri, tri.centroid + Vec3(0, 0, 5.99), o));
  EXPECT_FALSE(IsObservable(tri, tri.centroid + Vec3(0, 0, 6.01), o));
  EXPECT_FALSE(IsObservable(tri, tri.centroid - Vec3(0, 0, 2.0), o));  // behind
}

TEST(Observability, PlanesHaveUnitNormalsThroughTheirPoints) {
  const Triangle tri = MakeTriangle(Vec3(1, 2, 3), Vec3(3, 2.5, 3.2), Vec3(1.5, 4, 2.8));
  const ObservabilityOptions o;
  const ObservabilityPlanes planes = MakeObservabilityPlanes(tri, o);
  for (int j = 0; j < 8; ++j) EXPECT_NEAR(planes.normal[static_cast<size_t>(j)].norm(), 1.0, 1e-12);
  // Plane 2 (through edge AB) contains A and B; plane 3 contains C.
  EXPECT_NEAR(planes.Margin(2, tri.a), 0.0, 1e-12);
  EXPECT_NEAR(planes.Margin(2, tri.b), 0.0, 1e-12);
  EXPECT_NEAR(planes.Margin(3, tri.c), 0.0, 1e-12);
  // Each incidence plane makes the angle δ with the triangle's normal direction.
  for (int j = 2; j < 8; ++j) {
    EXPECT_NEAR(planes.normal[static_cast<size_t>(j)].dot(tri.normal), std::sin(o.max_incidence),
                1e-12);
  }
}

// Reference: dense sampling of the segment target → viewer against the ellipsoid equation.
double MinLevelOnSegment(const Ellipsoid& e, const Vec3& a, const Vec3& b) {
  double level = kInfinity;
  constexpr int kSamples = 4000;
  for (int i = 0; i <= kSamples; ++i)
    level = std::min(level, e.Level(a + (b - a) * (1.0 * i / kSamples)));
  return level;
}

TEST(Observability, HorizonCullingMatchesDenseRaySampling) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int occluded = 0, visible = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    Ellipsoid e;
    e.centre = Vec3(u(rng), u(rng), u(rng));
    e.radii = Vec3(0.3 + std::abs(u(rng)), 0.3 + std::abs(u(rng)), 0.3 + std::abs(u(rng)));
    e.rotation = RotationFromRollPitchYaw(3 * u(rng), 3 * u(rng), 3 * u(rng));
    const Vec3 target = e.centre + 4.0 * Vec3(u(rng), u(rng), u(rng));
    const Vec3 viewer = e.centre + 4.0 * Vec3(u(rng), u(rng), u(rng));
    if (e.Level(target) <= 1.0 || e.Level(viewer) <= 1.0) continue;
    const double level = MinLevelOnSegment(e, target, viewer);
    if (std::abs(level - 1.0) < 1e-3) continue;  // grazing: sampling cannot decide
    const bool reference = level < 1.0;
    EXPECT_EQ(OccludedByEllipsoid(target, viewer, e), reference) << "trial " << trial;
    EXPECT_EQ(e.SegmentIntersects(target, viewer), reference) << "trial " << trial;
    (reference ? occluded : visible)++;
  }
  EXPECT_GT(occluded, 150);
  EXPECT_GT(visible, 300);
}

TEST(Observability, InsideTheObstacleCountsAsOccluded) {
  Ellipsoid e;
  e.radii = Vec3(1, 2, 3);
  EXPECT_TRUE(OccludedByEllipsoid(Vec3(0, 0, 0.5), Vec3(10, 0, 0), e));
  EXPECT_TRUE(OccludedByEllipsoid(Vec3(10, 0, 0), Vec3(0, 1, 0), e));
}

}  // namespace
}  // namespace insp::geometry
