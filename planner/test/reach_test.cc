#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "insp/geometry/scenes.h"
#include "insp/planner/planner.h"
#include "path_internal.h"

namespace insp::planner {
namespace {

using geometry::Vec3;

// A hangar: the open mesh of a 6 m box on the ground, x and y in [−3, 3], z in [0, 6], without
// its floor (a surface, not a solid: the space inside is free), with, inside, a closed 2 m cube
// on the ground (x and y in [−1, 1]). With `door`, a 3 m × 3 m opening in the +x wall
// (y in [−1.5, 1.5], z in [1.5, 4.5]). The workspace is [−10, 10]² × [0, 10]: with a 1 m cell,
// grid nodes at whole metres.
geometry::World Hangar(bool door,
                       const geometry::Box& workspace = {Vec3(-10, -10, 0), Vec3(10, 10, 10)}) {
  const geometry::TriangleMesh box = geometry::MakeCubeMesh(Vec3(-3, -3, 0), 6.0, 4);
  const geometry::TriangleMesh inner = geometry::MakeCubeMesh(Vec3(-1, -1, 0), 2.0, 2);
  std::vector<Vec3> vertices = box.vertices();
  std::vector<geometry::Face> faces;
  for (int t = 0; t < box.num_triangles(); ++t) {
    const geometry::Triangle& tri = box.triangle(t);
    const Vec3 c = tri.centroid;
    if (std::max({tri.a.z(), tri.b.z(), tri.c.z()}) < 1e-9) continue;  // the floor
    if (door && c.x() > 3 - 1e-9 && std::abs(c.y()) < 1.5 && c.z() > 1.5 && c.z() < 4.5) continue;
    faces.push_back(box.faces()[static_cast<size_t>(t)]);
  }
  const int offset = static_cast<int>(vertices.size());
  for (const Vec3& v : inner.vertices()) vertices.push_back(v);
  for (geometry::Face f : inner.faces()) {
    for (int& v : f) v += offset;
    faces.push_back(f);
  }
  return geometry::MakeWorld("hangar", geometry::TriangleMesh(vertices, faces), {}, {}, 0.0,
                             workspace, 0.0);
}

bool Inside(const Vec3& p) { return std::abs(p.x()) < 3 && std::abs(p.y()) < 3 && p.z() < 6; }

// Without the door the inside is a pocket: no node in it is reached from outside, every node
// outside with room is; the door opens it. From a home in the workspace, and from one far
// outside the grid (what is reached from around the workspace).
TEST(Reach, ThePocketAnOpenMeshEnclosesIsNotReachedUntilItHasADoor) {
  for (const auto& [door, home] : {std::pair{false, Vec3(-8, 0, 2)}, std::pair{true, Vec3(-8, 0, 2)},
                                   std::pair{false, Vec3(40, 0, 2)}, std::pair{true, Vec3(40, 0, 2)}}) {
    const geometry::World w = Hangar(door);
    const internal::Grid g = internal::MakeGrid(w.workspace, 1.0);
    const std::vector<float> clearance = internal::ClearanceGrid(w, g, 2);
    const double r = 0.475;
    const internal::Reach reach = internal::ReachFrom(w, g, clearance, home, r, r);
    int inside = 0, inside_reached = 0, outside_roomy = 0, outside_reached = 0;
    for (int i = 0; i < g.size(); ++i) {
      const Vec3 p = g.Point(i);
      // Room for a step of the flood fill: r and half a cell (the inside has it between the
      // inner cube and the walls, and above the cube).
      if (clearance[static_cast<size_t>(i)] < r + 0.5) continue;
      if (Inside(p)) {
        ++inside;
        inside_reached += reach.node[static_cast<size_t>(i)];
      } else {
        ++outside_roomy;
        outside_reached += reach.node[static_cast<size_t>(i)];
      }
    }
    EXPECT_GT(inside, 20) << door;
    EXPECT_EQ(outside_reached, outside_roomy) << door;
    if (door) {
      EXPECT_EQ(inside_reached, inside);
      EXPECT_TRUE(reach.Reaches(Vec3(0, 0, 4), 2.0));
    } else {
      EXPECT_EQ(inside_reached, 0);
      EXPECT_FALSE(reach.Reaches(Vec3(0, 0, 4), 2.0));
    }
    EXPECT_TRUE(reach.Reaches(Vec3(6.2, 0.3, 3.1), 3.2)) << door;
  }
}

// A workspace that cuts the shut hangar (x up to 0.5 m: its outer nodes at x = 0 are inside the
// hangar, with room) leaves the pocket unreached: the outer nodes within the structure's box are
// no way in from around the workspace. Every roomy node outside is reached, from a home in the
// workspace and from one far off (1e12 m: no node around it, and none of its grid coordinates
// overflows an int).
TEST(Reach, AWorkspaceThatCutsThePocketDoesNotOpenIt) {
  for (const Vec3& home : {Vec3(-8, 0, 2), Vec3(1e12, 0, 2)}) {
    const geometry::World w = Hangar(false, geometry::Box{Vec3(-10, -10, 0), Vec3(0.5, 10, 10)});
    const internal::Grid g = internal::MakeGrid(w.workspace, 1.0);
    ASSERT_EQ(g.nx, 11);  // x = -10 ... 0
    const std::vector<float> clearance = internal::ClearanceGrid(w, g, 2);
    const double r = 0.475;
    const internal::Reach reach = internal::ReachFrom(w, g, clearance, home, r, r);
    int inside = 0, inside_outer = 0, inside_reached = 0, outside_roomy = 0, outside_reached = 0;
    for (int i = 0; i < g.size(); ++i) {
      const Vec3 p = g.Point(i);
      if (clearance[static_cast<size_t>(i)] < r + 0.5) continue;
      if (Inside(p)) {
        ++inside;
        inside_outer += p.x() == 0.0;
        inside_reached += reach.node[static_cast<size_t>(i)];
      } else {
        ++outside_roomy;
        outside_reached += reach.node[static_cast<size_t>(i)];
      }
    }
    EXPECT_GT(inside_outer, 5);  // the cut: outer nodes in the pocket
    EXPECT_GT(inside, inside_outer);
    EXPECT_EQ(inside_reached, 0) << home.x();
    EXPECT_EQ(outside_reached, outside_roomy) << home.x();
    EXPECT_FALSE(reach.Reaches(Vec3(0, 0, 4), 2.0));
  }
}

// The plan does not fly into the pocket it cannot reach: the inner cube is left unobservable,
// no viewpoint is inside, every edge is free. With the door, the cube's faces are seen from
// inside, reached through it, and every edge is still free.
TEST(Reach, APlanViewsOnlyWhatTheDroneCanReach) {
  PlannerOptions o;
  o.d_max = 3.0;
  const geometry::World closed = Hangar(false);
  const Plan shut = PlanInspection(closed, o);
  EXPECT_TRUE(shut.all_edges_collision_free);
  for (const Viewpoint& v : shut.viewpoints) EXPECT_FALSE(Inside(v.position)) << v.position;
  std::set<int> seen(shut.m_gp.begin(), shut.m_gp.end());
  int inner_seen = 0;
  for (int t = 0; t < closed.mesh->num_triangles(); ++t) {
    const Vec3 c = closed.mesh->triangle(t).centroid;
    if (std::abs(c.x()) <= 1 + 1e-9 && std::abs(c.y()) <= 1 + 1e-9 && c.z() <= 2 + 1e-9)
      inner_seen += seen.count(t) > 0;
  }
  EXPECT_EQ(inner_seen, 0);

  const geometry::World open = Hangar(true);
  const Plan opened = PlanInspection(open, o);
  EXPECT_TRUE(opened.all_edges_collision_free);
  int inside_views = 0;
  for (const Viewpoint& v : opened.viewpoints) inside_views += Inside(v.position);
  EXPECT_GT(inside_views, 0);
  seen = std::set<int>(opened.m_gp.begin(), opened.m_gp.end());
  inner_seen = 0;
  for (int t = 0; t < open.mesh->num_triangles(); ++t) {
    const Vec3 c = open.mesh->triangle(t).centroid;
    if (std::abs(c.x()) <= 1 + 1e-9 && std::abs(c.y()) <= 1 + 1e-9 && c.z() <= 2 + 1e-9)
      inner_seen += seen.count(t) > 0;
  }
  EXPECT_GT(inner_seen, 0);
}

}  // namespace
}  // namespace insp::planner
