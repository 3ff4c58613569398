#include "insp/geometry/mesh_repair.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>

#include "insp/geometry/mesh_index.h"
#include "insp/geometry/scenes.h"

namespace insp::geometry {
namespace {

const TriangleMesh& Cube() {
  static const TriangleMesh cube = MakeCubeMesh(Vec3(-2.5, -2.5, 0), 5.0, 4);
  return cube;
}

TriangleMesh WithFaces(const TriangleMesh& mesh, std::vector<Face> faces) {
  return TriangleMesh(mesh.vertices(), std::move(faces));
}

TEST(RepairOptions, DefaultsValidBadValuesNamed) {
  std::string why;
  EXPECT_TRUE(RepairOptions{}.IsValid(&why));
  RepairOptions o;
  o.max_hole_edges = 2;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "max_hole_edges (2) must be at least 3");
}

TEST(Repair, CleanCubeIsUntouched) {
  const RepairedMesh r = RepairMesh(Cube());
  EXPECT_TRUE(r.report.closed);
  EXPECT_TRUE(r.report.outward_oriented);
  EXPECT_EQ(r.report.components_closed, 1);
  EXPECT_EQ(r.report.self_intersections, 0);
  EXPECT_EQ(r.report.boundary_edges, 0);
  EXPECT_EQ(r.report.faces_reoriented, 0);
  EXPECT_EQ(r.mesh.faces(), Cube().faces());
  EXPECT_TRUE(r.report.warnings.empty());
}

TEST(Repair, FlippedFacesAreReorientedOutward) {
  std::vector<Face> faces = Cube().faces();
  std::mt19937 rng(1);
  int flipped = 0;
  for (Face& f : faces) {
    if (rng() % 3 == 0) {
      std::swap(f[1], f[2]);
      ++flipped;
    }
  }
  const RepairedMesh r = RepairMesh(WithFaces(Cube(), faces));
  EXPECT_TRUE(r.report.closed);
  EXPECT_TRUE(r.report.outward_oriented);
  EXPECT_NEAR(SignedVolume(r.mesh), 125.0, 1e-9);
  EXPECT_EQ(r.report.faces_reoriented, flipped);
  // Every face normal points away from the cube's centre.
  for (const Triangle& t : r.mesh.triangles())
    EXPECT_GT(t.normal.dot(t.centroid - Vec3(0, 0, 2.5)), 0);
}

TEST(Repair, AnInsideOutCubeIsTurnedOutward) {
  std::vector<Face> faces = Cube().faces();
  for (Face& f : faces) std::swap(f[1], f[2]);
  const RepairedMesh r = RepairMesh(WithFaces(Cube(), faces));
  EXPECT_TRUE(r.report.outward_oriented);
  EXPECT_EQ(r.report.faces_reoriented, 192);
  EXPECT_NEAR(SignedVolume(r.mesh), 125.0, 1e-9);
}

TEST(Repair, AMissingFaceIsAHoleThatGetsFilled) {
  std::vector<Face> faces;
  for (int i = 0; i < Cube().num_triangles(); ++i) {
    if (Cube().triangle(i).normal.z() < 0.9)
      faces.push_back(Cube().faces()[static_cast<size_t>(i)]);
  }
  const RepairedMesh r = RepairMesh(WithFaces(Cube(), faces));
  EXPECT_EQ(r.report.boundary_edges, 16);  // the rim of the top face: 4 sides × 4 edges
  EXPECT_EQ(r.report.holes, 1);
  EXPECT_EQ(r.report.holes_filled, 1);
  EXPECT_TRUE(r.report.closed);
  EXPECT_TRUE(r.report.outward_oriented);
  EXPECT_NEAR(SignedVolume(r.mesh), 125.0, 1e-6);
  EXPECT_NEAR(r.mesh.surface_area(), 150.0, 1e-6);
  // Every face is a real triangle: the result can be indexed and queried.
  for (const Triangle& t : r.mesh.triangles()) EXPECT_GT(t.area, 0.0);
  const MeshIndex index(std::make_shared<const TriangleMesh>(r.mesh));
  EXPECT_NEAR(index.SignedDistance(Vec3(0.3, 0.2, 6.0)), 1.0, 1e-9);
  EXPECT_LT(index.SignedDistance(Vec3(0.3, 0.2, 4.9)), 0.0);
}

TEST(Repair, AStraySheetIsNotCappedIntoAShell) {
  // The cube plus one loose triangle beside it: the triangle's rim is a 3-edge "hole" whose
  // area is all of its piece. It stays an open sheet; the cube stays intact.
  std::vector<Vec3> vertices = Cube().vertices();
  std::vector<Face> faces = Cube().faces();
  const int base = static_cast<int>(vertices.size());
  vertices.insert(vertices.end(), {Vec3(4, 0, 0), Vec3(5, 0, 0), Vec3(4, 1, 0.5)});
  faces.push_back({base, base + 1, base + 2});
  const RepairedMesh r = RepairMesh(TriangleMesh(vertices, faces));
  EXPECT_EQ(r.report.holes, 1);
  EXPECT_EQ(r.report.holes_filled, 0);
  EXPECT_EQ(r.mesh.num_triangles(), 193);
  EXPECT_FALSE(r.report.closed);
  EXPECT_EQ(r.report.components, 2);
  EXPECT_EQ(r.report.components_closed, 1);  // the cube; the stray triangle is open
  ASSERT_FALSE(r.report.warnings.empty());
  EXPECT_NE(r.report.warnings[0].find("1 of 2 components"), std::string::npos)
      << r.report.warnings[0];
  // The stray triangle does not open the cube: a point inside it is inside (hand-worked:
  // (0, 0, 1) is 1 above the bottom face z = 0, 2.5 from the sides, 4 from the top).
  const MeshIndex index(std::make_shared<const TriangleMesh>(r.mesh));
  EXPECT_NEAR(index.ObstacleDistance(Vec3(0, 0, 1)), -1.0, 1e-12);
}

TEST(Repair, LargeHolesStayOpenWithAWarningAndKeepTheNormalsSide) {
  // Only the top face: an open plate. Filling its rim would invent a surface.
  std::vector<Face> faces;
  for (int i = 0; i < Cube().num_triangles(); ++i) {
    if (Cube().triangle(i).normal.z() > 0.9)
      faces.push_back(Cube().faces()[static_cast<size_t>(i)]);
  }
  std::vector<Face> flipped = faces;
  for (size_t i = 0; i < 5; ++i) std::swap(flipped[i][1], flipped[i][2]);  // a minority flipped
  const RepairedMesh r = RepairMesh(WithFaces(Cube(), flipped));
  EXPECT_FALSE(r.report.closed);
  EXPECT_EQ(r.report.holes_filled, 0);
  EXPECT_EQ(r.report.holes_left, 1);
  ASSERT_FALSE(r.report.warnings.empty());
  EXPECT_NE(r.report.warnings[0].find("not closed"), std::string::npos);
  for (const Triangle& t : r.mesh.triangles())
    EXPECT_NEAR(t.normal.z(), 1.0, 1e-12);  // majority kept
}

TEST(Repair, DuplicateAndDegenerateFacesAreRemoved) {
  std::vector<Face> faces = Cube().faces();
  faces.push_back(faces[0]);
  faces.push_back({faces[1][0], faces[1][2], faces[1][1]});  // same face, other orientation
  faces.push_back({faces[2][0], faces[2][0], faces[2][1]});  // repeated vertex
  const RepairedMesh r = RepairMesh(WithFaces(Cube(), faces));
  EXPECT_EQ(r.report.duplicate_faces, 2);
  EXPECT_EQ(r.report.degenerate_faces, 1);
  EXPECT_EQ(r.report.faces_removed, 3);
  EXPECT_EQ(r.mesh.num_triangles(), 192);
  EXPECT_TRUE(r.report.closed);
}

// Corners on the line through the origin along (1, 3, 5), exactly: a = 11·2⁻⁵⁷·b and c = 2·b
// in doubles. Rounding b − a breaks the proportion, so the floating-point area is not zero;
// CGAL's ray intersection fails an assertion on such a needle (found by fuzz_mesh).
std::vector<Vec3> NeedleCorners() {
  const Vec3 b(1, 3, 5);
  return {std::ldexp(11.0, -57) * b, b, 2.0 * b};
}

TEST(Repair, ANeedleWithAFloatingPointAreaIsDegenerate) {
  std::vector<Vec3> vertices = Cube().vertices();
  std::vector<Face> faces = Cube().faces();
  const int first = static_cast<int>(vertices.size());
  for (const Vec3& v : NeedleCorners()) vertices.push_back(v);
  faces.push_back({first, first + 1, first + 2});
  const TriangleMesh soup(std::move(vertices), std::move(faces));
  ASSERT_GT(soup.triangle(soup.num_triangles() - 1).area, 0.0);  // what the old test saw
  const RepairedMesh r = RepairMesh(soup);
  EXPECT_EQ(r.report.degenerate_faces, 1);
  EXPECT_EQ(r.report.faces_removed, 1);
  EXPECT_EQ(r.mesh.num_triangles(), 192);
  EXPECT_TRUE(r.report.closed);
  // The index refuses the needle itself rather than meet it in a ray query.
  const std::vector<Vec3> corners = NeedleCorners();
  const auto needle = std::make_shared<const TriangleMesh>(corners, std::vector<Face>{{0, 1, 2}});
  EXPECT_THROW(MeshIndex index(needle), std::invalid_argument);
}

TEST(Repair, SplitSeamsAreStitched) {
  // Give the top face its own copies of its vertices: the seam is a doubled border.
  std::vector<Vec3> vertices = Cube().vertices();
  std::vector<Face> faces = Cube().faces();
  std::map<int, int> copy;
  for (size_t i = 0; i < faces.size(); ++i) {
    if (Cube().triangles()[i].normal.z() < 0.9) continue;
    for (int& v : faces[i]) {
      if (!copy.count(v)) {
        copy[v] = static_cast<int>(vertices.size());
        vertices.push_back(vertices[static_cast<size_t>(v)]);
      }
      v = copy[v];
    }
  }
  const RepairedMesh r = RepairMesh(TriangleMesh(vertices, faces));
  EXPECT_EQ(r.report.boundary_edges, 32);  // both sides of the seam
  EXPECT_TRUE(r.report.closed);
  EXPECT_EQ(r.report.holes_filled, 0);  // merged, not filled
  EXPECT_NEAR(SignedVolume(r.mesh), 125.0, 1e-9);
}

TEST(Repair, NonManifoldEdgesAreReported) {
  // Two cubes sharing one edge line with a fin: add a triangle on an existing cube edge.
  std::vector<Vec3> vertices = Cube().vertices();
  std::vector<Face> faces = Cube().faces();
  const Face f0 = faces[0];
  vertices.push_back(Vec3(0, 0, -3));
  faces.push_back({f0[0], f0[1], static_cast<int>(vertices.size()) - 1});
  const RepairedMesh r = RepairMesh(TriangleMesh(vertices, faces));
  EXPECT_EQ(r.report.non_manifold_edges, 1);
  EXPECT_TRUE(r.report.manifold);  // the output is split into manifold pieces
}

TEST(Repair, NothingUsableIsAnError) {
  const TriangleMesh flat({Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(2, 0, 0)}, {Face{0, 1, 2}});
  EXPECT_THROW(RepairMesh(flat), MeshLoadError);
}

}  // namespace
}  // namespace insp::geometry
