#include "insp/mpc/controller.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>
#include <thread>

#include "insp/geometry/scenes.h"
#include "problem_internal.h"

namespace insp::mpc {
namespace {

using Eigen::Vector3d;

TEST(MpcController, BadOptionsAndNanStatesAreErrors) {
  MpcOptions o;
  o.horizon = 0;
  EXPECT_THROW(MpcController(o, nullptr, {}), std::invalid_argument);
  MpcController c(MpcOptions{}, nullptr, {});
  State x = State::Zero();
  x[2] = std::nan("");
  try {
    c.Solve(x);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("is not finite"), std::string::npos);
  }
}

// Appendix C-3: the P2P MPC takes the drone from rest through a 10 m step and settles
// (error < 0.1 m, speed < 0.1 m/s) within 11 s with under 5 % overshoot.
TEST(MpcController, PointToPointStepSettlesWithoutOvershoot) {
  MpcOptions o;
  o.time_budget_s = 1.0;  // correctness here, not speed (the benchmark measures speed)
  MpcController c(o, nullptr, {});
  const Vector3d target(10.0, 0.0, 5.0);
  c.SetTarget(target);
  State x = State::Zero();
  x[2] = 5.0;
  double max_x = 0.0, settled_at = -1.0;
  for (int k = 0; k < 300; ++k) {
    MpcSummary s;
    const Input u = c.Solve(x, &s);
    EXPECT_FALSE(s.fallback) << s.message << " at step " << k;
    x = Step(x, u, o.yaw, o.params.h, o.params.mass, o.params.gravity);
    max_x = std::max(max_x, x[0]);
    const bool in = (x.head<3>() - target).norm() < 0.1 && x.tail<3>().norm() < 0.1;
    if (in && settled_at < 0) settled_at = (k + 1) * o.params.h;
    if (!in) settled_at = -1.0;
  }
  EXPECT_GT(settled_at, 0.0);
  EXPECT_LT(settled_at, 11.0);
  EXPECT_LT(max_x, 10.0 * 1.05);
  RecordProperty("settling_time_s", std::to_string(settled_at));
  RecordProperty("overshoot_pct", std::to_string(10.0 * (max_x - 10.0)));
}

// Another session's solve can hold the Ipopt lock past this controller's whole budget: its
// first warm solve then stops at iteration 0, before Ipopt has built its augmented system, and
// Ipopt 3.11.9 refuses every later re-optimisation (INVALID_WARMSTART). Seen as a session of
// inspectord that hovered, every solve failing, for its whole mission. The solves after the
// starved one must be good again.
TEST(MpcController, ASolveStarvedOfItsBudgetByTheIpoptLockDoesNotBreakTheNextOnes) {
  MpcOptions o;
  // Budgets no loaded machine reaches, but for the one solve starved on purpose.
  o.time_budget_s = 1.0;
  o.cold_time_budget_s = 5.0;
  MpcController c(o, nullptr, {});
  c.SetTarget(Vector3d(3.0, 0.0, 5.0));
  State x = State::Zero();
  x[2] = 5.0;
  MpcSummary s;
  Input u = c.Solve(x, &s);  // the cold solve
  ASSERT_FALSE(s.fallback) << s.message;
  x = Step(x, u, o.yaw, o.params.h, o.params.mass, o.params.gravity);
  {
    std::unique_lock<std::mutex> lock(internal::IpoptMutex());
    std::atomic<bool> asked{false};
    std::thread starved([&] {
      c.LimitNextBudget(0.05);
      asked = true;
      u = c.Solve(x, &s);
    });
    while (!asked) std::this_thread::yield();
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // 4 budgets
    lock.unlock();
    starved.join();
  }
  EXPECT_TRUE(s.fallback) << "the first warm solve was not starved: " << s.message;
  for (int k = 0; k < 20; ++k) {
    x = Step(x, u, o.yaw, o.params.h, o.params.mass, o.params.gravity);
    u = c.Solve(x, &s);
    EXPECT_FALSE(s.fallback) << s.message << " at step " << k;
  }
}

// Hard constraints: flying at a target behind an obstacle, starting right next to it, no
// predicted stage of any solve enters the inflated obstacle or comes within r_drone of the mesh.
TEST(MpcController, HardConstraintsHoldFromAStartNextToAnObstacle) {
  auto mesh = std::make_shared<const geometry::TriangleMesh>(
      geometry::MakeCubeMesh(Vector3d(-2.5, -2.5, 0), 5.0, 4));
  auto index = std::make_shared<const geometry::MeshIndex>(mesh);
  geometry::Ellipsoid ob;
  ob.centre = Vector3d(5.0, 0.0, 2.5);
  ob.radii = Vector3d(0.4, 0.4, 1.2);
  MpcOptions o;
  o.time_budget_s = 1.0;
  MpcController c(o, index, {ob});
  c.SetTarget(Vector3d(6.5, 0.0, 2.5));  // just behind the obstacle, seen from the start
  State x = State::Zero();
  x.head<3>() =
      Vector3d(3.5, 0.0, 2.5);  // 1 m from the face, 0.1 m outside the drone-inflated obstacle
  const geometry::Ellipsoid inflated = ob.Inflated(o.params.drone_radius);
  for (int k = 0; k < 120; ++k) {
    MpcSummary s;
    const Input u = c.Solve(x, &s);
    for (const State& p : c.predicted_states()) {
      EXPECT_GE(ob.SignedDistance(p.head<3>()), o.params.drone_radius - 1e-3) << "step " << k;
      EXPECT_GE(index->SignedDistance(p.head<3>()), o.params.drone_radius - 1e-3) << "step " << k;
    }
    x = Step(x, u, o.yaw, o.params.h, o.params.mass, o.params.gravity);
    EXPECT_GE(inflated.Level(x.head<3>()), 1.0 - 1e-6);
  }
}

// An obstacle that appears around the drone (inside its drone-inflated level set, outside the
// obstacle itself: a sensed obstacle refitted towards it) while it flies at it at 2 m/s: the
// solves stay usable (no drift on the hover fallback), it never touches the obstacle, and it
// is out of the inflated set — level ≥ 1 — within 3 s and stays out.
TEST(MpcController, AnObstacleAppearingAroundTheDroneIsEscapedNotAFailure) {
  geometry::Ellipsoid ob;
  ob.centre = Vector3d(0.0, 0.0, 5.0);
  ob.radii = Vector3d(1.0, 1.0, 1.0);
  MpcOptions o;
  o.time_budget_s = 1.0;
  MpcController c(o, nullptr, {});
  c.SetTarget(Vector3d(-6.0, 0.0, 5.0));  // the way it came: the obstacle is not in the way
  State x = State::Zero();
  x.head<3>() = Vector3d(-1.25, 0.0, 5.0);  // 0.25 m from the surface: inside 1 + r_drone
  x[3] = 2.0;                                 // towards the centre
  c.SetObstacles({ob});
  const geometry::Ellipsoid inflated = ob.Inflated(o.params.drone_radius);
  ASSERT_LT(inflated.Level(x.head<3>()), 1.0);
  int fallbacks = 0;
  double out_at = -1.0;
  for (int k = 0; k < 120; ++k) {
    MpcSummary s;
    const Input u = c.Solve(x, &s);
    fallbacks += s.fallback ? 1 : 0;
    x = Step(x, u, o.yaw, o.params.h, o.params.mass, o.params.gravity);
    EXPECT_GT(ob.SignedDistance(x.head<3>()), 0.0) << "step " << k;
    const double level = inflated.Level(x.head<3>());
    if (level >= 1.0 && out_at < 0.0) out_at = (k + 1) * o.params.h;
    if (out_at >= 0.0) {
      EXPECT_GE(level, 1.0 - 1e-6) << "step " << k;
    }
  }
  EXPECT_EQ(fallbacks, 0);
  EXPECT_GE(out_at, 0.0);
  EXPECT_LE(out_at, 3.0);
}

// Another drone flying head-on (0.3 m off the line) towards one on its way to a target, its
// path known as a moving sphere: the drone steps aside and keeps r_drone + r (0.375 + 0.875 m)
// from it at every step, then settles at the target. The same flight without the moving
// sphere passes 0.3 m from the other's centre.
TEST(MpcController, AMovingSphereOnAHeadOnCourseIsKeptClearOf) {
  MpcOptions o;
  o.time_budget_s = 1.0;
  const double h = o.params.h, radius = 0.875;
  auto other = [](double t) { return Vector3d(16.0 - t, 0.3, 5.0); };  // 1 m/s towards −x
  auto fly = [&](bool sensed, double* closest, Vector3d* end) {
    MpcController c(o, nullptr, {});
    const Vector3d target(10.0, 0.0, 5.0);
    c.SetTarget(target);
    State x = State::Zero();
    x[2] = 5.0;
    *closest = std::numeric_limits<double>::infinity();
    for (int step = 0; step < 400; ++step) {
      const double t = step * h;
      if (sensed) {
        MovingSphere m;
        m.radius = radius;
        for (int k = 0; k <= o.horizon; ++k) m.centres.push_back(other(t + k * h));
        c.SetMovingSpheres({m});
      }
      MpcSummary s;
      const Input u = c.Solve(x, &s);
      x = Step(x, u, o.yaw, h, o.params.mass, o.params.gravity);
      *closest = std::min(*closest, (x.head<3>() - other(t + h)).norm());
    }
    *end = x.head<3>();
  };
  double closest = 0.0, blind_closest = 0.0;
  Vector3d end, blind_end;
  fly(true, &closest, &end);
  fly(false, &blind_closest, &blind_end);
  EXPECT_GE(closest, o.params.drone_radius + radius - 1e-3);
  EXPECT_LT((end - Vector3d(10.0, 0.0, 5.0)).norm(), 0.1);
  EXPECT_LT(blind_closest, 0.5);  // the encounter is real
  RecordProperty("closest_m", std::to_string(closest));
  // Bad spheres are refused by name.
  MpcController c(o, nullptr, {});
  MovingSphere m;
  m.radius = radius;
  auto refusal = [&](const MovingSphere& bad) {
    try {
      c.SetMovingSpheres({bad});
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  m.centres.assign(3, Vector3d::Zero());
  EXPECT_EQ(refusal(m),
            "moving sphere: 3 centres for a horizon of 20 stages (one per stage and now: 21)");
  m.centres.assign(static_cast<size_t>(o.horizon + 1), Vector3d::Zero());
  m.centres[4].x() = std::nan("");
  EXPECT_EQ(refusal(m), "moving sphere: centre 4 is not finite");
  m.centres[4].x() = 0.0;
  m.radius = std::nan("");
  EXPECT_EQ(refusal(m), "moving sphere: radius nan must be finite and > 0");
}

}  // namespace
}  // namespace insp::mpc
