// Worlds as resources of the server (issue 14): many at once, each named by world_id in the
// requests about it; planned concurrently with different cameras, each plan equal to the
// in-process plan with the same options; a world belongs to its creator (its CURVE key here):
// another client cannot see, plan or delete it — NOT_FOUND, its existence not revealed —
// unless it was created shared; deleted or evicted worlds are NOT_FOUND naming them;
// max_worlds evicts the least recently used world no running mission flies on, and refuses
// with RESOURCE_EXHAUSTED naming the setting when every world is flown. Plans are read again
// (Planner/Get, Planner/List) by whoever may see their world, and go with it.
#include <gtest/gtest.h>

#include <chrono>

#include <thread>

#include <google/protobuf/util/message_differencer.h>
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

// A p2p mission on `world`, started by `rpc`'s client; its session token.
std::string StartP2p(RpcClient& rpc, uint64_t world) {
  v1::StartRequest start;
  start.set_world_id(world);
  start.set_method(v1::P2P);
  v1::StartReply started;
  rpc.Call("/insp.v1.Mission/Start", start, &started, 600.0);
  return started.session();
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
  // A mission on each plan, at once, flown by the server's simulator: each completes.
  std::vector<std::pair<RpcClient*, std::string>> missions;
  for (const auto& [rpc, reply] : {std::pair{&alice, pa}, std::pair{&bob, pb}}) {
    v1::StartRequest start;
    start.set_plan_id(reply.plan_id());
    start.set_method(v1::P2P);
    start.set_simulate(true);
    v1::StartReply started;
    rpc->Call("/insp.v1.Mission/Start", start, &started, 120.0);
    missions.emplace_back(rpc, started.session());
  }
  for (auto& [rpc, session] : missions) {
    rpc->set_session(session);
    v1::ReportReply report;
    for (int polls = 0; polls < 1200 && !report.done(); ++polls) {  // up to 10 min
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
      rpc->Call("/insp.v1.Mission/Report", v1::ReportRequest{}, &report);
    }
    EXPECT_EQ(report.end(), "complete") << session;
    EXPECT_GT(report.photos(), 0);
    EXPECT_DOUBLE_EQ(report.coverage_feasible_pct(), 100.0);
    rpc->set_session("");
  }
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

v1::PlanReply Plan(RpcClient& rpc, uint64_t world) {
  v1::PlanRequest r;
  r.set_world_id(world);
  v1::PlanReply reply;
  rpc.Call("/insp.v1.Planner/Plan", r, &reply, 120.0);
  return reply;
}

v1::PlanReply Get(RpcClient& rpc, uint64_t plan_id) {
  v1::GetPlanRequest r;
  r.set_plan_id(plan_id);
  v1::PlanReply reply;
  rpc.Call("/insp.v1.Planner/Get", r, &reply);
  return reply;
}

v1::ListPlansReply List(RpcClient& rpc, uint64_t world_id = 0) {
  v1::ListPlansRequest r;
  r.set_world_id(world_id);
  v1::ListPlansReply reply;
  rpc.Call("/insp.v1.Planner/List", r, &reply);
  return reply;
}

// Where `plan_id` is in a list of plans, -1 if absent.
int IndexOf(const v1::ListPlansReply& list, uint64_t plan_id) {
  for (int i = 0; i < list.plans_size(); ++i)
    if (list.plans(i).plan_id() == plan_id) return i;
  return -1;
}

// Equal field by field, else the fields that differ.
::testing::AssertionResult SameReply(const v1::PlanReply& a, const v1::PlanReply& b) {
  google::protobuf::util::MessageDifferencer differ;
  std::string differences;
  differ.ReportDifferencesToString(&differences);
  if (differ.Compare(a, b)) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << differences;
}

TEST(Worlds, APlanIsGotAndListedAgainByWhoeverMaySeeItsWorldOnly) {
  RpcClient alice = Client("alice"), bob = Client("bob");
  const uint64_t hers = Create(alice, "cube"), his = Create(bob, "cube");
  const uint64_t ours = Create(alice, "cube", /*shared=*/true);
  const v1::PlanReply planned = Plan(alice, hers);
  const v1::PlanReply second = Plan(alice, hers);
  const v1::PlanReply shared = Plan(alice, ours);
  const v1::PlanReply bobs = Plan(bob, his);
  EXPECT_EQ(planned.world_id(), hers);
  EXPECT_EQ(bobs.world_id(), his);
  ASSERT_FALSE(planned.plan_json().empty());
  // Get gives the reply Plan gave, every field (plan_json and world_id included).
  EXPECT_TRUE(SameReply(Get(alice, planned.plan_id()), planned));
  EXPECT_TRUE(SameReply(Get(bob, shared.plan_id()), shared));  // a shared world's: any client's
  // Alice's list: her plans, oldest first, as Plan gave them but for plan_json; not Bob's.
  const v1::ListPlansReply list = List(alice);
  for (int i = 1; i < list.plans_size(); ++i)
    EXPECT_LT(list.plans(i - 1).plan_id(), list.plans(i).plan_id());
  int compared = 0;
  for (const v1::PlanReply& reply : {planned, second, shared}) {
    const int at = IndexOf(list, reply.plan_id());
    ASSERT_GE(at, 0) << "plan " << reply.plan_id();
    EXPECT_TRUE(list.plans(at).plan_json().empty());
    v1::PlanReply without_json = reply;
    without_json.clear_plan_json();
    EXPECT_TRUE(SameReply(list.plans(at), without_json));
    ++compared;
  }
  EXPECT_EQ(compared, 3);
  EXPECT_LT(IndexOf(list, planned.plan_id()), IndexOf(list, second.plan_id()));
  EXPECT_EQ(IndexOf(list, bobs.plan_id()), -1);
  // One world's: only its plans.
  const v1::ListPlansReply of_hers = List(alice, hers);
  for (const v1::PlanReply& p : of_hers.plans()) EXPECT_EQ(p.world_id(), hers);
  EXPECT_GE(IndexOf(of_hers, planned.plan_id()), 0);
  EXPECT_GE(IndexOf(of_hers, second.plan_id()), 0);
  EXPECT_EQ(IndexOf(of_hers, shared.plan_id()), -1);
  // Bob: Alice's private plan is not found, in the words of a plan that does not exist (its
  // existence is not revealed), and neither it nor her world is in his lists.
  std::string message, unknown;
  EXPECT_EQ(CodeOf([&] { Get(bob, planned.plan_id()); }, &message), v1::NOT_FOUND);
  EXPECT_NE(message.find("plan " + std::to_string(planned.plan_id())), std::string::npos)
      << message;
  EXPECT_EQ(CodeOf([&] { Get(bob, 999999); }, &unknown), v1::NOT_FOUND);
  EXPECT_EQ(message.substr(message.find("not found")), unknown.substr(unknown.find("not found")));
  const v1::ListPlansReply bobs_list = List(bob);
  EXPECT_EQ(IndexOf(bobs_list, planned.plan_id()), -1);
  EXPECT_GE(IndexOf(bobs_list, bobs.plan_id()), 0);
  EXPECT_GE(IndexOf(bobs_list, shared.plan_id()), 0);
  EXPECT_EQ(CodeOf([&] { List(bob, hers); }, &message), v1::NOT_FOUND);
  EXPECT_NE(message.find("world " + std::to_string(hers)), std::string::npos) << message;
}

TEST(Worlds, ADeletedWorldsPlansAreNotFoundAndNotListed) {
  RpcClient alice = Client("alice");
  v1::CreateWorldRequest create;  // a world of its own (no other test has its key)
  create.mutable_scene()->set_scene("cube");
  create.mutable_scene()->set_obstacles_known(true);
  v1::WorldInfo info;
  alice.Call("/insp.v1.World/Create", create, &info, 120.0);
  const uint64_t world = info.world_id();
  const uint64_t kept = Plan(alice, Create(alice, "cube")).plan_id();  // of another world
  const std::vector<uint64_t> gone = {Plan(alice, world).plan_id(), Plan(alice, world).plan_id()};
  for (uint64_t id : gone) EXPECT_GE(IndexOf(List(alice), id), 0);
  v1::DeleteWorldRequest del;
  del.set_world_id(world);
  v1::DeleteWorldReply deleted;
  alice.Call("/insp.v1.World/Delete", del, &deleted);
  const v1::ListPlansReply list = List(alice);
  int compared = 0;
  for (uint64_t id : gone) {
    std::string message;
    EXPECT_EQ(CodeOf([&] { Get(alice, id); }, &message), v1::NOT_FOUND);
    EXPECT_NE(message.find("plan " + std::to_string(id)), std::string::npos) << message;
    EXPECT_EQ(IndexOf(list, id), -1);
    ++compared;
  }
  EXPECT_EQ(compared, 2);
  EXPECT_GE(IndexOf(list, kept), 0);  // the other world's plan stays
  for (const v1::PlanReply& p : list.plans()) EXPECT_NE(p.world_id(), world);
  std::string message;
  EXPECT_EQ(CodeOf([&] { List(alice, world); }, &message), v1::NOT_FOUND);
  EXPECT_NE(message.find("world " + std::to_string(world)), std::string::npos) << message;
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
  for (uint64_t w : flown) sessions.push_back(StartP2p(alice, w));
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

// A world that cannot fit even after every evictable world went evicts none of them; a plan
// asked for longer than max_plan_time_s is refused naming the setting.
TEST(Worlds, AWorldThatCannotFitEvictsNothingAndPlanTimeIsBounded) {
  // Two cubes (192 triangles each, by `insp world info cube`) fit; the tail (7,410) does not,
  // beside the flown cube, even with the idle one gone: 192 + 7,410 > 1,000.
  Daemon server(Config(4) + "max_world_triangles: 1000\nmax_plan_time_s: 30\n");
  RpcClient alice = Client("alice", server);
  const uint64_t flown = Create(alice, "cube");
  const uint64_t idle = Create(alice, "cube", /*shared=*/true);
  const std::string session = StartP2p(alice, flown);
  std::string message;
  EXPECT_EQ(CodeOf([&] { Create(alice, "aircraft-tail"); }, &message), v1::RESOURCE_EXHAUSTED);
  EXPECT_NE(message.find("max_world_triangles (1000)"), std::string::npos) << message;
  v1::GetWorldRequest get;
  get.set_world_id(idle);
  v1::WorldInfo info;
  EXPECT_EQ(CodeOf([&] { alice.Call("/insp.v1.World/Get", get, &info); }), v1::OK)
      << "the idle world was evicted for a world that did not fit";

  v1::PlanRequest slow;
  slow.set_world_id(idle);
  slow.mutable_options()->set_time_budget_s(31.0);
  v1::PlanReply plan;
  EXPECT_EQ(CodeOf([&] { alice.Call("/insp.v1.Planner/Plan", slow, &plan, 60.0); }, &message),
            v1::INVALID_ARGUMENT);
  EXPECT_NE(message.find("max_plan_time_s (30"), std::string::npos) << message;
  alice.set_session(session);
  v1::StopReply stopped;
  alice.Call("/insp.v1.Mission/Stop", v1::StopRequest{}, &stopped);
}

// Unfinished uploads are bounded per client: one client's cannot stop another's.
TEST(Worlds, OneClientsUnfinishedUploadsDoNotStopAnothersUpload) {
  Daemon server(Config(4));
  RpcClient alice = Client("alice", server), bob = Client("bob", server);
  const auto part = [](RpcClient& rpc, const std::string& id) {
    v1::UploadPartRequest r;
    r.set_upload_id(id);
    r.set_data("solid x\n");
    v1::UploadPartReply reply;
    return CodeOf([&] { rpc.Call("/insp.v1.World/UploadPart", r, &reply); });
  };
  int accepted = 0;
  while (accepted < 100 && part(alice, "a" + std::to_string(accepted)) == v1::OK) ++accepted;
  EXPECT_EQ(accepted, 16);  // kMaxUploadsPerClient
  EXPECT_EQ(part(bob, "b0"), v1::OK);
}

// Watching a mission shows its world and its plan: a client that may not see the world does
// not see the mission either, even holding its token.
TEST(Worlds, AMissionOnAPrivateWorldIsNotWatchedByAnotherClient) {
  RpcClient alice = Client("alice"), bob = Client("bob");
  const uint64_t mine = Create(alice, "cube");
  const std::string session = StartP2p(alice, mine);
  v1::WatchRequest watch;
  watch.set_with_plan(true);
  v1::WatchReply seen;
  bob.set_session(session);
  std::string message;
  EXPECT_EQ(CodeOf([&] { bob.Call("/insp.v1.Mission/Watch", watch, &seen); }, &message),
            v1::NOT_FOUND);
  EXPECT_TRUE(seen.plan_json().empty());
  alice.set_session(session);
  alice.Call("/insp.v1.Mission/Watch", watch, &seen);
  EXPECT_EQ(seen.world_id(), mine);
  EXPECT_FALSE(seen.plan_json().empty());
  v1::StopReply stopped;
  alice.Call("/insp.v1.Mission/Stop", v1::StopRequest{}, &stopped);
}

}  // namespace
