// Ellipsoid obstacles (1-4): centre O_c, radii r_O = [a b c], optional rotation.
#pragma once

#include <string>

#include "insp/geometry/types.h"

namespace insp::geometry {

struct Ellipsoid {
  Vec3 centre = Vec3::Zero();
  Vec3 radii = Vec3::Ones();
  /// Columns are the ellipsoid's axes in the world frame (identity: axis-aligned, as in the
  /// thesis).
  Mat3 rotation = Mat3::Identity();
  std::string name;

  /// Throws std::invalid_argument naming the field when radii are not finite and > 0, the
  /// centre is not finite or the rotation is not orthonormal with determinant +1.
  void Validate() const;
  /// The same solid: centre, radii and rotation equal (the name is a label).
  bool SameShapeAs(const Ellipsoid& o) const {
    return centre == o.centre && radii == o.radii && rotation == o.rotation;
  }

  /// The point in the ellipsoid's unit-sphere space: diag(1/r) R^T (p - O_c) (§4-3-2).
  Vec3 ToUnitSpace(const Vec3& p) const;
  /// ‖ToUnitSpace(p)‖²: below 1 inside, 1 on the surface.
  double Level(const Vec3& p) const { return ToUnitSpace(p).squaredNorm(); }
  bool Contains(const Vec3& p) const { return Level(p) < 1.0; }

  /// Exact Euclidean distance from p to the surface, negative inside.
  double SignedDistance(const Vec3& p) const;
  /// The closest surface point to p.
  Vec3 ClosestPoint(const Vec3& p) const;
  /// Minimum signed distance from the segment [a, b] to the ellipsoid (the signed distance
  /// of a convex set is convex along a segment, so a golden-section search is exact to `tol`).
  double SegmentSignedDistance(const Vec3& a, const Vec3& b, double tol = 1e-9) const;
  /// Whether the closed segment [a, b] meets the solid ellipsoid (analytic, in unit space).
  bool SegmentIntersects(const Vec3& a, const Vec3& b) const;

  /// Axis-aligned bounding box of the (rotated) ellipsoid.
  Box BoundingBox() const;
  /// An ellipsoid with the same centre and axes that contains the Minkowski sum of this one
  /// with a ball of radius `margin` (the drone sphere): a conservative smooth collision
  /// shape. Exact (radii + margin) for a sphere; larger across the short axes otherwise.
  Ellipsoid Inflated(double margin) const;
};

/// Rotation from roll, pitch, yaw (Z-Y-X, radians): R = Rz(yaw) Ry(pitch) Rx(roll).
Mat3 RotationFromRollPitchYaw(double roll, double pitch, double yaw);
/// The inverse: (roll, pitch, yaw) of a proper rotation, pitch in [−π/2, π/2].
Vec3 RollPitchYawFromRotation(const Mat3& rotation);

}  // namespace insp::geometry
