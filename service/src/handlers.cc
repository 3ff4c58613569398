#include "handlers.h"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>
#include <utility>

#include "insp/geometry/mesh_io.h"
#include "insp/geometry/scenes.h"
#include "insp/mission/run.h"
#include "insp/planner/export.h"
#include "insp/planner/planner.h"
#include "insp/v1/health.pb.h"
#include "insp/v1/mission.pb.h"
#include "insp/v1/planner.pb.h"
#include "insp/v1/world.pb.h"
#include "insp/wire/convert.h"
#include "insp/wire/planner_convert.h"

namespace insp::service {
namespace {

constexpr size_t kRepliesPerSession = 32;
constexpr size_t kStoppedKept = 32;
constexpr double kAtRestMps = 0.1;  // slower than this, a drone may be held for its take-off
constexpr size_t kMaxUploads = 8;
constexpr size_t kMaxUploadBytes = size_t{1} << 30;
std::string ValidUtf8(const std::string& text);  // below

// The start-up scene's owner: no peer is ever called this (ClientOf gives a key or an address).
constexpr const char* kServerOwner = "\x01inspectord";

constexpr const char* kSimulated =
    "this mission is flown by the server's simulator: watch it (Mission/Watch), do not step it";

double SecondsUntil(Clock::time_point t) {
  return std::max(0.0, std::chrono::duration<double>(t - Clock::now()).count());
}

using wire::ToProto;

// An obstacle of a request, validated; INVALID_ARGUMENT naming it.
geometry::Ellipsoid FromProto(const v1::Ellipsoid& e, int index) {
  try {
    return wire::FromProto(e, "obstacle " + std::to_string(index));
  } catch (const std::invalid_argument& err) {
    throw RpcError(v1::INVALID_ARGUMENT, err.what());
  }
}

// A mission flies with the options its plan was planned with (camera, distances, gimbal grid
// for its photos and repairs), not the defaults.
void FlyAsPlanned(const planner::Plan& plan, mission::ExecutiveOptions* o) {
  if (plan.options_json.empty()) return;  // an older plan: the defaults it was planned with
  try {
    o->planner = planner::PlannerOptionsFromJson(plan.options_json);
  } catch (const std::invalid_argument& e) {
    throw RpcError(v1::INVALID_ARGUMENT, std::string("the plan's options: ") + e.what());
  }
}

// The coverage part of a view, from the executive; coverage, score and triangle states are
// recomputed (and the version moves) only when a photo or an infeasible declaration may have
// changed them.
void Refresh(const mission::Executive& e, MissionView* v) {
  v->segment = e.segment();
  v->segments = e.segments();
  if (e.known_obstacles().size() != v->known_obstacles.size())
    v->known_obstacles = e.known_obstacles();
  if (v->triangles_version != 0 && e.photos() == v->photos &&
      e.infeasible().size() == v->infeasible.size())
    return;  // coverage and score move only with these (each sum is over every triangle)
  v->coverage_gp_pct = e.coverage_gp_pct();
  v->coverage_feasible_pct = e.coverage_feasible_pct();
  v->coverage_mesh_pct = e.coverage_mesh_pct();
  v->score = e.score();
  v->photos = e.photos();
  const std::vector<char>& covered = e.covered();
  std::vector<char> states(covered.size(), static_cast<char>(v1::UNOBSERVABLE));
  for (int t : e.plan().m_gp) states[static_cast<size_t>(t)] = static_cast<char>(v1::TO_DO);
  for (const mission::InfeasibleTriangle& f : e.infeasible())
    states[static_cast<size_t>(f.triangle)] = static_cast<char>(v1::INFEASIBLE);
  for (size_t t = 0; t < covered.size(); ++t)
    if (covered[t]) states[t] = static_cast<char>(v1::COVERED);
  v->triangle_states = std::move(states);
  v->infeasible = e.infeasible();
  ++v->triangles_version;
}

// A view after one control step at time t from state x, with the step's events.
void Observe(const mission::Executive& e, double t, const mpc::State& x,
             const mission::Command& cmd, const std::vector<mission::Event>& events,
             MissionView* v) {
  Refresh(e, v);
  v->time_s = t;
  v->state = x;
  v->solve_time_s = cmd.solve.solve_time_s;
  v->solve_status = cmd.solve.message;
  v->predicted.clear();
  for (const mpc::State& p : e.predicted_states()) v->predicted.push_back(p.head<3>());
  for (const mission::Event& ev : events) {
    if (ev.type == mission::Event::Type::kPhoto && mission::PhotoTaken(ev))
      v->photo_poses.emplace_back(ev.time_s, ev.pose);
    if (ev.type == mission::Event::Type::kMissionDone) v->end = ev.detail;
  }
  constexpr double kSamplePeriod = 0.5;
  if (v->timeline.empty() || t >= v->timeline.back().first + kSamplePeriod || cmd.done)
    v->timeline.emplace_back(t, v->coverage_gp_pct);
  v->done = cmd.done;
}

// A mission's view from its log alone (an earlier run of the server); the triangle states
// only with its plan (List needs none).
void ViewFromLog(const mission::LoggedMission& m, const planner::Plan* plan, MissionView* v) {
  v->method = m.record.method;
  v->scene = m.record.scene;
  v->simulated = m.record.simulated;
  v->time_s = m.time_s;
  v->state.head<3>() = m.resume_position;
  v->segment = m.progress.segment;
  v->segments = m.record.segments;
  v->photos = m.progress.photos;
  v->coverage_gp_pct = m.totals.coverage_gp_pct;
  v->coverage_feasible_pct = m.totals.coverage_feasible_pct;
  v->coverage_mesh_pct = m.totals.coverage_mesh_pct;
  v->score = m.totals.score;
  v->done = m.done;
  v->end = m.done ? m.end : "interrupted";
  v->photo_poses = m.photos;
  v->infeasible = m.progress.infeasible;
  v->known_obstacles = m.progress.obstacles;
  if (!plan) return;
  std::vector<char> states(static_cast<size_t>(m.record.triangles),
                           static_cast<char>(v1::UNOBSERVABLE));
  for (int t : plan->m_gp)
    if (t >= 0 && t < m.record.triangles)
      states[static_cast<size_t>(t)] = static_cast<char>(v1::TO_DO);
  for (const mission::InfeasibleTriangle& f : m.progress.infeasible)
    states[static_cast<size_t>(f.triangle)] = static_cast<char>(v1::INFEASIBLE);
  for (int t : m.progress.covered) states[static_cast<size_t>(t)] = static_cast<char>(v1::COVERED);
  v->triangle_states = std::move(states);
  v->triangles_version = 1;
}

template <typename F>
void WithView(Session& s, F&& f) {
  std::lock_guard<std::mutex> lock(s.view_mutex);
  f(static_cast<const MissionView&>(s.view));
}

std::string Bytes(const void* data, size_t size) {
  std::string out(size, '\0');
  if (size != 0) std::memcpy(out.data(), data, size);
  return out;
}

void Describe(const LoadedWorld& w, v1::WorldInfo* info) {
  const geometry::World& world = *w.world;
  info->set_name(ValidUtf8(world.name));
  info->set_world_id(w.id);
  info->set_triangles(world.mesh->num_triangles());
  info->set_surface_area_m2(world.mesh->surface_area());
  info->set_closed(world.mesh_report.closed);
  ToProto(world.workspace.min, info->mutable_workspace_min());
  ToProto(world.workspace.max, info->mutable_workspace_max());
  info->set_known_obstacles(static_cast<int>(world.obstacles.size()));
  info->set_shared(w.shared);
  for (const std::string& warning : world.mesh_report.warnings)
    info->add_warnings(ValidUtf8(warning));
}

std::string NewToken() {
  static std::mutex m;
  static std::mt19937_64 rng(std::random_device{}());
  std::lock_guard<std::mutex> lock(m);
  char buffer[33];
  std::snprintf(buffer, sizeof buffer, "%016llx%016llx", static_cast<unsigned long long>(rng()),
                static_cast<unsigned long long>(rng()));
  return buffer;
}

// Runs f, turning the library's exceptions into status codes.
template <typename F>
void Guard(F&& f) {
  try {
    f();
  } catch (const RpcError&) {
    throw;
  } catch (const geometry::MeshLoadError& e) {
    throw RpcError(v1::INVALID_ARGUMENT, e.what());
  } catch (const std::invalid_argument& e) {
    throw RpcError(v1::INVALID_ARGUMENT, e.what());
  } catch (const std::logic_error& e) {
    throw RpcError(v1::FAILED_PRECONDITION, e.what());
  }
}

// `text` with every byte that does not start a well-formed UTF-8 sequence (no overlongs, no
// surrogates, at most U+10FFFF) replaced by '?': proto3 string fields must be UTF-8, and a
// client cannot parse a reply whose message echoes a user's raw bytes otherwise.
std::string ValidUtf8(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  const auto* b = reinterpret_cast<const unsigned char*>(text.data());
  const size_t n = text.size();
  for (size_t i = 0; i < n;) {
    const unsigned char c = b[i];
    size_t len = c < 0x80           ? 1
                 : (c >> 5) == 0x6  ? 2
                 : (c >> 4) == 0xe  ? 3
                 : (c >> 3) == 0x1e ? 4
                                    : 0;
    bool ok = len > 0 && i + len <= n;
    for (size_t k = 1; ok && k < len; ++k) ok = (b[i + k] & 0xc0) == 0x80;
    if (ok && len > 1) {
      uint32_t cp = c & (0xff >> (len + 1));
      for (size_t k = 1; k < len; ++k) cp = (cp << 6) | (b[i + k] & 0x3f);
      const uint32_t min[] = {0, 0, 0x80, 0x800, 0x10000};
      ok = cp >= min[len] && cp <= 0x10ffff && !(cp >= 0xd800 && cp <= 0xdfff);
    }
    if (ok) {
      out.append(text, i, len);
      i += len;
    } else {
      out += '?';
      ++i;
    }
  }
  return out;
}

std::string ErrorReply(const std::string& request_id, v1::Code code, const std::string& message) {
  v1::ReplyEnvelope r;
  r.set_request_id(request_id);
  r.set_code(code);
  r.set_message(ValidUtf8(message));
  return r.SerializeAsString();
}

}  // namespace

std::string HandleRequest(const ServerConfig& config, ServiceState& state,
                          const Dispatcher& dispatcher, const std::string& payload,
                          const std::string& client, std::string* topic, std::string* telemetry) {
  if (payload.size() > config.max_message_bytes) {
    return ErrorReply("", v1::RESOURCE_EXHAUSTED,
                      "request of " + std::to_string(payload.size()) + " bytes exceeds the " +
                          std::to_string(config.max_message_bytes) + "-byte limit");
  }
  v1::RequestEnvelope request;
  if (!request.ParseFromString(payload) || request.method().empty()) {
    return ErrorReply("", v1::INVALID_ARGUMENT,
                      "the frame is not an insp.v1.RequestEnvelope with a method");
  }
  if (request.api_version() != 1) {
    return ErrorReply(request.request_id(), v1::FAILED_PRECONDITION,
                      "api_version " + std::to_string(request.api_version()) +
                          " is not supported (this server speaks 1)");
  }
  v1::ReplyEnvelope reply;
  reply.set_request_id(request.request_id());
  CallContext context{request.session(), request.request_id(), client, {}};
  std::string out;
  try {
    // A retry of a request answered before gets that reply; one whose first copy is still
    // served waits for its reply (a Lazy-Pirate resend on a new socket), not a slot.
    const std::shared_ptr<Session> session =
        request.session().empty() ? nullptr : state.SessionIfAny(request.session());
    ServiceState::Served served;
    if (state.Begin(session, request.request_id(), &served, &out))
      return out;  // the request is not run twice
    // At most max_in_flight_per_session of a session's requests that wait for the session
    // (Step, ReportObstacles, Stop) hold workers at once. Viewers (Watch, Status, Report)
    // never wait for a Step: not counted, so that watching a mission can never get its
    // drone's Step refused.
    const std::string& m = request.method();
    const bool waits = m == "/insp.v1.Mission/Step" || m == "/insp.v1.Mission/ReportObstacles" ||
                       m == "/insp.v1.Mission/Stop";
    const auto admitted = state.Admit(waits ? session : nullptr);
    try {
      reply.set_payload(dispatcher.Call(request.method(), request.payload(), context));
      reply.set_code(v1::OK);
    } catch (const RpcError& e) {
      reply.set_code(e.code());
      reply.set_message(ValidUtf8(e.what()));
    } catch (const std::exception& e) {
      reply.set_code(v1::INTERNAL);
      reply.set_message(ValidUtf8(std::string("internal error: ") + e.what()));
    }
    out = reply.SerializeAsString();
    // Not a transient refusal: the retry of a request refused for load must run.
    served.Finish(out, reply.code() != v1::RESOURCE_EXHAUSTED);
  } catch (const RpcError& e) {  // refused (load, a retry waiting too long): nothing ran
    reply.set_code(e.code());
    reply.set_message(ValidUtf8(e.what()));
    out = reply.SerializeAsString();
  } catch (const std::exception& e) {
    reply.set_code(v1::INTERNAL);
    reply.set_message(ValidUtf8(std::string("internal error: ") + e.what()));
    out = reply.SerializeAsString();
  }
  if (reply.code() == v1::OK && !context.telemetry.empty()) {
    *topic = "telemetry." + request.session();
    *telemetry = context.telemetry;
  }
  return out;
}

Session::~Session() {
  stop = true;
  if (runner.joinable()) runner.join();
}

ServiceState::ServiceState(const ServerConfig& config) : config_(config) {
  if (!config.mission_log.empty())
    log_ = std::make_unique<mission::MissionLog>(config.mission_log, true);
  if (!config.scene.empty()) {
    default_world_ = CreateFromScene(config.scene, false, kServerOwner, true)->id;
    current_.clear();
  }
}

Clock::time_point ServiceState::TakeOffSlot() {
  const auto now = Clock::now();
  if (!(config_.take_off_spacing_s > 0.0)) return now;
  std::lock_guard<std::mutex> lock(take_off_mutex_);
  const auto spacing = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(config_.take_off_spacing_s));
  // Slots of missions that never flew (stopped, expired, moving at once) are not given back:
  // the wait is capped at what max_missions flying missions can need.
  const Clock::time_point slot =
      std::min(std::max(now, next_take_off_), now + (config_.max_missions - 1) * spacing);
  next_take_off_ = slot + spacing;
  return slot;
}

std::shared_ptr<void> ServiceState::Reserve(const std::string& client) {
  std::lock_guard<std::mutex> lock(admission_mutex_);
  // Missions being started count too: concurrent Starts cannot all slip past the limit.
  if (Flying() + starting_ >= config_.max_missions)
    throw RpcError(v1::RESOURCE_EXHAUSTED,
                   "the server is flying its maximum of " + std::to_string(config_.max_missions) +
                       " missions (max_missions): one more would slow every mission below its "
                       "control rate; start it when one has ended");
  if (sessions() + starting_ >= config_.max_sessions)
    throw RpcError(v1::RESOURCE_EXHAUSTED, "the server holds its maximum of " +
                                               std::to_string(config_.max_sessions) + " sessions");
  if (SessionsOf(client) + starting_of_[client] >= config_.max_sessions_per_client)
    throw RpcError(v1::RESOURCE_EXHAUSTED,
                   "this client already has " + std::to_string(config_.max_sessions_per_client) +
                       " sessions (max_sessions_per_client): stop one first");
  ++starting_;
  ++starting_of_[client];
  return std::shared_ptr<void>(nullptr, [this, client](void*) {
    std::lock_guard<std::mutex> released(admission_mutex_);
    --starting_;
    if (--starting_of_[client] == 0) starting_of_.erase(client);
  });
}

std::string ServiceState::LogEvents(Session& s, const std::vector<mission::Event>& events,
                                    size_t from) {
  if (!log_) return {};
  s.unlogged.insert(s.unlogged.end(), events.begin() + static_cast<long>(from), events.end());
  if (s.unlogged.empty()) return {};
  mission::Totals totals;
  {
    std::lock_guard<std::mutex> lock(s.view_mutex);
    totals = {s.view.coverage_gp_pct, s.view.coverage_feasible_pct, s.view.coverage_mesh_pct,
              s.view.score, s.view.photos};
  }
  try {
    log_->AppendAll(s.id, s.unlogged, 0, totals, &s.next_seq);  // seqs move on only if committed
    s.unlogged.clear();
    return {};
  } catch (const std::exception& e) {  // the drone still needs its commands; retried next step
    std::fprintf(stderr, "inspectord: mission %s: %s\n", s.id.c_str(), e.what());
    return e.what();
  }
}

void ServiceState::LogEnd(const Session& s, const std::string& end) {
  if (!log_) return;
  try {
    log_->End(s.id, end);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "inspectord: mission %s: %s\n", s.id.c_str(), e.what());
  }
}

std::shared_ptr<Session> ServiceState::FromLog(const std::string& token) {
  if (!log_ || token.empty()) return nullptr;
  std::optional<mission::LoggedMission> m;
  try {
    m = log_->Mission(token);
  } catch (const mission::MissionLogError& e) {
    throw RpcError(v1::DATA_LOSS, e.what());
  }
  if (!m) return nullptr;
  auto s = std::make_shared<Session>();
  s->id = token;
  try {
    s->plan = std::make_shared<const planner::Plan>(planner::PlanFromJson(m->record.plan_json));
  } catch (const std::exception& e) {
    throw RpcError(v1::DATA_LOSS, "mission " + token + ": its logged plan: " + e.what());
  }
  ViewFromLog(*m, s->plan.get(), &s->view);
  return s;
}

std::string UploadKey(const std::string& client, const std::string& id) {
  return client + '\n' + id;  // a client's uploads are its own
}

bool ServiceState::Visible(const LoadedWorld& w, const std::string& client, bool viewing) const {
  const bool browser = client.empty();  // the ws endpoint's peers (see ClientOf)
  return w.shared || w.owner == client || (viewing && browser && config_.ws_viewers_see_all_worlds);
}

bool ServiceState::Flown(uint64_t world_id) const {
  for (const auto& [token, s] : sessions_) {
    if (!s->world || s->world->id != world_id) continue;
    std::lock_guard<std::mutex> lock(s->view_mutex);
    if (!s->view.done) return true;
  }
  return false;
}

std::shared_ptr<const LoadedWorld> ServiceState::WorldFor(const std::string& client,
                                                          uint64_t world_id, bool viewing) {
  std::lock_guard<std::mutex> lock(mutex_);
  uint64_t id = world_id;
  if (id == 0) {
    const auto current = current_.find(client);
    id = current != current_.end() ? current->second : default_world_;
    if (id == 0)
      throw RpcError(v1::FAILED_PRECONDITION,
                     "no world: create one (World/Create, LoadScene or LoadMesh) or name it by "
                     "world_id");
  }
  const auto it = worlds_.find(id);
  // Another client's private world is not found: its existence is not revealed.
  if (it == worlds_.end() || !Visible(*it->second, client, viewing))
    throw RpcError(v1::NOT_FOUND,
                   "world " + std::to_string(id) + " not found (unknown, deleted or evicted)");
  used_[id] = Clock::now();
  return it->second;
}

std::vector<std::shared_ptr<const LoadedWorld>> ServiceState::VisibleWorlds(
    const std::string& client) const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<std::shared_ptr<const LoadedWorld>> out;
  for (const auto& [id, w] : worlds_)
    if (Visible(*w, client, true)) out.push_back(w);
  return out;
}

void ServiceState::DeleteWorld(const std::string& client, uint64_t world_id) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = worlds_.find(world_id);
  if (it == worlds_.end() || !Visible(*it->second, client))
    throw RpcError(v1::NOT_FOUND, "world " + std::to_string(world_id) +
                                      " not found (unknown, deleted or evicted)");
  if (it->second->owner != client || client.empty())  // browsers (no identity) delete nothing
    throw RpcError(v1::PERMISSION_DENIED, "world " + std::to_string(world_id) +
                                              " is shared by another client: only "
                                              "its creator may delete it");
  if (Flown(world_id))
    throw RpcError(v1::FAILED_PRECONDITION, "world " + std::to_string(world_id) +
                                                " is flown by a running mission: stop it first");
  Forget(world_id);
}

void ServiceState::Forget(uint64_t world_id) {
  worlds_.erase(world_id);
  used_.erase(world_id);
  for (auto it = plans_.begin(); it != plans_.end();)
    it = it->second.first == world_id ? plans_.erase(it) : std::next(it);
  // current_ keeps naming it: a request for "my current world" then hears it is gone
  // (NOT_FOUND) instead of flying another.
  if (default_world_ == world_id) default_world_ = 0;
}

std::shared_ptr<const LoadedWorld> ServiceState::Known(const std::string& client, bool shared,
                                                       const std::string& key) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& [id, w] : worlds_) {
    if (w->key == key && w->owner == client && w->shared == shared) {
      current_[client] = id;
      used_[id] = Clock::now();
      return w;
    }
  }
  return nullptr;
}

std::shared_ptr<const LoadedWorld> ServiceState::Install(
    std::shared_ptr<const geometry::World> world, std::shared_ptr<const geometry::World> truth,
    const std::string& client, bool shared, const std::string& key) {
  const int n = world->mesh->num_triangles();
  if (n > config_.max_mesh_triangles)
    throw RpcError(v1::RESOURCE_EXHAUSTED,
                   "the mesh has " + std::to_string(n) + " triangles; this server takes at most " +
                       std::to_string(config_.max_mesh_triangles) + " (max_mesh_triangles)");
  auto loaded = std::make_shared<LoadedWorld>();
  loaded->world = std::move(world);
  loaded->truth = std::move(truth);
  loaded->owner = client;
  loaded->shared = shared;
  loaded->key = key;
  std::lock_guard<std::mutex> lock(mutex_);
  // Room within max_worlds and max_world_triangles: the least recently used worlds no running
  // mission flies on go first.
  auto total = [&] {
    int64_t t = n;
    for (const auto& [id, w] : worlds_) t += w->world->mesh->num_triangles();
    return t;
  };
  while (static_cast<int>(worlds_.size()) >= config_.max_worlds ||
         total() > config_.max_world_triangles) {
    uint64_t oldest = 0;
    for (const auto& [id, w] : worlds_) {
      if (id == default_world_ || Flown(id)) continue;
      if (oldest == 0 || used_[id] < used_[oldest]) oldest = id;
    }
    if (oldest == 0) {
      const bool count = static_cast<int>(worlds_.size()) >= config_.max_worlds;
      throw RpcError(v1::RESOURCE_EXHAUSTED,
                     count
                         ? "the server holds its maximum of " + std::to_string(config_.max_worlds) +
                               " worlds (max_worlds) and running missions fly on all of them"
                         : "this world's " + std::to_string(n) +
                               " triangles do not fit in max_world_triangles (" +
                               std::to_string(config_.max_world_triangles) +
                               ") beside the worlds running missions fly on");
    }
    Forget(oldest);
  }
  loaded->id = next_world_id_++;
  worlds_[loaded->id] = loaded;
  used_[loaded->id] = Clock::now();
  current_[client] = loaded->id;
  return loaded;
}

std::shared_ptr<const LoadedWorld> ServiceState::CreateFromScene(const std::string& scene,
                                                                 bool obstacles_known,
                                                                 const std::string& client,
                                                                 bool shared) {
  if (!geometry::IsBuiltinScene(scene))
    throw RpcError(v1::NOT_FOUND, "no built-in scene '" + ValidUtf8(scene) + "'");
  const std::string key = "scene:" + scene + (obstacles_known ? ":known" : "");
  if (auto known = Known(client, shared, key)) return known;
  std::shared_ptr<const LoadedWorld> loaded;
  Guard([&] {
    auto truth = std::make_shared<const geometry::World>(geometry::LoadWorld(scene));
    auto model = std::make_shared<geometry::World>(*truth);  // shares the mesh and its index
    if (!obstacles_known) model->obstacles.clear();
    loaded = Install(std::move(model), std::move(truth), client, shared, key);
  });
  return loaded;
}

std::shared_ptr<const LoadedWorld> ServiceState::CreateFromMesh(const v1::LoadMeshRequest& req,
                                                                const std::string& client,
                                                                bool shared) {
  std::shared_ptr<const LoadedWorld> loaded;
  geometry::WorldOptions o;
  std::vector<geometry::Ellipsoid> obstacles;
  for (int i = 0; i < req.obstacles_size(); ++i)
    obstacles.push_back(FromProto(req.obstacles(i), i));
  Guard([&] {
    if (!req.units().empty()) o.load.unit_scale = geometry::ParseUnitScale(req.units());
    if (!req.up_axis().empty()) o.load.up_axis = geometry::ParseUpAxis(req.up_axis());
    std::string path = req.path();
    // Sent bytes go to a temporary file with the format's extension (the loader picks
    // the importer by it), removed however the load ends.
    struct Remove {
      std::string file;
      ~Remove() {
        if (!file.empty()) std::remove(file.c_str());
      }
    } temp;
    std::string uploaded;
    if (req.has_upload_id()) {
      std::lock_guard<std::mutex> lock(mutex_);
      const auto it = uploads_.find(UploadKey(client, req.upload_id()));
      if (it == uploads_.end())
        throw RpcError(v1::NOT_FOUND, "upload '" + req.upload_id() + "' not found");
      uploaded = std::move(it->second.data);
      uploads_.erase(it);
    }
    const std::string* data = req.has_data()        ? &req.data()
                              : req.has_upload_id() ? &uploaded
                                                    : nullptr;
    if (data) {
      const std::string ext = req.format().empty() ? "stl" : req.format();
      if (ext.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789") != std::string::npos)
        throw RpcError(v1::INVALID_ARGUMENT, "format '" + ext + "' is not a file extension");
      // A world file names other files by path: sent bytes of one would open them.
      if (ext == "yaml" || ext == "yml")
        throw RpcError(v1::INVALID_ARGUMENT,
                       "format '" + ext +
                           "': a world file cannot be uploaded (it names files on the "
                           "server); send its mesh, with its obstacles");
      std::string name = "/tmp/inspectord-mesh-XXXXXX." + ext;
      const int fd = mkstemps(name.data(), static_cast<int>(ext.size() + 1));
      if (fd < 0) throw RpcError(v1::INTERNAL, "cannot create a temporary file");
      temp.file = path = name;
      const bool written =
          write(fd, data->data(), data->size()) == static_cast<ssize_t>(data->size());
      close(fd);
      if (!written) throw RpcError(v1::INTERNAL, "cannot write the temporary mesh file");
    }
    if (path.empty()) throw RpcError(v1::INVALID_ARGUMENT, "LoadMesh needs data or path");
    if (!data) path = DataPath(path);  // before anything opens it
    struct stat st {};
    if (!data && (stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)))
      throw RpcError(v1::INVALID_ARGUMENT,
                     "path '" + req.path() + "' is not a regular file in data_dirs");
    // The same content with the same options is the same world.
    v1::LoadMeshRequest options = req;
    options.clear_source();
    const std::string key = "mesh:" +
                            mission::ContentHash(data ? *data
                                                      : path + ":" + std::to_string(st.st_size) +
                                                            ":" + std::to_string(st.st_mtime)) +
                            ":" + mission::ContentHash(options.SerializeAsString());
    if (auto known = Known(client, shared, key)) {
      loaded = known;
      return;
    }
    if (req.has_workspace_margin_m()) o.workspace_margin = req.workspace_margin_m();
    auto world = std::make_shared<geometry::World>(geometry::LoadWorld(path, o));
    world->obstacles = obstacles;
    if (!req.name().empty()) world->name = ValidUtf8(req.name());
    loaded = Install(world, world, client, shared, key);
  });
  return loaded;
}

std::string ServiceState::DataPath(const std::string& requested) const {
  const std::string refused =
      "path '" + requested + "': files are read by path only inside the server's data_dirs (" +
      (config_.data_dirs.empty() ? std::string("none configured: upload the file instead")
                                 : std::to_string(config_.data_dirs.size()) + " configured") +
      ")";
  if (config_.data_dirs.empty() || requested.empty() || requested.find('\0') != std::string::npos)
    throw RpcError(v1::PERMISSION_DENIED, refused);
  const std::filesystem::path asked(requested);
  const std::filesystem::path full =
      asked.is_absolute() ? asked : std::filesystem::path(config_.data_dirs.front()) / asked;
  // Where it really leads (symlinks, `..`): realpath of the part that exists, which opens
  // nothing, and the rest lexically — so that the answer outside data_dirs is the same whether
  // the file exists or not.
  std::error_code ec;
  const std::filesystem::path real = std::filesystem::weakly_canonical(full, ec);
  if (ec) throw RpcError(v1::PERMISSION_DENIED, refused);
  const bool exists = std::filesystem::exists(real, ec) && !ec;
  for (const std::string& dir : config_.data_dirs) {
    std::error_code dec;
    const std::filesystem::path root = std::filesystem::canonical(dir, dec);
    if (dec) continue;
    const auto [end, at] = std::mismatch(root.begin(), root.end(), real.begin(), real.end());
    if (end != root.end()) continue;  // not under this one
    if (!exists)
      throw RpcError(v1::NOT_FOUND, "path '" + requested + "' is not a file in data_dirs");
    return real.string();
  }
  throw RpcError(v1::PERMISSION_DENIED, refused);
}

std::shared_ptr<Session> ServiceState::SessionIfAny(const std::string& token) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = sessions_.find(token);
  return it == sessions_.end() ? nullptr : it->second;
}

std::shared_ptr<Session> ServiceState::FindSession(const std::string& token,
                                                   const std::optional<std::string>& client) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = sessions_.find(token);
  // Another client's mission is not found either (to fly, report to or stop it).
  if (token.empty() || it == sessions_.end() || (client && it->second->client != *client))
    throw RpcError(v1::NOT_FOUND, "session '" + token + "' not found (unknown or expired)");
  it->second->last_used = Clock::now();
  return it->second;
}

std::shared_ptr<Session> ServiceState::FindViewable(const std::string& token) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto& [t, s] : stopped_) {
      if (t == token) {
        s->last_used = Clock::now();
        return s;
      }
    }
  }
  if (SessionIfAny(token)) return FindSession(token);
  if (std::shared_ptr<Session> logged = FromLog(token)) return logged;
  return FindSession(token);  // NOT_FOUND
}

std::shared_ptr<void> ServiceState::Admit(const std::shared_ptr<Session>& s) {
  if (!s) return nullptr;
  if (s->in_flight.fetch_add(1) >= config_.max_in_flight_per_session) {
    --s->in_flight;
    throw RpcError(v1::RESOURCE_EXHAUSTED,
                   "session '" + s->id + "' already has " +
                       std::to_string(config_.max_in_flight_per_session) +
                       " requests in flight (max_in_flight_per_session): wait for their replies");
  }
  return std::shared_ptr<void>(nullptr, [s](void*) { --s->in_flight; });
}

int ServiceState::SessionsOf(const std::string& client) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return static_cast<int>(std::count_if(sessions_.begin(), sessions_.end(),
                                        [&](const auto& s) { return s.second->client == client; }));
}

int ServiceState::Flying() const {
  std::vector<std::shared_ptr<Session>> sessions;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& entry : sessions_) sessions.push_back(entry.second);
  }
  int flying = 0;
  for (const auto& s : sessions) {
    std::lock_guard<std::mutex> lock(s->view_mutex);
    flying += s->view.done ? 0 : 1;
  }
  return flying;
}

int ServiceState::sessions() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return static_cast<int>(sessions_.size());
}

void ServiceState::ExpireSessions() {
  const auto now = Clock::now();
  std::vector<std::shared_ptr<Session>> expired;  // released after the lock (threads join)
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto it = sessions_.begin(); it != sessions_.end();) {
    const double idle = std::chrono::duration<double>(now - it->second->last_used).count();
    if (idle > config_.session_idle_s && !it->second->running) {  // a flying mission stays
      expired.push_back(std::move(it->second));
      it = sessions_.erase(it);
    } else {
      ++it;
    }
  }
  for (auto it = uploads_.begin(); it != uploads_.end();) {
    const double idle = std::chrono::duration<double>(now - it->second.last_used).count();
    it = idle > config_.session_idle_s ? uploads_.erase(it) : std::next(it);
  }
  stopped_.remove_if([&](const auto& entry) {
    return std::chrono::duration<double>(now - entry.second->last_used).count() >
           config_.session_idle_s;
  });
}

void ServiceState::StartSimulation(const std::shared_ptr<Session>& session,
                                   std::shared_ptr<const planner::Plan> plan,
                                   const mission::ExecutiveOptions& options, double speed,
                                   std::optional<mission::ResumePoint> resume) {
  mission::RunOptions run;
  run.executive = options;
  const double t0 = resume ? resume->time_s : 0.0;
  run.resume = std::move(resume);
  std::string why;
  if (!run.IsValid(&why)) throw RpcError(v1::INVALID_ARGUMENT, "mission options: " + why);
  Session* s = session.get();  // the session joins this thread before it goes
  s->view.truth_obstacles = s->world->truth->obstacles;
  s->running = true;
  s->runner = std::thread([this, s, plan = std::move(plan), run, speed, t0] {
    while (!s->stop && Clock::now() < s->take_off_at)  // its take-off slot (take_off_spacing_s)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    const auto wall_start = Clock::now();
    std::string end;
    try {
      const auto observe = [&](const mission::Executive& e, const mission::Simulator& sim,
                               const mission::Command& cmd,
                               const std::vector<mission::Event>& events) {
        // The view first: the events are logged with its totals (coverage, score).
        {
          std::lock_guard<std::mutex> lock(s->view_mutex);
          Observe(e, sim.time(), sim.state(), cmd, events, &s->view);
        }
        LogEvents(*s, events, 0);
        if (speed > 0.0) {  // paced: simulated time runs `speed` times the wall clock
          const auto due =
              wall_start + std::chrono::duration_cast<Clock::duration>(
                               std::chrono::duration<double>((sim.time() - t0) / speed));
          while (!s->stop && Clock::now() < due)
            std::this_thread::sleep_for(
                std::min<Clock::duration>(due - Clock::now(), std::chrono::milliseconds(20)));
        }
        return !s->stop;
      };
      if (s->stop) {
        end = "stopped";  // before its take-off: nothing flown
      } else {
        end =
            mission::RunSimulatedMission(s->world->truth, *s->world->world, *plan, run, {}, observe)
                .end;
      }
    } catch (const std::exception& err) {
      end = std::string("error: ") + err.what();
    }
    // Stopped because the server is going away: interrupted, to be resumed.
    if (end != "stopped" || s->stopped_by_client) LogEnd(*s, end);
    std::lock_guard<std::mutex> lock(s->view_mutex);
    s->view.done = true;
    s->view.end = end;
    s->running = false;
  });
}

bool ServiceState::Begin(const std::shared_ptr<Session>& s, const std::string& request_id,
                         Served* served, std::string* reply) {
  if (!s || request_id.empty()) return false;
  std::unique_lock<std::mutex> lock(s->replies_mutex);
  if (s->serving.count(request_id) != 0) {
    if (s->retries_waiting >= config_.max_in_flight_per_session)
      throw RpcError(v1::RESOURCE_EXHAUSTED,
                     "request '" + request_id + "' of session '" + s->id +
                         "' is still being served and its retries are already waiting for it");
    ++s->retries_waiting;
    const bool answered = s->replies_ready.wait_for(
        lock, std::chrono::seconds(60), [&] { return s->serving.count(request_id) == 0; });
    --s->retries_waiting;
    if (!answered)
      throw RpcError(v1::UNAVAILABLE,
                     "request '" + request_id + "' is still being served after 60 s: retry later");
  }
  for (const auto& [id, r] : s->replies) {
    if (id == request_id) {
      *reply = r;
      return true;
    }
  }
  s->serving.insert(request_id);
  served->session_ = s;
  served->request_id_ = request_id;
  return false;
}

void ServiceState::Served::Finish(const std::string& reply, bool keep) {
  const std::shared_ptr<Session> s = std::exchange(session_, nullptr);
  if (!s) return;
  {
    std::lock_guard<std::mutex> lock(s->replies_mutex);
    s->serving.erase(request_id_);
    if (keep) {
      try {
        s->replies.emplace_back(request_id_, reply);
        if (s->replies.size() > kRepliesPerSession) s->replies.pop_front();
      } catch (const std::bad_alloc&) {  // not cached: a retry runs it again
      }
    }
  }
  s->replies_ready.notify_all();
}

std::shared_ptr<const planner::Plan> ServiceState::PlanFor(
    const std::shared_ptr<const LoadedWorld>& w, uint64_t plan_id) {
  if (plan_id != 0) {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = plans_.find(plan_id);
    if (it == plans_.end())
      throw RpcError(v1::NOT_FOUND, "plan " + std::to_string(plan_id) + " not found");
    if (it->second.first != w->id)
      throw RpcError(v1::FAILED_PRECONDITION,
                     "plan " + std::to_string(plan_id) + " is for another world");
    return it->second.second;
  }
  std::lock_guard<std::mutex> plan_lock(plan_mutex_);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = worlds_.find(w->id);
    if (it != worlds_.end() && it->second->plan) return it->second->plan;
  }
  auto plan = std::make_shared<const planner::Plan>(
      planner::PlanInspection(*w->world, planner::PlannerOptions{}));
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = worlds_.find(w->id);
  if (it != worlds_.end()) {  // keep it with the world for the next sessions
    auto updated = std::make_shared<LoadedWorld>(*it->second);
    updated->plan = plan;
    it->second = updated;
  }
  return plan;
}

uint64_t ServiceState::WorldOfPlan(const std::string& client, uint64_t plan_id) {
  uint64_t world_id = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = plans_.find(plan_id);
    if (it != plans_.end()) world_id = it->second.first;
  }
  const std::string missing = "plan " + std::to_string(plan_id) + " not found";
  if (world_id == 0) throw RpcError(v1::NOT_FOUND, missing);
  try {
    WorldFor(client, world_id);  // another client's private plan is not found either
  } catch (const RpcError&) {
    throw RpcError(v1::NOT_FOUND, missing);
  }
  return world_id;
}

void ServiceState::Register(Dispatcher* d) {
  d->Register<v1::HealthCheckRequest, v1::HealthCheckReply>(
      "/insp.v1.Health/Check", [this](const auto&, auto* reply, CallContext&) {
        reply->set_status(v1::HealthCheckReply::SERVING);
        reply->set_api_version(1);
        reply->set_sessions(sessions());
        reply->set_uptime_s(std::chrono::duration<double>(Clock::now() - started_).count());
      });

  d->Register<v1::CreateWorldRequest, v1::WorldInfo>(
      "/insp.v1.World/Create", [this](const auto& req, auto* reply, CallContext& c) {
        std::shared_ptr<const LoadedWorld> w;
        if (req.has_scene()) {
          w = CreateFromScene(req.scene().scene(), req.scene().obstacles_known(), c.client,
                              req.shared());
        } else if (req.has_mesh()) {
          w = CreateFromMesh(req.mesh(), c.client, req.shared());
        } else {
          throw RpcError(v1::INVALID_ARGUMENT, "Create needs a scene or a mesh");
        }
        Describe(*w, reply);
      });
  d->Register<v1::GetWorldRequest, v1::WorldInfo>(
      "/insp.v1.World/Get", [this](const auto& req, auto* reply, CallContext& c) {
        if (req.world_id() == 0) throw RpcError(v1::INVALID_ARGUMENT, "world_id is required");
        Describe(*WorldFor(c.client, req.world_id(), true), reply);
      });
  d->Register<v1::ListWorldsRequest, v1::ListWorldsReply>(
      "/insp.v1.World/List", [this](const auto&, auto* reply, CallContext& c) {
        for (const auto& w : VisibleWorlds(c.client)) Describe(*w, reply->add_worlds());
      });
  d->Register<v1::DeleteWorldRequest, v1::DeleteWorldReply>(
      "/insp.v1.World/Delete",
      [this](const auto& req, auto*, CallContext& c) { DeleteWorld(c.client, req.world_id()); });
  d->Register<v1::LoadSceneRequest, v1::WorldInfo>(
      "/insp.v1.World/LoadScene", [this](const auto& req, auto* reply, CallContext& c) {
        Describe(*CreateFromScene(req.scene(), req.obstacles_known(), c.client, false), reply);
      });
  d->Register<v1::LoadMeshRequest, v1::WorldInfo>(
      "/insp.v1.World/LoadMesh", [this](const auto& req, auto* reply, CallContext& c) {
        Describe(*CreateFromMesh(req, c.client, false), reply);
      });
  d->Register<v1::UploadPartRequest, v1::UploadPartReply>(
      "/insp.v1.World/UploadPart", [this](const auto& req, auto* reply, CallContext& c) {
        const std::string& id = req.upload_id();
        if (id.empty() || id.size() > 64 ||
            id.find_first_not_of(
                "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_") !=
                std::string::npos)
          throw RpcError(v1::INVALID_ARGUMENT, "upload_id must be 1 to 64 letters, digits, - or _");
        std::lock_guard<std::mutex> lock(mutex_);
        auto it = uploads_.find(UploadKey(c.client, id));
        if (it == uploads_.end()) {
          if (req.offset() != 0)
            throw RpcError(v1::FAILED_PRECONDITION,
                           "upload '" + id + "' has not started: its first part is at offset 0");
          if (uploads_.size() >= kMaxUploads)
            throw RpcError(v1::RESOURCE_EXHAUSTED, "the server holds its maximum of " +
                                                       std::to_string(kMaxUploads) +
                                                       " unfinished uploads");
          it = uploads_.emplace(UploadKey(c.client, id), Upload{}).first;
        }
        Upload& u = it->second;
        u.last_used = Clock::now();
        const uint64_t have = u.data.size();
        if (req.offset() + req.data().size() == have && req.offset() <= have &&
            u.data.compare(req.offset(), req.data().size(), req.data()) == 0) {
          reply->set_received(have);  // the last part again (a retry)
          return;
        }
        if (req.offset() != have)
          throw RpcError(v1::FAILED_PRECONDITION,
                         "upload '" + id + "' has " + std::to_string(have) +
                             " bytes; a part at offset " + std::to_string(req.offset()) +
                             " does not follow");
        if (have + req.data().size() > kMaxUploadBytes)
          throw RpcError(
              v1::RESOURCE_EXHAUSTED,
              "upload '" + id + "' would pass " + std::to_string(kMaxUploadBytes >> 20) + " MiB");
        u.data += req.data();
        reply->set_received(u.data.size());
      });
  d->Register<v1::InfoRequest, v1::WorldInfo>(
      "/insp.v1.World/Info", [this](const auto& req, auto* reply, CallContext& c) {
        Describe(*WorldFor(c.client, req.world_id(), true), reply);
      });
  d->Register<v1::MeshRequest, v1::MeshReply>(
      "/insp.v1.World/Mesh", [this](const auto& req, auto* reply, CallContext& c) {
        const auto w = WorldFor(c.client, req.world_id(), true);
        const geometry::TriangleMesh& mesh = *w->world->mesh;
        std::vector<float> vertices;
        vertices.reserve(3 * mesh.vertices().size());
        for (const geometry::Vec3& v : mesh.vertices())
          for (int k = 0; k < 3; ++k) vertices.push_back(static_cast<float>(v[k]));
        std::vector<uint32_t> indices;
        indices.reserve(3 * mesh.faces().size());
        for (const geometry::Face& f : mesh.faces())
          for (int k = 0; k < 3; ++k) indices.push_back(static_cast<uint32_t>(f[k]));
        static_assert(sizeof(float) == 4 && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__);
        reply->set_world_id(w->id);
        reply->set_vertices(Bytes(vertices.data(), 4 * vertices.size()));
        reply->set_triangles(Bytes(indices.data(), 4 * indices.size()));
        reply->set_triangle_count(mesh.num_triangles());
        for (const auto& o : w->world->obstacles) ToProto(o, reply->add_known_obstacles());
      });

  d->Register<v1::PlanRequest, v1::PlanReply>(
      "/insp.v1.Planner/Plan", [this](const auto& req, auto* reply, CallContext& c) {
        const auto w = WorldFor(c.client, req.world_id());
        planner::PlannerOptions o;
        Guard([&] {
          v1::PlannerOptions given = req.options();
          if (req.cell_m() != 0.0 && !given.has_cell_m()) given.set_cell_m(req.cell_m());
          if (req.time_budget_s() != 0.0 && !given.has_time_budget_s())
            given.set_time_budget_s(req.time_budget_s());
          o = wire::FromProto(given);
        });
        const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
        if (o.threads > cores)
          throw RpcError(v1::INVALID_ARGUMENT, "threads (" + std::to_string(o.threads) +
                                                   ") must be at most the server's " +
                                                   std::to_string(cores) + " cores (0: all)");
        std::shared_ptr<const planner::Plan> plan;
        Guard([&] {
          plan = std::make_shared<const planner::Plan>(planner::PlanInspection(*w->world, o));
        });
        uint64_t id;
        {
          std::lock_guard<std::mutex> lock(mutex_);
          id = next_plan_id_++;
          plans_[id] = {w->id, plan};
        }
        reply->set_plan_id(id);
        reply->set_viewpoints(static_cast<int>(plan->viewpoints.size()));
        reply->set_tour_length_m(plan->tour_length_m);
        reply->set_coverage_mesh_pct(plan->coverage_mesh_pct);
        reply->set_observable_triangles(static_cast<int>(plan->m_gp.size()));
        reply->set_unobservable_triangles(static_cast<int>(plan->unobservable.size()));
        reply->set_planning_time_s(plan->planning_time_s);
        reply->set_plan_json(planner::PlanToJson(*plan));
      });
  d->Register<v1::ExportRequest, v1::ExportReply>(
      "/insp.v1.Planner/Export", [this](const auto& req, auto* reply, CallContext& c) {
        WorldOfPlan(c.client, req.plan_id());  // NOT_FOUND unless this client may see it
        std::shared_ptr<const planner::Plan> plan;
        {
          std::lock_guard<std::mutex> lock(mutex_);
          const auto it = plans_.find(req.plan_id());
          if (it == plans_.end())
            throw RpcError(v1::NOT_FOUND, "plan " + std::to_string(req.plan_id()) + " not found");
          plan = it->second.second;
        }
        planner::GeoHome home;
        if (req.home_latitude_deg() != 0.0 || req.home_longitude_deg() != 0.0) {
          home.latitude_deg = req.home_latitude_deg();
          home.longitude_deg = req.home_longitude_deg();
          home.altitude_m = req.home_altitude_m();
        }
        Guard([&] {
          if (req.format() == "qgc") {
            reply->set_text(planner::ExportQgcPlan(*plan, home));
          } else if (req.format() == "wpl") {
            reply->set_text(planner::ExportWpl(*plan, home));
          } else if (req.format() == "csv") {
            reply->set_text(planner::ExportCsv(*plan, home));
          } else {
            throw RpcError(v1::INVALID_ARGUMENT,
                           "format '" + req.format() + "': use qgc, wpl or csv");
          }
        });
      });

  d->Register<v1::StartRequest, v1::StartReply>(
      "/insp.v1.Mission/Start", [this](const auto& req, auto* reply, CallContext& c) {
        mission::ExecutiveOptions o;
        switch (req.method()) {
          case v1::P2P:
            o.method = mission::Method::kP2p;
            break;
          case v1::OFFLINE:
            o.method = mission::Method::kOffline;
            break;
          case v1::ONLINE:
          case v1::METHOD_UNSPECIFIED:
            o.method = mission::Method::kOnline;
            break;
          default:
            throw RpcError(v1::INVALID_ARGUMENT,
                           "method " + std::to_string(req.method()) + " is not p2p/offline/online");
        }
        if (req.time_budget_s() != 0.0) o.time_budget_s = req.time_budget_s();
        if (req.mpc_time_budget_s() != 0.0) {
          const double b = req.mpc_time_budget_s();
          if (!(b > 0.0 && b <= 10.0))
            throw RpcError(v1::INVALID_ARGUMENT, "mpc_time_budget_s must be in (0, 10] s");
          o.mpc.time_budget_s = b;
          o.mpc.cold_time_budget_s = std::max(o.mpc.cold_time_budget_s, b);
        }
        const std::shared_ptr<void> reserved = Reserve(c.client);  // until it is registered
        if (req.simulate() && !(std::isfinite(req.speed()) && req.speed() >= 0.0))
          throw RpcError(v1::INVALID_ARGUMENT, "speed must be finite and >= 0 (0 = flat out)");
        if (!req.simulate() && req.speed() != 0.0)
          throw RpcError(v1::INVALID_ARGUMENT, "speed is for simulated missions (simulate: true)");
        const uint64_t world_id =
            req.plan_id() != 0 ? WorldOfPlan(c.client, req.plan_id()) : req.world_id();
        if (req.world_id() != 0 && req.world_id() != world_id)  // never silently another
          throw RpcError(v1::INVALID_ARGUMENT, "plan " + std::to_string(req.plan_id()) +
                                                   " is of world " + std::to_string(world_id) +
                                                   ", not world " + std::to_string(req.world_id()));
        const auto w = WorldFor(c.client, world_id);
        const auto plan = PlanFor(w, req.plan_id());
        FlyAsPlanned(*plan, &o);
        auto session = std::make_shared<Session>();
        session->world = w;
        session->plan = plan;
        session->client = c.client;
        session->view.method = mission::ToString(o.method);
        session->view.scene = ValidUtf8(w->world->name);
        session->view.simulated = req.simulate();
        session->view.segments = static_cast<int>(plan->viewpoints.size());
        const std::string token = NewToken();
        session->id = token;
        // Recorded once the mission is known to start (bad options are refused before).
        const auto record = [&] {
          if (!log_) return;
          mission::MissionRecord r;
          r.id = token;
          r.scene = session->view.scene;
          r.method = session->view.method;
          r.client = ValidUtf8(c.client);
          r.simulated = req.simulate();
          r.speed = req.speed();
          r.time_budget_s = o.time_budget_s;
          r.started_unix =
              std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
                  .count();
          r.world_hash = mission::WorldHash(*w->world->mesh, w->world->obstacles);
          r.plan_json = planner::PlanToJson(*plan);
          r.plan_hash = mission::ContentHash(r.plan_json);
          r.home = plan->home;
          r.triangles = w->world->mesh->num_triangles();
          r.segments = static_cast<int>(plan->viewpoints.size());
          try {
            log_->Begin(r);
          } catch (const std::exception& e) {  // no mission that could not be recorded
            throw RpcError(v1::UNAVAILABLE, e.what());
          }
        };
        Clock::time_point take_off;  // its take-off slot
        if (req.simulate()) {
          mission::RunOptions run;
          run.executive = o;
          std::string why;
          if (!run.IsValid(&why)) throw RpcError(v1::INVALID_ARGUMENT, "mission options: " + why);
          record();
          session->take_off_at = take_off = TakeOffSlot();
          StartSimulation(session, plan, o, req.speed());
        } else {
          Guard([&] {
            session->executive = std::make_unique<mission::Executive>(*w->world, *plan, o);
          });
          record();
          Refresh(*session->executive, &session->view);
          session->take_off_at = take_off = TakeOffSlot();
        }
        session->hover_thrust_n = mpc::HoverThrust(o.mpc.params.mass, o.mpc.params.gravity);
        session->last_used = Clock::now();
        {
          std::lock_guard<std::mutex> lock(mutex_);
          sessions_[token] = session;
        }
        reply->set_session(token);
        ToProto(plan->home, reply->mutable_home());
        reply->set_segments(static_cast<int>(plan->viewpoints.size()));
        reply->set_period_s(o.mpc.params.h);
        reply->set_take_off_in_s(SecondsUntil(take_off));  // (the session is published)
        ToProto(mission::PhotoCoverage(o.planner), reply->mutable_camera());
      });
  d->Register<v1::ResumeRequest, v1::ResumeReply>(
      "/insp.v1.Mission/Resume", [this](const auto& req, auto* reply, CallContext& c) {
        const std::string& id = req.mission();
        if (!log_)
          throw RpcError(v1::FAILED_PRECONDITION,
                         "this server keeps no mission log (mission_log in its config)");
        if (id.empty()) throw RpcError(v1::INVALID_ARGUMENT, "which mission? (mission is empty)");
        if (!(std::isfinite(req.speed()) && req.speed() >= 0.0))
          throw RpcError(v1::INVALID_ARGUMENT, "speed must be finite and >= 0 (0 = flat out)");
        std::lock_guard<std::mutex> resume_lock(resume_mutex_);  // one Resume of it at a time
        if (const std::shared_ptr<Session> live = SessionIfAny(id)) {
          WithView(*live, [&](const MissionView& v) {
            throw RpcError(v1::FAILED_PRECONDITION,
                           "mission " + id +
                               (v.done ? " ended (" + v.end + "): nothing to resume"
                                       : " is flying: nothing to resume"));
          });
        }
        std::optional<mission::LoggedMission> m;
        try {
          m = log_->Mission(id);
        } catch (const mission::MissionLogError& e) {
          throw RpcError(v1::DATA_LOSS, e.what());
        }
        if (!m || m->record.client != ValidUtf8(c.client))  // another's is not there to it
          throw RpcError(v1::NOT_FOUND, "mission " + id + " is not in the mission log");
        if (m->done)
          throw RpcError(v1::FAILED_PRECONDITION,
                         "mission " + id + " ended (" + m->end + "): nothing to resume");
        const std::shared_ptr<void> reserved = Reserve(c.client);  // until it is registered
        const auto w = WorldFor(c.client, req.world_id());
        if (mission::WorldHash(*w->world->mesh, w->world->obstacles) != m->record.world_hash)
          throw RpcError(v1::FAILED_PRECONDITION,
                         "mission " + id + " flew on another world (scene '" + m->record.scene +
                             "', world hash " + m->record.world_hash + "); the loaded one is '" +
                             ValidUtf8(w->world->name) + "', world hash " +
                             mission::WorldHash(*w->world->mesh, w->world->obstacles) +
                             ": load that scene with the obstacles known as when it started "
                             "(insp-sim --known-obstacles, if it was started with it)");
        std::shared_ptr<const planner::Plan> plan;
        try {
          plan = std::make_shared<const planner::Plan>(planner::PlanFromJson(m->record.plan_json));
        } catch (const std::exception& e) {
          throw RpcError(v1::DATA_LOSS, "mission " + id + ": its logged plan: " + e.what());
        }
        // What the log says must fit this world and plan before anything flies.
        const auto damaged = [&](const std::string& why) {
          throw RpcError(v1::DATA_LOSS, "mission " + id + " in the log: " + why);
        };
        const int n = w->world->mesh->num_triangles();
        if (m->record.triangles != n)
          damaged(std::to_string(m->record.triangles) + " triangles, the world has " +
                  std::to_string(n));
        for (int t : m->progress.covered)
          if (t < 0 || t >= n) damaged("covered triangle " + std::to_string(t));
        for (const mission::InfeasibleTriangle& f : m->progress.infeasible)
          if (f.triangle < 0 || f.triangle >= n)
            damaged("infeasible triangle " + std::to_string(f.triangle));
        if (m->progress.segment < 0 ||
            m->progress.segment > static_cast<int>(plan->viewpoints.size()))
          damaged("segment " + std::to_string(m->progress.segment));
        mission::ExecutiveOptions o;
        if (!mission::ParseMethod(m->record.method, &o.method))
          damaged("method '" + m->record.method + "'");
        o.time_budget_s = m->record.time_budget_s;
        FlyAsPlanned(*plan, &o);
        auto session = std::make_shared<Session>();
        session->id = id;
        session->world = w;
        session->plan = plan;
        session->client = c.client;
        try {
          session->next_seq = log_->NextSeq(id);
        } catch (const mission::MissionLogError& e) {
          throw RpcError(v1::DATA_LOSS, e.what());
        }
        ViewFromLog(*m, plan.get(), &session->view);
        session->view.done = false;
        session->view.end.clear();
        session->view.triangles_version = 0;  // the executive's refresh takes over
        const mission::ResumePoint from{m->progress, m->resume_position, m->resume_time_s};
        Clock::time_point take_off;  // its take-off slot
        if (m->record.simulated) {
          session->view.truth_obstacles = w->truth->obstacles;
          session->take_off_at = take_off = TakeOffSlot();
          StartSimulation(session, plan, o, req.speed(), from);
        } else {
          Guard([&] {
            session->executive = std::make_unique<mission::Executive>(*w->world, *plan, o);
            session->executive->Restore(m->progress);
          });
          Refresh(*session->executive, &session->view);
          session->take_off_at = take_off = TakeOffSlot();
        }
        session->hover_thrust_n = mpc::HoverThrust(o.mpc.params.mass, o.mpc.params.gravity);
        session->last_used = Clock::now();
        {
          std::lock_guard<std::mutex> lock(mutex_);
          stopped_.remove_if([&](const auto& entry) { return entry.first == id; });
          sessions_[id] = session;
        }
        reply->set_session(id);
        ToProto(m->resume_position, reply->mutable_home());
        reply->set_time_s(m->resume_time_s);
        reply->set_segments(static_cast<int>(plan->viewpoints.size()));
        reply->set_period_s(o.mpc.params.h);
        reply->set_take_off_in_s(SecondsUntil(take_off));  // (the session is published)
        ToProto(mission::PhotoCoverage(o.planner), reply->mutable_camera());
        reply->set_segment(m->progress.segment);
        reply->set_photos(m->progress.photos);
        reply->set_coverage_gp_pct(m->totals.coverage_gp_pct);
        reply->set_scene(ValidUtf8(m->record.scene));
        reply->set_method(o.method == mission::Method::kP2p       ? v1::P2P
                          : o.method == mission::Method::kOffline ? v1::OFFLINE
                                                                  : v1::ONLINE);
        reply->set_simulated(m->record.simulated);
      });
  d->Register<v1::StepRequest, v1::StepReply>("/insp.v1.Mission/Step", [this](const auto& req,
                                                                              auto* reply,
                                                                              CallContext& c) {
    const auto s = FindSession(c.session, c.client);
    std::lock_guard<std::mutex> lock(s->mutex);
    if (!s->executive) throw RpcError(v1::FAILED_PRECONDITION, kSimulated);
    mission::Executive& e = *s->executive;
    mission::DroneReport report;  // read and checked once (INVALID_ARGUMENT naming the field)
    Guard([&] { report = wire::FromProto(req); });
    const mpc::State& x = report.state;
    // Before its take-off slot a drone at rest hovers where it is, without a solve; one that
    // moves flies at once, and from then on always.
    if (s->take_off_at != Clock::time_point{}) {
      const double wait_s = SecondsUntil(s->take_off_at);
      // (A Step that reports a photo or obstacles is never held: the executive gets every
      // input in the protocol's order, as in process.)
      if (wait_s > 0.0 && !req.has_photo() && req.obstacles_size() == 0 &&
          x.tail<3>().norm() <= kAtRestMps) {
        reply->set_thrust_n(s->hover_thrust_n);
        reply->set_take_off_in_s(wait_s);
        std::ostringstream why;
        why << "waiting to take off in " << std::fixed << std::setprecision(2) << wait_s
            << " s (missions take off take_off_spacing_s apart)";
        reply->set_solve_status(why.str());
        reply->set_segment(e.segment());
        WithView(*s, [&](const MissionView& v) { reply->set_coverage_gp_pct(v.coverage_gp_pct); });
        return;
      }
      s->take_off_at = {};
    }
    // The protocol's order, the one the in-process runner uses (mission::ServeStep).
    mission::Command cmd;
    mission::DroneCommand answer;
    Guard([&] { answer = mission::ServeStep(e, report, &cmd); });
    double coverage;  // the view's, computed only when a photo changed it
    {
      std::lock_guard<std::mutex> view_lock(s->view_mutex);
      Observe(e, req.time_s(), x, cmd, answer.events, &s->view);
      coverage = s->view.coverage_gp_pct;
    }
    const std::string log_error = LogEvents(*s, answer.events, 0);  // committed before the reply
    answer.coverage_gp_pct = coverage;
    ToProto(answer, reply);
    reply->set_solve_status(cmd.solve.message);
    for (v1::Event& out : *reply->mutable_events()) out.set_detail(ValidUtf8(out.detail()));
    if (!log_error.empty()) {
      v1::Event* out = reply->add_events();
      out->set_type("log_error");
      out->set_time_s(req.time_s());
      out->set_segment(e.segment());
      out->set_detail(ValidUtf8(log_error));
    }
    for (const mpc::State& p : e.predicted_states()) ToProto(p.head<3>(), reply->add_predicted());
    if (config_.pub_endpoint.empty()) return;  // nobody to publish to
    // For viewers on the PUB endpoint.
    v1::Telemetry t;
    t.set_session(c.session);
    t.set_time_s(req.time_s());
    *t.mutable_state() = req.state();
    t.set_segment(e.segment());
    t.set_segments(e.segments());
    t.set_coverage_gp_pct(coverage);
    *t.mutable_events() = reply->events();
    *t.mutable_predicted() = reply->predicted();
    t.set_solve_time_s(cmd.solve.solve_time_s);
    t.set_done(cmd.done);
    c.telemetry = t.SerializeAsString();
  });
  d->Register<v1::ReportObstaclesRequest, v1::ReportObstaclesReply>(
      "/insp.v1.Mission/ReportObstacles", [this](const auto& req, auto* reply, CallContext& c) {
        const auto s = FindSession(c.session, c.client);
        std::vector<geometry::Ellipsoid> obstacles;
        for (int i = 0; i < req.obstacles_size(); ++i)
          obstacles.push_back(FromProto(req.obstacles(i), i));
        std::lock_guard<std::mutex> lock(s->mutex);
        if (!s->executive) throw RpcError(v1::FAILED_PRECONDITION, kSimulated);
        Guard([&] { s->executive->ReportObstacles(obstacles); });
        reply->set_known_obstacles(static_cast<int>(s->executive->known_obstacles().size()));
        std::lock_guard<std::mutex> view_lock(s->view_mutex);
        Refresh(*s->executive, &s->view);
      });
  d->Register<v1::StatusRequest, v1::StatusReply>(
      "/insp.v1.Mission/Status", [this](const auto&, auto* reply, CallContext& c) {
        WithView(*FindViewable(c.session), [&](const MissionView& v) {
          reply->set_segment(v.segment);
          reply->set_segments(v.segments);
          reply->set_coverage_gp_pct(v.coverage_gp_pct);
          reply->set_coverage_feasible_pct(v.coverage_feasible_pct);
          reply->set_photos(v.photos);
          reply->set_done(v.done);
        });
      });
  d->Register<v1::ReportRequest, v1::ReportReply>(
      "/insp.v1.Mission/Report", [this](const auto&, auto* reply, CallContext& c) {
        WithView(*FindViewable(c.session), [&](const MissionView& v) {
          reply->set_coverage_gp_pct(v.coverage_gp_pct);
          reply->set_coverage_feasible_pct(v.coverage_feasible_pct);
          reply->set_coverage_mesh_pct(v.coverage_mesh_pct);
          reply->set_infeasible_triangles(static_cast<int>(v.infeasible.size()));
          reply->set_score(v.score);
          reply->set_photos(v.photos);
          reply->set_done(v.done);
          reply->set_end(v.end);
          nlohmann::json infeasible = nlohmann::json::array();
          for (const auto& t : v.infeasible)
            infeasible.push_back({{"triangle", t.triangle}, {"reason", t.reason}});
          reply->set_infeasible_json(infeasible.dump());
          for (size_t t = 0; t < v.triangle_states.size(); ++t)
            if (v.triangle_states[t] == v1::COVERED) reply->add_covered(static_cast<int>(t));
        });
      });
  d->Register<v1::WatchRequest, v1::WatchReply>(
      "/insp.v1.Mission/Watch", [this](const auto& req, auto* reply, CallContext& c) {
        if (req.photos_seen() < 0 || req.timeline_seen() < 0)
          throw RpcError(v1::INVALID_ARGUMENT, "photos_seen and timeline_seen must be >= 0");
        const auto s = FindViewable(c.session);
        if (!s->world)
          throw RpcError(v1::FAILED_PRECONDITION,
                         "mission " + c.session +
                             " is only in the mission log (an earlier run of the server): "
                             "Report and List read it, Resume flies it on");
        reply->set_world_id(s->world->id);
        if (req.with_plan()) reply->set_plan_json(planner::PlanToJson(*s->plan));
        WithView(*s, [&](const MissionView& v) {
          reply->set_method(v.method);
          reply->set_scene(v.scene);
          reply->set_simulated(v.simulated);
          reply->set_time_s(v.time_s);
          ToProto(v.state.head<3>(), reply->mutable_state()->mutable_position());
          ToProto(v.state.tail<3>(), reply->mutable_state()->mutable_velocity());
          reply->set_segment(v.segment);
          reply->set_segments(v.segments);
          reply->set_coverage_gp_pct(v.coverage_gp_pct);
          reply->set_coverage_feasible_pct(v.coverage_feasible_pct);
          reply->set_photos(v.photos);
          reply->set_solve_time_s(v.solve_time_s);
          reply->set_solve_status(v.solve_status);
          for (const geometry::Vec3& p : v.predicted) ToProto(p, reply->add_predicted());
          reply->set_done(v.done);
          reply->set_end(v.end);
          for (size_t i = static_cast<size_t>(req.photos_seen()); i < v.photo_poses.size(); ++i) {
            v1::PhotoTaken* p = reply->add_new_photos();
            p->set_time_s(v.photo_poses[i].first);
            ToProto(v.photo_poses[i].second.position, p->mutable_pose()->mutable_position());
            p->mutable_pose()->set_yaw(v.photo_poses[i].second.yaw);
            p->mutable_pose()->set_pitch(v.photo_poses[i].second.pitch);
          }
          reply->set_triangles_version(v.triangles_version);
          if (req.triangles_version() != v.triangles_version)
            reply->set_triangle_states(Bytes(v.triangle_states.data(), v.triangle_states.size()));
          for (size_t i = static_cast<size_t>(req.timeline_seen()); i < v.timeline.size(); ++i) {
            v1::CoverageSample* sample = reply->add_new_timeline();
            sample->set_time_s(v.timeline[i].first);
            sample->set_coverage_gp_pct(v.timeline[i].second);
          }
          reply->set_timeline(static_cast<int>(v.timeline.size()));
          for (const auto& o : v.known_obstacles) ToProto(o, reply->add_known_obstacles());
          for (const auto& o : v.truth_obstacles) ToProto(o, reply->add_truth_obstacles());
        });
      });
  d->Register<v1::ListRequest, v1::ListReply>(
      "/insp.v1.Mission/List", [this](const auto&, auto* reply, CallContext& c) {
        std::vector<std::pair<std::string, std::shared_ptr<Session>>> sessions;
        {
          std::lock_guard<std::mutex> lock(mutex_);
          sessions.assign(sessions_.begin(), sessions_.end());
          sessions.insert(sessions.end(), stopped_.begin(), stopped_.end());
        }
        std::set<std::string> listed;
        const auto add = [&](const std::string& token, const MissionView& v,
                             const std::string& state) {
          v1::MissionSummary* m = reply->add_missions();
          m->set_session(token);
          m->set_method(v.method);
          m->set_scene(v.scene);
          m->set_simulated(v.simulated);
          m->set_done(v.done);
          m->set_segment(v.segment);
          m->set_segments(v.segments);
          m->set_coverage_gp_pct(v.coverage_gp_pct);
          m->set_photos(v.photos);
          m->set_state(state);
          listed.insert(token);
        };
        // A client's own missions; browsers (no identity) every one, to watch it, when
        // ws_viewers_see_all_worlds.
        const bool all = c.client.empty() && config_.ws_viewers_see_all_worlds;
        const auto mine = [&](const std::string& owner) { return all || owner == c.client; };
        for (const auto& entry : sessions) {  // (clang 14 cannot capture a structured binding)
          const std::string& token = entry.first;
          if (!mine(entry.second->client)) continue;
          WithView(*entry.second, [&](const MissionView& v) {
            add(token, v, !v.done ? "flying" : v.end == "stopped" ? "stopped" : "done");
          });
        }
        if (!log_) return;
        std::vector<mission::LoggedMission> logged;
        try {
          logged = log_->Missions();
        } catch (const mission::MissionLogError& e) {
          throw RpcError(v1::DATA_LOSS, e.what());
        }
        for (const mission::LoggedMission& m : logged) {
          if (listed.count(m.record.id) || !mine(m.record.client)) continue;  // in memory: newer
          MissionView v;
          ViewFromLog(m, nullptr, &v);
          add(m.record.id, v, m.State());
        }
      });
  d->Register<v1::StopRequest, v1::StopReply>(
      "/insp.v1.Mission/Stop", [this](const auto&, auto*, CallContext& c) {
        // Under the Resume lock: a Resume cannot take the mission over between its leaving
        // the sessions and its end being logged.
        std::lock_guard<std::mutex> resume_lock(resume_mutex_);
        std::shared_ptr<Session> s = FindSession(c.session, c.client);
        {
          std::lock_guard<std::mutex> lock(mutex_);
          sessions_.erase(c.session);
        }
        // The mission ends here; what it did stays visible to viewers.
        s->stopped_by_client = true;
        s->stop = true;
        if (s->runner.joinable()) s->runner.join();
        {
          std::lock_guard<std::mutex> lock(s->mutex);
          s->executive.reset();
        }
        {
          std::lock_guard<std::mutex> lock(s->view_mutex);
          if (!s->view.done) s->view.end = "stopped";
          s->view.done = true;
        }
        LogEnd(*s, "stopped");  // after any mission_done
        std::lock_guard<std::mutex> lock(mutex_);
        stopped_.emplace_front(c.session, std::move(s));
        if (stopped_.size() > kStoppedKept) stopped_.pop_back();
      });
  d->CheckComplete({"insp.v1.Health", "insp.v1.World", "insp.v1.Planner", "insp.v1.Mission"});
}

}  // namespace insp::service
