/// The product's promise on real meshes: run the planner CLI ($CRDBRD_BIN plan MESH --grid N
/// --size 200 -o design.json) on CGAL's test meshes and check every design independently.
/// One test case per (mesh, grid), so that ctest runs them in parallel.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <tuple>
#include <unistd.h>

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

class RealDesign : public ::testing::TestWithParam<std::tuple<std::string, int>> {};

TEST_P(RealDesign, PlannerDesignIsConstructible) {
  const auto& [mesh_name, grid] = GetParam();
  const std::string data = env("CRDBRD_TEST_DATA", kDataDefault), bin = env("CRDBRD_BIN", kBinDefault);
  ASSERT_FALSE(data.empty()) << "CRDBRD_TEST_DATA is not set (run through ctest)";
  ASSERT_FALSE(bin.empty()) << "CRDBRD_BIN is not set and the crdbrd target was not configured";
  const fs::path mesh = fs::path(data) / mesh_name;
  ASSERT_TRUE(fs::exists(mesh)) << mesh;
  ASSERT_TRUE(fs::exists(bin)) << "planner CLI " << bin << " not built";

  fs::path dir = fs::temp_directory_path() /
                 ("crdbrd_real_" + fs::path(mesh_name).stem().string() + "_g" + std::to_string(grid) + "_" +
                  std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path design = dir / "design.json", log = dir / "plan.log";
  std::string cmd = quote(bin) + " plan " + quote(mesh.string()) + " --grid " + std::to_string(grid) +
                    " --size 200 -o " + quote(design.string()) + " > " + quote(log.string()) + " 2>&1";
  int st = std::system(cmd.c_str());
  int code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  ASSERT_EQ(code, 0) << cmd << "\n" << slurp(log);
  ASSERT_TRUE(fs::exists(design)) << "planner exited 0 but wrote no " << design;

  assembly_check::Result r = assembly_check::check_design_file(design.string(), mesh.string());
  EXPECT_TRUE(r.ok) << mesh_name << " --grid " << grid << "\n" << assembly_check::report(r, 60);
  EXPECT_GT(r.pieces, 1u);
  EXPECT_TRUE(r.mesh_checked) << assembly_check::report(r);
  std::printf("%s --grid %d: %zu pieces, %zu pairs checked, %zu samples, %.3f s\n", mesh_name.c_str(), grid,
              r.pieces, r.collisions_checked, r.samples_tested, r.seconds);
  if (r.ok) fs::remove_all(dir);  // keep the design of a failure for inspection
  else std::printf("design kept in %s\n", dir.c_str());
}

INSTANTIATE_TEST_SUITE_P(
    Meshes, RealDesign,
    ::testing::Combine(::testing::Values("elephant.off", "armadillo.off", "bunny00.off", "cow.off", "camel.off"),
                       ::testing::Values(4, 8)),
    [](const ::testing::TestParamInfo<RealDesign::ParamType>& p) {
      return fs::path(std::get<0>(p.param)).stem().string() + "_grid" + std::to_string(std::get<1>(p.param));
    });

}  // namespace
