// Shared by the MPC tests: small triangle sets from the thesis' experiments and a brute-force
// grid minimiser (the independent reference for the optimum of a cost).
#pragma once

#include <vector>

#include <Eigen/Core>

#include "insp/geometry/mesh.h"
#include "insp/geometry/scenes.h"
#include "insp/mpc/information_cost.h"

namespace insp::mpc::test {

using Eigen::Vector3d;

inline geometry::Triangle MakeTriangle(const Vector3d& a, const Vector3d& b, const Vector3d& c) {
  return geometry::TriangleMesh({a, b, c}, {geometry::Face{0, 1, 2}}).triangle(0);
}

// The 32 triangles of one 5 m face (the top of the thesis' cube): normal +z, centre (0, 0, 5).
inline std::vector<geometry::Triangle> TopFace() {
  const geometry::TriangleMesh cube = geometry::MakeCubeMesh(Vector3d(-2.5, -2.5, 0), 5.0, 4);
  std::vector<geometry::Triangle> face;
  for (const geometry::Triangle& t : cube.triangles()) {
    if (t.normal.z() > 0.99) face.push_back(t);
  }
  return face;
}

// Brute-force minimiser: a coarse grid, then finer grids around the best point.
// `accept` filters the grid points (e.g. to the feasible ones).
template <typename Cost, typename Accept>
Vector3d GridMinimum(const Cost& cost, Vector3d lo, Vector3d hi, Accept accept, int n = 24) {
  Vector3d best = lo;
  for (int level = 0; level < 4; ++level) {
    double best_v = 1e300;
    const Vector3d step = (hi - lo) / n;
    for (int i = 0; i <= n; ++i) {
      for (int j = 0; j <= n; ++j) {
        for (int k = 0; k <= n; ++k) {
          const Vector3d p = lo + Vector3d(i * step.x(), j * step.y(), k * step.z());
          if (!accept(p)) continue;
          const double v = cost(p);
          if (v < best_v) best_v = v, best = p;
        }
      }
    }
    lo = best - 2 * step;
    hi = best + 2 * step;
  }
  return best;
}

// The minimum of an information cost's value over a box.
inline Vector3d GridMinimum(const InformationCost& cost, const Vector3d& lo, const Vector3d& hi) {
  return GridMinimum([&](const Vector3d& p) { return cost.Value(p); }, lo, hi,
                     [](const Vector3d&) { return true; });
}

}  // namespace insp::mpc::test
