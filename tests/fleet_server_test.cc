// A fleet through a real inspectord (issue 17): the server plans the cube for two drones in
// battery sorties (Mission/StartFleet), each drone's client thread flies its sorties as
// sessions of their own, and the server keeps each MPC clear of the drones before it. Checked
// against references computed here, not the server's numbers: the drones' separation by brute
// force over both timelines (every period), the coverage from the triangles the photos covered
// and the plan's M_gp planned in this process; and the flight is the in-process fleet's, event
// for event. A drone that stops stepping mid-mission is
// declared lost and the other flies its viewpoints: the feasible set is still covered whole.
// Bad fleet requests get clear errors and the server goes on serving.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "fleet_flight.h"
#include "insp/geometry/scenes.h"
#include "insp/mission/fleet_run.h"
#include "insp/mission/log.h"
#include "insp/planner/export.h"
#include "insp/planner/fleet.h"
#include "insp/planner/planner.h"
#include "insp/v1/health.pb.h"
#include "insp/v1/mission.pb.h"
#include "insp/v1/planner.pb.h"
#include "rpc_client.h"
#include "support.h"

namespace {

namespace v1 = insp::v1;
using insp::client::RpcClient;
using insp::client::RpcFailure;
using insp::test::Daemon;

constexpr double kH = 0.05;
constexpr double kSeparation = 2 * 0.375 + 0.5;  // 2 r_drone + the default margin

std::string Config(double lost_after_s) {
  // Four workers: each waiting drone may hold one for up to 50 ms.
  return "endpoint: tcp://127.0.0.1:*\nws_endpoint: ws://127.0.0.1:*\n"
         "pub_endpoint: tcp://127.0.0.1:*\nworkers: 4\nscene: cube\nfleet_lost_after_s: " +
         std::to_string(lost_after_s) + "\n";
}

// Two drones on the cube with a 48 s battery (several sorties, swaps on the pads); commands
// after a fixed latency and an MPC budget no solve reaches, so that the flight does not depend
// on the machine's load.
insp::client::FleetFlightOptions CubeForTwo() {
  insp::client::FleetFlightOptions o;
  o.flight.scene = "cube";
  o.flight.latency_s = 0.003;
  o.flight.mpc_time_budget_s = 5.0;
  o.drones = 2;
  o.battery_min = 0.8;
  o.record_paths = true;
  return o;
}

// The cube's plan as the server plans its default one (every default option, deterministic).
const insp::planner::Plan& CubePlan() {
  static const insp::planner::Plan plan = insp::planner::PlanInspection(
      insp::geometry::MakeBuiltinScene("cube"), insp::planner::PlannerOptions{});
  return plan;
}

// Hand-summed: the area of M_gp's triangles some photo covered over the area of M_gp without
// those declared infeasible (and not covered), in %; `compared`: the triangles counted.
double FeasibleCoveragePct(const v1::FleetStatusReply& s, int* compared) {
  const insp::geometry::World cube = insp::geometry::MakeBuiltinScene("cube");
  const std::set<int> covered(s.covered().begin(), s.covered().end());
  const std::set<int> infeasible(s.infeasible().begin(), s.infeasible().end());
  double feasible = 0.0, seen = 0.0;
  *compared = 0;
  for (int t : CubePlan().m_gp) {
    const double a = cube.mesh->triangle(t).area;
    if (covered.count(t)) {
      seen += a;
      feasible += a;
    } else if (!infeasible.count(t)) {
      feasible += a;
    }
    ++*compared;
  }
  return 100.0 * seen / feasible;
}

// Brute force: at every period a drone flew, its distance to the other there then — or, while
// the other stands on its pad (before, between or after its sorties), to that pad. A lost
// drone is nowhere after its last period (`lost`).
double ClosestApproach(const insp::client::FleetFlight& f, const std::set<int>& lost,
                       int* compared) {
  const nlohmann::json plan = nlohmann::json::parse(f.fleet_json);
  std::vector<Eigen::Vector3d> pads;
  for (const auto& d : plan.at("drones"))
    pads.emplace_back(d.at("pad")[0].get<double>(), d.at("pad")[1].get<double>(),
                      d.at("pad")[2].get<double>());
  std::vector<std::map<long, Eigen::Vector3d>> at(f.paths.size());
  for (size_t d = 0; d < f.paths.size(); ++d)
    for (const auto& [t, p] : f.paths[d]) at[d][std::lround(t / kH)] = p;
  double closest = std::numeric_limits<double>::infinity();
  *compared = 0;
  for (size_t d = 0; d < at.size(); ++d) {
    for (size_t o = 0; o < at.size(); ++o) {
      if (o == d) continue;
      const long gone = lost.count(static_cast<int>(o)) && !at[o].empty()
                            ? at[o].rbegin()->first
                            : std::numeric_limits<long>::max();
      for (const auto& [step, p] : at[d]) {
        if (step > gone) continue;
        const auto it = at[o].find(step);
        const Eigen::Vector3d q = it != at[o].end() ? it->second : pads[o];
        closest = std::min(closest, (p - q).norm());
        ++*compared;
      }
    }
  }
  return closest;
}

TEST(FleetServer, TwoDronesShareTheCubeThroughInspectordApartAndComplete) {
  Daemon server(Config(30.0));  // nobody is lost on a slow machine
  const insp::client::FleetFlight f =
      insp::client::FlyFleetOnServer(server.endpoint(), CubeForTwo());
  const insp::mission::FleetReport& r = f.report;
  EXPECT_EQ(r.drones, 2);
  EXPECT_GT(r.sorties, 2);  // a battery swap happened
  EXPECT_TRUE(r.complete);
  EXPECT_EQ(r.collisions, 0);
  EXPECT_TRUE(r.lost_drones.empty());
  EXPECT_TRUE(f.status.done());
  for (const insp::mission::FleetDroneReport& d : r.per_drone) {
    EXPECT_GE(d.sorties.size(), 1u);
    for (const insp::mission::MissionReport& s : d.sorties) EXPECT_EQ(s.end, "complete");
    for (double s : d.sortie_flight_s) EXPECT_LE(s, 0.8 * 60.0 * 0.8) << "a sortie's battery";
  }
  int triangles = 0;
  EXPECT_DOUBLE_EQ(FeasibleCoveragePct(f.status, &triangles), 100.0);
  EXPECT_EQ(triangles, static_cast<int>(CubePlan().m_gp.size()));
  EXPECT_GT(triangles, 100);
  int compared = 0;
  const double closest = ClosestApproach(f, {}, &compared);
  EXPECT_GT(compared, 500);
  EXPECT_GE(closest, kSeparation);
  ASSERT_TRUE(f.status.has_min_separation());
  EXPECT_GE(closest, f.status.min_separation_m() - 1e-9);  // the server saw as close a moment
  EXPECT_GE(r.min_separation_m, kSeparation);
  // The same fleet flown in process (RunSimulatedFleet, the same rule in FleetTraffic) flies
  // the same flight, event for event: the server gives each drone the same inputs in the same
  // order (each drone sees the earlier drones' predictions from the same period).
  insp::mission::FleetRunOptions ro;
  ro.run.latency_s = 0.003;
  ro.run.executive.mpc.time_budget_s = 5.0;
  ro.run.executive.mpc.cold_time_budget_s = 5.0;
  insp::planner::FleetOptions fo;
  fo.drones = 2;
  fo.battery_min = 0.8;
  auto cube = std::make_shared<insp::geometry::World>(insp::geometry::MakeBuiltinScene("cube"));
  const insp::planner::FleetPlan fleet = insp::planner::PlanFleet(*cube, CubePlan(), fo);
  const insp::mission::FleetReport here = insp::mission::RunSimulatedFleet(
      cube, *cube, CubePlan(), fleet, insp::planner::SortiePlans(*cube, CubePlan(), fleet), ro);
  ASSERT_EQ(here.per_drone.size(), r.per_drone.size());
  int events = 0;
  for (size_t d = 0; d < r.per_drone.size(); ++d) {
    ASSERT_EQ(here.per_drone[d].sorties.size(), r.per_drone[d].sorties.size()) << "drone " << d;
    for (size_t q = 0; q < r.per_drone[d].sorties.size(); ++q) {
      const auto& a = here.per_drone[d].sorties[q].events;
      const auto& b = r.per_drone[d].sorties[q].events;
      ASSERT_EQ(a.size(), b.size()) << "drone " << d << " sortie " << q;
      for (size_t e = 0; e < a.size(); ++e, ++events) {
        EXPECT_EQ(a[e].type, b[e].type);
        EXPECT_DOUBLE_EQ(a[e].time_s, b[e].time_s);
        EXPECT_EQ(a[e].triangles, b[e].triangles);
      }
    }
  }
  EXPECT_GT(events, 10);
  EXPECT_DOUBLE_EQ(here.fleet_duration_s, r.fleet_duration_s);
}

// Drone 1 goes silent 15 s into the mission (its thread ends without a word, as a killed
// insp-sim would); after fleet_lost_after_s the server declares it lost and drone 0 flies the
// viewpoints it had left.
TEST(FleetServer, ALostDronesViewpointsAreFlownByTheOtherAndTheFeasibleSetIsCovered) {
  Daemon server(Config(1.5));
  insp::client::FleetFlightOptions o = CubeForTwo();
  o.lose_drone = 1;
  o.lose_at_s = 15.0;
  const insp::client::FleetFlight f = insp::client::FlyFleetOnServer(server.endpoint(), o);
  const insp::mission::FleetReport& r = f.report;
  EXPECT_EQ(r.lost_drones, std::vector<int>{1});
  ASSERT_EQ(f.status.drones_size(), 2);
  EXPECT_TRUE(f.status.drones(1).lost());
  EXPECT_FALSE(f.status.drones(0).lost());
  EXPECT_GT(f.status.drones(0).viewpoints_taken_over(), 0) << f.status.notes();
  EXPECT_EQ(f.status.lost_viewpoints(), 0) << f.status.notes();
  EXPECT_NE(f.status.notes().find("drone 1 lost"), std::string::npos) << f.status.notes();
  EXPECT_TRUE(f.status.done());
  EXPECT_TRUE(r.complete) << f.status.notes();
  EXPECT_EQ(r.collisions, 0);
  // Drone 0 flew more sorties than it was planned: its own and drone 1's rest.
  const nlohmann::json plan = nlohmann::json::parse(f.fleet_json);
  EXPECT_GT(r.per_drone[0].sorties.size(), plan.at("drones")[0].at("sorties").size());
  for (const insp::mission::MissionReport& s : r.per_drone[0].sorties) EXPECT_EQ(s.end, "complete");
  int triangles = 0;
  EXPECT_DOUBLE_EQ(FeasibleCoveragePct(f.status, &triangles), 100.0);
  EXPECT_EQ(triangles, static_cast<int>(CubePlan().m_gp.size()));
  int compared = 0;
  EXPECT_GE(ClosestApproach(f, {1}, &compared), kSeparation);
  EXPECT_GT(compared, 300);
  // The lost drone's session ended with it ("lost"): no mission of the fleet is left flying.
  RpcClient rpc(server.endpoint(), 30.0, 1);
  v1::ListReply list;
  rpc.Call("/insp.v1.Mission/List", v1::ListRequest{}, &list);
  int sessions = 0;
  for (const v1::MissionSummary& m : list.missions()) {
    EXPECT_NE(m.state(), "flying") << m.session();
    ++sessions;
  }
  EXPECT_GE(sessions, 3);  // drone 0's sorties and drone 1's first
}

// The drone that finishes last goes silent in its last sortie, before its last photo, after the
// other drone has flown all of its own (the times from the same fleet flown first without a
// loss: with a fixed latency and an MPC budget no solve reaches, the flight repeats): nobody
// waits for its turn, yet the other drone, asking for a sortie, has it declared lost and flies
// the rest of its viewpoints.
TEST(FleetServer, ADroneLostWhenTheOthersAreDoneIsFoundByTheirAskingForSorties) {
  Daemon server(Config(1.5));
  insp::client::FleetFlightOptions o = CubeForTwo();
  o.battery_min = 0.9;
  const insp::client::FleetFlight reference = insp::client::FlyFleetOnServer(server.endpoint(), o);
  ASSERT_TRUE(reference.report.complete);
  ASSERT_EQ(reference.report.per_drone.size(), 2u);
  const auto& drones = reference.report.per_drone;
  const int last = drones[0].duration_s >= drones[1].duration_s ? 0 : 1;
  const insp::mission::MissionReport& final_sortie = drones[static_cast<size_t>(last)].sorties.back();
  double last_photo = -1.0;
  for (const insp::mission::Event& e : final_sortie.events)
    if (e.type == insp::mission::Event::Type::kPhoto) last_photo = e.time_s;
  const double from = std::max(final_sortie.timeline.front().time_s,
                               drones[static_cast<size_t>(1 - last)].duration_s);
  ASSERT_LT(from + 1.0, last_photo) << "drone " << last << " has nothing left to lose when the "
                                    << "other is done";
  o.lose_drone = last;
  o.lose_at_s = 0.5 * (from + last_photo);
  const insp::client::FleetFlight f = insp::client::FlyFleetOnServer(server.endpoint(), o);
  EXPECT_EQ(f.report.lost_drones, std::vector<int>{last});
  ASSERT_EQ(f.status.drones_size(), 2);
  EXPECT_TRUE(f.status.drones(last).lost());
  EXPECT_GT(f.status.drones(1 - last).viewpoints_taken_over(), 0) << f.status.notes();
  EXPECT_TRUE(f.status.done());
  EXPECT_TRUE(f.report.complete) << f.status.notes();
  int triangles = 0;
  EXPECT_DOUBLE_EQ(FeasibleCoveragePct(f.status, &triangles), 100.0);
  EXPECT_EQ(triangles, static_cast<int>(CubePlan().m_gp.size()));
}

// The fleet's id insp-sim --start-fleet printed ("fleet ID").
std::string StartFleetWithInspSim(const std::string& endpoint) {
  int fds[2];
  if (pipe(fds) != 0) return {};
  const pid_t starter =
      insp::test::Spawn({INSP_SIM, "--server", endpoint, "--world", "cube", "--drones", "2",
                         "--battery-min", "0.8", "--start-fleet"},
                        fds[1]);
  close(fds[1]);
  FILE* out = fdopen(fds[0], "r");
  char line[256] = {0};
  const bool read = fgets(line, sizeof line, out) != nullptr;
  fclose(out);
  if (insp::test::Wait(starter) != 0 || !read) return {};
  const std::string text(line);
  if (text.rfind("fleet ", 0) != 0) return {};
  return text.substr(6, text.find_last_not_of("\n") - 5);
}

// insp-sim's exit status and standard error for `args` (after the program's name).
std::pair<int, std::string> RunInspSim(std::vector<std::string> args) {
  args.insert(args.begin(), INSP_SIM);
  int fds[2];
  EXPECT_EQ(pipe(fds), 0);
  const pid_t sim = insp::test::Spawn(args, -1, fds[1]);
  close(fds[1]);
  std::string err;
  char buffer[512];
  for (ssize_t n; (n = read(fds[0], buffer, sizeof buffer)) > 0;) err.append(buffer, n);
  close(fds[0]);
  return {insp::test::Wait(sim), err};
}

// insp-sim --start-fleet flies nothing: a drone's flight options given to it are refused, each
// named, before any request (the endpoint here has no server). A fleet already planned (one
// drone of it, or one resumed) refuses the options of a fleet's plan: the server keeps those it
// started with.
TEST(FleetServer, InspSimRefusesTheOptionsAFleetWouldIgnore) {
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"--drones", "2", "--start-fleet", "--wind", "1", "--latency", "0.003"},
       "--start-fleet flies nothing: give --wind, --latency"},
      {{"--resume-fleet", "f1", "--swap-time", "30"},
       "--resume-fleet flies a fleet the server planned when it started: --swap-time go"},
      {{"--fleet", "f1", "--drone", "0", "--battery-min", "10", "--reserve", "0.3"},
       "--fleet flies a fleet the server planned when it started: --battery-min, --reserve go"},
  };
  for (const auto& [args, words] : cases) {
    std::vector<std::string> all = {"--server", "tcp://127.0.0.1:1", "--world", "cube"};
    all.insert(all.end(), args.begin(), args.end());
    const auto [status, err] = RunInspSim(all);
    EXPECT_NE(status, 0) << words;
    EXPECT_NE(err.find(words), std::string::npos) << err;
  }
}

// Drones 0 and 1 of `fleet`, an insp-sim process each.
std::vector<pid_t> SpawnFleetDrones(const std::string& endpoint, const std::string& fleet) {
  std::vector<pid_t> drones;
  for (const char* d : {"0", "1"})
    drones.push_back(
        insp::test::Spawn({INSP_SIM, "--server", endpoint, "--world", "cube", "--fleet", fleet,
                           "--drone", d, "--latency", "0.003", "--mpc-budget", "5"}));
  return drones;
}

// FleetStatus of `fleet` asked every 20 ms until `enough` holds of it (or 120 s went by).
template <typename F>
v1::FleetStatusReply WaitForFleet(RpcClient& rpc, const std::string& fleet, F enough) {
  v1::FleetStatusRequest request;
  request.set_fleet(fleet);
  v1::FleetStatusReply status;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  do {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    rpc.Call("/insp.v1.Mission/FleetStatus", request, &status);
  } while (!enough(status) && std::chrono::steady_clock::now() < until);
  return status;
}

// The case: each drone an insp-sim process of its own, drone 1's killed with SIGKILL
// mid-mission. The server declares it lost after fleet_lost_after_s and drone 0's insp-sim flies
// its viewpoints to the end: the fleet's photos cover the feasible set whole.
TEST(FleetServer, AKilledInspSimsViewpointsAreFlownByTheOtherDronesProcess) {
  Daemon server(Config(1.5));
  const std::string fleet = StartFleetWithInspSim(server.endpoint());
  ASSERT_FALSE(fleet.empty());
  const std::vector<pid_t> drones = SpawnFleetDrones(server.endpoint(), fleet);
  RpcClient rpc(server.endpoint(), 30.0, 1);
  // Drone 1 killed once it has flown 10 s of its first sortie.
  v1::FleetStatusReply status = WaitForFleet(rpc, fleet, [](const v1::FleetStatusReply& s) {
    return s.drones(1).flying() && s.drones(1).time_s() >= 10.0;
  });
  ASSERT_GE(status.drones(1).time_s(), 10.0);
  kill(drones[1], SIGKILL);
  EXPECT_EQ(insp::test::Wait(drones[1]), 128 + SIGKILL);
  EXPECT_EQ(insp::test::Wait(drones[0]), 0);  // complete, no collision
  v1::FleetStatusRequest request;
  request.set_fleet(fleet);
  rpc.Call("/insp.v1.Mission/FleetStatus", request, &status);
  EXPECT_TRUE(status.done());
  EXPECT_TRUE(status.drones(1).lost());
  EXPECT_FALSE(status.drones(0).lost());
  EXPECT_GT(status.drones(0).viewpoints_taken_over(), 0) << status.notes();
  EXPECT_EQ(status.lost_viewpoints(), 0) << status.notes();
  int triangles = 0;
  EXPECT_DOUBLE_EQ(FeasibleCoveragePct(status, &triangles), 100.0);
  EXPECT_EQ(triangles, static_cast<int>(CubePlan().m_gp.size()));
  ASSERT_TRUE(status.has_min_separation());
  EXPECT_GE(status.min_separation_m(), kSeparation);
}

// A fleet whose server is killed mid-sortie (issue 17): a new server on the same mission log
// refuses its drones until the fleet is resumed, Mission/ResumeFleet rebuilds it from the log,
// and insp-sim --resume-fleet flies it to the end: every triangle covered before the kill is
// still covered, the feasible set is covered whole (summed here), the drones stay apart, the
// interrupted sortie is ended in the log and its rest flown from its pad.
TEST(FleetServer, AFleetWhoseServerWasKilledIsFlownOnByResumeFleetLosingNothing) {
  const std::filesystem::path db = std::filesystem::temp_directory_path() /
                                   ("insp-fleet-resume-" + std::to_string(getpid()) + ".db");
  std::filesystem::remove(db);
  const std::string config = Config(30.0) + "mission_log: " + db.string() + "\n";
  std::string fleet;
  std::set<int> before;  // covered by the fleet's sorties when the server was killed
  std::vector<std::string> interrupted;
  {
    Daemon first(config);
    fleet = StartFleetWithInspSim(first.endpoint());
    ASSERT_FALSE(fleet.empty());
    const std::vector<pid_t> drones = SpawnFleetDrones(first.endpoint(), fleet);
    RpcClient rpc(first.endpoint(), 30.0, 1);
    // Killed once drone 0 has flown 12 s of a sortie and some triangle is covered.
    const v1::FleetStatusReply status = WaitForFleet(rpc, fleet, [](const v1::FleetStatusReply& s) {
      return s.drones(0).flying() && s.drones(0).time_s() >= 12.0 && s.covered_size() > 0;
    });
    ASSERT_TRUE(status.drones(0).flying());
    first.Kill();
    for (pid_t d : drones) {
      kill(d, SIGKILL);
      insp::test::Wait(d);
    }
    insp::mission::MissionLog log(db.string(), false);
    ASSERT_TRUE(log.Fleet(fleet).has_value());
    for (const insp::mission::LoggedMission& m : log.Missions()) {
      if (m.record.fleet != fleet) continue;
      before.insert(m.progress.covered.begin(), m.progress.covered.end());
      if (!m.done) interrupted.push_back(m.record.id);
    }
    ASSERT_FALSE(before.empty());
    ASSERT_FALSE(interrupted.empty());  // drone 0's sortie at least
  }
  {  // a damaged record (a viewpoint no plan has, a plan changed under its hash): DATA_LOSS
    for (const char* damage :
         {"UPDATE fleets SET state = replace(state, '\"pending\":[', '\"pending\":[[99999],')",
          "UPDATE fleets SET plan_json = replace(plan_json, '\"viewpoints\"', '\"viewpoints\" "
          "')"}) {
      const std::filesystem::path bad = db.string() + "-damaged.db";
      std::filesystem::copy_file(db, bad, std::filesystem::copy_options::overwrite_existing);
      sqlite3* handle = nullptr;
      ASSERT_EQ(sqlite3_open(bad.c_str(), &handle), SQLITE_OK);
      ASSERT_EQ(sqlite3_exec(handle, damage, nullptr, nullptr, nullptr), SQLITE_OK) << damage;
      sqlite3_close(handle);
      Daemon damaged(Config(30.0) + "mission_log: " + bad.string() + "\n");
      RpcClient rpc(damaged.endpoint(), 60.0, 1);
      v1::ResumeFleetRequest request;
      request.set_fleet(fleet);
      v1::StartFleetReply reply;
      try {
        rpc.Call("/insp.v1.Mission/ResumeFleet", request, &reply, 60.0);
        ADD_FAILURE() << "a damaged fleet was resumed: " << damage;
      } catch (const RpcFailure& e) {
        EXPECT_EQ(e.code(), v1::DATA_LOSS) << e.what();
        EXPECT_NE(std::string(e.what()).find("fleet " + fleet + " in the mission log: "),
                  std::string::npos)
            << e.what();
      }
      v1::HealthCheckRequest health;  // and it goes on serving
      v1::HealthCheckReply healthy;
      rpc.Call("/insp.v1.Health/Check", health, &healthy);
      std::filesystem::remove(bad);
    }
  }
  Daemon second(config);
  RpcClient rpc(second.endpoint(), 60.0, 1);
  v1::StartRequest start;  // a drone of it before the fleet is resumed: refused, saying how
  start.set_fleet(fleet);
  v1::StartReply started;
  try {
    rpc.Call("/insp.v1.Mission/Start", start, &started, 60.0);
    ADD_FAILURE() << "a drone of a fleet not resumed was given a sortie";
  } catch (const RpcFailure& e) {
    EXPECT_EQ(e.code(), v1::FAILED_PRECONDITION);
    EXPECT_NE(std::string(e.what()).find("Mission/ResumeFleet"), std::string::npos) << e.what();
  }
  v1::ResumeFleetRequest unknown;
  unknown.set_fleet("fleet-nonesuch");
  v1::StartFleetReply resumed;
  try {
    rpc.Call("/insp.v1.Mission/ResumeFleet", unknown, &resumed, 60.0);
    ADD_FAILURE() << "an unknown fleet was resumed";
  } catch (const RpcFailure& e) {
    EXPECT_EQ(e.code(), v1::NOT_FOUND);
  }
  const std::filesystem::path report_dir = db.string() + "-report";
  const pid_t flyer = insp::test::Spawn(
      {INSP_SIM, "--server", second.endpoint(), "--world", "cube", "--resume-fleet", fleet,
       "--latency", "0.003", "--mpc-budget", "5", "--quiet", "--report", report_dir.string()});
  EXPECT_EQ(insp::test::Wait(flyer), 0) << "the resumed fleet did not complete";
  v1::FleetStatusRequest request;
  request.set_fleet(fleet);
  v1::FleetStatusReply status;
  rpc.Call("/insp.v1.Mission/FleetStatus", request, &status);
  EXPECT_TRUE(status.done());
  const std::set<int> after(status.covered().begin(), status.covered().end());
  for (int t : before) EXPECT_TRUE(after.count(t)) << "triangle " << t << " was lost";
  int triangles = 0;
  EXPECT_DOUBLE_EQ(FeasibleCoveragePct(status, &triangles), 100.0);
  EXPECT_EQ(triangles, static_cast<int>(CubePlan().m_gp.size()));
  ASSERT_TRUE(status.has_min_separation());
  EXPECT_GE(status.min_separation_m(), kSeparation);
  EXPECT_NE(status.notes().find("resumed after the server's restart: drone 0's sortie"),
            std::string::npos)
      << status.notes();
  const nlohmann::json report = nlohmann::json::parse(std::ifstream(report_dir / "report.json"));
  EXPECT_EQ(report.at("collisions").get<int>(), 0);
  EXPECT_TRUE(report.at("complete").get<bool>());
  insp::mission::MissionLog log(db.string(), false);
  for (const std::string& id : interrupted) {
    const auto m = log.Mission(id);
    ASSERT_TRUE(m.has_value());
    EXPECT_EQ(m->end, "interrupted: its fleet flies on (Mission/ResumeFleet)") << id;
  }
  try {  // once resumed it is the server's: not again
    v1::ResumeFleetRequest again;
    again.set_fleet(fleet);
    rpc.Call("/insp.v1.Mission/ResumeFleet", again, &resumed, 60.0);
    ADD_FAILURE() << "a fleet was resumed twice";
  } catch (const RpcFailure& e) {
    EXPECT_EQ(e.code(), v1::FAILED_PRECONDITION);
  }
  std::filesystem::remove_all(report_dir);
}

// Planner/Plan with drones: the fleet and its sortie plans the server sends are the ones
// planned here (PlanFleet, SortiePlans on the same plan), byte for byte.
TEST(FleetServer, AFleetPlannedThroughTheServerIsTheFleetPlannedHere) {
  Daemon server(Config(30.0));
  RpcClient rpc(server.endpoint(), 120.0, 1);
  v1::PlanRequest request;
  request.set_drones(2);
  request.set_battery_min(0.8);
  v1::PlanReply reply;
  rpc.Call("/insp.v1.Planner/Plan", request, &reply, 300.0);
  const insp::geometry::World cube = insp::geometry::MakeBuiltinScene("cube");
  insp::planner::FleetOptions fo;
  fo.drones = 2;
  fo.battery_min = 0.8;
  const insp::planner::FleetPlan fleet = insp::planner::PlanFleet(cube, CubePlan(), fo);
  EXPECT_EQ(reply.fleet_json(), insp::planner::FleetToJson(fleet));
  const auto sorties = insp::planner::SortiePlans(cube, CubePlan(), fleet);
  int compared = 0;
  for (const v1::SortiePlan& s : reply.sorties()) {
    ASSERT_LT(static_cast<size_t>(s.drone()), sorties.size());
    ASSERT_LT(static_cast<size_t>(s.sortie()), sorties[static_cast<size_t>(s.drone())].size());
    EXPECT_EQ(s.plan_json(),
              insp::planner::PlanToJson(
                  sorties[static_cast<size_t>(s.drone())][static_cast<size_t>(s.sortie())]));
    ++compared;
  }
  EXPECT_EQ(compared, static_cast<int>(sorties[0].size() + sorties[1].size()));
  EXPECT_GT(compared, 2);
  request.set_drones(0);  // a fleet option without drones: refused before planning
  try {
    rpc.Call("/insp.v1.Planner/Plan", request, &reply, 300.0);
    ADD_FAILURE() << "drones 0 with battery_min accepted";
  } catch (const RpcFailure& e) {
    EXPECT_EQ(e.code(), v1::INVALID_ARGUMENT);
    EXPECT_NE(std::string(e.what()).find("drones 0 must be in 1"), std::string::npos) << e.what();
  }
}

// Every bad fleet input gets a clear error naming the problem; the server keeps serving.
TEST(FleetServer, BadFleetRequestsGetClearErrors) {
  Daemon server(Config(30.0));
  RpcClient rpc(server.endpoint(), 60.0, 1);
  const auto refused = [&](const std::string& method, const google::protobuf::Message& request,
                           google::protobuf::Message* reply, v1::Code code,
                           const std::string& text) {
    try {
      rpc.Call(method, request, reply, 120.0);
      ADD_FAILURE() << method << " accepted; expected: " << text;
    } catch (const RpcFailure& e) {
      EXPECT_EQ(e.code(), code) << e.what();
      EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
    }
  };
  v1::StartFleetReply fleet;
  v1::StartFleetRequest bad;
  bad.set_drones(0);
  refused("/insp.v1.Mission/StartFleet", bad, &fleet, v1::INVALID_ARGUMENT,
          "drones 0 must be in 1");
  bad.set_drones(17);
  refused("/insp.v1.Mission/StartFleet", bad, &fleet, v1::INVALID_ARGUMENT, "drones 17");
  bad.set_drones(2);
  bad.set_battery_min(std::nan(""));
  refused("/insp.v1.Mission/StartFleet", bad, &fleet, v1::INVALID_ARGUMENT, "battery_min");
  bad.set_battery_min(0.8);
  bad.add_pads()->set_x(std::nan(""));
  refused("/insp.v1.Mission/StartFleet", bad, &fleet, v1::INVALID_ARGUMENT, "1 pads for 2");
  bad.add_pads();
  refused("/insp.v1.Mission/StartFleet", bad, &fleet, v1::INVALID_ARGUMENT, "pad 0");

  v1::StartFleetRequest good;
  good.set_drones(2);
  good.set_battery_min(0.8);
  rpc.Call("/insp.v1.Mission/StartFleet", good, &fleet, 300.0);
  ASSERT_FALSE(fleet.fleet().empty());
  ASSERT_EQ(fleet.drones_size(), 2);
  v1::StartReply started;
  v1::StartRequest start;
  start.set_fleet("fleet-nonesuch");
  refused("/insp.v1.Mission/Start", start, &started, v1::NOT_FOUND, "fleet 'fleet-nonesuch'");
  start.set_fleet(fleet.fleet());
  start.set_drone(2);
  refused("/insp.v1.Mission/Start", start, &started, v1::INVALID_ARGUMENT,
          "drone 2 is not in fleet");
  start.set_drone(-1);
  refused("/insp.v1.Mission/Start", start, &started, v1::INVALID_ARGUMENT, "drone -1");
  start.set_drone(0);
  start.set_plan_id(1);
  refused("/insp.v1.Mission/Start", start, &started, v1::INVALID_ARGUMENT, "plan_id");
  start.set_plan_id(0);
  rpc.Call("/insp.v1.Mission/Start", start, &started, 60.0);
  ASSERT_FALSE(started.session().empty());
  EXPECT_EQ(started.sortie(), 0);
  EXPECT_DOUBLE_EQ(started.time_s(), 0.0);
  refused("/insp.v1.Mission/Start", start, &started, v1::ALREADY_EXISTS, "is flying its sortie");
  // Its Steps: a time away from the fleet's clock, NaN, are refused; the session goes on.
  v1::StepRequest step;
  *step.mutable_state()->mutable_position() = fleet.drones(0).pad();
  step.mutable_state()->mutable_velocity();
  v1::StepReply stepped;
  rpc.set_session(started.session());
  step.set_time_s(7.0);
  refused("/insp.v1.Mission/Step", step, &stepped, v1::INVALID_ARGUMENT, "time_s 7");
  step.set_time_s(std::nan(""));
  refused("/insp.v1.Mission/Step", step, &stepped, v1::INVALID_ARGUMENT, "time");
  // At t 0 every drone is there (drone 1 on its pad): drone 0 flies the period. At the next
  // it waits for drone 1 to reach it (no session of drone 1 yet): fleet_wait, nothing applied.
  step.set_time_s(0.0);
  rpc.Call("/insp.v1.Mission/Step", step, &stepped);
  EXPECT_FALSE(stepped.fleet_wait()) << stepped.solve_status();
  EXPECT_GT(stepped.thrust_n(), 0.0);
  step.set_time_s(kH);
  rpc.Call("/insp.v1.Mission/Step", step, &stepped);
  EXPECT_TRUE(stepped.fleet_wait());
  EXPECT_EQ(stepped.thrust_n(), 0.0);  // no command
  EXPECT_NE(stepped.solve_status().find("waiting for drone 1"), std::string::npos)
      << stepped.solve_status();
  rpc.set_session("");
  v1::FleetStatusRequest status;
  status.set_fleet("fleet-nonesuch");
  v1::FleetStatusReply s;
  refused("/insp.v1.Mission/FleetStatus", status, &s, v1::NOT_FOUND, "fleet 'fleet-nonesuch'");
  status.set_fleet(fleet.fleet());
  rpc.Call("/insp.v1.Mission/FleetStatus", status, &s);
  EXPECT_TRUE(s.drones(0).flying());
  EXPECT_FALSE(s.done());
  v1::HealthCheckReply h;
  rpc.Call("/insp.v1.Health/Check", v1::HealthCheckRequest{}, &h);  // still serving
}

}  // namespace
