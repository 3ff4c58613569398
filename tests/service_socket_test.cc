// inspectord over real sockets: a child inspectord on a free loopback port, insp-sim missions
// against it, every kind of bad input answered with the right code while a mission keeps
// running, de-duplication of a retried Step, and a clean SIGTERM.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Dense>
#include <functional>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "insp/v1/health.pb.h"
#include "insp/v1/mission.pb.h"
#include "insp/v1/world.pb.h"
#include "rpc_client.h"
#include "support.h"

#include <zmq.hpp>

namespace {

using insp::client::RpcClient;
using insp::client::RpcFailure;
namespace v1 = insp::v1;
using insp::test::Daemon;
using insp::test::Spawn;
using insp::test::StepEnvelope;
using insp::test::Wait;
using insp::test::ZwsClient;

Daemon& Server() {
  static Daemon d(
      "endpoint: tcp://127.0.0.1:*\nws_endpoint: ws://127.0.0.1:*\n"
      "pub_endpoint: tcp://127.0.0.1:*\nworkers: 4\nmax_message_bytes: 1048576\n"
      "take_off_spacing_s: 0\n");  // (tested in limits_test)
  return d;
}

int RunSim(const std::string& scene, const std::string& method, const std::string& dir) {
  return Wait(Spawn({INSP_SIM, "--server", Server().endpoint(), "--scene", scene, "--method",
                     method, "--report", dir, "--quiet"}));
}

nlohmann::json ReadJson(const std::string& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

TEST(Inspectord, HealthAnswers) {
  RpcClient rpc(Server().endpoint(), 5.0, 1);
  v1::HealthCheckReply h;
  rpc.Call("/insp.v1.Health/Check", v1::HealthCheckRequest{}, &h);
  EXPECT_EQ(h.status(), v1::HealthCheckReply::SERVING);
  EXPECT_EQ(h.api_version(), 1u);
}

TEST(Inspectord, TwoConcurrentCubeMissionsViaInspSimBothComplete) {
  const std::string dir = std::filesystem::temp_directory_path() / "insp-sim-test";
  int a = -1, b = -1;
  std::thread first([&] { a = RunSim("cube", "online", dir + "/online"); });
  std::thread second([&] { b = RunSim("cube", "p2p", dir + "/p2p"); });
  first.join();
  second.join();
  EXPECT_EQ(a, 0);
  EXPECT_EQ(b, 0);
  for (const char* m : {"online", "p2p"}) {
    const nlohmann::json r = ReadJson(dir + "/" + m + "/report.json");
    EXPECT_TRUE(r["complete"].get<bool>()) << m;
    EXPECT_DOUBLE_EQ(r["coverage_feasible_pct"].get<double>(), 100.0) << m;
    EXPECT_EQ(r["collisions"].get<int>(), 0) << m;
  }
}

// A session of our own for the bad-input and retry tests.
template <typename Request, typename Reply = v1::StartReply>
v1::Code CodeOf(RpcClient& rpc, const std::string& method, const Request& request) {
  try {
    Reply reply;
    rpc.Call(method, request, &reply);
    return v1::OK;
  } catch (const RpcFailure& e) {
    return e.code();
  }
}

std::string StartMission(RpcClient& rpc, v1::StartReply* started) {
  insp::client::LoadScene(rpc, "cube");
  v1::StartRequest start;
  start.set_method(v1::P2P);
  rpc.Call("/insp.v1.Mission/Start", start, started, 120.0);
  return started->session();
}

TEST(Inspectord, EveryBadInputGetsTheRightCodeAndTheMissionKeepsRunning) {
  RpcClient rpc(Server().endpoint(), 20.0, 0);
  v1::StartReply started;
  const std::string session = StartMission(rpc, &started);
  ASSERT_EQ(rpc.Exchange(StepEnvelope(session, "ok-1", started, 0.0)).code(), v1::OK);

  auto code_of_bytes = [&](const std::string& bytes) {
    v1::ReplyEnvelope r;
    EXPECT_TRUE(r.ParseFromString(rpc.ExchangeBytes(bytes)));
    return r.code();
  };
  EXPECT_EQ(code_of_bytes("\xff\xfe garbage \x01\x02"), v1::INVALID_ARGUMENT);
  const std::string whole = StepEnvelope(session, "cut", started, 0.05).SerializeAsString();
  EXPECT_EQ(code_of_bytes(whole.substr(0, whole.size() / 2)), v1::INVALID_ARGUMENT);
  EXPECT_EQ(code_of_bytes(std::string(2 << 20, 'x')), v1::RESOURCE_EXHAUSTED);  // 2 MiB > 1 MiB

  v1::RequestEnvelope unknown = StepEnvelope(session, "u", started, 0.05);
  unknown.set_method("/insp.v1.Mission/Teleport");
  EXPECT_EQ(rpc.Exchange(unknown).code(), v1::UNIMPLEMENTED);
  v1::RequestEnvelope wrong_session = StepEnvelope("not-a-session", "w", started, 0.05);
  EXPECT_EQ(rpc.Exchange(wrong_session).code(), v1::NOT_FOUND);
  v1::RequestEnvelope old_api = StepEnvelope(session, "v", started, 0.05);
  old_api.set_api_version(7);
  EXPECT_EQ(rpc.Exchange(old_api).code(), v1::FAILED_PRECONDITION);
  v1::RequestEnvelope not_a_step = StepEnvelope(session, "p", started, 0.05);
  not_a_step.set_payload("\x0a\xff\xff\xff");
  EXPECT_EQ(rpc.Exchange(not_a_step).code(), v1::INVALID_ARGUMENT);
  const v1::ReplyEnvelope nan = rpc.Exchange(StepEnvelope(session, "nan", started, 0.05, NAN));
  EXPECT_EQ(nan.code(), v1::INVALID_ARGUMENT);
  EXPECT_NE(nan.message().find("not finite"), std::string::npos) << nan.message();
  v1::LoadSceneRequest no_scene;
  no_scene.set_scene("moon-base");
  try {
    v1::WorldInfo info;
    rpc.Call("/insp.v1.World/LoadScene", no_scene, &info);
    ADD_FAILURE() << "an unknown scene was accepted";
  } catch (const RpcFailure& e) {
    EXPECT_EQ(e.code(), v1::NOT_FOUND);
  }
  v1::LoadMeshRequest broken;
  broken.set_data("solid nothing\nendsolid nothing\n");
  broken.set_format("stl");
  try {
    v1::WorldInfo info;
    rpc.Call("/insp.v1.World/LoadMesh", broken, &info, 60.0);
    ADD_FAILURE() << "an empty mesh was accepted";
  } catch (const RpcFailure& e) {
    EXPECT_EQ(e.code(), v1::INVALID_ARGUMENT) << e.what();
  }
  // Found by fuzz/fuzz_request: an error message that echoes the file's raw bytes was not
  // UTF-8, so the reply itself could not be parsed. Now the bad bytes show as '?'.
  v1::LoadMeshRequest raw;
  raw.set_data("solide\xf6\x8a\x61 tfc normal 0 0 1\nouter loop\n");
  raw.set_format("stl");
  v1::RequestEnvelope raw_request = StepEnvelope(session, "raw", started, 0.0);
  raw_request.set_method("/insp.v1.World/LoadMesh");
  raw_request.set_session("");
  raw_request.set_payload(raw.SerializeAsString());
  const v1::ReplyEnvelope raw_reply = rpc.Exchange(raw_request, 60.0);
  EXPECT_EQ(raw_reply.code(), v1::INVALID_ARGUMENT) << raw_reply.message();
  EXPECT_EQ(raw_reply.message().find('\xf6'), std::string::npos) << raw_reply.message();
  EXPECT_NE(raw_reply.message().find("e??a"), std::string::npos) << raw_reply.message();  // echoed
  v1::LoadMeshRequest device;  // would never end as a mesh file; no data_dirs here anyway
  device.set_path("/dev/zero");
  try {
    v1::WorldInfo info;
    rpc.Call("/insp.v1.World/LoadMesh", device, &info, 10.0);
    ADD_FAILURE() << "/dev/zero was read as a mesh";
  } catch (const RpcFailure& e) {
    EXPECT_EQ(e.code(), v1::PERMISSION_DENIED) << e.what();
  }
  // Scans to a mission that does not sense, and bad sensing options at Start.
  auto with_scan = [&](const std::string& to, const std::string& id, const v1::StartReply& of,
                       double t) {
    v1::RequestEnvelope step = StepEnvelope(to, id, of, t);
    v1::StepRequest body;
    EXPECT_TRUE(body.ParseFromString(step.payload()));
    const float point[3] = {1.0f, 2.0f, 3.0f};
    body.add_scans()->set_points(std::string(reinterpret_cast<const char*>(point), 12));
    step.set_payload(body.SerializeAsString());
    return step;
  };
  const v1::ReplyEnvelope unsensed = rpc.Exchange(with_scan(session, "scan", started, 0.05));
  EXPECT_EQ(unsensed.code(), v1::FAILED_PRECONDITION) << unsensed.message();
  EXPECT_NE(unsensed.message().find("not sensed"), std::string::npos) << unsensed.message();
  for (auto set : std::vector<std::function<void(v1::StartRequest*)>>{
           [](v1::StartRequest* r) { r->set_obstacles("telepathy"); },
           [](v1::StartRequest* r) { r->set_sensor_noise_sigma_m(0.05); },  // oracle
           [](v1::StartRequest* r) {
             r->set_obstacles("sensed");
             r->set_sensor_range_m(5000.0);
           },
           [](v1::StartRequest* r) {
             r->set_obstacles("sensed");
             r->set_sensor_noise_sigma_m(NAN);
           }}) {
    v1::StartRequest bad;
    set(&bad);
    EXPECT_EQ((CodeOf<v1::StartRequest, v1::StartReply>(rpc, "/insp.v1.Mission/Start", bad)),
              v1::INVALID_ARGUMENT);
  }
  {
    RpcClient sensing(Server().endpoint(), 20.0, 0);
    insp::client::LoadScene(sensing, "cube");
    v1::StartRequest start;
    start.set_obstacles("sensed");
    start.set_sensor_noise_sigma_m(0.05);
    v1::StartReply sensed;
    sensing.Call("/insp.v1.Mission/Start", start, &sensed, 120.0);
    EXPECT_EQ(sensed.obstacles(), "sensed");
    const v1::ReplyEnvelope scanned =
        sensing.Exchange(with_scan(sensed.session(), "scan-ok", sensed, 0.0));
    EXPECT_EQ(scanned.code(), v1::OK) << scanned.message();
  }
  // The mission is still served.
  const v1::ReplyEnvelope after = rpc.Exchange(StepEnvelope(session, "ok-2", started, 0.05));
  EXPECT_EQ(after.code(), v1::OK) << after.message();
  v1::HealthCheckReply h;
  rpc.Call("/insp.v1.Health/Check", v1::HealthCheckRequest{}, &h);
  EXPECT_EQ(h.status(), v1::HealthCheckReply::SERVING);
}

TEST(Inspectord, ARetriedStepIsAnsweredFromTheCacheNotRunTwice) {
  RpcClient rpc(Server().endpoint(), 20.0, 0);
  v1::StartReply started;
  const std::string session = StartMission(rpc, &started);
  const v1::ReplyEnvelope first = rpc.Exchange(StepEnvelope(session, "step-1", started, 0.0));
  const v1::ReplyEnvelope again = rpc.Exchange(StepEnvelope(session, "step-1", started, 0.0));
  ASSERT_EQ(first.code(), v1::OK);
  // Byte-identical, measured solve time included: the MPC did not solve again.
  EXPECT_EQ(first.SerializeAsString(), again.SerializeAsString());
  const v1::ReplyEnvelope next = rpc.Exchange(StepEnvelope(session, "step-2", started, 0.05));
  v1::StepReply a, b;
  ASSERT_TRUE(a.ParseFromString(first.payload()) && b.ParseFromString(next.payload()));
  EXPECT_NE(a.solve_time_s(), b.solve_time_s());  // a new request is run
}

// A client that timed out resends on a fresh socket (Lazy Pirate) while the first copy is
// still being served: the copy waits for that reply instead of running the Step again. Four
// copies at once, in whatever order they arrive: one is served (its solve waits for the frozen
// host), two wait for it (max_in_flight_per_session 2), the fourth is refused at once — the
// server's signal that the others are served or waiting.
TEST(Inspectord, ARetryArrivingWhileItsFirstCopyIsServedGetsItsReply) {
  RpcClient rpc(Server().endpoint(), 20.0, 0);
  v1::StartReply started;
  const std::string session = StartMission(rpc, &started);
  const std::vector<pid_t> hosts = insp::test::ChildrenOf(Server().pid());
  ASSERT_FALSE(hosts.empty()) << "no solver host";
  const std::string step = StepEnvelope(session, "held-1", started, 0.0).SerializeAsString();
  zmq::context_t context;
  std::vector<zmq::socket_t> copies;
  for (int i = 0; i < 4; ++i) {
    copies.emplace_back(context, zmq::socket_type::dealer);
    copies.back().connect(Server().endpoint());
    copies.back().set(zmq::sockopt::rcvtimeo, 20000);
  }
  insp::test::Frozen frozen(hosts);  // the Step's MPC solve waits for its host
  for (zmq::socket_t& copy : copies) copy.send(zmq::buffer(step));
  const auto reply = [](zmq::socket_t& socket) {
    zmq::message_t m;
    v1::ReplyEnvelope r;
    if (socket.recv(m)) r.ParseFromArray(m.data(), static_cast<int>(m.size()));
    return r;
  };
  std::vector<zmq::pollitem_t> items;
  for (zmq::socket_t& copy : copies) items.push_back({copy.handle(), 0, ZMQ_POLLIN, 0});
  ASSERT_EQ(zmq::poll(items.data(), items.size(), std::chrono::milliseconds(20000)), 1);
  size_t refused_at = 0;
  while (!(items[refused_at].revents & ZMQ_POLLIN)) ++refused_at;
  const v1::ReplyEnvelope refused = reply(copies[refused_at]);
  EXPECT_EQ(refused.code(), v1::RESOURCE_EXHAUSTED) << refused.message();
  // Three of the four workers held; everyone else is still served.
  RpcClient other(Server().endpoint(), 5.0, 0);
  v1::HealthCheckReply h;
  other.Call("/insp.v1.Health/Check", v1::HealthCheckRequest{}, &h);
  EXPECT_EQ(h.status(), v1::HealthCheckReply::SERVING);
  frozen.Release();
  std::vector<v1::ReplyEnvelope> answered;
  for (size_t i = 0; i < copies.size(); ++i)
    if (i != refused_at) answered.push_back(reply(copies[i]));
  ASSERT_EQ(answered.size(), 3u);
  EXPECT_EQ(answered[0].code(), v1::OK) << answered[0].message();
  // Byte-identical, measured solve time included: the MPC solved once.
  for (const v1::ReplyEnvelope& r : answered)
    EXPECT_EQ(r.SerializeAsString(), answered[0].SerializeAsString());
}

TEST(Inspectord, TheWebSocketEndpointAnswersHealthOverZws2) {
  ZwsClient ws(Server().ws_endpoint());
  ws.Send(0, "");  // our routing id: none
  uint8_t flags = 0xff;
  std::string body = "?";
  ASSERT_TRUE(ws.Receive(&flags, &body));
  EXPECT_EQ(flags, 0);  // the server's routing id: empty
  EXPECT_TRUE(body.empty());
  // Idle past several heartbeat intervals: libzmq 4.3.4 aborts the whole server when it pings
  // a ZWS2.0 peer, so the ws endpoint must not ping (the tcp one still does, every 2 s).
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  v1::RequestEnvelope e;
  e.set_method("/insp.v1.Health/Check");
  e.set_request_id("ws-1");
  e.set_api_version(1);
  e.set_payload(v1::HealthCheckRequest{}.SerializeAsString());
  ws.Send(0, e.SerializeAsString());
  ASSERT_TRUE(ws.Receive(&flags, &body));
  v1::ReplyEnvelope reply;
  ASSERT_TRUE(reply.ParseFromString(body));
  EXPECT_EQ(reply.code(), v1::OK) << reply.message();
  EXPECT_EQ(reply.request_id(), "ws-1");
  v1::HealthCheckReply h;
  ASSERT_TRUE(h.ParseFromString(reply.payload()));
  EXPECT_EQ(h.status(), v1::HealthCheckReply::SERVING);
}

TEST(Inspectord, EveryStepIsPublishedAsTelemetryForItsSession) {
  zmq::context_t context;
  zmq::socket_t sub(context, zmq::socket_type::sub);
  sub.connect(Server().pub_endpoint());
  RpcClient rpc(Server().endpoint(), 20.0, 0);
  v1::StartReply started;
  const std::string session = StartMission(rpc, &started);
  sub.set(zmq::sockopt::subscribe, "telemetry." + session);
  // Step n is at time 0.05 n, from home at rest each time.
  std::vector<double> times;
  const auto step = [&] {
    const int n = static_cast<int>(times.size());
    times.push_back(0.05 * n);
    ASSERT_EQ(
        rpc.Exchange(StepEnvelope(session, "t-" + std::to_string(n), started, times.back())).code(),
        v1::OK);
  };
  const auto receive = [&](v1::Telemetry* t) {
    zmq::message_t topic, body;
    if (!sub.recv(topic)) return false;
    EXPECT_EQ(topic.to_string(), "telemetry." + session);
    return sub.recv(body) && t->ParseFromString(body.to_string());
  };
  // The subscription reaches the publisher some time later (until then PUB drops what it
  // sends): step until the first message comes.
  sub.set(zmq::sockopt::rcvtimeo, 200);
  v1::Telemetry t;
  bool got = false;
  while (times.size() < 300 && !got) {
    step();
    got = receive(&t);
  }
  ASSERT_TRUE(got) << "no telemetry after 300 Steps";
  EXPECT_EQ(t.session(), session);
  EXPECT_DOUBLE_EQ(t.state().position().z(), started.home().z());
  EXPECT_EQ(t.segments(), started.segments());
  EXPECT_FALSE(t.predicted().empty());
  // From then on every Step is published once, in order: the messages are those of the Steps
  // after the first one's (some may be on their way already), then of kSteps more, each the
  // next Step's time.
  const auto first = std::find(times.begin(), times.end(), t.time_s());
  ASSERT_NE(first, times.end()) << "telemetry at time " << t.time_s() << " of no Step";
  size_t next = static_cast<size_t>(first - times.begin()) + 1;
  constexpr int kSteps = 50;
  for (int i = 0; i < kSteps; ++i) step();
  sub.set(zmq::sockopt::rcvtimeo, 10000);
  int received = 0;
  for (; next < times.size(); ++next, ++received) {
    ASSERT_TRUE(receive(&t)) << "no telemetry for Step " << next << " of " << times.size();
    ASSERT_EQ(t.time_s(), times[next]) << "out of order or missing at Step " << next;
    EXPECT_EQ(t.session(), session);
  }
  EXPECT_GE(received, kSteps);
  sub.set(zmq::sockopt::rcvtimeo, 0);
  EXPECT_FALSE(receive(&t)) << "a message more than Steps, at time " << t.time_s();
}

// Last (gtest runs the tests of a file in order): SIGTERM ends the server cleanly.
namespace {

v1::WatchReply Watch(RpcClient& rpc, const v1::WatchRequest& request = {}) {
  v1::WatchReply w;
  rpc.Call("/insp.v1.Mission/Watch", request, &w);
  return w;
}


}  // namespace

TEST(Inspectord, MeshHoldsEveryTriangleOfTheLoadedWorld) {
  RpcClient rpc(Server().endpoint(), 20.0, 0);
  const v1::WorldInfo info = insp::client::LoadScene(rpc, "cube-clutter");
  v1::MeshReply mesh;
  rpc.Call("/insp.v1.World/Mesh", v1::MeshRequest{}, &mesh);
  EXPECT_EQ(mesh.world_id(), info.world_id());
  EXPECT_EQ(mesh.triangle_count(), info.triangles());
  ASSERT_EQ(mesh.triangles().size(), 12u * static_cast<size_t>(info.triangles()));
  ASSERT_EQ(mesh.vertices().size() % 12, 0u);
  const size_t vertices = mesh.vertices().size() / 12;
  std::vector<uint32_t> index(mesh.triangles().size() / 4);
  std::memcpy(index.data(), mesh.triangles().data(), mesh.triangles().size());
  EXPECT_LT(*std::max_element(index.begin(), index.end()), vertices);
  std::vector<float> xyz(3 * vertices);
  std::memcpy(xyz.data(), mesh.vertices().data(), mesh.vertices().size());
  // The area of the triangles as sent is the world's surface area.
  double area = 0.0;
  for (size_t t = 0; t < index.size(); t += 3) {
    auto v = [&](int k) {
      const size_t i = 3 * index[t + static_cast<size_t>(k)];
      return Eigen::Vector3d(xyz[i], xyz[i + 1], xyz[i + 2]);
    };
    area += 0.5 * (v(1) - v(0)).cross(v(2) - v(0)).norm();
  }
  EXPECT_NEAR(area, info.surface_area_m2(), 1e-4 * info.surface_area_m2());
  EXPECT_EQ(mesh.known_obstacles_size(), 0);  // cube-clutter's are learned in flight
}

TEST(Inspectord, AServerSimulatedMissionCompletesAndWatchShowsWhatReportSays) {
  RpcClient rpc(Server().endpoint(), 30.0, 0);
  const int scene_obstacles = insp::client::LoadScene(rpc, "cube-clutter", true).known_obstacles();
  const v1::WorldInfo info = insp::client::LoadScene(rpc, "cube-clutter");
  ASSERT_EQ(info.known_obstacles(), 0);
  v1::StartRequest start;
  start.set_method(v1::ONLINE);
  start.set_simulate(true);
  start.set_speed(0.0);  // flat out
  v1::StartReply started;
  rpc.Call("/insp.v1.Mission/Start", start, &started, 120.0);
  rpc.set_session(started.session());
  // A client cannot step (or feed obstacles to) a mission the server flies.
  EXPECT_EQ(rpc.Exchange(StepEnvelope(started.session(), "s-1", started, 0.0)).code(),
            v1::FAILED_PRECONDITION);
  EXPECT_EQ((CodeOf<v1::ReportObstaclesRequest, v1::ReportObstaclesReply>(
                rpc, "/insp.v1.Mission/ReportObstacles", v1::ReportObstaclesRequest{})),
            v1::FAILED_PRECONDITION);
  v1::WatchRequest request;
  request.set_with_plan(true);
  v1::WatchReply w = Watch(rpc, request);
  EXPECT_TRUE(w.simulated());
  EXPECT_EQ(w.world_id(), info.world_id());
  EXPECT_EQ(nlohmann::json::parse(w.plan_json())["format"], "insp-plan");
  EXPECT_EQ(w.truth_obstacles_size(), scene_obstacles);  // all of them, for the viewer
  // Follow it as a viewer does, asking only for what is new.
  std::string states;
  int photos = 0, samples = 0;
  double last_time = -1.0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(4);
  do {
    v1::WatchRequest since;
    since.set_photos_seen(photos);
    since.set_triangles_version(w.triangles_version());
    since.set_timeline_seen(samples);
    w = Watch(rpc, since);
    if (!w.triangle_states().empty()) states = w.triangle_states();
    photos += w.new_photos_size();
    for (const v1::CoverageSample& c : w.new_timeline()) {
      EXPECT_GE(c.time_s(), last_time);
      last_time = c.time_s();
    }
    samples = w.timeline();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  } while (!w.done() && std::chrono::steady_clock::now() < deadline);
  ASSERT_TRUE(w.done()) << "not done in 4 minutes at coverage " << w.coverage_gp_pct();
  EXPECT_EQ(w.end(), "complete");
  EXPECT_GE(w.known_obstacles_size(), 1);  // learned in flight
  v1::ReportReply report;
  rpc.Call("/insp.v1.Mission/Report", v1::ReportRequest{}, &report);
  EXPECT_EQ(report.end(), "complete");
  EXPECT_DOUBLE_EQ(report.coverage_feasible_pct(), 100.0);
  EXPECT_EQ(photos, report.photos());
  ASSERT_EQ(states.size(), static_cast<size_t>(info.triangles()));
  std::vector<int> covered_in_watch;
  for (size_t t = 0; t < states.size(); ++t) {
    if (states[t] == v1::COVERED) covered_in_watch.push_back(static_cast<int>(t));
    EXPECT_NE(states[t], v1::TO_DO) << "triangle " << t << " left to do";
  }
  EXPECT_EQ(covered_in_watch, std::vector<int>(report.covered().begin(), report.covered().end()));
  rpc.Call("/insp.v1.Mission/Stop", v1::StopRequest{}, &report);
}

TEST(Inspectord, APacedSimulatedMissionStopsAtOnceAndBadViewerInputIsRefused) {
  RpcClient rpc(Server().endpoint(), 30.0, 0);
  insp::client::LoadScene(rpc, "cube");
  v1::StartRequest bad;
  bad.set_simulate(true);
  bad.set_speed(-1.0);
  EXPECT_EQ(CodeOf(rpc, "/insp.v1.Mission/Start", bad), v1::INVALID_ARGUMENT);
  bad.set_simulate(false);
  bad.set_speed(4.0);
  EXPECT_EQ(CodeOf(rpc, "/insp.v1.Mission/Start", bad), v1::INVALID_ARGUMENT);
  v1::StartRequest start;
  start.set_simulate(true);
  start.set_speed(1.0);  // real time
  v1::StartReply started;
  rpc.Call("/insp.v1.Mission/Start", start, &started, 120.0);
  // The mission's clock starts with it (after planning): wall time from its reply, whose way
  // here is the only time the mission may have flown before it.
  const auto replied = std::chrono::steady_clock::now();
  rpc.set_session(started.session());
  v1::WatchRequest negative;
  negative.set_photos_seen(-1);
  EXPECT_EQ((CodeOf<v1::WatchRequest, v1::WatchReply>(rpc, "/insp.v1.Mission/Watch", negative)),
            v1::INVALID_ARGUMENT);
  // Paced: it flies, but never ahead of the wall clock (a mission flown flat out would be
  // seconds ahead within the first second).
  v1::WatchReply w;
  do {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    w = Watch(rpc);
  } while (w.time_s() <= 0.5 &&
           std::chrono::steady_clock::now() < replied + std::chrono::seconds(60));
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - replied).count();
  EXPECT_FALSE(w.done());
  EXPECT_GT(w.time_s(), 0.5);
  // At most one control period ahead (the view shows the end of the step being paced), plus
  // the Start reply's way here (generous on a loaded machine: a flight flat out is seconds
  // ahead).
  EXPECT_LE(w.time_s(), wall_s + started.period_s() + 0.1);
  v1::ListReply list;
  rpc.Call("/insp.v1.Mission/List", v1::ListRequest{}, &list);
  const auto listed = [&] {
    return std::any_of(list.missions().begin(), list.missions().end(),
                       [&](const v1::MissionSummary& m) {
                         return m.session() == started.session() && m.simulated();
                       });
  };
  EXPECT_TRUE(listed());
  const auto t0 = std::chrono::steady_clock::now();
  v1::StopReply stopped;
  rpc.Call("/insp.v1.Mission/Stop", v1::StopRequest{}, &stopped);
  // At once: the runner is stopped, not flown to its end (about a minute at speed 1).
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 20.0);
  // Stopped: no longer steppable, still there for viewers, done.
  EXPECT_EQ(rpc.Exchange(StepEnvelope(started.session(), "s-2", started, 0.0)).code(),
            v1::NOT_FOUND);
  const v1::WatchReply after = Watch(rpc);
  EXPECT_TRUE(after.done());
  EXPECT_EQ(after.end(), "stopped");
  EXPECT_GE(after.time_s(), w.time_s());
  rpc.Call("/insp.v1.Mission/List", v1::ListRequest{}, &list);
  EXPECT_TRUE(listed());
  EXPECT_EQ((CodeOf<v1::StopRequest, v1::StopReply>(rpc, "/insp.v1.Mission/Stop", {})),
            v1::NOT_FOUND);  // stopping twice
}

TEST(Inspectord, AMeshUploadedInPartsLoadsLikeTheWholeFile) {
  RpcClient rpc(Server().endpoint(), 30.0, 0);
  std::ifstream in("/usr/share/assimp/models/STL/sphereWithHole.stl", std::ios::binary);
  const std::string file((std::istreambuf_iterator<char>(in)), {});
  ASSERT_GT(file.size(), 30000u);
  v1::LoadMeshRequest whole;
  whole.set_data(file);
  whole.set_format("stl");
  v1::WorldInfo direct;
  rpc.Call("/insp.v1.World/LoadMesh", whole, &direct, 60.0);
  auto part = [&](const std::string& id, size_t offset, size_t size) {
    v1::UploadPartRequest p;
    p.set_upload_id(id);
    p.set_offset(offset);
    p.set_data(file.substr(offset, size));
    return p;
  };
  using Part = v1::UploadPartReply;
  const size_t third = file.size() / 3 + 1;
  EXPECT_EQ((CodeOf<v1::UploadPartRequest, Part>(rpc, "/insp.v1.World/UploadPart",
                                                 part("a/b", 0, third))),
            v1::INVALID_ARGUMENT);  // not a plain id
  EXPECT_EQ((CodeOf<v1::UploadPartRequest, Part>(rpc, "/insp.v1.World/UploadPart",
                                                 part("late", third, third))),
            v1::FAILED_PRECONDITION);  // does not start at 0
  for (size_t offset = 0; offset < file.size(); offset += third) {
    Part r;
    rpc.Call("/insp.v1.World/UploadPart", part("sphere-1", offset, third), &r);
    EXPECT_EQ(r.received(), std::min(file.size(), offset + third));
    if (offset == 0) {  // a retried part changes nothing; a gap is refused
      rpc.Call("/insp.v1.World/UploadPart", part("sphere-1", 0, third), &r);
      EXPECT_EQ(r.received(), third);
      EXPECT_EQ((CodeOf<v1::UploadPartRequest, Part>(rpc, "/insp.v1.World/UploadPart",
                                                     part("sphere-1", 2 * third, third))),
                v1::FAILED_PRECONDITION);
    }
  }
  v1::LoadMeshRequest uploaded;
  uploaded.set_upload_id("sphere-1");
  uploaded.set_format("stl");
  v1::WorldInfo info;
  rpc.Call("/insp.v1.World/LoadMesh", uploaded, &info, 60.0);
  EXPECT_EQ(info.triangles(), direct.triangles());
  EXPECT_DOUBLE_EQ(info.surface_area_m2(), direct.surface_area_m2());
  EXPECT_EQ(info.world_id(), direct.world_id());  // the same content: the same world
  // Used up: loading it again finds nothing.
  EXPECT_EQ((CodeOf<v1::LoadMeshRequest, v1::WorldInfo>(rpc, "/insp.v1.World/LoadMesh", uploaded)),
            v1::NOT_FOUND);
}

TEST(Inspectord, ZSigtermEndsTheServerCleanly) {
  std::string rest;
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(Server().Terminate(&rest), 0);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(30));
  EXPECT_NE(rest.find("inspectord stopped"), std::string::npos) << rest;
}

}  // namespace
