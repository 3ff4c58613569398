// inspectord: the inspection planning server (SPEC §2).
//   inspectord [--config FILE] [--endpoint tcp://127.0.0.1:5555] [--ws-endpoint ws://…]
//              [--pub-endpoint tcp://…] [--workers N] [--scene NAME]
// Prints "inspectord listening on ENDPOINT" once bound; SIGTERM or SIGINT stop it cleanly.
#include <malloc.h>
#include <CLI/CLI.hpp>

#include <csignal>
#include <iostream>

#include "insp/mpc/solver_pool.h"
#include "insp/service/server.h"

namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }
}  // namespace

int main(int argc, char** argv) {
  if (insp::mpc::RunSolverHostIfAsked(argc, argv)) return 0;  // a solver host of the server
  // Fixed thresholds: glibc otherwise raises its mmap threshold after a large block is freed
  // (up to 32 MB, the trim threshold to twice that), and a deleted world's pages then stay in
  // the tops of the worker threads' arenas, which free() trims only past that threshold and
  // malloc_trim never. 50 worlds created and deleted took the server from 88 to 140 MB resident
  // with under 1.5 MB in use (heaptrack: nothing leaked); with malloc_trim alone from 41 to 64 MB,
  // with these alone from 64 to 80 MB, with both from 26.5 to 27.5 MB. Planning's page faults
  // are unchanged (tests/worlds_memory_test.cc).
  mallopt(M_MMAP_THRESHOLD, 1 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 20);
  CLI::App app{"inspectord: the inspection planning server"};
  std::string config_file, endpoint, ws_endpoint, pub_endpoint, scene, mission_log;
  int workers = 0;
  double idle = 0.0, fleet_lost = 0.0;
  app.add_option("--config", config_file, "YAML config file (every setting below, and more)");
  app.add_option("--endpoint", endpoint, "tcp://HOST:PORT (default tcp://127.0.0.1:5555)");
  app.add_option("--ws-endpoint", ws_endpoint, "ws://127.0.0.1:PORT for browsers (ZWS2.0)");
  app.add_option("--pub-endpoint", pub_endpoint, "tcp://HOST:PORT for telemetry (PUB)");
  app.add_option("--workers", workers, "worker threads (default 4)");
  app.add_option("--scene", scene, "built-in scene to load at start");
  app.add_option("--session-idle", idle, "seconds before an idle session is dropped");
  app.add_option("--fleet-lost-after", fleet_lost,
                 "seconds without a request after which a fleet's drone is lost (default 10)");
  app.add_option("--mission-log", mission_log,
                 "the durable mission log (SQLite file; created if absent) for resume");
  std::vector<std::string> data_dirs;
  app.add_option("--data-dir", data_dirs,
                 "a directory whose files requests may name by path (repeatable; default none)");
  CLI11_PARSE(app, argc, argv);
  try {
    insp::service::ServerConfig c;
    if (!config_file.empty()) c = insp::service::ReadServerConfig(config_file);
    if (!endpoint.empty()) c.endpoint = endpoint;
    if (!ws_endpoint.empty()) c.ws_endpoint = ws_endpoint;
    if (!pub_endpoint.empty()) c.pub_endpoint = pub_endpoint;
    if (workers > 0) c.workers = workers;
    if (!scene.empty()) c.scene = scene;
    if (idle > 0.0) c.session_idle_s = idle;
    if (fleet_lost > 0.0) c.fleet_lost_after_s = fleet_lost;
    if (!mission_log.empty()) c.mission_log = mission_log;
    if (!data_dirs.empty()) c.data_dirs = data_dirs;
    std::signal(SIGTERM, OnSignal);
    std::signal(SIGINT, OnSignal);
    insp::service::Server server(c);
    std::cout << "inspectord listening on " << server.endpoint() << std::endl;
    if (!server.ws_endpoint().empty())
      std::cout << "inspectord ws on " << server.ws_endpoint() << std::endl;
    if (!server.pub_endpoint().empty())
      std::cout << "inspectord telemetry on " << server.pub_endpoint() << std::endl;
    server.Serve(g_stop);
    std::cout << "inspectord stopped" << std::endl;
  } catch (const std::exception& e) {
    std::cerr << "inspectord: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
