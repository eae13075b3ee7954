#pragma once
/// \file nest_internal.hpp
/// The nester's private types (see nest.hpp for the interface): concave parts with holes onto sheets or a strip, without overlap.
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
///    are filled first-fit: the first sheet where the part fits, in the order of the stock (a
///    remnant's keep-out regions are parts already there); a part that finds no sheet stays
///    unplaced when the caller allows it.
///  - A search over the order and the rotations of the parts: late-acceptance hill climbing over
///    swap / insert / rotate moves (moves between identical parts are skipped); each step
///    evaluates a fixed-size batch of candidates in parallel and keeps the best; after a long
///    stall it restarts from the best, shaken. It starts from the best of a few greedy orders
///    (area, extent descending); a candidate re-places only from its first changed position on.
///    Sheets: the score is (stock area, sheet count, area on the last sheet, ...); nest_stock
///    (nest_stock.cpp) takes it from there with overlap minimisation. Strip: the search looks for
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
///
/// Files: nest_shapes.cpp (nesting shapes and no-fit polygons), nest_decode.cpp (bottom-left
/// fill), nest_search.cpp (the search over orders and rotations), nest_overlap.cpp (overlap
/// minimisation), nest.cpp (the public functions).
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <memory>
#include <mutex>
#include <numbers>
#include <random>
#include <vector>

#include "crdbrd/layout/nest.hpp"
#include "nest_geometry.hpp"

namespace crdbrd::layout::nest_detail {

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

inline Vec2 rotate(Vec2 p, double deg) {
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

inline IntPoint quarter_turn(IntPoint p, int q) {
  switch (q & 3) {
    case 1: return {-p.Y, p.X};
    case 2: return {-p.X, -p.Y};
    case 3: return {p.Y, -p.X};
    default: return p;
  }
}
inline Path quarter_turn(const Path& path, int q) {
  Path out(path.size());
  for (std::size_t i = 0; i < path.size(); ++i) out[i] = quarter_turn(path[i], q);
  return out;
}
// Quarter turns from `from` to `to` degrees, or -1 when that is not a multiple of 90.
inline int quarters(double from, double to) {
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
  // The edges by horizontal slab, for penetration(): slab k spans y in [sy0 + k sh, sy0 + (k+1) sh)
  // and lists (in slab_edges[slab_start[k] .. slab_start[k + 1])) every edge whose y range meets it.
  struct Edge {
    IntPoint a, c;
    int ring;
  };
  std::vector<Edge> edges;
  std::vector<std::uint32_t> slab_start, slab_edges;
  cInt sy0 = 0, sh = 1;
  int slabs = 0;
};

struct Placed {
  int item = 0, orient = 0, sheet = 0;  // sheet -1: deferred (did not fit the target length)
  cInt x = 0, y = 0;                    // item -1: a keep-out region of a remnant
};

// A usable rectangle (inside the margins), grid units, in a sheet's own frame.
struct Rect {
  cInt x0 = 0, x1 = 0, y0 = 0, y1 = 0;
};

// One kind of stock, grid units. Its keep-out regions are orients of their own (their NFPs are
// cached like the parts'), placed with their reference at the sheet's origin.
struct Kind {
  cInt w = 0, h = 0;
  Rect usable;
  double usable_area = 0;     // the usable rectangle less the keep-out regions in it
  double board_area = 0;      // the board a sheet of it consumes: its rectangle less the keep-out
  std::vector<Placed> keep_out;  // item -1, orient, at (0, 0)
  // A wall between two sheets of this kind laid edge to edge (see pack_strip, nest_bins.hpp): a
  // rectangle around x = 0, as wide as two margins less the spacing, taller than the sheet.
  int barrier = -1;
  int count = 1;              // NestBin::kUnlimited: as many as needed
  std::string name;
};

struct Score {
  double stock = 0;  // sheets: the used sheets' area (grid units squared); strip: 0
  int sheets = 0;
  double a = 0, b = 0;
  friend bool operator<(const Score& l, const Score& r) {
    if (l.stock != r.stock) return l.stock < r.stock;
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

class Separator;

class Nester {
 public:
  // A strip of the given height.
  Nester(const std::vector<NestItem>& items, double strip_height_mm, const NestOptions& options)
      : items_(items), strip_(true), options_(options) {
    prepare({NestBin{0, strip_height_mm, {}, 1, "strip"}});
  }
  // Sheets of the given stock; the bottom-left search fills them in the order of sequence()
  // (by default every sheet available, the stock's order, unlimited kinds repeated).
  Nester(const std::vector<NestItem>& items, const std::vector<NestBin>& stock, const NestOptions& options)
      : items_(items), strip_(false), options_(options) {
    prepare(stock);
  }

  Layout run(long& evaluations);
  double scale() const { return scale_; }
  const Orient& orient(int o) const { return orients_[o]; }
  Vec2 center(int item) const { return centers_[item]; }
  const std::vector<Kind>& kinds() const { return kinds_; }
  double item_area(int item) const { return item_area_[std::size_t(item)]; }
  std::size_t items() const { return items_.size(); }
  const std::vector<int>& item_orients(int item) const { return item_orients_[std::size_t(item)]; }
  int item_type(int item) const { return item_type_[std::size_t(item)]; }
  cInt margin() const { return margin_; }
  const NestOptions& options() const { return options_; }
  // The budget of the next run() (the options' by default).
  void set_budget(double time_limit_s, long max_evaluations) {
    options_.time_limit_s = time_limit_s;
    options_.max_evaluations = max_evaluations;
  }
  // Sheets: the kinds of the sheets the bottom-left fill opens, in order; a part that fits none
  // of them is left unplaced (sheet -1) when allow_unplaced, else the decode fails.
  void set_sequence(std::vector<int> kinds, bool allow_unplaced) {
    seq_ = std::move(kinds);
    allow_unplaced_ = allow_unplaced;
  }
  const std::vector<int>& sequence() const { return seq_; }
  bool decode(Layout& out, const Layout* base, std::size_t from, const Clock::time_point* deadline,
              const Score* reject_above = nullptr);
  bool fits(const Orient& o, const Rect& r) const {
    return (r.x1 - r.x0) - (o.box.maxx - o.box.minx) >= -1 && (r.y1 - r.y0) - (o.box.maxy - o.box.miny) >= -1;
  }
  // How deep a part of orient `moving` at t (relative to one of orient `fixed`) penetrates it.
  double penetration(int fixed, int moving, cInt tx, cInt ty);
  const Nfp& nfp(int fixed, int moving);

 private:
  friend class Separator;
  void prepare(const std::vector<NestBin>& stock);
  bool best_position(int o, const std::vector<const Placed*>& on_sheet, const Rect& usable, IntPoint& pos,
                     cInt& lower);
  Genome mutate(const Genome& g, std::mt19937_64& rng, std::size_t& first,
                const Layout* layout = nullptr) const;
  // Overlap minimisation (strip): see compress().
  Layout compress(const Layout& start, long budget, Clock::time_point deadline, std::uint64_t seed,
                  int workers, int threads, long& used);
  Rect strip_rect(cInt xmax) const { return {margin_, xmax - margin_, margin_, H_ - margin_}; }

  const std::vector<NestItem>& items_;
  bool strip_;
  NestOptions options_;
  double scale_ = 1e4;
  cInt W_ = 0, H_ = 0, margin_ = 0;  // strip: W_ a length no layout needs; sheets: unused
  std::vector<Kind> kinds_;
  std::vector<int> seq_;
  bool allow_unplaced_ = false;
  std::vector<Orient> orients_;
  std::vector<std::vector<int>> item_orients_;
  std::vector<int> item_type_;
  std::vector<double> item_area_;  // grid units squared, true shape
  std::vector<Vec2> centers_;      // mm: internal frame = item frame shifted by -center
  std::unique_ptr<std::once_flag[]> nfp_flags_, canon_flags_;
  std::unique_ptr<std::atomic<bool>[]> nfp_ready_;  // fast path past nfp_flags_ once computed
  std::vector<Nfp> nfp_cache_, canon_cache_;
};

// A uniform draw from [a, b] (a when b <= a); the separation's and the packing's random positions.
inline cInt rint(std::mt19937_64& g, cInt a, cInt b) {
  return b <= a ? a : a + cInt(g() % std::uint64_t(b - a + 1));
}

inline std::uint64_t mix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

}  // namespace crdbrd::layout::nest_detail
