// Solves in solver host processes: the same commands as in process (the same problem, the
// same warm starts), two hosts solving at once, and a host killed mid-mission is started
// again (one hovering fallback, then solves as before).
#include "insp/mpc/solver_pool.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>

#include <time.h>

#include <cerrno>
#include <thread>

#include "insp/geometry/scenes.h"
#include "insp/mpc/controller.h"

namespace insp::mpc {
namespace {

using Eigen::Vector3d;

struct Trace {
  std::vector<Input> inputs;
  std::vector<std::vector<State>> predicted;
  std::vector<MpcSummary> summaries;
};

const geometry::World& Cube() {
  static const geometry::World w = geometry::MakeBuiltinScene("cube");
  return w;
}

geometry::Ellipsoid Person() {
  geometry::Ellipsoid e;
  e.centre = Vector3d(6.0, 0.0, 1.0);
  e.radii = Vector3d(0.4, 0.4, 1.0);
  return e;
}

// A closed loop through the controller's whole interface: a target, an obstacle learned,
// an information cost, the information cost dropped again.
Trace Fly(int steps) {
  MpcOptions o;
  o.time_budget_s = o.cold_time_budget_s = 5.0;  // never the budget: the same iterates
  o.workspace = Cube().workspace;
  MpcController c(o, Cube().index, {});
  State x = State::Zero();
  x.head<3>() = Vector3d(6.0, -3.0, 3.0);
  c.SetTarget(Vector3d(6.0, 3.0, 3.0));
  std::vector<geometry::Triangle> tris(Cube().mesh->triangles().begin(),
                                       Cube().mesh->triangles().begin() + 24);
  Trace t;
  for (int k = 0; k < steps; ++k) {
    if (k == 5) c.SetObstacles({Person()});
    if (k == 10) {
      c.SetTarget(std::nullopt);
      c.SetInformation(
          std::make_shared<const InformationCost>(tris, std::vector{Person()}, o.params));
    }
    if (k == 20) {
      c.SetInformation(nullptr);
      c.SetTarget(Vector3d(7.0, 0.0, 4.0));
    }
    if (k >= 22) {  // another drone coming closer: new centres every step, the same count
      MovingSphere other;
      other.radius = 0.875;
      for (int j = 0; j <= o.horizon; ++j)
        other.centres.emplace_back(9.5 - 0.05 * (k + j), 1.0, 4.0);
      c.SetMovingSpheres({other});
    }
    MpcSummary s;
    const Input u = c.Solve(x, &s);
    t.inputs.push_back(u);
    t.predicted.push_back(c.predicted_states());
    t.summaries.push_back(s);
    x = Step(x, u, o.yaw, o.params.h, o.params.mass, o.params.gravity);
  }
  return t;
}

// The pool's getrusage (it answers zeros in solver hosts for Ipopt's timing) is every caller's
// in this program: outside a host it is the system call, for each `who`.
TEST(SolverHosts, GetrusageOutsideAHostIsTheSystemCall) {
  const auto thread_cpu_s = [] {
    timespec t{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
  };
  volatile double sink = 0.0;
  while (thread_cpu_s() < 0.2) sink = sink + 1.0;  // 0.2 s of this thread's CPU time
  for (int who : {RUSAGE_SELF, RUSAGE_THREAD}) {
    rusage u{};
    ASSERT_EQ(getrusage(who, &u), 0);
    const double cpu_s = static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
                         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
    EXPECT_GT(cpu_s, 0.15) << "who " << who;  // the kernel's accounting, to a few ticks
    EXPECT_GT(u.ru_maxrss, 0) << "who " << who;
  }
  rusage u{};
  EXPECT_EQ(getrusage(12345, &u), -1);  // an invalid `who`: the kernel's EINVAL
  EXPECT_EQ(errno, EINVAL);
}

TEST(SolverHosts, GiveTheSameCommandsAsSolvingInProcess) {
  ASSERT_EQ(SolverHosts(), 0);
  const Trace local = Fly(30);
  for (size_t k = 0; k < local.summaries.size(); ++k)
    ASSERT_FALSE(local.summaries[k].fallback) << local.summaries[k].message << " at " << k;
  StartSolverHosts(2);
  ASSERT_EQ(SolverHosts(), 2);
  const Trace hosted = Fly(30);
  StopSolverHosts();
  ASSERT_EQ(hosted.inputs.size(), local.inputs.size());
  for (size_t k = 0; k < local.inputs.size(); ++k) {
    EXPECT_FALSE(hosted.summaries[k].fallback) << hosted.summaries[k].message << " at " << k;
    EXPECT_EQ(hosted.summaries[k].iterations, local.summaries[k].iterations) << "step " << k;
    EXPECT_LT((hosted.inputs[k] - local.inputs[k]).norm(), 1e-9) << "step " << k;
    ASSERT_EQ(hosted.predicted[k].size(), local.predicted[k].size());
    EXPECT_LT((hosted.predicted[k].back() - local.predicted[k].back()).norm(), 1e-9);
  }
}

TEST(SolverHosts, TwoControllersSolveAtOnceInTwoHosts) {
  StartSolverHosts(2);
  const std::vector<int> pids = SolverHostPids();
  ASSERT_EQ(pids.size(), 2u);
  EXPECT_NE(pids[0], pids[1]);
  Trace a, b;
  std::thread first([&] { a = Fly(25); });
  std::thread second([&] { b = Fly(25); });
  first.join();
  second.join();
  StopSolverHosts();
  for (size_t k = 0; k < a.inputs.size(); ++k) {
    EXPECT_FALSE(a.summaries[k].fallback) << a.summaries[k].message;
    EXPECT_LT((a.inputs[k] - b.inputs[k]).norm(), 1e-9) << "step " << k;  // the same problem
  }
}

TEST(SolverHosts, AHostKilledMidFlightIsStartedAgainAndTheControllerGoesOn) {
  StartSolverHosts(1);
  MpcOptions o;
  o.time_budget_s = 1.0;
  MpcController c(o, Cube().index, {Person()});
  c.SetTarget(Vector3d(6.0, 2.0, 3.0));
  State x = State::Zero();
  x.head<3>() = Vector3d(6.0, -3.0, 3.0);
  MpcSummary s;
  c.Solve(x, &s);
  ASSERT_FALSE(s.fallback) << s.message;
  const int killed = SolverHostPids().at(0);
  ASSERT_EQ(::kill(killed, SIGKILL), 0);
  const Input hover = c.Solve(x, &s);  // at rest: braking is hovering
  EXPECT_TRUE(s.fallback);
  EXPECT_EQ(s.status, SolveStatus::kFailed);
  EXPECT_NE(s.message.find("signal 9"), std::string::npos) << s.message;
  EXPECT_NEAR(hover[0], HoverThrust(o.params.mass, o.params.gravity), 1e-12);
  EXPECT_NE(SolverHostPids().at(0), killed);  // a new host
  for (int k = 0; k < 5; ++k) {
    const Input u = c.Solve(x, &s);
    EXPECT_FALSE(s.fallback) << s.message << " at " << k;
    x = Step(x, u, o.yaw, o.params.h, o.params.mass, o.params.gravity);
  }
  StopSolverHosts();
}

}  // namespace
}  // namespace insp::mpc

int main(int argc, char** argv) {
  if (insp::mpc::RunSolverHostIfAsked(argc, argv)) return 0;  // a host of this test
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
