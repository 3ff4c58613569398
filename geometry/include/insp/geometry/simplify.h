// A coarse copy of a big mesh for scoring candidate views (issue 15's multi-resolution): vertex
// clustering (Rossignac & Borrel 1993) — the vertices snapped to a uniform grid, each cell's
// vertices merged into their mean, the faces whose corners fell into fewer than three cells
// dropped. One pass over the mesh (a million triangles in well under a second, where an edge
// collapse with error quadrics takes tens), at the price of shape: a cell's vertices on two
// sides of a thin part would fuse its skins, so a cell is split by the direction of its
// vertices' normals (the sign of the largest component), and the skins stay apart.
#pragma once

#include <vector>

#include "insp/geometry/mesh.h"

namespace insp::geometry {

struct SimplifiedMesh {
  TriangleMesh mesh;
  /// For each face of the input, the face of `mesh` it became (−1: it collapsed to an edge
  /// or a point); several input faces may share one.
  std::vector<int> face_of;
  double cell = 0.0;  // m, the grid's spacing: every vertex moved less than its diagonal
};

/// Clusters `mesh` to about `target_triangles` faces (the cell from the area, refined twice);
/// a mesh already at most that size comes back unchanged. Throws std::invalid_argument for a
/// target below 4.
SimplifiedMesh SimplifyByClustering(const TriangleMesh& mesh, int target_triangles);

}  // namespace insp::geometry
