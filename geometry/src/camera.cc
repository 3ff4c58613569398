#include "insp/geometry/camera.h"

#include <cmath>

#include "insp/geometry/ellipsoid.h"

namespace insp::geometry {

Vec3 CameraPose::Direction() const {
  return Vec3(std::cos(yaw) * std::cos(pitch), std::sin(yaw) * std::cos(pitch), -std::sin(pitch));
}

bool FrustumCamera::IsValid(std::string* why) const {
  if (!std::isfinite(vertical_fov) || vertical_fov <= 0.0 || vertical_fov >= M_PI) {
    *why = "vertical_fov (" + std::to_string(vertical_fov * 180.0 / M_PI) +
           " deg) must be in (0, 180) deg";
    return false;
  }
  if (!std::isfinite(aspect) || aspect <= 0.0) {
    *why = "aspect (" + std::to_string(aspect) + ") must be > 0";
    return false;
  }
  if (!std::isfinite(near) || near <= 0.0 || !std::isfinite(far) || far <= near) {
    *why = "near (" + std::to_string(near) + ") must be > 0 and below far (" + std::to_string(far) +
           ")";
    return false;
  }
  return true;
}

Frustum::Frustum(const FrustumCamera& camera, const CameraPose& pose)
    : position_(pose.position),
      rotation_(RotationFromRollPitchYaw(0.0, pose.pitch, pose.yaw)),
      tan_half_v_(std::tan(0.5 * camera.vertical_fov)),
      tan_half_h_(camera.aspect * std::tan(0.5 * camera.vertical_fov)),
      near_(camera.near),
      far_(camera.far) {}

Vec3 Frustum::Ndc(const Vec3& x) const {
  const Vec3 local = rotation_.transpose() * (x - position_);  // forward, left, up
  const double depth = local.x();
  // (1) with w = depth: x_ndc = p11 x / w, y_ndc = p22 y / w, z_ndc = p33 + p34 / w.
  const double p33 = (near_ + far_) / (far_ - near_);
  const double p34 = 2.0 * far_ * near_ / (near_ - far_);
  return Vec3(local.y() / (depth * tan_half_h_), local.z() / (depth * tan_half_v_),
              p33 + p34 / depth);
}

bool Frustum::Contains(const Vec3& x) const {
  const Vec3 local = rotation_.transpose() * (x - position_);
  const double depth = local.x();
  if (!(depth >= near_ && depth <= far_)) return false;
  return std::abs(local.y()) <= depth * tan_half_h_ && std::abs(local.z()) <= depth * tan_half_v_;
}

}  // namespace insp::geometry
