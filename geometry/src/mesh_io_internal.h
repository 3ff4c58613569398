// Reading a mesh from memory in this process, for the mesh fuzzer (fuzz/fuzz_mesh.cc): the
// parsers and the same scene-to-soup conversion as ReadMeshFile (sub-meshes merged, node
// transforms baked, up axis and units applied, vertices welded), without the child process,
// its limits or a file. Not for the product: ReadMeshFile keeps the importer isolated.
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "insp/geometry/mesh_io.h"

namespace insp::geometry::internal {

/// The main of insp-import, the program ReadMeshFile execs to read and reconstruct a point
/// cloud in a fresh process (`--cloud OUT_FD PATH FORMAT UNIT_SCALE UP_AXIS MEMORY_MB`, PATH the
/// file open as a descriptor, the same for every file): it writes the result to OUT_FD as the
/// forked importer does and exits. 2 for arguments it was not started with.
int RunCloudImportHelper(int argc, char** argv);
/// The program ReadMeshFile execs for a point cloud: insp-import beside this program, else
/// where this build put it (for the test programs in their own folder); "" when there is none
/// (then the cloud is reconstructed in a forked child, with a note on stderr).
std::string CloudImportHelper();

/// One assimp importer kept across reads (building one registers every importer assimp has
/// and every post-processing step), restricted to some formats. Not thread-safe.
class MemoryMeshReader {
 public:
  /// `extensions` (lower case, no dot: "stl", "glb"): the importers kept; every other one is
  /// unregistered, so that reading by content (assimp's fallback when the named format's
  /// importer refuses the bytes) cannot reach it either.
  explicit MemoryMeshReader(const std::vector<std::string>& extensions);
  ~MemoryMeshReader();
  MemoryMeshReader(const MemoryMeshReader&) = delete;
  MemoryMeshReader& operator=(const MemoryMeshReader&) = delete;

  /// Reads `size` bytes as a file of format `extension` (no dot). Files it refers to are not
  /// opened. MeshLoadError for unusable input, std::invalid_argument for bad options;
  /// `options.isolate_importer` and the limits are ignored.
  MeshReadResult Read(const void* data, size_t size, const std::string& extension,
                      const MeshLoadOptions& options);

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace insp::geometry::internal
