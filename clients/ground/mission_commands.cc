#include "mission_commands.h"

#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <thread>

#include "cli_util.h"
#include "fleet_flight.h"
#include "insp/geometry/world.h"
#include "insp/mission/fleet_run.h"
#include "insp/mission/log.h"
#include "insp/mission/run.h"
#include "insp/planner/export.h"
#include "insp/planner/fleet.h"
#include "insp/v1/mission.pb.h"
#include "insp/v1/world.pb.h"
#include "rpc_client.h"
#include "server_flight.h"
#include "world_upload.h"

extern char** environ;

namespace insp::ground {
namespace {

// A mission's report from the mission log file alone.
v1::ReportReply ReportFromLog(const std::string& file, const std::string& id) {
  mission::MissionLog log(file, false);
  const std::optional<mission::LoggedMission> m = log.Mission(id);
  if (!m) throw std::invalid_argument("mission " + id + " is not in the mission log " + file);
  v1::ReportReply r;
  r.set_coverage_gp_pct(m->totals.coverage_gp_pct);
  r.set_coverage_feasible_pct(m->totals.coverage_feasible_pct);
  r.set_coverage_mesh_pct(m->totals.coverage_mesh_pct);
  r.set_infeasible_triangles(static_cast<int>(m->progress.infeasible.size()));
  r.set_score(m->progress.score);
  r.set_photos(m->progress.photos);
  r.set_done(m->done);
  nlohmann::json infeasible = nlohmann::json::array();
  for (const auto& t : m->progress.infeasible)
    infeasible.push_back({{"triangle", t.triangle}, {"reason", t.reason}});
  r.set_infeasible_json(infeasible.dump());
  for (int t : m->progress.covered) r.add_covered(t);
  r.set_end(m->done ? m->end : "interrupted");
  return r;
}

v1::ListReply ListFromLog(const std::string& file) {
  mission::MissionLog log(file, false);
  v1::ListReply out;
  for (const mission::LoggedMission& m : log.Missions()) {
    v1::MissionSummary* s = out.add_missions();
    s->set_session(m.record.id);
    s->set_method(m.record.method);
    s->set_scene(m.record.scene);
    s->set_simulated(m.record.simulated);
    s->set_done(m.done);
    s->set_segment(m.progress.segment);
    s->set_segments(m.record.segments);
    s->set_coverage_gp_pct(m.totals.coverage_gp_pct);
    s->set_photos(m.progress.photos);
    s->set_state(m.State());
  }
  return out;
}

struct MissionArgs {
  std::string scene, method = "online", out, plan_file;
  std::string server;  // fly through this inspectord instead of in process
  bool quiet = false, known_obstacles = false, no_plots = false;
  double time_budget_s = 3600.0, wind_n = 0.0, latency_s = -1.0, mpc_budget_s = 0.0;
  unsigned seed = 1;
  int threads = 0;
  planner::FleetOptions fleet;  // with --drones etc.
  bool fleet_asked = false;
  // How obstacles are learned (empty: sensed for a world with solid obstacles, else oracle) and
  // the range sensor that senses them.
  std::string obstacles, sensor = "lidar";
  double sensor_noise_m = 0.02, sensor_outliers = 0.01, sensor_dropped = 0.0;
  bool sensor_flags = false;  // one of them was given
};

// The range sensor of --sensor and its noise flags.
geometry::RangeSensorOptions SensorFrom(const MissionArgs& a) {
  return client::MakeRangeSensor(a.sensor, a.sensor_noise_m, a.sensor_outliers, a.sensor_dropped,
                                 a.seed);
}

// Whether the world has obstacles with real shapes (nothing to hand over exactly).
bool HasSolidObstacles(const geometry::World& world) { return !world.solids.empty(); }

// --obstacles for this world: sensed puts the range sensor on the simulated drone and
// perception in the executive.
void ApplyObstacleSource(const MissionArgs& a, const geometry::World& truth,
                         mission::RunOptions* o) {
  mission::ObstacleSource source = HasSolidObstacles(truth) ? mission::ObstacleSource::kSensed
                                                            : mission::ObstacleSource::kOracle;
  if (!a.obstacles.empty() && !mission::ParseObstacleSource(a.obstacles, &source))
    throw std::invalid_argument("obstacles '" + a.obstacles + "': use sensed or oracle");
  if (source == mission::ObstacleSource::kOracle) {
    if (a.sensor_flags)
      throw std::invalid_argument(
          "--sensor, --sensor-noise, --sensor-outliers and --sensor-dropped need --obstacles "
          "sensed");
    return;
  }
  const geometry::RangeSensorOptions sensor = SensorFrom(a);
  o->simulator.range_sensor = sensor;
  o->executive.sensing = mission::SensingFor(sensor);
}

// Runs /usr/bin/python3 with a report script; false when it could not run or failed.
bool RunPlotter(const std::string& script, const std::vector<std::string>& args) {
  std::vector<std::string> all = {"/usr/bin/python3", std::string(INSP_REPORT_DIR) + "/" + script};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid;
  if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0) return false;
  int status = 0;
  return waitpid(pid, &status, 0) >= 0 && WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

struct Outcome {
  mission::MissionReport report;
  std::string dir;
};

// Plans on the model (the scene without its obstacles unless they are known) and flies the
// mission against the truth (the scene with all of them); writes plan.json, report.json and
// the plots into `dir`.
// The same mission flown through inspectord at a.server: its planner and executive, the
// simulator here (client::FlyOnServer, what insp-sim runs).
Outcome RunOnServer(const MissionArgs& a, const std::string& dir) {
  // What the server cannot be told is refused, never dropped.
  if (!a.plan_file.empty())
    throw std::invalid_argument("--plan cannot be flown with --server (the server plans)");
  if (a.threads != 0)
    throw std::invalid_argument("--threads cannot be used with --server (the server's own)");
  if (a.obstacles == "oracle" && a.sensor_flags)
    throw std::invalid_argument(
        "--sensor, --sensor-noise, --sensor-outliers and --sensor-dropped need --obstacles "
        "sensed");
  client::ServerFlightOptions o;
  o.scene = a.scene;
  o.method = a.method;
  o.known_obstacles = a.known_obstacles;
  o.time_budget_s = a.time_budget_s;
  o.wind_force_sigma_n = a.wind_n;
  o.seed = a.seed;
  o.latency_s = a.latency_s;
  o.mpc_time_budget_s = a.mpc_budget_s;
  o.quiet = a.quiet;
  o.obstacles = a.obstacles;
  o.sensor = SensorFrom(a);
  client::RpcClient rpc(a.server, 10.0, 3, CommandLineCurve());
  std::filesystem::create_directories(dir);
  ProgressBar bar(!a.quiet);
  mission::MissionReport r = client::FlyOnServer(rpc, o, [&](const mission::MissionReport& p) {
    std::ostringstream s;
    s << std::fixed << std::setprecision(1) << a.scene << " " << a.method << " (server)  t "
      << p.duration_s << " s  coverage " << p.coverage_gp_pct << " %  photos " << p.photos;
    bar.Line(s.str());
  });
  WriteFile(dir + "/report.json", mission::ReportToJson(r));
  if (!a.no_plots && !RunPlotter("plot_mission.py", {dir + "/report.json", dir})) {
    std::cerr << "insp: warning: plots not drawn (is python3-matplotlib installed?)\n";
  }
  return {std::move(r), dir};
}

// The run options of `insp mission run` from its arguments (validated).
mission::RunOptions RunOptionsFrom(const MissionArgs& a) {
  mission::Method method;
  if (!mission::ParseMethod(a.method, &method))
    throw std::invalid_argument("method '" + a.method + "': use p2p, offline or online");
  mission::RunOptions o;
  o.executive.method = method;
  o.executive.time_budget_s = a.time_budget_s;
  o.executive.planner.threads = a.threads;
  o.simulator.wind_force_sigma_n = a.wind_n;
  o.simulator.seed = a.seed;
  o.latency_s = a.latency_s;
  if (a.mpc_budget_s > 0.0) {
    o.executive.mpc.time_budget_s = a.mpc_budget_s;
    o.executive.mpc.cold_time_budget_s =
        std::max(o.executive.mpc.cold_time_budget_s, a.mpc_budget_s);
  }
  std::string why;
  if (!o.IsValid(&why)) throw std::invalid_argument("mission options: " + why);
  return o;
}

// The plan to fly: --plan's (its planner options then become the executive's), or planned now
// on the model; written to DIR/plan.json.
planner::Plan PlanFor(const MissionArgs& a, const geometry::World& model, const std::string& dir,
                      mission::RunOptions* o, ProgressBar& bar) {
  planner::Plan plan;
  if (!a.plan_file.empty()) {
    plan = planner::PlanFromJson(ReadFile(a.plan_file));
    if (!plan.options_json.empty()) {  // photos and repairs as it was planned: its camera
      o->executive.planner = planner::PlannerOptionsFromJson(plan.options_json);
      o->executive.planner.threads = a.threads;
    }
  } else {
    plan = planner::PlanInspection(model, o->executive.planner,
                                   [&bar](const std::string& s, double f) { bar("plan " + s, f); });
  }
  WriteFile(dir + "/plan.json", planner::PlanToJson(plan));
  return plan;
}

// `insp mission run SCENE --drones K --server ADDR`: the same fleet planned, deconflicted and
// stepped by inspectord, a thread per drone here (client::FlyFleetOnServer, what insp-sim
// --drones runs); fleet.json and the fleet's report.json into `dir`.
bool RunFleetOnServer(const MissionArgs& a, const std::string& dir) {
  if (!a.plan_file.empty())  // what the server cannot be told is refused, never dropped
    throw std::invalid_argument("--plan cannot be flown with --server (the server plans)");
  if (a.threads != 0)
    throw std::invalid_argument("--threads cannot be used with --server (the server's own)");
  RunOptionsFrom(a);  // the method named, the options valid
  if (a.obstacles == "sensed" || a.sensor_flags)
    throw std::invalid_argument(
        "--obstacles sensed and the sensor flags are not flown by a fleet through the server "
        "yet (its drones hand over oracle obstacles)");
  client::FleetFlightOptions o;
  o.flight.scene = a.scene;
  o.flight.method = a.method;
  o.flight.known_obstacles = a.known_obstacles;
  o.flight.time_budget_s = a.time_budget_s;
  o.flight.wind_force_sigma_n = a.wind_n;
  o.flight.seed = a.seed;
  o.flight.latency_s = a.latency_s;
  o.flight.mpc_time_budget_s = a.mpc_budget_s;
  o.flight.quiet = a.quiet;
  o.drones = a.fleet.drones;
  o.battery_min = a.fleet.battery_min;
  o.reserve = a.fleet.reserve;
  o.swap_time_s = a.fleet.swap_time_s;
  o.curve = CommandLineCurve();
  std::filesystem::create_directories(dir);
  if (!a.quiet)
    std::cerr << a.scene << " " << a.method << ": " << o.drones << " drones flying through "
              << a.server << "\n";
  const client::FleetFlight f = client::FlyFleetOnServer(a.server, o);
  const mission::FleetReport& r = f.report;
  WriteFile(dir + "/fleet.json", f.fleet_json);
  WriteFile(dir + "/report.json", mission::FleetReportToJson(r));
  const double separation = 2 * mpc::MpcParameters{}.drone_radius + o.separation_margin;
  std::cout << std::fixed << std::setprecision(1) << r.scene << " " << a.method << ", " << r.drones
            << " drones in " << r.sorties
            << " sorties (server): " << (r.complete ? "complete" : "NOT complete") << ", coverage "
            << r.coverage_gp_pct << " % of M_gp (" << r.coverage_feasible_pct
            << " % of the feasible set), " << r.fleet_duration_s << " s, " << r.collisions
            << " collisions, closest two drones " << std::setprecision(2)
            << (std::isfinite(r.min_separation_m) ? std::to_string(r.min_separation_m) + " m"
                                                  : std::string("(one drone)"))
            << " (at least " << separation << " m), lost drones " << r.lost_drones.size()
            << ", report " << dir << "/report.json\n";
  if (!f.status.notes().empty()) std::cerr << f.status.notes();
  return r.complete && r.collisions == 0 && r.min_separation_m >= separation;
}

// `insp mission run SCENE --drones K`: the plan shared among K drones in battery sorties
// (planner::PlanFleet) and flown in process together (mission::RunSimulatedFleet); writes
// plan.json, fleet.json and report.json (the fleet's) into `dir`; true when it succeeded:
// complete, no collision, the drones always 2 r_drone + the margin apart.
bool RunFleet(const MissionArgs& a, const std::string& dir) {
  std::string why;
  if (!a.fleet.IsValid(&why)) throw std::invalid_argument(why);
  if (!a.server.empty()) return RunFleetOnServer(a, dir);
  mission::FleetRunOptions fo;
  fo.run = RunOptionsFrom(a);
  fo.swap_time_s = a.fleet.swap_time_s;
  auto truth = std::make_shared<geometry::World>(geometry::LoadWorld(a.scene));
  ApplyObstacleSource(a, *truth, &fo.run);
  // Solids only as their enclosing ellipsoids, and only when known.
  const geometry::World model = geometry::KnownWorld(*truth, a.known_obstacles);
  std::filesystem::create_directories(dir);
  planner::Plan plan;
  planner::FleetPlan fleet;
  std::vector<std::vector<planner::Plan>> sorties;
  {
    ProgressBar bar(!a.quiet);
    plan = PlanFor(a, model, dir, &fo.run, bar);
    bar("fleet", 0.0);
    const double r = fo.run.executive.planner.drone_radius;
    const double margin = fo.run.executive.planner.clearance_margin;
    fleet = planner::PlanFleet(model, plan, a.fleet, r, margin);
    sorties = planner::SortiePlans(model, plan, fleet, r, margin);
    WriteFile(dir + "/fleet.json", planner::FleetToJson(fleet));
    bar.Line(a.scene + " " + a.method + ": " + std::to_string(a.fleet.drones) +
             " drones flying (in process)");
  }
  const mission::FleetReport r = mission::RunSimulatedFleet(truth, model, plan, fleet, sorties, fo);
  WriteFile(dir + "/report.json", mission::FleetReportToJson(r));
  const double separation = 2 * fo.run.executive.mpc.params.drone_radius + fo.separation_margin;
  std::cout << std::fixed << std::setprecision(1) << r.scene << " " << a.method << ", " << r.drones
            << " drones in " << r.sorties
            << " sorties: " << (r.complete ? "complete" : "NOT complete") << ", coverage "
            << r.coverage_gp_pct << " % of M_gp (" << r.coverage_feasible_pct
            << " % of the feasible set), " << r.fleet_duration_s
            << " s (one drone, planned: " << fleet.single_duration_s << " s), " << r.collisions
            << " collisions, closest two drones " << std::setprecision(2)
            << (std::isfinite(r.min_separation_m) ? std::to_string(r.min_separation_m) + " m"
                                                  : std::string("(one drone)"))
            << " (at least " << separation << " m), report " << dir << "/report.json\n";
  if (!a.no_plots) std::cerr << "insp: note: no plots for a fleet yet (report.json has it all)\n";
  return r.complete && r.collisions == 0 && r.min_separation_m >= separation;  // +∞: one drone
}

Outcome RunOne(const MissionArgs& a, const std::string& dir) {
  if (!a.server.empty()) {
    RunOptionsFrom(a);  // the method named
    return RunOnServer(a, dir);
  }
  mission::RunOptions o = RunOptionsFrom(a);
  auto truth = std::make_shared<geometry::World>(geometry::LoadWorld(a.scene));
  ApplyObstacleSource(a, *truth, &o);
  // Solids only as their enclosing ellipsoids, and only when known.
  const geometry::World model = geometry::KnownWorld(*truth, a.known_obstacles);
  std::filesystem::create_directories(dir);
  ProgressBar bar(!a.quiet);
  const planner::Plan plan = PlanFor(a, model, dir, &o, bar);
  std::ostringstream label;
  label << a.scene << " " << a.method;
  mission::MissionReport r =
      mission::RunSimulatedMission(truth, model, plan, o, [&](const mission::MissionReport& p) {
        std::ostringstream s;
        s << std::fixed << std::setprecision(1) << label.str() << "  t " << p.duration_s
          << " s  coverage " << p.coverage_gp_pct << " %  photos " << p.photos;
        bar.Line(s.str());
      });
  WriteFile(dir + "/report.json", mission::ReportToJson(r));
  if (!a.no_plots && !RunPlotter("plot_mission.py", {dir + "/report.json", dir})) {
    std::cerr << "insp: warning: plots not drawn (is python3-matplotlib installed?)\n";
  }
  return {std::move(r), dir};
}

void PrintSummary(const Outcome& o) {
  const mission::MissionReport& r = o.report;
  std::cout << std::fixed << std::setprecision(1) << r.scene << " " << r.method << ": "
            << (r.complete ? "complete" : r.end) << ", coverage " << r.coverage_gp_pct
            << " % of M_gp (" << r.coverage_feasible_pct << " % of the feasible set, "
            << r.infeasible_triangles << " infeasible), " << r.duration_s << " s, " << r.collisions
            << " collisions, min clearance obstacles " << std::setprecision(3)
            << (r.min_obstacle_clearance_m > 999
                    ? std::string("(none)")
                    : std::to_string(r.min_obstacle_clearance_m) + " m")
            << " / mesh " << r.min_mesh_clearance_m << " m, solve median " << std::setprecision(2)
            << r.solve.median_ms << " ms p99 " << r.solve.p99_ms << " ms max " << r.solve.max_ms
            << " ms, report " << o.dir << "/report.json\n";
  if (r.obstacles == "sensed") {
    std::cout << "  obstacles sensed: " << r.obstacles_fitted << " fitted (" << r.false_obstacles
              << " false) of " << r.obstacles_seen << " seen, from " << r.scans << " scans, "
              << std::setprecision(2) << r.sensed_containment_pct
              << " % of the true returns of each fitted obstacle inside\n";
  }
}

}  // namespace

void AddMissionCommands(CLI::App& app) {
  CLI::App* mission = app.add_subcommand("mission", "simulated inspection missions");
  mission->require_subcommand(1);
  auto a = std::make_shared<MissionArgs>();
  CLI::App* run = mission->add_subcommand(
      "run", "plan a scene and fly it in the simulator (in process), write report.json + plots");
  run->add_option("scene", a->scene, "built-in scene, mesh file or world file")->required();
  run->add_option("--method", a->method, "p2p, offline or online")->capture_default_str();
  run->add_option("--out", a->out, "report directory (default: mission-SCENE-METHOD)");
  run->add_option("--plan", a->plan_file, "fly this plan (JSON from `insp plan --out`)");
  run->add_flag("--known-obstacles", a->known_obstacles,
                "the planner and the executive know the scene's obstacles from the start");
  run->add_option("--time-budget", a->time_budget_s, "simulated seconds")->capture_default_str();
  run->add_option("--wind", a->wind_n, "wind force std per axis (N)")->capture_default_str();
  run->add_option("--seed", a->seed, "wind seed")->capture_default_str();
  run->add_option("--threads", a->threads, "planner threads (0 = all cores)");
  run->add_option("--latency", a->latency_s,
                  "apply each command this many seconds after it was asked for (default: after "
                  "its measured solve time); fixed, the flight does not depend on the machine's "
                  "load")
      ->check(CLI::NonNegativeNumber);
  run->add_option("--mpc-budget", a->mpc_budget_s,
                  "wall-clock budget of each MPC solve in seconds, up to 10 (default 0.045); one "
                  "no solve reaches, with --latency, makes the flight reproducible")
      ->check(CLI::Range(0.0, 10.0));
  run->add_option("--server", a->server,
                  "fly it through this inspectord (its planner and executive, the simulator "
                  "here: what insp-sim does) instead of in process");
  run->add_flag("--no-plots", a->no_plots, "skip the PNG plots");
  run->add_flag("--quiet", a->quiet, "no progress line");
  run->add_option("--drones", a->fleet.drones,
                  "share the plan among this many drones in battery sorties and fly them "
                  "together (in process, or with --server through it); report.json is the "
                  "fleet's")
      ->check(CLI::Range(1, 64));
  run->add_option("--battery-min", a->fleet.battery_min,
                  "minutes a full battery hovers (with --drones)")
      ->capture_default_str();
  run->add_option("--reserve", a->fleet.reserve,
                  "fraction of the battery a sortie leaves unused (with --drones)")
      ->capture_default_str();
  run->add_option("--obstacles", a->obstacles,
                  "sensed: a range sensor on the drone, obstacles fitted from its scans; oracle: "
                  "each obstacle handed over as an ellipsoid within 10 m (default: sensed for a "
                  "world with solid obstacles, else oracle)")
      ->check(CLI::IsMember({"sensed", "oracle"}));
  run->add_option("--sensor", a->sensor,
                  "range sensor with --obstacles sensed: lidar (16 x 900 beams, 10 Hz, 30 m) or "
                  "depth (160 x 120, 15 Hz, 10 m, looking the way it flies)")
      ->check(CLI::IsMember({"lidar", "depth"}))
      ->capture_default_str();
  run->add_option("--sensor-noise", a->sensor_noise_m, "range noise sigma (m)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  run->add_option("--sensor-outliers", a->sensor_outliers, "fraction of spurious returns")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  run->add_option("--sensor-dropped", a->sensor_dropped, "fraction of scans lost")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  run->callback([a, run] {
    for (const char* flag : {"--sensor", "--sensor-noise", "--sensor-outliers", "--sensor-dropped"})
      a->sensor_flags = a->sensor_flags || run->count(flag) > 0;
    const std::string dir = a->out.empty() ? "mission-" + a->scene + "-" + a->method : a->out;
    for (const char* flag : {"--drones", "--battery-min", "--reserve"})
      a->fleet_asked = a->fleet_asked || run->count(flag) > 0;
    if (a->fleet_asked) {
      if (!RunFleet(*a, dir)) throw std::runtime_error("fleet mission failed");
      return;
    }
    const Outcome o = RunOne(*a, dir);
    PrintSummary(o);
    if (!o.report.complete || o.report.collisions > 0) throw std::runtime_error("mission failed");
  });

  // Against a server: start a session, watch it, fetch its report.
  struct StartArgs {
    std::string server = "tcp://127.0.0.1:5555", scene, method = "online";
    std::string units = "m", up_axis = "auto";
    uint64_t plan_id = 0, world_id = 0;
    bool simulate = false, known_obstacles = false;
    double speed = 0.0, time_budget_s = 0.0, mpc_budget_s = 0.0;
    std::string obstacles = "oracle";
    double sensor_noise_m = 0.0, sensor_range_m = 0.0;  // 0: the server's (0.02 m, 30 m)
  };
  auto st = std::make_shared<StartArgs>();
  CLI::App* start = mission->add_subcommand(
      "start",
      "start a mission on inspectord — on a world it is sent (a scene, mesh or world file), an "
      "existing world or a plan of it; prints the session token");
  start->add_option("--server", st->server, "inspectord endpoint")->capture_default_str();
  start->add_option("scene", st->scene, "built-in scene, mesh file or world file (.yaml)");
  start->add_option("--units", st->units, "units of a mesh file")->capture_default_str();
  start->add_option("--up-axis", st->up_axis, "up axis of a mesh file: auto, x, y, z")
      ->capture_default_str();
  start->add_flag("--known-obstacles", st->known_obstacles,
                  "the planner and the executive know the world's obstacles from the start");
  start->add_option("--world-id", st->world_id,
                    "fly on this world of the server (insp world list)");
  start->add_option("--plan-id", st->plan_id, "fly this plan of the server (insp plan --server)");
  start->add_option("--method", st->method, "p2p, offline or online")->capture_default_str();
  start->add_option("--time-budget", st->time_budget_s, "simulated seconds (0: the server's)")
      ->check(CLI::NonNegativeNumber);
  start
      ->add_option("--mpc-budget", st->mpc_budget_s,
                   "wall-clock budget of each MPC solve in seconds, up to 10 (0: the server's)")
      ->check(CLI::Range(0.0, 10.0));
  start->add_flag("--simulate", st->simulate,
                  "the server flies it in its simulator against the world's truth (watch it with "
                  "insp mission watch)");
  start
      ->add_option("--speed", st->speed,
                   "with --simulate: simulated seconds per wall second (0: as fast as it goes)")
      ->check(CLI::NonNegativeNumber);
  start
      ->add_option("--obstacles", st->obstacles,
                   "oracle: the drone reports each obstacle as an ellipsoid; sensed: it sends range "
                   "scans and the server fits the obstacles (with --simulate: its LiDAR)")
      ->capture_default_str()
      ->check(CLI::IsMember({"oracle", "sensed"}));
  start
      ->add_option("--sensor-noise", st->sensor_noise_m,
                   "with --obstacles sensed: the range sensor's noise sigma, m (0: 0.02)")
      ->check(CLI::Range(0.0, 1.0));
  start
      ->add_option("--sensor-range", st->sensor_range_m,
                   "with --obstacles sensed: the range sensor's range, m (0: 30)")
      ->check(CLI::Range(0.0, 1000.0));
  start->callback([st] {
    const StartArgs& s = *st;
    if (s.obstacles != "sensed" && (s.sensor_noise_m != 0.0 || s.sensor_range_m != 0.0))
      throw std::invalid_argument("--sensor-noise and --sensor-range need --obstacles sensed");
    v1::Method m;
    if (!client::ParseMethod(s.method, &m))
      throw std::invalid_argument("method '" + s.method + "': use p2p, offline or online");
    if ((!s.scene.empty()) + (s.world_id != 0) + (s.plan_id != 0) != 1)
      throw std::invalid_argument("give one of: a scene or file, --world-id, --plan-id");
    if (s.speed != 0.0 && !s.simulate) throw std::invalid_argument("--speed is for --simulate");
    if (s.scene.empty() && (s.units != "m" || s.up_axis != "auto" || s.known_obstacles))
      throw std::invalid_argument(
          "--units, --up-axis and --known-obstacles are for a world this sends");
    v1::StartRequest request;
    request.set_method(m);
    request.set_plan_id(s.plan_id);
    request.set_time_budget_s(s.time_budget_s);
    request.set_mpc_time_budget_s(s.mpc_budget_s);
    request.set_simulate(s.simulate);
    request.set_speed(s.speed);
    if (s.obstacles == "sensed") {
      request.set_obstacles("sensed");
      request.set_sensor_noise_sigma_m(s.sensor_noise_m);
      request.set_sensor_range_m(s.sensor_range_m);
    }
    client::RpcClient rpc(s.server, 10.0, 2, CommandLineCurve());
    if (!s.scene.empty()) {
      client::WorldSource source;
      source.scene_or_file = s.scene;
      source.units = s.units;
      source.up_axis = s.up_axis;
      source.obstacles_known = s.known_obstacles;
      request.set_world_id(client::CreateWorld(rpc, source).world_id());
    } else {
      request.set_world_id(s.world_id);
    }
    v1::StartReply started;
    rpc.Call("/insp.v1.Mission/Start", request, &started, 600.0);
    std::cout << started.session() << "\n";
    std::cerr << "mission started on " << s.server << ": " << started.segments() << " segments, "
              << "obstacles " << (started.obstacles().empty() ? "oracle" : started.obstacles())
              << (s.simulate ? ", flown by the server"
                             : "; fly it from home (" + std::to_string(started.home().x()) + ", " +
                                   std::to_string(started.home().y()) + ", " +
                                   std::to_string(started.home().z()) + ")")
              << "\n";
  });
  auto w = std::make_shared<std::tuple<std::string, std::string, double, bool>>(
      "tcp://127.0.0.1:5555", "", 0.5, false);
  CLI::App* watch = mission->add_subcommand(
      "watch", "follow a mission on inspectord: a progress bar with segment and coverage");
  watch->add_option("--server", std::get<0>(*w), "inspectord endpoint")->capture_default_str();
  watch->add_option("session", std::get<1>(*w), "the session token")->required();
  watch->add_option("--interval", std::get<2>(*w), "seconds between polls")->capture_default_str();
  watch->callback([w] {
    const auto& [server, session, interval, unused] = *w;
    client::RpcClient rpc(server, 10.0, 2, CommandLineCurve());
    rpc.set_session(session);
    ProgressBar bar(true);
    v1::StatusReply s;
    while (true) {
      rpc.Call("/insp.v1.Mission/Status", v1::StatusRequest{}, &s);
      std::ostringstream line;
      line << std::fixed << std::setprecision(1) << "segment "
           << std::min(s.segment() + 1, s.segments()) << "/" << s.segments() << "  coverage "
           << s.coverage_gp_pct() << " %  photos " << s.photos();
      bar.Line(line.str());
      if (s.done()) break;
      std::this_thread::sleep_for(std::chrono::duration<double>(interval));
    }
    bar.Line("");
    std::cout << std::fixed << std::setprecision(1) << "mission done: coverage "
              << s.coverage_gp_pct() << " % of M_gp, " << s.coverage_feasible_pct()
              << " % of the feasible set, " << s.photos() << " photos\n";
  });
  auto log_file = std::make_shared<std::string>();
  CLI::App* fetch = mission->add_subcommand(
      "report", "print a mission's report from inspectord, or from a mission log file");
  fetch->add_option("--server", std::get<0>(*w), "inspectord endpoint")->capture_default_str();
  fetch->add_option("session", std::get<1>(*w), "the session token (the mission's id)")->required();
  fetch->add_flag("--json", std::get<3>(*w), "JSON instead of one line");
  fetch->add_option("--log", *log_file,
                    "read the mission log (inspectord's mission_log file) instead of asking the "
                    "server");
  fetch->callback([w, log_file] {
    const auto& [server, session, interval, json] = *w;
    v1::ReportReply r;
    if (!log_file->empty()) {
      r = ReportFromLog(*log_file, session);
    } else {
      client::RpcClient rpc(server, 10.0, 2, CommandLineCurve());
      rpc.set_session(session);
      rpc.Call("/insp.v1.Mission/Report", v1::ReportRequest{}, &r);
    }
    if (json) {
      const nlohmann::json j = {{"coverage_gp_pct", r.coverage_gp_pct()},
                                {"coverage_feasible_pct", r.coverage_feasible_pct()},
                                {"coverage_mesh_pct", r.coverage_mesh_pct()},
                                {"infeasible_triangles", r.infeasible_triangles()},
                                {"score", r.score()},
                                {"photos", r.photos()},
                                {"done", r.done()},
                                {"infeasible", nlohmann::json::parse(r.infeasible_json())},
                                {"covered", r.covered()},
                                {"end", r.end()}};
      std::cout << j.dump(2) << "\n";
    } else {
      std::cout << std::fixed << std::setprecision(1)
                << (r.done()          ? r.end()
                    : r.end().empty() ? "in flight"
                                      : r.end())
                << ": coverage " << r.coverage_gp_pct() << " % of M_gp ("
                << r.coverage_feasible_pct() << " % of the feasible set, "
                << r.infeasible_triangles() << " infeasible), score " << r.score() << ", "
                << r.photos() << " photos\n";
    }
  });
  auto listing = std::make_shared<std::pair<std::string, std::string>>("tcp://127.0.0.1:5555", "");
  CLI::App* list = mission->add_subcommand(
      "list",
      "the missions inspectord holds and those its mission log keeps from earlier runs "
      "(interrupted ones can be resumed: insp-sim --resume MISSION)");
  list->add_option("--server", listing->first, "inspectord endpoint")->capture_default_str();
  list->add_option("--log", listing->second, "read a mission log file instead");
  list->callback([listing] {
    v1::ListReply missions;
    if (!listing->second.empty()) {
      missions = ListFromLog(listing->second);
    } else {
      client::RpcClient rpc(listing->first, 10.0, 2, CommandLineCurve());
      rpc.Call("/insp.v1.Mission/List", v1::ListRequest{}, &missions);
    }
    std::cout << std::left << std::setw(34) << "MISSION" << std::setw(13) << "STATE"
              << std::setw(18) << "SCENE" << std::setw(9) << "METHOD" << std::setw(10) << "SEGMENT"
              << std::setw(10) << "COVERAGE"
              << "PHOTOS\n";
    for (const v1::MissionSummary& m : missions.missions()) {
      std::ostringstream seg, cov;
      seg << std::min(m.segment() + 1, m.segments()) << "/" << m.segments();
      cov << std::fixed << std::setprecision(1) << m.coverage_gp_pct() << " %";
      std::cout << std::left << std::setw(34) << m.session() << std::setw(13) << m.state()
                << std::setw(18) << m.scene() << std::setw(9) << m.method() << std::setw(10)
                << seg.str() << std::setw(10) << cov.str() << m.photos() << "\n";
    }
  });

  auto e = std::make_shared<MissionArgs>();
  auto scenes = std::make_shared<std::vector<std::string>>(std::vector<std::string>{
      "cube", "cube-clutter", "aircraft-tail", "aircraft", "aircraft-clutter"});
  CLI::App* exp = app.add_subcommand("experiment", "reproduce the thesis' experiments");
  exp->require_subcommand(1);
  CLI::App* thesis = exp->add_subcommand(
      "thesis",
      "Table 7-1 and Fig. 7-7…7-11 for cube and cube-clutter with all three methods, "
      "then the aircraft scenes on-line; writes DIR/table.md");
  thesis->add_option("--out", e->out, "output directory")->required();
  thesis->add_option("--scenes", *scenes, "scenes (cube scenes run all methods)")
      ->delimiter(',')
      ->capture_default_str();
  thesis->add_flag("--no-plots", e->no_plots, "skip the PNG plots");
  thesis->add_option("--server", e->server,
                     "fly every mission through this inspectord (as insp-sim does) instead of in "
                     "process");
  thesis
      ->add_option("--latency", e->latency_s,
                   "a fixed command latency in seconds (default: each solve's measured time)")
      ->check(CLI::NonNegativeNumber);
  thesis
      ->add_option("--mpc-budget", e->mpc_budget_s,
                   "wall-clock budget of each MPC solve in seconds (default 0.045)")
      ->check(CLI::Range(0.0, 10.0));
  thesis->add_flag("--quiet", e->quiet, "no progress line");
  thesis->callback([e, scenes] {
    struct Row {
      std::string scene, method;
      mission::MissionReport r;
    };
    std::vector<Row> rows;
    for (const std::string& scene : *scenes) {
      const bool cube = scene.rfind("cube", 0) == 0;
      for (const std::string& method : cube ? std::vector<std::string>{"p2p", "offline", "online"}
                                            : std::vector<std::string>{"online"}) {
        MissionArgs one = *e;
        one.scene = scene;
        one.method = method;
        const Outcome o = RunOne(one, e->out + "/" + scene + "-" + method);
        PrintSummary(o);
        rows.push_back({scene, method, o.report});
      }
    }
    // The thesis' Table 7-1 (cube: score, time) next to ours.
    const std::map<std::pair<std::string, std::string>, std::pair<double, double>> thesis_rows = {
        {{"cube", "p2p"}, {266.64, 87.19}},
        {{"cube", "offline"}, {384.52, 123.52}},
        {{"cube", "online"}, {364.48, 95.00}},
        {{"cube-clutter", "p2p"}, {187.11, 87.19}},
        {{"cube-clutter", "offline"}, {384.23, 263.68}},
        {{"cube-clutter", "online"}, {366.78, 120.14}}};
    std::ostringstream md;
    md << "# Experiments (insp experiment thesis" << (e->server.empty() ? "" : " --server")
       << ")\n\n"
       << (e->server.empty() ? "Flown in process.\n\n"
                             : "Flown through inspectord at " + e->server +
                                   " (its planner and executive; the simulator in insp).\n\n")
       << "| scene | method | coverage of M_gp % | of the feasible set % | infeasible | "
          "time s | thesis time s | score | thesis score | collisions | min obstacle "
          "clearance m | min mesh clearance m | solve median / p99 / max ms | photos |\n"
       << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    auto number = [](double v, int digits) {
      std::ostringstream s;
      s << std::fixed << std::setprecision(digits) << v;
      return s.str();
    };
    for (const Row& row : rows) {
      const auto t = thesis_rows.find({row.scene, row.method});
      const bool known = t != thesis_rows.end();
      const mission::MissionReport& r = row.r;
      md << "| " << row.scene << " | " << row.method << " | " << number(r.coverage_gp_pct, 2)
         << " | " << number(r.coverage_feasible_pct, 2) << " | " << r.infeasible_triangles << " | "
         << number(r.duration_s, 1) << " | "
         << (known ? number(t->second.second, 2) : std::string("—")) << " | " << number(r.score, 1)
         << " | " << (known ? number(t->second.first, 2) : "—") << " | " << r.collisions << " | "
         << (r.min_obstacle_clearance_m > 999 ? std::string("no obstacles")
                                              : number(r.min_obstacle_clearance_m, 3))
         << " | " << number(r.min_mesh_clearance_m, 3) << " | " << number(r.solve.median_ms, 2)
         << " / " << number(r.solve.p99_ms, 2) << " / " << number(r.solve.max_ms, 2) << " | "
         << r.photos << " |\n";
    }
    md << "\nThe thesis' collisions: off-line 0.353 m and on-line 0.272 m from an obstacle's "
          "surface with a 0.375 m drone radius (§7-4-2). Clearances here are of the drone "
          "sphere (negative = contact).\n";
    WriteFile(e->out + "/table.md", md.str());
    std::cout << "table: " << e->out << "/table.md\n";
  });
}

}  // namespace insp::ground
