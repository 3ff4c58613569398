#include "insp/geometry/world.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "insp/geometry/mesh_io.h"
#include "insp/geometry/scenes.h"

namespace insp::geometry {
namespace {

namespace fs = std::filesystem;

class WorldFile : public ::testing::Test {
 protected:
  void SetUp() override {
    // Its own directory: ctest runs each case as its own process, two at a time.
    dir_ = fs::path(::testing::TempDir()) / ("world_test-" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    // The cube in millimetres, as a user's CAD export would be.
    const TriangleMesh cube = MakeCubeMesh(Vec3(-2500, -2500, 0), 5000, 4);
    WriteMeshFile(cube, (dir_ / "cube_mm.stl").string());
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Write(const std::string& name, const std::string& text) {
    const std::string path = (dir_ / name).string();
    std::ofstream(path) << text;
    return path;
  }
  std::string Error(const std::string& yaml) {
    try {
      LoadWorld(Write("bad.yaml", yaml));
    } catch (const std::exception& e) {
      return e.what();
    }
    return "";
  }
  fs::path dir_;
};

TEST_F(WorldFile, LoadsMeshUnitsObstaclesAndDefaultWorkspace) {
  const World w = LoadWorld(Write("site.yaml", R"(
name: hangar 3
mesh: cube_mm.stl
units: mm
up_axis: z
workspace_margin: 4.0
obstacles:
  - {name: person, centre: [4, 0, 0.9], radii: [0.3, 0.3, 0.9]}
  - {name: crane, center: [0, 0, 8], radii: [2, 0.5, 0.5], rpy_deg: [0, 0, 90]}
)"));
  EXPECT_EQ(w.name, "hangar 3");
  EXPECT_EQ(w.mesh->num_triangles(), 192);
  EXPECT_NEAR(w.mesh->surface_area(), 150.0, 1e-6);
  EXPECT_TRUE(w.mesh_report.closed);
  ASSERT_EQ(w.obstacles.size(), 2u);
  EXPECT_EQ(w.obstacles[0].name, "person");
  // The crane is turned 90° about z: its long axis lies along y.
  EXPECT_NEAR(w.obstacles[1].BoundingBox().Size().y(), 4.0, 1e-9);
  // Default workspace: the mesh box grown by the margin, not below the ground (z = 0 here).
  EXPECT_TRUE(w.workspace.min.isApprox(Vec3(-6.5, -6.5, 0.0)));
  EXPECT_TRUE(w.workspace.max.isApprox(Vec3(6.5, 6.5, 9.0)));
}

// A world file bundled for sending, unpacked elsewhere, is the same world: the bundle holds the
// mesh (from a sub-folder, renamed in the YAML) and the file the mesh refers to.
TEST_F(WorldFile, ABundleUnpackedElsewhereIsTheSameWorld) {
  fs::create_directories(dir_ / "cad");
  // A unit square of two triangles in OBJ, in centimetres, with its material library.
  Write("cad/panel.obj",
        "mtllib panel.mtl\nv 0 0 0\nv 100 0 0\nv 100 100 0\nv 0 100 0\n"
        "usemtl grey\nf 1 2 3\nf 1 3 4\n");
  Write("cad/panel.mtl", "newmtl grey\nKd 0.5 0.5 0.5\n");
  const std::string yaml = Write("panel.yaml", R"(
mesh: cad/panel.obj
units: cm
workspace: {min: [-3, -3, 0], max: [4, 4, 3]}
ground_z: 0
obstacles:
  - {name: cone, centre: [2, 2, 1], radii: [0.2, 0.2, 0.5]}
)");
  const WorldFileBundle bundle = BundleWorldFile(yaml);
  ASSERT_EQ(bundle.files.size(), 2u);
  EXPECT_EQ(bundle.files[0].name, "panel.obj");
  EXPECT_EQ(bundle.files[0].path, (dir_ / "cad/panel.obj").string());
  EXPECT_EQ(bundle.files[1].name, "panel.mtl");
  EXPECT_EQ(bundle.files[1].path, fs::canonical(dir_ / "cad/panel.mtl").string());

  const fs::path there = dir_ / "unpacked";
  fs::create_directories(there);
  std::ofstream(there / "world.yaml") << bundle.world_yaml;
  for (const BundledFile& f : bundle.files) fs::copy_file(f.path, there / f.name);
  WorldOptions confined;
  confined.load.allowed_roots = {there.string()};
  const World a = LoadWorld(yaml);
  const World b = LoadWorld((there / "world.yaml").string(), confined);
  // by hand: two triangles of a 1 m square (100 cm).
  EXPECT_EQ(b.mesh->num_triangles(), 2);
  EXPECT_NEAR(b.mesh->surface_area(), 1.0, 1e-12);
  EXPECT_EQ(b.mesh->vertices(), a.mesh->vertices());
  EXPECT_TRUE(b.workspace.min.isApprox(Vec3(-3, -3, 0)));
  EXPECT_TRUE(b.workspace.max.isApprox(Vec3(4, 4, 3)));
  ASSERT_EQ(b.obstacles.size(), 1u);
  EXPECT_EQ(b.obstacles[0].name, "cone");
  EXPECT_TRUE(b.obstacles[0].centre.isApprox(Vec3(2, 2, 1)));

  // A mesh that refers to a file above its folder cannot be bundled by a relative name.
  Write("cad/up.obj", "mtllib ../shared.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  Write("shared.mtl", "newmtl grey\n");
  Write("up.yaml", "mesh: cad/up.obj\n");
  try {
    BundleWorldFile((dir_ / "up.yaml").string());
    ADD_FAILURE() << "bundled a mesh referring to ../shared.mtl";
  } catch (const MeshLoadError& e) {
    EXPECT_NE(std::string(e.what()).find("outside the mesh's folder"), std::string::npos)
        << e.what();
  }
}

TEST_F(WorldFile, ExplicitWorkspaceAndGround) {
  const World w = LoadWorld(Write("ws.yaml", R"(
mesh: cube_mm.stl
units: mm
ground_z: -1
workspace: {min: [-10, -10, -1], max: [10, 10, 12]}
)"));
  EXPECT_EQ(w.ground_z, -1.0);
  EXPECT_TRUE(w.workspace.max.isApprox(Vec3(10, 10, 12)));
}

TEST_F(WorldFile, MistakesAreNamed) {
  EXPECT_NE(Error("mesh: cube_mm.stl\nunits: mm\nobstacle: []\n").find("unknown key 'obstacle'"),
            std::string::npos);
  EXPECT_NE(Error("units: mm\n").find("missing key 'mesh'"), std::string::npos);
  EXPECT_NE(Error("mesh: nowhere.stl\n").find("nowhere.stl: no such file"), std::string::npos);
  EXPECT_NE(Error("mesh: cube_mm.stl\nunits: parsecs\n").find("unknown unit 'parsecs'"),
            std::string::npos);
  const std::string radii = Error(
      "mesh: cube_mm.stl\nobstacles:\n  - {name: cart, centre: [9, 0, 1], radii: [1, 0, 1]}\n");
  EXPECT_NE(radii.find("obstacles[0]: ellipsoid 'cart': radii"), std::string::npos) << radii;
  EXPECT_NE(Error("mesh: cube_mm.stl\nworkspace: {min: [0, 0, 0], max: [1, -1, 1]}\n")
                .find("workspace.min [0, 0, 0] must be below workspace.max"),
            std::string::npos);
  EXPECT_NE(Error("mesh: [unclosed\n").find("not valid YAML"), std::string::npos);
  EXPECT_NE(Error("mesh: cube_mm.stl\nobstacles:\n  - {centre: [1, 2], radii: [1, 1, 1]}\n")
                .find("obstacles[0].centre must be a list of three numbers"),
            std::string::npos);
}

// Solid obstacles beside an ellipsoid: a box, a cylinder, a composition posed as a whole and a
// mesh file in millimetres.
TEST_F(WorldFile, LoadsSolidObstacles) {
  fs::create_directories(dir_ / "kit");
  // A 1 m crate in mm, its own origin at the centre of its base.
  WriteMeshFile(MakeCubeMesh(Vec3(-500, -500, 0), 1000, 1), (dir_ / "kit/crate.stl").string());
  const World w = LoadWorld(Write("solids.yaml", R"(
mesh: cube_mm.stl
units: mm
obstacles:
  - {name: person, centre: [4, 0, 0.9], radii: [0.3, 0.3, 0.9]}
  - {name: tug, box: {size: [3, 1.8, 1.5]}, centre: [10, 0, 0.75], rpy_deg: [0, 0, 90]}
  - {name: post, cylinder: {radius: 0.2, height: 2}, centre: [0, 6, 1]}
  - name: table
    centre: [-8, 0, 0]
    rpy_deg: [0, 0, 90]
    parts:
      - {box: {size: [2, 1, 0.1]}, centre: [0, 0, 1]}
      - {cylinder: {radius: 0.05, height: 0.9, segments: 8}, centre: [0.8, 0.3, 0.45]}
  - {name: crate, mesh: kit/crate.stl, units: mm, centre: [0, -7, 0], rpy_deg: [0, 0, 45]}
)"));
  ASSERT_EQ(w.obstacles.size(), 1u);
  ASSERT_EQ(w.solids.size(), 4u);
  EXPECT_EQ(w.solids[0].name, "tug");
  EXPECT_EQ(w.solids[3].name, "crate");
  ASSERT_NE(w.solids_index, nullptr);
  // hand-worked: 12 + 96 + (12 + 32) + 12 triangles, in order.
  EXPECT_EQ(w.solids_index->mesh().num_triangles(), 12 + 96 + 44 + 12);
  EXPECT_EQ(w.solid_of_triangle.front(), 0);
  EXPECT_EQ(w.solid_of_triangle[12 + 96], 2);
  EXPECT_EQ(w.solid_of_triangle.back(), 3);
  // The tug turned 90° spans x 9.1…10.9, y −1.5…1.5: 1 m beyond its +y face is (10, 2.5, 0.75).
  EXPECT_NEAR(w.solids_index->ObstacleDistance(Vec3(10, 2.5, 0.75)), 1.0, 1e-9);
  EXPECT_NEAR(w.solids_index->ObstacleDistance(Vec3(12, 0, 0.75)), 12 - 10.9, 1e-9);
  // The table turned 90°: its top (2 m long) along y at x = −8, z 0.95…1.05; the leg at local
  // (0.8, 0.3) is at world (−8 − 0.3, 0.8).
  const Box top = w.solids[2].mesh.bounding_box();
  EXPECT_NEAR(top.max.z(), 1.05, 1e-12);
  EXPECT_NEAR(top.min.z(), 0.0, 1e-12);
  EXPECT_NEAR(top.max.y(), 1.0, 1e-12);
  EXPECT_LT(w.solids_index->ObstacleDistance(Vec3(-8.3, 0.8, 0.45)), -0.04);  // inside the leg
  // The crate: a 1 m cube turned 45° about its vertical axis through (0, −7).
  const Box crate = w.solids[3].mesh.bounding_box();
  EXPECT_NEAR(crate.max.x(), std::sqrt(0.5), 1e-9);
  EXPECT_NEAR(crate.min.y(), -7 - std::sqrt(0.5), 1e-9);
  EXPECT_NEAR(crate.max.z(), 1.0, 1e-9);
  for (const SolidObstacle& s : w.solids) {
    EXPECT_EQ(s.enclosing.name, s.name);
    for (const Vec3& v : s.mesh.vertices()) EXPECT_LT(s.enclosing.Level(v), 1.0) << s.name;
  }
}

TEST_F(WorldFile, SolidMistakesNameTheObstacleAndTheField) {
  const std::string head = "mesh: cube_mm.stl\nunits: mm\nobstacles:\n";
  EXPECT_NE(Error(head + "  - {name: tug, box: {size: [3, 0, 1.5]}, centre: [9, 0, 1]}\n")
                .find("obstacles[0] 'tug'.box.size [3, 0, 1.5] must be > 0 in every coordinate"),
            std::string::npos);
  EXPECT_NE(Error(head + "  - {name: tug, box: {size: [.nan, 1, 1]}, centre: [9, 0, 1]}\n")
                .find("obstacles[0] 'tug'.box.size [nan, 1, 1] is not finite"),
            std::string::npos);
  EXPECT_NE(
      Error(head + "  - {name: tug, box: {size: [1, 1, 1], colour: red}, centre: [9, 0, 1]}\n")
          .find("unknown key 'colour' in obstacles[0] 'tug'.box (known: size)"),
      std::string::npos);
  EXPECT_NE(Error(head + "  - {name: post, cylinder: {radius: -1, height: 2}, centre: [9, 0, 1]}\n")
                .find("obstacles[0] 'post'.cylinder.radius (-1.000000) must be > 0"),
            std::string::npos);
  EXPECT_NE(Error(head + "  - {name: post, cylinder: {radius: 1}, centre: [9, 0, 1]}\n")
                .find("missing obstacles[0] 'post'.cylinder.height"),
            std::string::npos);
  EXPECT_NE(Error(head + "  - {name: post, cylinder: {radius: 1, height: 2}}\n")
                .find("obstacles[0] 'post': missing centre"),
            std::string::npos);
  EXPECT_NE(
      Error(head + "  - {name: odd, box: {size: [1, 1, 1]}, radii: [1, 1, 1], centre: [9, 0, 1]}\n")
          .find("obstacles[0]: has both 'radii' and 'box' (one shape)"),
      std::string::npos);
  EXPECT_NE(
      Error(head + "  - {name: odd, centre: [9, 0, 1]}\n")
          .find("obstacles[0]: needs one of radii (an ellipsoid), box, cylinder, parts or mesh"),
      std::string::npos);
  EXPECT_NE(Error(head + "  - {name: odd, box: {size: [1, 1, 1]}, centre: [9, 0, 1], units: mm}\n")
                .find("unknown key 'units' in obstacles[0] 'odd'"),
            std::string::npos);
  EXPECT_NE(Error(head + "  - {name: rig, parts: [{radii: [1, 1, 1], centre: [9, 0, 1]}]}\n")
                .find("obstacles[0] 'rig'.parts[0]: a part cannot have 'radii'"),
            std::string::npos);
  // An open sheet is not filled (its hole is the whole sheet): not a solid.
  WriteMeshFile(TriangleMesh({Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 1, 0), Vec3(0, 1, 0)},
                             {Face{0, 1, 2}, Face{0, 2, 3}}),
                (dir_ / "sheet.stl").string());
  const std::string open = Error(head + "  - {name: tarp, mesh: sheet.stl, centre: [9, 0, 1]}\n");
  EXPECT_NE(open.find("obstacles[0] 'tarp'.mesh 'sheet.stl' is not closed after repair"),
            std::string::npos)
      << open;
}

// A world file with obstacle meshes, bundled and unpacked elsewhere, has the same solids.
TEST_F(WorldFile, ABundleCarriesTheObstacleMeshes) {
  fs::create_directories(dir_ / "kit");
  WriteMeshFile(MakeCubeMesh(Vec3(-0.5, -0.5, 0), 1.0, 1), (dir_ / "kit/crate.stl").string());
  WriteMeshFile(MakeCubeMesh(Vec3(-0.2, -0.2, 0), 0.4, 1), (dir_ / "crate.stl").string());
  const std::string yaml = Write("kit.yaml", R"(
mesh: cube_mm.stl
units: mm
obstacles:
  - {name: crate, mesh: kit/crate.stl, centre: [0, -7, 0]}
  - name: rig
    parts:
      - {box: {size: [1, 1, 1]}, centre: [9, 0, 0.5]}
      - {mesh: crate.stl, centre: [9, 3, 0]}
)");
  const WorldFileBundle bundle = BundleWorldFile(yaml);
  ASSERT_EQ(bundle.files.size(), 3u);
  EXPECT_EQ(bundle.files[0].name, "cube_mm.stl");
  EXPECT_EQ(bundle.files[1].name, "obstacles/0/crate.stl");
  EXPECT_EQ(bundle.files[1].path, (dir_ / "kit/crate.stl").string());
  EXPECT_EQ(bundle.files[2].name, "obstacles/1/1/crate.stl");
  EXPECT_EQ(bundle.files[2].path, (dir_ / "crate.stl").string());
  const fs::path there = dir_ / "unpacked";
  for (const BundledFile& f : bundle.files) {
    fs::create_directories((there / f.name).parent_path());
    fs::copy_file(f.path, there / f.name);
  }
  std::ofstream(there / "world.yaml") << bundle.world_yaml;
  WorldOptions confined;
  confined.load.allowed_roots = {there.string()};
  const World a = LoadWorld(yaml);
  const World b = LoadWorld((there / "world.yaml").string(), confined);
  ASSERT_EQ(b.solids.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(b.solids[i].name, a.solids[i].name);
    EXPECT_EQ(b.solids[i].mesh.vertices(), a.solids[i].mesh.vertices());
  }
  // by hand: the rig's top is the 1 m box's, its +y side the 0.4 m crate's at 3 + 0.2 (STL
  // stores single precision).
  EXPECT_NEAR(b.solids[1].mesh.bounding_box().max.z(), 1.0, 1e-12);
  EXPECT_NEAR(b.solids[1].mesh.bounding_box().max.y(), 3.2, 1e-6);
}

// What the planner and the executive may know: the structure (shared), never a solid's mesh;
// with the obstacles known, the ellipsoids then each solid's enclosing one, in order.
TEST(KnownWorld, HasNoSolidsAndKnowsThemAsEllipsoidsOnlyWhenTold) {
  World truth = MakeBuiltinScene("cube-clutter");
  const std::vector<Ellipsoid> ellipsoids = truth.obstacles;
  SetSolidObstacles(&truth, MakeBuiltinScene("cube-clutter-mesh").solids);
  ASSERT_EQ(truth.solids.size(), 4u);
  const World blind = KnownWorld(truth, false);
  EXPECT_EQ(blind.mesh, truth.mesh);
  EXPECT_EQ(blind.index, truth.index);
  EXPECT_TRUE(blind.obstacles.empty());
  EXPECT_TRUE(blind.solids.empty());
  EXPECT_EQ(blind.solids_index, nullptr);
  EXPECT_TRUE(blind.solid_of_triangle.empty());
  const World told = KnownWorld(truth, true);
  EXPECT_TRUE(told.solids.empty());
  ASSERT_EQ(told.obstacles.size(), 8u);
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_TRUE(told.obstacles[i].SameShapeAs(ellipsoids[i]));
    EXPECT_TRUE(told.obstacles[4 + i].SameShapeAs(truth.solids[i].enclosing));
    EXPECT_EQ(told.obstacles[4 + i].name, truth.solids[i].name);
  }
}

TEST(LoadWorld, SceneNamesMeshFilesAndErrors) {
  EXPECT_EQ(LoadWorld("cube").mesh->num_triangles(), 192);
  const std::string path = (fs::path(::testing::TempDir()) / "plain_cube.obj").string();
  WriteMeshFile(MakeCubeMesh(Vec3(0, 0, 1), 2.0, 1), path);
  const World w = LoadWorld(path);
  EXPECT_EQ(w.mesh->num_triangles(), 12);
  EXPECT_EQ(w.ground_z, 1.0);  // a mesh file stands on the ground at its lowest point
  EXPECT_TRUE(w.workspace.min.isApprox(Vec3(-6, -6, 1)));
  try {
    LoadWorld("no-such-scene");
    FAIL();
  } catch (const MeshLoadError& e) {
    EXPECT_NE(std::string(e.what()).find("neither a built-in scene (cube, cube-clutter"),
              std::string::npos);
  }
}

}  // namespace
}  // namespace insp::geometry
