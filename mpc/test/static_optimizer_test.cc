#include "insp/mpc/static_optimizer.h"

#include <gtest/gtest.h>

#include "insp/geometry/scenes.h"
#include "test_helpers.h"

namespace insp::mpc {
namespace {

using Eigen::Vector3d;

TEST(StaticOptimiser, OneTriangleOptimumMatchesTheBruteForceGrid) {
  // §7-1: the optimum of one triangle lies above its centroid, about 1.1 m out.
  const geometry::Triangle t =
      test::MakeTriangle(Vector3d(0, 0, 0), Vector3d(1, 0, 0), Vector3d(0.3, 0.9, 0));
  StaticOptions o;
  const InformationCost cost({t}, {}, o.params);
  const Vector3d grid = test::GridMinimum(cost, Vector3d(-2, -2, 0.2), Vector3d(3, 3, 7));
  const StaticResult r = OptimiseViewpoint(cost, nullptr, {}, Vector3d(0.9, -0.4, 3.0), o);
  ASSERT_TRUE(r.feasible);
  EXPECT_LT((r.position - grid).norm(), 0.03)
      << r.position.transpose() << " vs " << grid.transpose();
  EXPECT_LE(r.cost, cost.Value(grid) + 1e-9);
  EXPECT_GE(r.local_solves, o.stall_limit + 1);
}

TEST(StaticOptimiser, AnObstacleOnTheAxisGivesAFeasibleOptimumAsideAsGoodAsTheFeasibleGrid) {
  // Appendix C-2 with the hard constraint: the optimum leaves the ball's shadow, keeps the
  // drone sphere outside it, and is no worse than the best feasible grid point.
  StaticOptions o;
  const InformationCost free_cost(test::TopFace(), {}, o.params);
  const Vector3d free_best =
      test::GridMinimum(free_cost, Vector3d(-4, -4, 5.2), Vector3d(4, 4, 12));
  geometry::Ellipsoid ball;
  ball.centre = Vector3d(0, 0, 5.0 + 0.6 * (free_best.z() - 5.0));
  ball.radii = Vector3d::Constant(0.5);
  const InformationCost cost(test::TopFace(), {ball}, o.params);
  const StaticResult r = OptimiseViewpoint(cost, nullptr, {ball}, free_best, o);
  ASSERT_TRUE(r.feasible);
  EXPECT_GT((r.position - ball.centre).norm(), ball.radii.x() + o.params.drone_radius - 1e-6);
  EXPECT_GT(r.position.head<2>().norm(), 0.5) << r.position.transpose();
  const double radius = ball.radii.x() + o.params.drone_radius;
  const Vector3d grid = test::GridMinimum(
      [&](const Vector3d& p) { return cost.Value(p); }, Vector3d(-4, -4, 5.2), Vector3d(4, 4, 12),
      [&](const Vector3d& p) { return (p - ball.centre).norm() > radius; });
  // J also holds the obstacle potential, which the grid's cost lacks: compare like with like.
  EXPECT_LE(cost.Value(r.position), cost.Value(grid) + 0.05 * std::abs(cost.Value(grid)))
      << r.position.transpose() << " vs grid " << grid.transpose();
}

TEST(StaticOptimiser, StartsInsideObstaclesAndTheMeshEndFeasible) {
  const geometry::World world = geometry::MakeBuiltinScene("cube");
  std::vector<geometry::Triangle> face;
  for (const auto& t : world.mesh->triangles()) {
    if (t.normal.x() > 0.99) face.push_back(t);
  }
  geometry::Ellipsoid ob;
  ob.centre = face.front().centroid + 2.0 * face.front().normal;
  ob.radii = Vector3d(0.4, 0.6, 0.5);
  StaticOptions o;
  o.workspace = world.workspace;
  const InformationCost cost(face, {ob}, o.params);
  const Vector3d inside_mesh = face.front().centroid - 0.3 * face.front().normal;
  for (const Vector3d& start : {ob.centre, inside_mesh}) {
    const StaticResult r = OptimiseViewpoint(cost, world.index.get(), {ob}, start, o);
    ASSERT_TRUE(r.feasible) << start.transpose();
    EXPECT_GE(ob.Inflated(o.params.drone_radius).Level(r.position), 1.0 - 1e-6);
    EXPECT_GE(world.index->SignedDistance(r.position), o.params.drone_radius - 1e-6);
    EXPECT_TRUE(world.workspace.Contains(r.position));
  }
}

TEST(StaticOptimiser, BadOptionsAndStartsAreErrors) {
  const InformationCost cost(test::TopFace(), {}, MpcParameters{});
  StaticOptions o;
  o.noise_m = -1;
  EXPECT_THROW(OptimiseViewpoint(cost, nullptr, {}, Vector3d(0, 0, 8), o), std::invalid_argument);
  EXPECT_THROW(OptimiseViewpoint(cost, nullptr, {}, Vector3d(0, NAN, 8), StaticOptions{}),
               std::invalid_argument);
}

}  // namespace
}  // namespace insp::mpc
