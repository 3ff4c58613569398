#include "insp/perception/obstacle_map.h"

#include <gtest/gtest.h>

#include <random>

#include "insp/geometry/range_sensor.h"
#include "insp/geometry/scenes.h"

namespace insp::perception {
namespace {

using geometry::RangeScan;
using geometry::Vec3;
using Source = geometry::ReturnTruth::Source;

// A blob of `n` returns around `centre` (σ = 0.1 m), as one synthetic scan.
RangeScan Blob(const Vec3& centre, int n, uint64_t seed, int64_t index) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 0.1);
  RangeScan s;
  s.index = index;
  for (int i = 0; i < n; ++i) s.points.push_back(centre + Vec3(g(rng), g(rng), g(rng)));
  return s;
}

// Returns along a segment from a to b, every 0.05 m.
RangeScan Bar(const Vec3& a, const Vec3& b, int64_t index) {
  RangeScan s;
  s.index = index;
  const int n = static_cast<int>((b - a).norm() / 0.05);
  for (int i = 0; i <= n; ++i) s.points.push_back(a + (b - a) * i / n);
  return s;
}

ObstacleMap EmptyWorldMap(const ObstacleMapOptions& o = {}) {
  // The cube far away: the synthetic returns below are none of its business.
  return ObstacleMap(geometry::MakeCubeMesh(Vec3(100, 100, 0), 5.0, 2), 0.0, o);
}

TEST(ObstacleMap, DefaultOptionsAreValidAndBadOnesThrow) {
  std::string why;
  EXPECT_TRUE(ObstacleMapOptions{}.IsValid(&why)) << why;
  ObstacleMapOptions bad;
  bad.confirm_scans = 0;
  try {
    EmptyWorldMap(bad);
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "obstacle map options: confirm_scans must be >= 1");
  }
  bad = {};
  bad.mvee.tolerance = -1.0;
  EXPECT_THROW(EmptyWorldMap(bad), std::invalid_argument);
  ObstacleMap map = EmptyWorldMap();
  RangeScan nan = Blob(Vec3(0, 0, 2), 3, 1, 0);
  nan.points[1].x() = std::nan("");
  try {
    map.Update(nan);
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()).rfind("scan 0: point 1 [", 0), 0u) << e.what();
  }
  // hand-worked: half the diagonal of a 0.1 m voxel (0.0866 m) + 3 × 0.02 m.
  EXPECT_NEAR(ObstacleMapOptions{}.inflation_m(), 0.05 * std::sqrt(3.0) + 0.06, 1e-12);
}

TEST(ObstacleMap, AnObstacleIsReportedOnceSeenInConfirmScans) {
  ObstacleMap map = EmptyWorldMap();
  const ScanUpdate first = map.Update(Blob(Vec3(0, 0, 2), 40, 1, 0));
  EXPECT_EQ(first.created, 1);
  EXPECT_FALSE(first.obstacles_changed);
  EXPECT_TRUE(map.Obstacles().empty());  // seen once: not yet
  const ScanUpdate second = map.Update(Blob(Vec3(0, 0, 2), 40, 2, 1));
  EXPECT_EQ(second.created, 0);
  EXPECT_EQ(second.confirmed, 1);
  EXPECT_TRUE(second.obstacles_changed);
  const auto obstacles = map.Obstacles();
  ASSERT_EQ(obstacles.size(), 1u);
  EXPECT_EQ(obstacles[0].name, "sensed-1");
  EXPECT_NO_THROW(obstacles[0].Validate());
  EXPECT_LT((obstacles[0].centre - Vec3(0, 0, 2)).norm(), 0.1);
  // The same returns again change nothing: every voxel is inside the core already.
  const ScanUpdate third = map.Update(Blob(Vec3(0, 0, 2), 40, 1, 2));
  EXPECT_EQ(third.refitted, 0);
  EXPECT_FALSE(third.obstacles_changed);
}

TEST(ObstacleMap, SpuriousReturnsAreForgotten) {
  ObstacleMapOptions o;
  o.forget_after_scans = 5;
  ObstacleMap map = EmptyWorldMap(o);
  // Two returns 4 m apart: each alone in its neighbourhood, dropped before clustering.
  RangeScan lone;
  lone.points = {Vec3(3, 3, 3), Vec3(3, -1, 3)};
  EXPECT_EQ(map.Update(lone).isolated, 2);
  // Four returns in one voxel: supported, but too few to start an obstacle.
  RangeScan few;
  few.points = {Vec3(3.01, 3.01, 3.01), Vec3(3.02, 3.01, 3.01), Vec3(3.03, 3.02, 3.01),
                Vec3(3.04, 3.03, 3.01)};
  const ScanUpdate small = map.Update(few);
  EXPECT_EQ(small.isolated, 0);
  EXPECT_EQ(small.noise_clusters, 1);
  EXPECT_TRUE(map.Tracks().empty());
  // Enough for a tentative obstacle, never seen again: gone after forget_after_scans updates.
  map.Update(Blob(Vec3(-3, 1, 2), 10, 4, 1));
  ASSERT_EQ(map.Tracks().size(), 1u);
  int forgotten = 0;
  for (int k = 0; k < 5; ++k) {
    forgotten += map.Update(RangeScan{}).forgotten;
    EXPECT_TRUE(map.Obstacles().empty());
  }
  EXPECT_EQ(forgotten, 1);
  EXPECT_TRUE(map.Tracks().empty());
}

// Far surfaces are sampled sparsely (beams spread with range): returns 0.2 m apart at 20 m are
// not isolated, because the neighbourhood grows to 1.2 m there (1° · 20 m → 0.4 m cells); with
// a fixed 0.3 m neighbourhood every one of them would be.
TEST(ObstacleMap, TheNeighbourhoodOfAReturnGrowsWithItsRange) {
  RangeScan far;
  far.origin = Vec3(0, 0, 2);
  for (int i = 0; i < 11; ++i)
    for (int j = 0; j < 11; ++j) far.points.emplace_back(20.05, 0.05 + 0.2 * i, 1.05 + 0.2 * j);
  ObstacleMap adaptive = EmptyWorldMap();
  EXPECT_EQ(adaptive.Update(far).isolated, 0);
  ObstacleMapOptions fixed;
  fixed.support_angle_rad = 0.0;
  ObstacleMap fixed_map = EmptyWorldMap(fixed);
  // hand-worked: the points sit in every other 0.1 m cell, so no two are in adjacent cells.
  EXPECT_EQ(fixed_map.Update(far).isolated, 121);
}

// Spurious returns follow the sensor: seen in two scans near each other but never in the same
// voxels, they are not confirmed; the same surface hit again is.
TEST(ObstacleMap, ConfirmationNeedsVoxelsHitTwice) {
  ObstacleMap map = EmptyWorldMap();
  map.Update(Bar(Vec3(0, 0, 2.05), Vec3(1, 0, 2.05), 0));
  map.Update(Bar(Vec3(0, 0.35, 2.05), Vec3(1, 0.35, 2.05), 1));  // 0.35 m over: other voxels
  ASSERT_EQ(map.Tracks().size(), 1u);
  EXPECT_EQ(map.Tracks()[0].scans_seen, 2);
  EXPECT_FALSE(map.Tracks()[0].confirmed);
  const ScanUpdate again = map.Update(Bar(Vec3(0, 0, 2.05), Vec3(1, 0, 2.05), 2));
  EXPECT_EQ(again.confirmed, 1);
  EXPECT_EQ(map.Obstacles().size(), 1u);
}

// Free space: a tentative obstacle the next scan's beams pass through (they return from a wall
// 5 m behind it) is carved away and forgotten; the wall stays.
TEST(ObstacleMap, VoxelsSeenThroughAreCarved) {
  ObstacleMap map = EmptyWorldMap();
  RangeScan blob = Blob(Vec3(0, 0, 2), 60, 5, 0);
  blob.origin = Vec3(-5, 0, 2);
  map.Update(blob);
  ASSERT_EQ(map.Tracks().size(), 1u);
  const int blob_voxels = map.Tracks()[0].voxels;
  RangeScan wall;
  wall.index = 1;
  wall.origin = Vec3(-5, 0, 2);
  for (int i = -20; i <= 20; ++i)
    for (int j = -20; j <= 20; ++j) wall.points.emplace_back(5.0, 0.05 * i, 2.0 + 0.05 * j);
  const ScanUpdate u = map.Update(wall);
  // hand-worked: the blob (±0.3 m at 5 m: ±3.4°) lies inside the wall's ±5.7° from the origin.
  EXPECT_EQ(u.carved, blob_voxels);
  EXPECT_EQ(u.forgotten, 1);
  ASSERT_EQ(map.Tracks().size(), 1u);
  EXPECT_NEAR(map.Tracks()[0].core.centre.x(), 5.0, 0.1);
  // Without carving the blob stays.
  ObstacleMapOptions keep;
  keep.carve_free_space = false;
  ObstacleMap kept = EmptyWorldMap(keep);
  kept.Update(blob);
  EXPECT_EQ(kept.Update(wall).carved, 0);
  EXPECT_EQ(kept.Tracks().size(), 2u);
}

// One scan as a sensor makes it: a beam every 0.5° over ±12° in azimuth and elevation from
// (0, 0, 1); each beam returns at the first of `hit(direction)` (a range, or +∞ for none) and
// the wall x = 3 (the known structure), plus Gaussian noise of σ `sigma` along the beam.
template <typename Hit>
RangeScan FanTowardsWall(Hit hit, int64_t index, double sigma = 0.0) {
  RangeScan s;
  s.index = index;
  s.origin = Vec3(0, 0, 1);
  std::mt19937_64 rng(static_cast<uint64_t>(index) + 7);
  std::normal_distribution<double> noise(0.0, sigma);
  const double step = 0.5 * M_PI / 180.0;
  for (int i = -24; i <= 24; ++i) {
    for (int j = -24; j <= 24; ++j) {
      const Vec3 d(std::cos(j * step) * std::cos(i * step), std::cos(j * step) * std::sin(i * step),
                   std::sin(j * step));
      const double range = std::min(hit(d), 3.0 / d.x()) + (sigma > 0.0 ? noise(rng) : 0.0);
      s.points.push_back(s.origin + range * d);
    }
  }
  return s;
}

// Dust: 9 beams 4° apart return 1.2 m out, where their neighbours go on to the wall — a
// supported cluster (a hovering drone's spurious returns land so, scan after scan); its voxels
// are seen through and dropped. A pole 1 cm thick 1.23 m out (off the voxel planes), its
// returns spread by σ = 2 cm, stops about a tenth of the beams through its voxels and is kept:
// its axis inside the fitted obstacle.
TEST(ObstacleMap, VoxelsTheBeamsPassThroughAreNotObstacles) {
  const geometry::TriangleMesh wall = geometry::MakeCubeMesh(Vec3(3, -5, -4), 10.0, 2);
  auto dust = [](const Vec3& d) {  // beams (i, j) with i, j in {−8, 0, 8} (0.5° steps)
    const double step = 0.5 * M_PI / 180.0;
    const double i = std::atan2(d.y(), d.x()) / step, j = std::asin(d.z()) / step;
    const bool on = std::abs(i - 8 * std::round(i / 8)) < 0.1 && std::abs(i) < 8.1 &&
                    std::abs(j - 8 * std::round(j / 8)) < 0.1 && std::abs(j) < 8.1;
    return on ? 1.2 : geometry::kInfinity;
  };
  auto pole = [](const Vec3& d) {  // the vertical pole 0.013 ≤ y ≤ 0.023 at x = 1.233
    const double y = 1.233 * d.y() / d.x();
    return y >= 0.013 && y <= 0.023 ? 1.233 / d.x() : geometry::kInfinity;
  };
  for (const double ratio : {0.0, 0.05}) {
    ObstacleMapOptions o;
    o.min_hit_ratio = ratio;
    ObstacleMap map(wall, -100.0, o);
    const ScanUpdate u = map.Update(FanTowardsWall(dust, 0));
    EXPECT_GT(u.points, 0);
    EXPECT_EQ(u.structure, u.points - 9);  // all but the dust is the wall's
    if (ratio == 0.0) {  // the control: without the test the dust starts an obstacle
      EXPECT_EQ(u.seen_through, 0);
      EXPECT_EQ(u.created, 1);
    } else {
      EXPECT_GE(u.seen_through, 1);
      EXPECT_EQ(u.created, 0);
      EXPECT_TRUE(map.Tracks().empty());
    }
    ObstacleMap poles(wall, -100.0, o);
    const ScanUpdate p = poles.Update(FanTowardsWall(pole, 0, 0.02));
    EXPECT_EQ(p.created, 1) << "ratio " << ratio;
    // Of its 5 or 6 voxels (0.42 m of pole) at most one, that a noisy return put where the pole
    // only clips it, is dropped.
    EXPECT_GE(p.voxels, 5);
    EXPECT_LE(p.seen_through, 1) << "ratio " << ratio;
    EXPECT_LE(poles.Update(FanTowardsWall(pole, 1, 0.02)).seen_through, 1) << "ratio " << ratio;
    const auto obstacles = poles.Obstacles();
    ASSERT_EQ(obstacles.size(), 1u) << "ratio " << ratio;
    // The pole's axis, from 0.8 m to 1.2 m up (the fan's ±12° at 1.23 m: ±0.26 m), is inside.
    for (double z = 0.8; z <= 1.2001; z += 0.1)
      EXPECT_LE(obstacles[0].Level(Vec3(1.238, 0.018, z)), 1.0) << "z " << z << " ratio " << ratio;
  }
}

// Nothing starts an obstacle within min_new_track_range_m of the sensor: the pole 0.73 m out
// is no obstacle at 1 m (the default), and is one with the rule off.
TEST(ObstacleMap, NoObstacleStartsRightAroundTheSensor) {
  const geometry::TriangleMesh wall = geometry::MakeCubeMesh(Vec3(3, -5, -4), 10.0, 2);
  auto pole = [](const Vec3& d) {  // a pole 5 cm thick 0.73 m out
    const double y = 0.73 * d.y() / d.x();
    return y >= -0.025 && y <= 0.025 ? 0.73 / d.x() : geometry::kInfinity;
  };
  for (const double near : {1.0, 0.0}) {
    ObstacleMapOptions o;
    o.min_new_track_range_m = near;
    ObstacleMap map(wall, -100.0, o);
    const ScanUpdate u = map.Update(FanTowardsWall(pole, 0));
    EXPECT_EQ(u.created, near > 0.0 ? 0 : 1) << near;
    EXPECT_EQ(u.noise_clusters, near > 0.0 ? 1 : 0) << near;
  }
}

TEST(ObstacleMap, ClustersBridgingTwoObstaclesMergeThem) {
  ObstacleMap map = EmptyWorldMap();
  RangeScan all;
  auto feed = [&](const RangeScan& s) {
    all.points.insert(all.points.end(), s.points.begin(), s.points.end());
    return map.Update(s);
  };
  EXPECT_EQ(feed(Bar(Vec3(0, 0, 2), Vec3(1, 0, 2), 0)).created, 1);
  EXPECT_EQ(feed(Bar(Vec3(2.5, 0, 2), Vec3(3.5, 0, 2), 1)).created, 1);  // 1.5 m apart
  ASSERT_EQ(map.Tracks().size(), 2u);
  const ScanUpdate bridge = feed(Bar(Vec3(0.8, 0, 2), Vec3(2.7, 0, 2), 2));
  EXPECT_EQ(bridge.merged, 1);
  const auto tracks = map.Tracks();
  ASSERT_EQ(tracks.size(), 1u);
  EXPECT_TRUE(tracks[0].confirmed);
  // brute force: the merged ellipsoid encloses every return fed to it.
  int compared = 0;
  for (const Vec3& p : all.points) {
    EXPECT_LT(tracks[0].ellipsoid.Level(p), 1.0) << geometry::ToString(p);
    ++compared;
  }
  EXPECT_EQ(compared, static_cast<int>(all.points.size()));
}

TEST(ObstacleMap, SameScansGiveTheSameObstacles) {
  auto run = [] {
    ObstacleMap map = EmptyWorldMap();
    for (int k = 0; k < 6; ++k) map.Update(Blob(Vec3(0.2 * k, 0, 2), 60, 10 + k, k));
    return map.Obstacles();
  };
  const auto a = run(), b = run();
  ASSERT_EQ(a.size(), 1u);
  ASSERT_EQ(b.size(), 1u);
  EXPECT_TRUE(a[0].SameShapeAs(b[0]));
}

// The end-to-end contract: a sensor flying an arc around one ellipsoid obstacle next to the
// cube, with noise, 1 % spurious returns and 10 % dropped scans. Truth comes from the
// simulator's per-return labels, which the map never sees.
struct ArcRun {
  geometry::Ellipsoid truth;
  std::vector<Vec3> seen;  // the obstacle's true surface points in scans that arrived
  int dropped = 0, structure_points = 0;
  std::vector<geometry::Ellipsoid> fitted;
};

ArcRun FlyArc(geometry::RangeSensorOptions so, double sigma) {
  ArcRun run;
  auto world = std::make_shared<geometry::World>(geometry::MakeBuiltinScene("cube"));
  run.truth.centre = Vec3(5.5, 0.5, 2.0);  // 1.4 m from the cube's face x = 2.5
  run.truth.radii = Vec3(0.8, 0.5, 1.0);
  run.truth.rotation = geometry::RotationFromRollPitchYaw(0.0, 0.0, 0.5);
  world->obstacles = {run.truth};
  so.range_noise_sigma_m = sigma;
  so.dropped_scan_fraction = 0.1;
  so.seed = 16;
  const geometry::RangeSensor sensor(world, so);
  ObstacleMapOptions mo;
  mo.range_noise_sigma_m = sigma;
  ObstacleMap map(*world->mesh, world->ground_z, mo);
  for (int k = 0; k < 24; ++k) {
    const double a = -1.2 + 2.4 * k / 23.0;  // an arc on the far side from the cube
    geometry::SensorPose pose;
    pose.position = run.truth.centre + Vec3(4.5 * std::cos(a), 4.5 * std::sin(a), 0.3 + 0.05 * k);
    // Facing the obstacle (and the cube behind it): the depth camera's x axis.
    pose.rotation = geometry::RotationFromRollPitchYaw(0.0, 0.0, a + M_PI);
    const geometry::SimulatedScan scan = sensor.Scan(pose, k, 0.1 * k);
    if (scan.dropped) {
      ++run.dropped;
      continue;
    }
    for (size_t i = 0; i < scan.truth.size(); ++i) {
      if (scan.truth[i].source == Source::kObstacle) run.seen.push_back(scan.truth[i].true_point);
      if (scan.truth[i].source == Source::kStructure) ++run.structure_points;
    }
    map.Update(scan.scan);
  }
  run.fitted = map.Obstacles();
  return run;
}

void ExpectOneConservativeEllipsoid(const ArcRun& run) {
  EXPECT_GT(run.dropped, 0);
  EXPECT_GT(run.structure_points, 5000);  // the cube is in view: its returns must all be dropped
  ASSERT_GT(run.seen.size(), 3000u);
  ASSERT_EQ(run.fitted.size(), 1u) << "false obstacles from the structure or spurious returns";
  const geometry::Ellipsoid& fitted = run.fitted[0];
  size_t inside = 0;
  for (const Vec3& p : run.seen) inside += fitted.Level(p) <= 1.0 ? 1 : 0;
  EXPECT_GE(static_cast<double>(inside), 0.999 * static_cast<double>(run.seen.size()))
      << inside << " of " << run.seen.size();
  // It is the obstacle, not a blob around the scene: centred on it and at most a few times its
  // volume (the inflation is 0.15–0.24 m on radii of 0.5–1 m).
  EXPECT_LT((fitted.centre - run.truth.centre).norm(), 0.3);
  EXPECT_LT(fitted.radii.prod(), 3.5 * run.truth.radii.prod());
  EXPECT_GT(fitted.radii.prod(), run.truth.radii.prod());
}

TEST(ObstacleMap, MovingLidarAroundOneObstacleFitsOneConservativeEllipsoid) {
  ExpectOneConservativeEllipsoid(FlyArc(geometry::RangeSensorOptions{}, 0.02));
}

TEST(ObstacleMap, MovingLidarWithFiveCentimetreNoiseStillFitsOne) {
  ExpectOneConservativeEllipsoid(FlyArc(geometry::RangeSensorOptions{}, 0.05));
}

TEST(ObstacleMap, MovingDepthCameraFitsOneConservativeEllipsoid) {
  geometry::RangeSensorOptions so;
  so.kind = geometry::RangeSensorKind::kDepthCamera;
  ExpectOneConservativeEllipsoid(FlyArc(so, 0.02));
}

// The robustness case for the structure alone: σ = 5 cm (the 0.15 m tolerance is 3σ, so
// 0.3 % of the cube's and the ground's returns lie beyond it), 1 % spurious returns, a full
// circle around the cube: no obstacle may come of it.
TEST(ObstacleMap, NoisyScansOfTheStructureAloneGiveNoObstacle) {
  auto world = std::make_shared<geometry::World>(geometry::MakeBuiltinScene("cube"));
  geometry::RangeSensorOptions so;
  so.range_noise_sigma_m = 0.05;
  so.seed = 5;
  const geometry::RangeSensor sensor(world, so);
  ObstacleMapOptions mo;
  mo.range_noise_sigma_m = 0.05;
  ObstacleMap map(*world->mesh, world->ground_z, mo);
  int structure = 0, beyond = 0;
  for (int k = 0; k < 40; ++k) {
    const double a = 2.0 * M_PI * k / 40.0;
    geometry::SensorPose pose;
    pose.position = Vec3(6.0 * std::cos(a), 6.0 * std::sin(a), 1.0 + 0.1 * (k % 20));
    pose.rotation = geometry::RotationFromRollPitchYaw(0.0, 0.0, a + M_PI);
    const geometry::SimulatedScan scan = sensor.Scan(pose, k);
    for (size_t i = 0; i < scan.truth.size(); ++i) {
      if (scan.truth[i].source != Source::kStructure) continue;
      ++structure;
      if (map.structure_filter().NearStructureDistance(scan.scan.points[i]) > 0.15) ++beyond;
    }
    map.Update(scan.scan);
    ASSERT_TRUE(map.Obstacles().empty()) << "scan " << k;
  }
  EXPECT_GT(structure, 100000);
  EXPECT_GT(beyond, 50);  // the noise did put returns outside the tolerance (96 with seed 5)
}

}  // namespace
}  // namespace insp::perception
