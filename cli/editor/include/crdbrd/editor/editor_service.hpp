#pragma once
/// \file editor_service.hpp
/// The design editor's API (docs/editor.md) without any HTTP: a request in (method, path, body),
/// a response out (status, media type, body). The HTTP server (editor_server.hpp) only checks and
/// carries requests; the station can host the same service. The service owns one planning thread:
/// planning, plane sampling, saving and laying out run there, one at a time, never on the caller's
/// thread; a new plan cancels the one running (answered 409 stale).
#include <array>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "crdbrd/planner/design.hpp"
#include "crdbrd/planner/geometry.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "crdbrd/planner/planner.hpp"

namespace crdbrd::editor {

/// What the editor starts from (made by `crdbrd edit` from its command line or a design file).
struct EditorSetup {
  Mesh mesh;                 ///< design coordinates (mm), as load_mesh gives it
  std::string mesh_name;     ///< shown on the page (the file's name)
  std::string mesh_source;   ///< the saved design's source.mesh, and the mesh of the command that reproduces it
  std::array<double, 16> transform{};  ///< the saved design's source.transform
  std::vector<Plane> planes;  ///< the start planes (every plane explicit), plan() order
  int first_plane = -1;       ///< index into planes, -1: none
  double thickness_mm = 3, clearance_mm = 0, min_connection_mm = 0;
  /// The other plan options every plan of the session uses (beam, clip, refill, gather; the
  /// quality settings for /api/start quality); its grid, quality_planes and manual planes are not used.
  PlanOptions base;
  /// The options of the reproducing command that are neither planes nor the page's options, each
  /// with a leading space: how the mesh is loaded (" --size 200") and base's non-defaults.
  std::string command_options;
  std::filesystem::path output_dir;  ///< OUT: design.json, planes.txt, job/
  /// Lays a saved design out into a job folder as `crdbrd layout --sheet SHEET` does; the number
  /// of sheets. Throws crdbrd::Error (usage for a bad sheet).
  std::function<int(const Design& design, const std::string& sheet, const std::string& job_dir)> lay_out;
  /// Sends the laid-out job folder (OUT/job: layout.json, design.json) to a station as a new
  /// submission; the station's JSON answer. Empty: no station ("station": false, /api/submit 404).
  std::function<std::string(const std::filesystem::path& job_dir)> submit;
};

/// One request: the method ("GET", "POST", ...), the path (no query) and the body.
struct EditorRequest {
  std::string method;
  std::string path;
  std::string body;
};

struct EditorResponse {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
};

class EditorService {
 public:
  /// Computes what the page fetches first (the session, the mesh's bytes) and starts the
  /// planning thread. Creates setup.output_dir. Throws crdbrd::Error (write_failed).
  explicit EditorService(EditorSetup setup);
  ~EditorService();  ///< stop()
  EditorService(const EditorService&) = delete;
  EditorService& operator=(const EditorService&) = delete;

  /// Answers `request`, on this thread (files, the session, bad input) or later on the planning
  /// thread (plan, start, explain, save, layout, submit). `reply` is called exactly once, never
  /// with the service's lock held. Safe from several threads at once.
  void handle(EditorRequest request, std::function<void(EditorResponse)> reply);
  /// handle(), waiting for the answer (tests).
  EditorResponse handle_now(EditorRequest request);

  /// Whether a response for `path` is one of the page's own files (served without API checks).
  static bool is_page_file(const std::string& path);
  /// The Content-Security-Policy for the page: its own files only, no inline script.
  const std::string& content_security_policy() const;

  /// Cancels the plan under way, answers what is queued 503, joins the planning thread.
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace crdbrd::editor
