// Vertex clustering checked against what it must keep, worked out for flat shapes: a plane
// stays in its plane with its area, the two skins of a plate far thinner than a cell stay two
// skins, every face is the image of an input face, and a small mesh is left as it is.
#include "insp/geometry/simplify.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

namespace insp::geometry {
namespace {

// An n × n grid of squares (two triangles each) of side `size` at height z, normal ±z.
void AddSheet(int n, double size, double z, bool up, std::vector<Vec3>* v, std::vector<Face>* f) {
  const int base = static_cast<int>(v->size());
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) v->emplace_back(size * i / n, size * j / n, z);
  const auto at = [&](int i, int j) { return base + j * (n + 1) + i; };
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      if (up) {
        f->push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
        f->push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
      } else {
        f->push_back({at(i, j), at(i + 1, j + 1), at(i + 1, j)});
        f->push_back({at(i, j), at(i, j + 1), at(i + 1, j + 1)});
      }
    }
  }
}

TEST(SimplifyByClustering, APlaneStaysInItsPlaneWithItsAreaNearTheTarget) {
  std::vector<Vec3> v;
  std::vector<Face> f;
  AddSheet(100, 20.0, 1.5, true, &v, &f);  // 20,000 triangles, 400 m²
  const TriangleMesh mesh(v, f);
  const SimplifiedMesh s = SimplifyByClustering(mesh, 2000);
  EXPECT_GE(s.mesh.num_triangles(), 1400);
  EXPECT_LE(s.mesh.num_triangles(), 2600);
  EXPECT_NEAR(s.mesh.surface_area(), 400.0, 0.1 * 400.0);
  for (const Vec3& p : s.mesh.vertices()) EXPECT_NEAR(p.z(), 1.5, 1e-12);
  for (int t = 0; t < s.mesh.num_triangles(); ++t)
    EXPECT_GT(s.mesh.triangle(t).normal.z(), 0.99) << "face " << t << " flipped";
  ASSERT_EQ(s.face_of.size(), mesh.faces().size());
  std::vector<int> images(static_cast<size_t>(s.mesh.num_triangles()), 0);
  for (int g : s.face_of) {
    ASSERT_GE(g, -1);
    ASSERT_LT(g, s.mesh.num_triangles());
    if (g >= 0) ++images[static_cast<size_t>(g)];
  }
  for (int t = 0; t < s.mesh.num_triangles(); ++t)
    EXPECT_GT(images[static_cast<size_t>(t)], 0) << "face " << t << " comes from no input face";
  // Every vertex moved less than a cell's diagonal: inside the sheet grown by that.
  const double reach = std::sqrt(3.0) * s.cell;
  for (const Vec3& p : s.mesh.vertices()) {
    EXPECT_GE(p.x(), -reach);
    EXPECT_LE(p.x(), 20.0 + reach);
  }
}

TEST(SimplifyByClustering, ThePlatesTwoSkinsStayTwoSkinsFarThinnerThanACell) {
  std::vector<Vec3> v;
  std::vector<Face> f;
  AddSheet(60, 10.0, 0.02, true, &v, &f);   // the top skin, normal +z
  AddSheet(60, 10.0, 0.0, false, &v, &f);   // the bottom one, 2 cm below, normal −z
  const TriangleMesh mesh(v, f);            // 14,400 triangles, 200 m²
  const SimplifiedMesh s = SimplifyByClustering(mesh, 800);
  ASSERT_GT(s.cell, 0.02 * 10);
  double up = 0.0, down = 0.0;
  for (int t = 0; t < s.mesh.num_triangles(); ++t) {
    const Triangle& tri = s.mesh.triangle(t);
    if (tri.normal.z() > 0.99) up += tri.area;
    if (tri.normal.z() < -0.99) down += tri.area;
  }
  EXPECT_NEAR(up, 100.0, 15.0);
  EXPECT_NEAR(down, 100.0, 15.0);
}

TEST(SimplifyByClustering, ASmallMeshIsLeftAsItIsAndATinyTargetRefused) {
  std::vector<Vec3> v;
  std::vector<Face> f;
  AddSheet(4, 1.0, 0.0, true, &v, &f);
  const TriangleMesh mesh(v, f);
  const SimplifiedMesh s = SimplifyByClustering(mesh, 1000);
  EXPECT_EQ(s.mesh.num_triangles(), mesh.num_triangles());
  EXPECT_EQ(s.mesh.vertices(), mesh.vertices());
  for (size_t i = 0; i < s.face_of.size(); ++i) EXPECT_EQ(s.face_of[i], static_cast<int>(i));
  EXPECT_THROW(SimplifyByClustering(mesh, 3), std::invalid_argument);
}

}  // namespace
}  // namespace insp::geometry
