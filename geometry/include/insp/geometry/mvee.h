// Minimum-volume enclosing ellipsoid (MVEE, the Löwner–John ellipsoid) of a point set by
// Khachiyan's algorithm with Todd–Yildirim away steps and a Kumar–Yildirim start
// (M. J. Todd, E. A. Yildirim, "On Khachiyan's algorithm for the computation of
// minimum-volume enclosing ellipsoids", Discrete Appl. Math. 155 (2007)).
//
// In the lifted space q_i = [x_i; 1] ∈ R^{d+1}, weights u on the simplex give
// X(u) = Σ u_i q_i q_iᵀ and ω_i(u) = q_iᵀ X(u)⁻¹ q_i; u is optimal for the dual
// (D-optimal design) problem iff max ω_i = d + 1. The ellipsoid is
// E = {x : (x − c)ᵀ A (x − c) ≤ 1}, c = Σ u_i x_i, A = ((Σ u_i x_i x_iᵀ − c cᵀ) d)⁻¹, and
// finally scaled so that every input point lies in it exactly (a tolerance never costs
// containment, only up to a factor (1 + ε) in volume per dimension).
#pragma once

#include <Eigen/Core>
#include <string>

#include "insp/geometry/ellipsoid.h"

namespace insp::geometry {

struct MveeOptions {
  /// ε: stop when max ω_i ≤ (1 + ε)(d + 1) and min over the support ω_i ≥ (1 − ε)(d + 1).
  double tolerance = 1e-3;
  int max_iterations = 10000;

  bool IsValid(std::string* why) const;
};

struct MveeResult {
  enum class Termination {
    kConverged,      // within the tolerance
    kMaxIterations,  // still encloses every point, but may be up to further from minimal
    kDegenerate,     // the points do not span R^d affinely (fewer than d + 1, or coplanar):
                     // no ellipsoid of positive volume is minimal; centre and shape unset
  };
  Termination termination = Termination::kDegenerate;
  Eigen::VectorXd centre;  // c
  Eigen::MatrixXd shape;   // A, symmetric positive definite: (x − c)ᵀ A (x − c) ≤ 1
  int iterations = 0;
  double max_level = 0.0;  // max_i (x_i − c)ᵀ A (x_i − c) after scaling: 1 up to rounding
};

/// The MVEE of the columns of `points` (d × n, any d ≥ 1). Throws std::invalid_argument for an
/// empty set, a non-finite coordinate or invalid options; a degenerate set is a value.
MveeResult MinimumVolumeEnclosingEllipsoid(const Eigen::MatrixXd& points,
                                           const MveeOptions& options = {});

/// A 3-D result as the product's ellipsoid: axes = eigenvectors of A (a proper rotation),
/// radii = 1/√eigenvalue. Throws std::invalid_argument unless d = 3 and not degenerate.
Ellipsoid ToEllipsoid(const MveeResult& mvee);

}  // namespace insp::geometry
