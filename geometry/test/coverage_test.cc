#include "insp/geometry/coverage.h"

#include <gtest/gtest.h>

#include <random>

#include "insp/geometry/scenes.h"
#include "test_util.h"

namespace insp::geometry {
namespace {

// Independent reference for a sphere on a segment: distance from the centre to the segment.
bool SegmentHitsSphere(const Vec3& a, const Vec3& b, const Vec3& c, double r) {
  const Vec3 d = b - a;
  const double s = std::clamp((c - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
  return (a + s * d - c).norm() < r;
}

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

TEST_F(CubeCoverage, AnObstacleHidesExactlyTheTrianglesBehindIt) {
  CameraPose pose;
  pose.position = Vec3(5.5, 0.0, 2.5);
  Ellipsoid ball;
  ball.centre = Vec3(4.0, 0.4, 2.0);
  ball.radii = Vec3::Constant(0.5);
  const std::vector<Ellipsoid> obstacles = {ball};
  const CoverageOptions options;
  const Photo photo = TakePhoto(index_, obstacles, pose, options);
  std::vector<int> expected;
  for (int id : FaceTriangles(Vec3::UnitX())) {
    bool hidden = false;
    for (const Vec3& q : Samples(mesh_->triangle(id), options.inward_pull)) {
      hidden = hidden || SegmentHitsSphere(pose.position, q, ball.centre, 0.5);
    }
    if (!hidden) expected.push_back(id);
  }
  EXPECT_EQ(photo.triangles, expected);
  EXPECT_LT(expected.size(), 32u);
  EXPECT_GT(expected.size(), 16u);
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
