// inspectord over real sockets: a child inspectord on a free loopback port, insp-sim missions
// against it, every kind of bad input answered with the right code while a mission keeps
// running, de-duplication of a retried Step, and a clean SIGTERM.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "insp/v1/health.pb.h"
#include "insp/v1/mission.pb.h"
#include "insp/v1/world.pb.h"
#include "rpc_client.h"

extern char** environ;

namespace {

using insp::client::RpcClient;
using insp::client::RpcFailure;
namespace v1 = insp::v1;

pid_t Spawn(std::vector<std::string> args, int stdout_fd = -1) {
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (stdout_fd >= 0) posix_spawn_file_actions_adddup2(&actions, stdout_fd, STDOUT_FILENO);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  return rc == 0 ? pid : -1;
}

int Wait(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// inspectord with a small message limit on a free port; the endpoint from its first line.
class Daemon {
 public:
  Daemon() {
    config_ = std::filesystem::temp_directory_path() /
              ("inspectord-test-" + std::to_string(getpid()) + ".yaml");
    std::ofstream(config_)
        << "endpoint: tcp://127.0.0.1:*\nworkers: 4\nmax_message_bytes: 1048576\n";
    int fds[2];
    if (pipe(fds) != 0) throw std::runtime_error("pipe");
    pid_ = Spawn({INSPECTORD, "--config", config_.string()}, fds[1]);
    close(fds[1]);
    out_ = fdopen(fds[0], "r");
    char line[256] = {0};
    if (pid_ < 0 || !fgets(line, sizeof line, out_))
      throw std::runtime_error("inspectord did not start");
    const std::string text(line);
    const std::string prefix = "inspectord listening on ";
    if (text.rfind(prefix, 0) != 0) throw std::runtime_error("unexpected: " + text);
    endpoint_ = text.substr(prefix.size());
    endpoint_.erase(endpoint_.find_last_not_of("\n\r") + 1);
  }
  ~Daemon() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      Wait(pid_);
    }
    if (out_) fclose(out_);
    std::filesystem::remove(config_);
  }
  const std::string& endpoint() const { return endpoint_; }
  // SIGTERM; returns the exit status and what it printed after the first line.
  int Terminate(std::string* rest) {
    kill(pid_, SIGTERM);
    const int status = Wait(pid_);
    pid_ = -1;
    char line[256];
    while (fgets(line, sizeof line, out_)) *rest += line;
    return status;
  }

 private:
  std::filesystem::path config_;
  pid_t pid_ = -1;
  FILE* out_ = nullptr;
  std::string endpoint_;
};

Daemon& Server() {
  static Daemon d;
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
std::string StartMission(RpcClient& rpc, v1::StartReply* started) {
  v1::LoadSceneRequest load;
  load.set_scene("cube");
  v1::WorldInfo info;
  rpc.Call("/insp.v1.World/LoadScene", load, &info, 60.0);
  v1::StartRequest start;
  start.set_method(v1::P2P);
  rpc.Call("/insp.v1.Mission/Start", start, started, 120.0);
  return started->session();
}

v1::RequestEnvelope StepEnvelope(const std::string& session, const std::string& id,
                                 const v1::StartReply& started, double t, double z_offset = 0.0) {
  v1::StepRequest step;
  step.set_time_s(t);
  *step.mutable_state()->mutable_position() = started.home();
  step.mutable_state()->mutable_position()->set_z(started.home().z() + z_offset);
  step.mutable_state()->mutable_velocity();
  v1::RequestEnvelope e;
  e.set_method("/insp.v1.Mission/Step");
  e.set_request_id(id);
  e.set_session(session);
  e.set_api_version(1);
  e.set_payload(step.SerializeAsString());
  return e;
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

// Last (gtest runs the tests of a file in order): SIGTERM ends the server cleanly.
TEST(Inspectord, ZSigtermEndsTheServerCleanly) {
  std::string rest;
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(Server().Terminate(&rest), 0);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(5));
  EXPECT_NE(rest.find("inspectord stopped"), std::string::npos) << rest;
}

}  // namespace
