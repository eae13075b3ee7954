#pragma once
/// \file design.hpp
/// The planner's result: a constructible set of pieces (boards) with slits and an assembly order.
/// Format "crdbrd.design" version 1, documented in docs/design-format.md.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "crdbrd/planner/geometry.hpp"
#include "crdbrd/planner/polygon.hpp"

namespace crdbrd {

/// A half-slit cut into a piece where it meets its partner: a rectangle of `width` mm from `mouth`
/// (on or outside the piece's contour: where clipping removed material there, the notch opens
/// further towards `end`) to `end` (inside the material), in the piece's (s,t) coordinates.
struct Slit {
  int partner = 0;
  Vec2 mouth, end;
  double width_mm = 0;
};

struct Piece {
  int id = 0;                ///< 1-based, unique
  int step = 0;              ///< assembly step, 1-based; pieces are assembled in increasing step
  std::optional<int> pivot;  ///< id of the piece it slides onto; empty for the first piece
  PlaneFrame frame;          ///< origin, u, v, normal; 3D point = origin + s*u + t*v
  std::optional<Vec2> direction;  ///< unit insertion direction in (s,t); empty for the first piece
  Ring outline;              ///< the cut contour, slits included, counter-clockwise
  std::vector<Ring> holes;   ///< clockwise
  std::vector<Slit> slits;
  int plane_index = -1;      ///< index of the sampled plane it came from
  double area_mm2 = 0;       ///< material area as cut
  double candidate_area_mm2 = 0;  ///< area of the slice component before clipping
};

struct DesignSource {
  std::string mesh;                 ///< file name as given
  std::size_t triangles = 0;
  std::array<double, 16> transform{};  ///< row-major 4x4, mesh file -> design coordinates (mm)
};

struct Design {
  double thickness_mm = 3.0;
  double clearance_mm = 0.0;
  double min_connection_mm = 0.0;  ///< minimal joint overlap the planner enforced
  double gather_mm = 0.0;          ///< §4.4 gathering distance used (pieces may leave the mesh by this much)
  DesignSource source;
  std::vector<Piece> pieces;  ///< in step order
  /// Every plane planned (after twin removal), in plan order: `crdbrd plan --grid 0 --planes-file`
  /// of them (write_planes_file) with the same thickness, clearance, min-connection and
  /// --first-plane reproduces the pieces. Pieces' plane_index points into it.
  std::vector<Plane> planes;
  int first_plane = -1;       ///< index into planes of the forced first plane, -1 = none
  // Summary figures (informational, written under "stats").
  double candidate_area_mm2 = 0;  ///< area of all candidate slice components
  double inserted_area_mm2 = 0;   ///< area of the pieces as cut (slits excluded)
  std::string options_summary;    ///< the plan options, as the CLI would take them
};

/// Writes the design as JSON to `path` atomically (temp file + rename). Throws Error(write_failed).
void write_design(const Design& design, const std::string& path);
/// Serialises to a JSON string (what write_design writes).
std::string design_to_json(const Design& design);
/// Reads a design file; throws Error(file_unreadable / bad_design) naming the file and the field.
Design read_design(const std::string& path);
Design design_from_json(const std::string& text, const std::string& name_for_errors);

}  // namespace crdbrd
