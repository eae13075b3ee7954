#pragma once
/// \file program.hpp
/// A sheet's toolpath made into one machine's moves, in machine coordinates (mm). The G-code and
/// HPGL writers and the time estimate all read this one stream, so they cannot disagree.
#include <string>
#include <vector>

#include "crdbrd/device/profile.hpp"
#include "crdbrd/device/toolpath.hpp"

namespace crdbrd::device {

struct Move {
  bool cut = false;  ///< false: travel with the beam off / the pen up
  Vec2 to;           ///< machine mm
  layout::Operation operation = layout::Operation::cut_outer;  ///< of a cut
  int stroke = -1;   ///< index into the sheet toolpath's strokes (cuts only)
};

struct ProgramOptions {
  /// Where the sheet lies on the bed: its corner nearest the machine's origin corner is this far
  /// (mm) from that corner, along the bed's edges.
  Vec2 sheet_offset_mm{0, 0};
  ToolpathOptions toolpath;
  std::string title;  ///< written into the program's header comment (sanitized)
};

struct MachineProgram {
  MachineProfile profile;
  std::vector<Move> moves;  ///< from the machine's origin; ends with a travel back to it
  SheetToolpath toolpath;   ///< the order (sheet mm) the moves were made from
  std::string title;
  Vec2 min_mm, max_mm;      ///< machine coordinates reached
  double cut_mm = 0, travel_mm = 0;  ///< passes, overcut and swivels included
  double estimated_s = 0;   ///< see estimate_seconds()
  std::vector<std::string> warnings;  ///< for the operator: runs, but check this
};

/// Orders the sheet's paths, applies passes, overcut and blade offset (plotters), maps sheet mm
/// to machine mm, and checks the result: Error(program_refused) when a move leaves the bed or an
/// operation's power is above the profile's cap; a sheet with nothing to cut is refused too.
MachineProgram build_program(const layout::Sheet& sheet, const MachineProfile& profile,
                             const ProgramOptions& options = {});

/// Run time in seconds. With the profile's acceleration: GRBL's planner model (junction speed
/// from the junction deviation, a trapezoid per move, look-ahead over the whole program); without
/// it: each move at its full speed. Plotters add the pen up/down time per stroke.
double estimate_seconds(const MachineProgram& program);

/// The rest of `program` from the start of toolpath stroke `stroke` (a contour): a travel to its
/// first point with the beam off / the pen up, then every move from there on, as a program of its
/// own (the writers add the preamble). What `crdbrd cut --resume` runs.
MachineProgram resume_from(const MachineProgram& program, int stroke);

/// The drag-knife path for a tool-down polyline (mm): the shaft runs `offset` ahead of the tip
/// along each segment; corners turning more than `threshold_deg` get an arc around the corner
/// (the blade swivels in place); `heading` is the blade's direction before the polyline (updated).
std::vector<Vec2> blade_offset_path(const std::vector<Vec2>& tip_path, double offset_mm, double threshold_deg,
                                    Vec2& heading);

/// `points` of a closed contour (first == last) run on past the start by `overcut_mm`.
std::vector<Vec2> with_overcut(const std::vector<Vec2>& points, double overcut_mm);

}  // namespace crdbrd::device
