#include "insp/mission/log.h"

#include <sqlite3.h>

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>

namespace insp::mission {
namespace {

using nlohmann::json;

constexpr int kApplicationId = 0x494E5350;  // "INSP"
constexpr int kSchemaVersion = 1;
constexpr int kMaxTriangles = 50'000'000;  // a record claiming more is damaged
constexpr const char* kFleetsTable =
    "CREATE TABLE IF NOT EXISTS fleets(id TEXT PRIMARY KEY, client TEXT NOT NULL, "
    "world_hash TEXT NOT NULL, plan_hash TEXT NOT NULL, plan_json TEXT NOT NULL, "
    "state TEXT NOT NULL, "
    "started_unix REAL NOT NULL)";

// A prepared statement, finalised when it goes.
class Statement {
 public:
  Statement(sqlite3* db, const std::string& sql) {
    if (sqlite3_prepare_v2(db, sql.c_str(), -1, &stmt_, nullptr) != SQLITE_OK) stmt_ = nullptr;
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  bool ok() const { return stmt_ != nullptr; }
  void Bind(int i, const std::string& text) {
    sqlite3_bind_text(stmt_, i, text.data(), static_cast<int>(text.size()), SQLITE_TRANSIENT);
  }
  void Bind(int i, int64_t v) { sqlite3_bind_int64(stmt_, i, v); }
  void Bind(int i, double v) { sqlite3_bind_double(stmt_, i, v); }
  int Step() { return sqlite3_step(stmt_); }
  std::string Text(int i) const {
    const unsigned char* t = sqlite3_column_text(stmt_, i);
    return t ? std::string(reinterpret_cast<const char*>(t),
                           static_cast<size_t>(sqlite3_column_bytes(stmt_, i)))
             : std::string();
  }
  int64_t Int(int i) const { return sqlite3_column_int64(stmt_, i); }
  bool Null(int i) const { return sqlite3_column_type(stmt_, i) == SQLITE_NULL; }
  sqlite3_stmt* get() const { return stmt_; }

 private:
  sqlite3_stmt* stmt_ = nullptr;
};

json ToJson(const geometry::Vec3& v) { return {v.x(), v.y(), v.z()}; }

geometry::Vec3 Vec3From(const json& j) {
  return geometry::Vec3(j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>());
}

json RecordJson(const MissionRecord& r) {
  return {{"scene", r.scene},
          {"method", r.method},
          {"client", r.client},
          {"simulated", r.simulated},
          {"speed", r.speed},
          {"time_budget_s", r.time_budget_s},
          {"obstacles", r.obstacles},
          {"sensor_noise_sigma_m", r.sensor_noise_sigma_m},
          {"sensor_range_m", r.sensor_range_m},
          {"fleet", r.fleet},
          {"drone", r.drone},
          {"started_unix", r.started_unix},
          {"home", ToJson(r.home)},
          {"triangles", r.triangles},
          {"segments", r.segments}};
}

json EventJson(const LoggedEvent& e) {
  json j = {{"segment", e.event.segment},
            {"triangles", e.event.triangles},
            {"detail", e.event.detail},
            {"coverage_gp_pct", e.totals.coverage_gp_pct},
            {"coverage_feasible_pct", e.totals.coverage_feasible_pct},
            {"coverage_mesh_pct", e.totals.coverage_mesh_pct},
            {"score", e.totals.score}};
  if (e.totals.photos >= 0) j["photos"] = e.totals.photos;
  if (e.event.type == Event::Type::kPhoto) {
    j["pose"] = {{"position", ToJson(e.event.pose.position)},
                 {"yaw", e.event.pose.yaw},
                 {"pitch", e.event.pose.pitch}};
  }
  if (e.event.type == Event::Type::kObstacleLearned) {
    const geometry::Ellipsoid& o = e.event.obstacle;
    json rotation = json::array();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) rotation.push_back(o.rotation(r, c));
    j["obstacle"] = {{"centre", ToJson(o.centre)},
                     {"radii", ToJson(o.radii)},
                     {"rotation", rotation},
                     {"name", o.name}};
  }
  return j;
}

geometry::Ellipsoid ObstacleFrom(const json& j) {
  geometry::Ellipsoid o;
  o.centre = Vec3From(j.at("centre"));
  o.radii = Vec3From(j.at("radii"));
  const json& rotation = j.at("rotation");
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) o.rotation(r, c) = rotation.at(3 * r + c).get<double>();
  o.name = j.at("name").get<std::string>();
  o.Validate();
  return o;
}

void Fnv(const void* data, size_t size, uint64_t* h) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < size; ++i) {
    *h ^= p[i];
    *h *= 1099511628211ull;
  }
}

std::string Hex(uint64_t h) {
  static const char* digits = "0123456789abcdef";
  std::string out(16, '0');
  for (int i = 15; i >= 0; --i, h >>= 4) out[static_cast<size_t>(i)] = digits[h & 15u];
  return out;
}

constexpr uint64_t kFnvOffset = 14695981039346656037ull;

}  // namespace

std::string LoggedMission::State() const {
  if (!damaged.empty()) return "damaged";
  if (!done) return "interrupted";
  return end == "stopped" ? "stopped" : "done";
}

std::string ContentHash(const std::string& bytes) {
  uint64_t h = kFnvOffset;
  Fnv(bytes.data(), bytes.size(), &h);
  return Hex(h);
}

std::string WorldHash(const geometry::TriangleMesh& mesh,
                      const std::vector<geometry::Ellipsoid>& obstacles) {
  uint64_t h = kFnvOffset;
  for (const geometry::Vec3& v : mesh.vertices()) Fnv(v.data(), 3 * sizeof(double), &h);
  for (const auto& f : mesh.faces()) Fnv(f.data(), sizeof(f), &h);
  for (const geometry::Ellipsoid& o : obstacles) {
    Fnv(o.centre.data(), 3 * sizeof(double), &h);
    Fnv(o.radii.data(), 3 * sizeof(double), &h);
    Fnv(o.rotation.data(), 9 * sizeof(double), &h);
  }
  return Hex(h);
}

MissionLog::MissionLog(const std::string& path, bool create) : path_(path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    if (!create) throw MissionLogError("mission log " + path + ": no such file");
    const fs::path dir = fs::path(path).parent_path();
    if (!dir.empty() && !fs::is_directory(dir, ec))
      throw MissionLogError("mission log " + path + ": directory " + dir.string() +
                            " does not exist");
  } else if (!fs::is_regular_file(path, ec)) {
    throw MissionLogError("mission log " + path + ": not a regular file");
  }
  const int flags =
      SQLITE_OPEN_READWRITE | SQLITE_OPEN_FULLMUTEX | (create ? SQLITE_OPEN_CREATE : 0);
  try {
    if (sqlite3_open_v2(path.c_str(), &db_, flags, nullptr) != SQLITE_OK) Fail("cannot open");
    sqlite3_busy_timeout(db_, 5000);
    Open(create);
  } catch (...) {
    sqlite3_close_v2(db_);
    db_ = nullptr;
    throw;
  }
}

void MissionLog::Open(bool create) {
  // The first read tells a file that is not SQLite ("file is not a database").
  const int64_t id = Integer("PRAGMA application_id");
  if (id == 0 && Integer("SELECT count(*) FROM sqlite_master") == 0) {  // a new file
    if (!create) throw MissionLogError("mission log " + path_ + ": empty, not a mission log");
    Exec("PRAGMA journal_mode=WAL");
    // One transaction: a crash leaves an empty file or a whole schema, nothing between.
    Exec("BEGIN IMMEDIATE");
    Exec("PRAGMA application_id=" + std::to_string(kApplicationId));
    Exec("PRAGMA user_version=" + std::to_string(kSchemaVersion));
    Exec(
        "CREATE TABLE missions(id TEXT PRIMARY KEY, world_hash TEXT NOT NULL, "
        "plan_hash TEXT NOT NULL, plan_json TEXT NOT NULL, record TEXT NOT NULL, end TEXT)");
    Exec(
        "CREATE TABLE events(mission TEXT NOT NULL REFERENCES missions(id), "
        "seq INTEGER NOT NULL, type TEXT NOT NULL, time_s REAL NOT NULL, payload TEXT NOT NULL, "
        "PRIMARY KEY(mission, seq)) WITHOUT ROWID");
    Exec(kFleetsTable);
    Exec("COMMIT");
  } else if (id != kApplicationId) {
    throw MissionLogError("mission log " + path_ +
                          ": an SQLite database, but not a mission log (application_id " +
                          std::to_string(id) + ")");
  } else {
    const int64_t version = Integer("PRAGMA user_version");
    if (version != kSchemaVersion)
      throw MissionLogError("mission log " + path_ + ": schema version " + std::to_string(version) +
                            ", this server reads " + std::to_string(kSchemaVersion));
    Exec("PRAGMA journal_mode=WAL");
    Exec(kFleetsTable);  // a log from before fleets were kept gets the table, nothing else
  }
  Exec("PRAGMA synchronous=FULL");
  Exec("PRAGMA foreign_keys=ON");
  Statement check(db_, "PRAGMA quick_check");
  if (!check.ok() || check.Step() != SQLITE_ROW) Fail("cannot check");
  if (check.Text(0) != "ok")
    throw MissionLogError("mission log " + path_ + ": damaged (" + check.Text(0) + ")");
}

int64_t MissionLog::Integer(const std::string& sql) {
  Statement s(db_, sql);
  if (!s.ok() || s.Step() != SQLITE_ROW) Fail("cannot read");
  return s.Int(0);
}

MissionLog::Settings MissionLog::settings() {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement mode(db_, "PRAGMA journal_mode");
  if (!mode.ok() || mode.Step() != SQLITE_ROW) Fail("cannot read");
  return {mode.Text(0), Integer("PRAGMA synchronous")};
}

MissionLog::~MissionLog() { sqlite3_close_v2(db_); }

void MissionLog::Fail(const std::string& what) const {
  throw MissionLogError("mission log " + path_ + ": " + what + ": " +
                        (db_ ? sqlite3_errmsg(db_) : "out of memory"));
}

void MissionLog::Exec(const std::string& sql) {
  char* error = nullptr;
  if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &error) != SQLITE_OK) {
    const std::string why = error ? error : sqlite3_errmsg(db_);
    sqlite3_free(error);
    throw MissionLogError("mission log " + path_ + ": " + why);
  }
}

void MissionLog::Begin(const MissionRecord& r) {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement find(db_, "SELECT world_hash, plan_hash FROM missions WHERE id = ?1");
  if (!find.ok()) Fail("cannot read");
  find.Bind(1, r.id);
  if (find.Step() == SQLITE_ROW) {
    if (find.Text(0) != r.world_hash || find.Text(1) != r.plan_hash)
      throw std::invalid_argument("mission " + r.id + " is in the log with another world or plan");
    return;
  }
  Statement insert(db_,
                   "INSERT INTO missions(id, world_hash, plan_hash, plan_json, record) "
                   "VALUES(?1, ?2, ?3, ?4, ?5)");
  if (!insert.ok()) Fail("cannot write");
  insert.Bind(1, r.id);
  insert.Bind(2, r.world_hash);
  insert.Bind(3, r.plan_hash);
  insert.Bind(4, r.plan_json);
  insert.Bind(5, RecordJson(r).dump());
  if (insert.Step() != SQLITE_DONE) Fail("cannot write mission " + r.id);
}

bool MissionLog::Append(const std::string& mission, const LoggedEvent& e) {
  std::lock_guard<std::mutex> lock(mutex_);
  return AppendLocked(mission, e);
}

bool MissionLog::AppendLocked(const std::string& mission, const LoggedEvent& e) {
  Statement insert(db_,
                   "INSERT OR IGNORE INTO events(mission, seq, type, time_s, payload) "
                   "VALUES(?1, ?2, ?3, ?4, ?5)");
  if (!insert.ok()) Fail("cannot write");
  insert.Bind(1, mission);
  insert.Bind(2, e.seq);
  insert.Bind(3, std::string(ToString(e.event.type)));
  insert.Bind(4, e.event.time_s);
  insert.Bind(5, EventJson(e).dump(-1, ' ', false, json::error_handler_t::replace));
  if (insert.Step() != SQLITE_DONE) Fail("cannot write an event of mission " + mission);
  return sqlite3_changes(db_) > 0;
}

void MissionLog::AppendAll(const std::string& mission, const std::vector<Event>& events,
                           size_t from, const Totals& totals, int64_t* next_seq) {
  // A photo that covered nothing new is not a row: what a resume needs of it (the count)
  // travels in the totals of the next event written.
  std::vector<const Event*> kept;
  for (size_t i = from; i < events.size(); ++i) {
    if (events[i].type == Event::Type::kPhoto && events[i].triangles.empty()) continue;
    kept.push_back(&events[i]);
  }
  if (kept.empty()) return;
  std::lock_guard<std::mutex> lock(mutex_);
  Exec("BEGIN IMMEDIATE");  // one commit (one fsync) for a step's events
  try {
    for (size_t i = 0; i < kept.size(); ++i) {
      LoggedEvent e;
      e.seq = *next_seq + static_cast<int64_t>(i);
      e.event = *kept[i];
      e.totals = totals;
      AppendLocked(mission, e);
    }
    Exec("COMMIT");
  } catch (...) {
    sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
    throw;
  }
  *next_seq += static_cast<int64_t>(kept.size());
}

void MissionLog::End(const std::string& mission, const std::string& end) {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement update(db_, "UPDATE missions SET end = ?2 WHERE id = ?1 AND end IS NULL");
  if (!update.ok()) Fail("cannot write");
  update.Bind(1, mission);
  update.Bind(2, end);
  if (update.Step() != SQLITE_DONE) Fail("cannot write the end of mission " + mission);
}

int64_t MissionLog::NextSeq(const std::string& mission) {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement max(db_, "SELECT max(seq) FROM events WHERE mission = ?1");
  if (!max.ok()) Fail("cannot read");
  max.Bind(1, mission);
  if (max.Step() != SQLITE_ROW) Fail("cannot read");
  return max.Null(0) ? 0 : max.Int(0) + 1;
}

void MissionLog::SaveFleet(const FleetRecord& f) {
  std::lock_guard<std::mutex> lock(mutex_);
  const std::string plan_hash = f.plan_hash.empty() ? ContentHash(f.plan_json) : f.plan_hash;
  bool there = false;
  {  // (finalised before the write: its commit is the write's own)
    Statement find(db_, "SELECT client, world_hash, plan_hash FROM fleets WHERE id = ?1");
    if (!find.ok()) Fail("cannot read");
    find.Bind(1, f.id);
    there = find.Step() == SQLITE_ROW;
    if (there &&
        (find.Text(0) != f.client || find.Text(1) != f.world_hash || find.Text(2) != plan_hash))
      throw std::invalid_argument("fleet " + f.id +
                                  " is in the log with another client, world or plan");
  }
  Statement write(db_, there ? "UPDATE fleets SET state = ?2 WHERE id = ?1"
                             : "INSERT INTO fleets(id, state, client, world_hash, plan_hash, "
                               "plan_json, started_unix) VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?7)");
  if (!write.ok()) Fail("cannot write");
  write.Bind(1, f.id);
  write.Bind(2, f.state_json);
  if (!there) {
    write.Bind(3, f.client);
    write.Bind(4, f.world_hash);
    write.Bind(5, plan_hash);
    write.Bind(6, f.plan_json);
    write.Bind(7, f.started_unix);
  }
  if (write.Step() != SQLITE_DONE) Fail("cannot write fleet " + f.id);
}

std::optional<FleetRecord> MissionLog::Fleet(const std::string& id) {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement select(db_,
                   "SELECT client, world_hash, plan_json, state, started_unix, plan_hash "
                   "FROM fleets WHERE id = ?1");
  if (!select.ok()) Fail("cannot read");
  select.Bind(1, id);
  const int rc = select.Step();
  if (rc == SQLITE_DONE) return std::nullopt;
  if (rc != SQLITE_ROW) Fail("cannot read");
  FleetRecord f;
  f.id = id;
  f.client = select.Text(0);
  f.world_hash = select.Text(1);
  f.plan_json = select.Text(2);
  f.state_json = select.Text(3);
  f.started_unix = sqlite3_column_double(select.get(), 4);
  f.plan_hash = select.Text(5);
  return f;
}

std::vector<MissionRecord> MissionLog::Records(const std::string& where_id) {
  Statement select(db_, std::string("SELECT id, world_hash, plan_hash, plan_json, record, end "
                                    "FROM missions") +
                            (where_id.empty() ? "" : " WHERE id = ?1") + " ORDER BY rowid");
  if (!select.ok()) Fail("cannot read");
  if (!where_id.empty()) select.Bind(1, where_id);
  std::vector<MissionRecord> out;
  int rc;
  while ((rc = select.Step()) == SQLITE_ROW) {
    MissionRecord r;
    r.id = select.Text(0);
    r.world_hash = select.Text(1);
    r.plan_hash = select.Text(2);
    r.plan_json = select.Text(3);
    r.end = select.Text(5);  // NULL: none
    try {
      const json j = json::parse(select.Text(4));
      r.scene = j.at("scene").get<std::string>();
      r.method = j.at("method").get<std::string>();
      r.client = j.at("client").get<std::string>();
      r.simulated = j.at("simulated").get<bool>();
      r.speed = j.at("speed").get<double>();
      r.time_budget_s = j.at("time_budget_s").get<double>();
      r.obstacles = j.value("obstacles", std::string("oracle"));
      r.sensor_noise_sigma_m = j.value("sensor_noise_sigma_m", 0.0);
      r.sensor_range_m = j.value("sensor_range_m", 0.0);
      r.fleet = j.value("fleet", std::string());
      r.drone = j.value("drone", -1);
      r.started_unix = j.at("started_unix").get<double>();
      r.home = Vec3From(j.at("home"));
      r.triangles = j.at("triangles").get<int>();
      r.segments = j.at("segments").get<int>();
      if (r.triangles < 0 || r.triangles > kMaxTriangles || r.segments < 0 ||
          r.segments > kMaxTriangles)
        r.damaged = "mission log " + path_ + ": mission " + r.id + ": " +
                    std::to_string(r.triangles) + " triangles, " + std::to_string(r.segments) +
                    " segments";
    } catch (const json::exception& e) {  // Load says so; the other missions still read
      r.damaged = "mission log " + path_ + ": mission " + r.id + ": " + e.what();
    }
    out.push_back(std::move(r));
  }
  if (rc != SQLITE_DONE) Fail("cannot read");
  return out;
}

std::optional<LoggedMission> MissionLog::Load(const MissionRecord& r) {
  if (!r.damaged.empty()) throw MissionLogError(r.damaged);
  LoggedMission m;
  m.record = r;
  m.resume_position = r.home;
  m.done = !r.end.empty();  // an end that is no executive event (stopped, error: …)
  m.end = r.end;
  Statement select(db_,
                   "SELECT seq, type, time_s, payload FROM events WHERE mission = ?1 ORDER BY seq");
  if (!select.ok()) Fail("cannot read");
  select.Bind(1, r.id);
  std::vector<char> covered(static_cast<size_t>(std::max(0, r.triangles)), 0);
  auto bad = [&](int64_t seq, const std::string& why) {
    throw MissionLogError("mission log " + path_ + ": mission " + r.id + ", event " +
                          std::to_string(seq) + ": " + why);
  };
  int rc;
  int logged_photos = 0;
  while ((rc = select.Step()) == SQLITE_ROW) {
    ++m.events;
    const int64_t seq = select.Int(0);
    Event::Type type;
    if (!ParseEventType(select.Text(1), &type)) bad(seq, "type '" + select.Text(1) + "'");
    const double time = sqlite3_column_double(select.get(), 2);
    m.time_s = std::max(m.time_s, time);
    try {
      const json j = json::parse(select.Text(3));
      std::vector<int> triangles = j.at("triangles").get<std::vector<int>>();
      for (int t : triangles)
        if (t < 0 || t >= r.triangles) bad(seq, "triangle " + std::to_string(t));
      m.totals.coverage_gp_pct = j.at("coverage_gp_pct").get<double>();
      m.totals.coverage_feasible_pct = j.at("coverage_feasible_pct").get<double>();
      m.totals.coverage_mesh_pct = j.at("coverage_mesh_pct").get<double>();
      m.totals.score = m.progress.score = j.at("score").get<double>();
      if (j.contains("photos")) {  // photos taken by then, those that covered nothing too
        const int photos = j.at("photos").get<int>();
        if (photos < 0) bad(seq, "photos " + std::to_string(photos));
        logged_photos = std::max(logged_photos, photos);
      }
      switch (type) {
        case Event::Type::kPhoto: {
          geometry::CameraPose pose;
          pose.position = Vec3From(j.at("pose").at("position"));
          pose.yaw = j.at("pose").at("yaw").get<double>();
          pose.pitch = j.at("pose").at("pitch").get<double>();
          ++m.progress.photos;
          m.photos.emplace_back(time, pose);
          for (int t : triangles) covered[static_cast<size_t>(t)] = 1;
          m.resume_position = pose.position;
          m.resume_time_s = time;
          break;
        }
        case Event::Type::kSegmentDone: {
          const int k = j.at("segment").get<int>();
          if (k < 0 || k >= r.segments) bad(seq, "segment " + std::to_string(k));
          m.progress.segment = std::max(m.progress.segment, k + 1);
          break;
        }
        case Event::Type::kObstacleLearned: {
          const geometry::Ellipsoid o = ObstacleFrom(j.at("obstacle"));
          // A sensed obstacle's refit replaces its earlier shape (the same name).
          int n = 0;
          auto& known = m.progress.obstacles;
          const auto same = std::find_if(known.begin(), known.end(), [&](const auto& k) {
            return k.SameShapeAs(o) || (ParseSensedName(o.name, &n) && k.name == o.name);
          });
          if (same == known.end()) known.push_back(o);
          else *same = o;
          break;
        }
        case Event::Type::kInfeasible:
          for (int t : triangles)
            m.progress.infeasible.push_back({t, j.at("detail").get<std::string>()});
          break;
        case Event::Type::kMissionDone:
          m.done = true;
          m.end = j.at("detail").get<std::string>();
          break;
        case Event::Type::kRepairPlanned:
          break;
      }
    } catch (const json::exception& e) {
      bad(seq, e.what());
    } catch (const std::invalid_argument& e) {
      bad(seq, e.what());
    }
  }
  for (size_t t = 0; t < covered.size(); ++t)
    if (covered[t]) m.progress.covered.push_back(static_cast<int>(t));
  if (rc != SQLITE_DONE) Fail("cannot read");
  m.progress.photos = std::max(m.progress.photos, logged_photos);
  return m;
}

std::vector<LoggedMission> MissionLog::Missions() {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<LoggedMission> out;
  for (const MissionRecord& r : Records("")) {
    try {
      out.push_back(*Load(r));
    } catch (const MissionLogError& e) {  // one damaged mission does not hide the others
      LoggedMission m;
      m.record = r;
      m.damaged = e.what();
      out.push_back(std::move(m));
    }
  }
  return out;
}

std::optional<LoggedMission> MissionLog::Mission(const std::string& id) {
  std::lock_guard<std::mutex> lock(mutex_);
  const std::vector<MissionRecord> records = Records(id);
  if (records.empty()) return std::nullopt;
  return Load(records.front());
}

}  // namespace insp::mission
