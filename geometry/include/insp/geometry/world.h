// The world W (§1-2-4): a workspace box, the structure to inspect (a mesh with its query
// index and repair report) and ellipsoid obstacles. Loaded from a built-in scene name, a
// mesh file, or a YAML world file a user writes for their own structure.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "insp/geometry/ellipsoid.h"
#include "insp/geometry/mesh.h"
#include "insp/geometry/mesh_index.h"
#include "insp/geometry/mesh_io.h"
#include "insp/geometry/mesh_repair.h"

namespace insp::geometry {

struct World {
  std::string name;  // scene name or file path
  std::shared_ptr<const TriangleMesh> mesh;
  std::shared_ptr<const MeshIndex> index;
  MeshReport mesh_report;
  Box workspace;
  double ground_z = 0.0;  // the ground plane; the workspace does not go below it
  std::vector<Ellipsoid> obstacles;
};

struct WorldOptions {
  MeshLoadOptions load;
  RepairOptions repair;
  /// Default workspace: the mesh's box grown by this margin (m), not below the ground.
  double workspace_margin = 6.0;

  bool IsValid(std::string* why) const;
};

/// Builds a world around a repaired mesh. `workspace` empty = the default box. Validates the
/// obstacles (std::invalid_argument naming the obstacle).
World MakeWorld(std::string name, TriangleMesh mesh, MeshReport report,
                std::vector<Ellipsoid> obstacles, double ground_z, Box workspace,
                double workspace_margin);

/// `scene_or_file`: a built-in scene name (see scenes.h), a world file (.yaml/.yml) or a
/// mesh file. Throws MeshLoadError / std::invalid_argument with a message naming the problem.
World LoadWorld(const std::string& scene_or_file, const WorldOptions& options = {});

/// Reads a YAML world file:
///   mesh: hangar/a320.stl        # relative to the world file
///   units: mm                    # m, cm, mm, in, ft or metres per unit (default m)
///   up_axis: auto                # auto, x, y, z
///   ground_z: 0.0                # default: the mesh's lowest point
///   workspace: {min: [x, y, z], max: [x, y, z]}   # default: mesh box grown by margin
///   workspace_margin: 6.0
///   obstacles:
///     - {name: person, centre: [4, 0, 0.9], radii: [0.3, 0.3, 0.9], rpy_deg: [0, 0, 30]}
///   repair: {fill_holes: true, max_hole_edges: 200, stitch_borders: true}
/// Unknown keys are errors (a typo should not silently change a mission).
World LoadWorldFile(const std::string& path, const WorldOptions& options = {});

/// A file sent along with a mesh or a world file: the relative name it is referred to by, and
/// where it is on this machine.
struct BundledFile {
  std::string name;
  std::string path;
};

/// The files a mesh refers to (a glTF's buffers, an OBJ's materials), named relative to the
/// mesh's folder; none for formats that cannot refer to any (STL, PLY, OFF). MeshLoadError for
/// a file outside the mesh's folder (it has no relative name to be sent by).
std::vector<BundledFile> MeshReferencedFiles(const std::string& mesh_path,
                                             const MeshLoadOptions& options = {});

/// A world file made self-contained, to be sent to a server: its YAML with `mesh:` renamed to
/// the mesh's file name, and the files — the mesh and those it refers to — by those names.
struct WorldFileBundle {
  std::string world_yaml;
  std::vector<BundledFile> files;
};
WorldFileBundle BundleWorldFile(const std::string& path);

}  // namespace insp::geometry
