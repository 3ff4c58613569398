#include "insp/geometry/coverage.h"

#include <gtest/gtest.h>

#include <random>

#include "insp/geometry/scenes.h"
#include "insp/geometry/solid.h"
#include "test_util.h"

namespace insp::geometry {
namespace {

std::array<Vec3, 4> Samples(const Triangle& t, double pull) {
  return {t.centroid, t.a + pull * (t.centroid - t.a), t.b + pull * (t.centroid - t.b),
          t.c + pull * (t.centroid - t.c)};
}

class CubeCoverage : public ::testing::Test {
 protected:
  std::shared_ptr<const TriangleMesh> mesh_ =
      std::make_shared<const TriangleMesh>(MakeCubeMesh(Vec3(-2.5, -2.5, 0), 5.0, 4));
  MeshIndex index_{mesh_};
  std::vector<int> FaceTriangles(const Vec3& normal) const {
    std::vector<int> ids;
    for (int i = 0; i < mesh_->num_triangles(); ++i) {
      if (mesh_->triangle(i).normal.isApprox(normal)) ids.push_back(i);
    }
    return ids;
  }
};

TEST_F(CubeCoverage, WideCameraThreeMetresOutSeesExactlyTheFace) {
  // From 3 m in front of the +x face at mid height the lateral reach at 60° is 3·tan 60° =
  // 5.2 m > 2.5 m: all 32 triangles of the face; every other face is edge-on or behind.
  CameraPose pose;
  pose.position = Vec3(5.5, 0.0, 2.5);
  const Photo photo = TakePhoto(index_, {}, pose, CoverageOptions{});
  EXPECT_EQ(photo.triangles, FaceTriangles(Vec3::UnitX()));
  EXPECT_NEAR(photo.area_m2, 25.0, 1e-9);
}

TEST_F(CubeCoverage, TooCloseOrTooFarSeesNothing) {
  CameraPose pose;
  pose.position = Vec3(2.5 + 0.9, 0.0, 2.5);  // below d_min = 1
  EXPECT_TRUE(TakePhoto(index_, {}, pose, CoverageOptions{}).triangles.empty());
  pose.position = Vec3(2.5 + 6.1, 0.0, 2.5);  // beyond d_max = 6
  EXPECT_TRUE(TakePhoto(index_, {}, pose, CoverageOptions{}).triangles.empty());
}

// The shadow of a ball on the +x face, by hand: camera C = (5.5, 0.625, 1.875) in front of the
// centre of one 1.25 m cell (y in [0, 1.25], z in [1.25, 2.5]), ball of radius 0.5 at
// C − (1.3, 0, 0), wholly between C and the face (x from 3.7 to 4.7; the face is x = 2.5).
// A face point Q is hidden iff CQ meets the ball, iff the angle between CQ and the axis is
// below α, sin α = 0.5 / 1.3 = 5/13, tan α = 5/12; the axis is normal to the face, 3 m from
// C, so the shadow is the disc of radius 3 · 5/12 = 1.25 m about the cell's centre.
TEST_F(CubeCoverage, AnObstacleHidesWhatItsShadowCovers) {
  using Vec2 = Eigen::Vector2d;
  const Vec2 centre(0.625, 1.875);  // (y, z) on the face
  const double shadow = 3.0 * 5.0 / 12.0;
  CameraPose pose;
  pose.position = Vec3(5.5, centre.x(), centre.y());
  Ellipsoid ball;
  ball.centre = pose.position - Vec3(1.3, 0.0, 0.0);
  ball.radii = Vec3::Constant(0.5);
  const CoverageOptions options;
  const std::vector<int> face = FaceTriangles(Vec3::UnitX());
  ASSERT_EQ(TakePhoto(index_, {}, pose, options).triangles, face);  // all 32 seen without it
  const std::vector<int> seen =
      TakePhoto(index_, std::vector<Ellipsoid>{ball}, pose, options).triangles;
  auto yz = [](const Vec3& p) { return Vec2(p.y(), p.z()); };
  // Dense sampling: the centroids of the m² equal sub-triangles of a triangle, in the shadow or
  // not. The fraction is off only by the sub-triangles the disc's edge crosses: ±0.05 at m = 200.
  auto shadowed_fraction = [&](const Triangle& t) {
    const int m = 200;
    const Vec2 a = yz(t.a), u = (yz(t.b) - a) / m, v = (yz(t.c) - a) / m;
    int in = 0;
    for (int i = 0; i < m; ++i) {
      for (int j = 0; i + j < m; ++j) {
        in += ((a + (i + 1.0 / 3) * u + (j + 1.0 / 3) * v) - centre).norm() < shadow;
        if (i + j + 1 < m)
          in += ((a + (i + 2.0 / 3) * u + (j + 2.0 / 3) * v) - centre).norm() < shadow;
      }
    }
    return static_cast<double>(in) / (m * m);
  };
  int lit = 0, dark = 0, mostly_dark = 0, dark_corner = 0;
  for (int id : face) {
    const Triangle& t = mesh_->triangle(id);
    const std::array<Vec2, 3> v = {yz(t.a), yz(t.b), yz(t.c)};
    double nearest = kInfinity, farthest = 0.0;  // over the triangle, from the disc's centre
    double deepest_corner = kInfinity;           // a vertex's distance, less its pull
    for (int k = 0; k < 3; ++k) {
      const Vec2 p = v[k], q = v[(k + 1) % 3];
      const double s = std::clamp((centre - p).dot(q - p) / (q - p).squaredNorm(), 0.0, 1.0);
      nearest = std::min(nearest, (p + s * (q - p) - centre).norm());
      farthest = std::max(farthest, (p - centre).norm());
      deepest_corner = std::min(
          deepest_corner, (p - centre).norm() + options.inward_pull * (yz(t.centroid) - p).norm());
    }
    const Vec2 e0 = v[1] - v[0], e1 = v[2] - v[1], e2 = v[0] - v[2];
    auto cross = [](const Vec2& x, const Vec2& y) { return x.x() * y.y() - x.y() * y.x(); };
    const double s0 = cross(e0, centre - v[0]), s1 = cross(e1, centre - v[1]),
                 s2 = cross(e2, centre - v[2]);
    if ((s0 >= 0 && s1 >= 0 && s2 >= 0) || (s0 <= 0 && s1 <= 0 && s2 <= 0)) nearest = 0.0;
    const double fraction = shadowed_fraction(t);
    const bool covered = std::find(seen.begin(), seen.end(), id) != seen.end();
    if (nearest > shadow + 0.01) {
      // Analytic: no point of it in the shadow (the sampling agrees): it is covered.
      EXPECT_EQ(fraction, 0.0) << id;
      EXPECT_TRUE(covered) << id;
      ++lit;
    } else if (farthest < shadow - 0.01) {
      // Analytic: all of it in the shadow (a disc is convex): it is not covered.
      EXPECT_EQ(fraction, 1.0) << id;
      EXPECT_FALSE(covered) << id;
      ++dark;
    } else if (fraction > 5.0 / 9.0 + 0.05) {
      // A line through the centroid leaves at most 5/9 of a triangle on one side, so a convex
      // shadow missing the centroid hides at most 5/9 of it: this one hides the centroid,
      // which coverage requires to be seen (SPEC §5.1).
      EXPECT_FALSE(covered) << id << " is " << fraction << " in shadow";
      ++mostly_dark;
    } else if (deepest_corner < shadow - 0.01) {
      // A vertex is deeper in the shadow than coverage pulls it towards the centroid.
      EXPECT_FALSE(covered) << id;
      ++dark_corner;
    }
  }
  // By hand from the cell layout: the cell under the camera is dark (2 triangles); its eight
  // neighbours are partly in the shadow (14 triangles touch the disc), 4 of them more than
  // 5/9 of their area (0.71), the other 10 with a corner 0.88 m from the centre; 16 are lit.
  EXPECT_EQ(lit, 16);
  EXPECT_EQ(dark, 2);
  EXPECT_EQ(mostly_dark, 4);
  EXPECT_EQ(dark_corner, 10);
  EXPECT_EQ(seen.size(), 16u);  // exactly the lit ones
}

// A solid box occludes like an ellipsoid: camera 5.5 m out in front of the +x face, a box
// [4, 4.5] × [−0.5, 0.5] × [2, 3] between. Analytic: the slab test says which sample sight
// lines cross the box; a triangle is seen iff none of its four does. Without `solids` the
// same photo sees the whole face.
TEST_F(CubeCoverage, ASolidHidesTheTrianglesWhoseSightLinesCrossIt) {
  const Box crate{Vec3(4.0, -0.5, 2.0), Vec3(4.5, 0.5, 3.0)};
  const MeshIndex solids(std::make_shared<const TriangleMesh>(
      MakeBoxMesh(crate.Size(), {crate.Centre(), Mat3::Identity()})));
  CameraPose pose;
  pose.position = Vec3(5.5, 0.0, 2.5);
  const CoverageOptions options;
  const std::vector<int> face = FaceTriangles(Vec3::UnitX());
  ASSERT_EQ(TakePhoto(index_, {}, pose, options).triangles, face);
  const std::vector<int> seen = TakePhoto(index_, {}, pose, options, &solids).triangles;
  std::vector<int> expected;
  for (int t : face) {
    bool crossed = false;
    for (const Vec3& q : Samples(mesh_->triangle(t), options.inward_pull))
      crossed = crossed || testing::SegmentHitsBox(crate, pose.position, q);
    if (!crossed) expected.push_back(t);
  }
  EXPECT_EQ(seen, expected);
  EXPECT_LT(expected.size(), face.size());  // the crate hides some
  EXPECT_GT(expected.size(), 0u);           // and not all
}

TEST(Coverage, TheMeshOccludesItself) {
  // A small cube in front of the big cube's +x face hides part of it.
  const Box small{Vec3(3.5, -0.5, 2.0), Vec3(4.5, 0.5, 3.0)};
  auto mesh = std::make_shared<const TriangleMesh>(
      Concatenate(MakeCubeMesh(Vec3(-2.5, -2.5, 0), 5.0, 4), MakeCubeMesh(small.min, 1.0, 2)));
  const MeshIndex index(mesh);
  CoverageOptions options;
  CameraPose pose;
  pose.position = Vec3(8.0, 0.0, 2.5);  // 5.5 m from the big face, 3.5 m from the small one
  const Photo photo = TakePhoto(index, {}, pose, options);
  std::vector<int> expected;
  for (int id = 0; id < 192; ++id) {  // the big cube's +x face
    const Triangle& t = mesh->triangle(id);
    if (!t.normal.isApprox(Vec3::UnitX())) continue;
    bool hidden = false;
    for (const Vec3& q : Samples(t, options.inward_pull)) {
      hidden = hidden || testing::SegmentHitsBox(small, pose.position, q);
    }
    if (!hidden) expected.push_back(id);
  }
  std::vector<int> big_face_seen;
  for (int id : photo.triangles) {
    if (id < 192) big_face_seen.push_back(id);
  }
  EXPECT_EQ(big_face_seen, expected);
  EXPECT_GT(expected.size(), 10u);
  EXPECT_LT(expected.size(), 32u);
  // The small cube's own +x face (8 triangles, 3.5 m away) is seen too.
  EXPECT_EQ(photo.triangles.size() - big_face_seen.size(), 8u);
}

TEST_F(CubeCoverage, FrustumCameraSeesWhatItLooksAt) {
  CoverageOptions options;
  options.camera = CameraModel::kFrustum;  // 60° vertical, 16:9, near 1, far 10
  CameraPose pose;
  pose.position = Vec3(8.0, 0.0, 2.5);
  pose.yaw = M_PI;  // looking west, at the +x face 5.5 m away: it spans ±2.5 m < 5.5·tan 30°
  EXPECT_EQ(TakePhoto(index_, {}, pose, options).triangles, FaceTriangles(Vec3::UnitX()));
  pose.yaw = M_PI / 2;  // looking north: nothing
  EXPECT_TRUE(TakePhoto(index_, {}, pose, options).triangles.empty());
  // Looking down 45° from above the +x edge: the top face's near triangles, within 60° incidence.
  pose.position = Vec3(5.0, 0.0, 8.0);
  pose.yaw = M_PI;
  pose.pitch = M_PI / 4;
  const Photo down = TakePhoto(index_, {}, pose, options);
  ASSERT_FALSE(down.triangles.empty());
  const Frustum frustum(options.frustum, pose);
  for (int id : down.triangles) {
    const Triangle& t = mesh_->triangle(id);
    EXPECT_TRUE(frustum.Contains(t.a) && frustum.Contains(t.b) && frustum.Contains(t.c));
    EXPECT_GE((pose.position - t.centroid).normalized().dot(t.normal), 0.5 - 1e-12);
  }
}

// IsCovered splits into the orientation part (InView) and the position part
// (TriangleVisible): the executive scores many orientations from one position with one
// visibility test per triangle. The split must agree with IsCovered everywhere.
TEST_F(CubeCoverage, InViewAndVisibleFromThePositionIsIsCovered) {
  std::vector<Ellipsoid> obstacles(1);
  obstacles[0].centre = Vec3(5.0, 1.0, 1.5);
  obstacles[0].radii = Vec3(0.5, 0.5, 1.5);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> coord(-9.0, 9.0), height(0.5, 9.0), angle(0.0, 6.3);
  for (CameraModel camera : {CameraModel::kFrustum, CameraModel::kWide}) {
    CoverageOptions options;
    options.camera = camera;
    int covered = 0;
    for (int k = 0; k < 150; ++k) {
      CameraPose pose;
      pose.position = Vec3(coord(rng), coord(rng), height(rng));
      pose.yaw = angle(rng);
      pose.pitch = angle(rng) / 4.0;
      for (int id = 0; id < mesh_->num_triangles(); ++id) {
        const bool split =
            InView(mesh_->triangle(id), pose, options) &&
            TriangleVisible(index_, obstacles, id, pose.position, options.inward_pull);
        EXPECT_EQ(split, IsCovered(index_, obstacles, id, pose, options)) << id;
        covered += split;
      }
    }
    EXPECT_GT(covered, 50);  // the poses do see the cube
  }
}

TEST_F(CubeCoverage, BadPoseAndOptionsAreErrors) {
  CameraPose pose;
  pose.position = Vec3(std::nan(""), 0, 0);
  EXPECT_THROW(TakePhoto(index_, {}, pose, CoverageOptions{}), std::invalid_argument);
  pose.position = Vec3(5, 0, 2);
  CoverageOptions o;
  o.inward_pull = 1.5;
  EXPECT_THROW(TakePhoto(index_, {}, pose, o), std::invalid_argument);
}

}  // namespace
}  // namespace insp::geometry
