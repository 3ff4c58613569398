#include "insp/mission/simulator.h"

#include <gtest/gtest.h>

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
  Simulator sim(Cube({far, near}), At(Vector3d(-20, 0, 10), Vector3d(-2, 0, 0)), o);
  EXPECT_EQ(sim.NewlySensed(), std::vector<int>{1});  // 5 m to its surface
  EXPECT_TRUE(sim.NewlySensed().empty());
  sim.Advance(0.4);  // 10.2 m from `far`'s surface: not yet
  EXPECT_TRUE(sim.NewlySensed().empty());
  sim.Advance(0.2);  // 9.8 m
  EXPECT_EQ(sim.NewlySensed(), std::vector<int>{0});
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
