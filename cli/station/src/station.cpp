// The station's runner: planning workers and machine threads around the job store.
#include "crdbrd/station/station.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <random>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

#include "crdbrd/device/cut_job.hpp"
#include "crdbrd/device/job_program.hpp"
#include "crdbrd/device/profile.hpp"
#include "crdbrd/device/transport.hpp"
#include "crdbrd/layout/job.hpp"
#include "crdbrd/layout/layout.hpp"
#include "crdbrd/layout/sheet.hpp"
#include "crdbrd/planner/atomic_file.hpp"
#include "crdbrd/planner/design.hpp"
#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "crdbrd/planner/planner.hpp"
#include "crdbrd/planner/sampling.hpp"

namespace crdbrd::station {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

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

const std::vector<JobOptionName>& job_option_names() {
  static const std::vector<JobOptionName> names = {
      {"size"},         {"scale"},          {"grid"},      {"planes"},          {"thickness"}, {"clearance"},
      {"min-connection"}, {"gather"},       {"beam"},      {"clip"},            {"no-refill", true},
      {"sheet"},        {"margin"},         {"spacing"},   {"rotations"},       {"grain-lock", true},
      {"no-holes", true}, {"kerf"},         {"flare"},     {"no-labels", true}, {"label-height"},
      {"fit-test", true}, {"nest-time"},    {"seed"}};
  return names;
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

std::string load_or_create_token(const std::string& data_dir) {
  fs::create_directories(data_dir);
  const fs::path path = fs::path(data_dir) / "token";
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0600);
  if (fd >= 0) {
    std::random_device rd;
    static const char* hex = "0123456789abcdef";
    std::string token;
    for (int i = 0; i < 32; ++i) {
      const unsigned v = rd() & 0xff;
      token += hex[v >> 4];
      token += hex[v & 15];
    }
    const std::string line = token + "\n";
    const bool ok = ::write(fd, line.data(), line.size()) == static_cast<ssize_t>(line.size()) && ::fsync(fd) == 0;
    ::close(fd);
    if (!ok) throw Error(ExitCode::write_failed, path.string() + ": cannot write the station's token");
    return token;
  }
  ::chmod(path.c_str(), 0600);  // whoever made it, it stays private
  std::ifstream in(path);
  std::string token;
  if (!in || !(in >> token) || token.size() < 16)
    throw Error(ExitCode::file_unreadable,
                path.string() + ": cannot read the station's token (delete the file to make a new one)");
  return token;
}

namespace {

// ---- job options: the CLI's long option names, as text ----

bool truthy(const std::string& key, const std::string& v) {
  if (v.empty() || v == "1" || v == "true" || v == "yes" || v == "on") return true;
  if (v == "0" || v == "false" || v == "no" || v == "off") return false;
  throw Error(ExitCode::usage, "option " + key + ": must be true or false, got " + v);
}

double number(const std::string& key, const std::string& v, double min, bool min_exclusive) {
  double x = NAN;
  std::size_t used = 0;
  try {
    x = std::stod(v, &used);
  } catch (...) {
    used = 0;
  }
  if (used != v.size() || !std::isfinite(x) || x < min || (min_exclusive && x == min))
    throw Error(ExitCode::usage, "option " + key + ": must be a number " + (min_exclusive ? "above " : "of at least ") +
                                     std::to_string(static_cast<int>(min)) + ", got " + v);
  return x;
}

struct JobSettings {
  MeshLoadOptions mesh;
  PlanOptions plan;
  layout::LayoutOptions layout;
};

const std::set<std::string>& known_options() {
  static const std::set<std::string> k = [] {
    std::set<std::string> out;
    for (const auto& o : job_option_names()) out.insert(o.name);
    return out;
  }();
  return k;
}

/// The options as the libraries take them; Error(usage) naming the option when one is wrong.
JobSettings settings_of(const std::map<std::string, std::string>& o) {
  JobSettings s;
  s.mesh.size_mm = 200;
  auto get = [&](const char* k) -> const std::string* {
    const auto it = o.find(k);
    return it == o.end() ? nullptr : &it->second;
  };
  for (const auto& [k, v] : o)
    if (!known_options().count(k)) {
      std::string list;
      for (const auto& n : known_options()) list += (list.empty() ? "" : ", ") + n;
      throw Error(ExitCode::usage, "unknown option " + k + " (known: name, machine, " + list + ")");
    }
  if (auto v = get("size")) s.mesh.size_mm = number("size", *v, 0, true);
  if (auto v = get("scale")) {
    if (get("size")) throw Error(ExitCode::usage, "give size or scale, not both");
    s.mesh.scale = number("scale", *v, 0, true);
    s.mesh.size_mm = 0;
  }
  PlanOptions& p = s.plan;
  if (auto v = get("planes")) {
    if (get("grid")) throw Error(ExitCode::usage, "give grid or planes, not both");
    const PlaneSpec spec = parse_plane_spec(*v);
    p.grid = spec.grid;
    p.quality_planes = spec.quality;
  }
  if (auto v = get("grid")) p.grid = parse_grid_spec(*v);
  if (auto v = get("thickness")) p.thickness_mm = number("thickness", *v, 0, true);
  if (auto v = get("clearance")) p.clearance_mm = number("clearance", *v, -1e9, false);
  if (auto v = get("min-connection")) p.min_connection_mm = number("min-connection", *v, 0, false);
  if (auto v = get("gather")) p.gather_mm = number("gather", *v, 0, false);
  if (auto v = get("beam")) {
    const double b = number("beam", *v, 1, false);
    if (b > 64 || b != std::floor(b)) throw Error(ExitCode::usage, "option beam: must be a whole number 1 to 64, got " + *v);
    p.beam = static_cast<int>(b);
  }
  if (auto v = get("clip")) {
    if (*v != "exact" && *v != "half-space")
      throw Error(ExitCode::usage, "option clip: must be exact or half-space, got " + *v);
    p.clip = *v == "exact" ? ClipMode::exact : ClipMode::half_space;
  }
  if (auto v = get("no-refill")) p.refill = !truthy("no-refill", *v);

  layout::LayoutOptions& l = s.layout;
  if (auto v = get("sheet")) l.sheet = layout::parse_sheet_size(*v);
  if (auto v = get("margin")) l.margin_mm = number("margin", *v, 0, false);
  if (auto v = get("spacing")) l.spacing_mm = number("spacing", *v, 0, false);
  const bool grain = get("grain-lock") && truthy("grain-lock", *get("grain-lock"));
  l.rotations_deg = layout::parse_rotations(get("rotations") ? *get("rotations") : "4", grain);
  if (auto v = get("no-holes")) l.nest_in_holes = !truthy("no-holes", *v);
  if (auto v = get("kerf")) l.tile.kerf_mm = number("kerf", *v, 0, false);
  if (auto v = get("flare")) l.tile.flare_mm = number("flare", *v, 0, false);
  if (auto v = get("no-labels")) l.tile.labels = !truthy("no-labels", *v);
  if (auto v = get("label-height")) {
    l.tile.label_height_mm = number("label-height", *v, 0, true);
    l.tile.min_label_height_mm = std::min(l.tile.min_label_height_mm, l.tile.label_height_mm);
  }
  if (auto v = get("fit-test")) l.fit_test = truthy("fit-test", *v);
  if (auto v = get("nest-time")) l.time_limit_s = number("nest-time", *v, 0, true);
  if (auto v = get("seed")) {
    const double x = number("seed", *v, 0, false);
    if (x != std::floor(x) || x > 4e9) throw Error(ExitCode::usage, "option seed: must be a whole number, got " + *v);
    l.seed = static_cast<unsigned>(x);
  }
  return s;
}

std::map<std::string, std::string> options_of(const std::string& options_json) {
  std::map<std::string, std::string> out;
  const json j = json::parse(options_json);
  for (const auto& [k, v] : j.items()) out[k] = v.get<std::string>();
  return out;
}

const std::regex& served_file() {
  static const std::regex r(
      R"((preview\.pdf|layout\.json|summary\.json|design\.json|program\.json|cut-state\.json|cut\.log|)"
      R"(sheet-[0-9]{1,4}\.(png|svg|dxf|gcode|hpgl)|sim-trace-[0-9]{1,4}\.(png|svg|json)))");
  return r;
}

std::string default_profile(const std::string& device_uri) {
  return device::parse_device_uri(device_uri).dialect == device::Dialect::hpgl ? "hpgl-vinyl-600" : "grbl-diode-400";
}

std::string replace_all(std::string s, const std::string& what, const std::string& with) {
  if (what.empty()) return s;
  for (std::size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + with.size()))
    s.replace(at, what.size(), with);
  return s;
}

}  // namespace

/// A finished job's upload ({"layout": ..., "design": ...}), read and checked. Throws
/// crdbrd::Error (bad_format / bad_design) naming `name` and what is wrong.
struct JobUpload {
  layout::Layout layout;
  Design design;
  std::string layout_json;  ///< the layout.json as sent (placements included, which Layout does not keep)
};
JobUpload read_job_upload(const std::string& path, const std::string& name) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  json j;
  try {
    j = json::parse(text.str());
  } catch (const std::exception&) {
    throw Error(ExitCode::bad_format, name + ": a finished job is JSON: {\"layout\": layout.json, \"design\": design.json}");
  }
  if (!j.is_object() || !j.contains("layout") || !j.contains("design"))
    throw Error(ExitCode::bad_format, name + ": a finished job needs both \"layout\" (layout.json) and \"design\" (design.json)");
  JobUpload up;
  up.layout_json = j["layout"].dump(1);
  up.layout = layout::layout_from_json(up.layout_json, name + " (layout)");
  up.design = design_from_json(j["design"].dump(), name + " (design)");
  return up;
}

/// How often an offline machine is tried again.
constexpr std::chrono::seconds kReconnectInterval{3};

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

  void publish(const std::string& kind, json data) {
    const StationEvent e{kind, std::move(data)};
    std::lock_guard lock(subscribers_mutex);
    for (const auto& [id, f] : subscribers) {
      try {
        f(e);
      } catch (...) {
      }
    }
  }
  void publish_job(std::int64_t id) {
    if (auto j = store->job(id)) publish("job", self->to_json(*j));
  }
  /// Publishes the job as a transition wrote it (so no state is skipped when the next one
  /// follows quickly); false when the transition did not happen.
  bool publish_job(const std::optional<Job>& j) {
    if (j) publish("job", self->to_json(*j));
    return j.has_value();
  }
  void publish_machine(const Machine& m) {
    MachineStatus s;
    {
      std::lock_guard lock(mutex);
      s = m.status;
    }
    publish("machine", to_json(s));
  }

  Machine* machine(const std::string& name) const {
    for (const auto& m : machines)
      if (m->config.name == name) return m.get();
    return nullptr;
  }

  // ---- planning ----

  void worker_loop() {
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
      plan_job(*j);
    }
  }

  /// The job folder is written: program every sheet for the job's machine, and the job is ready
  /// (waiting for the operator's start). The message: `what` + "K sheet(s)" + `sheet` + the machine.
  void program_and_wait(const Job& j, const layout::Layout& lay, const std::string& what, const std::string& sheet) {
    const Machine* m = machine(j.machine);
    if (!m) throw Error(ExitCode::usage, "the station has no machine " + j.machine + " (any more)");
    const auto programs = device::write_job_programs(j.job_dir, device::find_profile(m->profile), {});
    std::ostringstream msg;
    msg << what << layout::summarize(lay).sheets << " sheet(s)" << sheet << " for " << m->config.name << " ("
        << m->profile << "): waiting for the operator's start";
    publish_job(store->update(
        j.id,
        [&](Job& k) {
          k.state = JobState::ready;
          k.sheet = 1;
          k.sheets = static_cast<int>(programs.size());
          k.progress = 0;
          k.message = msg.str();
        },
        "", {JobState::planning}));
  }

  /// A finished job (source "job"): rendered into its folder and programmed for the machine.
  void prepare_job(const Job& j) {
    try {
      const JobUpload up = read_job_upload(j.mesh_path, j.name);
      const layout::Layout& lay = up.layout;
      const Design& design = up.design;
      layout::write_job(lay, design, j.job_dir);
      // The job's own layout.json, as it was sent (write_job wrote it from what Layout keeps).
      write_file_atomically((fs::path(j.job_dir) / "layout.json").string(), up.layout_json + "\n");
      program_and_wait(j, lay, "a finished job: " + std::to_string(design.pieces.size()) + " pieces on ", "");
    } catch (const std::exception& e) {
      const JobState to = stopping ? JobState::queued : JobState::failed;
      publish_job(store->set_state(j.id, to, replace_all(e.what(), j.mesh_path, j.name), {JobState::planning}));
    }
  }

  void plan_job(const Job& j) {
    if (j.source_kind == "job") return prepare_job(j);
    const auto t0 = Clock::now();
    const double budget = config.limits.plan_seconds;
    bool timed_out = false;
    auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
    try {
      JobSettings s = settings_of(options_of(j.options_json));
      MeshReport report;
      const Mesh mesh = load_mesh(j.mesh_path, s.mesh, &report);
      auto last = Clock::now() - std::chrono::seconds(10);
      s.plan.progress = [&](const std::string& stage, double f) {
        if (elapsed() > budget) timed_out = true;
        if (Clock::now() - last > std::chrono::milliseconds(250)) {
          last = Clock::now();
          publish("progress", {{"job", j.id}, {"stage", stage}, {"fraction", f}});
        }
        return !stopping && !timed_out;
      };
      PlanResult r = plan(mesh, s.plan);
      r.design.source.mesh = j.name;
      r.design.source.triangles = mesh.triangles.size();
      r.design.source.transform = report.transform;
      if (stopping) throw Error(ExitCode::interrupted, "stopped");
      s.layout.time_limit_s = std::max(0.1, std::min(s.layout.time_limit_s, budget - elapsed()));
      publish("progress", {{"job", j.id}, {"stage", "layout"}, {"fraction", 0.0}});
      const layout::Layout lay = layout::make_layout(r.design, s.layout);
      layout::write_job(lay, r.design, j.job_dir);
      program_and_wait(j, lay, std::to_string(r.design.pieces.size()) + " pieces on ", " of " + s.layout.sheet.name);
    } catch (const std::exception& e) {
      std::string why = e.what();
      JobState to = JobState::failed;
      if (stopping) {
        to = JobState::queued;
        why = "the station stopped during planning: queued again";
      } else if (timed_out) {
        why = "planning took longer than the station's limit of " + std::to_string(static_cast<int>(budget)) +
              " s (limits.plan_seconds); try fewer planes or a smaller beam";
      } else if (dynamic_cast<const std::bad_alloc*>(&e)) {
        why = "out of memory; try fewer planes or a smaller mesh";
      }
      why = replace_all(why, j.mesh_path, j.name);
      publish_job(store->set_state(j.id, to, why, {JobState::planning}));
    }
  }

  // ---- cutting ----

  /// Whether the machine's device opens now (a simulator always does); `why` says what failed.
  /// Opening is all it does: a serial GRBL board may reset on it, as with any sender.
  static bool device_opens(const Machine& m, std::string& why) {
    try {
      const device::DeviceUri uri = device::parse_device_uri(m.config.device);
      if (uri.kind == device::DeviceUri::Kind::sim) return true;
      device::OpenOptions oo;
      oo.connect_timeout = std::chrono::milliseconds(2000);
      auto t = device::open_transport(uri, oo);
      t->close();
      return true;
    } catch (const std::exception& e) {
      why = e.what();
      return false;
    }
  }

  void machine_loop(Machine& m) {
    std::unique_lock lock(mutex);
    for (bool first = true;; first = false) {
      // An offline machine is tried at once and then every few seconds; once its device opens it
      // is idle again.
      const bool offline = m.status.state == MachineState::offline;
      if (offline && !first) m.wake.wait_for(lock, kReconnectInterval, [&] { return stopping || m.pending != 0; });
      else if (!offline) m.wake.wait(lock, [&] { return stopping || m.pending != 0; });
      if (stopping && m.pending == 0) return;
      if (m.pending == 0) {
        if (m.status.state != MachineState::offline) continue;
        lock.unlock();
        std::string why;
        const bool back = device_opens(m, why);
        lock.lock();
        if (m.pending != 0 || m.status.state != MachineState::offline) continue;
        if (back) {
          m.status.state = MachineState::idle;
          m.status.message = "connected again";
        } else if (m.status.message == why) {
          continue;  // still away, nothing new to tell
        } else {
          m.status.message = why;
        }
        lock.unlock();
        publish_machine(m);
        lock.lock();
        continue;
      }
      const std::int64_t id = m.pending;
      const bool resume = m.resume;
      m.pending = 0;
      lock.unlock();
      cut(m, id, resume);
      lock.lock();
    }
  }

  void finish(Machine& m, std::int64_t id, MachineState machine_state, const std::string& machine_message,
              const std::function<void(Job&)>& change) {
    const std::optional<Job> done = store->update(id, change, "", {JobState::cutting, JobState::paused});
    {
      std::lock_guard lock(mutex);
      m.status.job = 0;
      m.status.progress = 0;
      m.status.state = machine_state;
      m.status.message = machine_message;
    }
    publish_job(done);
    publish_machine(m);
  }

  void cut(Machine& m, std::int64_t id, bool resume) {
    const Job j = *store->job(id);
    device::CutOptions co;
    co.job_dir = j.job_dir;
    co.device_uri = m.config.device;
    co.sheet = j.sheet;
    co.profile = m.profile;
    co.resume = resume;
    co.sim_time_scale = m.config.sim_time_scale;
    const int sheets = std::max(1, j.sheets);
    auto last_publish = Clock::now() - std::chrono::seconds(10), last_store = last_publish;
    auto on_event = [&](const device::CutEvent& e) {
      if (e.kind == device::CutEvent::Kind::log) {
        try {
          store->add_event(id, e.text);
        } catch (...) {
        }
        publish("log", {{"job", id}, {"machine", m.config.name}, {"text", e.text}});
        return;
      }
      const device::Progress& p = e.progress;
      const double fraction = std::clamp((j.sheet - 1 + p.percent / 100) / sheets, 0.0, 1.0);
      {
        std::lock_guard lock(mutex);
        m.status.progress = fraction;
      }
      const auto now = Clock::now();
      if (now - last_store > std::chrono::seconds(1)) {
        last_store = now;
        try {
          store->set_progress(id, fraction);
        } catch (...) {
        }
      }
      if (now - last_publish > std::chrono::milliseconds(250)) {
        last_publish = now;
        publish("progress", {{"job", id},
                             {"machine", m.config.name},
                             {"sheet", j.sheet},
                             {"fraction", fraction},
                             {"percent", p.percent},
                             {"eta_s", p.eta_s},
                             {"operation", p.operation},
                             {"state", p.state},
                             {"x", p.position_mm.x},
                             {"y", p.position_mm.y},
                             // The program line executing (-1: not known now); in sheet-N.gcode/.hpgl
                             // as the job folder has it unless resumed (a shortened program).
                             {"line", p.executing_line},
                             {"resumed", resume}});
      }
    };
    device::CutReport r;
    try {
      if (!resume) device::write_job_programs(j.job_dir, device::find_profile(m.profile), {}, j.sheet);
      r = device::run_cut(co, m.control, on_event);
    } catch (const std::exception& e) {
      // Nothing moved: the job waits as it was.
      const auto* err = dynamic_cast<const Error*>(&e);
      const bool device_problem = err && err->code() == ExitCode::device_error;
      const std::string why = std::string("the cut could not start: ") + e.what();
      finish(m, id, device_problem ? MachineState::offline : MachineState::idle, why, [&](Job& k) {
        k.state = resume ? JobState::interrupted : JobState::ready;
        k.message = why;
      });
      return;
    }
    const std::string what = r.result.message;
    const std::string sheet_text = "sheet " + std::to_string(j.sheet) + " of " + std::to_string(sheets);
    switch (r.result.outcome) {
      case device::StreamOutcome::done:
        finish(m, id, MachineState::idle, "", [&](Job& k) {
          if (k.sheet < sheets) {
            k.state = JobState::ready;
            k.progress = static_cast<double>(k.sheet) / sheets;
            k.message = sheet_text + " cut: load the next board, then start sheet " + std::to_string(k.sheet + 1);
            ++k.sheet;
          } else {
            k.state = JobState::done;
            k.progress = 1;
            k.message = "all " + std::to_string(sheets) + " sheet(s) cut";
          }
        });
        return;
      case device::StreamOutcome::aborted:
        if (stopping) {
          finish(m, id, MachineState::idle, "", [&](Job& k) {
            k.state = JobState::interrupted;
            k.message = "the station shut down during " + sheet_text +
                        " (held, then stopped with the beam off): start resumes it";
          });
        } else {
          finish(m, id, MachineState::idle, "", [&](Job& k) {
            k.state = JobState::aborted;
            k.message = "aborted by the operator during " + sheet_text + " (the machine stopped with the beam off)";
          });
        }
        return;
      case device::StreamOutcome::error:
      case device::StreamOutcome::alarm: {
        const bool alarm = r.result.outcome == device::StreamOutcome::alarm;
        finish(m, id, alarm ? MachineState::alarm : MachineState::idle, what, [&](Job& k) {
          k.state = JobState::failed;
          k.message = sheet_text + ": " + what;
        });
        return;
      }
      case device::StreamOutcome::lost:
      case device::StreamOutcome::timeout:
        finish(m, id, MachineState::offline, what, [&](Job& k) {
          k.state = JobState::interrupted;
          k.message = sheet_text + ": the machine went away (" + what + "): start resumes it";
        });
        return;
    }
  }

  /// Pause (feed hold) or resume the cut of job `id`.
  void hold(std::int64_t id, bool on) {
    Machine* m = nullptr;
    std::optional<Job> changed;
    {
      std::lock_guard lock(mutex);
      const Job j = self->job(id);
      const JobState from = on ? JobState::cutting : JobState::paused;
      m = machine_of(id);
      if (j.state != from || !m)
        throw RequestError(409, "job " + std::to_string(id) + " is " + job_state_name(j.state) + ", not " +
                                    job_state_name(from) +
                                    (j.state == JobState::interrupted ? " (an interrupted job resumes with start)" : ""));
      m->control.hold = on;
      changed = store->set_state(id, on ? JobState::paused : JobState::cutting, on ? "feed hold" : "", {from});
      m->status.state = on ? MachineState::paused : MachineState::cutting;
    }
    publish_job(changed);
    publish_machine(*m);
  }

  /// The machine cutting job `id` (under `mutex`).
  Machine* machine_of(std::int64_t id) const {
    for (const auto& m : machines)
      if (m->status.job == id) return m.get();
    return nullptr;
  }
};

Station::Station(Config config) : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.self = this;
  s.config = std::move(config);
  s.data_dir = s.config.data_dir;
  std::error_code ec;
  fs::create_directories(s.data_dir / "uploads", ec);
  fs::create_directories(s.data_dir / "jobs", ec);
  if (ec) throw Error(ExitCode::write_failed, s.data_dir.string() + ": cannot create the station's data folder: " + ec.message());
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

std::int64_t Station::submit(const Submission& sub) {
  Impl& s = *impl_;
  if (s.stopping) throw RequestError(503, "the station is shutting down");
  const std::string name = sanitize_name(sub.name.empty() ? (sub.job_folder ? "job" : "upload.off") : sub.name);
  std::string ext = sub.job_folder ? ".job.json" : fs::path(name).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (!sub.job_folder && ext != ".off" && ext != ".stl" && ext != ".obj" && ext != ".ply")
    throw RequestError(400, "name " + name + ": the mesh's file name must end in .off, .stl, .obj or .ply");
  if (sub.body.empty())
    throw RequestError(400, sub.job_folder ? "the request has no job: send {\"layout\": ..., \"design\": ...} as the body"
                                           : "the request has no mesh: send the mesh file as the body");
  if (sub.job_folder && !sub.options.empty())
    throw RequestError(400, "a finished job is not planned or laid out again: no options (got " +
                                sanitize_name(sub.options.begin()->first) + ")");
  if (sub.body.size() > s.config.limits.upload_bytes)
    throw RequestError(413, "the upload has " + std::to_string(sub.body.size()) + " bytes; this station takes at most " +
                                std::to_string(s.config.limits.upload_bytes) + " (limits.upload_bytes)");
  std::string machine = sub.machine;
  if (machine.empty()) {
    if (s.machines.empty()) throw RequestError(409, "the station has no machines configured");
    machine = s.machines.front()->config.name;
  }
  if (!s.machine(machine)) throw RequestError(404, "no machine " + sanitize_name(machine) + " at this station");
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
  MeshReport report;
  try {
    if (sub.job_folder) read_job_upload(incoming.string(), name);  // refused here when it is not one
    else load_mesh(incoming.string(), MeshLoadOptions{}, &report);
  } catch (const Error& e) {
    throw RequestError(400, replace_all(e.what(), incoming.string(), name));
  } catch (const std::bad_alloc&) {
    throw RequestError(413, name + ": the upload is too large to read");
  }
  if (!sub.job_folder && report.file_triangles > s.config.limits.triangles)
    throw RequestError(413, name + ": the mesh has " + std::to_string(report.file_triangles) +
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
  return added.id;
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
    if (j.state == JobState::planning)
      throw RequestError(409, "job " + std::to_string(id) + " is being planned; abort it when it is ready");
    changed = s.store->set_state(id, JobState::aborted, "withdrawn by the operator",
                                 {JobState::queued, JobState::ready, JobState::interrupted});
    if (!changed)
      throw RequestError(409, "job " + std::to_string(id) + " is " + job_state_name(j.state) + "; nothing to abort");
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
    for (auto& m : s.machines)
      if (m->status.job != 0) {
        m->control.hold = true;  // decelerate along the path first
        any_cutting = true;
      }
  }
  s.work.notify_all();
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
