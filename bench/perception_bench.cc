// Perception time per range scan, and the simulated sensor's raycast time, on a built-in scene
// (default: aircraft-clutter). Writes JSON:
//   build/bin/insp-bench-perception [--scene aircraft-clutter] [--json FILE] [--scans N]
//       [--sensor lidar|camera] [--sigma 0.02] [--dropped 0] [--channels 16] [--azimuth-steps 1800]
//       [--stand-off 6] [--hover-scans 1] [--min-hit-ratio 0.05]
// The drone flies a loop around the structure (--stand-off m beyond its box, 3 m up, --scans
// poses; at each it hovers for --hover-scans scans, as it does at a viewpoint: the spurious
// returns of a sensor that stays put must not add up to an obstacle); each scan is raycast
// (RangeSensor::Scan) and given to one ObstacleMap (ObstacleMap::Update), both timed separately,
// single thread. Figures are medians (and p90, max) over the scans in ms; the machine is shared and
// noisy, so compare runs made together. The quality fields say what the map made of it: fitted
// obstacles, those containing no true obstacle return (false), and, over the true obstacles that
// were fitted, the fraction of their surface points seen (those perception can tell from the ground
// and the structure) that the fitted ellipsoids contain; true obstacles seen but not fitted (e.g.
// glimpsed in one scan) are counted apart.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "insp/geometry/range_sensor.h"
#include "insp/geometry/scenes.h"
#include "insp/perception/obstacle_map.h"

namespace {

using insp::geometry::Vec3;
using Clock = std::chrono::steady_clock;
using Source = insp::geometry::ReturnTruth::Source;

double Ms(Clock::time_point since) {
  return std::chrono::duration<double, std::milli>(Clock::now() - since).count();
}

nlohmann::json Summary(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return {{"median", v[v.size() / 2]}, {"p90", v[v.size() * 9 / 10]}, {"max", v.back()}};
}

}  // namespace

int main(int argc, char** argv) {
  std::string scene = "aircraft-clutter", out, kind = "lidar";
  int scans = 80, channels = 16, azimuth_steps = 1800, hover_scans = 1;
  double sigma = 0.02, dropped = 0.0, stand_off = 6.0, min_hit_ratio = 0.05;
  CLI::App app{"Perception and range-sensor time per scan on a built-in scene (JSON)"};
  app.add_option("--scene", scene, "built-in scene")->capture_default_str();
  app.add_option("--json", out, "write the results to this file");
  app.add_option("--scans", scans, "scans along the loop")
      ->capture_default_str()
      ->check(CLI::Range(5, 100000));
  app.add_option("--sensor", kind, "lidar, or camera (160 × 120 depth camera looking ahead)")
      ->capture_default_str()
      ->check(CLI::IsMember({"lidar", "camera"}));
  app.add_option("--sigma", sigma, "range noise σ (m), the sensor's and the map's")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--dropped", dropped, "fraction of scans lost")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 0.9));
  app.add_option("--channels", channels, "LiDAR beams in elevation")
      ->capture_default_str()
      ->check(CLI::Range(1, 512));
  app.add_option("--azimuth-steps", azimuth_steps, "LiDAR beams per turn")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  app.add_option("--stand-off", stand_off, "distance of the loop beyond the structure's box (m)")
      ->capture_default_str()
      ->check(CLI::Range(0.5, 100.0));
  app.add_option("--hover-scans", hover_scans, "scans taken at each pose of the loop")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  app.add_option("--min-hit-ratio", min_hit_ratio,
                 "the map's ObstacleMapOptions::min_hit_ratio (0: voxels seen through are kept)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  CLI11_PARSE(app, argc, argv);

  auto t = Clock::now();
  const auto world =
      std::make_shared<const insp::geometry::World>(insp::geometry::MakeBuiltinScene(scene));
  const double scene_s = Ms(t) / 1e3;

  insp::geometry::RangeSensorOptions so;  // σ = 2 cm, 1 % spurious, 30 m
  if (kind == "camera") so.kind = insp::geometry::RangeSensorKind::kDepthCamera;
  so.range_noise_sigma_m = sigma;
  so.dropped_scan_fraction = dropped;
  so.lidar.channels = channels;
  so.lidar.azimuth_steps = azimuth_steps;
  // A VLP-16 at 10 Hz (0.2° azimuth steps) with its fan widened down to −25°, as if tilted to
  // see the ground ahead: about 16k returns a scan around the aircraft, the 15k-point
  // scan (±15° gives 11k).
  so.lidar.min_elevation = -25.0 * M_PI / 180.0;
  so.lidar.max_elevation = 15.0 * M_PI / 180.0;
  const insp::geometry::RangeSensor sensor(world, so);

  t = Clock::now();
  insp::perception::ObstacleMapOptions mo;
  mo.range_noise_sigma_m = sigma;
  mo.min_hit_ratio = min_hit_ratio;
  insp::perception::ObstacleMap map(*world->mesh, world->ground_z, mo);
  const double map_build_s = Ms(t) / 1e3;

  const insp::geometry::Box box = world->mesh->bounding_box();
  const Vec3 centre = box.Centre(), half = 0.5 * box.Size();
  std::vector<double> sensor_ms, perception_ms, filter_ms, points;
  std::vector<Vec3> obstacle_points;  // true surface points of the obstacles, all scans
  std::vector<int> obstacle_of;       // whose
  double sink = 0.0;
  int64_t seen_through = 0, isolated = 0;  // voxels dropped, all scans
  for (int n = 0; n < scans * hover_scans; ++n) {
    const int k = n / hover_scans;
    const double a = 2.0 * M_PI * k / scans;
    insp::geometry::SensorPose pose;
    pose.position = Vec3(centre.x() + (half.x() + stand_off) * std::cos(a),
                         centre.y() + (half.y() + stand_off) * std::sin(a), world->ground_z + 3.0);
    pose.rotation = insp::geometry::RotationFromRollPitchYaw(0.0, 0.0, a + M_PI / 2);
    t = Clock::now();
    const insp::geometry::SimulatedScan scan = sensor.Scan(pose, n, 0.1 * n);
    sensor_ms.push_back(Ms(t));
    if (scan.dropped) continue;
    points.push_back(static_cast<double>(scan.scan.points.size()));
    for (size_t i = 0; i < scan.truth.size(); ++i) {
      const Vec3& p = scan.truth[i].true_point;
      // What perception can tell from the ground and the structure at all.
      if (scan.truth[i].source == Source::kObstacle &&
          map.structure_filter().Classify(p) ==
              insp::perception::StructureFilter::Label::kUnknown) {
        obstacle_points.push_back(p);
        obstacle_of.push_back(scan.truth[i].obstacle);
      }
    }
    t = Clock::now();
    for (const Vec3& p : scan.scan.points)
      sink += static_cast<double>(map.structure_filter().Classify(p));
    filter_ms.push_back(Ms(t));
    t = Clock::now();
    const insp::perception::ScanUpdate u = map.Update(scan.scan);
    perception_ms.push_back(Ms(t));
    sink += u.voxels;
    seen_through += u.seen_through;
    isolated += u.isolated;
  }

  const auto fitted = map.Obstacles();
  int false_obstacles = 0;
  nlohmann::json false_list = nlohmann::json::array();  // where they are, and how big
  for (const auto& e : fitted) {
    bool real = false;
    for (const Vec3& p : obstacle_points) real = real || e.Level(p) <= 1.0;
    false_obstacles += real ? 0 : 1;
    if (!real)
      false_list.push_back({{"name", e.name},
                            {"centre", {e.centre.x(), e.centre.y(), e.centre.z()}},
                            {"radii", {e.radii.x(), e.radii.y(), e.radii.z()}}});
  }
  // Per true obstacle — the ellipsoids, then the solids, as ReturnTruth numbers them: its points
  // seen, and how many the fitted ellipsoids contain.
  const std::vector<insp::geometry::Ellipsoid> truth_obstacles =
      insp::geometry::ObstaclesAsEllipsoids(*world);
  const size_t nq = truth_obstacles.size();
  std::vector<size_t> seen(nq, 0), contained(nq, 0);
  for (size_t i = 0; i < obstacle_points.size(); ++i) {
    bool in = false;
    for (const auto& e : fitted) in = in || e.Level(obstacle_points[i]) <= 1.0;
    ++seen[static_cast<size_t>(obstacle_of[i])];
    contained[static_cast<size_t>(obstacle_of[i])] += in ? 1 : 0;
  }
  // The measure: over the obstacles that were fitted (some of their points inside a
  // fitted ellipsoid), the fraction of their seen points inside; the others are missed.
  size_t fitted_seen = 0, fitted_in = 0, missed = 0, missed_points = 0;
  nlohmann::json per_obstacle = nlohmann::json::array();
  for (size_t q = 0; q < nq; ++q) {
    per_obstacle.push_back({{"name", truth_obstacles[q].name},
                            {"points_seen", seen[q]},
                            {"points_contained", contained[q]}});
    if (seen[q] == 0) continue;
    if (contained[q] > 0) {
      fitted_seen += seen[q];
      fitted_in += contained[q];
    } else {
      ++missed;
      missed_points += seen[q];
    }
  }
  const double contained_fraction =
      fitted_seen == 0 ? 1.0 : static_cast<double>(fitted_in) / static_cast<double>(fitted_seen);

  nlohmann::json doc = {{"scene", scene},
                        {"triangles", world->mesh->num_triangles()},
                        {"true_obstacles", nq},
                        {"scene_build_s", scene_s},
                        {"map_build_s", map_build_s},
                        {"structure_filter_cells", map.structure_filter().cells()},
                        {"sensor",
                         {{"channels", channels},
                          {"azimuth_steps", azimuth_steps},
                          {"beams", sensor.beam_directions().size()},
                          {"range_noise_sigma_m", so.range_noise_sigma_m},
                          {"spurious_fraction", so.spurious_fraction},
                          {"dropped_scan_fraction", so.dropped_scan_fraction}}},
                        {"scans_perceived", perception_ms.size()},
                        {"poses", scans},
                        {"hover_scans", hover_scans},
                        {"min_hit_ratio", min_hit_ratio},
                        {"stand_off_m", stand_off},
                        {"points_per_scan", Summary(points)},
                        {"sensor_raycast_ms", Summary(sensor_ms)},
                        {"structure_filter_ms", Summary(filter_ms)},
                        {"perception_ms", Summary(perception_ms)},
                        {"threads", 1},
                        {"obstacles_fitted", fitted.size()},
                        {"voxels_isolated", isolated},
                        {"voxels_seen_through", seen_through},
                        {"false_obstacles", false_obstacles},
                        {"false_obstacle_shapes", false_list},
                        {"obstacle_points_seen", obstacle_points.size()},
                        {"obstacle_points_contained_fraction", contained_fraction},
                        {"obstacles_missed", missed},
                        {"obstacle_points_missed", missed_points},
                        {"per_obstacle", per_obstacle},
                        {"checksum", sink}};
  std::cout << doc.dump(2) << "\n";
  if (!out.empty()) {
    std::ofstream(out) << doc.dump(2) << "\n";
    std::cout << "wrote " << out << "\n";
  }
  return 0;
}
