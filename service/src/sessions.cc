// The mission sessions: their bookkeeping (found, admitted, reserved, expired, read back from
// the mission log), the reply cache of retried requests, the log writes, take-off slots and the
// simulator thread of server-simulated missions.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <utility>

#include "handlers_internal.h"
#include "insp/planner/export.h"
#include "mission_view.h"
#include "service_state.h"

namespace insp::service {
namespace {

constexpr size_t kRepliesPerSession = 32;

}  // namespace

Session::~Session() {
  stop = true;
  if (runner.joinable()) runner.join();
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
    throw RpcError(v1::RESOURCE_EXHAUSTED,
                   "the server holds its maximum of " + std::to_string(config_.max_sessions) +
                       " sessions (max_sessions): stop one, or wait for an idle one to expire");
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
                                    const mission::Executive& executive) {
  if (!log_) return {};
  s.unlogged.insert(s.unlogged.end(), events.begin(), events.end());
  if (s.unlogged.empty()) return {};
  // The executive's totals (the view's are written from them only after this commit).
  const mission::Totals totals{executive.coverage_gp_pct(), executive.coverage_feasible_pct(),
                               executive.coverage_mesh_pct(), executive.score(),
                               executive.photos()};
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
    // The stopped and the flying ones under one lock: a Stop moves a session from one to the
    // other in one step, so a mission that is ending is found in either.
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto& [t, s] : stopped_) {
      if (t == token) {
        s->last_used = Clock::now();
        return s;
      }
    }
    if (const auto it = sessions_.find(token); !token.empty() && it != sessions_.end()) {
      it->second->last_used = Clock::now();
      return it->second;
    }
  }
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
  run.simulator.range_sensor = session->sensor;  // sensed: its scans feed the perception
  const double t0 = resume ? resume->time_s : 0.0;
  run.resume = std::move(resume);
  std::string why;
  if (!run.IsValid(&why)) throw RpcError(v1::INVALID_ARGUMENT, "mission options: " + why);
  Session* s = session.get();  // the session joins this thread before it goes
  // The solids as their enclosing ellipsoids: a viewer draws ellipsoids only.
  s->view.truth_obstacles = geometry::ObstaclesAsEllipsoids(*s->world->truth);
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
        // Committed first, then shown: whatever a viewer saw survives a kill.
        LogEvents(*s, events, e);
        {
          std::lock_guard<std::mutex> lock(s->view_mutex);
          Observe(e, sim.time(), sim.state(), cmd, events, &s->view);
        }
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

}  // namespace insp::service
