#include "insp/service/server.h"

#include <sys/stat.h>

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <iostream>
#include <map>
#include <set>
#include <thread>
#include <vector>
#include <zmq.hpp>
#include <zmq_addon.hpp>

#include "dispatcher.h"
#include "handlers.h"
#include "insp/common/keys.h"
#include "insp/mpc/solver_pool.h"

namespace insp::service {
namespace {

constexpr const char* kReplies = "inproc://replies";
constexpr const char* kTelemetry = "inproc://telemetry";

struct Job {
  uint64_t id = 0;                    // its key in Impl::in_flight_
  std::vector<zmq::message_t> route;  // identity (and the REQ delimiter), echoed back
  std::string payload;
  std::string client;  // the CURVE key (ZAP User-Id) or the peer's address
};

std::vector<zmq::message_t> Copy(const std::vector<zmq::message_t>& route) {
  std::vector<zmq::message_t> copy;
  for (const zmq::message_t& m : route) copy.emplace_back(m.data(), m.size());
  return copy;
}

// Who sent a message: the ZAP user id (the client's CURVE key) when there is one, else the
// peer's address ("" when libzmq knows neither).
std::string ClientOf(zmq::message_t& m) {
  for (const char* property : {"User-Id", "Peer-Address"}) {
    const char* value = zmq_msg_gets(m.handle(), property);
    if (value && *value) return value;
  }
  return "";
}

}  // namespace

bool ServerConfig::IsValid(std::string* why) const {
  if (endpoint.rfind("tcp://", 0) != 0 && endpoint.rfind("ipc://", 0) != 0) {
    *why = "endpoint '" + endpoint + "' must be tcp://HOST:PORT or ipc://PATH";
    return false;
  }
  if (max_missions < 1) {
    *why = "max_missions must be >= 1";
    return false;
  }
  if (!(take_off_spacing_s >= 0.0 && take_off_spacing_s <= 10.0)) {
    *why = "take_off_spacing_s must be in [0, 10] seconds";
    return false;
  }
  if (solver_hosts < -1 || solver_hosts > 64) {
    *why = "solver_hosts must be -1 (one per core), 0 (none) or up to 64";
    return false;
  }
  if (!ws_endpoint.empty()) {
    if (ws_endpoint.rfind("ws://", 0) != 0) {
      *why = "ws_endpoint '" + ws_endpoint + "' must be ws://HOST:PORT";
      return false;
    }
    const std::string host = ws_endpoint.substr(5, ws_endpoint.rfind(':') - 5);
    const bool loopback = host == "127.0.0.1" || host == "localhost" || host == "[::1]";
    if (!loopback && !allow_remote_ws) {
      *why = "ws_endpoint '" + ws_endpoint +
             "' is not on loopback; set allow_remote_ws to bind it elsewhere";
      return false;
    }
  }
  if (!pub_endpoint.empty() && pub_endpoint.rfind("tcp://", 0) != 0 &&
      pub_endpoint.rfind("ipc://", 0) != 0 && pub_endpoint.rfind("ws://", 0) != 0) {
    *why = "pub_endpoint '" + pub_endpoint + "' must be tcp://, ipc:// or ws://";
    return false;
  }
  if (heartbeat_ms < 0) {
    *why = "heartbeat_ms must be >= 0";
    return false;
  }
  if (workers < 1 || workers > 64) {
    *why = "workers (" + std::to_string(workers) + ") must be in [1, 64]";
    return false;
  }
  if (!(session_idle_s > 0.0)) {
    *why = "session_idle_s must be > 0";
    return false;
  }
  if (!(std::isfinite(fleet_lost_after_s) && fleet_lost_after_s > 0.0)) {
    *why = "fleet_lost_after_s must be finite and > 0";
    return false;
  }
  if (max_message_bytes < 1024) {
    *why = "max_message_bytes must be >= 1024";
    return false;
  }
  if (max_sessions < 1) {
    *why = "max_sessions must be >= 1";
    return false;
  }
  if (max_sessions_per_client < 1 || max_in_flight_per_session < 1 || max_mesh_triangles < 1) {
    *why = "max_sessions_per_client, max_in_flight_per_session and max_mesh_triangles must be >= 1";
    return false;
  }
  if (curve_key_file.empty() != curve_clients.empty()) {
    *why = "curve_key_file and curve_clients go together (CURVE needs both)";
    return false;
  }
  if (max_worlds < 1 || max_world_triangles < 1) {
    *why = "max_worlds and max_world_triangles must be >= 1";
    return false;
  }
  if (!(shutdown_grace_s > 0.0 && shutdown_grace_s <= 600.0)) {
    *why = "shutdown_grace_s must be in (0, 600] seconds";
    return false;
  }
  if (!(max_plan_time_s > 0.0) || !std::isfinite(max_plan_time_s)) {
    *why = "max_plan_time_s must be a finite number of seconds > 0";
    return false;
  }
  for (const std::string& d : data_dirs) {
    struct stat st {};
    if (d.empty() || d.front() != '/' || stat(d.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) {
      *why = "data_dirs: '" + d + "' is not an absolute path to a directory";
      return false;
    }
  }
  return true;
}

ServerConfig ReadServerConfig(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(path + ": " + e.what());
  }
  ServerConfig c;
  if (!root || root.IsNull()) return c;
  if (!root.IsMap()) throw std::invalid_argument(path + ": expected a map of settings");
  for (const auto& kv : root) {
    const std::string key = kv.first.as<std::string>();
    try {
      if (key == "endpoint") {
        c.endpoint = kv.second.as<std::string>();
      } else if (key == "workers") {
        c.workers = kv.second.as<int>();
      } else if (key == "session_idle_s") {
        c.session_idle_s = kv.second.as<double>();
      } else if (key == "max_message_bytes") {
        c.max_message_bytes = kv.second.as<size_t>();
      } else if (key == "max_sessions") {
        c.max_sessions = kv.second.as<int>();
      } else if (key == "scene") {
        c.scene = kv.second.as<std::string>();
      } else if (key == "ws_endpoint") {
        c.ws_endpoint = kv.second.as<std::string>();
      } else if (key == "allow_remote_ws") {
        c.allow_remote_ws = kv.second.as<bool>();
      } else if (key == "pub_endpoint") {
        c.pub_endpoint = kv.second.as<std::string>();
      } else if (key == "heartbeat_ms") {
        c.heartbeat_ms = kv.second.as<int>();
      } else if (key == "max_sessions_per_client") {
        c.max_sessions_per_client = kv.second.as<int>();
      } else if (key == "max_in_flight_per_session") {
        c.max_in_flight_per_session = kv.second.as<int>();
      } else if (key == "max_mesh_triangles") {
        c.max_mesh_triangles = kv.second.as<int>();
      } else if (key == "curve_key_file") {
        c.curve_key_file = kv.second.as<std::string>();
      } else if (key == "curve_clients") {
        c.curve_clients = kv.second.as<std::vector<std::string>>();
      } else if (key == "max_missions") {
        c.max_missions = kv.second.as<int>();
      } else if (key == "take_off_spacing_s") {
        c.take_off_spacing_s = kv.second.as<double>();
      } else if (key == "solver_hosts") {
        c.solver_hosts = kv.second.as<int>();
      } else if (key == "fleet_lost_after_s") {
        c.fleet_lost_after_s = kv.second.as<double>();
      } else if (key == "mission_log") {
        c.mission_log = kv.second.as<std::string>();
      } else if (key == "ws_viewers_see_all_worlds") {
        c.ws_viewers_see_all_worlds = kv.second.as<bool>();
      } else if (key == "max_worlds") {
        c.max_worlds = kv.second.as<int>();
      } else if (key == "max_world_triangles") {
        c.max_world_triangles = kv.second.as<int64_t>();
      } else if (key == "max_plan_time_s") {
        c.max_plan_time_s = kv.second.as<double>();
      } else if (key == "shutdown_grace_s") {
        c.shutdown_grace_s = kv.second.as<double>();
      } else if (key == "data_dirs") {
        c.data_dirs = kv.second.as<std::vector<std::string>>();
      } else {
        throw std::invalid_argument(path + ": unknown setting '" + key + "'");
      }
    } catch (const YAML::Exception& e) {
      throw std::invalid_argument(path + ": bad value for '" + key + "': " + e.what());
    }
  }
  return c;
}

const ServerConfig& Validated(const ServerConfig& config) {
  std::string why;
  if (!config.IsValid(&why)) throw std::invalid_argument("server config: " + why);
  return config;
}

// The solver host processes for the server's lifetime (-1: one per core).
class SolverHostsRunning {
 public:
  explicit SolverHostsRunning(int hosts) {
    if (hosts < 0) hosts = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    if (hosts > 0) mpc::StartSolverHosts(hosts);
  }
  ~SolverHostsRunning() { mpc::StopSolverHosts(); }
  SolverHostsRunning(const SolverHostsRunning&) = delete;
  SolverHostsRunning& operator=(const SolverHostsRunning&) = delete;
};

class Server::Impl {
 public:
  explicit Impl(const ServerConfig& config)
      : config_(Validated(config)),  // before the hosts start or the log is opened
        hosts_(config.solver_hosts),
        state_(config),
        frontend_(context_, zmq::socket_type::router),
        replies_(context_, zmq::socket_type::pull) {
    std::string why;
    if (!config.IsValid(&why)) throw std::invalid_argument("server config: " + why);
    state_.Register(&dispatcher_);
    // A hard stop far above the limit (libzmq drops such a peer); between the two the
    // request is answered with RESOURCE_EXHAUSTED.
    frontend_.set(zmq::sockopt::maxmsgsize, static_cast<int64_t>(4 * config.max_message_bytes));
    frontend_.set(zmq::sockopt::linger, 0);
    frontend_.set(zmq::sockopt::router_mandatory, 0);
    if (config.heartbeat_ms > 0) {
      frontend_.set(zmq::sockopt::heartbeat_ivl, config.heartbeat_ms);
      frontend_.set(zmq::sockopt::heartbeat_timeout, 3 * config.heartbeat_ms);
      frontend_.set(zmq::sockopt::heartbeat_ttl, 3 * config.heartbeat_ms);
    }
    if (!config.curve_key_file.empty()) StartCurve(config);
    auto bind = [](zmq::socket_t& s, const std::string& endpoint) {
      try {
        s.bind(endpoint);
      } catch (const zmq::error_t& e) {
        throw std::runtime_error("cannot bind " + endpoint + ": " + e.what());
      }
      return s.get(zmq::sockopt::last_endpoint);
    };
    endpoint_ = bind(frontend_, config.endpoint);
    // The same ROUTER serves browsers: replies find their peer by identity on either transport.
    // No ZMTP heartbeats there: libzmq 4.3.4 asserts (_mechanism != NULL,
    // stream_engine_base.cpp:624) when it pings a ZWS2.0 peer, which has no mechanism, and the
    // whole server aborts. A listener keeps the options it was bound with, so turning them off
    // now leaves the tcp endpoint's heartbeats on.
    if (!config.ws_endpoint.empty()) {
      frontend_.set(zmq::sockopt::heartbeat_ivl, 0);
      // No CURVE either: browsers have no keys. (No ZAP domain is set, so libzmq asks the ZAP
      // handler about CURVE peers only, not about these NULL-mechanism ones.)
      frontend_.set(zmq::sockopt::curve_server, 0);
      ws_endpoint_ = bind(frontend_, config.ws_endpoint);
    }
    if (!config.pub_endpoint.empty()) {
      publisher_ = std::make_unique<zmq::socket_t>(context_, zmq::socket_type::pub);
      publisher_->set(zmq::sockopt::linger, 0);
      pub_endpoint_ = bind(*publisher_, config.pub_endpoint);
    }
    replies_.bind(kReplies);
    telemetry_.bind(kTelemetry);
  }

  std::string endpoint() const { return endpoint_; }
  std::string ws_endpoint() const { return ws_endpoint_; }
  std::string pub_endpoint() const { return pub_endpoint_; }

  void Serve(const std::atomic<bool>& stop) {
    std::vector<std::thread> workers;
    for (int i = 0; i < config_.workers; ++i) workers.emplace_back([this] { Work(); });
    auto last_sweep = Clock::now();
    while (!stop) {
      zmq::pollitem_t items[] = {{frontend_.handle(), 0, ZMQ_POLLIN, 0},
                                 {replies_.handle(), 0, ZMQ_POLLIN, 0},
                                 {telemetry_.handle(), 0, ZMQ_POLLIN, 0}};
      try {
        zmq::poll(items, 3, std::chrono::milliseconds(100));
      } catch (const zmq::error_t& e) {
        if (e.num() == EINTR) continue;  // a signal: check `stop`
        throw;
      }
      if (items[0].revents & ZMQ_POLLIN) Receive();
      if (items[1].revents & ZMQ_POLLIN) ForwardReply();
      if (items[2].revents & ZMQ_POLLIN) {  // [topic, Telemetry] from a worker
        std::vector<zmq::message_t> parts;
        if (zmq::recv_multipart(telemetry_, std::back_inserter(parts)) && publisher_)
          zmq::send_multipart(*publisher_, parts, zmq::send_flags::dontwait);
      }
      if (Clock::now() - last_sweep > std::chrono::seconds(1)) {
        state_.ExpireSessions();
        last_sweep = Clock::now();
      }
    }
    Drain();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stopping_ = true;
    }
    cv_.notify_all();
    for (std::thread& t : workers) t.join();
    while (ForwardReply(zmq::recv_flags::dontwait)) {  // the last ones, if any
    }
    // Closed with the server: what is still queued to clients leaves first.
    frontend_.set(zmq::sockopt::linger, 2000);
  }

 private:
  // Stopping: no new work (what arrives or is queued is refused), the requests being served
  // answered as they finish, for up to shutdown_grace_s; those still running then refused.
  void Drain() {
    std::deque<Job> queued;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      queued.swap(jobs_);
    }
    for (const Job& job : queued) Refuse(job.id, job.payload);
    const auto until = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                          std::chrono::duration<double>(config_.shutdown_grace_s));
    while (!in_flight_.empty() && Clock::now() < until) {
      zmq::pollitem_t items[] = {{frontend_.handle(), 0, ZMQ_POLLIN, 0},
                                 {replies_.handle(), 0, ZMQ_POLLIN, 0}};
      try {
        zmq::poll(items, 2, std::chrono::milliseconds(100));
      } catch (const zmq::error_t& e) {
        if (e.num() == EINTR) continue;
        throw;
      }
      if (items[0].revents & ZMQ_POLLIN) {
        Job job;
        if (Take(&job)) Refuse(job.id, job.payload);
      }
      if (items[1].revents & ZMQ_POLLIN) ForwardReply();
    }
    std::vector<uint64_t> unfinished;
    for (const auto& entry : in_flight_) unfinished.push_back(entry.first);
    for (uint64_t id : unfinished) Refuse(id, "");  // their replies, if any, are dropped
  }

  // UNAVAILABLE to a request (its request_id from `payload`, none when empty).
  void Refuse(uint64_t id, const std::string& payload) {
    const auto it = in_flight_.find(id);
    if (it == in_flight_.end()) return;
    std::vector<zmq::message_t> parts = std::move(it->second);
    in_flight_.erase(it);
    parts.emplace_back(UnavailableReply(
        payload,
        "inspectord is shutting down: retry when it is back (the mission log keeps "
        "every acknowledged event)"));
    zmq::send_multipart(frontend_, parts, zmq::send_flags::dontwait);
  }

  // A request from the frontend, in in_flight_ until it is answered (false: none to answer).
  bool Take(Job* job) {
    std::vector<zmq::message_t> parts;
    if (!zmq::recv_multipart(frontend_, std::back_inserter(parts), zmq::recv_flags::dontwait))
      return false;
    if (parts.size() < 2) return false;  // no identity: nothing to answer
    job->id = next_job_++;
    job->client = ClientOf(parts.back());
    job->payload = parts.back().to_string();
    parts.pop_back();
    job->route = std::move(parts);
    in_flight_.emplace(job->id, Copy(job->route));
    return true;
  }

  void Receive() {
    Job job;
    if (!Take(&job)) return;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      jobs_.push_back(std::move(job));
    }
    cv_.notify_one();
  }

  // A worker's reply [job id, route…, reply] to its client, unless it was refused already.
  bool ForwardReply(zmq::recv_flags flags = zmq::recv_flags::none) {
    std::vector<zmq::message_t> parts;
    if (!zmq::recv_multipart(replies_, std::back_inserter(parts), flags)) return false;
    uint64_t id = 0;
    std::memcpy(&id, parts.front().data(), std::min(sizeof id, parts.front().size()));
    if (in_flight_.erase(id) == 0) return true;
    zmq::send_multipart(frontend_,
                        std::vector<zmq::message_t>(std::make_move_iterator(parts.begin() + 1),
                                                    std::make_move_iterator(parts.end())),
                        zmq::send_flags::dontwait);
    return true;
  }

  void Work() {
    zmq::socket_t out(context_, zmq::socket_type::push),
        telemetry(context_, zmq::socket_type::push);
    out.connect(kReplies);
    telemetry.connect(kTelemetry);
    telemetry.set(zmq::sockopt::sndhwm, 1000);
    while (true) {
      Job job;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        cv_.wait(lock, [this] { return stopping_ || !jobs_.empty(); });
        if (jobs_.empty()) return;
        job = std::move(jobs_.front());
        jobs_.pop_front();
      }
      std::string topic, message;
      const std::string reply = Handle(job.payload, job.client, &topic, &message);
      if (!topic.empty() && publisher_) {
        telemetry.send(zmq::buffer(topic), zmq::send_flags::sndmore);
        telemetry.send(zmq::buffer(message), zmq::send_flags::dontwait);
      }
      out.send(zmq::buffer(&job.id, sizeof job.id), zmq::send_flags::sndmore);
      for (zmq::message_t& m : job.route) out.send(m, zmq::send_flags::sndmore);
      out.send(zmq::buffer(reply), zmq::send_flags::none);
    }
  }

  std::string Handle(const std::string& payload, const std::string& client, std::string* topic,
                     std::string* telemetry) {
    return HandleRequest(config_, state_, dispatcher_, payload, client, topic, telemetry);
  }

  // CURVE: the server's secret key on the frontend, and a ZAP handler (RFC 27) that lets in
  // the allowed client keys only. Bound before any endpoint, so no connection skips it.
  void StartCurve(const ServerConfig& config) {
    keys::KeyPair server;
    std::set<std::string> allowed;
    try {
      server = keys::ReadKeyFile(config.curve_key_file);
      for (const std::string& c : config.curve_clients) allowed.insert(keys::PublicKeyFrom(c));
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string("server config: ") + e.what());
    }
    if (server.secret_key.empty())
      throw std::invalid_argument("server config: curve_key_file '" + config.curve_key_file +
                                  "' has no secret key (give the .key file, not the .pub)");
    auto zap = std::make_unique<zmq::socket_t>(context_, zmq::socket_type::rep);
    zap->bind("inproc://zeromq.zap.01");
    frontend_.set(zmq::sockopt::curve_server, 1);
    frontend_.set(zmq::sockopt::curve_secretkey, server.secret_key);
    zap_.thread = std::thread([this, zap = std::move(zap), allowed] {
      while (!zap_.stop) {
        zmq::pollitem_t item{zap->handle(), 0, ZMQ_POLLIN, 0};
        zmq::poll(&item, 1, std::chrono::milliseconds(100));
        if (!(item.revents & ZMQ_POLLIN)) continue;
        std::vector<zmq::message_t> request;
        if (!zmq::recv_multipart(*zap, std::back_inserter(request))) continue;
        // version, request id, domain, address, identity, mechanism, credentials…
        std::string code = "400", text = "not allowed", user;
        if (request.size() >= 7 && request[5].to_string() == "CURVE" && request[6].size() == 32) {
          char z85[41];
          zmq_z85_encode(z85, static_cast<const uint8_t*>(request[6].data()), 32);
          if (allowed.count(z85)) code = "200", text = "OK", user = z85;
        }
        const std::string id = request.size() > 1 ? request[1].to_string() : std::string();
        std::array<zmq::const_buffer, 6> reply{zmq::str_buffer("1.0"), zmq::buffer(id),
                                               zmq::buffer(code),      zmq::buffer(text),
                                               zmq::buffer(user),      zmq::const_buffer()};
        zmq::send_multipart(*zap, reply);
      }
    });
  }

  ServerConfig config_;
  SolverHostsRunning hosts_;  // outlives the sessions (their controllers solve there)
  ServiceState state_;
  Dispatcher dispatcher_;
  zmq::context_t context_;
  zmq::socket_t frontend_, replies_;
  zmq::socket_t telemetry_{context_, zmq::socket_type::pull};
  std::unique_ptr<zmq::socket_t> publisher_;
  std::string endpoint_, ws_endpoint_, pub_endpoint_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Job> jobs_;
  bool stopping_ = false;
  // The requests not answered yet, by job id: their routes (the serving thread's alone).
  std::map<uint64_t, std::vector<zmq::message_t>> in_flight_;
  uint64_t next_job_ = 1;
  // The ZAP handler's thread, stopped and joined first however the server goes (a throwing
  // constructor included).
  struct StoppedThread {
    std::thread thread;
    std::atomic<bool> stop{false};
    ~StoppedThread() {
      stop = true;
      if (thread.joinable()) thread.join();
    }
  } zap_;
};

Server::Server(const ServerConfig& config) : impl_(std::make_unique<Impl>(config)) {}
Server::~Server() = default;
std::string Server::endpoint() const { return impl_->endpoint(); }
std::string Server::ws_endpoint() const { return impl_->ws_endpoint(); }
std::string Server::pub_endpoint() const { return impl_->pub_endpoint(); }
void Server::Serve(const std::atomic<bool>& stop) { impl_->Serve(stop); }

}  // namespace insp::service
