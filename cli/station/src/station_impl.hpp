#pragma once
// The station's runner, inside: what station.cpp (the public API), planning.cpp (the workers)
// and machines.cpp (the machine threads) share. Internal to crdbrd::station.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "crdbrd/device/stream.hpp"
#include "crdbrd/layout/layout.hpp"
#include "crdbrd/station/station.hpp"

namespace crdbrd::station {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

/// The job folder's files the station serves.
const std::regex& served_file();
/// The built-in profile for a device URI's dialect.
std::string default_profile(const std::string& device_uri);
/// Bytes as whole MiB, rounded: "512 MiB".
std::string mib(std::uint64_t bytes);
/// `s` with every `what` replaced by `with`.
std::string replace_all(std::string s, const std::string& what, const std::string& with);

/// How often an offline machine is tried again.
constexpr std::chrono::seconds kReconnectInterval{3};

class WorkerProcess;
struct PlanRequest;

struct Machine {
  MachineConfig config;
  std::string profile;
  MachineStatus status;  // guarded by Impl::mutex
  device::StreamControl control;
  std::int64_t pending = 0;
  bool resume = false;
  std::condition_variable wake;
  std::thread thread;
};

struct Station::Impl {
  Station* self = nullptr;
  Config config;
  fs::path data_dir;
  std::unique_ptr<Store> store;

  mutable std::mutex mutex;  // machines' status and pending work
  std::atomic<bool> stopping{false};
  bool shut = false;
  std::condition_variable work;
  std::uint64_t work_generation = 0;
  std::vector<std::thread> workers;
  std::vector<std::unique_ptr<Machine>> machines;

  std::mutex subscribers_mutex;
  std::map<int, std::function<void(const StationEvent&)>> subscribers;
  int next_subscriber = 1;

  void publish(const std::string& kind, json data);
  void publish_job(std::int64_t id);
  /// Publishes the job as a transition wrote it (so no state is skipped when the next one
  /// follows quickly); false when the transition did not happen.
  bool publish_job(const std::optional<Job>& j);
  void publish_machine(const Machine& m);
  Machine* machine(const std::string& name) const;
  /// The machine cutting job `id` (under `mutex`).
  Machine* machine_of(std::int64_t id) const;

  // ---- planning (planning.cpp): each job in a worker process of its own ----
  /// A job being planned and its worker (in `planning_runs` under `mutex`, so abort and shutdown
  /// can end it; withdrawn: the operator's abort, which wrote the job's state).
  struct PlanningRun {
    std::int64_t job = 0;
    WorkerProcess* process = nullptr;
    bool withdrawn = false;
  };
  std::vector<PlanningRun*> planning_runs;
  void worker_loop();
  /// Prepares a claimed job in a `crdbrd station-worker` process (worker.hpp) within
  /// limits.plan_seconds and limits.plan_memory_bytes; the job becomes ready, failed (with the
  /// reason), or queued again when the station stops meanwhile.
  void plan_in_worker(const Job& j);
  /// The operator's abort of a planning job (under `mutex`): aborted, its worker killed; nothing
  /// when it is not planning (any more).
  std::optional<Job> withdraw_planning(std::int64_t id);
  /// The shutdown (under `mutex`, `stopping` set): every worker killed; their threads queue the
  /// jobs again.
  void stop_planning();

  // ---- cutting (machines.cpp) ----
  /// Whether the machine's device opens now (a simulator always does); `why` says what failed.
  /// Opening is all it does: a serial GRBL board may reset on it, as with any sender.
  static bool device_opens(const Machine& m, std::string& why);
  void machine_loop(Machine& m);
  void finish(Machine& m, std::int64_t id, MachineState machine_state, const std::string& machine_message,
              const std::function<void(Job&)>& change);
  void cut(Machine& m, std::int64_t id, bool resume);
  /// A cut that failed around run_cut (the store, an exception): the job becomes interrupted.
  void fail_cut(Machine& m, std::int64_t id, const std::string& what);
  /// `text` without the server's paths: the job folder, the upload and the data folder are
  /// named, not shown (messages and events reach every client).
  std::string scrub_paths(std::string text, const Job& job) const;
  /// A worker process (`crdbrd station-worker`: config.worker_executable, else this program)
  /// given `request` (planning.cpp). Throws crdbrd::Error when it cannot start.
  std::unique_ptr<WorkerProcess> start_worker(const PlanRequest& request) const;
  /// Reads an upload in a worker process (upload_check.cpp): {"triangles": N} for a mesh,
  /// {"pieces": N} for a finished job; RequestError 400 / 413 with the reader's reason.
  nlohmann::json check_upload(const std::string& file, const std::string& name, bool job_folder) const;
  /// Pause (feed hold) or resume the cut of job `id`.
  void hold(std::int64_t id, bool on);

  // ---- design editors (editors.cpp): `crdbrd edit` in a child process per job ----
  struct EditorRun;
  mutable std::mutex editors_mutex;  // editors and every EditorRun's fields
  std::condition_variable editors_changed;
  std::map<std::int64_t, std::shared_ptr<EditorRun>> editors;  // job -> its editor (until it ends)
  bool editors_stopping = false;
  std::thread editors_thread;  // starts, watches and reaps the editors (started with the first)
  std::mutex editor_open_mutex;  // one edit() at a time from its checks to its run in `editors`
  /// Why job `j` cannot be edited now (nothing: it can).
  std::optional<std::string> edit_refusal(const Job& j) const;
  /// The editor thread: spawns the runs edit() added (from this long-lived thread: the child's
  /// death signal follows the thread that started it), pumps their output for the URL, ends
  /// those that do not say it in time or are closed, forgets those that have ended.
  void editors_loop();
  /// The shutdown: every editor killed and reaped, the thread joined.
  void stop_editors();
  /// {"url", "pid"} of job `id`'s open editor, or null.
  nlohmann::json editor_json(std::int64_t id) const;
};


}  // namespace crdbrd::station
