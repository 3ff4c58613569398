// Coverage truth, "a photo from P" (SPEC §5.1): a triangle is covered when it is observable
// from the pose under the camera model and its centroid and its vertices (pulled slightly
// towards the centroid) are seen along rays that hit neither the mesh nor an obstacle: an
// ellipsoid or, where `solids` is given (World::solids_index, the truth), a solid obstacle's
// mesh. The executive's predictions know ellipsoids only and leave `solids` null.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "insp/geometry/camera.h"
#include "insp/geometry/ellipsoid.h"
#include "insp/geometry/mesh_index.h"
#include "insp/geometry/observability.h"

namespace insp::geometry {

enum class CameraModel {
  kWide,     // the thesis: 270° field of view, any direction; observability (4-2), (4-7)
  kFrustum,  // Airviewtour: all vertices inside the frustum, incidence at the centroid ≤ δ
};

struct CoverageOptions {
  CameraModel camera = CameraModel::kWide;
  ObservabilityOptions observability;  // distance limits (wide model) and δ (both models)
  FrustumCamera frustum;
  /// Sample points on a triangle: the centroid and each vertex moved this fraction of the
  /// way towards the centroid, so that rays do not graze the neighbouring triangles. (0, 1).
  double inward_pull = 0.02;

  bool IsValid(std::string* why) const;
};

struct Photo {
  std::vector<int> triangles;  // ascending ids
  double area_m2 = 0.0;
};

/// Whether triangle `id` is covered by a photo from `pose` (see the file comment).
bool IsCovered(const MeshIndex& index, std::span<const Ellipsoid> obstacles, int id,
               const CameraPose& pose, const CoverageOptions& options,
               const MeshIndex* solids = nullptr);

/// Every triangle covered by a photo from `pose`. Throws std::invalid_argument for bad
/// options or a non-finite pose.
Photo TakePhoto(const MeshIndex& index, std::span<const Ellipsoid> obstacles,
                const CameraPose& pose, const CoverageOptions& options,
                const MeshIndex* solids = nullptr);

/// The orientation half of IsCovered: triangle t within the incidence angle and the frustum
/// (or observable, for the wide camera) from `pose`; no occlusion test. IsCovered is InView
/// and TriangleVisible from pose.position, so photos from one position in many orientations
/// can share the visibility.
bool InView(const Triangle& t, const CameraPose& pose, const CoverageOptions& options);

/// Whether the centroid and the vertices of triangle `id` (pulled `pull` of the way towards
/// the centroid) are all seen from `viewer` (the occlusion half of IsCovered).
bool TriangleVisible(const MeshIndex& index, std::span<const Ellipsoid> obstacles, int id,
                     const Vec3& viewer, double pull, const MeshIndex* solids = nullptr);

/// Whether triangle t faces `viewer` within the incidence angle δ at its centroid (the
/// frustum camera's incidence test).
bool WithinIncidence(const Triangle& t, const Vec3& viewer, double max_incidence);

/// Whether `point` on the surface of triangle `id` is seen from `viewer`: no other triangle
/// before it along the ray and no obstacle (ellipsoid or solid) on the segment.
bool PointVisible(const MeshIndex& index, std::span<const Ellipsoid> obstacles, int id,
                  const Vec3& point, const Vec3& viewer, const MeshIndex* solids = nullptr);

}  // namespace insp::geometry
