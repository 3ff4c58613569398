#include "insp/geometry/mesh_io.h"

#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include <unistd.h>

#include "insp/geometry/mesh_repair.h"
#include "insp/geometry/scenes.h"
#include "insp/geometry/world.h"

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

// A closed box from `lo` to `hi`: its eight corners (bit 0 x, bit 1 y, bit 2 z: hi) and twelve
// triangles wound counter-clockwise seen from outside.
struct BoxFile {
  std::vector<Vec3> corners;
  std::vector<std::array<int, 3>> triangles;
};

BoxFile MakeBox(const Vec3& lo, const Vec3& hi) {
  BoxFile box;
  for (int i = 0; i < 8; ++i) {
    box.corners.emplace_back(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(),
                             i & 4 ? hi.z() : lo.z());
  }
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    box.triangles.push_back({q[0], q[1], q[2]});
    box.triangles.push_back({q[0], q[2], q[3]});
  }
  return box;
}

// A minimal COLLADA 1.4.1 document: one geometry (the box), one visual scene instancing it,
// metres, and the given <up_axis> (X_UP, Y_UP or Z_UP).
std::string ColladaBox(const std::string& up_axis, const BoxFile& box) {
  std::ostringstream positions, indices;
  for (const Vec3& c : box.corners) positions << c.x() << ' ' << c.y() << ' ' << c.z() << ' ';
  for (const auto& t : box.triangles) indices << t[0] << ' ' << t[1] << ' ' << t[2] << ' ';
  return R"(<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset>
    <unit name="meter" meter="1"/>
    <up_axis>)" +
         up_axis + R"(</up_axis>
  </asset>
  <library_geometries>
    <geometry id="box" name="box">
      <mesh>
        <source id="box-positions">
          <float_array id="box-positions-array" count="24">)" +
         positions.str() + R"(</float_array>
          <technique_common>
            <accessor source="#box-positions-array" count="8" stride="3">
              <param name="X" type="float"/>
              <param name="Y" type="float"/>
              <param name="Z" type="float"/>
            </accessor>
          </technique_common>
        </source>
        <vertices id="box-vertices">
          <input semantic="POSITION" source="#box-positions"/>
        </vertices>
        <triangles count="12">
          <input semantic="VERTEX" source="#box-vertices" offset="0"/>
          <p>)" +
         indices.str() + R"(</p>
        </triangles>
      </mesh>
    </geometry>
  </library_geometries>
  <library_visual_scenes>
    <visual_scene id="scene" name="scene">
      <node id="box-node" name="box">
        <instance_geometry url="#box"/>
      </node>
    </visual_scene>
  </library_visual_scenes>
  <scene>
    <instance_visual_scene url="#scene"/>
  </scene>
</COLLADA>
)";
}

// A minimal ASCII FBX 7.4 file: the box as one mesh model, GlobalSettings declaring the up axis
// (0 x, 1 y, 2 z) and its sign.
std::string FbxBox(int up_axis, int up_sign, const BoxFile& box) {
  std::ostringstream vertices, indices;
  for (size_t i = 0; i < box.corners.size(); ++i) {
    const Vec3& c = box.corners[i];
    vertices << (i ? "," : "") << c.x() << ',' << c.y() << ',' << c.z();
  }
  for (size_t i = 0; i < box.triangles.size(); ++i) {
    const auto& t = box.triangles[i];
    // FBX ends each polygon with the bitwise complement of its last index.
    indices << (i ? "," : "") << t[0] << ',' << t[1] << ',' << ~t[2];
  }
  std::ostringstream f;
  f << "; FBX 7.4.0 project file\n"
    << "FBXHeaderExtension:  {\n\tFBXHeaderVersion: 1003\n\tFBXVersion: 7400\n}\n"
    << "GlobalSettings:  {\n\tVersion: 1000\n\tProperties70:  {\n"
    << "\t\tP: \"UpAxis\", \"int\", \"Integer\", \"\"," << up_axis << "\n"
    << "\t\tP: \"UpAxisSign\", \"int\", \"Integer\", \"\"," << up_sign << "\n"
    << "\t\tP: \"UnitScaleFactor\", \"double\", \"Number\", \"\",100\n\t}\n}\n"
    << "Objects:  {\n\tGeometry: 1000, \"Geometry::box\", \"Mesh\" {\n"
    << "\t\tVertices: *24 {\n\t\t\ta: " << vertices.str() << "\n\t\t}\n"
    << "\t\tPolygonVertexIndex: *36 {\n\t\t\ta: " << indices.str() << "\n\t\t}\n"
    << "\t\tGeometryVersion: 124\n\t}\n"
    << "\tModel: 2000, \"Model::box\", \"Mesh\" {\n\t\tVersion: 232\n\t}\n}\n"
    << "Connections:  {\n\tC: \"OO\",1000,2000\n\tC: \"OO\",2000,0\n}\n";
  return f.str();
}

// A minimal glTF 2.0 file: the box as one mesh, its buffer embedded as a base64 data URI.
// The box's buffer of a glTF file: eight float corners, then 36 uint16 indices.
std::string GltfBuffer(const BoxFile& box) {
  std::string bytes;
  for (const Vec3& c : box.corners) {
    for (int k = 0; k < 3; ++k) {
      const float v = static_cast<float>(c[k]);
      bytes.append(reinterpret_cast<const char*>(&v), sizeof(v));
    }
  }
  for (const auto& t : box.triangles) {
    for (int i : t) {
      const uint16_t v = static_cast<uint16_t>(i);
      bytes.append(reinterpret_cast<const char*>(&v), sizeof(v));
    }
  }
  return bytes;
}

// A glTF 2.0 file of the box; its buffer embedded (a data URI) or, with `buffer_uri`, in the
// file that names (written by the caller).
std::string GltfBox(const BoxFile& box, const std::string& buffer_uri = "") {
  const std::string bytes = GltfBuffer(box);
  const char* kDigits = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string base64;
  for (size_t i = 0; i < bytes.size(); i += 3) {
    uint32_t n = static_cast<uint8_t>(bytes[i]) << 16;
    if (i + 1 < bytes.size()) n |= static_cast<uint8_t>(bytes[i + 1]) << 8;
    if (i + 2 < bytes.size()) n |= static_cast<uint8_t>(bytes[i + 2]);
    base64 += kDigits[(n >> 18) & 63];
    base64 += kDigits[(n >> 12) & 63];
    base64 += i + 1 < bytes.size() ? kDigits[(n >> 6) & 63] : '=';
    base64 += i + 2 < bytes.size() ? kDigits[n & 63] : '=';
  }
  Box bounds;
  for (const Vec3& c : box.corners) bounds.Extend(c);
  std::ostringstream f;
  f << R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],)"
    << R"("nodes": [{"mesh": 0}],)"
    << R"("meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],)"
    << R"("buffers": [{"byteLength": )" << bytes.size()
    << R"(, "uri": ")"
    << (buffer_uri.empty() ? "data:application/octet-stream;base64," + base64 : buffer_uri)
    << R"("}],)"
    << R"("bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 96},)"
    << R"({"buffer": 0, "byteOffset": 96, "byteLength": 72}],)"
    << R"("accessors": [{"bufferView": 0, "componentType": 5126, "count": 8, "type": "VEC3", )"
    << R"("min": [)" << bounds.min.x() << ',' << bounds.min.y() << ',' << bounds.min.z()
    << R"(], "max": [)" << bounds.max.x() << ',' << bounds.max.y() << ',' << bounds.max.z()
    << R"(]}, {"bufferView": 1, "componentType": 5123, "count": 36, "type": "SCALAR"}]})";
  return f.str();
}

// Loads `path` with the given up axis (in the importer's child process or in this one).
RepairedMesh LoadWithUp(const std::string& path, UpAxis up, bool isolate = true) {
  MeshLoadOptions o;
  o.up_axis = up;
  o.isolate_importer = isolate;
  return LoadMesh(path, o);
}

void ExpectBoxOfSize(const RepairedMesh& m, const Vec3& size, const std::string& what) {
  const Box box = m.mesh.bounding_box();
  EXPECT_NEAR((box.Size() - size).norm(), 0.0, 1e-6) << what << ": size " << box.Size().transpose();
  EXPECT_NEAR(box.min.z(), 0.0, 1e-6) << what << ": base at z " << box.min.z();
  EXPECT_EQ(m.mesh.num_triangles(), 12) << what;
  EXPECT_TRUE(m.report.closed) << what;
  EXPECT_TRUE(m.report.outward_oriented) << what;
  EXPECT_EQ(m.report.faces_reoriented, 0) << what;  // a proper rotation: nothing mirrored
  EXPECT_NEAR(SignedVolume(m.mesh), size.prod(), 1e-6) << what;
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

// A Gazebo-style Collada model declares <up_axis>Z_UP</up_axis>; assimp turns every declaration
// into +Y up, and `auto` must take it back to +Z whatever the declaration, in the importer's
// child process and in-process alike.
TEST(MeshIo, AutoStandsEveryColladaUpAxisUpright) {
  struct Case {
    const char* up_axis;
    Vec3 extent;  // the box in the file: 3 m along the declared up axis
  };
  int compared = 0;
  for (const Case& c :
       {Case{"Z_UP", Vec3(1, 1, 3)}, Case{"Y_UP", Vec3(1, 3, 1)}, Case{"X_UP", Vec3(3, 1, 1)}}) {
    const std::string path = TempPath(std::string("box_") + c.up_axis + ".dae");
    WriteText(path, ColladaBox(c.up_axis, MakeBox(Vec3::Zero(), c.extent)));
    for (bool isolate : {true, false}) {
      // analytic: the declared up axis, 3 m long, becomes world z; the others stay 1 m.
      ExpectBoxOfSize(LoadWithUp(path, UpAxis::kAuto, isolate), Vec3(1, 1, 3),
                      std::string(c.up_axis) + (isolate ? " (child)" : " (in-process)"));
      ++compared;
    }
  }
  EXPECT_EQ(compared, 6);
}

// The declaration is read from what the importer reports, not from the file name: the same
// Z-up Collada document named .xml stands upright too.
TEST(MeshIo, AutoFollowsTheImporterNotTheExtension) {
  const std::string path = TempPath("box_Z_UP.xml");
  WriteText(path, ColladaBox("Z_UP", MakeBox(Vec3::Zero(), Vec3(1, 1, 3))));
  // analytic: Z_UP declared, the 3 m edge along file z stays along world z.
  ExpectBoxOfSize(LoadWithUp(path, UpAxis::kAuto), Vec3(1, 1, 3), "Z_UP named .xml");
}

// An explicit --up-axis names an axis of the file's own coordinates and wins over the
// declaration.
TEST(MeshIo, AnExplicitUpAxisOverridesTheColladaDeclaration) {
  const std::string z_up = TempPath("override_Z_UP.dae");
  WriteText(z_up, ColladaBox("Z_UP", MakeBox(Vec3::Zero(), Vec3(1, 1, 3))));
  const std::string y_up = TempPath("override_Y_UP.dae");
  WriteText(y_up, ColladaBox("Y_UP", MakeBox(Vec3::Zero(), Vec3(1, 3, 1))));
  // analytic: +y up is +90 deg about x, (x, y, z) -> (x, -z, y); +x up is -90 deg about y,
  // (x, y, z) -> (-z, y, x); both applied to the file's extents.
  ExpectBoxOfSize(LoadWithUp(z_up, UpAxis::kZ), Vec3(1, 1, 3), "Z_UP file, --up-axis z");
  ExpectBoxOfSize(LoadWithUp(z_up, UpAxis::kY), Vec3(1, 3, 1), "Z_UP file, --up-axis y");
  ExpectBoxOfSize(LoadWithUp(z_up, UpAxis::kX), Vec3(3, 1, 1), "Z_UP file, --up-axis x");
  ExpectBoxOfSize(LoadWithUp(y_up, UpAxis::kZ), Vec3(1, 3, 1), "Y_UP file, --up-axis z");
  ExpectBoxOfSize(LoadWithUp(y_up, UpAxis::kY, false), Vec3(1, 1, 3),
                  "Y_UP file, --up-axis y (in-process)");
}

// FBX declares its axes in GlobalSettings (UpAxis, UpAxisSign); assimp keeps the file's
// coordinates and reports them, and `auto` stands the model on the declared axis.
TEST(MeshIo, AutoStandsEveryFbxUpAxisUpright) {
  struct Case {
    int axis, sign;
    Vec3 lo, hi;  // the box in the file: 3 m along the declared up direction, from 0
  };
  int compared = 0;
  for (const Case& c :
       {Case{2, 1, Vec3(0, 0, 0), Vec3(1, 1, 3)}, Case{1, 1, Vec3(0, 0, 0), Vec3(1, 3, 1)},
        Case{1, -1, Vec3(0, -3, 0), Vec3(1, 0, 1)}, Case{0, 1, Vec3(0, 0, 0), Vec3(3, 1, 1)},
        Case{2, -1, Vec3(0, 0, -3), Vec3(1, 1, 0)}}) {
    const std::string name =
        "UpAxis " + std::to_string(c.axis) + ", UpAxisSign " + std::to_string(c.sign);
    const std::string path = TempPath("box_fbx_" + std::to_string(compared) + ".fbx");
    WriteText(path, FbxBox(c.axis, c.sign, MakeBox(c.lo, c.hi)));
    // analytic: the declared up direction, 3 m long from 0, becomes world +z from 0.
    ExpectBoxOfSize(LoadWithUp(path, UpAxis::kAuto), Vec3(1, 1, 3), name);
    ++compared;
  }
  EXPECT_EQ(compared, 5);
  const std::string y_up = TempPath("override_y.fbx");
  WriteText(y_up, FbxBox(1, 1, MakeBox(Vec3::Zero(), Vec3(1, 3, 1))));
  // analytic: --up-axis z keeps the file's coordinates.
  ExpectBoxOfSize(LoadWithUp(y_up, UpAxis::kZ), Vec3(1, 3, 1), "Y-up FBX, --up-axis z");
  const std::string bad = TempPath("bad_up.fbx");
  WriteText(bad, FbxBox(5, 1, MakeBox(Vec3::Zero(), Vec3(1, 1, 3))));
  EXPECT_EQ(LoadError(bad), bad +
                                ": the FBX file declares an invalid up axis (UpAxis 5, "
                                "UpAxisSign 1); give --up-axis x, y or z");
}

// glTF has no declaration: +Y up by its specification, whatever the file is called.
TEST(MeshIo, AutoStandsGltfOnItsYAxis) {
  int compared = 0;
  for (const char* name : {"box_y.gltf", "box_y.json"}) {
    const std::string path = TempPath(name);
    WriteText(path, GltfBox(MakeBox(Vec3::Zero(), Vec3(1, 3, 1))));
    // analytic: glTF's +y, 3 m long, becomes world z.
    ExpectBoxOfSize(LoadWithUp(path, UpAxis::kAuto), Vec3(1, 1, 3), name);
    ++compared;
  }
  EXPECT_EQ(compared, 2);
}

// Found by fuzz/fuzz_mesh (UBSan): a vertex far from the mesh relative to the weld tolerance —
// here one no face uses, at x = 1e35, against 1e-7 of a 1.4 m box — put the weld grid's cell
// index beyond int64 (undefined behaviour; a release build goes on, so this test can only show
// the result, which UBSan builds check too). The triangle reads; the unused vertex is dropped.
TEST(MeshIo, AVertexFarBeyondTheWeldGridReads) {
  const std::string path = TempPath("far_vertex.gltf");
  // Positions (0,0,0), (1,0,0), (0,1,0), (1e35,0,0) as float32, indices 0 1 2 as uint16.
  WriteText(path, R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],
    "nodes":[{"mesh":0}],"meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1}]}],
    "accessors":[{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3",
                  "min":[0,0,0],"max":[1e35,1,0]},
                 {"bufferView":1,"componentType":5123,"count":3,"type":"SCALAR"}],
    "bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":48},
                   {"buffer":0,"byteOffset":48,"byteLength":6}],
    "buffers":[{"byteLength":56,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAADBOaeQAAAAAAAAAAAAABAAIAAAA="}]})");
  const MeshReadResult read = ReadMeshFile(path);
  EXPECT_EQ(read.stats.input_vertices, 4);
  EXPECT_EQ(read.soup.num_triangles(), 1);
  EXPECT_EQ(read.soup.num_vertices(), 3);
  EXPECT_NEAR(read.soup.bounding_box().Diagonal(), std::sqrt(2.0), 1e-12);
}

// A mesh may name other files (a glTF's buffers, an OBJ's materials); with allowed roots the
// importer opens none outside them. The files outside here are valid (the box's own buffer), so
// a load that succeeded would mean the importer read them.
TEST(MeshIo, AMeshReadsOnlyInsideItsAllowedFolders) {
  const fs::path top = fs::path(::testing::TempDir()) / ("confined_" + std::to_string(::getpid()));
  const fs::path site = top / "site";
  fs::remove_all(top);
  fs::create_directories(site);
  const BoxFile box = MakeBox(Vec3::Zero(), Vec3(1, 3, 1));
  WriteText((top / "secret.bin").string(), GltfBuffer(box));
  WriteText((site / "box.bin").string(), GltfBuffer(box));
  WriteText((top / "secret.mtl").string(), "newmtl steel\nKd 1 1 1\n");
  fs::create_symlink(top / "secret.bin", site / "link.bin");
  const auto gltf = [&](const std::string& name, const std::string& uri) {
    const std::string path = (site / name).string();
    WriteText(path, GltfBox(box, uri));
    return path;
  };
  const std::string up = gltf("up.gltf", "../secret.bin");
  const std::string linked = gltf("linked.gltf", "link.bin");
  const std::string inside = gltf("inside.gltf", "box.bin");
  const std::string obj = (site / "box.obj").string();
  WriteText(obj, "mtllib ../secret.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl steel\nf 1 2 3\n");

  MeshLoadOptions open;
  MeshLoadOptions confined;
  confined.allowed_roots = {site.string()};
  // Unconfined, the buffer outside is read, and named among the files the mesh needed.
  const MeshReadResult read = ReadMeshFile(up, open);
  EXPECT_EQ(read.stats.input_faces, 12);
  ASSERT_EQ(read.referenced_files.size(), 1u);
  EXPECT_EQ(read.referenced_files[0], fs::canonical(top / "secret.bin").string());

  for (const bool isolate : {true, false}) {
    confined.isolate_importer = isolate;
    for (const auto& [path, named] : std::vector<std::pair<std::string, std::string>>{
             {up, "secret.bin"}, {linked, "link.bin"}, {obj, "secret.mtl"}}) {
      try {
        ReadMeshFile(path, confined);
        ADD_FAILURE() << path << " was read confined (isolate " << isolate << ")";
      } catch (const MeshAccessError& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find("refers to '"), std::string::npos) << what;
        EXPECT_NE(what.find(named), std::string::npos) << what;
        EXPECT_NE(what.find("outside the folders it may read from (" + site.string() + ")"),
                  std::string::npos)
            << what;
      }
    }
    // A buffer inside is read, and named.
    const MeshReadResult in = ReadMeshFile(inside, confined);
    EXPECT_EQ(in.stats.input_faces, 12);
    ASSERT_EQ(in.referenced_files.size(), 1u);
    EXPECT_EQ(in.referenced_files[0], fs::canonical(site / "box.bin").string());
  }
  // The mesh itself outside the roots: refused before it is opened, existing or not.
  MeshLoadOptions elsewhere;
  elsewhere.allowed_roots = {(top / "other").string()};
  for (const std::string& path : {inside, (site / "missing.stl").string()}) {
    try {
      ReadMeshFile(path, elsewhere);
      ADD_FAILURE() << path;
    } catch (const MeshAccessError& e) {
      EXPECT_EQ(std::string(e.what()), path + ": outside the folders meshes may be read from (" +
                                           (top / "other").string() + ")");
    }
  }
  fs::remove_all(top);
}

// A header that claims 9·10⁸ vertices and faces (a few KB of file) fails at the importer's
// memory limit, fast, naming the limit — in its child process, the caller untouched.
TEST(MeshIo, AHeaderClaimingBillionsFailsAtTheImportersMemoryLimit) {
  const std::string path = TempPath("claims_billions.ply");
  WriteText(path, "ply\nformat binary_little_endian 1.0\nelement vertex 900000000\n"
                  "property float x\nproperty float y\nproperty float z\n"
                  "element face 900000000\nproperty list uchar int vertex_indices\n"
                  "end_header\n" + std::string(4000, '\x01'));
  MeshLoadOptions o;
  o.import_memory_limit_mb = 256;
  try {
    ReadMeshFile(path, o);
    ADD_FAILURE() << "read a file claiming 9e8 vertices";
  } catch (const MeshLoadError& e) {
    EXPECT_EQ(std::string(e.what()), path +
                                         ": reading needs more than the importer's memory limit "
                                         "(256 MB): the file is malformed or too large");
  }
}

// The product reads every mesh in a child process with a time and a memory limit; only a caller
// that asks (isolate_importer = false) reads in its own.
TEST(MeshIo, TheDefaultImporterIsIsolated) {
  std::string why;
  EXPECT_TRUE(MeshLoadOptions{}.IsValid(&why)) << why;
  EXPECT_TRUE(MeshLoadOptions{}.isolate_importer);
  EXPECT_TRUE(WorldOptions{}.load.isolate_importer);
  EXPECT_DOUBLE_EQ(MeshLoadOptions{}.import_timeout_s, 120.0);
  EXPECT_EQ(MeshLoadOptions{}.import_memory_limit_mb, 4096);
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
  int compared = 0;
  std::string missing;
  for (const char* name :
       {"invalid/empty.off", "invalid/empty.ply", "invalid/empty.obj", "invalid/empty.3ds",
        "invalid/empty.x", "OFF/invalid.off", "glTF2/MissingBin/BoxTextured.gltf"}) {
    const std::string path = (root / name).string();
    if (!fs::exists(path)) {
      missing += std::string(" ") + name;
      continue;
    }
    const std::string error = LoadError(path);
    EXPECT_NE(error.find(path + ": "), std::string::npos) << name << " gave: '" << error << "'";
    ++compared;
  }
  // assimp-testmodels 5.2.5 carries all seven; fewer compared is a test that checked less.
  EXPECT_EQ(compared, 7) << "missing from " << root << ":" << missing;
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
