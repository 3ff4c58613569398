// The MPC (4-30)–(4-34) solved with Ipopt: cost = information cost of the segment's unseen
// triangles (terminal stage or every stage) + obstacle potential (4-25) + mesh potential
// (4-27, from the exact nearest mesh distance) + input cost (6-4) + optional P2P cost (6-6);
// hard constraints at every stage: dynamics, the drone sphere outside every known ellipsoid
// (conservatively inflated) and at least r_drone from the mesh, speed, climb/descent, thrust
// and tilt limits, workspace box. Warm-started from the shifted previous solution (primal and
// dual); a wall-clock budget per solve with a safe fallback command.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "insp/geometry/ellipsoid.h"
#include "insp/geometry/mesh_index.h"
#include "insp/mpc/dynamics.h"
#include "insp/mpc/information_cost.h"
#include "insp/mpc/parameters.h"

namespace insp::mpc {

struct MpcOptions {
  MpcParameters params;
  int horizon = 20;              // N stages of h
  double time_budget_s = 0.045;  // wall clock per solve (under one 50 ms period)
  // The first solve has no previous iterate to start from (a new controller, the drone at
  // rest): it may take longer to converge from hover.
  double cold_time_budget_s = 0.5;
  int max_iterations = 200;
  bool information_all_stages = false;  // false: terminal stage only (the thesis' fix)
  double tolerance = 1e-5;
  // w_v Σ_k ‖v_k‖²: damping that lets a flat information minimum settle (0 = the thesis).
  double velocity_weight = 0.0;
  // Real-time iteration: a warm solve stops at its first iterate with a (scaled) KKT error
  // below this and every constraint within acceptable_violation; the next solve continues
  // from it. 0 disables the early stop (solve to `tolerance`). The clearance constraints are
  // tightened by acceptable_violation (m for the mesh, level units for obstacles), so an
  // accepted iterate still keeps the drone sphere clear.
  double acceptable_tolerance = 5e-3;
  double acceptable_violation = 1e-3;
  // The mesh constraint keeps the drone sphere this much further from the mesh (m): a command
  // applied a latency late and the model's mismatch carry the real drone a few millimetres past
  // a predicted path that rides the constraint (a sensed aircraft-hangar mission touched the
  // aircraft by 5 mm without it).
  double mesh_margin_m = 0.05;
  // Drones simulated together in one process each have a computer of their own: the wait for
  // the process's Ipopt lock (another drone's solve) then counts neither against the budget nor
  // in the solve time (a fleet flown in process). Off: it counts (one server, shared cores).
  bool exclude_lock_wait = false;
  geometry::Box workspace;  // empty = unbounded
  double yaw = 0.0;         // held constant (§6-1)

  bool IsValid(std::string* why) const;
};

/// Another drone (or any moving body) as a sphere along its predicted path: centres[k] is where
/// it is expected at stage k of the next solve (time t + k h, k = 0 … horizon) and `radius` its
/// own radius plus the separation margin. A hard constraint at every stage keeps the drone
/// sphere outside: |p_k − c_k| ≥ r_drone + radius.
struct MovingSphere {
  std::vector<Eigen::Vector3d> centres;
  double radius = 0.0;

  /// std::invalid_argument naming the problem: not horizon + 1 centres, a non-finite centre,
  /// a radius not finite and > 0.
  void Validate(int horizon) const;
};

enum class SolveStatus { kConverged, kAcceptable, kBudgetHit, kInfeasible, kFailed };
const char* ToString(SolveStatus s);

struct MpcSummary {
  SolveStatus status = SolveStatus::kFailed;
  int iterations = 0;
  double solve_time_s = 0.0;
  double cost = 0.0;
  double constraint_violation = 0.0;
  bool fallback = false;  // the command is the shifted previous plan or hover, not this solve
  std::string message;
};

class MpcController {
 public:
  /// `mesh` may be null (no structure). Throws std::invalid_argument for bad options/obstacles.
  MpcController(const MpcOptions& options, std::shared_ptr<const geometry::MeshIndex> mesh,
                std::vector<geometry::Ellipsoid> obstacles);
  ~MpcController();
  MpcController(const MpcController&) = delete;
  MpcController& operator=(const MpcController&) = delete;

  /// The information cost to minimise (null: none).
  void SetInformation(std::shared_ptr<const InformationCost> information);
  /// A P2P target (6-6) with zero velocity (nullopt: none).
  void SetTarget(std::optional<Eigen::Vector3d> target);
  void SetObstacles(std::vector<geometry::Ellipsoid> obstacles);
  /// The moving spheres of the next solves (others' predictions), validated. The same number
  /// as before keeps the problem and its warm start (only the centres move); another number
  /// rebuilds it like SetObstacles.
  void SetMovingSpheres(std::vector<MovingSphere> spheres);

  /// One MPC iteration from the measured state: the input to apply now (F, roll, pitch).
  /// Throws std::invalid_argument for a non-finite state.
  Input Solve(const State& x, MpcSummary* summary = nullptr);
  /// The wall-clock budget of the next warm solve only, instead of time_budget_s (a solver
  /// host gives what is left of the period once the request has waited for it).
  void LimitNextBudget(double seconds);

  /// The predicted states x_0..x_N of the last solve (or fallback).
  const std::vector<State>& predicted_states() const;

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace insp::mpc
