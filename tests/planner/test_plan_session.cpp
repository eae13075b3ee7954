// Tests of PlanSession (planner/include/crdbrd/planner/plan_session.hpp): after every edit of a
// scripted session (add a plane, move it in steps, rotate it, change the thickness, choose a first
// plane, delete it) the session's design is byte-identical to a fresh crdbrd::plan(); cancelling
// leaves the session usable; --first-plane; the planes recorded in a design reproduce it; explain()
// gives a reason for every unplaced candidate. The session's designs also pass the independent
// assembly check (tests/assembly).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "assembly_check.hpp"
#include "crdbrd/planner/design.hpp"
#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "crdbrd/planner/plan_session.hpp"
#include "crdbrd/planner/planner.hpp"
#include "crdbrd/planner/sampling.hpp"
#include "test_support.hpp"

namespace crdbrd {
namespace {

using namespace test_support;

struct LoadedMesh {
  std::string path;
  Mesh mesh;
  std::array<double, 16> transform{};
};

/// A test mesh at 200 mm, as `crdbrd plan` loads it; nullptr without test data.
const LoadedMesh* loaded(const char* name) {
  static std::map<std::string, std::unique_ptr<LoadedMesh>> cache;
  auto it = cache.find(name);
  if (it == cache.end()) {
    std::unique_ptr<LoadedMesh> m;
    const std::string path = data_file(name);
    if (!path.empty()) {
      m = std::make_unique<LoadedMesh>();
      m->path = path;
      MeshLoadOptions o;
      o.size_mm = 200;
      MeshReport report;
      m->mesh = load_mesh(path, o, &report);
      m->transform = report.transform;
    }
    it = cache.emplace(name, std::move(m)).first;
  }
  return it->second.get();
}

/// The grid's planes as manual planes (as the editor plans): grid 0, quality 0.
PlanOptions explicit_grid(const Mesh& mesh, int n) {
  PlanOptions o;
  o.grid = {0, 0, 0};
  for (const auto& p : grid_planes(mesh, {n, n, n})) o.manual_planes.push_back(p.plane);
  return o;
}

Plane rotated_about_y(const Plane& p, double degrees) {
  const double a = degrees * 3.14159265358979323846 / 180, c = std::cos(a), s = std::sin(a);
  Plane out;
  out.normal = normalized(Vec3{c * p.normal.x + s * p.normal.z, p.normal.y, -s * p.normal.x + c * p.normal.z});
  out.offset = dot(out.normal, p.offset * p.normal);
  return out;
}

void expect_constructible(const LoadedMesh& m, Design d) {
  d.source.mesh = m.path;
  d.source.triangles = m.mesh.triangles.size();
  d.source.transform = m.transform;
  assembly_check::Options co;
  co.max_samples_per_piece = 300;
  const assembly_check::Result r =
      assembly_check::check_design_json(nlohmann::json::parse(design_to_json(d)), m.path, co);
  EXPECT_TRUE(r.ok) << assembly_check::report(r, 20);
  EXPECT_TRUE(r.mesh_checked);
}

/// The scripted session: every edit's design equals a fresh plan's, byte for byte.
void replay_session(const char* mesh_name, int grid) {
  const LoadedMesh* m = loaded(mesh_name);
  if (!m) GTEST_SKIP() << "no test data";
  PlanOptions o = explicit_grid(m->mesh, grid);
  PlanSession session(m->mesh);
  std::vector<std::pair<std::string, PlanOptions>> edits;
  edits.push_back({"start", o});
  o.manual_planes.push_back({normalized(Vec3{1, 0, 1}), 4.0});
  edits.push_back({"add oblique", o});
  for (int k = 1; k <= 3; ++k) {
    o.manual_planes.back().offset += 1.5;
    edits.push_back({"move " + std::to_string(k), o});
  }
  o.manual_planes.back() = rotated_about_y(o.manual_planes.back(), 10);
  edits.push_back({"rotate", o});
  o.thickness_mm = 4;
  edits.push_back({"thickness 4", o});
  o.first_plane = static_cast<int>(o.manual_planes.size()) - 1;
  edits.push_back({"first plane", o});
  o.first_plane = 0;
  edits.push_back({"another first plane", o});
  o.thickness_mm = 3;
  o.first_plane = -1;
  o.manual_planes.pop_back();
  edits.push_back({"delete (back to the start)", o});

  std::size_t reused = 0;
  Design last;
  for (const auto& [name, eo] : edits) {
    SCOPED_TRACE(std::string(mesh_name) + ": " + name);
    const SessionPlan sp = session.plan(eo);
    const PlanResult fresh = plan(m->mesh, eo);
    ASSERT_EQ(design_to_json(sp.result.design), design_to_json(fresh.design));
    EXPECT_LE(sp.reused_steps, sp.total_steps);
    reused += sp.reused_steps;
    // The report adds up.
    ASSERT_EQ(sp.planes.size(), eo.manual_planes.size());
    ASSERT_EQ(sp.piece_plane.size(), sp.result.design.pieces.size());
    ASSERT_EQ(sp.clipped.size(), sp.result.design.pieces.size());
    int pieces = 0, candidates = 0;
    for (const auto& r : sp.planes) pieces += r.pieces, candidates += r.candidates;
    EXPECT_EQ(pieces, static_cast<int>(sp.result.design.pieces.size()));
    EXPECT_EQ(candidates, static_cast<int>(fresh.candidates));
    for (std::size_t j = 0; j < sp.clipped.size(); ++j)
      EXPECT_NEAR(area(sp.clipped[j]),
                  sp.result.design.pieces[j].candidate_area_mm2 - sp.result.design.pieces[j].area_mm2, 0.05);
    last = sp.result.design;
    if (name == "first plane") expect_constructible(*m, sp.result.design);
  }
  // The last edit returns to the start: the search steps of the earlier plans are taken over.
  EXPECT_GT(reused, 0u);
  expect_constructible(*m, last);
}

TEST(PlannerSession, EditsGiveTheFreshPlanElephant) { replay_session("elephant.off", 4); }
TEST(PlannerSession, EditsGiveTheFreshPlanBunny) { replay_session("bunny00.off", 4); }

TEST(PlannerSession, HalfSpaceClippingAndBeamOneAreIdenticalToo) {
  const LoadedMesh* m = loaded("elephant.off");
  if (!m) GTEST_SKIP() << "no test data";
  PlanOptions o = explicit_grid(m->mesh, 4);
  o.clip = ClipMode::half_space;
  PlanSession session(m->mesh);
  for (int k = 0; k < 3; ++k) {
    o.beam = k == 2 ? 1 : 3;
    if (k > 0) o.manual_planes.push_back({normalized(Vec3{0, 1, 1}), 10.0 * k});
    EXPECT_EQ(design_to_json(session.plan(o).result.design), design_to_json(plan(m->mesh, o).design)) << k;
  }
}

TEST(PlannerSession, CancelledPlanLeavesTheSessionUsable) {
  const LoadedMesh* m = loaded("elephant.off");
  if (!m) GTEST_SKIP() << "no test data";
  PlanOptions o = explicit_grid(m->mesh, 4);
  PlanSession session(m->mesh);
  session.plan(o);
  o.manual_planes.push_back({normalized(Vec3{1, 1, 0}), 0.0});
  PlanOptions cancelling = o;
  int calls = 0;
  cancelling.progress = [&](const std::string& stage, double) { return !(stage == "construction" && ++calls > 10); };
  const Error e = error_of([&] { session.plan(cancelling); });
  EXPECT_EQ(e.code(), ExitCode::plan_failed);
  EXPECT_NE(std::string(e.what()).find("cancelled"), std::string::npos) << e.what();
  EXPECT_GT(calls, 10);
  EXPECT_EQ(design_to_json(session.plan(o).result.design), design_to_json(plan(m->mesh, o).design));
}

TEST(PlannerSession, FirstPlaneGivesTheFirstPiece) {
  const LoadedMesh* m = loaded("elephant.off");
  if (!m) GTEST_SKIP() << "no test data";
  PlanOptions o = explicit_grid(m->mesh, 4);
  const Design natural = plan(m->mesh, o).design;
  // A plane whose largest candidate is not the natural first piece.
  int chosen = -1;
  for (int i = 0; i < static_cast<int>(o.manual_planes.size()) && chosen < 0; ++i)
    if (natural.pieces.at(0).plane_index != i) {
      PlanOptions f = o;
      f.first_plane = i;
      if (caught([&] { plan(m->mesh, f); })) continue;  // a plane that cuts no piece
      chosen = i;
    }
  ASSERT_GE(chosen, 0);
  o.first_plane = chosen;
  PlanSession session(m->mesh);
  const SessionPlan sp = session.plan(o);
  const Design& d = sp.result.design;
  EXPECT_EQ(design_to_json(d), design_to_json(plan(m->mesh, o).design));
  ASSERT_FALSE(d.pieces.empty());
  EXPECT_EQ(d.first_plane, chosen);  // no twins among grid planes: manual index = planned index
  EXPECT_EQ(d.pieces[0].plane_index, chosen);
  EXPECT_FALSE(d.pieces[0].pivot.has_value());
  // Its largest candidate, whole but for the slits of the pieces joined to it later.
  double largest = 0;
  for (const auto& u : sp.unplaced)
    if (u.plane == chosen) largest = std::max(largest, u.area_mm2);
  for (std::size_t j = 1; j < d.pieces.size(); ++j)
    if (d.pieces[j].plane_index == chosen) largest = std::max(largest, d.pieces[j].candidate_area_mm2);
  EXPECT_GE(d.pieces[0].candidate_area_mm2, largest);
  for (const auto& part : sp.clipped.at(0)) {  // only slits: narrow notches
    Region one{part};
    EXPECT_TRUE(offset(one, -0.5 * (o.thickness_mm + 0.1)).empty()) << area(one);
  }
  EXPECT_NE(d.options_summary.find("--first-plane " + std::to_string(chosen + 1)), std::string::npos);

  PlanOptions bad = o;
  bad.first_plane = static_cast<int>(o.manual_planes.size());
  EXPECT_EQ(code_of([&] { session.plan(bad); }), ExitCode::usage);
  EXPECT_EQ(code_of([&] { plan(m->mesh, bad); }), ExitCode::usage);
  bad.first_plane = -2;
  EXPECT_EQ(code_of([&] { plan(m->mesh, bad); }), ExitCode::usage);
  // A plane that misses the mesh cannot be the first.
  bad = o;
  bad.manual_planes.push_back({{0, 0, 1}, 1000});
  bad.first_plane = static_cast<int>(bad.manual_planes.size()) - 1;
  EXPECT_EQ(code_of([&] { session.plan(bad); }), ExitCode::usage);
  // The session still plans.
  EXPECT_EQ(design_to_json(session.plan(o).result.design), design_to_json(d));
}

TEST(PlannerSession, RecordedPlanesReproduceTheDesign) {
  const LoadedMesh* m = loaded("elephant.off");
  if (!m) GTEST_SKIP() << "no test data";
  PlanOptions o;
  o.grid = {8, 8, 8};
  o.manual_planes.push_back({normalized(Vec3{1, 2, 3}), 5.5});
  const Design d = plan(m->mesh, o).design;
  ASSERT_FALSE(d.planes.empty());
  EXPECT_EQ(d.first_plane, -1);
  // The design file keeps them, exactly.
  const Design back = design_from_json(design_to_json(d), "test");
  ASSERT_EQ(back.planes.size(), d.planes.size());
  for (std::size_t i = 0; i < d.planes.size(); ++i) {
    EXPECT_EQ(back.planes[i].normal, d.planes[i].normal);
    EXPECT_EQ(back.planes[i].offset, d.planes[i].offset);
  }
  // A planes file gives them back bit for bit.
  const std::string path = "/tmp/crdbrd_planes_" + std::to_string(::getpid()) + ".txt";
  write_planes_file(d.planes, path);
  const std::vector<Plane> read = read_planes_file(path);
  std::filesystem::remove(path);
  ASSERT_EQ(read.size(), d.planes.size());
  for (std::size_t i = 0; i < read.size(); ++i) {
    EXPECT_EQ(read[i].normal, d.planes[i].normal) << i;
    EXPECT_EQ(read[i].offset, d.planes[i].offset) << i;
  }
  PlanOptions again;
  again.grid = {0, 0, 0};
  again.manual_planes = read;
  Design r = plan(m->mesh, again).design;
  EXPECT_EQ(r.planes.size(), d.planes.size());
  Design a = d;
  a.options_summary = r.options_summary = "";
  EXPECT_EQ(design_to_json(r), design_to_json(a));
}

TEST(PlannerSession, ExplainGivesAReasonForEveryUnplacedCandidate) {
  const LoadedMesh* m = loaded("bunny00.off");
  if (!m) GTEST_SKIP() << "no test data";
  PlanOptions o = explicit_grid(m->mesh, 4);
  o.manual_planes.push_back({normalized(Vec3{1, 0, 1}), 4.0});
  o.manual_planes.push_back(o.manual_planes[0]);  // a twin
  o.manual_planes.back().offset += 0.5;
  o.manual_planes.push_back({{0, 0, 1}, 1000});   // misses the mesh
  PlanSession session(m->mesh);
  EXPECT_TRUE(session.explain(0).refused.empty());  // no plan yet
  const SessionPlan sp = session.plan(o);
  const int twin = static_cast<int>(o.manual_planes.size()) - 2, miss = twin + 1;
  EXPECT_EQ(sp.planes[twin].twin_of, 0);
  EXPECT_EQ(sp.planes[miss].candidates, 0);
  ASSERT_FALSE(sp.unplaced.empty());
  std::size_t explained = 0;
  for (int i = 0; i < static_cast<int>(sp.planes.size()); ++i) {
    const Explanation ex = session.explain(i);
    std::size_t unplaced_here = 0;
    for (const auto& u : sp.unplaced) unplaced_here += u.plane == i;
    std::size_t refused = 0;
    for (const auto& r : ex.refused) {
      EXPECT_NE(r.reason, Refusal::none) << "plane " << i;
      EXPECT_FALSE(r.why.empty());
      EXPECT_STRNE(refusal_name(r.reason), "none");
      refused += r.reason != Refusal::too_small && r.reason != Refusal::twin && r.reason != Refusal::no_slice;
    }
    EXPECT_GE(refused, unplaced_here) << "plane " << i;
    explained += refused;
    // Pieces that lost area name earlier pieces only.
    for (const auto& c : ex.pieces) {
      EXPECT_GT(c.clipped_mm2, 0);
      for (int b : c.blocked_by) EXPECT_LT(b, c.piece_id);
    }
  }
  EXPECT_GE(explained, sp.unplaced.size());
  EXPECT_EQ(session.explain(twin).refused.at(0).reason, Refusal::twin);
  EXPECT_EQ(session.explain(miss).refused.at(0).reason, Refusal::no_slice);
  EXPECT_TRUE(session.explain(-1).refused.empty());
  EXPECT_TRUE(session.explain(1000).refused.empty());
  // Some piece lost area to an earlier one's sliding path.
  bool blocked = false;
  for (int i = 0; i < static_cast<int>(sp.planes.size()); ++i)
    for (const auto& c : session.explain(i).pieces) blocked = blocked || !c.blocked_by.empty();
  EXPECT_TRUE(blocked);
  for (Refusal r : {Refusal::no_slice, Refusal::too_small, Refusal::twin, Refusal::no_pivot, Refusal::blocked,
                    Refusal::severs_board, Refusal::sliver, Refusal::loosens_joint})
    EXPECT_FALSE(refusal_text(r).empty());
}

}  // namespace
}  // namespace crdbrd
