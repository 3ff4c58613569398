// Point clouds in: a scan read as points (PCD ascii and binary, PLY vertices without faces,
// XYZ text) and a surface reconstructed from them (CGAL: jet-fitted normals oriented along a
// minimum spanning tree, advancing-front surface reconstruction wound along the normals),
// so a scan can be planned like a mesh. ReadMeshFile (mesh_io.h) takes these files and returns
// the reconstruction; what was done is counted in MeshReadStats.
#pragma once

#include <string>
#include <vector>

#include "insp/geometry/mesh.h"

namespace insp::geometry {

/// Whether `path` names a point cloud: a .pcd or .xyz file, or a .ply file whose header
/// declares no faces. Reads at most the PLY header.
bool IsPointCloudFile(const std::string& path);

struct PointCloud {
  std::vector<Vec3> points;
  int invalid_points = 0;  // rows with a NaN or infinite coordinate (PCD's "no return"), dropped
};

/// Reads the points of a PCD (DATA ascii or binary, fields x y z of type F 4/8 among any
/// others), a PLY's vertices (ascii or binary) or an XYZ file (x y z [more columns] per line,
/// '#' comments). Throws MeshLoadError (mesh_io.h) naming the file and the problem: unreadable,
/// no x/y/z fields, DATA binary_compressed, truncated data, fewer points than the header says.
/// The format is the path's extension, or `format` ("pcd", "xyz" or "ply") when given.
PointCloud ReadPointCloud(const std::string& path, const std::string& format = "");

struct ReconstructionOptions {
  int neighbours = 18;  // k of the jet fitting and the normal orientation
  /// Clouds with more points are thinned on a voxel grid first (the reconstruction's time
  /// grows faster than linearly); the count is reported.
  int max_points = 400000;
};

struct Reconstruction {
  TriangleMesh mesh;
  int points_used = 0;    // after thinning
  int faces_flipped = 0;  // all of them when most were wound against the oriented normals
  double average_spacing_m = 0.0;
};

/// The surface through `points` (at least 16, finite). Throws MeshLoadError when no surface
/// comes out (collinear or coplanar-degenerate input, too few points).
Reconstruction ReconstructSurface(const std::vector<Vec3>& points,
                                  const ReconstructionOptions& options = {});

}  // namespace insp::geometry
