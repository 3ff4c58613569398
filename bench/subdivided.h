// A mesh made finer for the planner benchmark's scale rows (issue 15): every triangle cut into
// k² by the lines through k − 1 points on each edge, the points on a shared edge shared by both
// triangles (computed from the edge's lower vertex id, so that they are the same bits) — the
// same surface with k² times the triangles, as a photogrammetry mesh of the structure would have.
#pragma once

#include <array>
#include <map>
#include <utility>
#include <vector>

#include "insp/geometry/mesh.h"

namespace insp::bench {

inline geometry::TriangleMesh Subdivided(const geometry::TriangleMesh& mesh, int k) {
  using geometry::Vec3;
  std::vector<Vec3> vertices = mesh.vertices();
  std::vector<geometry::Face> faces;
  faces.reserve(mesh.faces().size() * static_cast<size_t>(k) * static_cast<size_t>(k));
  std::map<std::pair<int, int>, int> edge_first;  // (lo, hi) → the id of its first inner point
  const auto edge_point = [&](int u, int v, int i) {  // the i-th of k − 1 points from u to v
    const bool flip = u > v;
    const int lo = flip ? v : u, hi = flip ? u : v;
    const int from_lo = flip ? k - i : i;
    auto [it, fresh] = edge_first.try_emplace({lo, hi}, static_cast<int>(vertices.size()));
    if (fresh)
      for (int s = 1; s < k; ++s)
        vertices.push_back((static_cast<double>(k - s) * mesh.vertices()[static_cast<size_t>(lo)] +
                            static_cast<double>(s) * mesh.vertices()[static_cast<size_t>(hi)]) /
                           static_cast<double>(k));
    return it->second + from_lo - 1;
  };
  for (const geometry::Face& f : mesh.faces()) {
    const int a = f[0], b = f[1], c = f[2];
    // id[i][j]: the point (k − i − j) a + i b + j c, over k.
    std::vector<std::vector<int>> id(static_cast<size_t>(k) + 1);
    for (int i = 0; i <= k; ++i) {
      id[static_cast<size_t>(i)].resize(static_cast<size_t>(k - i) + 1);
      for (int j = 0; i + j <= k; ++j) {
        int v;
        if (i == 0 && j == 0) v = a;
        else if (i == k) v = b;
        else if (j == k) v = c;
        else if (j == 0) v = edge_point(a, b, i);
        else if (i == 0) v = edge_point(a, c, j);
        else if (i + j == k) v = edge_point(b, c, j);
        else {
          v = static_cast<int>(vertices.size());
          const auto& p = mesh.vertices();
          vertices.push_back((static_cast<double>(k - i - j) * p[static_cast<size_t>(a)] +
                              static_cast<double>(i) * p[static_cast<size_t>(b)] +
                              static_cast<double>(j) * p[static_cast<size_t>(c)]) /
                             static_cast<double>(k));
        }
        id[static_cast<size_t>(i)][static_cast<size_t>(j)] = v;
      }
    }
    for (int i = 0; i < k; ++i) {
      for (int j = 0; i + j < k; ++j) {
        const auto at = [&](int x, int y) { return id[static_cast<size_t>(x)][static_cast<size_t>(y)]; };
        faces.push_back({at(i, j), at(i + 1, j), at(i, j + 1)});
        if (i + j + 1 < k) faces.push_back({at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)});
      }
    }
  }
  return geometry::TriangleMesh(std::move(vertices), std::move(faces));
}

}  // namespace insp::bench
