#include "insp/geometry/point_cloud.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>

#include "insp/geometry/mesh_io.h"
#include "insp/geometry/mesh_repair.h"
#include "mesh_io_internal.h"

namespace insp::geometry {
namespace {

constexpr double kRadius = 2.0;

// Points spread evenly over the sphere of radius 2 about (1, -2, 3) (a Fibonacci lattice).
std::vector<Vec3> SpherePoints(int n) {
  std::vector<Vec3> out;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = 1.0 - 2.0 * (i + 0.5) / n;
    const double r = std::sqrt(1.0 - z * z);
    out.push_back(Vec3(1, -2, 3) +
                  kRadius * Vec3(r * std::cos(golden * i), r * std::sin(golden * i), z));
  }
  return out;
}

std::string Temp(const std::string& name) {
  return (std::filesystem::path(::testing::TempDir()) / name).string();
}

std::string WritePcdAscii(const std::vector<Vec3>& p, const std::string& name) {
  const std::string path = Temp(name);
  std::ofstream out(path);
  out << "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z intensity\n"
      << "SIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH " << p.size() + 1
      << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << p.size() + 1 << "\nDATA ascii\n";
  out.precision(17);
  for (const Vec3& q : p) out << q.x() << " " << q.y() << " " << q.z() << " 7\n";
  out << "nan nan nan 0\n";  // a beam with no return
  return path;
}

std::string WritePcdBinary(const std::vector<Vec3>& p, const std::string& name) {
  const std::string path = Temp(name);
  std::ofstream out(path, std::ios::binary);
  out << "VERSION 0.7\nFIELDS rgb x y z\nSIZE 4 4 4 8\nTYPE U F F F\nCOUNT 1 1 1 1\nWIDTH "
      << p.size() << "\nHEIGHT 1\nPOINTS " << p.size() << "\nDATA binary\n";
  for (const Vec3& q : p) {
    const uint32_t rgb = 0x00ff00;
    const float x = static_cast<float>(q.x()), y = static_cast<float>(q.y());
    const double z = q.z();
    out.write(reinterpret_cast<const char*>(&rgb), 4);
    out.write(reinterpret_cast<const char*>(&x), 4);
    out.write(reinterpret_cast<const char*>(&y), 4);
    out.write(reinterpret_cast<const char*>(&z), 8);
  }
  return path;
}

TEST(PointCloud, PcdAsciiBinaryXyzAndPlyReadTheSamePoints) {
  const std::vector<Vec3> p = SpherePoints(500);
  const PointCloud ascii = ReadPointCloud(WritePcdAscii(p, "a.pcd"));
  ASSERT_EQ(ascii.points.size(), p.size());
  EXPECT_EQ(ascii.invalid_points, 1);
  const PointCloud binary = ReadPointCloud(WritePcdBinary(p, "b.pcd"));
  ASSERT_EQ(binary.points.size(), p.size());
  const std::string xyz = Temp("c.xyz");
  {
    std::ofstream out(xyz);
    out.precision(17);
    out << "# x y z nx ny nz\n";
    for (const Vec3& q : p) out << q.x() << " " << q.y() << " " << q.z() << " 0 0 1\n";
  }
  const PointCloud text = ReadPointCloud(xyz);
  const std::string ply = Temp("d.ply");
  {
    std::ofstream out(ply);
    out.precision(17);
    out << "ply\nformat ascii 1.0\nelement vertex " << p.size()
        << "\nproperty double x\nproperty double y\nproperty double z\nend_header\n";
    for (const Vec3& q : p) out << q.x() << " " << q.y() << " " << q.z() << "\n";
  }
  EXPECT_TRUE(IsPointCloudFile(ply));
  const PointCloud vertices = ReadPointCloud(ply);
  ASSERT_EQ(text.points.size(), p.size());
  ASSERT_EQ(vertices.points.size(), p.size());
  for (size_t i = 0; i < p.size(); ++i) {
    EXPECT_LT((ascii.points[i] - p[i]).norm(), 1e-12);
    EXPECT_LT((text.points[i] - p[i]).norm(), 1e-12);
    EXPECT_LT((vertices.points[i] - p[i]).norm(), 1e-12);
    EXPECT_LT((binary.points[i] - p[i]).norm(), 1e-6);  // x, y single precision
  }
}

// The reference is the sphere: every reconstructed vertex is an input point (on it), the
// surface is closed and outward, its area and volume those of the polyhedron inscribed in it
// (below 4πr² and 4/3 πr³ by O(spacing²): within 1 %).
TEST(PointCloud, ASphereScanLoadsAsAClosedOutwardSphere) {
  const std::vector<Vec3> p = SpherePoints(4000);
  const RepairedMesh m = LoadMesh(WritePcdAscii(p, "sphere.pcd"));
  EXPECT_EQ(m.report.cloud_points, 4000);
  EXPECT_EQ(m.report.cloud_points_used, 4000);
  EXPECT_NE(m.report.Summary().find("point cloud: 4000 points"), std::string::npos)
      << m.report.Summary();
  EXPECT_NE(m.report.Summary().find("were dropped"), std::string::npos);  // the NaN row
  for (const Vec3& v : m.mesh.vertices()) EXPECT_NEAR((v - Vec3(1, -2, 3)).norm(), kRadius, 1e-9);
  EXPECT_TRUE(m.report.closed) << m.report.Summary();
  EXPECT_TRUE(m.report.outward_oriented) << m.report.Summary();
  const double area = 4.0 * M_PI * kRadius * kRadius;
  EXPECT_LT(m.mesh.surface_area(), area);
  EXPECT_GT(m.mesh.surface_area(), 0.99 * area);
  const double volume = 4.0 / 3.0 * M_PI * std::pow(kRadius, 3);
  EXPECT_NEAR(SignedVolume(m.mesh), 0.995 * volume, 0.005 * volume);
}

TEST(PointCloud, UnitsAndUpAxisApplyToTheCloud) {
  std::vector<Vec3> p = SpherePoints(1500);
  MeshLoadOptions o;
  o.unit_scale = 0.001;  // millimetres
  o.up_axis = UpAxis::kY;
  for (Vec3& q : p) q *= 1000.0;
  const MeshReadResult r = ReadMeshFile(WritePcdAscii(p, "mm.pcd"), o);
  // +y up: (x, y, z) → (x, −z, y); the centre (1, −2, 3) → (1, −3, −2).
  Vec3 centre = Vec3::Zero();
  for (const Vec3& v : r.soup.vertices()) centre += v;
  centre /= r.soup.num_vertices();
  EXPECT_LT((centre - Vec3(1, -3, -2)).norm(), 0.01);
  EXPECT_EQ(r.stats.cloud_points, 1500);
}

// The reconstruction runs in the importer's child process, under its limits (its timeout is a
// MeshLoadError saying so), and the same cloud read in process has the same points and about
// as many faces as read isolated.
TEST(PointCloud, TheReconstructionKeepsToTheImportersTimeLimit) {
  const std::string path = WritePcdAscii(SpherePoints(3000), "limits.pcd");
  MeshLoadOptions isolated;
  MeshLoadOptions here;
  here.isolate_importer = false;
  const MeshReadResult a = ReadMeshFile(path, isolated), b = ReadMeshFile(path, here);
  // (Closed through all 3000 points, Euler's formula says 2 · 3000 − 4 faces; the advancing
  // front may leave a small hole, differently in another process's memory layout.)
  EXPECT_NEAR(a.soup.num_triangles(), 2 * 3000 - 4, 60);
  EXPECT_NEAR(b.soup.num_triangles(), 2 * 3000 - 4, 60);
  EXPECT_EQ(a.cloud_points, b.cloud_points);
  EXPECT_EQ(a.stats.cloud_points, 3000);
  MeshLoadOptions quick;
  quick.import_timeout_s = 0.001;
  try {
    ReadMeshFile(path, quick);
    ADD_FAILURE() << "a reconstruction outlived its timeout";
  } catch (const MeshLoadError& e) {
    EXPECT_NE(std::string(e.what()).find("longer than 0.001 s"), std::string::npos) << e.what();
  }
}

// `n` points on the surface of the box [0, 4] × [0, 2] × [0, 1], uniform by area, with 5 mm of
// noise: a scan with edges and corners.
std::vector<Vec3> NoisyBoxPoints(int n) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.005);
  const Vec3 size(4, 2, 1);
  const double areas[3] = {size.y() * size.z(), size.x() * size.z(), size.x() * size.y()};
  std::vector<Vec3> out;
  for (int i = 0; i < n; ++i) {
    double pick = u(rng) * (areas[0] + areas[1] + areas[2]);
    int axis = 0;
    while (axis < 2 && pick >= areas[axis]) pick -= areas[axis++];
    Vec3 p(u(rng) * size.x(), u(rng) * size.y(), u(rng) * size.z());
    p[axis] = u(rng) < 0.5 ? 0.0 : size[axis];  // one of the two faces across this axis
    for (int k = 0; k < 3; ++k) p[k] += noise(rng);
    out.push_back(p);
  }
  return out;
}

// The surface reconstructed from a cloud does not depend on what this process did before: the
// reconstruction runs in a fresh process (insp-import). CGAL's advancing front orders its tied
// candidates by address, and in a forked copy of this process the addresses follow its heap
// (with the helper taken away, the reads below give surfaces that differ by a few faces).
// Between the reads here the heap is left with holes of every small size.
TEST(PointCloud, ACloudReadAgainAfterTheHeapChangedIsTheSameSurface) {
  ASSERT_FALSE(internal::CloudImportHelper().empty()) << "insp-import is not built";
  const std::string path = WritePcdAscii(NoisyBoxPoints(3000), "again.pcd");
  const MeshReadResult first = ReadMeshFile(path);
  std::vector<std::unique_ptr<char[]>> blocks;
  for (int round = 0; round < 2; ++round) {
    std::mt19937 rng(round);
    for (int i = 0; i < 100000 * (round + 1); ++i) blocks.emplace_back(new char[16 + rng() % 240]);
    for (size_t i = static_cast<size_t>(round); i < blocks.size(); i += 3) blocks[i].reset();
    const MeshReadResult again = ReadMeshFile(path);
    ASSERT_EQ(first.soup.num_triangles(), again.soup.num_triangles()) << round;
    EXPECT_EQ(first.soup.faces(), again.soup.faces()) << round;
    EXPECT_EQ(first.soup.vertices(), again.soup.vertices()) << round;
  }
  // Nor on the file's name: the same file under a name of another length (the server reads an
  // upload under its own folder's name).
  const std::string longer = Temp("the-same-scan-under-a-much-longer-name-than-the-first.pcd");
  std::filesystem::copy_file(path, longer, std::filesystem::copy_options::overwrite_existing);
  const MeshReadResult renamed = ReadMeshFile(longer);
  ASSERT_EQ(first.soup.num_triangles(), renamed.soup.num_triangles());
  EXPECT_EQ(first.soup.faces(), renamed.soup.faces());
  EXPECT_EQ(first.soup.vertices(), renamed.soup.vertices());
}

// An upper-case extension is the same format (it was handed to insp-import as "PCD", which
// refused it, and the read failed as if the helper had not answered).
TEST(PointCloud, AnUpperCaseExtensionIsTheSameFormat) {
  const std::string path = WritePcdAscii(NoisyBoxPoints(3000), "lower.pcd");
  const std::string upper = Temp("UPPER.PCD");
  std::filesystem::copy_file(path, upper, std::filesystem::copy_options::overwrite_existing);
  const MeshReadResult a = ReadMeshFile(path), b = ReadMeshFile(upper);
  ASSERT_GT(a.soup.num_triangles(), 0);
  EXPECT_EQ(a.soup.faces(), b.soup.faces());
  EXPECT_EQ(a.soup.vertices(), b.soup.vertices());
}

TEST(PointCloud, BadCloudsAreClearErrors) {
  struct Bad {
    const char* name;
    std::string text;
    const char* words;  // the error names the problem with these, and the file
  };
  const std::vector<Bad> bad = {
      {"compressed.pcd",
       "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEIGHT 1\n"
       "POINTS 3\nDATA binary_compressed\n",
       "binary_compressed"},
      {"noz.pcd", "FIELDS x y\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\nPOINTS 1\nDATA ascii\n1 2\n",
       "x, y and z"},
      {"truncated.pcd",
       "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nPOINTS 5\nDATA ascii\n1 2 3\n4 5 6\n",
       "ends after 2 of 5"},
      // Hostile headers: a zero COUNT, a bad SIZE, x twice, a count without a value, more
      // binary records than bytes, a word among the numbers.
      {"count0.pcd",
       "FIELDS y z x\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 0\nPOINTS 1\nDATA binary\n0123456789ab",
       "COUNT 0"},
      {"size3.pcd",
       "FIELDS a x y z\nSIZE -4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nPOINTS 1\nDATA ascii\n0 1 2 3\n",
       "SIZE -4"},
      {"twice.pcd",
       "FIELDS x x y z\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nPOINTS 1\nDATA ascii\n0 1 2 3\n",
       "given twice"},
      {"novalue.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS\nDATA ascii\n",
       "POINTS is not a count"},
      {"records.pcd",
       "FIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nCOUNT 1 1 1\nPOINTS 20\nDATA binary\n" +
           std::string(200, '\0'),
       "more than the file holds"},
      {"word.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\nDATA ascii\n1 abc 3\n",
       "'abc' is not a number"},
      // PLY headers CGAL's reader would take wrongly (a property before any element: undefined
      // behaviour, found by fuzz_cloud), an element count beyond the file, no z, an integer z.
      {"early.ply",
       "ply\nformat ascii 1.0\nproperty float x\nelement vertex 1\nproperty float y\n"
       "property float z\nend_header\n0 0 0\n",
       "a property before any element"},
      {"many.ply",
       "ply\nformat ascii 1.0\nelement vertex 99999999\nproperty float x\nproperty float y\n"
       "property float z\nend_header\n0 0 0\n",
       "a count the file's size can hold"},
      {"flat.ply",
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
       "end_header\n0 0\n",
       "no property z"},
      {"integer.ply",
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
       "property short z\nend_header\n0 0 1\n",
       "must be float or double"},
      // A coordinate CGAL's reader would take from a list, and a second vertex element by its
      // other name, with integer coordinates.
      {"list.ply",
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty list uchar float x\nproperty float x\n"
       "property float y\nproperty float z\nend_header\n1 0 0 0 0\n",
       "must be one float or double"},
      {"vertices.ply",
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
       "property float z\nelement vertices 1\nproperty int x\nproperty int y\n"
       "property int z\nend_header\n0 0 0\n1 1 1\n",
       "a second vertex element"},
      {"few.xyz", "0 0 0\n1 0 0\n0 1 0\n", "too small"},
      {"words.xyz", "1 2 3\n4 five 6\n", "line 2"},
      {"nan.xyz", "nan nan nan\n", "no valid point"},
  };
  for (const Bad& b : bad) {
    const std::string path = Temp(b.name);
    std::ofstream(path, std::ios::binary) << b.text;
    try {
      LoadMesh(path);
      ADD_FAILURE() << path << " was accepted";
    } catch (const MeshLoadError& e) {
      EXPECT_NE(std::string(e.what()).find(b.words), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    }
  }
  // A PLY with faces is a mesh, not a cloud.
  const std::string mesh = Temp("tri.ply");
  std::ofstream(mesh) << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty "
                         "float y\nproperty float z\nelement face 1\nproperty list uchar int "
                         "vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  EXPECT_FALSE(IsPointCloudFile(mesh));
}

}  // namespace
}  // namespace insp::geometry

