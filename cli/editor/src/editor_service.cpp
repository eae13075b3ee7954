// The editor's API without HTTP (editor_service.hpp): the routes, the planning thread with its
// queue (a new plan cancels the one running and drops the queued ones: 409 stale), the output
// folder (save, layout, /out/ files).
#include "crdbrd/editor/editor_service.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <future>
#include <iostream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>

#include "crdbrd/http/request_checks.hpp"
#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/plan_session.hpp"
#include "crdbrd/planner/quality.hpp"
#include "crdbrd/planner/sampling.hpp"
#include "plan_json.hpp"
#include "web_files.hpp"

namespace crdbrd::editor {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

/// Jobs waiting for the planning thread at most (one plan and a few saves, layouts, explanations).
constexpr std::size_t kMaxQueued = 16;
/// The largest file /out/ serves (a preview PDF of many sheets is a few MB).
constexpr std::uint64_t kMaxOutFile = 256ull << 20;

EditorResponse json_response(int status, const json& body) {
  EditorResponse r;
  r.status = status;
  r.body = body.dump() + "\n";
  return r;
}

EditorResponse error_response(int status, const std::string& reason) { return json_response(status, {{"error", reason}}); }

/// The answer to the exception being handled: bad input 400, the rest 500 (never a crash).
EditorResponse error_of_current() {
  try {
    throw;
  } catch (const RequestError& e) {
    return error_response(e.status(), e.what());
  } catch (const Error& e) {
    switch (e.code()) {
      case ExitCode::usage:
      case ExitCode::bad_format:
      case ExitCode::bad_mesh:
      case ExitCode::bad_design:
      case ExitCode::plan_failed:
      case ExitCode::layout_failed:
      case ExitCode::time_limit:
      case ExitCode::interrupted:
        return error_response(400, e.what());
      default:
        return error_response(500, e.what());
    }
  } catch (const std::bad_alloc&) {
    return error_response(500, "out of memory: try fewer planes");
  } catch (const std::exception& e) {
    std::cerr << "crdbrd edit: internal error: " << e.what() << "\n";
    return error_response(500, std::string("internal error of the editor: ") + e.what());
  }
}

/// A path or a word for a shell: as is when it is plain, else in single quotes.
std::string shell_quote(const std::string& s) {
  if (!s.empty() && s.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-./+,:=@%") ==
                        std::string::npos)
    return s;
  std::string out = "'";
  for (const char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

const char* media_type(const fs::path& file) {
  const std::string e = file.extension().string();
  if (e == ".pdf") return "application/pdf";
  if (e == ".png") return "image/png";
  if (e == ".svg") return "image/svg+xml";
  if (e == ".json") return "application/json";
  if (e == ".dxf") return "application/dxf";
  return "text/plain; charset=utf-8";
}

/// The mesh as GET /api/mesh sends it: little endian uint32 V, uint32 T, V*3 float32, T*3 uint32.
std::string mesh_bytes(const Mesh& mesh) {
  static_assert(std::endian::native == std::endian::little, "the mesh is sent little endian as laid out in memory");
  std::string out;
  const auto v = static_cast<std::uint32_t>(mesh.vertices.size()), t = static_cast<std::uint32_t>(mesh.triangles.size());
  out.reserve(8 + 12 * std::size_t{v} + 12 * std::size_t{t});
  auto put = [&](const void* p, std::size_t n) { out.append(static_cast<const char*>(p), n); };
  put(&v, 4);
  put(&t, 4);
  for (const Vec3& p : mesh.vertices) {
    const float xyz[3] = {static_cast<float>(p.x), static_cast<float>(p.y), static_cast<float>(p.z)};
    put(xyz, sizeof xyz);
  }
  for (const auto& tri : mesh.triangles) put(tri.data(), 12);
  return out;
}

/// The page's policy: only its own files; no inline script (index.html has none: three.js is
/// imported by relative paths), no framing.
std::string page_policy() {
  return "default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' data: blob:; connect-src 'self'; "
         "object-src 'none'; base-uri 'none'; frame-ancestors 'none'";
}

/// The sheet of a layout request (the layout library checks it).
std::string sheet_of(const json& body) {
  const json s = body.value("sheet", json("600x400"));
  if (!s.is_string() || s.get<std::string>().empty() || s.get<std::string>().size() > 64)
    throw RequestError(400, "sheet must be a sheet size WxH in mm or a preset name, e.g. \"600x400\"");
  return s.get<std::string>();
}

/// A job for the planning thread.
struct Job {
  bool plan = false;           ///< a /api/plan (cancelled by the next one)
  long long revision = 0;      ///< its revision, for the stale answer
  std::function<EditorResponse(const std::atomic<bool>& cancelled)> work;
  std::function<void(EditorResponse)> reply;
  std::shared_ptr<std::atomic<bool>> cancelled = std::make_shared<std::atomic<bool>>(false);
};

EditorResponse stale(long long revision) { return json_response(409, {{"stale", true}, {"revision", revision}}); }

void send(const std::function<void(EditorResponse)>& reply, EditorResponse r) {
  try {
    reply(std::move(r));
  } catch (const std::exception& e) {
    std::cerr << "crdbrd edit: an answer could not be delivered: " << e.what() << "\n";
  }
}

}  // namespace

struct EditorService::Impl {
  explicit Impl(EditorSetup s) : setup(std::move(s)), session(setup.mesh) {}

  EditorSetup setup;
  fs::path out;  ///< setup.output_dir, absolute
  std::string session_answer, mesh_answer, policy;
  PlanRequest defaults;  ///< the session's options, for a plan request that leaves them out

  // The planning thread and its queue.
  std::mutex mutex;
  std::condition_variable wake;
  std::deque<Job> queue;
  std::shared_ptr<std::atomic<bool>> running;  ///< the cancel flag of the plan under way, if one is
  bool stopping = false;
  std::thread worker;

  // Only on the planning thread.
  PlanSession session;
  struct Last {
    PlanRequest request;
    Design design;
  };
  std::optional<Last> last;  ///< the last successful plan

  void run();
  void enqueue(Job job);
  EditorResponse route_now(const EditorRequest& req, bool& queued, const std::function<void(EditorResponse)>& reply);
  EditorResponse serve_out(const std::string& rest) const;

  // On the planning thread:
  EditorResponse plan(const PlanRequest& r, const std::atomic<bool>& cancelled);
  EditorResponse start(const json& body);
  EditorResponse explain(const json& body) const;
  json save();
  EditorResponse layout(const std::string& sheet);
  EditorResponse submit(const std::string& sheet);
};

void EditorService::Impl::run() {
  for (;;) {
    Job job;
    {
      std::unique_lock lock(mutex);
      wake.wait(lock, [&] { return stopping || !queue.empty(); });
      if (queue.empty()) return;  // stopping
      job = std::move(queue.front());
      queue.pop_front();
      if (job.plan) running = job.cancelled;
    }
    EditorResponse r;
    try {
      r = job.work(*job.cancelled);
    } catch (...) {
      r = error_of_current();
    }
    {
      std::lock_guard lock(mutex);
      running.reset();
    }
    send(job.reply, std::move(r));
  }
}

void EditorService::Impl::enqueue(Job job) {
  std::vector<Job> dropped;
  std::optional<EditorResponse> refused;
  {
    std::lock_guard lock(mutex);
    if (stopping) {
      refused = error_response(503, "the editor is stopping");
    } else {
      if (job.plan) {
        // A newer plan: the one under way is cancelled, the queued ones will never be wanted.
        if (running) running->store(true);
        for (auto it = queue.begin(); it != queue.end();) {
          if (it->plan) {
            dropped.push_back(std::move(*it));
            it = queue.erase(it);
          } else {
            ++it;
          }
        }
      }
      if (queue.size() >= kMaxQueued) refused = error_response(503, "the editor is busy; try again in a moment");
      else queue.push_back(std::move(job));
    }
  }
  wake.notify_one();
  for (auto& d : dropped) send(d.reply, stale(d.revision));
  if (refused) send(job.reply, std::move(*refused));
}

EditorResponse EditorService::Impl::plan(const PlanRequest& r, const std::atomic<bool>& cancelled) {
  PlanOptions o = setup.base;
  o.grid = {0, 0, 0};
  o.quality_planes = 0;
  o.manual_planes = r.planes;
  o.first_plane = r.first_plane;
  o.thickness_mm = r.thickness_mm;
  o.clearance_mm = r.clearance_mm;
  o.min_connection_mm = r.min_connection_mm;
  o.progress = [&cancelled](const std::string&, double) { return !cancelled.load(); };
  try {
    SessionPlan p = session.plan(o);
    json answer = plan_json(r, p);
    last = Last{r, std::move(p.result.design)};
    return json_response(200, answer);
  } catch (...) {
    if (cancelled.load()) return stale(r.revision);
    EditorResponse e = error_of_current();
    if (e.status == 400) {  // the page matches the failure to its request
      json j = json::parse(e.body);
      j["revision"] = r.revision;
      e.body = j.dump() + "\n";
    }
    return e;
  }
}

EditorResponse EditorService::Impl::start(const json& body) {
  const std::string from = body.value("from", std::string());
  std::vector<Plane> planes;
  int first = -1;
  auto count = [&](const json& n, int lo, int hi) {
    if (!n.is_number_integer() || n.get<long long>() < lo || n.get<long long>() > hi)
      throw RequestError(400, "n must be a whole number from " + std::to_string(lo) + " to " + std::to_string(hi));
    return static_cast<int>(n.get<long long>());
  };
  if (from == "grid") {
    const json n = body.value("n", json(4));
    GridSpec g;
    if (n.is_array()) {
      if (n.size() != 3) throw RequestError(400, "n must be N or [nx, ny, nz]");
      g = {count(n[0], 0, 64), count(n[1], 0, 64), count(n[2], 0, 64)};
    } else {
      const int k = count(n, 0, 64);
      g = {k, k, k};
    }
    for (const SamplePlane& p : grid_planes(setup.mesh, g)) planes.push_back(p.plane);
  } else if (from == "quality") {
    QualityOptions q = setup.base.quality;
    q.max_planes = count(body.value("n", json(6)), 1, 64);
    q.min_crossing_mm = setup.min_connection_mm > 0 ? setup.min_connection_mm : 2 * setup.thickness_mm;
    for (const QualityPlane& p : quality_planes(setup.mesh, q).planes) planes.push_back(p.plane);
  } else if (from == "design") {
    planes = setup.planes;
    first = setup.first_plane;
  } else if (from != "empty") {
    throw RequestError(400, "from must be grid, quality, design or empty");
  }
  // As a plan request would give them back: what the page sends is what is planned.
  for (std::size_t i = 0; i < planes.size(); ++i)
    planes[i] = canonical_plane(planes[i].normal, planes[i].offset, "planes[" + std::to_string(i) + "]");
  return json_response(200, {{"planes", planes_json(planes)}, {"first_plane", first}});
}

EditorResponse EditorService::Impl::explain(const json& body) const {
  if (!last) throw RequestError(409, "nothing planned yet: POST /api/plan first");
  const json& p = body.contains("plane") ? body["plane"] : json();
  const long long n = static_cast<long long>(last->request.planes.size());
  if (!p.is_number_integer() || p.get<long long>() < 0 || p.get<long long>() >= n)
    throw RequestError(400, "plane must be the index of one of the " + std::to_string(n) + " planes of the last plan");
  const int i = static_cast<int>(p.get<long long>());
  return json_response(200, explanation_json(i, session.explain(i)));
}

json EditorService::Impl::save() {
  if (!last) throw RequestError(409, "nothing to save yet: POST /api/plan first");
  Design d = last->design;
  d.source.mesh = setup.mesh_source;
  d.source.triangles = setup.mesh.triangles.size();
  d.source.transform = setup.transform;
  fs::create_directories(out);
  const fs::path design = out / "design.json", planes = out / "planes.txt";
  write_design(d, design.string());
  write_planes_file(last->request.planes, planes.string());
  const PlanRequest& r = last->request;
  std::string command = "crdbrd plan " + shell_quote(setup.mesh_source) + setup.command_options +
                        " --grid 0 --planes-file " + shell_quote(planes.string()) + " --thickness " +
                        number_text(r.thickness_mm) + " --clearance " + number_text(r.clearance_mm) +
                        " --min-connection " + number_text(r.min_connection_mm);
  if (r.first_plane >= 0) command += " --first-plane " + std::to_string(r.first_plane + 1);
  command += " -o " + shell_quote(design.string());
  return {{"design", design.string()},
          {"planes_file", planes.string()},
          {"command", command},
          {"revision", r.revision},
          {"pieces", d.pieces.size()},
          {"inserted_area_mm2", d.inserted_area_mm2}};
}

EditorResponse EditorService::Impl::layout(const std::string& sheet) {
  if (!setup.lay_out) throw RequestError(404, "this editor lays nothing out");
  json saved = save();
  const fs::path job = out / "job";
  const int sheets = setup.lay_out(last->design, sheet, job.string());
  saved["sheets"] = sheets;
  saved["job"] = job.string();
  saved["preview"] = "/out/job/preview.pdf";
  return json_response(200, saved);
}

EditorResponse EditorService::Impl::submit(const std::string& sheet) {
  if (!setup.submit) throw RequestError(404, "this editor was not opened by a station: nothing to submit to");
  EditorResponse laid = layout(sheet);
  json answer = json::parse(laid.body);
  const std::string reply = setup.submit(out / "job");
  const json station = json::parse(reply, nullptr, false);
  answer["job"] = station.is_discarded() ? json(reply) : station;
  return json_response(200, answer);
}

/// GET /out/<rest>: a regular file under OUT, reached without a symbolic link, no "..", no hidden
/// name (the temporary files of atomic writes).
EditorResponse EditorService::Impl::serve_out(const std::string& rest) const {
  fs::path file = out;
  std::size_t pos = 0;
  int segments = 0;
  while (pos <= rest.size()) {
    const std::size_t slash = std::min(rest.find('/', pos), rest.size());
    const std::string seg = http::url_decode(std::string_view(rest).substr(pos, slash - pos));
    pos = slash + 1;
    if (seg.empty() || seg == "." || seg == ".." || seg.front() == '.' || seg.find('/') != std::string::npos ||
        seg.find('\\') != std::string::npos || seg.find('\0') != std::string::npos)
      throw RequestError(404, "no such file under the output folder (/out/ serves its files, no '..', no hidden names)");
    file /= seg;
    ++segments;
    struct stat st {};
    if (::lstat(file.c_str(), &st) != 0) throw RequestError(404, "no such file under the output folder");
    if (S_ISLNK(st.st_mode)) throw RequestError(404, "not served: a symbolic link in the output folder");
    const bool last_segment = pos > rest.size();
    if (!last_segment && !S_ISDIR(st.st_mode)) throw RequestError(404, "no such file under the output folder");
    if (last_segment && !S_ISREG(st.st_mode)) throw RequestError(404, "not a file: /out/ serves files");
  }
  if (segments == 0) throw RequestError(404, "no file named: /out/PATH");
  const int fd = ::open(file.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
  if (fd < 0) throw RequestError(404, "cannot read that file of the output folder");
  struct stat st {};
  std::string data;
  bool ok = ::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && static_cast<std::uint64_t>(st.st_size) <= kMaxOutFile;
  if (ok) {
    data.resize(static_cast<std::size_t>(st.st_size));
    std::size_t got = 0;
    while (ok && got < data.size()) {
      const ssize_t n = ::read(fd, data.data() + got, data.size() - got);
      if (n <= 0) ok = false;
      else got += static_cast<std::size_t>(n);
    }
  }
  ::close(fd);
  if (!ok) throw RequestError(404, "cannot read that file of the output folder");
  EditorResponse r;
  r.content_type = media_type(file);
  r.body = std::move(data);
  return r;
}

EditorResponse EditorService::Impl::route_now(const EditorRequest& req, bool& queued,
                                              const std::function<void(EditorResponse)>& reply) {
  const std::string& path = req.path;
  const bool get = req.method == "GET", post = req.method == "POST";
  auto only = [&](bool ok) {
    if (!ok) throw RequestError(405, "method " + http::shown(req.method) + " is not allowed on " + http::shown(path));
  };
  if (const http::WebFile* f = find_editor_file(path)) {
    only(get);
    EditorResponse r;
    r.content_type = f->content_type;
    r.body.assign(f->data, f->size);
    return r;
  }
  if (path.rfind("/out/", 0) == 0) {
    only(get);
    return serve_out(path.substr(5));
  }
  if (path == "/api/session") {
    only(get);
    EditorResponse r;
    r.body = session_answer;
    return r;
  }
  if (path == "/api/mesh") {
    only(get);
    EditorResponse r;
    r.content_type = "application/octet-stream";
    r.body = mesh_answer;
    return r;
  }
  static const char* const kPosts[] = {"/api/plan", "/api/start", "/api/explain", "/api/save", "/api/layout",
                                       "/api/submit"};
  if (std::find(std::begin(kPosts), std::end(kPosts), path) == std::end(kPosts))
    throw RequestError(404, "no such resource: " + http::shown(path) + " (the API is in docs/editor.md)");
  only(post);
  const json body = parse_body(req.body);
  Job job;
  job.reply = reply;
  if (path == "/api/plan") {
    const PlanRequest r = parse_plan_request(body, defaults);  // bad input: 400 at once, nothing cancelled
    job.plan = true;
    job.revision = r.revision;
    job.work = [this, r](const std::atomic<bool>& cancelled) { return plan(r, cancelled); };
  } else if (path == "/api/start") {
    job.work = [this, body](const std::atomic<bool>&) { return start(body); };
  } else if (path == "/api/explain") {
    job.work = [this, body](const std::atomic<bool>&) { return explain(body); };
  } else if (path == "/api/save") {
    job.work = [this](const std::atomic<bool>&) { return json_response(200, save()); };
  } else if (path == "/api/layout") {
    job.work = [this, sheet = sheet_of(body)](const std::atomic<bool>&) { return layout(sheet); };
  } else {  // /api/submit
    if (!setup.submit) throw RequestError(404, "this editor was not opened by a station: nothing to submit to");
    job.work = [this, sheet = sheet_of(body)](const std::atomic<bool>&) { return submit(sheet); };
  }
  enqueue(std::move(job));
  queued = true;
  return {};
}

EditorService::EditorService(EditorSetup setup) : impl_(std::make_unique<Impl>(std::move(setup))) {
  Impl& s = *impl_;
  std::error_code ec;
  fs::create_directories(s.setup.output_dir, ec);
  if (ec)
    throw Error(ExitCode::write_failed, s.setup.output_dir.string() + ": cannot make the output folder (" +
                                            ec.message() + "); give another with -o DIR");
  s.out = fs::weakly_canonical(fs::absolute(s.setup.output_dir));
  s.defaults.thickness_mm = s.setup.thickness_mm;
  s.defaults.clearance_mm = s.setup.clearance_mm;
  s.defaults.min_connection_mm = s.setup.min_connection_mm;
  for (auto& p : s.setup.planes) p = canonical_plane(p.normal, p.offset, "a start plane");
  const BBox3 b = s.setup.mesh.bounds();
  s.session_answer =
      json{{"mesh",
            {{"name", s.setup.mesh_name},
             {"vertices", s.setup.mesh.vertices.size()},
             {"triangles", s.setup.mesh.triangles.size()},
             {"bounds", {{"min", {b.min.x, b.min.y, b.min.z}}, {"max", {b.max.x, b.max.y, b.max.z}}}}}},
           {"options",
            {{"thickness_mm", s.setup.thickness_mm},
             {"clearance_mm", s.setup.clearance_mm},
             {"min_connection_mm", s.setup.min_connection_mm}}},
           {"planes", planes_json(s.setup.planes)},
           {"first_plane", s.setup.first_plane},
           {"output", s.out.string()},
           {"station", static_cast<bool>(s.setup.submit)}}
          .dump() +
      "\n";
  s.mesh_answer = mesh_bytes(s.setup.mesh);
  s.policy = page_policy();
  s.worker = std::thread([&s] { s.run(); });
}

EditorService::~EditorService() { stop(); }

void EditorService::handle(EditorRequest request, std::function<void(EditorResponse)> reply) {
  bool queued = false;
  EditorResponse r;
  try {
    r = impl_->route_now(request, queued, reply);
  } catch (...) {
    r = error_of_current();
  }
  if (!queued) send(reply, std::move(r));
}

EditorResponse EditorService::handle_now(EditorRequest request) {
  auto promise = std::make_shared<std::promise<EditorResponse>>();
  auto answer = promise->get_future();
  handle(std::move(request), [promise](EditorResponse r) { promise->set_value(std::move(r)); });
  return answer.get();
}

bool EditorService::is_page_file(const std::string& path) { return find_editor_file(path) != nullptr; }

const std::string& EditorService::content_security_policy() const { return impl_->policy; }

void EditorService::stop() {
  Impl& s = *impl_;
  std::deque<Job> left;
  {
    std::lock_guard lock(s.mutex);
    if (s.stopping && !s.worker.joinable()) return;
    s.stopping = true;
    if (s.running) s.running->store(true);
    left.swap(s.queue);
  }
  s.wake.notify_all();
  for (auto& j : left) send(j.reply, error_response(503, "the editor is stopping"));
  if (s.worker.joinable() && s.worker.get_id() != std::this_thread::get_id()) s.worker.join();
}

}  // namespace crdbrd::editor
