// Camera models: the thesis' wide camera (270° field of view, any gimbal direction: only the
// observability constraints matter) and the Airviewtour viewing frustum, Appendix A (1)–(5).
#pragma once

#include <string>

#include "insp/geometry/types.h"

namespace insp::geometry {

/// Position and gimbal orientation of the camera. Yaw ψ about +z from +x (east), pitch θ
/// positive downward (0 = horizontal, π/2 = straight down), as in Appendix A (2): R = Rz(ψ)Ry(θ).
struct CameraPose {
  Vec3 position = Vec3::Zero();
  double yaw = 0.0;    // rad
  double pitch = 0.0;  // rad, positive looks down

  /// Unit viewing direction R·e_x.
  Vec3 Direction() const;
};

struct FrustumCamera {
  double vertical_fov = 60.0 * M_PI / 180.0;  // rad, α in (1)
  double aspect = 16.0 / 9.0;                 // A = width / height
  double near = 1.0;                          // m, c_n
  double far = 10.0;                          // m, c_f

  bool IsValid(std::string* why) const;
};

/// A frustum placed at a pose; Contains(X) is the NDC test of Appendix A (5): all of the
/// normalised clip coordinates of X within [−1, 1].
class Frustum {
 public:
  Frustum(const FrustumCamera& camera, const CameraPose& pose);
  bool Contains(const Vec3& x) const;
  /// Normalised device coordinates of X (x: horizontal, y: vertical, z: depth in [−1, 1]
  /// between near and far); meaningful only in front of the camera.
  Vec3 Ndc(const Vec3& x) const;

 private:
  Vec3 position_;
  Mat3 rotation_;  // columns: forward, left, up in the world frame
  double tan_half_v_, tan_half_h_, near_, far_;
};

}  // namespace insp::geometry
