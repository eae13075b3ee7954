// Tests of the planner's front door (planner/include/crdbrd/planner/planner.hpp): plan() on a box
// built in code, on two hand-placed planes with a known answer, and on the elephant at 200 mm
// with --grid 4. Checks the design's invariants (assembly order, pivots, directions, slits that
// meet, no two boards sharing material on their crossing line, areas), determinism, option
// bookkeeping and the errors.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "crdbrd/planner/board.hpp"
#include "crdbrd/planner/design.hpp"
#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "crdbrd/planner/planner.hpp"
#include "crdbrd/planner/polygon.hpp"
#include "test_support.hpp"

namespace crdbrd {
namespace {

using namespace test_support;

const Mesh& test_box() {
  static const Mesh m = box_mesh({-50, -40, -30}, {50, 40, 30});
  return m;
}

PlanOptions grid4(ClipMode clip = ClipMode::exact, int beam = 3) {
  PlanOptions o;
  o.grid = {4, 4, 4};
  o.clip = clip;
  o.beam = beam;
  return o;
}

/// Plans on the elephant once per option set (the tests share the results).
const PlanResult& elephant_plan(ClipMode clip, int beam) {
  static std::map<std::pair<int, int>, PlanResult> cache;
  const auto key = std::make_pair(static_cast<int>(clip), beam);
  auto it = cache.find(key);
  if (it == cache.end()) it = cache.emplace(key, plan(*elephant(), grid4(clip, beam))).first;
  return it->second;
}

Region material_of(const Piece& p) { return {PolygonWithHoles{p.outline, p.holes}}; }

/// Total length of the intersection of two sorted, disjoint interval lists.
double common_length(const std::vector<std::pair<double, double>>& a, const std::vector<std::pair<double, double>>& b) {
  double len = 0;
  for (auto [a0, a1] : a)
    for (auto [b0, b1] : b) len += std::max(0.0, std::min(a1, b1) - std::max(a0, b0));
  return len;
}

/// The line where two pieces' planes cross, as both pieces' (s,t) intervals in one common 3D
/// parameter: the length along which both have material on the line (they would collide).
double shared_length_on_line(const Piece& p, const Piece& q) {
  const CrossingLine L = crossing_line(p.frame, q.frame.plane());
  if (L.parallel) return 0;
  auto ivs = [&](const Piece& x) {
    const Vec2 o = x.frame.to_2d(L.origin3), d = normalized(x.frame.direction_to_2d(L.dir3));
    // Parameter along d from o equals the 3D parameter along dir3 from origin3.
    return line_intervals(material_of(x), o, d);
  };
  return common_length(ivs(p), ivs(q));
}

/// Everything plan() promises about a design, checked piece by piece.
void check_design(const PlanResult& r, const PlanOptions& o, const BBox3& box) {
  const Design& d = r.design;
  ASSERT_GE(d.pieces.size(), 2u);
  EXPECT_EQ(d.thickness_mm, o.thickness_mm);
  EXPECT_EQ(d.clearance_mm, o.clearance_mm);
  EXPECT_EQ(d.gather_mm, o.gather_mm);
  EXPECT_EQ(d.min_connection_mm, o.min_connection_mm > 0 ? o.min_connection_mm : 2 * o.thickness_mm);
  EXPECT_FALSE(d.options_summary.empty());
  EXPECT_GT(r.planes, 0u);
  EXPECT_GT(d.inserted_area_mm2, 0);
  // Pieces cut from one plane (a slice and the parts refilled from what clipping removed) never
  // overlap, and together never exceed that plane's slices.
  std::map<int, std::vector<const Piece*>> by_plane;
  for (const Piece& p : d.pieces) by_plane[p.plane_index].push_back(&p);
  for (const auto& [plane, pieces] : by_plane)
    for (std::size_t i = 0; i < pieces.size(); ++i)
      for (std::size_t k = i + 1; k < pieces.size(); ++k) {
        const Region a{PolygonWithHoles{pieces[i]->outline, pieces[i]->holes}};
        const Region b{PolygonWithHoles{pieces[k]->outline, pieces[k]->holes}};
        EXPECT_LT(area(intersection(a, b)), 1e-3) << "pieces " << pieces[i]->id << " and " << pieces[k]->id;
      }
  EXPECT_LE(d.inserted_area_mm2, d.candidate_area_mm2 + 1e-6);
  EXPECT_LE(r.inserted_area_percent(), 100.0 + 1e-9);

  std::map<int, const Piece*> by_id;
  double sum = 0;
  for (std::size_t i = 0; i < d.pieces.size(); ++i) {
    const Piece& p = d.pieces[i];
    SCOPED_TRACE("piece id " + std::to_string(p.id));
    EXPECT_EQ(p.step, static_cast<int>(i) + 1);
    EXPECT_TRUE(by_id.emplace(p.id, &p).second) << "duplicate id";
    EXPECT_GE(p.id, 1);
    // Frame: orthonormal, normal = u x v.
    EXPECT_NEAR(norm(p.frame.u), 1, 1e-9);
    EXPECT_NEAR(norm(p.frame.v), 1, 1e-9);
    EXPECT_NEAR(dot(p.frame.u, p.frame.v), 0, 1e-9);
    EXPECT_NEAR(norm(cross(p.frame.u, p.frame.v) - p.frame.normal), 0, 1e-9);
    // Material: one part, outline counter-clockwise, holes clockwise, area as recorded.
    EXPECT_GT(signed_area(p.outline), 0);
    for (const auto& h : p.holes) EXPECT_LT(signed_area(h), 0);
    EXPECT_NEAR(area(material_of(p)), p.area_mm2, 1e-6 * p.area_mm2 + 1e-6);
    EXPECT_GT(p.area_mm2, 0);
    EXPECT_LE(p.area_mm2, p.candidate_area_mm2 + 1e-6);
    EXPECT_GE(p.plane_index, 0);
    EXPECT_LT(p.plane_index, static_cast<int>(r.planes));
    sum += p.area_mm2;
    // Inside the mesh's box. Gathered surface is projected along the normal of an axis-aligned
    // plane, so it stays inside too, up to the 0.05 mm crack-closing offset of the slicer.
    const double tol = o.gather_mm > 0 ? 0.06 : 1e-3;
    for (Vec2 v : p.outline) {
      const Vec3 q = p.frame.to_3d(v);
      for (int k = 0; k < 3; ++k) {
        EXPECT_GE(q[k], box.min[k] - tol);
        EXPECT_LE(q[k], box.max[k] + tol);
      }
    }
    if (i == 0) {
      EXPECT_FALSE(p.pivot.has_value());
      EXPECT_FALSE(p.direction.has_value());
      continue;
    }
    // A pivot placed earlier, a unit direction along the crossing line with the pivot.
    ASSERT_TRUE(p.pivot.has_value());
    ASSERT_TRUE(by_id.count(*p.pivot)) << "pivot " << *p.pivot << " is not an earlier piece";
    const Piece& q = *by_id.at(*p.pivot);
    ASSERT_TRUE(p.direction.has_value());
    EXPECT_NEAR(norm(*p.direction), 1, 1e-9);
    const Vec3 d3 = p.direction->x * p.frame.u + p.direction->y * p.frame.v;
    EXPECT_NEAR(dot(d3, q.frame.normal), 0, 1e-6) << "direction not along the crossing line";
    // The joint: this piece has a slit for its pivot, the pivot one for this piece; their ends
    // meet at one 3D point and their width is the crossing width plus the clearance.
    const Slit* mine = nullptr;
    const Slit* theirs = nullptr;
    for (const auto& s : p.slits)
      if (s.partner == q.id) mine = &s;
    for (const auto& s : q.slits)
      if (s.partner == p.id) theirs = &s;
    ASSERT_NE(mine, nullptr) << "no slit for the pivot";
    ASSERT_NE(theirs, nullptr) << "the pivot has no slit for this piece";
    EXPECT_NEAR(norm(p.frame.to_3d(mine->end) - q.frame.to_3d(theirs->end)), 0, 1e-6);
    const double sin_angle = norm(cross(p.frame.normal, q.frame.normal));
    const double width = 2 * crossing_half_width(o.thickness_mm, sin_angle) + o.clearance_mm;
    EXPECT_NEAR(mine->width_mm, width, 1e-9);
    EXPECT_NEAR(theirs->width_mm, width, 1e-9);
    // The piece slides along +direction onto its pivot: its slit opens at its leading end, so the
    // mouth lies ahead of the slit's end.
    EXPECT_GT(dot(mine->mouth - mine->end, *p.direction), 0);
  }
  EXPECT_NEAR(sum, d.inserted_area_mm2, 1e-6 * sum);
  // Every slit's partner exists.
  for (const auto& p : d.pieces)
    for (const auto& s : p.slits) EXPECT_TRUE(by_id.count(s.partner)) << "piece " << p.id << " slit partner " << s.partner;
  // No two crossing pieces have material at the same point of their crossing line.
  for (std::size_t i = 0; i < d.pieces.size(); ++i)
    for (std::size_t j = i + 1; j < d.pieces.size(); ++j)
      EXPECT_LT(shared_length_on_line(d.pieces[i], d.pieces[j]), 1e-3)
          << "pieces " << d.pieces[i].id << " and " << d.pieces[j].id << " collide on their crossing line";
  // Parallel pieces closer than a thickness do not overlap.
  for (std::size_t i = 0; i < d.pieces.size(); ++i)
    for (std::size_t j = i + 1; j < d.pieces.size(); ++j) {
      const Piece &a = d.pieces[i], &b = d.pieces[j];
      const CrossingLine L = crossing_line(a.frame, b.frame.plane());
      if (!L.parallel || std::fabs(L.plane_gap_mm) >= o.thickness_mm) continue;
      Board bb;
      bb.frame = b.frame;
      bb.material = material_of(b);
      EXPECT_LT(area(intersection(material_of(a), footprint(bb, a.frame, o.thickness_mm, 0))), 1e-3);
    }
}

// ------------------------------------------------------------------------------------------------
// A box

/// The 4x4x4 grid of the box with the planes centred in their cells (phase = spacing / 2), as
/// manual planes: x = -37.5, -12.5, 12.5, 37.5; y = -30, -10, 10, 30; z = -22.5, -7.5, 7.5, 22.5.
PlanOptions centred_grid(ClipMode clip = ClipMode::exact, int beam = 3) {
  PlanOptions o;
  o.grid = {0, 0, 0};
  o.clip = clip;
  o.beam = beam;
  const double ext[3] = {100, 80, 60};
  for (int a = 0; a < 3; ++a)
    for (int k = 0; k < 4; ++k) {
      Plane p;
      p.normal = Vec3{};
      p.normal[a] = 1;
      p.offset = -ext[a] / 2 + (k + 0.5) * ext[a] / 4;
      o.manual_planes.push_back(p);
    }
  return o;
}

TEST(PlannerBox, GridFourGivesAValidDesign) {
  const PlanOptions o = grid4();
  const PlanResult r = plan(test_box(), o);
  EXPECT_EQ(r.planes, 12u);
  EXPECT_EQ(r.candidates, 12u);  // every plane cuts the box in one rectangle
  EXPECT_NEAR(r.design.candidate_area_mm2, 4 * (80 * 60) + 4 * (100 * 60) + 4 * (100 * 80), 1e-2);
  if (r.design.pieces.size() < 2)
    FAIL() << "regression: plan() on a 100x80x60 box with --grid 4 makes " << r.design.pieces.size()
                 << " piece (" << r.inserted_area_percent() << " % of the area). grid_planes() breaks the "
                    "tie of a phase-independent cross-section by keeping the FIRST sampled phase, "
                    "0.5/64 of the spacing, so every grid plane lies 0.2 mm inside a face (x = -49.80, "
                    "y = -39.84, z = -29.88, ...). The top-scored piece (nearest the surface, z = -29.88) "
                    "crosses every other candidate 0.12 mm from that candidate's edge, so the joint's keep "
                    "point lies closer than min_feature/2 to the contour and clean_part() returns nothing: "
                    "no second piece can attach (a manual pair z = -29.5 / x = 0 fails the same way, "
                    "z = -29 works). See SamplingGrid.TiedPhaseIsNotAtTheBoundary";
  check_design(r, o, test_box().bounds());
  // Every piece of a box is axis-aligned.
  for (const auto& p : r.design.pieces) {
    const Vec3 n = p.frame.normal;
    EXPECT_NEAR(std::fabs(n.x) + std::fabs(n.y) + std::fabs(n.z), 1, 1e-12);
  }
}

TEST(PlannerBox, CentredGridGivesAValidDesign) {
  for (ClipMode m : {ClipMode::exact, ClipMode::half_space})
    for (int beam : {1, 3}) {
      SCOPED_TRACE(std::string(m == ClipMode::exact ? "exact" : "half-space") + " beam " + std::to_string(beam));
      const PlanOptions o = centred_grid(m, beam);
      const PlanResult r = plan(test_box(), o);
      check_design(r, o, test_box().bounds());
      EXPECT_EQ(r.candidates, 12u);
      EXPECT_GE(r.design.pieces.size(), 8u);
      EXPECT_GT(r.inserted_area_percent(), 50.0);
    }
}

TEST(PlannerBox, NegatedManualNormalsGiveAValidDesign) {
  // The same planes with some normals reversed ("-1,0,0,-d" is the plane x = d): the design must
  // be as valid (the half-space BSP sorts parallel planes by side).
  for (ClipMode m : {ClipMode::half_space, ClipMode::exact}) {
    SCOPED_TRACE(m == ClipMode::exact ? "exact" : "half-space");
    PlanOptions o = centred_grid(m);
    for (std::size_t i = 0; i < o.manual_planes.size(); i += 2) {
      o.manual_planes[i].normal = -o.manual_planes[i].normal;
      o.manual_planes[i].offset = -o.manual_planes[i].offset;
    }
    const PlanResult r = plan(test_box(), o);
    check_design(r, o, test_box().bounds());
    EXPECT_GE(r.design.pieces.size(), 8u);
  }
}

TEST(PlannerBox, OptionsAreRecorded) {
  PlanOptions o = centred_grid(ClipMode::half_space);
  o.thickness_mm = 4;
  o.clearance_mm = 0.2;
  o.min_connection_mm = 10;
  const PlanResult r = plan(test_box(), o);
  check_design(r, o, test_box().bounds());
  EXPECT_EQ(r.design.min_connection_mm, 10);
  EXPECT_NE(r.design.options_summary.find("half-space"), std::string::npos) << r.design.options_summary;
  EXPECT_NE(r.design.options_summary.find("--thickness 4"), std::string::npos) << r.design.options_summary;
  EXPECT_NE(r.design.options_summary.find("--plane"), std::string::npos) << r.design.options_summary;
}

TEST(PlannerBox, TwoPerpendicularManualPlanesKnownAnswer) {
  // Planes x = 0 (80 x 60) and y = 0 (100 x 60) crossing along the z axis over the full 60 mm:
  // one joint in the middle, each piece loses a 3 x 30 slit.
  PlanOptions o;
  o.grid = {0, 0, 0};
  o.manual_planes = {Plane{{1, 0, 0}, 0}, Plane{{0, 1, 0}, 0}};
  const PlanResult r = plan(test_box(), o);
  check_design(r, o, test_box().bounds());
  ASSERT_EQ(r.design.pieces.size(), 2u);
  EXPECT_EQ(r.planes, 2u);
  EXPECT_NEAR(r.design.candidate_area_mm2, 4800 + 6000, 1e-2);
  EXPECT_NEAR(r.design.inserted_area_mm2, 4800 + 6000 - 2 * 90, 0.05);
  const Piece& second = r.design.pieces[1];
  ASSERT_EQ(second.slits.size(), 1u);
  // The slits meet at the middle of the crossing: the centre of the box.
  EXPECT_NEAR(norm(second.frame.to_3d(second.slits[0].end)), 0, 1e-6);
  // Sliding along the z axis.
  const Vec3 d3 = second.direction->x * second.frame.u + second.direction->y * second.frame.v;
  EXPECT_NEAR(std::fabs(d3.z), 1, 1e-9);
}

TEST(PlannerBox, ForcedOrderChoosesTheFirstPiece) {
  PlanOptions o;
  o.grid = {0, 0, 0};
  o.manual_planes = {Plane{{1, 0, 0}, 0}, Plane{{0, 1, 0}, 0}};
  o.forced_order = {0, 1};
  EXPECT_EQ(plan(test_box(), o).design.pieces.front().plane_index, 0);
  o.forced_order = {1, 0};
  EXPECT_EQ(plan(test_box(), o).design.pieces.front().plane_index, 1);
  o.forced_order = {0, 2};
  EXPECT_EQ(code_of([&] { plan(test_box(), o); }), ExitCode::usage);
}

TEST(PlannerBox, ManualPlaneThatMissesIsIgnoredBesideOthers) {
  PlanOptions o = centred_grid();
  o.manual_planes.push_back(Plane{{0, 0, 1}, 500});
  const PlanResult r = plan(test_box(), o);
  EXPECT_EQ(r.planes, 13u);
  EXPECT_EQ(r.candidates, 12u);
  check_design(r, o, test_box().bounds());
}

TEST(PlannerBox, ProgressIsReportedAndCanCancel) {
  PlanOptions o = centred_grid();
  int calls = 0;
  double last = -1;
  bool in_range = true;
  o.progress = [&](const std::string&, double f) {
    ++calls;
    in_range = in_range && f >= 0 && f <= 1;
    last = f;
    return true;
  };
  plan(test_box(), o);
  EXPECT_GT(calls, 0);
  EXPECT_TRUE(in_range);
  EXPECT_NEAR(last, 1.0, 1e-12);
  o.progress = [](const std::string&, double) { return false; };
  EXPECT_EQ(code_of([&] { plan(test_box(), o); }), ExitCode::plan_failed);
}

TEST(PlannerBox, Deterministic) {
  for (ClipMode m : {ClipMode::exact, ClipMode::half_space}) {
    const PlanResult a = plan(test_box(), centred_grid(m)), b = plan(test_box(), centred_grid(m));
    EXPECT_EQ(design_to_json(a.design), design_to_json(b.design));
  }
  const PlanResult a = plan(test_box(), grid4()), b = plan(test_box(), grid4());
  EXPECT_EQ(design_to_json(a.design), design_to_json(b.design));
}

// ------------------------------------------------------------------------------------------------
// Errors

TEST(PlannerErrors, NoPlanesIsAUsageError) {
  PlanOptions o;
  o.grid = {0, 0, 0};
  EXPECT_EQ(code_of([&] { plan(test_box(), o); }), ExitCode::usage);
}

TEST(PlannerErrors, OnlyAPlaneThatMissesFails) {
  PlanOptions o;
  o.grid = {0, 0, 0};
  o.manual_planes = {Plane{{0, 0, 1}, 500}};
  EXPECT_EQ(code_of([&] { plan(test_box(), o); }), ExitCode::plan_failed);
  // Several planes, all outside the box.
  o.manual_planes = {Plane{{0, 0, 1}, 31}, Plane{{1, 0, 0}, -51}, Plane{{0, -1, 0}, 40.5}};
  EXPECT_EQ(code_of([&] { plan(test_box(), o); }), ExitCode::plan_failed);
}

TEST(PlannerErrors, NoPieceLargeEnoughFails) {
  PlanOptions o = centred_grid();
  o.min_piece_area_mm2 = 1e5;  // larger than any slice of the box
  EXPECT_EQ(code_of([&] { plan(test_box(), o); }), ExitCode::plan_failed);
  // Just below the largest slice (100 x 80): only the z pieces are candidates, all parallel, so
  // the design is a single piece.
  o.min_piece_area_mm2 = 7000;
  const PlanResult r = plan(test_box(), o);
  EXPECT_EQ(r.candidates, 4u);
  EXPECT_EQ(r.design.pieces.size(), 1u);
}

TEST(PlannerErrors, ContradictoryOptions) {
  PlanOptions o = grid4();
  o.thickness_mm = 0;
  EXPECT_EQ(code_of([&] { plan(test_box(), o); }), ExitCode::usage);
  o = grid4();
  o.thickness_mm = -3;
  EXPECT_EQ(code_of([&] { plan(test_box(), o); }), ExitCode::usage);
  o = grid4();
  o.beam = 0;
  EXPECT_EQ(code_of([&] { plan(test_box(), o); }), ExitCode::usage);
  o = grid4();
  o.clearance_mm = -3;
  EXPECT_EQ(code_of([&] { plan(test_box(), o); }), ExitCode::usage);
}

TEST(PlannerErrors, SinglePieceIsStillADesign) {
  // One plane: the first piece needs no pivot (no joint); plan() returns it.
  PlanOptions o;
  o.grid = {0, 0, 0};
  o.manual_planes = {Plane{{0, 0, 1}, 0}};
  const PlanResult r = plan(test_box(), o);
  ASSERT_EQ(r.design.pieces.size(), 1u);
  EXPECT_NEAR(r.design.inserted_area_mm2, 8000, 1e-2);
  EXPECT_FALSE(r.design.pieces[0].pivot.has_value());
}

// ------------------------------------------------------------------------------------------------
// The elephant at 200 mm, --grid 4

TEST(PlannerElephant, RefillAddsPartsAndArea) {
  if (!elephant()) GTEST_SKIP() << "CRDBRD_TEST_DATA not set";
  PlanOptions with = grid4(), without = grid4();
  without.refill = false;
  const PlanResult a = plan(*elephant(), with), b = plan(*elephant(), without);
  check_design(a, with, elephant()->bounds());
  // The refill pass starts from the search's best model, so it can only add pieces and area.
  EXPECT_GE(a.design.inserted_area_mm2, b.design.inserted_area_mm2 - 1e-6);
  EXPECT_GE(a.design.pieces.size(), b.design.pieces.size());
  EXPECT_EQ(a.design.candidate_area_mm2, b.design.candidate_area_mm2);
  EXPECT_NE(b.design.options_summary.find("--no-refill"), std::string::npos);
}

TEST(PlannerElephant, GridFourExactIsValid) {
  if (!elephant()) GTEST_SKIP() << "CRDBRD_TEST_DATA not set";
  const PlanResult& r = elephant_plan(ClipMode::exact, 3);
  check_design(r, grid4(), elephant()->bounds());
  EXPECT_EQ(r.planes, 12u);
  EXPECT_GE(r.design.pieces.size(), 6u);
  EXPECT_GT(r.inserted_area_percent(), 50.0);
}

TEST(PlannerElephant, GridFourHalfSpaceIsValid) {
  if (!elephant()) GTEST_SKIP() << "CRDBRD_TEST_DATA not set";
  check_design(elephant_plan(ClipMode::half_space, 3), grid4(ClipMode::half_space), elephant()->bounds());
  check_design(elephant_plan(ClipMode::half_space, 1), grid4(ClipMode::half_space, 1), elephant()->bounds());
  check_design(elephant_plan(ClipMode::exact, 1), grid4(ClipMode::exact, 1), elephant()->bounds());
}

TEST(PlannerElephant, Deterministic) {
  if (!elephant()) GTEST_SKIP() << "CRDBRD_TEST_DATA not set";
  const PlanResult again = plan(*elephant(), grid4());
  EXPECT_EQ(design_to_json(again.design), design_to_json(elephant_plan(ClipMode::exact, 3).design));
}

TEST(PlannerElephant, WiderBeamIsNotWorse) {
  // Not guaranteed by a beam search in general; the planner seeds it with the depth-first
  // (beam 1) solution as a lower bound, so here it must hold.
  if (!elephant()) GTEST_SKIP() << "CRDBRD_TEST_DATA not set";
  for (ClipMode m : {ClipMode::exact, ClipMode::half_space})
    EXPECT_GE(elephant_plan(m, 3).design.inserted_area_mm2, elephant_plan(m, 1).design.inserted_area_mm2 - 1e-6)
        << (m == ClipMode::exact ? "exact" : "half-space");
}

TEST(PlannerElephant, ExactClippingKeepsAtLeastTheHalfSpaceArea) {
  if (!elephant()) GTEST_SKIP() << "CRDBRD_TEST_DATA not set";
  EXPECT_GE(elephant_plan(ClipMode::exact, 3).design.inserted_area_mm2,
            elephant_plan(ClipMode::half_space, 3).design.inserted_area_mm2 - 1e-6);
  EXPECT_GE(elephant_plan(ClipMode::exact, 1).design.inserted_area_mm2,
            elephant_plan(ClipMode::half_space, 1).design.inserted_area_mm2 - 1e-6);
}

TEST(PlannerElephant, ThicknessClearanceAndGatherAreRecorded) {
  if (!elephant()) GTEST_SKIP() << "CRDBRD_TEST_DATA not set";
  PlanOptions o = grid4();
  o.thickness_mm = 2;
  o.clearance_mm = 0.3;
  o.gather_mm = 2;
  const PlanResult r = plan(*elephant(), o);
  check_design(r, o, elephant()->bounds());
  EXPECT_EQ(r.design.thickness_mm, 2);
  EXPECT_EQ(r.design.clearance_mm, 0.3);
  EXPECT_EQ(r.design.gather_mm, 2);
  EXPECT_EQ(r.design.min_connection_mm, 4);
  // Gathering adds candidate area.
  EXPECT_GE(r.design.candidate_area_mm2, elephant_plan(ClipMode::exact, 3).design.candidate_area_mm2);
}

TEST(PlannerElephant, ReversedPlaneNormalsGiveTheSameArea) {
  // A 4x4x4 grid of centred manual planes, then the same planes with every other normal reversed
  // (the same planes, mirrored frames): the construction must not depend on the normals' signs.
  if (!elephant()) GTEST_SKIP() << "CRDBRD_TEST_DATA not set";
  const BBox3 b = elephant()->bounds();
  for (ClipMode m : {ClipMode::exact, ClipMode::half_space}) {
    double areas[2];
    std::size_t pieces[2];
    for (int reversed = 0; reversed < 2; ++reversed) {
      PlanOptions o;
      o.grid = {0, 0, 0};
      o.clip = m;
      for (int a = 0; a < 3; ++a)
        for (int k = 0; k < 4; ++k) {
          Plane p;
          p.normal = Vec3{};
          p.normal[a] = 1;
          p.offset = b.min[a] + (k + 0.5) * (b.max[a] - b.min[a]) / 4;
          if (reversed && k % 2) p = Plane{-p.normal, -p.offset};
          o.manual_planes.push_back(p);
        }
      const PlanResult r = plan(*elephant(), o);
      check_design(r, o, b);
      areas[reversed] = r.design.inserted_area_mm2;
      pieces[reversed] = r.design.pieces.size();
    }
    if (m == ClipMode::half_space && std::fabs(areas[0] - areas[1]) > 1e-3 * areas[0])
      FAIL() << "regression: half-space plan depends on the sign of plane normals: " << pieces[0] << " pieces, "
                   << areas[0] << " mm² with +axis normals, " << pieces[1] << " pieces, " << areas[1]
                   << " mm² with every other normal reversed (exact mode, which does not use the BSP "
                      "for clipping, is unaffected). Cause: BspInsert.AntiParallelBoardGoesToItsSide";
    EXPECT_NEAR(areas[0], areas[1], 1e-3 * areas[0]) << (m == ClipMode::exact ? "exact" : "half-space");
    EXPECT_EQ(pieces[0], pieces[1]);
  }
}

TEST(PlannerElephant, DesignSurvivesTheFileFormat) {
  if (!elephant()) GTEST_SKIP() << "CRDBRD_TEST_DATA not set";
  const Design& d = elephant_plan(ClipMode::exact, 3).design;
  const std::string text = design_to_json(d);
  EXPECT_EQ(design_to_json(design_from_json(text, "mem")), text);
}

}  // namespace
}  // namespace crdbrd
