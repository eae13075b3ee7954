// The station's planning: every queued job is prepared in a worker process of its own
// (`crdbrd station-worker`, plan_worker.cpp), watched from here — its progress, the wall clock,
// the operator's withdrawal, the shutdown — and how it ended becomes the job's state. Whatever
// the job costs, it costs the child: the station and its cuts live on.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <iostream>

#include "crdbrd/planner/error.hpp"
#include "crdbrd/station/worker.hpp"
#include "station_impl.hpp"
#include "worker_process.hpp"

namespace crdbrd::station {

namespace {

constexpr auto kTick = std::chrono::milliseconds(250);   // the clock, abort and shutdown are looked at this often
constexpr auto kProgressEvery = std::chrono::milliseconds(250);  // at most four progress events a second
constexpr auto kExitGrace = std::chrono::seconds(5);     // after its answer, the child's time to end
constexpr std::size_t kMaxText = 2000;                   // characters of a message taken from the child

std::string bounded(std::string s) {
  if (s.size() > kMaxText) s = s.substr(0, kMaxText) + "...";
  return s;
}

/// What the child said and how it ended, as planning.cpp sees it.
struct Watched {
  std::optional<nlohmann::json> result;  // {"pieces", "sheets", "message"}
  std::string error_kind, error_message;
  bool answered() const { return result || !error_kind.empty(); }
  bool malformed = false;  // a line that is not the protocol, or too much output
  bool timed_out = false;  // killed at limits.plan_seconds
  bool stopped = false;    // killed for the shutdown or the operator's abort
  std::uint64_t peak_address_space = 0;  // bytes, as sampled
  int status = 0;          // wait status
};

/// The planning stage the child reported last and when; the layout stage (which sends nothing
/// while it nests) is reported by its time: elapsed against its time limit.
struct Stage {
  std::string name = "reading";
  double fraction = 0;
  double time_limit_s = 0;
  Clock::time_point since = Clock::now();
  double now_fraction() const {
    if (name != "layout" || time_limit_s <= 0) return fraction;
    const double t = std::chrono::duration<double>(Clock::now() - since).count();
    return std::max(fraction, std::min(t / time_limit_s, 0.99));
  }
};

/// One line of the child's answer; false when it is not the protocol.
bool take_line(const std::string& line, Watched& w, Stage& stage, bool& stage_changed) {
  const nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
  if (!j.is_object() || j.size() != 1) return false;
  if (j.contains("progress") && j["progress"].is_object()) {
    const auto& p = j["progress"];
    if (!p.contains("stage") || !p["stage"].is_string() || !p.contains("fraction") || !p["fraction"].is_number())
      return false;
    const std::string name = p["stage"].get<std::string>().substr(0, 40);
    if (name != stage.name) {
      stage.since = Clock::now();
      stage_changed = true;
    }
    stage.name = name;
    stage.fraction = std::clamp(p["fraction"].get<double>(), 0.0, 1.0);
    stage.time_limit_s = p.contains("time_limit_s") && p["time_limit_s"].is_number() ? p["time_limit_s"].get<double>() : 0;
    return true;
  }
  if (j.contains("result") && j["result"].is_object()) {
    const auto& r = j["result"];
    if (!r.contains("sheets") || !r["sheets"].is_number_integer() || !r.contains("message") || !r["message"].is_string())
      return false;
    w.result = nlohmann::json{{"sheets", std::clamp(r["sheets"].get<long>(), 0L, 100000L)},
                              {"message", bounded(r["message"].get<std::string>())}};
    return true;
  }
  if (j.contains("error") && j["error"].is_object()) {
    const auto& e = j["error"];
    if (!e.contains("message") || !e["message"].is_string()) return false;
    w.error_kind = e.contains("kind") && e["kind"].is_string() && e["kind"] == "memory" ? "memory" : "error";
    w.error_message = bounded(e["message"].get<std::string>());
    return true;
  }
  return false;
}

/// A SIGABRT out of memory: CGAL, GMP or a thread's std::bad_alloc end the process with abort().
bool aborted_for_memory(const Watched& w, const std::string& stderr_tail, std::uint64_t limit) {
  if (!WIFSIGNALED(w.status) || WTERMSIG(w.status) != SIGABRT) return false;
  for (const char* sign : {"bad_alloc", "alloc", "memory"})
    if (stderr_tail.find(sign) != std::string::npos) return true;
  return w.peak_address_space >= limit / 10 * 9;
}

}  // namespace

void Station::Impl::worker_loop() {
  while (!stopping) {
    std::uint64_t generation;
    {
      std::lock_guard lock(mutex);
      generation = work_generation;
    }
    std::optional<Job> j;
    try {
      j = store->claim_queued();
    } catch (const std::exception& e) {
      std::cerr << "crdbrd station: job store: " << e.what() << "\n";
    }
    if (!j) {
      std::unique_lock lock(mutex);
      work.wait_for(lock, std::chrono::seconds(2), [&] { return stopping || work_generation != generation; });
      continue;
    }
    publish_job(j);
    try {
      plan_in_worker(*j);
    } catch (const std::exception& e) {  // the store: the job stays planning, the next start repairs it
      std::cerr << "crdbrd station: job " << j->id << ": " << e.what() << "\n";
    }
  }
}

std::optional<Job> Station::Impl::withdraw_planning(std::int64_t id) {
  std::optional<Job> changed =
      store->set_state(id, JobState::aborted, "withdrawn by the operator during planning", {JobState::planning});
  if (changed)
    for (PlanningRun* run : planning_runs)
      if (run->job == id) {
        run->withdrawn = true;
        run->process->kill();
      }
  return changed;
}

void Station::Impl::stop_planning() {
  for (PlanningRun* run : planning_runs) run->process->kill();
}

std::unique_ptr<WorkerProcess> Station::Impl::start_worker(const PlanRequest& request) const {
  const std::string program = config.worker_executable.empty() ? "/proc/self/exe" : config.worker_executable;
  // argv[0] names the program as `ps` should show it, /proc/self/exe resolved.
  std::error_code ec;
  const fs::path shown = program == "/proc/self/exe" ? fs::read_symlink(program, ec) : fs::path(program);
  return std::make_unique<WorkerProcess>(
      program,
      std::vector<std::string>{shown.empty() ? program : shown.string(), "station-worker", "--station-pid",
                               std::to_string(::getpid())},
      plan_request_to_json(request).dump());
}

void Station::Impl::plan_in_worker(const Job& j) {
  const double budget_s = config.limits.plan_seconds;
  const std::uint64_t memory = config.limits.plan_memory_bytes;
  auto fail = [&](const std::string& why, const std::string& output = "") {
    publish_job(store->set_state(j.id, JobState::failed, scrub_paths(why, j), {JobState::planning}));
    if (!output.empty()) store->add_event(j.id, "the planning worker's last output: " + scrub_paths(output, j));
  };
  PlanRequest req{.job = j.id,
                  .name = j.name,
                  .source_kind = j.source_kind,
                  .input = j.mesh_path,
                  .options_json = j.options_json,
                  .job_dir = j.job_dir,
                  .machine = j.machine,
                  .profile = "",
                  .plan_seconds = budget_s,
                  .plan_memory_bytes = memory};
  if (!j.machine.empty()) {
    const Machine* m = machine(j.machine);
    if (!m)
      return fail("the station has no machine " + j.machine + " (any more): submit the job again for one of its machines");
    req.profile = m->profile;
  }

  const auto t0 = Clock::now();
  const auto deadline = t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(budget_s));
  std::unique_ptr<WorkerProcess> child;
  try {
    child = start_worker(req);
  } catch (const std::exception& e) {
    std::cerr << "crdbrd station: job " << j.id << ": " << e.what() << "\n";
    return fail(std::string(e.what()) + "; the job was not planned: submit it again when the station is fixed");
  }
  PlanningRun run{j.id, child.get(), false};
  // Registered for abort and shutdown while `child` lives, whatever ends this function.
  // Not copyable: a temporary copy would unregister (and lock the mutex) at once.
  struct Registration {
    Registration(Station::Impl& impl, PlanningRun* r) : s(impl), run(r) {}
    Registration(const Registration&) = delete;
    Registration& operator=(const Registration&) = delete;
    ~Registration() {
      std::lock_guard lock(s.mutex);
      s.planning_runs.erase(std::find(s.planning_runs.begin(), s.planning_runs.end(), run));
    }
    Station::Impl& s;
    PlanningRun* run;
  };
  std::optional<Registration> registered;
  {
    std::lock_guard lock(mutex);
    planning_runs.push_back(&run);
    registered.emplace(*this, &run);
    // Between the claim and now the operator may have withdrawn it, or the shutdown begun.
    const std::optional<Job> now = store->job(j.id);
    if (!now || now->state != JobState::planning) run.withdrawn = true;
    if (run.withdrawn || stopping) child->kill();
  }

  Watched w;
  Stage stage;
  auto last_publish = t0 - std::chrono::seconds(10);
  auto last_sample = last_publish;
  std::optional<Clock::time_point> answered_at;
  auto publish_progress = [&](bool now) {
    if (!now && Clock::now() - last_publish < kProgressEvery) return;
    last_publish = Clock::now();
    publish("progress", {{"job", j.id}, {"stage", stage.name}, {"fraction", stage.now_fraction()}});
  };
  auto on_line = [&](const std::string& line) {
    if (w.malformed) return;
    bool changed = false;
    if (!take_line(line, w, stage, changed)) {
      w.malformed = true;
      child->kill();
      return;
    }
    if (w.answered() && !answered_at) answered_at = Clock::now();
    if (!w.answered()) publish_progress(changed);
  };
  // Until its pipes close and it has ended: the wall clock (limits.plan_seconds until it answers,
  // a few seconds to end after that), the operator's abort and the shutdown.
  for (bool open = true;;) {
    const auto now = Clock::now();
    bool stop;
    {
      std::lock_guard lock(mutex);
      stop = stopping || run.withdrawn;
    }
    if (stop && !w.stopped) {
      w.stopped = true;
      child->kill();
    }
    const bool late = answered_at ? now > *answered_at + kExitGrace : now >= deadline;
    if (late && !w.timed_out && !w.stopped) {
      w.timed_out = !answered_at;
      child->kill();
    }
    if (now - last_sample >= kTick) {
      last_sample = now;
      w.peak_address_space = std::max(w.peak_address_space, child->address_space_bytes());
      // The layout's progress by its clock; any other stage once a second while it sends nothing.
      if (!w.answered() && !w.stopped && (stage.name == "layout" || now - last_publish >= std::chrono::seconds(1)))
        publish_progress(false);
    }
    if (open) {
      const auto until = answered_at ? *answered_at + kExitGrace : deadline;
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - now);
      open = child->pump(std::clamp(left, std::chrono::milliseconds(10), std::chrono::milliseconds(kTick)), on_line);
      if (child->overflowed()) w.malformed = true;
      continue;
    }
    if (const auto status = child->try_wait()) {
      w.status = *status;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  registered.reset();
  const std::string output = child->stderr_tail();
  const bool withdrawn = run.withdrawn;
  child.reset();  // reaped already; its descriptors closed

  const bool exited_ok = WIFEXITED(w.status) && WEXITSTATUS(w.status) == 0;
  if (withdrawn) return;  // abort wrote the job's state
  if (w.result && exited_ok && !w.malformed) {
    const nlohmann::json& r = *w.result;
    publish_job(store->update(
        j.id,
        [&](Job& k) {
          k.state = JobState::ready;
          k.sheet = 1;
          k.sheets = r["sheets"].get<int>();
          k.progress = 0;
          k.message = scrub_paths(r["message"].get<std::string>(), j);
        },
        "", {JobState::planning}));
    return;
  }
  if (stopping) {
    // Not an attempt of its own: the next start plans it as if it had not begun.
    publish_job(store->update(
        j.id,
        [&](Job& k) {
          k.state = JobState::queued;
          k.attempts = std::max(0, k.attempts - 1);
          k.message = "the station stopped during planning: queued again";
        },
        "", {JobState::planning}));
    return;
  }
  const int seconds = static_cast<int>(budget_s);
  const int sig = WIFSIGNALED(w.status) ? WTERMSIG(w.status) : 0;
  if (w.malformed)
    return fail("the planning worker sent an answer the station does not understand (is worker_executable the "
                "same crdbrd as the station?); the job is not tried again: submit it again",
                output);
  if (w.timed_out || sig == SIGXCPU)
    return fail("planning took longer than the station's limit of " + std::to_string(seconds) +
                    " s (limits.plan_seconds); try fewer planes or rotations, a smaller beam or a shorter nest-time",
                output);
  if (w.error_kind == "memory" || aborted_for_memory(w, output, memory))
    return fail("planning needed more than " + mib(memory) +
                    " (limits.plan_memory_bytes); try fewer rotations, fewer planes or a smaller mesh, or raise "
                    "the limit",
                output);
  if (!w.error_kind.empty()) return fail(w.error_message, output);
  if (sig != 0)
    return fail("the planning worker crashed (" + describe_signal(sig) +
                    "); the job is not tried again — try other options (fewer planes, another sheet) and "
                    "please report it with the mesh",
                output);
  fail("the planning worker ended with exit code " + std::to_string(WIFEXITED(w.status) ? WEXITSTATUS(w.status) : -1) +
           " without an answer; the job is not tried again: submit it again",
       output);
}

}  // namespace crdbrd::station
