// The job store: its transitions and crash recovery (a job whose planning was interrupted twice
// fails instead of being queued again; an older database gets the attempts column), and kill -9
// at random moments: the database opens, every committed job is there, each job's row agrees
// with its events, nothing is corrupt.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <map>
#include <random>

#include "crdbrd/station/store.hpp"
#include "station_support.hpp"

// Only to make a database as an older station made it (the library links SQLite; nothing else
// in the tests uses it).
#include <sqlite3.h>

namespace {

using namespace crdbrd::station;

TEST(StationStore, TransitionsEventsAndRecovery) {
  station_test::Scratch s;
  const std::string db = (s.dir() / "station.db").string();
  std::int64_t a = 0, b = 0, c = 0;
  {
    Store st(db);
    EXPECT_EQ(st.integrity_check(), "ok");
    Job j;
    j.name = "elephant.off";
    j.machine = "laser";
    a = st.add_job(j, [](Job& k) { k.mesh_path = "uploads/" + std::to_string(k.id) + ".off"; }).id;
    b = st.add_job(j).id;
    c = st.add_job(j).id;
    EXPECT_LT(a, b);
    EXPECT_EQ(st.job(a)->mesh_path, "uploads/" + std::to_string(a) + ".off");
    EXPECT_THROW(st.add_job(j, [](Job&) { throw std::runtime_error("no room"); }), std::runtime_error);
    EXPECT_EQ(st.jobs().size(), 3u) << "a failed placement inserts nothing";
    // The oldest queued job is claimed first, once.
    EXPECT_EQ(st.claim_queued()->id, a);
    EXPECT_EQ(st.job(a)->state, JobState::planning);
    EXPECT_EQ(st.claim_queued()->id, b);
    const auto ready = st.set_state(b, JobState::ready, "planned", {JobState::planning});
    ASSERT_TRUE(ready.has_value());
    EXPECT_EQ(ready->state, JobState::ready) << "the job as written";
    EXPECT_EQ(ready->message, "planned");
    EXPECT_FALSE(st.set_state(b, JobState::cutting, "", {JobState::queued}).has_value()) << "state guard";
    EXPECT_TRUE(st.set_state(b, JobState::cutting, "").has_value());
    EXPECT_FALSE(st.set_state(999, JobState::done, "").has_value());
    st.set_progress(b, 0.25);
    EXPECT_DOUBLE_EQ(st.job(b)->progress, 0.25);
    EXPECT_EQ(st.job(b)->message, "");
    EXPECT_EQ(st.events(b).size(), 4u);  // submitted, planning, ready, cutting
    EXPECT_EQ(st.job(c)->state, JobState::queued);
    EXPECT_EQ(st.recovery().requeued + st.recovery().interrupted, 0);
  }
  // Reopened as after a crash: planning → queued, cutting → interrupted.
  Store st(db);
  EXPECT_EQ(st.recovery().requeued, 1);
  EXPECT_EQ(st.recovery().interrupted, 1);
  EXPECT_EQ(st.job(a)->state, JobState::queued);
  EXPECT_EQ(st.job(b)->state, JobState::interrupted);
  EXPECT_NE(st.job(b)->message.find("resume"), std::string::npos);
  EXPECT_EQ(st.job(c)->state, JobState::queued);
  EXPECT_EQ(st.events(b).back().text.rfind("cutting -> interrupted", 0), 0u) << st.events(b).back().text;
  EXPECT_EQ(parse_job_state("paused"), JobState::paused);
  EXPECT_FALSE(parse_job_state("bogus"));
  EXPECT_STREQ(job_state_name(JobState::interrupted), "interrupted");
}

// A job whose planning the station's going away interrupted twice is not queued a third time:
// it may be what took the station down.
TEST(StationStore, APlanningJobInterruptedTwiceFailsOnOpen) {
  station_test::Scratch s;
  const std::string db = (s.dir() / "station.db").string();
  std::int64_t once = 0, twice = 0;
  {
    Store st(db);
    Job j;
    j.name = "elephant.off";
    j.machine = "laser";
    once = st.add_job(j).id;
    twice = st.add_job(j).id;
    EXPECT_EQ(st.job(once)->attempts, 0);
    EXPECT_EQ(st.claim_queued()->attempts, 1);
    EXPECT_EQ(st.claim_queued()->id, twice);
    // As the recovery of a first crash would: queued again, then claimed once more.
    ASSERT_TRUE(st.set_state(twice, JobState::queued, "", {JobState::planning}).has_value());
    const auto again = st.claim_queued();
    ASSERT_TRUE(again.has_value());
    EXPECT_EQ(again->id, twice);
    EXPECT_EQ(again->attempts, 2);
    EXPECT_EQ(st.events(twice).back().text, "queued -> planning (attempt 2)");
  }
  Store st(db);  // as after the second crash
  EXPECT_EQ(st.recovery().requeued, 1);
  EXPECT_EQ(st.recovery().failed, 1);
  EXPECT_EQ(st.job(once)->state, JobState::queued) << "one interruption: queued again";
  EXPECT_EQ(st.job(once)->attempts, 1);
  const Job failed = *st.job(twice);
  EXPECT_EQ(failed.state, JobState::failed);
  EXPECT_EQ(failed.message, "planning was interrupted twice when the station went away; not tried again: submit it again");
  EXPECT_EQ(st.events(twice).back().text, "planning -> failed: " + failed.message);
  EXPECT_EQ(st.claim_queued()->id, once) << "only the other one is planned again";
  EXPECT_FALSE(st.claim_queued().has_value());
}

// A database made before the attempts column: opened, the column is added (0 for every job).
TEST(StationStore, AStoreFromBeforeAttemptsGetsTheColumn) {
  station_test::Scratch s;
  const std::string db = (s.dir() / "station.db").string();
  {
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open(db.c_str(), &raw), SQLITE_OK);
    const char* old_schema =
        "CREATE TABLE jobs(id INTEGER PRIMARY KEY AUTOINCREMENT, name TEXT NOT NULL, state TEXT NOT NULL,"
        " source_kind TEXT NOT NULL CHECK(source_kind IN ('mesh','job')), mesh_path TEXT NOT NULL,"
        " options TEXT NOT NULL, machine TEXT NOT NULL, sheet INTEGER NOT NULL, sheets INTEGER NOT NULL,"
        " job_dir TEXT NOT NULL, progress REAL NOT NULL, message TEXT NOT NULL,"
        " created REAL NOT NULL, updated REAL NOT NULL);"
        "CREATE TABLE events(seq INTEGER PRIMARY KEY AUTOINCREMENT, job_id INTEGER NOT NULL REFERENCES jobs(id),"
        " time REAL NOT NULL, text TEXT NOT NULL);"
        "INSERT INTO jobs(name, state, source_kind, mesh_path, options, machine, sheet, sheets, job_dir, progress,"
        " message, created, updated) VALUES('old.off', 'planning', 'mesh', 'uploads/1.off', '{}', 'laser', 1, 0,"
        " 'jobs/1', 0, '', 1, 1);";
    ASSERT_EQ(sqlite3_exec(raw, old_schema, nullptr, nullptr, nullptr), SQLITE_OK) << sqlite3_errmsg(raw);
    sqlite3_close(raw);
  }
  Store st(db);
  EXPECT_EQ(st.integrity_check(), "ok");
  ASSERT_EQ(st.jobs().size(), 1u);
  EXPECT_EQ(st.jobs()[0].name, "old.off");
  EXPECT_EQ(st.jobs()[0].state, JobState::queued) << "planning when it went away, never counted: queued again";
  EXPECT_EQ(st.recovery().requeued, 1);
  EXPECT_EQ(st.claim_queued()->attempts, 1);
  Job j;
  j.name = "new.off";
  EXPECT_EQ(st.add_job(j).attempts, 0);
}

// The life of a job in the child: each step is one transaction.
const JobState kSteps[] = {JobState::queued, JobState::planning, JobState::ready, JobState::cutting,
                           JobState::paused, JobState::cutting,  JobState::done};
constexpr int kStepCount = 7;

JobState recovered(JobState s) {
  if (s == JobState::planning) return JobState::queued;
  if (s == JobState::cutting || s == JobState::paused) return JobState::interrupted;
  return s;
}

[[noreturn]] void child(const std::string& db, int report_fd, unsigned seed) {
  try {
    Store st(db);
    std::mt19937 rng(seed);
    std::vector<std::pair<std::int64_t, int>> live;  // job, step done
    while (true) {
      if (live.size() < 4 || rng() % 3 == 0) {
        Job j;
        j.name = "job-" + std::to_string(rng() % 1000) + ".off";
        j.options_json = R"({"grid":"4"})";
        const std::int64_t id = st.add_job(j).id;
        live.emplace_back(id, 0);
        const std::string line = std::to_string(id) + " 0\n";
        if (::write(report_fd, line.data(), line.size()) < 0) _exit(3);
        continue;
      }
      auto& [id, step] = live[rng() % live.size()];
      const int next = step + 1;
      st.update(
          id,
          [&](Job& k) {
            k.state = kSteps[next];
            k.progress = next / 6.0;
            k.message = "step " + std::to_string(next);
          },
          std::string("step ") + std::to_string(next));
      step = next;
      const std::string line = std::to_string(id) + " " + std::to_string(next) + "\n";
      if (::write(report_fd, line.data(), line.size()) < 0) _exit(3);
      if (step == kStepCount - 1) live.erase(std::find_if(live.begin(), live.end(), [&](auto& p) { return p.first == id; }));
    }
  } catch (...) {
    _exit(2);
  }
}

TEST(StationStore, SurvivesKillDashNineAtRandomMoments) {
  station_test::Scratch s;
  const std::string db = (s.dir() / "station.db").string();
  std::mt19937 rng(12345);
  std::map<std::int64_t, int> reported;  // job → last step the child saw committed
  for (int round = 0; round < 8; ++round) {
    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      ::close(fds[0]);
      child(db, fds[1], static_cast<unsigned>(round * 7919 + 1));
    }
    ::close(fds[1]);
    // The first commit is reported before the random moment starts (a loaded machine may take
    // longer than the shortest wait to open the database at all).
    std::string text;
    char buf[4096];
    if (const ssize_t first = ::read(fds[0], buf, sizeof buf); first > 0) text.append(buf, static_cast<std::size_t>(first));
    std::this_thread::sleep_for(std::chrono::milliseconds(30 + rng() % 300));
    ASSERT_EQ(::kill(pid, SIGKILL), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFSIGNALED(status)) << "the child ended by itself: status " << status;
    for (ssize_t n; (n = ::read(fds[0], buf, sizeof buf)) > 0;) text.append(buf, static_cast<std::size_t>(n));
    ::close(fds[0]);
    std::istringstream in(text);
    std::int64_t id;
    int step;
    int lines = 0;
    while (in >> id >> step) {
      reported[id] = step;
      ++lines;
    }
    EXPECT_GT(lines, 0) << "round " << round << ": the child committed nothing";

    // Reopen as the station would after the crash.
    Store st(db);
    ASSERT_EQ(st.integrity_check(), "ok") << "round " << round;
    const auto jobs = st.jobs();
    std::map<std::int64_t, Job> by_id;
    for (const auto& j : jobs) by_id[j.id] = j;
    int unreported = 0;
    for (const auto& [jid, j] : by_id) {
      // A job added but not yet reported (killed between the commit and the report) has no step.
      const bool known = reported.count(jid) > 0;
      const int last = known ? reported[jid] : 0;
      unreported += !known;
      // The row and the events agree: the job's state is the one its events lead to.
      const auto ev = st.events(jid);
      const bool was_recovered = !ev.empty() && ev.back().text.find(" -> ") != std::string::npos &&
                                 ev.back().text.rfind("step", 0) != 0;
      int steps_seen = 0;
      for (const auto& e : ev) steps_seen += e.text.rfind("step ", 0) == 0;
      EXPECT_TRUE(steps_seen == last || (known && steps_seen == last + 1))
          << "job " << jid << ": " << steps_seen << " steps in the events, " << last << " reported";
      EXPECT_EQ(j.state, recovered(kSteps[steps_seen])) << "job " << jid << " (" << steps_seen << " steps)";
      if (steps_seen > 0 && !was_recovered) {
        EXPECT_EQ(j.message, "step " + std::to_string(steps_seen));
      }
      EXPECT_NE(j.state, JobState::planning);
      EXPECT_NE(j.state, JobState::cutting);
      EXPECT_NE(j.state, JobState::paused);
      reported[jid] = steps_seen;  // the next round starts from what is stored
    }
    EXPECT_LE(unreported, 1) << "round " << round;
    for (const auto& [jid, last] : reported) {
      EXPECT_TRUE(by_id.count(jid)) << "round " << round << ": committed job " << jid << " is lost";
    }
  }
}

}  // namespace
