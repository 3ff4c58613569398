// A simulated range sensor on the drone (issue 16): a multi-beam LiDAR or a depth camera that
// raycasts the true world — the structure mesh (the CGAL AABB tree of MeshIndex), the ellipsoid
// obstacles (closed form), the solid obstacles (World::solids_index) and the ground plane — with
// seeded range noise, spurious returns and dropped scans. It lives in geometry/ beside TakePhoto
// because it is a truth query on World: the simulator and insp-sim (which link insp_geometry for
// the truth world, never perception) call it, and perception only ever sees the RangeScan it
// produces.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "insp/geometry/range_scan.h"
#include "insp/geometry/world.h"

namespace insp::geometry {

/// Where the sensor is: its optical centre and its axes in the world frame (columns: x forward,
/// y left, z up of the sensor). A LiDAR spins about its z axis; a depth camera looks along x.
struct SensorPose {
  Vec3 position = Vec3::Zero();
  Mat3 rotation = Mat3::Identity();
};

/// A spinning multi-beam LiDAR (a VLP-16 by default): `channels` beams evenly spaced in
/// elevation over [min_elevation, max_elevation], each fired at `azimuth_steps` evenly spaced
/// azimuths over the full turn.
struct LidarModel {
  int channels = 16;
  int azimuth_steps = 900;
  double min_elevation = -15.0 * M_PI / 180.0;  // rad, from the sensor's x–y plane
  double max_elevation = 15.0 * M_PI / 180.0;   // rad
  double rate_hz = 10.0;                        // scans per second
};

/// A depth camera: a pinhole of width × height pixels with a horizontal field of view, looking
/// along the sensor's x axis; one ray through each pixel centre.
struct DepthCameraModel {
  int width = 160;
  int height = 120;
  double horizontal_fov = 90.0 * M_PI / 180.0;  // rad, in (0, π)
  double rate_hz = 15.0;
};

enum class RangeSensorKind { kLidar, kDepthCamera };

struct RangeSensorOptions {
  RangeSensorKind kind = RangeSensorKind::kLidar;
  LidarModel lidar;
  DepthCameraModel camera;
  double min_range_m = 0.3;   // returns closer than this (the drone's own frame) are discarded
  double max_range_m = 30.0;  // beams that hit nothing closer give no return
  double range_noise_sigma_m = 0.02;  // Gaussian noise on the range along the beam
  /// Probability that a beam returns a spurious point (dust, multipath) at a uniformly random
  /// range in front of whatever it would hit (or of max_range_m).
  double spurious_fraction = 0.01;
  double dropped_scan_fraction = 0.0;  // probability that a whole scan is lost
  uint64_t seed = 1;

  bool IsValid(std::string* why) const;
};

/// What a return came from, known to the simulator only (tests and metrics).
struct ReturnTruth {
  enum class Source { kStructure, kObstacle, kGround, kSpurious };
  Source source = Source::kStructure;
  /// For kObstacle: the ellipsoids first, then the solids — i < World::obstacles.size() is
  /// World::obstacles[i], else World::solids[i − obstacles.size()]. −1 otherwise.
  int obstacle = -1;
  Vec3 true_point = Vec3::Zero();  // the noise-free hit point (for kSpurious: the point)
};

struct SimulatedScan {
  bool dropped = false;  // the scan was lost: no points
  RangeScan scan;
  std::vector<ReturnTruth> truth;  // one per scan.points entry
};

/// Distance s ≥ 0 along origin + s·unit_direction to the first point of the solid ellipsoid
/// (the ray–quadric equation in the ellipsoid's unit-sphere space); nullopt when the ray misses.
/// An origin inside gives 0.
std::optional<double> RayEllipsoidDistance(const Ellipsoid& e, const Vec3& origin,
                                           const Vec3& unit_direction);

class RangeSensor {
 public:
  /// Throws std::invalid_argument naming the field for invalid options or a world without an
  /// index.
  RangeSensor(std::shared_ptr<const World> truth, const RangeSensorOptions& options);

  const RangeSensorOptions& options() const { return options_; }
  /// Unit beam directions in the sensor frame, in firing order.
  const std::vector<Vec3>& beam_directions() const { return beams_; }
  /// Seconds between scans (1 / rate).
  double period_s() const;

  /// The scan number `index` taken from `pose` at `time_s`. Its noise, spurious returns and
  /// whether it is dropped depend only on (seed, index): the same call gives the same scan,
  /// whatever was asked before. Thread-safe.
  SimulatedScan Scan(const SensorPose& pose, int64_t index, double time_s = 0.0) const;

 private:
  std::shared_ptr<const World> truth_;
  RangeSensorOptions options_;
  std::vector<Vec3> beams_;
};

}  // namespace insp::geometry
