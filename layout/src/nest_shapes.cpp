/// \file nest_shapes.cpp
/// The nester's part shapes: each part in each rotation grown by half the spacing, simplified on
/// the safe side and cut into convex pieces; no-fit polygons between them, cached.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>

#include "crdbrd/planner/error.hpp"

#include "nest_internal.hpp"

namespace crdbrd::layout::nest_detail {

namespace {

// Fills slits and concavities narrower than 2r (grid units): a mitred grow by r, then a mitred
// shrink by r (which gives corners back exactly), then the region added back (safe side).
Paths close_narrow(const Paths& region, double r) {
  Paths grown, closed;
  CL::ClipperOffset up(4.0);
  up.AddPaths(region, CL::jtMiter, CL::etClosedPolygon);
  up.Execute(grown, r);
  CL::ClipperOffset down(4.0);
  down.AddPaths(grown, CL::jtMiter, CL::etClosedPolygon);
  down.Execute(closed, -r);
  CL::Clipper c;
  c.AddPaths(closed, CL::ptSubject, true);
  c.AddPaths(region, CL::ptClip, true);
  Paths out;
  c.Execute(CL::ctUnion, out, CL::pftNonZero, CL::pftNonZero);
  CL::CleanPolygons(out, 1.415);
  return out;
}

Path to_path(const Ring& ring, Vec2 shift, double deg, double scale) {
  Path p;
  p.reserve(ring.size());
  for (Vec2 v : ring) {
    const Vec2 r = rotate(v - shift, deg);
    p.push_back({cInt(std::llround(r.x * scale)), cInt(std::llround(r.y * scale))});
  }
  return p;
}

std::string mm(double v) {
  std::ostringstream s;
  s.precision(1);
  s << std::fixed << v;
  return s.str();
}

}  // namespace

void Nester::prepare(const std::vector<NestBin>& stock) {
  const std::size_t n = items_.size();
  if (stock.empty()) throw Error(ExitCode::usage, "nesting: no stock given");
  // Grid scale: keep every coordinate well inside Clipper's fast 62-bit range (|v| < 1e9).
  double extent = 0;
  for (const NestBin& b : stock) {
    if (!(b.height_mm > 0) || !(strip_ || b.width_mm > 0) || !std::isfinite(b.width_mm) || !std::isfinite(b.height_mm))
      throw Error(ExitCode::usage, "nesting: the sheet " + b.name + " (" + mm(b.width_mm) + " x " + mm(b.height_mm) +
                                       " mm) has no area; give its width and height in mm");
    extent = std::max({extent, b.width_mm, b.height_mm});
  }
  double row = 0;
  centers_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Ring& r = items_[i].shape.outer;
    if (r.size() < 3 || std::abs(signed_area(r)) <= 0)
      throw Error(ExitCode::layout_failed,
                  "nesting: part " + std::to_string(i) +
                      " has no area (fewer than 3 points or a degenerate outline); drop it or fix "
                      "the design");
    double x0 = r[0].x, x1 = r[0].x, y0 = r[0].y, y1 = r[0].y;
    for (Vec2 v : r) x0 = std::min(x0, v.x), x1 = std::max(x1, v.x), y0 = std::min(y0, v.y), y1 = std::max(y1, v.y);
    centers_[i] = {(x0 + x1) / 2, (y0 + y1) / 2};
    row += std::hypot(x1 - x0, y1 - y0) + options_.spacing_mm + 1;
  }
  if (strip_) extent = std::max(extent, row + 2 * options_.margin_mm);
  scale_ = std::min(1e4, 2e8 / std::max(extent, 1.0));
  margin_ = cInt(std::llround(options_.margin_mm * scale_));
  H_ = cInt(std::llround(stock.front().height_mm * scale_));
  W_ = strip_ ? cInt(std::llround((row + 2 * options_.margin_mm) * scale_))
              : cInt(std::llround(stock.front().width_mm * scale_));
  kinds_.clear();
  for (const NestBin& b : stock) {
    Kind k;
    k.w = strip_ ? W_ : cInt(std::llround(b.width_mm * scale_));
    k.h = cInt(std::llround(b.height_mm * scale_));
    k.usable = {margin_, k.w - margin_, margin_, k.h - margin_};
    k.usable_area = double(k.usable.x1 - k.usable.x0) * double(k.usable.y1 - k.usable.y0);
    k.board_area = double(k.w) * double(k.h);
    k.count = b.count;
    k.name = b.name;
    kinds_.push_back(std::move(k));
  }

  // Part types: identical shapes with identical rotations share orients (and so NFPs).
  std::vector<int> type_of(n, -1);
  std::vector<int> type_first;
  auto same = [&](std::size_t a, std::size_t b) {
    const NestItem &A = items_[a], &B = items_[b];
    if (A.rotations_deg != B.rotations_deg || A.shape.outer != B.shape.outer) return false;
    if (options_.use_holes && A.shape.holes != B.shape.holes) return false;
    return true;
  };
  item_orients_.resize(n);
  item_area_.resize(n);
  const double half_gap = options_.spacing_mm / 2 * scale_ - double(kEps);
  // With a spacing, slits and concavities narrower than what any part could enter are filled (a
  // closing of radius <= spacing and <= a quarter of the narrowest part): far fewer convex pieces.
  double narrowest = 1e300;
  for (std::size_t i = 0; i < n; ++i) {
    const Ring& r = items_[i].shape.outer;
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    for (Vec2 v : r) x0 = std::min(x0, v.x), x1 = std::max(x1, v.x), y0 = std::min(y0, v.y), y1 = std::max(y1, v.y);
    narrowest = std::min({narrowest, x1 - x0, y1 - y0});
  }
  const double close_r = std::min(options_.spacing_mm, narrowest / 4) * scale_;
  for (std::size_t i = 0; i < n; ++i) {
    item_area_[i] = area(items_[i].shape) * scale_ * scale_;
    for (std::size_t t = 0; t < type_first.size(); ++t)
      if (same(type_first[t], i)) {
        type_of[i] = int(t);
        item_orients_[i] = item_orients_[type_first[t]];
        break;
      }
    if (type_of[i] >= 0) continue;
    type_of[i] = int(type_first.size());
    type_first.push_back(int(i));
    std::vector<double> rots = items_[i].rotations_deg;
    if (rots.empty()) rots = {0};
    const int first_orient = int(orients_.size());
    for (double deg : rots) {
      Orient o;
      o.deg = deg;
      o.type = type_of[i];
      Paths region;
      Path outer = to_path(items_[i].shape.outer, centers_[i], deg, scale_);
      if (CL::Area(outer) < 0) std::reverse(outer.begin(), outer.end());
      region.push_back(outer);
      o.box = bounds(outer);
      o.maxx_mm = -1e300;
      for (Vec2 v : items_[i].shape.outer) o.maxx_mm = std::max(o.maxx_mm, rotate(v - centers_[i], deg).x);
      if (options_.use_holes) {
        for (const Ring& h : items_[i].shape.holes) {
          Path hp = to_path(h, centers_[i], deg, scale_);
          if (hp.size() < 3) continue;
          if (CL::Area(hp) > 0) std::reverse(hp.begin(), hp.end());
          region.push_back(hp);
        }
      }
      std::size_t vertices = 0;
      for (const Path& p : region) vertices += p.size();
      const double size = double(std::max(o.box.maxx - o.box.minx, o.box.maxy - o.box.miny));
      // Many vertices (outlines sampled from a mesh): simplify within a small tolerance, at most
      // a quarter of the spacing when that is larger (the gaps grow by that much at most).
      const double tol = vertices > kSimplifyAbove
                             ? std::max(kSimplifyRel * size, std::min(0.25, options_.spacing_mm / 4) * scale_)
                             : 0;
      const int q = quarters(rots[0], deg);
      if (q >= 0 && int(orients_.size()) > first_orient) {
        // An exact quarter-turn of the type's first orient: its NFPs are quarter-turns too.
        o.canon = first_orient;
        o.quarter = q;
        for (const Path& p : orients_[first_orient].pieces) o.pieces.push_back(quarter_turn(p, q));
        item_orients_[i].push_back(int(orients_.size()));
        orients_.push_back(std::move(o));
        continue;
      }
      o.canon = int(orients_.size());
      o.quarter = 0;
      Paths shape;
      const Paths closed = close_r > 0 ? close_narrow(grow_and_simplify(region, half_gap, 0), close_r) : Paths{};
      double t = close_r > 0 ? std::max(tol, std::min(0.25, options_.spacing_mm / 4) * scale_) : tol;
      // NFP cost grows with the square of the piece count: coarsen (still conservatively) a shape
      // that needs too many pieces.
      for (int attempt = 0;; ++attempt) {
        shape = close_r > 0 ? grow_and_simplify(closed, t, t) : grow_and_simplify(region, half_gap + t, t);
        o.pieces = convex_pieces(shape);
        if (o.pieces.size() <= kMaxPieces || attempt == 6) break;
        t = std::max(2 * t, 1e-3 * size);
      }
      item_orients_[i].push_back(int(orients_.size()));
      orients_.push_back(std::move(o));
    }
  }

  item_type_ = type_of;
  // Every part must fit an empty sheet of some kind in some rotation.
  auto fits_some = [&](int o) {
    for (const Kind& k : kinds_)
      if (fits(orients_[o], k.usable)) return true;
    return false;
  };
  for (std::size_t i = 0; i < n; ++i) {
    bool ok = false;
    for (int o : item_orients_[i]) ok = ok || fits_some(o);
    if (ok) continue;
    const Orient& o = orients_[item_orients_[i][0]];
    const double w = double(o.box.maxx - o.box.minx) / scale_, h = double(o.box.maxy - o.box.miny) / scale_;
    std::string rots;
    for (int k : item_orients_[i]) rots += (rots.empty() ? "" : ", ") + mm(orients_[k].deg);
    std::string usable;
    for (const NestBin& b : stock)
      usable += (usable.empty() ? "" : ", ") +
                (strip_ ? "a strip " + mm(b.height_mm - 2 * options_.margin_mm) + " mm high (height " +
                              mm(b.height_mm) + " mm)"
                        : mm(b.width_mm - 2 * options_.margin_mm) + " x " + mm(b.height_mm - 2 * options_.margin_mm) +
                              " mm (sheet " + (b.name.empty() ? "" : b.name + ", ") + mm(b.width_mm) + " x " +
                              mm(b.height_mm) + " mm)");
    throw Error(ExitCode::layout_failed,
                "nesting: part " + std::to_string(i) + " (" + mm(w) + " x " + mm(h) +
                    " mm) does not fit the usable area of " + usable + " with a margin of " +
                    mm(options_.margin_mm) + " mm in any allowed rotation (" + rots +
                    " deg): use larger sheets, a smaller margin, or scale the model down");
  }

  // Barriers between sheets laid edge to edge: a part's nesting shape (grown by half the spacing,
  // less kEps) touching one keeps more than the margin from the sheet's edge.
  if (!strip_)
    for (Kind& k : kinds_) {
      const cInt b = cInt(std::llround(std::max(0.0, options_.margin_mm - options_.spacing_mm / 2) * scale_)) + 2 * kEps;
      Orient o;
      o.type = -1;
      o.canon = int(orients_.size());
      o.pieces = {Path{{-b, -k.h}, {b, -k.h}, {b, 2 * k.h}, {-b, 2 * k.h}}};
      o.box = {-b, -k.h, b, 2 * k.h};
      k.barrier = int(orients_.size());
      orients_.push_back(std::move(o));
    }

  // Keep-out regions of remnants: orients of their own, grown so that a part's nesting shape
  // (grown by half the spacing) touching one keeps the margin from it.
  if (!strip_) {
    const double grow = std::max(0.0, options_.margin_mm - options_.spacing_mm / 2) * scale_ - double(kEps);
    for (std::size_t b = 0; b < stock.size(); ++b) {
      Kind& k = kinds_[b];
      Paths inside;  // the true keep-out regions within the usable rectangle (for its area)
      for (const PolygonWithHoles& region : stock[b].keep_out) {
        if (region.outer.size() < 3) continue;
        Paths paths;
        Path outer = to_path(region.outer, {0, 0}, 0, scale_);
        if (CL::Area(outer) < 0) std::reverse(outer.begin(), outer.end());
        paths.push_back(outer);
        for (const Ring& h : region.holes) {
          Path hp = to_path(h, {0, 0}, 0, scale_);
          if (hp.size() < 3) continue;
          if (CL::Area(hp) > 0) std::reverse(hp.begin(), hp.end());
          paths.push_back(hp);
        }
        inside.insert(inside.end(), paths.begin(), paths.end());
        Orient o;
        o.type = -1;
        o.canon = int(orients_.size());
        const Box rb = bounds(paths);
        const double size = double(std::max(rb.maxx - rb.minx, rb.maxy - rb.miny));
        double t = kSimplifyRel * size;
        for (int attempt = 0;; ++attempt) {
          o.pieces = convex_pieces(grow_and_simplify(paths, grow + t, t));
          if (o.pieces.size() <= 4 * kMaxPieces || attempt == 6) break;
          t *= 2;
        }
        if (o.pieces.empty()) continue;
        o.box = rb;
        k.keep_out.push_back({-1, int(orients_.size()), int(b), 0, 0});
        orients_.push_back(std::move(o));
      }
      if (!inside.empty()) {
        CL::Clipper c;
        c.AddPaths(inside, CL::ptSubject, true);
        const Rect& u = k.usable;
        c.AddPath(Path{{u.x0, u.y0}, {u.x1, u.y0}, {u.x1, u.y1}, {u.x0, u.y1}}, CL::ptClip, true);
        Paths cut;
        c.Execute(CL::ctIntersection, cut, CL::pftNonZero, CL::pftNonZero);
        double a = 0;
        for (const Path& p : cut) a += CL::Area(p);
        k.usable_area = std::max(0.0, k.usable_area - a);
        // The board it consumes: what of its rectangle is there (a remnant's holes are not).
        CL::Clipper whole;
        whole.AddPaths(inside, CL::ptSubject, true);
        whole.AddPath(Path{{0, 0}, {k.w, 0}, {k.w, k.h}, {0, k.h}}, CL::ptClip, true);
        Paths gone;
        whole.Execute(CL::ctIntersection, gone, CL::pftNonZero, CL::pftNonZero);
        double g = 0;
        for (const Path& p : gone) g += CL::Area(p);
        k.board_area = std::max(0.0, k.board_area - g);
      }
    }
  }
  // The bottom-left fill's sheets: every one available, in the stock's order.
  seq_.clear();
  for (std::size_t b = 0; b < kinds_.size(); ++b) {
    const int c = kinds_[b].count < 0 ? int(std::max<std::size_t>(n, 1)) : kinds_[b].count;
    for (int r = 0; r < c; ++r) seq_.push_back(int(b));
  }

  const std::size_t O = orients_.size();
  for (Orient& o : orients_) {
    Paths all(o.pieces.begin(), o.pieces.end());
    o.nbox = bounds(all);
  }
  if (std::getenv("CRDBRD_NEST_DEBUG")) {
    std::size_t pieces = 0, canon = 0;
    for (const Orient& o : orients_) pieces += o.pieces.size(), canon += o.canon == int(&o - orients_.data());
    std::fprintf(stderr, "nester: %zu orients (%zu canonical), %.1f convex pieces each\n", O, canon, double(pieces) / double(O));
  }
  nfp_flags_ = std::make_unique<std::once_flag[]>(O * O);
  nfp_ready_ = std::make_unique<std::atomic<bool>[]>(O * O);
  nfp_cache_.resize(O * O);
  // Canonical NFPs: (canonical orient A, canonical orient B, quarter turns of B relative to A).
  canon_flags_ = std::make_unique<std::once_flag[]>(O * O * 4);
  canon_cache_.resize(O * O * 4);
}

const Nfp& Nester::nfp(int fixed, int moving) {
  const std::size_t k = std::size_t(fixed) * orients_.size() + std::size_t(moving);
  if (nfp_ready_[k].load(std::memory_order_acquire)) return nfp_cache_[k];
  std::call_once(nfp_flags_[k], [&] {
    Nfp& n = nfp_cache_[k];
    const Orient &A = orients_[fixed], &B = orients_[moving];
    if (B.canon >= 0 && B.quarter >= 0 && A.quarter >= 0 && orients_[B.canon].quarter == 0) {
      // NFP(R A, R B') = R NFP(A, B'): compute (or reuse) it in A's canonical frame.
      const int rel = (B.quarter - A.quarter + 4) % 4;
      const std::size_t O = orients_.size();
      const std::size_t ck = (std::size_t(A.canon) * O + std::size_t(B.canon)) * 4 + std::size_t(rel);
      std::call_once(canon_flags_[ck], [&] {
        std::vector<Path> moving_pieces;
        for (const Path& p : orients_[B.canon].pieces) moving_pieces.push_back(quarter_turn(p, rel));
        Nfp& c = canon_cache_[ck];
        c.paths = no_fit_polygon(orients_[A.canon].pieces, moving_pieces);
      });
      for (const Path& p : canon_cache_[ck].paths) n.paths.push_back(quarter_turn(p, A.quarter));
    } else {
      n.paths = no_fit_polygon(A.pieces, B.pieces);
    }
    n.box = bounds(n.paths);
    for (const Path& p : n.paths) {
      n.ring_box.push_back(bounds(p));
      n.ring_sign.push_back(CL::Area(p) >= 0 ? 1 : -1);
    }
    for (std::size_t r = 0; r < n.paths.size(); ++r) {
      const Path& P = n.paths[r];
      for (std::size_t q = 0, l = P.size() - 1; q < P.size(); l = q++) n.edges.push_back({P[l], P[q], int(r)});
    }
    n.slabs = int(std::clamp<std::size_t>(n.edges.size() / 8, 1, 128));
    n.sy0 = n.box.miny;
    n.sh = std::max<cInt>(1, (n.box.maxy - n.box.miny + n.slabs) / n.slabs);
    auto slab = [&](cInt y) { return int(std::clamp<cInt>((y - n.sy0) / n.sh, 0, n.slabs - 1)); };
    n.slab_start.assign(std::size_t(n.slabs) + 1, 0);
    for (const Nfp::Edge& e : n.edges)
      for (int j = slab(std::min(e.a.Y, e.c.Y)); j <= slab(std::max(e.a.Y, e.c.Y)); ++j) ++n.slab_start[std::size_t(j) + 1];
    for (int j = 0; j < n.slabs; ++j) n.slab_start[std::size_t(j) + 1] += n.slab_start[std::size_t(j)];
    n.slab_edges.resize(n.slab_start.back());
    std::vector<std::uint32_t> fill(n.slab_start.begin(), n.slab_start.end() - 1);
    for (std::size_t e = 0; e < n.edges.size(); ++e)
      for (int j = slab(std::min(n.edges[e].a.Y, n.edges[e].c.Y)); j <= slab(std::max(n.edges[e].a.Y, n.edges[e].c.Y)); ++j)
        n.slab_edges[fill[std::size_t(j)]++] = std::uint32_t(e);
    nfp_ready_[k].store(true, std::memory_order_release);
  });
  return nfp_cache_[k];
}

}  // namespace crdbrd::layout::nest_detail
