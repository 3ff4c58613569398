// The durable mission log over real processes: inspectord killed with SIGKILL mid-mission holds
// exactly the photos the Step replies and the page showed; a new inspectord on the same database
// lists the mission as interrupted, reports it from the log, and `insp-sim --resume` (or
// Mission/Resume for a server-simulated mission) flies it on to the coverage an uninterrupted run
// reaches, losing no triangle covered before the kill. Bad database files and bad Resume requests
// get clear errors.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>
#include <zmq.hpp>

#include "insp/mission/log.h"
#include "insp/v1/health.pb.h"
#include "insp/v1/mission.pb.h"
#include "insp/v1/planner.pb.h"
#include "insp/v1/world.pb.h"
#include "rpc_client.h"
#include "server_flight.h"
#include "support.h"

namespace {

using insp::client::RpcClient;
using insp::client::RpcFailure;
namespace fs = std::filesystem;
namespace v1 = insp::v1;

fs::path Dir() {
  static const fs::path dir = [] {
    const fs::path d = fs::temp_directory_path() / ("insp-resume-test-" + std::to_string(getpid()));
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
  }();
  return dir;
}

std::string Config(const fs::path& db) {
  return "endpoint: tcp://127.0.0.1:*\nws_endpoint: ws://127.0.0.1:*\n"
         "pub_endpoint: tcp://127.0.0.1:*\nscene: cube\nmission_log: " +
         db.string() + "\n";
}

v1::MissionSummary Listed(RpcClient& rpc, const std::string& mission) {
  v1::ListReply list;
  rpc.Call("/insp.v1.Mission/List", v1::ListRequest{}, &list);
  for (const v1::MissionSummary& m : list.missions())
    if (m.session() == mission) return m;
  return {};
}

// The first mission on the list once it has `photos` photos (empty on timeout).
std::string WaitForPhotos(RpcClient& rpc, int photos, double timeout_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < until) {
    v1::ListReply list;
    rpc.Call("/insp.v1.Mission/List", v1::ListRequest{}, &list);
    for (const v1::MissionSummary& m : list.missions())
      if (m.photos() >= photos && !m.done()) return m.session();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return {};
}

v1::ReportReply Report(RpcClient& rpc, const std::string& mission) {
  rpc.set_session(mission);
  v1::ReportReply r;
  rpc.Call("/insp.v1.Mission/Report", v1::ReportRequest{}, &r);
  rpc.set_session("");
  return r;
}

std::set<int> Covered(const v1::ReportReply& r) { return {r.covered().begin(), r.covered().end()}; }

nlohmann::json ReadJson(const fs::path& file) {
  std::ifstream in(file);
  return nlohmann::json::parse(in);
}

// The photo events of Step replies for photos the drone took (mission::PhotoTaken).
std::vector<insp::mission::Event> PhotosIn(const std::vector<insp::mission::Event>& events) {
  std::vector<insp::mission::Event> photos;
  for (const insp::mission::Event& e : events)
    if (insp::mission::PhotoTaken(e)) photos.push_back(e);
  return photos;
}

TEST(Resume, InspSimGoesOnAfterKillNineWithEverythingCoveredAndTheUninterruptedCoverage) {
  const fs::path db = Dir() / "sim.db";
  std::string mission;
  std::set<int> at_kill;
  {
    insp::test::Daemon first(Config(db));
    // insp-sim's flight (FlyOnServer) in this process, with its retries, stopped between two
    // Steps once their replies acknowledged four photos, the last of which covered something
    // (one that covered nothing new is committed with the next event written, log.cc
    // AppendAll): nothing is in flight when the server is killed.
    RpcClient rpc(first.endpoint(), 30.0, 3);
    insp::client::ServerFlightOptions o;
    o.scene = "cube";
    std::vector<insp::mission::Event> acknowledged;
    struct Enough {};
    try {
      insp::client::FlyOnServer(rpc, o, [&](const insp::mission::MissionReport& r) {
        const std::vector<insp::mission::Event> photos = PhotosIn(r.events);
        if (photos.size() < 4 || photos.back().triangles.empty()) return;
        acknowledged = r.events;
        throw Enough{};
      });
      FAIL() << "the mission ended before its fourth photo";
    } catch (const Enough&) {
    }
    mission = rpc.session();
    // Reference: the Step replies' photo events (newly covered triangles, poses).
    const std::vector<insp::mission::Event> photos = PhotosIn(acknowledged);
    std::set<int> covered;
    std::vector<const insp::mission::Event*> rows;  // photos that covered something
    for (const insp::mission::Event& e : photos) {
      covered.insert(e.triangles.begin(), e.triangles.end());
      if (!e.triangles.empty()) rows.push_back(&e);
    }
    // What the page shows: exactly that.
    RpcClient viewer(first.endpoint(), 30.0, 0);
    EXPECT_EQ(Listed(viewer, mission).photos(), static_cast<int>(photos.size()));
    const v1::ReportReply page = Report(viewer, mission);
    EXPECT_EQ(page.photos(), static_cast<int>(photos.size()));
    EXPECT_EQ(Covered(page), covered);
    first.Kill();  // mid-mission
    // What the log committed: exactly the acknowledged photos.
    insp::mission::MissionLog log(db.string(), false);
    const insp::mission::LoggedMission m = *log.Mission(mission);
    EXPECT_EQ(m.State(), "interrupted");
    EXPECT_EQ(m.progress.photos, static_cast<int>(photos.size()));
    at_kill.insert(m.progress.covered.begin(), m.progress.covered.end());
    EXPECT_EQ(at_kill, covered);
    ASSERT_EQ(m.photos.size(), rows.size());
    for (size_t i = 0; i < rows.size(); ++i) {
      EXPECT_EQ(m.photos[i].first, rows[i]->time_s) << "photo " << i;
      EXPECT_EQ(m.photos[i].second.position, rows[i]->pose.position) << "photo " << i;
      EXPECT_EQ(m.photos[i].second.yaw, rows[i]->pose.yaw) << "photo " << i;
      EXPECT_EQ(m.photos[i].second.pitch, rows[i]->pose.pitch) << "photo " << i;
    }
    EXPECT_EQ(m.resume_time_s, rows.back()->time_s);
  }
  insp::test::Daemon second(Config(db));
  RpcClient rpc(second.endpoint(), 30.0, 0);
  const v1::MissionSummary listed = Listed(rpc, mission);
  EXPECT_EQ(listed.state(), "interrupted");
  EXPECT_FALSE(listed.done());
  const v1::ReportReply before = Report(rpc, mission);  // from the log alone
  EXPECT_FALSE(before.done());
  EXPECT_EQ(before.end(), "interrupted");
  EXPECT_EQ(Covered(before), at_kill);

  const fs::path resumed_dir = Dir() / "resumed";
  const pid_t resumed = insp::test::Spawn({INSP_SIM, "--server", second.endpoint(), "--resume",
                                           mission, "--quiet", "--report", resumed_dir.string()});
  EXPECT_EQ(insp::test::Wait(resumed), 0) << "the resumed mission did not complete";
  const v1::ReportReply after = Report(rpc, mission);
  EXPECT_TRUE(after.done());
  EXPECT_EQ(after.end(), "complete");
  const std::set<int> covered = Covered(after);
  for (int t : at_kill) EXPECT_TRUE(covered.count(t)) << "triangle " << t << " was lost";
  EXPECT_GT(after.photos(), before.photos());

  // The same scene flown uninterrupted on the same server.
  const fs::path whole_dir = Dir() / "whole";
  const pid_t whole = insp::test::Spawn({INSP_SIM, "--server", second.endpoint(), "--scene", "cube",
                                         "--quiet", "--report", whole_dir.string()});
  EXPECT_EQ(insp::test::Wait(whole), 0);
  const nlohmann::json w = ReadJson(whole_dir / "report.json");
  const nlohmann::json r = ReadJson(resumed_dir / "report.json");
  EXPECT_NEAR(r["coverage_gp_pct"].get<double>(), w["coverage_gp_pct"].get<double>(), 1e-9);
  EXPECT_NEAR(after.coverage_gp_pct(), w["coverage_gp_pct"].get<double>(), 1e-9);
  EXPECT_EQ(r["collisions"].get<int>(), 0);
  EXPECT_EQ(Listed(rpc, mission).state(), "done");
}

TEST(Resume, AServerSimulatedMissionIsFlownOnByResume) {
  const fs::path db = Dir() / "server-sim.db";
  std::string mission;
  std::set<int> at_kill;
  int logged_photos = 0;
  {
    insp::test::Daemon first(Config(db));
    RpcClient rpc(first.endpoint(), 30.0, 0);
    v1::StartRequest start;
    start.set_simulate(true);
    start.set_speed(4.0);  // paced, so that the kill comes mid-mission
    v1::StartReply started;
    rpc.Call("/insp.v1.Mission/Start", start, &started, 120.0);
    mission = started.session();
    ASSERT_EQ(WaitForPhotos(rpc, 3, 120.0), mission);
    const v1::ReportReply page = Report(rpc, mission);
    first.Kill();
    insp::mission::MissionLog log(db.string(), false);
    const insp::mission::LoggedMission m = *log.Mission(mission);
    EXPECT_EQ(m.State(), "interrupted");
    EXPECT_TRUE(m.record.simulated);
    // Every photo the page showed is committed (events are committed before they are shown);
    // the simulator flies on until the kill, so the log may hold more than the page showed.
    logged_photos = m.progress.photos;
    EXPECT_GE(page.photos(), 3);
    EXPECT_GE(logged_photos, page.photos());
    at_kill.insert(m.progress.covered.begin(), m.progress.covered.end());
    for (int t : Covered(page)) EXPECT_TRUE(at_kill.count(t)) << "shown triangle " << t;
  }
  insp::test::Daemon second(Config(db));
  RpcClient rpc(second.endpoint(), 30.0, 0);
  v1::ResumeRequest request;
  request.set_mission(mission);
  v1::ResumeReply resumed;
  rpc.Call("/insp.v1.Mission/Resume", request, &resumed, 120.0);
  EXPECT_EQ(resumed.session(), mission);
  EXPECT_TRUE(resumed.simulated());
  EXPECT_EQ(resumed.photos(), logged_photos);  // from the log, every committed photo
  EXPECT_GT(resumed.time_s(), 0.0);
  // A second Resume while it flies is refused.
  try {
    v1::ResumeReply again;
    rpc.Call("/insp.v1.Mission/Resume", request, &again);
    ADD_FAILURE() << "resumed twice";
  } catch (const RpcFailure& e) {
    EXPECT_EQ(e.code(), v1::FAILED_PRECONDITION) << e.what();
  }
  v1::ReportReply after;
  for (int i = 0; i < 1200 && !after.done(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    after = Report(rpc, mission);
  }
  ASSERT_TRUE(after.done());
  EXPECT_EQ(after.end(), "complete");
  EXPECT_NEAR(after.coverage_feasible_pct(), 100.0, 1e-9);
  const std::set<int> covered = Covered(after);
  for (int t : at_kill) EXPECT_TRUE(covered.count(t)) << "triangle " << t << " was lost";
  // Done in the log too; a done mission is not resumed.
  EXPECT_EQ(insp::mission::MissionLog(db.string(), false).Mission(mission)->State(), "done");
  try {
    v1::ResumeReply again;
    rpc.Call("/insp.v1.Mission/Resume", request, &again);
    ADD_FAILURE() << "a complete mission resumed";
  } catch (const RpcFailure& e) {
    EXPECT_EQ(e.code(), v1::FAILED_PRECONDITION);
    EXPECT_NE(std::string(e.what()).find("complete"), std::string::npos) << e.what();
  }
}

TEST(Resume, BadRequestsAreRefusedWithTheReason) {
  const fs::path db = Dir() / "bad.db";
  std::string mission;
  {
    insp::test::Daemon first(Config(db));
    RpcClient rpc(first.endpoint(), 30.0, 0);
    v1::StartReply started;
    rpc.Call("/insp.v1.Mission/Start", v1::StartRequest{}, &started, 120.0);
    mission = started.session();
    first.Kill();  // never stepped: interrupted at home
  }
  insp::test::Daemon second(Config(db));
  RpcClient rpc(second.endpoint(), 30.0, 0);
  auto code_of = [&](const std::string& id, std::string* message) {
    v1::ResumeRequest request;
    request.set_mission(id);
    v1::ResumeReply reply;
    try {
      rpc.Call("/insp.v1.Mission/Resume", request, &reply);
    } catch (const RpcFailure& e) {
      *message = e.what();
      return e.code();
    }
    return v1::OK;
  };
  std::string why;
  EXPECT_EQ(code_of("0123456789abcdef", &why), v1::NOT_FOUND);
  EXPECT_EQ(code_of("", &why), v1::INVALID_ARGUMENT);
  // Another world loaded: refused, naming the mission's scene.
  insp::client::LoadScene(rpc, "cube-clutter", true);
  EXPECT_EQ(code_of(mission, &why), v1::FAILED_PRECONDITION);
  EXPECT_NE(why.find("'cube'"), std::string::npos) << why;
  // The cube again: it goes on from home, with nothing covered.
  insp::client::LoadScene(rpc, "cube");
  v1::ResumeRequest request;
  request.set_mission(mission);
  v1::ResumeReply resumed;
  rpc.Call("/insp.v1.Mission/Resume", request, &resumed);
  EXPECT_EQ(resumed.photos(), 0);
  EXPECT_EQ(resumed.time_s(), 0.0);
  EXPECT_FALSE(resumed.simulated());
  // A server without a log has nothing to resume.
  insp::test::Daemon plain(
      "endpoint: tcp://127.0.0.1:*\nws_endpoint: ws://127.0.0.1:*\n"
      "pub_endpoint: tcp://127.0.0.1:*\nscene: cube\n");
  RpcClient other(plain.endpoint(), 30.0, 0);
  v1::ResumeReply none;
  try {
    other.Call("/insp.v1.Mission/Resume", request, &none);
    ADD_FAILURE() << "resumed without a log";
  } catch (const RpcFailure& e) {
    EXPECT_EQ(e.code(), v1::FAILED_PRECONDITION);
    EXPECT_NE(std::string(e.what()).find("mission_log"), std::string::npos) << e.what();
  }
}

// A fleet's sortie in the log of a killed server is not resumed alone (it would fly blind to
// the fleet's other drones): Resume refuses it naming the fleet and the drone.
TEST(Resume, AFleetsSortieIsNotResumedAlone) {
  const fs::path db = Dir() / "fleet.db";
  std::string fleet, sortie;
  {
    insp::test::Daemon first(Config(db));
    RpcClient rpc(first.endpoint(), 30.0, 0);
    v1::StartFleetRequest request;  // the client's current world: the cube
    request.set_drones(2);
    v1::StartFleetReply started_fleet;
    rpc.Call("/insp.v1.Mission/StartFleet", request, &started_fleet, 300.0);
    fleet = started_fleet.fleet();
    v1::StartRequest start;
    start.set_fleet(fleet);
    start.set_drone(1);
    v1::StartReply started;
    rpc.Call("/insp.v1.Mission/Start", start, &started, 120.0);
    sortie = started.session();
    ASSERT_FALSE(sortie.empty());
    first.Kill();  // the sortie never stepped: interrupted on its pad
  }
  insp::test::Daemon second(Config(db));
  RpcClient rpc(second.endpoint(), 30.0, 0);
  EXPECT_EQ(Listed(rpc, sortie).session(), sortie);  // the log lists it
  v1::ResumeRequest request;
  request.set_mission(sortie);
  v1::ResumeReply reply;
  try {
    rpc.Call("/insp.v1.Mission/Resume", request, &reply);
    ADD_FAILURE() << "a sortie was resumed alone";
  } catch (const RpcFailure& e) {
    EXPECT_EQ(e.code(), v1::FAILED_PRECONDITION);
    EXPECT_NE(std::string(e.what()).find("drone 1's sortie of fleet " + fleet),
              std::string::npos)
        << e.what();
  }
}

// The order the tests above rely on, seen from outside: a Step's events are committed before a
// viewer sees the Step. Another connection holds the log's write lock (BEGIN IMMEDIATE) while a
// Step reporting an obstacle (an obstacle_learned event, a row) is served: while its commit
// waits, Watch shows the mission as before the Step (looked at for 1 s, well within the log's
// 5 s busy timeout); once the lock goes, the reply, then Watch, show it and the log holds it.
TEST(Resume, AViewerSeesAStepOnlyOnceItsEventsAreCommitted) {
  const fs::path db = Dir() / "order.db";
  insp::test::Daemon server(Config(db));
  RpcClient rpc(server.endpoint(), 30.0, 0);
  v1::StartReply started;
  rpc.Call("/insp.v1.Mission/Start", v1::StartRequest{}, &started, 120.0);
  rpc.set_session(started.session());
  ASSERT_EQ(rpc.Exchange(insp::test::StepEnvelope(started.session(), "o-0", started, 0.0)).code(),
            v1::OK);
  sqlite3* lock = nullptr;
  ASSERT_EQ(sqlite3_open(db.c_str(), &lock), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(lock, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr), SQLITE_OK);
  v1::RequestEnvelope e = insp::test::StepEnvelope(started.session(), "o-1", started, 0.05);
  v1::StepRequest step;
  ASSERT_TRUE(step.ParseFromString(e.payload()));
  v1::Ellipsoid* o = step.add_obstacles();  // far from the cube and the drone
  o->mutable_centre()->set_x(40.0);
  o->mutable_centre()->set_y(40.0);
  o->mutable_centre()->set_z(1.0);
  o->mutable_radii()->set_x(1.0);
  o->mutable_radii()->set_y(1.0);
  o->mutable_radii()->set_z(1.0);
  e.set_payload(step.SerializeAsString());
  zmq::context_t context;
  zmq::socket_t dealer(context, zmq::socket_type::dealer);
  dealer.connect(server.endpoint());
  dealer.set(zmq::sockopt::rcvtimeo, 20000);
  dealer.send(zmq::buffer(e.SerializeAsString()));
  int looks = 0;
  for (const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(1);
       std::chrono::steady_clock::now() < until; ++looks) {
    v1::WatchReply w;
    rpc.Call("/insp.v1.Mission/Watch", v1::WatchRequest{}, &w);
    ASSERT_EQ(w.time_s(), 0.0) << "shown before its events were committed";
    ASSERT_EQ(w.known_obstacles_size(), 0) << "shown before its events were committed";
  }
  EXPECT_GT(looks, 0);
  ASSERT_EQ(sqlite3_exec(lock, "ROLLBACK", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(lock);
  zmq::message_t m;
  ASSERT_TRUE(dealer.recv(m));
  v1::ReplyEnvelope r;
  ASSERT_TRUE(r.ParseFromArray(m.data(), static_cast<int>(m.size())));
  ASSERT_EQ(r.code(), v1::OK) << r.message();
  v1::StepReply reply;
  ASSERT_TRUE(reply.ParseFromString(r.payload()));
  std::vector<std::string> types;
  for (const v1::Event& event : reply.events()) types.push_back(event.type());
  EXPECT_EQ(types, std::vector<std::string>{"obstacle_learned"});
  v1::WatchReply w;
  rpc.Call("/insp.v1.Mission/Watch", v1::WatchRequest{}, &w);
  EXPECT_EQ(w.time_s(), 0.05);
  EXPECT_EQ(w.known_obstacles_size(), 1);
  server.Kill();
  const insp::mission::LoggedMission logged =
      *insp::mission::MissionLog(db.string(), false).Mission(started.session());
  EXPECT_EQ(logged.events, 1);
  EXPECT_EQ(logged.progress.obstacles.size(), 1u);
}

// A server busy with a mission flown to its first photo that covered something (committed at
// once, as above) and a Step of it held in its MPC solve (the solver host frozen).
struct BusyServer {
  BusyServer(const fs::path& log, double grace_s)
      : db(log),
        server(Config(db) + "solver_hosts: 1\nmax_in_flight_per_session: 1\nshutdown_grace_s: " +
               std::to_string(grace_s) + "\n"),
        rpc(server.endpoint(), 30.0, 3) {}
  fs::path db;
  insp::test::Daemon server;
  RpcClient rpc;
  std::string mission;
  std::vector<insp::mission::Event> acknowledged;  // by the Step replies
  zmq::context_t context;
  std::vector<zmq::socket_t> steps;
  zmq::socket_t* held = nullptr;  // the Step in flight
  std::unique_ptr<insp::test::Frozen> frozen;
};

v1::ReplyEnvelope ReplyOn(zmq::socket_t& socket) {
  zmq::message_t m;
  v1::ReplyEnvelope r;
  if (socket.recv(m)) r.ParseFromArray(m.data(), static_cast<int>(m.size()));
  return r;
}

void HoldAStep(BusyServer* b) {
  insp::client::ServerFlightOptions o;
  o.scene = "cube";
  double t = 0.0;
  struct Enough {};
  try {
    insp::client::FlyOnServer(b->rpc, o, [&](const insp::mission::MissionReport& r) {
      const std::vector<insp::mission::Event> photos = PhotosIn(r.events);
      if (photos.empty() || photos.back().triangles.empty()) return;
      b->acknowledged = r.events;
      t = r.duration_s;
      throw Enough{};
    });
    FAIL() << "the mission ended before its first photo";
  } catch (const Enough&) {
  }
  b->mission = b->rpc.session();
  v1::StartReply here;  // a Step from where the last photo was taken, at rest
  const insp::geometry::Vec3 p = PhotosIn(b->acknowledged).back().pose.position;
  here.mutable_home()->set_x(p.x());
  here.mutable_home()->set_y(p.y());
  here.mutable_home()->set_z(p.z());
  const std::vector<pid_t> hosts = insp::test::ChildrenOf(b->server.pid());
  ASSERT_EQ(hosts.size(), 1u);
  for (int i = 0; i < 2; ++i) {
    b->steps.emplace_back(b->context, zmq::socket_type::dealer);
    b->steps.back().connect(b->server.endpoint());
    b->steps.back().set(zmq::sockopt::rcvtimeo, 20000);
  }
  b->frozen = std::make_unique<insp::test::Frozen>(hosts);
  // Two Steps: one is served (held in its solve), the other refused (max_in_flight_per_session
  // 1) — the signal that one is in flight.
  for (size_t i = 0; i < 2; ++i)
    b->steps[i].send(zmq::buffer(
        insp::test::StepEnvelope(b->mission, "held-" + std::to_string(i), here, t + 0.05)
            .SerializeAsString()));
  zmq::pollitem_t items[] = {{b->steps[0].handle(), 0, ZMQ_POLLIN, 0},
                             {b->steps[1].handle(), 0, ZMQ_POLLIN, 0}};
  ASSERT_EQ(zmq::poll(items, 2, std::chrono::milliseconds(20000)), 1);
  const size_t refused_at = (items[0].revents & ZMQ_POLLIN) ? 0 : 1;
  ASSERT_EQ(ReplyOn(b->steps[refused_at]).code(), v1::RESOURCE_EXHAUSTED);
  b->held = &b->steps[1 - refused_at];
}

// SIGTERM, then requests until one is refused UNAVAILABLE: the server's signal that it drains.
v1::Code TerminatedAndRefusing(BusyServer& b) {
  EXPECT_EQ(kill(b.server.pid(), SIGTERM), 0);
  RpcClient late(b.server.endpoint(), 5.0, 0);
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (std::chrono::steady_clock::now() < until) {
    try {
      v1::HealthCheckReply h;
      late.Call("/insp.v1.Health/Check", v1::HealthCheckRequest{}, &h);
    } catch (const RpcFailure& e) {
      return e.code();
    }
  }
  return v1::OK;
}

// The acknowledged events' photos (taken), rows (every event but a photo that covered nothing
// new) and covered triangles.
struct Acknowledged {
  int photos = 0, rows = 0;
  std::set<int> covered;
};
Acknowledged Count(const std::vector<insp::mission::Event>& events) {
  Acknowledged a;
  for (const insp::mission::Event& e : events) {
    a.photos += insp::mission::PhotoTaken(e) ? 1 : 0;
    const bool photo = e.type == insp::mission::Event::Type::kPhoto;
    a.rows += photo && e.triangles.empty() ? 0 : 1;
    if (photo) a.covered.insert(e.triangles.begin(), e.triangles.end());
  }
  return a;
}

// SIGTERM on the busy server, with a Plan of another client sent too: it stops taking work,
// answers the held Step once its solve can finish and the Plan (or refuses it), exits 0, and
// the log reopens with every event the Step replies acknowledged, no more and no less.
TEST(Resume, SigtermOnABusyServerFinishesItsRequestsAndLosesNothingAcknowledged) {
  BusyServer b(Dir() / "sigterm.db", 15.0);
  HoldAStep(&b);
  if (HasFatalFailure()) return;
  zmq::socket_t planner(b.context, zmq::socket_type::dealer);
  planner.connect(b.server.endpoint());
  planner.set(zmq::sockopt::rcvtimeo, 20000);
  v1::RequestEnvelope plan;
  plan.set_method("/insp.v1.Planner/Plan");
  plan.set_request_id("plan-1");
  plan.set_api_version(1);
  plan.set_payload(v1::PlanRequest{}.SerializeAsString());
  planner.send(zmq::buffer(plan.SerializeAsString()));

  EXPECT_EQ(TerminatedAndRefusing(b), v1::UNAVAILABLE) << "requests still taken after SIGTERM";
  b.frozen->Release();
  const v1::ReplyEnvelope answered = ReplyOn(*b.held);
  ASSERT_EQ(answered.code(), v1::OK) << "the Step in flight: " << answered.message();
  v1::StepReply last;
  ASSERT_TRUE(last.ParseFromString(answered.payload()));
  for (const v1::Event& e : last.events()) {
    insp::mission::Event event;
    ASSERT_TRUE(insp::mission::ParseEventType(e.type(), &event.type)) << e.type();
    event.triangles.assign(e.triangles().begin(), e.triangles().end());
    event.detail = e.detail();
    b.acknowledged.push_back(event);
  }
  const v1::ReplyEnvelope planned = ReplyOn(planner);
  EXPECT_TRUE(planned.code() == v1::OK || planned.code() == v1::UNAVAILABLE)
      << planned.code() << " " << planned.message();
  std::string rest;
  EXPECT_EQ(b.server.Terminate(&rest), 0) << rest;
  EXPECT_NE(rest.find("inspectord stopped"), std::string::npos) << rest;

  const Acknowledged a = Count(b.acknowledged);
  const insp::mission::LoggedMission m =
      *insp::mission::MissionLog(b.db.string(), false).Mission(b.mission);
  EXPECT_EQ(m.State(), "interrupted");  // resumable
  EXPECT_EQ(m.events, a.rows);
  EXPECT_EQ(m.progress.photos, a.photos);
  EXPECT_EQ(std::set<int>(m.progress.covered.begin(), m.progress.covered.end()), a.covered);
}

// A request still running shutdown_grace_s after SIGTERM is refused UNAVAILABLE then (the held
// Step's solve cannot finish until its host is let go); the server exits 0 once it returns, and
// the log holds every acknowledged event (the refused Step's may be there too: committed after
// its refusal, never acknowledged).
TEST(Resume, SigtermRefusesWhatIsStillRunningAfterTheGraceAndExitsZero) {
  BusyServer b(Dir() / "sigterm-grace.db", 1.0);
  HoldAStep(&b);
  if (HasFatalFailure()) return;
  const auto signalled = std::chrono::steady_clock::now();
  ASSERT_EQ(kill(b.server.pid(), SIGTERM), 0);
  const v1::ReplyEnvelope refused = ReplyOn(*b.held);
  EXPECT_EQ(refused.code(), v1::UNAVAILABLE) << refused.message();
  EXPECT_NE(refused.message().find("shutting down"), std::string::npos) << refused.message();
  // Within the grace (1 s) and the poll period, generously on a loaded machine.
  EXPECT_LT(std::chrono::steady_clock::now() - signalled, std::chrono::seconds(10));
  b.frozen->Release();
  std::string rest;
  EXPECT_EQ(b.server.Terminate(&rest), 0) << rest;
  const Acknowledged a = Count(b.acknowledged);
  const insp::mission::LoggedMission m =
      *insp::mission::MissionLog(b.db.string(), false).Mission(b.mission);
  EXPECT_EQ(m.State(), "interrupted");
  EXPECT_GE(m.events, a.rows);
  EXPECT_GE(m.progress.photos, a.photos);
  for (int t : a.covered)
    EXPECT_TRUE(std::count(m.progress.covered.begin(), m.progress.covered.end(), t))
        << "triangle " << t << " was lost";
}

// inspectord with a log it cannot use stops at once with a message naming the file.
std::string StartFails(const fs::path& db, int* status) {
  const fs::path config = Dir() / "bad-log.yaml", out = Dir() / "bad-log.out";
  std::ofstream(config) << Config(db);
  std::FILE* f = std::fopen(out.c_str(), "w");
  const pid_t pid =
      insp::test::Spawn({INSPECTORD, "--config", config.string()}, fileno(f), fileno(f));
  *status = insp::test::Wait(pid);
  std::fclose(f);
  std::ifstream in(out);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(Resume, ACorruptOrUnreachableLogStopsInspectordWithAClearError) {
  int status = 0;
  const fs::path text = Dir() / "notes.db";
  std::ofstream(text) << "not a database at all" << std::string(8192, '#');
  std::string out = StartFails(text, &status);
  EXPECT_EQ(status, 1) << out;
  EXPECT_NE(out.find(text.string()), std::string::npos) << out;
  EXPECT_NE(out.find("not a database"), std::string::npos) << out;
  out = StartFails(Dir() / "no" / "such" / "dir" / "m.db", &status);
  EXPECT_EQ(status, 1) << out;
  EXPECT_NE(out.find("does not exist"), std::string::npos) << out;
  // The file is untouched: still not a database, nothing written over it.
  std::ifstream in(text);
  std::string first;
  std::getline(in, first);
  EXPECT_EQ(first.rfind("not a database at all", 0), 0u);
}

}  // namespace
