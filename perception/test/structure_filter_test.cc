#include "insp/perception/structure_filter.h"

#include <gtest/gtest.h>

#include <memory>
#include <random>

#include "insp/geometry/mesh_index.h"
#include "insp/geometry/scenes.h"

namespace insp::perception {
namespace {

using geometry::Vec3;
using Label = StructureFilter::Label;

// A tilted, subdivided cube: no face is axis-aligned, so the grid's cells cut the triangles
// at every angle.
std::shared_ptr<const geometry::TriangleMesh> TiltedCube() {
  const geometry::TriangleMesh cube = geometry::MakeCubeMesh(Vec3(-2, -2, -2), 4.0, 3);
  const geometry::Mat3 r = geometry::RotationFromRollPitchYaw(0.3, 0.5, 0.2);
  std::vector<Vec3> v;
  for (const Vec3& p : cube.vertices()) v.push_back(r * p + Vec3(0, 0, 5));
  return std::make_shared<geometry::TriangleMesh>(v, cube.faces());
}

TEST(StructureFilter, DefaultOptionsAreValidAndBadOnesThrow) {
  std::string why;
  EXPECT_TRUE(StructureFilterOptions{}.IsValid(&why)) << why;
  StructureFilterOptions bad;
  bad.cell_size_m = -1.0;
  try {
    StructureFilter f(*TiltedCube(), 0.0, bad);
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(),
                 "structure filter options: structure cell_size_m must be finite and > 0");
  }
  EXPECT_THROW(StructureFilter(*TiltedCube(), std::nan(""), {}), std::invalid_argument);
}

// Points sampled on the mesh (uniform barycentric) and moved off it by less than the
// tolerance are dropped; moved by more along the outward normal, they are kept.
TEST(StructureFilter, ReturnsOnTheMeshAreDropped) {
  const auto mesh = TiltedCube();
  StructureFilterOptions o;
  o.tolerance_m = 0.15;
  const StructureFilter filter(*mesh, -10.0, o);
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  int dropped = 0, kept = 0;
  for (int i = 0; i < 20000; ++i) {
    const geometry::Triangle& t = mesh->triangle(i % mesh->num_triangles());
    double a = u(rng), b = u(rng);
    if (a + b > 1.0) a = 1.0 - a, b = 1.0 - b;
    const Vec3 on = t.a + a * (t.b - t.a) + b * (t.c - t.a);
    const Vec3 near = on + 0.149 * u(rng) * Vec3(g(rng), g(rng), g(rng)).normalized();
    if (filter.Classify(near) == Label::kStructure) ++dropped;
    // analytic: a convex solid's outward normal ray leaves every face; at 0.16 m from the
    // surface point the distance to the solid is 0.16 m.
    const Vec3 off = on + 0.16 * t.normal;
    if (filter.Classify(off) == Label::kUnknown) ++kept;
  }
  EXPECT_EQ(dropped, 20000);
  EXPECT_EQ(kept, 20000);
}

// The reference is CGAL's AABB tree (MeshIndex), independent of the filter's grid.
TEST(StructureFilter, AgreesWithTheAabbTreeDistance) {
  const auto mesh = TiltedCube();
  const geometry::MeshIndex index(mesh);
  for (double tol : {0.05, 0.15, 0.6}) {
    StructureFilterOptions o;
    o.tolerance_m = tol;
    o.cell_size_m = 0.4;
    const StructureFilter filter(*mesh, -10.0, o);
    std::mt19937_64 rng(9);
    std::uniform_real_distribution<double> u(-4.5, 4.5);
    int near = 0, far = 0;
    for (int i = 0; i < 20000; ++i) {
      const Vec3 p(u(rng), u(rng), 5.0 + u(rng));
      const double d = index.UnsignedDistance(p);
      if (std::abs(d - tol) < 1e-9) continue;  // on the threshold: either answer is right
      const bool want = d <= tol;
      ASSERT_EQ(filter.Classify(p) == Label::kStructure, want)
          << geometry::ToString(p) << " d " << d;
      if (want) {
        EXPECT_NEAR(filter.NearStructureDistance(p), d, 1e-9);
        ++near;
      } else {
        EXPECT_GT(filter.NearStructureDistance(p), tol);
        ++far;
      }
    }
    EXPECT_GT(near, 100) << tol;
    EXPECT_GT(far, 1000) << tol;
  }
}

TEST(StructureFilter, GroundReturnsAreDropped) {
  StructureFilterOptions o;
  o.ground_tolerance_m = 0.1;
  const StructureFilter filter(*TiltedCube(), 0.5, o);
  EXPECT_EQ(filter.Classify(Vec3(20, 0, 0.6)), Label::kGround);  // 0.1 above: on it
  EXPECT_EQ(filter.Classify(Vec3(20, 0, 0.2)), Label::kGround);  // below (noise): ground
  EXPECT_EQ(filter.Classify(Vec3(20, 0, 0.61)), Label::kUnknown);
  EXPECT_THROW(filter.Classify(Vec3(std::nan(""), 0, 0)), std::invalid_argument);
  EXPECT_GT(filter.cells(), 0u);
  EXPECT_GE(filter.references(), filter.cells());
}

}  // namespace
}  // namespace insp::perception
