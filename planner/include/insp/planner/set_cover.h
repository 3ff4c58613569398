// Lazy greedy set cover with multiplicity: pick the set with the largest marginal gain
// (number of elements still needing a view) until every coverable element has `min_views`
// distinct sets or no set adds anything. Marginal gains only shrink (submodular), so a
// stale upper bound in the priority queue is re-evaluated only when it reaches the top.
#pragma once

#include <vector>

namespace insp::planner {

/// `sets[i]` lists element ids in [0, n_elements); `need[e]` is how many sets element e
/// still needs (0 = ignore). Returns the chosen set indices in the order chosen.
std::vector<int> LazyGreedyCover(const std::vector<std::vector<int>>& sets, std::vector<int> need);

/// Drops chosen sets, latest first, whose elements all keep `need` views without them.
/// Returns the kept sets in their original order (a subset of `chosen`).
std::vector<int> RemoveRedundant(const std::vector<std::vector<int>>& sets,
                                 const std::vector<int>& chosen, const std::vector<int>& need);

}  // namespace insp::planner
