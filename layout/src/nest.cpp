/// \file nest.cpp
/// The nester's public functions (nest.hpp); the method is described in nest_internal.hpp.
#include "crdbrd/layout/nest.hpp"

#include <algorithm>

#include "nest_internal.hpp"

namespace crdbrd::layout {

namespace nest_detail {

std::vector<Placed> all_placed(const Layout& layout) {
  std::vector<Placed> out;
  for (const Placed& p : layout.placed)
    if (p.sheet >= 0) out.push_back(p);
  out.insert(out.end(), layout.deferred.begin(), layout.deferred.end());
  return out;
}

std::vector<NestPlacement> to_placements(const Nester& nester, const Layout& layout) {
  std::vector<NestPlacement> out;
  for (const Placed& p : all_placed(layout)) {
    const Orient& o = nester.orient(p.orient);
    // Internal frame: item frame shifted by -center, so t = t_internal - R(center).
    const Vec2 t = Vec2{double(p.x), double(p.y)} / nester.scale() - rotate(nester.center(p.item), o.deg);
    out.push_back({p.item, p.sheet, Placement2{o.deg, t}});
  }
  std::sort(out.begin(), out.end(), [](const NestPlacement& a, const NestPlacement& b) { return a.item < b.item; });
  return out;
}

}  // namespace nest_detail

using namespace nest_detail;

PolygonWithHoles placed(const PolygonWithHoles& shape, const Placement2& placement) {
  PolygonWithHoles out;
  out.outer.reserve(shape.outer.size());
  for (Vec2 v : shape.outer) out.outer.push_back(placement.apply(v));
  for (const Ring& h : shape.holes) {
    Ring r;
    r.reserve(h.size());
    for (Vec2 v : h) r.push_back(placement.apply(v));
    out.holes.push_back(std::move(r));
  }
  return out;
}

SheetNestResult nest_sheets(const std::vector<NestItem>& items, double sheet_width_mm,
                            double sheet_height_mm, const NestOptions& options) {
  SheetNestResult result;
  if (items.empty()) return result;
  Nester nester(items, {NestBin{sheet_width_mm, sheet_height_mm, {}, NestBin::kUnlimited, ""}}, options);
  const Layout best = nester.run(result.evaluations);
  result.placements = to_placements(nester, best);
  result.sheet_count = best.score.sheets;
  return result;
}

StripNestResult nest_strip(const std::vector<NestItem>& items, double strip_height_mm,
                           const NestOptions& options) {
  StripNestResult result;
  if (items.empty()) return result;
  Nester nester(items, strip_height_mm, options);
  const Layout best = nester.run(result.evaluations);
  result.placements = to_placements(nester, best);
  double len = 0;
  for (const Placed& p : all_placed(best)) {
    const Orient& o = nester.orient(p.orient);
    len = std::max(len, double(p.x) / nester.scale() + o.maxx_mm);
  }
  result.length_mm = len + options.margin_mm;
  return result;
}

}  // namespace crdbrd::layout
