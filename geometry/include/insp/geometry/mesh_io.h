// Reading meshes through assimp (STL, OBJ, PLY, OFF, glTF/GLB, and whatever else assimp
// reads) and writing STL/OBJ/PLY/OFF. Reading returns the raw soup: sub-meshes merged, node
// transforms baked, units and up-axis applied, vertices welded. Repair is mesh_repair.h.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "insp/geometry/mesh.h"

namespace insp::geometry {

/// Which axis of the file points up. kAuto: the up axis the file declares, as the importer
/// that read it reports it (Collada's <up_axis>, FBX's UpAxis/UpAxisSign, glTF's +Y), +Z for
/// formats that declare none (STL, OBJ, PLY, OFF). kX, kY, kZ override any declaration: the
/// named axis of the file's own coordinates becomes +Z.
enum class UpAxis { kAuto, kX, kY, kZ };

struct MeshLoadOptions {
  /// Metres per file unit (0.001 for a file in millimetres). Must be finite and > 0.
  double unit_scale = 1.0;
  UpAxis up_axis = UpAxis::kAuto;
  /// Vertices closer than this fraction of the bounding-box diagonal are welded. [0, 0.01].
  double weld_tolerance = 1e-7;
  /// Run the importer in a child process, so that a crash (assimp aborts on some malformed
  /// files) or a hang in a parser becomes an error instead of taking the caller down.
  bool isolate_importer = true;
  /// Seconds the importer may take before it is stopped.
  double import_timeout_s = 120.0;
  /// Address-space limit of the importer process (MB): a header claiming billions of
  /// vertices fails fast instead of exhausting memory.
  int64_t import_memory_limit_mb = 4096;
  /// When not empty, the only folders the importer may read from: the mesh file and every
  /// file it refers to (a glTF's buffers, an OBJ's materials, ...) must resolve, symlinks and
  /// `..` followed, inside one of them. A mesh that refers to a file outside is refused naming
  /// it, before that file is opened (a server reading uploaded meshes sets this).
  std::vector<std::string> allowed_roots;

  bool IsValid(std::string* why) const;
};

/// Parses "m", "cm", "mm", "in", "ft" or a positive number (metres per unit).
/// Throws std::invalid_argument naming the text otherwise.
double ParseUnitScale(const std::string& text);
/// Parses "auto", "x", "y", "z" (case-insensitive). Throws std::invalid_argument otherwise.
UpAxis ParseUpAxis(const std::string& text);

/// Unusable input: unreadable, unknown format, empty, non-finite coordinates, no faces.
/// The message names the file and the problem.
class MeshLoadError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A mesh outside MeshLoadOptions::allowed_roots, or one that refers to a file outside them.
class MeshAccessError : public MeshLoadError {
 public:
  using MeshLoadError::MeshLoadError;
};

/// Counts of what reading did before any repair.
struct MeshReadStats {
  int sub_meshes = 0;
  int input_vertices = 0;      // over all sub-meshes, before welding
  int input_faces = 0;         // triangles after assimp triangulation
  int welded_vertices = 0;     // vertices removed by welding
  int skipped_primitives = 0;  // points and lines, which carry no surface
  // A point cloud (point_cloud.h): its valid points, the rows dropped as NaN or infinite, the
  // points left after thinning, and the faces of the surface reconstructed through them.
  int cloud_points = 0;
  int cloud_invalid_points = 0;
  int cloud_points_used = 0;
  int reconstructed_faces = 0;
};

struct MeshReadResult {
  TriangleMesh soup;
  MeshReadStats stats;
  /// The other files the importer read (resolved paths, in the order it opened them): what a
  /// mesh needs besides itself, e.g. to send it to a server.
  std::vector<std::string> referenced_files;
  /// A point cloud's valid points, units and up axis applied (empty for a mesh).
  std::vector<Vec3> cloud_points;
};

/// Reads `path`; throws MeshLoadError for unusable input, std::invalid_argument for bad options.
/// A point cloud (point_cloud.h: .pcd, .xyz, a .ply without faces) is read as its points, with
/// the units and up axis applied, and the surface reconstructed through them is the soup.
MeshReadResult ReadMeshFile(const std::string& path, const MeshLoadOptions& options = {});

/// Writes the mesh; the format follows the extension (.stl binary, .obj, .ply ASCII, .off).
/// Throws std::runtime_error when the file cannot be written or the extension is unknown.
void WriteMeshFile(const TriangleMesh& mesh, const std::string& path);

}  // namespace insp::geometry
