#pragma once
/// \file sheet.hpp
/// Sheet sizes: "WxH" in mm (or with an "in" suffix), or a preset name.
#include <string>
#include <vector>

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

/// Rotations for the nester: "4" (steps over 360), "0,90,180" (a list, degrees), "free".
/// Grain lock keeps the grain direction: only 0 and 180 are allowed.
std::vector<double> parse_rotations(const std::string& text, bool grain_lock);

}  // namespace crdbrd::layout
