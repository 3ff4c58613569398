// Euclidean clustering: the connected components of the graph joining points closer than a
// tolerance (single linkage, as PCL's EuclideanClusterExtraction), found with a hashed grid
// of cell = tolerance (27 neighbouring cells per point) and union–find.
#pragma once

#include <vector>

#include "insp/geometry/types.h"

namespace insp::perception {

/// Clusters of `points` (indices into it) whose members are chained by steps ≤ tolerance;
/// clusters with fewer than min_points members are dropped. Each cluster's indices ascend and
/// clusters are ordered by their smallest index (deterministic). Throws std::invalid_argument
/// for tolerance ≤ 0 or min_points < 1.
std::vector<std::vector<int>> EuclideanClusters(const std::vector<geometry::Vec3>& points,
                                                double tolerance, int min_points = 1);

}  // namespace insp::perception
