// What planning through inspectord costs over planning in process (issue 14): one scene planned
// with the same options (the same threads) `--repeats` times each way, alternating which goes
// first, against one inspectord run as its own process on a free loopback port. Writes JSON:
//   build/bin/insp-bench-plan-server [--json FILE] [--scene aircraft] [--repeats 5]
//       [--threads N] [--cell 1.0] [--inspectord PATH]
// One row per run ({"what": "run"}: both wall times, both planning_time_s and the CPU seconds
// the planning process used — this one, or the server's, from /proc — which a machine shared
// with other work disturbs less than wall times), then
// {"what": "summary"}: the medians; the overhead = the median over the runs of (server wall −
// in-process wall), and as % of the in-process wall time; split into planning (the reply's
// planning_time_s − the in-process one: the same planner in another process) and transport
// (what the server adds outside planning_time_s: (server wall − its planning_time_s) −
// (in-process wall − its planning_time_s) — the request and reply over ZeroMQ, the handler's
// world lookup and options, the plan JSON). What the plan JSON costs is also measured here on
// the same plan: writing it (the server's PlanToJson, inside the transport) and reading it back
// (a client's PlanFromJson, outside the server wall time).
#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <thread>

#include "bench_util.h"
#include "insp/geometry/world.h"
#include "insp/planner/export.h"
#include "insp/planner/planner.h"
#include "insp/v1/planner.pb.h"
#include "insp/v1/world.pb.h"
#include "insp/wire/planner_convert.h"
#include "inspectord_process.h"
#include "rpc_client.h"

namespace {

using Clock = std::chrono::steady_clock;
namespace v1 = insp::v1;
using insp::bench::Percentile;

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

double Median(const std::vector<double>& v) { return Percentile(v, 0.5); }

// CPU seconds (user + system) of this process so far, all its threads.
double ProcessCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

}  // namespace

int main(int argc, char** argv) {
  std::string out, scene = "aircraft", inspectord_binary;
  int repeats = 5;
  insp::planner::PlannerOptions options;
  options.threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  CLI::App app{"Planning through inspectord vs in process: the server's overhead (JSON)"};
  app.add_option("--json", out, "write the results to this file");
  app.add_option("--scene", scene, "built-in scene")->capture_default_str();
  app.add_option("--repeats", repeats, "plans each way (after one warm-up each)")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  app.add_option("--threads", options.threads, "planner threads, both ways")
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();
  app.add_option("--cell", options.cell, "candidate grid spacing (m)")->capture_default_str();
  app.add_option("--inspectord", inspectord_binary, "the server (default: next to this program)");
  CLI11_PARSE(app, argc, argv);
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument(why);

  // The world the server makes of a scene: its obstacles unknown to the planner.
  insp::geometry::World world = insp::geometry::LoadWorld(scene);
  world.obstacles.clear();

  insp::bench::Inspectord server(
      inspectord_binary.empty() ? insp::bench::InspectordNextToThisProgram() : inspectord_binary,
      "endpoint: tcp://127.0.0.1:*\nheartbeat_ms: 0\nsolver_hosts: 0\n");
  insp::client::RpcClient rpc(server.endpoint(), 3600.0, 0);
  v1::CreateWorldRequest create;
  create.mutable_scene()->set_scene(scene);
  v1::WorldInfo info;
  const auto created_at = Clock::now();
  rpc.Call("/insp.v1.World/Create", create, &info, 600.0);
  const double create_s = Seconds(Clock::now() - created_at);
  v1::PlanRequest request;
  request.set_world_id(info.world_id());
  insp::wire::ToProto(options, request.mutable_options());

  struct Run {
    double wall_s = 0.0, planning_s = 0.0;
    double cpu_s = 0.0;        // CPU seconds the planning process used (all its threads)
    insp::planner::Plan plan;  // in process
    v1::PlanReply reply;       // through the server
  };
  auto in_process = [&] {
    Run r;
    const double cpu = ProcessCpuSeconds();
    const auto a = Clock::now();
    r.plan = insp::planner::PlanInspection(world, options);
    r.wall_s = Seconds(Clock::now() - a);
    r.cpu_s = ProcessCpuSeconds() - cpu;
    r.planning_s = r.plan.planning_time_s;
    return r;
  };
  auto through_server = [&] {
    Run r;
    double hosts = 0.0;
    const double cpu = server.CpuSeconds(&hosts);
    const auto a = Clock::now();
    rpc.Call("/insp.v1.Planner/Plan", request, &r.reply, 3600.0);
    r.wall_s = Seconds(Clock::now() - a);
    r.cpu_s = server.CpuSeconds(&hosts) - cpu;
    r.planning_s = r.reply.planning_time_s();
    return r;
  };
  // Warm-up: first-touch page faults and lazy initialisation on both sides.
  in_process();
  through_server();

  nlohmann::json rows = nlohmann::json::array();
  std::vector<double> here_wall, here_planning, there_wall, there_planning, overhead, transport,
      planning_diff, here_outside, there_outside, here_cpu, there_cpu, to_json, from_json;
  size_t json_bytes = 0;
  bool same_plans = true;
  for (int i = 0; i < repeats; ++i) {
    Run here, there;
    if (i % 2 == 0) {
      here = in_process();
      there = through_server();
    } else {
      there = through_server();
      here = in_process();
    }
    // The plan JSON both ways on this plan: what the server's handler writes, and what a
    // client reads.
    auto a = Clock::now();
    const std::string json = insp::planner::PlanToJson(here.plan);
    to_json.push_back(Seconds(Clock::now() - a));
    a = Clock::now();
    const insp::planner::Plan read = insp::planner::PlanFromJson(there.reply.plan_json());
    from_json.push_back(Seconds(Clock::now() - a));
    json_bytes = there.reply.plan_json().size();
    const bool same = read.viewpoints.size() == here.plan.viewpoints.size() &&
                      std::abs(read.tour_length_m - here.plan.tour_length_m) < 1e-9;
    same_plans = same_plans && same;
    here_wall.push_back(here.wall_s);
    here_planning.push_back(here.planning_s);
    there_wall.push_back(there.wall_s);
    there_planning.push_back(there.planning_s);
    overhead.push_back(there.wall_s - here.wall_s);
    here_cpu.push_back(here.cpu_s);
    there_cpu.push_back(there.cpu_s);
    here_outside.push_back(here.wall_s - here.planning_s);
    there_outside.push_back(there.wall_s - there.planning_s);
    transport.push_back(there_outside.back() - here_outside.back());
    planning_diff.push_back(there.planning_s - here.planning_s);
    rows.push_back({{"what", "run"},
                    {"i", i},
                    {"first", i % 2 == 0 ? "in_process" : "server"},
                    {"in_process_wall_s", here.wall_s},
                    {"in_process_planning_s", here.planning_s},
                    {"server_wall_s", there.wall_s},
                    {"server_planning_s", there.planning_s},
                    {"in_process_cpu_s", here.cpu_s},
                    {"server_cpu_s", there.cpu_s},
                    {"overhead_s", overhead.back()},
                    {"planning_diff_s", planning_diff.back()},
                    {"transport_s", transport.back()},
                    {"plan_to_json_s", to_json.back()},
                    {"plan_from_json_s", from_json.back()},
                    {"viewpoints", here.plan.viewpoints.size()},
                    {"tour_length_m", here.plan.tour_length_m},
                    {"same_plan", same}});
    std::cout << rows.back().dump() << std::endl;
  }
  const double planning_wall = Median(here_wall);
  rows.push_back({{"what", "summary"},
                  {"scene", scene},
                  {"triangles", world.mesh->num_triangles()},
                  {"threads", options.threads},
                  {"cell_m", options.cell},
                  {"repeats", repeats},
                  {"world_create_s", create_s},
                  {"in_process_wall_median_s", planning_wall},
                  {"in_process_planning_median_s", Median(here_planning)},
                  {"server_wall_median_s", Median(there_wall)},
                  {"server_planning_median_s", Median(there_planning)},
                  {"in_process_cpu_median_s", Median(here_cpu)},
                  {"server_cpu_median_s", Median(there_cpu)},
                  {"overhead_median_s", Median(overhead)},
                  {"overhead_pct", 100.0 * Median(overhead) / planning_wall},
                  {"transport_median_s", Median(transport)},
                  {"transport_pct", 100.0 * Median(transport) / planning_wall},
                  {"planning_diff_median_s", Median(planning_diff)},
                  {"planning_diff_pct", 100.0 * Median(planning_diff) / planning_wall},
                  {"in_process_outside_planning_median_s", Median(here_outside)},
                  {"server_outside_planning_median_s", Median(there_outside)},
                  {"plan_to_json_median_s", Median(to_json)},
                  {"plan_from_json_median_s", Median(from_json)},
                  {"plan_json_bytes", json_bytes},
                  {"same_plans", same_plans},
                  {"within_5_pct", Median(overhead) <= 0.05 * planning_wall}});
  std::cout << rows.back().dump() << std::endl;
  if (!out.empty()) std::ofstream(out) << rows.dump(2) << "\n";
  return same_plans ? 0 : 1;
}
