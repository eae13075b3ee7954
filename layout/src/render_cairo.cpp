/// \file render_cairo.cpp
/// Cairo output: the PNG thumbnail of a sheet and the preview PDF (summary page, the sheets at
/// 1:1, one assembly step per page). Everything goes through Cairo's stream writers into strings.
#include <cairo-pdf.h>
#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "assembly_view.hpp"
#include "cairo_util.hpp"
#include "crdbrd/layout/render.hpp"
#include "crdbrd/planner/error.hpp"

namespace crdbrd::layout {
namespace {

constexpr double kPtPerMm = 72.0 / 25.4;
constexpr double kA4LandscapeW = 297 * kPtPerMm, kA4LandscapeH = 210 * kPtPerMm;

using detail::append_to_string;
using detail::check;
using detail::ContextPtr;
using detail::SurfacePtr;

void set_rgb(cairo_t* cr, detail::Rgb c) { cairo_set_source_rgb(cr, c.r, c.g, c.b); }

void stroke_colour(cairo_t* cr, Operation op) {
  const OperationColour& c = operation_colour(op);
  cairo_set_source_rgb(cr, c.r / 255.0, c.g / 255.0, c.b / 255.0);
}

const Sheet& sheet_at(const Layout& layout, int sheet, const char* what) {
  if (sheet < 0 || sheet >= static_cast<int>(layout.sheets.size()))
    throw std::out_of_range(std::string(what) + ": no sheet " + std::to_string(sheet));
  return layout.sheets[static_cast<std::size_t>(sheet)];
}

/// Draws a sheet in the current user space, which maps sheet mm with y up (the caller sets up
/// the transformation). `line_width` is in device units (so strokes stay hairlines).
void draw_sheet(cairo_t* cr, const Sheet& s, double line_width) {
  auto line_width_user = [&] {
    double w = line_width, dummy = 0;
    cairo_device_to_user_distance(cr, &w, &dummy);
    return std::fabs(w);
  };
  // Parts: cut-outer minus cut-inner, even-odd, in a light cardboard colour.
  cairo_new_path(cr);
  for (const SheetPath& p : s.paths) {
    if (p.operation == Operation::score || !p.line.closed || p.line.points.size() < 3) continue;
    const auto& pts = p.line.points;
    cairo_move_to(cr, pts[0].x, pts[0].y);
    for (std::size_t i = 1; i < pts.size(); ++i) cairo_line_to(cr, pts[i].x, pts[i].y);
    cairo_close_path(cr);
  }
  cairo_set_fill_rule(cr, CAIRO_FILL_RULE_EVEN_ODD);
  cairo_set_source_rgb(cr, 0.93, 0.87, 0.76);
  cairo_fill(cr);

  // Sheet border, inside the sheet so no half of it is clipped off.
  const double half = line_width_user() / 2;
  cairo_rectangle(cr, half, half, s.width_mm - 2 * half, s.height_mm - 2 * half);
  cairo_set_source_rgb(cr, 0.55, 0.55, 0.55);
  cairo_set_line_width(cr, line_width_user());
  cairo_stroke(cr);

  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  for (Operation op : kOperations) {
    cairo_new_path(cr);
    for (const SheetPath& p : s.paths) {
      if (p.operation != op || p.line.points.empty()) continue;
      const auto& pts = p.line.points;
      cairo_move_to(cr, pts[0].x, pts[0].y);
      for (std::size_t i = 1; i < pts.size(); ++i) cairo_line_to(cr, pts[i].x, pts[i].y);
      if (p.line.closed) cairo_close_path(cr);
    }
    stroke_colour(cr, op);
    cairo_set_line_width(cr, line_width_user());
    cairo_stroke(cr);
  }
}

std::string format(const char* fmt, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, fmt, value);
  std::string text = buffer;
  // The C locale is what a library can rely on; guard against a comma locale anyway.
  std::replace(text.begin(), text.end(), ',', '.');
  return text;
}

void text_at(cairo_t* cr, double x, double y, const std::string& text, double size,
             bool bold = false) {
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL,
                         bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size);
  cairo_move_to(cr, x, y);
  cairo_show_text(cr, text.c_str());
}

double text_width(cairo_t* cr, const std::string& text, double size, bool bold = false) {
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL,
                         bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size);
  cairo_text_extents_t e;
  cairo_text_extents(cr, text.c_str(), &e);
  return e.x_advance;
}

std::string job_name(const Layout& layout, const Design& design) {
  std::string name = !layout.design_name.empty() ? layout.design_name : design.source.mesh;
  if (name.empty()) return "crdbrd job";
  const auto slash = name.find_last_of("/\\");
  return slash == std::string::npos ? name : name.substr(slash + 1);
}

/// 1-based sheet of each piece id, from the layout's placements.
std::map<int, int> sheet_of_piece(const Layout& layout) {
  std::map<int, int> out;
  for (const PlacedTile& pt : layout.placements)
    if (pt.tile >= 0 && pt.tile < static_cast<int>(layout.tiles.size()))
      out[layout.tiles[static_cast<std::size_t>(pt.tile)].piece_id] = pt.sheet + 1;
  return out;
}

/// Bounding boxes of the closed paths on a sheet (mm), to keep the scale bar off the parts.
struct Box {
  double x0, y0, x1, y1;
  bool overlaps(const Box& o) const { return x0 < o.x1 && o.x0 < x1 && y0 < o.y1 && o.y0 < y1; }
};

/// The sheet page: the sheet at 1:1 (page = sheet, points), a scale bar and a caption.
void sheet_page(cairo_t* cr, const Layout& layout, const Design& design, int index) {
  const Sheet& s = layout.sheets[static_cast<std::size_t>(index)];
  cairo_save(cr);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  // Sheet mm, y up -> page points, y down.
  cairo_translate(cr, 0, s.height_mm * kPtPerMm);
  cairo_scale(cr, kPtPerMm, -kPtPerMm);
  draw_sheet(cr, s, 0.4);  // 0.4 pt: thin but visible in print
  cairo_restore(cr);

  // Scale bar: 100 mm (shorter on small sheets), in the first corner free of parts.
  double bar = 100;
  while (bar > 10 && bar + 20 > s.width_mm) bar /= 2;
  const double box_w = bar + 12, box_h = 16;  // mm, with the caption
  std::vector<Box> parts;
  for (const SheetPath& p : s.paths) {
    if (p.line.points.empty()) continue;
    Box b{1e300, 1e300, -1e300, -1e300};
    for (const Vec2& q : p.line.points) {
      b.x0 = std::min(b.x0, q.x);
      b.y0 = std::min(b.y0, q.y);
      b.x1 = std::max(b.x1, q.x);
      b.y1 = std::max(b.y1, q.y);
    }
    parts.push_back(b);
  }
  const double m = 2;
  const Box corners[] = {
      {m, m, m + box_w, m + box_h},
      {s.width_mm - m - box_w, m, s.width_mm - m, m + box_h},
      {m, s.height_mm - m - box_h, m + box_w, s.height_mm - m},
      {s.width_mm - m - box_w, s.height_mm - m - box_h, s.width_mm - m, s.height_mm - m}};
  Box where = corners[0];
  bool free_corner = false;
  for (const Box& c : corners) {
    if (std::none_of(parts.begin(), parts.end(), [&](const Box& b) { return b.overlaps(c); })) {
      where = c;
      free_corner = true;
      break;
    }
  }
  // To page points (y down).
  auto px = [&](double x_mm) { return x_mm * kPtPerMm; };
  auto py = [&](double y_mm) { return (s.height_mm - y_mm) * kPtPerMm; };
  if (!free_corner) {  // over a part: a translucent backdrop keeps it legible
    cairo_rectangle(cr, px(where.x0), py(where.y1), box_w * kPtPerMm, box_h * kPtPerMm);
    cairo_set_source_rgba(cr, 1, 1, 1, 0.85);
    cairo_fill(cr);
  }
  const double bx0 = where.x0 + 6, by = where.y0 + 5;
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_set_line_width(cr, 0.6);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
  cairo_move_to(cr, px(bx0), py(by));
  cairo_line_to(cr, px(bx0 + bar), py(by));
  for (int i = 0; i <= 10; ++i) {
    const double x = bx0 + bar * i / 10.0;
    const double tick = (i == 0 || i == 10) ? 3.0 : (i == 5 ? 2.0 : 1.2);
    cairo_move_to(cr, px(x), py(by));
    cairo_line_to(cr, px(x), py(by + tick));
  }
  cairo_stroke(cr);
  const std::string caption = format("%.0f mm", bar);
  const double size = 3.2 * kPtPerMm;
  text_at(cr, px(bx0 + bar / 2) - text_width(cr, caption, size) / 2, py(by - 4.2), caption, size);

  // Caption: sheet number, job, scale.
  const std::string line = "sheet " + std::to_string(index + 1) + " / " +
                           std::to_string(layout.sheets.size()) + "  -  " +
                           job_name(layout, design) + "  -  " + format("%.0f", s.width_mm) +
                           " x " + format("%.0f", s.height_mm) +
                           " mm at 1:1 (print at actual size, check the scale bar)";
  const double csize = 2.6 * kPtPerMm;
  const double cx = where.x0 < s.width_mm / 2 ? px(where.x0 + box_w + 3)
                                              : px(where.x0) - text_width(cr, line, csize) - 3 * kPtPerMm;
  cairo_set_source_rgb(cr, 0.3, 0.3, 0.3);
  text_at(cr, std::max(2.0, cx), py(where.y0 + 3), line, csize);
}

void page_header(cairo_t* cr, const std::string& title, const std::string& right) {
  cairo_set_source_rgb(cr, 0, 0, 0);
  text_at(cr, 36, 48, title, 22, true);
  cairo_set_source_rgb(cr, 0.4, 0.4, 0.4);
  text_at(cr, kA4LandscapeW - 36 - text_width(cr, right, 11), 44, right, 11);
  cairo_set_line_width(cr, 0.5);
  cairo_move_to(cr, 36, 58);
  cairo_line_to(cr, kA4LandscapeW - 36, 58);
  cairo_stroke(cr);
}

void legend(cairo_t* cr, double x, double y) {
  struct Entry {
    detail::Rgb colour;
    const char* text;
  };
  const Entry entries[] = {{detail::kHighlightColour, "new piece (dashed: where it starts)"},
                           {detail::kPivotColour, "the piece it slides onto"},
                           {detail::kBoardColour, "pieces already in place"}};
  for (const Entry& e : entries) {
    cairo_rectangle(cr, x, y - 9, 14, 10);
    set_rgb(cr, e.colour);
    cairo_fill_preserve(cr);
    cairo_set_source_rgb(cr, 0.3, 0.3, 0.3);
    cairo_set_line_width(cr, 0.5);
    cairo_stroke(cr);
    cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
    text_at(cr, x + 20, y, e.text, 10);
    x += 30 + text_width(cr, e.text, 10);
  }
}

/// The piece as it is cut (flat, its own (s,t) axes), fitted into the box, with its size.
void inset_piece(cairo_t* cr, const Piece& piece, double x, double y, double w, double h,
                 int sheet) {
  double s0 = 1e300, t0 = 1e300, s1 = -1e300, t1 = -1e300;
  for (const Vec2& p : piece.outline) {
    s0 = std::min(s0, p.x);
    t0 = std::min(t0, p.y);
    s1 = std::max(s1, p.x);
    t1 = std::max(t1, p.y);
  }
  if (s0 > s1) return;
  cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
  text_at(cr, x, y, "piece " + std::to_string(piece.id) + ", flat" +
                        (sheet > 0 ? " (sheet " + std::to_string(sheet) + ")" : std::string()),
          10, true);
  text_at(cr, x, y + 13, format("%.0f", s1 - s0) + " x " + format("%.0f", t1 - t0) + " mm", 9);
  const double top = y + 22, avail_h = h - 22;
  const double k = std::min(w / std::max(s1 - s0, 1e-6), avail_h / std::max(t1 - t0, 1e-6));
  auto ring = [&](const Ring& r) {
    for (std::size_t i = 0; i < r.size(); ++i) {
      const double px = x + (r[i].x - s0) * k, py = top + (t1 - r[i].y) * k;
      if (i == 0)
        cairo_move_to(cr, px, py);
      else
        cairo_line_to(cr, px, py);
    }
    cairo_close_path(cr);
  };
  cairo_new_path(cr);
  ring(piece.outline);
  for (const Ring& hole : piece.holes) ring(hole);
  cairo_set_fill_rule(cr, CAIRO_FILL_RULE_EVEN_ODD);
  set_rgb(cr, detail::kHighlightColour);
  cairo_fill_preserve(cr);
  cairo_set_source_rgb(cr, 0.3, 0.1, 0);
  cairo_set_line_width(cr, 0.6);
  cairo_stroke(cr);
}

}  // namespace

std::string sheet_png(const Layout& layout, int sheet, int longest_side_px) {
  const Sheet& s = sheet_at(layout, sheet, "sheet_png");
  const double longest = std::max({s.width_mm, s.height_mm, 1e-3});
  const double scale = std::max(1, longest_side_px) / longest;  // px per mm
  const int w = std::max(1, static_cast<int>(std::lround(s.width_mm * scale)));
  const int h = std::max(1, static_cast<int>(std::lround(s.height_mm * scale)));
  SurfacePtr surface(cairo_image_surface_create(CAIRO_FORMAT_RGB24, w, h));
  check(cairo_surface_status(surface.get()), "sheet_png");
  {
    ContextPtr cr(cairo_create(surface.get()));
    cairo_set_source_rgb(cr.get(), 1, 1, 1);
    cairo_paint(cr.get());
    cairo_translate(cr.get(), 0, h);
    cairo_scale(cr.get(), scale, -scale);
    draw_sheet(cr.get(), s, longest_side_px >= 600 ? 1.0 : 0.75);
    check(cairo_status(cr.get()), "sheet_png");
  }
  std::string png;
  check(cairo_surface_write_to_png_stream(surface.get(), append_to_string, &png), "sheet_png");
  return png;
}

std::string preview_pdf(const Layout& layout, const Design& design) {
  std::string pdf;
  const double first_w = kA4LandscapeW, first_h = kA4LandscapeH;
  SurfacePtr surface(
      cairo_pdf_surface_create_for_stream(append_to_string, &pdf, first_w, first_h));
  check(cairo_surface_status(surface.get()), "preview_pdf");
  const std::string name = job_name(layout, design);
  cairo_pdf_surface_set_metadata(surface.get(), CAIRO_PDF_METADATA_TITLE,
                                 (name + " - crdbrd preview").c_str());
  cairo_pdf_surface_set_metadata(surface.get(), CAIRO_PDF_METADATA_CREATOR, "crdbrd");

  const detail::AssemblyScene scene = detail::build_scene(design);
  const std::map<int, int> sheets_of = sheet_of_piece(layout);
  const std::size_t steps = scene.pieces.size();
  // The model picture's rectangle on an A4 landscape page (below the header, above the legend).
  // A column on the right keeps the piece's flat shape (inset_piece).
  const double pic_x = 36, pic_y = 92, pic_w = kA4LandscapeW - 72 - 190,
               pic_h = kA4LandscapeH - 92 - 50;
  const detail::AssemblyCamera camera = detail::fit_camera(scene, pic_x, pic_y, pic_w, pic_h);

  {
    ContextPtr owner(cairo_create(surface.get()));
    cairo_t* cr = owner.get();

    // 1. Summary.
    page_header(cr, name, "crdbrd preview");
    double parts_area = 0;
    for (const Sheet& s : layout.sheets) parts_area += s.parts_area_mm2;
    std::vector<std::string> lines = {
        std::to_string(design.pieces.size()) + " pieces, " + format("%.1f", design.thickness_mm) +
            " mm board, " + std::to_string(layout.sheets.size()) + " sheet" +
            (layout.sheets.size() == 1 ? "" : "s") +
            (layout.sheets.empty() ? std::string()
                                   : " of " + format("%.0f", layout.sheets[0].width_mm) + " x " +
                                         format("%.0f", layout.sheets[0].height_mm) + " mm"),
        "parts area " + format("%.0f", parts_area / 100.0) + " cm2; mesh " +
            (design.source.mesh.empty() ? std::string("?") : design.source.mesh),
        "Pages: this summary, " + std::to_string(layout.sheets.size()) +
            " sheet page(s) at 1:1 (print at actual size), then " + std::to_string(steps) +
            " assembly step(s), one per page."};
    cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
    for (std::size_t i = 0; i < lines.size(); ++i)
      text_at(cr, 36, 80 + 15 * static_cast<double>(i), lines[i], 11);
    const detail::AssemblyCamera overview =
        detail::fit_camera(scene, pic_x, 130, pic_w, kA4LandscapeH - 130 - 30);
    detail::draw_assembly(cr, scene, overview, steps, false);
    check(cairo_status(cr), "preview_pdf");
    cairo_show_page(cr);

    // 2. The sheets at 1:1.
    for (std::size_t i = 0; i < layout.sheets.size(); ++i) {
      const Sheet& s = layout.sheets[i];
      cairo_pdf_surface_set_size(surface.get(), s.width_mm * kPtPerMm, s.height_mm * kPtPerMm);
      sheet_page(cr, layout, design, static_cast<int>(i));
      check(cairo_status(cr), "preview_pdf");
      cairo_show_page(cr);
    }

    // 3. Assembly, one step per page.
    cairo_pdf_surface_set_size(surface.get(), kA4LandscapeW, kA4LandscapeH);
    for (std::size_t k = 0; k < steps; ++k) {
      const Piece& piece = *scene.pieces[k];
      const std::string title = "Step " + std::to_string(k + 1) + " / " + std::to_string(steps);
      page_header(cr, title, name);
      std::string what = "piece " + std::to_string(piece.id);
      if (piece.pivot)
        what += " slides onto piece " + std::to_string(*piece.pivot);
      else
        what += ": the first piece, hold it as shown";
      const auto sheet = sheets_of.find(piece.id);
      const std::string where = sheet != sheets_of.end()
                                    ? "piece " + std::to_string(piece.id) + " is on sheet " +
                                          std::to_string(sheet->second)
                                    : "piece " + std::to_string(piece.id) + " is not in the layout";
      cairo_set_source_rgb(cr, 0, 0, 0);
      text_at(cr, 36, 80, what, 15, true);
      cairo_set_source_rgb(cr, 0.3, 0.3, 0.3);
      text_at(cr, kA4LandscapeW - 36 - text_width(cr, where, 12), 80, where, 12);
      detail::draw_assembly(cr, scene, camera, k + 1, true);
      inset_piece(cr, piece, kA4LandscapeW - 36 - 170, 110, 170, 150,
                  sheet != sheets_of.end() ? sheet->second : 0);
      legend(cr, 36, kA4LandscapeH - 30);
      check(cairo_status(cr), "preview_pdf");
      cairo_show_page(cr);
    }
  }
  cairo_surface_finish(surface.get());
  check(cairo_surface_status(surface.get()), "preview_pdf");
  return pdf;
}

}  // namespace crdbrd::layout
