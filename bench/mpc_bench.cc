// Per-iteration MPC solve time, closed loop, on-line method (information cost of a patch of
// the aircraft's faces, terminal stage), for triangle counts × obstacle counts. Writes JSON:
//   build/bin/insp-bench-mpc --json FILE [--plot FILE.png] [--triangles 1,16,32,186,1000,5000]
//                            [--obstacles 0,1,8] [--horizon 20] [--steps 60]
//                            [--scene aircraft|cube-edge]
// --plot draws the box plot (like the thesis' Fig. 7-4) with clients/report/plot_mpc_bench.py
// under /usr/bin/python3 (python3-matplotlib).
// --scene cube-edge: the patch is on the thesis cube's +y face next to its +x+y edge and the
// drone starts beyond that edge, 0.99 m from it, so it rounds the edge within the mesh
// potential's reach (where an edge or a vertex is the nearest feature); the triangle counts are
// capped at the face's 32.
// Each configuration (aircraft): the drone starts 5 m out from the patch at rest; the first solve
// is cold (from hover, its own budget) and reported apart; every later solve is warm-started from
// the previous one while the drone moves (exact dynamics), the budget at 45 ms; the statistics are
// over those warm solves.
#include <spawn.h>
#include <sys/wait.h>
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "bench_util.h"
#include "insp/geometry/scenes.h"
#include "insp/mpc/controller.h"

namespace {

// Runs argv (no shell) and returns its exit status, -1 when it could not start.
int Run(std::vector<std::string> args) {
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid;
  if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0) return -1;
  int status = 0;
  if (waitpid(pid, &status, 0) < 0) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

using insp::bench::Percentile;

}  // namespace

int main(int argc, char** argv) {
  std::string out;
  std::vector<int> triangles = {1, 16, 32, 186, 1000, 5000}, obstacles = {0, 1, 8};
  int horizon = 20, steps = 60;
  CLI::App app{"Per-iteration MPC solve time, closed loop, on-line method (JSON)"};
  std::string plot;
  app.add_option("--json", out, "write the results to this file");
  app.add_option("--plot", plot, "draw a box plot of the solve times to this PNG (needs --json)");
  app.add_option("--triangles", triangles, "triangle counts")
      ->delimiter(',')
      ->capture_default_str();
  app.add_option("--obstacles", obstacles, "obstacle counts")
      ->delimiter(',')
      ->capture_default_str();
  app.add_option("--horizon", horizon, "MPC horizon (stages)")->capture_default_str();
  app.add_option("--steps", steps, "closed-loop steps per configuration")->capture_default_str();
  std::string scene = "aircraft";
  app.add_option("--scene", scene, "aircraft or cube-edge (see the file's header)")
      ->check(CLI::IsMember({"aircraft", "cube-edge"}))
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  if (!plot.empty() && out.empty()) {
    std::cerr << "--plot needs --json (the plot is drawn from that file)\n";
    return 2;
  }
  if (steps < 2) {
    std::cerr << "--steps must be >= 2 (the first, cold solve is reported on its own)\n";
    return 2;
  }
  using insp::geometry::Vec3;
  const bool cube_edge = scene == "cube-edge";
  const insp::geometry::World world =
      insp::geometry::MakeBuiltinScene(cube_edge ? "cube" : "aircraft");
  const auto& mesh = *world.mesh;
  // The patch: the triangles nearest a seed by centroid distance; the seed on the upper
  // fuselage side, or the +y face's triangle nearest the middle of the cube's +x+y edge.
  int seed = 0;
  double seed_gap = insp::geometry::kInfinity;
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    const auto& tri = mesh.triangle(t);
    if (cube_edge) {
      const double gap = (tri.centroid - Vec3(2.5, 2.5, 2.5)).norm();
      if (tri.normal.y() > 0.99 && gap < seed_gap) seed = t, seed_gap = gap;
    } else if (tri.normal.y() > 0.7 && std::abs(tri.centroid.x()) < 3.0 && tri.centroid.z() > 4.0) {
      seed = t;
      break;
    }
  }
  const Vec3 centre = mesh.triangle(seed).centroid, normal = mesh.triangle(seed).normal;
  std::vector<int> order(static_cast<size_t>(mesh.num_triangles()));
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return (mesh.triangle(a).centroid - centre).squaredNorm() <
           (mesh.triangle(b).centroid - centre).squaredNorm();
  });
  nlohmann::json rows = nlohmann::json::array();
  for (int n_tri : triangles) {
    std::vector<insp::geometry::Triangle> patch;
    for (int i = 0; i < static_cast<int>(order.size()) && static_cast<int>(patch.size()) < n_tri;
         ++i) {
      const auto& tri = mesh.triangle(order[static_cast<size_t>(i)]);
      if (!cube_edge || tri.normal.y() > 0.99) patch.push_back(tri);
    }
    for (int n_obs : obstacles) {
      // Obstacles in the free space in front of the patch, seeded, clear of the mesh.
      std::mt19937 rng(100 + n_obs);
      std::uniform_real_distribution<double> u(-1.0, 1.0);
      std::vector<insp::geometry::Ellipsoid> obs;
      while (static_cast<int>(obs.size()) < n_obs) {
        insp::geometry::Ellipsoid e;
        e.centre =
            centre + normal * (2.0 + 3.0 * std::abs(u(rng))) + Vec3(4 * u(rng), 0.0, 3 * u(rng));
        e.radii = Vec3(0.3 + 0.2 * std::abs(u(rng)), 0.3 + 0.2 * std::abs(u(rng)),
                       0.5 + 0.5 * std::abs(u(rng)));
        if (world.index->SignedDistance(e.centre) > e.radii.maxCoeff() + 0.5) obs.push_back(e);
      }
      insp::mpc::MpcOptions o;
      o.horizon = horizon;
      o.workspace = world.workspace;
      insp::mpc::MpcController c(o, world.index, obs);
      const auto information = std::make_shared<insp::mpc::InformationCost>(patch, obs, o.params);
      c.SetInformation(information);
      insp::mpc::State x = insp::mpc::State::Zero();
      x.head<3>() = cube_edge ? Vec3(3.2, 3.2, 2.5) : Vec3(centre + 5.0 * normal);
      for (const auto& e : obs) {
        if (e.Inflated(o.params.drone_radius).Level(x.head<3>()) < 1.2)
          x.head<3>() += Vec3(0, 0, 2.5);
      }
      // The information cost alone at points around the start (value + derivatives, value).
      std::vector<double> eval_us, value_us;
      double sink = 0.0;
      for (int r = 0; r < 200; ++r) {
        const Vec3 p = x.head<3>() + Vec3(0.01 * r, -0.005 * r, 0.002 * r);
        auto t0 = std::chrono::steady_clock::now();
        sink += information->Evaluate(p).value;
        auto t1 = std::chrono::steady_clock::now();
        sink += information->Value(p);
        auto t2 = std::chrono::steady_clock::now();
        eval_us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
        value_us.push_back(std::chrono::duration<double, std::micro>(t2 - t1).count());
      }
      if (!std::isfinite(sink)) return 1;
      std::vector<double> ms;
      std::vector<int> its;
      double iterations = 0.0;
      int fallbacks = 0;
      double first_ms = 0.0;
      int first_iterations = 0;
      // How close the flown path comes to the mesh, and on how many steps an edge or a vertex
      // is the nearest feature within the potential's reach (where ∇²d ≠ 0 enters the Hessian).
      double min_mesh_m = insp::geometry::kInfinity;
      int edge_or_vertex_steps = 0;
      for (int k = 0; k < steps; ++k) {
        insp::mpc::MpcSummary s;
        const insp::mpc::Input in = c.Solve(x, &s);
        fallbacks += s.fallback ? 1 : 0;
        if (k == 0) {  // cold: from hover, no previous iterate (reported on its own)
          first_ms = 1e3 * s.solve_time_s;
          first_iterations = s.iterations;
        } else {
          ms.push_back(1e3 * s.solve_time_s);
          its.push_back(s.iterations);
          iterations += s.iterations;
        }
        x = insp::mpc::Step(x, in, o.yaw, o.params.h, o.params.mass, o.params.gravity);
        const insp::geometry::ClosestPoint near = world.index->Closest(x.head<3>());
        min_mesh_m = std::min(min_mesh_m, near.distance);
        edge_or_vertex_steps += near.distance < o.params.activation + o.params.drone_radius &&
                                near.feature != insp::geometry::ClosestFeature::kFace;
      }
      const nlohmann::json row = {{"scene", scene},
                                  {"triangles", static_cast<int>(patch.size())},
                                  {"obstacles", n_obs},
                                  {"horizon", horizon},
                                  {"steps", steps},
                                  {"median_ms", Percentile(ms, 0.5)},
                                  {"p90_ms", Percentile(ms, 0.9)},
                                  {"p99_ms", Percentile(ms, 0.99)},
                                  {"max_ms", *std::max_element(ms.begin(), ms.end())},
                                  {"mean_iterations", iterations / (steps - 1)},
                                  {"fallbacks", fallbacks},
                                  {"min_mesh_distance_m", min_mesh_m},
                                  {"edge_or_vertex_nearest_steps", edge_or_vertex_steps},
                                  {"first_solve_ms", first_ms},
                                  {"first_solve_iterations", first_iterations},
                                  {"information_eval_us", Percentile(eval_us, 0.5)},
                                  {"information_value_us", Percentile(value_us, 0.5)},
                                  {"solve_ms", ms},
                                  {"iterations", its}};
      std::cout << row.dump() << std::endl;
      rows.push_back(row);
    }
  }
  if (!out.empty()) {
    std::ofstream file(out);
    file << rows.dump(2) << "\n";
    if (!file) {
      std::cerr << "cannot write " << out << "\n";
      return 1;
    }
  }
  if (!plot.empty()) {
    const int rc = Run({"/usr/bin/python3", INSP_REPORT_DIR "/plot_mpc_bench.py", out, plot});
    if (rc != 0) {
      std::cerr << "plotting failed (exit " << rc << "); is python3-matplotlib installed?\n";
      return 1;
    }
    std::cout << "plot: " << plot << std::endl;
  }
  return 0;
}
