/// \file render_guide.cpp
/// The preview PDF's first page: a guide that teaches someone who has never built one how to go
/// about it. Three columns under the job's numbers: how to read a step page (a small example drawn
/// like the step pages), the lines on the sheets (a sample part drawn with the sheets' colours
/// and its labels in the scoring font), and the fit (how a slit should feel, too tight, too loose,
/// the fit-test parts), with the finished model above the last column.
#include "render_guide.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "cairo_util.hpp"
#include "crdbrd/layout/font.hpp"
#include "labels.hpp"

namespace crdbrd::layout::detail {
namespace {

constexpr double kPageW = 297 * 72.0 / 25.4, kPageH = 210 * 72.0 / 25.4;
constexpr double kCol1 = 36, kCol2 = 300, kCol3 = 566, kColW = 240;


/// Word-wrapped paragraph in `w` points from (x, y = first baseline); returns the next baseline.
double paragraph(cairo_t* cr, double x, double y, double w, const std::string& s, double size = 8.5,
                 bool bold = false) {
  const double lead = size * 1.3;
  std::string line, word;
  auto flush = [&] {
    if (!line.empty()) text_at(cr, x, y, line, size, bold), y += lead;
    line.clear();
  };
  for (std::size_t i = 0; i <= s.size(); ++i) {
    if (i == s.size() || s[i] == ' ' || s[i] == '\n') {
      if (!word.empty()) {
        const std::string next = line.empty() ? word : line + " " + word;
        if (!line.empty() && text_width(cr, next, size, bold) > w) {
          flush();
          line = word;
        } else {
          line = next;
        }
        word.clear();
      }
      if (i < s.size() && s[i] == '\n') flush();
    } else {
      word += s[i];
    }
  }
  flush();
  return y;
}

double heading(cairo_t* cr, double x, double y, const std::string& s) {
  cairo_set_source_rgb(cr, 0, 0, 0);
  text_at(cr, x, y, s, 11.5, true);
  cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
  return y + 15;
}

void rgb(cairo_t* cr, Rgb c) { cairo_set_source_rgb(cr, c.r, c.g, c.b); }
void op_rgb(cairo_t* cr, Operation op) {
  const OperationColour& c = operation_colour(op);
  cairo_set_source_rgb(cr, c.r / 255.0, c.g / 255.0, c.b / 255.0);
}

/// A board in oblique view: the parallelogram (x, y) + u s + v t, s, t in [0, 1], filled, edged.
void board(cairo_t* cr, double x, double y, double ux, double uy, double vx, double vy, Rgb fill) {
  cairo_move_to(cr, x, y);
  cairo_line_to(cr, x + ux, y + uy);
  cairo_line_to(cr, x + ux + vx, y + uy + vy);
  cairo_line_to(cr, x + vx, y + vy);
  cairo_close_path(cr);
  rgb(cr, fill);
  cairo_fill_preserve(cr);
  rgb(cr, kEdgeColour);
  cairo_set_line_width(cr, 0.6);
  cairo_stroke(cr);
}

/// The example step: a grey board in place, the blue board it slides onto, the new orange piece
/// where it ends, its dashed outline where it starts, and the arrow between them.
void example_step(cairo_t* cr, const GuideRect& r) {
  cairo_save(cr);
  cairo_set_source_rgb(cr, 0.97, 0.97, 0.97);
  cairo_rectangle(cr, r.x, r.y, r.w, r.h);
  cairo_fill(cr);
  const double bx = r.x + 40, by = r.y + r.h - 18;
  board(cr, bx, by, 150, 0, 40, -35, kBoardColour);             // lying board, already in place
  board(cr, bx + 95, by - 18, 0, -60, 40, -35, kPivotColour);   // the piece it slides onto (upright)
  board(cr, bx + 35, by - 18, 0, -50, 45, 0, kHighlightColour); // the new piece, in place
  // Where it starts: dashed, above; the arrow down into place.
  const double lift = 32;
  cairo_set_dash(cr, std::vector<double>{3, 2}.data(), 2, 0);
  rgb(cr, kHighlightColour);
  cairo_set_line_width(cr, 1);
  cairo_rectangle(cr, bx + 35, by - 18 - 50 - lift, 45, 50);
  cairo_stroke(cr);
  cairo_set_dash(cr, nullptr, 0, 0);
  const double ax = bx + 57, ay0 = by - 18 - 50 - lift + 8, ay1 = by - 18 - 50 + 12;
  cairo_set_line_width(cr, 2);
  cairo_move_to(cr, ax, ay0);
  cairo_line_to(cr, ax, ay1 - 6);
  cairo_stroke(cr);
  cairo_move_to(cr, ax - 5, ay1 - 8);
  cairo_line_to(cr, ax + 5, ay1 - 8);
  cairo_line_to(cr, ax, ay1);
  cairo_close_path(cr);
  cairo_fill(cr);
  cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
  text_at(cr, r.x + 6, r.y + 12, "Step 4 / 12:  Piece 7 slides onto 3; also joins 5.", 8.5, true);
  text_at(cr, r.x + 6, r.y + 23, "piece 7 is on sheet 2", 7.5);
  cairo_restore(cr);
}

/// Hershey strokes of `s` at cap height h (mm) at page point (x, y) (baseline left), mm -> pt.
void scored_text(cairo_t* cr, const std::string& s, double h_mm, double x, double y) {
  const double k = 72.0 / 25.4;
  for (const Polyline& l : label_text_strokes(s, h_mm)) {
    for (std::size_t i = 0; i < l.points.size(); ++i) {
      const double px = x + l.points[i].x * k, py = y - l.points[i].y * k;
      i == 0 ? cairo_move_to(cr, px, py) : cairo_line_to(cr, px, py);
    }
    if (l.closed) cairo_close_path(cr);
  }
  cairo_stroke(cr);
}

/// A sample part as the sheets show it: cut outline (black), a hole (red), a slit, labels scored
/// (blue): "12" / "step 3" and the partner "9" (underlined) beside the slit.
double sample_part(cairo_t* cr, double x, double y) {
  const double w = 150, h = 90, sx = x + 105, sw = 7, sd = 45;
  cairo_save(cr);
  cairo_move_to(cr, x, y);
  cairo_line_to(cr, sx - sw / 2, y);
  cairo_line_to(cr, sx - sw / 2, y + sd);
  cairo_line_to(cr, sx + sw / 2, y + sd);
  cairo_line_to(cr, sx + sw / 2, y);
  cairo_line_to(cr, x + w, y);
  cairo_line_to(cr, x + w, y + h);
  cairo_line_to(cr, x, y + h);
  cairo_close_path(cr);
  cairo_set_source_rgb(cr, 0.93, 0.87, 0.76);
  cairo_fill_preserve(cr);
  op_rgb(cr, Operation::cut_outer);
  cairo_set_line_width(cr, 1);
  cairo_stroke(cr);
  cairo_arc(cr, x + 128, y + 70, 9, 0, 2 * M_PI);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_fill_preserve(cr);
  op_rgb(cr, Operation::cut_inner);
  cairo_stroke(cr);
  op_rgb(cr, Operation::score);
  cairo_set_line_width(cr, 0.8);
  scored_text(cr, "12", 9, x + 22, y + 45);
  scored_text(cr, "step 3", 4.5, x + 15, y + 65);
  scored_text(cr, "9", 5, x + 85, y + 30);
  cairo_restore(cr);
  return y + h;
}

void swatch_line(cairo_t* cr, double x, double y, Operation op, const std::string& what) {
  op_rgb(cr, op);
  cairo_set_line_width(cr, 2);
  cairo_move_to(cr, x, y - 3);
  cairo_line_to(cr, x + 22, y - 3);
  cairo_stroke(cr);
  cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
  paragraph(cr, x + 28, y, kColW - 28, what);
}

}  // namespace

GuideFacts guide_facts(const Layout& layout, const Design& design) {
  GuideFacts f;
  f.pieces = static_cast<int>(design.pieces.size());
  f.sheets = static_cast<int>(layout.sheets.size());
  for (const PlacedTile& pt : layout.placements)
    if (layout.tiles.at(static_cast<std::size_t>(pt.tile)).piece_id <= 0) {
      ++f.fit_test_parts;
      if (f.fit_test_sheet == 0) f.fit_test_sheet = pt.sheet + 1;
    }
  for (const Sheet& s : layout.sheets)
    for (const SheetPath& p : s.paths) {
      const auto& q = p.line.points;
      for (std::size_t i = 1; i < q.size(); ++i) f.line_length_mm += norm(q[i] - q[i - 1]);
      if (p.line.closed && q.size() > 2) f.line_length_mm += norm(q.front() - q.back());
    }
  f.cutting_minutes = static_cast<int>(std::ceil(f.line_length_mm / kGuideNominalSpeedMmPerS / 60.0 - 1e-9));
  f.building_minutes = static_cast<int>(std::ceil(f.pieces * kGuideMinutesPerPiece - 1e-9));
  f.slit_width_mm = design.thickness_mm + design.clearance_mm;
  return f;
}

GuideRect guide_example_rect() { return {kCol1, 168, kColW, 150}; }

void guide_page(cairo_t* cr, const Layout& layout, const Design& design, const AssemblyScene& scene,
                const std::string& job_name) {
  const GuideFacts f = guide_facts(layout, design);
  cairo_save(cr);
  // Header, as on the other pages.
  cairo_set_source_rgb(cr, 0, 0, 0);
  text_at(cr, 36, 48, job_name + ": how to build it", 22, true);
  cairo_set_source_rgb(cr, 0.4, 0.4, 0.4);
  const std::string right = "crdbrd preview";
  text_at(cr, kPageW - 36 - text_width(cr, right, 11), 44, right, 11);
  cairo_set_line_width(cr, 0.5);
  cairo_move_to(cr, 36, 58);
  cairo_line_to(cr, kPageW - 36, 58);
  cairo_stroke(cr);

  // The job in numbers.
  // Sheets of one size: "of 600 x 400 mm"; mixed stock: how many of each ("2 x 600x400, 1 x A4").
  std::string sizes;
  const Sheet* first = layout.sheets.empty() ? nullptr : &layout.sheets.front();
  bool one_size = first != nullptr;
  for (const Sheet& s : layout.sheets)
    one_size &= s.width_mm == first->width_mm && s.height_mm == first->height_mm && s.keep_out.empty();
  if (one_size) {
    sizes = " of " + format("%.0f", first->width_mm) + " x " + format("%.0f", first->height_mm) + " mm";
  } else if (first) {
    for (const StockUse& u : summarize(layout).stock_used)
      sizes += (sizes.empty() ? " (" : ", ") + std::to_string(u.sheets) + " x " + u.name;
    sizes += ")";
  }
  cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
  text_at(cr, 36, 78,
       std::to_string(f.pieces) + " pieces on " + std::to_string(f.sheets) + " sheet" + (f.sheets == 1 ? "" : "s") +
           sizes +
           ", " + format("%.1f", design.thickness_mm) + " mm board" +
           (f.fit_test_parts ? " (and " + std::to_string(f.fit_test_parts) + " fit-test parts)" : ""),
       12, true);
  cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
  double fy = paragraph(cr, 36, 93, kPageW - 72,
                       "Estimated cutting time: about " + std::to_string(f.cutting_minutes) + " min (" +
                           format("%.1f", f.line_length_mm / 1000) + " m of cut and score lines at a nominal " +
                           format("%.0f", kGuideNominalSpeedMmPerS) +
                           " mm/s, a typical speed for cardboard; your machine may differ, and loading the "
                           "sheets is not counted).",
                       9);
  fy = paragraph(cr, 36, fy, kPageW - 72,
                 "Estimated building time: about " + std::to_string(f.building_minutes) + " min (" +
                     format("%.0f", kGuideMinutesPerPiece) + " minute per piece).",
                 9);
  paragraph(cr, 36, fy, kPageW - 72,
            "Pages: this guide, " + std::to_string(f.sheets) + " sheet page" + (f.sheets == 1 ? "" : "s") +
                " at 1:1 (print at actual size, 100 %), then " + std::to_string(scene.pieces.size()) +
                " assembly steps, one per page.",
            9);

  // Column 1: how to read a step.
  double y = heading(cr, kCol1, 156, "How to read a step");
  (void)y;
  const GuideRect ex = guide_example_rect();
  example_step(cr, GuideRect{ex.x, ex.y, ex.w, ex.h});
  y = ex.y + ex.h + 14;
  cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
  y = paragraph(cr, kCol1, y, kColW,
                "Each step page shows the model so far. The orange piece is the new one: find the part "
                "with its number (the title says \"Piece 7 slides onto 3; also joins 5\", and the page "
                "says which sheet it is on). Hold it where the dashed outline is and slide it along the "
                "arrow into the blue piece until its slits meet theirs; green pieces join at the same "
                "time. Grey pieces are already in place.");
  y = paragraph(cr, kCol1, y + 4, kColW,
                "Build in the order of the steps: a later piece may not go in once its neighbours are there.");

  // Column 2: the lines on the sheets.
  y = heading(cr, kCol2, 156, "Cut lines and score lines");
  y = sample_part(cr, kCol2 + 20, y + 2) + 16;
  swatch_line(cr, kCol2, y, Operation::cut_outer, "Black: cut outer - cut through, around each part (cut last).");
  y += 24;
  swatch_line(cr, kCol2, y, Operation::cut_inner, "Red: cut inner - cut through, holes (cut first).");
  y += 24;
  swatch_line(cr, kCol2, y, Operation::score,
              "Blue: score - marks on the surface only (low power, or a pen): never cut through.");
  y += 30;
  cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
  y = paragraph(cr, kCol2, y, kColW,
                "The scored labels: the big number is the piece, \"step 3\" under it is when it goes "
                "in; the small number beside a slit is the piece that slides into that slit. A bar "
                "under a number (6, 9, 68 ...) marks its bottom, so 6 and 9 are not mixed up.");

  // Column 3: the finished model, then the fit.
  const AssemblyCamera cam = fit_camera(scene, kCol3, 156, kColW, 115);
  draw_assembly(cr, scene, cam, scene.pieces.size(), false);
  y = heading(cr, kCol3, 284, "How a slit should feel");
  y = paragraph(cr, kCol3, y, kColW,
                "Snug: the partner slides in with light pressure and holds without glue; the model "
                "does not fall apart when you lift it. No hammering.");
  y = heading(cr, kCol3, y + 6, "Too tight?");
  y = paragraph(cr, kCol3, y, kColW,
                "Sand the slit's sides a little (a nail file), or re-cut with more clearance: "
                "crdbrd make ... --clearance 0.2 (mm added to every slit width).");
  y = heading(cr, kCol3, y + 6, "Too loose?");
  y = paragraph(cr, kCol3, y, kColW,
                "Re-cut with less clearance (--clearance -0.1 is a press fit), or add a drop of glue "
                "to the joint.");
  y = heading(cr, kCol3, y + 6, "Fit test");
  if (f.fit_test_parts > 0) {
    y = paragraph(cr, kCol3, y, kColW,
                  "Sheet " + std::to_string(f.fit_test_sheet) + " has the fit-test coupon: two small "
                  "parts (fit-test A and B, slit " + format("%.2f", f.slit_width_mm) + " mm) and a 100 mm "
                  "calibration bar. Cut them first, slide A into B at a right angle - it should feel as "
                  "above - and measure the bar: it must be 100 mm. Adjust, then cut the rest.");
  } else {
    y = paragraph(cr, kCol3, y, kColW,
                  "Unsure of the fit? Make the job with --fit-test: a coupon pair (slit " +
                      format("%.2f", f.slit_width_mm) + " mm) and a 100 mm calibration bar on the first "
                      "sheet, to cut and try before the rest.");
  }
  (void)y;
  (void)kPageH;
  cairo_restore(cr);
}

}  // namespace crdbrd::layout::detail
