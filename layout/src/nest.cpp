/// \file nest.cpp
/// The nester: concave parts with holes onto sheets or a strip, without overlap.
///
/// Method. Everything runs on Clipper's 64-bit integer grid, where booleans are exact:
///  - Each part, in each allowed rotation, is grown by spacing/2 (holes shrink by as much). Only
///    ever on the safe side (the nesting shape always contains the part plus spacing/2), it is
///    then simplified: slits and concavities too narrow for any part are filled (a mitred
///    closing, with a spacing only), and outlines with many vertices are grown a little more and
///    Douglas–Peucker-simplified within that growth (coarser while the part needs more than
///    kMaxPieces convex pieces). It is then cut into convex pieces (ear clipping +
///    Hertel–Mehlhorn; holes are cut open first).
///  - The no-fit polygon NFP(A, B) = A ⊕ (−B) is the union of the convex sums of the pieces: exact,
///    with its real holes and concavities, so a part can slide into a notch, a concavity or a hole
///    of another. NFPs depend only on (shape, rotation, shape, rotation), never on positions, and
///    are cached (lazily, once, thread-safely); quarter-turn rotations of a part are exact integer
///    rotations, so NFP(R A, R B) = R NFP(A, B) is computed once per relative rotation.
///  - Placing a part: feasible reference positions = inner-fit rectangle of the usable sheet minus
///    the union of the NFPs of the parts already there (Clipper differences over x windows from
///    the left, each with only the NFPs that reach into it, starting where the previous part of
///    that shape found nothing: feasible sets only shrink; strip: a layout keeps these bounds per
///    position, so a candidate that re-places from position k starts from the base's bounds at k;
///    vertices of an NFP beyond one side of the window are dropped, keeping the first and the last
///    of each run, which changes nothing inside it). The part goes to the bottom-left-most
///    feasible vertex (least x of its left edge, then least y) over its allowed rotations. Sheets
///    are filled first-fit: the first sheet where the part fits.
///  - A search over the order and the rotations of the parts: late-acceptance hill climbing over
///    swap / insert / rotate moves (moves between identical parts are skipped); each step
///    evaluates a fixed-size batch of candidates in parallel and keeps the best; after a long
///    stall it restarts from the best, shaken. It starts from the best of a few greedy orders
///    (area, extent descending); a candidate re-places only from its first changed position on.
///    Sheets: the score is (sheet count, area on the last sheet, ...). Strip: the search looks for
///    a layout that fits a target length 1% (later less) shorter than the best so far, scoring
///    the area that does not fit (placed after the rest), which guides it much better than the
///    length alone. A candidate that could not be accepted anyway (more area left over than both
///    the current layout and the late-acceptance entry) stops decoding as soon as that is certain.
///    Half of the strip moves target a part that did not fit: it moves earlier in the order or
///    swaps with a smaller placed part.
///  - Strip, the last kOmShare of the budget: overlap minimisation from the best layout (see
///    compress(): shorten the strip by a slice, then separate the parts again by guided local
///    search on a loss from their penetration depths, measured on the same cached NFPs; a failed
///    separation is kept in a pool and disrupted rather than given up). Each separation pass runs
///    kWorkers workers from the same state, one per thread, and keeps the best. Its layouts are
///    checked exactly before they are used.
/// Why not libnest2d: it overlaps concave parts (it nests convex hulls or gets NFPs of concave
/// shapes wrong), which would cut slits through neighbouring tiles; here every NFP is exact.
///
/// Degenerate fits (a part that fills a gap exactly) would leave a feasible region of zero area,
/// which Clipper drops; so the nesting shapes are shrunk by kEps grid units and the inner-fit
/// rectangle grown by as much (positions are then clamped back into the true inner-fit
/// rectangle): two parts may overlap by at most ~2 kEps grid units (4e-4 mm on sheets).
///
/// Determinism: the search draws its moves from a generator seeded by (seed, step, candidate), a
/// batch has a fixed size whatever the thread count and ties go to the lowest index, so the result
/// depends only on the seed and max_evaluations (unless time_limit_s stops the search first); the
/// switch to overlap minimisation comes at kOmShare of the evaluations (or of the time), each of its
/// moves counts as an evaluation, its workers have fixed seeds and the best pass is chosen by its
/// loss (ties: the first worker), whoever ran it.
#include "crdbrd/layout/nest.hpp"

#include <algorithm>
#include <atomic>
#include <barrier>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <mutex>
#include <numbers>
#include <numeric>
#include <random>
#include <sstream>
#include <thread>

#include "crdbrd/planner/error.hpp"
#include "nest_geometry.hpp"

namespace crdbrd::layout {

namespace {

namespace CL = ClipperLib;
using namespace nestgeo;

constexpr cInt kEps = 2;            // grid units of tolerance for exact fits (see the top)
constexpr int kBatch = 4;        // candidates per search step (fixed: determinism)
constexpr int kHistory = 12;     // late-acceptance history length
constexpr int kStall = 40;
// Strip: percent of the search moves that move a part that did not fit the target length.
constexpr int kTargeted = 50;
constexpr long kKick = 300;      // steps without a new best before a restart from the best, shaken
// Overlap minimisation (strip, see compress()).
constexpr double kOmShare = 0.9;     // share of the budget (time and evaluations) it gets
constexpr int kWorkers = 2;          // separation workers per pass (the best pass is kept)
constexpr double kExploreShare = 0.8;  // of its budget: exploration, the rest compression
constexpr double kExploreStep = 0.001;  // exploration: shrink after a success, share of the length
constexpr double kCompressFrom = 0.0005, kCompressTo = 0.00001;  // compression slices, same
constexpr int kExploreNoImprove = 200, kExploreStrikes = 3;  // separation: passes without gain, strikes
constexpr int kCompressNoImprove = 100, kCompressStrikes = 5;
constexpr int kContainerSamples = 50;  // samples per move over the whole strip
constexpr int kFocusSamples = 25;      // samples per move within the part's size around it
constexpr int kDescents = 3;           // best samples refined by coordinate descent
constexpr double kUnique = 0.05;       // samples closer than this x least extent are the same
constexpr double kCoarse0 = 0.25, kCoarse1 = 0.02;  // descent steps (x least extent): first
constexpr double kFine0 = 0.01, kFine1 = 0.001;     // and final refinement
constexpr double kStepUp = 1.1, kStepDown = 0.5;    // descent step on success / failure
constexpr double kWeightMin = 1.2, kWeightMax = 2.0;  // weight growth of an overlapping pair
constexpr double kWeightDecay = 0.95;                 // and decay of the others (never below 1)
constexpr double kEpsDiam = 0.01;      // least loss of an overlap, x the larger diameter
constexpr double kLargeShare = 0.75;   // disruption: large parts make up this share of the area
constexpr double kPoolSpread = 0.25;   // pool choice: |N(0, this)| x pool size
constexpr std::size_t kPool = 32;      // failed layouts kept at one length
constexpr double kSimplifyRel = 4e-4;  // simplification tolerance / part size
constexpr std::size_t kSimplifyAbove = 24;  // vertices; fewer: exact shape
constexpr std::size_t kMaxPieces = 20;      // convex pieces per part before it is coarsened

using Clock = std::chrono::steady_clock;

Vec2 rotate(Vec2 p, double deg) {
  double d = std::fmod(deg, 360.0);
  if (d < 0) d += 360;
  if (d == 0) return p;
  if (d == 90) return {-p.y, p.x};
  if (d == 180) return {-p.x, -p.y};
  if (d == 270) return {p.y, -p.x};
  const double a = deg * std::numbers::pi / 180.0;
  const double c = std::cos(a), s = std::sin(a);
  return {c * p.x - s * p.y, s * p.x + c * p.y};
}

/// One part type in one rotation, in grid units, with its reference point at the origin.
struct Orient {
  double deg = 0;
  Box box;                   // the true (rotated) part
  Box nbox;                  // its nesting shape (the pieces' bounds)
  double maxx_mm = 0;        // true rotated extent to the right of the reference, mm
  std::vector<Path> pieces;  // convex pieces of the nesting shape
  int canon = -1;            // the orient of the same type these pieces are an exact quarter-turn
  int quarter = 0;           // rotation of: pieces = R(90 deg * quarter) canon.pieces; -1: not so
  int type = 0;
};

IntPoint quarter_turn(IntPoint p, int q) {
  switch (q & 3) {
    case 1: return {-p.Y, p.X};
    case 2: return {-p.X, -p.Y};
    case 3: return {p.Y, -p.X};
    default: return p;
  }
}
Path quarter_turn(const Path& path, int q) {
  Path out(path.size());
  for (std::size_t i = 0; i < path.size(); ++i) out[i] = quarter_turn(path[i], q);
  return out;
}
// Quarter turns from `from` to `to` degrees, or -1 when that is not a multiple of 90.
int quarters(double from, double to) {
  const double q = (to - from) / 90.0;
  const double r = std::round(q);
  if (std::abs(q - r) > 1e-12) return -1;
  return int(((long long)r % 4 + 4) % 4);
}

struct Nfp {
  Paths paths;
  Box box;
  std::vector<Box> ring_box;          // per path
  std::vector<signed char> ring_sign;  // per path: +1 outer (counter-clockwise), -1 hole
};

struct Placed {
  int item = 0, orient = 0, sheet = 0;  // sheet -1: deferred (did not fit the target length)
  cInt x = 0, y = 0;
};

struct Score {
  int sheets = 0;
  double a = 0, b = 0;
  friend bool operator<(const Score& l, const Score& r) {
    if (l.sheets != r.sheets) return l.sheets < r.sheets;
    if (l.a != r.a) return l.a < r.a;
    return l.b < r.b;
  }
  friend bool operator<=(const Score& l, const Score& r) { return !(r < l); }
};

struct Genome {
  std::vector<int> order;  // items in placement order
  std::vector<int> rot;    // per item: index into its rotations, or -1 = best of all
};

struct Layout {
  Genome genome;
  std::vector<Placed> placed;    // in placement order, one per item (sheet -1: deferred)
  std::vector<Placed> deferred;  // strip: the parts that did not fit the target length, placed after
  cInt target = 0;               // strip: the length the layout was decoded for
  // Strip: before part k is placed, no feasible position of orient o lies left of
  // lower[k * orients + o] (see best_position); a decode from k on starts from there.
  std::vector<cInt> lower;
  Score score;
  bool valid = false;
  bool rejected = false;  // strip: decode stopped, the score would have exceeded its bound
};

class Nester {
 public:
  Nester(const std::vector<NestItem>& items, bool strip, double width_mm, double height_mm,
         const NestOptions& options)
      : items_(items), strip_(strip), options_(options) {
    prepare(width_mm, height_mm);
  }

  Layout run(long& evaluations);
  double scale() const { return scale_; }
  const Orient& orient(int o) const { return orients_[o]; }
  Vec2 center(int item) const { return centers_[item]; }

 private:
  void prepare(double width_mm, double height_mm);
  const Nfp& nfp(int fixed, int moving);
  bool best_position(int o, const std::vector<const Placed*>& on_sheet, cInt xmax, IntPoint& pos,
                     cInt& lower);
  bool decode(Layout& out, const Layout* base, std::size_t from, const Clock::time_point* deadline,
              const Score* reject_above = nullptr);
  bool fits_length(const Orient& o, cInt xmax) const {
    return xmax - margin_ - (o.box.maxx - o.box.minx) >= -1;
  }
  Genome mutate(const Genome& g, std::mt19937_64& rng, std::size_t& first,
                const Layout* layout = nullptr) const;
  bool fits_empty(const Orient& o) const;
  // Overlap minimisation (strip): see compress().
  double penetration(int fixed, int moving, cInt tx, cInt ty);
  Layout compress(const Layout& start, long budget, Clock::time_point deadline, std::uint64_t seed,
                  int workers, int threads, long& used);

  const std::vector<NestItem>& items_;
  bool strip_;
  NestOptions options_;
  double scale_ = 1e4;
  cInt W_ = 0, H_ = 0, margin_ = 0;
  std::vector<Orient> orients_;
  std::vector<std::vector<int>> item_orients_;
  std::vector<int> item_type_;
  std::vector<double> item_area_;  // grid units squared, true shape
  std::vector<Vec2> centers_;      // mm: internal frame = item frame shifted by -center
  double usable_area_ = 0;
  std::unique_ptr<std::once_flag[]> nfp_flags_, canon_flags_;
  std::unique_ptr<std::atomic<bool>[]> nfp_ready_;  // fast path past nfp_flags_ once computed
  std::vector<Nfp> nfp_cache_, canon_cache_;
};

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

void Nester::prepare(double width_mm, double height_mm) {
  const std::size_t n = items_.size();
  // Grid scale: keep every coordinate well inside Clipper's fast 62-bit range (|v| < 1e9).
  double extent = std::max(width_mm, height_mm);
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
  H_ = cInt(std::llround(height_mm * scale_));
  W_ = strip_ ? cInt(std::llround((row + 2 * options_.margin_mm) * scale_))
              : cInt(std::llround(width_mm * scale_));
  usable_area_ = double(W_ - 2 * margin_) * double(H_ - 2 * margin_);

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
  // Every part must fit an empty sheet in some rotation.
  for (std::size_t i = 0; i < n; ++i) {
    bool ok = false;
    for (int o : item_orients_[i]) ok = ok || fits_empty(orients_[o]);
    if (ok) continue;
    const Orient& o = orients_[item_orients_[i][0]];
    const double w = double(o.box.maxx - o.box.minx) / scale_, h = double(o.box.maxy - o.box.miny) / scale_;
    std::string rots;
    for (int k : item_orients_[i]) rots += (rots.empty() ? "" : ", ") + mm(orients_[k].deg);
    const std::string usable =
        strip_ ? "a strip " + mm(height_mm - 2 * options_.margin_mm) + " mm high"
               : mm(width_mm - 2 * options_.margin_mm) + " x " + mm(height_mm - 2 * options_.margin_mm) + " mm";
    throw Error(ExitCode::layout_failed,
                "nesting: part " + std::to_string(i) + " (" + mm(w) + " x " + mm(h) +
                    " mm) does not fit the usable area of " + usable + " (sheet " +
                    (strip_ ? "height " + mm(height_mm) : mm(width_mm) + " x " + mm(height_mm)) +
                    " mm, margin " + mm(options_.margin_mm) + " mm) in any allowed rotation (" +
                    rots + " deg): use larger sheets, a smaller margin, or scale the model down");
  }

  const std::size_t O = orients_.size();
  for (Orient& o : orients_) {
    Paths all(o.pieces.begin(), o.pieces.end());
    o.nbox = bounds(all);
  }
  nfp_flags_ = std::make_unique<std::once_flag[]>(O * O);
  nfp_ready_ = std::make_unique<std::atomic<bool>[]>(O * O);
  nfp_cache_.resize(O * O);
  // Canonical NFPs: (canonical orient A, canonical orient B, quarter turns of B relative to A).
  canon_flags_ = std::make_unique<std::once_flag[]>(O * O * 4);
  canon_cache_.resize(O * O * 4);
}

bool Nester::fits_empty(const Orient& o) const {
  const bool fx = (W_ - 2 * margin_) - (o.box.maxx - o.box.minx) >= -1;
  const bool fy = (H_ - 2 * margin_) - (o.box.maxy - o.box.miny) >= -1;
  return fx && fy;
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
    nfp_ready_[k].store(true, std::memory_order_release);
  });
  return nfp_cache_[k];
}

// The bottom-left-most feasible reference position of orient o among the parts on a sheet.
// `lower`: no feasible position lies left of it (the feasible set only shrinks as parts are
// added, so a decode passes back what it learnt); updated on return.
bool Nester::best_position(int o, const std::vector<const Placed*>& on_sheet, cInt xmax,
                           IntPoint& pos, cInt& lower) {
  const Orient& ori = orients_[o];
  if (!fits_empty(ori) || !fits_length(ori, xmax)) return false;
  // True inner-fit rectangle [x0, x1] x [y0, y1] (may be empty by rounding: x1 = x0 - 1).
  const cInt x0 = margin_ - ori.box.minx, x1 = std::max(x0, xmax - margin_ - ori.box.maxx);
  const cInt y0 = margin_ - ori.box.miny, y1 = std::max(y0, H_ - margin_ - ori.box.maxy);
  if (on_sheet.empty()) {
    pos = {x0, y0};
    return true;
  }
  struct Near {
    const Nfp* nfp;
    cInt dx, dy;
  };
  std::vector<Near> near;
  near.reserve(on_sheet.size());
  for (const Placed* p : on_sheet) {
    const Nfp& n = nfp(p->orient, o);
    if (n.box.maxx + p->x <= x0 - kEps || n.box.minx + p->x >= x1 + kEps ||
        n.box.maxy + p->y <= y0 - kEps || n.box.miny + p->y >= y1 + kEps)
      continue;
    near.push_back({&n, p->x, p->y});
  }
  // Scan windows of x from the left: the first window with a feasible point holds the answer.
  // Each difference only takes the NFPs that reach into its window (far cheaper on long strips).
  const cInt step = std::max<cInt>(2 * (ori.box.maxx - ori.box.minx), 64 * kEps);
  cInt a = std::clamp(lower, x0, x1);
  bool found = false;
  Paths clip, feasible;
  for (;;) {
    const cInt b = std::min(x1, a + step);
    const Box win{a - kEps, y0 - kEps, b + kEps, y1 + kEps};
    clip.clear();
    for (const Near& q : near) {
      const Nfp& n = *q.nfp;
      if (n.box.maxx + q.dx <= win.minx || n.box.minx + q.dx >= win.maxx ||
          n.box.maxy + q.dy <= win.miny || n.box.miny + q.dy >= win.maxy)
        continue;
      for (const Path& path : n.paths) append_cropped(clip, path, q.dx, q.dy, win);
    }
    if (clip.empty()) {
      pos = {win.minx, win.miny};
      found = true;
    } else {
      CL::Clipper c;
      c.AddPath(Path{{win.minx, win.miny}, {win.maxx, win.miny}, {win.maxx, win.maxy}, {win.minx, win.maxy}},
                CL::ptSubject, true);
      c.AddPaths(clip, CL::ptClip, true);
      feasible.clear();
      c.Execute(CL::ctDifference, feasible, CL::pftNonZero, CL::pftNonZero);
      for (const Path& path : feasible)
        for (const IntPoint& v : path)
          if (!found || v.X < pos.X || (v.X == pos.X && v.Y < pos.Y)) pos = v, found = true;
    }
    if (found || b >= x1) break;
    a = b;
  }
  lower = found ? pos.X - kEps : x1;
  if (!found) return false;
  pos.X = std::clamp(pos.X, x0, x1);
  pos.Y = std::clamp(pos.Y, y0, y1);
  return true;
}

// reject_above (strip only): once the area that does not fit the target exceeds its, the score
// can only be worse; the decode stops there (true, with rejected set and valid not).
bool Nester::decode(Layout& out, const Layout* base, std::size_t from,
                    const Clock::time_point* deadline, const Score* reject_above) {
  const std::size_t n = items_.size();
  out.placed.clear();
  out.deferred.clear();
  out.valid = false;
  out.rejected = false;
  if (base) {
    out.placed.assign(base->placed.begin(), base->placed.begin() + long(from));
    // The prefix decodes alike, but identical parts may have swapped: take the genome's ids.
    for (std::size_t k = 0; k < from; ++k) out.placed[k].item = out.genome.order[k];
  } else {
    from = 0;
  }
  const cInt xmax = strip_ && out.target > 0 ? out.target : W_;
  std::vector<std::vector<const Placed*>> sheets;
  std::vector<double> used;
  out.placed.reserve(n);
  out.deferred.reserve(n);
  for (const Placed& p : out.placed) {
    if (p.sheet < 0) continue;
    if (p.sheet >= int(sheets.size())) sheets.resize(p.sheet + 1), used.resize(p.sheet + 1, 0);
    sheets[p.sheet].push_back(&p);
    used[p.sheet] += item_area_[p.item];
  }
  if (sheets.empty()) sheets.emplace_back(), used.push_back(0);
  static const std::vector<const Placed*> kEmpty;
  // Per sheet and orient: no feasible position left of this x (see best_position).
  std::vector<std::vector<cInt>> lower;
  const std::size_t O = orients_.size();
  if (strip_) {
    // The prefix is the base's: so are its lower bounds (the feasible sets only shrink).
    out.lower.resize(n * O);
    if (base && base->lower.size() == n * O && from < n) {
      std::copy(base->lower.begin(), base->lower.begin() + long(from * O), out.lower.begin());
      lower.emplace_back(base->lower.begin() + long(from * O), base->lower.begin() + long((from + 1) * O));
    }
  }
  // Places `item` on the first sheet where it fits; false if none (strip: within xmax).
  auto place = [&](int item, cInt bound, Placed& best) {
    std::vector<int> choices;
    if (out.genome.rot[item] < 0) choices = item_orients_[item];
    else choices = {item_orients_[item][out.genome.rot[item]]};
    bool found = false;
    std::pair<cInt, cInt> best_key;
    for (int pass = 0; pass < 2 && !found; ++pass) {
      if (pass == 1) {  // the chosen rotation cannot fit at all (another one can): try all
        bool any = false;
        for (int o : choices) any = any || (fits_empty(orients_[o]) && fits_length(orients_[o], bound));
        if (any || choices.size() == item_orients_[item].size()) break;
        choices = item_orients_[item];
      }
      for (std::size_t s = 0; s <= sheets.size() && !found; ++s) {
        if (strip_ && s > 0) break;
        if (s < sheets.size() && !strip_ && used[s] + item_area_[item] > usable_area_ * 1.0001) continue;
        const auto& on = s < sheets.size() ? sheets[s] : kEmpty;
        if (lower.size() <= s) lower.resize(s + 1, std::vector<cInt>(orients_.size(), -(cInt(1) << 60)));
        for (int o : choices) {
          IntPoint pos;
          if (!best_position(o, on, bound, pos, lower[s][std::size_t(o)])) continue;
          const std::pair<cInt, cInt> key{pos.X + orients_[o].box.minx, pos.Y + orients_[o].box.miny};
          if (!found || key < best_key) {
            best_key = key;
            best = {item, o, int(s), pos.X, pos.Y};
            found = true;
          }
        }
      }
    }
    return found;
  };
  auto commit = [&](const Placed& p) {
    if (p.sheet >= int(sheets.size())) sheets.emplace_back(), used.push_back(0);
    sheets[p.sheet].push_back(&p);
    used[p.sheet] += item_area_[p.item];
  };
  // The area that did not fit so far, summed in the order the score sums it (same rounding).
  double unfit = 0;
  for (const Placed& p : out.placed)
    if (p.sheet < 0) unfit += item_area_[p.item];
  const bool may_reject = strip_ && reject_above;
  for (std::size_t k = from; k < n; ++k) {
    if (deadline && Clock::now() > *deadline) return false;
    const int item = out.genome.order[k];
    if (strip_) {
      if (lower.empty()) lower.emplace_back(O, -(cInt(1) << 60));
      std::copy(lower[0].begin(), lower[0].end(), out.lower.begin() + long(k * O));
    }
    Placed best;
    if (place(item, xmax, best)) {
      out.placed.push_back(best);
      commit(out.placed.back());
    } else {
      if (!strip_) return false;  // cannot happen: prepare() checked every part fits a sheet
      Placed d;
      d.item = item;
      d.sheet = -1;
      out.placed.push_back(d);
      unfit += item_area_[item];
      if (may_reject && unfit > reject_above->a) {
        out.rejected = true;
        return true;
      }
    }
  }
  // Strip: what did not fit the target length goes into the unbounded strip, in order.
  for (const Placed& p : out.placed) {
    if (p.sheet >= 0) continue;
    if (deadline && Clock::now() > *deadline) return false;
    Placed best;
    if (!place(p.item, W_, best)) return false;
    out.deferred.push_back(best);
    commit(out.deferred.back());
  }
  // Score.
  Score sc;
  if (strip_) {
    sc.sheets = 1;
    for (const auto* list : {&out.placed, &out.deferred})
      for (const Placed& p : *list) {
        if (p.sheet < 0) {
          sc.a += item_area_[p.item];
          continue;
        }
        sc.b = std::max(sc.b, double(p.x + orients_[p.orient].box.maxx));
      }
  } else {
    sc.sheets = int(sheets.size());
    for (const Placed& p : out.placed) {
      const double right = double(p.x + orients_[p.orient].box.maxx);
      if (p.sheet == sc.sheets - 1) sc.a += item_area_[p.item];
      sc.b += double(p.sheet) * double(W_) + right;
    }
  }
  out.score = sc;
  out.valid = true;
  return true;
}

std::uint64_t mix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

Genome Nester::mutate(const Genome& g, std::mt19937_64& rng, std::size_t& first,
                      const Layout* layout) const {
  Genome m = g;
  const std::size_t n = m.order.size();
  first = n;
  auto uni = [&](std::size_t k) { return std::size_t(rng() % k); };
  // Strip: the positions whose part did not fit the target length (the moves that can help most).
  std::vector<std::size_t> unfit;
  if (layout && layout->placed.size() == n)
    for (std::size_t k = 0; k < n; ++k)
      if (layout->placed[k].sheet < 0) unfit.push_back(k);
  // Two items decode alike when they have the same type and the same rotation gene.
  auto same = [&](const Genome& x, std::size_t i, const Genome& y, std::size_t j) {
    const int a = x.order[i], b = y.order[j];
    return item_type_[a] == item_type_[b] && x.rot[a] == y.rot[b];
  };
  for (int attempt = 0; attempt < 20 && first == n; ++attempt) {
  m = g;
  if (!unfit.empty() && uni(100) < kTargeted) {
    // A part that did not fit moves earlier (insert) or takes the place of a smaller placed part.
    const std::size_t i = unfit[uni(unfit.size())];
    if (i > 0) {
      std::size_t j = uni(i);
      if (uni(2) == 0) {
        const int v = m.order[i];
        m.order.erase(m.order.begin() + long(i));
        m.order.insert(m.order.begin() + long(j), v);
      } else {
        std::size_t jj = j;
        for (int t = 0; t < 8; ++t) {
          jj = uni(i);
          if (item_area_[m.order[jj]] < item_area_[m.order[i]]) break;
        }
        std::swap(m.order[i], m.order[jj]);
        j = jj;
      }
      if (uni(4) == 0) {  // and maybe a new rotation for it
        const int item = m.order[j];
        const int R = int(item_orients_[item].size());
        if (R > 1) m.rot[item] = int(uni(std::size_t(R) + 1)) - 1;
      }
      first = 0;
      while (first < n && same(g, first, m, first)) ++first;
      if (first < n) break;
      continue;
    }
  }
  const int moves = 1 + (uni(4) == 0 ? 1 : 0);
  for (int mv = 0; mv < moves; ++mv) {
    const std::size_t kind = uni(10);
    const std::size_t i = uni(n);
    if (kind < 3) {  // rotation of one part
      const int item = m.order[i];
      const int R = int(item_orients_[item].size());
      if (R > 1) {
        int r = int(uni(std::size_t(R) + 1)) - 1;  // -1 .. R-1
        if (r == m.rot[item]) r = r + 1 >= R ? -1 : r + 1;
        m.rot[item] = r;
        first = std::min(first, i);
        continue;
      }
    }
    if (n < 2) continue;
    std::size_t j;
    if (uni(2) == 0) {  // nearby
      const std::size_t d = 1 + uni(std::min<std::size_t>(4, n - 1));
      j = i + d < n ? i + d : (i >= d ? i - d : (i + 1) % n);
    } else {
      j = uni(n);
      if (j == i) j = (i + 1) % n;
    }
    if (kind < 7) std::swap(m.order[i], m.order[j]);
    else {  // move the part at i to position j
      const int v = m.order[i];
      m.order.erase(m.order.begin() + long(i));
      m.order.insert(m.order.begin() + long(j), v);
    }
  }
  // The first position that decodes differently (a swap of two identical parts changes nothing).
  first = 0;
  while (first < n && same(g, first, m, first)) ++first;
  }
  return m;
}

// How deep a part of orient `moving` with its reference at t (relative to a part of orient `fixed`)
// penetrates that part: the distance from t to the boundary of their no-fit polygon when t is
// inside it (the shortest translation that separates the two), else 0; 0 too within kEps of the
// boundary (the overlap the decoder allows as well). Inside / outside is exact on the grid.
double Nester::penetration(int fixed, int moving, cInt tx, cInt ty) {
  const Nfp& n = nfp(fixed, moving);
  if (tx <= n.box.minx || tx >= n.box.maxx || ty <= n.box.miny || ty >= n.box.maxy) return 0;
  // Winding number of t (crossings of the ray to its right; rings whose box misses t cannot
  // contain it).
  int winding = 0;
  for (std::size_t r = 0; r < n.paths.size(); ++r) {
    const Box& b = n.ring_box[r];
    if (!(tx > b.minx && tx < b.maxx && ty > b.miny && ty < b.maxy)) continue;
    const Path& P = n.paths[r];
    const std::size_t m = P.size();
    bool inside = false;
    for (std::size_t k = 0, l = m - 1; k < m; l = k++) {
      const IntPoint& a = P[l];
      const IntPoint& c = P[k];
      if ((a.Y > ty) == (c.Y > ty)) continue;
      if (a.X < tx && c.X < tx) continue;  // wholly left of t
      const std::int64_t ex = c.X - a.X, ey = c.Y - a.Y;
      const std::int64_t cr = ex * (ty - a.Y) - ey * (tx - a.X);  // |coordinates| < 2^30: no overflow
      if (ey > 0 ? cr > 0 : cr < 0) inside = !inside;
    }
    if (inside) winding += n.ring_sign[r];
  }
  if (winding <= 0) return 0;
  // Inside: the distance to the boundary (0 on it).
  double best2 = std::numeric_limits<double>::max();
  for (std::size_t r = 0; r < n.paths.size(); ++r) {
    const Box& b = n.ring_box[r];
    const double bx = double(std::max<cInt>({b.minx - tx, 0, tx - b.maxx}));
    const double by = double(std::max<cInt>({b.miny - ty, 0, ty - b.maxy}));
    if (bx * bx + by * by >= best2) continue;
    const Path& P = n.paths[r];
    const std::size_t m = P.size();
    for (std::size_t k = 0, l = m - 1; k < m; l = k++) {
      const IntPoint& a = P[l];
      const IntPoint& c = P[k];
      const std::int64_t ex = c.X - a.X, ey = c.Y - a.Y;
      const std::int64_t px = tx - a.X, py = ty - a.Y;
      const double dot = double(ex) * double(px) + double(ey) * double(py);
      const double len2 = double(ex) * double(ex) + double(ey) * double(ey);
      double d2;
      if (dot <= 0) d2 = double(px) * double(px) + double(py) * double(py);
      else if (dot >= len2) {
        const double qx = double(tx - c.X), qy = double(ty - c.Y);
        d2 = qx * qx + qy * qy;
      } else {
        const double crd = double(ex) * double(py) - double(ey) * double(px);
        d2 = crd * crd / len2;
      }
      best2 = std::min(best2, d2);
    }
  }
  // Within kEps of the boundary counts as touching, like the clamped positions of the decoder
  // (degenerate fits, see the top); this also covers t on the boundary.
  const double d = std::sqrt(best2);
  return d <= double(kEps) ? 0 : d;
}

// Overlap minimisation on a strip of fixed length (the scheme of Egeblad, Imamichi and, most
// directly, Gardeyn & Wauters' sparrow): the strip is shortened by removing a thin vertical slice
// at a random x (parts right of it move left), then the overlap is driven back to zero by moving
// one overlapping part at a time to the position of least weighted loss (sampled over the strip
// and around the part, the best few refined by coordinate descent, over its allowed rotations);
// pairs that stay overlapping weigh more and more (guided local search).
//  - Loss of an overlapping pair: (penetration depth + 1 % of the larger diameter) times the
//    geometric mean of the two parts' sizes (sqrt of area): a tiny overlap is never free, and an
//    overlap with a large part costs more than one with a small part that can move away.
//  - Exploration (the first kExploreShare of the budget): after a success the strip shrinks by
//    kExploreStep; a failed separation is kept in a pool of infeasible layouts of that length, and
//    the search goes on from one of them (biased to the least loss), disrupted by two large parts
//    of different shapes trading places (the parts lying on them move along). It never gives the
//    length back.
//  - Compression (the rest): from the shortest feasible layout, slices from kCompressFrom down to
//    kCompressTo of the length over the remaining budget; a failure goes back to that layout.
// Only a layout with no overlap at all (exact test on the NFPs) is ever returned.
Layout Nester::compress(const Layout& start, long budget, Clock::time_point deadline,
                        std::uint64_t seed, int workers, int threads, long& used) {
  used = 0;
  const std::size_t n = items_.size();
  struct P {
    int o;
    cInt x, y;
  };
  using State = std::vector<P>;
  // A separation worker's copy of the state, with its pair losses (ov, n x n), the index of its
  // parts by x (xs, see cost) and its own random draws.
  struct Work {
    State s;
    std::vector<double> ov;
    std::vector<std::pair<cInt, std::size_t>> xs;
    std::mt19937_64 rng;
    long moves = 0;
  };
  State cur(n);
  std::vector<char> have(n, 0);
  for (const auto* list : {&start.placed, &start.deferred})
    for (const Placed& p : *list)
      if (p.sheet >= 0) cur[p.item] = {p.orient, p.x, p.y}, have[p.item] = 1;
  for (std::size_t i = 0; i < n; ++i)
    if (!have[i]) return start;
  const auto t_start = Clock::now();
  auto right = [&](const State& s) {
    cInt r = 0;
    for (const P& p : s) r = std::max(r, p.x + orients_[p.o].box.maxx);
    return r;
  };
  std::mt19937_64 rng(seed);
  auto rint = [](std::mt19937_64& g, cInt a, cInt b) {
    return b <= a ? a : a + cInt(g() % std::uint64_t(b - a + 1));
  };
  // Inner-fit ranges of an orient for strip length len (right edges <= len).
  auto xr = [&](int o, cInt len) {
    const Orient& ori = orients_[o];
    const cInt x0 = margin_ - ori.box.minx;
    return std::pair<cInt, cInt>{x0, std::max(x0, len - ori.box.maxx)};
  };
  auto yr = [&](int o) {
    const Orient& ori = orients_[o];
    const cInt y0 = margin_ - ori.box.miny;
    return std::pair<cInt, cInt>{y0, std::max(y0, H_ - margin_ - ori.box.maxy)};
  };
  auto clamp_in = [&](P& p, cInt len) {
    const auto [x0, x1] = xr(p.o, len);
    const auto [y0, y1] = yr(p.o);
    p.x = std::clamp(p.x, x0, x1);
    p.y = std::clamp(p.y, y0, y1);
  };
  // Per part: size (sqrt of its area), diameter and least extent, grid units.
  std::vector<double> size(n), diam(n), min_dim(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Box& b = orients_[item_orients_[i][0]].box;
    size[i] = std::sqrt(item_area_[i]);
    diam[i] = std::hypot(double(b.maxx - b.minx), double(b.maxy - b.miny));
    min_dim[i] = double(std::min(b.maxx - b.minx, b.maxy - b.miny));
  }
  // Pair loss of a penetration depth d between parts i and j.
  std::vector<double> eps(n * n), pen(n * n);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j) {
      eps[i * n + j] = kEpsDiam * std::max(diam[i], diam[j]);
      pen[i * n + j] = std::sqrt(size[i] * size[j]);
    }
  auto loss = [&](std::size_t i, std::size_t j, double d) {
    return d > 0 ? (d + eps[i * n + j]) * pen[i * n + j] : 0.0;
  };
  std::vector<double> w(n * n, 1.0);  // guided-local-search weights, shared by the workers
  // Boxes of two placed orients apart (then so are the parts: no penetration)?
  auto apart = [&](int oi, cInt xi, cInt yi, const P& pj) {
    const Box& a = orients_[oi].nbox;
    const Box& b = orients_[pj.o].nbox;
    return xi + a.maxx <= pj.x + b.minx || xi + a.minx >= pj.x + b.maxx ||
           yi + a.maxy <= pj.y + b.miny || yi + a.miny >= pj.y + b.maxy;
  };
  auto pair_loss = [&](const State& s, std::size_t i, std::size_t j) {
    if (apart(s[i].o, s[i].x, s[i].y, s[j])) return 0.0;
    return loss(i, j, penetration(s[j].o, s[i].o, s[i].x - s[j].x, s[i].y - s[j].y));
  };
  auto recompute_row = [&](Work& k, std::size_t i) {
    for (std::size_t j = 0; j < n; ++j) {
      if (j == i) continue;
      const double v = pair_loss(k.s, i, j);
      k.ov[i * n + j] = k.ov[j * n + i] = v;
    }
  };
  auto recompute_all = [&](Work& k) {
    k.ov.assign(n * n, 0.0);
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = i + 1; j < n; ++j) k.ov[i * n + j] = k.ov[j * n + i] = pair_loss(k.s, i, j);
  };
  auto total = [&](const Work& k) {
    double t = 0;
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = i + 1; j < n; ++j) t += k.ov[i * n + j];
    return t;
  };
  auto weighted_total = [&](const Work& k) {
    double t = 0;
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = i + 1; j < n; ++j) t += w[i * n + j] * k.ov[i * n + j];
    return t;
  };
  // The parts of the state being separated, sorted by the left edge of their nesting box: a
  // query box meets only those from its left edge minus the widest box to its right edge.
  cInt widest = 0;
  for (const Orient& o : orients_) widest = std::max(widest, o.nbox.maxx - o.nbox.minx);
  auto left_key = [&](const P& p) { return p.x + orients_[p.o].nbox.minx; };
  auto index_all = [&](Work& k) {
    k.xs.resize(n);
    for (std::size_t i = 0; i < n; ++i) k.xs[i] = {left_key(k.s[i]), i};
    std::sort(k.xs.begin(), k.xs.end());
  };
  auto index_move = [&](Work& k, std::size_t i, const P& to) {
    auto& xs = k.xs;
    xs.erase(std::lower_bound(xs.begin(), xs.end(), std::pair<cInt, std::size_t>{left_key(k.s[i]), i}));
    const std::pair<cInt, std::size_t> e{left_key(to), i};
    xs.insert(std::lower_bound(xs.begin(), xs.end(), e), e);
    k.s[i] = to;
  };
  // Weighted loss of part i at (o, x, y) against all others; stops once at or above `cutoff`.
  auto cost = [&](const Work& k, std::size_t i, int o, cInt x, cInt y, double cutoff) {
    const State& s = k.s;
    const auto& xs = k.xs;
    double f = 0;
    const Box& nb = orients_[o].nbox;
    const cInt qa = x + nb.minx - widest, qb = x + nb.maxx;
    auto it = std::lower_bound(xs.begin(), xs.end(), std::pair<cInt, std::size_t>{qa, 0});
    for (; it != xs.end() && it->first < qb && f < cutoff; ++it) {
      const std::size_t j = it->second;
      if (j == i || apart(o, x, y, s[j])) continue;
      const double d = penetration(s[j].o, o, x - s[j].x, y - s[j].y);
      if (d > 0) f += w[i * n + j] * loss(i, j, d);
    }
    return f;
  };
  struct Sample {
    P p;
    double f;
  };
  // Moves part i of s to the position of least weighted loss found.
  auto move_item = [&](Work& k, std::size_t i, cInt len) {
    const State& s = k.s;
    std::mt19937_64& g = k.rng;
    const std::vector<int>& os = item_orients_[i];
    const P c = s[i];
    const double here = cost(k, i, c.o, c.x, c.y, std::numeric_limits<double>::max());
    if (here == 0) return;
    // The best kDescents samples, at least kUnique * least extent apart.
    const double unique = kUnique * min_dim[i];
    std::vector<Sample> top;
    top.reserve(kDescents + 1);
    auto bound = [&] { return top.size() < std::size_t(kDescents) ? std::numeric_limits<double>::max() : top.back().f; };
    auto report = [&](const P& p, double f) {
      if (f >= bound()) return;
      for (std::size_t t = 0; t < top.size(); ++t) {
        if (top[t].p.o == p.o && std::abs(double(top[t].p.x - p.x)) < unique &&
            std::abs(double(top[t].p.y - p.y)) < unique) {
          if (f < top[t].f) {
            top.erase(top.begin() + std::ptrdiff_t(t));
            break;
          }
          return;
        }
      }
      auto at = std::find_if(top.begin(), top.end(), [&](const Sample& t) { return f < t.f; });
      top.insert(at, {p, f});
      if (top.size() > std::size_t(kDescents)) top.pop_back();
    };
    auto eval = [&](P p, double cutoff) {
      clamp_in(p, len);
      return Sample{p, cost(k, i, p.o, p.x, p.y, cutoff)};
    };
    report(c, here);
    const Box& cb = orients_[c.o].box;
    const cInt hw = (cb.maxx - cb.minx) / 2, hh = (cb.maxy - cb.miny) / 2;
    for (int q = 0; q < kFocusSamples && top.front().f > 0; ++q) {
      const int o = os[g() % os.size()];
      const Sample t = eval({o, c.x + rint(g, -hw, hw), c.y + rint(g, -hh, hh)}, bound());
      report(t.p, t.f);
    }
    for (int q = 0; q < kContainerSamples && top.front().f > 0; ++q) {
      const int o = os[g() % os.size()];
      const auto [x0, x1] = xr(o, len);
      const auto [y0, y1] = yr(o);
      const Sample t = eval({o, rint(g, x0, x1), rint(g, y0, y1)}, bound());
      report(t.p, t.f);
    }
    // Coordinate descent: two candidates on a random axis (horizontal, vertical, diagonals), the
    // step grows on success and halves on failure (then the axis changes).
    auto descend = [&](Sample from, double step0, double limit) {
      double sx = step0, sy = step0;
      int axis = int(g() % 4);
      for (int it = 0; it < 1000 && from.f > 0 && (sx >= limit || sy >= limit); ++it) {
        const int dx = axis == 1 ? 0 : 1, dy = axis == 0 ? 0 : (axis == 3 ? -1 : 1);
        const cInt ax = cInt(std::llround(sx)) * dx, ay = cInt(std::llround(sy)) * dy;
        const Sample a = eval({from.p.o, from.p.x + ax, from.p.y + ay}, from.f);
        const Sample b = eval({from.p.o, from.p.x - ax, from.p.y - ay}, from.f);
        const Sample& m = b.f < a.f ? b : a;
        const bool better = m.f < from.f;
        if (m.f <= from.f) from = m;
        const double mul = better ? kStepUp : kStepDown;
        if (axis == 0) sx *= mul;
        else if (axis == 1) sy *= mul;
        else sx *= std::sqrt(mul), sy *= std::sqrt(mul);
        if (!better) axis = int(g() % 4);
      }
      return from;
    };
    const std::vector<Sample> starts = top;
    for (const Sample& t : starts) {
      if (top.front().f == 0) break;
      const Sample d = descend(t, kCoarse0 * min_dim[i], kCoarse1 * min_dim[i]);
      report(d.p, d.f);
    }
    Sample best = top.front();
    if (best.f > 0) best = descend(best, kFine0 * min_dim[i], std::max(1.0, kFine1 * min_dim[i]));
    index_move(k, i, best.p);
    recompute_row(k, i);
  };
  auto out_of_budget = [&](long limit, Clock::time_point until) {
    return used >= limit || Clock::now() > until;
  };
  // One pass: every overlapping part of k moved once, in random order.
  auto pass = [&](Work& k, cInt len) {
    std::vector<std::size_t> idx;
    for (std::size_t i = 0; i < n; ++i) {
      bool any = false;
      for (std::size_t j = 0; j < n && !any; ++j) any = k.ov[i * n + j] > 0;
      if (any) idx.push_back(i);
    }
    std::shuffle(idx.begin(), idx.end(), k.rng);
    for (std::size_t i : idx) move_item(k, i, len);
    k.moves += long(idx.size());
  };
  std::vector<Work> team(std::size_t(std::max(1, workers)));
  for (std::size_t t = 0; t < team.size(); ++t) team[t].rng.seed(mix(seed ^ mix(std::uint64_t(t) + 11)));
  // The workers each make a pass from m, on as many threads as there are (helpers kept for the
  // whole call, woken per pass); m becomes the one with the least weighted loss (ties: the
  // first), whatever the thread count.
  const int nt = std::min<int>(threads, int(team.size()));
  cInt pass_len = 0;
  std::atomic<std::size_t> next{0};
  bool stop = false;
  auto run_some = [&] {
    for (std::size_t t = next++; t < team.size(); t = next++) pass(team[t], pass_len);
  };
  std::barrier<> gate(nt);
  std::vector<std::jthread> helpers;
  for (int t = 1; t < nt; ++t)
    helpers.emplace_back([&] {
      for (;;) {
        gate.arrive_and_wait();  // a pass starts (or the call ends)
        if (stop) return;
        run_some();
        gate.arrive_and_wait();  // the pass is done
      }
    });
  struct Stop {
    std::barrier<>& gate;
    bool& stop;
    bool any;  // are there helpers to release?
    ~Stop() {
      if (!any) return;
      stop = true;
      gate.arrive_and_wait();
    }
  } stopper{gate, stop, nt > 1};
  auto team_pass = [&](Work& m, cInt len) {
    for (Work& k : team) k.s = m.s, k.ov = m.ov, k.xs = m.xs, k.moves = 0;
    pass_len = len;
    next = 0;
    if (nt > 1) gate.arrive_and_wait();
    run_some();
    if (nt > 1) gate.arrive_and_wait();
    std::size_t pick = 0;
    double best = std::numeric_limits<double>::max();
    for (std::size_t t = 0; t < team.size(); ++t) {
      used += team[t].moves;
      const double v = weighted_total(team[t]);
      if (v < best) best = v, pick = t;
    }
    std::swap(m.s, team[pick].s);
    std::swap(m.ov, team[pick].ov);
    std::swap(m.xs, team[pick].xs);
  };
  // Guided local search: drives the loss of m to zero within length len; false if it could not
  // (m is then the least-loss state found). The weights carry over between calls.
  auto separate = [&](Work& m, cInt len, int no_improve_limit, int strike_limit, long limit,
                      Clock::time_point until) {
    recompute_all(m);
    index_all(m);
    double min_loss = total(m);
    if (min_loss == 0) return true;
    State best_s = m.s;
    for (int strikes = 0; strikes < strike_limit;) {
      const double initial = total(m);
      for (int no_improve = 0; no_improve < no_improve_limit;) {
        if (out_of_budget(limit, until)) {
          m.s = best_s;
          return false;
        }
        team_pass(m, len);
        const double l = total(m);
        if (l == 0) return true;
        if (l < min_loss) {
          if (l < min_loss * 0.98) no_improve = 0;
          min_loss = l;
          best_s = m.s;
        } else {
          ++no_improve;
        }
        double max_loss = 0;
        for (double v : m.ov) max_loss = std::max(max_loss, v);
        for (std::size_t i = 0; i < n; ++i)
          for (std::size_t j = i + 1; j < n; ++j) {
            double& v = w[i * n + j];
            const double o = m.ov[i * n + j];
            v = std::max(1.0, v * (o > 0 ? kWeightMin + (kWeightMax - kWeightMin) * o / max_loss : kWeightDecay));
            w[j * n + i] = v;
          }
      }
      if (initial * 0.98 <= min_loss) ++strikes;
      else strikes = 0;
      m.s = best_s;
      recompute_all(m);
      index_all(m);
    }
    return false;
  };
  auto reset_weights = [&] { std::fill(w.begin(), w.end(), 1.0); };
  // s shortened from length L to len: a slice [cut, cut + L - len) removed at a random x.
  auto shrink = [&](const State& from, cInt L, cInt len) {
    State s = from;
    const cInt cut = rint(rng, 0, len);
    for (P& p : s) {
      const Orient& ori = orients_[p.o];
      if (p.x + (ori.box.minx + ori.box.maxx) / 2 > cut) p.x -= L - len;
      clamp_in(p, len);
    }
    return s;
  };
  // Is the point (px, py) inside part i of s (its nesting shape)?
  auto covers = [&](const State& s, std::size_t i, cInt px, cInt py) {
    const Orient& ori = orients_[s[i].o];
    const cInt x = px - s[i].x, y = py - s[i].y;
    if (x < ori.nbox.minx || x > ori.nbox.maxx || y < ori.nbox.miny || y > ori.nbox.maxy) return false;
    for (const Path& piece : ori.pieces) {
      bool in = true;
      for (std::size_t k = 0, l = piece.size() - 1; k < piece.size() && in; l = k++) {
        const double ex = double(piece[k].X - piece[l].X), ey = double(piece[k].Y - piece[l].Y);
        const double cr = ex * double(y - piece[l].Y) - ey * double(x - piece[l].X);
        in = cr >= 0;  // pieces are counter-clockwise
      }
      if (in) return true;
    }
    return false;
  };
  // Large parts: the biggest ones that make up kLargeShare of the total area.
  std::vector<std::size_t> large;
  {
    std::vector<std::size_t> by_area(n);
    std::iota(by_area.begin(), by_area.end(), std::size_t(0));
    std::stable_sort(by_area.begin(), by_area.end(),
                     [&](std::size_t a, std::size_t b) { return item_area_[a] > item_area_[b]; });
    double sum = 0, all = 0;
    for (std::size_t i = 0; i < n; ++i) all += item_area_[i];
    double cutoff = 0;
    for (std::size_t i : by_area) {
      sum += item_area_[i];
      if (sum > kLargeShare * all) {
        cutoff = item_area_[i];
        break;
      }
    }
    for (std::size_t i = 0; i < n; ++i)
      if (item_area_[i] >= cutoff) large.push_back(i);
  }
  // Two large parts of different shapes trade places; the parts whose reference point lies on one
  // of them move along with it.
  auto disrupt = [&](State& s, cInt len) {
    if (n < 2 || large.empty()) return;
    const std::size_t a = large[rng() % large.size()];
    std::vector<std::size_t> other;
    for (std::size_t b : large)
      if (std::abs(item_area_[b] - item_area_[a]) > 0.01 * item_area_[a] &&
          std::abs(diam[b] - diam[a]) > 0.01 * diam[a])
        other.push_back(b);
    if (other.empty())
      for (std::size_t b = 0; b < n; ++b)
        if (b != a) other.push_back(b);
    const std::size_t b = other[rng() % other.size()];
    std::vector<std::size_t> on_a, on_b;
    for (std::size_t k = 0; k < n; ++k) {
      if (k == a || k == b) continue;
      if (covers(s, a, s[k].x, s[k].y)) on_a.push_back(k);
      else if (covers(s, b, s[k].x, s[k].y)) on_b.push_back(k);
    }
    const cInt dx = s[b].x - s[a].x, dy = s[b].y - s[a].y;
    std::swap(s[a].x, s[b].x);
    std::swap(s[a].y, s[b].y);
    for (std::size_t k : on_a) s[k].x += dx, s[k].y += dy;
    for (std::size_t k : on_b) s[k].x -= dx, s[k].y -= dy;
    for (P& p : s) clamp_in(p, len);
  };

  cInt L = right(cur);
  State best_state = cur;
  cInt best_L = L;
  const long explore_budget = long(double(budget) * kExploreShare);
  const Clock::time_point explore_until = t_start + std::chrono::duration_cast<Clock::duration>((deadline - t_start) * kExploreShare);
  // Exploration.
  {
    struct Failed {
      State s;
      double loss;
    };
    std::vector<Failed> pool;
    cInt len = cInt(double(L) * (1 - kExploreStep));
    Work m;
    State& s = m.s;
    s = shrink(cur, L, len);
    reset_weights();
    while (!out_of_budget(explore_budget, explore_until)) {
      const bool ok = separate(m, len, kExploreNoImprove, kExploreStrikes, explore_budget, explore_until);
      if (ok) {
        cur = s;
        L = right(cur);
        best_state = cur, best_L = L;
        pool.clear();
        len = cInt(double(L) * (1 - kExploreStep));
        s = shrink(cur, L, len);
        reset_weights();
        continue;
      }
      recompute_all(m);
      const double l = total(m);
      auto at = std::find_if(pool.begin(), pool.end(), [&](const Failed& f) { return l < f.loss; });
      pool.insert(at, {s, l});
      if (pool.size() > kPool) pool.pop_back();
      std::normal_distribution<double> spread(0.0, kPoolSpread);
      const double u = std::min(0.999, std::abs(spread(rng)));
      s = pool[std::size_t(u * double(pool.size()))].s;
      disrupt(s, len);
    }
  }
  // Compression.
  {
    const auto t0 = Clock::now();
    const long used0 = used;
    while (!out_of_budget(budget, deadline)) {
      const double tf = std::chrono::duration<double>(Clock::now() - t0).count() /
                        std::max(1e-9, std::chrono::duration<double>(deadline - t0).count());
      const double ef = double(used - used0) / std::max(1.0, double(budget - used0));
      const double r = kCompressFrom + (kCompressTo - kCompressFrom) * std::clamp(std::max(tf, ef), 0.0, 1.0);
      const cInt len = cInt(double(best_L) * (1 - r));
      if (len >= best_L) break;
      Work m;
      m.s = shrink(best_state, best_L, len);
      reset_weights();
      if (separate(m, len, kCompressNoImprove, kCompressStrikes, budget, deadline)) {
        best_state = m.s;
        best_L = right(m.s);
      }
    }
  }
  // Exact check before handing it out.
  Work check;
  check.s = best_state;
  recompute_all(check);
  if (total(check) != 0) return start;
  for (std::size_t i = 0; i < n; ++i) {
    const P& p = best_state[i];
    const auto [x0, x1] = xr(p.o, best_L);
    const auto [y0, y1] = yr(p.o);
    if (p.x < x0 || p.x > x1 || p.y < y0 || p.y > y1) return start;
  }
  Layout out = start;
  out.placed.clear();
  out.deferred.clear();
  for (std::size_t i = 0; i < n; ++i)
    out.placed.push_back({int(i), best_state[i].o, 0, best_state[i].x, best_state[i].y});
  out.score.sheets = 1;
  out.score.a = 0;
  out.score.b = double(right(best_state));
  out.valid = true;
  return out;
}

Layout Nester::run(long& evaluations) {
  const auto start = Clock::now();
  const Clock::time_point deadline =
      start + std::chrono::microseconds(long(std::max(0.0, options_.time_limit_s) * 1e6));
  const std::size_t n = items_.size();
  const long max_eval = std::max(1L, options_.max_evaluations);
  int threads = options_.threads > 0 ? options_.threads : int(std::thread::hardware_concurrency());
  threads = std::max(1, threads);

  auto parallel = [&](int count, auto&& f) {
    const int t = std::min(threads, count);
    std::atomic<int> next{0};
    auto work = [&] {
      for (int c = next++; c < count; c = next++) f(c);
    };
    std::vector<std::thread> pool;
    for (int k = 1; k < t; ++k) pool.emplace_back(work);
    work();
    for (auto& th : pool) th.join();
  };

  // Initial orders: decreasing area, decreasing length, decreasing height (bounding boxes).
  auto by = [&](auto key) {
    Genome g;
    g.order.resize(n);
    std::iota(g.order.begin(), g.order.end(), 0);
    g.rot.assign(n, -1);
    std::stable_sort(g.order.begin(), g.order.end(), [&](int a, int b) { return key(a) > key(b); });
    return g;
  };
  auto dims = [&](int i) {
    const Box& b = orients_[item_orients_[i][0]].box;
    return std::pair<double, double>{double(b.maxx - b.minx), double(b.maxy - b.miny)};
  };
  std::vector<Genome> starts{
      by([&](int i) { return item_area_[i]; }),
      by([&](int i) { return std::max(dims(i).first, dims(i).second); }),
      by([&](int i) { return dims(i).second; }),
      by([&](int i) { return dims(i).first; }),
  };
  const int ns = int(std::min<long>(long(starts.size()), max_eval));
  std::vector<Layout> first(ns);
  // The first start always completes (it is the fallback result); the others only in time.
  parallel(ns, [&](int c) {
    first[c].genome = starts[c];
    decode(first[c], nullptr, 0, c == 0 ? nullptr : &deadline);
  });
  evaluations = ns;
  int bi = 0;
  for (int c = 1; c < ns; ++c)
    if (first[c].valid && first[c].score < first[bi].score) bi = c;
  Layout current = first[bi];
  Layout best = current;

  // Strip: search for a layout that fits a target length a little shorter than the best so far
  // (score: area that does not fit, then length); on success the target shrinks again, after a
  // long stall it moves back halfway. Sheets: the score is (sheets, area on the last sheet, ...).
  double shrink = 0.01;
  int stall = 0;
  long since_best = 0;
  auto set_target = [&](cInt target) {
    current.target = target;
    Layout again = current;
    decode(again, nullptr, 0, nullptr);
    ++evaluations;
    current = std::move(again);
  };
  auto best_length = [&] { return cInt(best.score.b); };
  if (strip_ && evaluations < max_eval) set_target(cInt(double(best_length()) * (1 - shrink)));

  // Strip: the last share of the budget goes to overlap minimisation from the best layout.
  const bool om = strip_ && kOmShare > 0 && n > 1;
  const Clock::time_point blf_deadline =
      om ? start + std::chrono::duration_cast<Clock::duration>((deadline - start) * (1 - kOmShare)) : deadline;
  const long blf_max = om ? std::max(1L, long(double(max_eval) * (1 - kOmShare))) : max_eval;
  std::vector<Score> history(kHistory, current.score);
  std::vector<Layout> cand(kBatch);
  std::vector<std::size_t> from(kBatch);
  for (long step = 0; evaluations < blf_max && n > 1; ++step) {
    if (Clock::now() > blf_deadline) break;
    const int K = int(std::min<long>(kBatch, blf_max - evaluations));
    for (int c = 0; c < K; ++c) {
      std::mt19937_64 rng(mix(mix(options_.seed) ^ mix(std::uint64_t(step) * kBatch + std::uint64_t(c))));
      cand[c].genome = mutate(current.genome, rng, from[c], strip_ ? &current : nullptr);
      cand[c].target = current.target;
    }
    Score& h = history[std::size_t(step) % kHistory];
    // Only a candidate <= current or < h can be accepted: the others may stop early.
    const Score bound = current.score < h ? h : current.score;
    parallel(K, [&](int c) {
      if (!decode(cand[c], &current, from[c], &blf_deadline, &bound)) cand[c].valid = false, cand[c].rejected = false;
    });
    int pick = -1;
    for (int c = 0; c < K; ++c) {
      if (!cand[c].valid) continue;
      if (pick < 0 || cand[c].score < cand[pick].score) pick = c;
    }
    bool complete = true;
    for (int c = 0; c < K; ++c) complete = complete && (cand[c].valid || cand[c].rejected);
    if (!complete) break;  // the time limit stopped this step
    evaluations += K;
    if (pick >= 0 && (cand[pick].score <= current.score || cand[pick].score < h)) std::swap(current, cand[pick]);
    if (current.score < h) h = current.score;
    if (++since_best > kKick && evaluations < blf_max) {
      // Stuck: restart from the best layout shaken by a few random moves.
      std::mt19937_64 rng(mix(mix(options_.seed + 1) ^ mix(std::uint64_t(step))));
      const cInt target = strip_ ? cInt(double(best_length()) * (1 - shrink)) : 0;
      Genome g = best.genome;
      std::size_t unused = 0;
      for (std::size_t k = 0; k < 2 + n / 8; ++k) g = mutate(g, rng, unused);
      current.genome = g;
      current.target = target;
      decode(current, nullptr, 0, nullptr);
      ++evaluations;
      std::fill(history.begin(), history.end(), current.score);
      since_best = 0;
      continue;
    }
    if (!strip_) {
      if (current.score < best.score) best = current, since_best = 0;
      continue;
    }
    const bool fits = current.score.a == 0;
    if (fits && current.score.b < best.score.b) {
      best = current;
      best.score.a = 0;
      stall = 0;
      since_best = 0;
    } else if (++stall > kStall) {
      shrink = std::max(shrink / 2, 0.001);
      stall = 0;
    } else {
      continue;
    }
    if (evaluations >= max_eval) break;
    set_target(cInt(double(best_length()) * (1 - shrink)));
    std::fill(history.begin(), history.end(), current.score);
  }
  if (om && evaluations < max_eval && Clock::now() < deadline) {
    long used = 0;
    const Layout res = compress(best, max_eval - evaluations, deadline, mix(mix(options_.seed + 7)),
                                kWorkers, threads, used);
    evaluations += used;
    if (res.valid && res.score.b < best.score.b) best = res;
  }
  return best;
}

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

}  // namespace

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
  Nester nester(items, false, sheet_width_mm, sheet_height_mm, options);
  const Layout best = nester.run(result.evaluations);
  result.placements = to_placements(nester, best);
  result.sheet_count = best.score.sheets;
  return result;
}

StripNestResult nest_strip(const std::vector<NestItem>& items, double strip_height_mm,
                           const NestOptions& options) {
  StripNestResult result;
  if (items.empty()) return result;
  Nester nester(items, true, 0, strip_height_mm, options);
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
