// One conservative ellipsoid around a cluster of voxel centres: the MVEE of the centres,
// thickened where the cluster is flat (a surface seen from one side), inflated by the margin
// that covers the raw returns (the voxel's half-diagonal) and the range noise.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "insp/geometry/ellipsoid.h"
#include "insp/geometry/mvee.h"

namespace insp::perception {

struct ObstacleFitOptions {
  /// No semi-axis of the fitted ellipsoid (before inflation) is shorter than this (m): a flat
  /// patch of returns becomes a slab of this half-thickness.
  double min_radius_m = 0.15;
  /// Added around the MVEE with Ellipsoid::Inflated (a Minkowski sum with a ball), in m.
  double inflation_m = 0.15;
  geometry::MveeOptions mvee;

  bool IsValid(std::string* why) const;
};

struct ObstacleFit {
  geometry::Ellipsoid core;      // encloses the input points (MVEE, radii ≥ min_radius_m)
  geometry::Ellipsoid inflated;  // core ⊕ ball(inflation_m): what the planner should avoid
  geometry::MveeResult::Termination termination = geometry::MveeResult::Termination::kConverged;
  int iterations = 0;
};

/// Throws std::invalid_argument for an empty set, invalid options or a non-finite point. A
/// single point, a segment or a flat patch gives an ellipsoid too (thickened to min_radius_m).
ObstacleFit FitObstacleEllipsoid(const std::vector<geometry::Vec3>& points,
                                 const ObstacleFitOptions& options = {});

}  // namespace insp::perception
