// Round-trip latency and throughput of inspectord over loopback (the server runs in this
// process on a free port; the clients are real ZeroMQ DEALER clients, each mission with its
// own simulator). Writes JSON:
//   build/bin/insp-bench-service --json FILE [--missions 1,4,16] [--seconds 20] [--health 2000]
//                                [--flat-out]
// Rows: {"what": "health", median/p99 ms}, {"what": "step_overhead", RTT minus solve time},
// {"what": "missions", "missions": N, per-mission step rate (Hz) min/median, Step latency
// median/p99 ms, "sustains_20hz"}.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <fstream>
#include <iostream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "bench_util.h"
#include "insp/geometry/world.h"
#include "insp/mission/simulator.h"
#include "insp/service/server.h"
#include "insp/v1/health.pb.h"
#include "insp/v1/mission.pb.h"
#include "insp/v1/world.pb.h"
#include "rpc_client.h"

namespace {

using Clock = std::chrono::steady_clock;
namespace v1 = insp::v1;

using insp::bench::Percentile;

double Ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

struct MissionStats {
  std::vector<double> latency_ms, overhead_ms;
  double rate_hz = 0.0;
};

// One cube mission for `seconds` of simulated time (or to its end), paced at the control
// period of wall-clock time (or, unpaced, as fast as the server answers); the rate is steps
// per wall-clock second.
MissionStats Fly(const std::string& endpoint, double seconds, bool paced,
                 const std::shared_ptr<const insp::geometry::World>& truth) {
  insp::client::RpcClient rpc(endpoint, 30.0, 0);
  v1::StartRequest start;
  start.set_method(v1::P2P);
  v1::StartReply started;
  rpc.Call("/insp.v1.Mission/Start", start, &started, 120.0);
  rpc.set_session(started.session());
  insp::mpc::State x0 = insp::mpc::State::Zero();
  x0 << started.home().x(), started.home().y(), started.home().z(), 0, 0, 0;
  insp::mission::Simulator sim(truth, x0, {});
  insp::geometry::CoverageOptions coverage;
  coverage.camera = insp::geometry::CameraModel::kFrustum;
  MissionStats s;
  std::optional<insp::geometry::Photo> photo;
  const auto t0 = Clock::now();
  int steps = 0;
  while (sim.time() < seconds) {
    // Paced: one Step per period of wall-clock time, as a drone at 20 Hz sends them.
    if (paced) {
      std::this_thread::sleep_until(t0 +
                                    std::chrono::duration_cast<Clock::duration>(
                                        std::chrono::duration<double>(steps * started.period_s())));
    }
    v1::StepRequest step;
    step.set_time_s(sim.time());
    auto* p = step.mutable_state()->mutable_position();
    p->set_x(sim.state()[0]), p->set_y(sim.state()[1]), p->set_z(sim.state()[2]);
    auto* v = step.mutable_state()->mutable_velocity();
    v->set_x(sim.state()[3]), v->set_y(sim.state()[4]), v->set_z(sim.state()[5]);
    if (photo) {
      for (int t : photo->triangles) step.mutable_photo()->add_triangles(t);
      photo.reset();
    }
    v1::StepReply reply;
    const auto a = Clock::now();
    rpc.Call("/insp.v1.Mission/Step", step, &reply);
    const double ms = Ms(Clock::now() - a);
    s.latency_ms.push_back(ms);
    s.overhead_ms.push_back(ms - 1e3 * reply.solve_time_s());
    ++steps;
    if (reply.done()) break;
    if (reply.take_photo()) {
      insp::geometry::CameraPose pose;
      pose.position << reply.photo().position().x(), reply.photo().position().y(),
          reply.photo().position().z();
      pose.yaw = reply.photo().yaw();
      pose.pitch = reply.photo().pitch();
      photo = sim.TakePhoto(pose, coverage);
    }
    sim.Command(insp::mpc::Input(reply.thrust_n(), reply.roll(), reply.pitch()),
                reply.solve_time_s());
    sim.Advance(started.period_s());
  }
  s.rate_hz = steps / std::chrono::duration<double>(Clock::now() - t0).count();
  v1::StopReply stopped;
  rpc.Call("/insp.v1.Mission/Stop", v1::StopRequest{}, &stopped);
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  std::string out;
  std::vector<int> missions = {1, 4, 16};
  double seconds = 20.0;
  int health_calls = 2000;
  bool flat_out = false;
  CLI::App app{"inspectord round-trip latency and throughput over loopback (JSON)"};
  app.add_option("--json", out, "write the results to this file");
  app.add_option("--missions", missions, "concurrent missions")
      ->delimiter(',')
      ->capture_default_str();
  app.add_option("--seconds", seconds, "simulated seconds per mission")->capture_default_str();
  app.add_option("--health", health_calls, "Health calls")->capture_default_str();
  app.add_flag("--flat-out", flat_out, "missions step as fast as answered instead of at 20 Hz");
  CLI11_PARSE(app, argc, argv);
  insp::service::ServerConfig config;
  config.endpoint = "tcp://127.0.0.1:*";
  config.workers = 4;
  config.max_sessions_per_client = 64;  // every mission of the bench comes from one address
  insp::service::Server server(config);
  std::atomic<bool> stop{false};
  std::thread serving([&] { server.Serve(stop); });
  const std::string endpoint = server.endpoint();
  nlohmann::json rows = nlohmann::json::array();
  {
    insp::client::RpcClient rpc(endpoint, 10.0, 0);
    std::vector<double> ms;
    for (int i = 0; i < health_calls; ++i) {
      v1::HealthCheckReply h;
      const auto a = Clock::now();
      rpc.Call("/insp.v1.Health/Check", v1::HealthCheckRequest{}, &h);
      ms.push_back(Ms(Clock::now() - a));
    }
    rows.push_back({{"what", "health"},
                    {"calls", health_calls},
                    {"median_ms", Percentile(ms, 0.5)},
                    {"p99_ms", Percentile(ms, 0.99)},
                    {"max_ms", *std::max_element(ms.begin(), ms.end())}});
    std::cout << rows.back().dump() << std::endl;
    insp::client::LoadScene(rpc, "cube");
  }
  const auto truth = std::make_shared<insp::geometry::World>(insp::geometry::LoadWorld("cube"));
  for (int n : missions) {
    std::vector<MissionStats> stats(static_cast<size_t>(n));
    std::vector<std::thread> pilots;
    for (int i = 0; i < n; ++i)
      pilots.emplace_back(
          [&, i] { stats[static_cast<size_t>(i)] = Fly(endpoint, seconds, !flat_out, truth); });
    for (std::thread& t : pilots) t.join();
    std::vector<double> latency, overhead, rates;
    for (const MissionStats& s : stats) {
      latency.insert(latency.end(), s.latency_ms.begin(), s.latency_ms.end());
      overhead.insert(overhead.end(), s.overhead_ms.begin(), s.overhead_ms.end());
      rates.push_back(s.rate_hz);
    }
    const double min_rate = *std::min_element(rates.begin(), rates.end());
    const double p99 = Percentile(latency, 0.99);
    rows.push_back({{"what", "missions"},
                    {"missions", n},
                    {"paced_20hz", !flat_out},
                    {"steps", latency.size()},
                    {"min_rate_hz", min_rate},
                    {"median_rate_hz", Percentile(rates, 0.5)},
                    {"step_latency_median_ms", Percentile(latency, 0.5)},
                    {"step_latency_p99_ms", p99},
                    {"step_overhead_median_ms", Percentile(overhead, 0.5)},
                    {"step_overhead_p99_ms", Percentile(overhead, 0.99)},
                    {"sustains_20hz", min_rate >= 20.0 && p99 <= 50.0}});
    std::cout << rows.back().dump() << std::endl;
  }
  stop = true;
  serving.join();
  if (!out.empty()) std::ofstream(out) << rows.dump(2) << "\n";
  return 0;
}
