#pragma once
/// \file nest_support.hpp
/// Glue between crdbrd's nester API (layout/nest.hpp), the ESICUP instances, planner designs and
/// the independent check: building NestItems, and handing a nester result to check_nesting.
/// Header-only; used by the nesting tests and bench_nesting.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "crdbrd/layout/nest.hpp"
#include "crdbrd/planner/design.hpp"
#include "esicup.hpp"
#include "nesting_check.hpp"

namespace crdbrd::nesting {

/// One NestItem per part of the instance (every item `demand` times, in order).
inline std::vector<layout::NestItem> esicup_nest_items(const EsicupInstance& inst) {
  std::vector<layout::NestItem> out;
  for (int i : inst.expanded()) {
    layout::NestItem item;
    item.shape.outer = inst.items[i].shape;
    item.rotations_deg = inst.items[i].orientations_deg;
    out.push_back(std::move(item));
  }
  return out;
}

/// One NestItem per piece of a design: its outline (slits included) and holes.
inline std::vector<layout::NestItem> design_nest_items(const Design& design,
                                                       const std::vector<double>& rotations_deg) {
  std::vector<layout::NestItem> out;
  for (const Piece& p : design.pieces) {
    layout::NestItem item;
    item.shape.outer = p.outline;
    item.shape.holes = p.holes;
    item.rotations_deg = rotations_deg;
    out.push_back(std::move(item));
  }
  return out;
}

/// The largest region of the shape simplified by tol mm (Douglas-Peucker, planner's simplify),
/// or the shape itself if nothing is left. For preparing nester input only, never for checking.
inline PolygonWithHoles simplified(const PolygonWithHoles& shape, double tol) {
  if (tol <= 0) return shape;
  const Region r = simplify(Region{shape}, tol);
  const PolygonWithHoles* best = nullptr;
  for (const auto& p : r)
    if (!best || area(p) > area(*best)) best = &p;
  return best ? *best : shape;
}

inline std::vector<PolygonWithHoles> shapes_of(const std::vector<layout::NestItem>& items) {
  std::vector<PolygonWithHoles> out;
  for (const auto& it : items) out.push_back(it.shape);
  return out;
}

inline std::vector<CheckPlacement> check_placements(const std::vector<layout::NestPlacement>& placements) {
  std::vector<CheckPlacement> out;
  for (const auto& p : placements)
    out.push_back({p.item, p.sheet, p.placement.rotation_deg, p.placement.translation_mm});
  return out;
}

/// Whether every placed item used one of its allowed rotations (empty list: {0}); violations appended.
inline void check_rotations(const std::vector<layout::NestItem>& items,
                            const std::vector<layout::NestPlacement>& placements, CheckReport& report) {
  for (const auto& p : placements) {
    if (p.item < 0 || p.item >= static_cast<int>(items.size())) continue;
    std::vector<double> allowed = items[p.item].rotations_deg;
    if (allowed.empty()) allowed = {0.0};
    bool ok = false;
    for (double a : allowed) {
      double d = std::fmod(std::abs(p.placement.rotation_deg - a), 360.0);
      if (std::min(d, 360.0 - d) < 1e-6) ok = true;
    }
    if (!ok)
      report.violations.push_back("item " + std::to_string(p.item) + " is rotated by " +
                                  std::to_string(p.placement.rotation_deg) + " deg, not an allowed rotation");
  }
}

/// Checks a strip result (strip height, claimed length, margin, spacing).
inline CheckReport check_strip(const std::vector<layout::NestItem>& items, const layout::StripNestResult& r,
                               double strip_height, const layout::NestOptions& o, double tol = 1e-3) {
  CheckSpec spec;
  spec.sheet_width_mm = 0;
  spec.sheet_height_mm = strip_height;
  spec.margin_mm = o.margin_mm;
  spec.spacing_mm = o.spacing_mm;
  spec.tolerance_mm = tol;
  spec.strip_length_mm = r.length_mm;
  CheckReport report = check_nesting(shapes_of(items), check_placements(r.placements), spec);
  check_rotations(items, r.placements, report);
  return report;
}

/// Checks a sheet result; also that sheet_count matches the sheets used.
inline CheckReport check_sheets(const std::vector<layout::NestItem>& items, const layout::SheetNestResult& r,
                                double width, double height, const layout::NestOptions& o,
                                double tol = 1e-3) {
  CheckSpec spec;
  spec.sheet_width_mm = width;
  spec.sheet_height_mm = height;
  spec.margin_mm = o.margin_mm;
  spec.spacing_mm = o.spacing_mm;
  spec.tolerance_mm = tol;
  CheckReport report = check_nesting(shapes_of(items), check_placements(r.placements), spec);
  check_rotations(items, r.placements, report);
  if (report.sheets_used != r.sheet_count)
    report.violations.push_back("sheet_count is " + std::to_string(r.sheet_count) + " but " +
                                std::to_string(report.sheets_used) + " sheet(s) are used");
  return report;
}

}  // namespace crdbrd::nesting
