#include "insp/mission/executive.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "insp/geometry/scenes.h"
#include "insp/mission/run.h"

namespace insp::mission {
namespace {

using Eigen::Vector3d;

struct Scene {
  std::shared_ptr<geometry::World> truth;
  geometry::World model;
  planner::Plan plan;
};

// The cube planned without obstacles (the planner does not know them); `truth` gets them.
const Scene& CubePlan() {
  static const Scene scene = [] {
    Scene s;
    s.truth = std::make_shared<geometry::World>(geometry::MakeBuiltinScene("cube"));
    s.model = *s.truth;
    s.plan = planner::PlanInspection(s.model, ExecutiveOptions{}.planner);
    return s;
  }();
  return scene;
}

std::shared_ptr<geometry::World> TruthWith(std::vector<geometry::Ellipsoid> obstacles) {
  auto w = std::make_shared<geometry::World>(*CubePlan().truth);
  w->obstacles = std::move(obstacles);
  return w;
}

MissionReport Fly(std::shared_ptr<geometry::World> truth, Method method) {
  RunOptions o;
  o.executive.method = method;
  o.executive.time_budget_s = 600.0;
  return RunSimulatedMission(truth, CubePlan().model, CubePlan().plan, o);
}

// Independent check of the reported coverage: the union of the truth photos from the photo
// events' poses, recomputed here.
std::vector<char> CoverageFromPhotos(const geometry::World& truth, const MissionReport& r) {
  const geometry::CoverageOptions c = PhotoCoverage(ExecutiveOptions{}.planner);
  std::vector<char> seen(static_cast<size_t>(truth.mesh->num_triangles()), 0);
  for (const Event& e : r.events) {
    if (e.type != Event::Type::kPhoto) continue;
    for (int t : geometry::TakePhoto(*truth.index, truth.obstacles, e.pose, c).triangles)
      seen[static_cast<size_t>(t)] = 1;
  }
  return seen;
}

void ExpectConsistentReport(const MissionReport& r) {
  ASSERT_FALSE(r.timeline.empty());
  for (size_t i = 1; i < r.timeline.size(); ++i) {
    EXPECT_GE(r.timeline[i].coverage_gp_pct, r.timeline[i - 1].coverage_gp_pct - 1e-12);
    EXPECT_GE(r.timeline[i].score, r.timeline[i - 1].score - 1e-12);
  }
  EXPECT_NEAR(r.timeline.back().coverage_gp_pct, r.coverage_gp_pct, 1e-9);
  const nlohmann::json j = nlohmann::json::parse(ReportToJson(r));
  for (const char* key :
       {"scene", "method", "coverage_gp_pct", "coverage_feasible_pct", "infeasible_triangles",
        "duration_s", "collisions", "min_obstacle_clearance_m", "min_mesh_clearance_m", "score",
        "solve_ms", "timeline", "events"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_TRUE(j["solve_ms"].contains("median") && j["solve_ms"].contains("p99") &&
              j["solve_ms"].contains("max"));
  EXPECT_EQ(j["timeline"]["coverage_gp_pct"].back().get<double>(), r.coverage_gp_pct);
}

class EachMethod : public ::testing::TestWithParam<Method> {};

TEST_P(EachMethod, CoversTheWholeFeasibleCubeWithoutCollision) {
  const MissionReport r = Fly(TruthWith({}), GetParam());
  EXPECT_TRUE(r.complete) << r.end;
  EXPECT_EQ(r.infeasible_triangles, 0);
  EXPECT_DOUBLE_EQ(r.coverage_gp_pct, 100.0);
  EXPECT_EQ(r.collisions, 0);
  EXPECT_EQ(r.ground_contacts, 0);
  EXPECT_GT(r.min_mesh_clearance_m, 0.0);
  const std::vector<char> seen = CoverageFromPhotos(*CubePlan().truth, r);
  for (int t : CubePlan().plan.m_gp) EXPECT_TRUE(seen[static_cast<size_t>(t)]) << t;
  ExpectConsistentReport(r);
  RecordProperty("duration_s", std::to_string(r.duration_s));
}

INSTANTIATE_TEST_SUITE_P(Cube, EachMethod,
                         ::testing::Values(Method::kP2p, Method::kOffline, Method::kOnline),
                         [](const auto& param_info) {
                           return std::string(ToString(param_info.param));
                         });

TEST(Executive, ATriangleHiddenInAnObstacleIsInfeasibleWithItsReasonAndTheMissionEnds) {
  // A ball on the cube's +x face swallows the centroid of the triangle nearest its centre.
  const geometry::TriangleMesh& mesh = *CubePlan().truth->mesh;
  int hidden = -1;
  double best = 1e9;
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    const double d = (mesh.triangle(t).centroid - Vector3d(2.5, 0.6, 2.6)).norm();
    if (mesh.triangle(t).normal.x() > 0.99 && d < best) best = d, hidden = t;
  }
  geometry::Ellipsoid ball;
  ball.centre = mesh.triangle(hidden).centroid;
  ball.radii = Vector3d::Constant(0.25);
  const auto truth = TruthWith({ball});
  const MissionReport r = Fly(truth, Method::kOnline);
  EXPECT_EQ(r.end, "complete");
  EXPECT_EQ(r.collisions, 0);
  ASSERT_GE(r.infeasible_triangles, 1);
  bool named = false;
  for (const InfeasibleTriangle& t : r.infeasible) {
    if (t.triangle == hidden) {
      named = true;
      EXPECT_NE(t.reason.find("no free-space view"), std::string::npos) << t.reason;
    }
  }
  EXPECT_TRUE(named);
  EXPECT_DOUBLE_EQ(r.coverage_feasible_pct, 100.0);
  // Infeasible only where the truth indeed hides it: no photo from anywhere the drone went
  // would have covered it, and every other triangle of M_gp was covered.
  const std::vector<char> seen = CoverageFromPhotos(*truth, r);
  EXPECT_FALSE(seen[static_cast<size_t>(hidden)]);
  int missing = 0;
  for (int t : CubePlan().plan.m_gp) missing += seen[static_cast<size_t>(t)] ? 0 : 1;
  EXPECT_EQ(missing, r.infeasible_triangles);
}

TEST(Executive, AnObstacleOnTheWayIsLearnedAndAvoided) {
  // On the straight line from home to the first viewpoint, unknown to the planner.
  const planner::Plan& plan = CubePlan().plan;
  geometry::Ellipsoid post;
  post.centre = 0.5 * (plan.home + plan.viewpoints.front().position);
  post.radii = Vector3d(0.6, 0.6, 3.0);
  const MissionReport r = Fly(TruthWith({post}), Method::kOnline);
  EXPECT_TRUE(r.complete) << r.end;
  EXPECT_GE(r.obstacles_learned, 1);
  EXPECT_EQ(r.collisions, 0);
  EXPECT_GT(r.min_obstacle_clearance_m, 0.0);
}

TEST(Executive, BadInputIsAnErrorNamingTheProblem) {
  ExecutiveOptions o;
  o.hover_epsilon = -1;
  try {
    Executive e(CubePlan().model, CubePlan().plan, o);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("hover_epsilon"), std::string::npos) << e.what();
  }
  planner::Plan broken = CubePlan().plan;
  broken.viewpoints.front().triangles.push_back(100000);
  EXPECT_THROW(Executive(CubePlan().model, broken, ExecutiveOptions{}), std::invalid_argument);
  Executive e(CubePlan().model, CubePlan().plan, ExecutiveOptions{});
  mpc::State x = mpc::State::Zero();
  x[2] = NAN;
  EXPECT_THROW(e.Step(0.0, x), std::invalid_argument);
  EXPECT_THROW(e.ReportPhoto({}), std::logic_error);
  geometry::Ellipsoid bad;
  bad.radii = Vector3d(0, 1, 1);
  EXPECT_THROW(e.ReportObstacles({bad}), std::invalid_argument);
  Method m;
  EXPECT_FALSE(ParseMethod("fast", &m));
  EXPECT_TRUE(ParseMethod("offline", &m) && m == Method::kOffline);
}

}  // namespace
}  // namespace insp::mission
