#pragma once
/// \file plan_session.hpp
/// The design editor's planner (issue 19): one mesh, many plans. A PlanSession gives exactly what
/// crdbrd::plan() gives for the same options, but keeps what the last plans computed — slices per
/// plane, footprints and sweep shadows per (candidate, board), the insertion-order search step by
/// step — and reuses whatever an edit left unchanged. It also says why a plane lost area.
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "crdbrd/planner/geometry.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "crdbrd/planner/planner.hpp"
#include "crdbrd/planner/polygon.hpp"

namespace crdbrd {

/// Why a candidate slice is not (wholly) in the design.
enum class Refusal { none, no_slice, too_small, twin, no_pivot, blocked, severs_board, sliver, loosens_joint };
const char* refusal_name(Refusal r);   ///< "no_slice", "too_small", "twin", "no_pivot", "blocked", "severs_board", "sliver", "loosens_joint"
std::string refusal_text(Refusal r);   ///< one sentence for the operator

struct PlaneReport {            ///< one per sampled plane, in plan() order (quality, grid, manual)
  int twin_of = -1;             ///< an earlier plane it duplicates (dropped by plan()), else -1
  int candidates = 0;           ///< slice components of at least the minimal piece area
  int pieces = 0;               ///< design pieces on this plane
  double candidate_area_mm2 = 0, kept_area_mm2 = 0;
};

struct UnplacedCandidate { int plane = -1; PlaneFrame frame; Region region; double area_mm2 = 0; };

struct SessionPlan {
  PlanResult result;                 ///< byte-identical design to crdbrd::plan(mesh, options)
  std::vector<PlaneReport> planes;   ///< per sampled plane (for the editor: per manual plane)
  std::vector<int> piece_plane;      ///< per design piece: its sampled-plane index (into `planes`)
  std::vector<Region> clipped;       ///< per design piece, (s,t): its candidate minus its material
  std::vector<UnplacedCandidate> unplaced;  ///< candidates of no piece
  std::size_t reused_steps = 0, total_steps = 0;  ///< search steps taken over from the last plan
  double seconds = 0;
};

struct Explanation {
  struct Clip { int piece_id = 0; double clipped_mm2 = 0; std::vector<int> blocked_by; };
  struct Refused { double area_mm2 = 0; Refusal reason = Refusal::none; std::string why; };
  std::vector<Clip> pieces;      ///< the plane's pieces that lost area, with the earlier pieces whose sliding paths took it
  std::vector<Refused> refused;  ///< the plane's candidates not in the design
};

class PlanSession {
 public:
  explicit PlanSession(Mesh mesh);   ///< the mesh in design coordinates (mm), as load_mesh gives it
  ~PlanSession();
  PlanSession(const PlanSession&) = delete;
  PlanSession& operator=(const PlanSession&) = delete;
  /// Same result as crdbrd::plan(mesh, options) (same throws); reuses slices of planes seen before
  /// and the insertion-order search steps before the first changed step. options.progress returning
  /// false cancels (Error plan_failed "planning cancelled"); the session stays usable after any throw.
  /// Not reentrant: one call at a time.
  SessionPlan plan(const PlanOptions& options);
  /// For the last successful plan(): why the plane (sampled-plane index) lost area. An index out
  /// of range, or no successful plan yet, gives an empty explanation.
  Explanation explain(int plane) const;
  const Mesh& mesh() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace crdbrd
