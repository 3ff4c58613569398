#include "insp/geometry/camera.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

namespace insp::geometry {
namespace {

// Appendix A (1)–(5) written out literally with 4×4 homogeneous matrices: the reference.
Eigen::Vector4d ClipSpace(const FrustumCamera& cam, const CameraPose& pose, const Vec3& x) {
  const double A = cam.aspect, t = std::tan(cam.vertical_fov / 2), cn = cam.near, cf = cam.far;
  Eigen::Matrix4d P = Eigen::Matrix4d::Zero();  // (1)
  P(0, 0) = 1.0 / (A * t);
  P(1, 1) = 1.0 / t;
  P(2, 2) = (-cn - cf) / (cn - cf);
  P(2, 3) = 2.0 * cf * cn / (cn - cf);
  P(3, 2) = 1.0;
  const Eigen::Matrix3d R =
      (Eigen::AngleAxisd(pose.yaw, Vec3::UnitZ()) * Eigen::AngleAxisd(pose.pitch, Vec3::UnitY()))
          .toRotationMatrix();                       // (2), roll 0
  Eigen::Matrix4d Tc = Eigen::Matrix4d::Identity();  // (3): world to camera body
  Tc.block<3, 3>(0, 0) = R.inverse();
  Tc.block<3, 1>(0, 3) = -R.inverse() * pose.position;
  Eigen::Matrix4d Twc = Eigen::Matrix4d::Zero();  // (4): body (x fwd, y left, z up) to camera axes
  Twc(0, 1) = 1;
  Twc(1, 2) = 1;
  Twc(2, 0) = 1;
  Twc(3, 3) = 1;
  const Eigen::Vector4d h(x.x(), x.y(), x.z(), 1.0);
  return P * Twc * Tc * h;  // (5) up to the axis permutation, which does not change the test
}

TEST(FrustumCamera, DefaultsValidAndBadValuesNamed) {
  std::string why;
  EXPECT_TRUE(FrustumCamera{}.IsValid(&why));
  FrustumCamera c;
  c.near = 5;
  c.far = 2;
  EXPECT_FALSE(c.IsValid(&why));
  EXPECT_NE(why.find("near (5.000000) must be > 0 and below far (2.000000)"), std::string::npos)
      << why;
}

TEST(Frustum, ContainsMatchesTheHomogeneousProjection) {
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  FrustumCamera cam;
  int inside = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    CameraPose pose;
    pose.position = 3.0 * Vec3(u(rng), u(rng), u(rng));
    pose.yaw = M_PI * u(rng);
    pose.pitch = 0.5 * M_PI * std::abs(u(rng));
    const Frustum frustum(cam, pose);
    const Vec3 x = pose.position + 7.0 * pose.Direction() + 6.0 * Vec3(u(rng), u(rng), u(rng));
    const Eigen::Vector4d clip = ClipSpace(cam, pose, x);
    if (clip.w() <= 0) {
      EXPECT_FALSE(frustum.Contains(x));
      continue;
    }
    const Vec3 ndc = clip.head<3>() / clip.w();
    if ((ndc.cwiseAbs().array() - 1.0).abs().minCoeff() < 1e-9) continue;  // on a boundary
    const bool reference = (ndc.cwiseAbs().array() <= 1.0).all();
    EXPECT_EQ(frustum.Contains(x), reference) << ToString(x);
    EXPECT_NEAR(frustum.Ndc(x).z(), ndc.z(), 1e-9);
    inside += reference ? 1 : 0;
  }
  EXPECT_GT(inside, 1000);
}

TEST(CameraPose, DirectionFollowsYawAndDownwardPitch) {
  CameraPose pose;
  EXPECT_TRUE(pose.Direction().isApprox(Vec3(1, 0, 0)));
  pose.pitch = M_PI / 2;
  EXPECT_NEAR(pose.Direction().z(), -1.0, 1e-12);  // straight down
  pose.pitch = 0;
  pose.yaw = M_PI / 2;
  EXPECT_TRUE(pose.Direction().isApprox(Vec3(0, 1, 0)));
}

}  // namespace
}  // namespace insp::geometry
