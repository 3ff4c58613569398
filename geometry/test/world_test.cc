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
  Write("cad/panel.obj", "mtllib panel.mtl\nv 0 0 0\nv 100 0 0\nv 100 100 0\nv 0 100 0\n"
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
