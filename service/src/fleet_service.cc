// Mission/StartFleet and Mission/FleetStatus, and what a fleet's sessions do in Start and Step
// (issue 17): a drone's next sortie, its turn on the fleet's clock with the moving spheres of
// the drones before it, and a lost drone's viewpoints shared among the others.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <sstream>

#include "fleets.h"
#include "handlers_internal.h"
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
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = fleets_.find(id);
  // Another client's fleet is not there to this one.
  if (it == fleets_.end() || it->second->owner != client)
    throw RpcError(v1::NOT_FOUND, "fleet '" + ValidUtf8(id) + "' not found");
  return it->second;
}

void ServiceState::DeclareLostDrones(Fleet& fleet, const std::vector<int>& drones) {
  const auto now = Clock::now();
  std::vector<std::string> ended;  // the lost drones' sessions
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
      }
    }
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
    }
    LogEnd(*s, "lost");
    {
      std::lock_guard<std::mutex> view_lock(s->view_mutex);
      if (!s->view.done) s->view.end = "lost";
      s->view.done = true;
    }
    std::lock_guard<std::mutex> lock(mutex_);
    stopped_.emplace_front(id, std::move(s));
    if (stopped_.size() > kStoppedKeptOfFleets) stopped_.pop_back();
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
  fleet.traffic.OnPad(drone, start_s);  // there until its first Step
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
  if (!done || me.lost) return;
  // Landed: the battery swap on the pad, then its next sortie (or there for good).
  me.flying = false;
  me.session.clear();
  me.free_at = OnGrid(t + fleet.options.swap_time_s, fleet.h);
  fleet.traffic.OnPad(d, me.pending.empty() ? mission::FleetTraffic::kForever : me.free_at);
}

void ServiceState::FleetSessionStopped(Session& s) {
  Fleet& fleet = *s.fleet;
  std::lock_guard<std::mutex> lock(fleet.mutex);
  Fleet::Drone& me = fleet.drones[static_cast<size_t>(s.drone)];
  // Stopped before the sortie ended: the drone will not fly its viewpoints.
  if (me.flying && me.session == s.id) fleet.DeclareLost(s.drone, "its sortie was stopped");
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
        fleet->drone_radius = x.planner.drone_radius;
        fleet->clearance_margin = x.planner.clearance_margin;
        fleet->sphere_radius = mission::SeparationSphereRadius(x.mpc.params.drone_radius, margin);
        fleet->h = x.mpc.params.h;
        const size_t n = static_cast<size_t>(w->world->mesh->num_triangles());
        fleet->covered.assign(n, 0);
        fleet->infeasible.assign(n, 0);
        fleet->drones.resize(static_cast<size_t>(k));
        for (size_t j = 0; j < static_cast<size_t>(k); ++j) {
          Fleet::Drone& dr = fleet->drones[j];
          dr.pad = pads[j];
          dr.last_seen = Clock::now();
          for (size_t s = 0; s < sorties[j].size(); ++s) {
            dr.pending.push_back(std::move(sorties[j][s]));
            dr.pending_viewpoints.push_back(planned.drones[j].sorties[s].viewpoints);
          }
          // A drone with nothing to fly stands on its pad for good; the others wait at time 0
          // for the first Step of each.
          fleet->traffic.OnPad(static_cast<int>(j),
                               dr.pending.empty() ? mission::FleetTraffic::kForever : 0.0);
          v1::FleetDrone* out = reply->add_drones();
          wire::ToProto(pads[j], out->mutable_pad());
          out->set_sorties(static_cast<int>(sorties[j].size()));
          out->set_duration_s(planned.drones[j].duration_s);
          out->set_energy_fraction(planned.drones[j].energy_fraction);
        }
        {
          std::lock_guard<std::mutex> lock(mutex_);
          // Fleets are kept for FleetStatus after they end; past kFleetsKept the ended ones go
          // (a session of one still holds it).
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
        reply->set_fleet(fleet->id);
        reply->set_period_s(fleet->h);
        reply->set_fleet_json(planner::FleetToJson(planned));
        reply->set_world_id(w->id);
        reply->set_separation_m(2 * x.mpc.params.drone_radius + margin);
        reply->set_lost_after_s(config_.fleet_lost_after_s);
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
        const double separation = fleet->traffic.min_separation();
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
