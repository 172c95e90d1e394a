#include "ilot/mission/mission_store.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <set>
#include <thread>

#include "ilot/util/clock.h"
#include "test_util.h"

namespace ilot::mission {
namespace {

using testing::Tasks;

class StoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::FreshDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    path_ = dir_ + "/cell.db";
    Reopen();
  }
  void Reopen() {
    dut_.reset();
    auto s = MissionStore::Open(path_, clock_);
    ASSERT_TRUE(s.ok()) << s.status();
    dut_ = *std::move(s);
  }
  std::vector<Event> AllEvents() {
    auto e = dut_->EventsAfter(0, 0, 100000);
    EXPECT_TRUE(e.ok()) << e.status();
    return e.ok() ? *e : std::vector<Event>{};
  }
  uint64_t Submit(int n, int priority = 0, const std::string& key = "") {
    auto r = dut_->Submit(Tasks(n, priority, key));
    EXPECT_TRUE(r.ok()) << r.status();
    return r.ok() ? r->mission.id : 0;
  }

  util::SimulatedClock clock_;
  std::string dir_, path_;
  std::unique_ptr<MissionStore> dut_;
};

// Raw SQL on the file, as another process would (tests only).
int64_t QueryInt(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  sqlite3_stmt* s = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &s, nullptr), SQLITE_OK) << sql;
  int64_t v = -1;
  if (sqlite3_step(s) == SQLITE_ROW) v = sqlite3_column_int64(s, 0);
  sqlite3_finalize(s);
  sqlite3_close(db);
  return v;
}
void ExecSql(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  char* err = nullptr;
  EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err), SQLITE_OK)
      << (err ? err : "") << " in " << sql;
  sqlite3_free(err);
  sqlite3_close(db);
}

TEST(Lifecycle, TransitionTable) {
  struct Row {
    State state;
    bool by_operator;
    std::set<Action> allowed;
  };
  const std::vector<Row> rows = {
      {State::kQueued, false, {Action::kStart, Action::kHold, Action::kAbort, Action::kCancel}},
      {State::kRunning,
       false,
       {Action::kAutoHold, Action::kHold, Action::kProgress, Action::kAbort, Action::kCancel}},
      {State::kHeld, false, {Action::kAutoResume, Action::kHold, Action::kAbort, Action::kCancel}},
      {State::kHeld, true, {Action::kResume, Action::kAbort, Action::kCancel}},
      {State::kCompleted, false, {}},
      {State::kAborted, false, {}},
      {State::kCancelled, false, {}},
  };
  const Action all[] = {Action::kStart,  Action::kAutoHold, Action::kAutoResume, Action::kHold,
                        Action::kResume, Action::kProgress, Action::kAbort,      Action::kCancel};
  for (const Row& r : rows) {
    Mission m;
    m.id = 7;
    m.state = r.state;
    m.held_by_operator = r.by_operator;
    for (Action a : all) {
      const absl::Status st = CheckTransition(m, a);
      EXPECT_EQ(st.ok(), r.allowed.count(a) == 1) << ToString(r.state) << " " << ToString(a);
      if (!st.ok()) {
        EXPECT_EQ(st.code(), absl::StatusCode::kFailedPrecondition);
        EXPECT_NE(st.message().find(ToString(r.state)), std::string::npos) << st.message();
      }
    }
  }
}

TEST_F(StoreTest, FullLifecycleWithEventsAndTimestamps) {
  const uint64_t id = Submit(2);
  clock_.AdvanceNs(1'000'000);
  ASSERT_TRUE(dut_->Start(id).ok());
  ASSERT_TRUE(dut_->StartTask(id, 0, "").ok());
  clock_.AdvanceNs(1'000'000);
  ASSERT_TRUE(dut_->Grasped(id, 0).ok());
  // A task that is not the current one is refused.
  EXPECT_EQ(dut_->TaskDone(id, 1, 1.0).status().code(), absl::StatusCode::kFailedPrecondition);
  ASSERT_TRUE(dut_->TaskDone(id, 0, 1.5).ok());
  ASSERT_TRUE(dut_->AutoHold(id, "zone:robot_only").ok());
  EXPECT_EQ(dut_->Resume(id).status().code(), absl::StatusCode::kFailedPrecondition)
      << "an automatic hold is not resumed by the operator";
  ASSERT_TRUE(dut_->AutoResume(id).ok());
  ASSERT_TRUE(dut_->StartTask(id, 1, "").ok());
  ASSERT_TRUE(dut_->Grasped(id, 1).ok());
  auto done = dut_->TaskDone(id, 1, 2.5);
  ASSERT_TRUE(done.ok()) << done.status();
  EXPECT_EQ(done->state, State::kCompleted);
  EXPECT_EQ(done->current_task, 2u);
  EXPECT_TRUE(done->tasks[0].done && done->tasks[1].done);
  EXPECT_DOUBLE_EQ(done->tasks[1].cycle_time_s, 2.5);
  // Final: nothing more is allowed, and a refused call appends no event.
  const std::size_t n = AllEvents().size();
  EXPECT_EQ(dut_->Cancel(id, "").status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(dut_->Start(id).status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(dut_->Hold(id, "").status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(AllEvents().size(), n);
  const std::vector<EventType> want = {
      EventType::kSubmitted, EventType::kStarted,  EventType::kTaskStarted, EventType::kGrasped,
      EventType::kTaskDone,  EventType::kHeld,     EventType::kResumed,     EventType::kTaskStarted,
      EventType::kGrasped,   EventType::kTaskDone, EventType::kCompleted};
  const std::vector<Event> ev = AllEvents();
  ASSERT_EQ(ev.size(), want.size());
  for (std::size_t i = 0; i < ev.size(); ++i) {
    EXPECT_EQ(ev[i].type, want[i]) << i;
    EXPECT_EQ(ev[i].sequence, i + 1);
    EXPECT_EQ(ev[i].mission_id, id);
  }
  EXPECT_EQ(ev[0].time_unix_ns, 1'000'000'000'000'000'000);  // the injected clock
  EXPECT_EQ(ev[1].time_unix_ns, 1'000'000'000'001'000'000);
  EXPECT_EQ(ev[5].detail, "automatic: zone:robot_only");
  EXPECT_EQ(ev[9].cycle_time_s, 2.5);
  EXPECT_EQ(ev.back().state, State::kCompleted);
  EXPECT_EQ(dut_->last_sequence(), ev.back().sequence);
}

TEST_F(StoreTest, OperatorHoldResumeQueuesAgainAndCancel) {
  const uint64_t id = Submit(1);
  ASSERT_TRUE(dut_->Start(id).ok());
  auto held = dut_->Hold(id, "");
  ASSERT_TRUE(held.ok());
  EXPECT_TRUE(held->held_by_operator);
  EXPECT_EQ(held->reason, "operator hold");
  EXPECT_EQ(dut_->AutoResume(id).status().code(), absl::StatusCode::kFailedPrecondition)
      << "an operator hold does not resume by itself";
  EXPECT_EQ(dut_->Hold(id, "").status().code(), absl::StatusCode::kFailedPrecondition);
  auto resumed = dut_->Resume(id);
  ASSERT_TRUE(resumed.ok());
  EXPECT_EQ(resumed->state, State::kQueued);
  auto cancelled = dut_->Cancel(id, "order withdrawn");
  ASSERT_TRUE(cancelled.ok());
  EXPECT_EQ(cancelled->state, State::kCancelled);
  EXPECT_EQ(cancelled->reason, "order withdrawn");
  EXPECT_EQ(dut_->Get(999).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(dut_->Cancel(999, "").status().code(), absl::StatusCode::kNotFound);
}

TEST_F(StoreTest, IdempotencyKeyReturnsTheSameMissionAcrossRestarts) {
  auto a = dut_->Submit(Tasks(2, 0, "order-42"));
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_TRUE(a->created);
  auto b = dut_->Submit(Tasks(2, 0, "order-42"));
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_FALSE(b->created);
  EXPECT_EQ(b->mission.id, a->mission.id);
  EXPECT_EQ(AllEvents().size(), 1u) << "the repeat appends no event";
  Reopen();
  auto c = dut_->Submit(Tasks(2, 0, "order-42"));
  ASSERT_TRUE(c.ok());
  EXPECT_FALSE(c->created);
  EXPECT_EQ(c->mission.id, a->mission.id);
  auto other = dut_->Submit(Tasks(3, 0, "order-42"));
  EXPECT_EQ(other.status().code(), absl::StatusCode::kAlreadyExists);
  EXPECT_NE(other.status().message().find("idempotency_key"), std::string::npos);
  // Missions without a key never collide.
  EXPECT_NE(Submit(1), Submit(1));
  EXPECT_EQ(QueryInt(path_, "SELECT count(*) FROM missions;"), 3);
}

TEST_F(StoreTest, QueueOrderIsPriorityThenSubmission) {
  const uint64_t low = Submit(1, 1), high1 = Submit(1, 5), high2 = Submit(1, 5), mid = Submit(1, 3);
  std::vector<uint64_t> order;
  for (int i = 0; i < 4; ++i) {
    auto next = dut_->NextQueued();
    ASSERT_TRUE(next.ok() && next->has_value());
    order.push_back((*next)->id);
    ASSERT_TRUE(dut_->Start((*next)->id).ok());
  }
  EXPECT_EQ(order, (std::vector<uint64_t>{high1, high2, mid, low}));
  auto none = dut_->NextQueued();
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none->has_value());
  auto active = dut_->Active();
  ASSERT_TRUE(active.ok());
  EXPECT_EQ(active->size(), 4u);
}

TEST_F(StoreTest, ListFiltersAndPages) {
  std::vector<uint64_t> ids;
  for (int i = 0; i < 5; ++i) ids.push_back(Submit(1));
  ASSERT_TRUE(dut_->Cancel(ids[1], "").ok());
  ASSERT_TRUE(dut_->Cancel(ids[3], "").ok());
  std::vector<uint64_t> seen;
  uint64_t after = 0;
  int pages = 0;
  do {
    auto page = dut_->List({}, after, 2);
    ASSERT_TRUE(page.ok());
    for (const Mission& m : page->missions) seen.push_back(m.id);
    after = page->next_after_id;
    ++pages;
  } while (after != 0 && pages < 10);
  EXPECT_EQ(seen, ids);
  EXPECT_EQ(pages, 3);
  auto queued = dut_->List({State::kQueued}, 0, 50);
  ASSERT_TRUE(queued.ok());
  ASSERT_EQ(queued->missions.size(), 3u);
  EXPECT_EQ(queued->missions[1].id, ids[2]);
  EXPECT_EQ(queued->next_after_id, 0u);
  auto both = dut_->List({State::kCancelled, State::kCompleted}, 0, 50);
  ASSERT_TRUE(both.ok());
  EXPECT_EQ(both->missions.size(), 2u);
}

TEST_F(StoreTest, StateSurvivesReopen) {
  const uint64_t id = Submit(3);
  ASSERT_TRUE(dut_->Start(id).ok());
  ASSERT_TRUE(dut_->StartTask(id, 0, "").ok());
  ASSERT_TRUE(dut_->TaskDone(id, 0, 1.25).ok());
  const uint64_t seq = dut_->last_sequence();
  Reopen();
  auto m = dut_->Get(id);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->state, State::kRunning);
  EXPECT_EQ(m->current_task, 1u);
  EXPECT_EQ(m->tasks[0].attempts, 1u);
  EXPECT_EQ(m->tasks[0].task.pick_q, (std::vector<double>{0.1, 0.0, 0.0})) << "exact round trip";
  EXPECT_EQ(dut_->last_sequence(), seq);
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
  sqlite3_stmt* s = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db, "PRAGMA journal_mode;", -1, &s, nullptr), SQLITE_OK);
  ASSERT_EQ(sqlite3_step(s), SQLITE_ROW);
  EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(s, 0)), "wal");
  sqlite3_finalize(s);
  sqlite3_close(db);
}

// A writer killed (SIGKILL) in the middle of a transaction: after reopening, nothing of it is
// visible, and the store goes on with the next ids and sequences.
TEST_F(StoreTest, HalfWrittenTransactionLeavesNoTrace) {
  const uint64_t id = Submit(1);
  const uint64_t seq = dut_->last_sequence();
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    sqlite3* db = nullptr;
    if (sqlite3_open(path_.c_str(), &db) != SQLITE_OK) ::_exit(2);
    sqlite3_exec(db, "PRAGMA synchronous=FULL; BEGIN IMMEDIATE;", nullptr, nullptr, nullptr);
    sqlite3_exec(db,
                 "INSERT INTO missions (fingerprint, priority, deadline_unix_ns, description, "
                 "submitted_by, state, created_unix_ns, updated_unix_ns) "
                 "VALUES ('x', 0, 0, 'half', 'child', 1, 0, 0);"
                 "INSERT INTO events (mission_id, time_unix_ns, type, state, task, detail) "
                 "VALUES (last_insert_rowid(), 0, 1, 1, 0, 'half');"
                 "UPDATE missions SET state = 6 WHERE id = 1;",
                 nullptr, nullptr, nullptr);
    // Push the uncommitted pages to the WAL file, as a big transaction would.
    sqlite3_db_cacheflush(db);
    ::kill(::getpid(), SIGKILL);
    ::_exit(3);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << status;
  dut_.reset();
  Reopen();
  EXPECT_EQ(QueryInt(path_, "SELECT count(*) FROM missions;"), 1);
  EXPECT_EQ(QueryInt(path_, "SELECT count(*) FROM events WHERE detail = 'half';"), 0);
  auto m = dut_->Get(id);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->state, State::kQueued) << "the uncommitted update is gone";
  EXPECT_EQ(dut_->last_sequence(), seq);
  const uint64_t next = Submit(1);
  EXPECT_EQ(next, id + 1);
  EXPECT_EQ(dut_->last_sequence(), seq + 1);
}

TEST_F(StoreTest, MigratesV1ToCurrent) {
  dut_.reset();
  const std::string old = dir_ + "/v1.db";
  ASSERT_TRUE(MigrateDatabase(old, 1).ok());
  auto v = SchemaVersionOf(old);
  ASSERT_TRUE(v.ok());
  EXPECT_EQ(*v, 1);
  // A v1 file with a held mission whose first task had started, as v1 wrote it.
  ExecSql(old,
          "INSERT INTO missions (id, idempotency_key, fingerprint, priority, deadline_unix_ns, "
          "description, submitted_by, state, reason, current_task, created_unix_ns, "
          "updated_unix_ns) VALUES (1, 'k1', 'f', 4, 0, 'old', 'mes', 3, 'hold', 0, 5, 6);"
          "INSERT INTO tasks (mission_id, idx, pick_station, pick_joints, place_station, "
          "place_joints, started_unix_ns) VALUES (1, 0, 'pick', '0.5,0,0', '', '1,2,3', 7);"
          "INSERT INTO events (mission_id, time_unix_ns, type, state, task, detail) VALUES "
          "(1, 5, 1, 1, 0, ''), (1, 6, 6, 3, 0, 'hold');");
  auto s = MissionStore::Open(old, clock_);
  ASSERT_TRUE(s.ok()) << s.status();
  v = SchemaVersionOf(old);
  ASSERT_TRUE(v.ok());
  EXPECT_EQ(*v, kSchemaVersion);
  auto m = (*s)->Get(1);
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ(m->state, State::kHeld);
  EXPECT_TRUE(m->held_by_operator) << "a v1 hold waits for the operator";
  EXPECT_EQ(m->tasks[0].attempts, 1u);
  EXPECT_EQ(m->tasks[0].task.place_q, (std::vector<double>{1, 2, 3}));
  EXPECT_EQ((*s)->last_sequence(), 2u);
  auto resumed = (*s)->Resume(1);
  ASSERT_TRUE(resumed.ok()) << resumed.status();
  EXPECT_EQ(resumed->state, State::kQueued);
  auto ev = (*s)->EventsAfter(2, 0, 10);
  ASSERT_TRUE(ev.ok() && ev->size() == 1u);
  EXPECT_EQ((*ev)[0].sequence, 3u);
  // Idempotency survives the migration.
  ValidMission again = Tasks(1, 4, "k1");
  again.fingerprint = "f";
  auto r = (*s)->Submit(again);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_FALSE(r->created);
  EXPECT_EQ(r->mission.id, 1u);
  s->reset();
  // Opening again runs no migration twice.
  EXPECT_TRUE(MissionStore::Open(old, clock_).ok());
  // A file from a newer build is refused and left as it is.
  ExecSql(old, "UPDATE schema_version SET version = 99;");
  auto newer = MissionStore::Open(old, clock_);
  EXPECT_EQ(newer.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(newer.status().message().find("99"), std::string::npos);
  EXPECT_EQ(QueryInt(old, "SELECT version FROM schema_version;"), 99);
}

// Watch's contract from the store: a reader that reconnects with the last sequence it got sees
// every event exactly once, while a writer appends concurrently.
TEST_F(StoreTest, EventsAfterReplaysWithNoGapNoDuplicate) {
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (int i = 0; i < 60; ++i) {
      auto r = dut_->Submit(Tasks(1));
      if (!r.ok()) break;
      if (i % 2 == 0) (void)dut_->Cancel(r->mission.id, "w");
    }
    done = true;
  });
  std::vector<uint64_t> got;
  uint64_t last = 0;
  int reconnects = 0;
  while (true) {
    // One "connection": up to 7 events per read, 3 reads, then reconnect from `last`.
    for (int read = 0; read < 3; ++read) {
      auto ev = dut_->EventsAfter(last, 0, 7);
      ASSERT_TRUE(ev.ok());
      for (const Event& e : *ev) {
        got.push_back(e.sequence);
        last = e.sequence;
      }
      if (ev->empty()) dut_->WaitForEventAfter(last, std::chrono::milliseconds(20));
    }
    ++reconnects;
    if (done && dut_->last_sequence() == last) break;
  }
  writer.join();
  const std::vector<Event> all = AllEvents();
  ASSERT_EQ(all.size(), 90u);  // 60 submitted + 30 cancelled
  ASSERT_EQ(got.size(), all.size());
  for (std::size_t i = 0; i < all.size(); ++i) EXPECT_EQ(got[i], all[i].sequence) << i;
  for (std::size_t i = 1; i < got.size(); ++i) ASSERT_GT(got[i], got[i - 1]);
  EXPECT_GT(reconnects, 3);
  // Per mission.
  auto one = dut_->EventsAfter(0, 1, 100);
  ASSERT_TRUE(one.ok());
  ASSERT_EQ(one->size(), 2u);
  EXPECT_EQ((*one)[1].type, EventType::kCancelled);
  // Sequences survive a restart and go on from there.
  Reopen();
  auto none = dut_->EventsAfter(last, 0, 10);
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none->empty());
  Submit(1);
  auto next = dut_->EventsAfter(last, 0, 10);
  ASSERT_TRUE(next.ok() && next->size() == 1u);
  EXPECT_EQ((*next)[0].sequence, last + 1);
}

}  // namespace
}  // namespace ilot::mission
