// End-to-end: `crdbrd profiles` and `crdbrd program` on a real job, and every bad input with its
// exit code and message: a missing or damaged job, an unknown profile, a broken profile file, a
// job the machine cannot run (off the bed, over the power cap), a sheet the job does not have.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <string>

#include "cli_support.hpp"

namespace {

namespace fs = std::filesystem;
using cli_support::Result;
using cli_support::shell_quote;
using cli_support::slurp;

constexpr int kUsage = 2, kFileUnreadable = 3, kBadFormat = 4, kProgramRefused = 10;

using CliProgram = cli_support::CliTest;

TEST_F(CliProgram, ListsAndShowsTheBuiltInProfiles) {
  const Result r = run("profiles");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* name : {"grbl-diode-400", "grbl-co2-600", "hpgl-vinyl-600"})
    EXPECT_NE(r.out.find(name), std::string::npos) << name;
  const Result show = run("profiles --show grbl-co2-600");
  ASSERT_EQ(show.exit_code, 0) << show.err;
  const nlohmann::json j = nlohmann::json::parse(show.out);
  EXPECT_EQ(j["format"], "crdbrd.profile");
  EXPECT_EQ(j["bed"]["width_mm"], 600);
  expect_error(run("profiles --show laser-9000"), kUsage, "grbl-diode-400");
}

TEST_F(CliProgram, WritesAProgramPerSheetWithItsEstimate) {
  const std::string j = elephant_job();
  for (const char* profile : {"grbl-co2-600", "hpgl-vinyl-600"}) {
    const Result r = run("program " + shell_quote(j) + " --profile " + profile);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    for (const char* word : {"sheet 1", "about", "travel", "layout order", "total"})
      EXPECT_NE(r.out.find(word), std::string::npos) << word << " missing in:\n" << r.out;
    const nlohmann::json p = nlohmann::json::parse(slurp(fs::path(j) / "program.json"));
    EXPECT_EQ(p["profile"], profile);
    const std::string file = p["sheets"][0]["file"];
    EXPECT_TRUE(fs::exists(fs::path(j) / file)) << file;
    EXPECT_EQ(nlohmann::json::parse(slurp(fs::path(j) / "profile.json"))["name"], profile);
  }
  EXPECT_EQ(slurp(fs::path(j) / "sheet-1.gcode").rfind("; crdbrd", 0), 0u);
  EXPECT_EQ(slurp(fs::path(j) / "sheet-1.hpgl").rfind("IN;", 0), 0u);
  // --blade-offset and --overcut change the knife's path: more cut length than without.
  ASSERT_EQ(run("program " + shell_quote(j) + " --profile hpgl-vinyl-600 --blade-offset 0 --overcut 0 -q").exit_code, 0);
  const double plain = nlohmann::json::parse(slurp(fs::path(j) / "program.json"))["sheets"][0]["cut_mm"];
  ASSERT_EQ(run("program " + shell_quote(j) + " --profile hpgl-vinyl-600 --blade-offset 0.5 --overcut 2 -q").exit_code, 0);
  const double knife = nlohmann::json::parse(slurp(fs::path(j) / "program.json"))["sheets"][0]["cut_mm"];
  EXPECT_GT(knife, plain + 2 * 10);
}

TEST_F(CliProgram, BadJobsAndProfilesAreClearErrors) {
  expect_error(run("program " + shell_quote((dir_ / "nowhere").string())), kFileUnreadable, "no such job folder");
  fs::create_directories(dir_ / "empty");
  expect_error(run("program " + shell_quote((dir_ / "empty").string())), kFileUnreadable, "layout.json");
  fs::create_directories(dir_ / "damaged");
  write("damaged/layout.json", R"({"format":"crdbrd.layout","version":1,"units":"mm","sheets":[{"width":600}]})");
  expect_error(run("program " + shell_quote((dir_ / "damaged").string())), kBadFormat, "sheets[0]");

  const std::string j = elephant_job();
  expect_error(run("program " + shell_quote(j) + " --profile laser-9000"), kUsage, "unknown profile");
  expect_error(run("program " + shell_quote(j) + " --profile " + shell_quote((dir_ / "no.json").string())),
               kFileUnreadable, "no such profile file");
  const std::string broken = write("broken.json", R"({"format":"crdbrd.profile","version":1,"kind":"grbl-laser",
      "operations":{"cut-outer":{"speed":900}}})");
  expect_error(run("program " + shell_quote(j) + " --profile " + shell_quote(broken)), kBadFormat,
               "operations.cut-outer.speed");
  const std::string capped = write("capped.json", R"({"format":"crdbrd.profile","version":1,"kind":"grbl-laser",
      "laser":{"power_cap_percent":40}})");
  expect_error(run("program " + shell_quote(j) + " --profile " + shell_quote(capped)), kBadFormat, "power cap");
  const std::string small = write("small.json", R"({"format":"crdbrd.profile","version":1,"kind":"grbl-laser",
      "bed":{"width_mm":100,"height_mm":100}})");
  expect_error(run("program " + shell_quote(j) + " --profile " + shell_quote(small)), kProgramRefused,
               "leaves the bed");
  expect_error(run("program " + shell_quote(j) + " --profile grbl-co2-600 --offset 0,390"), kProgramRefused,
               "leaves the bed");
  expect_error(run("program " + shell_quote(j) + " --sheet 7"), kUsage, "sheets 1 to 1");
  expect_error(run("program " + shell_quote(j) + " --offset 3"), kUsage, "offset");
  expect_error(run("program " + shell_quote(j) + " --profile grbl-co2-600 --blade-offset 0.3"), kUsage, "cut plotters");
  expect_error(run("program " + shell_quote(j) + " --profile hpgl-vinyl-600 --blade-offset 9"), kUsage, "blade-offset");
  // A refused program leaves no program behind.
  EXPECT_FALSE(fs::exists(fs::path(j) / "program.json"));
}

}  // namespace
