#pragma once
/// \file planner.hpp
/// The planner's front door: a mesh and options in, a constructible Design out.
#include <functional>
#include <string>
#include <vector>

#include "crdbrd/planner/budget.hpp"
#include "crdbrd/planner/design.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "crdbrd/planner/quality.hpp"
#include "crdbrd/planner/sampling.hpp"

namespace crdbrd {

/// How pieces are cut back where they would collide with earlier boards.
enum class ClipMode {
  half_space,  ///< the paper's rule (§4.2): keep only the half-space of the blocking plane containing c
  exact,       ///< remove only the sweep shadow of the blocking boards along the insertion path
};

struct PlanOptions {
  GridSpec grid{4, 4, 4};
  /// §6.2: this many skeleton planes chosen by plane quality, before the grid's (0 = none).
  int quality_planes = 0;
  /// Settings of the quality sampling; max_planes and min_crossing_mm are set by plan() from
  /// quality_planes and the minimal connection.
  QualityOptions quality;
  std::vector<Plane> manual_planes;
  /// Index into manual_planes (-1 = none): that plane's largest candidate is the first piece, always
  /// inserted (the search cannot skip it). Error(usage) when out of range, when the plane is a twin
  /// of an earlier one or cuts no piece large enough.
  int first_plane = -1;
  double thickness_mm = 3.0;
  double clearance_mm = 0.0;        ///< added to the slit width; negative for a press fit
  double min_connection_mm = 0;     ///< minimal joint overlap length; 0 = 2 * thickness
  double min_piece_area_mm2 = 0;    ///< smaller parts are dropped; 0 = 4 * thickness²
  double gather_mm = 0;             ///< §4.4 feature gathering distance, 0 = off
  int beam = 3;                     ///< §5: intermediate models kept per step
  ClipMode clip = ClipMode::exact;
  /// After the search, try what each piece lost to clipping as pieces of their own (§4.2:
  /// "we split p in parts and insert the parts separately"), greedily, largest first.
  bool refill = true;
  /// Test hook for the Fig. 11 experiment: if non-empty, insert candidates in this order
  /// (indices into the candidate list) with beam 1 instead of sorting by score.
  std::vector<int> forced_order;
  /// Progress callback (stage name, fraction 0..1); return false to cancel.
  std::function<bool(const std::string&, double)> progress;
  /// Wall-clock budget of the whole plan, checked inside every stage (plane quality, sampling,
  /// slicing, construction) on every thread: when it runs out plan() throws Error(time_limit)
  /// naming the stage. Default: no limit.
  Budget budget;
};

/// Wall-clock seconds spent in each stage.
struct PlanTimings {
  double sampling_s = 0, slicing_s = 0, construction_s = 0, total_s = 0;
};

struct PlanResult {
  Design design;
  PlanTimings timings;
  std::size_t planes = 0;       ///< planes sampled
  std::size_t candidates = 0;   ///< slice components considered
  QualityResult quality;        ///< the plane-quality sampling's figures (when quality_planes > 0)
  double inserted_area_percent() const {
    return design.candidate_area_mm2 > 0 ? 100.0 * design.inserted_area_mm2 / design.candidate_area_mm2
                                         : 0.0;
  }
};

/// Samples planes, slices, and builds the constructible model (§4, §5). Throws Error(plan_failed)
/// when not a single piece can be made, Error(usage) for contradictory options, Error(time_limit)
/// when options.budget runs out.
PlanResult plan(const Mesh& mesh, const PlanOptions& options);

}  // namespace crdbrd
