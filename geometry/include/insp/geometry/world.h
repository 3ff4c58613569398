// The world W (§1-2-4): a workspace box, the structure to inspect (a mesh with its query
// index and repair report), ellipsoid obstacles and solid (mesh) obstacles. Loaded from a built-in
// scene name, a mesh file, or a YAML world file a user writes for their own structure.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "insp/geometry/ellipsoid.h"
#include "insp/geometry/mesh.h"
#include "insp/geometry/mesh_index.h"
#include "insp/geometry/mesh_io.h"
#include "insp/geometry/mesh_repair.h"
#include "insp/geometry/solid.h"

namespace insp::geometry {

struct World {
  std::string name;  // scene name or file path
  std::shared_ptr<const TriangleMesh> mesh;
  std::shared_ptr<const MeshIndex> index;
  MeshReport mesh_report;
  Box workspace;
  double ground_z = 0.0;  // the ground plane; the workspace does not go below it
  std::vector<Ellipsoid> obstacles;
  /// Obstacles with their true shape (truth worlds: the simulator, the range sensor, photos).
  /// The planner and the controller never see these meshes: they learn a solid as its
  /// `enclosing` ellipsoid, in `obstacles` of their model.
  std::vector<SolidObstacle> solids;
  /// One index over the union of the solids' meshes, solid after solid in order; nullptr when
  /// there are none. SetSolidObstacles sets it with `solids` and `solid_of_triangle`.
  std::shared_ptr<const MeshIndex> solids_index;
  /// solids_index triangle → index into `solids`.
  std::vector<int> solid_of_triangle;
  /// A world whose structure came as a point cloud: its input points (the mesh is the surface
  /// reconstructed through them); nullptr otherwise. The planner reports the fraction it sees.
  std::shared_ptr<const std::vector<Vec3>> cloud;
};

/// Replaces the world's solids and builds their index. Throws std::invalid_argument naming the
/// obstacle for an empty name or a mesh with an open component.
void SetSolidObstacles(World* world, std::vector<SolidObstacle> solids);

/// Every obstacle as an ellipsoid: World::obstacles, then each solid's `enclosing` one — for
/// those that know ellipsoids only (a controller told the obstacles, a viewer).
std::vector<Ellipsoid> ObstaclesAsEllipsoids(const World& world);

/// The world as the planner and the executive know it from `truth`: the same structure (its
/// mesh and index shared), workspace and ground; no solids; and obstacles only when
/// `obstacles_known` — then every one as an ellipsoid (ObstaclesAsEllipsoids).
World KnownWorld(const World& truth, bool obstacles_known);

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
                double workspace_margin, std::vector<SolidObstacle> solids = {});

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
///     - {name: tug, box: {size: [3, 1.8, 1.5]}, centre: [8, 0, 0.75], rpy_deg: [0, 0, 90]}
///     - {name: post, cylinder: {radius: 0.2, height: 2, segments: 24}, centre: [2, 6, 1]}
///     - name: stair-truck          # parts posed in the obstacle's frame (centre, rpy_deg)
///       centre: [0, 9, 0]
///       parts:
///         - {box: {size: [4, 2, 1.2]}, centre: [0, 0, 0.6]}
///         - {box: {size: [3, 1, 0.2]}, centre: [0.5, 0, 2.2], rpy_deg: [0, -30, 0]}
///     - {name: cart, mesh: cart.stl, units: mm, up_axis: z, centre: [3, -5, 0], rpy_deg: [0, 0,
///     0]}
///   repair: {fill_holes: true, max_hole_edges: 200, stitch_borders: true}
/// An obstacle has exactly one of radii (an ellipsoid), box, cylinder, parts (boxes, cylinders
/// and meshes; they must not overlap) or mesh (a solid: relative to the world file, default
/// units m and the world's up axis, loaded and repaired like the structure mesh, and closed).
/// The ellipsoid poses: centre and rpy_deg (roll, pitch, yaw in degrees, Z-Y-X); a cylinder's
/// axis is its local z, a box's edges its local axes; a mesh's own origin goes to `centre`.
/// Unknown keys are errors (a typo should not silently change a mission), as are non-finite
/// numbers, sizes ≤ 0 and open meshes: each names the obstacle and the field.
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
/// An obstacle mesh (obstacles[i].mesh or obstacles[i].parts[j].mesh) is renamed to
/// "obstacles/<i>/<file name>" (or "obstacles/<i>/<j>/<file name>") and sent with the files it
/// refers to beside it, so names never collide.
struct WorldFileBundle {
  std::string world_yaml;
  std::vector<BundledFile> files;
};
WorldFileBundle BundleWorldFile(const std::string& path);

}  // namespace insp::geometry
