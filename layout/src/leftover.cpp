/// \file leftover.cpp
/// leftover-N.svg: the board left of a sheet after a job, as a remnant file for `--sheets`.
///
/// The free board is a boolean on the planner's Clipper grid (polygon.hpp, 1e-4 mm): the sheet's
/// rectangle minus the union of the keep-out regions (each an outer ring minus its holes) and of
/// the parts' cut-outer rings (a part leaves the sheet whole, so what lies inside its outline is
/// gone with it, including smaller parts cut from its holes). The file draws the largest free
/// piece as read_remnant reads a drawing of an offcut: its outer ring the board's edge, its holes
/// the outlines directly inside it. It keeps the sheet's page and frame, so for a piece whose
/// outline is the sheet's rectangle the remnant's frame is the sheet's.
#include "leftover.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace crdbrd::layout::detail {
namespace {

Ring counter_clockwise(Ring ring, bool ccw = true) {
  if ((signed_area(ring) > 0) != ccw) std::reverse(ring.begin(), ring.end());
  return ring;
}

/// A length in mm for the SVG: fixed point, at most 3 decimals, no trailing zeros, no "-0".
std::string mm(double v) {
  const double rounded = std::round(v * 1000) / 1000;
  if (!std::isfinite(rounded) || rounded == 0) return "0";
  char buffer[48];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, rounded, std::chars_format::fixed, 3);
  std::string text(buffer, result.ptr);
  const auto dot = text.find('.');
  if (dot != std::string::npos) {
    const auto last = text.find_last_not_of('0');
    text.erase(last == dot ? dot : last + 1);
  }
  return text;
}

/// Text for XML character data: markup characters escaped, control characters dropped.
std::string xml_text(const std::string& s) {
  std::string out;
  for (const char c : s) {
    if (c == '<') out += "&lt;";
    else if (c == '>') out += "&gt;";
    else if (c == '&') out += "&amp;";
    else if (static_cast<unsigned char>(c) >= 0x20 || c == '\n' || c == '\t') out += c;
  }
  return out;
}

/// One closed ring as path data in SVG's frame (y down from the top of a sheet `height` high).
std::string path_data(const Ring& ring, double height) {
  std::string d;
  for (std::size_t i = 0; i < ring.size(); ++i) {
    d += i == 0 ? "M" : " L";
    d += mm(ring[i].x);
    d += ' ';
    d += mm(height - ring[i].y);
  }
  d += " Z";
  return d;
}

std::string area_text(double mm2) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.0f", mm2);
  return buffer;
}

}  // namespace

Region leftover_region(const Layout& layout, int sheet) {
  if (sheet < 0 || sheet >= static_cast<int>(layout.sheets.size()))
    throw std::out_of_range("leftover_region: no sheet " + std::to_string(sheet));
  const Sheet& s = layout.sheets[static_cast<std::size_t>(sheet)];
  const Region board = region_from_rings({{{0, 0}, {s.width_mm, 0}, {s.width_mm, s.height_mm}, {0, s.height_mm}}});

  std::vector<Region> used;
  // A keep-out region is its outer ring less its holes: non-zero winding with the holes reversed.
  for (const PolygonWithHoles& k : s.keep_out) {
    std::vector<Ring> rings{counter_clockwise(k.outer)};
    for (const Ring& h : k.holes) rings.push_back(counter_clockwise(h, false));
    used.push_back(region_from_rings(rings, false));
  }
  std::vector<Ring> parts;
  for (const SheetPath& p : s.paths)
    if (p.operation == Operation::cut_outer && p.line.closed && p.line.points.size() >= 3)
      parts.push_back(counter_clockwise(p.line.points));
  Region cut = region_from_rings(parts, false);
  // The cut removes half the kerf beyond the (kerf-compensated) path.
  if (layout.options.tile.kerf_mm > 0) cut = offset(cut, layout.options.tile.kerf_mm / 2);
  used.push_back(std::move(cut));

  Region free = difference(board, unite_all(used));
  std::stable_sort(free.begin(), free.end(),
                   [](const PolygonWithHoles& a, const PolygonWithHoles& b) { return area(a) > area(b); });
  return free;
}

std::string leftover_file(int sheet) { return "leftover-" + std::to_string(sheet + 1) + ".svg"; }

std::string leftover_svg(const Layout& layout, int sheet) {
  const Region free = leftover_region(layout, sheet);
  const Sheet& s = layout.sheets[static_cast<std::size_t>(sheet)];
  const double h = s.height_mm;
  const std::string n = std::to_string(sheet + 1);
  const std::string w_text = mm(s.width_mm), h_text = mm(h);

  std::string out;
  out += "<?xml version=\"1.0\" encoding=\"UTF-8\" standalone=\"no\"?>\n";
  out += "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\"" + w_text + "mm\" height=\"" +
         h_text + "mm\" viewBox=\"0 0 " + w_text + ' ' + h_text + "\">\n";
  out += "<title>" +
         xml_text((layout.design_name.empty() ? std::string("crdbrd") : layout.design_name) +
                  " - what is left of sheet " + n + " (" + s.stock_name +
                  "): a remnant for crdbrd layout --sheets, not for cutting") +
         "</title>\n";
  out += "<desc>" +
         xml_text("Not a cut file: the board left of sheet " + n + " after this job, for --sheets " +
                  "(e.g. --sheets JOB/" + leftover_file(sheet) + ",A4*10). The black outline is the " +
                  "board's edge; the grey outlines inside it are regions already cut out or not there " +
                  "(this job's parts, and the sheet's earlier keep-out regions when it was a " +
                  "remnant). Units: mm (1 user unit = 1 mm); SVG's frame: origin at the top-left " +
                  "corner of the sheet, y downwards; a point (x, y) of the job's sheet frame " +
                  "(layout.json: origin bottom-left, y up) is at (x, " + h_text + " - y) here.") +
         "</desc>\n";
  if (free.empty()) {
    out += "<!-- Nothing is left of this sheet: there is no board to draw. -->\n";
  } else if (free.size() > 1) {
    // No "--" inside an XML comment: the option's name stays in the title and the description.
    std::string sizes;
    for (std::size_t i = 0; i < free.size(); ++i) sizes += (i ? ", " : "") + area_text(area(free[i]));
    out += "<!-- The board left is in " + std::to_string(free.size()) + " pieces (" + sizes +
           " mm2): this file holds the largest only; the smaller ones are left out. -->\n";
  }
  out += "<g id=\"leftover\" fill=\"none\" stroke-width=\"0.1\" stroke-linejoin=\"round\">\n";
  if (!free.empty()) {
    const PolygonWithHoles& piece = free.front();
    out += "<path id=\"board\" stroke=\"#000000\" d=\"" + path_data(piece.outer, h) + "\"/>\n";
    out += "<g id=\"used\" stroke=\"#808080\" fill=\"#d9d9d9\">\n";
    for (const Ring& hole : piece.holes) out += "<path d=\"" + path_data(hole, h) + "\"/>\n";
    out += "</g>\n";
  }
  out += "</g>\n</svg>\n";
  return out;
}

}  // namespace crdbrd::layout::detail
