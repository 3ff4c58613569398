#include "insp/geometry/mesh_io.h"

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>

#include "insp/geometry/mesh_repair.h"
#include "insp/geometry/scenes.h"

namespace insp::geometry {
namespace {

namespace fs = std::filesystem;

std::string TempPath(const std::string& name) {
  return (fs::path(::testing::TempDir()) / name).string();
}

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

std::string LoadError(const std::string& path) {
  try {
    LoadMesh(path);
  } catch (const MeshLoadError& e) {
    return e.what();
  }
  return "";
}

class RoundTrip : public ::testing::TestWithParam<std::string> {};

TEST_P(RoundTrip, CubeSurvivesWriteAndRead) {
  const TriangleMesh cube = MakeCubeMesh(Vec3(-2.5, -2.5, 0), 5.0, 4);
  const std::string path = TempPath("cube" + GetParam());
  WriteMeshFile(cube, path);
  MeshLoadOptions o;
  o.up_axis = UpAxis::kZ;
  const RepairedMesh loaded = LoadMesh(path, o);
  EXPECT_EQ(loaded.mesh.num_triangles(), 192);
  EXPECT_EQ(loaded.mesh.num_vertices(), cube.num_vertices());  // STL's split vertices are welded
  EXPECT_NEAR(loaded.mesh.surface_area(), 150.0, 1e-4);
  EXPECT_TRUE(loaded.report.closed);
  EXPECT_TRUE(loaded.report.outward_oriented);
  EXPECT_EQ(loaded.report.faces_reoriented, 0);
  EXPECT_NEAR(SignedVolume(loaded.mesh), 125.0, 1e-3);
}

INSTANTIATE_TEST_SUITE_P(Formats, RoundTrip, ::testing::Values(".stl", ".obj", ".ply", ".off"));

TEST(MeshIo, UnitsAndUpAxisAreApplied) {
  // A tetrahedron in millimetres, Y up: its apex (0, 1000, 0) must end up at z = 1 m.
  const std::string path = TempPath("tet_mm.obj");
  WriteText(path,
            "v 0 0 0\nv 1000 0 0\nv 0 0 -1000\nv 0 1000 0\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n");
  MeshLoadOptions o;
  o.unit_scale = ParseUnitScale("mm");
  o.up_axis = UpAxis::kY;
  const RepairedMesh m = LoadMesh(path, o);
  EXPECT_NEAR(m.mesh.bounding_box().max.z(), 1.0, 1e-12);
  EXPECT_NEAR(m.mesh.bounding_box().Size().norm(), std::sqrt(3.0), 1e-12);
  EXPECT_TRUE(m.report.closed);
  EXPECT_TRUE(m.report.outward_oriented);
  EXPECT_NEAR(SignedVolume(m.mesh), 1.0 / 6.0, 1e-12);
}

TEST(MeshIo, ParsersNameBadText) {
  EXPECT_DOUBLE_EQ(ParseUnitScale("ft"), 0.3048);
  EXPECT_DOUBLE_EQ(ParseUnitScale("0.5"), 0.5);
  EXPECT_THROW(ParseUnitScale("furlong"), std::invalid_argument);
  EXPECT_THROW(ParseUnitScale("-1"), std::invalid_argument);
  EXPECT_EQ(ParseUpAxis("Y"), UpAxis::kY);
  try {
    ParseUpAxis("w");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "unknown up axis 'w' (use auto, x, y or z)");
  }
  MeshLoadOptions o;
  o.unit_scale = 0.0;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("unit_scale"), std::string::npos);
}

TEST(MeshIo, UnusableFilesGetErrorsNamingFileAndProblem) {
  const std::string missing = TempPath("does_not_exist.stl");
  EXPECT_EQ(LoadError(missing), missing + ": no such file");
  const std::string empty = TempPath("empty.stl");
  WriteText(empty, "");
  EXPECT_EQ(LoadError(empty), empty + ": the file is empty");
  const std::string garbage = TempPath("garbage.obj");
  WriteText(garbage, "\x01\x02\x03 this is not a mesh at all \xff\xfe\n");
  EXPECT_NE(LoadError(garbage).find(garbage + ": "), std::string::npos);
  const std::string unknown = TempPath("mesh.xyzzy");
  WriteText(unknown, "solid nothing\n");
  EXPECT_NE(LoadError(unknown).find("unknown mesh format '.xyzzy'"), std::string::npos)
      << LoadError(unknown);
  const std::string nan = TempPath("nan.obj");
  WriteText(nan, "v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n");
  EXPECT_NE(LoadError(nan).find("non-finite coordinate"), std::string::npos) << LoadError(nan);
  const std::string lines = TempPath("lines.obj");
  WriteText(lines, "v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2\nl 2 3\n");
  EXPECT_NE(LoadError(lines).find(lines + ": "), std::string::npos) << LoadError(lines);
  const std::string flat = TempPath("flat.obj");
  WriteText(flat, "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n");
  EXPECT_NE(LoadError(flat).find("no usable faces"), std::string::npos) << LoadError(flat);
}

// Found by fuzz/fuzz_mesh: assimp 5.2 spins on this 330-byte PLY (a property line run into a
// glTF fragment) for good, at full CPU. The isolated importer stops it at the import timeout.
TEST(MeshIo, AnImporterThatNeverReturnsIsStoppedAtTheImportTimeout) {
  const std::string path = TempPath("assimp_spins.ply");
  WriteText(path, R"PLY(ply
format ascii 1.0          
element vertex 8          
property float32 x         
property float32 y         
propget":34962,"byteStride":12},{"buffer":0,"byteOffset":288,"byteLength":288,"target":34962,"byteStride":12},{"buff 1
0 1 1
0 1 0
1 0 0
1 0 1
1 1 1
1 1 0
4 0 1 2 3
4 7 6 5 4
4 0 4 5 1
4 1 5 6 2
4 2 6 7 3
4 3 7 4 0
)PLY");
  MeshLoadOptions o;
  o.import_timeout_s = 2.0;
  const auto start = std::chrono::steady_clock::now();
  try {
    LoadMesh(path, o);
    ADD_FAILURE() << "the file loaded";
  } catch (const MeshLoadError& e) {
    EXPECT_NE(std::string(e.what()).find("took longer than 2 s"), std::string::npos) << e.what();
  }
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 10.0);
}

#ifdef INSP_ASSIMP_MODELS
// The broken models that ship with assimp-testmodels: each gets a clear error, none crashes.
TEST(AssimpTestModels, BrokenModelsGetClearErrors) {
  const fs::path root = INSP_ASSIMP_MODELS;
  if (!fs::exists(root))
    GTEST_FAIL() << root << " missing: install assimp-testmodels (deploy/install-deps.sh)";
  for (const char* name :
       {"invalid/empty.off", "invalid/empty.ply", "invalid/empty.obj", "invalid/empty.3ds",
        "invalid/empty.x", "OFF/invalid.off", "glTF2/MissingBin/BoxTextured.gltf"}) {
    const std::string path = (root / name).string();
    if (!fs::exists(path)) continue;  // not every package version carries every file
    const std::string error = LoadError(path);
    EXPECT_NE(error.find(path + ": "), std::string::npos) << name << " gave: '" << error << "'";
  }
}

// Every STL, OBJ, PLY, OFF and glTF model in the package loads with a report or gets a
// MeshLoadError; nothing else escapes. (`bench/assimp_sweep.sh` does all 595 files.)
TEST(AssimpTestModels, SupportedFormatsLoadOrFailCleanly) {
  const fs::path root = INSP_ASSIMP_MODELS;
  ASSERT_TRUE(fs::exists(root)) << "install assimp-testmodels";
  int loaded = 0, rejected = 0;
  for (const char* dir : {"STL", "OBJ", "PLY", "OFF", "glTF2", "invalid"}) {
    for (const auto& entry : fs::recursive_directory_iterator(root / dir)) {
      const std::string ext = entry.path().extension().string();
      if (!entry.is_regular_file()) continue;
      if (ext != ".stl" && ext != ".STL" && ext != ".obj" && ext != ".ply" && ext != ".off" &&
          ext != ".gltf" && ext != ".glb") {
        continue;
      }
      try {
        const RepairedMesh m = LoadMesh(entry.path().string());
        EXPECT_GT(m.mesh.num_triangles(), 0);
        EXPECT_EQ(m.report.faces, m.mesh.num_triangles());
        ++loaded;
      } catch (const MeshLoadError& e) {
        EXPECT_NE(std::string(e.what()).find(entry.path().string()), std::string::npos) << e.what();
        ++rejected;
      }
    }
  }
  EXPECT_GT(loaded, 20);
  EXPECT_GT(rejected, 3);
}
#endif

}  // namespace
}  // namespace insp::geometry
