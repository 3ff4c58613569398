// Fuzzes the point-cloud readers (geometry/point_cloud.h ReadPointCloud: PCD ascii and binary
// headers and records, PLY vertices without faces, XYZ text), our own parsers. The first byte
// picks the format, the rest is the file, written where the reader opens it. A malformed file
// must give MeshLoadError, nothing else, and what is read must be finite points.
//
// The surface reconstruction (CGAL's) is left out: the product runs it in the importer's child
// process with time and memory limits (mesh_io.cc), where a crash or a hang is a MeshLoadError.
#include <unistd.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <fstream>
#include <string>

#include "insp/geometry/mesh_io.h"
#include "insp/geometry/point_cloud.h"
#include "fuzz_support.h"

namespace {

constexpr const char* kFormats[] = {"pcd", "xyz", "ply"};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace insp::geometry;
  using insp::fuzz::Check;
  if (size < 1) return 0;
  static const std::string base = "/tmp/insp-fuzz-cloud-" + std::to_string(::getpid());
  const std::string path = base + "." + insp::fuzz::FormatOf(kFormats, data[0]);
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data + 1), static_cast<std::streamsize>(size - 1));
  }
  try {
    const PointCloud cloud = ReadPointCloud(path);
    Check(cloud.invalid_points >= 0);
    for (const Vec3& p : cloud.points)
      Check(std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z()));
  } catch (const MeshLoadError&) {
  }
  return 0;
}
