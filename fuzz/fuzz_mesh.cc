// Fuzzes the mesh loader: the first byte picks the format (the importer goes by the file
// extension), the rest is the file. A malformed file must give MeshLoadError or
// std::invalid_argument, nothing else.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <string>

#include "insp/geometry/mesh_io.h"
#include "insp/geometry/world.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  static const char* kFormats[] = {"stl", "obj", "ply", "off", "gltf", "glb"};
  const std::string path = "/tmp/insp-fuzz-mesh-" + std::to_string(getpid()) + "." +
                           kFormats[data[0] % (sizeof kFormats / sizeof *kFormats)];
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data + 1), static_cast<std::streamsize>(size - 1));
  insp::geometry::WorldOptions options;
  // assimp spins for good on some inputs (one is a test in geometry/test/mesh_io_test.cc); the
  // isolated importer stops it at this timeout with a MeshLoadError, under libFuzzer's 30 s.
  options.load.import_timeout_s = 5.0;
  try {
    const insp::geometry::World world = insp::geometry::LoadWorld(path, options);
    if (world.mesh->num_triangles() <= 0) __builtin_trap();  // a world has a mesh
  } catch (const insp::geometry::MeshLoadError&) {
  } catch (const std::invalid_argument&) {
  }
  std::remove(path.c_str());
  return 0;
}
