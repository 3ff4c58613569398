#include "insp/geometry/ray_caster.h"

#include <gtest/gtest.h>

#include <random>

#include "insp/geometry/coverage.h"
#include "insp/geometry/scenes.h"
#include "test_util.h"

namespace insp::geometry {
namespace {

using testing::SegmentHitsBox;

std::array<Vec3, 4> Samples(const Triangle& t, double pull) {
  return {t.centroid, t.a + pull * (t.centroid - t.a), t.b + pull * (t.centroid - t.b),
          t.c + pull * (t.centroid - t.c)};
}

std::vector<int> AllIds(const TriangleMesh& mesh) {
  std::vector<int> ids(static_cast<size_t>(mesh.num_triangles()));
  for (size_t i = 0; i < ids.size(); ++i) ids[i] = static_cast<int>(i);
  return ids;
}

// Two boxes, worked out without any ray casting: a point q on a face of a convex box (outward
// normal n) is hidden by its own box iff the viewer v is not strictly in front of the face,
// (v − q)·n ≤ 0, and by the other box iff the segment v → q crosses it (slab test).
TEST(RayCaster, TwoBoxesMatchTheAnalyticAnswer) {
  const Box big{Vec3(0, 0, 0), Vec3(5, 5, 5)};
  const Box small{Vec3(7, 1, 1), Vec3(8, 3, 4)};
  const TriangleMesh mesh =
      Concatenate(MakeCubeMesh(big.min, 5.0, 6), MakeCubeMesh(small.min, 1.0, 3));
  // MakeCubeMesh makes a cube: stretch the second one to the small box.
  std::vector<Vec3> vertices = mesh.vertices();
  const int big_vertices = MakeCubeMesh(big.min, 5.0, 6).num_vertices();
  for (size_t i = static_cast<size_t>(big_vertices); i < vertices.size(); ++i) {
    const Vec3 u = vertices[i] - small.min;  // in [0, 1]^3
    vertices[i] = small.min + u.cwiseProduct(small.Size());
  }
  const TriangleMesh boxes(vertices, mesh.faces());
  const RayCaster caster(boxes);
  const int big_triangles = MakeCubeMesh(big.min, 5.0, 6).num_triangles();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-4.0, 12.0);
  int hidden_by_small = 0, visible = 0, cases = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const Vec3 v(u(rng), u(rng), u(rng));
    if ((v.array() > big.min.array() - 0.2).all() && (v.array() < big.max.array() + 0.2).all())
      continue;
    if ((v.array() > small.min.array() - 0.2).all() && (v.array() < small.max.array() + 0.2).all())
      continue;
    std::vector<uint8_t> got;
    const std::vector<int> ids = AllIds(boxes);
    caster.TrianglesVisible({}, ids, v, 0.02, &got);
    for (int id = 0; id < boxes.num_triangles(); ++id) {
      const Triangle& t = boxes.triangle(id);
      const Box& other = id < big_triangles ? small : big;
      bool expect = true;
      for (const Vec3& q : Samples(t, 0.02)) {
        expect = expect && (v - q).dot(t.normal) > 0.0 && !SegmentHitsBox(other, v, q);
      }
      // Leave out sight lines within 1 mm of grazing a face (the stated tolerance).
      if (std::abs((v - t.centroid).dot(t.normal)) < 1e-3) continue;
      ++cases;
      if (expect) ++visible;
      bool front = true;
      for (const Vec3& q : Samples(t, 0.02)) front = front && (v - q).dot(t.normal) > 0.0;
      if (front && !expect) ++hidden_by_small;
      EXPECT_EQ(got[static_cast<size_t>(id)] != 0, expect)
          << "triangle " << id << " from " << v.transpose();
    }
  }
  // The cases are not vacuous: both answers and the second box's shadows occur.
  EXPECT_GT(cases, 5000);
  EXPECT_GT(visible, 1000);
  EXPECT_GT(hidden_by_small, 50);
}

TEST(RayCaster, AnObstacleOnTheSightLineHides) {
  const TriangleMesh mesh = MakeCubeMesh(Vec3(0, 0, 0), 2.0, 1);
  const RayCaster caster(mesh);
  const Vec3 viewer(1.0, 1.0, 6.0);  // above the top face
  std::vector<int> top;
  for (int id = 0; id < mesh.num_triangles(); ++id) {
    if (mesh.triangle(id).normal.z() > 0.5) top.push_back(id);
  }
  ASSERT_EQ(top.size(), 2u);
  std::vector<uint8_t> visible;
  caster.TrianglesVisible({}, top, viewer, 0.02, &visible);
  EXPECT_EQ(visible, (std::vector<uint8_t>{1, 1}));
  // A ball of radius 2 at (1, 1, 4) covers the whole top face as seen from the viewer.
  std::vector<Ellipsoid> ball(1);
  ball[0].centre = Vec3(1, 1, 4);
  ball[0].radii = Vec3::Constant(2.0);
  caster.TrianglesVisible(ball, top, viewer, 0.02, &visible);
  EXPECT_EQ(visible, (std::vector<uint8_t>{0, 0}));
  EXPECT_TRUE(caster.PointVisible(Vec3(1, 1, 2), viewer));
  EXPECT_FALSE(caster.PointVisible(Vec3(1, 1, 0), viewer));  // through the cube
}

// The reference: CGAL's exact TriangleVisible, from viewers in free space around two built-in
// scenes, for every triangle within the camera's far range. They agree up to the stated
// tolerance: at most 1 in 10^4 answers differ (a pulled vertex of a sliver triangle within
// RayCaster::kTargetTolerance of the neighbour across its edge; 2 of 45,150 on aircraft-tail).
TEST(RayCaster, AgreesWithCgalOnBuiltinScenes) {
  for (const std::string name : {"cube-clutter", "aircraft-tail"}) {
    const World world = MakeBuiltinScene(name);
    const TriangleMesh& mesh = *world.mesh;
    const RayCaster caster(mesh);
    std::mt19937 rng(11);
    const Box box = mesh.bounding_box().Grown(4.0);
    std::uniform_real_distribution<double> ux(box.min.x(), box.max.x()),
        uy(box.min.y(), box.max.y()), uz(std::max(0.5, box.min.z()), box.max.z());
    long compared = 0, differ = 0, seen = 0;
    for (int viewers = 0; viewers < 10;) {
      const Vec3 v(ux(rng), uy(rng), uz(rng));
      const double d = world.index->ObstacleDistance(v);
      if (d < 1.0 || d > 6.0) continue;
      ++viewers;
      std::vector<int> ids;
      for (int id = 0; id < mesh.num_triangles(); ++id) {
        if ((mesh.triangle(id).centroid - v).norm() < 10.0) ids.push_back(id);
      }
      std::vector<uint8_t> got;
      caster.TrianglesVisible(world.obstacles, ids, v, 0.02, &got);
      for (size_t i = 0; i < ids.size(); ++i) {
        const bool expect = TriangleVisible(*world.index, world.obstacles, ids[i], v, 0.02);
        ++compared;
        seen += expect ? 1 : 0;
        differ += (got[i] != 0) != expect ? 1 : 0;
      }
    }
    SCOPED_TRACE(name);
    EXPECT_GT(compared, 1000);
    EXPECT_GT(seen, 500);
    EXPECT_LE(differ * 10000, compared) << differ << " of " << compared << " differ";
    std::cout << name << ": " << differ << " of " << compared << " answers differ, " << seen
              << " visible\n";
  }
}

}  // namespace
}  // namespace insp::geometry
