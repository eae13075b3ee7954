#pragma once
/// \file font.hpp
/// A single-stroke (Hershey) font, so labels can be scored by a laser or drawn by a plotter pen.
/// The glyphs are compiled into the program (from Debian's hershey-fonts-data at build time):
/// nothing is read at run time.
#include <cstddef>
#include <string_view>
#include <vector>

#include "crdbrd/layout/path.hpp"

namespace crdbrd::layout {

class StrokeFont {
 public:
  /// Hershey "futural" (Roman simplex): one stroke per line, printable ASCII.
  static const StrokeFont& simplex();
  /// Parses Hershey JHF text (records may wrap over several lines). Throws std::logic_error on
  /// malformed data (the font is compiled in, so that is a build problem, not a user's).
  static StrokeFont from_jhf(std::string_view jhf);

  /// The strokes of `text` with capital height `cap_height_mm`, the baseline's left end at
  /// `origin`, running along +x. Characters the font lacks are drawn as '?'.
  std::vector<Polyline> render(std::string_view text, double cap_height_mm, Vec2 origin) const;
  /// Advance width of `text` at that capital height, mm.
  double width_mm(std::string_view text, double cap_height_mm) const;
  /// Lowest and highest stroke coordinate relative to the baseline, in units of the cap height
  /// (descenders make the first negative).
  double descent() const;
  double ascent() const;

  struct Glyph {
    double left = 0, right = 0;             ///< advance bounds, font units
    std::vector<std::vector<Vec2>> strokes;  ///< font units, y up, baseline at 0
  };
  explicit StrokeFont(std::vector<Glyph> glyphs_from_space, double cap_height_units);

  /// The glyph of `c` ('?' for characters the font lacks).
  const Glyph& glyph(char c) const;
  std::size_t glyph_count() const { return glyphs_.size(); }
  /// Font units per cap height (the height of 'H').
  double cap_height_units() const { return cap_units_; }

 private:
  std::vector<Glyph> glyphs_;  ///< index 0 is ' ' (32)
  double cap_units_ = 21;
  double descent_ = 0, ascent_ = 0;
};

}  // namespace crdbrd::layout
