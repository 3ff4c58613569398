// inspectord's configurable limits over real sockets, each refused with RESOURCE_EXHAUSTED
// and a reason naming the setting: mesh size, sessions per client, requests in flight per
// session; a request refused for load runs when retried.
#include <gtest/gtest.h>

#include <chrono>
#include <string>
#include <thread>
#include <vector>
#include <zmq.hpp>
#include <zmq_addon.hpp>

#include "insp/mpc/parameters.h"
#include "insp/v1/mission.pb.h"
#include "insp/v1/world.pb.h"
#include "rpc_client.h"
#include "support.h"

namespace {

using insp::client::RpcClient;
using insp::client::RpcFailure;
using insp::test::StepEnvelope;
namespace v1 = insp::v1;

insp::test::Daemon& Server() {
  static insp::test::Daemon d(
      "endpoint: tcp://127.0.0.1:*\nws_endpoint: ws://127.0.0.1:*\n"
      "pub_endpoint: tcp://127.0.0.1:*\nmax_sessions_per_client: 2\n"
      "max_in_flight_per_session: 1\nmax_mesh_triangles: 200\nsolver_hosts: 1\n"
      "take_off_spacing_s: 0\n");
  return d;
}

// A cube mission started on the server (the cube loaded first).
v1::StartReply StartCube(RpcClient& rpc) {
  insp::client::LoadScene(rpc, "cube");
  v1::StartReply started;
  rpc.Call("/insp.v1.Mission/Start", v1::StartRequest{}, &started, 120.0);
  return started;
}

TEST(Limits, AMeshOverMaxMeshTrianglesIsRefusedNamingTheLimit) {
  RpcClient rpc(Server().endpoint(), 60.0, 0);
  EXPECT_EQ(insp::client::LoadScene(rpc, "cube").triangles(), 192);  // under 200
  try {
    insp::client::LoadScene(rpc, "aircraft-tail");
    ADD_FAILURE() << "a mesh over the limit was loaded";
  } catch (const RpcFailure& e) {
    EXPECT_EQ(e.code(), v1::RESOURCE_EXHAUSTED);
    EXPECT_NE(std::string(e.what()).find("max_mesh_triangles"), std::string::npos) << e.what();
  }
  v1::WorldInfo info;  // the cube is still the world
  rpc.Call("/insp.v1.World/Info", v1::InfoRequest{}, &info);
  EXPECT_EQ(info.triangles(), 192);
}

TEST(Limits, AClientGetsMaxSessionsPerClientThenAfterAStopOneMore) {
  RpcClient rpc(Server().endpoint(), 60.0, 0);
  insp::client::LoadScene(rpc, "cube");
  v1::StartReply a, b, c;
  rpc.Call("/insp.v1.Mission/Start", v1::StartRequest{}, &a, 120.0);
  rpc.Call("/insp.v1.Mission/Start", v1::StartRequest{}, &b, 120.0);
  try {
    rpc.Call("/insp.v1.Mission/Start", v1::StartRequest{}, &c, 120.0);
    ADD_FAILURE() << "a third session for one client";
  } catch (const RpcFailure& e) {
    EXPECT_EQ(e.code(), v1::RESOURCE_EXHAUSTED);
    EXPECT_NE(std::string(e.what()).find("max_sessions_per_client"), std::string::npos);
  }
  rpc.set_session(a.session());
  v1::StopReply stopped;
  rpc.Call("/insp.v1.Mission/Stop", v1::StopRequest{}, &stopped);
  rpc.Call("/insp.v1.Mission/Start", v1::StartRequest{}, &c, 120.0);
  EXPECT_FALSE(c.session().empty());
  for (const std::string& s : {b.session(), c.session()}) {
    rpc.set_session(s);
    rpc.Call("/insp.v1.Mission/Stop", v1::StopRequest{}, &stopped);
  }
}

// Past max_missions a Start is refused at once with the reason, also when many come at
// the same moment; a mission that ends (Stop, or done) frees its place.
TEST(Limits, StartsPastMaxMissionsAreRefusedEvenWhenConcurrent) {
  insp::test::Daemon server(
      "endpoint: tcp://127.0.0.1:*\nws_endpoint: ws://127.0.0.1:*\n"
      "pub_endpoint: tcp://127.0.0.1:*\nscene: cube\nmax_missions: 3\n");
  {
    RpcClient warm(server.endpoint(), 120.0, 0);  // the plan, computed once
    v1::StartReply first;
    warm.Call("/insp.v1.Mission/Start", v1::StartRequest{}, &first, 120.0);
    warm.set_session(first.session());
    v1::StopReply stopped;
    warm.Call("/insp.v1.Mission/Stop", v1::StopRequest{}, &stopped);
  }
  constexpr int kStarts = 8;
  std::vector<std::string> sessions(kStarts), refusals(kStarts);
  std::vector<std::thread> clients;
  for (int i = 0; i < kStarts; ++i) {
    clients.emplace_back([&, i] {
      RpcClient rpc(server.endpoint(), 120.0, 0);
      v1::StartReply started;
      try {
        rpc.Call("/insp.v1.Mission/Start", v1::StartRequest{}, &started, 120.0);
        sessions[static_cast<size_t>(i)] = started.session();
      } catch (const RpcFailure& e) {
        EXPECT_EQ(e.code(), v1::RESOURCE_EXHAUSTED);
        refusals[static_cast<size_t>(i)] = e.what();
      }
    });
  }
  for (std::thread& t : clients) t.join();
  int admitted = 0;
  for (int i = 0; i < kStarts; ++i) {
    if (!sessions[static_cast<size_t>(i)].empty()) ++admitted;
    const std::string& why = refusals[static_cast<size_t>(i)];
    if (!why.empty()) {
      EXPECT_NE(why.find("max_missions"), std::string::npos) << why;
    }
  }
  EXPECT_EQ(admitted, 3);
  RpcClient rpc(server.endpoint(), 120.0, 0);
  for (const std::string& s : sessions) {
    if (s.empty()) continue;
    rpc.set_session(s);
    v1::StopReply stopped;
    rpc.Call("/insp.v1.Mission/Stop", v1::StopRequest{}, &stopped);
    break;  // one place free
  }
  rpc.set_session("");
  v1::StartReply again;
  rpc.Call("/insp.v1.Mission/Start", v1::StartRequest{}, &again, 120.0);
  EXPECT_FALSE(again.session().empty());
  try {
    v1::StartReply more;
    rpc.Call("/insp.v1.Mission/Start", v1::StartRequest{}, &more, 120.0);
    ADD_FAILURE() << "a fourth mission flying";
  } catch (const RpcFailure& e) {
    EXPECT_EQ(e.code(), v1::RESOURCE_EXHAUSTED);
  }
}

TEST(Limits, PipelinedStepsOfOneSessionBeyondTheInFlightLimitAreRefusedThenRun) {
  RpcClient rpc(Server().endpoint(), 60.0, 0);
  const v1::StartReply started = StartCube(rpc);
  // The first Step is held in flight by freezing the solver host (its MPC solve waits for
  // the host's reply) while three more of the same session arrive: they are refused at once.
  const std::vector<pid_t> hosts = insp::test::ChildrenOf(Server().pid());
  ASSERT_EQ(hosts.size(), 1u);
  insp::test::Frozen frozen(hosts);
  zmq::context_t context;
  zmq::socket_t dealer(context, zmq::socket_type::dealer);
  dealer.connect(Server().endpoint());
  for (int i = 0; i < 4; ++i)
    dealer.send(zmq::buffer(StepEnvelope(started.session(), "p-" + std::to_string(i), started, 0.0)
                                .SerializeAsString()));
  dealer.set(zmq::sockopt::rcvtimeo, 20000);
  int ok = 0, refused = 0;
  std::string refused_id;
  for (int i = 0; i < 4; ++i) {
    if (i == 3) {
      // A viewer of the mission is neither refused nor kept waiting by the Step held.
      RpcClient viewer(Server().endpoint(), 20.0, 0);
      viewer.set_session(started.session());
      v1::WatchReply w;
      viewer.Call("/insp.v1.Mission/Watch", v1::WatchRequest{}, &w);
      EXPECT_FALSE(w.done());
      frozen.Release();  // three refusals came back: let the first one finish
    }
    zmq::message_t m;
    ASSERT_TRUE(dealer.recv(m)) << "reply " << i << " did not come";
    v1::ReplyEnvelope reply;
    ASSERT_TRUE(reply.ParseFromArray(m.data(), static_cast<int>(m.size())));
    if (reply.code() == v1::OK) {
      ++ok;
      EXPECT_EQ(i, 3) << "the held Step answered before its solver host was let go";
    }
    if (reply.code() == v1::RESOURCE_EXHAUSTED) {
      ++refused;
      refused_id = reply.request_id();
      EXPECT_NE(reply.message().find("max_in_flight_per_session"), std::string::npos);
    }
  }
  EXPECT_EQ(ok, 1);
  EXPECT_EQ(refused, 3);
  // The refused request, retried with its id, runs now (a refusal is not cached).
  ASSERT_FALSE(refused_id.empty());
  dealer.send(
      zmq::buffer(StepEnvelope(started.session(), refused_id, started, 0.0).SerializeAsString()));
  zmq::message_t m;
  ASSERT_TRUE(dealer.recv(m));
  v1::ReplyEnvelope again;
  ASSERT_TRUE(again.ParseFromArray(m.data(), static_cast<int>(m.size())));
  EXPECT_EQ(again.code(), v1::OK) << again.message();
}

// Retries of a Step still being served wait for its reply without taking an in-flight slot,
// but no more of them than max_in_flight_per_session (1 here): the next is refused. Three
// copies sent at once, in whatever order they arrive: the first is served (its solve waits for
// the frozen host), the second waits for it, the third is refused at once.
TEST(Limits, RetriesWaitingForAStepBeingServedAreBounded) {
  RpcClient rpc(Server().endpoint(), 60.0, 0);
  const v1::StartReply started = StartCube(rpc);
  const std::vector<pid_t> hosts = insp::test::ChildrenOf(Server().pid());
  ASSERT_EQ(hosts.size(), 1u);
  const std::string step = StepEnvelope(started.session(), "r-1", started, 0.0).SerializeAsString();
  zmq::context_t context;
  std::vector<zmq::socket_t> sockets;
  for (int i = 0; i < 3; ++i) {
    sockets.emplace_back(context, zmq::socket_type::dealer);
    sockets.back().connect(Server().endpoint());
    sockets.back().set(zmq::sockopt::rcvtimeo, 20000);
  }
  insp::test::Frozen frozen(hosts);
  for (zmq::socket_t& socket : sockets) socket.send(zmq::buffer(step));
  const auto reply = [](zmq::socket_t& socket) {
    zmq::message_t m;
    v1::ReplyEnvelope r;
    if (socket.recv(m)) r.ParseFromArray(m.data(), static_cast<int>(m.size()));
    return r;
  };
  // The server's signal: the refusal, the only reply while the host is frozen.
  zmq::pollitem_t items[] = {{sockets[0].handle(), 0, ZMQ_POLLIN, 0},
                             {sockets[1].handle(), 0, ZMQ_POLLIN, 0},
                             {sockets[2].handle(), 0, ZMQ_POLLIN, 0}};
  ASSERT_EQ(zmq::poll(items, 3, std::chrono::milliseconds(20000)), 1) << "no copy was refused";
  size_t refused_at = 0;
  while (!(items[refused_at].revents & ZMQ_POLLIN)) ++refused_at;
  const v1::ReplyEnvelope refused = reply(sockets[refused_at]);
  EXPECT_EQ(refused.code(), v1::RESOURCE_EXHAUSTED) << refused.message();
  EXPECT_NE(refused.message().find("still being served"), std::string::npos) << refused.message();
  frozen.Release();
  std::vector<v1::ReplyEnvelope> answered;
  for (size_t i = 0; i < sockets.size(); ++i)
    if (i != refused_at) answered.push_back(reply(sockets[i]));
  ASSERT_EQ(answered.size(), 2u);
  EXPECT_EQ(answered[0].code(), v1::OK) << answered[0].message();
  EXPECT_EQ(answered[0].SerializeAsString(), answered[1].SerializeAsString());  // solved once
}

// Missions started together take off take_off_spacing_s apart: the second one's Steps from
// rest are answered with a hover, without a solve, until its slot; a drone that moves flies at
// once and is never held again.
TEST(Limits, MissionsStartedTogetherTakeOffTakeOffSpacingApart) {
  static insp::test::Daemon spaced(
      "endpoint: tcp://127.0.0.1:*\nws_endpoint: ws://127.0.0.1:*\n"
      "pub_endpoint: tcp://127.0.0.1:*\ntake_off_spacing_s: 10\n");
  RpcClient rpc(spaced.endpoint(), 60.0, 0);
  insp::client::LoadScene(rpc, "cube");
  v1::StartReply a, b;
  rpc.Call("/insp.v1.Mission/Start", v1::StartRequest{}, &a, 120.0);
  rpc.Call("/insp.v1.Mission/Start", v1::StartRequest{}, &b, 120.0);
  EXPECT_EQ(a.take_off_in_s(), 0.0);  // the first takes off at once
  EXPECT_GT(b.take_off_in_s(), 0.0);
  EXPECT_LE(b.take_off_in_s(), 10.0);
  const auto step = [&](const v1::StartReply& m, const std::string& id, double vx) {
    v1::RequestEnvelope e = StepEnvelope(m.session(), id, m, 0.0);
    v1::StepRequest request;
    request.ParseFromString(e.payload());
    request.mutable_state()->mutable_velocity()->set_x(vx);
    e.set_payload(request.SerializeAsString());
    const v1::ReplyEnvelope r = rpc.Exchange(e);
    EXPECT_EQ(r.code(), v1::OK) << r.message();
    v1::StepReply reply;
    EXPECT_TRUE(reply.ParseFromString(r.payload()));
    return reply;
  };
  const auto held = [](const v1::StepReply& r) {
    return r.solve_status().rfind("waiting to take off", 0) == 0;
  };
  const v1::StepReply first = step(a, "a-1", 0.0);
  EXPECT_FALSE(held(first)) << first.solve_status();
  EXPECT_GT(first.solve_time_s(), 0.0);
  const v1::StepReply waiting = step(b, "b-1", 0.0);
  EXPECT_TRUE(held(waiting)) << waiting.solve_status();
  const insp::mpc::MpcParameters p;
  EXPECT_DOUBLE_EQ(waiting.thrust_n(), p.mass * p.gravity);  // hover, level
  EXPECT_EQ(waiting.roll(), 0.0);
  EXPECT_EQ(waiting.pitch(), 0.0);
  EXPECT_EQ(waiting.solve_time_s(), 0.0);
  EXPECT_TRUE(waiting.predicted().empty());
  EXPECT_GT(waiting.take_off_in_s(), 0.0);
  EXPECT_EQ(first.take_off_in_s(), 0.0);
  const v1::StepReply moving = step(b, "b-2", 1.0);  // a drone that moves is not held
  EXPECT_FALSE(held(moving)) << moving.solve_status();
  EXPECT_GT(moving.solve_time_s(), 0.0);
  const v1::StepReply after = step(b, "b-3", 0.0);  // nor again once it flew
  EXPECT_FALSE(held(after)) << after.solve_status();
  for (const v1::StartReply* m : {&a, &b}) {
    rpc.set_session(m->session());
    v1::StopReply stopped;
    rpc.Call("/insp.v1.Mission/Stop", v1::StopRequest{}, &stopped);
  }
}

}  // namespace
