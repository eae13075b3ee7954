#pragma once
/// \file assembly_check.hpp
/// Independent assembly check of crdbrd design files ("crdbrd.design" version 1).
///
/// Written apart from the planner on purpose: it parses the design JSON itself, reads the mesh
/// itself and re-derives every geometric fact from the solids, so a planner bug cannot hide
/// behind shared code. No crdbrd header is included here or in the implementation.
///
/// What is verified (details and tolerances in assembly_check.cpp):
///  1. the file is well formed (format, numbers, frames, ids, steps, pivots, one root);
///  2. every piece is one connected part (simple outline, holes inside and disjoint);
///  3. no board overlaps an earlier board while sliding in along its direction, nor at the end;
///  4. every piece touches its pivot along their crossing line, with slits on both sides and a
///     long enough joint;
///  5. every piece lies inside the closed mesh (samples of its mid-plane);
///  6. slits are sane (wide enough, mouth on the contour, notch actually cut).
#include <cstddef>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace assembly_check {

/// The reason of a failure. Tests assert on these, messages are for people.
enum class Kind {
  Format,            ///< file structure, numbers, frames, ids, steps, pivots, roots
  NotConnected,      ///< outline not simple / holes not inside or not disjoint: not one part
  Collision,         ///< two boards overlap while a piece slides in, or in the final state
  PivotNotTouching,  ///< a piece is not in contact with its pivot along their joint line
  MissingSlit,       ///< no slit towards the pivot in the piece, or towards the piece in the pivot
  JointTooShort,     ///< joint overlap along the crossing line shorter than min_connection
  SlitEndsApart,     ///< the piece's and the pivot's slit ends do not meet
  BadSlit,           ///< slit too narrow, mouth off the contour, notch not cut, bad partner
  OutsideMesh,       ///< material outside the closed mesh
  MeshError,         ///< mesh named but unreadable
};
const char* kind_name(Kind kind);

struct Failure {
  Kind kind = Kind::Format;
  std::vector<int> pieces;  ///< ids involved (first the piece at fault, e.g. the moving one)
  std::string message;      ///< one line, names the pieces and the reason
};

struct Options {
  double penetration_tol = 0.02;  ///< mm of interior overlap tolerated between boards
  double contact_tol = 0.05;      ///< mm: a piece touches its pivot if closer (+ |clearance|)
  double joint_tol = 0.01;        ///< mm tolerated below min_connection
  double slit_end_tol = 0.1;      ///< mm between the two slit ends of a joint
  double mouth_tol = 0.01;        ///< mm between a slit's mouth and the contour
  double mesh_tol = 0.1;          ///< mm: a sample this close to the surface counts as inside
  double inward_offset = 0.05;    ///< mm contour samples are moved into the material
  double sample_spacing = 2.5;    ///< mm between interior samples (grown to respect the cap)
  std::size_t max_samples_per_piece = 2000;
  bool check_mesh = true;         ///< false: skip check 5 even if a mesh is found
  unsigned threads = 0;           ///< 0: hardware concurrency (at most 8)
};

struct Result {
  bool ok = false;
  std::vector<std::string> failures;  ///< one line per failure: "[kind] message"
  std::vector<Failure> details;       ///< the same, structured
  std::vector<std::string> notes;     ///< skipped checks, warnings (not failures)
  std::size_t pieces = 0;
  std::size_t pairs_total = 0;         ///< (moving, earlier) pairs considered
  std::size_t collisions_checked = 0;  ///< pairs that survived bounding-box culling
  std::size_t lines_evaluated = 0;     ///< sample lines of the collision and joint tests
  std::size_t joints_checked = 0;
  std::size_t samples_tested = 0;      ///< mesh-inclusion samples
  std::size_t samples_outside = 0;
  bool mesh_checked = false;
  std::string mesh_path;  ///< the mesh actually read, if any
  double seconds = 0;

  bool has(Kind kind) const;
  /// A failure of this kind naming piece `a` (and `b`, if nonzero).
  bool has(Kind kind, int a, int b = 0) const;
  std::size_t count(Kind kind) const;
};

/// Reads and checks a design file. `mesh_path_or_empty` overrides source.mesh; if empty,
/// source.mesh is tried as given, then relative to the design file's directory.
Result check_design_file(const std::string& design_path, const std::string& mesh_path_or_empty,
                         const Options& options = Options{});
/// Checks a parsed design. Relative source.mesh paths are tried relative to the working directory.
Result check_design_json(const nlohmann::json& design, const std::string& mesh_path_or_empty,
                         const Options& options = Options{});

/// A human-readable report (summary, failures, notes).
std::string report(const Result& result, std::size_t max_failures = 100);

}  // namespace assembly_check
