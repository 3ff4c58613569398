#include "insp/geometry/mesh.h"

#include <iomanip>
#include <sstream>
#include <stdexcept>

namespace insp::geometry {

std::string ToString(const Vec3& v) {
  std::ostringstream out;
  out << std::setprecision(17) << "[" << v.x() << ", " << v.y() << ", " << v.z() << "]";
  return out.str();
}

TriangleMesh::TriangleMesh(std::vector<Vec3> vertices, std::vector<Face> faces)
    : vertices_(std::move(vertices)), faces_(std::move(faces)) {
  const int n = static_cast<int>(vertices_.size());
  for (int i = 0; i < n; ++i) {
    if (!IsFinite(vertices_[static_cast<size_t>(i)])) {
      throw std::invalid_argument("vertex " + std::to_string(i) + " has a non-finite coordinate " +
                                  ToString(vertices_[static_cast<size_t>(i)]));
    }
  }
  triangles_.reserve(faces_.size());
  for (size_t f = 0; f < faces_.size(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int v = faces_[f][static_cast<size_t>(k)];
      if (v < 0 || v >= n) {
        throw std::invalid_argument("face " + std::to_string(f) + " refers to vertex " +
                                    std::to_string(v) + " but the mesh has " + std::to_string(n) +
                                    " vertices");
      }
    }
    Triangle t;
    t.a = vertices_[static_cast<size_t>(faces_[f][0])];
    t.b = vertices_[static_cast<size_t>(faces_[f][1])];
    t.c = vertices_[static_cast<size_t>(faces_[f][2])];
    const Vec3 cross = (t.b - t.a).cross(t.c - t.a);
    const double twice_area = cross.norm();
    t.area = 0.5 * twice_area;
    t.normal = twice_area > 0.0 ? Vec3(cross / twice_area) : Vec3::Zero();
    t.centroid = (t.a + t.b + t.c) / 3.0;
    surface_area_ += t.area;
    triangles_.push_back(t);
  }
  for (const Face& f : faces_) {
    for (int v : f) bounding_box_.Extend(vertices_[static_cast<size_t>(v)]);
  }
}

double TriangleMesh::AreaOf(const std::vector<int>& triangle_ids) const {
  double area = 0.0;
  for (int id : triangle_ids) area += triangles_.at(static_cast<size_t>(id)).area;
  return area;
}

TriangleMesh Concatenate(const TriangleMesh& mesh, const TriangleMesh& other) {
  std::vector<Vec3> vertices = mesh.vertices();
  std::vector<Face> faces = mesh.faces();
  const int offset = mesh.num_vertices();
  vertices.insert(vertices.end(), other.vertices().begin(), other.vertices().end());
  for (const Face& f : other.faces())
    faces.push_back({f[0] + offset, f[1] + offset, f[2] + offset});
  return TriangleMesh(std::move(vertices), std::move(faces));
}

}  // namespace insp::geometry
