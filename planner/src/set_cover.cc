#include "insp/planner/set_cover.h"

#include <cstddef>
#include <queue>

namespace insp::planner {

std::vector<int> LazyGreedyCover(const std::vector<std::vector<int>>& sets, std::vector<int> need) {
  auto gain = [&](int s) {
    int g = 0;
    for (int e : sets[static_cast<size_t>(s)]) g += need[static_cast<size_t>(e)] > 0 ? 1 : 0;
    return g;
  };
  // Max-heap of (upper bound on gain, -index): ties go to the lower index (deterministic).
  std::priority_queue<std::pair<int, int>> heap;
  for (int s = 0; s < static_cast<int>(sets.size()); ++s) {
    const int g = gain(s);
    if (g > 0) heap.push({g, -s});
  }
  std::vector<int> chosen;
  while (!heap.empty()) {
    const auto [bound, neg] = heap.top();
    heap.pop();
    const int s = -neg;
    const int g = gain(s);
    if (g == 0) continue;
    if (!heap.empty() && std::make_pair(g, neg) < heap.top()) {  // stale: re-insert, true gain
      heap.push({g, neg});
      continue;
    }
    chosen.push_back(s);
    for (int e : sets[static_cast<size_t>(s)]) {
      if (need[static_cast<size_t>(e)] > 0) --need[static_cast<size_t>(e)];
    }
  }
  return chosen;
}

std::vector<int> RemoveRedundant(const std::vector<std::vector<int>>& sets,
                                 const std::vector<int>& chosen, const std::vector<int>& need) {
  std::vector<int> count(need.size(), 0);
  for (int s : chosen) {
    for (int e : sets[static_cast<size_t>(s)]) ++count[static_cast<size_t>(e)];
  }
  std::vector<bool> keep(chosen.size(), true);
  for (size_t i = chosen.size(); i-- > 0;) {
    const auto& set = sets[static_cast<size_t>(chosen[i])];
    bool redundant = true;
    for (int e : set) {
      // Without this set, e would fall below what it needs (or below what it had, if less).
      if (need[static_cast<size_t>(e)] > 0 &&
          count[static_cast<size_t>(e)] <= need[static_cast<size_t>(e)]) {
        redundant = false;
        break;
      }
    }
    if (!redundant) continue;
    keep[i] = false;
    for (int e : set) --count[static_cast<size_t>(e)];
  }
  std::vector<int> out;
  for (size_t i = 0; i < chosen.size(); ++i) {
    if (keep[i]) out.push_back(chosen[i]);
  }
  return out;
}

}  // namespace insp::planner
