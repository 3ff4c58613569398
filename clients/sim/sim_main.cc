// insp-sim: the simulator loop of SPEC §2 over sockets. It holds the true world (all of the
// scene's obstacles), integrates the true dynamics, reports obstacles within sensor range,
// asks inspectord for each command at 20 Hz of simulated time and applies it after the
// measured solve time, takes the photos the server asks for on the true world, and writes
// the mission report.
//   insp-sim --server tcp://127.0.0.1:5555 --scene cube-clutter --method online [--report DIR]
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>

#include "insp/geometry/world.h"
#include "insp/mission/report.h"
#include "insp/mission/simulator.h"
#include "insp/v1/mission.pb.h"
#include "insp/v1/world.pb.h"
#include "rpc_client.h"

namespace {

using insp::geometry::Vec3;

void ToProto(const Vec3& v, insp::v1::Vec3* out) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}

// What Start or Resume said: where and when the drone starts, at rest.
struct Begun {
  std::string session;
  Vec3 home = Vec3::Zero();
  double time_s = 0.0, period_s = 0.05;
  int segments = 0;
};

// A mission to resume, from the server's list: one this client flew.
insp::v1::MissionSummary Listed(insp::client::RpcClient& rpc, const std::string& mission) {
  insp::v1::ListReply list;
  rpc.Call("/insp.v1.Mission/List", insp::v1::ListRequest{}, &list);
  for (const insp::v1::MissionSummary& m : list.missions()) {
    if (m.session() != mission) continue;
    if (m.simulated())
      throw std::invalid_argument("mission " + mission +
                                  " was flown by the server's simulator: resume it with "
                                  "Mission/Resume (the server flies it again), not insp-sim");
    return m;
  }
  throw std::invalid_argument("mission " + mission + " is not on the server's list");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"insp-sim: a simulated drone flying a mission planned by inspectord"};
  std::string server = "tcp://127.0.0.1:5555", scene, method = "online", report_dir;
  std::string server_key, key_file, resume;
  double timeout_s = 10.0, time_budget_s = 3600.0, wind = 0.0;
  int retries = 3;
  unsigned seed = 1;
  bool known = false, quiet = false;
  app.add_option("--server", server, "inspectord endpoint")->capture_default_str();
  app.add_option("--scene", scene,
                 "built-in scene (the server loads it; this holds the truth); with --resume, "
                 "default: the mission's");
  app.add_option("--resume", resume,
                 "go on with an interrupted mission of the server's mission log (insp mission "
                 "list), from its last photo, with what it covered");
  app.add_option("--method", method, "p2p, offline or online")->capture_default_str();
  app.add_option("--report", report_dir, "write report.json here");
  app.add_option("--timeout", timeout_s, "seconds to wait for a reply before retrying")
      ->capture_default_str();
  app.add_option("--retries", retries, "retries of a request")->capture_default_str();
  app.add_option("--time-budget", time_budget_s, "simulated seconds")->capture_default_str();
  app.add_option("--wind", wind, "wind force std per axis (N)")->capture_default_str();
  app.add_option("--seed", seed, "wind seed")->capture_default_str();
  app.add_flag("--known-obstacles", known, "the server knows the scene's obstacles");
  app.add_flag("--quiet", quiet, "no progress line");
  app.add_option("--server-key", server_key, "inspectord's public key (Z85 or .pub) for CURVE");
  app.add_option("--key", key_file, "this client's .key file (insp keys new) for CURVE");
  CLI11_PARSE(app, argc, argv);
  if (scene.empty() && resume.empty()) {
    std::cerr << "insp-sim: error: --scene is required (or --resume MISSION)\n";
    return 2;
  }
  quiet = quiet || !::isatty(STDERR_FILENO);  // the progress line only on a terminal
  insp::v1::Method m;
  if (!insp::client::ParseMethod(method, &m)) {
    std::cerr << "insp-sim: error: method '" << method << "': use p2p, offline or online\n";
    return 2;
  }
  try {
    insp::client::RpcClient rpc(server, timeout_s, retries,
                                insp::client::LoadCurveKeys(server_key, key_file));
    if (!resume.empty()) {
      const insp::v1::MissionSummary listed = Listed(rpc, resume);
      if (scene.empty()) scene = listed.scene();
    }
    insp::client::LoadScene(rpc, scene, known);
    Begun started;
    if (resume.empty()) {
      insp::v1::StartRequest start;
      start.set_method(m);
      start.set_time_budget_s(time_budget_s);
      insp::v1::StartReply reply;
      rpc.Call("/insp.v1.Mission/Start", start, &reply, 600.0);  // plans the world first
      started = {reply.session(), Vec3(reply.home().x(), reply.home().y(), reply.home().z()), 0.0,
                 reply.period_s(), reply.segments()};
      if (!quiet && reply.take_off_in_s() > 0.0)
        std::cerr << "insp-sim: the server holds this drone at home " << reply.take_off_in_s()
                  << " s for its take-off slot\n";
    } else {
      insp::v1::ResumeRequest request;
      request.set_mission(resume);
      insp::v1::ResumeReply reply;
      rpc.Call("/insp.v1.Mission/Resume", request, &reply, 600.0);
      started = {reply.session(), Vec3(reply.home().x(), reply.home().y(), reply.home().z()),
                 reply.time_s(), reply.period_s(), reply.segments()};
      method = insp::v1::Method_Name(reply.method());
      std::transform(method.begin(), method.end(), method.begin(), ::tolower);
      std::cerr << "insp-sim: resuming mission " << resume << " at t " << reply.time_s()
                << " s, segment " << reply.segment() + 1 << "/" << reply.segments() << ", "
                << reply.photos() << " photos, coverage " << reply.coverage_gp_pct() << " %\n";
    }
    rpc.set_session(started.session);

    auto truth = std::make_shared<insp::geometry::World>(insp::geometry::LoadWorld(scene));
    insp::mission::SimulatorOptions so;
    so.wind_force_sigma_n = wind;
    so.seed = seed;
    insp::mpc::State x0 = insp::mpc::State::Zero();
    x0.head<3>() = started.home;
    insp::mission::Simulator sim(truth, x0, so, started.time_s);
    insp::geometry::CoverageOptions coverage;  // the frustum camera the planner plans with
    coverage.camera = insp::geometry::CameraModel::kFrustum;

    insp::mission::MissionReport report;
    report.scene = scene;
    report.method = method;
    report.segments = started.segments;
    std::vector<double> solve_ms;
    std::optional<insp::geometry::Photo> pending;
    double next_sample = started.time_s, last_photo = started.time_s, coverage_pct = 0.0;
    const double h = started.period_s;
    while (true) {
      const std::vector<int> sensed = sim.NewlySensed();
      if (!sensed.empty()) {
        insp::v1::ReportObstaclesRequest r;
        for (int q : sensed) {
          const insp::geometry::Ellipsoid& e = truth->obstacles[static_cast<size_t>(q)];
          insp::v1::Ellipsoid* out = r.add_obstacles();
          ToProto(e.centre, out->mutable_centre());
          ToProto(e.radii, out->mutable_radii());
          const insp::geometry::Vec3 rpy = insp::geometry::RollPitchYawFromRotation(e.rotation);
          ToProto(rpy, out->mutable_rpy());
        }
        insp::v1::ReportObstaclesReply known_reply;
        rpc.Call("/insp.v1.Mission/ReportObstacles", r, &known_reply);
      }
      insp::v1::StepRequest step;
      step.set_time_s(sim.time());
      ToProto(sim.state().head<3>(), step.mutable_state()->mutable_position());
      ToProto(sim.state().tail<3>(), step.mutable_state()->mutable_velocity());
      if (pending) {
        for (int t : pending->triangles) step.mutable_photo()->add_triangles(t);
        pending.reset();
      }
      insp::v1::StepReply cmd;
      rpc.Call("/insp.v1.Mission/Step", step, &cmd);
      for (const insp::v1::Event& e : cmd.events()) {
        insp::mission::Event ev;
        if (!insp::mission::ParseEventType(e.type(), &ev.type)) {  // e.g. log_error
          std::cerr << "\ninsp-sim: server: " << e.type() << ": " << e.detail() << "\n";
          continue;
        }
        ev.time_s = e.time_s();
        ev.segment = e.segment();
        ev.triangles.assign(e.triangles().begin(), e.triangles().end());
        ev.detail = e.detail();
        if (ev.type == insp::mission::Event::Type::kMissionDone) report.end = ev.detail;
        if (ev.type == insp::mission::Event::Type::kObstacleLearned) ++report.obstacles_learned;
        if (ev.type == insp::mission::Event::Type::kRepairPlanned) ++report.repairs;
        report.events.push_back(std::move(ev));
      }
      coverage_pct = cmd.coverage_gp_pct();
      if (cmd.done()) break;
      if (cmd.take_off_in_s() <= 0.0) {  // (a Step held for its take-off made no solve)
        solve_ms.push_back(1e3 * cmd.solve_time_s());
        report.solve_us.push_back(static_cast<int>(std::lround(1e6 * cmd.solve_time_s())));
      }
      if (cmd.take_photo()) {
        insp::geometry::CameraPose pose;
        pose.position = Vec3(cmd.photo().position().x(), cmd.photo().position().y(),
                             cmd.photo().position().z());
        pose.yaw = cmd.photo().yaw();
        pose.pitch = cmd.photo().pitch();
        pending = sim.TakePhoto(pose, coverage);
        last_photo = sim.time();
        // The photo's pose, for the report (the server's event carries no pose).
        insp::mission::Event ev;
        ev.type = insp::mission::Event::Type::kPhoto;
        ev.time_s = sim.time();
        ev.segment = cmd.segment();
        ev.pose = pose;
        ev.triangles = pending->triangles;
        ev.detail = "taken by the simulator";
        report.events.push_back(std::move(ev));
      }
      sim.Command(insp::mpc::Input(cmd.thrust_n(), cmd.roll(), cmd.pitch()), cmd.solve_time_s());
      sim.Advance(h);
      if (sim.time() >= next_sample) {
        insp::mission::MissionSample s;
        s.time_s = sim.time();
        s.coverage_gp_pct = coverage_pct;
        s.mesh_clearance_m = sim.mesh_clearance();
        s.obstacle_clearance_m = std::min(sim.obstacle_clearance(), 1e3);
        s.segment = cmd.segment();
        s.position = sim.state().head<3>();
        report.timeline.push_back(s);
        next_sample += 0.5;
        if (!quiet) {
          std::cerr << "\r" << std::fixed << std::setprecision(1) << scene << " " << method
                    << "  t " << sim.time() << " s  segment " << cmd.segment() + 1 << "/"
                    << started.segments << "  coverage " << coverage_pct << " %   " << std::flush;
        }
      }
    }
    if (!quiet) std::cerr << "\n";
    insp::v1::ReportReply final_report;
    rpc.Call("/insp.v1.Mission/Report", insp::v1::ReportRequest{}, &final_report);
    insp::v1::StopReply stopped;
    rpc.Call("/insp.v1.Mission/Stop", insp::v1::StopRequest{}, &stopped);
    report.coverage_gp_pct = final_report.coverage_gp_pct();
    report.coverage_feasible_pct = final_report.coverage_feasible_pct();
    report.coverage_mesh_pct = final_report.coverage_mesh_pct();
    report.infeasible_triangles = final_report.infeasible_triangles();
    report.score = final_report.score();
    report.photos = final_report.photos();
    report.complete = report.end == "complete" && report.coverage_feasible_pct >= 100.0 - 1e-9;
    report.duration_s = last_photo;
    insp::mission::AddSimulatorMetrics(sim, &report);
    insp::mission::SetSolveStats(solve_ms, &report.solve);
    if (!report_dir.empty()) {
      std::filesystem::create_directories(report_dir);
      std::ofstream(report_dir + "/report.json") << insp::mission::ReportToJson(report);
    }
    std::cout << std::fixed << std::setprecision(1) << scene << " " << method << ": "
              << (report.complete ? "complete" : report.end) << ", coverage "
              << report.coverage_gp_pct << " % of M_gp (" << report.coverage_feasible_pct
              << " % of the feasible set), " << report.duration_s << " s, " << report.collisions
              << " collisions, solve median " << std::setprecision(2) << report.solve.median_ms
              << " ms p99 " << report.solve.p99_ms << " ms, retries " << rpc.retries_used()
              << (report_dir.empty() ? "" : ", report " + report_dir + "/report.json") << "\n";
    return report.complete && report.collisions == 0 ? 0 : 1;
  } catch (const std::exception& e) {
    std::cerr << "insp-sim: error: " << e.what() << "\n";
    return 1;
  }
}
