// A fleet's shared clock and what each drone last said about itself (issue 17), the one rule of
// deconfliction every way a fleet flies uses: in process (RunSimulatedFleet, a thread per
// drone) and through inspectord (a session per sortie, Steps served on worker threads).
//
// A drone steps the period at time t only once no other drone is still before t − h/2, and the
// flying drones before it in the fixed priority (drone 0 first) have flown t: then it sees
// their predictions from t, whatever the threads' or the clients' timing, and the same run
// gives the same flight. The drone furthest behind never waits, so none waits for ever (a
// drone that stops stepping altogether is Removed, e.g. declared lost by the server). A drone
// between sorties is ahead (at the end of its swap) and stands on its pad; a drone done with
// all of them stands there at time +∞. All methods are thread-safe.
#pragma once

#include <chrono>
#include <condition_variable>
#include <deque>
#include <limits>
#include <mutex>
#include <vector>

#include "insp/geometry/types.h"
#include "insp/mpc/controller.h"
#include "insp/mpc/dynamics.h"

namespace insp::mission {

using geometry::Vec3;

class FleetTraffic {
 public:
  static constexpr double kForever = std::numeric_limits<double>::infinity();

  /// `pads`: one per drone; `h`: the control period; `horizon`: the MPC's stages (each moving
  /// sphere has horizon + 1 centres).
  FleetTraffic(std::vector<Vec3> pads, double h, int horizon);

  int drones() const { return static_cast<int>(drones_.size()); }

  /// Drone d stands on its pad until `until` (a swap, a sortie not yet started, or kForever).
  void OnPad(int d, double until);
  /// Drone d is gone (lost): never waited for again and kept clear of by no one — nothing is
  /// known of where it is. OnPad brings it back.
  void Remove(int d);

  /// Drone d has reached time t. Waits up to `wait` (blocking; use a long one in process, a
  /// short one on a server's worker thread) for its turn — every other drone at t, the flying
  /// drones before it in the priority having flown t — and then returns true with the moving
  /// spheres of radius `radius` it keeps clear of: the flying drones before it (their
  /// predictions from t, re-indexed by their step time to d's stages) and every drone on its
  /// pad. False when its turn did not come within `wait` (`blocking`: who it waits for).
  bool Turn(int d, double t, double radius, std::chrono::duration<double> wait,
            std::vector<mpc::MovingSphere>* spheres, std::vector<int>* blocking = nullptr);

  /// Drone d at time t is at `state`, predicting `predicted` from there (empty: no solve, it
  /// stays where it is): recorded, and its distance to every other drone at the same time (or
  /// on its pad) taken into the minimum.
  void Flew(int d, double t, const mpc::State& state, std::vector<mpc::State> predicted);

  /// Where drone d is for a viewer: its latest reported position and prediction while it flies,
  /// its pad when it stands there (`flying` false, `predicted` empty); nothing known of a
  /// removed one (`known` false).
  struct View {
    bool known = true, flying = false;
    Vec3 position = Vec3::Zero();
    std::vector<Vec3> predicted;
  };
  View Where(int d) const;

  /// The smallest centre distance between two drones seen by Flew (+∞ before any pair).
  double min_separation() const;
  /// The latest time drone d reached (kForever when done; −∞ when removed).
  double time(int d) const;

 private:
  struct Drone {
    double time = 0.0;  // reached: stepping it, or past it
    bool flying = false;
    bool removed = false;
    double predicted_at = 0.0;
    std::vector<mpc::State> predicted;
    std::deque<std::pair<double, Vec3>> recent;
  };
  bool Ready(int d, double t) const;  // (mutex_ held)

  std::vector<Vec3> pads_;
  double h_;
  int horizon_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<Drone> drones_;
  double min_separation_ = kForever;
};

/// The radius of the moving sphere another drone is to a drone's centre: its own radius and
/// the margin kept between two drone spheres, and 5 cm for the tracking error (the flown path is
/// not exactly the predicted one), so that two centres stay 2 r + margin apart.
inline double SeparationSphereRadius(double drone_radius, double separation_margin) {
  constexpr double kTrackingBuffer = 0.05;  // m
  return drone_radius + separation_margin + kTrackingBuffer;
}

/// Coverage of a fleet: the area of `covered` ∩ `m_gp` over the area of M_gp, and over M_gp
/// without the triangles declared infeasible (and not covered), in %. `covered`, `infeasible`:
/// one flag per mesh triangle.
struct FleetCoverage {
  double gp_pct = 0.0, feasible_pct = 0.0;
};
FleetCoverage CoverageOf(const std::vector<double>& triangle_areas, const std::vector<int>& m_gp,
                         const std::vector<char>& covered, const std::vector<char>& infeasible);

}  // namespace insp::mission
