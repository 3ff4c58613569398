#include "insp/mission/fleet_run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "insp/mission/executive.h"
#include "insp/mission/fleet_traffic.h"
#include "insp/mission/flight.h"
#include "insp/mission/simulator.h"

namespace insp::mission {
namespace {

// A drone's link to its executive that first takes its turn on the fleet's clock and learns
// where the drones before it are going.
class FleetLink : public ControlLink {
 public:
  FleetLink(Executive* executive, FleetTraffic* traffic, int drone, double radius)
      : executive_(executive),
        local_(executive),
        traffic_(traffic),
        drone_(drone),
        radius_(radius) {}

  DroneCommand Step(const DroneReport& report) override {
    std::vector<mpc::MovingSphere> spheres;  // waits as long as it takes: the others fly on
    traffic_->Turn(drone_, report.time_s, radius_, std::chrono::hours(24 * 365), &spheres);
    executive_->SetMovingSpheres(std::move(spheres));
    DroneCommand command = local_.Step(report);
    traffic_->Flew(drone_, report.time_s, report.state, executive_->predicted_states());
    return command;
  }

 private:
  Executive* executive_;
  LocalLink local_;
  FleetTraffic* traffic_;
  int drone_;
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
  FleetTraffic traffic(pads, h, run.executive.mpc.horizon);
  const double radius = SeparationSphereRadius(params.drone_radius, options.separation_margin);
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
          traffic.OnPad(static_cast<int>(d), t);
        }
        const planner::Plan& sortie = sortie_plans[d][s];
        ExecutiveOptions sortie_options = run.executive;
        sortie_options.time_budget_s = t + run.executive.time_budget_s;  // each sortie's own
        Executive executive(model, sortie, sortie_options);
        mpc::State x0 = mpc::State::Zero();
        x0.head<3>() = sortie.home;
        Simulator sim(truth, x0, run.simulator, t);
        FleetLink link(&executive, &traffic, static_cast<int>(d), radius);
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
    traffic.OnPad(static_cast<int>(d), FleetTraffic::kForever);  // done (or failed): on its pad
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
  std::vector<double> areas(covered.size());
  for (size_t t = 0; t < areas.size(); ++t)
    areas[t] = model.mesh->triangle(static_cast<int>(t)).area;
  const FleetCoverage coverage = CoverageOf(areas, plan.m_gp, covered, infeasible);
  r.coverage_gp_pct = coverage.gp_pct;
  r.coverage_feasible_pct = coverage.feasible_pct;
  r.complete = all_complete && r.coverage_feasible_pct >= 100.0 - 1e-9;
  return r;
}

}  // namespace insp::mission
