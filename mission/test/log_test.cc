#include "insp/mission/log.h"

#include <gtest/gtest.h>

#include <sqlite3.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "insp/geometry/scenes.h"
#include "insp/mission/run.h"
#include "insp/planner/export.h"

namespace insp::mission {
namespace {

namespace fs = std::filesystem;

// A fresh directory per test.
class MissionLogTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("insp-log-test-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

MissionRecord Record(const std::string& id) {
  MissionRecord r;
  r.id = id;
  r.scene = "cube";
  r.method = "online";
  r.world_hash = "w1";
  r.plan_hash = "p1";
  r.plan_json = "{}";
  r.home = Vec3(1, 2, 3);
  r.triangles = 10;
  r.segments = 3;
  return r;
}

LoggedEvent Photo(int64_t seq, double t, std::vector<int> triangles, Vec3 at) {
  LoggedEvent e;
  e.seq = seq;
  e.event.type = Event::Type::kPhoto;
  e.event.time_s = t;
  e.event.triangles = std::move(triangles);
  e.event.pose.position = at;
  e.event.pose.yaw = 0.25;
  e.event.pose.pitch = -0.125;
  e.totals.score = 1.5 * static_cast<double>(seq + 1);
  return e;
}

TEST_F(MissionLogTest, AMissionIsReadBackFromItsEventsAlone) {
  {
    MissionLog log(Path("m.db"), true);
    log.Begin(Record("a"));
    EXPECT_TRUE(log.Append("a", Photo(0, 4.0, {0, 1, 2}, Vec3(5, 0, 1))));
    LoggedEvent seg;
    seg.seq = 1;
    seg.event.type = Event::Type::kSegmentDone;
    seg.event.segment = 0;
    EXPECT_TRUE(log.Append("a", seg));
    LoggedEvent obstacle;
    obstacle.seq = 2;
    obstacle.event.type = Event::Type::kObstacleLearned;
    obstacle.event.obstacle.centre = Vec3(0.1, 0.2, 1.0 / 3.0);  // not exact in decimal
    obstacle.event.obstacle.radii = Vec3(0.5, 0.7, 0.9);
    obstacle.event.obstacle.rotation = Eigen::AngleAxisd(0.3, Vec3::UnitZ()).toRotationMatrix();
    obstacle.event.obstacle.name = "person";
    EXPECT_TRUE(log.Append("a", obstacle));
    EXPECT_TRUE(log.Append("a", Photo(3, 9.5, {2, 3, 7}, Vec3(6, 1, 2))));
    LoggedEvent infeasible;
    infeasible.seq = 4;
    infeasible.event.type = Event::Type::kInfeasible;
    infeasible.event.triangles = {9, 8};
    infeasible.event.detail = "no free-space view: occluded";
    infeasible.totals.coverage_gp_pct = 60.0;
    infeasible.totals.score = 3.0;
    EXPECT_TRUE(log.Append("a", infeasible));
    EXPECT_EQ(log.NextSeq("a"), 5);
    EXPECT_EQ(log.NextSeq("other"), 0);
    // Interrupted: no end yet.
    const LoggedMission m = *log.Mission("a");
    EXPECT_EQ(m.State(), "interrupted");
    EXPECT_EQ(m.record.scene, "cube");
    EXPECT_EQ(m.record.home, Vec3(1, 2, 3));
    EXPECT_EQ(m.progress.covered, (std::vector<int>{0, 1, 2, 3, 7}));  // union, ascending
    EXPECT_EQ(m.progress.photos, 2);
    EXPECT_EQ(m.progress.segment, 1);
    ASSERT_EQ(m.progress.infeasible.size(), 2u);
    EXPECT_EQ(m.progress.infeasible[0].triangle, 9);
    EXPECT_EQ(m.progress.infeasible[1].reason, "no free-space view: occluded");
    ASSERT_EQ(m.progress.obstacles.size(), 1u);
    EXPECT_TRUE(m.progress.obstacles[0].SameShapeAs(obstacle.event.obstacle));  // bit-exact
    EXPECT_EQ(m.progress.obstacles[0].name, "person");
    EXPECT_EQ(m.resume_position, Vec3(6, 1, 2));  // the last photo's
    EXPECT_EQ(m.resume_time_s, 9.5);
    EXPECT_EQ(m.totals.coverage_gp_pct, 60.0);
    EXPECT_EQ(m.progress.score, 3.0);
    ASSERT_EQ(m.photos.size(), 2u);
    EXPECT_EQ(m.photos[1].second.pitch, -0.125);
  }
  // Reopened (as after a restart): the same, and an end makes it stopped.
  MissionLog log(Path("m.db"), false);
  log.End("a", "stopped");
  log.End("a", "error: later");  // the first end stays
  const LoggedMission m = *log.Mission("a");
  EXPECT_EQ(m.State(), "stopped");
  EXPECT_EQ(m.end, "stopped");
  EXPECT_EQ(m.progress.covered.size(), 5u);
  EXPECT_FALSE(log.Mission("nope"));
}

// A sensed obstacle's refit (the same "sensed-<n>" name, another shape) replaces its earlier
// shape on the way back; any other obstacle of another shape is another obstacle, whatever its
// name (two people may both be "person").
TEST_F(MissionLogTest, ASensedObstaclesRefitReplacesItAndOtherObstaclesAddUp) {
  MissionLog log(Path("m.db"), true);
  log.Begin(Record("a"));
  auto learned = [](int64_t seq, const std::string& name, double radius) {
    LoggedEvent e;
    e.seq = seq;
    e.event.type = Event::Type::kObstacleLearned;
    e.event.obstacle.centre = Vec3(4, 0, 1);
    e.event.obstacle.radii = Vec3::Constant(radius);
    e.event.obstacle.name = name;
    return e;
  };
  EXPECT_TRUE(log.Append("a", learned(0, "sensed-2", 0.5)));
  EXPECT_TRUE(log.Append("a", learned(1, "person", 0.3)));
  EXPECT_TRUE(log.Append("a", learned(2, "sensed-2", 0.8)));  // refit
  EXPECT_TRUE(log.Append("a", learned(3, "person", 0.4)));    // a second person
  EXPECT_TRUE(log.Append("a", learned(4, "sensed-3", 0.5)));
  const std::vector<geometry::Ellipsoid> o = log.Mission("a")->progress.obstacles;
  ASSERT_EQ(o.size(), 4u);
  EXPECT_EQ(o[0].name, "sensed-2");
  EXPECT_EQ(o[0].radii.x(), 0.8);
  EXPECT_EQ(o[1].name, "person");
  EXPECT_EQ(o[2].name, "person");
  EXPECT_EQ(o[2].radii.x(), 0.4);
  EXPECT_EQ(o[3].name, "sensed-3");
}

TEST(SensedName, IsSensedDashAPositiveNumberWithoutLeadingZeros) {
  int n = 0;
  EXPECT_TRUE(ParseSensedName("sensed-1", &n));
  EXPECT_EQ(n, 1);
  EXPECT_TRUE(ParseSensedName("sensed-407", &n));
  EXPECT_EQ(n, 407);
  for (const char* bad : {"sensed-", "sensed-0", "sensed-01", "sensed-1a", "sensed--1",
                          "Sensed-1", "person", "sensed-1234567890", ""})
    EXPECT_FALSE(ParseSensedName(bad, &n)) << bad;
}

// A committed event survives kill -9 and power loss (log.h) only in WAL mode with
// synchronous=FULL, for a new file and for one reopened.
TEST_F(MissionLogTest, ItRunsInWalModeWithSynchronousFull) {
  for (bool create : {true, false}) {
    MissionLog log(Path("m.db"), create);
    const MissionLog::Settings s = log.settings();
    EXPECT_EQ(s.journal_mode, "wal") << (create ? "created" : "reopened");
    EXPECT_EQ(s.synchronous, 2) << "FULL, " << (create ? "created" : "reopened");
    // Independent: a connection of its own on the file reads the file's journal mode (the
    // synchronous setting is a connection's own, read above).
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open_v2(Path("m.db").c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
    sqlite3_stmt* mode = nullptr;
    ASSERT_EQ(sqlite3_prepare_v2(db, "PRAGMA journal_mode", -1, &mode, nullptr), SQLITE_OK);
    ASSERT_EQ(sqlite3_step(mode), SQLITE_ROW);
    EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(mode, 0)), "wal");
    sqlite3_finalize(mode);
    sqlite3_close(db);
  }
}

// Photos that covered nothing new are not rows (a drone that photographs nothing at 20 Hz
// must not grow the log by 20 rows a second); their count travels in the totals.
TEST_F(MissionLogTest, PhotosThatCoverNothingNewAreCountedButNotRows) {
  MissionLog log(Path("m.db"), true);
  log.Begin(Record("a"));
  Event seen, nothing;
  seen.type = nothing.type = Event::Type::kPhoto;
  seen.triangles = {4, 5};
  seen.pose.position = Vec3(2, 0, 1);
  nothing.pose.position = Vec3(7, 7, 7);
  int64_t next = 0;
  log.AppendAll("a", {seen}, 0, {10.0, 10.0, 10.0, 1.0, 1}, &next);
  for (int i = 0; i < 100; ++i)
    log.AppendAll("a", {nothing}, 0, {10.0, 10.0, 10.0, 1.0, 2 + i}, &next);
  EXPECT_EQ(next, 1);  // nothing written for them
  Event done;
  done.type = Event::Type::kSegmentDone;
  done.segment = 0;
  log.AppendAll("a", {nothing, done}, 0, {10.0, 10.0, 10.0, 1.0, 102}, &next);
  EXPECT_EQ(next, 2);  // the segment only
  const LoggedMission m = *log.Mission("a");
  EXPECT_EQ(m.events, 2);
  EXPECT_EQ(m.progress.photos, 102);            // 1 + 100 + 1, from the last totals
  EXPECT_EQ(m.resume_position, Vec3(2, 0, 1));  // where a photo saw something
  EXPECT_EQ(m.progress.covered, (std::vector<int>{4, 5}));
}

TEST_F(MissionLogTest, ReplayingAnEventOrAStartTwiceChangesNothing) {
  MissionLog log(Path("m.db"), true);
  log.Begin(Record("a"));
  log.Begin(Record("a"));  // the same start again
  MissionRecord other = Record("a");
  other.plan_hash = "p2";
  EXPECT_THROW(log.Begin(other), std::invalid_argument);
  EXPECT_TRUE(log.Append("a", Photo(0, 1.0, {1, 2}, Vec3(1, 1, 1))));
  const LoggedMission before = *log.Mission("a");
  EXPECT_FALSE(log.Append("a", Photo(0, 1.0, {1, 2}, Vec3(1, 1, 1))));  // re-sent
  EXPECT_FALSE(log.Append("a", Photo(0, 2.0, {5}, Vec3(2, 2, 2))));     // same id, other body
  const LoggedMission after = *log.Mission("a");
  EXPECT_EQ(after.events, 1);
  EXPECT_EQ(after.progress.covered, before.progress.covered);
  EXPECT_EQ(after.progress.photos, 1);
  EXPECT_EQ(after.resume_position, Vec3(1, 1, 1));
  // A whole step's events re-sent with their ids: nothing new either.
  std::vector<Event> step = {Photo(1, 3.0, {4}, Vec3(3, 3, 3)).event};
  int64_t next = 1;
  log.AppendAll("a", step, 0, {}, &next);
  EXPECT_EQ(next, 2);
  int64_t again = 1;
  log.AppendAll("a", step, 0, {}, &again);
  EXPECT_EQ(log.Mission("a")->events, 2);
  EXPECT_EQ(log.Mission("a")->progress.covered, (std::vector<int>{1, 2, 4}));
  EXPECT_THROW(log.Append("never-begun", Photo(0, 1.0, {1}, Vec3::Zero())), MissionLogError);
}

// A fleet's record (issue 17): written once, its state rewritten, read back after the log is
// opened again; another client, world or plan under its id is refused. A log made before fleets
// were kept (no fleets table) gets the table when opened, its missions untouched.
TEST_F(MissionLogTest, AFleetsStateIsRewrittenAndReadBackAfterAReopen) {
  FleetRecord f;
  f.id = "fleet-1";
  f.client = "127.0.0.1";
  f.world_hash = "w1";
  f.plan_json = "{\"viewpoints\": []}";
  f.state_json = "{\"step\": 1}";
  f.started_unix = 1234.5;
  {
    MissionLog log(Path("f.db"), true);
    EXPECT_FALSE(log.Fleet("fleet-1").has_value());
    log.SaveFleet(f);
    f.state_json = "{\"step\": 2}";
    log.SaveFleet(f);
    FleetRecord other = f;
    other.plan_json = "{}";
    EXPECT_THROW(log.SaveFleet(other), std::invalid_argument);
    other = f;
    other.world_hash = "w2";
    EXPECT_THROW(log.SaveFleet(other), std::invalid_argument);
    other = f;
    other.client = "10.0.0.1";
    EXPECT_THROW(log.SaveFleet(other), std::invalid_argument);
  }
  MissionLog log(Path("f.db"), false);
  const std::optional<FleetRecord> back = log.Fleet("fleet-1");
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->client, "127.0.0.1");
  EXPECT_EQ(back->world_hash, "w1");
  EXPECT_EQ(back->plan_json, f.plan_json);
  EXPECT_EQ(back->state_json, "{\"step\": 2}");
  EXPECT_EQ(back->started_unix, 1234.5);

  {  // a log of before: the fleets table dropped by hand
    MissionLog old(Path("old.db"), true);
    old.Begin(Record("a"));
    old.Append("a", Photo(0, 1.0, {1, 2}, Vec3(1, 1, 1)));
  }
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(Path("old.db").c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "DROP TABLE fleets", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
  MissionLog reopened(Path("old.db"), false);
  EXPECT_EQ(reopened.Mission("a")->progress.covered, (std::vector<int>{1, 2}));
  EXPECT_FALSE(reopened.Fleet("fleet-1").has_value());
  reopened.SaveFleet(f);
  EXPECT_EQ(reopened.Fleet("fleet-1")->state_json, "{\"step\": 2}");
}

TEST_F(MissionLogTest, AMissingOrCorruptFileIsAClearError) {
  auto message = [](const std::function<void()>& f) {
    try {
      f();
    } catch (const MissionLogError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message([&] { MissionLog(Path("absent.db"), false); }).find("no such file"),
            std::string::npos);
  EXPECT_NE(message([&] { MissionLog(Path("no/such/dir/m.db"), true); }).find("does not exist"),
            std::string::npos);
  std::ofstream(Path("text.db")) << "this is not a database, it is a shopping list\n"
                                 << std::string(4096, 'x');
  EXPECT_NE(message([&] { MissionLog(Path("text.db"), true); }).find("not a database"),
            std::string::npos);
  {  // SQLite, but someone else's
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(Path("other.db").c_str(), &db), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(db, "CREATE TABLE songs(title TEXT)", nullptr, nullptr, nullptr),
              SQLITE_OK);
    sqlite3_close(db);
  }
  EXPECT_NE(message([&] { MissionLog(Path("other.db"), true); }).find("not a mission log"),
            std::string::npos);
  // A mission log whose pages were overwritten in the middle (a disk error).
  {
    MissionLog log(Path("big.db"), true);
    log.Begin(Record("a"));
    for (int i = 0; i < 400; ++i) log.Append("a", Photo(i, i, {i % 10}, Vec3(i, 0, 0)));
  }
  {
    std::fstream f(Path("big.db"), std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(4096 * 2);
    const std::string junk(4096 * 3, '\x5a');
    f.write(junk.data(), static_cast<std::streamsize>(junk.size()));
  }
  const std::string damaged = message([&] {
    MissionLog log(Path("big.db"), false);
    log.Missions();
  });
  EXPECT_NE(damaged.find("mission log " + Path("big.db")), std::string::npos) << damaged;
  EXPECT_EQ(damaged.find("no error"), std::string::npos);
  EXPECT_NE(message([&] { MissionLog(dir_.string(), true); }).find("not a regular file"),
            std::string::npos);
}

TEST_F(MissionLogTest, OneDamagedMissionDoesNotHideTheOthers) {
  {
    MissionLog log(Path("m.db"), true);
    log.Begin(Record("good"));
    log.Append("good", Photo(0, 1.0, {1, 2}, Vec3(1, 1, 1)));
    MissionRecord huge = Record("huge");
    huge.triangles = 2'000'000'000;  // would allocate gigabytes per read
    log.Begin(huge);
    log.Begin(Record("bad-event"));
    log.Append("bad-event", Photo(0, 1.0, {99}, Vec3(1, 1, 1)));  // not in its 10 triangles
  }
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(Path("m.db").c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db,
                         "INSERT INTO missions(id, world_hash, plan_hash, plan_json, record) "
                         "VALUES('garbled', 'w', 'p', '{}', '{not json')",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(db);
  MissionLog log(Path("m.db"), false);
  const std::vector<LoggedMission> all = log.Missions();
  ASSERT_EQ(all.size(), 4u);
  std::map<std::string, std::string> state;
  for (const LoggedMission& m : all) state[m.record.id] = m.State();
  EXPECT_EQ(state["good"], "interrupted");
  EXPECT_EQ(state["huge"], "damaged");
  EXPECT_EQ(state["bad-event"], "damaged");
  EXPECT_EQ(state["garbled"], "damaged");
  EXPECT_EQ(log.Mission("good")->progress.covered, (std::vector<int>{1, 2}));
  EXPECT_THROW(log.Mission("garbled"), MissionLogError);
}

// The cube flown once straight through, and once stopped after its third photo, logged, read
// back and resumed from the log: nothing covered before the stop is lost and the resumed
// mission ends with the same coverage as the uninterrupted one.
TEST_F(MissionLogTest, AMissionResumedFromItsLogEndsWithTheUninterruptedCoverage) {
  auto truth = std::make_shared<geometry::World>(geometry::MakeBuiltinScene("cube"));
  RunOptions run;
  const planner::Plan plan = planner::PlanInspection(*truth, run.executive.planner);
  const MissionReport whole = RunSimulatedMission(truth, *truth, plan, run);
  ASSERT_EQ(whole.end, "complete");

  MissionLog log(Path("m.db"), true);
  MissionRecord record = Record("cube-1");
  record.world_hash = WorldHash(*truth->mesh, truth->obstacles);
  record.plan_json = planner::PlanToJson(plan);
  record.plan_hash = ContentHash(record.plan_json);
  record.home = plan.home;
  record.triangles = truth->mesh->num_triangles();
  record.segments = static_cast<int>(plan.viewpoints.size());
  log.Begin(record);
  int64_t next = 0;
  std::vector<int> covered_at_stop;
  const auto observe = [&](const Executive& e, const Simulator&, const Command&,
                           const std::vector<Event>& events) {
    log.AppendAll("cube-1", events, 0,
                  {e.coverage_gp_pct(), e.coverage_feasible_pct(), e.coverage_mesh_pct(), e.score(),
                   e.photos()},
                  &next);
    if (e.photos() < 3) return true;
    for (size_t t = 0; t < e.covered().size(); ++t)
      if (e.covered()[t]) covered_at_stop.push_back(static_cast<int>(t));
    return false;
  };
  const MissionReport first = RunSimulatedMission(truth, *truth, plan, run, {}, observe);
  ASSERT_EQ(first.end, "stopped");
  ASSERT_FALSE(covered_at_stop.empty());

  const LoggedMission m = *log.Mission("cube-1");
  EXPECT_EQ(m.State(), "interrupted");
  EXPECT_EQ(m.progress.covered, covered_at_stop);
  EXPECT_EQ(m.progress.photos, 3);
  EXPECT_NEAR(m.totals.coverage_gp_pct, first.coverage_gp_pct, 1e-9);
  EXPECT_EQ(planner::PlanToJson(planner::PlanFromJson(m.record.plan_json)), record.plan_json);

  RunOptions resumed = run;
  resumed.resume = ResumePoint{m.progress, m.resume_position, m.resume_time_s};
  std::set<int> covered_after;
  const auto keep = [&](const Executive& e, const Simulator&, const Command&,
                        const std::vector<Event>&) {
    covered_after.clear();
    for (size_t t = 0; t < e.covered().size(); ++t)
      if (e.covered()[t]) covered_after.insert(static_cast<int>(t));
    return true;
  };
  const MissionReport rest = RunSimulatedMission(truth, *truth, plan, resumed, {}, keep);
  EXPECT_EQ(rest.end, "complete");
  for (int t : covered_at_stop) EXPECT_TRUE(covered_after.count(t)) << "lost triangle " << t;
  EXPECT_NEAR(rest.coverage_gp_pct, whole.coverage_gp_pct, 1e-9);
  EXPECT_NEAR(rest.coverage_feasible_pct, whole.coverage_feasible_pct, 1e-9);
  // Reference: the photo events each run reported (PhotoTaken: the drone took it and the
  // executive acknowledged it), counted here, not the executive's counter: the resumed count
  // goes on from the interrupted run's, it does not start again from zero.
  const auto photos_in = [](const std::vector<Event>& events) {
    return static_cast<int>(std::count_if(events.begin(), events.end(), PhotoTaken));
  };
  const int acknowledged = photos_in(first.events), taken_after = photos_in(rest.events);
  EXPECT_EQ(acknowledged, 3);
  EXPECT_EQ(m.progress.photos, acknowledged);
  EXPECT_GT(taken_after, 0);
  EXPECT_EQ(rest.photos, acknowledged + taken_after);
  EXPECT_GE(rest.duration_s, m.resume_time_s);  // its clock went on from the log's
}

}  // namespace
}  // namespace insp::mission
