/// \file nesting_check.cpp
/// The independent nesting check on Boost.Geometry (see nesting_check.hpp). Nothing here shares
/// code with the nester: transforms, containment, overlap areas and distances are recomputed.
#include "nesting_check.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <sstream>

#include <boost/geometry.hpp>
#include <boost/geometry/geometries/box.hpp>
#include <boost/geometry/geometries/linestring.hpp>
#include <boost/geometry/geometries/multi_polygon.hpp>
#include <boost/geometry/geometries/point_xy.hpp>
#include <boost/geometry/geometries/polygon.hpp>

namespace crdbrd::nesting {

namespace {

namespace bg = boost::geometry;
using BPoint = bg::model::d2::point_xy<double>;
using BPoly = bg::model::polygon<BPoint, /*clockwise=*/false, /*closed=*/true>;
using BMulti = bg::model::multi_polygon<BPoly>;
using BLine = bg::model::linestring<BPoint>;
using BBox = bg::model::box<BPoint>;

std::string fmt(const char* f, double a) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, a);
  return buf;
}

/// cos and sin of an angle in degrees, exact at multiples of 90.
std::pair<double, double> cos_sin_deg(double deg) {
  double r = std::fmod(deg, 360.0);
  if (r < 0) r += 360.0;
  if (r == 0) return {1, 0};
  if (r == 90) return {0, 1};
  if (r == 180) return {-1, 0};
  if (r == 270) return {0, -1};
  const double rad = deg * 3.14159265358979323846 / 180.0;
  return {std::cos(rad), std::sin(rad)};
}

BLine closed_line(const Ring& ring) {
  BLine line;
  for (const Vec2& p : ring) line.push_back(BPoint(p.x, p.y));
  if (!ring.empty()) line.push_back(BPoint(ring.front().x, ring.front().y));
  return line;
}

BPoly to_boost(const PolygonWithHoles& shape) {
  BPoly poly;
  for (const Vec2& p : shape.outer) poly.outer().push_back(BPoint(p.x, p.y));
  for (const Ring& h : shape.holes) {
    poly.inners().emplace_back();
    for (const Vec2& p : h) poly.inners().back().push_back(BPoint(p.x, p.y));
  }
  bg::correct(poly);  // closes the rings and orients them (outer ccw, holes cw) whatever the input
  return poly;
}

double perimeter(const PolygonWithHoles& shape) {
  double sum = 0;
  auto ring_len = [](const Ring& r) {
    double l = 0;
    for (std::size_t i = 0; i < r.size(); ++i) {
      const Vec2 a = r[i], b = r[(i + 1) % r.size()];
      l += std::hypot(b.x - a.x, b.y - a.y);
    }
    return l;
  };
  sum += ring_len(shape.outer);
  for (const Ring& h : shape.holes) sum += ring_len(h);
  return sum;
}

/// A polygon prepared for the tests: Boost polygon, its rings as closed lines, box and perimeter.
struct Shape {
  BPoly poly;
  std::vector<BLine> rings;  ///< outer ring then holes, as closed linestrings
  BBox box;
  double perimeter = 0;
};

Shape make_shape(const PolygonWithHoles& p) {
  Shape s;
  s.poly = to_boost(p);
  s.rings.push_back(closed_line(p.outer));
  for (const Ring& h : p.holes) s.rings.push_back(closed_line(h));
  s.box = bg::return_envelope<BBox>(s.poly);
  s.perimeter = perimeter(p);
  return s;
}

struct Part : Shape {
  int placement = 0;  ///< index into the placements
  int item = 0;
  int sheet = 0;
};

/// A keep-out region of one sheet (CheckSpec::sheets): Shape's rings, box and perimeter, and its
/// outer ring and holes as separate polygons (the region = outer minus the holes).
struct KeepOut : Shape {
  int sheet = 0;
  int index = 0;  ///< into that sheet's keep_out
  BPoly outer;
  std::vector<BPoly> holes;
};

double overlap_area(const BPoly& a, const BPoly& b) {
  BMulti common;
  bg::intersection(a, b, common);
  return bg::area(common);
}

bool boxes_within(const BBox& a, const BBox& b, double reach) {
  return !(b.min_corner().x() > a.max_corner().x() + reach || a.min_corner().x() > b.max_corner().x() + reach ||
           b.min_corner().y() > a.max_corner().y() + reach || a.min_corner().y() > b.max_corner().y() + reach);
}

/// The smallest distance between the boundaries of two shapes (outer rings and holes).
double boundary_distance(const Shape& a, const Shape& b) {
  double d = std::numeric_limits<double>::infinity();
  for (const BLine& ra : a.rings)
    for (const BLine& rb : b.rings) d = std::min(d, static_cast<double>(bg::distance(ra, rb)));
  return d;
}

std::string part_name(const Part& p) {
  return "item " + std::to_string(p.item) + " (placement " + std::to_string(p.placement) + ", sheet " +
         std::to_string(p.sheet) + ")";
}

}  // namespace

PolygonWithHoles transformed(const PolygonWithHoles& shape, double rotation_deg, Vec2 t) {
  const auto [c, s] = cos_sin_deg(rotation_deg);
  auto move = [&, c = c, s = s](const Ring& ring) {
    Ring out;
    out.reserve(ring.size());
    for (const Vec2& p : ring) out.push_back({c * p.x - s * p.y + t.x, s * p.x + c * p.y + t.y});
    return out;
  };
  PolygonWithHoles out;
  out.outer = move(shape.outer);
  for (const Ring& h : shape.holes) out.holes.push_back(move(h));
  return out;
}

CheckReport check_nesting(const std::vector<PolygonWithHoles>& shapes,
                          const std::vector<CheckPlacement>& placements, const CheckSpec& spec) {
  CheckReport report;
  auto& v = report.violations;
  const double tol = spec.tolerance_mm;
  const bool per_sheet = !spec.sheets.empty();
  const bool strip = !per_sheet && spec.sheet_width_mm <= 0;
  const int n = static_cast<int>(shapes.size());
  const int sheet_count = static_cast<int>(spec.sheets.size());

  // The input shapes themselves: a nester cannot be judged on an invalid polygon.
  std::vector<bool> shape_ok(shapes.size(), true);
  for (int i = 0; i < n; ++i) {
    std::string why;
    if (shapes[i].outer.size() < 3 || !bg::is_valid(to_boost(shapes[i]), why)) {
      shape_ok[i] = false;
      v.push_back("item " + std::to_string(i) + ": input shape is not a valid polygon (" +
                  (why.empty() ? "fewer than 3 vertices" : why) + ")");
    }
  }

  // Every item exactly once.
  std::vector<int> count(shapes.size(), 0);
  std::vector<Part> parts;
  for (int k = 0; k < static_cast<int>(placements.size()); ++k) {
    const CheckPlacement& pl = placements[k];
    if (pl.item < 0 || pl.item >= n) {
      v.push_back("placement " + std::to_string(k) + ": unknown item " + std::to_string(pl.item));
      continue;
    }
    if (++count[pl.item] == 2) v.push_back("item " + std::to_string(pl.item) + " is placed more than once");
    if (pl.sheet < 0 || (strip && pl.sheet != 0) || (per_sheet && pl.sheet >= sheet_count)) {
      v.push_back("item " + std::to_string(pl.item) + ": invalid sheet index " + std::to_string(pl.sheet) +
                  (per_sheet ? " (" + std::to_string(sheet_count) + " sheet(s) given)" : std::string()));
      continue;
    }
    if (!std::isfinite(pl.rotation_deg) || !std::isfinite(pl.translation_mm.x) ||
        !std::isfinite(pl.translation_mm.y)) {
      v.push_back("item " + std::to_string(pl.item) + ": placement is not finite");
      continue;
    }
    Part part;
    static_cast<Shape&>(part) = make_shape(transformed(shapes[pl.item], pl.rotation_deg, pl.translation_mm));
    part.placement = k;
    part.item = pl.item;
    part.sheet = pl.sheet;
    report.sheets_used = std::max(report.sheets_used, pl.sheet + 1);
    report.max_x_mm = parts.empty() ? part.box.max_corner().x()
                                    : std::max(report.max_x_mm, part.box.max_corner().x());
    if (count[pl.item] == 1) report.placed_area_mm2 += bg::area(part.poly);
    parts.push_back(std::move(part));
  }
  for (int i = 0; i < n; ++i)
    if (count[i] == 0) v.push_back("item " + std::to_string(i) + " is not placed");

  // Inside the sheet, margin from the edges. The sheet is convex, so the vertices of the outer
  // ring decide.
  const double m = spec.margin_mm;
  const double strip_x_max = strip ? (spec.strip_length_mm >= 0 ? spec.strip_length_mm - m
                                                                : std::numeric_limits<double>::infinity())
                                   : spec.sheet_width_mm - m;
  for (const Part& p : parts) {
    const double x_max = per_sheet ? spec.sheets[std::size_t(p.sheet)].width_mm - m : strip_x_max;
    const double y_max = (per_sheet ? spec.sheets[std::size_t(p.sheet)].height_mm : spec.sheet_height_mm) - m;
    const BBox& b = p.box;
    const double out = std::max({m - b.min_corner().x(), m - b.min_corner().y(), b.max_corner().x() - x_max,
                                 b.max_corner().y() - y_max});
    if (out > tol)
      v.push_back(part_name(p) + " is outside the " + (strip ? "strip" : "sheet") + " (margin " +
                  fmt("%g", m) + " mm) by " + fmt("%.4g", out) + " mm");
  }

  // Keep-out regions (remnants): no part over one, margin from its boundary as from an edge.
  std::vector<std::vector<KeepOut>> keep_out(spec.sheets.size());
  for (int k = 0; k < sheet_count; ++k)
    for (int j = 0; j < static_cast<int>(spec.sheets[std::size_t(k)].keep_out.size()); ++j) {
      const PolygonWithHoles& region = spec.sheets[std::size_t(k)].keep_out[std::size_t(j)];
      const std::string name = "keep-out region " + std::to_string(j) + " of sheet " + std::to_string(k);
      // The region is its outer ring minus its holes, each ring a simple polygon, the holes
      // inside the outer ring and apart from each other. A hole may touch the outer ring along an
      // edge (the outside of a remnant's outline that reaches the rectangle's edge), which
      // Boost.Geometry's polygon would not accept: the rings are tested one by one instead.
      KeepOut ko;
      static_cast<Shape&>(ko) = make_shape(region);
      ko.sheet = k;
      ko.index = j;
      std::string why;
      for (std::size_t r = 0; r <= region.holes.size() && why.empty(); ++r) {
        const Ring& ring = r == 0 ? region.outer : region.holes[r - 1];
        BPoly poly = to_boost({ring, {}});
        std::string ring_why;
        if (ring.size() < 3) why = "a ring of fewer than 3 vertices";
        else if (!bg::is_valid(poly, ring_why))
          why = (r == 0 ? "outer ring: " : "hole " + std::to_string(r - 1) + ": ") + ring_why;
        if (r == 0) ko.outer = std::move(poly);
        else ko.holes.push_back(std::move(poly));
      }
      const double slack = spec.area_tolerance_mm2 + tol * ko.perimeter;
      try {
        for (std::size_t a = 0; a < ko.holes.size() && why.empty(); ++a) {
          if (bg::area(ko.holes[a]) - overlap_area(ko.holes[a], ko.outer) > slack)
            why = "hole " + std::to_string(a) + " is not inside the outer ring";
          for (std::size_t b = a + 1; b < ko.holes.size() && why.empty(); ++b)
            if (overlap_area(ko.holes[a], ko.holes[b]) > slack)
              why = "holes " + std::to_string(a) + " and " + std::to_string(b) + " overlap";
        }
      } catch (const std::exception& e) {
        why = e.what();
      }
      if (!why.empty()) {
        v.push_back(name + " is not a valid polygon (" + why + ")");
        continue;
      }
      keep_out[std::size_t(k)].push_back(std::move(ko));
    }
  for (const Part& p : parts) {
    if (!per_sheet) break;
    for (const KeepOut& ko : keep_out[std::size_t(p.sheet)]) {
      if (!boxes_within(p.box, ko.box, std::max(0.0, m))) continue;
      ++report.keep_out_checked;
      const std::string names =
          part_name(p) + " and keep-out region " + std::to_string(ko.index) + " of sheet " + std::to_string(ko.sheet);
      double overlap = 0;
      try {
        overlap = overlap_area(p.poly, ko.outer);
        for (const BPoly& h : ko.holes) overlap -= overlap_area(p.poly, h);
      } catch (const std::exception& e) {
        v.push_back(names + ": overlap could not be computed (" + e.what() + ")");
        continue;
      }
      if (overlap > spec.area_tolerance_mm2 + tol * std::min(p.perimeter, ko.perimeter)) {
        v.push_back(names + " overlap by " + fmt("%.6g", overlap) + " mm2");
        continue;
      }
      if (m <= tol) continue;
      const double d = boundary_distance(p, ko);
      if (d < m - tol)
        v.push_back(names + " are " + fmt("%.4g", d) + " mm apart, less than the margin " + fmt("%g", m) + " mm");
    }
  }

  // Pairs on the same sheet: overlap and spacing. Bounding boxes grown by the spacing filter.
  const double reach = std::max(0.0, spec.spacing_mm);
  std::vector<int> order(parts.size());
  for (std::size_t i = 0; i < parts.size(); ++i) order[i] = static_cast<int>(i);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return parts[a].sheet != parts[b].sheet ? parts[a].sheet < parts[b].sheet
                                            : parts[a].box.min_corner().x() < parts[b].box.min_corner().x();
  });
  for (std::size_t ia = 0; ia < order.size(); ++ia) {
    const Part& a = parts[order[ia]];
    for (std::size_t ib = ia + 1; ib < order.size(); ++ib) {
      const Part& b = parts[order[ib]];
      if (b.sheet != a.sheet) break;
      if (b.box.min_corner().x() > a.box.max_corner().x() + reach) break;  // sorted by min x
      if (!boxes_within(a.box, b.box, reach)) continue;
      ++report.pairs_checked;
      const std::string names = part_name(a) + " and " + part_name(b);
      double overlap = 0;
      try {
        overlap = overlap_area(a.poly, b.poly);
      } catch (const std::exception& e) {
        v.push_back(names + ": overlap could not be computed (" + e.what() + ")");
        continue;
      }
      const double allowed = spec.area_tolerance_mm2 + tol * std::min(a.perimeter, b.perimeter);
      if (overlap > allowed) {
        v.push_back(names + " overlap by " + fmt("%.6g", overlap) + " mm2");
        continue;
      }
      if (spec.spacing_mm <= tol) continue;
      // Interiors are disjoint here, so the distance between the two parts is the distance
      // between their boundaries: outer rings, and a hole's ring when one sits in the other's hole.
      const double d = boundary_distance(a, b);
      if (d < spec.spacing_mm - tol)
        v.push_back(names + " are " + fmt("%.4g", d) + " mm apart, less than the spacing " +
                    fmt("%g", spec.spacing_mm) + " mm");
    }
  }
  return report;
}

std::string describe(const CheckReport& report, std::size_t max_lines) {
  if (report.ok()) return "ok";
  std::ostringstream s;
  s << report.violations.size() << " violation(s):";
  for (std::size_t i = 0; i < report.violations.size() && i < max_lines; ++i) s << "\n  " << report.violations[i];
  if (report.violations.size() > max_lines) s << "\n  ...";
  return s.str();
}

}  // namespace crdbrd::nesting
