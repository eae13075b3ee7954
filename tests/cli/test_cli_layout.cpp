// End-to-end: `crdbrd layout` and `crdbrd make` on a real mesh, the job folder they write, and
// every bad layout option with its exit code and message.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>

#include "cli_support.hpp"

namespace {

namespace fs = std::filesystem;
using cli_support::Result;
using cli_support::shell_quote;
using cli_support::slurp;

constexpr int kUsage = 2, kFileUnreadable = 3, kBadFormat = 4, kBadDesign = 8, kLayoutFailed = 9;


class CliLayout : public cli_support::CliTest {
 protected:
  std::string design() { return elephant_design(); }
  std::string job() const { return (dir_ / "job").string(); }
  Result layout(const std::string& options) {
    return run("layout " + shell_quote(design()) + " -o " + shell_quote(job()) + " --nest-time 1 " + options);
  }
  void expect_error(const Result& r, int code, const std::string& phrase) {
    EXPECT_EQ(r.exit_code, code) << r.err;
    EXPECT_NE(r.err.find(phrase), std::string::npos) << "expected \"" << phrase << "\" in: " << r.err;
    EXPECT_FALSE(fs::exists(fs::path(job()) / "layout.json"));
  }
};

TEST_F(CliLayout, LaysOutTheElephantIntoAJobFolder) {
  const Result r = layout("--sheet A3");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* word : {"sheets", "utilization", "cut", "score", "preview.pdf"})
    EXPECT_NE(r.out.find(word), std::string::npos) << word << " missing in:\n" << r.out;
  const nlohmann::json j = nlohmann::json::parse(slurp(fs::path(job()) / "layout.json"));
  EXPECT_EQ(j["format"], "crdbrd.layout");
  EXPECT_EQ(j["units"], "mm");
  const nlohmann::json d = nlohmann::json::parse(slurp(design()));
  EXPECT_EQ(j["placements"].size(), d["pieces"].size());
  const std::size_t sheets = j["sheets"].size();
  ASSERT_GE(sheets, 1u);
  for (std::size_t s = 1; s <= sheets; ++s)
    for (const char* ext : {"svg", "dxf", "png"})
      EXPECT_TRUE(fs::exists(fs::path(job()) / ("sheet-" + std::to_string(s) + "." + ext))) << s << ext;
  for (const char* f : {"preview.pdf", "summary.json", "design.json"})
    EXPECT_TRUE(fs::exists(fs::path(job()) / f)) << f;
  EXPECT_FALSE(fs::exists(fs::path(job()) / ("sheet-" + std::to_string(sheets + 1) + ".svg")));
  const nlohmann::json sum = nlohmann::json::parse(slurp(fs::path(job()) / "summary.json"));
  EXPECT_EQ(sum["sheets"].get<std::size_t>(), sheets);
  EXPECT_GT(sum["utilization_percent"].get<double>(), 10.0);
  EXPECT_LE(sum["utilization_percent"].get<double>(), 100.0);
  EXPECT_GT(sum["cut_length_mm"].get<double>(), 0.0);
  EXPECT_GT(sum["score_length_mm"].get<double>(), 0.0);  // labels are on by default
  // One cut-outer contour per part; every path point inside its sheet.
  std::size_t outer = 0;
  for (const auto& sh : j["sheets"]) {
    outer += sh["paths"]["cut-outer"].size();
    for (const char* op : {"score", "cut-inner", "cut-outer"})
      for (const auto& p : sh["paths"][op])
        for (const auto& q : p["points"]) {
          EXPECT_GE(q[0].get<double>(), 0.0);
          EXPECT_GE(q[1].get<double>(), 0.0);
          EXPECT_LE(q[0].get<double>(), sh["width"].get<double>());
          EXPECT_LE(q[1].get<double>(), sh["height"].get<double>());
        }
  }
  EXPECT_EQ(outer, d["pieces"].size());
}

TEST_F(CliLayout, ALaterJobWithFewerSheetsRemovesTheStaleSheetFiles) {
  ASSERT_EQ(layout("--sheet A5").exit_code, 0);
  const auto before = nlohmann::json::parse(slurp(fs::path(job()) / "layout.json"))["sheets"].size();
  const Result r = layout("--sheet 1300x900");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto after = nlohmann::json::parse(slurp(fs::path(job()) / "layout.json"))["sheets"].size();
  ASSERT_LT(after, before);
  EXPECT_FALSE(fs::exists(fs::path(job()) / ("sheet-" + std::to_string(after + 1) + ".svg")));
}

TEST_F(CliLayout, NoLabelsMeansNoScorePaths) {
  ASSERT_EQ(layout("--no-labels").exit_code, 0);
  const auto sum = nlohmann::json::parse(slurp(fs::path(job()) / "summary.json"));
  EXPECT_EQ(sum["score_length_mm"].get<double>(), 0.0);
}

TEST_F(CliLayout, FitTestPartsGoOnTheFirstSheet) {
  const Result r = layout("--fit-test --sheet A3");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(fs::path(job()) / "layout.json"));
  int fit_parts = 0;
  for (const auto& p : j["placements"])
    if (p["piece"].get<int>() <= 0) {
      ++fit_parts;
      EXPECT_EQ(p["sheet"], 1) << p.dump();
    }
  EXPECT_EQ(fit_parts, 3);
}

TEST_F(CliLayout, MakePlansAndLaysOutInOneGo) {
  const Result r = run("make " + shell_quote(mesh("elephant.off")) + " --grid 4 --sheet 600x400 --nest-time 1 -o " +
                       shell_quote(job()));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("pieces"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("utilization"), std::string::npos) << r.out;
  for (const char* f : {"design.json", "layout.json", "preview.pdf", "summary.json", "sheet-1.svg"})
    EXPECT_TRUE(fs::exists(fs::path(job()) / f)) << f;
}

TEST_F(CliLayout, ASheetSmallerThanThePartsIsAClearError) {
  expect_error(layout("--sheet 40x40"), kLayoutFailed, "does not fit");
  expect_error(layout("--sheet 40x40"), kLayoutFailed, "larger --sheet");
}

TEST_F(CliLayout, BadOptionsAreRefused) {
  expect_error(layout("--spacing -1"), kUsage, "--spacing");
  expect_error(layout("--margin -2"), kUsage, "--margin");
  expect_error(layout("--sheet B7"), kUsage, "preset");
  expect_error(layout("--sheet 600xabc"), kUsage, "numbers");
  expect_error(layout("--sheet 0x400"), kUsage, "positive");
  expect_error(layout("--rotations 0"), kUsage, "--rotations");
  expect_error(layout("--rotations 0,abc"), kUsage, "not an angle");
  expect_error(layout("--grain-lock --rotations 90,270"), kUsage, "grain");
  expect_error(layout("--kerf -0.1"), kUsage, "--kerf");
  expect_error(layout("--margin 250 --sheet A4"), kUsage, "margin");
}

TEST_F(CliLayout, InputThatIsNotADesignIsRefused) {
  const std::string missing = (dir_ / "nope.json").string();
  Result r = run("layout " + shell_quote(missing) + " -o " + shell_quote(job()));
  EXPECT_EQ(r.exit_code, kFileUnreadable) << r.err;
  EXPECT_NE(r.err.find("nope.json"), std::string::npos) << r.err;

  r = run("layout " + shell_quote(mesh("elephant.off")) + " -o " + shell_quote(job()));
  EXPECT_TRUE(r.exit_code == kBadDesign || r.exit_code == kBadFormat) << r.exit_code << r.err;
  EXPECT_NE(r.err.find("elephant.off"), std::string::npos) << r.err;

  r = run("layout " + shell_quote(write("other.json", R"({"format": "something else"})")) + " -o " +
          shell_quote(job()));
  EXPECT_EQ(r.exit_code, kBadDesign) << r.err;
  EXPECT_FALSE(fs::exists(fs::path(job()) / "layout.json"));
}

}  // namespace
