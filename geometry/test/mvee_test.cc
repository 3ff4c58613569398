#include "insp/geometry/mvee.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <random>

namespace insp::geometry {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

MveeOptions Tight() {
  MveeOptions o;
  o.tolerance = 1e-10;
  o.max_iterations = 200000;
  return o;
}

double Level(const MveeResult& r, const VectorXd& x) {
  const VectorXd y = x - r.centre;
  return y.dot(r.shape * y);
}

TEST(Mvee, DefaultOptionsAreValidAndBadOnesThrow) {
  std::string why;
  EXPECT_TRUE(MveeOptions{}.IsValid(&why)) << why;
  MveeOptions bad;
  bad.tolerance = 0.0;
  try {
    MinimumVolumeEnclosingEllipsoid(MatrixXd::Identity(3, 4), bad);
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "mvee tolerance must be finite and > 0");
  }
  MatrixXd p = MatrixXd::Random(3, 6);
  p(1, 2) = std::nan("");
  try {
    MinimumVolumeEnclosingEllipsoid(p);
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "mvee: point 2 is not finite");
  }
  EXPECT_THROW(MinimumVolumeEnclosingEllipsoid(MatrixXd(3, 0)), std::invalid_argument);
}

// hand-worked: by the square's symmetry group the MVEE is a circle about its centre, and the
// smallest circle through the four vertices has radius side/√2.
TEST(Mvee, SquareVerticesGiveTheCircumscribedCircle) {
  const double side = 3.0;
  MatrixXd p(2, 4);
  p << 1, 1 + side, 1 + side, 1,  //
      -2, -2, -2 + side, -2 + side;
  const MveeResult r = MinimumVolumeEnclosingEllipsoid(p, Tight());
  ASSERT_EQ(r.termination, MveeResult::Termination::kConverged);
  EXPECT_NEAR((r.centre - Eigen::Vector2d(1 + side / 2, -2 + side / 2)).norm(), 0.0, 1e-8);
  const double radius2 = side * side / 2.0;
  EXPECT_NEAR((r.shape - Eigen::Matrix2d::Identity() / radius2).norm(), 0.0, 1e-8);
}

// hand-worked: the same for a cube's 8 vertices in 3-D, radius side·√3/2; and for an
// equilateral triangle, its circumcircle (radius side/√3).
TEST(Mvee, CubeAndEquilateralTriangleGiveTheirCircumspheres) {
  MatrixXd cube(3, 8);
  for (int i = 0; i < 8; ++i) cube.col(i) = 2.0 * Vec3(i & 1, (i >> 1) & 1, (i >> 2) & 1);
  const MveeResult r = MinimumVolumeEnclosingEllipsoid(cube, Tight());
  EXPECT_NEAR((r.centre - Vec3(1, 1, 1)).norm(), 0.0, 1e-8);
  EXPECT_NEAR((r.shape - Mat3::Identity() / 3.0).norm(), 0.0, 1e-8);  // r² = (2·√3/2)² = 3

  MatrixXd tri(2, 3);
  tri << 0, 1, 0.5,  //
      0, 0, std::sqrt(3.0) / 2;
  const MveeResult t = MinimumVolumeEnclosingEllipsoid(tri, Tight());
  EXPECT_NEAR((t.centre - Eigen::Vector2d(0.5, std::sqrt(3.0) / 6)).norm(), 0.0, 1e-8);
  EXPECT_NEAR((t.shape - Eigen::Matrix2d::Identity() * 3.0).norm(), 0.0, 1e-7);  // r² = 1/3
}

// analytic: the 6 octahedron and 8 cube-diagonal points of the unit sphere are invariant under
// the octahedral group, so their MVEE is the unit ball; the MVEE is affine-equivariant, so the
// image of the points under x ↦ O + R diag(r) x has the ellipsoid (O, r, R) as its MVEE.
TEST(Mvee, SymmetricPointsOnAnEllipsoidRecoverIt) {
  Ellipsoid truth;
  truth.centre = Vec3(3.0, -1.0, 2.0);
  truth.radii = Vec3(2.5, 1.2, 0.6);
  truth.rotation = RotationFromRollPitchYaw(0.4, -0.2, 1.3);
  std::vector<Vec3> sphere = {Vec3::UnitX(),  -Vec3::UnitX(), Vec3::UnitY(),
                              -Vec3::UnitY(), Vec3::UnitZ(),  -Vec3::UnitZ()};
  for (int i = 0; i < 8; ++i)
    sphere.push_back(Vec3(i & 1 ? 1 : -1, i & 2 ? 1 : -1, i & 4 ? 1 : -1).normalized());
  MatrixXd p(3, static_cast<Eigen::Index>(sphere.size()));
  for (size_t i = 0; i < sphere.size(); ++i)
    p.col(static_cast<Eigen::Index>(i)) =
        truth.centre + truth.rotation * sphere[i].cwiseProduct(truth.radii);
  const MveeResult r = MinimumVolumeEnclosingEllipsoid(p, Tight());
  ASSERT_EQ(r.termination, MveeResult::Termination::kConverged);
  const Ellipsoid e = ToEllipsoid(r);
  EXPECT_NO_THROW(e.Validate());
  EXPECT_NEAR((e.centre - truth.centre).norm(), 0.0, 1e-7);
  // The shape matrices R diag(r)⁻² Rᵀ agree (axis order and signs are free).
  const Mat3 want = truth.rotation * truth.radii.cwiseInverse().cwiseAbs2().asDiagonal() *
                    truth.rotation.transpose();
  EXPECT_NEAR((r.shape - want).norm() / want.norm(), 0.0, 1e-7);
  EXPECT_NEAR(e.radii.maxCoeff(), 2.5, 1e-7);
  EXPECT_NEAR(e.radii.minCoeff(), 0.6, 1e-7);
}

// analytic: points strictly inside change nothing, so the symmetric design above plus 3000
// interior points still has the ellipsoid as MVEE — solved through the active set (n > 128).
TEST(Mvee, InteriorPointsDoNotChangeTheEllipsoid) {
  Ellipsoid truth;
  truth.centre = Vec3(-1.0, 4.0, 0.5);
  truth.radii = Vec3(0.7, 3.0, 1.1);
  truth.rotation = RotationFromRollPitchYaw(1.0, 0.2, -0.6);
  std::vector<Vec3> unit = {Vec3::UnitX(),  -Vec3::UnitX(), Vec3::UnitY(),
                            -Vec3::UnitY(), Vec3::UnitZ(),  -Vec3::UnitZ()};
  for (int i = 0; i < 8; ++i)
    unit.push_back(Vec3(i & 1 ? 1 : -1, i & 2 ? 1 : -1, i & 4 ? 1 : -1).normalized());
  std::mt19937_64 rng(12);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 0.95);
  for (int i = 0; i < 3000; ++i) unit.push_back(Vec3(g(rng), g(rng), g(rng)).normalized() * u(rng));
  std::shuffle(unit.begin(), unit.end(), rng);  // the design points anywhere in the order
  MatrixXd p(3, static_cast<Eigen::Index>(unit.size()));
  for (size_t i = 0; i < unit.size(); ++i)
    p.col(static_cast<Eigen::Index>(i)) =
        truth.centre + truth.rotation * unit[i].cwiseProduct(truth.radii);
  const MveeResult r = MinimumVolumeEnclosingEllipsoid(p, Tight());
  ASSERT_EQ(r.termination, MveeResult::Termination::kConverged);
  const Mat3 want = truth.rotation * truth.radii.cwiseInverse().cwiseAbs2().asDiagonal() *
                    truth.rotation.transpose();
  EXPECT_NEAR((r.centre - truth.centre).norm(), 0.0, 1e-7);
  EXPECT_NEAR((r.shape - want).norm() / want.norm(), 0.0, 1e-7);
}

// analytic (approximately): 2000 Fibonacci-spiral points on the surface, nearly a uniform
// design, have the ellipsoid itself as MVEE to within the spiral's irregularity.
TEST(Mvee, DenseSurfacePointsRecoverTheEllipsoid) {
  Ellipsoid truth;
  truth.centre = Vec3(-4.0, 0.5, 1.5);
  truth.radii = Vec3(0.9, 1.7, 0.4);
  truth.rotation = RotationFromRollPitchYaw(-0.7, 0.3, 0.2);
  const int n = 2000;
  MatrixXd p(3, n);
  for (int i = 0; i < n; ++i) {
    const double z = 1.0 - (2.0 * i + 1.0) / n, rho = std::sqrt(1.0 - z * z);
    const double phi = i * M_PI * (3.0 - std::sqrt(5.0));
    const Vec3 s(rho * std::cos(phi), rho * std::sin(phi), z);
    p.col(i) = truth.centre + truth.rotation * s.cwiseProduct(truth.radii);
  }
  const MveeResult r = MinimumVolumeEnclosingEllipsoid(p, MveeOptions{.tolerance = 1e-6});
  ASSERT_EQ(r.termination, MveeResult::Termination::kConverged);
  const Ellipsoid e = ToEllipsoid(r);
  EXPECT_NEAR((e.centre - truth.centre).norm(), 0.0, 1e-3);
  // Every true surface point is on the fitted surface to 0.1 %.
  for (int i = 0; i < n; ++i) EXPECT_NEAR(Level(r, p.col(i)), 1.0, 2e-3);
  EXPECT_NEAR(e.radii.prod(), truth.radii.prod(), 2e-3 * truth.radii.prod());
}

// brute force: every input point's level, for clouds of many shapes and sizes.
TEST(Mvee, EnclosesEveryInputPoint) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(0.0, 1.0);
  int compared = 0;
  for (int n : {4, 5, 12, 60, 500, 3000}) {
    for (int trial = 0; trial < 3; ++trial) {
      const Mat3 stretch = RotationFromRollPitchYaw(g(rng), g(rng), g(rng)) *
                           Vec3(3.0, 1.0, 0.05 + std::abs(g(rng))).asDiagonal();
      MatrixXd p(3, n);
      for (int i = 0; i < n; ++i) p.col(i) = stretch * Vec3(g(rng), g(rng), g(rng)) + Vec3(7, 0, 2);
      for (double tol : {1e-1, 1e-2, 1e-4}) {
        const MveeResult r = MinimumVolumeEnclosingEllipsoid(p, MveeOptions{.tolerance = tol});
        ASSERT_NE(r.termination, MveeResult::Termination::kDegenerate);
        double worst = 0.0;
        for (int i = 0; i < n; ++i) {
          worst = std::max(worst, Level(r, p.col(i)));
          ++compared;
        }
        EXPECT_LE(worst, 1.0 + 1e-9) << "n " << n << " tolerance " << tol;
        // Scaled to touch: the farthest point lies on the surface.
        EXPECT_NEAR(worst, 1.0, 1e-9);
        EXPECT_NEAR(r.max_level, worst, 1e-12);
      }
    }
  }
  EXPECT_EQ(compared, 3 * 3 * (4 + 5 + 12 + 60 + 500 + 3000));
}

// Minimality, against the hand-worked square: a looser tolerance gives a larger ellipsoid but
// never one of less volume than the exact circle (det A of the circle is the largest).
TEST(Mvee, NoEnclosingEllipsoidBeatsTheExactOne) {
  MatrixXd p(2, 4);
  p << 0, 1, 1, 0,  //
      0, 0, 1, 1;
  const double exact_det = 4.0;  // A = 2 I: radius² = 1/2
  for (double tol : {0.3, 0.1, 1e-2, 1e-4}) {
    const MveeResult r = MinimumVolumeEnclosingEllipsoid(p, MveeOptions{.tolerance = tol});
    EXPECT_LE(r.shape.determinant(), exact_det * (1.0 + 1e-9));
    // Khachiyan's bound: the volume is within (1 + ε)^{d/2}·(1+ε) of the minimum.
    EXPECT_GE(r.shape.determinant(), exact_det / std::pow(1.0 + tol, 4.0));
  }
}

TEST(Mvee, DegenerateSetsAreAValue) {
  MatrixXd three(3, 3);
  three << 0, 1, 0, 0, 0, 1, 0, 0, 0;
  EXPECT_EQ(MinimumVolumeEnclosingEllipsoid(three).termination,
            MveeResult::Termination::kDegenerate);
  MatrixXd flat(3, 50);
  for (int i = 0; i < 50; ++i) flat.col(i) = Vec3(std::cos(i), std::sin(3.0 * i), 2.0);
  const MveeResult r = MinimumVolumeEnclosingEllipsoid(flat);
  EXPECT_EQ(r.termination, MveeResult::Termination::kDegenerate);
  EXPECT_THROW(ToEllipsoid(r), std::invalid_argument);
}

}  // namespace
}  // namespace insp::geometry
