// A fleet on the server (issue 17): k drones sharing one inspection, each flying its sorties as
// sessions of their own, one after the other, all on the fleet's clock (the drones' Step
// times). The server keeps what deconfliction needs — every drone's latest predicted path on
// one clock (mission::FleetTraffic, the rule the in-process fleet flies by) — and what a lost
// drone leaves: the viewpoints it had not photographed yet, re-shared among the others.
#pragma once

#include <chrono>
#include <deque>
#include <limits>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "insp/mission/fleet_traffic.h"
#include "insp/mission/log.h"
#include "insp/planner/fleet.h"
#include "insp/planner/plan.h"

namespace insp::service {

struct LoadedWorld;

struct Fleet {
  Fleet(std::vector<geometry::Vec3> pads, double h, int horizon)
      : traffic(std::move(pads), h, horizon) {}

  // Set when it is made, then read-only.
  std::string id, owner;
  std::shared_ptr<const LoadedWorld> world;
  std::shared_ptr<const planner::Plan> plan;            // the global plan the sorties are cut from
  planner::FleetOptions options;                        // as planned (pads, battery, swap)
  double drone_radius = 0.375, clearance_margin = 0.1;  // the plan's, for re-planned sorties
  double sphere_radius = 0.0;      // of another drone as a moving sphere (SeparationSphereRadius)
  double separation_margin = 0.5;  // beyond 2 r_drone, as asked for (StartFleetRequest)
  double separation_m = 1.25;      // the centre distance kept: 2 r_drone (the MPC's) + margin
  double h = 0.05;
  std::string fleet_json;  // the fleet as planned (planner::FleetToJson)
  // What the mission log keeps of it but its state, made once: its client, world hash, the
  // global plan's JSON and hash, when it started (SaveFleet adds the state).
  mission::FleetRecord record;
  mission::FleetTraffic traffic;  // thread-safe itself

  struct Drone {
    geometry::Vec3 pad = geometry::Vec3::Zero();
    std::deque<planner::Plan> pending;                // its sorties not started, in order
    std::deque<std::vector<int>> pending_viewpoints;  // their viewpoints (the global plan's)
    std::vector<int> flying_viewpoints;               // the sortie flying now
    int segment = 0;      // being flown in it (the executive's, after its last Step)
    bool flying = false;  // a sortie of it is open
    bool lost = false;    // declared lost (no Step for lost_after_s, or stopped)
    int sorties_started = 0, taken_over = 0;
    double planned_duration_s = 0.0, planned_energy = 0.0;  // as the fleet was planned
    double free_at = 0.0;       // the fleet time its next sortie may start (after a swap)
    double sortie_start = 0.0;  // of the sortie flying now
    double last_time = 0.0;     // its last Step's fleet time
    std::chrono::steady_clock::time_point last_seen;  // its last request (wall clock)
    std::string session;                              // of the sortie flying now
  };
  std::mutex mutex;  // everything below (taken before traffic's own lock, never after)
  std::vector<Drone> drones;
  std::vector<char> covered, infeasible;  // per triangle, over every photo of the fleet
  int lost_viewpoints = 0;                // a lost drone's that nobody could take over
  std::vector<std::string> notes;
  std::vector<std::string> sorties;  // every sortie's session, in the order they began
  // The closest two drones came before a resume, and as last saved to the mission log (+inf:
  // none): FleetStatus reports the smaller of it and the traffic's since.
  double separation_before = std::numeric_limits<double>::infinity();
  double separation_saved = std::numeric_limits<double>::infinity();

  /// (mutex held) Declares drone d lost: out of the traffic, its session's Steps refused from
  /// now on, and the viewpoints it had not photographed (the rest of the sortie it flew, its
  /// sorties not started) shared among the drones not lost by planner::PlanFleet from their
  /// pads — new sorties after theirs, from the fleet time it went silent.
  void DeclareLost(int d, const std::string& why);
  /// (mutex held) Every drone done or lost, no sortie left.
  bool Done() const;
  /// (mutex held) The closest two drones came over the whole fleet, +inf when never two.
  double MinSeparation() const;
  /// (mutex held) What the mission log keeps of it (FleetState), as JSON: its options, each
  /// drone's sorties left (viewpoint indices of the global plan), the sortie flying and its
  /// session, the sessions flown, notes and the closest separation.
  std::string StateJson() const;
};

/// A fleet's options from a request (0: the default), INVALID_ARGUMENT naming a bad one:
/// drones in 1 … 16, a finite battery_min > 0, reserve in (0, 1), swap_time_s > 0.
planner::FleetOptions FleetOptionsOf(int drones, double battery_min, double reserve,
                                     double swap_time_s);

}  // namespace insp::service
