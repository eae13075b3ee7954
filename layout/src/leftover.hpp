#pragma once
/// \file leftover.hpp
/// Private: what is left of a sheet after a job, as a remnant file (leftover-N.svg) that
/// `--sheets` reads back (read_remnant), so a remnant used once keeps its earlier holes when it is
/// used again. Written by write_job next to sheet-N.svg.
#include <string>

#include "crdbrd/layout/layout.hpp"
#include "crdbrd/planner/polygon.hpp"

namespace crdbrd::layout::detail {

/// The board left of sheet `sheet` (0-based), sheet mm: the sheet's rectangle minus the union of
/// its keep-out regions (Sheet::keep_out) and of every part cut from it. A part is cut out whole:
/// its closed cut-outer path counts with everything inside it (its own holes and slits are not
/// usable board), grown by half the kerf (LayoutOptions::tile.kerf_mm) when one is set, since the
/// cut removes that much beyond the path. The pieces are disjoint (a piece that lies in a hole of
/// another is its own piece), largest area first; empty when nothing is left.
Region leftover_region(const Layout& layout, int sheet);

/// "leftover-N.svg", N = sheet + 1.
std::string leftover_file(int sheet);

/// The SVG of leftover-N.svg: the largest piece of leftover_region as a remnant. The page is the
/// sheet (width/height and viewBox in mm, y flipped as in sheet-N.svg: sheet (x, y) is written at
/// (x, height - y)); in one group `leftover` (not `cut-outer`, so read_remnant takes the drawn
/// outline, not the page, as the board) the piece's outer ring (the board's edge) and its holes,
/// each a closed <path>. A comment says when the board left is in several pieces (and which
/// were left out); with nothing left the group is empty (read_remnant refuses that file).
std::string leftover_svg(const Layout& layout, int sheet);

}  // namespace crdbrd::layout::detail
