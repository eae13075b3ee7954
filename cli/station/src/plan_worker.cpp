// `crdbrd station-worker`: one job's preparation in a process of its own (worker.hpp). The
// station's side — starting it, reading its answer, the wall clock — is in planning.cpp.
#include <fcntl.h>
#include <malloc.h>
#include <sched.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <new>
#include <sstream>
#include <vector>

#include "crdbrd/device/job_program.hpp"
#include "crdbrd/device/profile.hpp"
#include "crdbrd/layout/job.hpp"
#include "crdbrd/planner/atomic_file.hpp"
#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/planner.hpp"
#include "crdbrd/station/worker.hpp"
#include "job_options.hpp"
#include "job_upload.hpp"

namespace crdbrd::station {

using nlohmann::json;

nlohmann::json plan_request_to_json(const PlanRequest& r) {
  return {{"job", r.job},
          {"name", r.name},
          {"source", r.source_kind},
          {"input", r.input},
          {"options", json::parse(r.options_json)},
          {"job_dir", r.job_dir},
          {"machine", r.machine},
          {"profile", r.profile},
          {"limits", {{"plan_seconds", r.plan_seconds}, {"plan_memory_bytes", r.plan_memory_bytes}}}};
}

PlanRequest plan_request_from_json(const nlohmann::json& j) {
  PlanRequest r;
  r.job = j.at("job").get<std::int64_t>();
  r.name = j.at("name").get<std::string>();
  r.source_kind = j.at("source").get<std::string>();
  r.input = j.at("input").get<std::string>();
  r.options_json = j.at("options").dump();
  r.job_dir = j.at("job_dir").get<std::string>();
  r.machine = j.at("machine").get<std::string>();
  r.profile = j.at("profile").get<std::string>();
  r.plan_seconds = j.at("limits").at("plan_seconds").get<double>();
  r.plan_memory_bytes = j.at("limits").at("plan_memory_bytes").get<std::uint64_t>();
  return r;
}

double worker_cpu_seconds(double plan_seconds) { return 2 * plan_seconds + 10; }

namespace {

using Clock = std::chrono::steady_clock;

/// The answer channel: whole JSON lines on a descriptor of its own. Progress goes at most four
/// times a second (a new stage at once), from whichever thread reports it.
class Answer {
 public:
  explicit Answer(int fd) : fd_(fd) {}
  void send(const json& j) {
    std::lock_guard lock(mutex_);
    write_line(j.dump() + "\n");
  }
  void progress(const std::string& stage, double fraction, double time_limit_s = -1) {
    std::lock_guard lock(mutex_);
    const auto now = Clock::now();
    if (stage == stage_ && now - last_ < std::chrono::milliseconds(250)) return;
    stage_ = stage;
    last_ = now;
    json p = {{"stage", stage}, {"fraction", std::isfinite(fraction) ? fraction : 0.0}};
    if (time_limit_s >= 0) p["time_limit_s"] = time_limit_s;
    write_line(json{{"progress", p}}.dump() + "\n");
  }
  /// A line made before anything can fail (it needs no memory).
  void send_raw(const char* line, std::size_t size) {
    std::lock_guard lock(mutex_);
    write_bytes(line, size);
  }

 private:
  void write_line(const std::string& s) { write_bytes(s.data(), s.size()); }
  void write_bytes(const char* p, std::size_t n) {
    while (n > 0) {
      const ssize_t w = ::write(fd_, p, n);
      if (w < 0 && errno == EINTR) continue;
      if (w <= 0) std::_Exit(1);  // the station is gone: nobody to answer
      p += w;
      n -= static_cast<std::size_t>(w);
    }
  }
  int fd_;
  std::mutex mutex_;
  std::string stage_;
  Clock::time_point last_{};
};

/// Planning gets the processors only when nothing else wants them (SCHED_IDLE): the machine
/// threads, the HTTP server and the kernel's own workers (a serial line's or a pty's data passes
/// through them) come first. A nice value is not enough: it orders this process only among its
/// session's, while the kernel's workers compete with the whole session, and a cut starved while a
/// layout ran (docs/benchmarks.md). An upload's check (a submission waits for it, for seconds at
/// most) runs at nice 10. Every thread this one starts inherits the policy.
void lower_priority(const PlanRequest& r) {
  const sched_param no_priority{};
  const bool check = r.source_kind.rfind("check-", 0) == 0;
  if (check || ::sched_setscheduler(0, SCHED_IDLE, &no_priority) != 0) ::setpriority(PRIO_PROCESS, 0, check ? 10 : 19);
}

/// The limits the worker puts on itself before it reads any mesh.
void limit_self(const PlanRequest& r) {
  const rlimit as{static_cast<rlim_t>(r.plan_memory_bytes), static_cast<rlim_t>(r.plan_memory_bytes)};
  const rlim_t cpu = static_cast<rlim_t>(std::ceil(worker_cpu_seconds(r.plan_seconds)));
  const rlimit cpu_limit{cpu, cpu + 5};  // SIGXCPU at the soft limit, SIGKILL 5 s later
  const rlimit no_core{0, 0};
  if (::setrlimit(RLIMIT_AS, &as) != 0 || ::setrlimit(RLIMIT_CPU, &cpu_limit) != 0 ||
      ::setrlimit(RLIMIT_CORE, &no_core) != 0)
    throw Error(ExitCode::write_failed, std::string("the planning worker cannot limit itself: ") + std::strerror(errno));
  // Few malloc arenas: each thread's arena reserves 64 MiB of address space, which would count
  // against the limit without holding any data.
  ::mallopt(M_ARENA_MAX, 2);
}

std::string read_request() {
  std::string text;
  char buf[65536];
  for (ssize_t n; (n = ::read(STDIN_FILENO, buf, sizeof buf)) != 0;) {
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw Error(ExitCode::file_unreadable, "the planning worker cannot read its request");
    text.append(buf, static_cast<std::size_t>(n));
    if (text.size() > (1u << 20)) throw Error(ExitCode::bad_format, "the planning worker's request is over 1 MiB");
  }
  return text;
}

/// "25 pieces on 1 sheet(s) of 600x400 for laser-1 (grbl-co2-600): waiting for the operator's start"
std::string ready_message(const PlanRequest& r, const std::string& what, int sheets, const std::string& sheet) {
  std::ostringstream m;
  m << what << sheets << " sheet(s)" << sheet;
  if (r.profile.empty()) m << ": laid out for the preview (the station has no machine to program them for)";
  else m << " for " << r.machine << " (" << r.profile << "): waiting for the operator's start";
  return m.str();
}

/// The job folder has its layout: every sheet's program for the machine (none without one).
json finish(const PlanRequest& r, Answer& answer, const layout::Layout& lay, std::size_t pieces,
            const std::string& what, const std::string& sheet) {
  int sheets = layout::summarize(lay).sheets;
  if (!r.profile.empty()) {
    answer.progress("programs", 0);
    sheets = static_cast<int>(device::write_job_programs(r.job_dir, device::find_profile(r.profile), {}).size());
  }
  return {{"pieces", pieces}, {"sheets", sheets},
          {"message", ready_message(r, what + std::to_string(pieces) + " pieces on ", sheets, sheet)}};
}

/// A finished job folder (source "job"): rendered and programmed, its layout.json kept as sent.
json prepare_job(const PlanRequest& r, Answer& answer) {
  const JobUpload up = read_job_upload(r.input, r.name);
  answer.progress("writing", 0);
  layout::write_job(up.layout, up.design, r.job_dir);
  write_file_atomically((std::filesystem::path(r.job_dir) / "layout.json").string(), up.layout_json + "\n");
  return finish(r, answer, up.layout, up.design.pieces.size(), "a finished job: ", "");
}

/// A mesh: planned, laid out in the time the station's limit leaves, written, programmed.
json plan_mesh(const PlanRequest& r, Answer& answer, Clock::time_point t0) {
  JobSettings s = settings_of(options_of(r.options_json));
  MeshReport report;
  const Mesh mesh = load_mesh(r.input, s.mesh, &report);
  s.plan.progress = [&](const std::string& stage, double f) {
    answer.progress(stage, f);
    return true;
  };
  // Planning ends itself, with a message naming its stage, a margin before the station's wall
  // clock would kill this worker (which stays the backstop, and bounds the layout too).
  const double left_s = r.plan_seconds - std::chrono::duration<double>(Clock::now() - t0).count();
  const double margin_s = std::max(1.0, 0.1 * r.plan_seconds);
  s.plan.budget = Budget(std::max(0.1, left_s - margin_s), "the station's limits.plan_seconds");
  PlanResult p = [&] {
    try {
      return plan(mesh, s.plan);
    } catch (const Error& e) {
      if (e.code() != ExitCode::time_limit) throw;
      std::ostringstream m;
      m << e.what() << " (the station's limit is " << r.plan_seconds << " s for the whole job; planning stops "
        << margin_s << " s before it to end cleanly)";
      throw Error(ExitCode::time_limit, m.str());
    }
  }();
  p.design.source.mesh = r.name;
  p.design.source.triangles = mesh.triangles.size();
  p.design.source.transform = report.transform;
  // The layout's nest-time is clamped into what the station's limit leaves, less a fifth of it
  // for writing the job folder and the programs (the limit bounds the whole job).
  const double left = r.plan_seconds - std::chrono::duration<double>(Clock::now() - t0).count();
  s.layout.time_limit_s = std::max(0.1, std::min(s.layout.time_limit_s, 0.8 * left));
  answer.progress("layout", 0, s.layout.time_limit_s);
  const layout::Layout lay = layout::make_layout(p.design, s.layout);
  answer.progress("writing", 0);
  layout::write_job(lay, p.design, r.job_dir);
  return finish(r, answer, lay, p.design.pieces.size(), "", " of " + s.layout.sheet.name);
}

/// A submission's upload, read when it arrives (station.cpp): a mesh's triangle count, or a
/// finished job's pieces, or the reader's complaint — read here, so that a file that makes a
/// reader spin or grow costs this process only.
json check_mesh(const PlanRequest& r) {
  MeshReport report;
  load_mesh(r.input, MeshLoadOptions{}, &report);
  return {{"triangles", report.file_triangles}};
}

json check_job(const PlanRequest& r) {
  const JobUpload up = read_job_upload(r.input, r.name);
  return {{"pieces", up.design.pieces.size()}};
}

/// A job's design editor (worker.hpp): limited like a planning worker but for the processor time
/// (an editing session lasts as long as the operator edits), then this very program as `crdbrd
/// edit ...` in this process — the limits, the process group and the death with the station
/// (PR_SET_PDEATHSIG) carry over execv. Returns only when it cannot (Error).
void become_editor(const json& request, int answer_fd) {
  const std::vector<std::string> args = request.at("args").get<std::vector<std::string>>();
  const std::uint64_t memory = request.at("memory_bytes").get<std::uint64_t>();
  if (args.empty() || args[0] != "edit")
    throw Error(ExitCode::bad_format, "the station's editor request must run `crdbrd edit`");
  const rlimit as{static_cast<rlim_t>(memory), static_cast<rlim_t>(memory)};
  const rlimit no_core{0, 0};
  if (::setrlimit(RLIMIT_AS, &as) != 0 || ::setrlimit(RLIMIT_CORE, &no_core) != 0)
    throw Error(ExitCode::write_failed, std::string("the editor's process cannot limit itself: ") + std::strerror(errno));
  const sched_param no_priority{};
  if (::sched_setscheduler(0, SCHED_IDLE, &no_priority) != 0) ::setpriority(PRIO_PROCESS, 0, 19);
  // Few malloc arenas, as in a planning worker (an arena's reserve counts against RLIMIT_AS);
  // mallopt does not survive execv, the variable does.
  ::setenv("MALLOC_ARENA_MAX", "2", 1);
  // Its stdout is the station's pipe again (the editor prints `editor: URL` there), its stdin
  // nothing; the answer channel does not pass to it.
  const int null_fd = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  if (null_fd < 0 || ::dup2(null_fd, STDIN_FILENO) < 0 || ::dup2(answer_fd, STDOUT_FILENO) < 0)
    throw Error(ExitCode::write_failed, std::string("the editor's process cannot set up its descriptors: ") +
                                            std::strerror(errno));
  ::close(null_fd);
  ::fcntl(answer_fd, F_SETFD, FD_CLOEXEC);
  std::error_code ec;
  const std::string shown = std::filesystem::read_symlink("/proc/self/exe", ec).string();
  std::vector<std::string> argv_text{shown.empty() ? std::string("crdbrd") : shown};
  argv_text.insert(argv_text.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_text) argv.push_back(a.data());
  argv.push_back(nullptr);
  ::execv("/proc/self/exe", argv.data());
  const std::string why = std::strerror(errno);
  std::fprintf(stderr, "crdbrd station-worker: cannot start the editor: %s\n", why.c_str());
  throw Error(ExitCode::write_failed, "cannot start the editor: " + why);
}

constexpr char kOutOfMemory[] =
    "{\"error\":{\"kind\":\"memory\",\"message\":\"out of memory (the station's limits.plan_memory_bytes)\"}}\n";

}  // namespace

int run_station_worker(long station_pid) {
  // Dies with the station, and not at all if the station went away before this line.
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (static_cast<long>(::getppid()) != station_pid) {
    std::fprintf(stderr, "crdbrd station-worker: the station (process %ld) is gone; this worker is started by "
                         "`crdbrd station`, not by hand\n", station_pid);
    return 1;
  }
  // The answer gets a descriptor of its own; whatever a library prints to stdout goes to stderr.
  const int answer_fd = ::dup(STDOUT_FILENO);
  if (answer_fd < 0 || ::dup2(STDERR_FILENO, STDOUT_FILENO) < 0) {
    std::perror("crdbrd station-worker: stdout");
    return 1;
  }
  Answer answer(answer_fd);
  const auto t0 = Clock::now();
  PlanRequest r;
  try {
    try {
      const json request = json::parse(read_request());
      if (request.is_object() && request.contains("editor")) {
        become_editor(request.at("editor"), answer_fd);
        return 1;  // not reached: become_editor throws when it cannot become the editor
      }
      r = plan_request_from_json(request);
    } catch (const json::exception& e) {
      throw Error(ExitCode::bad_format, std::string("the planning worker's request is malformed: ") + e.what());
    }
    limit_self(r);
    lower_priority(r);
    const json result = r.source_kind == "check-mesh" ? check_mesh(r)
                        : r.source_kind == "check-job" ? check_job(r)
                        : r.source_kind == "job"       ? prepare_job(r, answer)
                                                       : plan_mesh(r, answer, t0);
    answer.send({{"result", result}});
    return 0;
  } catch (const std::bad_alloc&) {
    answer.send_raw(kOutOfMemory, sizeof kOutOfMemory - 1);
    return 1;
  } catch (const Error& e) {
    try {
      answer.send({{"error", {{"kind", "error"}, {"message", e.what()}}}});
    } catch (const std::bad_alloc&) {
      answer.send_raw(kOutOfMemory, sizeof kOutOfMemory - 1);
    }
    return e.exit_code();
  } catch (const std::exception& e) {
    try {
      answer.send({{"error", {{"kind", "error"}, {"message", std::string("internal error: ") + e.what() +
                                                             " (please report this with the mesh and its options)"}}}});
    } catch (const std::bad_alloc&) {
      answer.send_raw(kOutOfMemory, sizeof kOutOfMemory - 1);
    }
    return 1;
  }
}

}  // namespace crdbrd::station
