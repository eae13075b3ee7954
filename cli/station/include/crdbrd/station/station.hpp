#pragma once
/// \file station.hpp
/// The station's runner: the job store, a pool of planning workers (mesh → design → job folder
/// → machine programs) and one thread per configured machine that cuts a job's sheet when the
/// operator starts it — never on its own. Every change goes to the store and to the subscribers
/// (the HTTP API's event stream).
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "crdbrd/http/request_error.hpp"
#include "crdbrd/station/config.hpp"
#include "crdbrd/station/store.hpp"

namespace crdbrd::station {

enum class MachineState { offline, idle, cutting, paused, alarm };
const char* machine_state_name(MachineState state);

struct MachineStatus {
  std::string name, device, profile;
  MachineState state = MachineState::idle;
  std::int64_t job = 0;   ///< the job it is cutting (0: none)
  double progress = 0;    ///< of that job, 0..1
  std::string message;    ///< the last outcome or problem
};

/// A request the station refuses, with the HTTP status that says why (400, 404, 409, 413).
using RequestError = http::RequestError;

/// A mesh upload: the file's bytes, its name (only its sanitized base name is kept, for display
/// and the format), plan and layout options by the CLI's long option names ("grid" → "4",
/// "sheet" → "600x400", "no-refill" → "true"; docs/station.md), the machine (empty: the first).
struct Submission {
  std::string name;
  std::string body;
  std::map<std::string, std::string> options;
  std::string machine;
  /// The body is a finished job folder instead of a mesh: the JSON object {"layout": the job's
  /// layout.json, "design": its design.json} (what `crdbrd submit JOBDIR` sends). It is not
  /// planned again: its files are rendered and programmed for the machine; options must be empty.
  bool job_folder = false;
};

/// A job's open design editor (`crdbrd edit`, docs/station.md "Editing a job's design"): a
/// process of its own, serving the editor's page at `url`.
struct EditorSession {
  std::int64_t job = 0;
  std::string url;       ///< http://HOST:PORT/, as the editor printed it
  long pid = 0;          ///< its process id
  bool started = false;  ///< this call started it (false: it was open already)
};

/// Editors open at once; one more is refused (429) until one is closed.
constexpr int kMaxEditors = 4;

/// Published to subscribers: kind "job" (data: the job), "machine" (the machine) or "progress"
/// (job, machine, fraction, percent of the sheet, eta_s, x, y, operation).
struct StationEvent {
  std::string kind;
  nlohmann::json data;
};

/// The plan and layout options a Submission takes (the CLI's long option names), and whether
/// each is a flag (true/false) rather than a value.
struct JobOptionName {
  std::string name;
  bool flag = false;
};
const std::vector<JobOptionName>& job_option_names();

/// A name safe for display and as a file name: letters, digits, '.', '-', '_' (others become
/// '_'), no leading dots, at most 100 characters; "upload" when nothing is left.
std::string sanitize_name(const std::string& name);

/// The token in DATA_DIR/token, made on first use (32 bytes from getrandom, 64 hex digits, mode
/// 0600). Throws crdbrd::Error (file_unreadable) for a token file that is a symbolic link, not a
/// regular file, another user's, or weak (weak_token), with the fix: delete it.
std::string load_or_create_token(const std::string& data_dir);
/// Fewer than 32 hex digits (128 bits), anything but hex digits, or fewer than 8 distinct digits.
bool weak_token(const std::string& token);

class Station {
 public:
  /// Opens the store in config.data_dir (created), repairs what a crash left (store.hpp), starts
  /// the planning workers and the machine threads. Throws crdbrd::Error.
  explicit Station(Config config);
  ~Station();  ///< shutdown()
  Station(const Station&) = delete;
  Station& operator=(const Station&) = delete;

  const Config& config() const;
  Store& store();

  /// Stores the upload and queues the job; returns it as stored (state queued). Throws
  /// RequestError: 400 (bad name, options or mesh), 404 (no such machine), 413 (over
  /// limits.upload_bytes or limits.triangles), 429 (limits.queued_jobs unfinished jobs), 507 (the
  /// data folder over limits.data_bytes, or its disk nearly full). A station without machines
  /// plans and lays out the job for its preview; it cannot be started.
  Job submit_job(const Submission& submission);
  std::int64_t submit(const Submission& submission);  ///< submit_job's id

  Job job(std::int64_t id) const;  ///< RequestError 404
  std::vector<Job> jobs() const;
  std::vector<MachineStatus> machines() const;

  /// The operator's controls. start: a ready job cuts its next sheet; an interrupted one resumes
  /// where it stopped. pause/resume: feed hold and back. abort: the machine stops with the beam
  /// off (a job that is not cutting is withdrawn; one being planned has its worker killed).
  /// RequestError 404 / 409 when not possible now.
  void start(std::int64_t id);
  void pause(std::int64_t id);
  void resume(std::int64_t id);
  void abort(std::int64_t id);

  /// Opens the design editor for job `id`, a planned mesh job (its design.json in the job folder)
  /// that is ready, failed or aborted — not queued, planning, cutting, paused, interrupted or done:
  /// `crdbrd edit` on copies of the job's design and mesh (DATA_DIR/edits/ID/, its output in
  /// edits/ID/out), in a child process started like a planning worker (station-worker, then execv:
  /// address space limited to limits.plan_memory_bytes, no processor-time limit, SCHED_IDLE,
  /// killed with the station), listening on the station's host if that is a loopback address,
  /// else on 127.0.0.1 (the editor has no login), any free port, its Submit sending the edited job
  /// to `station_url` (this station; with --token-file DATA_DIR/token when the station requires
  /// its token). Waits until the editor says its URL (at most 30 s). A job with an editor open
  /// gets that one. Nothing planned here, nothing started: an edited job is queued as a new job.
  /// RequestError 404 (no job), 409 (not editable now, and why), 429 (kMaxEditors open),
  /// 500 (the editor did not come up, and why), 503 (shutting down).
  EditorSession edit(std::int64_t id, const std::string& station_url);
  /// The job's open editor (one that has said its URL), if any.
  std::optional<EditorSession> editor(std::int64_t id) const;
  /// Kills the job's editor and waits (a moment) until it has ended. RequestError 404: none open.
  void close_editor(std::int64_t id);

  /// The path of one of the job folder's own files (preview.pdf, layout.json, summary.json,
  /// design.json, sheet-N.png/.svg/.dxf, sim-trace-N.png/.svg); RequestError 404 otherwise.
  std::string job_file(std::int64_t id, const std::string& file) const;

  /// Calls `listener` for every event (from the station's threads; keep it short). Returns an id
  /// for unsubscribe.
  int subscribe(std::function<void(const StationEvent&)> listener);
  void unsubscribe(int id);

  /// Stops the workers (a job being planned is queued again), kills the editors and stops the
  /// machines (a running cut is held, then aborted with the beam off; the job becomes
  /// interrupted). Idempotent.
  void shutdown();

  /// The job as the API shows it; "editable": whether edit() would open an editor for it now,
  /// "editor": {"url", "pid"} while one is open.
  nlohmann::json to_json(const Job& job, bool with_files = false) const;
  static nlohmann::json to_json(const MachineStatus& machine);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace crdbrd::station
