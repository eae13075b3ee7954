#pragma once
/// \file sheet.hpp
/// Sheet sizes: "WxH" in mm (or with an "in" suffix), or a preset name; stock lists of them
/// with counts, and remnants (offcut outlines from an SVG or DXF file).
#include <string>
#include <vector>

#include "crdbrd/layout/nest.hpp"

namespace crdbrd::layout {

struct SheetSize {
  std::string name;  ///< the preset's name or the text given
  double width_mm = 0, height_mm = 0;
};

/// "600x400", "600x400mm", "12x24in", "A4", "a3", "letter", ... Throws Error(usage) naming the
/// text and listing the presets when it is neither.
SheetSize parse_sheet_size(const std::string& text);
/// The presets, for --help and error messages.
const std::vector<SheetSize>& sheet_presets();

/// A stock list (--sheets): comma-separated entries, each a size as parse_sheet_size takes it
/// with an optional "*COUNT" (no count: as many as needed, NestBin::kUnlimited), or the path of
/// a remnant, an SVG or DXF file (read_remnant: one sheet, no count), e.g.
/// "600x400*2,A4*10,offcut.svg". Bins are named by the size as given ("600x400", "A4") or the
/// remnant's file name, in the order given. Throws Error(usage) naming the entry, what is wrong
/// and the fix; read_remnant's errors for a remnant file.
std::vector<NestBin> parse_stock(const std::string& text);

/// Rotations for the nester: "4" (steps over 360), "0,90,180" (a list, degrees), "free".
/// Grain lock keeps the grain direction: only 0 and 180 are allowed.
std::vector<double> parse_rotations(const std::string& text, bool grain_lock);

}  // namespace crdbrd::layout
