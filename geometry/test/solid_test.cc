#include "insp/geometry/solid.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <random>

#include "insp/geometry/mesh_index.h"
#include "test_util.h"

namespace insp::geometry {
namespace {

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

MeshIndex IndexOf(const TriangleMesh& mesh) {
  return MeshIndex(std::make_shared<const TriangleMesh>(mesh));
}

// analytic: an axis-aligned box's exact signed distance (test_util.h), at hand-picked points
// in front of faces, beyond edges and corners, and inside.
TEST(Solid, BoxSphereClearanceIsTheBoxDistanceMinusTheRadius) {
  const Vec3 size(3.0, 1.8, 1.5);
  const SolidPose pose{Vec3(10.0, -2.0, 0.75), Mat3::Identity()};
  const MeshIndex index = IndexOf(MakeBoxMesh(size, pose));
  EXPECT_TRUE(index.closed());
  const double r = 0.375;
  // hand-worked: the box spans x 8.5…11.5, y −2.9…−1.1, z 0…1.5.
  EXPECT_NEAR(index.SphereClearance(Vec3(13.5, -2.0, 0.75), r), 2.0 - r, 1e-9);  // +x face
  EXPECT_NEAR(index.SphereClearance(Vec3(10.0, -2.0, 4.5), r), 3.0 - r, 1e-9);   // top
  EXPECT_NEAR(index.SphereClearance(Vec3(12.5, -0.1, 0.75), r), std::sqrt(2.0) - r,
              1e-9);  // beyond the +x +y edge
  EXPECT_NEAR(index.SphereClearance(Vec3(12.5, -0.1, 2.5), r), std::sqrt(3.0) - r,
              1e-9);  // beyond the corner
  EXPECT_NEAR(index.SphereClearance(Vec3(10.0, -2.0, 0.75), r), -0.75 - r, 1e-9);  // centre
  EXPECT_NEAR(index.SphereClearance(Vec3(11.3, -2.0, 0.75), r), -0.2 - r, 1e-9);   // inside
  // analytic against 2000 seeded points around it.
  const Box box{pose.centre - 0.5 * size, pose.centre + 0.5 * size};
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  int compared = 0;
  for (int i = 0; i < 2000; ++i) {
    const Vec3 p = pose.centre + Vec3(u(rng), u(rng), u(rng));
    EXPECT_NEAR(index.ObstacleDistance(p), testing::BoxSignedDistance(box, p), 1e-9) << ToString(p);
    ++compared;
  }
  EXPECT_EQ(compared, 2000);
}

// hand-worked: a 24-sided prism with vertices on the circle of radius R: towards a vertex
// (azimuth 0 in the local frame) the side is at R, half-way between two (azimuth 7.5°) at
// R·cos(7.5°); the caps at ±h/2.
TEST(Solid, CylinderSphereClearanceAgainstTheHandWorkedPrism) {
  const double radius = 0.3, height = 1.8, r = 0.375;
  // Stood on the ground at (4, 1), turned 90° about z (azimuth 0 now points along +y).
  const SolidPose pose{Vec3(4.0, 1.0, 0.9), RotationFromRollPitchYaw(0.0, 0.0, M_PI / 2)};
  const TriangleMesh mesh = MakeCylinderMesh(radius, height, pose, 24);
  EXPECT_EQ(mesh.num_triangles(), 96);
  const MeshIndex index = IndexOf(mesh);
  EXPECT_TRUE(index.closed());
  EXPECT_NEAR(index.SphereClearance(Vec3(4.0, 3.0, 0.9), r), 2.0 - radius - r, 1e-9);
  const double mid = 7.5 * M_PI / 180.0 + M_PI / 2;  // world azimuth half-way between vertices
  const Vec3 out(std::cos(mid), std::sin(mid), 0.0);
  EXPECT_NEAR(index.SphereClearance(Vec3(4.0, 1.0, 0.9) + 2.0 * out, r),
              2.0 - radius * std::cos(7.5 * M_PI / 180.0) - r, 1e-9);
  EXPECT_NEAR(index.SphereClearance(Vec3(4.0, 1.0, 3.0), r), 3.0 - 1.8 - r, 1e-9);  // above
  // Inside on the axis, 0.5 m above the bottom cap: the sides (the apothem R·cos(7.5°)) are
  // nearer than the cap.
  EXPECT_NEAR(index.SphereClearance(Vec3(4.0, 1.0, 0.5), r),
              -radius * std::cos(7.5 * M_PI / 180.0) - r, 1e-9);
  // Inside, 0.1 m below the top cap: the cap is nearest.
  EXPECT_NEAR(index.SphereClearance(Vec3(4.0, 1.0, 1.7), r), -0.1 - r, 1e-9);
}

// analytic: the MVEE of a box with half sizes a, b, c is the ellipsoid of semi-axes √3·(a, b, c)
// about its centre (affine image of the cube's circumsphere); the enclosing one is that, grown.
TEST(Solid, EnclosingEllipsoidOfABoxIsItsMveeGrownAndContainsEveryVertex) {
  const Vec3 size(4.0, 2.0, 1.2);
  const SolidPose pose{Vec3(-3.0, 5.0, 0.6), RotationFromRollPitchYaw(0.1, -0.2, 0.7)};
  const SolidObstacle tug = MakeSolidObstacle("tug", MakeBoxMesh(size, pose));
  EXPECT_EQ(tug.enclosing.name, "tug");
  EXPECT_NO_THROW(tug.enclosing.Validate());
  EXPECT_NEAR((tug.enclosing.centre - pose.centre).norm(), 0.0, 1e-6);
  const double analytic_volume = std::pow(std::sqrt(3.0), 3) * 2.0 * 1.0 * 0.6;  // ∏ √3·half
  const double volume = tug.enclosing.radii.prod();
  EXPECT_GE(volume, analytic_volume);         // no enclosing ellipsoid is smaller
  EXPECT_LE(volume, 1.02 * analytic_volume);  // the growth and the MVEE tolerance only
  // Sorted semi-axes against √3·(2, 1, 0.6) (axis order and signs are free).
  Vec3 radii = tug.enclosing.radii;
  std::sort(radii.data(), radii.data() + 3);
  EXPECT_NEAR(radii[0], std::sqrt(3.0) * 0.6, 0.01);
  EXPECT_NEAR(radii[1], std::sqrt(3.0) * 1.0, 0.01);
  EXPECT_NEAR(radii[2], std::sqrt(3.0) * 2.0, 0.01);
  for (const Vec3& v : tug.mesh.vertices()) EXPECT_LT(tug.enclosing.Level(v), 1.0);

  // Every vertex of a composition and of a cylinder strictly inside, too.
  TriangleMesh platform = MakeBoxMesh(Vec3(3, 2, 0.3), {Vec3(0, 0, 2.15), Mat3::Identity()});
  for (const Vec3& post :
       {Vec3(-1.3, -0.8, 1.0), Vec3(1.3, -0.8, 1.0), Vec3(-1.3, 0.8, 1.0), Vec3(1.3, 0.8, 1.0)})
    platform = Concatenate(platform, MakeCylinderMesh(0.1, 2.0, {post, Mat3::Identity()}));
  const SolidObstacle p = MakeSolidObstacle("platform", platform);
  int inside = 0;
  for (const Vec3& v : p.mesh.vertices()) inside += p.enclosing.Level(v) < 1.0 ? 1 : 0;
  EXPECT_EQ(inside, p.mesh.num_vertices());
}

TEST(Solid, OpenInsideOutAndBadSizesAreErrorsNamingTheObstacle) {
  TriangleMesh box = MakeBoxMesh(Vec3(1, 1, 1));
  std::vector<Face> open(box.faces().begin(), box.faces().end() - 1);
  EXPECT_NE(ErrorOf([&] {
              MakeSolidObstacle("crate", TriangleMesh(box.vertices(), open));
            }).find("solid obstacle 'crate': the mesh is not closed"),
            std::string::npos);
  std::vector<Face> flipped;
  for (const Face& f : box.faces()) flipped.push_back({f[0], f[2], f[1]});
  EXPECT_NE(ErrorOf([&] {
              MakeSolidObstacle("crate", TriangleMesh(box.vertices(), flipped));
            }).find("solid obstacle 'crate': the mesh encloses volume -1"),
            std::string::npos);
  EXPECT_EQ(ErrorOf([&] { MakeBoxMesh(Vec3(1, 0, 1)); }),
            "box: size [1, 0, 1] must be finite and > 0 in every coordinate");
  EXPECT_EQ(ErrorOf([&] { MakeCylinderMesh(0.2, -1.0); }),
            "cylinder: height -1.000000 must be finite and > 0");
  EXPECT_EQ(ErrorOf([&] { MakeCylinderMesh(std::nan(""), 1.0); }),
            "cylinder: radius nan must be finite and > 0");
}

// brute force: SurfaceDistance against the box's exact distance (outside: the unsigned one).
TEST(Solid, SurfaceDistanceIsTheUnsignedDistance) {
  const Box box{Vec3(-1, -2, 0), Vec3(1, 2, 3)};
  const SolidObstacle s =
      MakeSolidObstacle("crate", MakeBoxMesh(box.Size(), {box.Centre(), Mat3::Identity()}));
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> u(-6.0, 6.0);
  for (int i = 0; i < 500; ++i) {
    const Vec3 p(u(rng), u(rng), u(rng));
    EXPECT_NEAR(s.SurfaceDistance(p), std::abs(testing::BoxSignedDistance(box, p)), 1e-9);
  }
}

}  // namespace
}  // namespace insp::geometry
