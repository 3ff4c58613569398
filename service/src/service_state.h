// The state the handlers of World, Planner, Mission and Health share: the worlds (many at
// once, each shared read-only by the sessions flying on it), plans, and the mission sessions.
// ServiceState's functions are in the file of what they are about: worlds and uploads in
// world_service.cc, plans in planner_service.cc, sessions in sessions.cc.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "dispatcher.h"
#include "fleets.h"
#include "sent_files.h"
#include "insp/geometry/world.h"
#include "insp/mission/executive.h"
#include "insp/mission/log.h"
#include "insp/mission/run.h"
#include "insp/planner/plan.h"
#include "insp/service/server.h"
#include "insp/v1/mission.pb.h"
#include "insp/v1/world.pb.h"
#include "mission_view.h"

namespace insp::service {

using Clock = std::chrono::steady_clock;

struct LoadedWorld {
  uint64_t id = 0;
  std::shared_ptr<const geometry::World> world;  // what the planner and executives know
  std::shared_ptr<const geometry::World> truth;  // all obstacles (server-simulated missions)
  std::shared_ptr<const planner::Plan> plan;     // the default plan, computed on first use
  std::string owner;                             // the client that created it
  bool shared = false;                           // every client may see, plan and fly it
  std::string key;                               // its content and options (the same: reused)
};

struct Session {
  ~Session();        // stops and joins the simulator thread, if any
  std::mutex mutex;  // one request of a session at a time
  std::shared_ptr<const LoadedWorld> world;
  std::shared_ptr<const planner::Plan> plan;
  std::unique_ptr<mission::Executive> executive;  // null when the server simulates
  // Sensed obstacles (StartRequest.obstacles "sensed"): the range sensor the server's simulator
  // flies (simulate) and the one whose noise and range the perception is tuned to.
  std::optional<geometry::RangeSensorOptions> sensor;
  Clock::time_point last_used;
  std::string client;             // who started it (max_sessions_per_client)
  std::atomic<int> in_flight{0};  // its requests being served now
  // Replies of recent requests by request_id: a retried request gets the same reply, and a
  // retry arriving while its first copy is still served waits for that reply. Not under
  // `mutex`: a request refused or answered from here never waits for a Step being served.
  std::mutex replies_mutex;
  std::condition_variable replies_ready;
  std::list<std::pair<std::string, std::string>> replies;
  std::set<std::string> serving;  // request ids being served now
  int retries_waiting = 0;        // requests waiting for a copy in `serving`
  std::mutex view_mutex;
  MissionView view;
  // Server-simulated missions: the thread flying it, asked to stop by `stop`.
  std::thread runner;
  std::atomic<bool> stop{false}, running{false};
  // The mission log: its id (the token) and the seq of its next event. A mission stopped by
  // Mission/Stop ends there; one whose server went away (kill, restart) stays interrupted.
  std::string id;
  int64_t next_seq = 0;
  std::vector<mission::Event> unlogged;  // events a failed log write left, written next time
  std::atomic<bool> stopped_by_client{false};
  // Take-off spacing (take_off_spacing_s): until then Steps from rest hover (epoch: none).
  Clock::time_point take_off_at{};
  double hover_thrust_n = 0.0;
  // A sortie of a fleet's drone (null: a mission of its own): its Steps take their turn on the
  // fleet's clock (fleet_service.cc).
  std::shared_ptr<Fleet> fleet;
  int drone = -1;
};

class ServiceState {
 public:
  explicit ServiceState(const ServerConfig& config);
  void Register(Dispatcher* d);

  /// A request of a session being served, from Begin to Finish (or to its end: a request
  /// that threw is not cached, and its retries run it again).
  class Served {
   public:
    Served() = default;
    ~Served() { Finish({}, false); }
    Served(const Served&) = delete;
    Served& operator=(const Served&) = delete;
    /// `keep`: the reply is what a retry gets (else a retry runs again).
    void Finish(const std::string& reply, bool keep);

   private:
    friend class ServiceState;
    std::shared_ptr<Session> session_;  // null: nothing marked
    std::string request_id_;
  };
  /// The session of a token in memory, null if none (HandleRequest looks it up once for
  /// Begin and Admit).
  std::shared_ptr<Session> SessionIfAny(const std::string& token);
  /// True with the earlier reply when `request_id` of `session` was answered before (a retry
  /// arriving while its first copy is served waits for that, up to 60 s and at most
  /// max_in_flight_per_session retries at once); else marks it served and returns false.
  /// Nothing for no session or no request id.
  bool Begin(const std::shared_ptr<Session>& session, const std::string& request_id, Served* served,
             std::string* reply);
  /// Counts a request of `session` in flight until the returned token goes; RESOURCE_EXHAUSTED
  /// past max_in_flight_per_session (nothing is counted for no session). HandleRequest counts
  /// the requests that wait for the session (Step, ReportObstacles, Stop).
  std::shared_ptr<void> Admit(const std::shared_ptr<Session>& session);
  /// Drops sessions idle for longer than the configured timeout.
  void ExpireSessions();
  int sessions() const;
  int Flying() const;                               // missions in memory not done
  int SessionsOf(const std::string& client) const;  // running sessions a client started

 private:
  // The handlers of each API service, registered by Register (each in its <service>_service.cc).
  void RegisterHealthService(Dispatcher* d);
  void RegisterWorldService(Dispatcher* d);
  void RegisterPlannerService(Dispatcher* d);
  void RegisterMissionService(Dispatcher* d);
  void RegisterFleetService(Dispatcher* d);  // Mission/StartFleet, FleetStatus

  // Fleets (fleet_service.cc).
  /// A fleet of `client` (NOT_FOUND naming it otherwise: another client's is not there to it).
  std::shared_ptr<Fleet> FleetFor(const std::string& client, const std::string& id);
  /// A drone's next sortie: its plan and start time; no plan: none now (`done`: nor later).
  struct SortieSlot {
    std::shared_ptr<const planner::Plan> plan;
    double start_s = 0.0;
    int sortie = 0;
    bool done = false;
  };
  /// INVALID_ARGUMENT for a drone not in the fleet, FAILED_PRECONDITION for a lost one,
  /// ALREADY_EXISTS while it flies a sortie.
  SortieSlot NextSortie(Fleet& fleet, int drone);
  /// The sortie NextSortie gave is flown by `session` from now (ALREADY_EXISTS if another
  /// request took it meanwhile).
  void BeginSortie(Fleet& fleet, int drone, const std::string& session, double start_s);
  /// Before a fleet session's Step at time t: its turn, and the moving spheres set on its
  /// executive (true); false with `reply` a fleet_wait when the turn did not come. Declares the
  /// drones it waits for lost when they have been silent for fleet_lost_after_s.
  bool FleetTurn(Session& s, double t, mission::Executive& e, v1::StepReply* reply);
  /// After a fleet session's Step: its state and prediction in the traffic, its photos in the
  /// fleet's coverage, and when `done` its landing (the swap, then its next sortie).
  void FleetFlew(Session& s, double t, const mpc::State& x, const mission::Executive& e,
                 const std::vector<mission::Event>& events, bool done);
  /// A fleet session stopped by its client before its sortie ended: the drone is lost.
  void FleetSessionStopped(Session& s);
  void DeclareLostDrones(Fleet& fleet, const std::vector<int>& drones);
  /// (fleet's mutex held, or not yet shared) Writes its state to the mission log (if any);
  /// throws MissionLogError. SaveFleetOrNote: a failure is a note and a line on stderr (the
  /// fleet flies on; a restart would not know of the change).
  void SaveFleet(Fleet& fleet);
  void SaveFleetOrNote(Fleet& fleet);
  /// Adds a fleet to those the server holds (RESOURCE_EXHAUSTED past kFleetsKept flying).
  void Keep(const std::shared_ptr<Fleet>& fleet);
  /// Drops a fleet Keep added (its StartFleet failed after).
  void Forget(const std::string& fleet);
  /// (fleet's mutex held) A StartFleet or ResumeFleet reply; `time_s` its drones go on from.
  void Answer(const Fleet& fleet, double time_s, v1::StartFleetReply* reply) const;
  /// A fleet from its mission-log record on world `w` (its hash checked by the caller): its
  /// sorties' coverage, each drone's sorties left with an interrupted sortie's rest first (after
  /// a battery swap), and the fleet time it goes on from; the interrupted sorties to end in the
  /// log once its state is saved. Writes nothing. DATA_LOSS naming what the log got wrong.
  struct LoggedFleet {
    std::shared_ptr<Fleet> fleet;
    double resume_at = 0.0;
    std::vector<std::string> to_end;
  };
  LoggedFleet FleetFromLog(const mission::FleetRecord& logged, const std::string& client,
                           const std::shared_ptr<const LoadedWorld>& w);

  // Worlds, data_dirs and uploads (world_service.cc).
  /// A world a client may use: `world_id`, or with 0 its current world (the last it created,
  /// else the start-up scene). NOT_FOUND naming it when unknown, deleted, evicted or another
  /// client's private world; FAILED_PRECONDITION when 0 names none.
  /// `viewing`: only to look at it (Info, Mesh, Get, List), which ws_viewers_see_all_worlds
  /// opens to browsers. `pin`: the world is not evicted or deleted while it is held (a Start
  /// holds it until its mission is registered, which then keeps it).
  std::shared_ptr<const LoadedWorld> WorldFor(const std::string& client, uint64_t world_id,
                                              bool viewing = false,
                                              std::shared_ptr<void>* pin = nullptr);
  std::vector<std::shared_ptr<const LoadedWorld>> VisibleWorlds(const std::string& client) const;
  /// NOT_FOUND as WorldFor; PERMISSION_DENIED for a shared world of another client;
  /// FAILED_PRECONDITION while a running mission flies on it.
  void DeleteWorld(const std::string& client, uint64_t world_id);
  /// A world from a built-in scene or a mesh (LoadMesh's fields), the client's current one from
  /// then on; the same content and options again is the world already there.
  std::shared_ptr<const LoadedWorld> CreateFromScene(const std::string& scene, bool obstacles_known,
                                                     const std::string& client, bool shared);
  std::shared_ptr<const LoadedWorld> CreateFromMesh(const v1::LoadMeshRequest& request,
                                                    const std::string& client, bool shared);
  /// A world file and the files it names (WorldBundle), read from a private folder and
  /// nothing else; its obstacles in the truth, and known unless the bundle says otherwise.
  std::shared_ptr<const LoadedWorld> CreateFromBundle(const v1::WorldBundle& bundle,
                                                      const std::string& client, bool shared);
  /// The bytes `client` sent with UploadPart as `upload_id` (taken: NOT_FOUND after that).
  std::string TakeUpload(const std::string& client, const std::string& upload_id);
  /// Writes a request's files into `sent`; returns what makes them the same content.
  std::string AddSentFiles(const std::string& client,
                           const google::protobuf::RepeatedPtrField<v1::BundleFile>& files,
                           SentFiles* sent);
  /// The world of `client` with this key (made its current one), null if none. Locks.
  std::shared_ptr<const LoadedWorld> Known(const std::string& client, bool shared,
                                           const std::string& key);
  bool Visible(const LoadedWorld& w, const std::string& client, bool viewing = false) const;
  bool Flown(uint64_t world_id) const;  // a running mission flies on it (mutex_ held)
  void Forget(uint64_t world_id);       // the world, its plans, who had it current (mutex_ held)
  /// A path a request names, resolved inside data_dirs (realpath); PERMISSION_DENIED outside
  /// them (whether or not it exists there), NOT_FOUND for a missing file inside.
  std::string DataPath(const std::string& requested) const;
  /// Adds `world` (a new world_id), shared read-only from then on, as `client`'s current world;
  /// evicts the least recently used worlds no running mission flies on to stay within
  /// max_worlds and max_world_triangles, RESOURCE_EXHAUSTED naming the setting when it cannot.
  std::shared_ptr<const LoadedWorld> Install(std::shared_ptr<const geometry::World> world,
                                             std::shared_ptr<const geometry::World> truth,
                                             const std::string& client, bool shared,
                                             const std::string& key);

  // Plans (planner_service.cc).
  /// The world a plan is of, if `client` may see it (else NOT_FOUND naming the plan).
  uint64_t WorldOfPlan(const std::string& client, uint64_t plan_id);
  /// A plan `client` may see and its world's id (else NOT_FOUND naming the plan, as WorldOfPlan).
  std::pair<uint64_t, std::shared_ptr<const planner::Plan>> VisiblePlan(const std::string& client,
                                                                        uint64_t plan_id);
  std::shared_ptr<const planner::Plan> PlanFor(const std::shared_ptr<const LoadedWorld>& w,
                                               uint64_t plan_id);

  // Sessions (sessions.cc).
  /// NOT_FOUND if none — or, with `client`, if another client started it.
  std::shared_ptr<Session> FindSession(const std::string& token,
                                       const std::optional<std::string>& client = std::nullopt);
  /// A session or, for viewers, a stopped one kept read-only (NOT_FOUND if neither).
  std::shared_ptr<Session> FindViewable(const std::string& token);
  /// Flies a session's mission in the simulator on its own thread (Start with simulate).
  void StartSimulation(const std::shared_ptr<Session>& session,
                       std::shared_ptr<const planner::Plan> plan,
                       const mission::ExecutiveOptions& options, double speed,
                       std::optional<mission::ResumePoint> resume = std::nullopt);
  /// A place for one more mission, held until the returned token goes (the mission is
  /// registered by then); RESOURCE_EXHAUSTED, with the reason, past max_missions,
  /// max_sessions or max_sessions_per_client.
  std::shared_ptr<void> Reserve(const std::string& client);
  /// A mission's take-off time: take_off_spacing_s after the previous one's, or now.
  Clock::time_point TakeOffSlot();
  /// Appends a session's events (and any a failed write left) to the mission log (if any)
  /// with the executive's totals; the error text when that failed (the mission goes on; the
  /// server's log says so). Called before the view, the telemetry or the reply shows them.
  std::string LogEvents(Session& s, const std::vector<mission::Event>& events,
                        const mission::Executive& executive);
  void LogEnd(const Session& s, const std::string& end);
  /// A mission only the log holds (an earlier run of the server), read-only: its view and
  /// plan, no world (nullptr if the log has none by that id).
  std::shared_ptr<Session> FromLog(const std::string& token);

  ServerConfig config_;
  // Declared before the sessions: their simulator threads write to it until they are joined.
  std::unique_ptr<mission::MissionLog> log_;
  Clock::time_point started_ = Clock::now();
  mutable std::mutex mutex_;  // worlds_, current_, used_, pinned_, plans_, sessions_, uploads_
  std::map<uint64_t, std::shared_ptr<const LoadedWorld>> worlds_;
  std::map<std::string, uint64_t> current_;     // each client's current world
  std::map<uint64_t, Clock::time_point> used_;  // when each world was last used (eviction)
  std::map<uint64_t, int> pinned_;              // worlds held by WorldFor's pins (never evicted)
  uint64_t default_world_ = 0;                  // the start-up scene (shared; never evicted)
  uint64_t next_world_id_ = 1, next_plan_id_ = 1;
  std::map<uint64_t, std::pair<uint64_t, std::shared_ptr<const planner::Plan>>> plans_;
  std::map<std::string, std::shared_ptr<Session>> sessions_;
  std::map<std::string, std::shared_ptr<Fleet>> fleets_;  // by id
  // Stopped missions, read-only for viewers (Watch, Status, Report, List): the most recent
  // kStoppedKept, each until it has been idle for the session timeout.
  std::list<std::pair<std::string, std::shared_ptr<Session>>> stopped_;
  struct Upload {
    std::string data;
    Clock::time_point last_used;
  };
  std::map<std::string, Upload> uploads_;   // UploadPart, by upload_id
  std::mutex plan_mutex_;                   // one default plan computation at a time
  std::mutex resume_mutex_;                 // one Resume at a time
  std::mutex admission_mutex_;              // Reserve
  std::mutex take_off_mutex_;               // next_take_off_
  Clock::time_point next_take_off_{};       // the next free take-off slot
  int starting_ = 0;                        // missions reserved, not registered yet
  std::map<std::string, int> starting_of_;  // the same per client
};

}  // namespace insp::service
