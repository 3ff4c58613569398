// Per-iteration MPC solve time, closed loop, on-line method (information cost of a patch of
// the aircraft's faces, terminal stage), for triangle counts × obstacle counts. Writes JSON:
//   build/bin/insp-bench-mpc --json FILE [--triangles 1,16,32,186,1000,5000] [--obstacles 0,1,8]
//                            [--horizon 20] [--steps 60]
// Each configuration: the drone starts 5 m out from the patch, every solve warm-started
// from the previous one while the drone moves (exact dynamics), the budget at 45 ms.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "insp/geometry/scenes.h"
#include "insp/mpc/controller.h"

namespace {

double Percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())))];
}

}  // namespace

int main(int argc, char** argv) {
  std::string out;
  std::vector<int> triangles = {1, 16, 32, 186, 1000, 5000}, obstacles = {0, 1, 8};
  int horizon = 20, steps = 60;
  CLI::App app{"Per-iteration MPC solve time, closed loop, on-line method (JSON)"};
  app.add_option("--json", out, "write the results to this file");
  app.add_option("--triangles", triangles, "triangle counts")
      ->delimiter(',')
      ->capture_default_str();
  app.add_option("--obstacles", obstacles, "obstacle counts")
      ->delimiter(',')
      ->capture_default_str();
  app.add_option("--horizon", horizon, "MPC horizon (stages)")->capture_default_str();
  app.add_option("--steps", steps, "closed-loop steps per configuration")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  using insp::geometry::Vec3;
  const insp::geometry::World world = insp::geometry::MakeBuiltinScene("aircraft");
  const auto& mesh = *world.mesh;
  // The patch: the triangles nearest a seed on the upper fuselage side, by centroid distance.
  int seed = 0;
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    const auto& tri = mesh.triangle(t);
    if (tri.normal.y() > 0.7 && std::abs(tri.centroid.x()) < 3.0 && tri.centroid.z() > 4.0) {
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
    for (int i = 0; i < std::min<int>(n_tri, static_cast<int>(order.size())); ++i) {
      patch.push_back(mesh.triangle(order[static_cast<size_t>(i)]));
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
      c.SetInformation(std::make_shared<insp::mpc::InformationCost>(patch, obs, o.params));
      insp::mpc::State x = insp::mpc::State::Zero();
      x.head<3>() = centre + 5.0 * normal;
      for (const auto& e : obs) {
        if (e.Inflated(o.params.drone_radius).Level(x.head<3>()) < 1.2)
          x.head<3>() += Vec3(0, 0, 2.5);
      }
      std::vector<double> ms;
      double iterations = 0.0;
      int fallbacks = 0;
      for (int k = 0; k < steps; ++k) {
        insp::mpc::MpcSummary s;
        const insp::mpc::Input in = c.Solve(x, &s);
        ms.push_back(1e3 * s.solve_time_s);
        iterations += s.iterations;
        fallbacks += s.fallback ? 1 : 0;
        x = insp::mpc::Step(x, in, o.yaw, o.params.h, o.params.mass, o.params.gravity);
      }
      const nlohmann::json row = {{"triangles", static_cast<int>(patch.size())},
                                  {"obstacles", n_obs},
                                  {"horizon", horizon},
                                  {"steps", steps},
                                  {"median_ms", Percentile(ms, 0.5)},
                                  {"p90_ms", Percentile(ms, 0.9)},
                                  {"p99_ms", Percentile(ms, 0.99)},
                                  {"max_ms", *std::max_element(ms.begin(), ms.end())},
                                  {"mean_iterations", iterations / steps},
                                  {"fallbacks", fallbacks}};
      std::cout << row.dump() << std::endl;
      rows.push_back(row);
    }
  }
  if (!out.empty()) std::ofstream(out) << rows.dump(2) << "\n";
  return 0;
}
