// The information cost of a set of still-unseen triangles (Chapter 5): each triangle's eight
// observability planes (4-2), (4-7) approximated by sigmoids (5-7) with the slopes of §5-3
// ((5-11), (5-12) for height, the height-dependent (5-20) for incidence), plus the occlusion
// penalty (5-36) of every known obstacle, weighted by area (5-37). Minimising it drives the
// camera to where the triangles are observed best. Value, gradient and Hessian in one pass.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "insp/geometry/ellipsoid.h"
#include "insp/geometry/mesh.h"
#include "insp/mpc/parameters.h"

namespace insp::mpc {

/// A scalar function of the position with its first and second derivatives.
struct Evaluation {
  double value = 0.0;
  Eigen::Vector3d gradient = Eigen::Vector3d::Zero();
  Eigen::Matrix3d hessian = Eigen::Matrix3d::Zero();

  Evaluation& operator+=(const Evaluation& o) {
    value += o.value;
    gradient += o.gradient;
    hessian += o.hessian;
    return *this;
  }
};

class InformationCost {
 public:
  /// Throws std::invalid_argument for invalid parameters, a degenerate triangle or a bad obstacle.
  InformationCost(const std::vector<geometry::Triangle>& triangles,
                  const std::vector<geometry::Ellipsoid>& obstacles, const MpcParameters& params);

  /// w_I Σ_i s_i(P) of (5-37). Finite and smooth everywhere (SPEC §7 guards).
  Evaluation Evaluate(const Eigen::Vector3d& p) const;
  /// The value of Evaluate alone (for line-search trial points).
  double Value(const Eigen::Vector3d& p) const;
  /// Only the occlusion part, Σ_i A_i Σ_q s_occl (5-36), for inspection and tests.
  Evaluation Occlusion(const Eigen::Vector3d& p) const;

  int num_triangles() const { return static_cast<int>(terms_.size()); }
  /// What it was built from (a solver host process builds the same cost from these).
  const std::vector<geometry::Triangle>& triangles() const { return triangles_; }
  const std::vector<geometry::Ellipsoid>& source_obstacles() const { return source_obstacles_; }
  const MpcParameters& params() const { return params_; }

 private:
  struct Plane {
    Eigen::Vector3d normal;
    double offset;    // margin = normal·P − offset (> 0 satisfied)
    double fraction;  // c of (5-20)/(5-22): 2/3 (plane through the opposite vertex) or 1/3
    double width;     // L: the triangle's height over this plane's edge
  };
  struct Term {
    double area;
    Eigen::Vector3d normal, a, centroid;
    Plane height_min, height_max;
    std::array<Plane, 6> incidence;
  };
  struct Obstacle {
    Eigen::Matrix3d to_unit;  // M = diag(1/r) Rᵀ
    Eigen::Vector3d centre;
    double slope;  // η in unit space
  };
  template <bool kDerivatives>
  Evaluation Sum(const Eigen::Vector3d& p) const;
  /// Adds w_I Σ_i A_i (height and incidence sigmoids) over triangles [begin, end) to *out.
  template <bool kDerivatives>
  void AddSurface(const Eigen::Vector3d& p, size_t begin, size_t end, Evaluation* out) const;
  /// Adds scale · Σ_i A_i Σ_q s_occl,i,q(P) over triangles [begin, end) to *out.
  template <bool kDerivatives>
  void AddOcclusion(const Eigen::Vector3d& p, double scale, size_t begin, size_t end,
                    Evaluation* out) const;

  MpcParameters params_;
  std::vector<geometry::Triangle> triangles_;
  std::vector<geometry::Ellipsoid> source_obstacles_;
  std::vector<Term> terms_;
  std::vector<Obstacle> obstacles_;
  // T_i O_c in obstacle q's unit space (O_c at the origin), at [q · triangles + i]: it depends
  // on the triangle and the obstacle only.
  std::vector<Eigen::Vector3d> centroid_to_obstacle_;
  double eta_min_, eta_max_;  // (5-11), (5-12)
};

}  // namespace insp::mpc
