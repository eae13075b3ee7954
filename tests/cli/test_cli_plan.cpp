// End-to-end: `crdbrd plan` on a real mesh and with bad options. Success prints the summary and
// writes the design atomically; every bad option or plane input exits with its documented code
// and a message that says what to do.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>

#include "cli_support.hpp"

namespace {

namespace fs = std::filesystem;
using cli_support::Result;
using cli_support::shell_quote;

constexpr int kUsage = 2, kFileUnreadable = 3, kBadFormat = 4, kPlanFailed = 6, kWriteFailed = 7;

std::string elephant() {
  const char* d = std::getenv("CRDBRD_TEST_DATA");
  return (fs::path(d && *d ? d : CRDBRD_TEST_DATA_DEFAULT) / "elephant.off").string();
}

class CliPlan : public cli_support::CliTest {
 protected:
  std::string design() const { return (dir_ / "design.json").string(); }
  Result plan(const std::string& options, const std::string& mesh = elephant()) {
    return run("plan " + shell_quote(mesh) + " -o " + shell_quote(design()) + " " + options);
  }
  Result run_scale(const std::string& f) {
    return run("plan " + shell_quote(elephant()) + " -o " + shell_quote(design()) + " --scale " + f);
  }
  void expect_error(const Result& r, int code, const std::string& phrase) {
    EXPECT_EQ(r.exit_code, code) << r.err;
    EXPECT_NE(r.err.find(phrase), std::string::npos) << "expected \"" << phrase << "\" in: " << r.err;
    EXPECT_FALSE(fs::exists(design()));
  }
};

TEST_F(CliPlan, PlansTheElephantAndPrintsTheSummary) {
  const Result r = plan("--grid 4 --size 200");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* word : {"pieces", "inserted", "sampling", "slicing", "construction", "design.json"})
    EXPECT_NE(r.out.find(word), std::string::npos) << word << " missing in:\n" << r.out;
  const nlohmann::json j = nlohmann::json::parse(cli_support::slurp(design()));
  EXPECT_EQ(j["format"], "crdbrd.design");
  EXPECT_EQ(j["version"], 1);
  EXPECT_EQ(j["units"], "mm");
  EXPECT_DOUBLE_EQ(j["thickness"].get<double>(), 3.0);
  EXPECT_GT(j["pieces"].size(), 1u);
  EXPECT_EQ(j["source"]["triangles"], 5558);
  EXPECT_GT(j["stats"]["inserted_area_percent"].get<double>(), 0.0);
  EXPECT_LE(j["stats"]["inserted_area_percent"].get<double>(), 100.0);
  // Atomic write: nothing but the design is left in the folder.
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir_)) files += e.is_regular_file();
  EXPECT_EQ(files, 1u);
}

TEST_F(CliPlan, SameInputSameDesign) {
  ASSERT_EQ(plan("--grid 5 --beam 2").exit_code, 0);
  const std::string first = cli_support::slurp(design());
  ASSERT_EQ(plan("--grid 5 --beam 2").exit_code, 0);
  EXPECT_EQ(cli_support::slurp(design()), first);
}

TEST_F(CliPlan, OptionsReachTheDesign) {
  ASSERT_EQ(plan("--grid 3 --thickness 4.5 --clearance 0.25 --min-connection 12 --size 150").exit_code, 0);
  const nlohmann::json j = nlohmann::json::parse(cli_support::slurp(design()));
  EXPECT_DOUBLE_EQ(j["thickness"].get<double>(), 4.5);
  EXPECT_DOUBLE_EQ(j["clearance"].get<double>(), 0.25);
  EXPECT_DOUBLE_EQ(j["min_connection"].get<double>(), 12.0);
  for (const auto& p : j["pieces"])
    for (const auto& s : p["slits"]) EXPECT_GE(s["width"].get<double>(), 4.5 + 0.25 - 1e-9);
  // --size scales the largest side to 150 mm: the transform's largest diagonal entry says so.
  EXPECT_GT(j["source"]["transform"][0].get<double>(), 0.0);
}

TEST_F(CliPlan, ManualPlanesAndPlanesFile) {
  const std::string planes = write("planes.txt", "# two manual planes\n0,0,1,0\n1 0 0 10  # x = 10\n\n");
  const Result r = plan("--grid 0 --planes-file " + shell_quote(planes) + " --plane 0,1,0,5");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(cli_support::slurp(design()));
  EXPECT_GE(j["pieces"].size(), 2u);
  EXPECT_LE(j["pieces"].size(), 3u * 4u);  // three planes, a few components each at most
}

TEST_F(CliPlan, QualityPlanesAloneAndWithTheGrid) {
  // A small plane space keeps it quick; the full default space is tested in tests/assembly.
  const std::string space = " --quality-normals 600 --quality-offsets 40 --quality-resolution 96";
  Result r = plan("--planes quality:5" + space);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("skeleton planes from 24000 candidates"), std::string::npos) << r.out;
  nlohmann::json j = nlohmann::json::parse(cli_support::slurp(design()));
  const std::size_t alone = j["pieces"].size();
  EXPECT_GE(alone, 3u);
  EXPECT_NE(j["stats"].dump().find("quality:5"), std::string::npos) << j["stats"].dump();
  r = plan("--planes quality:5+grid:3" + space);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  j = nlohmann::json::parse(cli_support::slurp(design()));
  EXPECT_GT(j["pieces"].size(), alone);
}

TEST_F(CliPlan, BadPlaneSpecsAreUsageErrors) {
  expect_error(plan("--planes quality:0"), kUsage, "--planes 'quality:0'");
  expect_error(plan("--planes quality"), kUsage, "quality:N");
  expect_error(plan("--planes grid:4+grid:2"), kUsage, "--planes");
  expect_error(plan("--planes skeleton:4"), kUsage, "--planes");
  expect_error(plan("--grid 4 --planes quality:4"), kUsage, "--grid");
  expect_error(plan("--planes quality:4 --quality-normals 1"), kUsage, "--quality-normals");
  expect_error(plan("--planes quality:4 --quality-resolution 4"), kUsage, "--quality-resolution");
}

TEST_F(CliPlan, DefaultMeshWhenNoneIsGiven) {
  const Result r = run("plan --grid 3 -o " + shell_quote(design()));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("bundled default"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(design()));
}

TEST_F(CliPlan, BadGridIsAUsageError) { expect_error(plan("--grid 4x4"), kUsage, "--grid"); }
TEST_F(CliPlan, BadPlaneIsAUsageError) { expect_error(plan("--plane 1,2"), kUsage, "--plane"); }
TEST_F(CliPlan, ZeroNormalIsAUsageError) { expect_error(plan("--plane 0,0,0,1"), kUsage, "normal"); }
TEST_F(CliPlan, NoPlanesIsAUsageError) { expect_error(plan("--grid 0"), kUsage, "no planes"); }
TEST_F(CliPlan, BadThicknessIsAUsageError) { expect_error(plan("--thickness -1"), kUsage, "thickness"); }
TEST_F(CliPlan, ZeroSizeIsAUsageError) { expect_error(plan("--size 0"), kUsage, "positive"); }
TEST_F(CliPlan, NegativeScaleIsAUsageError) { expect_error(run_scale("-1"), kUsage, "positive"); }
TEST_F(CliPlan, UnknownClipModeIsAUsageError) { expect_error(plan("--clip magic"), kUsage, "clip"); }
TEST_F(CliPlan, ZeroTimeLimitIsAUsageError) { expect_error(plan("--time-limit 0"), kUsage, "--time-limit"); }

TEST_F(CliPlan, ATimeLimitThatRunsOutEndsWithItsCodeAndTheStage) {
  const Result r = plan("--grid 4 --time-limit 0.000001");
  expect_error(r, 14, "planning ran out of time in the sampling stage");
  EXPECT_NE(r.err.find("raise --time-limit"), std::string::npos) << r.err;
}

TEST_F(CliPlan, AGenerousTimeLimitGivesTheSameDesign) {
  ASSERT_EQ(plan("--grid 4").exit_code, 0);
  const std::string without = cli_support::slurp(design());
  fs::remove(design());
  const Result r = plan("--grid 4 --time-limit 600");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(cli_support::slurp(design()), without);
}

TEST_F(CliPlan, MissingPlanesFileIsUnreadable) {
  expect_error(plan("--planes-file " + shell_quote((dir_ / "nope.txt").string())), kFileUnreadable, "nope.txt");
}

TEST_F(CliPlan, BadLineInPlanesFileNamesTheLine) {
  const std::string planes = write("planes.txt", "0,0,1,0\n0,0,one,2\n");
  const Result r = plan("--planes-file " + shell_quote(planes));
  expect_error(r, kBadFormat, "planes.txt:2");
}

TEST_F(CliPlan, PlaneMissingTheMeshPlansNothing) {
  expect_error(plan("--grid 0 --plane 0,0,1,500"), kPlanFailed, "no plane cuts the mesh");
}

TEST_F(CliPlan, UnwritableOutputIsAWriteError) {
  const std::string target = (dir_ / "missing-folder" / "design.json").string();
  const Result r = run("plan " + shell_quote(elephant()) + " --grid 3 -o " + shell_quote(target));
  EXPECT_EQ(r.exit_code, kWriteFailed) << r.err;
  EXPECT_NE(r.err.find("missing-folder"), std::string::npos) << r.err;
}

TEST_F(CliPlan, NoSubcommandIsAUsageError) {
  const Result r = run("");
  EXPECT_EQ(r.exit_code, kUsage);
}

}  // namespace
