#include "tour_internal.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <stdexcept>

#include "insp/geometry/scenes.h"

namespace insp::planner::internal {
namespace {

// The cube scene: a 5 m cube on the ground, x and y in [−2.5, 2.5], z in [0, 5].
const geometry::World& Cube() {
  static const geometry::World world = geometry::MakeBuiltinScene("cube");
  return world;
}

double TourLength(const Vec3& home, const std::vector<Vec3>& position,
                  const std::vector<int>& order) {
  double length = 0.0;
  Vec3 at = home;
  for (int c : order) {
    length += (position[static_cast<size_t>(c)] - at).norm();
    at = position[static_cast<size_t>(c)];
  }
  return length + (home - at).norm();
}

// Worked by hand, all at z = 10 (above the cube, so every edge is free and costs its length):
// home (−10, 0); the tour visits c0 (−5, 0) seeing {0}, c1 (0, 8) seeing {1}, c2 (5, 0) seeing
// {2}. Candidate c3 (0, 0) sees {1, 2}; c4 (0, −1) sees {0} only.
//  - c0 ({0}): between home and c1 it costs 5 + √89 = 14.43; c4, the other candidate seeing 0,
//    would cost √101 + 9 = 19.05.
//  - c1: between c0 and c2 it costs 2√89 = 18.87; c3 (10) sees its {1}: it moves there.
//  - c2: {2} is now seen twice, c2 is needed by nothing and c3 → home (10) is cheaper than
//    c3 → c2 → home (20): dropped.
//  - The second pass: c0 between home and c3 costs 10, c4 would cost √101 + 1; nothing moves.
// The tour goes from 5 + 2√89 + 15 = 38.87 m to 20 m.
TEST(RelocateViews, AViewMovesToACandidateOnItsWayAndAViewNoLongerNeededIsDropped) {
  const std::vector<Vec3> position = {{-5, 0, 10}, {0, 8, 10}, {5, 0, 10}, {0, 0, 10},
                                      {0, -1, 10}};
  const std::vector<std::vector<int>> sets = {{0}, {1}, {2}, {1, 2}, {0}};
  const std::vector<int> need = {1, 1, 1};
  const Vec3 home(-10, 0, 10);
  const PlannerOptions options;
  CandidateEdges edges(Cube(), options, position, home, 0.475);
  std::vector<int> order = {0, 1, 2};
  EXPECT_NEAR(TourLength(home, position, order), 20.0 + 2.0 * std::sqrt(89.0), 1e-12);
  ASSERT_TRUE(RelocateViews(&edges, sets, need, Clock::time_point::max(), &order));
  EXPECT_EQ(order, (std::vector<int>{0, 3}));
  EXPECT_NEAR(TourLength(home, position, order), 20.0, 1e-12);
}

// At z = 2.5, beside the cube: c1 (0, 9) between c0 (−8, 0) and c2 (8, 0) costs 2√145 = 24.08.
// c3 (0, −3.2) sees its triangle and would cost 2√74.24 = 17.23, but its edges cross the cube;
// c4 (0, −6) costs 20 with free edges: c1 moves to c4, not c3.
TEST(RelocateViews, AViewDoesNotMoveWhereAnEdgeWouldCrossTheStructure) {
  const std::vector<Vec3> position = {{-8, 0, 2.5}, {0, 9, 2.5}, {8, 0, 2.5}, {0, -3.2, 2.5},
                                      {0, -6, 2.5}};
  const std::vector<std::vector<int>> sets = {{0}, {1}, {2}, {1}, {1}};
  const double r_edge = 0.475;
  ASSERT_FALSE(SegmentFree(Cube(), position[0], position[3], r_edge));
  ASSERT_TRUE(SegmentFree(Cube(), position[0], position[4], r_edge));
  ASSERT_TRUE(SegmentFree(Cube(), position[4], position[2], r_edge));
  // Home far west, level: c0 is always its neighbour.
  const Vec3 home(-20, 0, 2.5);
  const PlannerOptions options;
  CandidateEdges edges(Cube(), options, position, home, r_edge);
  std::vector<int> order = {0, 1, 2};
  ASSERT_TRUE(RelocateViews(&edges, sets, {1, 1, 1}, Clock::time_point::max(), &order));
  EXPECT_EQ(order, (std::vector<int>{0, 4, 2}));
}

// The cached costs are EdgeCost's, whichever way round and however often they are asked for:
// c0 → c3 crosses the cube (w_collision added), c0 → c4 is free.
TEST(CandidateEdges, CostsAreEdgeCostsEitherWayRound) {
  const std::vector<Vec3> position = {{-8, 0, 2.5}, {0, -3.2, 2.5}, {0, -6, 2.5}};
  const Vec3 home(-20, 0, 2.5);
  const PlannerOptions options;
  CandidateEdges edges(Cube(), options, position, home, 0.475);
  bool blocked = false;
  const double crossing = EdgeCost(Cube(), options, position[0], position[1], 0.475, &blocked);
  ASSERT_TRUE(blocked);
  EXPECT_NEAR(crossing, options.w_distance * std::sqrt(74.24) + options.w_collision, 1e-9);
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(edges.Cost(0, 1), crossing);
    EXPECT_EQ(edges.Cost(1, 0), crossing);
  }
  EXPECT_NEAR(edges.Cost(0, 2), options.w_distance * 10.0, 1e-9);
  EXPECT_NEAR(edges.Cost(CandidateEdges::kHome, 0), options.w_distance * 12.0, 1e-9);
  EXPECT_EQ(edges.Cost(0, CandidateEdges::kHome), edges.Cost(CandidateEdges::kHome, 0));
}

// Two views are needed of triangle 0 (need 2): neither may be dropped or moved to a candidate
// that does not see it, however much shorter the tour would be.
TEST(RelocateViews, EveryTriangleKeepsTheViewsItNeeds) {
  const std::vector<Vec3> position = {{-5, 0, 10}, {0, 8, 10}, {5, 0, 10}, {0, 0, 10}};
  const std::vector<std::vector<int>> sets = {{1}, {0}, {0, 2}, {1, 2}};
  const Vec3 home(-10, 0, 10);
  const PlannerOptions options;
  CandidateEdges edges(Cube(), options, position, home, 0.475);
  std::vector<int> order = {0, 1, 2};
  EXPECT_FALSE(RelocateViews(&edges, sets, {2, 1, 1}, Clock::time_point::max(), &order));
  EXPECT_EQ(order, (std::vector<int>{0, 1, 2}));
  // With one view needed of it, c1 is needed by nothing and dropped (c0 → c2 is 10 < 2√89).
  order = {0, 1, 2};
  EXPECT_TRUE(RelocateViews(&edges, sets, {1, 1, 1}, Clock::time_point::max(), &order));
  EXPECT_EQ(order, (std::vector<int>{0, 2}));
}

// The graph's costs are (8)–(11): length plus altitude change, plus w_collision where blocked.
TEST(TourGraph, CostsAreLengthAltitudeAndCollision) {
  PlannerOptions o;
  const std::vector<Vec3> nodes = {{-8, 0, 2.5}, {8, 0, 2.5}, {-8, 0, 20}};
  const TourGraph g = MakeTourGraph(Cube(), o, 0.475, 2, nodes);
  EXPECT_TRUE(g.Blocked(0, 1));  // through the cube
  EXPECT_TRUE(g.Blocked(1, 0));
  EXPECT_NEAR(g.cost(0, 1), 16.0 + o.w_collision, 1e-12);
  EXPECT_FALSE(g.Blocked(0, 2));
  EXPECT_NEAR(g.cost(0, 2), 17.5 + 17.5, 1e-12);
  EXPECT_FALSE(g.Blocked(1, 2));  // over the cube: 8.5 m high above its east face
  EXPECT_NEAR(g.cost(1, 2), std::hypot(16.0, 17.5) + 17.5, 1e-12);
  EXPECT_EQ(g.cost(2, 1), g.cost(1, 2));
}

// ParallelFor runs every index once; an exception thrown by f, on a worker or on the calling
// thread, is thrown to the caller after the threads are joined (it used to end the process).
TEST(ParallelFor, RunsEachIndexOnceAndThrowsWhatItsWorkThrew) {
  for (int threads : {1, 2, 3}) {
    std::atomic<int64_t> sum{0};
    std::atomic<int> calls{0};
    EXPECT_TRUE(ParallelFor(10000, threads, Clock::time_point::max(), [&](int i) {
      sum += i;
      ++calls;
    }));
    EXPECT_EQ(calls.load(), 10000);
    EXPECT_EQ(sum.load(), int64_t{10000} * 9999 / 2);  // 0 + 1 + ... + 9999

    try {
      ParallelFor(10000, threads, Clock::time_point::max(), [](int i) {
        if (i == 4321) throw std::runtime_error("item 4321");
      });
      ADD_FAILURE() << "nothing thrown on " << threads << " threads";
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "item 4321");
    }
    // Every item throws, on every thread at once: one of them reaches the caller.
    EXPECT_THROW(ParallelFor(10000, threads, Clock::time_point::max(),
                             [](int) { throw std::invalid_argument("each"); }),
                 std::invalid_argument);
  }
}

}  // namespace
}  // namespace insp::planner::internal
