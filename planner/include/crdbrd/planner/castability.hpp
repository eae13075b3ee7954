#pragma once
/// \file castability.hpp
/// §4.3 castability: can a clipped board slide along d into place?
#include <vector>

#include "crdbrd/planner/bsp_tree.hpp"
#include "crdbrd/planner/polygon.hpp"

namespace crdbrd {

/// The paper's test: walking each ring of `part`, the consecutive vertices that lie on clip lines
/// form the clipping path; along it the signed distance d x c_k must be monotone. Returns false
/// when some run folds back (a part hooked behind a blocking board).
bool clip_path_monotone(const Region& part, const std::vector<ClipLine>& lines, Vec2 d,
                        double tolerance_mm = 1e-3);

/// The sweep test: area (mm²) of `part`, shrunk by `tolerance_mm`, inside `shadows` (the union of
/// the earlier boards' sweep shadows along d). Zero means the board slides in freely.
double sweep_overlap_mm2(const Region& part, const Region& shadows, double tolerance_mm = 5e-3);

}  // namespace crdbrd
