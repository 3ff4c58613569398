// Travelling salesman on a symmetric cost matrix with node 0 fixed as start and end (home):
// nearest-neighbour construction, 2-opt and Or-opt moves until none improves, then iterated
// local search with seeded double-bridge kicks (deterministic).
#pragma once

#include <vector>

#include <Eigen/Core>

namespace insp::planner {

/// The tour as a node order starting with 0 (the return to 0 is implied). `kicks`: the iterated
/// local search's kicks (−1: 3,000 up to 1,000 nodes, none above; 0: the local search only).
std::vector<int> SolveTsp(const Eigen::MatrixXd& cost, int kicks = -1);
/// Exact optimum by Held–Karp dynamic programming; for at most 16 nodes.
std::vector<int> SolveTspExact(const Eigen::MatrixXd& cost);
/// Cost of the closed tour.
double TourCost(const Eigen::MatrixXd& cost, const std::vector<int>& tour);

}  // namespace insp::planner
