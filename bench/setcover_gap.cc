// Greedy set cover against the exact optimum (GLPK MIP) on the planner's real candidate
// views, per scene. Writes JSON:
//   build/bin/insp-bench-setcover [--json FILE] [--scenes cube,cube-clutter] [--cell 1.0]
//                                 [--time-limit 120]
// The ILP: min Σ x_v  s.t.  Σ_{v ∋ t} x_v ≥ 1 for every triangle some view sees, x binary.
#include <glpk.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "insp/geometry/scenes.h"
#include "insp/planner/planner.h"
#include "insp/planner/set_cover.h"

int main(int argc, char** argv) {
  std::string out, scenes = "cube,cube-clutter";
  insp::planner::PlannerOptions options;
  double time_limit_s = 120;
  CLI::App app{
      "Greedy set cover against the exact optimum (GLPK MIP) on the planner's candidate views"};
  app.add_option("--json", out, "write the results to this file");
  app.add_option("--scenes", scenes, "comma-separated built-in scenes")->capture_default_str();
  app.add_option("--cell", options.cell, "candidate grid spacing (m)")->capture_default_str();
  app.add_option("--time-limit", time_limit_s, "GLPK time limit per scene (s)")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  glp_term_out(GLP_OFF);
  nlohmann::json rows = nlohmann::json::array();
  std::stringstream list(scenes);
  for (std::string name; std::getline(list, name, ',');) {
    const insp::geometry::World world = insp::geometry::MakeBuiltinScene(name);
    const insp::planner::CandidateSet c = insp::planner::EvaluateCandidates(world, options);
    std::vector<std::vector<int>> sets;
    for (const auto& v : c.views) sets.push_back(v.support);
    const int n_tri = world.mesh->num_triangles();
    const std::vector<int> need(static_cast<size_t>(n_tri), 1);
    const auto plain = insp::planner::LazyGreedyCover(sets, need);
    const auto greedy = insp::planner::RemoveRedundant(sets, plain, need);

    std::vector<std::vector<int>> covering(static_cast<size_t>(n_tri));
    for (size_t s = 0; s < sets.size(); ++s) {
      for (int t : sets[s]) covering[static_cast<size_t>(t)].push_back(static_cast<int>(s) + 1);
    }
    glp_prob* lp = glp_create_prob();
    glp_set_obj_dir(lp, GLP_MIN);
    glp_add_cols(lp, static_cast<int>(sets.size()));
    for (int s = 1; s <= static_cast<int>(sets.size()); ++s) {
      glp_set_col_kind(lp, s, GLP_BV);
      glp_set_obj_coef(lp, s, 1.0);
    }
    std::vector<int> ia = {0}, ja = {0};
    std::vector<double> ar = {0.0};
    int row = 0;
    for (const auto& cov : covering) {
      if (cov.empty()) continue;
      glp_add_rows(lp, 1);
      ++row;
      glp_set_row_bnds(lp, row, GLP_LO, 1.0, 0.0);
      for (int s : cov) ia.push_back(row), ja.push_back(s), ar.push_back(1.0);
    }
    glp_load_matrix(lp, static_cast<int>(ia.size()) - 1, ia.data(), ja.data(), ar.data());
    glp_iocp params;
    glp_init_iocp(&params);
    params.presolve = GLP_ON;
    params.tm_lim = static_cast<int>(time_limit_s * 1000);
    const auto start = std::chrono::steady_clock::now();
    const int rc = glp_intopt(lp, &params);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const int status = glp_mip_status(lp);
    const double best = glp_mip_obj_val(lp);
    // The LP relaxation bound (from the root) proves how far the incumbent can be from optimal.
    glp_smcp lp_params;
    glp_init_smcp(&lp_params);
    lp_params.msg_lev = GLP_MSG_OFF;
    glp_simplex(lp, &lp_params);
    const double lp_bound = glp_get_obj_val(lp);
    glp_delete_prob(lp);
    const bool optimal = rc == 0 && status == GLP_OPT;
    const nlohmann::json r = {
        {"scene", name},
        {"candidate_views", sets.size()},
        {"elements", row},
        {"greedy_views", plain.size()},
        {"greedy_pruned_views", greedy.size()},
        {"ilp_views", best},
        {"ilp_optimal", optimal},
        {"lp_lower_bound", lp_bound},
        {"gap_pct", 100.0 * (static_cast<double>(greedy.size()) - best) / best},
        {"ilp_time_s", seconds}};
    std::cout << r.dump() << "\n";
    rows.push_back(r);
  }
  if (!out.empty()) std::ofstream(out) << rows.dump(2) << "\n";
  return 0;
}
