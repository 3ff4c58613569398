#include "insp/geometry/mesh_index.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>
#include <set>
#include <thread>

#include "insp/geometry/scenes.h"
#include "test_util.h"

namespace insp::geometry {
namespace {

using testing::BoxSignedDistance;

class CubeIndex : public ::testing::Test {
 protected:
  // The thesis' cube: 5 m, on the ground, centred on the origin.
  const Box box_{Vec3(-2.5, -2.5, 0.0), Vec3(2.5, 2.5, 5.0)};
  std::shared_ptr<const TriangleMesh> mesh_ =
      std::make_shared<const TriangleMesh>(MakeCubeMesh(box_.min, 5.0, 4));
  MeshIndex index_{mesh_};
};

TEST_F(CubeIndex, RayHitsAreAnalytic) {
  const auto hit = index_.FirstHit(Vec3(10, 0.3, 2.2), Vec3(-2, 0, 0));
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->distance, 7.5, 1e-12);
  EXPECT_NEAR(hit->point.x(), 2.5, 1e-12);
  EXPECT_NEAR(mesh_->triangle(hit->triangle).normal.x(), 1.0, 1e-12);
  // A slanted ray onto the top face: z = 5 at s = (9 − 5)/|d|·...
  const Vec3 origin(0.4, -0.7, 9.0), dir = Vec3(0.1, 0.2, -1.0);
  const auto top = index_.FirstHit(origin, dir);
  ASSERT_TRUE(top);
  EXPECT_NEAR(top->point.z(), 5.0, 1e-12);
  EXPECT_NEAR(top->distance, 4.0 * dir.norm(), 1e-9);
  EXPECT_FALSE(index_.FirstHit(Vec3(10, 0, 2), Vec3(1, 0, 0)));             // points away
  EXPECT_FALSE(index_.FirstHit(Vec3(10, 0, 2), Vec3(-1, 0, 0), 7.4));       // too short
  EXPECT_FALSE(index_.FirstHit(Vec3(10, 3.0, 2), Vec3(-1, 0, 0)));          // passes beside
  const auto from_inside = index_.FirstHit(Vec3(0, 0, 1), Vec3(0, 0, -1));  // inside, down
  ASSERT_TRUE(from_inside);
  EXPECT_NEAR(from_inside->distance, 1.0, 1e-12);
}

TEST_F(CubeIndex, DistancesAndInsideMatchTheBox) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-6.0, 6.0);
  for (int i = 0; i < 5000; ++i) {
    const Vec3 p(u(rng), u(rng), u(rng) + 2.5);
    const double reference = BoxSignedDistance(box_, p);
    EXPECT_NEAR(index_.SignedDistance(p), reference, 1e-9) << ToString(p);
    EXPECT_NEAR(index_.UnsignedDistance(p), std::abs(reference), 1e-9);
    EXPECT_EQ(index_.Inside(p), reference < 0) << ToString(p);
    EXPECT_NEAR(index_.SphereClearance(p, 0.375), reference - 0.375, 1e-9);
    EXPECT_NEAR(BoxSignedDistance(box_, index_.Closest(p).point), 0.0, 1e-9);
  }
}

TEST_F(CubeIndex, SignIsRightNearEdgesAndCorners) {
  // Closest features are vertices and edges here: the pseudo-normals decide the sign.
  for (const Vec3& p : {Vec3(2.6, 2.6, 5.1), Vec3(-2.6, 2.6, -0.1), Vec3(2.6, 0.0, 5.05),
                        Vec3(2.5 + 1e-6, 2.5 + 1e-6, 2.5), Vec3(1.25, 2.6, 5.1)}) {
    EXPECT_GT(index_.SignedDistance(p), 0.0) << ToString(p);
  }
  for (const Vec3& p :
       {Vec3(2.4, 2.4, 4.9), Vec3(-2.49, -2.49, 0.01), Vec3(1.25, 2.4999, 4.9999)}) {
    EXPECT_LT(index_.SignedDistance(p), 0.0) << ToString(p);
  }
}

TEST_F(CubeIndex, SegmentClearMatchesSlabTest) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-7.0, 7.0);
  int blocked = 0;
  for (int i = 0; i < 3000; ++i) {
    const Vec3 a(u(rng), u(rng), u(rng) + 2.5), b(u(rng), u(rng), u(rng) + 2.5);
    if (BoxSignedDistance(box_, a) < 0 && BoxSignedDistance(box_, b) < 0) continue;  // inside
    const bool hits = testing::SegmentHitsBox(box_, a, b);
    EXPECT_EQ(index_.SegmentClear(a, b), !hits) << ToString(a) << " " << ToString(b);
    blocked += hits ? 1 : 0;
  }
  EXPECT_GT(blocked, 300);
}

TEST_F(CubeIndex, SweptSphereMatchesAnalyticCapsuleDistance) {
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> u(-7.0, 7.0);
  const double r = 0.375;
  int clear = 0, hit = 0;
  for (int i = 0; i < 2000; ++i) {
    const Vec3 a(u(rng), u(rng), u(rng) + 2.5), b(u(rng), u(rng), u(rng) + 2.5);
    const double reference = testing::SegmentBoxDistance(box_, a, b) - r;
    if (std::abs(reference) < 1e-3) continue;
    EXPECT_EQ(index_.SweptSphereClear(a, b, r), reference > 0) << ToString(a) << " " << ToString(b);
    EXPECT_NEAR(index_.SweptSphereClearance(a, b, r), std::max(reference, 0.0), 1e-3)
        << ToString(a) << " " << ToString(b);
    (reference > 0 ? clear : hit)++;
  }
  EXPECT_GT(clear, 200);
  EXPECT_GT(hit, 200);
}

// analytic: beyond a face, the +x+y edge's outward quadrant and the +x+y+z corner's octant of
// the box, the nearest feature is that face, edge (along z) or corner. Grid vertices on the edge
// (z = 0, 1.25, …) and the edge and face lines of the 4 × 4 grid are kept 0.1 m away.
TEST_F(CubeIndex, ClosestReportsTheNearestFeature) {
  std::mt19937 rng(23);
  std::uniform_real_distribution<double> u(0.05, 2.0), cell(0.1, 1.15);
  int faces = 0, edges = 0, vertices = 0;
  for (int i = 0; i < 100; ++i) {
    const double a = u(rng), b = u(rng), c = u(rng), z = 1.25 * (i % 4) + cell(rng);
    const ClosestPoint face = index_.Closest(Vec3(2.5 + a, 1.25 * (i % 4) - 2.5 + cell(rng), z));
    EXPECT_EQ(face.feature, ClosestFeature::kFace) << i;
    EXPECT_EQ(face.edge_direction, Vec3::Zero()) << i;
    faces += face.feature == ClosestFeature::kFace;
    const ClosestPoint edge = index_.Closest(Vec3(2.5 + a, 2.5 + b, z));
    EXPECT_EQ(edge.feature, ClosestFeature::kEdge) << i;
    EXPECT_NEAR(std::abs(edge.edge_direction.z()), 1.0, 1e-12) << i;
    EXPECT_NEAR(edge.distance, std::hypot(a, b), 1e-12) << i;
    edges += edge.feature == ClosestFeature::kEdge;
    const ClosestPoint corner = index_.Closest(Vec3(2.5 + a, 2.5 + b, 5.0 + c));
    EXPECT_EQ(corner.feature, ClosestFeature::kVertex) << i;
    EXPECT_LT((corner.point - Vec3(2.5, 2.5, 5.0)).norm(), 1e-12) << i;
    vertices += corner.feature == ClosestFeature::kVertex;
  }
  EXPECT_EQ(faces, 100);
  EXPECT_EQ(edges, 100);
  EXPECT_EQ(vertices, 100);
}

TEST_F(CubeIndex, SweptSphereInsideTheCubeIsNotClear) {
  // Both ends inside, far from the surface: a surface-only test would miss it.
  EXPECT_FALSE(index_.SweptSphereClear(Vec3(0, 0, 2), Vec3(0.5, 0, 2.5), 0.375));
}

// SweepClear is the sweep's test alone: for ends outside (and clear) it is SweptSphereClear's
// answer, the analytic capsule-box distance; two ends inside touch no triangle, which only the
// end tests of SweptSphereClear refuse.
TEST_F(CubeIndex, SweepClearIsTheSweepBetweenClearEnds) {
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> u(-7.0, 7.0);
  const double r = 0.375;
  int clear = 0, hit = 0;
  for (int i = 0; i < 1000; ++i) {
    const Vec3 a(u(rng), u(rng), u(rng) + 2.5), b(u(rng), u(rng), u(rng) + 2.5);
    if (BoxSignedDistance(box_, a) <= r || BoxSignedDistance(box_, b) <= r) continue;
    const double reference = testing::SegmentBoxDistance(box_, a, b) - r;
    if (std::abs(reference) < 1e-3) continue;
    EXPECT_EQ(index_.SweepClear(a, b, r), reference > 0) << ToString(a) << " " << ToString(b);
    (reference > 0 ? clear : hit)++;
  }
  EXPECT_GT(clear, 100);
  EXPECT_GT(hit, 100);
  EXPECT_TRUE(index_.SweepClear(Vec3(0, 0, 2), Vec3(0.5, 0, 2.5), 0.375));
  EXPECT_THROW(index_.SweepClear(Vec3(0, 0, NAN), Vec3(9, 9, 9), 0.375), std::invalid_argument);
}

TEST_F(CubeIndex, ConcurrentReadersGetTheSerialAnswers) {
  std::vector<Vec3> points;
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> u(-6.0, 6.0);
  for (int i = 0; i < 4000; ++i) points.emplace_back(u(rng), u(rng), u(rng) + 2.5);
  std::vector<double> serial;
  for (const Vec3& p : points)
    serial.push_back(index_.SignedDistance(p) + index_.SweptSphereClearance(p, Vec3(8, 8, 8), 0.2));
  std::vector<double> a(points.size()), b(points.size());
  auto work = [&](std::vector<double>* out) {
    for (size_t i = 0; i < points.size(); ++i) {
      (*out)[i] = index_.SignedDistance(points[i]) +
                  index_.SweptSphereClearance(points[i], Vec3(8, 8, 8), 0.2);
    }
  };
  std::thread t1(work, &a), t2(work, &b);
  t1.join();
  t2.join();
  EXPECT_EQ(a, serial);
  EXPECT_EQ(b, serial);
}

TEST(MeshIndexOpen, OpenSurfaceUsesTheNormalsSideAndUnsignedCollision) {
  // A 2 × 2 plate facing +z.
  auto plate = std::make_shared<const TriangleMesh>(
      std::vector<Vec3>{Vec3(-1, -1, 0), Vec3(1, -1, 0), Vec3(1, 1, 0), Vec3(-1, 1, 0)},
      std::vector<Face>{Face{0, 1, 2}, Face{0, 2, 3}});
  const MeshIndex index(plate);
  EXPECT_NEAR(index.SignedDistance(Vec3(0.2, 0.3, 0.5)), 0.5, 1e-12);
  EXPECT_NEAR(index.SignedDistance(Vec3(0.2, 0.3, -0.5)), -0.5, 1e-12);
  // Behind an open plate is not "inside" anything: the sphere is clear.
  EXPECT_NEAR(index.SphereClearance(Vec3(0, 0, -1.0), 0.375), 1.0 - 0.375, 1e-12);
  EXPECT_TRUE(index.SweptSphereClear(Vec3(0, 0, -1), Vec3(0.5, 0, -1), 0.375));
  EXPECT_FALSE(index.SweptSphereClear(Vec3(0, 0, -1), Vec3(0, 0, 1), 0.375));
}

// Far from the origin a unit step is lost to rounding (3e17 + 1 == 3e17): the ray must still
// be the ray asked for, not a degenerate one CGAL fails an assertion on.
TEST(MeshIndexFar, RayHitsAtCoordinatesBeyondTwoToTheFiftyThird) {
  const MeshIndex index(
      std::make_shared<const TriangleMesh>(MakeCubeMesh(Vec3(-5e16, -5e16, -5e16), 1e17, 1)));
  const auto hit = index.FirstHit(Vec3(3e17, 1e16, 2e16), Vec3(-1, 0, 0));
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->distance, 2.5e17, 1e3);
  EXPECT_NEAR(hit->point.x(), 5e16, 1e3);
  EXPECT_FALSE(index.FirstHit(Vec3(3e17, 1e16, 2e16), Vec3(1, 0, 0)));  // points away
}

TEST(MeshIndexErrors, EmptyAndDegenerateMeshesAreRejected) {
  EXPECT_THROW(MeshIndex(std::make_shared<const TriangleMesh>()), std::invalid_argument);
  auto flat = std::make_shared<const TriangleMesh>(
      std::vector<Vec3>{Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(2, 0, 0)},
      std::vector<Face>{Face{0, 1, 2}});
  try {
    MeshIndex index(flat);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("triangle 0 is degenerate"), std::string::npos);
  }
}

}  // namespace
}  // namespace insp::geometry

namespace insp::geometry {
namespace {

// A polycube: the boundary faces between filled and empty unit voxels, two triangles each,
// outward, with vertices shared by integer coordinates. Concave edges and corners test the
// pseudo-normals (a convex cube cannot: any adjacent face normal gives the right sign there).
TriangleMesh Polycube(const std::vector<std::array<int, 3>>& voxels) {
  std::set<std::array<int, 3>> filled(voxels.begin(), voxels.end());
  std::map<std::array<int, 3>, int> ids;
  std::vector<Vec3> vertices;
  std::vector<Face> faces;
  auto vertex = [&](const std::array<int, 3>& p) {
    const auto [it, inserted] = ids.try_emplace(p, static_cast<int>(vertices.size()));
    if (inserted) vertices.emplace_back(p[0], p[1], p[2]);
    return it->second;
  };
  for (const auto& v : voxels) {
    for (int axis = 0; axis < 3; ++axis) {
      for (int side : {-1, 1}) {
        std::array<int, 3> n = v;
        n[static_cast<size_t>(axis)] += side;
        if (filled.count(n)) continue;
        // Face square on the plane axis = v + (side > 0), spanned by the two other axes.
        const int u = (axis + 1) % 3, w = (axis + 2) % 3;
        std::array<std::array<int, 3>, 4> c;
        for (int k = 0; k < 4; ++k) {
          c[static_cast<size_t>(k)] = v;
          c[static_cast<size_t>(k)][static_cast<size_t>(axis)] += side > 0 ? 1 : 0;
        }
        c[1][static_cast<size_t>(u)] += 1;
        c[2][static_cast<size_t>(u)] += 1;
        c[2][static_cast<size_t>(w)] += 1;
        c[3][static_cast<size_t>(w)] += 1;
        // u × w = axis direction: counter-clockwise seen from +axis; flip for the −axis side.
        const int a = vertex(c[0]), b = vertex(c[1]), d = vertex(c[2]), e = vertex(c[3]);
        if (side > 0) {
          faces.push_back({a, b, d});
          faces.push_back({a, d, e});
        } else {
          faces.push_back({a, d, b});
          faces.push_back({a, e, d});
        }
      }
    }
  }
  return TriangleMesh(std::move(vertices), std::move(faces));
}

TEST(MeshIndexConcave, SignedDistanceOfAnLShapeMatchesTheBoxUnion) {
  // An L of three unit voxels: [0,2]×[0,1]×[0,1] ∪ [0,1]×[1,2]×[0,1]; concave edge along
  // x = 1, y = 1.
  const std::vector<std::array<int, 3>> voxels = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  auto mesh = std::make_shared<const TriangleMesh>(Polycube(voxels));
  const MeshIndex index(mesh);
  const std::vector<Box> boxes = {{Vec3(0, 0, 0), Vec3(2, 1, 1)}, {Vec3(0, 1, 0), Vec3(1, 2, 1)}};
  std::mt19937 rng(23);
  std::uniform_real_distribution<double> u(-0.5, 2.5);
  int near_concave = 0;
  for (int i = 0; i < 20000; ++i) {
    const Vec3 p(u(rng), u(rng), u(rng) - 0.5);
    double outside = kInfinity;
    bool inside = false;
    for (const Box& b : boxes) {
      const double d = testing::BoxSignedDistance(b, p);
      outside = std::min(outside, std::max(d, 0.0));
      inside = inside || d < 0.0;
    }
    if (inside) {
      EXPECT_LT(index.SignedDistance(p), 0.0) << ToString(p);
    } else {
      if (outside < 1e-9) continue;
      EXPECT_NEAR(index.SignedDistance(p), outside, 1e-9) << ToString(p);
      // Outside, in the notch: the closest feature is the concave edge or its end corners.
      if (p.x() > 1 && p.y() > 1 && (p - index.Closest(p).point).norm() > 0) ++near_concave;
    }
  }
  EXPECT_GT(near_concave, 500);
}

}  // namespace
}  // namespace insp::geometry

namespace insp::geometry {
namespace {

TEST(MeshIndexErrors, NonFiniteQueriesAreErrorsNotClearAnswers) {
  auto mesh = std::make_shared<const TriangleMesh>(MakeCubeMesh(Vec3(0, 0, 0), 1.0, 1));
  const MeshIndex index(mesh);
  const Vec3 nan(std::nan(""), 0, 0);
  EXPECT_THROW(index.SignedDistance(nan), std::invalid_argument);
  EXPECT_THROW(index.SphereCollides(nan, 0.3), std::invalid_argument);
  EXPECT_THROW(index.SweptSphereClear(nan, Vec3(5, 5, 5), 0.3), std::invalid_argument);
  EXPECT_THROW(index.SegmentClear(Vec3(5, 5, 5), nan), std::invalid_argument);
  EXPECT_FALSE(index.FirstHit(nan, Vec3(1, 0, 0)));
}

}  // namespace
}  // namespace insp::geometry

namespace insp::geometry {
namespace {

TEST(MeshIndexSharp, SignNearAnAcuteEdgeComesFromThePseudoNormals) {
  // A prism over the triangle (0,0), (1,0), (0,0.2): an 11° blade edge along x = 1, y = 0,
  // like a wing's trailing edge. Near it, the normal of one adjacent face points away from
  // the query point while the point is outside: a face normal alone gives the wrong sign.
  const std::vector<Vec3> v = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 0.2, 0),
                               Vec3(0, 0, 1), Vec3(1, 0, 1), Vec3(0, 0.2, 1)};
  const std::vector<Face> f = {{0, 2, 1}, {3, 4, 5},   // bottom, top caps
                               {0, 1, 4}, {0, 4, 3},   // y = 0 side
                               {1, 2, 5}, {1, 5, 4},   // slanted side
                               {2, 0, 3}, {2, 3, 5}};  // x = 0 side
  auto mesh = std::make_shared<const TriangleMesh>(v, f);
  const MeshIndex index(mesh);
  // Reference: inside the convex prism iff on the inner side of all five planes.
  auto inside = [](const Vec3& p) {
    return p.z() > 0 && p.z() < 1 && p.y() > 0 && p.x() > 0 && 0.2 * p.x() + p.y() < 0.2;
  };
  std::mt19937 rng(29);
  std::uniform_real_distribution<double> ux(0.7, 1.3), uy(-0.15, 0.15), uz(0.1, 0.9);
  int outside_near_edge = 0;
  for (int i = 0; i < 20000; ++i) {
    const Vec3 p(ux(rng), uy(rng), uz(rng));
    const double d = index.SignedDistance(p);
    if (std::abs(d) < 1e-9) continue;
    EXPECT_EQ(d < 0, inside(p)) << ToString(p);
    outside_near_edge += !inside(p) && p.x() > 1.0 ? 1 : 0;
  }
  EXPECT_GT(outside_near_edge, 1000);
}

}  // namespace
}  // namespace insp::geometry

namespace insp::geometry {
namespace {

// Distance from p to the axis-aligned square {x = x0, |y − yc| ≤ h, |z − zc| ≤ h} (analytic:
// the in-plane excess over the square, then Pythagoras with the off-plane offset).
double SquareDistance(const Vec3& p, double x0, double yc, double zc, double h) {
  const double dy = std::max(0.0, std::abs(p.y() - yc) - h);
  const double dz = std::max(0.0, std::abs(p.z() - zc) - h);
  return std::sqrt((p.x() - x0) * (p.x() - x0) + dy * dy + dz * dz);
}

// The thesis' cube [−2.5, 2.5]² × [0, 5] and, apart from it, an open 2 × 2 sheet in the plane
// x = 6 (centre (6, 0, 2), normals +x), appended with vertices of its own.
class CubeAndSheet : public ::testing::Test {
 protected:
  static std::shared_ptr<const TriangleMesh> Make(const std::vector<Vec3>& sheet) {
    const TriangleMesh cube = MakeCubeMesh(Vec3(-2.5, -2.5, 0.0), 5.0, 4);
    std::vector<Vec3> vertices = cube.vertices();
    std::vector<Face> faces = cube.faces();
    const int base = static_cast<int>(vertices.size());
    vertices.insert(vertices.end(), sheet.begin(), sheet.end());
    faces.push_back({base, base + 1, base + 2});
    faces.push_back({base, base + 2, base + 3});
    return std::make_shared<const TriangleMesh>(std::move(vertices), std::move(faces));
  }
  const Box box_{Vec3(-2.5, -2.5, 0.0), Vec3(2.5, 2.5, 5.0)};
  std::shared_ptr<const TriangleMesh> mesh_ =
      Make({Vec3(6, -1, 1), Vec3(6, 1, 1), Vec3(6, 1, 3), Vec3(6, -1, 3)});
  MeshIndex index_{mesh_};
};

TEST_F(CubeAndSheet, EachComponentIsClosedOrOpenOnItsOwn) {
  EXPECT_EQ(index_.components(), 2);
  EXPECT_EQ(index_.closed_components(), 1);
  EXPECT_FALSE(index_.closed());  // not every component
  const int sheet = mesh_->num_triangles() - 1;
  EXPECT_TRUE(index_.ComponentClosed(index_.Component(0)));
  EXPECT_FALSE(index_.ComponentClosed(index_.Component(sheet)));
  EXPECT_EQ(index_.Component(sheet), index_.Component(sheet - 1));
  EXPECT_NE(index_.Component(0), index_.Component(sheet));
}

TEST_F(CubeAndSheet, InsideTheCubeIsInsideDespiteTheOpenSheet) {
  // Hand-worked: (1, 0.5, 2) is 1.5 from the face x = 2.5 (2 from y = 2.5 and from z = 0,
  // 3 from z = 5) and 5 from the sheet.
  const Vec3 p(1.0, 0.5, 2.0);
  ClosestPoint c;
  EXPECT_NEAR(index_.ObstacleDistance(p, &c), -1.5, 1e-12);
  EXPECT_NEAR((c.point - Vec3(2.5, 0.5, 2.0)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(c.distance, 1.5, 1e-12);
  EXPECT_TRUE(index_.Inside(p));
  EXPECT_NEAR(index_.SphereClearance(p, 0.375), -1.875, 1e-12);
  EXPECT_TRUE(index_.SphereCollides(p, 0.375));
  EXPECT_FALSE(index_.SweptSphereClear(p, Vec3(10, 0.5, 2.0), 0.375));
}

TEST_F(CubeAndSheet, NearTheSheetTheDistanceIsTheUnsignedDistanceToTheSquare) {
  // Hand-worked: (6.3, 1.4, 3.2) is 0.3 in front of the plane and 0.4, 0.2 beyond the
  // square's edges y = 1, z = 3: √(0.09 + 0.16 + 0.04) = √0.29.
  const Vec3 corner(6.3, 1.4, 3.2);
  EXPECT_NEAR(index_.ObstacleDistance(corner), std::sqrt(0.29), 1e-12);
  // Behind the sheet (the side away from its normals), 0.2 from it: not inside anything.
  const Vec3 behind(5.8, 0.5, 2.0);
  EXPECT_NEAR(index_.ObstacleDistance(behind), 0.2, 1e-12);
  EXPECT_NEAR(index_.SignedDistance(behind), -0.2, 1e-12);  // the side it is seen from
  EXPECT_FALSE(index_.Inside(behind));
  EXPECT_NEAR(index_.SphereClearance(behind, 0.125), 0.075, 1e-12);
}

TEST_F(CubeAndSheet, ObstacleDistanceIsTheBoxAndSquareReference) {
  // Analytic: min(signed distance to the box, unsigned distance to the square), at 5000
  // seeded points around both.
  std::mt19937 rng(41);
  std::uniform_real_distribution<double> x(-4.0, 8.0), yz(-4.0, 4.0);
  int compared = 0, inside = 0, sheet_nearest = 0;
  for (int i = 0; i < 5000; ++i) {
    const Vec3 p(x(rng), yz(rng), yz(rng) + 2.5);
    const double cube = BoxSignedDistance(box_, p), sheet = SquareDistance(p, 6.0, 0.0, 2.0, 1.0);
    const double reference = std::min(cube, sheet);
    ClosestPoint c;
    const double d = index_.ObstacleDistance(p, &c);
    EXPECT_NEAR(d, reference, 1e-9) << ToString(p);
    EXPECT_NEAR(c.distance, std::abs(reference), 1e-9) << ToString(p);
    EXPECT_NEAR((c.point - p).norm(), c.distance, 1e-12) << ToString(p);
    EXPECT_EQ(index_.Inside(p), cube < 0.0) << ToString(p);
    ++compared;
    inside += cube < 0.0 ? 1 : 0;
    sheet_nearest += sheet < cube ? 1 : 0;
  }
  EXPECT_EQ(compared, 5000);
  EXPECT_GT(inside, 500);  // both terms decide at many points
  EXPECT_GT(sheet_nearest, 500);
}

TEST(MeshIndexComponents, AnOpenSheetInsideAClosedBodyLeavesItsInsideNegative) {
  // The sheet {z = 2.5, |x|, |y| ≤ 1} floats inside the cube [−2.5, 2.5]² × [0, 5].
  const TriangleMesh cube = MakeCubeMesh(Vec3(-2.5, -2.5, 0.0), 5.0, 4);
  std::vector<Vec3> vertices = cube.vertices();
  std::vector<Face> faces = cube.faces();
  const int base = static_cast<int>(vertices.size());
  vertices.insert(vertices.end(),
                  {Vec3(-1, -1, 2.5), Vec3(1, -1, 2.5), Vec3(1, 1, 2.5), Vec3(-1, 1, 2.5)});
  faces.push_back({base, base + 1, base + 2});
  faces.push_back({base, base + 2, base + 3});
  const MeshIndex index(std::make_shared<const TriangleMesh>(vertices, faces));
  // Hand-worked: (0.2, 0.3, 2.7) is 0.2 above the sheet, its nearest triangle, and inside the
  // cube 2.2 from the face y = 2.5 (2.3 from x = 2.5 and z = 5, 2.7 from z = 0).
  const Vec3 p(0.2, 0.3, 2.7);
  EXPECT_NEAR(index.UnsignedDistance(p), 0.2, 1e-12);
  ClosestPoint c;
  EXPECT_NEAR(index.ObstacleDistance(p, &c), -2.2, 1e-12);
  EXPECT_NEAR((c.point - Vec3(0.2, 2.5, 2.7)).norm(), 0.0, 1e-12);
  EXPECT_TRUE(index.Inside(p));
  EXPECT_NEAR(index.SphereClearance(p, 0.375), -2.575, 1e-12);
}

}  // namespace
}  // namespace insp::geometry
