// The job store on SQLite — the only file that includes sqlite3.h.
#include "crdbrd/station/store.hpp"

#include <sqlite3.h>

#include <chrono>
#include <mutex>
#include <type_traits>

#include "crdbrd/planner/error.hpp"

namespace crdbrd::station {

namespace {

constexpr const char* kStateNames[] = {"queued", "planning", "ready",   "cutting",    "paused",
                                       "done",   "failed",   "aborted", "interrupted"};

double now_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

/// A prepared statement, finalized on scope exit.
class Stmt {
 public:
  Stmt(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &s_, nullptr) != SQLITE_OK)
      throw Error(ExitCode::write_failed, std::string("job store: ") + sqlite3_errmsg(db) + " in " + sql);
  }
  ~Stmt() { sqlite3_finalize(s_); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;
  Stmt& bind(int i, const std::string& v) {
    sqlite3_bind_text(s_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Stmt& bind(int i, std::int64_t v) {
    sqlite3_bind_int64(s_, i, v);
    return *this;
  }
  Stmt& bind(int i, int v) { return bind(i, static_cast<std::int64_t>(v)); }
  Stmt& bind(int i, double v) {
    sqlite3_bind_double(s_, i, v);
    return *this;
  }
  /// true: a row is there.
  bool step() {
    const int rc = sqlite3_step(s_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    throw Error(ExitCode::write_failed, std::string("job store: ") + sqlite3_errmsg(db_));
  }
  std::string text(int c) const {
    const auto* p = sqlite3_column_text(s_, c);
    return p ? std::string(reinterpret_cast<const char*>(p), static_cast<std::size_t>(sqlite3_column_bytes(s_, c)))
             : std::string();
  }
  std::int64_t integer(int c) const { return sqlite3_column_int64(s_, c); }
  double real(int c) const { return sqlite3_column_double(s_, c); }

 private:
  sqlite3* db_;
  sqlite3_stmt* s_ = nullptr;
};

constexpr const char* kJobColumns =
    "id, name, state, source_kind, mesh_path, options, machine, sheet, sheets, job_dir, progress, message, created, "
    "updated, attempts";

Job job_of(const Stmt& s) {
  Job j;
  j.id = s.integer(0);
  j.name = s.text(1);
  j.state = parse_job_state(s.text(2)).value_or(JobState::failed);
  j.source_kind = s.text(3);
  j.mesh_path = s.text(4);
  j.options_json = s.text(5);
  j.machine = s.text(6);
  j.sheet = static_cast<int>(s.integer(7));
  j.sheets = static_cast<int>(s.integer(8));
  j.job_dir = s.text(9);
  j.progress = s.real(10);
  j.message = s.text(11);
  j.created = s.real(12);
  j.updated = s.real(13);
  j.attempts = static_cast<int>(s.integer(14));
  return j;
}

bool state_in(JobState s, const std::vector<JobState>& from) {
  if (from.empty()) return true;
  for (JobState f : from)
    if (f == s) return true;
  return false;
}

}  // namespace

const char* job_state_name(JobState state) { return kStateNames[static_cast<int>(state)]; }

std::optional<JobState> parse_job_state(const std::string& name) {
  for (int i = 0; i < 9; ++i)
    if (name == kStateNames[i]) return static_cast<JobState>(i);
  return std::nullopt;
}

struct Store::Impl {
  sqlite3* db = nullptr;
  mutable std::mutex mutex;
  Recovery recovery;
  std::string path;

  void exec(const char* sql) const {
    char* err = nullptr;
    if (sqlite3_exec(db, sql, nullptr, nullptr, &err) != SQLITE_OK) {
      const std::string m = err ? err : "unknown error";
      sqlite3_free(err);
      throw Error(ExitCode::write_failed, "job store " + path + ": " + m + " in " + sql);
    }
  }

  /// Runs `body` in one write transaction (rolled back if it throws).
  template <class F>
  auto transaction(F&& body) const {
    exec("BEGIN IMMEDIATE");
    try {
      if constexpr (std::is_void_v<decltype(body())>) {
        body();
        exec("COMMIT");
      } else {
        auto r = body();
        exec("COMMIT");
        return r;
      }
    } catch (...) {
      sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr);
      throw;
    }
  }

  /// A transaction whose commit does not wait for the disk (WAL with synchronous=NORMAL): it
  /// survives a crash of the station, not a power cut; the next ordinary commit makes it durable.
  /// For what is written from a cut's own thread (progress, log lines): a slow fsync there would
  /// stop the machine's stream.
  template <class F>
  void light_transaction(F&& body) const {
    exec("PRAGMA synchronous=NORMAL");
    try {
      transaction(body);
    } catch (...) {
      sqlite3_exec(db, "PRAGMA synchronous=FULL", nullptr, nullptr, nullptr);
      throw;
    }
    exec("PRAGMA synchronous=FULL");
  }

  std::optional<Job> load(std::int64_t id) const {
    Stmt s(db, (std::string("SELECT ") + kJobColumns + " FROM jobs WHERE id = ?").c_str());
    s.bind(1, id);
    if (!s.step()) return std::nullopt;
    return job_of(s);
  }

  /// Binds name .. attempts as parameters 1..13, in the order both the INSERT and the UPDATE use.
  static void bind_fields(Stmt& s, const Job& j) {
    s.bind(1, j.name).bind(2, std::string(job_state_name(j.state))).bind(3, j.source_kind).bind(4, j.mesh_path);
    s.bind(5, j.options_json).bind(6, j.machine).bind(7, j.sheet).bind(8, j.sheets).bind(9, j.job_dir);
    s.bind(10, j.progress).bind(11, j.message).bind(12, j.updated).bind(13, j.attempts);
  }

  void save(const Job& j) const {
    Stmt s(db,
           "UPDATE jobs SET name=?, state=?, source_kind=?, mesh_path=?, options=?, machine=?, sheet=?, sheets=?, "
           "job_dir=?, progress=?, message=?, updated=?, attempts=? WHERE id=?");
    bind_fields(s, j);
    s.bind(14, j.id);
    s.step();
  }

  void event(std::int64_t id, const std::string& text) const {
    Stmt s(db, "INSERT INTO events(job_id, time, text) VALUES(?, ?, ?)");
    s.bind(1, id).bind(2, now_s()).bind(3, text);
    s.step();
  }
};

Store::Store(const std::string& path) : impl_(std::make_unique<Impl>()) {
  impl_->path = path;
  if (sqlite3_open_v2(path.c_str(), &impl_->db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                      nullptr) != SQLITE_OK) {
    const std::string m = impl_->db ? sqlite3_errmsg(impl_->db) : "out of memory";
    sqlite3_close(impl_->db);
    throw Error(ExitCode::file_unreadable, path + ": cannot open the job store: " + m);
  }
  try {
    sqlite3_busy_timeout(impl_->db, 10000);
    impl_->exec("PRAGMA journal_mode=WAL");
    impl_->exec("PRAGMA synchronous=FULL");
    impl_->exec("PRAGMA foreign_keys=ON");
    impl_->transaction([&] {
      impl_->exec(
          "CREATE TABLE IF NOT EXISTS jobs("
          " id INTEGER PRIMARY KEY AUTOINCREMENT, name TEXT NOT NULL, state TEXT NOT NULL,"
          " source_kind TEXT NOT NULL CHECK(source_kind IN ('mesh','job')), mesh_path TEXT NOT NULL,"
          " options TEXT NOT NULL, machine TEXT NOT NULL, sheet INTEGER NOT NULL, sheets INTEGER NOT NULL,"
          " job_dir TEXT NOT NULL, progress REAL NOT NULL, message TEXT NOT NULL,"
          " created REAL NOT NULL, updated REAL NOT NULL, attempts INTEGER NOT NULL DEFAULT 0)");
      // A store from before the attempts column.
      bool has_attempts = false;
      {
        Stmt s(impl_->db, "PRAGMA table_info(jobs)");
        while (s.step()) has_attempts = has_attempts || s.text(1) == "attempts";
      }
      if (!has_attempts) impl_->exec("ALTER TABLE jobs ADD COLUMN attempts INTEGER NOT NULL DEFAULT 0");
      impl_->exec(
          "CREATE TABLE IF NOT EXISTS events("
          " seq INTEGER PRIMARY KEY AUTOINCREMENT, job_id INTEGER NOT NULL REFERENCES jobs(id),"
          " time REAL NOT NULL, text TEXT NOT NULL)");
      impl_->exec("CREATE INDEX IF NOT EXISTS events_by_job ON events(job_id)");
      // Crash recovery: what was running when the station went away. A job whose planning was
      // interrupted that way kAttemptsOnRestart times is not queued a third time.
      std::vector<std::int64_t> fix;
      {
        Stmt s(impl_->db, "SELECT id FROM jobs WHERE state IN ('planning', 'cutting', 'paused')");
        while (s.step()) fix.push_back(s.integer(0));
      }
      for (const std::int64_t id : fix) {
        Job j = *impl_->load(id);
        const std::string was = job_state_name(j.state);
        if (j.state != JobState::planning) {
          j.state = JobState::interrupted;
          j.message = "the station went away during the cut: resume it with start";
          ++impl_->recovery.interrupted;
        } else if (j.attempts >= kAttemptsOnRestart) {
          j.state = JobState::failed;
          j.message = "planning was interrupted twice when the station went away; not tried again: submit it again";
          ++impl_->recovery.failed;
        } else {
          j.state = JobState::queued;
          j.message = "the station restarted during planning: queued again";
          ++impl_->recovery.requeued;
        }
        j.updated = now_s();
        impl_->save(j);
        impl_->event(id, was + " -> " + job_state_name(j.state) + ": " + j.message);
      }
    });
  } catch (...) {
    sqlite3_close(impl_->db);
    throw;
  }
}

Store::~Store() { sqlite3_close(impl_->db); }

const Recovery& Store::recovery() const { return impl_->recovery; }

Job Store::add_job(Job job, const std::function<void(Job&)>& place) {
  std::lock_guard lock(impl_->mutex);
  return impl_->transaction([&] {
    job.created = job.updated = now_s();
    Stmt s(impl_->db,
           "INSERT INTO jobs(name, state, source_kind, mesh_path, options, machine, sheet, sheets, job_dir, progress,"
           " message, updated, attempts, created) VALUES(?,?,?,?,?,?,?,?,?,?,?,?,?,?)");
    Impl::bind_fields(s, job);
    s.bind(14, job.created);
    s.step();
    job.id = sqlite3_last_insert_rowid(impl_->db);
    if (place) {
      place(job);
      impl_->save(job);
    }
    impl_->event(job.id, std::string("submitted: ") + job_state_name(job.state));
    return job;
  });
}

std::optional<Job> Store::job(std::int64_t id) const {
  std::lock_guard lock(impl_->mutex);
  return impl_->load(id);
}

int Store::unfinished_jobs() const {
  std::lock_guard lock(impl_->mutex);
  Stmt s(impl_->db, "SELECT COUNT(*) FROM jobs WHERE state NOT IN ('done', 'failed', 'aborted')");
  s.step();
  return static_cast<int>(s.integer(0));
}

std::vector<Job> Store::jobs() const {
  std::lock_guard lock(impl_->mutex);
  std::vector<Job> out;
  Stmt s(impl_->db, (std::string("SELECT ") + kJobColumns + " FROM jobs ORDER BY id").c_str());
  while (s.step()) out.push_back(job_of(s));
  return out;
}

std::optional<Job> Store::set_state(std::int64_t id, JobState to, const std::string& message,
                                    const std::vector<JobState>& from) {
  return update(
      id,
      [&](Job& j) {
        j.state = to;
        j.message = message;
      },
      "", from);
}

std::optional<Job> Store::update(std::int64_t id, const std::function<void(Job&)>& change, const std::string& event,
                                 const std::vector<JobState>& from) {
  std::lock_guard lock(impl_->mutex);
  return impl_->transaction([&]() -> std::optional<Job> {
    std::optional<Job> j = impl_->load(id);
    if (!j || !state_in(j->state, from)) return std::nullopt;
    const JobState was = j->state;
    change(*j);
    j->updated = now_s();
    impl_->save(*j);
    std::string text = event;
    if (text.empty()) {
      text = std::string(job_state_name(was)) + " -> " + job_state_name(j->state);
      if (!j->message.empty()) text += ": " + j->message;
    }
    impl_->event(id, text);
    return j;
  });
}

void Store::set_progress(std::int64_t id, double fraction) {
  std::lock_guard lock(impl_->mutex);
  impl_->light_transaction([&] {
    Stmt s(impl_->db, "UPDATE jobs SET progress=?, updated=? WHERE id=?");
    s.bind(1, fraction).bind(2, now_s()).bind(3, id);
    s.step();
  });
}

std::optional<Job> Store::claim_queued() {
  std::lock_guard lock(impl_->mutex);
  return impl_->transaction([&]() -> std::optional<Job> {
    std::int64_t id = 0;
    {
      Stmt s(impl_->db, "SELECT id FROM jobs WHERE state='queued' ORDER BY id LIMIT 1");
      if (!s.step()) return std::nullopt;
      id = s.integer(0);
    }
    Job j = *impl_->load(id);
    j.state = JobState::planning;
    j.message = "";
    j.updated = now_s();
    ++j.attempts;
    impl_->save(j);
    impl_->event(id, j.attempts > 1 ? "queued -> planning (attempt " + std::to_string(j.attempts) + ")"
                                    : std::string("queued -> planning"));
    return j;
  });
}

void Store::add_event(std::int64_t id, const std::string& text) {
  std::lock_guard lock(impl_->mutex);
  impl_->light_transaction([&] { impl_->event(id, text); });
}

std::vector<JobEvent> Store::events(std::int64_t id) const {
  std::lock_guard lock(impl_->mutex);
  std::vector<JobEvent> out;
  Stmt s(impl_->db, "SELECT job_id, time, text FROM events WHERE job_id=? ORDER BY seq");
  s.bind(1, id);
  while (s.step()) out.push_back({s.integer(0), s.real(1), s.text(2)});
  return out;
}

std::string Store::integrity_check() const {
  std::lock_guard lock(impl_->mutex);
  Stmt s(impl_->db, "PRAGMA integrity_check");
  std::string out;
  while (s.step()) {
    if (!out.empty()) out += '\n';
    out += s.text(0);
  }
  return out;
}

}  // namespace crdbrd::station
