// Tiles: each piece's material as it will be cut (slit mouth flares, kerf compensation) with its
// score labels; and the fit-test parts.
#include "crdbrd/layout/tile.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "crdbrd/planner/error.hpp"
#include "labels.hpp"

namespace crdbrd::layout {
namespace {

[[noreturn]] void bad(const std::string& what, const std::string& message) {
  throw Error(ExitCode::bad_design, what + ": " + message);
}

bool finite(const Ring& r) {
  for (Vec2 p : r)
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) return false;
  return true;
}

/// The one connected part of `region`; anything else (empty, several parts of real size) is a
/// bad design. Specks under 1e-3 of the main part's area (rounding debris) are dropped.
PolygonWithHoles single_part(const Region& region, const std::string& what, const char* stage) {
  if (region.empty()) bad(what, std::string("the material is empty ") + stage);
  std::size_t best = 0;
  for (std::size_t i = 1; i < region.size(); ++i)
    if (area(region[i]) > area(region[best])) best = i;
  const double main_area = area(region[best]);
  if (!(main_area > 1e-6)) bad(what, std::string("the material has no area ") + stage);
  for (std::size_t i = 0; i < region.size(); ++i)
    if (i != best && area(region[i]) > 1e-3 * main_area)
      bad(what, std::string("the material falls into ") + std::to_string(region.size()) +
                    " separate parts " + stage + " (a piece must be one connected part)");
  return region[best];
}

/// One connected part, up to specks (as single_part accepts).
bool one_part(const Region& region) {
  std::size_t best = 0;
  for (std::size_t i = 1; i < region.size(); ++i)
    if (area(region[i]) > area(region[best])) best = i;
  if (region.empty() || !(area(region[best]) > 0)) return false;
  for (std::size_t i = 0; i < region.size(); ++i)
    if (i != best && area(region[i]) > 1e-3 * area(region[best])) return false;
  return true;
}

Region material_region(const Piece& piece, const std::string& what) {
  if (piece.outline.size() < 3) bad(what, "the outline has fewer than 3 vertices");
  if (!finite(piece.outline)) bad(what, "the outline has non-finite coordinates");
  std::vector<Ring> rings;
  rings.push_back(piece.outline);
  if (signed_area(rings.back()) < 0) std::reverse(rings.back().begin(), rings.back().end());
  for (const Ring& h : piece.holes) {
    if (h.size() < 3) continue;
    if (!finite(h)) bad(what, "a hole has non-finite coordinates");
    rings.push_back(h);
    if (signed_area(rings.back()) > 0) std::reverse(rings.back().begin(), rings.back().end());
  }
  return region_from_rings(rings);
}

/// The interval of `ivs` that contains t, else the one nearest to it; nullptr if there is none.
const std::pair<double, double>* interval_at(const std::vector<std::pair<double, double>>& ivs, double t) {
  const std::pair<double, double>* best = nullptr;
  double best_d = 1e300;
  for (const auto& iv : ivs) {
    const double d = t < iv.first ? iv.first - t : (t > iv.second ? t - iv.second : 0.0);
    if (d < best_d) best_d = d, best = &iv;
  }
  return best;
}

/// The small chamfers at both mouth corners of every slit: for a corner where the slit's wall
/// meets the contour, the triangle with legs `flare` along the wall and along the contour.
/// Corners that are not on the contour (no material beside the wall at the mouth) get none.
Region flare_regions(const Region& material, const std::vector<Slit>& slits, double flare) {
  Region cuts;
  constexpr double eps = 0.01;   // probe lines run this far inside the material beside the wall
  constexpr double ext = 0.05;   // each chamfer reaches this far outside the contour
  for (const Slit& s : slits) {
    const Vec2 dv = s.end - s.mouth;
    const double len = norm(dv);
    if (!(len > flare) || !(s.width_mm > 0)) continue;
    const Vec2 d = dv / len, n = perp(d);
    const double half = s.width_mm / 2;
    for (double side : {1.0, -1.0}) {
      const Vec2 c = s.mouth + side * half * n;  // the mouth corner on the design's slit rectangle
      // Along the wall, just inside the material: the wall's interval that reaches the slit's end
      // begins at the real corner. (Clipping may have removed material at the design's mouth, so
      // the slit can open on the contour well inside it.)
      const auto wall = line_intervals(material, c + side * eps * n, d);
      const double probe = len - std::min(0.5, len / 4);
      const auto* w = interval_at(wall, probe);
      if (!w || w->first > probe || w->second < probe) continue;
      const double a = std::max(0.0, w->first);
      if (len - a < 2 * flare) continue;  // the wall is too short to chamfer
      // The contour's point `flare` away from the wall (same probe, offset by flare).
      const auto lateral = line_intervals(material, c + side * flare * n, d);
      const auto* l = interval_at(lateral, a);
      double b = a;
      if (l && std::fabs(l->first - a) <= 2 * flare) b = l->first;
      const Vec2 corner = c + a * d, q = c + side * flare * n + b * d;
      const Region chamfer = convex_region({corner - ext * d, corner + flare * d, q, q - ext * d});
      cuts.insert(cuts.end(), chamfer.begin(), chamfer.end());
    }
  }
  return cuts;
}

std::string format_mm(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  return buf;
}

Tile build_tile(const Piece& piece, const TileOptions& options, std::string name,
                const detail::LabelTexts& texts) {
  const std::string what = name;
  if (!(options.kerf_mm >= 0) || !std::isfinite(options.kerf_mm))
    throw Error(ExitCode::usage, "kerf must be >= 0 mm (got " + format_mm(options.kerf_mm) + ")");
  if (!(options.flare_mm >= 0) || !std::isfinite(options.flare_mm))
    throw Error(ExitCode::usage, "flare must be >= 0 mm (got " + format_mm(options.flare_mm) + ")");
  Region material = material_region(piece, what);
  (void)single_part(material, what, "(outline minus holes)");
  if (options.flare_mm > 0) {
    const Region cuts = flare_regions(material, piece.slits, options.flare_mm);
    if (!cuts.empty()) {
      Region flared = difference(material, cuts);
      if (!one_part(flared)) {
        // A chamfer cuts through a thin bridge: apply them one by one, leaving out those that
        // would split the part.
        flared = material;
        for (const PolygonWithHoles& c : cuts) {
          Region next = difference(flared, {c});
          if (one_part(next)) flared = std::move(next);
        }
      }
      material = std::move(flared);
    }
  }
  Tile tile;
  tile.piece_id = piece.id;
  tile.step = piece.step;
  tile.name = std::move(name);
  tile.material = single_part(material, what, "after the slit flares");
  if (options.kerf_mm > 0) {
    for (const Slit& s : piece.slits)
      if (s.width_mm <= options.kerf_mm)
        bad(what, "the kerf (" + format_mm(options.kerf_mm) + " mm) closes its slit of width " +
                      format_mm(s.width_mm) + " mm for piece " + std::to_string(s.partner));
    tile.cut = single_part(offset({tile.material}, options.kerf_mm / 2), what, "after kerf compensation");
  } else {
    tile.cut = tile.material;
  }
  if (options.labels) detail::place_labels(tile, piece.slits, texts, options);
  return tile;
}

Piece rectangle_piece(int id, double w, double h) {
  Piece p;
  p.id = id;
  p.step = 0;
  p.outline = {{0, 0}, {w, 0}, {w, h}, {0, h}};
  return p;
}

}  // namespace

double Tile::area_mm2() const { return area(material); }

std::vector<Tile> make_tiles(const Design& design, const TileOptions& options) {
  std::vector<const Piece*> order;
  for (const Piece& p : design.pieces) order.push_back(&p);
  std::stable_sort(order.begin(), order.end(), [](const Piece* a, const Piece* b) { return a->step < b->step; });
  std::vector<Tile> tiles;
  tiles.reserve(order.size());
  for (const Piece* p : order) {
    // The id large, the assembly step under it: "12" / "step 3".
    const detail::LabelTexts texts{std::to_string(p->id), "step " + std::to_string(p->step), true};
    tiles.push_back(build_tile(*p, options, "piece " + std::to_string(p->id), texts));
  }
  return tiles;
}

std::vector<Tile> fit_test_tiles(const Design& design, const TileOptions& options) {
  // The right-angle joint's slit width (docs/design-format.md): thickness / sin 90 + 0 + clearance.
  const double width = design.thickness_mm + design.clearance_mm;
  if (!(width > 0) || !std::isfinite(width))
    throw Error(ExitCode::bad_design, "fit test: the slit width thickness + clearance = " + format_mm(width) +
                                          " mm is not positive");
  constexpr double W = 40, H = 25;  // coupon size; each slit runs to half the height
  const double hw = width / 2, cx = W / 2, depth = H / 2;
  if (width >= W - 10) throw Error(ExitCode::bad_design, "fit test: the slit width " + format_mm(width) + " mm is too wide for the 40 mm coupon");
  std::vector<Tile> out;
  const std::string width_text = format_mm(width) + " mm";
  {  // A: the slit opens on the top edge.
    Piece a = rectangle_piece(0, W, H);
    a.outline = {{0, 0}, {W, 0}, {W, H}, {cx + hw, H}, {cx + hw, H - depth}, {cx - hw, H - depth}, {cx - hw, H}, {0, H}};
    a.slits.push_back({-1, {cx, H}, {cx, H - depth}, width});
    out.push_back(build_tile(a, options, "fit-test A", {width_text, "fit A", false}));
  }
  {  // B: the slit opens on the bottom edge; A slides down into it at a right angle.
    Piece b = rectangle_piece(-1, W, H);
    b.outline = {{0, 0}, {cx - hw, 0}, {cx - hw, depth}, {cx + hw, depth}, {cx + hw, 0}, {W, 0}, {W, H}, {0, H}};
    b.slits.push_back({0, {cx, 0}, {cx, depth}, width});
    out.push_back(build_tile(b, options, "fit-test B", {width_text, "fit B", false}));
  }
  {  // The calibration bar: measure it to check the machine's scale.
    Piece bar = rectangle_piece(-2, 100, 10);
    out.push_back(build_tile(bar, options, "calibration bar 100 mm", {"100 mm", "", false}));
  }
  return out;
}

}  // namespace crdbrd::layout
