// `crdbrd edit`: the design editor in the foreground. The mesh is loaded as `crdbrd plan` loads it
// (or as a design file recorded it), the start planes made explicit, then the editor's service
// and HTTP server run until SIGINT or SIGTERM (taken by sigwait on this thread: blocked before
// any thread starts, so no other thread sees them).
#include "edit_cmd.hpp"

#include <pthread.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <csignal>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "crdbrd/editor/editor_server.hpp"
#include "crdbrd/editor/editor_service.hpp"
#include "crdbrd/http/request_checks.hpp"
#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/quality.hpp"
#include "crdbrd/planner/sampling.hpp"
#include "crdbrd/station/http.hpp"

extern char** environ;

namespace crdbrd::cli {

namespace fs = std::filesystem;

CLI::App* add_edit_command(CLI::App& app, EditArgs& a) {
  CLI::App* cmd = app.add_subcommand(
      "edit", "Edit a design in the browser: place planes, see it replanned, save and lay out (docs/editor.md)");
  add_plan_options(*cmd, a.plan, false);
  cmd->get_option("mesh")->description(
      "Closed triangle mesh (as crdbrd plan), or a design.json: its mesh, transform, planes and options");
  cmd->add_option("-o,--output", a.output, "Output folder: design.json, planes.txt and job/ on save and layout")
      ->capture_default_str();
  cmd->add_option("--host", a.host, "Address to listen on (loopback by default: the editor has no login)")
      ->capture_default_str();
  cmd->add_option("--port", a.port, "Port to listen on; 0 takes any free one")->capture_default_str()->check(
      CLI::Range(0, 65535));
  cmd->add_flag("--open", a.open, "Open the editor's URL in the desktop's browser (xdg-open)");
  cmd->add_option("--submit-to", a.submit_to, "A station's URL: the page's Submit sends the edited job there");
  cmd->add_option("--token-file", a.token_file, "The station's token file, for --submit-to");
  cmd->add_option("--submit-machine", a.submit_machine,
                  "The station's machine the edited job is for, for --submit-to (default: the station's first)");
  a.command = cmd;
  return cmd;
}

namespace {

bool ends_with_json(const std::string& path) {
  std::string lower = path;
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return lower.size() > 5 && lower.compare(lower.size() - 5, 5, ".json") == 0;
}

/// The shortest text that reads back as x.
std::string number_text(double x) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, r.ptr);
}

/// Options of the reproducing command other than planes and the page's options: what was given
/// (and is not a default) of the plan options every plan of the session uses.
std::string fixed_plan_options(const PlanArgs& a) {
  std::string s;
  if (a.beam != 3) s += " --beam " + std::to_string(a.beam);
  if (a.clip != "exact") s += " --clip " + a.clip;
  if (a.no_refill) s += " --no-refill";
  if (a.gather_mm > 0) s += " --gather " + number_text(a.gather_mm);
  if (a.allow_self_intersections) s += " --allow-self-intersections";
  return s;
}

bool given(const EditArgs& a, const char* option) { return a.command && a.command->count(option) > 0; }

/// The editor's start from a mesh and the plan options: the planes plan() would sample, explicit.
editor::EditorSetup setup_from_mesh(EditArgs& a) {
  PlanArgs& p = a.plan;
  MeshReport report;
  Mesh mesh = load_plan_mesh(p, report);
  const PlanOptions o = plan_options(p);
  editor::EditorSetup s;
  if (o.quality_planes > 0) {
    QualityOptions q = o.quality;
    q.max_planes = o.quality_planes;
    q.min_crossing_mm = o.min_connection_mm > 0 ? o.min_connection_mm : 2 * o.thickness_mm;
    if (!p.quiet) std::printf("planes      choosing %d planes by plane quality...\n", o.quality_planes);
    std::fflush(stdout);
    for (const QualityPlane& qp : quality_planes(mesh, q).planes) s.planes.push_back(qp.plane);
  }
  for (const SamplePlane& g : grid_planes(mesh, o.grid)) s.planes.push_back(g.plane);
  // --first-plane N counts the manual planes only; in the editor every plane is one.
  if (o.first_plane >= static_cast<int>(o.manual_planes.size()))
    throw Error(ExitCode::usage, "--first-plane " + std::to_string(o.first_plane + 1) + ": there are only " +
                                     std::to_string(o.manual_planes.size()) + " manual planes (--plane, --planes-file)");
  if (o.first_plane >= 0) s.first_plane = static_cast<int>(s.planes.size()) + o.first_plane;
  for (const Plane& m : o.manual_planes) s.planes.push_back(m);
  s.mesh_name = fs::path(p.mesh).filename().string();
  s.mesh_source = p.mesh;
  s.transform = report.transform;
  s.thickness_mm = o.thickness_mm;
  s.clearance_mm = o.clearance_mm;
  s.min_connection_mm = o.min_connection_mm;
  s.base = o;
  s.command_options = (p.scale > 0 ? " --scale " + number_text(p.scale) : " --size " + number_text(p.size_mm)) +
                      fixed_plan_options(p);
  s.mesh = std::move(mesh);
  return s;
}

/// The distinct planes of a design's pieces, in piece order: the start of a design file that
/// recorded no planes (written before they were recorded).
std::vector<Plane> planes_of_pieces(const Design& d) {
  std::vector<Plane> out;
  for (const Piece& piece : d.pieces) {
    const Plane p = piece.frame.plane();
    const bool seen = std::any_of(out.begin(), out.end(), [&](const Plane& q) {
      return norm(q.normal - p.normal) < 1e-9 && std::fabs(q.offset - p.offset) < 1e-6;
    });
    if (!seen) out.push_back(p);
  }
  return out;
}

/// The editor's start from a design file: its mesh (relative to the design's folder, else as
/// given), loaded with the transform the design recorded, its planes and options.
editor::EditorSetup setup_from_design(EditArgs& a) {
  const std::string design_path = a.plan.mesh;
  const Design d = read_design(design_path);
  const fs::path named = d.source.mesh;
  if (named.empty())
    throw Error(ExitCode::bad_design, design_path + ": source.mesh is empty: the design names no mesh to edit; "
                                                    "open the mesh itself with crdbrd edit MESH");
  fs::path mesh_path = named;
  if (named.is_relative()) {
    const fs::path beside = fs::path(design_path).parent_path() / named;
    if (fs::exists(beside)) mesh_path = beside;
  }
  if (!fs::exists(mesh_path))
    throw Error(ExitCode::file_unreadable,
                design_path + ": its mesh " + named.string() + " is not found" +
                    (named.is_relative() ? " (neither beside the design nor from the current folder)" : "") +
                    "; open the mesh itself: crdbrd edit MESH --planes-file PLANES");
  // Every design crdbrd wrote scales uniformly and centres: the same --scale reproduces it.
  const auto& t = d.source.transform;
  const double scale = t[0];
  if (!(scale > 0) || t[5] != scale || t[10] != scale || t[1] != 0 || t[2] != 0 || t[4] != 0 || t[6] != 0 ||
      t[8] != 0 || t[9] != 0)
    throw Error(ExitCode::bad_design, design_path + ": source.transform is not a uniform scale and a shift; "
                                                    "open the mesh itself with crdbrd edit MESH --size MM");
  PlanArgs& p = a.plan;
  MeshLoadOptions lo;
  lo.scale = scale;
  lo.allow_self_intersections = p.allow_self_intersections;
  MeshReport report;
  Mesh mesh = load_mesh(mesh_path.string(), lo, &report);
  for (const auto& w : report.warnings) std::cerr << "crdbrd: warning: " << mesh_path.string() << ": " << w << "\n";
  for (int i : {3, 7, 11})
    if (std::fabs(report.transform[i] - t[i]) > 1e-9 * (1 + std::fabs(t[i])))
      std::cerr << "crdbrd: warning: " << mesh_path.string()
                << " is not placed as when the design was planned (was the mesh file changed?); the design's "
                   "planes may not cut it as they did\n";

  editor::EditorSetup s;
  s.planes = d.planes;
  s.first_plane = d.first_plane;
  if (s.planes.empty()) {
    s.planes = planes_of_pieces(d);
    s.first_plane = -1;
    std::cerr << "crdbrd: warning: " << design_path << " records no planes (an older design file): starting from the "
              << s.planes.size() << " planes of its pieces\n";
  }
  s.mesh_name = mesh_path.filename().string();
  s.mesh_source = mesh_path.string();
  s.transform = report.transform;
  // Its options, unless given on the command line.
  s.thickness_mm = given(a, "--thickness") ? p.thickness_mm : d.thickness_mm;
  s.clearance_mm = given(a, "--clearance") ? p.clearance_mm : d.clearance_mm;
  s.min_connection_mm = given(a, "--min-connection") ? p.min_connection_mm : d.min_connection_mm;
  if (!given(a, "--gather")) p.gather_mm = d.gather_mm;
  s.base = plan_options(p);
  s.command_options = " --scale " + number_text(scale) + fixed_plan_options(p);
  s.mesh = std::move(mesh);
  return s;
}

std::string read_token(const std::string& file) {
  if (file.empty()) return {};
  std::ifstream in(file);
  if (!in) throw Error(ExitCode::file_unreadable, file + ": cannot read the station's token file (--token-file)");
  std::string token;
  std::getline(in, token);
  while (!token.empty() && std::isspace(static_cast<unsigned char>(token.back()))) token.pop_back();
  return token;
}

std::string read_whole(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw Error(ExitCode::file_unreadable, p.string() + ": cannot read it");
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// xdg-open URL, when there is one, with the signals unblocked in the child; reaped on a thread.
void open_in_browser(const std::string& url) {
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  sigset_t none;
  sigemptyset(&none);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK);
  pid_t pid = 0;
  char* argv[] = {const_cast<char*>("xdg-open"), const_cast<char*>(url.c_str()), nullptr};
  const int rc = posix_spawnp(&pid, "xdg-open", nullptr, &attr, argv, environ);
  posix_spawnattr_destroy(&attr);
  if (rc != 0) {
    std::cerr << "crdbrd: warning: --open: no xdg-open here; open " << url << " in a browser\n";
    return;
  }
  std::thread([pid] {
    int st = 0;
    ::waitpid(pid, &st, 0);
  }).detach();
}

}  // namespace

int run_edit(EditArgs& a) {
  if (!a.submit_to.empty() && a.submit_to.rfind("http://", 0) != 0)
    throw Error(ExitCode::usage, "--submit-to " + a.submit_to + ": give the station's URL, http://HOST:PORT");
  const bool design_input = ends_with_json(a.plan.mesh);
  editor::EditorSetup setup = design_input ? setup_from_design(a) : setup_from_mesh(a);
  setup.output_dir = a.output;
  setup.lay_out = [](const Design& design, const std::string& sheet, const std::string& dir) {
    LayoutArgs la;
    la.sheet = sheet;
    return lay_out(design, layout_options(la), dir, true).sheets;
  };
  if (!a.submit_to.empty()) {
    const std::string token = read_token(a.token_file);
    const std::string name = setup.mesh_name + "-edited";
    std::string target = "/api/jobs?source=job&name=" + http::url_encode(name);
    if (!a.submit_machine.empty()) target += "&machine=" + http::url_encode(a.submit_machine);
    setup.submit = [station = a.submit_to, token, target](const fs::path& job) {
      nlohmann::json upload;
      upload["layout"] = nlohmann::json::parse(read_whole(job / "layout.json"));
      upload["design"] = nlohmann::json::parse(read_whole(job / "design.json"));
      const station::HttpReply r =
          station::http_request(station, "POST", target, upload.dump(), token);
      if (r.status != 201)
        throw Error(ExitCode::device_error, "the station answered " + std::to_string(r.status) + ": " + r.body);
      return r.body;
    };
  }
  const std::size_t planes = setup.planes.size();
  const std::size_t triangles = setup.mesh.triangles.size();
  const std::string mesh_name = setup.mesh_name;

  sigset_t signals, old;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, &old);
  {
    editor::EditorService service(std::move(setup));
    editor::ServerOptions so;
    so.host = a.host;
    so.port = static_cast<unsigned short>(a.port);
    editor::EditorServer server(service, so);
    if (!a.plan.quiet) {
      std::printf("mesh        %s: %zu triangles, %zu start planes\n", mesh_name.c_str(), triangles, planes);
      std::printf("output      %s/ (design.json, planes.txt on save; job/ on layout)\n",
                  fs::absolute(a.output).lexically_normal().string().c_str());
    }
    std::printf("editor: %s\n", server.url().c_str());
    std::fflush(stdout);
    if (a.open) open_in_browser(server.url());
    int sig = 0;
    sigwait(&signals, &sig);
    server.stop();
    service.stop();
  }
  pthread_sigmask(SIG_SETMASK, &old, nullptr);
  if (!a.plan.quiet) std::printf("stopped\n");
  return 0;
}

}  // namespace crdbrd::cli
