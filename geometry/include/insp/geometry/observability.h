// Observability of a triangle from a camera position (§1-3-2, §4-3): the space from which a
// triangle is seen is bounded by eight planes, two for distance (4-2) and six for the
// incidence angle (4-3)…(4-7); occlusion by an ellipsoid uses horizon culling (4-13), (4-17)
// in the obstacle's unit-sphere space.
#pragma once

#include <array>
#include <string>

#include "insp/geometry/ellipsoid.h"
#include "insp/geometry/mesh.h"

namespace insp::geometry {

struct ObservabilityOptions {
  double d_min = 1.0;                          // m, minimum height above the triangle's plane
  double d_max = 6.0;                          // m, maximum height
  double max_incidence = 60.0 * M_PI / 180.0;  // rad, δ

  bool IsValid(std::string* why) const;
};

/// The eight half-spaces N_j · P > offset_j whose intersection is the observable space.
/// Order: d_min (4-2), d_max (4-2), then per edge AB, BC, CA the plane through the edge
/// (n_{A,AB−}) and the plane through the opposite vertex (n_{C,AB+}) of (4-7).
struct ObservabilityPlanes {
  std::array<Vec3, 8> normal;
  std::array<double, 8> offset;

  /// Signed margin of plane j at P (positive = satisfied), metres for unit normals.
  double Margin(int j, const Vec3& p) const {
    return normal[static_cast<size_t>(j)].dot(p) - offset[static_cast<size_t>(j)];
  }
  /// Smallest margin over the eight planes; > 0 when P observes the triangle.
  double MinMargin(const Vec3& p) const;
  bool Contains(const Vec3& p) const { return MinMargin(p) > 0.0; }
};

/// Builds the eight planes with Rodrigues' rotation of the normal about each edge (4-3)…(4-6).
ObservabilityPlanes MakeObservabilityPlanes(const Triangle& t, const ObservabilityOptions& o);

/// The thesis' observability test (4-2) + (4-7). The six incidence planes bound the incidence
/// angle in the cross-section of each edge; they are slightly looser than requiring the
/// full 3-D angle to every point of the triangle (see IsObservableStrict).
bool IsObservable(const Triangle& t, const Vec3& p, const ObservabilityOptions& o);

/// Distance as (4-2) and the full 3-D incidence angle ∠(P − t, n) ≤ δ for every point t of
/// the triangle (the worst case is at a vertex). Implies IsObservable.
bool IsObservableStrict(const Triangle& t, const Vec3& p, const ObservabilityOptions& o);

/// Horizon culling (4-13), (4-17): whether the ellipsoid hides `target` from `viewer`.
/// Exact for target and viewer outside the ellipsoid; either one inside counts as occluded.
bool OccludedByEllipsoid(const Vec3& target, const Vec3& viewer, const Ellipsoid& e);

}  // namespace insp::geometry
