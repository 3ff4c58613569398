#include "insp/geometry/scenes.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <random>

#include "insp/geometry/mesh_io.h"

namespace insp::geometry {
namespace {

// Independent closedness check: every directed edge appears once and its reverse once.
bool EveryEdgeHasItsTwin(const TriangleMesh& mesh) {
  std::map<std::pair<int, int>, int> directed;
  for (const Face& f : mesh.faces()) {
    for (int k = 0; k < 3; ++k)
      ++directed[{f[static_cast<size_t>(k)], f[static_cast<size_t>((k + 1) % 3)]}];
  }
  for (const auto& [edge, count] : directed) {
    if (count != 1) return false;
    const auto twin = directed.find({edge.second, edge.first});
    if (twin == directed.end() || twin->second != 1) return false;
  }
  return true;
}

class Scene : public ::testing::TestWithParam<std::string> {};

TEST_P(Scene, ClosedOutwardAndValid) {
  const World w = MakeBuiltinScene(GetParam());
  EXPECT_TRUE(w.mesh_report.closed);
  EXPECT_TRUE(w.mesh_report.outward_oriented);
  EXPECT_EQ(w.mesh_report.self_intersections, 0);
  EXPECT_EQ(w.mesh_report.components, 1);
  EXPECT_TRUE(EveryEdgeHasItsTwin(*w.mesh));
  EXPECT_GT(SignedVolume(*w.mesh), 0.0);
  EXPECT_GE(w.mesh->bounding_box().min.z(), w.ground_z - 1e-9);
  EXPECT_TRUE(w.workspace.Contains(w.mesh->bounding_box().min + Vec3(0, 0, 1e-9)));
  EXPECT_TRUE(w.workspace.Contains(w.mesh->bounding_box().max));
  for (const Ellipsoid& e : w.obstacles) {
    // Obstacles stand in free space inside the workspace, clear of the structure.
    for (int i = 0; i <= 20; ++i) {
      for (int j = 0; j < 40; ++j) {
        const double theta = M_PI * i / 20, phi = M_PI * j / 20;
        const Vec3 unit(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                        std::cos(theta));
        const Vec3 q = e.centre + e.rotation * unit.cwiseProduct(e.radii);
        ASSERT_GT(w.index->SignedDistance(q), 0.0) << e.name << " touches the structure";
      }
    }
    EXPECT_TRUE(w.workspace.Contains(e.centre)) << e.name;
    EXPECT_LT((w.index->Closest(e.centre).point - e.centre).norm(), 8.0)
        << e.name << " is too far to matter";
  }
}

// Solids stand in the workspace, closed, clear of the structure by more than the drone's
// diameter (2 × 0.375 m) plus a margin, and near enough to matter. Brute force: the structure's
// distance at each solid's vertices, triangle centroids and seeded points on its triangles, and
// the solids' distance at every structure vertex.
TEST_P(Scene, SolidsAreClosedAndClearOfTheStructure) {
  const World w = MakeBuiltinScene(GetParam());
  if (w.solids.empty()) {
    EXPECT_EQ(w.solids_index, nullptr);
    return;
  }
  ASSERT_NE(w.solids_index, nullptr);
  EXPECT_TRUE(w.solids_index->closed());
  const double kClear = 2 * 0.375 + 0.25;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int compared = 0;
  for (const SolidObstacle& s : w.solids) {
    EXPECT_TRUE(EveryEdgeHasItsTwin(s.mesh)) << s.name;
    EXPECT_GT(SignedVolume(s.mesh), 0.0) << s.name;
    double nearest = kInfinity;
    std::vector<Vec3> samples = s.mesh.vertices();
    for (const Triangle& t : s.mesh.triangles()) {
      samples.push_back(t.centroid);
      for (int k = 0; k < 20; ++k) {
        double a = u(rng), b = u(rng);
        if (a + b > 1.0) a = 1.0 - a, b = 1.0 - b;
        samples.push_back(t.a + a * (t.b - t.a) + b * (t.c - t.a));
      }
    }
    for (const Vec3& q : samples) {
      EXPECT_TRUE(w.workspace.Contains(q)) << s.name << " leaves the workspace at " << ToString(q);
      EXPECT_GE(q.z(), w.ground_z - 1e-9) << s.name;
      nearest = std::min(nearest, w.index->ObstacleDistance(q));
      ++compared;
    }
    EXPECT_GT(nearest, kClear) << s.name << " is " << nearest << " m from the structure";
    // Its enclosing ellipsoid — what a controller told the obstacles avoids — is clear of the
    // structure too (the ellipsoid scenes' standard above), so knowing it hides no view that
    // the solid leaves open for a reason the structure does not give.
    double enclosing_nearest = kInfinity;
    const Ellipsoid& e = s.enclosing;
    for (int i = 0; i <= 20; ++i) {
      for (int j = 0; j < 40; ++j) {
        const double theta = M_PI * i / 20, phi = M_PI * j / 20;
        const Vec3 unit(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                        std::cos(theta));
        const Vec3 q = e.centre + e.rotation * unit.cwiseProduct(e.radii);
        enclosing_nearest = std::min(enclosing_nearest, w.index->SignedDistance(q));
      }
    }
    EXPECT_GT(enclosing_nearest, 0.0) << s.name << "'s enclosing ellipsoid touches the structure";

    EXPECT_LT(nearest, 8.0) << s.name << " is too far to matter";
  }
  double structure_to_solids = kInfinity;
  for (const Vec3& v : w.mesh->vertices())
    structure_to_solids = std::min(structure_to_solids, w.solids_index->ObstacleDistance(v));
  EXPECT_GT(structure_to_solids, kClear);
  EXPECT_GT(compared, 0);
}

INSTANTIATE_TEST_SUITE_P(Builtin, Scene,
                         ::testing::Values("cube", "cube-clutter", "aircraft", "aircraft-tail",
                                           "aircraft-clutter", "cube-clutter-mesh",
                                           "aircraft-hangar"));

// The solid scenes keep their ellipsoid twins' layout. Hand-worked: every solid is symmetric
// about its twin's centre — a box, a 24-sided prism (vertices at 0°, 90°, 180°, 270°), the
// platform's deck over four posts placed symmetrically, the stair truck's flight above the
// middle of a longer chassis — so its bounding box is centred there (on the ground plan for
// the aircraft, whose solids stand on the ground below the ellipsoids' centres).
TEST(Scenes, SolidScenesFollowTheirEllipsoidTwins) {
  const World mesh = MakeBuiltinScene("cube-clutter-mesh");
  const World clutter = MakeBuiltinScene("cube-clutter");
  EXPECT_TRUE(mesh.obstacles.empty());
  ASSERT_EQ(mesh.solids.size(), clutter.obstacles.size());
  for (size_t i = 0; i < mesh.solids.size(); ++i) {
    EXPECT_EQ(mesh.solids[i].name, clutter.obstacles[i].name);
    EXPECT_NEAR((mesh.solids[i].mesh.bounding_box().Centre() - clutter.obstacles[i].centre).norm(),
                0.0, 1e-9)
        << mesh.solids[i].name;
  }
  EXPECT_EQ(mesh.mesh->vertices(), clutter.mesh->vertices());

  const World hangar = MakeBuiltinScene("aircraft-hangar");
  const World aircraft = MakeBuiltinScene("aircraft-clutter");
  EXPECT_TRUE(hangar.obstacles.empty());
  std::map<std::string, Vec3> twin;
  for (const Ellipsoid& e : aircraft.obstacles) twin[e.name] = e.centre;
  twin["stair truck"] = twin["stairs"];
  std::vector<std::string> names;
  for (const SolidObstacle& s : hangar.solids) {
    names.push_back(s.name);
    ASSERT_TRUE(twin.count(s.name)) << s.name;
    const Vec3 d = s.mesh.bounding_box().Centre() - twin[s.name];
    EXPECT_NEAR(d.head<2>().norm(), 0.0, 1e-9) << s.name;
  }
  EXPECT_EQ(names, (std::vector<std::string>{"stair truck", "tug", "work platform", "mechanic 1",
                                             "mechanic 2", "inspector"}));
  // hand-worked: 96 triangles per person (24 segments), 12 per box, the platform 12 + 4 · 96.
  EXPECT_EQ(hangar.solids[3].mesh.num_triangles(), 96);
  EXPECT_EQ(hangar.solids[2].mesh.num_triangles(), 12 + 4 * 96);
  EXPECT_EQ(hangar.solids_index->mesh().num_triangles(), 24 + 12 + 396 + 3 * 96);
}

TEST(Scenes, CubeIsTheThesisCube) {
  const World w = MakeBuiltinScene("cube");
  EXPECT_EQ(w.mesh->num_triangles(), 6 * 32);
  EXPECT_NEAR(w.mesh->surface_area(), 150.0, 1e-9);
  EXPECT_TRUE(w.mesh->bounding_box().min.isApprox(Vec3(-2.5, -2.5, 0)));
  EXPECT_TRUE(w.mesh->bounding_box().max.isApprox(Vec3(2.5, 2.5, 5)));
  for (const Triangle& t : w.mesh->triangles()) EXPECT_NEAR(t.area, 150.0 / 192, 1e-12);
  EXPECT_TRUE(w.obstacles.empty());
  EXPECT_EQ(MakeBuiltinScene("cube-clutter").obstacles.size(), 4u);
}

TEST(Scenes, AircraftHasRealisticSizeAndDetail) {
  const World w = MakeBuiltinScene("aircraft");
  const Vec3 size = w.mesh->bounding_box().Size();
  EXPECT_GE(w.mesh->num_triangles(), 20000);
  EXPECT_NEAR(size.x(), 37.0, 2.0);                        // length
  EXPECT_NEAR(size.y(), 34.0, 2.0);                        // span
  EXPECT_NEAR(w.mesh->bounding_box().max.z(), 12.0, 1.0);  // height above the ground
  EXPECT_GT(w.mesh->bounding_box().min.z(), 0.5);          // no part touches the ground
  const World tail = MakeBuiltinScene("aircraft-tail");
  EXPECT_LT(tail.mesh->num_triangles(), w.mesh->num_triangles());
  EXPECT_GT(tail.mesh->num_triangles(), 1000);
  EXPECT_GE(MakeBuiltinScene("aircraft-clutter").obstacles.size(), 6u);
}

TEST(Scenes, Deterministic) {
  for (const std::string name :
       {"cube-clutter", "aircraft-tail", "aircraft", "cube-clutter-mesh"}) {
    const World a = MakeBuiltinScene(name), b = MakeBuiltinScene(name);
    EXPECT_EQ(a.mesh->vertices(), b.mesh->vertices()) << name;
    EXPECT_EQ(a.mesh->faces(), b.mesh->faces()) << name;
    ASSERT_EQ(a.obstacles.size(), b.obstacles.size());
    for (size_t i = 0; i < a.obstacles.size(); ++i)
      EXPECT_EQ(a.obstacles[i].centre, b.obstacles[i].centre);
    ASSERT_EQ(a.solids.size(), b.solids.size());
    for (size_t i = 0; i < a.solids.size(); ++i) {
      EXPECT_EQ(a.solids[i].mesh.vertices(), b.solids[i].mesh.vertices());
      EXPECT_TRUE(a.solids[i].enclosing.SameShapeAs(b.solids[i].enclosing));
    }
  }
}

TEST(Scenes, SavedFilesLoadBackAsTheSameSolid) {
  const World w = MakeBuiltinScene("aircraft-tail");
  for (const std::string ext : {".stl", ".obj", ".ply"}) {
    const std::string path =
        (std::filesystem::path(::testing::TempDir()) / ("tail" + ext)).string();
    WriteMeshFile(*w.mesh, path);
    MeshLoadOptions o;
    o.up_axis = UpAxis::kZ;
    const RepairedMesh back = LoadMesh(path, o);
    EXPECT_EQ(back.mesh.num_triangles(), w.mesh->num_triangles()) << ext;
    EXPECT_TRUE(back.report.closed) << ext;
    EXPECT_NEAR(back.mesh.surface_area(), w.mesh->surface_area(), 1e-3 * w.mesh->surface_area())
        << ext;
  }
}

TEST(Scenes, UnknownNameListsTheKnownOnes) {
  try {
    MakeBuiltinScene("boeing");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(),
                 "unknown scene 'boeing' (built-in scenes: cube, cube-clutter, aircraft, "
                 "aircraft-tail, aircraft-clutter, cube-clutter-mesh, aircraft-hangar)");
  }
}

}  // namespace
}  // namespace insp::geometry
