/// Hand-made designs for the independent assembly check: valid ones must pass, broken ones must
/// fail with the specific reason. Designs are built as JSON here, never by the planner.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <optional>
#include <random>
#include <string>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

#include <nlohmann/json.hpp>

#include "assembly_check.hpp"

using nlohmann::json;
using namespace assembly_check;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kT = 3.0;  // board thickness

struct P2 {
  double s, t;
};
struct P3 {
  double x, y, z;
};
P3 cross(P3 a, P3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }

json j3(P3 p) { return json::array({p.x, p.y, p.z}); }
json ring(const std::vector<P2>& r) {
  json a = json::array();
  for (const P2& p : r) a.push_back(json::array({p.s, p.t}));
  return a;
}

json slit(int partner, P2 mouth, P2 end, double width) {
  return {{"partner", partner},
          {"mouth", json::array({mouth.s, mouth.t})},
          {"end", json::array({end.s, end.t})},
          {"width", width}};
}

json piece(int id, int step, std::optional<int> pivot, P3 origin, P3 u, P3 v, std::optional<P2> dir,
           const std::vector<P2>& outline, json slits = json::array(), json holes = json::array()) {
  json p;
  p["id"] = id;
  p["step"] = step;
  p["pivot"] = pivot ? json(*pivot) : json(nullptr);
  p["origin"] = j3(origin);
  p["u"] = j3(u);
  p["v"] = j3(v);
  p["normal"] = j3(cross(u, v));
  p["direction"] = dir ? json::array({dir->s, dir->t}) : json(nullptr);
  p["outline"] = ring(outline);
  p["holes"] = holes;
  p["slits"] = slits;
  return p;
}

json design(json pieces, std::string mesh = "", double gather = 0.0) {
  json d;
  d["format"] = "crdbrd.design";
  d["version"] = 1;
  d["units"] = "mm";
  d["thickness"] = kT;
  d["clearance"] = 0.0;
  d["min_connection"] = 6.0;
  d["gather"] = gather;
  d["source"] = {{"mesh", mesh},
                 {"triangles", 12},
                 {"transform", json::array({1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1})}};
  d["pieces"] = pieces;
  return d;
}

/// A w x h board centred on (0,0), counter-clockwise, with optional notch of width nw centred at
/// s = 0: from the top edge down to t = end (top = true) or from the bottom edge up to t = end.
std::vector<P2> board(double w, double h, double nw = 0, bool top = true, double end = 0) {
  double W = w / 2, H = h / 2, n = nw / 2;
  if (nw <= 0) return {{-W, -H}, {W, -H}, {W, H}, {-W, H}};
  if (top) return {{-W, -H}, {W, -H}, {W, H}, {n, H}, {n, end}, {-n, end}, {-n, H}, {-W, H}};
  return {{-W, -H}, {-n, -H}, {-n, end}, {n, end}, {n, -H}, {W, -H}, {W, H}, {-W, H}};
}

struct CrossOpts {
  double angle_deg = 90;   // angle between the two planes
  double width = -1;       // slit width (default: exact clearance for the angle)
  double dir_t = -1;       // piece 2 slides along t = dir_t (down)
  bool slit2 = true;       // notch and slit record in piece 2
  bool slit2_record = true;
  double end2 = 0;         // where piece 2's notch ends (t)
  P3 offset2{0, 0, 0};     // piece 2's origin
};

/// Exact slit width for boards of thickness kT crossing at `deg`: the partner's slab, seen over the
/// whole thickness of the slit board, is t*(1+|cos|)/sin wide.
double clear_width(double deg) {
  double a = deg * kPi / 180;
  return kT * (1 + std::fabs(std::cos(a))) / std::sin(a);
}

/// Two 100 x 60 boards crossing at the z axis: piece 1 in the plane x = 0 with a notch from the
/// top, piece 2 (plane through the z axis at `angle` to piece 1) with a notch from the bottom,
/// slid down onto piece 1.
json cross_pieces(const CrossOpts& o) {
  double w = o.width > 0 ? o.width : clear_width(o.angle_deg);
  json p1 = piece(1, 1, std::nullopt, {0, 0, 0}, {0, 1, 0}, {0, 0, 1}, std::nullopt, board(100, 60, w, true, 0),
                  json::array({slit(2, {0, 30}, {0, 0}, w)}));
  // piece 2: u2 at angle phi from the x axis in the xy plane; angle between normals = 90 - phi
  double phi = (90 - o.angle_deg) * kPi / 180;
  P3 u2{std::cos(phi), std::sin(phi), 0};
  json s2 = o.slit2_record ? json::array({slit(1, {0, -30}, {0, o.end2}, w)}) : json::array();
  json p2 = piece(2, 2, 1, o.offset2, u2, {0, 0, 1}, P2{0, o.dir_t},
                  o.slit2 ? board(100, 60, w, false, o.end2) : board(100, 60), s2);
  return json::array({p1, p2});
}

std::string dump(const Result& r) { return report(r); }

/// The check of the two-piece cross of `o`, without a mesh.
Result check_cross(const CrossOpts& o) { return check_design_json(design(cross_pieces(o)), ""); }

/// The cross of `o` must fail, with every kind in `between` reported for pieces 2 and 1, and
/// (if given) without any failure of kind `absent`.
void expect_cross_fails(const CrossOpts& o, std::initializer_list<Kind> between, std::optional<Kind> absent = {}) {
  Result r = check_cross(o);
  EXPECT_FALSE(r.ok);
  for (Kind k : between) EXPECT_TRUE(r.has(k, 2, 1)) << dump(r);
  if (absent) {
    EXPECT_FALSE(r.has(*absent)) << dump(r);
  }
}

/// The message of the first failure of a kind ("" if none).
std::string message_of(const Result& r, Kind k) {
  for (const Failure& f : r.details)
    if (f.kind == k) return f.message;
  return "";
}

/// Temporary directory, removed at the end of the test.
struct TempDir {
  std::filesystem::path path;
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string("crdbrd_assembly_") + info->test_suite_name() + "_" + info->name() + "_" +
                       std::to_string(::getpid());
    for (char& c : name)
      if (c == '/') c = '_';
    path = std::filesystem::temp_directory_path() / name;
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
};

/// An axis-aligned box [lo, hi]^3 as OFF, with quads (the reader must triangulate).
std::string write_cube(const std::filesystem::path& file, P3 lo, P3 hi) {
  std::ofstream f(file);
  f << "OFF\n# test cube\n8 6 0\n";
  for (int i = 0; i < 8; ++i)
    f << ((i & 1) ? hi.x : lo.x) << " " << ((i & 2) ? hi.y : lo.y) << " " << ((i & 4) ? hi.z : lo.z) << "\n";
  f << "4 0 2 3 1\n4 4 5 7 6\n4 0 1 5 4\n4 2 6 7 3\n4 0 4 6 2\n4 1 3 7 5\n";
  return file.string();
}

}  // namespace

// ---------------------------------------------------------------------------------------------

TEST(AssemblyCheck, ValidCrossPasses) {
  Result r = check_cross({});
  EXPECT_TRUE(r.ok) << dump(r);
  EXPECT_EQ(r.pieces, 2u);
  EXPECT_EQ(r.collisions_checked, 1u);
  EXPECT_EQ(r.joints_checked, 1u);
  EXPECT_GT(r.lines_evaluated, 0u);
}

TEST(AssemblyCheck, WrongDirectionCollides) {
  CrossOpts o;
  o.dir_t = +1;  // slid up from below: the notch is on the trailing side
  Result r = check_cross(o);
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(r.has(Kind::Collision, 2, 1)) << dump(r);
  ASSERT_EQ(r.count(Kind::Collision), 1u) << dump(r);
  // the final position is fine, only the path is blocked
  EXPECT_NE(message_of(r, Kind::Collision).find("while sliding in"), std::string::npos) << dump(r);
  EXPECT_EQ(r.details.size(), 1u) << dump(r);
}

TEST(AssemblyCheck, MissingSlitFails) {
  CrossOpts o;
  o.slit2 = false;  // no notch in piece 2 ...
  o.slit2_record = false;  // ... and no slit record
  expect_cross_fails(o, {Kind::MissingSlit, Kind::Collision});  // and the boards overlap at the end
}

TEST(AssemblyCheck, SlitRecordWithoutNotchFails) {
  CrossOpts o;
  o.slit2 = false;  // the record says there is a slit, but the outline has no notch
  o.slit2_record = true;
  expect_cross_fails(o, {Kind::BadSlit, Kind::Collision}, Kind::MissingSlit);
}

TEST(AssemblyCheck, BlockedPathFails) {
  // piece 1: plane x = 0, 100 wide (y) x 120 high (z from -30 to 90), notch for piece 3 from the
  // top down to z = 0, and a horizontal notch for the blocker from its left edge at z = 60.
  double n = kT / 2;
  std::vector<P2> o1 = {{-50, -30}, {50, -30}, {50, 90},   {n, 90},    {n, 0},     {-n, 0},
                        {-n, 90},   {-50, 90}, {-50, 60 + n}, {-10, 60 + n}, {-10, 60 - n}, {-50, 60 - n}};
  json p1 = piece(1, 1, std::nullopt, {0, 0, 0}, {0, 1, 0}, {0, 0, 1}, std::nullopt, o1,
                  json::array({slit(3, {0, 90}, {0, 0}, kT), slit(2, {-50, 60}, {-10, 60}, kT)}));
  // piece 2 (the blocker): horizontal board z = 60, x in [-20,20], y in [-45,10], notch along y at
  // x = 0 from its front edge y = 10 back to y = -10; slides along +y onto piece 1.
  std::vector<P2> o2 = {{-20, -45}, {20, -45}, {20, 10}, {n, 10}, {n, -10}, {-n, -10}, {-n, 10}, {-20, 10}};
  json p2 = piece(2, 2, 1, {0, 0, 60}, {1, 0, 0}, {0, 1, 0}, P2{0, 1}, o2,
                  json::array({slit(1, {0, 10}, {0, -10}, kT)}));
  // piece 3: the cross member of the valid cross, slid down from above through the blocker
  json p3 = piece(3, 3, 1, {0, 0, 0}, {1, 0, 0}, {0, 0, 1}, P2{0, -1}, board(100, 60, kT, false, 0),
                  json::array({slit(1, {0, -30}, {0, 0}, kT)}));
  Result r = check_design_json(design(json::array({p1, p2, p3})), "");
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(r.has(Kind::Collision, 3, 2)) << dump(r);
  // nothing else is wrong: the blocker itself is a valid joint, piece 3 fits piece 1
  EXPECT_EQ(r.details.size(), 1u) << dump(r);
  EXPECT_NE(message_of(r, Kind::Collision).find("while sliding in"), std::string::npos) << dump(r);

  // without piece 3 (and piece 1's slit record towards it) the two-piece design is valid
  json p1only = p1;
  p1only["slits"].erase(0);
  Result ok = check_design_json(design(json::array({p1only, p2})), "");
  EXPECT_TRUE(ok.ok) << dump(ok);
  // and if piece 3 goes in before the blocker, the order is fine
  p3["step"] = 2;
  p2["step"] = 3;
  Result swapped = check_design_json(design(json::array({p1, p2, p3})), "");
  EXPECT_TRUE(swapped.ok) << dump(swapped);
}

TEST(AssemblyCheck, PieceInTwoPartsFails) {
  // outline of two rectangles joined by a zero-width bridge (an edge walked there and back)
  std::vector<P2> two = {{-50, -30}, {-5, -30}, {-5, 0},  {5, 0},  {5, -30}, {50, -30},
                         {50, 30},   {5, 30},   {5, 0},   {-5, 0}, {-5, 30}, {-50, 30}};
  json pieces = cross_pieces({});
  pieces[0]["outline"] = ring(two);
  pieces[0]["slits"] = json::array();
  Result r = check_design_json(design(pieces), "");
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(r.has(Kind::NotConnected, 1)) << dump(r);

  // a hole cutting the board from top to bottom
  json pieces2 = cross_pieces({});
  pieces2[1]["holes"] = json::array({ring({{30, -30}, {30, 30}, {35, 30}, {35, -30}})});
  Result r2 = check_design_json(design(pieces2), "");
  EXPECT_TRUE(r2.has(Kind::NotConnected, 2)) << dump(r2);

  // a proper hole is fine
  json pieces3 = cross_pieces({});
  pieces3[1]["holes"] = json::array({ring({{30, -20}, {30, 20}, {35, 20}, {35, -20}})});
  Result r3 = check_design_json(design(pieces3), "");
  EXPECT_TRUE(r3.ok) << dump(r3);

  // an island inside a hole (a second hole inside the first) is a second part
  json pieces4 = cross_pieces({});
  pieces4[1]["holes"] = json::array({ring({{20, -20}, {20, 20}, {40, 20}, {40, -20}}),
                                     ring({{25, -5}, {25, 5}, {30, 5}, {30, -5}})});
  Result r4 = check_design_json(design(pieces4), "");
  EXPECT_TRUE(r4.has(Kind::NotConnected, 2)) << dump(r4);

  // a figure eight (self-crossing outline)
  json pieces5 = cross_pieces({});
  pieces5[0]["outline"] = ring({{-50, -30}, {50, 30}, {50, -30}, {-50, 30}});
  pieces5[0]["slits"] = json::array();
  Result r5 = check_design_json(design(pieces5), "");
  EXPECT_TRUE(r5.has(Kind::NotConnected, 1)) << dump(r5);
}

TEST(AssemblyCheck, PieceOutsideMeshFails) {
  TempDir tmp;
  std::string big = write_cube(tmp.path / "big.off", {-60, -60, -40}, {60, 60, 40});
  std::string small = write_cube(tmp.path / "small.off", {-40, -60, -40}, {40, 60, 40});
  Result ok = check_design_json(design(cross_pieces({}), big), "");
  EXPECT_TRUE(ok.ok) << dump(ok);
  EXPECT_TRUE(ok.mesh_checked);
  EXPECT_GT(ok.samples_tested, 200u);
  EXPECT_EQ(ok.samples_outside, 0u);

  // piece 2 spans x in [-50, 50]: sticks out of the small box by 10 mm on both sides;
  // piece 1 (plane x = 0, y in [-50, 50]) stays inside
  Result bad = check_design_json(design(cross_pieces({}), small), "");
  EXPECT_FALSE(bad.ok);
  EXPECT_TRUE(bad.has(Kind::OutsideMesh, 2)) << dump(bad);
  EXPECT_FALSE(bad.has(Kind::OutsideMesh, 1)) << dump(bad);
  EXPECT_EQ(bad.details.size(), 1u) << dump(bad);

  // the explicit mesh argument overrides source.mesh
  Result over = check_design_json(design(cross_pieces({}), big), small);
  EXPECT_TRUE(over.has(Kind::OutsideMesh, 2)) << dump(over);

  // source.transform is applied: a unit cube scaled by 120 x 120 x 80 and centred
  std::string unit = write_cube(tmp.path / "unit.off", {0, 0, 0}, {1, 1, 1});
  json d = design(cross_pieces({}), unit);
  d["source"]["transform"] = json::array({120, 0, 0, -60, 0, 120, 0, -60, 0, 0, 80, -40, 0, 0, 0, 1});
  Result tr = check_design_json(d, "");
  EXPECT_TRUE(tr.ok) << dump(tr);
  d["source"]["transform"] = json::array({80, 0, 0, -40, 0, 120, 0, -60, 0, 0, 80, -40, 0, 0, 0, 1});
  Result tr2 = check_design_json(d, "");
  EXPECT_TRUE(tr2.has(Kind::OutsideMesh, 2)) << dump(tr2);

  // gather > 0: pieces may leave the mesh by gather + 0.5 mm
  Result g = check_design_json(design(cross_pieces({}), small, 10.0), "");
  EXPECT_TRUE(g.ok) << dump(g);
  Result g2 = check_design_json(design(cross_pieces({}), small, 5.0), "");
  EXPECT_TRUE(g2.has(Kind::OutsideMesh, 2)) << dump(g2);

  // within 0.1 mm of the surface counts as inside
  std::string tight = write_cube(tmp.path / "tight.off", {-49.95, -50, -30}, {49.95, 50, 30});
  Result t = check_design_json(design(cross_pieces({}), tight), "");
  EXPECT_TRUE(t.ok) << dump(t);
  std::string tighter = write_cube(tmp.path / "tighter.off", {-49.5, -50, -30}, {49.5, 50, 30});
  Result t2 = check_design_json(design(cross_pieces({}), tighter), "");
  EXPECT_TRUE(t2.has(Kind::OutsideMesh, 2)) << dump(t2);

  // a named mesh that cannot be read is an error; a source.mesh that is not found is skipped
  Result missing = check_design_json(design(cross_pieces({})), (tmp.path / "nope.off").string());
  EXPECT_TRUE(missing.has(Kind::MeshError)) << dump(missing);
  Result skipped = check_design_json(design(cross_pieces({}), (tmp.path / "nope.off").string()), "");
  EXPECT_TRUE(skipped.ok) << dump(skipped);
  EXPECT_FALSE(skipped.mesh_checked);
}

TEST(AssemblyCheck, PivotNotTouchingFails) {
  CrossOpts o;
  o.offset2 = {0, 80, 0};  // piece 2 moved 80 mm along y: parallel to where it should be
  expect_cross_fails(o, {Kind::PivotNotTouching, Kind::SlitEndsApart}, Kind::Collision);
}

TEST(AssemblyCheck, NonOrthogonalCrossPasses) {
  CrossOpts o;
  o.angle_deg = 60;  // slit width t*(1+cos 60)/sin 60 = 5.196 mm
  Result r = check_cross(o);
  EXPECT_TRUE(r.ok) << dump(r);
  o.angle_deg = 45;
  Result r45 = check_cross(o);
  EXPECT_TRUE(r45.ok) << dump(r45);
  o.angle_deg = 120;  // the same with the other orientation of the normal
  Result r120 = check_cross(o);
  EXPECT_TRUE(r120.ok) << dump(r120);
}

TEST(AssemblyCheck, NonOrthogonalSlitOnlyAsWideAsTheMidPlaneFootprintCollides) {
  // t/sin(60) = 3.464 mm is the partner's footprint on the mid-plane only; over the thickness of
  // the slit board the partner's slab sweeps t*cot(60) = 1.73 mm further: 0.87 mm per side
  CrossOpts o;
  o.angle_deg = 60;
  o.width = kT / std::sin(60 * kPi / 180);
  Result r = check_cross(o);
  EXPECT_TRUE(r.has(Kind::Collision, 2, 1)) << dump(r);
  EXPECT_FALSE(r.has(Kind::BadSlit)) << dump(r);  // the width rule itself is (t + c)/sin
}

TEST(AssemblyCheck, ToleranceOfTheJoint) {
  // piece 2's notch 0.01 mm too deep / too short: within the 0.02 mm penetration tolerance
  for (double e : {-0.01, 0.01}) {
    CrossOpts o;
    o.end2 = e;
    Result r = check_cross(o);
    EXPECT_TRUE(r.ok) << e << "\n" << dump(r);
  }
  // 0.5 mm too short: the boards overlap 0.5 mm along the joint line in the final state
  CrossOpts o;
  o.end2 = -0.5;
  Result r = check_cross(o);
  EXPECT_TRUE(r.has(Kind::Collision, 2, 1)) << dump(r);
  EXPECT_NE(message_of(r, Kind::Collision).find("final assembly"), std::string::npos) << dump(r);
  // 0.5 mm too deep: no overlap, still touching via the slit walls, ends 0.5 mm apart
  o.end2 = 0.5;
  Result r2 = check_cross(o);
  EXPECT_FALSE(r2.has(Kind::Collision)) << dump(r2);
  EXPECT_FALSE(r2.has(Kind::PivotNotTouching)) << dump(r2);
  EXPECT_TRUE(r2.has(Kind::SlitEndsApart, 2, 1)) << dump(r2);
  // slits 0.1 mm too narrow: the walls sink 0.05 mm into the partner
  CrossOpts n;
  n.width = kT - 0.1;
  Result r3 = check_cross(n);
  EXPECT_TRUE(r3.has(Kind::Collision, 2, 1)) << dump(r3);
  EXPECT_TRUE(r3.has(Kind::BadSlit)) << dump(r3);
  // 0.02 mm too narrow (0.01 per side): tolerated as a collision, still a bad width
  n.width = kT - 0.02;
  Result r4 = check_cross(n);
  EXPECT_FALSE(r4.has(Kind::Collision)) << dump(r4);
  EXPECT_TRUE(r4.has(Kind::BadSlit)) << dump(r4);
  // wider slits with the matching clearance are fine (contact tolerance 0.05 + clearance)
  n.width = kT + 0.3;
  json d5 = design(cross_pieces(n));
  d5["clearance"] = 0.3;
  Result r5 = check_design_json(d5, "");
  EXPECT_TRUE(r5.ok) << dump(r5);
  // ... but not without the clearance: the slit walls stand 0.15 mm off the partner's faces and
  // the boards only meet at the slit ends
  d5["clearance"] = 0.0;
  Result r6 = check_design_json(d5, "");
  EXPECT_TRUE(r6.has(Kind::JointTooShort, 2, 1)) << dump(r6);
}

TEST(AssemblyCheck, ShortJointFails) {
  // piece 2 only 4 mm high around the joint: 4 mm < min_connection 6 mm
  double n = kT / 2;
  json pieces = cross_pieces({});
  pieces[1]["outline"] = ring({{-50, -2}, {-n, -2}, {-n, 0}, {n, 0}, {n, -2}, {50, -2}, {50, 2}, {-50, 2}});
  pieces[1]["slits"] = json::array({slit(1, {0, -2}, {0, 0}, kT)});
  Result r = check_design_json(design(pieces), "");
  EXPECT_TRUE(r.has(Kind::JointTooShort, 2, 1)) << dump(r);
  EXPECT_EQ(r.details.size(), 1u) << dump(r);
}

TEST(AssemblyCheck, SideSlideOntoPivotCollides) {
  // piece 2 slides sideways (along its own u) instead of along the slit: its slit walls cut
  // through piece 1
  CrossOpts o;
  json pieces = cross_pieces(o);
  pieces[1]["direction"] = json::array({1, 0});
  Result r = check_design_json(design(pieces), "");
  EXPECT_TRUE(r.has(Kind::Collision, 2, 1)) << dump(r);
  // an oblique direction (slit direction tilted by 30 degrees) also collides
  pieces[1]["direction"] = json::array({std::sin(0.5236), -std::cos(0.5236)});
  Result r2 = check_design_json(design(pieces), "");
  EXPECT_TRUE(r2.has(Kind::Collision, 2, 1)) << dump(r2);
}

TEST(AssemblyCheck, CoplanarAndParallelPieces) {
  // piece 3 is coplanar with piece 2 (plane y = 0), to its right (x in [60, 80]); it does not
  // touch piece 1 (this is a test of the sweep of parallel boards only)
  json pieces = cross_pieces({});
  pieces.push_back(piece(3, 3, 1, {0, 0, 0}, {1, 0, 0}, {0, 0, 1}, P2{-1, 0}, {{60, -10}, {80, -10}, {80, 10}, {60, 10}}));
  // slid along -x from the far right: the path is clear
  Result r = check_design_json(design(pieces), "");
  EXPECT_FALSE(r.has(Kind::Collision)) << dump(r);
  EXPECT_TRUE(r.has(Kind::PivotNotTouching, 3, 1)) << dump(r);
  // slid along +x, i.e. from the far left: it passes through piece 2 (coplanar) and piece 1
  pieces[2]["direction"] = json::array({1, 0});
  Result r2 = check_design_json(design(pieces), "");
  EXPECT_TRUE(r2.has(Kind::Collision, 3, 2)) << dump(r2);
  EXPECT_TRUE(r2.has(Kind::Collision, 3, 1)) << dump(r2);
  EXPECT_NE(message_of(r2, Kind::Collision).find("while sliding in"), std::string::npos) << dump(r2);
  // slid down (-z) onto its place: clear
  pieces[2]["direction"] = json::array({0, -1});
  Result r3 = check_design_json(design(pieces), "");
  EXPECT_FALSE(r3.has(Kind::Collision)) << dump(r3);
  // parallel to piece 2 at 2 mm (closer than the thickness), overlapping it in projection
  pieces[2]["origin"] = j3({0, 2, 0});
  pieces[2]["outline"] = ring({{20, -10}, {40, -10}, {40, 10}, {20, 10}});
  Result r4 = check_design_json(design(pieces), "");
  EXPECT_TRUE(r4.has(Kind::Collision, 3, 2)) << dump(r4);
  EXPECT_NE(message_of(r4, Kind::Collision).find("final assembly"), std::string::npos) << dump(r4);
  // ... at 3 mm the faces touch: no collision
  pieces[2]["origin"] = j3({0, 3, 0});
  Result r5 = check_design_json(design(pieces), "");
  EXPECT_FALSE(r5.has(Kind::Collision)) << dump(r5);
  // coplanar and edge to edge with piece 2 (x in [50, 70]), slid along -z: touching is fine
  pieces[2]["origin"] = j3({0, 0, 0});
  pieces[2]["outline"] = ring({{50, -10}, {70, -10}, {70, 10}, {50, 10}});
  Result r6 = check_design_json(design(pieces), "");
  EXPECT_FALSE(r6.has(Kind::Collision)) << dump(r6);
  // ... 0.5 mm into it: overlap
  pieces[2]["outline"] = ring({{49.5, -10}, {70, -10}, {70, 10}, {49.5, 10}});
  Result r7 = check_design_json(design(pieces), "");
  EXPECT_TRUE(r7.has(Kind::Collision, 3, 2)) << dump(r7);
}

TEST(AssemblyCheck, FormatFailures) {
  json ok = design(cross_pieces({}));
  {
    json d = ok;
    d["format"] = "something";
    EXPECT_TRUE(check_design_json(d, "").has(Kind::Format));
  }
  {
    json d = ok;
    d["version"] = 2;
    EXPECT_TRUE(check_design_json(d, "").has(Kind::Format));
  }
  {
    json d = ok;  // two roots: two separate sculptures
    d["pieces"][1]["pivot"] = nullptr;
    Result r = check_design_json(d, "");
    EXPECT_TRUE(r.has(Kind::Format)) << dump(r);
    EXPECT_NE(dump(r).find("separate sculptures"), std::string::npos) << dump(r);
  }
  {
    json d = ok;  // duplicate ids
    d["pieces"][1]["id"] = 1;
    EXPECT_TRUE(check_design_json(d, "").has(Kind::Format));
  }
  {
    json d = ok;  // pivot at a later step
    d["pieces"][0]["step"] = 3;
    EXPECT_TRUE(check_design_json(d, "").has(Kind::Format));
  }
  {
    json d = ok;  // non-unit direction
    d["pieces"][1]["direction"] = json::array({0, -1.001});
    Result r = check_design_json(d, "");
    EXPECT_TRUE(r.has(Kind::Format, 2)) << dump(r);
  }
  {
    json d = ok;  // u not orthogonal to v
    d["pieces"][1]["u"] = json::array({1, 0, 0.01});
    EXPECT_TRUE(check_design_json(d, "").has(Kind::Format, 2));
  }
  {
    json d = ok;  // normal = -(u x v)
    d["pieces"][1]["normal"] = json::array({0, 1, 0});
    EXPECT_TRUE(check_design_json(d, "").has(Kind::Format, 2));
  }
  {
    json d = ok;  // ring with 2 points
    d["pieces"][1]["outline"] = json::array({json::array({0, 0}), json::array({1, 1})});
    EXPECT_TRUE(check_design_json(d, "").has(Kind::Format, 2));
  }
  {
    json d = ok;  // non-number
    d["pieces"][1]["outline"][0][0] = "x";
    EXPECT_TRUE(check_design_json(d, "").has(Kind::Format, 2));
  }
  {
    json d = ok;  // clockwise outline
    json o = d["pieces"][1]["outline"];
    json rev = json::array();
    for (auto it = o.rbegin(); it != o.rend(); ++it) rev.push_back(*it);
    d["pieces"][1]["outline"] = rev;
    EXPECT_TRUE(check_design_json(d, "").has(Kind::Format, 2));
  }
  {
    json d = ok;  // missing pivot target
    d["pieces"][1]["pivot"] = 7;
    EXPECT_TRUE(check_design_json(d, "").has(Kind::Format, 2));
  }
  {
    json d = ok;  // slit mouth off the contour
    d["pieces"][1]["slits"][0]["mouth"] = json::array({0, -29});
    EXPECT_TRUE(check_design_json(d, "").has(Kind::BadSlit, 2));
  }
  {
    TempDir tmp;  // file-level errors
    Result r = check_design_file((tmp.path / "none.json").string(), "");
    EXPECT_TRUE(r.has(Kind::Format));
    std::ofstream(tmp.path / "bad.json") << "{ not json";
    EXPECT_TRUE(check_design_file((tmp.path / "bad.json").string(), "").has(Kind::Format));
    std::ofstream(tmp.path / "good.json") << ok.dump(2);
    Result g = check_design_file((tmp.path / "good.json").string(), "");
    EXPECT_TRUE(g.ok) << dump(g);
  }
}

TEST(AssemblyCheck, CheckProgramExitCodes) {
  // the crdbrd-check executable sits next to this test binary
  std::filesystem::path self = std::filesystem::canonical("/proc/self/exe");
  std::filesystem::path prog = self.parent_path() / "crdbrd-check";
  if (!std::filesystem::exists(prog)) GTEST_SKIP() << "crdbrd-check not built next to " << self;
  TempDir tmp;
  std::ofstream(tmp.path / "good.json") << design(cross_pieces({})).dump();
  CrossOpts o;
  o.dir_t = 1;
  std::ofstream(tmp.path / "bad.json") << design(cross_pieces(o)).dump();
  auto run = [&](const std::string& args) {
    std::string cmd = prog.string() + " " + args + " > " + (tmp.path / "out.txt").string() + " 2>&1";
    int st = std::system(cmd.c_str());
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  };
  EXPECT_EQ(run((tmp.path / "good.json").string()), 0);
  EXPECT_EQ(run((tmp.path / "bad.json").string()), 1);
  EXPECT_EQ(run(""), 2);
  EXPECT_EQ(run("--bogus x.json"), 2);
}

// ---------------------------------------------------------------------------------------------
// a sizeable valid design: an egg crate of nx boards (planes x = const, notches from the top)
// and ny boards (planes y = const, notches from the bottom), assembled x1, y1, x2, y2, ...
// with every board engaging all perpendicular boards already placed. The x boards have a
// finely zig-zagged bottom edge so that outlines have ~2000 vertices.

namespace {

json egg_crate(int nx, int ny, int zig) {
  const double gap = 20, H = 30;
  const double X = (nx - 1) * gap / 2 + 10, Y = (ny - 1) * gap / 2 + 10;
  const double n = kT / 2;
  auto xs = [&](int i) { return -((nx - 1) * gap) / 2 + i * gap; };
  auto ys = [&](int j) { return -((ny - 1) * gap) / 2 + j * gap; };
  json pieces = json::array();
  int step = 0;
  auto xid = [&](int i) { return 1 + 2 * i; };       // ids: x boards odd
  auto yid = [&](int j) { return 2 + 2 * j; };       // y boards even
  for (int k = 0; k < std::max(nx, ny); ++k) {
    if (k < nx) {
      // x board k: plane x = xs(k); s = y, t = z; notches from the top at every y board
      std::vector<P2> o;
      // bottom edge, zig-zag, left to right
      for (int z = 0; z <= zig; ++z) o.push_back({-Y + 2 * Y * z / zig, -H - ((z % 2) ? 0.4 : 0.0)});
      o.push_back({Y, H});
      json slits = json::array();
      for (int j = ny - 1; j >= 0; --j) {
        double y = ys(j);
        o.push_back({y + n, H});
        o.push_back({y + n, 0});
        o.push_back({y - n, 0});
        o.push_back({y - n, H});
        slits.push_back(slit(yid(j), {y, H}, {y, 0}, kT));
      }
      o.push_back({-Y, H});
      std::optional<int> pivot;
      std::optional<P2> dir;
      if (k > 0) {
        pivot = yid(std::min(k - 1, ny - 1));
        dir = P2{0, 1};  // slides up from below
      }
      pieces.push_back(piece(xid(k), ++step, pivot, {xs(k), 0, 0}, {0, 1, 0}, {0, 0, 1}, dir, o, slits));
    }
    if (k < ny) {
      // y board k: plane y = ys(k); s = x, t = z; notches from the bottom at every x board
      std::vector<P2> o;
      json slits = json::array();
      o.push_back({-X, -H});
      for (int i = 0; i < nx; ++i) {
        double x = xs(i);
        o.push_back({x - n, -H});
        o.push_back({x - n, 0});
        o.push_back({x + n, 0});
        o.push_back({x + n, -H});
        slits.push_back(slit(xid(i), {x, -H}, {x, 0}, kT));
      }
      o.push_back({X, -H});
      o.push_back({X, H});
      o.push_back({-X, H});
      pieces.push_back(piece(yid(k), ++step, xid(std::min(k, nx - 1)), {0, ys(k), 0}, {1, 0, 0}, {0, 0, 1},
                             P2{0, -1}, o, slits));
    }
  }
  return pieces;
}

}  // namespace

TEST(AssemblyCheck, EggCrate100PiecesValid) {
  TempDir tmp;
  std::string cube = write_cube(tmp.path / "cube.off", {-600, -600, -40}, {600, 600, 40});
  json d = design(egg_crate(50, 50, 2000), cube);
  auto t0 = std::chrono::steady_clock::now();
  Result r = check_design_json(d, "");
  double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_TRUE(r.ok) << dump(r);
  EXPECT_EQ(r.pieces, 100u);
  EXPECT_EQ(r.pairs_total, 100u * 99u / 2u);
  EXPECT_GE(r.collisions_checked, 2500u);
  EXPECT_GT(r.samples_tested, 50000u);
  std::printf("egg crate, 100 pieces: %.3f s (%zu pairs past culling, %zu lines, %zu samples)\n", sec,
              r.collisions_checked, r.lines_evaluated, r.samples_tested);
  // Time is printed, not asserted (the bench target measures speed).

  // one y board (id 22, placed after x boards 1, 3, ..., 21) slid up instead of down: its
  // notches trail, it runs into each of the 11 x boards already there
  json& y10 = d["pieces"][21];
  ASSERT_EQ(y10["id"], 22);
  y10["direction"] = json::array({0, 1});
  Result r2 = check_design_json(d, "");
  EXPECT_EQ(r2.count(Kind::Collision), 11u) << dump(r2);
  EXPECT_TRUE(r2.has(Kind::Collision, 22, 1)) << dump(r2);
  EXPECT_TRUE(r2.has(Kind::Collision, 22, 21)) << dump(r2);
  EXPECT_FALSE(r2.has(Kind::Collision, 22, 23)) << dump(r2);
  EXPECT_EQ(r2.details.size(), 11u) << dump(r2);
}

// ---------------------------------------------------------------------------------------------
// The collision test against brute force: random pairs of boards (random planes, star-shaped
// outlines, random insertion directions, some parallel), compared with 3D point sampling that
// uses an independent membership test of the swept board (ray casting along the direction).
//  * a point 0.3 mm deep inside both boards (a ball of radius 0.3 fits) => a collision must be
//    reported;
//  * a reported collision with >= 0.3 mm overlap => sampling finds a point in both boards
//    (dilated by 0.1 mm, the sampling step).

namespace {

struct V {
  double x, y, z;
};
V operator+(V a, V b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
V operator-(V a, V b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
V operator*(V a, double k) { return {a.x * k, a.y * k, a.z * k}; }
double dot(V a, V b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
V crs(V a, V b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
V unit(V a) { return a * (1 / std::sqrt(dot(a, a))); }

struct Board {
  V o, u, v, n;
  std::vector<P2> poly;  // counter-clockwise
  P2 dir{0, 0};
  bool swept = false;
};

bool in_poly(const std::vector<P2>& r, double s, double t) {
  bool in = false;
  for (std::size_t i = 0, m = r.size(); i < m; ++i) {
    const P2 &a = r[i], &b = r[(i + 1) % m];
    if ((a.t > t) != (b.t > t) && a.s + (t - a.t) * (b.s - a.s) / (b.t - a.t) > s) in = !in;
  }
  return in;
}

/// p + lambda*dir in poly for some lambda >= 0 (ray against every edge).
bool in_sweep(const Board& b, double s, double t) {
  if (!b.swept) return in_poly(b.poly, s, t);
  if (in_poly(b.poly, s, t)) return true;
  for (std::size_t i = 0, m = b.poly.size(); i < m; ++i) {
    const P2 &a = b.poly[i], &c = b.poly[(i + 1) % m];
    // solve (s,t) + l*dir = a + k*(c - a), l >= 0, 0 <= k <= 1
    double ex = c.s - a.s, ey = c.t - a.t;
    double det = b.dir.s * (-ey) - b.dir.t * (-ex);
    if (std::fabs(det) < 1e-14) continue;
    double rx = a.s - s, ry = a.t - t;
    double l = (rx * (-ey) - ry * (-ex)) / det;
    double k = (b.dir.s * ry - b.dir.t * rx) / det;
    if (l >= 0 && k >= 0 && k <= 1) return true;
  }
  return false;
}

/// Is the 3D point in the (swept) board, with margin m (m > 0: a ball of radius m fits; m < 0:
/// within -m of it)? The in-plane disk is approximated by 8 directions.
bool in_board(const Board& b, V x, double h, double m) {
  V d = x - b.o;
  double w = dot(d, b.n), s = dot(d, b.u), t = dot(d, b.v);
  if (std::fabs(w) > h - m) return false;
  bool c = in_sweep(b, s, t);
  if (m > 0 && !c) return false;
  if (m < 0 && c) return true;
  double r = std::fabs(m);
  for (int k = 0; k < 8; ++k) {
    bool q = in_sweep(b, s + r * std::cos(k * kPi / 4), t + r * std::sin(k * kPi / 4));
    if (m > 0 && !q) return false;
    if (m < 0 && q) return true;
  }
  return m > 0;
}

json board_json(int id, int step, std::optional<int> pivot, const Board& b) {
  json p = piece(id, step, pivot, {b.o.x, b.o.y, b.o.z}, {b.u.x, b.u.y, b.u.z}, {b.v.x, b.v.y, b.v.z},
                 b.swept ? std::optional<P2>(b.dir) : std::nullopt, b.poly);
  p["normal"] = j3({b.n.x, b.n.y, b.n.z});
  return p;
}

/// Brute force: sample B's board (where it can meet A's slab) and test membership in A's sweep.
bool brute_meet(const Board& A, const Board& B, double h, double m) {
  double lo_s = 1e9, hi_s = -1e9, lo_t = 1e9, hi_t = -1e9;
  for (const P2& p : B.poly) {
    lo_s = std::min(lo_s, p.s); hi_s = std::max(hi_s, p.s);
    lo_t = std::min(lo_t, p.t); hi_t = std::max(hi_t, p.t);
  }
  const double step = 0.1;
  // w_A as an affine function of (s, t, w) on B
  double g0 = dot(B.o - A.o, A.n), gs = dot(B.u, A.n), gt = dot(B.v, A.n), gw = dot(B.n, A.n);
  double gl = std::sqrt(gs * gs + gt * gt);
  std::vector<double> ws;
  for (int k = 0; k <= 6; ++k) ws.push_back(-(h - std::max(m, 0.0)) + k * (2 * (h - std::max(m, 0.0))) / 6);
  for (double w : ws) {
    if (gl < 1e-9) {  // parallel: the whole region
      if (std::fabs(g0 + gw * w) > h + std::max(-m, 0.0)) continue;
      for (double s = lo_s; s <= hi_s; s += 0.25)
        for (double t = lo_t; t <= hi_t; t += 0.25) {
          V x = B.o + B.u * s + B.v * t + B.n * w;
          if (in_board(B, x, h, m) && in_board(A, x, h, m)) return true;
        }
      continue;
    }
    // strip |w_A| <= h (+ margin): across coordinate a along (gs,gt)/gl, along coordinate b
    double ex = gs / gl, ey = gt / gl;
    double amid = -(g0 + gw * w) / gl, ahalf = (h + 0.2) / gl;
    double bmax = std::max({std::fabs(lo_s), std::fabs(hi_s), std::fabs(lo_t), std::fabs(hi_t)}) * 1.5;
    for (double a = amid - ahalf; a <= amid + ahalf; a += step)
      for (double bb = -bmax; bb <= bmax; bb += step) {
        double s = a * ex - bb * ey, t = a * ey + bb * ex;
        if (s < lo_s - 1 || s > hi_s + 1 || t < lo_t - 1 || t > hi_t + 1) continue;
        V x = B.o + B.u * s + B.v * t + B.n * w;
        if (in_board(B, x, h, m) && in_board(A, x, h, m)) return true;
      }
  }
  return false;
}

double reported_overlap(const Result& r) {
  for (const Failure& f : r.details) {
    if (f.kind != Kind::Collision) continue;
    auto p = f.message.find(": ");
    if (p != std::string::npos) return std::atof(f.message.c_str() + p + 2);
  }
  return 0;
}

}  // namespace

TEST(AssemblyCheck, RandomPairsAgreeWithPointSampling) {
  std::mt19937 rng(20240611);
  std::uniform_real_distribution<double> U(-1, 1);
  auto rnd_unit = [&]() {
    for (;;) {
      V a{U(rng), U(rng), U(rng)};
      if (dot(a, a) > 0.05 && dot(a, a) < 1) return unit(a);
    }
  };
  auto frame = [&](Board& b, V n) {
    b.n = n;
    V a = std::fabs(n.x) < 0.9 ? V{1, 0, 0} : V{0, 1, 0};
    b.u = unit(crs(a, n));
    b.v = crs(b.n, b.u);
  };
  auto star = [&](double rmin, double rmax, double cx, double cy) {
    std::vector<P2> p;
    int k = 7 + static_cast<int>((U(rng) + 1) * 4);
    for (int i = 0; i < k; ++i) {
      double a = 2 * kPi * (i + 0.3 * U(rng)) / k, r = rmin + (rmax - rmin) * 0.5 * (U(rng) + 1);
      p.push_back({cx + r * std::cos(a), cy + r * std::sin(a)});
    }
    return p;
  };
  const double h = kT / 2;
  int deep = 0, clear = 0, reported = 0, finals = 0, cases = 0, parallel = 0;
  std::string mismatches;
  for (int it = 0; it < 240; ++it) {
    Board A, B;
    frame(B, rnd_unit());
    B.o = {U(rng) * 5, U(rng) * 5, U(rng) * 5};
    B.poly = star(8, 25, 0, 0);
    V na = rnd_unit();
    bool par = it % 8 == 7;
    if (par) {
      na = dot(na, B.n) > 0 ? B.n : B.n * -1;
      ++parallel;
    } else if (crs(na, B.n).x * crs(na, B.n).x + crs(na, B.n).y * crs(na, B.n).y + crs(na, B.n).z * crs(na, B.n).z < 0.04) {
      continue;  // nearly parallel: covered by the parallel cases
    }
    frame(A, na);
    A.o = par ? B.o + B.n * (U(rng) * 4) + B.u * (U(rng) * 30) : V{U(rng) * 15, U(rng) * 15, U(rng) * 15};
    A.poly = star(5, 20, U(rng) * 10, U(rng) * 10);
    double ang = kPi * U(rng);
    A.dir = {std::cos(ang), std::sin(ang)};
    if (it % 2) {  // move A away in its plane, so that mostly the path decides
      double off = kPi * U(rng);
      A.o = A.o + A.u * (40 * std::cos(off)) + A.v * (40 * std::sin(off));
    }
    ++cases;
    Board As = A;  // A as it slides in; A itself is its final position
    As.swept = true;
    json d = design(json::array({board_json(1, 1, std::nullopt, B), board_json(2, 2, 1, As)}));
    Result r = check_design_json(d, "");
    bool hit = r.has(Kind::Collision, 2, 1);
    std::string msg = message_of(r, Kind::Collision);
    bool final_hit = hit && msg.find("final assembly") != std::string::npos;
    bool is_deep = brute_meet(As, B, h, 0.3);          // on the way in (final position included)
    bool is_deep_final = brute_meet(A, B, h, 0.3);     // in the final position
    double ov = reported_overlap(r);
    if (is_deep) ++deep;
    if (hit) ++reported;
    if (final_hit) ++finals;
    std::string c = "case " + std::to_string(it) + ": ";
    if (is_deep && !hit) mismatches += c + "deep overlap on the way in not reported\n";
    if (is_deep_final && !final_hit) mismatches += c + "deep final overlap not reported as such: " + msg + "\n";
    if (hit && !final_hit && ov >= 0.3 && !brute_meet(As, B, h, -0.1))
      mismatches += c + "reported but not found: " + msg + "\n";
    if (final_hit && ov >= 0.3 && !brute_meet(A, B, h, -0.1))
      mismatches += c + "final overlap reported but not found: " + msg + "\n";
    if (!hit && !is_deep) ++clear;
  }
  std::printf("random pairs: %d cases (%d parallel), %d reported (%d in the final state), %d deep by sampling, %d clear\n",
              cases, parallel, reported, finals, deep, clear);
  EXPECT_TRUE(mismatches.empty()) << mismatches;
  EXPECT_GT(deep, 20);     // the sample is meaningful: many collisions ...
  EXPECT_GT(clear, 20);    // ... and many clear pairs
  EXPECT_GT(finals, 10);
  EXPECT_GT(reported - finals, 10);
}
