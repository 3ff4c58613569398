// A triangle mesh as plain data: vertices, faces and the per-triangle quantities the
// planner and the MPC use (outward unit normal, area, centroid). No CGAL types here.
#pragma once

#include <vector>

#include "insp/geometry/types.h"

namespace insp::geometry {

/// One triangle T_i of the mesh M (§1-3-2): vertices A, B, C counter-clockwise seen from
/// outside, outward unit normal n_i, area A(T_i) and centroid (the "centre" of §4-3-2).
struct Triangle {
  Vec3 a, b, c;
  Vec3 normal;  // zero for a degenerate triangle
  Vec3 centroid;
  double area = 0.0;
};

class TriangleMesh {
 public:
  TriangleMesh() = default;
  /// Throws std::invalid_argument when an index is out of range or a coordinate is not
  /// finite (the message names the face or vertex). Degenerate faces are kept (area 0).
  TriangleMesh(std::vector<Vec3> vertices, std::vector<Face> faces);

  const std::vector<Vec3>& vertices() const { return vertices_; }
  const std::vector<Face>& faces() const { return faces_; }
  const std::vector<Triangle>& triangles() const { return triangles_; }
  const Triangle& triangle(int i) const { return triangles_[static_cast<size_t>(i)]; }
  int num_triangles() const { return static_cast<int>(faces_.size()); }
  int num_vertices() const { return static_cast<int>(vertices_.size()); }
  bool empty() const { return faces_.empty(); }

  double surface_area() const { return surface_area_; }
  const Box& bounding_box() const { return bounding_box_; }

  /// Sum of the areas of the given triangles (ids must be valid).
  double AreaOf(const std::vector<int>& triangle_ids) const;

 private:
  std::vector<Vec3> vertices_;
  std::vector<Face> faces_;
  std::vector<Triangle> triangles_;
  double surface_area_ = 0.0;
  Box bounding_box_;
};

/// Appends `other` to `mesh` (vertices re-indexed); no welding.
TriangleMesh Concatenate(const TriangleMesh& mesh, const TriangleMesh& other);

}  // namespace insp::geometry
