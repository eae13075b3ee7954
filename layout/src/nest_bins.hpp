#pragma once
/// \file nest_bins.hpp
/// Sheet packing by overlap minimisation (nest_bins.cpp), used by nest_stock (nest_stock.cpp):
///  - pack_onto: every part onto a given set of sheets. The parts of a start layout stay where
///    they are on the sheets that are kept (each sheet kept is matched with the fullest sheet of
///    its kind in the start); the others are inserted one by one, largest first, at their
///    position of least overlap, over all the sheets; then the separation (nest_separate.hpp)
///    drives the overlap to zero. A failed separation is kept in a pool of infeasible layouts and
///    the search goes on from one of them, disrupted (two large parts trade places, across
///    sheets too), until the budget is spent.
///  - compact: the parts of one sheet pushed toward its bottom-left corner, along x or along y,
///    whichever leaves the larger free rectangle (the offcut): that side of the sheet is cut away
///    slice by slice and the parts separated again each time.
#include <vector>

#include "nest_internal.hpp"

namespace crdbrd::layout::nest_detail {

/// Parts on sheets: per sheet its stock kind, per item (by index) where it lies (sheet frame).
struct Packing {
  std::vector<int> kinds;
  std::vector<Placed> placed;  // placed[i].item == i
  double stock_area(const Nester& nester) const {
    double a = 0;
    for (int k : kinds) a += nester.kinds()[std::size_t(k)].board_area;
    return a;
  }
};

/// A budget: moves (evaluations) and a deadline; `used` counts the moves spent.
struct Budget {
  long limit = 0;
  Clock::time_point until;
  long used = 0;
  bool spent() const { return used >= limit || Clock::now() > until; }
};

/// Packs every item onto sheets of `kinds` (see the top). home (optional, per item): the index
/// of the sheet the item must stay on. True with `out` on success.
bool pack_onto(Nester& nester, const std::vector<int>& kinds, const Packing& from, const std::vector<int>* home,
               Budget& budget, std::uint64_t seed, int threads, Packing& out);

/// Packs every item onto `sheets` sheets of kind `kind` (no keep-out regions; the start all on
/// that kind): the start's sheets edge to edge, fullest first, as one strip with walls (the
/// kind's barrier) where the first `sheets` sheets meet; the strip is shortened slice by slice
/// anywhere along it, so every sheet is compressed, until it ends with the last sheet. Checked
/// exactly as sheets before it is returned.
bool pack_strip(Nester& nester, int kind, int sheets, const Packing& from, Budget& budget, std::uint64_t seed,
                int threads, Packing& out);

/// No two parts overlap and every part lies inside its sheet (exact, on the no-fit polygons).
bool packing_feasible(Nester& nester, const Packing& p);

/// Compacts sheet `sheet` of `p` (a sheet without keep-out regions) toward its bottom-left
/// corner; returns its offcut (grid units, sheet frame: x0, y0, x1, y1).
Rect compact(Nester& nester, Packing& p, int sheet, Budget& budget, std::uint64_t seed, int threads);

/// The free rectangle beside the parts of sheet `sheet`: beyond their right edge or above their
/// top edge, whichever is larger (grid units, sheet frame).
Rect offcut_of(const Nester& nester, const Packing& p, int sheet);

}  // namespace crdbrd::layout::nest_detail
