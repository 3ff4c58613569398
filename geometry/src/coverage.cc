#include "insp/geometry/coverage.h"

#include <cmath>
#include <stdexcept>

namespace insp::geometry {

bool CoverageOptions::IsValid(std::string* why) const {
  if (!observability.IsValid(why)) return false;
  if (camera == CameraModel::kFrustum && !frustum.IsValid(why)) return false;
  if (!(inward_pull > 0.0 && inward_pull < 1.0)) {
    *why = "inward_pull (" + std::to_string(inward_pull) + ") must be in (0, 1)";
    return false;
  }
  return true;
}

bool PointVisible(const MeshIndex& index, std::span<const Ellipsoid> obstacles, int id,
                  const Vec3& point, const Vec3& viewer, const MeshIndex* solids) {
  for (const Ellipsoid& e : obstacles) {
    if (e.SegmentIntersects(viewer, point)) return false;
  }
  // A solid's surface crossing the sight line hides the point (a viewer inside a solid has
  // collided and the segment may cross nothing: no photo is taken from there).
  if (solids != nullptr && !solids->SegmentClear(viewer, point)) return false;
  const Vec3 ray = point - viewer;
  const double length = ray.norm();
  const auto hit = index.FirstHit(viewer, ray, length);
  if (!hit || hit->triangle == id) return true;
  // A hit at the target distance is the target's own plane (a neighbour sharing the point).
  return hit->distance >= length * (1.0 - 1e-9);
}

namespace {

bool Photographable(const Triangle& t, const CameraPose& pose, const CoverageOptions& o,
                    const Frustum* frustum) {
  if (o.camera == CameraModel::kWide) return IsObservable(t, pose.position, o.observability);
  if (!WithinIncidence(t, pose.position, o.observability.max_incidence)) return false;
  return frustum->Contains(t.a) && frustum->Contains(t.b) && frustum->Contains(t.c);
}

}  // namespace

bool InView(const Triangle& t, const CameraPose& pose, const CoverageOptions& options) {
  const Frustum frustum(options.frustum, pose);
  return Photographable(t, pose, options, &frustum);
}

bool WithinIncidence(const Triangle& t, const Vec3& viewer, double max_incidence) {
  const Vec3 to_camera = viewer - t.centroid;
  const double dist = to_camera.norm();
  return dist > 0.0 && to_camera.dot(t.normal) >= dist * std::cos(max_incidence);
}

bool TriangleVisible(const MeshIndex& index, std::span<const Ellipsoid> obstacles, int id,
                     const Vec3& viewer, double pull, const MeshIndex* solids) {
  const Triangle& t = index.mesh().triangle(id);
  const std::array<Vec3, 4> samples = {t.centroid, t.a + pull * (t.centroid - t.a),
                                       t.b + pull * (t.centroid - t.b),
                                       t.c + pull * (t.centroid - t.c)};
  for (const Vec3& q : samples) {
    if (!PointVisible(index, obstacles, id, q, viewer, solids)) return false;
  }
  return true;
}

namespace {

void CheckInputs(const CameraPose& pose, const CoverageOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("coverage options: " + why);
  if (!IsFinite(pose.position) || !std::isfinite(pose.yaw) || !std::isfinite(pose.pitch)) {
    throw std::invalid_argument("camera pose " + ToString(pose.position) + " is not finite");
  }
}

}  // namespace

bool IsCovered(const MeshIndex& index, std::span<const Ellipsoid> obstacles, int id,
               const CameraPose& pose, const CoverageOptions& options, const MeshIndex* solids) {
  CheckInputs(pose, options);
  if (id < 0 || id >= index.mesh().num_triangles()) {
    throw std::invalid_argument("triangle " + std::to_string(id) + " is not in the mesh (" +
                                std::to_string(index.mesh().num_triangles()) + " triangles)");
  }
  const Frustum frustum(options.frustum, pose);
  const Triangle& t = index.mesh().triangle(id);
  return Photographable(t, pose, options, &frustum) &&
         TriangleVisible(index, obstacles, id, pose.position, options.inward_pull, solids);
}

Photo TakePhoto(const MeshIndex& index, std::span<const Ellipsoid> obstacles,
                const CameraPose& pose, const CoverageOptions& options, const MeshIndex* solids) {
  CheckInputs(pose, options);
  const Frustum frustum(options.frustum, pose);
  Photo photo;
  const TriangleMesh& mesh = index.mesh();
  for (int id = 0; id < mesh.num_triangles(); ++id) {
    const Triangle& t = mesh.triangle(id);
    if (!Photographable(t, pose, options, &frustum)) continue;
    if (!TriangleVisible(index, obstacles, id, pose.position, options.inward_pull, solids))
      continue;
    photo.triangles.push_back(id);
    photo.area_m2 += t.area;
  }
  return photo;
}

}  // namespace insp::geometry
