#include "insp/planner/path.h"

#include <gtest/gtest.h>

#include "insp/geometry/scenes.h"

namespace insp::planner {
namespace {

using geometry::Vec3;

// Independent check of a polyline: each segment's swept sphere against the mesh (FCL capsule)
// and each obstacle (exact segment–ellipsoid distance), and the ground.
bool Clear(const geometry::World& w, const std::vector<Vec3>& path, double r) {
  for (size_t i = 1; i < path.size(); ++i) {
    if (!w.index->SweptSphereClear(path[i - 1], path[i], r)) return false;
    for (const auto& e : w.obstacles) {
      if (e.SegmentSignedDistance(path[i - 1], path[i]) < r) return false;
    }
    if (std::min(path[i - 1].z(), path[i].z()) - r < w.ground_z) return false;
  }
  return true;
}

double Length(const std::vector<Vec3>& p) {
  double l = 0;
  for (size_t i = 1; i < p.size(); ++i) l += (p[i] - p[i - 1]).norm();
  return l;
}

TEST(PathPlanner, StraightWhenFreeDetourAroundTheMeshOtherwise) {
  geometry::World cube = geometry::MakeBuiltinScene("cube");  // 5 m cube on the ground at 0
  const PathPlanner planner(cube, 0.475);
  const Vec3 a(-5.0, 0.0, 2.0), b(5.0, 0.0, 2.0), c(-5.0, 4.0, 2.0);
  EXPECT_EQ(planner.Path(a, c).size(), 2u);  // beside the cube: straight
  const std::vector<Vec3> around = planner.Path(a, b);  // through the cube: detour
  ASSERT_GE(around.size(), 3u);
  EXPECT_EQ(around.front(), a);
  EXPECT_EQ(around.back(), b);
  EXPECT_TRUE(Clear(cube, around, 0.475));
  EXPECT_GT(Length(around), (b - a).norm());
  EXPECT_LT(Length(around), 3.0 * (b - a).norm());
  EXPECT_TRUE(planner.Path(a, Vec3(0.0, 0.0, 2.0)).empty());  // the goal is inside the cube
}

TEST(PathPlanner, ALearnedObstacleBlocksTheStraightLineAndIsAvoided) {
  geometry::World cube = geometry::MakeBuiltinScene("cube");
  PathPlanner planner(cube, 0.475);
  const Vec3 a(-6.0, -5.0, 3.0), b(6.0, -5.0, 3.0);
  ASSERT_EQ(planner.Path(a, b).size(), 2u);
  geometry::Ellipsoid pole;
  pole.centre = Vec3(0.0, -5.0, 3.0);
  pole.radii = Vec3(0.5, 0.5, 2.5);
  planner.AddObstacle(pole);
  EXPECT_FALSE(planner.SegmentFree(a, b));
  const std::vector<Vec3> path = planner.Path(a, b);
  ASSERT_GE(path.size(), 3u);
  cube.obstacles.push_back(pole);
  EXPECT_TRUE(Clear(cube, path, 0.475));
  geometry::Ellipsoid bad;
  bad.radii = Vec3(-1, 1, 1);
  EXPECT_THROW(planner.AddObstacle(bad), std::invalid_argument);
  EXPECT_THROW(PathPlanner(cube, 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace insp::planner
