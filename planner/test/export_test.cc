#include "insp/planner/export.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <sstream>

namespace insp::planner {
namespace {

Plan SmallPlan() {
  Plan p;
  p.scene = "test";
  p.home = Vec3(0, 0, 1.5);
  Viewpoint a, b;
  a.position = Vec3(10, 0, 5);
  a.yaw = M_PI / 2;
  a.pitch = M_PI / 6;
  a.support = a.triangles = {1, 2, 3};
  b.position = Vec3(0, 20, 8);
  b.support = b.triangles = {4};
  p.viewpoints = {a, b};
  p.edges = {{-1, 0, {p.home, a.position}, 10.0, false, true},
             {0, 1, {a.position, Vec3(5, 10, 9), b.position}, 22.0, true, true},
             {1, -1, {b.position, p.home}, 21.0, false, true}};
  p.m_gp = {1, 2, 3, 4};
  p.selection = {0, 1, 2, 3, 4};
  p.unobservable = {{0, Unobservable::kOccluded}};
  p.coverage_mesh_pct = 80.0;
  p.tour_length_m = 53.0;
  p.all_edges_collision_free = true;
  return p;
}

TEST(PlanJson, RoundTrips) {
  const Plan p = SmallPlan();
  const Plan q = PlanFromJson(PlanToJson(p));
  ASSERT_EQ(q.viewpoints.size(), 2u);
  EXPECT_TRUE(q.viewpoints[0].position.isApprox(p.viewpoints[0].position));
  EXPECT_NEAR(q.viewpoints[0].yaw, M_PI / 2, 1e-12);
  EXPECT_NEAR(q.viewpoints[0].pitch, M_PI / 6, 1e-12);
  EXPECT_EQ(q.viewpoints[0].triangles, p.viewpoints[0].triangles);
  ASSERT_EQ(q.edges.size(), 3u);
  EXPECT_EQ(q.edges[1].path.size(), 3u);
  EXPECT_TRUE(q.edges[1].detour);
  EXPECT_EQ(q.unobservable[0].reason, Unobservable::kOccluded);
  EXPECT_EQ(q.m_gp, p.m_gp);
  EXPECT_TRUE(q.all_edges_collision_free);
}

TEST(PlanJson, BrokenInputIsNamed) {
  EXPECT_THROW(PlanFromJson("{not json"), std::invalid_argument);
  // Found by fuzz/fuzz_plan_json: a number out of double's range made nlohmann throw
  // out_of_range, which escaped as an uncaught exception (abort).
  EXPECT_THROW(PlanFromJson(R"({"format": "insp-plan", "tour_cost": 4.3e33333})"),
               std::invalid_argument);
  // And (UBSan) a float where an integer goes was converted to int: undefined behaviour.
  EXPECT_THROW(PlanFromJson(R"({"format": "insp-plan", "home": [0, 0, 0], "viewpoints": [],
                                "edges": [], "m_gp": [1e58]})"),
               std::invalid_argument);
  try {
    PlanFromJson(R"({"format": "insp-plan", "home": [0, 0], "viewpoints": [], "edges": []})");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "plan JSON: home must be [x, y, z]");
  }
  EXPECT_THROW(PlanFromJson(R"({"format": "other"})"), std::invalid_argument);
  EXPECT_THROW(PlanFromJson(R"({"format": "insp-plan", "home": [0, 0, 0], "viewpoints": [],
                               "edges": [{"from": -1, "to": 3, "path": []}]})"),
               std::invalid_argument);
}

TEST(QgcPlan, HasTheQgcStructureAndGeodeticWaypoints) {
  GeoHome home;
  home.latitude_deg = 52.0;
  home.longitude_deg = 4.0;
  const nlohmann::json doc = nlohmann::json::parse(ExportQgcPlan(SmallPlan(), home));
  EXPECT_EQ(doc["fileType"], "Plan");
  EXPECT_EQ(doc["mission"]["version"], 2);
  const auto& items = doc["mission"]["items"];
  // home→a, a: gimbal + photo, detour corner, b: gimbal + photo, b→home.
  ASSERT_EQ(items.size(), 1u + 2u + 1u + 1u + 2u + 1u);
  EXPECT_EQ(items[0]["command"], 16);
  EXPECT_EQ(items[1]["command"], 205);
  EXPECT_EQ(items[2]["command"], 2000);
  // Viewpoint a is 10 m east, 5 m up: longitude grows by 10 / (R cos φ), latitude unchanged.
  const double lat = items[0]["params"][4], lon = items[0]["params"][5],
               alt = items[0]["params"][6];
  EXPECT_NEAR(lat, 52.0, 1e-6);
  EXPECT_NEAR((lon - 4.0) * M_PI / 180 * 6378137.0 * std::cos(52.0 * M_PI / 180), 10.0, 0.05);
  EXPECT_NEAR(alt, 5.0, 1e-3);
  EXPECT_NEAR(static_cast<double>(items[1]["params"][0]), -30.0, 1e-9);  // pitch 30° down
  EXPECT_NEAR(static_cast<double>(items[1]["params"][2]), 90.0, 1e-9);
}

TEST(Wpl, OneLinePerItemWithTwelveFields) {
  std::istringstream in(ExportWpl(SmallPlan(), GeoHome{}));
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "QGC WPL 110");
  int rows = 0;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    std::string f;
    int count = 0;
    while (std::getline(fields, f, '\t')) ++count;
    EXPECT_EQ(count, 12) << line;
    ++rows;
  }
  EXPECT_EQ(rows, 1 + 8);  // home + the 8 mission items
}

TEST(Csv, OneRowPerWaypoint) {
  std::istringstream in(ExportCsv(SmallPlan(), GeoHome{}));
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line.rfind("index,kind,viewpoint,", 0), 0u);
  int rows = 0, photos = 0;
  while (std::getline(in, line)) {
    ++rows;
    if (line.find(",viewpoint,") != std::string::npos) ++photos;
  }
  EXPECT_EQ(rows, 5);  // home, a, detour corner, b, home
  EXPECT_EQ(photos, 2);
  GeoHome bad;
  bad.latitude_deg = 91;
  EXPECT_THROW(ExportCsv(SmallPlan(), bad), std::invalid_argument);
}

}  // namespace
}  // namespace insp::planner
