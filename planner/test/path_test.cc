#include "insp/planner/path.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "insp/geometry/scenes.h"

namespace insp::planner {
namespace {

using geometry::Vec3;

// --- References written apart from the planner (planner/src/path.cc: FCL capsule test and the
// ellipsoid's golden-section segment distance). Distances are from points or segments to
// solids; a segment is free when all of them exceed the sphere radius r.

double PointSegmentDistance(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 d = b - a;
  const double s =
      d.squaredNorm() > 0.0 ? std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0, 1.0) : 0.0;
  return (a + s * d - p).norm();
}

// Brute force: the projection onto the triangle's plane when it falls inside the triangle
// (same side of all three edges), else the nearest of the three edges.
double PointTriangleDistance(const Vec3& p, const geometry::Triangle& t) {
  const Vec3 n = (t.b - t.a).cross(t.c - t.a);
  const Vec3 q = p - n * (n.dot(p - t.a) / n.squaredNorm());
  if (n.dot((t.b - t.a).cross(q - t.a)) >= 0.0 && n.dot((t.c - t.b).cross(q - t.b)) >= 0.0 &&
      n.dot((t.a - t.c).cross(q - t.c)) >= 0.0) {
    return (p - q).norm();
  }
  return std::min({PointSegmentDistance(p, t.a, t.b), PointSegmentDistance(p, t.b, t.c),
                   PointSegmentDistance(p, t.c, t.a)});
}

// Analytic: distance from p to the solid axis-aligned box (0 inside).
double PointBoxDistance(const Vec3& p, const geometry::Box& box) {
  return (box.min - p).cwiseMax(p - box.max).cwiseMax(0.0).norm();
}

// Analytic: the distance to a convex solid is convex along a segment, so a golden-section
// search finds its minimum (to 1e-12 of the segment).
double SegmentBoxDistance(const Vec3& a, const Vec3& b, const geometry::Box& box) {
  auto f = [&](double s) { return PointBoxDistance(a + s * (b - a), box); };
  double lo = 0.0, hi = 1.0;
  while (hi - lo > 1e-12) {
    const double m1 = lo + 0.382 * (hi - lo), m2 = hi - 0.382 * (hi - lo);
    if (f(m1) <= f(m2)) {
      hi = m2;
    } else {
      lo = m1;
    }
  }
  return std::min({f(0.0), f(1.0), f(0.5 * (lo + hi))});
}

// A vertical prolate spheroid: centre, radius a across, half-height c ≥ a (the pole).
struct Spheroid {
  Vec3 centre;
  double a, c;
};

constexpr int kEllipseSamples = 2000;  // over the half meridian: spacing ≤ c·π/2000
// Dense sampling: distance from p to the spheroid's surface (0 inside), as the distance in p's
// meridian half-plane (ρ, z) to the half ellipse (a cos t, c sin t), t ∈ [−π/2, π/2], sampled
// at kEllipseSamples + 1 points; over by at most half the spacing, c·π/4000. Far from the
// spheroid (beyond `far` from its box) the box distance is returned instead: a lower bound
// above `far`, enough for a verdict against a radius below `far`.
double PointSpheroidDistance(const Vec3& p, const Spheroid& s, double far) {
  const Vec3 q = p - s.centre;
  const double rho = std::hypot(q.x(), q.y()), z = q.z();
  if ((rho * rho) / (s.a * s.a) + (z * z) / (s.c * s.c) <= 1.0) return 0.0;
  const geometry::Box box{s.centre - Vec3(s.a, s.a, s.c), s.centre + Vec3(s.a, s.a, s.c)};
  if (const double d = PointBoxDistance(p, box); d > far) return d;
  static const std::vector<std::pair<double, double>> kCosSin = [] {
    std::vector<std::pair<double, double>> cs;
    for (int k = 0; k <= kEllipseSamples; ++k) {
      const double t = -M_PI / 2 + M_PI * k / kEllipseSamples;
      cs.emplace_back(std::cos(t), std::sin(t));
    }
    return cs;
  }();
  double best = std::numeric_limits<double>::infinity();
  for (const auto& [cos_t, sin_t] : kCosSin) {
    best = std::min(best, std::hypot(rho - s.a * cos_t, z - s.c * sin_t));
  }
  return best;
}
double SpheroidSamplingError(const Spheroid& s) { return s.c * M_PI / (2 * kEllipseSamples); }

// What the reference knows of a world: its mesh is the solid box `solid` (the cube scene),
// the ground plane, spheres (analytic) and vertical spheroids (sampled).
struct Scene {
  const geometry::World* world;
  geometry::Box solid;
  std::vector<std::pair<Vec3, double>> spheres;
  std::vector<Spheroid> spheroids;
};

constexpr double kStep = 0.01;  // sampling step along a segment (m)

struct SegmentReference {
  double analytic;       // exact: min over the segment of the box, sphere and ground distances
  double sampled;        // min over samples every ≤ kStep of the triangle and spheroid distances
  double sampled_error;  // the true minimum of the sampled part is within this below `sampled`
  double triangles;      // the triangles' part of `sampled` alone
  double Clearance() const { return std::min(analytic, sampled); }
  double Uncertainty() const { return sampled <= analytic ? sampled_error : 0.0; }
};

// The segment's distances: analytic where closed-form (sphere: centre to segment minus the
// radius; box: convex minimisation; ground: the lower end's height), and dense sampling for
// the mesh's triangles (brute force over all of them) and the spheroids. A distance is
// 1-Lipschitz along the segment, so samples kStep apart miss the minimum by at most kStep/2.
SegmentReference Reference(const Scene& scene, const Vec3& a, const Vec3& b, double far) {
  SegmentReference ref;
  ref.analytic = SegmentBoxDistance(a, b, scene.solid);
  for (const auto& [centre, radius] : scene.spheres) {
    ref.analytic = std::min(ref.analytic, PointSegmentDistance(centre, a, b) - radius);
  }
  ref.analytic = std::min(ref.analytic, std::min(a.z(), b.z()) - scene.world->ground_z);
  const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / kStep)));
  ref.sampled = ref.triangles = std::numeric_limits<double>::infinity();
  double spheroid_error = 0.0;
  for (const Spheroid& s : scene.spheroids) {
    spheroid_error = std::max(spheroid_error, SpheroidSamplingError(s));
  }
  for (int i = 0; i <= n; ++i) {
    const Vec3 p = a + (b - a) * (static_cast<double>(i) / n);
    for (const geometry::Triangle& t : scene.world->mesh->triangles()) {
      ref.triangles = std::min(ref.triangles, PointTriangleDistance(p, t));
    }
    for (const Spheroid& s : scene.spheroids) {
      ref.sampled = std::min(ref.sampled, PointSpheroidDistance(p, s, far));
    }
  }
  ref.sampled = std::min(ref.sampled, ref.triangles);
  ref.sampled_error = 0.5 * (b - a).norm() / n + spheroid_error;
  return ref;
}

// Every segment of the path clears the mesh, the obstacles and the ground by r, to within the
// references' tolerance (a planner's path may graze r exactly); returns the segments checked.
int ExpectClear(const Scene& scene, const std::vector<Vec3>& path, double r) {
  int checked = 0;
  for (size_t i = 1; i < path.size(); ++i, ++checked) {
    const SegmentReference ref = Reference(scene, path[i - 1], path[i], r + 1.0);
    EXPECT_GT(ref.Clearance(), r - ref.Uncertainty() - 1e-9)
        << "segment " << i << ": " << path[i - 1].transpose() << " -> " << path[i].transpose();
  }
  return checked;
}

double Length(const std::vector<Vec3>& p) {
  double l = 0;
  for (size_t i = 1; i < p.size(); ++i) l += (p[i] - p[i - 1]).norm();
  return l;
}

// The cube scene's mesh is the solid 5 m box on the ground, centred on the z axis.
const geometry::Box kCubeSolid{Vec3(-2.5, -2.5, 0.0), Vec3(2.5, 2.5, 5.0)};

geometry::Ellipsoid Obstacle(const Vec3& centre, const Vec3& radii) {
  geometry::Ellipsoid e;
  e.centre = centre;
  e.radii = radii;
  return e;
}

TEST(PathPlanner, SegmentFreeAgreesWithAnalyticAndSampledReferences) {
  // The cube, a ball and a pole; 400 seeded segments through and around them.
  geometry::World world = geometry::MakeBuiltinScene("cube");
  const Vec3 ball(4.0, 3.0, 2.0), pole(-4.0, -1.0, 2.5);
  world.obstacles = {Obstacle(ball, Vec3::Constant(1.2)), Obstacle(pole, Vec3(0.4, 0.4, 2.5))};
  const double r = 0.475;
  const PathPlanner planner(world, r);
  const Scene scene{&world, kCubeSolid, {{ball, 1.2}}, {{pole, 0.4, 2.5}}};
  std::mt19937 rng(18);
  std::uniform_real_distribution<double> xy(-8.0, 8.0), height(0.2, 7.5);
  int compared = 0, free = 0, blocked = 0, consistent = 0;
  for (int k = 0; k < 400; ++k) {
    const Vec3 a(xy(rng), xy(rng), height(rng)), b(xy(rng), xy(rng), height(rng));
    const SegmentReference ref = Reference(scene, a, b, r + 1.0);
    // Two references for the mesh: its triangles (sampled) and the solid box (analytic) agree
    // wherever the segment does not start and end inside the box.
    if (PointBoxDistance(a, kCubeSolid) > 0.0 || PointBoxDistance(b, kCubeSolid) > 0.0) {
      EXPECT_NEAR(ref.triangles, SegmentBoxDistance(a, b, kCubeSolid), 0.5 * kStep + 1e-9) << k;
      ++consistent;
    }
    // A verdict is compared where the references decide it: the clearance is more than the
    // sampling tolerance away from r (1e-9 for rounding).
    const double margin = ref.sampled_error + 1e-9;
    if (std::abs(ref.Clearance() - r) <= margin) continue;
    const bool expected = ref.Clearance() > r;
    EXPECT_EQ(planner.SegmentFree(a, b), expected)
        << k << ": " << a.transpose() << " -> " << b.transpose() << ", reference clearance "
        << ref.Clearance() << " vs r " << r;
    ++compared;
    (expected ? free : blocked) += 1;
  }
  EXPECT_GE(compared, 390);  // at most 10 of 400 within the tolerance of r
  EXPECT_GE(free, 60);
  EXPECT_GE(blocked, 60);
  EXPECT_GE(consistent, 390);
}

TEST(PathPlanner, StraightWhenFreeDetourAroundTheMeshOtherwise) {
  geometry::World cube = geometry::MakeBuiltinScene("cube");  // 5 m cube on the ground at 0
  const PathPlanner planner(cube, 0.475);
  const Scene scene{&cube, kCubeSolid, {}, {}};
  const Vec3 a(-5.0, 0.0, 2.0), b(5.0, 0.0, 2.0), c(-5.0, 4.0, 2.0);
  EXPECT_EQ(planner.Path(a, c).size(), 2u);  // beside the cube: straight
  const std::vector<Vec3> around = planner.Path(a, b);  // through the cube: detour
  ASSERT_GE(around.size(), 3u);
  EXPECT_EQ(around.front(), a);
  EXPECT_EQ(around.back(), b);
  EXPECT_EQ(ExpectClear(scene, around, 0.475), static_cast<int>(around.size()) - 1);
  EXPECT_GT(Length(around), (b - a).norm());
  EXPECT_LT(Length(around), 3.0 * (b - a).norm());
  EXPECT_TRUE(planner.Path(a, Vec3(0.0, 0.0, 2.0)).empty());  // the goal is inside the cube
}

TEST(PathPlanner, ALearnedObstacleBlocksTheStraightLineAndIsAvoided) {
  geometry::World cube = geometry::MakeBuiltinScene("cube");
  PathPlanner planner(cube, 0.475);
  const Vec3 a(-6.0, -5.0, 3.0), b(6.0, -5.0, 3.0);
  ASSERT_EQ(planner.Path(a, b).size(), 2u);
  const geometry::Ellipsoid pole = Obstacle(Vec3(0.0, -5.0, 3.0), Vec3(0.5, 0.5, 2.5));
  planner.AddObstacle(pole);
  EXPECT_FALSE(planner.SegmentFree(a, b));
  const std::vector<Vec3> path = planner.Path(a, b);
  ASSERT_GE(path.size(), 3u);
  const Scene scene{&cube, kCubeSolid, {}, {{pole.centre, 0.5, 2.5}}};
  EXPECT_EQ(ExpectClear(scene, path, 0.475), static_cast<int>(path.size()) - 1);
  geometry::Ellipsoid bad;
  bad.radii = Vec3(-1, 1, 1);
  EXPECT_THROW(planner.AddObstacle(bad), std::invalid_argument);
  EXPECT_THROW(PathPlanner(cube, 0.0), std::invalid_argument);
}

// A refitted obstacle replaces the old one: the old pole no longer blocks, the new one does,
// and the paths are those of a planner that only ever knew the new one.
TEST(PathPlanner, SetObstaclesReplacesTheLearnedSetAsIfBuiltWithIt) {
  geometry::World cube = geometry::MakeBuiltinScene("cube");
  PathPlanner planner(cube, 0.475);
  const Vec3 a(-6.0, -5.0, 3.0), b(6.0, -5.0, 3.0), c(-6.0, 5.0, 3.0), d(6.0, 5.0, 3.0);
  const geometry::Ellipsoid south = Obstacle(Vec3(0.0, -5.0, 3.0), Vec3(0.5, 0.5, 2.5));
  const geometry::Ellipsoid north = Obstacle(Vec3(0.0, 5.0, 3.0), Vec3(0.5, 0.5, 2.5));
  planner.AddObstacle(south);
  ASSERT_FALSE(planner.SegmentFree(a, b));
  planner.SetObstacles({north});
  EXPECT_TRUE(planner.SegmentFree(a, b));
  EXPECT_FALSE(planner.SegmentFree(c, d));
  geometry::World with_north = cube;
  with_north.obstacles = {north};
  const PathPlanner fresh(with_north, 0.475);
  EXPECT_EQ(planner.Path(c, d), fresh.Path(c, d));
  EXPECT_EQ(planner.Path(a, d), fresh.Path(a, d));
  const Scene scene{&cube, kCubeSolid, {}, {{north.centre, 0.5, 2.5}}};
  const std::vector<Vec3> path = planner.Path(c, d);
  ASSERT_GE(path.size(), 3u);
  EXPECT_EQ(ExpectClear(scene, path, 0.475), static_cast<int>(path.size()) - 1);
  geometry::Ellipsoid bad;
  bad.radii = Vec3(1, 0, 1);
  EXPECT_THROW(planner.SetObstacles({south, bad}), std::invalid_argument);
  EXPECT_EQ(planner.world().obstacles.size(), 1u);  // unchanged
  planner.SetObstacles({});
  EXPECT_TRUE(planner.SegmentFree(c, d));
}

}  // namespace
}  // namespace insp::planner
