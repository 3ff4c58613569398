#include "insp/mission/fleet_run.h"

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <exception>
#include <limits>
#include <mutex>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <thread>

#include "insp/mission/executive.h"
#include "insp/mission/flight.h"
#include "insp/mission/simulator.h"

namespace insp::mission {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The fleet's shared clock and what each drone last said about itself. A drone steps the
// period at time t only once no other drone is still before t − h/2, so all fly in step; the
// drone furthest behind never waits, so none waits for ever. A drone between sorties is ahead
// (at the end of its swap) and stands on its pad; a drone done with all of them stands there
// at time +∞.
class Traffic {
 public:
  Traffic(std::vector<Vec3> pads, double h, int horizon)
      : pads_(std::move(pads)), h_(h), horizon_(horizon), drones_(pads_.size()) {}

  // Drone d is on its pad until `until` (a swap, or kInf when done).
  void OnPad(size_t d, double until) {
    std::lock_guard<std::mutex> lock(mutex_);
    drones_[d].time = until;
    drones_[d].flying = false;
    drones_[d].recent.clear();
    changed_.notify_all();
  }

  // Waits for the others to reach time t (those before d in the priority to have flown it),
  // then the moving spheres drone d keeps clear of: the flying drones before it (their
  // predictions from t) and every drone on its pad.
  std::vector<mpc::MovingSphere> Before(size_t d, double t, double radius) {
    std::unique_lock<std::mutex> lock(mutex_);
    drones_[d].time = t;  // d has reached t
    changed_.notify_all();
    // Everyone has reached t, and the flying drones before d have flown it: d sees their
    // predictions from t, whatever the threads' timing (the same run gives the same flight).
    changed_.wait(lock, [&] {
      for (size_t j = 0; j < drones_.size(); ++j) {
        if (j == d) continue;
        if (drones_[j].time < t - 0.5 * h_) return false;
        if (j < d && drones_[j].flying && drones_[j].predicted_at < t - 0.5 * h_) return false;
      }
      return true;
    });
    std::vector<mpc::MovingSphere> out;
    for (size_t j = 0; j < drones_.size(); ++j) {
      if (j == d) continue;
      const Drone& o = drones_[j];
      mpc::MovingSphere s;
      s.radius = radius;
      if (!o.flying) {
        s.centres.assign(static_cast<size_t>(horizon_ + 1), pads_[j]);
      } else if (j < d && o.predicted.empty()) {  // no solve of its own yet: where it is
        s.centres.assign(static_cast<size_t>(horizon_ + 1), o.recent.back().second);
      } else if (j < d) {
        const int last = static_cast<int>(o.predicted.size()) - 1;
        for (int k = 0; k <= horizon_; ++k) {
          const int i = std::clamp(
              static_cast<int>(std::lround((t + k * h_ - o.predicted_at) / h_)), 0, last);
          s.centres.push_back(o.predicted[static_cast<size_t>(i)].head<3>());
        }
      } else {
        continue;  // after d in the priority: it yields to d
      }
      out.push_back(std::move(s));
    }
    return out;
  }

  // Drone d at time t is at `state`, predicting `predicted` from there: recorded, and its
  // distance to every other drone at the same time (or on its pad) taken into the minimum.
  void Flew(size_t d, double t, const mpc::State& state, std::vector<mpc::State> predicted) {
    std::lock_guard<std::mutex> lock(mutex_);
    Drone& me = drones_[d];
    const Vec3 p = state.head<3>();
    for (size_t j = 0; j < drones_.size(); ++j) {
      if (j == d) continue;
      const Drone& o = drones_[j];
      if (!o.flying) {
        if (o.time >= t - 0.5 * h_)
          min_separation_ = std::min(min_separation_, (p - pads_[j]).norm());
        continue;
      }
      for (const auto& [time, q] : o.recent)
        if (std::abs(time - t) < 0.25 * h_)
          min_separation_ = std::min(min_separation_, (p - q).norm());
    }
    me.flying = true;
    me.predicted_at = t;
    me.predicted = std::move(predicted);
    me.recent.emplace_back(t, p);
    while (me.recent.size() > 4) me.recent.pop_front();
    changed_.notify_all();
  }

  double min_separation() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return min_separation_;
  }

 private:
  struct Drone {
    double time = 0.0;  // reached: stepping it, or past it
    bool flying = false;
    double predicted_at = 0.0;
    std::vector<mpc::State> predicted;
    std::deque<std::pair<double, Vec3>> recent;
  };
  std::vector<Vec3> pads_;
  double h_;
  int horizon_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<Drone> drones_;
  double min_separation_ = kInf;
};

// A drone's link to its executive that first takes its turn on the fleet's clock and learns
// where the drones before it are going.
class FleetLink : public ControlLink {
 public:
  FleetLink(Executive* executive, Traffic* traffic, size_t drone, double radius)
      : executive_(executive),
        local_(executive),
        traffic_(traffic),
        drone_(drone),
        radius_(radius) {}

  DroneCommand Step(const DroneReport& report) override {
    executive_->SetMovingSpheres(traffic_->Before(drone_, report.time_s, radius_));
    DroneCommand command = local_.Step(report);
    traffic_->Flew(drone_, report.time_s, report.state, executive_->predicted_states());
    return command;
  }

 private:
  Executive* executive_;
  LocalLink local_;
  Traffic* traffic_;
  size_t drone_;
  double radius_;
};

struct DroneResult {
  FleetDroneReport report;
  std::vector<char> covered;
  std::vector<int> infeasible;
};

}  // namespace

bool FleetRunOptions::IsValid(std::string* why) const {
  if (!run.IsValid(why)) return false;
  if (run.resume) {  // every sortie starts at its pad: a resume point would be ignored
    if (why != nullptr)
      *why = "resume is not supported for a fleet (each sortie starts at its pad)";
    return false;
  }
  if (!(std::isfinite(separation_margin) && separation_margin >= 0.0)) {
    if (why != nullptr) *why = "separation_margin must be finite and >= 0";
    return false;
  }
  if (!(std::isfinite(swap_time_s) && swap_time_s >= 0.0)) {
    if (why != nullptr) *why = "swap_time_s must be finite and >= 0";
    return false;
  }
  return true;
}

FleetReport RunSimulatedFleet(std::shared_ptr<const geometry::World> truth,
                              const geometry::World& model, const planner::Plan& plan,
                              const planner::FleetPlan& fleet,
                              const std::vector<std::vector<planner::Plan>>& sortie_plans,
                              const FleetRunOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("fleet run options: " + why);
  const size_t k = fleet.drones.size();
  if (sortie_plans.size() != k)
    throw std::invalid_argument("fleet run: sortie plans for " +
                                std::to_string(sortie_plans.size()) + " drones, the fleet has " +
                                std::to_string(k));
  std::vector<Vec3> pads;
  for (size_t d = 0; d < k; ++d) {
    if (sortie_plans[d].size() != fleet.drones[d].sorties.size())
      throw std::invalid_argument("fleet run: drone " + std::to_string(d) + " has " +
                                  std::to_string(fleet.drones[d].sorties.size()) + " sorties, " +
                                  std::to_string(sortie_plans[d].size()) + " plans");
    pads.push_back(fleet.drones[d].pad);
  }
  // Each simulated drone solves on a computer of its own: waiting for another's solve in this
  // process is not its time.
  mission::RunOptions run = options.run;
  run.executive.mpc.exclude_lock_wait = true;
  const mpc::MpcParameters& params = run.executive.mpc.params;
  const double h = params.h;
  Traffic traffic(pads, h, run.executive.mpc.horizon);
  constexpr double kTrackingBuffer = 0.05;  // m: the flown path is not exactly the predicted one
  const double radius = params.drone_radius + options.separation_margin + kTrackingBuffer;
  const FlightOptions flight = FlightOptionsFor(run);

  std::vector<DroneResult> results(k);
  std::vector<std::exception_ptr> errors(k);
  auto fly_drone = [&](size_t d) {
    try {
      double t = 0.0;
      DroneResult& out = results[d];
      out.covered.assign(static_cast<size_t>(model.mesh->num_triangles()), 0);
      for (size_t s = 0; s < sortie_plans[d].size(); ++s) {
        if (s > 0) {  // land, swap the battery, take off again — on the fleet's period grid
          t = h * std::ceil((t + options.swap_time_s) / h - 1e-9);
          traffic.OnPad(d, t);
        }
        const planner::Plan& sortie = sortie_plans[d][s];
        ExecutiveOptions sortie_options = run.executive;
        sortie_options.time_budget_s = t + run.executive.time_budget_s;  // each sortie's own
        Executive executive(model, sortie, sortie_options);
        mpc::State x0 = mpc::State::Zero();
        x0.head<3>() = sortie.home;
        Simulator sim(truth, x0, run.simulator, t);
        FleetLink link(&executive, &traffic, d, radius);
        MissionReport report;
        report.scene = sortie.scene;
        report.method = ToString(run.executive.method);
        report.segments = static_cast<int>(sortie.viewpoints.size());
        Fly(sim, link, flight, &report);
        AddExecutiveMetrics(executive, &report);
        out.report.sortie_flight_s.push_back(sim.time() - t);
        t = sim.time();
        for (size_t i = 0; i < out.covered.size(); ++i)
          out.covered[i] = static_cast<char>(out.covered[i] | executive.covered()[i]);
        for (const InfeasibleTriangle& f : executive.infeasible())
          out.infeasible.push_back(f.triangle);
        out.report.photos += report.photos;
        out.report.sorties.push_back(std::move(report));
      }
      out.report.duration_s = t;
      out.report.energy_fraction = fleet.drones[d].energy_fraction;
    } catch (...) {
      errors[d] = std::current_exception();
    }
    traffic.OnPad(d, kInf);  // done (or failed): on its pad for good
  };
  std::vector<std::thread> threads;
  for (size_t d = 0; d < k; ++d) threads.emplace_back(fly_drone, d);
  for (std::thread& t : threads) t.join();
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);

  FleetReport r;
  r.scene = plan.scene;
  r.drones = static_cast<int>(k);
  r.min_separation_m = traffic.min_separation();
  std::vector<char> covered(static_cast<size_t>(model.mesh->num_triangles()), 0);
  std::vector<char> infeasible(covered.size(), 0);
  bool all_complete = true;
  for (DroneResult& res : results) {
    for (size_t i = 0; i < covered.size(); ++i)
      covered[i] = static_cast<char>(covered[i] | res.covered[i]);
    for (int t : res.infeasible) infeasible[static_cast<size_t>(t)] = 1;
    for (const MissionReport& s : res.report.sorties) {
      r.collisions += s.collisions;
      all_complete = all_complete && s.end == "complete";
      ++r.sorties;
    }
    r.fleet_duration_s = std::max(r.fleet_duration_s, res.report.duration_s);
    r.per_drone.push_back(std::move(res.report));
  }
  double area = 0.0, seen = 0.0, feasible_area = 0.0, feasible_seen = 0.0;
  for (int t : plan.m_gp) {
    const double a = model.mesh->triangle(t).area;
    const bool c = covered[static_cast<size_t>(t)] != 0;
    area += a;
    seen += c ? a : 0.0;
    if (c || !infeasible[static_cast<size_t>(t)]) feasible_area += a, feasible_seen += c ? a : 0.0;
  }
  r.coverage_gp_pct = area > 0.0 ? 100.0 * seen / area : 100.0;
  r.coverage_feasible_pct = feasible_area > 0.0 ? 100.0 * feasible_seen / feasible_area : 100.0;
  r.complete = all_complete && r.coverage_feasible_pct >= 100.0 - 1e-9;
  return r;
}

std::string FleetReportToJson(const FleetReport& r) {
  using nlohmann::json;
  json drones = json::array();
  for (const FleetDroneReport& d : r.per_drone) {
    json sorties = json::array();
    for (const MissionReport& s : d.sorties) {
      json j = json::parse(ReportToJson(s));
      j.erase("timeline");
      j.erase("events");
      j.erase("solve_us");
      sorties.push_back(std::move(j));
    }
    drones.push_back({{"duration_s", d.duration_s},
                      {"sortie_flight_s", d.sortie_flight_s},
                      {"photos", d.photos},
                      {"energy_fraction", d.energy_fraction},
                      {"sorties", std::move(sorties)}});
  }
  return json{{"scene", r.scene},
              {"drones", r.drones},
              {"sorties", r.sorties},
              {"fleet_duration_s", r.fleet_duration_s},
              {"min_separation_m",  // null: one drone, no pair
               std::isfinite(r.min_separation_m) ? json(r.min_separation_m) : json(nullptr)},
              {"collisions", r.collisions},
              {"complete", r.complete},
              {"coverage_gp_pct", r.coverage_gp_pct},
              {"coverage_feasible_pct", r.coverage_feasible_pct},
              {"per_drone", std::move(drones)}}
      .dump(2);
}

}  // namespace insp::mission
