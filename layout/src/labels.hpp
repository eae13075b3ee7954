#pragma once
/// \file labels.hpp
/// Private to crdbrd::layout: placing a tile's score labels inside its material.
#include <string>
#include <vector>

#include "crdbrd/layout/tile.hpp"
#include "crdbrd/planner/design.hpp"

namespace crdbrd::layout::detail {

/// Clearance kept between a label's strokes and any edge of the material or slit, mm.
double label_margin_mm(double cap_height_mm);

/// What a tile says.
struct LabelTexts {
  std::string main;         ///< large, near the widest interior point (the piece id)
  std::string sub;          ///< smaller, centred under `main` (the assembly step); may be empty
  bool partner_labels = true;  ///< the partner's id next to each slit
};

/// Fills tile.labels and tile.labels_left_out. tile.material must be set (flares applied); the
/// slits are the piece's, in tile coordinates. Labels lie inside the material minus the slit
/// rectangles, with label_margin_mm() to spare, and never overlap each other.
void place_labels(Tile& tile, const std::vector<Slit>& slits, const LabelTexts& texts,
                  const TileOptions& options);

}  // namespace crdbrd::layout::detail
