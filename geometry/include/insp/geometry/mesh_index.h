// Spatial queries on the mesh: CGAL AABB tree (rays, segments, closest point, signed
// distance with angle-weighted pseudo-normals) and an FCL BVH (swept drone sphere).
// Built once; every const method is safe to call from many threads at once.
#pragma once

#include <memory>
#include <optional>
#include <vector>

#include "insp/geometry/mesh.h"

namespace insp::geometry {

struct RayHit {
  int triangle = -1;
  double distance = 0.0;  // along the unit direction
  Vec3 point = Vec3::Zero();
};

/// The feature of the closest triangle that the closest point lies on. It decides the
/// curvature of the distance d: ∇²d = 0 where a face's interior is nearest,
/// (I − n nᵀ − u uᵀ)/d where an edge (unit direction u) is, (I − n nᵀ)/d where a vertex is
/// (n = ∇d).
enum class ClosestFeature { kFace, kEdge, kVertex };

struct ClosestPoint {
  Vec3 point = Vec3::Zero();
  int triangle = -1;
  double distance = 0.0;  // unsigned
  ClosestFeature feature = ClosestFeature::kFace;
  Vec3 edge_direction = Vec3::Zero();  // unit, along the edge when feature == kEdge
};

/// Whether a triangle is degenerate: zero floating-point area, or corners collinear by CGAL's
/// exact predicate. The area alone lets through needles whose rounded cross product is not zero
/// (corners of very different magnitudes), on which CGAL's ray and segment intersections fail an
/// assertion ("the triangle is assumed to be non flat"; found by fuzz_mesh). Repair drops such
/// faces and MeshIndex refuses them.
bool IsDegenerate(const Triangle& t);

class MeshIndex {
 public:
  /// Splits the mesh into connected components (triangles sharing a vertex) and decides for
  /// each whether it is closed (every edge has exactly two of its triangles). Only the closed
  /// components have an inside: ObstacleDistance, Inside and the sphere queries are negative
  /// or colliding inside a closed component, while an open component (a stray sheet) counts
  /// by its unsigned distance and never makes the rest of the mesh "open". Throws
  /// std::invalid_argument for an empty mesh or one with degenerate triangles.
  explicit MeshIndex(std::shared_ptr<const TriangleMesh> mesh);
  ~MeshIndex();
  MeshIndex(const MeshIndex&) = delete;
  MeshIndex& operator=(const MeshIndex&) = delete;

  const TriangleMesh& mesh() const { return *mesh_; }
  /// Every component is closed.
  bool closed() const { return closed_components_ == components_; }
  int components() const { return components_; }
  int closed_components() const { return closed_components_; }
  /// The component of triangle `t` (0 … components() − 1), and whether it is closed.
  int Component(int t) const { return component_[static_cast<size_t>(t)]; }
  bool ComponentClosed(int c) const { return component_closed_[static_cast<size_t>(c)]; }

  /// First triangle hit by the ray origin + s·direction, 0 ≤ s ≤ max_distance (direction
  /// need not be unit; distances are in metres).
  std::optional<RayHit> FirstHit(const Vec3& origin, const Vec3& direction,
                                 double max_distance = kInfinity) const;
  /// True when the closed segment [a, b] touches no triangle.
  bool SegmentClear(const Vec3& a, const Vec3& b) const;

  ClosestPoint Closest(const Vec3& p) const;
  double UnsignedDistance(const Vec3& p) const { return Closest(p).distance; }
  /// Signed by the pseudo-normal of the nearest feature, whatever its component: positive on
  /// the normals' side, negative on the other (inside, for a closed manifold component, where
  /// it is exact; behind, for an open one). The side a surface is seen from.
  double SignedDistance(const Vec3& p) const;
  /// The same from one query, also returning the closest point (for a distance and its
  /// gradient together).
  double SignedDistance(const Vec3& p, ClosestPoint* closest) const;

  /// Distance from the mesh as a solid obstacle: the smaller of the signed distance to the
  /// closed components (negative inside one of them) and the unsigned distance to the open
  /// ones. `closest` (if given) is the closest point of the term that decided it, so
  /// |result| = closest->distance.
  double ObstacleDistance(const Vec3& p, ClosestPoint* closest = nullptr) const;
  /// Inside a closed component.
  bool Inside(const Vec3& p) const { return ObstacleDistance(p) < 0.0; }

  /// Clearance of a sphere (centre c, radius r) from the mesh: ObstacleDistance minus r;
  /// negative when it penetrates or lies inside a closed component.
  double SphereClearance(const Vec3& c, double r) const;
  bool SphereCollides(const Vec3& c, double r) const { return SphereClearance(c, r) <= 0.0; }

  /// True when a sphere of radius r moved along [a, b] never touches the mesh (FCL capsule
  /// test; the ends must also be outside every closed component).
  bool SweptSphereClear(const Vec3& a, const Vec3& b, double r) const;
  /// SweptSphereClear's test of the sweep alone, for ends known clear (SphereCollides false at
  /// both): whether the capsule touches no triangle. Who tests many segments between the same
  /// points (a tour's graph) tests each point once instead of at every segment.
  bool SweepClear(const Vec3& a, const Vec3& b, double r) const;
  /// Smallest clearance of the swept sphere from the mesh (0 when it touches).
  double SweptSphereClearance(const Vec3& a, const Vec3& b, double r) const;

 private:
  class Impl;
  std::shared_ptr<const TriangleMesh> mesh_;
  std::vector<int> component_;          // per triangle
  std::vector<bool> component_closed_;  // per component
  int components_ = 0;
  int closed_components_ = 0;
  std::unique_ptr<Impl> impl_;
};

}  // namespace insp::geometry
