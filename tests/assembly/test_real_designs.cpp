/// The product's promise on real meshes: run the planner CLI ($CRDBRD_BIN plan MESH OPTIONS
/// --size 200 -o design.json) on CGAL's test meshes and check every design independently.
/// Five meshes at --grid 4, --grid 8 and --planes quality:8, and the other planner modes (half-space clipping,
/// gathering, oblique manual planes, thick boards with clearance, press fit). One test case per
/// design, so that ctest runs them in parallel.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <random>
#include <vector>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "assembly_check.hpp"

namespace fs = std::filesystem;

namespace {

/// The environment variable, else the build's default (see CMakeLists.txt), else "".
std::string env(const char* name, const char* fallback) {
  const char* v = std::getenv(name);
  if (v && *v) return v;
  return fallback;
}

#ifdef CRDBRD_TEST_DATA_DEFAULT
const char* const kDataDefault = CRDBRD_TEST_DATA_DEFAULT;
#else
const char* const kDataDefault = "";
#endif
#ifdef CRDBRD_BIN_DEFAULT
const char* const kBinDefault = CRDBRD_BIN_DEFAULT;
#else
const char* const kBinDefault = "";
#endif

std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string slurp(const fs::path& p, std::size_t max = 4000) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  std::string s = ss.str();
  if (s.size() > max) s = s.substr(0, max) + "\n...";
  return s;
}

struct Case {
  std::string mesh_name;
  std::string options;  // planner options besides --size and -o
  std::string name;     // test name suffix
  bool random = false;  // random options: "nothing constructible" (exit 6) and one piece are fine
};

void PrintTo(const Case& c, std::ostream* os) { *os << c.mesh_name << " " << c.options; }

class RealDesign : public ::testing::TestWithParam<Case> {};

TEST_P(RealDesign, PlannerDesignIsConstructible) {
  const Case& c = GetParam();
  const std::string& mesh_name = c.mesh_name;
  const std::string data = env("CRDBRD_TEST_DATA", kDataDefault), bin = env("CRDBRD_BIN", kBinDefault);
  ASSERT_FALSE(data.empty()) << "CRDBRD_TEST_DATA is not set (run through ctest)";
  ASSERT_FALSE(bin.empty()) << "CRDBRD_BIN is not set and the crdbrd target was not configured";
  const fs::path mesh = fs::path(data) / mesh_name;
  ASSERT_TRUE(fs::exists(mesh)) << mesh;
  ASSERT_TRUE(fs::exists(bin)) << "planner CLI " << bin << " not built";

  fs::path dir = fs::temp_directory_path() /
                 ("crdbrd_real_" + c.name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path design = dir / "design.json", log = dir / "plan.log";
  // CGAL's cow, camel, bull, man, diplodocus and ChineseDragon-10kv intersect themselves a little:
  // planned by default with a warning (the planner reads them as the union of their parts, which
  // the check's winding number does too).
  std::string cmd = quote(bin) + " plan " + quote(mesh.string()) + " " + c.options + " --size 200 -o " +
                    quote(design.string()) + " > " + quote(log.string()) + " 2>&1";
  int st = std::system(cmd.c_str());
  int code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  if (c.random && code == 6) {  // a legitimate answer for some random options; nothing to check
    std::printf("%s %s: nothing constructible (exit 6)\n", mesh_name.c_str(), c.options.c_str());
    fs::remove_all(dir);
    return;
  }
  ASSERT_EQ(code, 0) << cmd << "\n" << slurp(log);
  for (const char* si : {"cow.off", "camel.off", "bull.off", "man.off", "diplodocus.off", "ChineseDragon-10kv.off"})
    if (mesh_name == si)
      EXPECT_NE(slurp(log).find("the surface intersects itself"), std::string::npos) << slurp(log);
  ASSERT_TRUE(fs::exists(design)) << "planner exited 0 but wrote no " << design;

  assembly_check::Result r = assembly_check::check_design_file(design.string(), mesh.string());
  EXPECT_TRUE(r.ok) << mesh_name << " " << c.options << "\n" << assembly_check::report(r, 60);
  EXPECT_GT(r.pieces, c.random ? 0u : 1u);
  EXPECT_TRUE(r.mesh_checked) << assembly_check::report(r);
  std::printf("%s %s: %zu pieces, %zu pairs checked, %zu samples, %.3f s\n", mesh_name.c_str(), c.options.c_str(),
              r.pieces, r.collisions_checked, r.samples_tested, r.seconds);
  if (r.ok) fs::remove_all(dir);  // keep the design of a failure for inspection
  else std::printf("design kept in %s\n", dir.c_str());
}

std::vector<Case> cases() {
  std::vector<Case> out;
  for (const char* mesh : {"elephant.off", "armadillo.off", "bunny00.off", "cow.off", "camel.off"})
    for (int grid : {4, 8})
      out.push_back({mesh, "--grid " + std::to_string(grid),
                     fs::path(mesh).stem().string() + "_grid" + std::to_string(grid)});
  // §6.2: skeleton planes by plane quality (the full default space), alone and with the grid
  // (Fig. 15's two steps), and with a manual plane on top.
  for (const char* mesh : {"elephant.off", "armadillo.off", "bunny00.off", "cow.off", "camel.off"})
    out.push_back({mesh, "--planes quality:8", fs::path(mesh).stem().string() + "_quality8"});
  out.push_back({"elephant.off", "--planes quality:6+grid:4", "elephant_quality6_grid4"});
  out.push_back({"bunny00.off", "--planes quality:6+grid:3 --quality-normals 1500 --quality-resolution 128", "bunny00_quality6_grid3"});
  out.push_back({"camel.off", "--planes quality:5+grid:2 --plane 0,1,1,10", "camel_quality5_manual"});
  out.push_back({"elephant.off", "--grid 6 --clip half-space", "elephant_halfspace"});
  out.push_back({"bunny00.off", "--grid 6 --clip half-space", "bunny00_halfspace"});
  out.push_back({"bunny00.off", "--grid 6 --gather 2", "bunny00_gather"});
  out.push_back({"elephant.off", "--grid 5 --gather 3", "elephant_gather"});
  out.push_back({"camel.off", "--grid 3x5x2 --plane 1,1,0,0 --plane 0,1,1,10", "camel_oblique"});
  out.push_back({"cow.off", "--grid 6 --thickness 5 --clearance 0.2", "cow_thick"});
  out.push_back({"armadillo.off", "--grid 6 --clearance -0.1 --beam 1", "armadillo_pressfit"});
  // Random oblique planes that once collided (footprints of oblique boards ignored the boards'
  // own thickness); found by a random sweep of planner options against this check.
  out.push_back({"cow.off", "--grid 0x3x3 --plane 5,7,7,22 --thickness 6", "cow_oblique_thick"});
  out.push_back({"camel.off", "--grid 3x5x0 --plane -2,-1,-2,-18 --plane 0,-7,-6,-7", "camel_oblique2"});
  out.push_back({"bunny00.off", "--grid 3x4x1 --plane 1,8,-6,-11 --plane 0,-7,9,26 --thickness 2", "bunny00_oblique"});
  // Meshes that load only after a repair (issue 16): diplodocus.off (two non-manifold edges cut
  // apart, cracks closed; self-intersecting), ChineseDragon-10kv.off (two tiny holes filled;
  // self-intersecting). The check reads the file as it is, holes open: a design of a mesh with
  // larger patched holes (pig.off, 1 % of its surface) has samples in the patch, which the check
  // rightly finds outside the file's surface, so such meshes are not among these cases.
  out.push_back({"diplodocus.off", "--grid 4", "diplodocus_repaired_grid4"});
  out.push_back({"ChineseDragon-10kv.off", "--grid 4", "chinesedragon_repaired_grid4"});
  return out;
}

/// A fixed-seed sweep of random planner options: grids per axis, oblique manual planes,
/// thickness, clipping mode, gathering, clearance and beam. This is how the oblique-footprint
/// bug was found; it keeps looking.
std::vector<Case> random_cases() {
  std::mt19937 rng(20261214);
  auto pick = [&](int n) { return static_cast<int>(rng() % static_cast<unsigned>(n)); };
  const char* meshes[] = {"elephant.off", "armadillo.off", "bunny00.off", "cow.off", "camel.off",
                          "bull.off", "dino.off", "man.off", "triceratops.off", "cactus.off"};
  std::vector<Case> out;
  for (int i = 0; i < 12; ++i) {
    const std::string mesh = meshes[pick(10)];
    const int g[3] = {pick(6), pick(6), pick(6)}, manual = pick(3);
    std::string o = "--grid " + std::to_string(g[0] + (g[0] + g[1] + g[2] + manual == 0)) + "x" +
                    std::to_string(g[1]) + "x" + std::to_string(g[2]);
    for (int k = manual; k > 0; --k) {
      int n[3] = {pick(21) - 10, pick(21) - 10, pick(21) - 10};
      if (!n[0] && !n[1] && !n[2]) n[0] = 1;
      o += " --plane " + std::to_string(n[0]) + "," + std::to_string(n[1]) + "," + std::to_string(n[2]) + "," +
           std::to_string(pick(61) - 30);
    }
    o += " --thickness " + std::to_string(2 + pick(5));
    if (pick(3) == 0) o += " --clip half-space";
    if (pick(4) == 0) o += " --gather 1.5";
    if (pick(4) == 0) o += " --clearance 0.3";
    if (pick(2) == 0) o += " --beam 1";
    out.push_back({mesh, o, "random" + std::to_string(i) + "_" + fs::path(mesh).stem().string(), true});
  }
  return out;
}

/// The containment check must catch a real design whose piece was moved out of the solid: plan
/// elephant.off, then move the largest piece 40 mm within its own plane (along u, the direction in
/// which the elephant is at most 200 mm) and the check must name it as outside the mesh.
TEST(RealDesignContainment, PieceMovedOutwardIsCaught) {
  const std::string data = env("CRDBRD_TEST_DATA", kDataDefault), bin = env("CRDBRD_BIN", kBinDefault);
  ASSERT_FALSE(data.empty() || bin.empty()) << "run through ctest";
  const fs::path mesh = fs::path(data) / "elephant.off";
  ASSERT_TRUE(fs::exists(mesh)) << mesh;
  const fs::path dir = fs::temp_directory_path() / ("crdbrd_real_moved_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path design = dir / "design.json", moved = dir / "moved.json";
  const std::string cmd = quote(bin) + " plan " + quote(mesh.string()) + " --grid 4 --size 200 -q -o " +
                          quote(design.string()) + " > " + quote((dir / "plan.log").string()) + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << slurp(dir / "plan.log");
  assembly_check::Result ok = assembly_check::check_design_file(design.string(), mesh.string());
  ASSERT_TRUE(ok.ok) << assembly_check::report(ok);

  nlohmann::json j;
  std::ifstream(design) >> j;
  std::size_t largest = 0;
  for (std::size_t i = 0; i < j["pieces"].size(); ++i)
    if (j["pieces"][i]["outline"].size() > j["pieces"][largest]["outline"].size()) largest = i;
  nlohmann::json& piece = j["pieces"][largest];
  for (int k = 0; k < 3; ++k) piece["origin"][k] = piece["origin"][k].get<double>() + 40 * piece["u"][k].get<double>();
  std::ofstream(moved) << j.dump();
  assembly_check::Options no_joints;  // only containment matters here; collisions may fail too
  assembly_check::Result bad = assembly_check::check_design_file(moved.string(), mesh.string(), no_joints);
  EXPECT_FALSE(bad.ok);
  EXPECT_TRUE(bad.has(assembly_check::Kind::OutsideMesh, piece["id"].get<int>())) << assembly_check::report(bad);
  EXPECT_GT(bad.samples_outside, 0u);
  fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(RandomOptions, RealDesign, ::testing::ValuesIn(random_cases()),
                         [](const ::testing::TestParamInfo<Case>& p) { return p.param.name; });

INSTANTIATE_TEST_SUITE_P(Meshes, RealDesign, ::testing::ValuesIn(cases()),
                         [](const ::testing::TestParamInfo<Case>& p) { return p.param.name; });

}  // namespace
