// Global planner figures per scene: planning time, candidates, viewpoints, tour length,
// coverage. Writes JSON:
//   build/bin/insp-bench-planner [--json FILE] [--scenes cube,aircraft-tail,aircraft] [--cell 1.0]
// Each row has the wall time per planner stage (stage_s, from the progress callback).
// Scene "statue": a 37 m statue-like scan (statue_scan.h: ~17k points 0.24 m apart, σ 1 cm,
// written as PCD and loaded as a point cloud, the surface reconstructed) with a 55° × 75°
// camera at 3–8 m, pitch −70°…85° (FC-Planner's Christ the Redeemer setting).
// Scale rows: "aircraft-10k" (the aircraft clustered to ~10k triangles) and "aircraft-xN" (each
// triangle cut into N = k², subdivided.h: x4 ≈ 126k, x9 ≈ 283k, x36 ≈ 1.13M);
// bench/planner_scale.sh runs them one process each (peak_rss_mb is then the scene's) into one
// JSON.
#include <sys/resource.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "insp/geometry/scenes.h"
#include "insp/geometry/simplify.h"
#include "insp/geometry/world.h"
#include "insp/planner/planner.h"
#include "statue_scan.h"
#include "subdivided.h"

namespace {

double PeakRssMb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.0;  // KiB on Linux
}

}  // namespace

int main(int argc, char** argv) {
  std::string out, scenes = "cube,cube-clutter,aircraft-tail,aircraft", samplings = "surface,grid";
  insp::planner::PlannerOptions options;
  CLI::App app{"Global planner figures per scene (JSON)"};
  app.add_option("--json", out, "write the results to this file");
  app.add_option("--scenes", scenes, "comma-separated built-in scenes")->capture_default_str();
  app.add_option("--cell", options.cell, "candidate grid spacing (m)")->capture_default_str();
  app.add_option("--candidates", samplings,
                 "comma-separated candidate samplings to compare in the same run: surface, grid")
      ->capture_default_str();
  double statue_spacing = 0.24, statue_noise = 0.01;
  app.add_option("--statue-spacing", statue_spacing, "the statue scan's point spacing (m)")
      ->capture_default_str();
  app.add_option("--statue-noise", statue_noise, "the statue scan's noise σ (m)")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  std::vector<insp::planner::CandidateSampling> variants;
  std::stringstream sampling_list(samplings);
  for (std::string v; std::getline(sampling_list, v, ',');) {
    if (v == "surface") {
      variants.push_back(insp::planner::CandidateSampling::kSurface);
    } else if (v == "grid") {
      variants.push_back(insp::planner::CandidateSampling::kGrid);
    } else {
      std::cerr << "--candidates: unknown sampling '" << v << "' (surface, grid)\n";
      return 2;
    }
  }
  nlohmann::json rows = nlohmann::json::array();
  std::stringstream list(scenes);
  for (std::string name; std::getline(list, name, ',');) {
    insp::planner::PlannerOptions scene_options = options;
    double load_s = 0.0;
    insp::geometry::World world;
    if (name == "statue") {
      const std::string pcd = "/tmp/insp-bench-statue.pcd";
      insp::bench::WriteStatueScan(pcd, statue_spacing, statue_noise);
      const auto t0 = std::chrono::steady_clock::now();
      world = insp::geometry::LoadWorld(pcd);
      load_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      scene_options.camera.vertical_fov = 55.0 * M_PI / 180.0;
      scene_options.camera.aspect = std::tan(37.5 * M_PI / 180.0) / std::tan(27.5 * M_PI / 180.0);
      scene_options.camera.far = 12.0;
      scene_options.d_min = 3.0;
      scene_options.d_max = 8.0;
      scene_options.pitch_min = -70.0 * M_PI / 180.0;
      scene_options.pitch_max = 85.0 * M_PI / 180.0;
    } else if (name == "aircraft-10k") {
      // The aircraft clustered to about 10,000 triangles (the scale rows' small end).
      const auto t0 = std::chrono::steady_clock::now();
      const insp::geometry::World base = insp::geometry::MakeBuiltinScene("aircraft");
      world = insp::geometry::MakeWorld(
          name, insp::geometry::SimplifyByClustering(*base.mesh, 10000).mesh, base.mesh_report,
          base.obstacles, base.ground_z, base.workspace, 0.0);
      load_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    } else if (name.rfind("aircraft-x", 0) == 0) {
      // The aircraft with each triangle cut into k² (N = k²: aircraft-x9 ≈ 283k triangles).
      const int n = std::atoi(name.c_str() + 10);
      const int k = static_cast<int>(std::lround(std::sqrt(n)));
      if (k < 1 || k * k != n || k > 16) {
        std::cerr << "scene " << name << ": aircraft-xN needs N a square of 1 … 16\n";
        return 2;
      }
      const auto t0 = std::chrono::steady_clock::now();
      const insp::geometry::World base = insp::geometry::MakeBuiltinScene("aircraft");
      world =
          insp::geometry::MakeWorld(name, insp::bench::Subdivided(*base.mesh, k), base.mesh_report,
                                    base.obstacles, base.ground_z, base.workspace, 0.0);
      load_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    } else {
      const auto t0 = std::chrono::steady_clock::now();
      world = insp::geometry::MakeBuiltinScene(name);
      load_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
    for (const insp::planner::CandidateSampling sampling : variants) {
      insp::planner::PlannerOptions run = scene_options;
      run.sampling = sampling;
      // Wall time per stage, from the progress callback's stage changes.
      std::map<std::string, double> stage_s;
      std::string stage;
      auto since = std::chrono::steady_clock::now();
      const auto progress = [&](const std::string& now_in, double) {
        if (now_in == stage) return;
        const auto now = std::chrono::steady_clock::now();
        if (!stage.empty()) stage_s[stage] += std::chrono::duration<double>(now - since).count();
        stage = now_in;
        since = now;
      };
      const insp::planner::Plan p = insp::planner::PlanInspection(world, run, progress);
      if (!stage.empty())
        stage_s[stage] +=
            std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
      int detours = 0;
      for (const auto& e : p.edges) detours += e.detour ? 1 : 0;
      const nlohmann::json row = {
          {"scene", name},
          {"triangles", world.mesh->num_triangles()},
          {"load_s", load_s},
          {"candidates_from",
           sampling == insp::planner::CandidateSampling::kSurface ? "surface" : "grid"},
          {"cell_m", run.cell},
          {"planning_time_s", p.planning_time_s},
          {"stage_s", stage_s},
          {"candidates", p.candidates},
          {"candidate_views", p.candidate_views},
          {"viewpoints", p.viewpoints.size()},
          {"tour_length_m", p.tour_length_m},
          {"detours", detours},
          {"coverage_mesh_pct", p.coverage_mesh_pct},
          {"cloud_points_seen_pct", p.cloud_points_seen_pct},
          {"scoring_triangles", p.scoring_triangles},
          {"scoring_coverage_pct", p.scoring_coverage_pct},
          {"unobservable_triangles", p.unobservable.size()},
          {"all_edges_collision_free", p.all_edges_collision_free},
          // The process's peak resident set so far (run one scene per process to read it as
          // that scene's).
          {"peak_rss_mb", PeakRssMb()}};
      std::cout << row.dump() << "\n";
      rows.push_back(row);
    }
  }
  if (!out.empty()) std::ofstream(out) << rows.dump(2) << "\n";
  return 0;
}
