#include "insp/geometry/range_sensor.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "insp/geometry/scenes.h"
#include "test_util.h"

namespace insp::geometry {
namespace {

using Source = ReturnTruth::Source;

// The cube scene: [-2.5, 2.5]² × [0, 5] on the ground z = 0 (scenes.cc).
const Box kCube{Vec3(-2.5, -2.5, 0.0), Vec3(2.5, 2.5, 5.0)};

std::shared_ptr<const World> CubeWith(std::vector<Ellipsoid> obstacles) {
  auto w = std::make_shared<World>(MakeBuiltinScene("cube"));
  w->obstacles = std::move(obstacles);
  return w;
}

Ellipsoid Sphere(const Vec3& centre, double r) {
  Ellipsoid e;
  e.centre = centre;
  e.radii = Vec3::Constant(r);
  return e;
}

RangeSensorOptions Exact() {
  RangeSensorOptions o;
  o.range_noise_sigma_m = 0.0;
  o.spurious_fraction = 0.0;
  return o;
}

// analytic: ray–sphere, |o + s d − c|² = r² with |d| = 1, the smaller root s ≥ 0.
std::optional<double> RaySphere(const Vec3& o, const Vec3& d, const Vec3& c, double r) {
  const double b = d.dot(c - o), h = b * b - ((c - o).squaredNorm() - r * r);
  if (h < 0.0) return std::nullopt;
  const double s = b - std::sqrt(h);
  if (s < 0.0) return std::nullopt;
  return s;
}

// analytic: slab test of the ray against the box, the entry distance.
std::optional<double> RayBox(const Box& box, const Vec3& o, const Vec3& d) {
  double lo = 0.0, hi = kInfinity;
  for (int i = 0; i < 3; ++i) {
    if (d[i] == 0.0) {
      if (o[i] < box.min[i] || o[i] > box.max[i]) return std::nullopt;
      continue;
    }
    double t0 = (box.min[i] - o[i]) / d[i], t1 = (box.max[i] - o[i]) / d[i];
    if (t0 > t1) std::swap(t0, t1);
    lo = std::max(lo, t0);
    hi = std::min(hi, t1);
  }
  if (lo > hi) return std::nullopt;
  return lo;
}

TEST(RangeSensorOptions, DefaultsAreValid) {
  std::string why;
  EXPECT_TRUE(RangeSensorOptions{}.IsValid(&why)) << why;
  RangeSensorOptions camera;
  camera.kind = RangeSensorKind::kDepthCamera;
  EXPECT_TRUE(camera.IsValid(&why)) << why;
}

TEST(RangeSensorOptions, BadOptionsThrowNamingTheField) {
  auto world = CubeWith({});
  auto expect_throw = [&](RangeSensorOptions o, const std::string& message) {
    try {
      RangeSensor sensor(world, o);
      ADD_FAILURE() << "no exception for " << message;
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()), "range sensor options: " + message);
    }
  };
  RangeSensorOptions o;
  o.lidar.channels = 0;
  expect_throw(o, "lidar.channels must be >= 1");
  o = {};
  o.spurious_fraction = 1.5;
  expect_throw(o, "spurious_fraction must be in [0, 1]");
  o = {};
  o.max_range_m = 0.2;
  expect_throw(o, "max_range_m must be finite and > min_range_m");
  o = {};
  o.range_noise_sigma_m = -0.01;
  expect_throw(o, "range_noise_sigma_m must be finite and >= 0");
  o = {};
  o.kind = RangeSensorKind::kDepthCamera;
  o.camera.horizontal_fov = M_PI;
  expect_throw(o, "camera.horizontal_fov must be in (0, pi)");
}

TEST(RangeSensor, LidarBeamsAreTheConfiguredFan) {
  RangeSensor sensor(CubeWith({}), RangeSensorOptions{});
  const auto& beams = sensor.beam_directions();
  ASSERT_EQ(beams.size(), 16u * 900u);
  double lowest = 1.0, highest = -1.0;
  for (const Vec3& b : beams) {
    EXPECT_NEAR(b.norm(), 1.0, 1e-12);
    lowest = std::min(lowest, std::asin(b.z()));
    highest = std::max(highest, std::asin(b.z()));
  }
  // hand-worked: the VLP-16 fan spans ±15°.
  EXPECT_NEAR(lowest, -15.0 * M_PI / 180.0, 1e-12);
  EXPECT_NEAR(highest, 15.0 * M_PI / 180.0, 1e-12);
  EXPECT_NEAR(sensor.period_s(), 0.1, 1e-15);
}

TEST(RangeSensor, DepthCameraBeamsStayInsideTheFrustum) {
  RangeSensorOptions o;
  o.kind = RangeSensorKind::kDepthCamera;
  RangeSensor sensor(CubeWith({}), o);
  const auto& beams = sensor.beam_directions();
  ASSERT_EQ(beams.size(), 160u * 120u);
  // hand-worked: 90° horizontal FOV, square pixels → tan(half vertical FOV) = 120/160.
  int compared = 0;
  for (const Vec3& b : beams) {
    ASSERT_GT(b.x(), 0.0);
    EXPECT_LT(std::abs(b.y() / b.x()), 1.0);
    EXPECT_LT(std::abs(b.z() / b.x()), 0.75);
    ++compared;
  }
  EXPECT_EQ(compared, 160 * 120);
  // The corner pixel centre is half a pixel inside the corner.
  const double f = 80.0;  // pixels: 0.5 · 160 / tan(45°)
  EXPECT_NEAR(beams.front().y() / beams.front().x(), 79.5 / f, 1e-12);
  EXPECT_NEAR(beams.front().z() / beams.front().x(), 59.5 / f, 1e-12);
}

TEST(RayEllipsoidDistance, MatchesRaySphere) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-4.0, 4.0);
  const Ellipsoid s = Sphere(Vec3(0.5, -0.3, 1.0), 1.3);
  int hits = 0, misses = 0;
  for (int i = 0; i < 5000; ++i) {
    Vec3 o(u(rng), u(rng), u(rng));
    if ((o - s.centre).norm() <= 1.3) continue;
    const Vec3 d = (Vec3(u(rng), u(rng), u(rng)) * 0.4 + s.centre - o).normalized();
    const auto want = RaySphere(o, d, s.centre, 1.3);
    const auto got = RayEllipsoidDistance(s, o, d);
    ASSERT_EQ(want.has_value(), got.has_value()) << "ray " << i;
    if (want) {
      EXPECT_NEAR(*got, *want, 1e-9);
      ++hits;
    } else {
      ++misses;
    }
  }
  EXPECT_GT(hits, 1000);
  EXPECT_GT(misses, 100);
}

TEST(RayEllipsoidDistance, RotatedEllipsoidHitIsOnTheSurfaceAndMissesStayOutside) {
  Ellipsoid e;
  e.centre = Vec3(1, 2, 3);
  e.radii = Vec3(2.0, 0.5, 1.0);
  e.rotation = RotationFromRollPitchYaw(0.3, -0.4, 1.1);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int hits = 0, misses = 0;
  for (int i = 0; i < 2000; ++i) {
    const Vec3 o = e.centre + Vec3(u(rng), u(rng), u(rng)).normalized() * 5.0;
    const Vec3 d = (e.centre + 2.0 * Vec3(u(rng), u(rng), u(rng)) - o).normalized();
    const auto s = RayEllipsoidDistance(e, o, d);
    if (s) {
      ++hits;
      EXPECT_NEAR(e.Level(o + *s * d), 1.0, 1e-9);
      // brute force: no point before the hit is inside.
      for (int k = 0; k < 200; ++k) EXPECT_GE(e.Level(o + *s * k / 200.0 * d), 1.0 - 1e-9);
    } else {
      ++misses;
      // brute force: 10⁴ samples along the ray, none inside.
      for (int k = 0; k < 10000; ++k) ASSERT_GE(e.Level(o + 12.0 * k / 10000.0 * d), 1.0);
    }
  }
  EXPECT_GT(hits, 300);
  EXPECT_GT(misses, 300);
  EXPECT_EQ(*RayEllipsoidDistance(e, e.centre, Vec3::UnitX()), 0.0);  // inside: at once
}

// Every beam against the analytic scene: cube (slab test), sphere (ray–sphere), ground
// (ray–plane); the nearest wins, within [min_range, max_range].
TEST(RangeSensor, ExactReturnsMatchAnalyticRayCasts) {
  const Vec3 c(7.0, 1.0, 2.0);
  const double r = 1.0;
  auto world = CubeWith({Sphere(c, r)});
  RangeSensorOptions o = Exact();
  o.lidar.min_elevation = -40.0 * M_PI / 180.0;
  RangeSensor sensor(world, o);
  SensorPose pose;
  pose.position = Vec3(7.0, -4.0, 2.5);
  pose.rotation = RotationFromRollPitchYaw(0.05, 0.1, 0.7);
  const SimulatedScan scan = sensor.Scan(pose, 3);
  ASSERT_FALSE(scan.dropped);
  ASSERT_EQ(scan.scan.points.size(), scan.truth.size());
  size_t next = 0;
  int by_source[4] = {0, 0, 0, 0};
  for (const Vec3& beam : sensor.beam_directions()) {
    const Vec3 d = pose.rotation * beam;
    double s = kInfinity;
    Source source = Source::kStructure;
    if (auto t = RayBox(kCube, pose.position, d); t && *t < s) s = *t, source = Source::kStructure;
    if (auto t = RaySphere(pose.position, d, c, r); t && *t < s) s = *t, source = Source::kObstacle;
    if (d.z() < 0.0) {
      const double t = -pose.position.z() / d.z();
      if (t < s) s = t, source = Source::kGround;
    }
    if (s > o.max_range_m || s < o.min_range_m) continue;
    ASSERT_LT(next, scan.scan.points.size());
    EXPECT_EQ(scan.truth[next].source, source) << "beam " << beam.transpose();
    EXPECT_NEAR((scan.scan.points[next] - (pose.position + s * d)).norm(), 0.0, 1e-7);
    ++by_source[static_cast<int>(source)];
    ++next;
  }
  EXPECT_EQ(next, scan.scan.points.size());
  EXPECT_GT(by_source[static_cast<int>(Source::kStructure)], 100);
  EXPECT_GT(by_source[static_cast<int>(Source::kObstacle)], 100);
  EXPECT_GT(by_source[static_cast<int>(Source::kGround)], 1000);
  EXPECT_EQ(scan.scan.origin, pose.position);
}

// A solid box beside an ellipsoid sphere: its returns are kObstacle numbered after the
// ellipsoids (obstacles.size() + its index in solids); analytic: the slab test of the box.
TEST(RangeSensor, SolidsReturnAsObstaclesNumberedAfterTheEllipsoids) {
  const Vec3 c(7.0, 1.0, 2.0);
  const double r = 1.0;
  const Box crate{Vec3(-8.0, -1.0, 0.0), Vec3(-6.0, 2.0, 3.0)};
  auto w = std::make_shared<World>(MakeBuiltinScene("cube"));
  w->obstacles = {Sphere(c, r)};
  SetSolidObstacles(
      w.get(),
      {MakeSolidObstacle("crate", MakeBoxMesh(crate.Size(), {crate.Centre(), Mat3::Identity()}))});
  RangeSensorOptions o = Exact();
  o.lidar.min_elevation = -40.0 * M_PI / 180.0;
  RangeSensor sensor(w, o);
  SensorPose pose;
  pose.position = Vec3(0.0, -5.0, 2.5);
  pose.rotation = RotationFromRollPitchYaw(0.0, 0.05, 0.3);
  const SimulatedScan scan = sensor.Scan(pose, 5);
  ASSERT_FALSE(scan.dropped);
  size_t next = 0;
  int sphere_hits = 0, crate_hits = 0;
  for (const Vec3& beam : sensor.beam_directions()) {
    const Vec3 d = pose.rotation * beam;
    double s = kInfinity;
    Source source = Source::kStructure;
    int obstacle = -1;
    if (auto t = RayBox(kCube, pose.position, d); t && *t < s) s = *t;
    if (auto t = RaySphere(pose.position, d, c, r); t && *t < s)
      s = *t, source = Source::kObstacle, obstacle = 0;
    if (auto t = RayBox(crate, pose.position, d); t && *t < s)
      s = *t, source = Source::kObstacle, obstacle = 1;
    if (d.z() < 0.0) {
      const double t = -pose.position.z() / d.z();
      if (t < s) s = t, source = Source::kGround, obstacle = -1;
    }
    if (s > o.max_range_m || s < o.min_range_m) continue;
    ASSERT_LT(next, scan.scan.points.size());
    EXPECT_EQ(scan.truth[next].source, source) << "beam " << beam.transpose();
    EXPECT_EQ(scan.truth[next].obstacle, obstacle) << "beam " << beam.transpose();
    EXPECT_NEAR((scan.scan.points[next] - (pose.position + s * d)).norm(), 0.0, 1e-7);
    sphere_hits += obstacle == 0 ? 1 : 0;
    crate_hits += obstacle == 1 ? 1 : 0;
    ++next;
  }
  EXPECT_EQ(next, scan.scan.points.size());
  EXPECT_GT(sphere_hits, 50);
  EXPECT_GT(crate_hits, 100);
}

TEST(RangeSensor, DepthCameraSeesTheCubeFace) {
  RangeSensorOptions o = Exact();
  o.kind = RangeSensorKind::kDepthCamera;
  RangeSensor sensor(CubeWith({}), o);
  SensorPose pose;
  pose.position = Vec3(-5.0, 0.0, 2.5);  // looking along +x at the face x = −2.5
  const SimulatedScan scan = sensor.Scan(pose, 0);
  int on_face = 0;
  for (size_t i = 0; i < scan.truth.size(); ++i) {
    const Vec3& p = scan.scan.points[i];
    if (scan.truth[i].source == Source::kStructure) {
      // analytic: the face is the plane x = −2.5 within |y| ≤ 2.5, 0 ≤ z ≤ 5.
      EXPECT_NEAR(p.x(), -2.5, 1e-9);
      EXPECT_LE(std::abs(p.y()), 2.5 + 1e-9);
      ++on_face;
    } else {
      EXPECT_EQ(scan.truth[i].source, Source::kGround);
      EXPECT_NEAR(p.z(), 0.0, 1e-9);
    }
  }
  // hand-worked: at 2.5 m the 90° × 73.7° frustum spans ±2.5 m × ±1.875 m; the outermost
  // pixel centres (±2.484 m, 2.5 ± 1.859 m) are inside the face — every pixel hits it.
  EXPECT_EQ(on_face, 160 * 120);
}

TEST(RangeSensor, RangeNoiseHasTheConfiguredSigma) {
  RangeSensorOptions o;
  o.spurious_fraction = 0.0;
  o.range_noise_sigma_m = 0.05;
  RangeSensor sensor(CubeWith({}), o);
  SensorPose pose;
  pose.position = Vec3(-8.0, 0.0, 2.0);
  double sum = 0.0, sum2 = 0.0;
  int n = 0;
  for (int k = 0; k < 4; ++k) {
    const SimulatedScan scan = sensor.Scan(pose, k);
    for (size_t i = 0; i < scan.truth.size(); ++i) {
      const double e = (scan.scan.points[i] - pose.position).norm() -
                       (scan.truth[i].true_point - pose.position).norm();
      sum += e;
      sum2 += e * e;
      ++n;
    }
  }
  ASSERT_GT(n, 20000);
  const double mean = sum / n, sigma = std::sqrt(sum2 / n - mean * mean);
  // statistics: the sample σ of n Gaussians has a standard error σ/√(2n) < 0.5 %.
  EXPECT_NEAR(sigma, 0.05, 0.05 * 0.03);
  EXPECT_NEAR(mean, 0.0, 5.0 * 0.05 / std::sqrt(n));
}

TEST(RangeSensor, SpuriousReturnsAndDroppedScansHaveTheConfiguredRates) {
  RangeSensorOptions o;
  o.spurious_fraction = 0.01;
  RangeSensor sensor(CubeWith({}), o);
  SensorPose pose;
  pose.position = Vec3(-8.0, 0.0, 2.0);
  int spurious = 0;
  size_t beams = 0;
  for (int k = 0; k < 4; ++k) {
    const SimulatedScan scan = sensor.Scan(pose, k);
    beams += sensor.beam_directions().size();
    for (const ReturnTruth& t : scan.truth) {
      if (t.source != Source::kSpurious) continue;
      ++spurious;
      // a spurious point lies on its beam in front of the sensor, within range.
      const double range = (t.true_point - pose.position).norm();
      EXPECT_GE(range, o.min_range_m);
      EXPECT_LE(range, o.max_range_m);
    }
  }
  // statistics: binomial(57600, 0.01) has σ ≈ 24; the few drawn below min_range are discarded.
  EXPECT_NEAR(spurious, 0.01 * beams, 5.0 * std::sqrt(0.01 * beams));

  RangeSensorOptions tiny;
  tiny.lidar.channels = 1;
  tiny.lidar.azimuth_steps = 1;
  tiny.dropped_scan_fraction = 0.1;
  RangeSensor cheap(CubeWith({}), tiny);
  int dropped = 0;
  for (int k = 0; k < 10000; ++k) dropped += cheap.Scan(pose, k).dropped ? 1 : 0;
  // statistics: binomial(10⁴, 0.1), σ = 30.
  EXPECT_NEAR(dropped, 1000, 150);
}

TEST(RangeSensor, ScansDependOnlyOnSeedAndIndex) {
  auto world = CubeWith({Sphere(Vec3(-6, 0, 2), 0.8)});
  RangeSensor sensor(world, RangeSensorOptions{});
  SensorPose pose;
  pose.position = Vec3(-9.0, 1.0, 2.0);
  const SimulatedScan a = sensor.Scan(pose, 42);
  sensor.Scan(pose, 7);  // an unrelated scan in between changes nothing
  const SimulatedScan b = sensor.Scan(pose, 42);
  const SimulatedScan c = sensor.Scan(pose, 43);
  ASSERT_EQ(a.scan.points.size(), b.scan.points.size());
  for (size_t i = 0; i < a.scan.points.size(); ++i) ASSERT_EQ(a.scan.points[i], b.scan.points[i]);
  EXPECT_NE(a.scan.points, c.scan.points);
  RangeSensorOptions other;
  other.seed = 2;
  EXPECT_NE(RangeSensor(world, other).Scan(pose, 42).scan.points, a.scan.points);
}

}  // namespace
}  // namespace insp::geometry
