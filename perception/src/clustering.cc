#include "insp/perception/clustering.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <unordered_map>

#include "insp/perception/voxel_grid.h"

namespace insp::perception {
namespace {

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(int n) : parent(static_cast<size_t>(n)) {
    std::iota(parent.begin(), parent.end(), 0);
  }
  int Find(int i) {
    while (parent[static_cast<size_t>(i)] != i) {
      int& p = parent[static_cast<size_t>(i)];
      p = parent[static_cast<size_t>(p)];  // path halving
      i = p;
    }
    return i;
  }
  void Join(int a, int b) {
    a = Find(a);
    b = Find(b);
    if (a != b) parent[static_cast<size_t>(std::max(a, b))] = std::min(a, b);
  }
};

}  // namespace

std::vector<std::vector<int>> EuclideanClusters(const std::vector<geometry::Vec3>& points,
                                                double tolerance, int min_points) {
  if (!(tolerance > 0.0) || !std::isfinite(tolerance))
    throw std::invalid_argument("clustering tolerance " + std::to_string(tolerance) +
                                " must be finite and > 0");
  if (min_points < 1)
    throw std::invalid_argument("clustering min_points " + std::to_string(min_points) +
                                " must be >= 1");
  const int n = static_cast<int>(points.size());
  // Cells of edge = tolerance: a neighbour within the tolerance is in one of the 27 around.
  std::unordered_map<uint64_t, std::vector<int>> cells;
  cells.reserve(points.size());
  std::vector<uint64_t> key(points.size());
  for (int i = 0; i < n; ++i) {
    key[static_cast<size_t>(i)] = VoxelKey(points[static_cast<size_t>(i)], tolerance);
    cells[key[static_cast<size_t>(i)]].push_back(i);
  }
  const double tol2 = tolerance * tolerance;
  UnionFind sets(n);
  for (int i = 0; i < n; ++i) {
    const geometry::Vec3& p = points[static_cast<size_t>(i)];
    for (int di = -1; di <= 1; ++di) {
      for (int dj = -1; dj <= 1; ++dj) {
        for (int dk = -1; dk <= 1; ++dk) {
          const auto it = cells.find(NeighbourKey(key[static_cast<size_t>(i)], di, dj, dk));
          if (it == cells.end()) continue;
          for (int j : it->second) {
            if (j > i && (points[static_cast<size_t>(j)] - p).squaredNorm() <= tol2)
              sets.Join(i, j);
          }
        }
      }
    }
  }
  // Roots are the smallest index of their set, so walking i upwards meets clusters in order of
  // their smallest member.
  std::vector<int> slot(points.size(), -1);
  std::vector<std::vector<int>> clusters;
  for (int i = 0; i < n; ++i) {
    const int r = sets.Find(i);
    if (slot[static_cast<size_t>(r)] < 0) {
      slot[static_cast<size_t>(r)] = static_cast<int>(clusters.size());
      clusters.emplace_back();
    }
    clusters[static_cast<size_t>(slot[static_cast<size_t>(r)])].push_back(i);
  }
  std::erase_if(clusters,
                [&](const std::vector<int>& c) { return static_cast<int>(c.size()) < min_points; });
  return clusters;
}

}  // namespace insp::perception
