// The load program: N concurrent simulated cube missions (p2p, paced at 20 Hz) against one
// inspectord run as its own process on a free loopback port, once per solver_hosts setting
// (compared in the same run). Each mission is a real ZeroMQ DEALER client with its own
// simulator. Writes JSON:
//   build/bin/insp-bench-service --json FILE [--missions 1,4,16,32] [--seconds 20]
//       [--solver-hosts 0,2] [--max-missions 16] [--health 2000] [--flat-out]
//       [--take-off-spacing S] [--stagger S] [--trace FILE.csv]
// Rows: {"what": "health", median/p99 ms}; {"what": "missions", solver_hosts, missions,
// admitted / refused (RESOURCE_EXHAUSTED past max_missions, with the reason), per-mission
// step rate (Hz) min/median, Step latency median/p90/p99/max ms, photo steps' p99, the
// first 2 s' p99 and after, the p99 while all N fly at once (all_flying_*), the MPC solve's
// median/p99, what a slow solve costs (fallback and budget-hit steps, collisions, photos,
// the lowest coverage), server and solver host CPU ms per flight Step, server + solver host RSS
// idle/peak (MB), "sustains_20hz"}. All missions are started at the same instant; flying the same
// plan, they would make the same manoeuvres at the same instants. inspectord spaces their take-offs
// by take_off_spacing_s (--take-off-spacing, default as deployed; 0 = all at once, the worst case):
// the Steps of a mission held for its slot are not counted as flight Steps (latency, rate of
// flight), take_off_wait_max_s says how long the last one waited. --stagger starts the missions
// themselves that far apart, as a fleet launched one drone after another.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <fstream>
#include <iostream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "bench_util.h"
#include "insp/geometry/world.h"
#include "insp/mission/simulator.h"
#include "insp/v1/health.pb.h"
#include "insp/v1/mission.pb.h"
#include "insp/v1/world.pb.h"
#include "inspectord_process.h"
#include "rpc_client.h"

namespace {

using Clock = std::chrono::steady_clock;
namespace v1 = insp::v1;

using insp::bench::Percentile;

const Clock::time_point kEpoch = Clock::now();  // the trace's time origin

double Ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

struct MissionStats {
  std::vector<double> latency_ms, overhead_ms;
  std::vector<double> photo_ms, first_ms;   // Steps that report a photo; the first Step
  std::string refused;                      // Start's RESOURCE_EXHAUSTED, if it was
  std::vector<double> start_ms, steady_ms;  // Steps of the first warmup_s, and after
  std::vector<double> solve_ms;             // the MPC solve of each Step (StepReply)
  // What a cheaper solve must not cost: commands from a fallback (no usable solve this
  // period), collisions in the simulator, photos taken, coverage of M_gp at the end.
  int fallbacks = 0, budget_hits = 0, collisions = 0, photos = 0;
  double coverage_gp_pct = 0.0;
  double held_s = 0.0;  // held at home for its take-off slot
  // Each Step: when it was sent (s since the program started), latency and solve ms, photo.
  std::vector<std::array<double, 4>> trace;
  double rate_hz = 0.0;
};

// One cube mission for `seconds` of simulated time (or to its end), paced at the control
// period of wall-clock time (or, unpaced, as fast as the server answers); the rate is steps
// per wall-clock second.
// The first seconds of a mission: its first (cold) solves and path plans, all missions' at
// once when they start together.
constexpr double warmup_s = 2.0;

MissionStats Fly(const std::string& endpoint, double seconds, bool paced, double phase,
                 double delay_s, const std::shared_ptr<const insp::geometry::World>& truth) {
  std::this_thread::sleep_for(std::chrono::duration<double>(delay_s));  // its take-off time
  insp::client::RpcClient rpc(endpoint, 30.0, 0);
  v1::StartRequest start;
  start.set_method(v1::P2P);
  v1::StartReply started;
  MissionStats s;
  try {
    rpc.Call("/insp.v1.Mission/Start", start, &started, 120.0);
  } catch (const insp::client::RpcFailure& e) {
    if (e.code() != v1::RESOURCE_EXHAUSTED) throw;
    s.refused = e.what();  // past capacity: said so at once
    return s;
  }
  rpc.set_session(started.session());
  insp::mpc::State x0 = insp::mpc::State::Zero();
  x0 << started.home().x(), started.home().y(), started.home().z(), 0, 0, 0;
  insp::mission::Simulator sim(truth, x0, {});
  insp::geometry::CoverageOptions coverage;
  coverage.camera = insp::geometry::CameraModel::kFrustum;
  std::optional<insp::geometry::Photo> photo;
  // Drones are not phase-locked: this one's control period starts `phase` of a period late.
  const auto t0 = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                     std::chrono::duration<double>(phase * started.period_s()));
  int steps = 0;
  double held_s = 0.0;               // waiting for its take-off slot
  Clock::time_point flew_from = t0;  // its first Step after take-off
  while (sim.time() - held_s < seconds) {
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
    const bool reports_photo = photo.has_value();
    if (photo) {
      for (int t : photo->triangles) step.mutable_photo()->add_triangles(t);
      photo.reset();
    }
    v1::StepReply reply;
    const auto a = Clock::now();
    rpc.Call("/insp.v1.Mission/Step", step, &reply);
    const double ms = Ms(Clock::now() - a);
    ++steps;
    if (reply.take_off_in_s() > 0.0) {
      // Held at home for its take-off slot (take_off_spacing_s): a hover, no solve. Not a
      // Step of the flight: counted apart, the flight's seconds start after it.
      held_s += started.period_s();
      sim.Command(insp::mpc::Input(reply.thrust_n(), reply.roll(), reply.pitch()), 0.0);
      sim.Advance(started.period_s());
      continue;
    }
    if (s.latency_ms.empty()) flew_from = a;
    s.latency_ms.push_back(ms);
    s.overhead_ms.push_back(ms - 1e3 * reply.solve_time_s());
    s.solve_ms.push_back(1e3 * reply.solve_time_s());
    s.trace.push_back({std::chrono::duration<double>(a - kEpoch).count(), ms,
                       1e3 * reply.solve_time_s(), reports_photo ? 1.0 : 0.0});
    if (reports_photo) s.photo_ms.push_back(ms);
    (sim.time() - held_s < warmup_s ? s.start_ms : s.steady_ms).push_back(ms);
    if (s.latency_ms.size() == 1) s.first_ms.push_back(ms);
    const std::string& status = reply.solve_status();
    if (status.find("shifted previous plan") != std::string::npos ||
        status.find(": braking") != std::string::npos)
      ++s.fallbacks;
    if (status.rfind("time budget hit", 0) == 0) ++s.budget_hits;
    if (reply.take_photo()) ++s.photos;
    s.coverage_gp_pct = reply.coverage_gp_pct();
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
  // The flight's rate: its Steps after take-off over the time since.
  s.rate_hz = static_cast<double>(s.latency_ms.size()) /
              std::chrono::duration<double>(Clock::now() - flew_from).count();
  s.collisions = sim.collisions();
  s.held_s = held_s;
  v1::StopReply stopped;
  rpc.Call("/insp.v1.Mission/Stop", v1::StopRequest{}, &stopped);
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  std::string out;
  std::vector<int> missions = {1, 4, 16, 32};
  double seconds = 20.0;
  int health_calls = 2000;
  bool flat_out = false;
  std::vector<int> solver_hosts = {0, 2};
  int max_missions = 16, workers = 8;
  bool locked = false;
  std::string inspectord_binary;
  CLI::App app{"inspectord round-trip latency and throughput over loopback (JSON)"};
  app.add_option("--json", out, "write the results to this file");
  app.add_option("--missions", missions, "concurrent missions")
      ->delimiter(',')
      ->capture_default_str();
  app.add_option("--seconds", seconds, "simulated seconds per mission")->capture_default_str();
  app.add_option("--health", health_calls, "Health calls")->capture_default_str();
  app.add_flag("--flat-out", flat_out, "missions step as fast as answered instead of at 20 Hz");
  app.add_option("--solver-hosts", solver_hosts,
                 "inspectord's solver_hosts, one run each (0: solves in the server process)")
      ->delimiter(',')
      ->capture_default_str();
  app.add_option("--max-missions", max_missions, "inspectord's max_missions")
      ->capture_default_str();
  app.add_option("--workers", workers, "inspectord's workers")->capture_default_str();
  app.add_flag("--phase-locked", locked,
               "every mission steps at the same instant (by default their periods are spread)");
  double take_off_spacing_s = 0.25;
  app.add_option("--take-off-spacing", take_off_spacing_s,
                 "inspectord's take_off_spacing_s (0: missions started together take off at once)")
      ->check(CLI::Range(0.0, 10.0))
      ->capture_default_str();
  double stagger_s = 0.0;
  app.add_option("--stagger", stagger_s,
                 "seconds between the missions' starts (0: all start at once and, flying the "
                 "same plan, do the same manoeuvres at the same instants)")
      ->check(CLI::Range(0.0, 60.0))
      ->capture_default_str();
  std::string trace_file;
  app.add_option("--trace", trace_file,
                 "write every Step of the flights (solver_hosts, missions, mission, wall_s, "
                 "latency_ms, solve_ms, photo; not those held for take-off) to this CSV file");
  app.add_option("--inspectord", inspectord_binary, "the server (default: next to this program)");
  CLI11_PARSE(app, argc, argv);
  const std::string binary =
      inspectord_binary.empty() ? insp::bench::InspectordNextToThisProgram() : inspectord_binary;
  nlohmann::json rows = nlohmann::json::array();
  const auto truth = std::make_shared<insp::geometry::World>(insp::geometry::LoadWorld("cube"));
  std::ofstream trace;
  if (!trace_file.empty()) {
    trace.open(trace_file);
    if (!trace) throw std::runtime_error("cannot write " + trace_file);
    trace << "solver_hosts,missions,mission,wall_s,latency_ms,solve_ms,photo\n";
  }
  for (int hosts : solver_hosts) {
    std::ostringstream config;
    config << "endpoint: tcp://127.0.0.1:*\nworkers: " << workers << "\nheartbeat_ms: 0\n"
           << "max_sessions_per_client: 64\nsolver_hosts: " << hosts
           << "\nmax_missions: " << max_missions << "\ntake_off_spacing_s: " << take_off_spacing_s
           << "\n";
    insp::bench::Inspectord server(binary, config.str());
    const std::string endpoint = server.endpoint();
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
                      {"solver_hosts", hosts},
                      {"calls", health_calls},
                      {"median_ms", Percentile(ms, 0.5)},
                      {"p99_ms", Percentile(ms, 0.99)},
                      {"max_ms", *std::max_element(ms.begin(), ms.end())}});
      std::cout << rows.back().dump() << std::endl;
      insp::client::LoadScene(rpc, "cube");
    }
    double children = 0.0;
    const double idle_kb = server.Memory("VmRSS", &children) + children;
    for (int n : missions) {
      std::vector<MissionStats> stats(static_cast<size_t>(n));
      std::vector<std::thread> pilots;
      double peak_kb = 0.0;
      double hosts_cpu0 = 0.0;
      const double server_cpu0 = server.CpuSeconds(&hosts_cpu0);
      std::atomic<bool> flying{true};
      std::thread memory([&] {  // the server's and its hosts' RSS while the missions fly
        while (flying) {
          double kids = 0.0;
          peak_kb = std::max(peak_kb, server.Memory("VmRSS", &kids) + kids);
          std::this_thread::sleep_for(std::chrono::milliseconds(200));
        }
      });
      for (int i = 0; i < n; ++i)
        pilots.emplace_back([&, i] {
          const double phase = locked ? 0.0 : static_cast<double>(i) / n;
          stats[static_cast<size_t>(i)] =
              Fly(endpoint, seconds, !flat_out, phase, i * stagger_s, truth);
        });
      for (std::thread& t : pilots) t.join();
      flying = false;
      memory.join();
      std::vector<double> latency, overhead, rates, photo, first, start, steady, solve;
      int refused = 0, fallbacks = 0, budget_hits = 0, collisions = 0, photos = 0;
      double held_max = 0.0;
      std::vector<double> coverage;
      std::string reason;
      for (size_t i = 0; i < stats.size() && trace; ++i)
        for (const auto& [wall_s, ms, solve_ms, photo_step] : stats[i].trace)
          trace << hosts << ',' << n << ',' << i << ',' << wall_s << ',' << ms << ',' << solve_ms
                << ',' << photo_step << '\n';
      for (const MissionStats& s : stats) {
        if (!s.refused.empty()) {
          ++refused;
          reason = s.refused;
          continue;
        }
        latency.insert(latency.end(), s.latency_ms.begin(), s.latency_ms.end());
        overhead.insert(overhead.end(), s.overhead_ms.begin(), s.overhead_ms.end());
        photo.insert(photo.end(), s.photo_ms.begin(), s.photo_ms.end());
        first.insert(first.end(), s.first_ms.begin(), s.first_ms.end());
        start.insert(start.end(), s.start_ms.begin(), s.start_ms.end());
        steady.insert(steady.end(), s.steady_ms.begin(), s.steady_ms.end());
        solve.insert(solve.end(), s.solve_ms.begin(), s.solve_ms.end());
        fallbacks += s.fallbacks, budget_hits += s.budget_hits, collisions += s.collisions;
        photos += s.photos;
        held_max = std::max(held_max, s.held_s);
        coverage.push_back(s.coverage_gp_pct);
        rates.push_back(s.rate_hz);
      }
      // The Steps sent while every admitted mission was flying (between the last first Step
      // and the first last Step): the load of all N at once, without take-offs and landings
      // outside it.
      double all_from = 0.0, all_to = 1e300;
      for (const MissionStats& s : stats) {
        if (s.trace.empty()) continue;
        all_from = std::max(all_from, s.trace.front()[0]);
        all_to = std::min(all_to, s.trace.back()[0]);
      }
      if (all_to < all_from) all_to = all_from;  // never all at once (or no Step): none
      std::vector<double> all_flying;
      for (const MissionStats& s : stats)
        for (const auto& step : s.trace)
          if (step[0] >= all_from && step[0] <= all_to) all_flying.push_back(step[1]);
      double hosts_cpu1 = 0.0;
      const double server_cpu1 = server.CpuSeconds(&hosts_cpu1);
      const double flight_steps = std::max<double>(1.0, static_cast<double>(latency.size()));
      const double min_rate = rates.empty() ? 0.0 : *std::min_element(rates.begin(), rates.end());
      const double p99 = Percentile(latency, 0.99);
      rows.push_back(
          {{"what", "missions"},
           {"solver_hosts", hosts},
           {"missions", n},
           {"admitted", n - refused},
           {"refused", refused},
           {"refusal", reason},
           {"paced_20hz", !flat_out},
           {"phase_locked", locked},
           {"stagger_s", stagger_s},
           {"take_off_spacing_s", take_off_spacing_s},
           {"take_off_wait_max_s", held_max},
           {"workers", workers},
           {"steps", latency.size()},
           {"min_rate_hz", min_rate},
           {"median_rate_hz", Percentile(rates, 0.5)},
           {"step_latency_median_ms", Percentile(latency, 0.5)},
           {"step_latency_p90_ms", Percentile(latency, 0.9)},
           {"step_latency_p99_ms", p99},
           {"step_latency_max_ms",
            latency.empty() ? 0.0 : *std::max_element(latency.begin(), latency.end())},
           {"photo_step_p99_ms", Percentile(photo, 0.99)},
           {"start_p99_ms", Percentile(start, 0.99)},  // the first 2 s
           {"steady_median_ms", Percentile(steady, 0.5)},
           {"steady_p99_ms", Percentile(steady, 0.99)},
           {"all_flying_s", std::max(0.0, all_to - all_from)},
           {"all_flying_steps", all_flying.size()},
           {"all_flying_p99_ms", Percentile(all_flying, 0.99)},
           {"first_step_max_ms",
            first.empty() ? 0.0 : *std::max_element(first.begin(), first.end())},
           {"solve_median_ms", Percentile(solve, 0.5)},
           {"solve_p99_ms", Percentile(solve, 0.99)},
           {"fallback_steps", fallbacks},
           {"budget_hit_steps", budget_hits},
           {"collisions", collisions},
           {"photos_per_mission", rates.empty() ? 0.0 : double(photos) / rates.size()},
           {"coverage_gp_pct_min",
            coverage.empty() ? 0.0 : *std::min_element(coverage.begin(), coverage.end())},
           {"step_overhead_median_ms", Percentile(overhead, 0.5)},
           {"step_overhead_p99_ms", Percentile(overhead, 0.99)},
           // CPU per flight Step: the server's process, and its solver hosts'.
           {"server_cpu_ms_per_step", 1e3 * (server_cpu1 - server_cpu0) / flight_steps},
           {"hosts_cpu_ms_per_step", 1e3 * (hosts_cpu1 - hosts_cpu0) / flight_steps},
           {"server_rss_idle_mb", idle_kb / 1024.0},
           {"server_rss_peak_mb", peak_kb / 1024.0},
           {"sustains_20hz", !rates.empty() && min_rate >= 19.5 && p99 <= 50.0}});
      std::cout << rows.back().dump() << std::endl;
    }
  }
  if (!out.empty()) std::ofstream(out) << rows.dump(2) << "\n";
  return 0;
}
