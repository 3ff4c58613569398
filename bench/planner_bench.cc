// Global planner figures per scene: planning time, candidates, viewpoints, tour length,
// coverage. Writes JSON:
//   build/bin/insp-bench-planner [--json FILE] [--scenes cube,aircraft-tail,aircraft] [--cell 1.0]
// Each row has the wall time per planner stage (stage_s, from the progress callback).
#include <CLI/CLI.hpp>
#include <chrono>
#include <fstream>
#include <map>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "insp/geometry/scenes.h"
#include "insp/planner/planner.h"

int main(int argc, char** argv) {
  std::string out, scenes = "cube,cube-clutter,aircraft-tail,aircraft",
                   samplings = "surface,grid";
  insp::planner::PlannerOptions options;
  CLI::App app{"Global planner figures per scene (JSON)"};
  app.add_option("--json", out, "write the results to this file");
  app.add_option("--scenes", scenes, "comma-separated built-in scenes")->capture_default_str();
  app.add_option("--cell", options.cell, "candidate grid spacing (m)")->capture_default_str();
  app.add_option("--candidates", samplings,
                 "comma-separated candidate samplings to compare in the same run: surface, grid")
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
    const insp::geometry::World world = insp::geometry::MakeBuiltinScene(name);
    for (const insp::planner::CandidateSampling sampling : variants) {
    options.sampling = sampling;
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
    const insp::planner::Plan p = insp::planner::PlanInspection(world, options, progress);
    if (!stage.empty())
      stage_s[stage] +=
          std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
    int detours = 0;
    for (const auto& e : p.edges) detours += e.detour ? 1 : 0;
    const nlohmann::json row = {{"scene", name},
                                {"triangles", world.mesh->num_triangles()},
                                {"candidates_from",
                                 sampling == insp::planner::CandidateSampling::kSurface
                                     ? "surface"
                                     : "grid"},
                                {"cell_m", options.cell},
                                {"planning_time_s", p.planning_time_s},
                                {"stage_s", stage_s},
                                {"candidates", p.candidates},
                                {"candidate_views", p.candidate_views},
                                {"viewpoints", p.viewpoints.size()},
                                {"tour_length_m", p.tour_length_m},
                                {"detours", detours},
                                {"coverage_mesh_pct", p.coverage_mesh_pct},
                                {"unobservable_triangles", p.unobservable.size()},
                                {"all_edges_collision_free", p.all_edges_collision_free}};
    std::cout << row.dump() << "\n";
    rows.push_back(row);
    }
  }
  if (!out.empty()) std::ofstream(out) << rows.dump(2) << "\n";
  return 0;
}
