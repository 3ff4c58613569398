#include "insp/mpc/information_cost.h"

#include <gtest/gtest.h>

#include <random>

#include "insp/geometry/scenes.h"
#include "test_helpers.h"

namespace insp::mpc {
namespace {

using Eigen::Vector3d;
using test::GridMinimum;
using test::MakeTriangle;
using test::TopFace;

void ExpectDerivativesMatch(const InformationCost& cost, const Vector3d& p) {
  const Evaluation e = cost.Evaluate(p);
  const double step = 1e-5;
  for (int j = 0; j < 3; ++j) {
    Vector3d plus = p, minus = p;
    plus[j] += step;
    minus[j] -= step;
    const Evaluation ep = cost.Evaluate(plus), em = cost.Evaluate(minus);
    const double fd = (ep.value - em.value) / (2 * step);
    EXPECT_NEAR(fd, e.gradient[j], 1e-6 * (1 + std::abs(fd))) << "at " << p.transpose();
    const Vector3d fd2 = (ep.gradient - em.gradient) / (2 * step);
    EXPECT_LT((fd2 - e.hessian.col(j)).norm(), 1e-5 * (1 + fd2.norm())) << "at " << p.transpose();
  }
  EXPECT_TRUE(e.hessian.isApprox(e.hessian.transpose(), 1e-12));
}

TEST(InformationCost, DerivativesMatchFiniteDifferences) {
  geometry::Ellipsoid ob;
  ob.centre = Vector3d(0.5, -0.3, 6.5);
  ob.radii = Vector3d(0.6, 0.4, 0.8);
  ob.rotation = geometry::RotationFromRollPitchYaw(0.3, -0.2, 0.7);
  const InformationCost cost(TopFace(), {ob}, MpcParameters{});
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  // Reference: central finite differences (ExpectDerivativesMatch) at 40 points drawn above
  // the face and clear of the obstacle; a draw inside or near it is replaced, not skipped.
  int compared = 0;
  for (int draw = 0; draw < 1000 && compared < 40; ++draw) {
    const Vector3d p(4 * u(rng), 4 * u(rng), 5.0 + 0.4 + 4 * std::abs(u(rng)));
    if (ob.Level(p) < 1.2) continue;
    ExpectDerivativesMatch(cost, p);
    ++compared;
  }
  EXPECT_EQ(compared, 40);
}

TEST(InformationCost, FiniteAndSmoothWhereTheIncidenceSlopeIsSingular) {
  // (5-20) is singular at h tan δ = 2L/3 and changes sign below; the guarded slope is smooth.
  const geometry::Triangle t =
      MakeTriangle(Vector3d(0, 0, 0), Vector3d(3, 0, 0), Vector3d(0, 3, 0));
  const InformationCost cost({t}, {}, MpcParameters{});
  const double L = 3.0 / std::sqrt(2.0);  // height over the hypotenuse
  for (double h : {-1.0, -0.01, 0.0, 0.01, L / 3 / std::tan(M_PI / 3),
                   2 * L / 3 / std::tan(M_PI / 3), 1.3, 3.0}) {
    const Vector3d p(1.0, 1.0, h);
    const Evaluation e = cost.Evaluate(p);
    EXPECT_TRUE(std::isfinite(e.value) && e.gradient.allFinite() && e.hessian.allFinite()) << h;
    ExpectDerivativesMatch(cost, p + Vector3d(0.013, -0.007, 0.0));
  }
}

TEST(InformationCost, OneTriangleIsBestSeenFromJustAboveItsCentroid) {
  // §7-1: with d_min 1, d_max 6, d_opt 0.02 the optimum lies above the centroid ~1.1 m out.
  const geometry::Triangle t =
      MakeTriangle(Vector3d(0, 0, 0), Vector3d(1, 0, 0), Vector3d(0.3, 0.9, 0));
  const InformationCost cost({t}, {}, MpcParameters{});
  const Vector3d best = GridMinimum(cost, Vector3d(-2, -2, 0.2), Vector3d(3, 3, 7));
  EXPECT_LT((best.head<2>() - t.centroid.head<2>()).norm(), 0.05) << best.transpose();
  EXPECT_GT(best.z(), 1.0);
  EXPECT_LT(best.z(), 1.3) << best.transpose();
  RecordProperty("optimum_height_m", std::to_string(best.z()));
}

TEST(InformationCost, SquareFaceIsBestSeenFromItsAxis) {
  // Appendix C-1: 32 triangles of a square face; the optimum is on the axis through its centre.
  const InformationCost cost(TopFace(), {}, MpcParameters{});
  const Vector3d best = GridMinimum(cost, Vector3d(-4, -4, 5.2), Vector3d(4, 4, 12));
  EXPECT_LT(best.head<2>().norm(), 0.05) << best.transpose();
  EXPECT_GT(best.z(), 6.0);  // above d_min over the face
}

TEST(InformationCost, AnObstacleOnTheLineOfSightMovesTheOptimumAside) {
  // Appendix C-2: a ball between the face and its optimum pushes the optimum off the axis.
  const InformationCost free_cost(TopFace(), {}, MpcParameters{});
  const Vector3d free_best = GridMinimum(free_cost, Vector3d(-4, -4, 5.2), Vector3d(4, 4, 12));
  geometry::Ellipsoid ball;
  ball.centre = Vector3d(0, 0, 5.0 + 0.6 * (free_best.z() - 5.0));
  ball.radii = Vector3d::Constant(0.5);
  const InformationCost cost(TopFace(), {ball}, MpcParameters{});
  const Vector3d best = GridMinimum(cost, Vector3d(-4, -4, 5.2), Vector3d(4, 4, 12));
  // Off the axis by more than the ball's radius: the centre is no longer hidden.
  EXPECT_GT(best.head<2>().norm(), 0.5) << best.transpose();
  EXPECT_GT(cost.Occlusion(free_best).value, 10 * cost.Occlusion(best).value);
}

TEST(InformationCost, LargeSetsEqualTheSumOfTheirTriangles) {
  // Sets of 512+ triangles are reduced in parallel blocks, with negligible sigmoids skipped:
  // the result must equal the sum of one-triangle costs (each evaluated on its own), and the
  // value-only path must agree with the full one.
  const geometry::World world = geometry::MakeBuiltinScene("aircraft-tail");
  std::vector<geometry::Triangle> set;
  for (int t = 0; t < world.mesh->num_triangles() && set.size() < 700; t += 7)
    set.push_back(world.mesh->triangle(t));
  std::vector<geometry::Ellipsoid> obstacles(2);
  obstacles[0].centre = set[10].centroid + 3.0 * set[10].normal;
  obstacles[0].radii = Vector3d(0.5, 0.7, 0.4);
  obstacles[1].centre = set[300].centroid + 2.0 * set[300].normal;
  obstacles[1].radii = Vector3d::Constant(0.6);
  const MpcParameters params;
  const InformationCost cost(set, obstacles, params);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 4; ++trial) {
    const Vector3d p = set[static_cast<size_t>(100 * trial)].centroid +
                       set[static_cast<size_t>(100 * trial)].normal * 3.0 +
                       Vector3d(u(rng), u(rng), u(rng));
    Evaluation sum;
    for (const geometry::Triangle& t : set)
      sum += InformationCost({t}, obstacles, params).Evaluate(p);
    const Evaluation e = cost.Evaluate(p);
    EXPECT_NEAR(e.value, sum.value, 1e-9 * (1 + std::abs(sum.value)));
    EXPECT_LT((e.gradient - sum.gradient).norm(), 1e-9 * (1 + sum.gradient.norm()));
    EXPECT_LT((e.hessian - sum.hessian).norm(), 1e-9 * (1 + sum.hessian.norm()));
    EXPECT_NEAR(cost.Value(p), e.value, 1e-12 * (1 + std::abs(e.value)));
  }
}

TEST(InformationCost, BadParametersAreNamed) {
  MpcParameters p;
  p.d_opt = 1.5;
  try {
    InformationCost cost(TopFace(), {}, p);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "MPC parameters: d_opt (1.500000) must be in (0, 1)");
  }
  std::string why;
  EXPECT_TRUE(MpcParameters{}.IsValid(&why)) << why;
}

}  // namespace
}  // namespace insp::mpc
