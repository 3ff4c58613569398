// CurveZMQ on inspectord's tcp endpoint, over real sockets: keys made by `insp keys new`, an
// allowed client is served, a client with keys the server does not list and a plain client
// get nothing, browsers on the ws endpoint still get in, and bad CURVE settings stop the
// server with a message naming them.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "insp/common/keys.h"
#include "insp/v1/health.pb.h"
#include "rpc_client.h"
#include "support.h"

namespace {

using insp::client::CurveKeys;
using insp::client::LoadCurveKeys;
using insp::client::RpcClient;
using insp::test::Daemon;
using insp::test::Spawn;
using insp::test::Wait;
namespace v1 = insp::v1;

const std::filesystem::path& Dir() {
  static const std::filesystem::path dir = [] {
    auto d = std::filesystem::temp_directory_path() / ("insp-curve-" + std::to_string(getpid()));
    std::filesystem::create_directories(d);
    for (const char* name : {"server", "alice", "mallory"})
      if (Wait(Spawn({INSP, "keys", "new", (d / name).string()})) != 0)
        throw std::runtime_error("insp keys new failed");
    return d;
  }();
  return dir;
}

std::string Key(const char* file) { return (Dir() / file).string(); }

std::string Config(const std::string& extra) {
  return "endpoint: tcp://127.0.0.1:*\nws_endpoint: ws://127.0.0.1:*\n"
         "pub_endpoint: tcp://127.0.0.1:*\n" +
         extra;
}

Daemon& Server() {
  static Daemon d(Config("curve_key_file: " + Key("server.key") + "\ncurve_clients: [" +
                         Key("alice.pub") + "]\n"));
  return d;
}

// A refused client gets no reply at all (ZAP drops it): 1.5 s tells; an allowed one is given
// time enough for a loaded machine.
bool Answers(const std::string& endpoint, const CurveKeys& keys, double timeout_s = 1.5) {
  RpcClient rpc(endpoint, timeout_s, 0, keys);
  try {
    v1::HealthCheckReply h;
    rpc.Call("/insp.v1.Health/Check", v1::HealthCheckRequest{}, &h);
    return h.status() == v1::HealthCheckReply::SERVING;
  } catch (const std::runtime_error&) {  // no reply
    return false;
  }
}

TEST(Curve, KeyFilesFromInspKeysNewAreValidAndTheSecretIsPrivate) {
  const insp::keys::KeyPair alice = insp::keys::ReadKeyFile(Key("alice.key"));
  EXPECT_TRUE(insp::keys::IsZ85Key(alice.public_key));
  EXPECT_TRUE(insp::keys::IsZ85Key(alice.secret_key));
  EXPECT_EQ(insp::keys::ReadKeyFile(Key("alice.pub")).public_key, alice.public_key);
  EXPECT_TRUE(insp::keys::ReadKeyFile(Key("alice.pub")).secret_key.empty());
  EXPECT_EQ(std::filesystem::status(Key("alice.key")).permissions() &
                (std::filesystem::perms::group_all | std::filesystem::perms::others_all),
            std::filesystem::perms::none);
  std::ofstream(Key("broken.key")) << "public not-a-key\n";
  EXPECT_THROW(insp::keys::ReadKeyFile(Key("broken.key")), std::invalid_argument);
}

TEST(Curve, AnAllowedClientIsServedOthersGetNothing) {
  const std::string endpoint = Server().endpoint();
  EXPECT_TRUE(Answers(endpoint, LoadCurveKeys(Key("server.pub"), Key("alice.key")), 30.0));
  EXPECT_FALSE(Answers(endpoint, LoadCurveKeys(Key("server.pub"), Key("mallory.key"))));
  EXPECT_FALSE(Answers(endpoint, {}));  // plain, no CURVE
  // The right client with a wrong idea of the server's key does not get in either.
  EXPECT_FALSE(Answers(endpoint, LoadCurveKeys(Key("mallory.pub"), Key("alice.key"))));
  EXPECT_TRUE(Answers(endpoint, LoadCurveKeys(Key("server.pub"), Key("alice.key")), 30.0));
}

TEST(Curve, BrowsersStillReachTheWebSocketEndpoint) {
  insp::test::ZwsClient ws(Server().ws_endpoint());
  ws.Send(0, "");
  uint8_t flags = 0xff;
  std::string body;
  ASSERT_TRUE(ws.Receive(&flags, &body));  // the server's routing id: the connection is up
  v1::RequestEnvelope e;
  e.set_method("/insp.v1.Health/Check");
  e.set_request_id("ws-1");
  e.set_api_version(1);
  ws.Send(0, e.SerializeAsString());
  ASSERT_TRUE(ws.Receive(&flags, &body));
  v1::ReplyEnvelope reply;
  ASSERT_TRUE(reply.ParseFromString(body));
  EXPECT_EQ(reply.code(), v1::OK) << reply.message();
}

TEST(Curve, BadCurveSettingsStopTheServerWithAMessage) {
  auto refused = [](const std::string& extra, const std::string& words) {
    const std::string file = Key("bad.yaml");
    std::ofstream(file) << Config(extra);
    const std::string log = Key("bad.log");
    FILE* out = std::fopen(log.c_str(), "w");
    const int status = Wait(Spawn({INSPECTORD, "--config", file}, fileno(out), fileno(out)));
    std::fclose(out);
    std::ifstream in(log);
    const std::string text((std::istreambuf_iterator<char>(in)), {});
    EXPECT_EQ(status, 1) << text;
    EXPECT_NE(text.find(words), std::string::npos) << text;
  };
  refused("curve_key_file: " + Key("server.key") + "\n", "go together");
  refused("curve_key_file: " + Key("server.pub") + "\ncurve_clients: [" + Key("alice.pub") + "]\n",
          "has no secret key");
  refused("curve_key_file: " + Key("server.key") + "\ncurve_clients: [" + Key("nobody.pub") + "]\n",
          "cannot be read");
}

}  // namespace
