// Mission/StartFleet and Mission/FleetStatus, and what a fleet's sessions do in Start and Step
// (issue 17): a drone's next sortie, its turn on the fleet's clock with the moving spheres of
// the drones before it, and a lost drone's viewpoints shared among the others.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "fleets.h"
#include "handlers_internal.h"
#include "insp/planner/export.h"
#include "insp/planner/planner.h"
#include "insp/v1/mission.pb.h"
#include "insp/wire/convert.h"
#include "service_state.h"

namespace insp::service {
namespace {

constexpr int kMaxDrones = 16;
constexpr size_t kFleetsKept = 64;
constexpr size_t kStoppedKeptOfFleets = 32;  // as mission_service.cc keeps stopped missions
// A Step waits this long on its worker thread for its turn before it is answered with
// fleet_wait (and sent again): short, so that k waiting drones never hold the pool for long.
constexpr std::chrono::milliseconds kTurnWait{50};
constexpr double kAskAgainS = 0.2;  // StartReply.fleet_wait_s
// The fleet's closest separation is saved to the mission log when it shrinks by this, m.
constexpr double kSeparationSaved = 0.1;

std::string NewFleetId() {
  static std::mutex m;
  static std::mt19937_64 rng(std::random_device{}());
  std::lock_guard<std::mutex> lock(m);
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "fleet-%016llx", static_cast<unsigned long long>(rng()));
  return buffer;
}

// On the fleet's period grid (the in-process fleet takes off on it too).
double OnGrid(double t, double h) { return h * std::ceil(t / h - 1e-9); }

std::string Names(const std::vector<int>& drones) {
  std::string out;
  for (int d : drones) out += (out.empty() ? "" : ", ") + std::to_string(d);
  return out;
}

}  // namespace

planner::FleetOptions FleetOptionsOf(int drones, double battery_min, double reserve,
                                     double swap_time_s) {
  if (drones < 1 || drones > kMaxDrones)
    throw RpcError(v1::INVALID_ARGUMENT, "drones " + std::to_string(drones) + " must be in 1 … " +
                                             std::to_string(kMaxDrones));
  planner::FleetOptions o;
  o.drones = drones;
  const auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (battery_min != 0.0) {
    if (!positive(battery_min))
      throw RpcError(v1::INVALID_ARGUMENT, "battery_min must be finite and > 0 minutes");
    o.battery_min = battery_min;
  }
  if (reserve != 0.0) {
    if (!(std::isfinite(reserve) && reserve > 0.0 && reserve < 1.0))
      throw RpcError(v1::INVALID_ARGUMENT, "reserve must be in (0, 1) (0: the default 0.2)");
    o.reserve = reserve;
  }
  if (swap_time_s != 0.0) {
    if (!positive(swap_time_s))
      throw RpcError(v1::INVALID_ARGUMENT,
                     "swap_time_s must be finite and > 0 s (0: the default 120)");
    o.swap_time_s = swap_time_s;
  }
  return o;
}

double Fleet::MinSeparation() const {
  return std::min(separation_before, traffic.min_separation());
}

std::string Fleet::StateJson() const {
  using nlohmann::json;
  const auto vec = [](const geometry::Vec3& v) { return json::array({v.x(), v.y(), v.z()}); };
  json pads = json::array();
  for (const geometry::Vec3& p : options.pads) pads.push_back(vec(p));
  json out = {{"version", 1},
              {"options",
               {{"drones", options.drones},
                {"battery_min", options.battery_min},
                {"reserve", options.reserve},
                {"swap_time_s", options.swap_time_s},
                {"pads", pads}}},
              {"separation_margin", separation_margin},
              {"fleet_json", fleet_json},
              {"sorties", sorties},
              {"lost_viewpoints", lost_viewpoints},
              {"notes", notes}};
  const double separation = MinSeparation();
  out["min_separation_m"] = std::isfinite(separation) ? json(separation) : json(nullptr);
  json ds = json::array();
  for (const Drone& d : drones) {
    ds.push_back({{"pending", json(std::vector<std::vector<int>>(d.pending_viewpoints.begin(),
                                                                 d.pending_viewpoints.end()))},
                  {"flying", d.flying},
                  {"flying_viewpoints", d.flying_viewpoints},
                  {"session", d.session},
                  {"lost", d.lost},
                  {"sorties_started", d.sorties_started},
                  {"taken_over", d.taken_over},
                  {"planned_duration_s", d.planned_duration_s},
                  {"planned_energy", d.planned_energy},
                  {"free_at", d.free_at},
                  {"last_time", d.last_time}});
  }
  out["drones"] = ds;
  return out.dump(-1, ' ', false, json::error_handler_t::replace);
}

bool Fleet::Done() const {
  for (const Drone& d : drones)
    if (!d.lost && (d.flying || !d.pending.empty())) return false;
  return true;
}

void Fleet::DeclareLost(int d, const std::string& why) {
  Drone& lost = drones[static_cast<size_t>(d)];
  if (lost.lost) return;
  lost.lost = true;
  traffic.Remove(d);
  // What it had not photographed: the rest of the sortie it flew (its current segment again:
  // whether that photo was taken is not known) and its sorties not started.
  std::vector<int> left;
  if (lost.flying) {
    const size_t from = static_cast<size_t>(
        std::clamp(lost.segment, 0, static_cast<int>(lost.flying_viewpoints.size())));
    left.assign(lost.flying_viewpoints.begin() + static_cast<std::ptrdiff_t>(from),
                lost.flying_viewpoints.end());
  }
  for (const std::vector<int>& s : lost.pending_viewpoints)
    left.insert(left.end(), s.begin(), s.end());
  lost.flying = false;
  lost.pending.clear();
  lost.pending_viewpoints.clear();
  std::sort(left.begin(), left.end());  // the global tour's order: a good order over any subset
  left.erase(std::unique(left.begin(), left.end()), left.end());
  std::ostringstream note;
  note << "drone " << d << " lost at t " << lost.last_time << " s (" << why << "): ";
  std::vector<int> survivors;
  for (size_t j = 0; j < drones.size(); ++j)
    if (!drones[j].lost) survivors.push_back(static_cast<int>(j));
  if (left.empty()) {
    notes.push_back(note.str() + "no viewpoint left to it");
    return;
  }
  if (survivors.empty()) {
    lost_viewpoints += static_cast<int>(left.size());
    note << left.size() << " viewpoints left to nobody (no drone left)";
    notes.push_back(note.str());
    return;
  }
  // The survivors share its viewpoints as a fleet of their own from their pads: the same
  // min-max split and battery sorties as the plan's (planner/fleet.h).
  planner::Plan rest = *plan;
  rest.viewpoints.clear();
  rest.edges.clear();  // (the plan's tour edges index its own viewpoints)
  for (int v : left) rest.viewpoints.push_back(plan->viewpoints[static_cast<size_t>(v)]);
  planner::FleetOptions o = options;
  o.drones = static_cast<int>(survivors.size());
  o.pads.clear();
  for (int j : survivors) o.pads.push_back(drones[static_cast<size_t>(j)].pad);
  try {
    planner::FleetPlan shared =
        planner::PlanFleet(*world->world, rest, o, drone_radius, clearance_margin);
    for (planner::DroneRoute& r : shared.drones)
      for (planner::Sortie& s : r.sorties)
        for (int& v : s.viewpoints) v = left[static_cast<size_t>(v)];  // the global plan's
    std::vector<std::vector<planner::Plan>> plans =
        planner::SortiePlans(*world->world, *plan, shared, drone_radius, clearance_margin);
    const double resume_at = OnGrid(lost.last_time, h);
    note << left.size() << " viewpoints shared:";
    for (size_t i = 0; i < survivors.size(); ++i) {
      Drone& to = drones[static_cast<size_t>(survivors[i])];
      int taken = 0;
      for (size_t s = 0; s < plans[i].size(); ++s) {
        to.pending.push_back(std::move(plans[i][s]));
        to.pending_viewpoints.push_back(shared.drones[i].sorties[s].viewpoints);
        taken += static_cast<int>(shared.drones[i].sorties[s].viewpoints.size());
      }
      to.taken_over += taken;
      to.free_at = std::max(to.free_at, resume_at);
      // A drone done waits on its pad from then: the others wait for it to take off.
      if (!to.flying && taken > 0) traffic.OnPad(survivors[i], to.free_at);
      note << " drone " << survivors[i] << " " << taken << " in " << plans[i].size() << " sorties;";
    }
  } catch (const std::exception& e) {
    lost_viewpoints += static_cast<int>(left.size());
    note << left.size() << " viewpoints could not be shared: " << e.what();
  }
  notes.push_back(note.str());
}

std::shared_ptr<Fleet> ServiceState::FleetFor(const std::string& client, const std::string& id) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = fleets_.find(id);
    // Another client's fleet is not there to this one.
    if (it != fleets_.end() && it->second->owner == client) return it->second;
    if (it != fleets_.end() || !log_)
      throw RpcError(v1::NOT_FOUND, "fleet '" + ValidUtf8(id) + "' not found");
  }
  std::optional<mission::FleetRecord> logged;
  try {
    logged = log_->Fleet(id);
  } catch (const mission::MissionLogError& e) {
    throw RpcError(v1::DATA_LOSS, e.what());
  }
  if (logged && logged->client == ValidUtf8(client))
    throw RpcError(v1::FAILED_PRECONDITION,
                   "fleet " + id +
                       " is in the mission log from an earlier run of the server: resume it "
                       "(Mission/ResumeFleet, insp-sim --resume-fleet) before its drones fly");
  throw RpcError(v1::NOT_FOUND, "fleet '" + ValidUtf8(id) + "' not found");
}

void ServiceState::SaveFleet(Fleet& fleet) {
  if (!log_) return;
  fleet.record.state_json = fleet.StateJson();
  fleet.separation_saved = fleet.MinSeparation();
  log_->SaveFleet(fleet.record);
}

void ServiceState::SaveFleetOrNote(Fleet& fleet) {
  try {
    SaveFleet(fleet);
  } catch (const std::exception& e) {  // the fleet flies on; a restart would lose this change
    const std::string why =
        std::string("its state could not be saved to the mission log: ") + e.what();
    std::fprintf(stderr, "inspectord: fleet %s: %s\n", fleet.id.c_str(), why.c_str());
    fleet.notes.push_back(why);
  }
}

void ServiceState::DeclareLostDrones(Fleet& fleet, const std::vector<int>& drones) {
  const auto now = Clock::now();
  std::vector<std::string> ended;  // the lost drones' sessions
  bool declared = false;
  {
    std::lock_guard<std::mutex> lock(fleet.mutex);
    for (int j : drones) {
      const Fleet::Drone& o = fleet.drones[static_cast<size_t>(j)];
      const double silent_s = std::chrono::duration<double>(now - o.last_seen).count();
      if (!o.lost && silent_s > config_.fleet_lost_after_s) {
        std::ostringstream why;
        why << "no request for " << std::fixed;
        why.precision(1);
        why << silent_s << " s, fleet_lost_after_s " << config_.fleet_lost_after_s;
        if (o.flying) ended.push_back(o.session);
        fleet.DeclareLost(j, why.str());
        declared = true;
      }
    }
    if (declared) SaveFleetOrNote(fleet);
  }
  // A lost drone's session ends ("lost"): it no longer counts among the missions flying, and
  // viewers see it done. Its own mutex is not taken (its Step may be the one waiting), so its
  // executive goes with the session's last holder.
  for (const std::string& id : ended) {
    std::shared_ptr<Session> s;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      const auto it = sessions_.find(id);
      if (it == sessions_.end()) continue;
      s = it->second;
      sessions_.erase(it);
      stopped_.emplace_front(id, s);  // at once: still viewable while its end is logged
      if (stopped_.size() > kStoppedKeptOfFleets) stopped_.pop_back();
    }
    LogEnd(*s, "lost");
    std::lock_guard<std::mutex> view_lock(s->view_mutex);
    if (!s->view.done) s->view.end = "lost";
    s->view.done = true;
  }
}

ServiceState::SortieSlot ServiceState::NextSortie(Fleet& fleet, int drone) {
  std::lock_guard<std::mutex> lock(fleet.mutex);
  const int k = static_cast<int>(fleet.drones.size());
  if (drone < 0 || drone >= k)
    throw RpcError(v1::INVALID_ARGUMENT, "drone " + std::to_string(drone) + " is not in fleet " +
                                             fleet.id + " (drones 0 … " + std::to_string(k - 1) +
                                             ")");
  Fleet::Drone& me = fleet.drones[static_cast<size_t>(drone)];
  me.last_seen = Clock::now();
  if (me.lost)
    throw RpcError(v1::FAILED_PRECONDITION, "drone " + std::to_string(drone) + " of fleet " +
                                                fleet.id +
                                                " was declared lost: its viewpoints went to the "
                                                "others (Mission/FleetStatus)");
  if (me.flying)
    throw RpcError(v1::ALREADY_EXISTS, "drone " + std::to_string(drone) + " of fleet " + fleet.id +
                                           " is flying its sortie " +
                                           std::to_string(me.sorties_started - 1) + " (session " +
                                           me.session + "): one at a time");
  SortieSlot slot;
  if (me.pending.empty()) {
    slot.done = fleet.Done();
    return slot;
  }
  slot.plan = std::make_shared<const planner::Plan>(me.pending.front());
  slot.start_s = OnGrid(me.free_at, fleet.h);
  slot.sortie = me.sorties_started;
  return slot;
}

void ServiceState::BeginSortie(Fleet& fleet, int drone, const std::string& session,
                               double start_s) {
  std::lock_guard<std::mutex> lock(fleet.mutex);
  Fleet::Drone& me = fleet.drones[static_cast<size_t>(drone)];
  if (me.flying || me.lost || me.pending.empty())  // another Start of it got there first
    throw RpcError(v1::ALREADY_EXISTS, "drone " + std::to_string(drone) + " of fleet " + fleet.id +
                                           " started its sortie in another request");
  me.pending.pop_front();
  me.flying_viewpoints = std::move(me.pending_viewpoints.front());
  me.pending_viewpoints.pop_front();
  me.segment = 0;
  me.flying = true;
  me.session = session;
  me.sortie_start = me.last_time = start_s;
  ++me.sorties_started;
  fleet.sorties.push_back(session);
  fleet.traffic.OnPad(drone, start_s);  // there until its first Step
  SaveFleetOrNote(fleet);
}

bool ServiceState::FleetTurn(Session& s, double t, mission::Executive& e, v1::StepReply* reply) {
  Fleet& fleet = *s.fleet;
  const int d = s.drone;
  {
    std::lock_guard<std::mutex> lock(fleet.mutex);
    Fleet::Drone& me = fleet.drones[static_cast<size_t>(d)];
    me.last_seen = Clock::now();
    if (me.lost || me.session != s.id)
      throw RpcError(v1::FAILED_PRECONDITION,
                     "drone " + std::to_string(d) + " of fleet " + fleet.id +
                         (me.lost ? " was declared lost: its viewpoints went to the others"
                                  : ": this sortie's session has ended"));
    // The fleet's clock moves one period per Step: a time before the sortie, going back, or
    // jumping ahead would let this drone slip past the others' turns.
    const double h = fleet.h;
    if (t < me.sortie_start - 0.5 * h || t < me.last_time - 0.5 * h || t > me.last_time + 1.5 * h) {
      std::ostringstream why;
      why << "time_s " << t << " of drone " << d << ": a fleet's drone steps its period (" << h
          << " s) from its sortie's start " << me.sortie_start << " s; its last Step was at "
          << me.last_time << " s";
      throw RpcError(v1::INVALID_ARGUMENT, why.str());
    }
  }
  std::vector<mpc::MovingSphere> spheres;
  std::vector<int> blocking;
  if (!fleet.traffic.Turn(d, t, fleet.sphere_radius, kTurnWait, &spheres, &blocking)) {
    DeclareLostDrones(fleet, blocking);  // those silent for fleet_lost_after_s
    if (!fleet.traffic.Turn(d, t, fleet.sphere_radius, std::chrono::milliseconds(0), &spheres,
                            &blocking)) {
      reply->set_fleet_wait(true);
      reply->set_segment(e.segment());
      reply->set_solve_status("waiting for drone " + Names(blocking) + " of the fleet to fly t " +
                              std::to_string(t) + " s (the fixed priority: drone 0 first)");
      return false;
    }
  }
  e.SetMovingSpheres(std::move(spheres));
  return true;
}

void ServiceState::FleetFlew(Session& s, double t, const mpc::State& x, const mission::Executive& e,
                             const std::vector<mission::Event>& events, bool done) {
  Fleet& fleet = *s.fleet;
  const int d = s.drone;
  fleet.traffic.Flew(d, t, x, e.predicted_states());
  std::lock_guard<std::mutex> lock(fleet.mutex);
  Fleet::Drone& me = fleet.drones[static_cast<size_t>(d)];
  me.last_time = t;
  me.segment = e.segment();
  for (const mission::Event& ev : events) {
    if (ev.type == mission::Event::Type::kPhoto)
      for (int tri : ev.triangles) fleet.covered[static_cast<size_t>(tri)] = 1;
    if (ev.type == mission::Event::Type::kInfeasible)
      for (int tri : ev.triangles) fleet.infeasible[static_cast<size_t>(tri)] = 1;
  }
  if (!done || me.lost) {
    // The closest two drones came is kept across a restart to within kSeparationSaved (a few
    // commits over a fleet's closest approaches, not one a Step).
    if (fleet.MinSeparation() < fleet.separation_saved - kSeparationSaved) SaveFleetOrNote(fleet);
    return;
  }
  // Landed: the battery swap on the pad, then its next sortie (or there for good).
  me.flying = false;
  me.session.clear();
  me.free_at = OnGrid(t + fleet.options.swap_time_s, fleet.h);
  fleet.traffic.OnPad(d, me.pending.empty() ? mission::FleetTraffic::kForever : me.free_at);
  SaveFleetOrNote(fleet);
}

void ServiceState::FleetSessionStopped(Session& s) {
  Fleet& fleet = *s.fleet;
  std::lock_guard<std::mutex> lock(fleet.mutex);
  Fleet::Drone& me = fleet.drones[static_cast<size_t>(s.drone)];
  // Stopped before the sortie ended: the drone will not fly its viewpoints.
  if (me.flying && me.session == s.id) {
    fleet.DeclareLost(s.drone, "its sortie was stopped");
    SaveFleetOrNote(fleet);
  }
}

namespace {

// The radii and period a fleet's sorties fly with (the options of its plan, `x`).
void FlyFleetAs(const mission::ExecutiveOptions& x, Fleet* fleet) {
  fleet->drone_radius = x.planner.drone_radius;
  fleet->clearance_margin = x.planner.clearance_margin;
  fleet->sphere_radius =
      mission::SeparationSphereRadius(x.mpc.params.drone_radius, fleet->separation_margin);
  fleet->separation_m = 2 * x.mpc.params.drone_radius + fleet->separation_margin;
  fleet->h = x.mpc.params.h;
}

}  // namespace

void ServiceState::Keep(const std::shared_ptr<Fleet>& fleet) {
  std::lock_guard<std::mutex> lock(mutex_);
  // Fleets are kept for FleetStatus after they end; past kFleetsKept the ended ones go (a
  // session of one still holds it).
  if (fleets_.size() >= kFleetsKept) {
    for (auto it = fleets_.begin(); it != fleets_.end();) {
      std::lock_guard<std::mutex> fleet_lock(it->second->mutex);
      it = it->second->Done() ? fleets_.erase(it) : std::next(it);
    }
  }
  if (fleets_.size() >= kFleetsKept)
    throw RpcError(v1::RESOURCE_EXHAUSTED,
                   "the server holds " + std::to_string(kFleetsKept) +
                       " fleets still flying: start this one when one has ended");
  fleets_[fleet->id] = fleet;
}

void ServiceState::Forget(const std::string& fleet) {
  std::lock_guard<std::mutex> lock(mutex_);
  fleets_.erase(fleet);
}

void ServiceState::Answer(const Fleet& fleet, double time_s, v1::StartFleetReply* reply) const {
  for (const Fleet::Drone& dr : fleet.drones) {
    v1::FleetDrone* out = reply->add_drones();
    wire::ToProto(dr.pad, out->mutable_pad());
    out->set_sorties(static_cast<int>(dr.pending.size()));
    out->set_duration_s(dr.planned_duration_s);
    out->set_energy_fraction(dr.planned_energy);
  }
  reply->set_fleet(fleet.id);
  reply->set_period_s(fleet.h);
  reply->set_fleet_json(fleet.fleet_json);
  reply->set_world_id(fleet.world->id);
  reply->set_separation_m(fleet.separation_m);
  reply->set_lost_after_s(config_.fleet_lost_after_s);
  reply->set_time_s(time_s);
}

ServiceState::LoggedFleet ServiceState::FleetFromLog(const mission::FleetRecord& logged,
                                                     const std::string& client,
                                                     const std::shared_ptr<const LoadedWorld>& w) {
  using nlohmann::json;
  const auto damaged = [&](const std::string& why) {
    throw RpcError(v1::DATA_LOSS, "fleet " + logged.id + " in the mission log: " + why);
  };
  // A count or index: an integer in [lo, hi] (a float or a huge number is damage, not cast).
  const auto integer = [&](const json& j, const std::string& what, int64_t lo, int64_t hi) {
    if (!j.is_number_integer()) damaged(what + " " + j.dump());
    const int64_t v = j.get<int64_t>();
    if (v < lo || v > hi) damaged(what + " " + std::to_string(v));
    return static_cast<int>(v);
  };
  // A fleet time: finite, not negative (and short of a year: nothing flies that long).
  const auto time = [&](double t, const std::string& what) {
    if (!(t >= 0.0 && t < 3.2e7)) damaged(what + " " + std::to_string(t));
    return t;
  };
  LoggedFleet out;
  try {
    if (mission::ContentHash(logged.plan_json) != logged.plan_hash)
      damaged("its plan does not match its hash " + logged.plan_hash);
    auto plan = std::make_shared<const planner::Plan>(planner::PlanFromJson(logged.plan_json));
    const int n = w->world->mesh->num_triangles();
    const auto triangles = [&](const std::vector<int>& list, const std::string& what) {
      for (int t : list)
        if (t < 0 || t >= n) damaged(what + " triangle " + std::to_string(t));
    };
    triangles(plan->m_gp, "its plan's M_gp");
    for (const planner::Viewpoint& v : plan->viewpoints) {
      triangles(v.support, "a viewpoint's support");
      triangles(v.triangles, "a viewpoint's m_k");
    }
    mission::ExecutiveOptions x;  // the sorties fly as planned (as StartFleet)
    if (!plan->options_json.empty())
      x.planner = planner::PlannerOptionsFromJson(plan->options_json);
    const json state = json::parse(logged.state_json);
    integer(state.at("version"), "state version", 1, 1);
    const json& jo = state.at("options");
    planner::FleetOptions o = FleetOptionsOf(
        integer(jo.at("drones"), "drones", 1, kMaxDrones), jo.at("battery_min").get<double>(),
        jo.at("reserve").get<double>(), jo.at("swap_time_s").get<double>());
    for (const json& p : jo.at("pads"))
      o.pads.emplace_back(p.at(0).get<double>(), p.at(1).get<double>(), p.at(2).get<double>());
    std::string why;
    if (!o.IsValid(&why)) damaged("its options: " + why);
    const json& jd = state.at("drones");
    const size_t k = static_cast<size_t>(o.drones);
    if (o.pads.size() != k || jd.size() != k)
      damaged(std::to_string(jd.size()) + " drones and " + std::to_string(o.pads.size()) +
              " pads for " + std::to_string(k));
    const int views = static_cast<int>(plan->viewpoints.size());
    const auto viewpoints = [&](const json& list) {
      std::vector<int> v;
      for (const json& i : list) v.push_back(integer(i, "viewpoint", 0, views - 1));
      return v;
    };
    auto fleet = std::make_shared<Fleet>(o.pads, x.mpc.params.h, x.mpc.horizon);
    fleet->id = logged.id;
    fleet->owner = client;
    fleet->world = w;
    fleet->plan = plan;
    fleet->options = o;
    fleet->separation_margin = state.at("separation_margin").get<double>();
    if (!(std::isfinite(fleet->separation_margin) && fleet->separation_margin > 0.0))
      damaged("separation_margin");
    FlyFleetAs(x, fleet.get());
    fleet->fleet_json = state.at("fleet_json").get<std::string>();
    fleet->record = logged;
    fleet->sorties = state.at("sorties").get<std::vector<std::string>>();
    fleet->lost_viewpoints =
        integer(state.at("lost_viewpoints"), "lost_viewpoints", 0, std::numeric_limits<int>::max());
    fleet->notes = state.at("notes").get<std::vector<std::string>>();
    if (!state.at("min_separation_m").is_null()) {
      fleet->separation_before = state.at("min_separation_m").get<double>();
      if (!(fleet->separation_before >= 0.0)) damaged("min_separation_m");
    }
    fleet->covered.assign(static_cast<size_t>(n), 0);
    fleet->infeasible.assign(static_cast<size_t>(n), 0);
    // Every sortie flown: its photos' coverage and where the fleet's clock had come.
    double latest = 0.0;
    std::map<std::string, mission::LoggedMission> flown;
    for (const std::string& session : fleet->sorties) {
      std::optional<mission::LoggedMission> m;
      try {
        m = log_->Mission(session);
      } catch (const mission::MissionLogError& e) {
        damaged(std::string("its sortie ") + e.what());
      }
      if (!m) continue;  // begun, not recorded before the server went (it flew nothing)
      if (m->record.fleet != logged.id || m->record.triangles != n)
        damaged("sortie " + session + " is not of this fleet and world");
      for (int t : m->progress.covered) fleet->covered[static_cast<size_t>(t)] = 1;
      for (const mission::InfeasibleTriangle& f : m->progress.infeasible)
        fleet->infeasible[static_cast<size_t>(f.triangle)] = 1;
      latest = std::max(latest, time(m->time_s, "sortie " + session + " time"));
      flown.emplace(session, std::move(*m));
    }
    fleet->drones.resize(k);
    std::vector<char> interrupted(k, 0);
    for (size_t j = 0; j < k; ++j) {
      const json& in = jd.at(j);
      Fleet::Drone& dr = fleet->drones[j];
      const std::string name = "drone " + std::to_string(j) + " ";
      dr.pad = o.pads[j];
      dr.lost = in.at("lost").get<bool>();
      dr.sorties_started = integer(in.at("sorties_started"), name + "sorties_started", 0, 1 << 20);
      dr.taken_over = integer(in.at("taken_over"), name + "taken_over", 0, 1 << 30);
      dr.planned_duration_s = in.at("planned_duration_s").get<double>();
      dr.planned_energy = in.at("planned_energy").get<double>();
      dr.free_at = time(in.at("free_at").get<double>(), name + "free_at");
      dr.last_time = time(in.at("last_time").get<double>(), name + "last_time");
      if (dr.lost) continue;  // its viewpoints went to the others when it was declared lost
      latest = std::max(latest, dr.last_time);
      for (const json& p : in.at("pending")) dr.pending_viewpoints.push_back(viewpoints(p));
      if (!in.at("flying").get<bool>()) continue;
      // The sortie the server's end interrupted: the viewpoints from the segment its log
      // reached on (that one's photos may not all be taken), as a sortie of its own from the
      // pad, first (the drone went back to its pad without the server).
      const std::vector<int> was = viewpoints(in.at("flying_viewpoints"));
      const std::string session = in.at("session").get<std::string>();
      const auto m = flown.find(session);
      if (m != flown.end() && (m->second.record.drone != static_cast<int>(j) ||
                               m->second.record.segments != static_cast<int>(was.size())))
        damaged("sortie " + session + " is not drone " + std::to_string(j) + "'s of " +
                std::to_string(was.size()) + " viewpoints");
      const int done = m == flown.end() ? 0 : m->second.progress.segment;
      const std::vector<int> rest(was.begin() + done, was.end());
      std::ostringstream note;
      note << "resumed after the server's restart: drone " << j << "'s sortie "
           << dr.sorties_started - 1 << " (session " << session << ") had done " << done << " of "
           << was.size() << " viewpoints";
      if (!rest.empty()) {
        dr.pending_viewpoints.push_front(rest);
        note << ", the other " << rest.size() << " fly as a sortie from its pad";
      }
      fleet->notes.push_back(note.str());
      interrupted[j] = 1;
      if (m != flown.end() && !m->second.done) out.to_end.push_back(session);
    }
    out.resume_at = OnGrid(latest, fleet->h);
    planner::FleetPlan left;  // each drone's sorties not flown, as viewpoint lists
    for (size_t j = 0; j < k; ++j) {
      Fleet::Drone& dr = fleet->drones[j];
      planner::DroneRoute& route = left.drones.emplace_back();
      route.pad = dr.pad;
      for (const std::vector<int>& v : dr.pending_viewpoints)
        route.sorties.emplace_back().viewpoints = v;
      dr.last_seen = Clock::now();
      // An interrupted drone landed without its server: a battery swap before it goes on.
      dr.free_at = OnGrid(
          std::max(dr.free_at, out.resume_at) + (interrupted[j] ? o.swap_time_s : 0.0), fleet->h);
      dr.last_time = std::max(dr.last_time, out.resume_at);
      if (dr.lost) fleet->traffic.Remove(static_cast<int>(j));
    }
    std::vector<std::vector<planner::Plan>> plans =
        planner::SortiePlans(*w->world, *plan, left, fleet->drone_radius, fleet->clearance_margin);
    for (size_t j = 0; j < k; ++j) {
      Fleet::Drone& dr = fleet->drones[j];
      if (dr.lost) continue;
      for (planner::Plan& p : plans[j]) dr.pending.push_back(std::move(p));
      fleet->traffic.OnPad(static_cast<int>(j),
                           dr.pending.empty() ? mission::FleetTraffic::kForever : dr.free_at);
    }
    out.fleet = std::move(fleet);
  } catch (const RpcError& e) {
    if (e.code() == v1::DATA_LOSS) throw;
    damaged(e.what());
  } catch (const std::exception& e) {  // the JSON, the plan, re-planning its sorties
    damaged(e.what());
  }
  return out;
}

void ServiceState::RegisterFleetService(Dispatcher* d) {
  d->Register<v1::StartFleetRequest, v1::StartFleetReply>(
      "/insp.v1.Mission/StartFleet", [this](const auto& req, auto* reply, CallContext& c) {
        const int k = req.drones();
        planner::FleetOptions o =
            FleetOptionsOf(k, req.battery_min(), req.reserve(), req.swap_time_s());
        const auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
        double margin = 0.5;
        if (req.separation_margin() != 0.0) {
          if (!positive(req.separation_margin()))
            throw RpcError(v1::INVALID_ARGUMENT,
                           "separation_margin must be finite and > 0 m (0: the default 0.5)");
          margin = req.separation_margin();
        }
        if (req.pads_size() != 0 && req.pads_size() != k)
          throw RpcError(v1::INVALID_ARGUMENT, std::to_string(req.pads_size()) + " pads for " +
                                                   std::to_string(k) + " drones (one each)");
        for (int p = 0; p < req.pads_size(); ++p)
          Guard(
              [&] { o.pads.push_back(wire::FromProto(req.pads(p), "pad " + std::to_string(p))); });
        std::string why;
        if (!o.IsValid(&why)) throw RpcError(v1::INVALID_ARGUMENT, "fleet options: " + why);
        const uint64_t world_id =
            req.plan_id() != 0 ? WorldOfPlan(c.client, req.plan_id()) : req.world_id();
        if (req.world_id() != 0 && req.world_id() != world_id)
          throw RpcError(v1::INVALID_ARGUMENT, "plan " + std::to_string(req.plan_id()) +
                                                   " is of world " + std::to_string(world_id) +
                                                   ", not world " + std::to_string(req.world_id()));
        std::shared_ptr<void> pin;
        const auto w = WorldFor(c.client, world_id, false, &pin);
        const auto plan = PlanFor(w, req.plan_id());
        mission::ExecutiveOptions x;  // the sorties fly as planned (mission_service.cc)
        if (!plan->options_json.empty())
          Guard([&] { x.planner = planner::PlannerOptionsFromJson(plan->options_json); });
        planner::FleetPlan planned;
        std::vector<std::vector<planner::Plan>> sorties;
        Guard([&] {
          planned = planner::PlanFleet(*w->world, *plan, o, x.planner.drone_radius,
                                       x.planner.clearance_margin);
          sorties = planner::SortiePlans(*w->world, *plan, planned, x.planner.drone_radius,
                                         x.planner.clearance_margin);
        });
        std::vector<geometry::Vec3> pads;
        for (const planner::DroneRoute& r : planned.drones) pads.push_back(r.pad);
        auto fleet = std::make_shared<Fleet>(pads, x.mpc.params.h, x.mpc.horizon);
        fleet->id = NewFleetId();
        fleet->owner = c.client;
        fleet->world = w;
        fleet->plan = plan;
        fleet->options = o;
        fleet->options.pads = pads;
        fleet->separation_margin = margin;
        fleet->fleet_json = planner::FleetToJson(planned);
        fleet->record.id = fleet->id;
        fleet->record.client = ValidUtf8(c.client);
        fleet->record.world_hash = mission::WorldHash(*w->world->mesh, w->world->obstacles);
        fleet->record.plan_json = planner::PlanToJson(*plan);
        fleet->record.plan_hash = mission::ContentHash(fleet->record.plan_json);
        fleet->record.started_unix =
            std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
                .count();
        FlyFleetAs(x, fleet.get());
        const size_t n = static_cast<size_t>(w->world->mesh->num_triangles());
        fleet->covered.assign(n, 0);
        fleet->infeasible.assign(n, 0);
        fleet->drones.resize(static_cast<size_t>(k));
        for (size_t j = 0; j < static_cast<size_t>(k); ++j) {
          Fleet::Drone& dr = fleet->drones[j];
          dr.pad = pads[j];
          dr.last_seen = Clock::now();
          dr.planned_duration_s = planned.drones[j].duration_s;
          dr.planned_energy = planned.drones[j].energy_fraction;
          for (size_t s = 0; s < sorties[j].size(); ++s) {
            dr.pending.push_back(std::move(sorties[j][s]));
            dr.pending_viewpoints.push_back(planned.drones[j].sorties[s].viewpoints);
          }
          // A drone with nothing to fly stands on its pad for good; the others wait at time 0
          // for the first Step of each.
          fleet->traffic.OnPad(static_cast<int>(j),
                               dr.pending.empty() ? mission::FleetTraffic::kForever : 0.0);
        }
        // Held first (a full server refuses it before the log knows of it), then recorded:
        // no fleet that could not be recorded, none in the log its client was not told of.
        Keep(fleet);
        try {
          std::lock_guard<std::mutex> lock(fleet->mutex);
          SaveFleet(*fleet);
        } catch (const std::exception& e) {
          Forget(fleet->id);
          throw RpcError(v1::UNAVAILABLE, e.what());
        }
        std::lock_guard<std::mutex> lock(fleet->mutex);
        Answer(*fleet, 0.0, reply);
      });
  d->Register<v1::ResumeFleetRequest, v1::StartFleetReply>(
      "/insp.v1.Mission/ResumeFleet", [this](const auto& req, auto* reply, CallContext& c) {
        const std::string& id = req.fleet();
        if (!log_)
          throw RpcError(v1::FAILED_PRECONDITION,
                         "this server keeps no mission log (mission_log in its config)");
        if (id.empty()) throw RpcError(v1::INVALID_ARGUMENT, "which fleet? (fleet is empty)");
        const auto on_server = [&] {
          std::lock_guard<std::mutex> lock(mutex_);
          const auto it = fleets_.find(id);
          if (it != fleets_.end() && it->second->owner == c.client)
            throw RpcError(v1::FAILED_PRECONDITION,
                           "fleet " + id + " is on this server: nothing to resume");
        };
        on_server();
        std::optional<mission::FleetRecord> logged;
        try {
          logged = log_->Fleet(id);
        } catch (const mission::MissionLogError& e) {
          throw RpcError(v1::DATA_LOSS, e.what());
        }
        if (!logged || logged->client != ValidUtf8(c.client))  // another's is not there to it
          throw RpcError(v1::NOT_FOUND, "fleet '" + ValidUtf8(id) + "' is not in the mission log");
        std::shared_ptr<void> pin;  // not evicted while the fleet is rebuilt
        const auto w = WorldFor(c.client, req.world_id(), false, &pin);
        const std::string hash = mission::WorldHash(*w->world->mesh, w->world->obstacles);
        if (hash != logged->world_hash)
          throw RpcError(v1::FAILED_PRECONDITION,
                         "fleet " + id + " flew on another world (world hash " +
                             logged->world_hash + "); the loaded one is '" +
                             ValidUtf8(w->world->name) + "', world hash " + hash +
                             ": load its scene with the obstacles known as when it started");
        // Rebuilt without a lock (its sorties re-planned), then the log and the server told,
        // one resume at a time: the state first, then the interrupted sorties' ends.
        LoggedFleet rebuilt = FleetFromLog(*logged, c.client, w);
        std::lock_guard<std::mutex> resume_lock(resume_mutex_);
        on_server();  // another resume of it got there first
        try {
          SaveFleet(*rebuilt.fleet);
          for (const std::string& session : rebuilt.to_end)
            log_->End(session, "interrupted: its fleet flies on (Mission/ResumeFleet)");
        } catch (const std::exception& e) {
          throw RpcError(v1::UNAVAILABLE, e.what());
        }
        Keep(rebuilt.fleet);
        std::lock_guard<std::mutex> lock(rebuilt.fleet->mutex);
        Answer(*rebuilt.fleet, rebuilt.resume_at, reply);
      });
  d->Register<v1::FleetStatusRequest, v1::FleetStatusReply>(
      "/insp.v1.Mission/FleetStatus", [this](const auto& req, auto* reply, CallContext& c) {
        const std::shared_ptr<Fleet> fleet = FleetFor(c.client, req.fleet());
        std::lock_guard<std::mutex> lock(fleet->mutex);
        for (size_t j = 0; j < fleet->drones.size(); ++j) {
          const Fleet::Drone& dr = fleet->drones[j];
          v1::FleetDroneStatus* out = reply->add_drones();
          out->set_sorties_flown(dr.sorties_started);
          out->set_sorties_left(static_cast<int>(dr.pending.size()));
          out->set_lost(dr.lost);
          out->set_flying(dr.flying);
          out->set_time_s(dr.last_time);
          out->set_viewpoints_taken_over(dr.taken_over);
        }
        reply->set_done(fleet->Done());
        std::vector<double> areas(fleet->covered.size());
        for (size_t t = 0; t < areas.size(); ++t)
          areas[t] = fleet->world->world->mesh->triangle(static_cast<int>(t)).area;
        const mission::FleetCoverage coverage =
            mission::CoverageOf(areas, fleet->plan->m_gp, fleet->covered, fleet->infeasible);
        reply->set_coverage_gp_pct(coverage.gp_pct);
        reply->set_coverage_feasible_pct(coverage.feasible_pct);
        const double separation = fleet->MinSeparation();
        reply->set_has_min_separation(std::isfinite(separation));
        reply->set_min_separation_m(std::isfinite(separation) ? separation : 0.0);
        for (size_t t = 0; t < fleet->covered.size(); ++t) {
          if (fleet->covered[t])
            reply->add_covered(static_cast<int>(t));
          else if (fleet->infeasible[t])
            reply->add_infeasible(static_cast<int>(t));
        }
        reply->set_lost_viewpoints(fleet->lost_viewpoints);
        std::string notes;
        for (const std::string& line : fleet->notes) notes += ValidUtf8(line) + "\n";
        reply->set_notes(notes);
      });
}

}  // namespace insp::service
