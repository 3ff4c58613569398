// Spatial queries on the mesh: CGAL AABB tree (rays, segments, closest point, signed
// distance with angle-weighted pseudo-normals) and an FCL BVH (swept drone sphere).
// Built once; every const method is safe to call from many threads at once.
#pragma once

#include <memory>
#include <optional>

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

class MeshIndex {
 public:
  /// `closed` selects the semantics of distances: for a closed mesh the signed distance is
  /// negative inside; for an open surface, negative on the side opposite to the normals,
  /// and sphere collision uses the unsigned distance. Throws std::invalid_argument for an
  /// empty mesh or one with degenerate triangles.
  MeshIndex(std::shared_ptr<const TriangleMesh> mesh, bool closed);
  ~MeshIndex();
  MeshIndex(const MeshIndex&) = delete;
  MeshIndex& operator=(const MeshIndex&) = delete;

  const TriangleMesh& mesh() const { return *mesh_; }
  bool closed() const { return closed_; }

  /// First triangle hit by the ray origin + s·direction, 0 ≤ s ≤ max_distance (direction
  /// need not be unit; distances are in metres).
  std::optional<RayHit> FirstHit(const Vec3& origin, const Vec3& direction,
                                 double max_distance = kInfinity) const;
  /// True when the closed segment [a, b] touches no triangle.
  bool SegmentClear(const Vec3& a, const Vec3& b) const;

  ClosestPoint Closest(const Vec3& p) const;
  double UnsignedDistance(const Vec3& p) const { return Closest(p).distance; }
  /// Positive outside (the normals' side), negative inside; exact for closed manifold meshes.
  double SignedDistance(const Vec3& p) const;
  /// The same from one query, also returning the closest point (for a distance and its
  /// gradient together).
  double SignedDistance(const Vec3& p, ClosestPoint* closest) const;
  bool Inside(const Vec3& p) const { return SignedDistance(p) < 0.0; }

  /// Clearance of a sphere (centre c, radius r) from the mesh: distance minus r; negative
  /// when it penetrates (or, for a closed mesh, lies inside).
  double SphereClearance(const Vec3& c, double r) const;
  bool SphereCollides(const Vec3& c, double r) const { return SphereClearance(c, r) <= 0.0; }

  /// True when a sphere of radius r moved along [a, b] never touches the mesh (FCL capsule
  /// test; for a closed mesh the start must also be outside).
  bool SweptSphereClear(const Vec3& a, const Vec3& b, double r) const;
  /// Smallest clearance of the swept sphere from the mesh (0 when it touches).
  double SweptSphereClearance(const Vec3& a, const Vec3& b, double r) const;

 private:
  class Impl;
  std::shared_ptr<const TriangleMesh> mesh_;
  bool closed_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace insp::geometry
