#include "insp/mission/simulator.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "insp/geometry/scenes.h"

namespace insp::mission {
namespace {

using Eigen::Vector3d;

std::shared_ptr<const geometry::World> Cube(std::vector<geometry::Ellipsoid> obstacles = {}) {
  auto w = std::make_shared<geometry::World>(geometry::MakeBuiltinScene("cube"));
  w->obstacles = std::move(obstacles);
  return w;
}

mpc::State At(const Vector3d& p, const Vector3d& v = Vector3d::Zero()) {
  mpc::State x;
  x << p, v;
  return x;
}

TEST(Simulator, FreeFallAndHoverMatchTheAnalyticSolution) {
  SimulatorOptions o;
  Simulator sim(Cube(), At(Vector3d(-10, 0, 30)), o);
  sim.Advance(0.5);  // the start command hovers
  EXPECT_LT((sim.state() - At(Vector3d(-10, 0, 30))).norm(), 1e-9);
  sim.Command(mpc::Input(0, 0, 0), 0.0);
  sim.Advance(1.0);
  const double g = o.params.gravity;
  EXPECT_NEAR(sim.state().z(), 30.0 - 0.5 * g, 1e-9);
  EXPECT_NEAR(sim.state()[5], -g, 1e-9);
  EXPECT_NEAR(sim.time(), 1.5, 1e-12);
}

TEST(Simulator, ATiltedThrustGivesTheConstantAccelerationOfTheModel) {
  // F and roll held: p(t) = p0 + v0 t + a t²/2 with a from (1-3); energy bookkeeping:
  // ½ m |v|² − ½ m |v0|² equals the work of the net force m a over the displacement.
  SimulatorOptions o;
  const mpc::State x0 = At(Vector3d(-20, 5, 25), Vector3d(1, -0.5, 0.2));
  Simulator sim(Cube(), x0, o);
  const mpc::Input u(30.0, 0.2, -0.1);
  sim.Command(u, 0.0);
  sim.Advance(2.0);
  const Vector3d a = mpc::ComputeAcceleration(u, 0.0, o.params.mass, o.params.gravity).value;
  const Vector3d p = x0.head<3>() + 2.0 * x0.tail<3>() + 0.5 * 4.0 * a;
  EXPECT_LT((sim.state().head<3>() - p).norm(), 1e-9);
  const double m = o.params.mass;
  const double kinetic =
      0.5 * m * (sim.state().tail<3>().squaredNorm() - x0.tail<3>().squaredNorm());
  EXPECT_NEAR(kinetic, m * a.dot(sim.state().head<3>() - x0.head<3>()), 1e-7);
}

TEST(Simulator, ACommandTakesEffectAfterItsLatencyRoundedUpToTheStep) {
  SimulatorOptions o;
  Simulator sim(Cube(), At(Vector3d(-10, 0, 30)), o);
  sim.Command(mpc::Input(0, 0, 0), 0.0123);  // takes effect at 13 ms
  sim.Advance(0.05);
  const double fall = 0.05 - 0.013;
  EXPECT_NEAR(sim.state().z(), 30.0 - 0.5 * o.params.gravity * fall * fall, 1e-9);
}

TEST(Simulator, CountsEachContactOnceAndTracksTheMinimumClearance) {
  geometry::Ellipsoid ball;
  ball.centre = Vector3d(-10, 0, 10);
  ball.radii = Vector3d::Constant(0.5);
  SimulatorOptions o;
  Simulator sim(Cube({ball}), At(Vector3d(-14, 0, 10), Vector3d(2, 0, 0)), o);
  sim.Advance(4.0);  // through the ball's centre at t = 2 s, out at the other side
  EXPECT_EQ(sim.collisions(), 1);
  EXPECT_NEAR(sim.min_obstacle_clearance(), -0.5 - o.params.drone_radius, 2e-3);
  EXPECT_GT(sim.obstacle_clearance(), 0.0);
  // The cube [-2.5, 2.5]² × [0, 5]: closest at the end, (-6, 0, 10) to its edge (-2.5, 0, 5).
  EXPECT_NEAR(sim.min_mesh_clearance(), std::hypot(3.5, 5.0) - o.params.drone_radius, 1e-6);
  EXPECT_EQ(sim.ground_contacts(), 0);
}

TEST(Simulator, ObstaclesBecomeKnownOnceWithinSensorRange) {
  geometry::Ellipsoid far, near;
  far.centre = Vector3d(-32, 0, 10);  // 11 m from the start to its surface
  far.radii = Vector3d::Constant(1.0);
  near.centre = Vector3d(-14, 0, 10);
  near.radii = Vector3d::Constant(1.0);
  SimulatorOptions o;  // 10 m
  far.name = "far";
  near.name = "near";
  Simulator sim(Cube({far, near}), At(Vector3d(-20, 0, 10), Vector3d(-2, 0, 0)), o);
  std::vector<geometry::Ellipsoid> sensed = sim.NewlySensed();  // 5 m to its surface
  ASSERT_EQ(sensed.size(), 1u);
  EXPECT_EQ(sensed[0].name, "near");
  EXPECT_TRUE(sensed[0].SameShapeAs(near));
  EXPECT_TRUE(sim.NewlySensed().empty());
  sim.Advance(0.4);  // 10.2 m from `far`'s surface: not yet
  EXPECT_TRUE(sim.NewlySensed().empty());
  sim.Advance(0.2);  // 9.8 m
  sensed = sim.NewlySensed();
  ASSERT_EQ(sensed.size(), 1u);
  EXPECT_EQ(sensed[0].name, "far");
}

// A solid box [-15, -13] × [-1, 1] × [9, 11] on the drone's path: the clearance is the box's
// distance minus the drone radius (hand-worked), negative inside, one collision.
std::shared_ptr<const geometry::World> CubeWithCrate() {
  auto w = std::make_shared<geometry::World>(geometry::MakeBuiltinScene("cube"));
  geometry::SetSolidObstacles(
      w.get(), {geometry::MakeSolidObstacle(
                   "crate", geometry::MakeBoxMesh(Vector3d(2, 2, 2), {Vector3d(-14, 0, 10)}))});
  return w;
}

TEST(Simulator, SolidsCountInTheClearanceAndTheCollisions) {
  SimulatorOptions o;
  const double r = o.params.drone_radius;
  Simulator sim(CubeWithCrate(), At(Vector3d(-18, 0, 10), Vector3d(2, 0, 0)), o);
  EXPECT_NEAR(sim.obstacle_clearance(), 3.0 - r, 1e-9);  // 3 m from its −x face
  sim.Advance(2.0);                                      // at x = −14: the crate's centre
  EXPECT_NEAR(sim.state().x(), -14.0, 1e-9);
  EXPECT_NEAR(sim.obstacle_clearance(), -1.0 - r, 1e-6);
  sim.Advance(2.0);  // out at x = −10: 3 m beyond its +x face
  EXPECT_NEAR(sim.obstacle_clearance(), 3.0 - r, 1e-6);
  EXPECT_EQ(sim.collisions(), 1);
  EXPECT_NEAR(sim.min_obstacle_clearance(), -1.0 - r, 2e-3);
}

// A solid is sensed once its surface is within range, reported as its enclosing ellipsoid.
TEST(Simulator, SolidsAreSensedAsTheirEnclosingEllipsoid) {
  SimulatorOptions o;  // 10 m
  // 10.5 m from the crate's −x face at x = −15, flying towards it at 2 m/s.
  Simulator sim(CubeWithCrate(), At(Vector3d(-25.5, 0, 10), Vector3d(2, 0, 0)), o);
  EXPECT_TRUE(sim.NewlySensed().empty());
  sim.Advance(0.2);  // 10.1 m
  EXPECT_TRUE(sim.NewlySensed().empty());
  sim.Advance(0.1);  // 9.9 m
  const std::vector<geometry::Ellipsoid> sensed = sim.NewlySensed();
  ASSERT_EQ(sensed.size(), 1u);
  EXPECT_EQ(sensed[0].name, "crate");
  EXPECT_TRUE(sensed[0].SameShapeAs(sim.truth().solids[0].enclosing));
  EXPECT_TRUE(sim.NewlySensed().empty());
}

// A crate [−6.5, −5.5] × [−1, 1] × [1.5, 3.5] between the camera at (−7.5, 0, 2.5) and the
// cube's −x face (x = −2.5, 5 m away). Hand-worked: the sight line to a face point (y, z)
// crosses x = −6.5 at 1/5 of the way, at (y/5, 2.5 + (z − 2.5)/5) — inside the crate's
// cross-section for every |y| < 1, |z − 2.5| < 1: those triangles, seen without the crate,
// are hidden with it.
TEST(Simulator, SolidsOccludePhotos) {
  auto with = std::make_shared<geometry::World>(geometry::MakeBuiltinScene("cube"));
  geometry::SetSolidObstacles(
      with.get(), {geometry::MakeSolidObstacle(
                      "crate", geometry::MakeBoxMesh(Vector3d(1, 2, 2), {Vector3d(-6, 0, 2.5)}))});
  auto without = std::make_shared<geometry::World>(geometry::MakeBuiltinScene("cube"));
  SimulatorOptions o;
  Simulator a(with, At(Vector3d(-7.5, 0, 2.5)), o), b(without, At(Vector3d(-7.5, 0, 2.5)), o);
  geometry::CameraPose pose;
  pose.position = Vector3d(-7.5, 0, 2.5);
  const geometry::CoverageOptions co;
  const geometry::Photo hidden = a.TakePhoto(pose, co), clear = b.TakePhoto(pose, co);
  int hidden_count = 0, checked = 0;
  for (int t : clear.triangles) {
    const geometry::Triangle& tri = without->mesh->triangle(t);
    if (std::abs(tri.centroid.x() + 2.5) > 1e-9) continue;
    if (std::abs(tri.centroid.y()) < 1.0 && std::abs(tri.centroid.z() - 2.5) < 1.0) {
      ++checked;
      hidden_count +=
          std::binary_search(hidden.triangles.begin(), hidden.triangles.end(), t) ? 0 : 1;
    }
  }
  // hand-worked: the 1.25 m squares at |y| ≤ 1.25, |z − 2.5| ≤ 1.25 — 4 squares, 8 triangles,
  // whose centroids (1/3 and 2/3 across) all lie within |y| < 1, |z − 2.5| < 1.
  EXPECT_EQ(checked, 8);
  EXPECT_EQ(hidden_count, checked);
  EXPECT_LT(hidden.triangles.size(), clear.triangles.size());
}

TEST(Simulator, WindIsSeededAndBadInputIsAnError) {
  SimulatorOptions o;
  o.wind_force_sigma_n = 2.0;
  Simulator a(Cube(), At(Vector3d(-10, 0, 30)), o), b(Cube(), At(Vector3d(-10, 0, 30)), o);
  o.seed = 2;
  Simulator c(Cube(), At(Vector3d(-10, 0, 30)), o);
  a.Advance(3.0), b.Advance(3.0), c.Advance(3.0);
  EXPECT_EQ(a.state(), b.state());
  EXPECT_GT((a.state() - c.state()).norm(), 1e-6);
  EXPECT_GT((a.state() - At(Vector3d(-10, 0, 30))).norm(), 1e-3);  // it did blow
  EXPECT_THROW(a.Command(mpc::Input(NAN, 0, 0), 0.0), std::invalid_argument);
  o.integration_step_s = 0.0;
  EXPECT_THROW(Simulator(Cube(), At(Vector3d(0, 0, 30)), o), std::invalid_argument);
  EXPECT_THROW(Simulator(Cube(), At(Vector3d(0, NAN, 30)), SimulatorOptions{}),
               std::invalid_argument);
}

}  // namespace
}  // namespace insp::mission
