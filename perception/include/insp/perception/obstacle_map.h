// The map of sensed obstacles (issue 16): each range scan is filtered (structure and ground
// returns dropped), downsampled to voxels and clustered; clusters are associated with the
// tracked obstacles they come within cluster_tolerance_m of (several at once: merged), refitted
// when they grow, confirmed once seen in enough scans and forgotten when they were not
// (spurious returns, noise off the structure). The confirmed obstacles, as conservative
// ellipsoids, are what the executive should treat as its known obstacles.
//
// For a consumer: replace the whole sensed set by Obstacles() whenever an update says
// obstacles_changed. Names ("sensed-<id>") are stable per track; a refit changes the shape under
// the same name, a merge keeps the lower id and drops the other, and confirmed obstacles are
// never forgotten (static obstacles; a moving one leaves its trail).
#pragma once

#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "insp/geometry/ellipsoid.h"
#include "insp/geometry/mesh.h"
#include "insp/geometry/mvee.h"
#include "insp/geometry/range_scan.h"
#include "insp/perception/structure_filter.h"

namespace insp::perception {

struct ObstacleMapOptions {
  StructureFilterOptions structure;
  double voxel_size_m = 0.1;  // edge of the downsampling voxels
  /// Voxels closer than this (centre to centre, m) belong to one obstacle. Above the ring
  /// spacing of a 16-beam LiDAR on an obstacle (2°: 0.87 m at 25 m), so that one obstacle's
  /// rings join; a gap narrower than 1 m is no passage for a 0.75 m drone anyway.
  double cluster_tolerance_m = 1.0;
  /// A voxel is kept when its neighbourhood holds at least min_neighbour_returns returns of the
  /// scan (radius outlier removal): a spurious return is alone, a surface return has neighbours
  /// along its scan line. The neighbourhood is the 27 cells around it of a grid whose cell is
  /// the voxel, doubled until it is at least r · support_angle_rad across (r: the range from the
  /// scan origin), since the beams spread with the range (0.56° between a 160-pixel, 90° depth
  /// camera's pixels: 0.2 m at 20 m).
  int min_neighbour_returns = 3;
  double support_angle_rad = 1.0 * M_PI / 180.0;
  /// A voxel of the scan is kept only when at least this fraction of the scan's beams that
  /// enter it stop in it or within inflation_m() beyond it (the others go on and return
  /// further): a surface stops most beams that enter its voxel, a pole 1 cm thick in a 10 cm
  /// voxel about a tenth of them; a spurious return (dust, multipath) is one beam of the
  /// hundreds that pass through a voxel close to the sensor. This is what keeps the returns
  /// close to the sensor — where the beams are dense and a hovering drone's spurious returns
  /// land in the same few voxels scan after scan — from adding up to an obstacle around the
  /// drone. 0 turns the test off.
  double min_hit_ratio = 0.05;
  /// A cluster whose returns all lie closer to the sensor than this starts no obstacle (it
  /// still grows one it touches): spurious returns are densest around the sensor, most of all
  /// where its beams reach the sky and return nothing to see through, and an obstacle is first
  /// seen from further away (the drone flies no faster than it can stop within the sensor's
  /// range). 0 turns the rule off.
  double min_new_track_range_m = 1.0;
  int min_cluster_points = 5;  // returns one scan must have of a new obstacle
  int confirm_scans = 2;       // scans an obstacle must be seen in before it is reported
  /// …and voxels of it hit in at least two scans: a surface is hit again where it is, spurious
  /// returns (which follow the sensor) land somewhere else every time.
  int confirm_voxels = 3;
  int forget_after_scans = 10;  // an unconfirmed obstacle unseen this long is dropped
  /// Free-space carving: an unconfirmed obstacle's voxel that a later scan's beams passed
  /// through (the returns in its direction bin and the 8 around it all lie beyond it by more
  /// than inflation_m()) is removed. Bins are free_space_bin_rad square in azimuth and
  /// elevation. Uses RangeScan::origin.
  bool carve_free_space = true;
  double free_space_bin_rad = 1.0 * M_PI / 180.0;
  double range_noise_sigma_m = 0.02;  // the sensor's σ
  double noise_sigmas = 3.0;          // inflation covers this many σ
  double min_radius_m = 0.15;         // see ObstacleFitOptions
  geometry::MveeOptions mvee{.tolerance = 1e-2, .max_iterations = 10000};

  bool IsValid(std::string* why) const;
  /// The margin around the MVEE of the voxel centres: half a voxel diagonal (a return is at
  /// most that far from its voxel's centre) plus noise_sigmas · σ.
  double inflation_m() const;
};

/// One tracked obstacle.
struct SensedObstacle {
  int id = 0;
  bool confirmed = false;
  int scans_seen = 0;     // scans with at least min_cluster_points returns of it
  int64_t last_seen = 0;  // the update (1, 2, …) it was last seen in
  int voxels = 0;
  int revision = 0;               // increments at every refit
  geometry::Ellipsoid core;       // encloses every voxel centre (named "sensed-<id>")
  geometry::Ellipsoid ellipsoid;  // core inflated by inflation_m(): the obstacle to avoid
};

/// How one update went (counts of this scan).
struct ScanUpdate {
  int points = 0;          // returns in the scan
  int ground = 0;          // dropped as ground
  int structure = 0;       // dropped as structure
  int voxels = 0;          // occupied voxels of the remaining returns
  int isolated = 0;        // of them, dropped by min_neighbour_returns
  int seen_through = 0;    // of them, dropped by min_hit_ratio
  int clusters = 0;        // clusters of those voxels
  int noise_clusters = 0;  // too small or too close to start an obstacle, touching none
  int carved = 0;          // voxels of unconfirmed obstacles seen through (free space)
  int created = 0, merged = 0, refitted = 0, confirmed = 0, forgotten = 0;
  /// The confirmed obstacle set differs from before this update (re-plan).
  bool obstacles_changed = false;
};

class ObstacleMap {
 public:
  /// `structure` and `ground_z` are the known world (copied). Throws std::invalid_argument for
  /// invalid options (the message names the field).
  ObstacleMap(const geometry::TriangleMesh& structure, double ground_z,
              const ObstacleMapOptions& options = {});
  ~ObstacleMap();
  ObstacleMap(ObstacleMap&&) noexcept;
  ObstacleMap& operator=(ObstacleMap&&) noexcept;

  const ObstacleMapOptions& options() const;
  const StructureFilter& structure_filter() const;

  /// Adds one scan (a dropped scan is simply not reported). Throws std::invalid_argument for a
  /// non-finite point, naming its index. Not thread-safe: one map per mission.
  ScanUpdate Update(const geometry::RangeScan& scan);

  /// The confirmed obstacles' inflated ellipsoids, by id (stable names "sensed-<id>": a refit
  /// keeps the name and changes the shape).
  std::vector<geometry::Ellipsoid> Obstacles() const;
  /// Every tracked obstacle, confirmed or not, by id.
  std::vector<SensedObstacle> Tracks() const;
  int64_t updates() const;

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace insp::perception
