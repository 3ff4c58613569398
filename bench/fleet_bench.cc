// The fleet planner on a scene's plan for k drones (issue 17). Writes JSON:
//   build/bin/insp-bench-fleet [--scene aircraft] [--plan PLAN.json] [--drones 1,2,4]
//                              [--battery-min 20] [--reserve 0.2] [--json FILE]
// Per k: the fleet's estimated duration (the longest drone, flight model of FleetOptions),
// against T₁/k with T₁ the one-drone duration from the first pad; sorties, the fullest sortie's
// battery use, and the time PlanFleet took (median of --repeats runs). `--plan` reuses a plan
// written by `insp plan SCENE --out` (planning the aircraft takes minutes).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "insp/geometry/world.h"
#include "insp/planner/export.h"
#include "insp/planner/fleet.h"
#include "insp/planner/planner.h"

int main(int argc, char** argv) {
  std::string scene = "aircraft", plan_file, out;
  std::vector<int> drones = {1, 2, 4};
  insp::planner::FleetOptions base;
  int repeats = 3;
  CLI::App app{"Fleet planning: duration against k and compute time (JSON)"};
  app.add_option("--scene", scene, "built-in scene, mesh or world file")->capture_default_str();
  app.add_option("--plan", plan_file, "the scene's plan (insp plan --out); default: plan it");
  app.add_option("--drones", drones, "fleet sizes")->delimiter(',')->capture_default_str();
  app.add_option("--battery-min", base.battery_min, "minutes a battery hovers")
      ->capture_default_str();
  app.add_option("--reserve", base.reserve, "battery fraction left unused")->capture_default_str();
  app.add_option("--repeats", repeats, "PlanFleet runs per k (median time)")
      ->capture_default_str()
      ->check(CLI::Range(1, 100));
  app.add_option("--json", out, "write the results to this file");
  CLI11_PARSE(app, argc, argv);

  const insp::geometry::World world = insp::geometry::LoadWorld(scene);
  insp::planner::Plan plan;
  if (plan_file.empty()) {
    plan = insp::planner::PlanInspection(world, insp::planner::PlannerOptions{});
  } else {
    std::ifstream in(plan_file);
    if (!in) {
      std::cerr << "cannot read " << plan_file << "\n";
      return 1;
    }
    std::stringstream text;
    text << in.rdbuf();
    plan = insp::planner::PlanFromJson(text.str());
  }
  nlohmann::json runs = nlohmann::json::array();
  double t1 = 0.0;
  for (const int k : drones) {
    insp::planner::FleetOptions o = base;
    o.drones = k;
    std::vector<double> seconds;
    insp::planner::FleetPlan fleet;
    for (int r = 0; r < repeats; ++r) {
      const auto start = std::chrono::steady_clock::now();
      fleet = insp::planner::PlanFleet(world, plan, o);
      seconds.push_back(
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    }
    std::sort(seconds.begin(), seconds.end());
    if (t1 == 0.0) t1 = fleet.single_duration_s;
    int sorties = 0;
    double fullest = 0.0;
    for (const auto& d : fleet.drones) {
      sorties += static_cast<int>(d.sorties.size());
      for (const auto& s : d.sorties) fullest = std::max(fullest, s.energy_fraction);
    }
    const double ratio = fleet.fleet_duration_s / (fleet.single_duration_s / k);
    runs.push_back({{"drones", k},
                    {"fleet_duration_s", fleet.fleet_duration_s},
                    {"single_duration_s", fleet.single_duration_s},
                    {"ratio_to_t1_over_k", ratio},
                    {"sorties", sorties},
                    {"fullest_sortie_energy", fullest},
                    {"plan_fleet_median_s", seconds[seconds.size() / 2]}});
    std::cout << scene << " k=" << k << ": fleet " << fleet.fleet_duration_s << " s, T1/k "
              << fleet.single_duration_s / k << " s, ratio " << ratio << ", " << sorties
              << " sorties, fullest " << fullest << ", PlanFleet " << seconds[seconds.size() / 2]
              << " s\n";
  }
  const nlohmann::json result = {{"scene", scene},
                                 {"viewpoints", plan.viewpoints.size()},
                                 {"battery_min", base.battery_min},
                                 {"reserve", base.reserve},
                                 {"speed_mps", base.speed},
                                 {"view_time_s", base.view_time_s},
                                 {"swap_time_s", base.swap_time_s},
                                 {"runs", runs}};
  if (!out.empty()) std::ofstream(out) << result.dump(2) << "\n";
  return 0;
}
