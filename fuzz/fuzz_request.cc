// Fuzzes inspectord's request path as a client reaches it: the bytes of one message through
// the envelope decoder, the reply cache, admission and the dispatcher to the handlers, against
// a server state with the cube loaded. Every input must give a reply, never a crash.
// Mission/Start and Planner/Plan are skipped (see below), so mission methods meet unknown
// sessions only. A mission log is on: List, Report and Resume read it.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "dispatcher.h"
#include "handlers.h"
#include "insp/v1/common.pb.h"

namespace {

struct Server {
  insp::service::ServerConfig config;
  insp::service::ServiceState* state;
  insp::service::Dispatcher dispatcher;
  Server() {
    config.scene = "cube";
    config.max_mesh_triangles = 20000;  // keep each input quick
    config.max_message_bytes = 1 << 20;
    // A mission log (fresh per process) for List, Report and Resume to read.
    config.mission_log = "/tmp/insp-fuzz-request-" + std::to_string(::getpid()) + ".db";
    std::remove(config.mission_log.c_str());
    static std::string log_file = config.mission_log;
    std::atexit([] {
      for (const char* suffix : {"", "-wal", "-shm"}) std::remove((log_file + suffix).c_str());
    });
    state = new insp::service::ServiceState(config);  // lives for the process
    state->Register(&dispatcher);
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static Server server;
  // Planning and starting a mission are whole computations (~30 s each under the sanitizers),
  // not input handling: those two methods are left to the unit and socket tests.
  insp::v1::RequestEnvelope e;
  if (e.ParseFromArray(data, static_cast<int>(size)) &&
      (e.method() == "/insp.v1.Mission/Start" || e.method() == "/insp.v1.Planner/Plan"))
    return 0;
  std::string topic, telemetry;
  const std::string reply = insp::service::HandleRequest(
      server.config, *server.state, server.dispatcher,
      std::string(reinterpret_cast<const char*>(data), size), "fuzz", &topic, &telemetry);
  insp::v1::ReplyEnvelope parsed;  // every request gets a reply envelope (an OK reply with
  if (!parsed.ParseFromString(reply)) __builtin_trap();  // nothing in it is 0 bytes: valid)
  return 0;
}
