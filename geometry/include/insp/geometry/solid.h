// Solid obstacles (issue 16): the true shape of a stair truck, a tug, a scaffold or a person as a
// closed triangle mesh in the world frame, beside its conservative enclosing ellipsoid — what an
// "oracle" obstacle report hands to the controller, whose models know only ellipsoids (1-4).
// Primitives (box, cylinder) are built here; World keeps the solids and one MeshIndex over
// their union.
#pragma once

#include <string>

#include "insp/geometry/ellipsoid.h"
#include "insp/geometry/mesh.h"

namespace insp::geometry {

/// Where a primitive or a mesh is placed: its local origin at `centre`, its local axes the
/// columns of `rotation` (world = centre + rotation · local).
struct SolidPose {
  Vec3 centre = Vec3::Zero();
  Mat3 rotation = Mat3::Identity();

  Vec3 ToWorld(const Vec3& local) const { return centre + rotation * local; }
  /// This pose applied after `inner` (a part placed in an obstacle's frame).
  SolidPose Compose(const SolidPose& inner) const {
    return {ToWorld(inner.centre), rotation * inner.rotation};
  }
};

/// A box of edge lengths `size` (local x, y, z) centred on the pose: 8 vertices, 12 triangles,
/// outward. Throws std::invalid_argument when a size is not finite and > 0.
TriangleMesh MakeBoxMesh(const Vec3& size, const SolidPose& pose = {});

/// A right prism approximating a cylinder about the local z axis, centred on the pose (its caps
/// at z = ±height/2): `segments` side quads whose vertices lie on the circle of `radius` (so
/// the prism is inside the true cylinder, at most radius·(1 − cos(π/segments)) from it) and
/// fan caps; 4·segments triangles, outward. Throws std::invalid_argument for a radius or
/// height not finite and > 0, or fewer than 3 segments.
TriangleMesh MakeCylinderMesh(double radius, double height, const SolidPose& pose = {},
                              int segments = 24);

/// The vertices of `mesh` moved by the pose (faces unchanged).
TriangleMesh Transformed(const TriangleMesh& mesh, const SolidPose& pose);

struct SolidObstacle {
  std::string name;
  /// Closed (every edge has two faces, each directed edge once) and outward (positive
  /// volume); the union of disjoint closed parts for a composition. Parts must not overlap:
  /// the inside test of MeshIndex takes the nearest surface's side.
  TriangleMesh mesh;
  /// The minimum-volume ellipsoid of the vertices (so of their convex hull, so of the solid),
  /// grown by kEnclosingGrowth so that every vertex lies strictly inside; named as the solid.
  Ellipsoid enclosing;

  /// Unsigned distance from p to the solid's surface, over its triangles one by one (for a
  /// sensor-range test: the drone is usually far from most solids, and a solid has few
  /// triangles; the world's MeshIndex answers the nearest solid only).
  double SurfaceDistance(const Vec3& p) const;
};

/// Radii growth of the enclosing ellipsoid: relative and absolute (m).
inline constexpr double kEnclosingGrowthRelative = 1e-3;
inline constexpr double kEnclosingGrowthAbsolute = 1e-3;

/// Validates `mesh` as a solid and computes its enclosing ellipsoid. Throws
/// std::invalid_argument naming the obstacle: for an empty name, an empty mesh, a
/// degenerate triangle, an edge without exactly two faces (open, or not manifold), a
/// directed edge used twice (inconsistent winding) or a non-positive volume (inside out).
SolidObstacle MakeSolidObstacle(std::string name, TriangleMesh mesh);

}  // namespace insp::geometry
