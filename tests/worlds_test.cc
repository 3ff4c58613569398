// Worlds as resources of the server (issue 14): many at once, each named by world_id in the
// requests about it; planned concurrently with different cameras, each plan equal to the
// in-process plan with the same options; a world belongs to its creator (its CURVE key here):
// another client cannot see, plan or delete it — NOT_FOUND, its existence not revealed —
// unless it was created shared; deleted or evicted worlds are NOT_FOUND naming them;
// max_worlds evicts the least recently used world no running mission flies on, and refuses
// with RESOURCE_EXHAUSTED naming the setting when every world is flown.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <future>
#include <nlohmann/json.hpp>

#include "insp/geometry/scenes.h"
#include "insp/planner/export.h"
#include "insp/planner/planner.h"
#include "insp/v1/mission.pb.h"
#include "insp/v1/planner.pb.h"
#include "insp/v1/world.pb.h"
#include "rpc_client.h"
#include "support.h"

namespace {

namespace v1 = insp::v1;
using insp::client::RpcClient;
using insp::client::RpcFailure;
using insp::test::Daemon;
using insp::test::Spawn;
using insp::test::Wait;

const std::filesystem::path& Keys() {
  static const std::filesystem::path dir = [] {
    auto d = std::filesystem::temp_directory_path() / ("insp-worlds-" + std::to_string(getpid()));
    std::filesystem::create_directories(d);
    for (const char* name : {"server", "alice", "bob"})
      if (Wait(Spawn({INSP, "keys", "new", (d / name).string()})) != 0)
        throw std::runtime_error("insp keys new failed");
    return d;
  }();
  return dir;
}

std::string Key(const std::string& file) { return (Keys() / file).string(); }

std::string Config(int max_worlds) {
  return "endpoint: tcp://127.0.0.1:*\nws_endpoint: ws://127.0.0.1:*\n"
         "pub_endpoint: tcp://127.0.0.1:*\nmax_worlds: " +
         std::to_string(max_worlds) + "\ncurve_key_file: " + Key("server.key") +
         "\ncurve_clients: [" + Key("alice.pub") + ", " + Key("bob.pub") + "]\n";
}

Daemon& Server() {  // for the tests that do not fill max_worlds
  static Daemon d(Config(16));
  return d;
}

RpcClient Client(const std::string& who, const Daemon& server = Server()) {
  return RpcClient(server.endpoint(), 120.0, 1,
                   insp::client::LoadCurveKeys(Key("server.pub"), Key(who + ".key")));
}

v1::Code CodeOf(const std::function<void()>& f, std::string* message = nullptr) {
  try {
    f();
    return v1::OK;
  } catch (const RpcFailure& e) {
    if (message) *message = e.what();
    return e.code();
  }
}

uint64_t Create(RpcClient& rpc, const std::string& scene, bool shared = false) {
  v1::CreateWorldRequest r;
  r.mutable_scene()->set_scene(scene);
  r.set_shared(shared);
  v1::WorldInfo info;
  rpc.Call("/insp.v1.World/Create", r, &info, 120.0);
  return info.world_id();
}

// The plan of `scene` planned here (the model: no obstacles, as the server's world).
insp::planner::Plan PlanHere(const std::string& scene, const insp::planner::PlannerOptions& o) {
  insp::geometry::World w = insp::geometry::MakeBuiltinScene(scene);
  w.obstacles.clear();
  return insp::planner::PlanInspection(w, o);
}

TEST(Worlds, TwoWorldsPlannedAtOnceWithTheirOwnCamerasEqualTheInProcessPlans) {
  RpcClient alice = Client("alice"), bob = Client("bob");
  const uint64_t clutter = Create(alice, "cube-clutter");
  const uint64_t tail = Create(bob, "aircraft-tail");
  EXPECT_NE(clutter, tail);
  insp::planner::PlannerOptions wide, narrow;
  wide.camera.vertical_fov = 80.0 * M_PI / 180.0;
  narrow.camera.vertical_fov = 45.0 * M_PI / 180.0;
  narrow.camera.aspect = 4.0 / 3.0;
  auto plan = [](RpcClient& rpc, uint64_t world, double fov, double aspect) {
    v1::PlanRequest r;
    r.set_world_id(world);
    r.mutable_options()->set_vertical_fov_rad(fov);
    r.mutable_options()->set_aspect(aspect);
    v1::PlanReply reply;
    rpc.Call("/insp.v1.Planner/Plan", r, &reply, 600.0);
    return reply;
  };
  auto a = std::async(std::launch::async, plan, std::ref(alice), clutter, wide.camera.vertical_fov,
                      wide.camera.aspect);
  auto b = std::async(std::launch::async, plan, std::ref(bob), tail, narrow.camera.vertical_fov,
                      narrow.camera.aspect);
  const v1::PlanReply pa = a.get(), pb = b.get();
  int compared = 0;
  for (const auto& [reply, scene, options] :
       {std::tuple{pa, "cube-clutter", wide}, std::tuple{pb, "aircraft-tail", narrow}}) {
    const insp::planner::Plan there = insp::planner::PlanFromJson(reply.plan_json());
    const insp::planner::Plan here = PlanHere(scene, options);
    ASSERT_EQ(there.viewpoints.size(), here.viewpoints.size()) << scene;
    for (size_t i = 0; i < here.viewpoints.size(); ++i) {
      EXPECT_LT((there.viewpoints[i].position - here.viewpoints[i].position).norm(), 1e-9);
      EXPECT_EQ(there.viewpoints[i].triangles, here.viewpoints[i].triangles);
    }
    EXPECT_NEAR(there.tour_length_m, here.tour_length_m, 1e-9) << scene;
    ++compared;
  }
  EXPECT_EQ(compared, 2);
  // Each client sees its own world, not the other's.
  v1::ListWorldsReply list;
  alice.Call("/insp.v1.World/List", v1::ListWorldsRequest{}, &list);
  std::set<uint64_t> ids;
  for (const auto& w : list.worlds()) ids.insert(w.world_id());
  EXPECT_TRUE(ids.count(clutter) && !ids.count(tail));
}

TEST(Worlds, AnotherClientsPrivateWorldIsNotFoundAndASharedOneIsUsable) {
  RpcClient alice = Client("alice"), bob = Client("bob");
  const uint64_t mine = Create(alice, "cube");
  const uint64_t ours = Create(alice, "cube", /*shared=*/true);
  EXPECT_NE(mine, ours);                   // shared is another world
  EXPECT_EQ(Create(alice, "cube"), mine);  // the same content and options: the same world
  std::string message;
  v1::GetWorldRequest get;
  get.set_world_id(mine);
  v1::WorldInfo info;
  EXPECT_EQ(CodeOf([&] { bob.Call("/insp.v1.World/Get", get, &info); }, &message), v1::NOT_FOUND);
  const std::string unknown_message = [&] {
    v1::GetWorldRequest none;
    none.set_world_id(999999);
    std::string m;
    CodeOf([&] { bob.Call("/insp.v1.World/Get", none, &info); }, &m);
    return m;
  }();
  // The same words as for a world that does not exist, but for the number.
  EXPECT_EQ(message.substr(message.find("not found")),
            unknown_message.substr(unknown_message.find("not found")));
  v1::PlanRequest plan;
  plan.set_world_id(mine);
  v1::PlanReply planned;
  EXPECT_EQ(CodeOf([&] { bob.Call("/insp.v1.Planner/Plan", plan, &planned, 120.0); }),
            v1::NOT_FOUND);
  v1::DeleteWorldRequest del;
  del.set_world_id(mine);
  v1::DeleteWorldReply deleted;
  EXPECT_EQ(CodeOf([&] { bob.Call("/insp.v1.World/Delete", del, &deleted); }), v1::NOT_FOUND);
  // Shared: Bob plans and flies it, but cannot delete it.
  plan.set_world_id(ours);
  bob.Call("/insp.v1.Planner/Plan", plan, &planned, 120.0);
  EXPECT_GT(planned.viewpoints(), 0);
  v1::StartRequest start;
  start.set_plan_id(planned.plan_id());
  v1::StartReply started;
  bob.Call("/insp.v1.Mission/Start", start, &started, 120.0);
  del.set_world_id(ours);
  EXPECT_EQ(CodeOf([&] { bob.Call("/insp.v1.World/Delete", del, &deleted); }),
            v1::PERMISSION_DENIED);
  // Alice cannot delete it while Bob's mission flies on it; after its Stop she can.
  EXPECT_EQ(CodeOf([&] { alice.Call("/insp.v1.World/Delete", del, &deleted); }),
            v1::FAILED_PRECONDITION);
  // Bob's mission is not Alice's: she can neither list, step nor stop it.
  v1::ListReply missions;
  alice.Call("/insp.v1.Mission/List", v1::ListRequest{}, &missions);
  for (const auto& m : missions.missions()) EXPECT_NE(m.session(), started.session());
  alice.set_session(started.session());
  v1::StopReply stopped;
  EXPECT_EQ(CodeOf([&] { alice.Call("/insp.v1.Mission/Stop", v1::StopRequest{}, &stopped); }),
            v1::NOT_FOUND);
  alice.set_session("");
  bob.set_session(started.session());
  bob.Call("/insp.v1.Mission/Stop", v1::StopRequest{}, &stopped);
  alice.Call("/insp.v1.World/Delete", del, &deleted);
  get.set_world_id(ours);
  EXPECT_EQ(CodeOf([&] { alice.Call("/insp.v1.World/Get", get, &info); }, &message), v1::NOT_FOUND);
  EXPECT_NE(message.find("world " + std::to_string(ours)), std::string::npos) << message;
}

TEST(Worlds, MaxWorldsEvictsTheLeastRecentlyUsedUnflownWorldAndRefusesWhenAllAreFlown) {
  Daemon server(Config(4));  // its own: four worlds fill it
  RpcClient alice = Client("alice", server);
  // Four worlds fill max_worlds (4); each flown by a mission of its own.
  std::vector<std::string> sessions;
  std::vector<uint64_t> flown;
  for (const char* scene : {"cube", "cube-clutter", "aircraft-tail"})
    flown.push_back(Create(alice, scene));
  const uint64_t idle = Create(alice, "cube", /*shared=*/true);
  for (uint64_t w : flown) {
    v1::StartRequest start;
    start.set_world_id(w);
    start.set_method(v1::P2P);
    v1::StartReply started;
    alice.Call("/insp.v1.Mission/Start", start, &started, 600.0);
    sessions.push_back(started.session());
  }
  // A fifth evicts the only one no mission flies on.
  const uint64_t fifth = Create(alice, "aircraft-tail", /*shared=*/true);
  v1::GetWorldRequest get;
  get.set_world_id(idle);
  v1::WorldInfo info;
  std::string message;
  EXPECT_EQ(CodeOf([&] { alice.Call("/insp.v1.World/Get", get, &info); }, &message), v1::NOT_FOUND);
  for (uint64_t w : flown) {
    get.set_world_id(w);
    EXPECT_EQ(CodeOf([&] { alice.Call("/insp.v1.World/Get", get, &info); }), v1::OK);
  }
  // Flown too, now all four: a sixth is refused naming the setting.
  v1::StartRequest start;
  start.set_world_id(fifth);
  v1::StartReply started;
  alice.Call("/insp.v1.Mission/Start", start, &started, 600.0);
  sessions.push_back(started.session());
  v1::CreateWorldRequest sixth;
  sixth.mutable_scene()->set_scene("aircraft-tail");
  sixth.mutable_scene()->set_obstacles_known(true);
  EXPECT_EQ(CodeOf([&] { alice.Call("/insp.v1.World/Create", sixth, &info, 120.0); }, &message),
            v1::RESOURCE_EXHAUSTED);
  EXPECT_NE(message.find("max_worlds"), std::string::npos) << message;
  for (const std::string& s : sessions) {
    alice.set_session(s);
    v1::StopReply stopped;
    alice.Call("/insp.v1.Mission/Stop", v1::StopRequest{}, &stopped);
  }
}

}  // namespace
