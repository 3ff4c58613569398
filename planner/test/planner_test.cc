#include "insp/planner/planner.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <iterator>

#include "insp/geometry/coverage.h"
#include "insp/geometry/scenes.h"
#include "insp/planner/export.h"
#include "insp/planner/path.h"

namespace insp::planner {
namespace {

const geometry::World& Cube() {
  static const geometry::World w = geometry::MakeBuiltinScene("cube");
  return w;
}

const Plan& CubePlan() {
  static const Plan p = PlanInspection(Cube(), PlannerOptions{});
  return p;
}

TEST(PlannerOptions, DefaultsValidAndMistakesNamed) {
  std::string why;
  EXPECT_TRUE(PlannerOptions{}.IsValid(&why)) << why;
  PlannerOptions o;
  o.d_min = 6.0;
  o.d_max = 2.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "d_min (6.000000) must be below d_max (2.000000)");
  o = {};
  o.cell = 0.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "cell (0.000000) must be > 0");
  EXPECT_THROW(PlanInspection(Cube(), o), std::invalid_argument);
  o = {};
  o.selection_box = geometry::Box{Vec3(50, 50, 50), Vec3(60, 60, 60)};
  try {
    PlanInspection(Cube(), o);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "selection: no triangle is selected");
  }
}

// `insp plan cube --cell 0.0001` (a typo for 0.1): refused before any work, naming the option
// and the limit, by the planner, the candidate evaluation and the path planner alike.
TEST(PlannerWork, ATinyCellIsRefusedAtOnceNamingTheOptionAndTheLimit) {
  PlannerOptions o;
  o.cell = 1e-4;
  // hand-worked: the cube's workspace is its 5 m box grown by 6 m, not below the ground,
  // 17 x 17 x 11 m: (17 / 1e-4 + 1)² (11 / 1e-4 + 1) = 170001² · 110001 ≈ 3.18e15 nodes.
  EXPECT_NEAR(EstimateWork(Cube(), o).grid_nodes / (170001.0 * 170001.0 * 110001.0), 1.0, 1e-4);
  const auto start = std::chrono::steady_clock::now();
  try {
    PlanInspection(Cube(), o);
    FAIL() << "planned";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("cell (0.0001 m)"), std::string::npos) << what;
    EXPECT_NE(what.find("above the limit of 1e+08"), std::string::npos) << what;
  }
  EXPECT_THROW(EvaluateCandidates(Cube(), o), std::invalid_argument);
  EXPECT_THROW(PathPlanner(Cube(), 0.5, 1e-4, 1), std::invalid_argument);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LT(seconds, 1.0);  // before this check the planner grew past 900 MB in 20 s
  // A gimbal step of 1e-7 rad: 6.3e7 yaws per pitch, ~1e11 candidate views.
  o = {};
  o.yaw_step = 1e-7;
  try {
    PlanInspection(Cube(), o);
    FAIL() << "planned";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("yaw_step 1e-07 rad"), std::string::npos) << what;
    EXPECT_NE(what.find("above the limit of 1e+09"), std::string::npos) << what;
  }
}

TEST(PlannerWork, TheEstimateCountsTheCandidatesAndTheDefaultIsWithinTheLimits) {
  PlannerOptions o;
  o.sampling = CandidateSampling::kGrid;
  const WorkEstimate w = EstimateWork(Cube(), o);
  // hand-worked: 12 yaws at pitch 0°, 30°, 60° and one straight down.
  EXPECT_EQ(w.orientations, 37.0);
  // hand-worked: 18 x 18 x 12 nodes at 1 m over 17 x 17 x 11 m; few enough to count them all,
  // so the estimate is the planner's own count of candidates.
  EXPECT_EQ(w.grid_nodes, 18.0 * 18 * 12);
  const Plan grid_plan = PlanInspection(Cube(), o);
  EXPECT_EQ(w.candidates, grid_plan.candidates);
  EXPECT_EQ(w.candidate_views, 37.0 * grid_plan.candidates);
  EXPECT_LT(w.memory_bytes, kMaxMemoryBytes);
  // Surface sampling (the default): 4 stand-offs per patch of 2 x 2 x 2 m and normal side. The
  // 5 m cube's faces are 4 x 4 squares of 1.25 m, two triangles each, whose centroids sit at
  // (2/3, 1/3) · 1.25 m or (1/3, 2/3) · 1.25 m from the square's corner, i.e. at offsets
  // 0.417 and 0.833 m, paired (one coordinate each). Along an edge [-2.5, 2.5] they fall at
  // -2.083 | -1.667, -0.833, -0.417 | 0.417, 0.833, 1.667 | 2.083 between the voxel walls at
  // -2, 0, 2: 4 bins, the outer ones holding only offset 0.417 (low) or 0.833 (high). On the
  // top and bottom faces the low-low and high-high corner bins then hold no triangle: 14 patches
  // each. Up [0, 5] the walls at 2 and 4 make 3 bins, all reached from either outer column:
  // 12 patches per side. 4 · 12 + 2 · 14 = 76 patches, 304 candidates at most.
  const WorkEstimate surface = EstimateWork(Cube(), PlannerOptions{});
  EXPECT_EQ(surface.candidates, 304.0);
  EXPECT_EQ(surface.candidate_views, 304.0 * 38);
  EXPECT_LE(CubePlan().candidates, 304 + 32 * 3);  // and 3 per bottom triangle missed
  // At 0.7 m (25 x 25 x 16 = 10000 nodes) the estimate samples 8000 points.
  o.cell = 0.7;
  const WorkEstimate s = EstimateWork(Cube(), o);
  EXPECT_EQ(s.grid_nodes, 10000.0);
  // brute force: the analytic distance from every grid node to the box [-2.5, 2.5]² x [0, 5].
  int in_shell = 0, nodes = 0;
  for (int k = 0; k < 16; ++k) {
    for (int j = 0; j < 25; ++j) {
      for (int i = 0; i < 25; ++i) {
        const Vec3 p(-8.5 + 0.7 * i, -8.5 + 0.7 * j, 0.7 * k);
        const Vec3 c(0, 0, 2.5);
        const Vec3 q = ((p - c).cwiseAbs() - Vec3(2.5, 2.5, 2.5)).cwiseMax(0.0);
        const double d = q.norm();  // 0 inside: not a candidate either way
        ++nodes;
        if (d >= 1.0 && d <= 6.0 && p.z() > 0.375) ++in_shell;  // and r_drone above the ground
      }
    }
  }
  EXPECT_EQ(nodes, 10000);
  EXPECT_GT(in_shell, 3000);
  // A regular sample of 8000 points: within 10 % (6525 for 6134 when written).
  EXPECT_NEAR(s.candidates / in_shell, 1.0, 0.1) << s.candidates << " vs " << in_shell;
}

TEST(Planner, CubeCoversFiveFacesExactlyAndExplainsTheBottom) {
  const Plan& plan = CubePlan();
  // Airviewtour: 82.4 % with 5 of 6 faces; exact visibility must give the full 5/6.
  EXPECT_NEAR(plan.coverage_mesh_pct, 100.0 * 5.0 / 6.0, 1e-9);
  EXPECT_EQ(plan.m_gp.size(), 160u);
  ASSERT_EQ(plan.unobservable.size(), 32u);
  for (const UnobservableTriangle& u : plan.unobservable) {
    EXPECT_LT(Cube().mesh->triangle(u.triangle).normal.z(), -0.99);  // the bottom face
    EXPECT_EQ(u.reason, Unobservable::kIncidence) << ToString(u.reason);
  }
  EXPECT_FALSE(plan.time_budget_hit);
}

TEST(Planner, EveryViewpointSupportIsWhatAPhotoCovers) {
  geometry::CoverageOptions truth;
  truth.camera = geometry::CameraModel::kFrustum;
  truth.frustum = PlannerOptions{}.camera;
  truth.observability.max_incidence = PlannerOptions{}.max_incidence;
  for (const Viewpoint& v : CubePlan().viewpoints) {
    geometry::CameraPose pose;
    pose.position = v.position;
    pose.yaw = v.yaw;
    pose.pitch = v.pitch;
    EXPECT_EQ(v.support,
              geometry::TakePhoto(*Cube().index, Cube().obstacles, pose, truth).triangles);
    EXPECT_GE(Cube().index->SignedDistance(v.position), 1.0);
    EXPECT_LE(Cube().index->SignedDistance(v.position), 6.0);
  }
}

TEST(Planner, TourVisitsEveryViewpointOnceOverCollisionFreeEdges) {
  const Plan& plan = CubePlan();
  ASSERT_EQ(plan.edges.size(), plan.viewpoints.size() + 1);
  EXPECT_EQ(plan.edges.front().from, -1);
  EXPECT_EQ(plan.edges.back().to, -1);
  double length = 0.0;
  for (size_t k = 0; k < plan.edges.size(); ++k) {
    const Edge& e = plan.edges[k];
    EXPECT_EQ(e.from, static_cast<int>(k) - 1);
    const Vec3 from =
        e.from < 0 ? plan.home : plan.viewpoints[static_cast<size_t>(e.from)].position;
    const Vec3 to = e.to < 0 ? plan.home : plan.viewpoints[static_cast<size_t>(e.to)].position;
    EXPECT_TRUE(e.path.front().isApprox(from) && e.path.back().isApprox(to));
    for (size_t s = 1; s < e.path.size(); ++s) {
      EXPECT_TRUE(Cube().index->SweptSphereClear(e.path[s - 1], e.path[s], 0.375)) << "edge " << k;
    }
    EXPECT_TRUE(e.collision_free);
    length += e.length_m;
  }
  EXPECT_TRUE(plan.all_edges_collision_free);
  EXPECT_NEAR(plan.tour_length_m, length, 1e-9);
}

TEST(Planner, DeterministicAndDetoursAroundObstacles) {
  PlannerOptions o;
  o.threads = 1;
  const Plan a = PlanInspection(Cube(), o);
  EXPECT_EQ(a.m_gp, CubePlan().m_gp);
  ASSERT_EQ(a.viewpoints.size(), CubePlan().viewpoints.size());
  for (size_t k = 0; k < a.viewpoints.size(); ++k) {
    EXPECT_EQ(a.viewpoints[k].position, CubePlan().viewpoints[k].position);
    EXPECT_EQ(a.viewpoints[k].yaw, CubePlan().viewpoints[k].yaw);
  }
  const geometry::World clutter = geometry::MakeBuiltinScene("cube-clutter");
  const Plan c = PlanInspection(clutter, PlannerOptions{});
  EXPECT_TRUE(c.all_edges_collision_free);
  for (const Edge& e : c.edges) {
    for (size_t s = 1; s < e.path.size(); ++s) {
      for (const geometry::Ellipsoid& ob : clutter.obstacles) {
        EXPECT_GT(ob.SegmentSignedDistance(e.path[s - 1], e.path[s]), 0.375) << ob.name;
      }
    }
  }
}

TEST(Planner, SurfaceSelectionRestrictsTheWork) {
  PlannerOptions o;
  o.selection_box = geometry::Box{Vec3(-3, -3, 4.9), Vec3(3, 3, 5.1)};  // the top face
  const Plan plan = PlanInspection(Cube(), o);
  EXPECT_EQ(plan.selection.size(), 32u);
  EXPECT_NEAR(plan.coverage_selection_pct, 100.0, 1e-9);
  EXPECT_NEAR(plan.coverage_mesh_pct, 100.0 / 6.0, 1e-9);
  EXPECT_LT(plan.viewpoints.size(), CubePlan().viewpoints.size());
}

}  // namespace
}  // namespace insp::planner

namespace insp::planner {
namespace {

TEST(Planner, BlockedEdgesGetCollisionFreeDetours) {
  // Inspect only the +x face from a home behind the -x face: the straight line from home to
  // any view of that face passes through the cube, both ways.
  PlannerOptions o;
  o.selection_box = geometry::Box{Vec3(2.4, -3, -1), Vec3(2.6, 3, 6)};
  o.home = Vec3(-6.0, 0.0, 2.5);
  const Plan plan = PlanInspection(Cube(), o);
  EXPECT_NEAR(plan.coverage_selection_pct, 100.0, 1e-9);
  ASSERT_GE(plan.edges.size(), 2u);
  int detours = 0;
  for (const Edge& e : plan.edges) {
    const Vec3 a = e.path.front(), b = e.path.back();
    if (!e.detour) continue;
    ++detours;
    EXPECT_FALSE(Cube().index->SegmentClear(a, b) && Cube().index->SweptSphereClear(a, b, 0.475));
    EXPECT_GT(e.path.size(), 2u);
    EXPECT_GT(e.length_m, (b - a).norm());
    for (size_t s = 1; s < e.path.size(); ++s) {
      EXPECT_TRUE(Cube().index->SweptSphereClear(e.path[s - 1], e.path[s], 0.375));
    }
    EXPECT_TRUE(e.collision_free);
  }
  EXPECT_GE(detours, 2);  // leaving home and coming back
  EXPECT_TRUE(plan.all_edges_collision_free);
}

}  // namespace
}  // namespace insp::planner

namespace insp::planner {
namespace {

// Surface candidates against the workspace grid on a third of the aircraft (7,410 triangles):
// both see all of it; every chosen view's support is what CGAL's exact photo truth (the
// mission's) covers from there, up to RayCaster's stated tolerance (a sight line within 1e-5
// of its length of another triangle); the surface plan evaluates a fraction of the candidates.
// The triangles where a plan's supports and the mission's photos from its viewpoints
// (geometry::TakePhoto, the CGAL truth) differ, the photos' sizes summed into `supports` and
// what they saw into `seen`; each viewpoint d_min..d_max from the mesh.
size_t PhotoTruthDiffers(const geometry::World& world, const Plan& plan, const PlannerOptions& o,
                         size_t* supports, std::vector<char>* seen) {
  geometry::CoverageOptions truth;
  truth.camera = geometry::CameraModel::kFrustum;
  truth.frustum = o.camera;
  truth.observability.max_incidence = o.max_incidence;
  size_t differ = 0;
  if (seen) seen->assign(static_cast<size_t>(world.mesh->num_triangles()), 0);
  for (const Viewpoint& v : plan.viewpoints) {
    geometry::CameraPose pose;
    pose.position = v.position;
    pose.yaw = v.yaw;
    pose.pitch = v.pitch;
    const std::vector<int> photo =
        geometry::TakePhoto(*world.index, world.obstacles, pose, truth).triangles;
    std::vector<int> symmetric;
    std::set_symmetric_difference(v.support.begin(), v.support.end(), photo.begin(), photo.end(),
                                  std::back_inserter(symmetric));
    differ += symmetric.size();
    *supports += photo.size();
    if (seen)
      for (int t : photo) (*seen)[static_cast<size_t>(t)] = 1;
    const double d = world.index->ObstacleDistance(v.position);
    EXPECT_GE(d, o.d_min);
    EXPECT_LE(d, o.d_max);
  }
  return differ;
}

TEST(Planner, SurfaceCandidatesSeeWhatTheGridSeesAndSupportsAreThePhotoTruth) {
  const geometry::World tail = geometry::MakeBuiltinScene("aircraft-tail");
  PlannerOptions grid_options;
  grid_options.sampling = CandidateSampling::kGrid;
  const Plan grid = PlanInspection(tail, grid_options);
  const Plan surface = PlanInspection(tail, PlannerOptions{});
  EXPECT_NEAR(grid.coverage_mesh_pct, 100.0, 1e-9);
  EXPECT_NEAR(surface.coverage_mesh_pct, 100.0, 1e-9);
  EXPECT_LT(surface.candidates, grid.candidates / 2);
  EXPECT_TRUE(surface.all_edges_collision_free);
  size_t supports = 0;
  const size_t differ = PhotoTruthDiffers(tail, surface, PlannerOptions{}, &supports, nullptr);
  EXPECT_GT(supports, 5000u);
  EXPECT_LE(differ * 10000, supports) << differ << " of " << supports << " differ";
}

// Multi-resolution (scoring_triangles): the tail scored on a simplification of a few hundred
// triangles; the chosen views' supports are still the photo truth on the full mesh, the plan's
// coverage is the union of its supports summed here, and both coverages come back from JSON.
TEST(Planner, AMeshScoredOnItsSimplificationKeepsThePhotoTruthOfTheFullMesh) {
  const geometry::World tail = geometry::MakeBuiltinScene("aircraft-tail");
  PlannerOptions o;
  o.scoring_triangles = 1000;
  ASSERT_GT(tail.mesh->num_triangles(), 4 * o.scoring_triangles);
  const Plan plan = PlanInspection(tail, o);
  EXPECT_GT(plan.scoring_triangles, 0);
  EXPECT_LE(plan.scoring_triangles, o.scoring_triangles);
  EXPECT_GT(plan.scoring_coverage_pct, 50.0);  // (a sanity bound: a ~400-triangle copy is crude)
  EXPECT_LE(plan.scoring_coverage_pct, 100.0);
  EXPECT_TRUE(plan.all_edges_collision_free);
  size_t supports = 0;
  std::vector<char> seen;
  const size_t differ = PhotoTruthDiffers(tail, plan, o, &supports, &seen);
  EXPECT_GT(supports, 5000u);
  EXPECT_LE(differ * 10000, supports) << differ << " of " << supports << " differ";
  double area = 0.0;
  for (size_t t = 0; t < seen.size(); ++t)
    if (seen[t]) area += tail.mesh->triangle(static_cast<int>(t)).area;
  const double pct = 100.0 * area / tail.mesh->surface_area();
  EXPECT_NEAR(plan.coverage_mesh_pct, pct, 0.05);
  EXPECT_GT(plan.coverage_mesh_pct, 95.0);
  const Plan back = PlanFromJson(PlanToJson(plan));
  EXPECT_EQ(back.scoring_triangles, plan.scoring_triangles);
  EXPECT_DOUBLE_EQ(back.scoring_coverage_pct, plan.scoring_coverage_pct);
  // Without it the tail is scored whole (it is far below the default).
  const Plan whole = PlanInspection(tail, PlannerOptions{});
  EXPECT_EQ(whole.scoring_triangles, 0);
  EXPECT_EQ(whole.scoring_coverage_pct, -1.0);
}

TEST(PlannerOptions, ScoringTrianglesRoundTripsThroughJsonAndSmallValuesAreRefused) {
  PlannerOptions o;
  o.scoring_triangles = 5000;
  EXPECT_EQ(PlannerOptionsFromJson(PlannerOptionsToJson(o)).scoring_triangles, 5000);
  EXPECT_EQ(PlannerOptionsFromJson("{}").scoring_triangles, 100000);
  EXPECT_EQ(PlannerOptionsFromJson(R"({"scoring_triangles": 0})").scoring_triangles, 0);
  for (const char* bad : {R"({"scoring_triangles": 500})", R"({"scoring_triangles": 1.5})"}) {
    try {
      PlannerOptionsFromJson(bad);
      ADD_FAILURE() << "accepted " << bad;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("scoring_triangles"), std::string::npos) << e.what();
    }
  }
}

TEST(PlannerOptions, CandidateSamplingRoundTripsThroughJsonAndBadNamesAreRefused) {
  PlannerOptions o;
  o.sampling = CandidateSampling::kGrid;
  EXPECT_EQ(PlannerOptionsFromJson(PlannerOptionsToJson(o)).sampling, CandidateSampling::kGrid);
  EXPECT_EQ(PlannerOptionsFromJson("{}").sampling, CandidateSampling::kSurface);
  try {
    PlannerOptionsFromJson(R"({"candidates": "volume"})");
    FAIL() << "accepted candidates = volume";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("candidates"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace insp::planner
