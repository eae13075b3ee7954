#pragma once
// What plan() (planner.cpp), the insertion-order search (planner_search.cpp) and PlanSession
// (plan_session.cpp) share: candidates with a content-based identity, immutable intermediate
// models, the footprint/shadow cache, the search with its recorded trajectory, and the whole
// pipeline as one function that a session can feed its caches to.
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <tuple>
#include <unordered_map>
#include <vector>

#include "crdbrd/planner/board.hpp"
#include "crdbrd/planner/bsp_tree.hpp"
#include "crdbrd/planner/joints.hpp"
#include "crdbrd/planner/plan_session.hpp"
#include "crdbrd/planner/planner.hpp"
#include "surface_distance.hpp"

namespace crdbrd::detail {

using Clock = std::chrono::steady_clock;
inline double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// Joints between boards meeting at less than this |sin| (30 degrees) are not attempted: the slit
/// would be too wide and the boards would not hold.
inline constexpr double kMinJointSin = 0.5;
/// Slice outlines are simplified (Douglas–Peucker) to this tolerance: within a laser's kerf
/// (0.1–0.2 mm), so the cut part does not show it (the assembly check's mesh tolerance is
/// 0.1 mm), while every boolean of the search pays for each vertex kept (0.02 mm kept 1.5x the
/// vertices and took twice as long on bunny00 at --grid 8; issue 19).
inline constexpr double kSliceTolerance_mm = 0.1;
/// The budget's stage names, as the time-limit message gives them.
inline constexpr const char* kSlicing = "slicing";
inline constexpr const char* kConstruction = "construction";

/// FNV-1a over 64-bit words: content keys of candidates, board versions, search contexts.
struct Hasher {
  std::uint64_t h = 1469598103934665603ull;
  Hasher& mix(std::int64_t v) {
    for (int i = 0; i < 8; ++i) {
      h ^= static_cast<std::uint64_t>(v >> (8 * i)) & 0xffu;
      h *= 1099511628211ull;
    }
    return *this;
  }
  Hasher& mix_u(std::uint64_t v) { return mix(static_cast<std::int64_t>(v)); }
  /// A region's vertices on Clipper's integer grid (exact: its booleans put them there), rings
  /// and polygons told apart.
  Hasher& mix_region(const Region& r) {
    for (const auto& poly : r) {
      for (Vec2 v : poly.outer) mix(std::llround(v.x / kPolygonResolution_mm)).mix(std::llround(v.y / kPolygonResolution_mm));
      for (const auto& hole : poly.holes) {
        mix(-1);
        for (Vec2 v : hole) mix(std::llround(v.x / kPolygonResolution_mm)).mix(std::llround(v.y / kPolygonResolution_mm));
      }
      mix(-2);
    }
    return *this;
  }
  Hasher& mix_bits(double d) {  // the exact bits: -0.0 and 0.0 differ, as they do for the slicer
    std::int64_t v = 0;
    std::memcpy(&v, &d, sizeof v);
    return mix(v);
  }
};

/// The exact bits of a plane (a slice's identity).
inline std::uint64_t plane_bits_key(const Plane& p) {
  return Hasher().mix_bits(p.normal.x).mix_bits(p.normal.y).mix_bits(p.normal.z).mix_bits(p.offset).h;
}

struct Candidate {
  int index = 0;          ///< position in this plan's candidate list
  int plane_index = 0;    ///< index of its plane among the planes planned (after twin removal)
  std::uint64_t key = 0;  ///< content identity: plane bits + slicing settings + component (see slice_key)
  /// Its plane's identity (plane bits + slicing settings): a board's footprint depends on the
  /// plane and the board only, so every candidate of a plane (refill parts too) shares it.
  std::uint64_t plane_key = 0;
  PlaneFrame frame;
  Region region;  // one connected component
  double area = 0;
  double surface_distance = 0;
  double score = 0;
};

/// An intermediate model. Models are immutable once built and shared (beam, trajectory, session):
/// a child shares its parent's unchanged boards.
struct Model {
  std::vector<std::shared_ptr<const Board>> boards;
  std::vector<std::uint64_t> keys;     ///< per board: its candidate's key
  std::shared_ptr<const BspTree> bsp;  ///< kept for half-space clipping only (exact clipping never asks it)
  double area = 0;
  std::vector<std::uint64_t> used;     ///< sorted keys of the candidates in it
  int next_id = 1;
  bool uses(std::uint64_t key) const;
};
using ModelPtr = std::shared_ptr<const Model>;

struct Settings {
  double t = 0, gap = 0, min_feature = 0, min_area = 0;
  JointParams jp;
  ClipMode mode = ClipMode::exact;
  Budget budget;
  std::uint64_t hash() const;  ///< everything but the budget
};

/// A board's version: a hash of its candidate's key and its material (exact on Clipper's integer
/// grid), so boards that came out the same in different models, searches or plans share their
/// cache entries.
std::uint64_t version_of(const Board& b, std::uint64_t cand_key);

/// Footprints and sweep shadows of boards in candidates' planes, shared by every model, step and
/// pass (and, in a session, by every plan with the same thickness and clearance): they depend only
/// on the candidate, the board's material (its version) and d.
struct Insertion;

/// A key of words compared in full (no trust in a hash alone).
using WordKey = std::vector<std::uint64_t>;
struct WordKeyHash {
  std::size_t operator()(const WordKey& k) const {
    Hasher h;
    for (auto w : k) h.mix_u(w);
    return h.h;
  }
};

class ShadowCache {
 public:
  const Region& footprint_of(const Candidate& c, const Board& b, const Settings& s);
  const Region& shadow_of(const Candidate& c, const Board& b, Vec2 d2, const Settings& s);
  static double reach(const Candidate& c, const Region& fp);
  std::size_t bytes() const { return bytes_; }
  void clear();

  /// Unions of shadows, keyed by candidate, direction and the boards' versions in order.
  std::shared_ptr<const Region> find_union(const WordKey& key);
  void store_union(WordKey key, std::shared_ptr<const Region> value);
  /// Slits cut into partners (cut_slit, a pure function of the board's material — its version —
  /// the cut and the minimal feature): the material after the cut, null when the cut would sever
  /// the board or leave a sliver. The same partner slit recurs across the beam's models, the
  /// depth-first and beam searches and an editing session's plans.
  std::optional<std::shared_ptr<const Region>> find_cut(const WordKey& key);
  void store_cut(WordKey key, std::shared_ptr<const Region> value);
  /// Exact-clipping insertion attempts, keyed by everything they read (see try_insert): no
  /// insertion is a refusal, with its reason.
  std::shared_ptr<const std::pair<std::shared_ptr<const Insertion>, Refusal>> find_attempt(const WordKey& key);
  void store_attempt(WordKey key, std::shared_ptr<const Insertion> ins, Refusal why);

 private:
  std::unordered_map<WordKey, std::shared_ptr<const Region>, WordKeyHash> unions_;
  std::unordered_map<WordKey, std::shared_ptr<const std::pair<std::shared_ptr<const Insertion>, Refusal>>, WordKeyHash>
      attempts_;
  std::unordered_map<WordKey, std::shared_ptr<const Region>, WordKeyHash> cuts_;
  struct Key {
    std::uint64_t cand;
    std::uint64_t version;
    std::int64_t dir;
    bool operator==(const Key&) const = default;
  };
  struct Hash {
    std::size_t operator()(const Key& k) const {
      return std::hash<std::uint64_t>()(k.version * 1000003u + k.cand * 7919u + static_cast<std::uint64_t>(k.dir));
    }
  };
  using Map = std::unordered_map<Key, std::unique_ptr<Region>, Hash>;
  template <class F>
  const Region& get(Map& map, const Key& key, F&& make);
  std::mutex mu_;
  Map fps_, shadows_;
  std::size_t bytes_ = 0;
};

/// What every insertion attempt of one candidate into one model shares: the earlier boards'
/// footprints in the candidate's plane, and per insertion direction the union of the sweep
/// shadows of the boards whose crossing line is not parallel to it (those get slits instead).
struct AttemptCache {
  std::vector<Region> footprints;  // per board index
  std::vector<Vec2> directions;    // distinct unit d (s,t)
  std::vector<Region> shadows;     // per direction: union over the non-parallel boards
  std::vector<std::vector<const Region*>> board_shadows;  // per direction, per board
  int direction_of(Vec2 d) const;
  /// Exact clipping: what every attempt's memo key starts with — the candidate, the settings and
  /// (id, version) of every board whose footprint is not empty, in order (the others cannot touch
  /// an attempt but through the list of directions, which the key's direction covers).
  WordKey attempt_key;
  ShadowCache* memo = nullptr;
};
AttemptCache make_cache(const Model& m, const Candidate& cand, const Settings& s, ShadowCache& sc);

/// A successful insertion attempt, not yet applied to its model.
struct Insertion {
  Board piece;  // id not yet assigned
  int pivot_id = 0;
  Joint joint;
  std::vector<std::pair<int, Joint>> extra;  // joints with other boards met along d
  double area = 0;                           // the new piece's area
};

/// What every insertion attempt starts with, before any clipping: the direction (3D and in the
/// candidate's plane), the joint on the whole candidate, the direction's index in the cache and,
/// with the memo, the attempt's memo key. None when q offers no pivot (an angle under 30°, no
/// joint, no such direction).
struct AttemptStart {
  Vec3 d3;
  Vec2 d2;
  Joint j0;
  int dk = -1;
  WordKey key;  ///< empty without the memo (half-space clipping)
};
/// What an attempt is known to give before its joints are planned and cut (search() evaluates
/// attempts best-first on this): refused already (no pivot at a usable angle, no direction,
/// nothing outside the shadows), the memo's answer, or an upper bound of the new piece's area —
/// the part of the candidate outside the shadows (exact clipping; half-space: the candidate's
/// area), which joints, slits and the clean-up only make smaller.
struct AttemptProbe {
  enum Kind { refused, known, bounded } kind = refused;
  std::optional<Insertion> insertion;  ///< known: the memo's answer (empty: refused)
  double bound_mm2 = 0;                ///< bounded: area(insertion) <= bound_mm2
  Region part;                         ///< bounded, exact clipping: the candidate outside the shadows
  std::optional<AttemptStart> start;   ///< bounded: the attempt's start (the memo had nothing for it)
};
/// One insertion attempt of `cand` onto pivot board `q` of `m`, sliding along sigma * line.
/// On failure, `why` (if given) says what stopped it. `probe`: this attempt's bounded
/// probe_insert, whose start and clipped part are not computed again.
std::optional<Insertion> try_insert(const Model& m, const Candidate& cand, const Board& q, double sigma,
                                    const Settings& s, const AttemptCache& cache, Refusal* why = nullptr,
                                    const AttemptProbe* probe = nullptr);
AttemptProbe probe_insert(const Candidate& cand, const Board& q, double sigma, const Settings& s,
                          const AttemptCache& cache);
/// Applies an insertion to a copy of its model: the partners get their slits (which may still
/// fail: a slit that would sever a partner or loosen one of its joints), the new board goes in.
ModelPtr commit(const Model& m, const Insertion& ins, std::uint64_t cand_key, const Settings& s, Refusal* why = nullptr,
                ShadowCache* memo = nullptr);
/// `m` with `c` as its first board.
ModelPtr with_first_board(const Model& m, const Candidate& c, const Settings& s);

/// A search's course, step by step, so that a later search over an edited candidate list can
/// take over the steps before the first one that would come out differently.
struct Trajectory {
  std::uint64_t context = 0;       ///< settings, beam, passes, start model, forced first board
  std::vector<std::uint64_t> seq;  ///< candidate key of every step
  struct State {
    std::vector<ModelPtr> models;  ///< the beam before the step
    ModelPtr best;                 ///< the best model so far
  };
  /// A child that reached the lower-bound test: enough to redo the test under another lower
  /// bound and another candidate list (its area and the candidates it uses).
  struct Check {
    double area = 0;
    std::vector<std::uint64_t> used;
    bool pruned = false;
  };
  std::vector<State> states;               ///< states[k]: before step k (one more than steps run, unless ended)
  std::vector<std::vector<Check>> checks;  ///< per step run
  bool ended = false;                      ///< the beam emptied at the last step run (everything pruned)
};

struct SearchResult {
  ModelPtr best;
  Trajectory trajectory;
  std::size_t reused_steps = 0, total_steps = 0;
};

/// §5 branch and bound over the construction tree: candidates in `order` (`passes` times, so one
/// that found no pivot the first time can attach later), every pivot and both directions for each,
/// the `beam` best intermediate models kept, children whose bound cannot beat `lower_bound`
/// pruned. `forced_first`: the first step's candidate is the first board of every model (no model
/// skips it). Of the `previous` searches, the one with most steps before the first step that would
/// differ gives those steps.
SearchResult search(const std::vector<Candidate>& cands, const std::vector<int>& order, int beam, ShadowCache& cache,
                    double lower_bound, const Settings& s, const PlanOptions& o, const ModelPtr& start, int passes,
                    bool forced_first, const std::vector<const Trajectory*>& previous);

/// One plane's cross-section, cached by a session: its frame and every connected component.
struct SliceEntry {
  PlaneFrame frame;
  std::uint64_t key = 0;  ///< plane bits + gathering distance
  struct Component {
    Region region;
    double area = 0;
    bool scored = false;
    double surface_distance = 0, score = 0;
  };
  std::vector<Component> components;
};

/// What a PlanSession keeps between plans.
struct SessionCaches {
  std::unordered_map<std::uint64_t, std::shared_ptr<SliceEntry>> slices;
  std::unique_ptr<SurfaceDistance> distance;
  ShadowCache shadows;
  std::uint64_t shadow_settings = 0;
  std::map<std::tuple<int, int, int>, std::vector<SamplePlane>> grids;
  /// The last few plans' searches, newest first (an undo returns to an older one).
  std::vector<Trajectory> depth_first, beam, refill;
  static constexpr std::size_t kKeptTrajectories = 8;
};

/// Everything one plan computed (the session's report is made from it).
struct PlanRun {
  PlanResult result;
  Settings settings;
  std::vector<SamplePlane> sampled;  ///< every sampled plane, twins included
  std::vector<int> twin_of;          ///< per sampled plane: the earlier sampled plane it duplicates, or -1
  std::vector<int> sampled_of_kept;  ///< per planned plane: its sampled index
  std::vector<std::shared_ptr<const SliceEntry>> slices;  ///< per planned plane
  std::vector<Candidate> cands;      ///< slice candidates, then the refill parts
  std::size_t slice_candidates = 0;
  ModelPtr best;                     ///< the final model
  Trajectory depth_first, beam, refill;
  std::size_t reused_steps = 0, total_steps = 0;
};

/// The planner pipeline. With `caches`, slices, shadows and search steps are taken from and
/// added to them (the trajectories in `caches` are read, the new ones returned in the run).
PlanRun run_plan(const Mesh& mesh, const PlanOptions& o, SessionCaches* caches);

}  // namespace crdbrd::detail
