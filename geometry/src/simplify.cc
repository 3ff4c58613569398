#include "insp/geometry/simplify.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>
#include <unordered_map>

namespace insp::geometry {
namespace {

struct KeyHash {
  size_t operator()(const std::array<int64_t, 4>& k) const {
    uint64_t h = 1469598103934665603ull;
    for (int64_t v : k) h = (h ^ static_cast<uint64_t>(v)) * 1099511628211ull;
    return static_cast<size_t>(h);
  }
};

// One clustering at spacing `cell`.
SimplifiedMesh Cluster(const TriangleMesh& mesh, const std::vector<Vec3>& normals, double cell) {
  const std::vector<Vec3>& v = mesh.vertices();
  std::unordered_map<std::array<int64_t, 4>, int, KeyHash> cluster_of_key;
  std::vector<int> cluster(v.size());
  std::vector<Vec3> sum;
  std::vector<int> count;
  for (size_t i = 0; i < v.size(); ++i) {
    std::array<int64_t, 4> key;
    for (int k = 0; k < 3; ++k) key[k] = static_cast<int64_t>(std::floor(v[i][k] / cell));
    int axis = 0;
    normals[i].cwiseAbs().maxCoeff(&axis);
    key[3] = 2 * axis + (normals[i][axis] < 0.0 ? 1 : 0);
    const auto [it, fresh] = cluster_of_key.try_emplace(key, static_cast<int>(sum.size()));
    if (fresh) {
      sum.push_back(Vec3::Zero());
      count.push_back(0);
    }
    cluster[i] = it->second;
    sum[static_cast<size_t>(it->second)] += v[i];
    ++count[static_cast<size_t>(it->second)];
  }
  std::vector<Vec3> vertices(sum.size());
  for (size_t c = 0; c < sum.size(); ++c) vertices[c] = sum[c] / count[c];
  SimplifiedMesh out;
  out.cell = cell;
  out.face_of.assign(mesh.faces().size(), -1);
  std::vector<Face> faces;
  std::unordered_map<std::array<int64_t, 4>, int, KeyHash> face_of_corners;
  for (size_t f = 0; f < mesh.faces().size(); ++f) {
    const Face& in = mesh.faces()[f];
    const Face c = {cluster[static_cast<size_t>(in[0])], cluster[static_cast<size_t>(in[1])],
                    cluster[static_cast<size_t>(in[2])]};
    if (c[0] == c[1] || c[1] == c[2] || c[0] == c[2]) continue;
    std::array<int64_t, 3> sorted = {c[0], c[1], c[2]};
    std::sort(sorted.begin(), sorted.end());
    // Two faces on the same corners wound the other way round (the two sides of a sheet) stay
    // two faces: the winding is the parity of the corners' order from the smallest.
    const int first = static_cast<int>(std::min_element(c.begin(), c.end()) - c.begin());
    const int64_t winding =
        c[static_cast<size_t>((first + 1) % 3)] < c[static_cast<size_t>((first + 2) % 3)] ? 0 : 1;
    const auto [it, fresh] = face_of_corners.try_emplace({sorted[0], sorted[1], sorted[2], winding},
                                                         static_cast<int>(faces.size()));
    if (fresh) faces.push_back(c);
    out.face_of[f] = it->second;
  }
  // Only the clusters some face uses: the index the mesh gets.
  std::vector<int> used(vertices.size(), -1);
  std::vector<Vec3> kept;
  for (Face& f : faces) {
    for (int& i : f) {
      int& u = used[static_cast<size_t>(i)];
      if (u < 0) {
        u = static_cast<int>(kept.size());
        kept.push_back(vertices[static_cast<size_t>(i)]);
      }
      i = u;
    }
  }
  out.mesh = TriangleMesh(std::move(kept), std::move(faces));
  return out;
}

}  // namespace

SimplifiedMesh SimplifyByClustering(const TriangleMesh& mesh, int target_triangles) {
  if (target_triangles < 4)
    throw std::invalid_argument("simplification target " + std::to_string(target_triangles) +
                                " must be at least 4 triangles");
  if (mesh.num_triangles() <= target_triangles) {
    SimplifiedMesh same;
    same.mesh = mesh;
    same.face_of.resize(mesh.faces().size());
    for (size_t f = 0; f < same.face_of.size(); ++f) same.face_of[f] = static_cast<int>(f);
    return same;
  }
  // Area-weighted vertex normals: the direction a cell is split by.
  std::vector<Vec3> normals(mesh.vertices().size(), Vec3::Zero());
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    const Triangle& tri = mesh.triangle(t);
    for (int i : mesh.faces()[static_cast<size_t>(t)])
      normals[static_cast<size_t>(i)] += tri.area * tri.normal;
  }
  // A surface of area A in cells of side h has about A / h² vertices and twice as many faces.
  double cell = std::sqrt(2.0 * mesh.surface_area() / target_triangles);
  // (Not below a millionth of the box: a near-zero area would make cells of 1e-17 m.)
  const double diagonal = mesh.bounding_box().Size().norm();
  if (!(cell > 1e-6 * diagonal)) cell = std::max(1e-6 * diagonal, 1e-9);
  SimplifiedMesh best = Cluster(mesh, normals, cell);
  for (int round = 0; round < 2; ++round) {
    const double ratio =
        static_cast<double>(best.mesh.num_triangles()) / static_cast<double>(target_triangles);
    if (std::abs(ratio - 1.0) < 0.15 || best.mesh.num_triangles() == 0) break;
    cell = std::max(cell * std::sqrt(ratio), std::max(1e-6 * diagonal, 1e-9));
    best = Cluster(mesh, normals, cell);
  }
  return best;
}

}  // namespace insp::geometry
