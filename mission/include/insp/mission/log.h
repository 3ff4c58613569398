// The durable mission log (SPEC §5.5, issue 8): one SQLite database per server (WAL journal,
// synchronous=FULL, so a committed event survives kill -9 and power loss) holding, per
// mission, what it was flown on (scene, world and plan content hashes, the plan itself) and
// an append-only list of numbered events: photos (time, pose, triangles newly covered),
// segments done, obstacles learned, triangles declared infeasible, how it ended. An event's
// number is its id: appending one that is already there changes nothing. A mission's
// Progress, its coverage and its report are computed from the log alone.
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "insp/geometry/mesh.h"
#include "insp/mission/events.h"

struct sqlite3;

namespace insp::mission {

/// The log cannot be opened, is not a mission log, or a write failed; the message names the
/// file and SQLite's reason.
class MissionLogError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// What a mission is flown on, written once when it starts.
struct MissionRecord {
  std::string id;  // the session token
  std::string scene, method, client;
  bool simulated = false;
  double speed = 0.0, time_budget_s = 0.0;
  // How it learns obstacles ("oracle" or "sensed") and, sensed, its range sensor's σ and range
  // (a record without them, from before sensing, is "oracle").
  std::string obstacles = "oracle";
  double sensor_noise_sigma_m = 0.0, sensor_range_m = 0.0;
  // A fleet's sortie: the fleet's id and the drone (empty, -1: a mission of its own).
  std::string fleet;
  int drone = -1;
  double started_unix = 0.0;
  std::string world_hash, plan_hash;  // ContentHash of the world and of the plan's JSON
  std::string plan_json;
  geometry::Vec3 home = geometry::Vec3::Zero();
  int triangles = 0, segments = 0;
  // Read back: the end End() recorded (empty: none), why the record could not be read.
  std::string end, damaged;
};

/// A fleet (issue 17) as the log keeps it: who started it, on which world and global plan, and
/// its state — the server's JSON of its drones, their sorties left and the sortie sessions
/// flown (each a mission of its own in the log) — rewritten whenever it changes (a sortie
/// begun or landed, a drone lost), so that a server started again on the log flies it on.
struct FleetRecord {
  std::string id, client;
  std::string world_hash, plan_json;  // WorldHash of its world; the global plan's JSON
  std::string plan_hash;              // ContentHash(plan_json) (empty when saved: computed)
  std::string state_json;
  double started_unix = 0.0;
};

/// A mission's coverage and score at some moment.
struct Totals {
  double coverage_gp_pct = 0.0, coverage_feasible_pct = 0.0, coverage_mesh_pct = 0.0;
  double score = 0.0;
  int photos = -1;  // photos taken by then (< 0: not recorded)
};

/// One logged event, with the mission's totals right after it.
struct LoggedEvent {
  int64_t seq = 0;  // its id within the mission: 0, 1, 2, …
  Event event;
  Totals totals;
};

/// A mission as its log tells it.
struct LoggedMission {
  MissionRecord record;
  Progress progress;
  std::vector<std::pair<double, geometry::CameraPose>> photos;  // (time, pose)
  Totals totals;        // after the last event (score: progress.score)
  double time_s = 0.0;  // of the last event
  // Where to go on from: the last photo's pose (the drone hovered there), else home, and when.
  geometry::Vec3 resume_position = geometry::Vec3::Zero();
  double resume_time_s = 0.0;
  bool done = false;
  std::string end;  // complete, time budget spent, stopped, error: …; empty = interrupted
  int64_t events = 0;
  std::string damaged;        // Missions(): why its events could not be read (else empty)
  std::string State() const;  // "done", "stopped", "interrupted", "damaged"
};

/// FNV-1a 64 of bytes, as 16 hex digits.
std::string ContentHash(const std::string& bytes);
/// The hash of what a mission flies on: the mesh (vertices, faces) and the obstacles known.
std::string WorldHash(const geometry::TriangleMesh& mesh,
                      const std::vector<geometry::Ellipsoid>& obstacles);

class MissionLog {
 public:
  /// Opens (`create`: or creates) the log at `path`. Throws MissionLogError when the file is
  /// missing (and not `create`), its directory does not exist, or it is not a mission log.
  MissionLog(const std::string& path, bool create);
  ~MissionLog();
  MissionLog(const MissionLog&) = delete;
  MissionLog& operator=(const MissionLog&) = delete;

  const std::string& path() const { return path_; }
  /// Records a mission's start; a second call with the same record changes nothing, one with
  /// the same id and another world or plan is refused (std::invalid_argument).
  void Begin(const MissionRecord& record);
  /// Appends an event of a begun mission, committed when this returns. False when an event
  /// with this seq is already there (nothing changes).
  bool Append(const std::string& mission, const LoggedEvent& event);
  /// A mission's end that is not an executive event (stopped, error: …).
  void End(const std::string& mission, const std::string& end);
  /// Every mission, oldest first, summarised from its events.
  std::vector<LoggedMission> Missions();
  /// One mission (nullopt if the log has none by that id).
  std::optional<LoggedMission> Mission(const std::string& id);
  /// The seq the next event of `mission` gets (0 for none yet).
  int64_t NextSeq(const std::string& mission);
  /// Appends events[from…] as seqs *next_seq, *next_seq + 1, … (advanced), each with `totals`;
  /// a photo that covered nothing new is left out (its count is in `totals`).
  void AppendAll(const std::string& mission, const std::vector<Event>& events, size_t from,
                 const Totals& totals, int64_t* next_seq);
  /// Records a fleet, or its new state when it is there (its client, world and plan stay as
  /// first recorded: another is refused, std::invalid_argument); committed when this returns.
  void SaveFleet(const FleetRecord& fleet);
  /// A fleet (nullopt if the log has none by that id).
  std::optional<FleetRecord> Fleet(const std::string& id);
  /// What a committed event's durability rests on, read back by PRAGMA on the log's own
  /// connection: journal_mode ("wal") and synchronous (2: FULL).
  struct Settings {
    std::string journal_mode;
    int64_t synchronous = -1;
  };
  Settings settings();

 private:
  void Open(bool create);  // checks or creates the schema
  bool AppendLocked(const std::string& mission, const LoggedEvent& event);
  std::optional<LoggedMission> Load(const MissionRecord& record);
  std::vector<MissionRecord> Records(const std::string& where_id);
  [[noreturn]] void Fail(const std::string& what) const;
  void Exec(const std::string& sql);
  int64_t Integer(const std::string& sql);  // the first column of the first row

  std::string path_;
  sqlite3* db_ = nullptr;
  std::mutex mutex_;  // one statement at a time on the connection
};

}  // namespace insp::mission
