// The design editor for a job (Station::edit, docs/station.md "Editing a job's design"): `crdbrd
// edit` on copies of the job's design and mesh, in a child process of its own — started through
// `crdbrd station-worker`, which limits itself and then becomes the editor (worker.hpp) — so that
// whatever editing costs, it costs the child. One thread (editors_loop) starts, watches and reaps
// the children; a request only adds a run and waits for its URL. Nothing here plans or cuts.
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>

#include "crdbrd/planner/error.hpp"
#include "station_impl.hpp"
#include "worker_process.hpp"

namespace crdbrd::station {

namespace {

constexpr auto kStartTimeout = std::chrono::seconds(30);  // until the editor says its URL
constexpr auto kPoll = std::chrono::milliseconds(50);     // the editors' output is read this often
constexpr auto kCloseWait = std::chrono::seconds(5);      // a killed editor's time to be reaped
constexpr std::string_view kUrlLine = "editor: ";         // the line `crdbrd edit` prints
constexpr std::size_t kFailureText = 600;                 // characters of the editor's stderr shown

bool mesh_file_name(const std::string& name) {
  const std::string ext = fs::path(name).extension().string();
  for (const char* e : {".off", ".stl", ".obj", ".ply", ".3mf", ".OFF", ".STL", ".OBJ", ".PLY", ".3MF"})
    if (ext == e) return true;
  return false;
}

/// "exit code 3" or "signal 9, SIGKILL".
std::string ended_text(int status) {
  if (WIFSIGNALED(status)) return describe_signal(WTERMSIG(status));
  return "exit code " + std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1);
}

/// The end of the editor's stderr, on one line.
std::string last_words(std::string text) {
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  if (text.size() > kFailureText) text = "..." + text.substr(text.size() - kFailureText);
  for (char& c : text)
    if (c == '\n') c = ' ';
  return text;
}

}  // namespace

struct Station::Impl::EditorRun {
  Job job;                     // as it was when the editor was asked for (to scrub its paths)
  fs::path folder;             // DATA_DIR/edits/ID: its copies and output, removed when it ends
  std::string program;         // the station-worker program, its argv and its request
  std::vector<std::string> argv;
  std::string input;
  std::unique_ptr<WorkerProcess> process;  // the editor thread's; null until it is started
  long pid = 0;
  std::string url;       // once the editor has said it
  std::string failure;   // why it ended, when it did not end by close_editor
  bool ended = false;    // reaped (or never started)
  bool close = false;    // close_editor asked for its end
  Clock::time_point started{};
};

std::optional<std::string> Station::Impl::edit_refusal(const Job& j) const {
  const std::string job = "job " + std::to_string(j.id);
  if (j.source_kind != "mesh")
    return job + " is a finished job sent as it was (source job): the station has no mesh of it to edit; edit it "
                 "where it was made (crdbrd edit DESIGN.json)";
  switch (j.state) {
    case JobState::queued:
    case JobState::planning:
      return job + " is " + job_state_name(j.state) + ": it can be edited once it is planned";
    case JobState::cutting:
    case JobState::paused:
    case JobState::interrupted:
      return job + " is " + job_state_name(j.state) + " (its sheets are being cut): it is not edited now";
    case JobState::done: return job + " is done (cut)";
    default: break;
  }
  std::error_code ec;
  if (j.job_dir.empty() || !fs::is_regular_file(fs::symlink_status(fs::path(j.job_dir) / "design.json", ec)))
    return job + " has no design (its planning ended before it made one): submit the mesh again";
  return std::nullopt;
}

EditorSession Station::edit(std::int64_t id, const std::string& station_url) {
  Impl& s = *impl_;
  if (s.stopping) throw RequestError(503, "the station is shutting down");
  std::shared_ptr<Impl::EditorRun> run;
  bool started = false;
  {
    std::lock_guard open(s.editor_open_mutex);
    const Job j = job(id);
    {
      std::unique_lock lock(s.editors_mutex);
      // A last editor of this job that is ending is let go first.
      s.editors_changed.wait_for(lock, kCloseWait, [&] {
        const auto it = s.editors.find(id);
        return s.editors_stopping || it == s.editors.end() || (!it->second->ended && !it->second->close);
      });
      if (s.editors_stopping) throw RequestError(503, "the station is shutting down");
      const auto it = s.editors.find(id);
      if (it != s.editors.end()) {
        if (it->second->ended || it->second->close)
          throw RequestError(503, "job " + std::to_string(id) + "'s last editor is still ending; try again");
        run = it->second;
      }
    }
    if (!run) {
      if (const auto why = s.edit_refusal(j)) throw RequestError(409, *why);
      {
        std::lock_guard lock(s.editors_mutex);
        if (s.editors.size() >= static_cast<std::size_t>(kMaxEditors))
          throw RequestError(429, std::to_string(s.editors.size()) +
                                      " editors are open, the station's limit: close one first (its job's close "
                                      "editor button, POST /api/jobs/ID/edit/close)");
      }
      // The editor works on copies: the job's design, and its mesh under the name the design
      // gives it (`crdbrd edit DESIGN` looks for it beside the design). Its output: edits/ID/out.
      const fs::path dir = fs::absolute(s.data_dir / "edits" / std::to_string(id));
      const fs::path design = fs::path(j.job_dir) / "design.json";
      std::string mesh_name;
      {
        std::ifstream in(design, std::ios::binary);
        const json d = json::parse(in, nullptr, false);
        if (d.is_object() && d.contains("source") && d["source"].is_object() && d["source"].contains("mesh") &&
            d["source"]["mesh"].is_string())
          mesh_name = d["source"]["mesh"].get<std::string>();
      }
      if (mesh_name.empty() || mesh_name != sanitize_name(mesh_name) || !mesh_file_name(mesh_name))
        throw RequestError(409, "job " + std::to_string(id) +
                                    "'s design does not name its mesh as the station stored it: submit the mesh again");
      std::error_code ec;
      fs::create_directories(dir / "out", ec);
      if (!ec) fs::copy_file(design, dir / "design.json", fs::copy_options::overwrite_existing, ec);
      if (!ec) {
        fs::remove(dir / mesh_name, ec);
        fs::create_hard_link(j.mesh_path, dir / mesh_name, ec);
        if (ec) fs::copy_file(j.mesh_path, dir / mesh_name, fs::copy_options::overwrite_existing, ec);
      }
      if (ec)
        throw RequestError(500, "cannot prepare the editor's folder in the station's data folder (" + ec.message() +
                                    "); is its disk full?");
      std::vector<std::string> args{"edit",   (dir / "design.json").string(),
                                    "-o",     (dir / "out").string(),
                                    "--host", s.config.loopback() ? s.config.host() : std::string("127.0.0.1"),
                                    "--port", "0",
                                    "--submit-to", station_url};
      if (!j.machine.empty()) {  // the edited job is programmed for the machine the job was for
        args.push_back("--submit-machine");
        args.push_back(j.machine);
      }
      if (s.config.token_required()) {
        args.push_back("--token-file");
        args.push_back(fs::absolute(s.data_dir / "token").string());
      }
      run = std::make_shared<Impl::EditorRun>();
      run->job = j;
      run->folder = dir;
      run->program = s.config.worker_executable.empty() ? "/proc/self/exe" : s.config.worker_executable;
      const fs::path shown = run->program == "/proc/self/exe" ? fs::read_symlink(run->program, ec) : fs::path(run->program);
      run->argv = {shown.empty() ? run->program : shown.string(), "station-worker", "--station-pid",
                   std::to_string(::getpid())};
      run->input = json{{"editor", {{"args", args}, {"memory_bytes", s.config.limits.plan_memory_bytes}}}}.dump();
      std::lock_guard lock(s.editors_mutex);
      if (s.editors_stopping) throw RequestError(503, "the station is shutting down");
      s.editors[id] = run;
      if (!s.editors_thread.joinable()) s.editors_thread = std::thread([&s] { s.editors_loop(); });
      s.editors_changed.notify_all();
      started = true;
    }
  }
  std::unique_lock lock(s.editors_mutex);
  s.editors_changed.wait_for(lock, kStartTimeout + std::chrono::seconds(5),
                             [&] { return !run->url.empty() || run->ended || s.editors_stopping; });
  if (!run->url.empty() && !run->ended) return {id, run->url, run->pid, started};
  if (s.editors_stopping) throw RequestError(503, "the station is shutting down");
  throw RequestError(500, "the editor for job " + std::to_string(id) + " did not start: " +
                              (run->failure.empty() ? std::string("it gave no URL") : run->failure));
}

std::optional<EditorSession> Station::editor(std::int64_t id) const {
  std::lock_guard lock(impl_->editors_mutex);
  const auto it = impl_->editors.find(id);
  if (it == impl_->editors.end() || it->second->ended || it->second->url.empty()) return std::nullopt;
  return EditorSession{id, it->second->url, it->second->pid, false};
}

void Station::close_editor(std::int64_t id) {
  Impl& s = *impl_;
  std::unique_lock lock(s.editors_mutex);
  const auto it = s.editors.find(id);
  if (it == s.editors.end() || it->second->ended)
    throw RequestError(404, "job " + std::to_string(id) + " has no editor open");
  const std::shared_ptr<Impl::EditorRun> run = it->second;
  run->close = true;
  if (run->process) run->process->kill();
  s.editors_changed.notify_all();
  s.editors_changed.wait_for(lock, kCloseWait, [&] { return run->ended; });
}

json Station::Impl::editor_json(std::int64_t id) const {
  std::lock_guard lock(editors_mutex);
  const auto it = editors.find(id);
  if (it == editors.end() || it->second->ended || it->second->url.empty()) return nullptr;
  return {{"url", it->second->url}, {"pid", it->second->pid}};
}

void Station::Impl::editors_loop() {
  std::unique_lock lock(editors_mutex);
  while (!editors_stopping) {
    std::vector<std::int64_t> changed;  // jobs whose "editor" came or went: published
    std::vector<std::unique_ptr<WorkerProcess>> gone;
    const auto now = Clock::now();
    for (auto it = editors.begin(); it != editors.end();) {
      const std::int64_t id = it->first;
      EditorRun& r = *it->second;
      if (!r.process && !r.ended) {
        try {
          r.process = std::make_unique<WorkerProcess>(r.program, r.argv, r.input);
          r.pid = r.process->pid();
          r.started = now;
        } catch (const std::exception& e) {
          r.ended = true;
          r.failure = e.what();
        }
      }
      if (r.process && !r.ended) {
        if (r.close) r.process->kill();
        r.process->pump(std::chrono::milliseconds(0), [&](const std::string& line) {
          if (r.url.empty() && line.rfind(kUrlLine, 0) == 0 && line.size() < 300) {
            r.url = line.substr(kUrlLine.size());
            changed.push_back(id);
          }
        });
        if (r.url.empty() && r.failure.empty() && !r.close && now - r.started > kStartTimeout) {
          r.failure = "it did not say its URL within " + std::to_string(kStartTimeout.count()) + " s";
          r.process->kill();
        }
        if (const auto status = r.process->try_wait()) {
          r.ended = true;
          if (r.failure.empty() && !r.close) {
            const std::string said = last_words(r.process->stderr_tail());
            r.failure = "it ended (" + ended_text(*status) + ")" + (said.empty() ? "" : ": " + said);
          }
          r.failure = scrub_paths(r.failure, r.job);
        }
      }
      if (r.ended) {
        if (!r.url.empty()) changed.push_back(id);
        if (r.process) gone.push_back(std::move(r.process));
        // Its folder goes with it (what it submitted is the station's new job; the copies would
        // only fill the data folder), before it leaves the map: a new editor of the job waits
        // for that, so it never finds its fresh copies removed.
        std::error_code ec;
        fs::remove_all(r.folder, ec);
        it = editors.erase(it);
      } else {
        ++it;
      }
    }
    if (!changed.empty() || !gone.empty()) editors_changed.notify_all();
    if (!changed.empty()) {
      lock.unlock();  // to_json looks at the editors
      for (const std::int64_t id : changed) publish_job(id);
      lock.lock();
    }
    gone.clear();  // reaped already
    if (editors.empty()) editors_changed.wait(lock, [&] { return editors_stopping || !editors.empty(); });
    else editors_changed.wait_for(lock, kPoll);
  }
  // The shutdown: every editor killed, then reaped (WorkerProcess's destructor).
  std::vector<std::shared_ptr<EditorRun>> runs;
  for (auto& [id, r] : editors) {
    if (r->process) r->process->kill();
    r->ended = true;
    r->failure = "the station stopped";
    runs.push_back(r);
  }
  editors.clear();
  editors_changed.notify_all();
  lock.unlock();
  for (auto& r : runs) {
    r->process.reset();
    std::error_code ec;
    fs::remove_all(r->folder, ec);
  }
}

void Station::Impl::stop_editors() {
  {
    std::lock_guard lock(editors_mutex);
    editors_stopping = true;
  }
  editors_changed.notify_all();
  if (editors_thread.joinable()) editors_thread.join();
}

}  // namespace crdbrd::station
