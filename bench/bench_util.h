// Shared by the benchmark programs.
#pragma once

#include <algorithm>
#include <vector>

namespace insp::bench {

/// The q-quantile (nearest rank) of v; 0 for an empty v.
inline double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())))];
}

}  // namespace insp::bench
