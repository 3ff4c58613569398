// Fast occlusion queries on a triangle mesh (Embree), for the planner's support evaluation:
// the same visibility predicate as coverage.h's TriangleVisible, computed with single-precision
// rays through Embree's BVH instead of CGAL's exact AABB tree, about an order of magnitude
// faster. CGAL stays the reference (coverage.h, the mission's photo truth); the two agree up to
// the tolerance below (tests/ray_caster_test compares them on the built-in scenes).
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "insp/geometry/ellipsoid.h"
#include "insp/geometry/mesh.h"

namespace insp::geometry {

class RayCaster {
 public:
  /// Builds the BVH of `mesh` (kept by reference: it must outlive the caster). Vertices are
  /// stored relative to the mesh's bounding-box centre, so that single precision keeps about
  /// a micrometre on a 30 m structure wherever it stands.
  explicit RayCaster(const TriangleMesh& mesh);
  ~RayCaster();
  RayCaster(const RayCaster&) = delete;
  RayCaster& operator=(const RayCaster&) = delete;

  /// A hit on the target triangle itself never occludes its point; a hit on another triangle
  /// within this fraction of the sight line's length before the point does not either (a
  /// surface touching the target; CGAL's exact test uses 1e-9, single precision needs more).
  /// An occluder within kTargetTolerance × distance in front of the target (0.1 mm at 10 m)
  /// is where the two may differ, as are sight lines grazing an edge of the mesh.
  static constexpr double kTargetTolerance = 1e-5;

  /// True when the segment viewer → point crosses no triangle of the mesh other than
  /// `target` (−1: none) before the point (up to the tolerance). Thread-safe.
  bool PointVisible(const Vec3& point, const Vec3& viewer, int target = -1) const;
  /// The same, hits within `slack_m` before the point not counted either (a scanned point lies
  /// near, not on, the surface reconstructed through its cloud).
  bool PointVisibleWithSlack(const Vec3& point, const Vec3& viewer, double slack_m) const;

  /// TriangleVisible of coverage.h (its centroid and its vertices pulled `pull` of the way
  /// to it all visible, no obstacle on the way), for the triangles `ids` of the mesh seen from
  /// `viewer`: visible[i] for ids[i]. The sight lines from one viewer are cast as one coherent
  /// stream. Thread-safe.
  void TrianglesVisible(std::span<const Ellipsoid> obstacles, std::span<const int> ids,
                        const Vec3& viewer, double pull, std::vector<uint8_t>* visible) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace insp::geometry
