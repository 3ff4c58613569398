#include "insp/geometry/range_sensor.h"

#include <cmath>
#include <random>
#include <stdexcept>

namespace insp::geometry {
namespace {

// SplitMix64: decorrelates the per-scan seeds (seed, index) so that neighbouring scans do not
// get neighbouring Mersenne Twister states.
uint64_t Mix(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

std::vector<Vec3> LidarBeams(const LidarModel& m) {
  std::vector<Vec3> beams;
  beams.reserve(static_cast<size_t>(m.channels) * static_cast<size_t>(m.azimuth_steps));
  for (int a = 0; a < m.azimuth_steps; ++a) {
    const double azimuth = 2.0 * M_PI * a / m.azimuth_steps;
    for (int c = 0; c < m.channels; ++c) {
      const double elevation =
          m.channels == 1
              ? 0.5 * (m.min_elevation + m.max_elevation)
              : m.min_elevation + (m.max_elevation - m.min_elevation) * c / (m.channels - 1);
      beams.emplace_back(std::cos(elevation) * std::cos(azimuth),
                         std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
    }
  }
  return beams;
}

// Pixel (u, v) of a pinhole with square pixels: the ray through its centre, x forward, y left,
// z up; row 0 is the top of the image.
std::vector<Vec3> CameraBeams(const DepthCameraModel& m) {
  std::vector<Vec3> beams;
  beams.reserve(static_cast<size_t>(m.width) * static_cast<size_t>(m.height));
  const double focal = 0.5 * m.width / std::tan(0.5 * m.horizontal_fov);  // pixels
  for (int v = 0; v < m.height; ++v) {
    for (int u = 0; u < m.width; ++u) {
      const double left = 0.5 * m.width - (u + 0.5), up = 0.5 * m.height - (v + 0.5);
      beams.push_back(Vec3(focal, left, up).normalized());
    }
  }
  return beams;
}

}  // namespace

bool RangeSensorOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& text) {
    if (why) *why = text;
    return false;
  };
  if (kind == RangeSensorKind::kLidar) {
    if (lidar.channels < 1) return fail("lidar.channels must be >= 1");
    if (lidar.azimuth_steps < 1) return fail("lidar.azimuth_steps must be >= 1");
    if (!std::isfinite(lidar.min_elevation) || !std::isfinite(lidar.max_elevation) ||
        lidar.min_elevation < -M_PI / 2 || lidar.max_elevation > M_PI / 2 ||
        lidar.min_elevation > lidar.max_elevation)
      return fail("lidar elevations must satisfy -pi/2 <= min_elevation <= max_elevation <= pi/2");
    if (!(lidar.rate_hz > 0.0) || !std::isfinite(lidar.rate_hz))
      return fail("lidar.rate_hz must be finite and > 0");
  } else {
    if (camera.width < 1 || camera.height < 1)
      return fail("camera.width and camera.height must be >= 1");
    if (!(camera.horizontal_fov > 0.0) || !(camera.horizontal_fov < M_PI))
      return fail("camera.horizontal_fov must be in (0, pi)");
    if (!(camera.rate_hz > 0.0) || !std::isfinite(camera.rate_hz))
      return fail("camera.rate_hz must be finite and > 0");
  }
  if (!(min_range_m >= 0.0) || !std::isfinite(min_range_m))
    return fail("min_range_m must be finite and >= 0");
  if (!(max_range_m > min_range_m) || !std::isfinite(max_range_m))
    return fail("max_range_m must be finite and > min_range_m");
  if (!(range_noise_sigma_m >= 0.0) || !std::isfinite(range_noise_sigma_m))
    return fail("range_noise_sigma_m must be finite and >= 0");
  if (!(spurious_fraction >= 0.0 && spurious_fraction <= 1.0))
    return fail("spurious_fraction must be in [0, 1]");
  if (!(dropped_scan_fraction >= 0.0 && dropped_scan_fraction <= 1.0))
    return fail("dropped_scan_fraction must be in [0, 1]");
  return true;
}

std::optional<double> RayEllipsoidDistance(const Ellipsoid& e, const Vec3& origin,
                                           const Vec3& unit_direction) {
  // In unit space the ellipsoid is |y| ≤ 1 and the ray y(s) = p + s q (the map is affine, so
  // s keeps its meaning): |p + s q|² = 1 ⇔ a s² + 2 b s + c = 0.
  const Vec3 p = e.ToUnitSpace(origin);
  const Vec3 q = (e.rotation.transpose() * unit_direction).cwiseQuotient(e.radii);
  const double a = q.squaredNorm(), b = p.dot(q), c = p.squaredNorm() - 1.0;
  if (c <= 0.0) return 0.0;  // the origin is inside (or on) the solid
  const double disc = b * b - a * c;
  if (disc < 0.0 || b >= 0.0) return std::nullopt;  // missed, or it lies behind
  // The nearer root, in the form without cancellation: s = c / (−b + √disc).
  return c / (-b + std::sqrt(disc));
}

RangeSensor::RangeSensor(std::shared_ptr<const World> truth, const RangeSensorOptions& options)
    : truth_(std::move(truth)), options_(options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("range sensor options: " + why);
  if (!truth_ || !truth_->index)
    throw std::invalid_argument("range sensor: the world has no mesh index");
  beams_ = options.kind == RangeSensorKind::kLidar ? LidarBeams(options.lidar)
                                                   : CameraBeams(options.camera);
}

double RangeSensor::period_s() const {
  return 1.0 / (options_.kind == RangeSensorKind::kLidar ? options_.lidar.rate_hz
                                                         : options_.camera.rate_hz);
}

SimulatedScan RangeSensor::Scan(const SensorPose& pose, int64_t index, double time_s) const {
  if (!IsFinite(pose.position) || !pose.rotation.allFinite())
    throw std::invalid_argument("range sensor: pose " + ToString(pose.position) + " is not finite");
  std::mt19937_64 rng(Mix(options_.seed ^ Mix(static_cast<uint64_t>(index))));
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);

  SimulatedScan out;
  out.scan.index = index;
  out.scan.time_s = time_s;
  out.scan.origin = pose.position;
  if (uniform(rng) < options_.dropped_scan_fraction) {
    out.dropped = true;
    return out;
  }
  const World& w = *truth_;
  const Vec3& o = pose.position;
  const double r_min = options_.min_range_m, r_max = options_.max_range_m;
  // Obstacles the sensor can reach at all (bounding-sphere cull).
  std::vector<int> near;
  for (size_t q = 0; q < w.obstacles.size(); ++q) {
    const Ellipsoid& e = w.obstacles[q];
    if ((e.centre - o).norm() - e.radii.maxCoeff() <= r_max) near.push_back(static_cast<int>(q));
  }
  out.scan.points.reserve(beams_.size());
  out.truth.reserve(beams_.size());
  for (const Vec3& beam : beams_) {
    const Vec3 d = pose.rotation * beam;
    // Draw every random number of the beam up front, so that one beam's outcome never shifts
    // the stream of the next.
    const double u_spurious = uniform(rng), u_range = uniform(rng), noise = gauss(rng);

    double s = kInfinity;
    ReturnTruth truth;
    if (const auto hit = w.index->FirstHit(o, d, r_max)) {
      s = hit->distance;
      truth.source = ReturnTruth::Source::kStructure;
    }
    for (int q : near) {
      const std::optional<double> t =
          RayEllipsoidDistance(w.obstacles[static_cast<size_t>(q)], o, d);
      if (t && *t < s) {
        s = *t;
        truth.source = ReturnTruth::Source::kObstacle;
        truth.obstacle = q;
      }
    }
    if (w.solids_index) {
      if (const auto hit = w.solids_index->FirstHit(o, d, std::min(s, r_max));
          hit && hit->distance < s) {
        s = hit->distance;
        truth.source = ReturnTruth::Source::kObstacle;
        truth.obstacle = static_cast<int>(w.obstacles.size()) +
                         w.solid_of_triangle[static_cast<size_t>(hit->triangle)];
      }
    }
    if (d.z() < 0.0 && o.z() > w.ground_z) {
      const double t = (w.ground_z - o.z()) / d.z();
      if (t < s) {
        s = t;
        truth.source = ReturnTruth::Source::kGround;
        truth.obstacle = -1;
      }
    }
    double range;
    if (u_spurious < options_.spurious_fraction) {
      range = r_min + u_range * (std::min(s, r_max) - r_min);
      truth.source = ReturnTruth::Source::kSpurious;
      truth.obstacle = -1;
      truth.true_point = o + range * d;
    } else {
      if (!(s <= r_max)) continue;  // no return
      truth.true_point = o + s * d;
      range = s + options_.range_noise_sigma_m * noise;
    }
    if (range < r_min || range > r_max) continue;
    out.scan.points.push_back(o + range * d);
    out.truth.push_back(truth);
  }
  return out;
}

}  // namespace insp::geometry
