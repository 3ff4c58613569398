#include "insp/geometry/ellipsoid.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace insp::geometry {
namespace {

Ellipsoid Make(const Vec3& centre, const Vec3& radii, const Vec3& rpy = Vec3::Zero()) {
  Ellipsoid e;
  e.centre = centre;
  e.radii = radii;
  e.rotation = RotationFromRollPitchYaw(rpy.x(), rpy.y(), rpy.z());
  return e;
}

Vec3 SurfacePoint(const Ellipsoid& e, double theta, double phi) {
  const Vec3 unit(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                  std::cos(theta));
  return e.centre + e.rotation * unit.cwiseProduct(e.radii);
}

// Brute force: nearest of a dense parametric sampling of the surface, refined locally.
double BruteForceDistance(const Ellipsoid& e, const Vec3& p) {
  double best = kInfinity, bt = 0, bp = 0;
  const int n = 400;
  for (int i = 0; i <= n; ++i) {
    for (int j = 0; j < 2 * n; ++j) {
      const double t = M_PI * i / n, f = M_PI * j / n;
      const double d = (SurfacePoint(e, t, f) - p).norm();
      if (d < best) best = d, bt = t, bp = f;
    }
  }
  for (double h = M_PI / n; h > 1e-9; h *= 0.5) {  // pattern search around the best sample
    bool improved = true;
    while (improved) {
      improved = false;
      for (const auto& [dt, df] : {std::pair{h, 0.0}, {-h, 0.0}, {0.0, h}, {0.0, -h}}) {
        const double d = (SurfacePoint(e, bt + dt, bp + df) - p).norm();
        if (d < best) best = d, bt += dt, bp += df, improved = true;
      }
    }
  }
  return e.Contains(p) ? -best : best;
}

TEST(Ellipsoid, SphereDistanceIsAnalytic) {
  const Ellipsoid s = Make(Vec3(1, 2, 3), Vec3(2, 2, 2));
  EXPECT_NEAR(s.SignedDistance(Vec3(1, 2, 8)), 3.0, 1e-9);
  EXPECT_NEAR(s.SignedDistance(Vec3(1.5, 2, 3)), -1.5, 1e-9);
  EXPECT_NEAR(s.SignedDistance(Vec3(1, 2, 3)), -2.0, 1e-9);  // the centre
}

TEST(Ellipsoid, SignedDistanceMatchesBruteForce) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 40; ++trial) {
    const Ellipsoid e = Make(
        Vec3(u(rng), u(rng), u(rng)),
        Vec3(0.3 + 2 * std::abs(u(rng)), 0.3 + 2 * std::abs(u(rng)), 0.3 + 2 * std::abs(u(rng))),
        3.0 * Vec3(u(rng), u(rng), u(rng)));
    const Vec3 p = e.centre + 3.0 * Vec3(u(rng), u(rng), u(rng));
    EXPECT_NEAR(e.SignedDistance(p), BruteForceDistance(e, p), 1e-6) << "trial " << trial;
    EXPECT_NEAR(e.Level(e.ClosestPoint(p)), 1.0, 1e-9);
  }
}

TEST(Ellipsoid, InflatedContainsTheOffsetSurface) {
  const Ellipsoid e = Make(Vec3(0, 0, 1), Vec3(0.3, 1.5, 4.0), Vec3(0.2, -0.4, 1.0));
  const double margin = 0.375;
  const Ellipsoid big = e.Inflated(margin);
  for (int i = 0; i <= 60; ++i) {
    for (int j = 0; j < 120; ++j) {
      const Vec3 q = SurfacePoint(e, M_PI * i / 60, M_PI * j / 60);
      // Outward normal at q: gradient of the level function.
      const Vec3 local = e.rotation.transpose() * (q - e.centre);
      const Vec3 n = (e.rotation * local.cwiseQuotient(e.radii.cwiseProduct(e.radii))).normalized();
      EXPECT_LE(big.Level(q + margin * n), 1.0 + 1e-12);
    }
  }
}

TEST(Ellipsoid, InflatedSphereIsExactAndAPoleStaysSlim) {
  const Ellipsoid ball = Make(Vec3(0, 0, 0), Vec3(1, 1, 1)).Inflated(0.5);
  EXPECT_TRUE(ball.radii.isApprox(Vec3(1.5, 1.5, 1.5), 1e-12));
  // A pole 0.15 m thick, 5 m tall, grown by the drone radius: conservative but usable
  // (the exact offset would be 0.525 across and 2.875 tall).
  const Ellipsoid pole = Make(Vec3(0, 0, 0), Vec3(0.15, 0.15, 2.5)).Inflated(0.375);
  EXPECT_GE(pole.radii.x(), 0.525);
  EXPECT_LT(pole.radii.x(), 0.8);
  EXPECT_GE(pole.radii.z(), 2.875);
  EXPECT_LT(pole.radii.z(), 4.0);
}

TEST(Ellipsoid, SegmentDistanceMatchesSampling) {
  const Ellipsoid e = Make(Vec3(0, 0, 0), Vec3(1, 2, 0.5), Vec3(0.3, 0.2, 0.1));
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-4.0, 4.0);
  for (int trial = 0; trial < 30; ++trial) {
    const Vec3 a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng));
    double reference = kInfinity;
    for (int i = 0; i <= 2000; ++i)
      reference = std::min(reference, e.SignedDistance(a + (b - a) * (i / 2000.0)));
    const double d = e.SegmentSignedDistance(a, b);
    EXPECT_LE(d, reference + 1e-9);
    // The distance is 1-Lipschitz: the true minimum is within half a sample step of a sample.
    EXPECT_GE(d, reference - 0.5 * (b - a).norm() / 2000 - 1e-9);
  }
}

TEST(Ellipsoid, BoundingBoxIsTight) {
  const Ellipsoid e = Make(Vec3(5, -1, 2), Vec3(1, 2, 3), Vec3(0.5, 0.7, -0.2));
  const Box box = e.BoundingBox();
  Box sampled;
  for (int i = 0; i <= 200; ++i) {
    for (int j = 0; j < 400; ++j) sampled.Extend(SurfacePoint(e, M_PI * i / 200, M_PI * j / 200));
  }
  EXPECT_TRUE(box.Grown(1e-9).Contains(sampled.min));
  EXPECT_TRUE(box.Grown(1e-9).Contains(sampled.max));
  EXPECT_LT((box.min - sampled.min).norm(), 1e-3);
  EXPECT_LT((box.max - sampled.max).norm(), 1e-3);
}

TEST(Ellipsoid, ValidateNamesTheProblem) {
  Ellipsoid e = Make(Vec3(0, 0, 0), Vec3(1, -1, 1));
  e.name = "person";
  try {
    e.Validate();
    FAIL() << "negative radius accepted";
  } catch (const std::invalid_argument& err) {
    EXPECT_NE(
        std::string(err.what()).find("ellipsoid 'person': radii [1, -1, 1] must be finite, > 0"),
        std::string::npos)
        << err.what();
  }
  e.radii = Vec3(1, 1, 1);
  e.centre.x() = std::nan("");
  EXPECT_THROW(e.Validate(), std::invalid_argument);
}

}  // namespace
}  // namespace insp::geometry

namespace insp::geometry {
namespace {

TEST(Ellipsoid, RollPitchYawRoundTripsThroughTheRotation) {
  for (const Vec3& rpy :
       {Vec3(0.3, -0.2, 0.7), Vec3(-2.5, 1.2, -3.0), Vec3(0, 0, 0), Vec3(1.0, 0.0, 2.0)}) {
    const Mat3 r = RotationFromRollPitchYaw(rpy.x(), rpy.y(), rpy.z());
    const Vec3 back = RollPitchYawFromRotation(r);
    EXPECT_LT((back - rpy).norm(), 1e-12) << rpy.transpose();
  }
  // At the gimbal lock the angles are not unique, but the rotation is (to √ε: the pitch
  // comes from asin near ±1).
  const Mat3 lock = RotationFromRollPitchYaw(0.4, M_PI / 2, 0.1);
  const Vec3 a = RollPitchYawFromRotation(lock);
  EXPECT_LT((RotationFromRollPitchYaw(a.x(), a.y(), a.z()) - lock).norm(), 1e-6);
}

}  // namespace
}  // namespace insp::geometry
