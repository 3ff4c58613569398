// What inspectord's settings promise (issue 18, item 5): a typo in a setting or a value of the
// wrong kind stops it at start naming the setting; a ws endpoint off loopback is refused unless
// allow_remote_ws; past max_sessions a Start is refused naming it; a session idle for
// session_idle_s is dropped (NOT_FOUND from then on), one in use is not.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "insp/v1/health.pb.h"
#include "insp/v1/mission.pb.h"
#include "rpc_client.h"
#include "support.h"

namespace {

namespace v1 = insp::v1;
using insp::client::RpcClient;
using insp::client::RpcFailure;
using insp::test::Daemon;
using insp::test::Spawn;
using insp::test::Wait;

struct Exit {
  int status;
  std::string err;
};

// Runs inspectord with `config` until it exits (it must: every config here is bad).
Exit StartWith(const std::string& config) {
  static int count = 0;
  const auto dir = std::filesystem::temp_directory_path() /
                   ("config-test-" + std::to_string(getpid()) + "-" + std::to_string(++count));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "c.yaml") << config;
  FILE* err = std::fopen((dir / "err.txt").c_str(), "w+");
  const int status =
      Wait(Spawn({INSPECTORD, "--config", (dir / "c.yaml").string()}, -1, fileno(err)));
  std::fclose(err);
  std::ifstream in(dir / "err.txt");
  std::stringstream text;
  text << in.rdbuf();
  std::filesystem::remove_all(dir);
  return {status, text.str()};
}

const char* kEndpoints = "endpoint: tcp://127.0.0.1:*\npub_endpoint: tcp://127.0.0.1:*\n";

TEST(Config, ATypoOrABadValueStopsTheServerNamingTheSetting) {
  const Exit typo = StartWith(std::string(kEndpoints) + "max_wrolds: 3\n");
  EXPECT_NE(typo.status, 0);
  EXPECT_NE(typo.err.find("unknown setting 'max_wrolds'"), std::string::npos) << typo.err;
  const Exit kind = StartWith(std::string(kEndpoints) + "max_worlds: many\n");
  EXPECT_NE(kind.status, 0);
  EXPECT_NE(kind.err.find("bad value for 'max_worlds'"), std::string::npos) << kind.err;
  const Exit range = StartWith(std::string(kEndpoints) + "max_plan_time_s: -1\n");
  EXPECT_NE(range.status, 0);
  EXPECT_NE(range.err.find("max_plan_time_s must be"), std::string::npos) << range.err;
  const Exit grace = StartWith(std::string(kEndpoints) + "shutdown_grace_s: 0\n");
  EXPECT_NE(grace.status, 0);
  EXPECT_NE(grace.err.find("shutdown_grace_s must be"), std::string::npos) << grace.err;
}

TEST(Config, AWebSocketEndpointOffLoopbackNeedsAllowRemoteWs) {
  const Exit refused = StartWith(std::string(kEndpoints) + "ws_endpoint: ws://0.0.0.0:*\n");
  EXPECT_NE(refused.status, 0);
  EXPECT_NE(refused.err.find("is not on loopback; set allow_remote_ws"), std::string::npos)
      << refused.err;
  // Allowed, it binds (and serves).
  Daemon allowed(std::string(kEndpoints) + "ws_endpoint: ws://0.0.0.0:*\nallow_remote_ws: true\n");
  RpcClient rpc(allowed.endpoint(), 30.0, 1);
  v1::HealthCheckReply health;
  rpc.Call("/insp.v1.Health/Check", v1::HealthCheckRequest{}, &health);
  EXPECT_EQ(health.status(), v1::HealthCheckReply::SERVING);
}

std::string Start(RpcClient& rpc) {
  insp::client::LoadScene(rpc, "cube");
  v1::StartRequest start;
  start.set_method(v1::P2P);
  v1::StartReply started;
  rpc.Call("/insp.v1.Mission/Start", start, &started, 120.0);
  return started.session();
}

TEST(Config, PastMaxSessionsAStartIsRefusedNamingIt) {
  Daemon server(std::string(kEndpoints) + "ws_endpoint: ws://127.0.0.1:*\nmax_sessions: 2\n");
  RpcClient rpc(server.endpoint(), 60.0, 1);
  Start(rpc);
  Start(rpc);
  try {
    Start(rpc);
    ADD_FAILURE() << "a third session started past max_sessions 2";
  } catch (const RpcFailure& e) {
    EXPECT_EQ(e.code(), v1::RESOURCE_EXHAUSTED);
    EXPECT_NE(std::string(e.what()).find("max_sessions"), std::string::npos) << e.what();
  }
}

TEST(Config, ASessionIdleForSessionIdleSIsDroppedAndOneInUseIsNot) {
  Daemon server(std::string(kEndpoints) + "ws_endpoint: ws://127.0.0.1:*\nsession_idle_s: 2\n");
  RpcClient idle(server.endpoint(), 60.0, 1), busy(server.endpoint(), 60.0, 1);
  const std::string forgotten = Start(idle), kept = Start(busy);
  idle.set_session(forgotten);
  busy.set_session(kept);
  v1::StatusReply status;
  // For 5 s (2.5 timeouts) one session is asked every 0.5 s, the other never.
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  int asked = 0;
  while (std::chrono::steady_clock::now() < until) {
    busy.Call("/insp.v1.Mission/Status", v1::StatusRequest{}, &status);
    ++asked;
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  EXPECT_GE(asked, 8);
  try {
    idle.Call("/insp.v1.Mission/Status", v1::StatusRequest{}, &status);
    ADD_FAILURE() << "a session idle for 5 s outlived session_idle_s 2";
  } catch (const RpcFailure& e) {
    EXPECT_EQ(e.code(), v1::NOT_FOUND) << e.what();
  }
  busy.Call("/insp.v1.Mission/Status", v1::StatusRequest{}, &status);  // still there
}

}  // namespace
