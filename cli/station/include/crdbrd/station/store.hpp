#pragma once
/// \file store.hpp
/// The station's persistent job queue: one SQLite database (WAL, synchronous=FULL) with a table of
/// jobs and an append-only table of events. Every change of a job is one transaction, so a killed
/// station leaves every job either before or after a change, never in between (progress and
/// events other than state changes: see set_progress). Thread-safe.
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace crdbrd::station {

/// queued → planning → ready → cutting ⇄ paused → done (or ready again for the next sheet);
/// failed, aborted, interrupted (resumable: the station or the machine went away mid-cut).
enum class JobState { queued, planning, ready, cutting, paused, done, failed, aborted, interrupted };
const char* job_state_name(JobState state);
std::optional<JobState> parse_job_state(const std::string& name);

struct Job {
  std::int64_t id = 0;
  std::string name;              ///< sanitized display name (the upload's file name)
  JobState state = JobState::queued;
  std::string source_kind = "mesh";  ///< "mesh" or "job"
  std::string mesh_path;         ///< the stored upload (station-made path)
  std::string options_json = "{}";  ///< plan and layout options
  std::string machine;           ///< the configured machine it is for
  int sheet = 1;                 ///< the sheet to cut next (1-based)
  int sheets = 0;                ///< sheets in the job folder (0: not laid out yet)
  std::string job_dir;           ///< the job folder (station-made path)
  double progress = 0;           ///< 0..1 of the whole job
  std::string message;
  double created = 0, updated = 0;  ///< Unix time, seconds
  int attempts = 0;              ///< times planning began (claim_queued); a shutdown gives one back
};

struct JobEvent {
  std::int64_t job_id = 0;
  double time = 0;
  std::string text;
};

/// What open() repaired after a crash.
struct Recovery {
  int requeued = 0;     ///< planning → queued
  int interrupted = 0;  ///< cutting/paused → interrupted
  int failed = 0;       ///< planning → failed: planning had begun twice (kAttemptsOnRestart), not tried again
};

/// A job found planning on open has been interrupted this many times by the station going away
/// (a crash, a kill, a power cut); from then on it fails instead of being queued again.
constexpr int kAttemptsOnRestart = 2;

class Store {
 public:
  /// Opens (creates) the database and repairs what a crash left: planning jobs go back to the
  /// queue (those whose planning had begun kAttemptsOnRestart times fail: the job itself may be
  /// what took the station down), cutting and paused jobs become interrupted. A database made
  /// before the `attempts` column gets it. Throws crdbrd::Error when it cannot.
  explicit Store(const std::string& path);
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  const Recovery& recovery() const;

  /// Inserts the job (its id is assigned). `place` runs inside the transaction with the new id
  /// and may fill in paths (e.g. move the upload to uploads/<id>.off); if it throws, nothing is
  /// inserted. Returns the job as inserted.
  Job add_job(Job job, const std::function<void(Job&)>& place = {});
  std::optional<Job> job(std::int64_t id) const;
  std::vector<Job> jobs() const;
  /// Jobs not yet done, failed or aborted (what limits.queued_jobs counts).
  int unfinished_jobs() const;

  /// Sets the state and message (and an event) in one transaction, if the job's state is one of
  /// `from` (any when empty). Returns the job as written (nothing when it is missing or in another
  /// state).
  std::optional<Job> set_state(std::int64_t id, JobState to, const std::string& message,
                               const std::vector<JobState>& from = {});
  /// Applies `change` to the job and writes it back with an event, in one transaction, if its
  /// state is one of `from` (any when empty). Returns the job as written (nothing when missing or
  /// in another state).
  std::optional<Job> update(std::int64_t id, const std::function<void(Job&)>& change, const std::string& event,
              const std::vector<JobState>& from = {});
  /// set_progress and add_event commit without waiting for the disk (a cut's thread writes
  /// them, and a slow fsync there would starve the machine): they survive a crash or kill of the
  /// station, not a power cut; the next state change makes them durable.
  void set_progress(std::int64_t id, double fraction);
  /// Atomically takes the oldest queued job and makes it planning (one more attempt); returns it
  /// as written.
  std::optional<Job> claim_queued();
  void add_event(std::int64_t id, const std::string& text);
  std::vector<JobEvent> events(std::int64_t id) const;
  /// SQLite's PRAGMA integrity_check: "ok" when the database is sound.
  std::string integrity_check() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace crdbrd::station
