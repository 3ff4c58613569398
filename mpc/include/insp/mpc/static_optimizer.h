// The thesis' "off-line" optimisation (Algorithm 2, line 2; §6-2-2): the camera position that
// minimises the cost J of a segment — information cost (5-37) + obstacle potential (4-25) +
// mesh potential (4-27) — subject to the same hard constraints as the MPC (the drone sphere
// outside every known, conservatively inflated ellipsoid and at least r_drone from the mesh,
// inside the workspace). J has many local minima; as in the thesis, the best point found is
// perturbed with seeded noise and re-optimised until it fails to improve a given number of
// times in a row. Solved with Ipopt (exact gradient and Hessian).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "insp/geometry/ellipsoid.h"
#include "insp/geometry/mesh_index.h"
#include "insp/geometry/types.h"
#include "insp/mpc/information_cost.h"
#include "insp/mpc/parameters.h"

namespace insp::mpc {

struct StaticOptions {
  MpcParameters params;
  geometry::Box workspace;    // empty = unbounded
  int stall_limit = 10;       // stop after this many perturbed restarts without improvement
  double noise_m = 0.5;       // standard deviation of the restart perturbation per axis
  unsigned seed = 1;          // of the perturbations (deterministic)
  int max_iterations = 500;   // Ipopt iterations per local solve
  double improvement = 1e-6;  // relative decrease of J that counts as an improvement

  bool IsValid(std::string* why) const;
};

struct StaticResult {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  double cost = 0.0;
  bool feasible = false;  // every hard constraint holds at `position`
  int local_solves = 0;
  int ipopt_iterations = 0;
};

/// Throws std::invalid_argument for bad options, a non-finite start or a bad obstacle.
StaticResult OptimiseViewpoint(const InformationCost& information, const geometry::MeshIndex* mesh,
                               const std::vector<geometry::Ellipsoid>& obstacles,
                               const Eigen::Vector3d& start, const StaticOptions& options);

}  // namespace insp::mpc
