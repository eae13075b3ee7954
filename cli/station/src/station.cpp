// The station's runner: planning workers and machine threads around the job store.
#include "crdbrd/station/station.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <random>

#include "crdbrd/device/transport.hpp"
#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "job_options.hpp"
#include "job_upload.hpp"
#include "station_impl.hpp"

namespace crdbrd::station {

const char* machine_state_name(MachineState state) {
  switch (state) {
    case MachineState::offline: return "offline";
    case MachineState::idle: return "idle";
    case MachineState::cutting: return "cutting";
    case MachineState::paused: return "paused";
    case MachineState::alarm: return "alarm";
  }
  return "?";
}

std::string sanitize_name(const std::string& name) {
  std::string base = name;
  const std::size_t slash = base.find_last_of("/\\");
  if (slash != std::string::npos) base = base.substr(slash + 1);
  std::string out;
  for (char c : base) {
    const bool ok = std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '_';
    out += ok ? c : '_';
  }
  while (!out.empty() && out[0] == '.') out.erase(0, 1);
  if (out.size() > 100) out = out.substr(out.size() - 100);
  return out.empty() ? "upload" : out;
}

const std::regex& served_file() {
  static const std::regex r(
      R"((preview\.pdf|print-(A4|Letter|A3)\.pdf|layout\.json|summary\.json|design\.json|program\.json|cut-state\.json|cut\.log|)"
      R"(sheet-[0-9]{1,4}\.(png|svg|dxf|gcode|hpgl|gpgl|egv|prn|rd)|sim-trace-[0-9]{1,4}\.(png|svg|json)))");
  return r;
}

std::string default_profile(const std::string& device_uri) {
  return device::default_profile_name(device::parse_device_uri(device_uri).dialect);
}

std::string mib(std::uint64_t bytes) { return std::to_string((bytes + (1u << 19)) >> 20) + " MiB"; }

std::string replace_all(std::string s, const std::string& what, const std::string& with) {
  if (what.empty()) return s;
  for (std::size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + with.size()))
    s.replace(at, what.size(), with);
  return s;
}

std::string Station::Impl::scrub_paths(std::string text, const Job& job) const {
  std::error_code ec;
  const auto forms = [&](const std::string& p) {
    std::vector<std::string> out;
    if (p.empty()) return out;
    out.push_back(fs::absolute(p, ec).lexically_normal().string());
    out.push_back(p);
    return out;
  };
  for (const std::string& d : forms(job.job_dir)) text = replace_all(replace_all(text, d + "/", ""), d, "the job folder");
  for (const std::string& u : forms(job.mesh_path)) text = replace_all(text, u, job.name);
  for (const std::string& d : forms(data_dir.string())) text = replace_all(text, d, "the station's data folder");
  return text;
}

void Station::Impl::publish(const std::string& kind, json data) {
  const StationEvent e{kind, std::move(data)};
  std::lock_guard lock(subscribers_mutex);
  for (const auto& [id, f] : subscribers) {
    try {
      f(e);
    } catch (...) {
    }
  }
}

void Station::Impl::publish_job(std::int64_t id) {
  if (auto j = store->job(id)) publish("job", self->to_json(*j));
}

bool Station::Impl::publish_job(const std::optional<Job>& j) {
  if (j) publish("job", self->to_json(*j));
  return j.has_value();
}

void Station::Impl::publish_machine(const Machine& m) {
  MachineStatus s;
  {
    std::lock_guard lock(mutex);
    s = m.status;
  }
  publish("machine", to_json(s));
}

Machine* Station::Impl::machine(const std::string& name) const {
  for (const auto& m : machines)
    if (m->config.name == name) return m.get();
  return nullptr;
}

Machine* Station::Impl::machine_of(std::int64_t id) const {
  for (const auto& m : machines)
    if (m->status.job == id) return m.get();
  return nullptr;
}

Station::Station(Config config) : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.self = this;
  s.config = std::move(config);
  s.data_dir = s.config.data_dir;
  std::error_code ec;
  fs::create_directories(s.data_dir / "uploads", ec);
  fs::create_directories(s.data_dir / "jobs", ec);
  if (ec) throw Error(ExitCode::write_failed, s.data_dir.string() + ": cannot create the station's data folder: " + ec.message());
  // Uploads a crash left half-way (never queued).
  for (const auto& e : fs::directory_iterator(s.data_dir / "uploads", ec))
    if (e.path().filename().string().rfind("incoming-", 0) == 0) fs::remove(e.path(), ec);
  s.store = std::make_unique<Store>((s.data_dir / "station.db").string());
  for (const auto& mc : s.config.machines) {
    auto m = std::make_unique<Machine>();
    m->config = mc;
    m->profile = mc.profile.empty() ? default_profile(mc.device) : mc.profile;
    m->status.name = mc.name;
    m->status.device = mc.device;
    m->status.profile = m->profile;
    // A simulator is always there; a real device is idle once it has been opened (machine_loop).
    const bool sim = m->config.device.rfind("sim:", 0) == 0;
    m->status.state = sim ? MachineState::idle : MachineState::offline;
    if (!sim) m->status.message = "connecting";
    s.machines.push_back(std::move(m));
  }
  for (auto& m : s.machines) m->thread = std::thread([this, mp = m.get()] { impl_->machine_loop(*mp); });
  for (int i = 0; i < s.config.workers; ++i) s.workers.emplace_back([this] { impl_->worker_loop(); });
}

Station::~Station() { shutdown(); }

const Config& Station::config() const { return impl_->config; }
Store& Station::store() { return *impl_->store; }

namespace {

/// Bytes in the files under `dir` (links not followed).
std::uint64_t folder_bytes(const fs::path& dir) {
  std::uint64_t total = 0;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, fs::directory_options::skip_permission_denied, ec), end; it != end;
       it.increment(ec)) {
    if (ec) break;
    if (it->is_regular_file(ec)) total += it->file_size(ec);
  }
  return total;
}

}  // namespace

std::int64_t Station::submit(const Submission& sub) { return submit_job(sub).id; }

Job Station::submit_job(const Submission& sub) {
  Impl& s = *impl_;
  if (s.stopping) throw RequestError(503, "the station is shutting down");
  const std::string name = sanitize_name(sub.name.empty() ? (sub.job_folder ? "job" : "upload.off") : sub.name);
  std::string ext = sub.job_folder ? ".job.json" : fs::path(name).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (!sub.job_folder && ext != ".off" && ext != ".stl" && ext != ".obj" && ext != ".ply" && ext != ".3mf")
    throw RequestError(400, "name " + name + ": the mesh's file name must end in .off, .stl, .obj, .ply or .3mf");
  if (sub.body.empty())
    throw RequestError(400, sub.job_folder ? "the request has no job: send {\"layout\": ..., \"design\": ...} as the body"
                                           : "the request has no mesh: send the mesh file as the body");
  if (sub.job_folder && !sub.options.empty())
    throw RequestError(400, "a finished job is not planned or laid out again: no options (got " +
                                sanitize_name(sub.options.begin()->first) + ")");
  if (sub.body.size() > s.config.limits.upload_bytes)
    throw RequestError(413, "the upload has " + std::to_string(sub.body.size()) + " bytes; this station takes at most " +
                                std::to_string(s.config.limits.upload_bytes) + " (limits.upload_bytes)");
  // No machine at the station: the job is planned and laid out for its preview (the dry run).
  std::string machine = sub.machine;
  if (machine.empty() && !s.machines.empty()) machine = s.machines.front()->config.name;
  if (!machine.empty() && !s.machine(machine))
    throw RequestError(404, "no machine " + sanitize_name(machine) + " at this station");
  // Quotas: jobs waiting, and the data folder's size (uploads, job folders, the store).
  {
    const int waiting = s.store->unfinished_jobs();
    if (waiting >= s.config.limits.queued_jobs)
      throw RequestError(429, "the station has " + std::to_string(waiting) + " unfinished jobs, its limit (limits.queued_jobs); "
                              "cut or withdraw some first");
    const std::uint64_t used = folder_bytes(s.data_dir);
    if (used + sub.body.size() > s.config.limits.data_bytes)
      throw RequestError(507, "the station's data folder holds " + mib(used) + " of its " + mib(s.config.limits.data_bytes) +
                              " (limits.data_bytes): remove finished jobs' folders (jobs/ID) or raise the limit");
    std::error_code ec;
    const fs::space_info space = fs::space(s.data_dir, ec);
    if (!ec && space.available < sub.body.size() + (256ull << 20))
      throw RequestError(507, "the disk of the station's data folder has " + mib(space.available) +
                              " free: too little to plan a job; free some space");
  }
  json options = json::object();
  try {
    settings_of(sub.options);
  } catch (const Error& e) {
    throw RequestError(400, e.what());
  }
  for (const auto& [k, v] : sub.options) options[k] = v;

  // The upload goes to a file of the station's own naming, is read as a mesh (refused here when it
  // is not one, or too large), then queued.
  std::random_device rd;
  const fs::path incoming = s.data_dir / "uploads" / ("incoming-" + std::to_string(rd()) + std::to_string(rd()) + ext);
  {
    const int fd = ::open(incoming.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0600);
    if (fd < 0) throw RequestError(500, "cannot store the upload");
    std::size_t done = 0;
    while (done < sub.body.size()) {
      const ssize_t n = ::write(fd, sub.body.data() + done, sub.body.size() - done);
      if (n <= 0) break;
      done += static_cast<std::size_t>(n);
    }
    ::fsync(fd);
    ::close(fd);
    if (done != sub.body.size()) {
      fs::remove(incoming);
      throw RequestError(500, "cannot store the upload (disk full?)");
    }
  }
  struct Remove {
    fs::path p;
    ~Remove() {
      std::error_code ec;
      if (!p.empty()) fs::remove(p, ec);
    }
  } cleanup{incoming};
  // Read in a worker process: refused here when it is not a mesh (or a finished job).
  const json checked = s.check_upload(incoming.string(), name, sub.job_folder);
  const std::uint64_t triangles = checked.value("triangles", std::uint64_t{0});
  if (!sub.job_folder && triangles > s.config.limits.triangles)
    throw RequestError(413, name + ": the mesh has " + std::to_string(triangles) +
                                " triangles; this station takes at most " + std::to_string(s.config.limits.triangles) +
                                " (limits.triangles)");
  Job job;
  job.name = name;
  job.state = JobState::queued;
  job.source_kind = sub.job_folder ? "job" : "mesh";
  job.options_json = options.dump();
  job.machine = machine;
  const Job added = s.store->add_job(job, [&](Job& j) {
    const fs::path stored = s.data_dir / "uploads" / (std::to_string(j.id) + ext);
    fs::rename(incoming, stored);
    j.mesh_path = stored.string();
    j.job_dir = (s.data_dir / "jobs" / std::to_string(j.id)).string();
  });
  cleanup.p.clear();
  s.publish_job(std::optional<Job>(added));
  {
    std::lock_guard lock(s.mutex);
    ++s.work_generation;
  }
  s.work.notify_all();
  return added;  // as stored: queued (a worker may have taken it already)
}

Job Station::job(std::int64_t id) const {
  auto j = impl_->store->job(id);
  if (!j) throw RequestError(404, "no job " + std::to_string(id));
  return *j;
}

std::vector<Job> Station::jobs() const { return impl_->store->jobs(); }

std::vector<MachineStatus> Station::machines() const {
  std::lock_guard lock(impl_->mutex);
  std::vector<MachineStatus> out;
  for (const auto& m : impl_->machines) out.push_back(m->status);
  return out;
}

void Station::start(std::int64_t id) {
  Impl& s = *impl_;
  Machine* m = nullptr;
  std::optional<Job> changed;
  {
    std::lock_guard lock(s.mutex);
    if (s.stopping) throw RequestError(503, "the station is shutting down");
    const Job j = job(id);
    if (j.state != JobState::ready && j.state != JobState::interrupted)
      throw RequestError(409, "job " + std::to_string(id) + " is " + job_state_name(j.state) +
                                  "; only a ready or an interrupted job can be started");
    m = s.machine(j.machine);
    if (j.machine.empty())
      throw RequestError(409, "job " + std::to_string(id) + " was laid out without a machine (the station had none): "
                              "its preview is there; configure a machine and submit it again to cut it");
    if (!m) throw RequestError(409, "job " + std::to_string(id) + " is for machine " + j.machine + ", which is not configured");
    if (m->status.job != 0 || m->pending != 0)
      throw RequestError(409, "machine " + m->config.name + " is busy with job " + std::to_string(m->status.job));
    const bool resume = j.state == JobState::interrupted;
    changed = s.store->set_state(id, JobState::cutting, resume ? "resuming" : "", {JobState::ready, JobState::interrupted});
    if (!changed)
      throw RequestError(409, "job " + std::to_string(id) + " changed meanwhile; try again");
    m->control.hold = false;
    m->control.abort = false;
    m->status.job = id;
    m->status.state = MachineState::cutting;
    m->status.message.clear();
    m->status.progress = j.progress;
    m->pending = id;
    m->resume = resume;
    m->wake.notify_one();
  }
  s.publish_job(changed);
  s.publish_machine(*m);
}

void Station::pause(std::int64_t id) { impl_->hold(id, true); }
void Station::resume(std::int64_t id) { impl_->hold(id, false); }

void Station::abort(std::int64_t id) {
  Impl& s = *impl_;
  std::optional<Job> changed;
  {
    std::lock_guard lock(s.mutex);
    const Job j = job(id);
    if (Machine* m = s.machine_of(id)) {
      m->control.abort = true;  // the machine thread records the outcome
      s.store->add_event(id, "abort requested");
      return;
    }
    // A job being planned is withdrawn and its worker process killed (planning.cpp); one that
    // has just been planned is withdrawn as a ready one.
    if (j.state == JobState::planning) changed = s.withdraw_planning(id);
    if (!changed)
      changed = s.store->set_state(id, JobState::aborted, "withdrawn by the operator",
                                   {JobState::queued, JobState::ready, JobState::interrupted});
    if (!changed)
      throw RequestError(409, "job " + std::to_string(id) + " is " + job_state_name(job(id).state) + "; nothing to abort");
  }
  s.publish_job(changed);
}

std::string Station::job_file(std::int64_t id, const std::string& file) const {
  const Job j = job(id);
  if (!std::regex_match(file, served_file()) || j.job_dir.empty())
    throw RequestError(404, "job " + std::to_string(id) + " has no file " + sanitize_name(file));
  const fs::path p = fs::path(j.job_dir) / file;
  std::error_code ec;
  if (!fs::is_regular_file(fs::symlink_status(p, ec)))
    throw RequestError(404, "job " + std::to_string(id) + " has no file " + file + " (yet)");
  return p.string();
}

int Station::subscribe(std::function<void(const StationEvent&)> listener) {
  std::lock_guard lock(impl_->subscribers_mutex);
  const int id = impl_->next_subscriber++;
  impl_->subscribers[id] = std::move(listener);
  return id;
}

void Station::unsubscribe(int id) {
  std::lock_guard lock(impl_->subscribers_mutex);
  impl_->subscribers.erase(id);
}

void Station::shutdown() {
  Impl& s = *impl_;
  bool any_cutting = false;
  {
    std::lock_guard lock(s.mutex);
    if (s.shut) return;
    s.shut = true;
    s.stopping = true;
    s.stop_planning();  // the planning workers are killed; their jobs go back to the queue
    for (auto& m : s.machines)
      if (m->status.job != 0) {
        m->control.hold = true;  // decelerate along the path first
        any_cutting = true;
      }
  }
  s.work.notify_all();
  s.stop_editors();  // every editor killed and reaped
  if (any_cutting) std::this_thread::sleep_for(std::chrono::milliseconds(500));
  {
    std::lock_guard lock(s.mutex);
    for (auto& m : s.machines) {
      if (m->status.job != 0) m->control.abort = true;
      m->wake.notify_all();
    }
  }
  for (auto& m : s.machines)
    if (m->thread.joinable()) m->thread.join();
  for (auto& w : s.workers)
    if (w.joinable()) w.join();
}

json Station::to_json(const Job& j, bool with_files) const {
  json options = json::object();
  try {
    options = json::parse(j.options_json);
  } catch (...) {
  }
  json out = {{"id", j.id},           {"name", j.name},       {"state", job_state_name(j.state)},
              {"source", j.source_kind}, {"machine", j.machine}, {"sheet", j.sheet},
              {"sheets", j.sheets},   {"progress", j.progress}, {"message", j.message},
              {"created", j.created}, {"updated", j.updated}, {"options", options}};
  out["editable"] = !impl_->edit_refusal(j).has_value();
  if (json editor = impl_->editor_json(j.id); !editor.is_null()) out["editor"] = std::move(editor);
  if (with_files) {
    json files = json::array();
    std::error_code ec;
    if (!j.job_dir.empty() && fs::is_directory(j.job_dir, ec)) {
      std::vector<std::string> names;
      for (const auto& e : fs::directory_iterator(j.job_dir, ec)) {
        const std::string n = e.path().filename().string();
        if (std::regex_match(n, served_file())) names.push_back(n);
      }
      std::sort(names.begin(), names.end());
      for (const auto& n : names) files.push_back(n);
    }
    out["files"] = files;
    json events = json::array();
    for (const auto& e : impl_->store->events(j.id)) events.push_back({{"time", e.time}, {"text", e.text}});
    out["events"] = events;
  }
  return out;
}

json Station::to_json(const MachineStatus& m) {
  return {{"name", m.name},         {"device", m.device},     {"profile", m.profile},
          {"state", machine_state_name(m.state)}, {"job", m.job}, {"progress", m.progress},
          {"message", m.message}};
}

}  // namespace crdbrd::station