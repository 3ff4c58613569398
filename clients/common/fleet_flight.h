// A fleet of simulated drones flying one inspection through inspectord (issue 17): the server
// plans the fleet (Mission/StartFleet) and deconflicts it; here each drone has a thread with a
// connection, a simulator on the true world and its sorties, one session each (Mission/Start
// with the fleet and the drone), the battery swap on the pad between them on the fleet's clock.
// `insp-sim --drones K` and `insp mission run SCENE --drones K --server` are this.
#pragma once

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "insp/geometry/world.h"
#include "insp/mission/fleet_report.h"
#include "insp/v1/mission.pb.h"
#include "rpc_client.h"
#include "server_flight.h"

namespace insp::client {

struct FleetFlightOptions {
  ServerFlightOptions flight;  // the scene and how every sortie flies (no resume)
  int drones = 2;
  // A fleet of an earlier run of the server to fly on (Mission/ResumeFleet) instead of a new
  // one: `flight`'s scene loaded again, the fleet's own drones and options (`drones`, the
  // battery and the margins here are not used).
  std::string resume_fleet;
  double battery_min = 20.0, reserve = 0.2;  // planner::FleetOptions
  double swap_time_s = 120.0;                // on the pad between two sorties
  double separation_margin = 0.5;            // kept between two drone spheres, m
  // A drone lost on purpose (tests, demonstrations): drone `lose_drone` stops stepping at fleet
  // time `lose_at_s` and its thread ends without a word — what the server sees of a killed
  // insp-sim or a drone out of radio range. −1: none.
  int lose_drone = -1;
  double lose_at_s = 0.0;
  bool record_paths = false;  // FleetFlight::paths: every drone's position at every period
  double timeout_s = 10.0;    // each request's, before a retry
  int retries = 3;
  CurveKeys curve;
  bool IsValid(std::string* why) const;
};

struct FleetFlight {
  mission::FleetReport report;  // as the in-process fleet's (report.json: FleetReportToJson)
  std::string fleet;            // its id on the server
  std::string fleet_json;       // the fleet plan (planner::FleetToJson)
  v1::FleetStatusReply status;  // the server's account at the end
  // With record_paths: per drone, (fleet time, position) at every period it flew.
  std::vector<std::vector<std::pair<double, geometry::Vec3>>> paths;
};

/// One drone's flight: its sorties' reports, and whether it was lost.
struct FleetDroneFlight {
  mission::FleetDroneReport report;
  std::vector<std::pair<double, geometry::Vec3>> path;  // with record_paths
  bool lost = false;  // lost on purpose (lose_drone) or declared lost by the server
};

/// Creates the world on the server (options.flight's scene) and starts the fleet there.
v1::StartFleetReply StartFleetOnServer(RpcClient& rpc, const FleetFlightOptions& options);

/// Flies drone `drone` of fleet `fleet` (this client's: its connection identity) on `endpoint`
/// to the fleet's end: its sorties one after the other, each a session; `truth` the true world
/// (the fleet's scene with all its obstacles). A process of its own per drone can do this
/// (`insp-sim --fleet ID --drone D`).
FleetDroneFlight FlyFleetDrone(const std::string& endpoint, const FleetFlightOptions& options,
                               const std::string& fleet, int drone,
                               std::shared_ptr<const geometry::World> truth);

/// Creates the world on the server (options.flight's scene, as the fleet started) and resumes
/// fleet options.resume_fleet there from the server's mission log.
v1::StartFleetReply ResumeFleetOnServer(RpcClient& rpc, const FleetFlightOptions& options);

/// Creates the world on the server at `endpoint`, starts the fleet (or resumes
/// options.resume_fleet), flies every drone's sorties to the fleet's end and assembles its
/// report (a resumed fleet's: the coverage and separation of all its sorties, the durations,
/// photos and collisions of those flown here). Throws std::invalid_argument for bad options,
/// RpcFailure for what the server refused, std::runtime_error when a drone's thread failed.
FleetFlight FlyFleetOnServer(const std::string& endpoint, const FleetFlightOptions& options);

}  // namespace insp::client
