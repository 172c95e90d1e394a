#include "ilot/mission/mission_store.h"

#include <functional>
#include <utility>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "ilot/util/status_macros.h"

namespace ilot::mission {
namespace {

// The ordered migrations: kMigrations[v - 1] brings a file from version v - 1 to v.
constexpr const char* kMigrations[] = {
    // v1
    "CREATE TABLE missions ("
    "  id INTEGER PRIMARY KEY AUTOINCREMENT,"
    "  idempotency_key TEXT UNIQUE,"  // NULL: none (UNIQUE allows many NULLs)
    "  fingerprint TEXT NOT NULL,"
    "  priority INTEGER NOT NULL,"
    "  deadline_unix_ns INTEGER NOT NULL,"
    "  description TEXT NOT NULL,"
    "  submitted_by TEXT NOT NULL,"
    "  state INTEGER NOT NULL,"
    "  reason TEXT NOT NULL DEFAULT '',"
    "  current_task INTEGER NOT NULL DEFAULT 0,"
    "  created_unix_ns INTEGER NOT NULL,"
    "  updated_unix_ns INTEGER NOT NULL);"
    "CREATE INDEX missions_queue ON missions(state, priority DESC, id);"
    "CREATE TABLE tasks ("
    "  mission_id INTEGER NOT NULL REFERENCES missions(id),"
    "  idx INTEGER NOT NULL,"
    "  pick_station TEXT NOT NULL,"
    "  pick_joints TEXT NOT NULL,"
    "  place_station TEXT NOT NULL,"
    "  place_joints TEXT NOT NULL,"
    "  done INTEGER NOT NULL DEFAULT 0,"
    "  started_unix_ns INTEGER NOT NULL DEFAULT 0,"
    "  finished_unix_ns INTEGER NOT NULL DEFAULT 0,"
    "  cycle_time_s REAL NOT NULL DEFAULT 0,"
    "  PRIMARY KEY (mission_id, idx));"
    "CREATE TABLE events ("
    "  sequence INTEGER PRIMARY KEY AUTOINCREMENT,"
    "  mission_id INTEGER NOT NULL,"
    "  time_unix_ns INTEGER NOT NULL,"
    "  type INTEGER NOT NULL,"
    "  state INTEGER NOT NULL,"
    "  task INTEGER NOT NULL,"
    "  detail TEXT NOT NULL,"
    "  cycle_time_s REAL NOT NULL DEFAULT 0);",
    // v2
    "ALTER TABLE missions ADD COLUMN held_by_operator INTEGER NOT NULL DEFAULT 0;"
    "UPDATE missions SET held_by_operator = 1 WHERE state = 3;"
    "ALTER TABLE tasks ADD COLUMN attempts INTEGER NOT NULL DEFAULT 0;"
    "UPDATE tasks SET attempts = 1 WHERE started_unix_ns != 0;"
    "CREATE INDEX events_by_mission ON events(mission_id, sequence);",
};
static_assert(std::size(kMigrations) == kSchemaVersion);

absl::Status SqlError(sqlite3* db, const std::string& what) {
  return absl::InternalError(absl::StrCat("mission store: ", what, ": ", sqlite3_errmsg(db)));
}

absl::Status Exec(sqlite3* db, const std::string& sql) {
  char* err = nullptr;
  if (sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
    std::string msg = err != nullptr ? err : "unknown error";
    sqlite3_free(err);
    return absl::InternalError(
        absl::StrCat("mission store: ", msg, " (in: ", sql.substr(0, 60), ")"));
  }
  return absl::OkStatus();
}

// A prepared statement, finalized on scope exit.
class Stmt {
 public:
  Stmt(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &s_, nullptr) != SQLITE_OK) s_ = nullptr;
  }
  ~Stmt() { sqlite3_finalize(s_); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;
  [[nodiscard]] absl::Status status() const {
    return s_ != nullptr ? absl::OkStatus() : SqlError(db_, "prepare");
  }
  Stmt& Bind(int i, int64_t v) {
    sqlite3_bind_int64(s_, i, v);
    return *this;
  }
  Stmt& Bind(int i, double v) {
    sqlite3_bind_double(s_, i, v);
    return *this;
  }
  Stmt& Bind(int i, const std::string& v) {
    sqlite3_bind_text(s_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Stmt& BindNull(int i) {
    sqlite3_bind_null(s_, i);
    return *this;
  }
  /// SQLITE_ROW -> true, SQLITE_DONE -> false, else an error.
  absl::StatusOr<bool> Step() {
    if (s_ == nullptr) return status();
    const int rc = sqlite3_step(s_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    if (rc == SQLITE_CONSTRAINT) {
      return absl::AlreadyExistsError(absl::StrCat("mission store: ", sqlite3_errmsg(db_)));
    }
    return SqlError(db_, "step");
  }
  absl::Status Run() {
    auto r = Step();
    return r.ok() ? absl::OkStatus() : r.status();
  }
  int64_t Int(int c) const { return sqlite3_column_int64(s_, c); }
  double Real(int c) const { return sqlite3_column_double(s_, c); }
  std::string Text(int c) const {
    const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(s_, c));
    return p != nullptr ? std::string(p, static_cast<std::size_t>(sqlite3_column_bytes(s_, c)))
                        : std::string();
  }

 private:
  sqlite3* db_;
  sqlite3_stmt* s_ = nullptr;
};

std::string JointsText(const std::vector<double>& q) {
  std::string s;
  for (std::size_t i = 0; i < q.size(); ++i)
    absl::StrAppendFormat(&s, "%s%.17g", i ? "," : "", q[i]);
  return s;
}

absl::StatusOr<std::vector<double>> ParseJoints(const std::string& s) {
  std::vector<double> q;
  if (s.empty()) return q;
  for (absl::string_view part : absl::StrSplit(s, ',')) {
    double v = 0;
    if (!absl::SimpleAtod(part, &v)) {
      return absl::DataLossError(absl::StrCat("mission store: bad joint list '", s, "'"));
    }
    q.push_back(v);
  }
  return q;
}

absl::StatusOr<sqlite3*> OpenDb(const std::string& path) {
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(path.c_str(), &db,
                      SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                      nullptr) != SQLITE_OK) {
    std::string msg = db != nullptr ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close(db);
    return absl::UnavailableError(absl::StrCat("mission store ", path, ": ", msg));
  }
  sqlite3_busy_timeout(db, 2000);
  // WAL: readers never block the writer; synchronous=FULL: a commit is on disk before it returns.
  absl::Status st = Exec(db,
                         "PRAGMA journal_mode=WAL; PRAGMA synchronous=FULL; "
                         "PRAGMA foreign_keys=ON;");
  if (st.ok()) {
    Stmt mode(db, "PRAGMA journal_mode;");
    auto row = mode.Step();
    if (!row.ok() || !*row || mode.Text(0) != "wal") {
      st = absl::FailedPreconditionError(absl::StrCat(
          "mission store ", path, ": WAL journal mode unavailable (on this file system?)"));
    }
  }
  if (!st.ok()) {
    sqlite3_close(db);
    return st;
  }
  return db;
}

absl::StatusOr<int> VersionOf(sqlite3* db) {
  Stmt t(db, "SELECT count(*) FROM sqlite_master WHERE type='table' AND name='schema_version';");
  ILOT_RETURN_IF_ERROR(t.status());
  ILOT_ASSIGN_OR_RETURN(bool row, t.Step());
  if (!row || t.Int(0) == 0) return 0;
  Stmt v(db, "SELECT version FROM schema_version;");
  ILOT_RETURN_IF_ERROR(v.status());
  ILOT_ASSIGN_OR_RETURN(row, v.Step());
  if (!row) return absl::DataLossError("mission store: schema_version is empty");
  return static_cast<int>(v.Int(0));
}

absl::Status Migrate(sqlite3* db, int target) {
  ILOT_ASSIGN_OR_RETURN(int version, VersionOf(db));
  if (version > kSchemaVersion) {
    return absl::FailedPreconditionError(absl::StrCat("mission store: schema version ", version,
                                                      " is newer than this build's ",
                                                      kSchemaVersion, " (a newer ilot wrote it)"));
  }
  for (int v = version + 1; v <= target; ++v) {
    ILOT_RETURN_IF_ERROR(Exec(db, "BEGIN IMMEDIATE;"));
    absl::Status st = Exec(db, kMigrations[v - 1]);
    if (st.ok()) {
      st = Exec(db, v == 1 ? "CREATE TABLE schema_version (version INTEGER NOT NULL);"
                             "INSERT INTO schema_version VALUES (1);"
                           : absl::StrCat("UPDATE schema_version SET version = ", v, ";"));
    }
    if (st.ok()) st = Exec(db, "COMMIT;");
    if (!st.ok()) {
      (void)Exec(db, "ROLLBACK;");
      return absl::InternalError(absl::StrCat("migration to schema v", v, ": ", st.message()));
    }
  }
  return absl::OkStatus();
}

// Rolls back on scope exit unless committed.
class Txn {
 public:
  explicit Txn(sqlite3* db) : db_(db) { status_ = Exec(db, "BEGIN IMMEDIATE;"); }
  ~Txn() {
    if (status_.ok() && !done_) (void)Exec(db_, "ROLLBACK;");
  }
  Txn(const Txn&) = delete;
  Txn& operator=(const Txn&) = delete;
  [[nodiscard]] const absl::Status& status() const { return status_; }
  absl::Status Commit() {
    absl::Status st = Exec(db_, "COMMIT;");
    if (st.ok()) done_ = true;
    return st;
  }

 private:
  sqlite3* db_;
  absl::Status status_;
  bool done_ = false;
};

constexpr char kMissionColumns[] =
    "id, state, reason, held_by_operator, priority, deadline_unix_ns, "
    "COALESCE(idempotency_key, ''), description, submitted_by, current_task, created_unix_ns, "
    "updated_unix_ns";

Mission MissionFromRow(const Stmt& s) {
  Mission m;
  m.id = static_cast<uint64_t>(s.Int(0));
  m.state = static_cast<State>(s.Int(1));
  m.reason = s.Text(2);
  m.held_by_operator = s.Int(3) != 0;
  m.priority = static_cast<int>(s.Int(4));
  m.deadline_unix_ns = s.Int(5);
  m.idempotency_key = s.Text(6);
  m.description = s.Text(7);
  m.submitted_by = s.Text(8);
  m.current_task = static_cast<uint32_t>(s.Int(9));
  m.created_unix_ns = s.Int(10);
  m.updated_unix_ns = s.Int(11);
  return m;
}

}  // namespace

absl::Status MigrateDatabase(const std::string& path, int target_version) {
  if (target_version < 1 || target_version > kSchemaVersion) {
    return absl::InvalidArgumentError(
        absl::StrCat("schema version ", target_version, " outside [1, ", kSchemaVersion, "]"));
  }
  ILOT_ASSIGN_OR_RETURN(sqlite3 * db, OpenDb(path));
  absl::Status st = Migrate(db, target_version);
  sqlite3_close(db);
  return st;
}

absl::StatusOr<int> SchemaVersionOf(const std::string& path) {
  ILOT_ASSIGN_OR_RETURN(sqlite3 * db, OpenDb(path));
  absl::StatusOr<int> v = VersionOf(db);
  sqlite3_close(db);
  return v;
}

struct MissionStore::Transition {
  /// Mutates the mission (read in the transaction) and appends its events (state = after).
  std::function<absl::Status(Mission&, std::vector<Event>&)> apply;
  int task = -1;  ///< the task row to write back, if any
};

absl::StatusOr<std::unique_ptr<MissionStore>> MissionStore::Open(const std::string& path,
                                                                 const util::Clock& clock) {
  ILOT_ASSIGN_OR_RETURN(sqlite3 * db, OpenDb(path));
  std::unique_ptr<MissionStore> s(new MissionStore(db, clock));
  ILOT_RETURN_IF_ERROR(Migrate(db, kSchemaVersion));
  Stmt last(db, "SELECT COALESCE(MAX(sequence), 0) FROM events;");
  ILOT_RETURN_IF_ERROR(last.status());
  ILOT_ASSIGN_OR_RETURN(bool row, last.Step());
  s->last_sequence_ = row ? static_cast<uint64_t>(last.Int(0)) : 0;
  return s;
}

MissionStore::~MissionStore() { sqlite3_close(db_); }

absl::StatusOr<Mission> MissionStore::GetLocked(uint64_t id) const {
  Stmt s(db_, absl::StrCat("SELECT ", kMissionColumns, " FROM missions WHERE id = ?;").c_str());
  ILOT_RETURN_IF_ERROR(s.status());
  s.Bind(1, static_cast<int64_t>(id));
  ILOT_ASSIGN_OR_RETURN(bool row, s.Step());
  if (!row) return absl::NotFoundError(absl::StrCat("id: no mission ", id));
  Mission m = MissionFromRow(s);
  Stmt t(db_,
         "SELECT pick_station, pick_joints, place_station, place_joints, done, attempts, "
         "started_unix_ns, finished_unix_ns, cycle_time_s FROM tasks WHERE mission_id = ? "
         "ORDER BY idx;");
  ILOT_RETURN_IF_ERROR(t.status());
  t.Bind(1, static_cast<int64_t>(id));
  while (true) {
    ILOT_ASSIGN_OR_RETURN(bool more, t.Step());
    if (!more) break;
    TaskRecord r;
    r.task.pick_station = t.Text(0);
    ILOT_ASSIGN_OR_RETURN(r.task.pick_q, ParseJoints(t.Text(1)));
    r.task.place_station = t.Text(2);
    ILOT_ASSIGN_OR_RETURN(r.task.place_q, ParseJoints(t.Text(3)));
    r.done = t.Int(4) != 0;
    r.attempts = static_cast<uint32_t>(t.Int(5));
    r.started_unix_ns = t.Int(6);
    r.finished_unix_ns = t.Int(7);
    r.cycle_time_s = t.Real(8);
    m.tasks.push_back(std::move(r));
  }
  return m;
}

absl::StatusOr<Mission> MissionStore::Get(uint64_t id) const {
  std::lock_guard<std::mutex> lock(mu_);
  return GetLocked(id);
}

absl::Status MissionStore::AppendEventLocked(const Event& e) {
  Stmt s(db_,
         "INSERT INTO events (mission_id, time_unix_ns, type, state, task, detail, cycle_time_s) "
         "VALUES (?, ?, ?, ?, ?, ?, ?);");
  ILOT_RETURN_IF_ERROR(s.status());
  s.Bind(1, static_cast<int64_t>(e.mission_id))
      .Bind(2, e.time_unix_ns)
      .Bind(3, static_cast<int64_t>(e.type))
      .Bind(4, static_cast<int64_t>(e.state))
      .Bind(5, static_cast<int64_t>(e.task))
      .Bind(6, e.detail)
      .Bind(7, e.cycle_time_s);
  return s.Run();
}

absl::StatusOr<SubmitResult> MissionStore::Submit(const ValidMission& v) {
  std::lock_guard<std::mutex> lock(mu_);
  Txn txn(db_);
  ILOT_RETURN_IF_ERROR(txn.status());
  if (!v.idempotency_key.empty()) {
    Stmt k(db_, "SELECT id, fingerprint FROM missions WHERE idempotency_key = ?;");
    ILOT_RETURN_IF_ERROR(k.status());
    k.Bind(1, v.idempotency_key);
    ILOT_ASSIGN_OR_RETURN(bool row, k.Step());
    if (row) {
      const auto id = static_cast<uint64_t>(k.Int(0));
      if (k.Text(1) != v.fingerprint) {
        return absl::AlreadyExistsError(
            absl::StrCat("idempotency_key: already used by mission ", id,
                         " for a different request (a new request needs a new key)"));
      }
      ILOT_ASSIGN_OR_RETURN(Mission m, GetLocked(id));
      return SubmitResult{std::move(m), false};
    }
  }
  const int64_t now = clock_.UnixNs();
  Stmt ins(db_,
           "INSERT INTO missions (idempotency_key, fingerprint, priority, deadline_unix_ns, "
           "description, submitted_by, state, created_unix_ns, updated_unix_ns) "
           "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?);");
  ILOT_RETURN_IF_ERROR(ins.status());
  if (v.idempotency_key.empty()) {
    ins.BindNull(1);
  } else {
    ins.Bind(1, v.idempotency_key);
  }
  ins.Bind(2, v.fingerprint)
      .Bind(3, static_cast<int64_t>(v.priority))
      .Bind(4, v.deadline_unix_ns)
      .Bind(5, v.description)
      .Bind(6, v.submitted_by)
      .Bind(7, static_cast<int64_t>(State::kQueued))
      .Bind(8, now)
      .Bind(9, now);
  ILOT_RETURN_IF_ERROR(ins.Run());
  const auto id = static_cast<uint64_t>(sqlite3_last_insert_rowid(db_));
  for (std::size_t i = 0; i < v.tasks.size(); ++i) {
    const ResolvedTask& t = v.tasks[i];
    Stmt ti(db_,
            "INSERT INTO tasks (mission_id, idx, pick_station, pick_joints, place_station, "
            "place_joints) VALUES (?, ?, ?, ?, ?, ?);");
    ILOT_RETURN_IF_ERROR(ti.status());
    ti.Bind(1, static_cast<int64_t>(id))
        .Bind(2, static_cast<int64_t>(i))
        .Bind(3, t.pick_station)
        .Bind(4, JointsText(t.pick_q))
        .Bind(5, t.place_station)
        .Bind(6, JointsText(t.place_q));
    ILOT_RETURN_IF_ERROR(ti.Run());
  }
  ILOT_RETURN_IF_ERROR(
      AppendEventLocked({.mission_id = id,
                         .type = EventType::kSubmitted,
                         .state = State::kQueued,
                         .detail = absl::StrCat(v.tasks.size(), " tasks, priority ", v.priority),
                         .time_unix_ns = now}));
  const auto seq = static_cast<uint64_t>(sqlite3_last_insert_rowid(db_));
  ILOT_RETURN_IF_ERROR(txn.Commit());
  {
    std::lock_guard<std::mutex> wl(wait_mu_);
    last_sequence_ = seq;
  }
  wait_cv_.notify_all();
  ILOT_ASSIGN_OR_RETURN(Mission m, GetLocked(id));
  return SubmitResult{std::move(m), true};
}

absl::StatusOr<Mission> MissionStore::Apply(uint64_t id, Action action, const Transition& t) {
  std::lock_guard<std::mutex> lock(mu_);
  Txn txn(db_);
  ILOT_RETURN_IF_ERROR(txn.status());
  ILOT_ASSIGN_OR_RETURN(Mission m, GetLocked(id));
  ILOT_RETURN_IF_ERROR(CheckTransition(m, action));
  std::vector<Event> events;
  ILOT_RETURN_IF_ERROR(t.apply(m, events));
  const int64_t now = clock_.UnixNs();
  m.updated_unix_ns = now;
  Stmt up(db_,
          "UPDATE missions SET state = ?, reason = ?, held_by_operator = ?, current_task = ?, "
          "updated_unix_ns = ? WHERE id = ?;");
  ILOT_RETURN_IF_ERROR(up.status());
  up.Bind(1, static_cast<int64_t>(m.state))
      .Bind(2, m.reason)
      .Bind(3, static_cast<int64_t>(m.held_by_operator))
      .Bind(4, static_cast<int64_t>(m.current_task))
      .Bind(5, now)
      .Bind(6, static_cast<int64_t>(id));
  ILOT_RETURN_IF_ERROR(up.Run());
  if (t.task >= 0) {
    const TaskRecord& r = m.tasks[static_cast<std::size_t>(t.task)];
    Stmt tu(db_,
            "UPDATE tasks SET done = ?, attempts = ?, started_unix_ns = ?, finished_unix_ns = ?, "
            "cycle_time_s = ? WHERE mission_id = ? AND idx = ?;");
    ILOT_RETURN_IF_ERROR(tu.status());
    tu.Bind(1, static_cast<int64_t>(r.done))
        .Bind(2, static_cast<int64_t>(r.attempts))
        .Bind(3, r.started_unix_ns)
        .Bind(4, r.finished_unix_ns)
        .Bind(5, r.cycle_time_s)
        .Bind(6, static_cast<int64_t>(id))
        .Bind(7, static_cast<int64_t>(t.task));
    ILOT_RETURN_IF_ERROR(tu.Run());
  }
  for (Event& e : events) {
    e.mission_id = id;
    e.time_unix_ns = now;
    ILOT_RETURN_IF_ERROR(AppendEventLocked(e));
  }
  const auto seq = static_cast<uint64_t>(sqlite3_last_insert_rowid(db_));
  ILOT_RETURN_IF_ERROR(txn.Commit());
  if (!events.empty()) {
    {
      std::lock_guard<std::mutex> wl(wait_mu_);
      last_sequence_ = seq;
    }
    wait_cv_.notify_all();
  }
  return m;
}

namespace {
absl::Status CheckTask(const Mission& m, uint32_t task) {
  if (task != m.current_task || task >= m.tasks.size()) {
    return absl::FailedPreconditionError(absl::StrCat("mission ", m.id, ": task ", task,
                                                      " is not the current task ", m.current_task));
  }
  return absl::OkStatus();
}
}  // namespace

absl::StatusOr<Mission> MissionStore::Start(uint64_t id) {
  return Apply(
      id, Action::kStart, {[](Mission& m, std::vector<Event>& ev) {
        m.state = State::kRunning;
        m.reason.clear();
        ev.push_back({.type = EventType::kStarted,
                      .state = m.state,
                      .task = m.current_task,
                      .detail = m.current_task == 0 ? std::string()
                                                    : absl::StrCat("from task ", m.current_task)});
        return absl::OkStatus();
      }});
}

absl::StatusOr<Mission> MissionStore::StartTask(uint64_t id, uint32_t task,
                                                const std::string& detail) {
  const int64_t now = clock_.UnixNs();
  return Apply(
      id, Action::kProgress,
      {[&](Mission& m, std::vector<Event>& ev) {
         ILOT_RETURN_IF_ERROR(CheckTask(m, task));
         TaskRecord& r = m.tasks[task];
         ++r.attempts;
         r.started_unix_ns = now;
         ev.push_back({.type = EventType::kTaskStarted,
                       .state = m.state,
                       .task = task,
                       .detail = r.attempts > 1 ? absl::StrCat("attempt ", r.attempts,
                                                               detail.empty() ? "" : ": ", detail)
                                                : detail});
         return absl::OkStatus();
       },
       static_cast<int>(task)});
}

absl::StatusOr<Mission> MissionStore::Grasped(uint64_t id, uint32_t task) {
  return Apply(
      id, Action::kProgress, {[&](Mission& m, std::vector<Event>& ev) {
        ILOT_RETURN_IF_ERROR(CheckTask(m, task));
        ev.push_back({.type = EventType::kGrasped, .state = m.state, .task = task, .detail = ""});
        return absl::OkStatus();
      }});
}

absl::StatusOr<Mission> MissionStore::TaskDone(uint64_t id, uint32_t task, double cycle_time_s) {
  const int64_t now = clock_.UnixNs();
  return Apply(id, Action::kProgress,
               {[&](Mission& m, std::vector<Event>& ev) {
                  ILOT_RETURN_IF_ERROR(CheckTask(m, task));
                  TaskRecord& r = m.tasks[task];
                  r.done = true;
                  r.finished_unix_ns = now;
                  r.cycle_time_s = cycle_time_s;
                  ++m.current_task;
                  ev.push_back({.type = EventType::kTaskDone,
                                .state = m.state,
                                .task = task,
                                .detail = absl::StrFormat("cycle %.3f s", cycle_time_s),
                                .cycle_time_s = cycle_time_s});
                  if (m.current_task == m.tasks.size()) {
                    m.state = State::kCompleted;
                    ev.push_back({.type = EventType::kCompleted,
                                  .state = m.state,
                                  .task = task,
                                  .detail = absl::StrCat(m.tasks.size(), " tasks done")});
                  }
                  return absl::OkStatus();
                },
                static_cast<int>(task)});
}

absl::StatusOr<Mission> MissionStore::AutoHold(uint64_t id, const std::string& reason) {
  return Apply(id, Action::kAutoHold, {[&](Mission& m, std::vector<Event>& ev) {
                 m.state = State::kHeld;
                 m.held_by_operator = false;
                 m.reason = reason;
                 ev.push_back({.type = EventType::kHeld,
                               .state = m.state,
                               .task = m.current_task,
                               .detail = "automatic: " + reason});
                 return absl::OkStatus();
               }});
}

absl::StatusOr<Mission> MissionStore::AutoResume(uint64_t id) {
  return Apply(id, Action::kAutoResume, {[&](Mission& m, std::vector<Event>& ev) {
                 m.state = State::kRunning;
                 m.reason.clear();
                 ev.push_back({.type = EventType::kResumed,
                               .state = m.state,
                               .task = m.current_task,
                               .detail = "automatic: the stop cleared"});
                 return absl::OkStatus();
               }});
}

absl::StatusOr<Mission> MissionStore::Hold(uint64_t id, const std::string& reason) {
  return Apply(id, Action::kHold, {[&](Mission& m, std::vector<Event>& ev) {
                 m.state = State::kHeld;
                 m.held_by_operator = true;
                 m.reason = reason.empty() ? "operator hold" : reason;
                 ev.push_back({.type = EventType::kHeld,
                               .state = m.state,
                               .task = m.current_task,
                               .detail = "operator: " + m.reason});
                 return absl::OkStatus();
               }});
}

absl::StatusOr<Mission> MissionStore::Resume(uint64_t id) {
  return Apply(id, Action::kResume, {[&](Mission& m, std::vector<Event>& ev) {
                 m.state = State::kQueued;
                 m.held_by_operator = false;
                 m.reason.clear();
                 ev.push_back({.type = EventType::kResumed,
                               .state = m.state,
                               .task = m.current_task,
                               .detail = "operator: back in the queue"});
                 return absl::OkStatus();
               }});
}

absl::StatusOr<Mission> MissionStore::Abort(uint64_t id, const std::string& reason) {
  return Apply(id, Action::kAbort, {[&](Mission& m, std::vector<Event>& ev) {
                 m.state = State::kAborted;
                 m.held_by_operator = false;
                 m.reason = reason;
                 ev.push_back({.type = EventType::kAborted,
                               .state = m.state,
                               .task = m.current_task,
                               .detail = reason});
                 return absl::OkStatus();
               }});
}

absl::StatusOr<Mission> MissionStore::Cancel(uint64_t id, const std::string& reason) {
  return Apply(id, Action::kCancel, {[&](Mission& m, std::vector<Event>& ev) {
                 m.state = State::kCancelled;
                 m.held_by_operator = false;
                 m.reason = reason.empty() ? "cancelled" : reason;
                 ev.push_back({.type = EventType::kCancelled,
                               .state = m.state,
                               .task = m.current_task,
                               .detail = m.reason});
                 return absl::OkStatus();
               }});
}

absl::StatusOr<Mission> MissionStore::Recovered(uint64_t id, const std::string& detail) {
  // Allowed wherever an abort is (any state not final); the state is unchanged.
  return Apply(id, Action::kAbort, {[&](Mission& m, std::vector<Event>& ev) {
                 ev.push_back({.type = EventType::kRecovered,
                               .state = m.state,
                               .task = m.current_task,
                               .detail = detail});
                 return absl::OkStatus();
               }});
}

absl::StatusOr<std::optional<Mission>> MissionStore::NextQueued() const {
  std::lock_guard<std::mutex> lock(mu_);
  Stmt s(db_, "SELECT id FROM missions WHERE state = ? ORDER BY priority DESC, id LIMIT 1;");
  ILOT_RETURN_IF_ERROR(s.status());
  s.Bind(1, static_cast<int64_t>(State::kQueued));
  ILOT_ASSIGN_OR_RETURN(bool row, s.Step());
  if (!row) return std::optional<Mission>();
  ILOT_ASSIGN_OR_RETURN(Mission m, GetLocked(static_cast<uint64_t>(s.Int(0))));
  return std::optional<Mission>(std::move(m));
}

absl::StatusOr<std::vector<Mission>> MissionStore::Active() const {
  std::lock_guard<std::mutex> lock(mu_);
  Stmt s(db_,
         "SELECT id FROM missions WHERE state = ? OR (state = ? AND held_by_operator = 0) "
         "ORDER BY id;");
  ILOT_RETURN_IF_ERROR(s.status());
  s.Bind(1, static_cast<int64_t>(State::kRunning)).Bind(2, static_cast<int64_t>(State::kHeld));
  std::vector<uint64_t> ids;
  while (true) {
    ILOT_ASSIGN_OR_RETURN(bool row, s.Step());
    if (!row) break;
    ids.push_back(static_cast<uint64_t>(s.Int(0)));
  }
  std::vector<Mission> out;
  for (uint64_t id : ids) {
    ILOT_ASSIGN_OR_RETURN(Mission m, GetLocked(id));
    out.push_back(std::move(m));
  }
  return out;
}

absl::StatusOr<ListPage> MissionStore::List(const std::vector<State>& states, uint64_t after_id,
                                            std::size_t page_size) const {
  std::string sql = absl::StrCat("SELECT id FROM missions WHERE id > ?");
  if (!states.empty()) {
    sql += " AND state IN (";
    for (std::size_t i = 0; i < states.size(); ++i) sql += i ? ",?" : "?";
    sql += ")";
  }
  sql += " ORDER BY id LIMIT ?;";
  std::lock_guard<std::mutex> lock(mu_);
  Stmt s(db_, sql.c_str());
  ILOT_RETURN_IF_ERROR(s.status());
  int b = 1;
  s.Bind(b++, static_cast<int64_t>(after_id));
  for (State st : states) s.Bind(b++, static_cast<int64_t>(st));
  s.Bind(b, static_cast<int64_t>(page_size + 1));  // one more: is there a next page?
  std::vector<uint64_t> ids;
  while (true) {
    ILOT_ASSIGN_OR_RETURN(bool row, s.Step());
    if (!row) break;
    ids.push_back(static_cast<uint64_t>(s.Int(0)));
  }
  ListPage page;
  const bool more = ids.size() > page_size;
  if (more) ids.resize(page_size);
  for (uint64_t id : ids) {
    ILOT_ASSIGN_OR_RETURN(Mission m, GetLocked(id));
    page.missions.push_back(std::move(m));
  }
  if (more && !ids.empty()) page.next_after_id = ids.back();
  return page;
}

absl::StatusOr<std::vector<Event>> MissionStore::EventsAfter(uint64_t after_sequence,
                                                             uint64_t mission_id,
                                                             std::size_t limit) const {
  std::lock_guard<std::mutex> lock(mu_);
  Stmt s(db_,
         "SELECT sequence, mission_id, type, state, task, detail, cycle_time_s, time_unix_ns "
         "FROM events WHERE sequence > ? AND (? = 0 OR mission_id = ?) ORDER BY sequence "
         "LIMIT ?;");
  ILOT_RETURN_IF_ERROR(s.status());
  s.Bind(1, static_cast<int64_t>(after_sequence))
      .Bind(2, static_cast<int64_t>(mission_id))
      .Bind(3, static_cast<int64_t>(mission_id))
      .Bind(4, static_cast<int64_t>(limit));
  std::vector<Event> out;
  while (true) {
    ILOT_ASSIGN_OR_RETURN(bool row, s.Step());
    if (!row) break;
    Event e;
    e.sequence = static_cast<uint64_t>(s.Int(0));
    e.mission_id = static_cast<uint64_t>(s.Int(1));
    e.type = static_cast<EventType>(s.Int(2));
    e.state = static_cast<State>(s.Int(3));
    e.task = static_cast<uint32_t>(s.Int(4));
    e.detail = s.Text(5);
    e.cycle_time_s = s.Real(6);
    e.time_unix_ns = s.Int(7);
    out.push_back(std::move(e));
  }
  return out;
}

bool MissionStore::WaitForEventAfter(uint64_t sequence, std::chrono::milliseconds timeout) const {
  std::unique_lock<std::mutex> lock(wait_mu_);
  return wait_cv_.wait_for(lock, timeout, [&] { return last_sequence_.load() > sequence; });
}

void MissionStore::WakeAll() const {
  std::lock_guard<std::mutex> lock(wait_mu_);
  wait_cv_.notify_all();
}

}  // namespace ilot::mission
