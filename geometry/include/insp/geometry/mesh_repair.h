// Validation and repair with CGAL Polygon Mesh Processing: merge duplicates, drop degenerate
// faces, stitch borders, fill small holes, orient consistently and outward. A mesh that
// stays open is still usable as a surface ("outside" = the normals' side), with a warning.
#pragma once

#include <string>
#include <vector>

#include "insp/geometry/mesh.h"
#include "insp/geometry/mesh_io.h"

namespace insp::geometry {

struct RepairOptions {
  bool stitch_borders = true;
  bool fill_holes = true;
  /// Holes with more boundary edges than this are left open (a cut-off surface is not a hole).
  int max_hole_edges = 200;
  /// Holes whose (vector) area exceeds this fraction of the mesh's surface area are left
  /// open: a missing panel is a hole, an open shell's rim is not. (0, 1].
  double max_hole_area_fraction = 0.25;
  /// Self-intersection test; skipped (reported as unknown) above this many faces.
  int self_intersection_max_faces = 300000;

  bool IsValid(std::string* why) const;
};

/// What was found in the input and what repair did. Counts refer to triangles and edges.
struct MeshReport {
  // Found in the input soup.
  int input_vertices = 0;
  int input_faces = 0;
  int cloud_points = 0;       // a point cloud's valid points (0: the input was a mesh)
  int cloud_points_used = 0;  // after thinning, those the surface was reconstructed through
  int degenerate_faces = 0;    // zero area or a repeated vertex
  int duplicate_faces = 0;     // same three vertices as another face (either orientation)
  int boundary_edges = 0;      // edges with one face
  int non_manifold_edges = 0;  // edges with three or more faces
  int holes = 0;               // boundary cycles after stitching
  // What repair did.
  int duplicate_vertices_merged = 0;
  int faces_removed = 0;  // degenerate and duplicate faces dropped
  int non_manifold_vertices_split = 0;
  int borders_stitched = 0;  // pairs of border halfedges glued together
  int holes_filled = 0;
  int faces_added = 0;       // by hole filling
  int faces_reoriented = 0;  // faces whose winding was flipped
  // The result.
  int vertices = 0;
  int faces = 0;
  int components = 0;
  int components_closed = 0;  // components without a boundary edge: they have an inside
  int holes_left = 0;
  int boundary_edges_left = 0;
  bool closed = false;  // every component is closed
  bool manifold = false;
  bool outward_oriented = false;  // only meaningful when closed
  int self_intersections = -1;    // intersecting face pairs; -1 = not checked
  std::vector<std::string> warnings;

  /// One line per finding, for `insp world info`.
  std::string Summary() const;
};

struct RepairedMesh {
  TriangleMesh mesh;
  MeshReport report;
  std::vector<Vec3> cloud_points;  // a point cloud's valid input points (LoadMesh), else empty
};

/// Repairs a soup (any TriangleMesh). Throws MeshLoadError when nothing usable remains
/// (for example every face is degenerate); std::invalid_argument for bad options.
RepairedMesh RepairMesh(const TriangleMesh& soup, const RepairOptions& options = {});

/// ReadMeshFile + RepairMesh, with the read statistics folded into the report. Errors name `path`.
RepairedMesh LoadMesh(const std::string& path, const MeshLoadOptions& load_options = {},
                      const RepairOptions& repair_options = {});

/// Signed enclosed volume (divergence theorem); positive for a closed outward mesh.
double SignedVolume(const TriangleMesh& mesh);

}  // namespace insp::geometry
