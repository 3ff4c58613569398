// Query times of the geometry core on a built-in scene (default: aircraft). Writes JSON:
//   build/bin/insp-bench-geometry [--scene aircraft] [--json FILE] [--queries N]
// Each figure is the median (and p90) over repeated batches of N random queries, in µs per
// query, single thread; the machine is shared and noisy, so compare runs made together.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <fstream>
#include <functional>
#include <iostream>
#include <nlohmann/json.hpp>
#include <random>

#include "insp/geometry/coverage.h"
#include "insp/geometry/scenes.h"

namespace {

using insp::geometry::Vec3;
using Clock = std::chrono::steady_clock;

struct Stats {
  double median_us, p90_us, min_us;
};

// Runs `batch` (which performs n queries) `repeats` times; per-query times.
Stats Measure(int n, int repeats, const std::function<double()>& batch, double* sink) {
  std::vector<double> per_query;
  for (int r = 0; r < repeats; ++r) {
    const auto start = Clock::now();
    *sink += batch();
    per_query.push_back(std::chrono::duration<double, std::micro>(Clock::now() - start).count() /
                        n);
  }
  std::sort(per_query.begin(), per_query.end());
  return {per_query[per_query.size() / 2], per_query[per_query.size() * 9 / 10], per_query.front()};
}

}  // namespace

int main(int argc, char** argv) {
  std::string scene = "aircraft", out;
  int n = 2000, repeats = 15;
  CLI::App app{"Query times of the geometry core on a built-in scene (JSON)"};
  app.add_option("--scene", scene, "built-in scene")->capture_default_str();
  app.add_option("--json", out, "write the results to this file");
  app.add_option("--queries", n, "queries per batch")
      ->capture_default_str()
      ->check(CLI::Range(10, 10000000));
  CLI11_PARSE(app, argc, argv);
  const auto t0 = Clock::now();
  const insp::geometry::World world = insp::geometry::MakeBuiltinScene(scene);
  const double build_s = std::chrono::duration<double>(Clock::now() - t0).count();
  const auto& index = *world.index;

  // Query points: uniform in the workspace, outside the structure (the drone's free space).
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> ux(world.workspace.min.x(), world.workspace.max.x()),
      uy(world.workspace.min.y(), world.workspace.max.y()),
      uz(world.workspace.min.z(), world.workspace.max.z());
  std::vector<Vec3> points, targets;
  while (static_cast<int>(points.size()) < n) {
    const Vec3 p(ux(rng), uy(rng), uz(rng));
    if (index.SignedDistance(p) > 0.5) points.push_back(p);
  }
  for (int i = 0; i < n; ++i)
    targets.push_back(
        world.mesh->triangle(static_cast<int>(rng() % world.mesh->num_triangles())).centroid);

  double sink = 0.0;
  nlohmann::json results = nlohmann::json::object();
  auto record = [&](const std::string& name, const Stats& s) {
    results[name] = {{"median_us", s.median_us}, {"p90_us", s.p90_us}, {"min_us", s.min_us}};
    std::cout << name << ": median " << s.median_us << " us, p90 " << s.p90_us << " us\n";
  };
  record("ray_first_hit", Measure(
                              n, repeats,
                              [&] {
                                double s = 0;
                                for (int i = 0; i < n; ++i) {
                                  const auto hit =
                                      index.FirstHit(points[i], targets[i] - points[i]);
                                  s += hit ? hit->distance : 0.0;
                                }
                                return s;
                              },
                              &sink));
  record("segment_clear", Measure(
                              n, repeats,
                              [&] {
                                double s = 0;
                                for (int i = 0; i < n; ++i)
                                  s += index.SegmentClear(points[i], points[(i + 1) % n]) ? 1 : 0;
                                return s;
                              },
                              &sink));
  record("closest_point", Measure(
                              n, repeats,
                              [&] {
                                double s = 0;
                                for (int i = 0; i < n; ++i) s += index.Closest(points[i]).distance;
                                return s;
                              },
                              &sink));
  record("signed_distance", Measure(
                                n, repeats,
                                [&] {
                                  double s = 0;
                                  for (int i = 0; i < n; ++i) s += index.SignedDistance(points[i]);
                                  return s;
                                },
                                &sink));
  record("sphere_clearance", Measure(
                                 n, repeats,
                                 [&] {
                                   double s = 0;
                                   for (int i = 0; i < n; ++i)
                                     s += index.SphereClearance(points[i], 0.375);
                                   return s;
                                 },
                                 &sink));
  const int swept = std::max(10, n / 10);
  record("swept_sphere_clear_5m",
         Measure(
             swept, repeats,
             [&] {
               double s = 0;
               for (int i = 0; i < swept; ++i) {
                 const Vec3 dir = (points[(i + 7) % n] - points[i]).normalized();
                 s += index.SweptSphereClear(points[i], points[i] + 5.0 * dir, 0.375) ? 1 : 0;
               }
               return s;
             },
             &sink));
  const int photos = 20;
  insp::geometry::CoverageOptions coverage;
  record("photo_wide",
         Measure(
             photos, 5,
             [&] {
               double s = 0;
               for (int i = 0; i < photos; ++i) {
                 insp::geometry::CameraPose pose;
                 pose.position = points[i];
                 s += insp::geometry::TakePhoto(index, world.obstacles, pose, coverage).area_m2;
               }
               return s;
             },
             &sink));

  nlohmann::json doc = {{"scene", scene},           {"triangles", world.mesh->num_triangles()},
                        {"scene_build_s", build_s}, {"queries_per_batch", n},
                        {"batches", repeats},       {"results", results},
                        {"checksum", sink}};
  std::cout << "scene " << scene << ": " << world.mesh->num_triangles() << " triangles, built in "
            << build_s << " s\n";
  if (!out.empty()) {
    std::ofstream(out) << doc.dump(2) << "\n";
    std::cout << "wrote " << out << "\n";
  }
  return 0;
}
