// inspectord's server (SPEC §2, §5.5): a ZeroMQ ROUTER frontend for DEALER/REQ clients, a
// worker pool, a dispatcher driven by the protobuf service descriptors, sessions (one per
// mission, idle timeout), de-duplication of retried requests by request_id, and clear error
// replies (gRPC status codes) for every bad input; the world is loaded once and shared
// read-only by all sessions.
#pragma once

#include <atomic>
#include <memory>
#include <string>
#include <vector>

namespace insp::service {

struct ServerConfig {
  std::string endpoint = "tcp://127.0.0.1:5555";  // "tcp://127.0.0.1:*" picks a free port
  // Browsers (ZWS2.0 over WebSocket, libzmq 4.3.4's ws transport); empty = none. Loopback
  // only unless allow_remote_ws.
  std::string ws_endpoint;
  bool allow_remote_ws = false;
  // Telemetry for viewers (PUB; topic "telemetry.SESSION", insp.v1.Telemetry); empty = none.
  std::string pub_endpoint;
  int heartbeat_ms = 2000;  // ZMTP heartbeats on the frontend (0 = off); peers gone after 3×
  int workers = 4;
  // Processes solving the MPC problems (Ipopt/MUMPS solves one at a time per process):
  // -1 = one per core, 0 = in this process (one solve at a time for all sessions).
  int solver_hosts = -1;
  double session_idle_s = 300.0;         // a session unused this long is dropped
  size_t max_message_bytes = 64u << 20;  // larger requests get RESOURCE_EXHAUSTED
  int max_sessions = 64;
  // Missions flying at once (not done): past this a Start or Resume is refused with
  // RESOURCE_EXHAUSTED rather than slowing every mission below its control rate. The load
  // program (bench/service_bench.cc) measures what a machine holds: 16 cube missions at
  // 20 Hz on 2 cores with 2 solver hosts.
  int max_missions = 16;
  // Missions started together take off this far apart (0 = at once): flying the same plan in
  // step, their heaviest MPC solves would all come in the same instants (the load program:
  // 16 cube missions' p99 Step latency ~90 ms started at once, ~20 ms 0.25 s apart). Until
  // its slot a drone at rest is answered with a hover where it is, without a solve; a drone
  // that moves is never held.
  double take_off_spacing_s = 0.25;
  int max_sessions_per_client = 16;    // a client: its CURVE key, else its address
  int max_in_flight_per_session = 2;   // Steps/ReportObstacles of one session served at once
  int max_mesh_triangles = 5'000'000;  // LoadMesh / LoadScene
  // Worlds held at once, and their triangles together: past either the least recently used
  // world no running mission flies on is evicted (NOT_FOUND from then on).
  int max_worlds = 16;
  int64_t max_world_triangles = 20'000'000;
  // The longest a Planner/Plan may be given (PlannerOptions.time_budget_s): a request for more
  // is INVALID_ARGUMENT naming this setting. Each world keeps its newest 64 plans.
  double max_plan_time_s = 600.0;
  // Browsers on the ws endpoint have no identity (ZWS2.0: no CURVE, no peer address): with this
  // they may view every world (World/Info, Mesh, Get, List) — to watch any mission — but plan,
  // fly or delete only their own and shared ones. false: only those.
  bool ws_viewers_see_all_worlds = true;
  // Files a request may name by path (LoadMesh's path): only inside these directories,
  // resolved with realpath (no `..` or symlink leads out); a relative path is taken in the
  // first. Empty (the default) = none: clients upload their files. Anything else is refused
  // with PERMISSION_DENIED before the file is opened, the same answer whether it exists or not.
  std::vector<std::string> data_dirs;
  std::string scene;                   // loaded at start (empty: none until LoadScene)
  // CurveZMQ on the tcp endpoint: the server's key file (`insp keys new`), and the clients
  // allowed in (Z85 public keys or .pub files). Empty = no encryption, no authentication.
  // The ws endpoint never uses it (ZWS2.0 has no security mechanism): keep it on loopback.
  std::string curve_key_file;
  std::vector<std::string> curve_clients;
  // SIGTERM (Serve's stop): the server stops taking work — requests that arrive or wait in
  // the queue are refused with UNAVAILABLE — and the requests being served get this long to
  // finish and be answered; those still running then are refused too (the process ends when
  // they return: a Plan within its time budget, a Step within its solve's).
  double shutdown_grace_s = 30.0;
  // The durable mission log (SQLite; created if absent, its directory must exist): every
  // mission's events, committed before the reply that follows them. Empty = no log (and no
  // Resume).
  std::string mission_log;
  // A fleet's drone (Mission/StartFleet) that sends no request this long (wall clock) while
  // the others wait for its turn is declared lost: its remaining viewpoints go to the others.
  double fleet_lost_after_s = 10.0;

  bool IsValid(std::string* why) const;
};

/// Reads a YAML config file (every field of ServerConfig; unknown keys are errors).
ServerConfig ReadServerConfig(const std::string& path);

class Server {
 public:
  /// Binds the endpoint. Throws std::runtime_error when it cannot (naming the endpoint).
  explicit Server(const ServerConfig& config);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  /// The endpoints actually bound (ports resolved; empty when not configured).
  std::string endpoint() const;
  std::string ws_endpoint() const;
  std::string pub_endpoint() const;
  /// Serves until `stop` becomes true (checked every 100 ms), then drains (shutdown_grace_s)
  /// and returns.
  void Serve(const std::atomic<bool>& stop);

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace insp::service
