// Fuzzes the mesh pipeline in this process: assimp's parsers, the scene-to-soup conversion
// (mesh_io), repair (mesh_repair), the world and its query index (world, mesh_index) and a few
// queries. The first byte picks the format, the rest is the file, read from memory. A
// malformed file must give MeshLoadError or std::invalid_argument, nothing else.
//
// The product reads meshes through ReadMeshFile, whose importer runs in a child process with
// time and memory limits (MeshLoadOptions::isolate_importer), so that assimp's own crashes and
// hangs on hostile files become errors; forking per input made this fuzzer run ~15 inputs/s.
// Here the parsers run in process, through one importer kept across inputs and restricted to
// the formats below (internal::MemoryMeshReader).
//
// Formats: STL, glTF and GLB in process, the first byte modulo 3 picking one. They hand our
// code everything it takes from a scene: arbitrary triangle soups (binary STL: any float
// pattern, NaN and infinity, degenerate and duplicate faces), node trees with transforms
// (mirroring, non-finite), several meshes, index arrays (out of range), points and lines
// (glTF). Left out, and read by the product only through the isolated importer, where a
// crash or a hang is a MeshLoadError (geometry/test/mesh_io_test.cc):
//  - OFF: assimp 5.2.5's OFF importer crashes inside libassimp within seconds of fuzzing;
//  - PLY: it spins for good on some inputs (found within a few seconds in process), and it
//    costs 7 ms an input under ASan (a 1 MB line buffer, mapped afresh by ASan every time);
//  - OBJ: 80 ms an input under ASan (a 16 MB line buffer filled twice per read, mapped afresh
//    every time), which alone would hold the fuzzer below 60 inputs/s.
// Their importers are unregistered, so assimp's fallback to reading by content cannot reach
// them either. These parsers are third-party code the product already isolates; what they
// hand our code — points and faces — the formats kept hand it too. A crash that assimp
// still has in the formats kept is told apart from ours by fuzz/run.sh (it re-runs each
// crash and reads the stack): counted and kept, not a failure.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "insp/geometry/mesh_io.h"
#include "insp/geometry/mesh_repair.h"
#include "insp/geometry/world.h"
#include "mesh_io_internal.h"
#include "fuzz_support.h"

namespace {

constexpr const char* kFormats[] = {"stl", "gltf", "glb"};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace insp::geometry;
  using insp::fuzz::Check;
  if (size < 1) return 0;
  static internal::MemoryMeshReader reader({std::begin(kFormats), std::end(kFormats)});
  const std::string format = insp::fuzz::FormatOf(kFormats, data[0]);
  const WorldOptions options;
  try {
    // What LoadWorld does with a mesh file: LoadMesh (read, repair), then MakeWorld.
    MeshReadResult read = reader.Read(data + 1, size - 1, format, options.load);
    RepairedMesh repaired = RepairMesh(read.soup, options.repair);
    const double ground_z = repaired.mesh.bounding_box().min.z();
    const World world =
        MakeWorld("fuzz." + format, std::move(repaired.mesh), std::move(repaired.report), {},
                  ground_z, Box{}, options.workspace_margin);
    Check(world.mesh->num_triangles() > 0);  // a world has a mesh
    // The queries the planner makes, from the box's centre and from outside it.
    const Box box = world.mesh->bounding_box();
    const Vec3 centre = box.Centre();
    const Vec3 outside = box.max + box.Size() + Vec3::Ones();
    Check(std::isfinite(world.index->SignedDistance(centre)));
    Check(world.index->Closest(outside).triangle >= 0);
    world.index->FirstHit(outside, centre - outside);
    world.index->SweptSphereClear(outside, centre, 0.01 * box.Diagonal() + 1e-3);
  } catch (const MeshLoadError&) {
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
