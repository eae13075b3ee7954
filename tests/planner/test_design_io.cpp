// Tests of the design file (planner/include/crdbrd/planner/design.hpp, docs/design-format.md):
// JSON round trip of every field, atomic writing, and the reader's errors (exit codes and
// messages naming the file and the field).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "crdbrd/planner/design.hpp"
#include "crdbrd/planner/error.hpp"
#include "test_support.hpp"

namespace crdbrd {
namespace {

using namespace test_support;

namespace fs = std::filesystem;
using nlohmann::json;

/// A design with every field set to something other than its default.
Design sample_design() {
  Design d;
  d.thickness_mm = 3.5;
  d.clearance_mm = -0.15;
  d.min_connection_mm = 7.25;
  d.gather_mm = 1.0 / 3.0;
  d.source.mesh = "meshes/el \"é\" phant.off";
  d.source.triangles = 5558;
  for (int i = 0; i < 16; ++i) d.source.transform[i] = (i % 5 == 0) ? 0.123456789012345 : i * 0.1 - 0.7;
  d.candidate_area_mm2 = 32070.123;
  d.inserted_area_mm2 = 25170.5;
  d.options_summary = "--grid 4x4x4 --thickness 3.5 --clearance -0.15";
  Piece a;
  a.id = 1;
  a.step = 1;
  a.frame = {{1, 2, 3}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  a.outline = {{0, 0}, {100, 0}, {100, 60}, {0, 60}};
  a.holes = {{{10, 10}, {10, 20}, {20, 20}, {20, 10}}};
  a.slits = {Slit{2, {50, 60}, {50, 30}, 3.35}};
  a.plane_index = 3;
  a.area_mm2 = 5899.5;
  a.candidate_area_mm2 = 6000;
  Piece b;
  b.id = 2;
  b.step = 2;
  b.pivot = 1;
  b.frame = {{-1e-17, 0.1, 1e6}, {0, 1, 0}, {0, 0, 1}, {1, 0, 0}};
  b.direction = Vec2{0.6, -0.8};
  b.outline = {{-1.5, -2.5}, {3.25, -2.5}, {0.1, 7}};
  b.slits = {Slit{1, {0, 0}, {0.1, 1}, 3.35}, Slit{5, {1, 1}, {2, 2}, 4.0}};
  b.plane_index = 0;
  b.area_mm2 = 1e-3;
  b.candidate_area_mm2 = 123.456;
  d.pieces = {a, b};
  return d;
}

void expect_same(Vec3 a, Vec3 b) {
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.y, b.y);
  EXPECT_EQ(a.z, b.z);
}

void expect_same_design(const Design& x, const Design& y) {
  EXPECT_EQ(x.thickness_mm, y.thickness_mm);
  EXPECT_EQ(x.clearance_mm, y.clearance_mm);
  EXPECT_EQ(x.min_connection_mm, y.min_connection_mm);
  EXPECT_EQ(x.gather_mm, y.gather_mm);
  EXPECT_EQ(x.source.mesh, y.source.mesh);
  EXPECT_EQ(x.source.triangles, y.source.triangles);
  EXPECT_EQ(x.source.transform, y.source.transform);
  EXPECT_EQ(x.candidate_area_mm2, y.candidate_area_mm2);
  EXPECT_EQ(x.inserted_area_mm2, y.inserted_area_mm2);
  EXPECT_EQ(x.options_summary, y.options_summary);
  ASSERT_EQ(x.pieces.size(), y.pieces.size());
  for (std::size_t i = 0; i < x.pieces.size(); ++i) {
    SCOPED_TRACE("piece " + std::to_string(i));
    const Piece &p = x.pieces[i], &q = y.pieces[i];
    EXPECT_EQ(p.id, q.id);
    EXPECT_EQ(p.step, q.step);
    EXPECT_EQ(p.pivot, q.pivot);
    expect_same(p.frame.origin, q.frame.origin);
    expect_same(p.frame.u, q.frame.u);
    expect_same(p.frame.v, q.frame.v);
    expect_same(p.frame.normal, q.frame.normal);
    ASSERT_EQ(p.direction.has_value(), q.direction.has_value());
    if (p.direction) {
      EXPECT_EQ(*p.direction, *q.direction);
    }
    EXPECT_EQ(p.outline, q.outline);
    EXPECT_EQ(p.holes, q.holes);
    ASSERT_EQ(p.slits.size(), q.slits.size());
    for (std::size_t s = 0; s < p.slits.size(); ++s) {
      EXPECT_EQ(p.slits[s].partner, q.slits[s].partner);
      EXPECT_EQ(p.slits[s].mouth, q.slits[s].mouth);
      EXPECT_EQ(p.slits[s].end, q.slits[s].end);
      EXPECT_EQ(p.slits[s].width_mm, q.slits[s].width_mm);
    }
    EXPECT_EQ(p.plane_index, q.plane_index);
    EXPECT_EQ(p.area_mm2, q.area_mm2);
    EXPECT_EQ(p.candidate_area_mm2, q.candidate_area_mm2);
  }
}

// ------------------------------------------------------------------------------------------------
// Round trip

TEST(DesignIoJson, RoundTripKeepsEveryFieldExactly) {
  const Design d = sample_design();
  const std::string text = design_to_json(d);
  const Design back = design_from_json(text, "mem");
  expect_same_design(d, back);
  // And the text is stable.
  EXPECT_EQ(design_to_json(back), text);
}

TEST(DesignIoJson, FormatFieldsAsDocumented) {
  const json j = json::parse(design_to_json(sample_design()));
  EXPECT_EQ(j["format"], "crdbrd.design");
  EXPECT_EQ(j["version"], 1);
  EXPECT_EQ(j["units"], "mm");
  EXPECT_EQ(j["thickness"], 3.5);
  EXPECT_EQ(j["source"]["triangles"], 5558);
  EXPECT_EQ(j["source"]["transform"].size(), 16u);
  EXPECT_EQ(j["stats"]["pieces"], 2);
  EXPECT_NEAR(j["stats"]["inserted_area_percent"].get<double>(), 100 * 25170.5 / 32070.123, 1e-9);
  const json& p0 = j["pieces"][0];
  EXPECT_TRUE(p0["pivot"].is_null());
  EXPECT_TRUE(p0["direction"].is_null());
  EXPECT_EQ(p0["outline"].size(), 4u);
  EXPECT_EQ(p0["outline"][2], json::array({100.0, 60.0}));
  EXPECT_EQ(p0["slits"][0]["partner"], 2);
  EXPECT_EQ(p0["slits"][0]["width"], 3.35);
  EXPECT_EQ(p0["plane"], 3);
  const json& p1 = j["pieces"][1];
  EXPECT_EQ(p1["pivot"], 1);
  EXPECT_EQ(p1["direction"], json::array({0.6, -0.8}));
  EXPECT_EQ(p1["holes"], json::array());
  EXPECT_EQ(p1["origin"][2], 1e6);
}

TEST(DesignIoJson, EmptyDesignRoundTrips) {
  Design d;
  const Design back = design_from_json(design_to_json(d), "mem");
  expect_same_design(d, back);
  EXPECT_EQ(json::parse(design_to_json(d))["stats"]["inserted_area_percent"], 0.0);
}

TEST(DesignIoJson, UnknownFieldsAreIgnoredAndOptionalOnesDefault) {
  json j = json::parse(design_to_json(sample_design()));
  j["future_field"] = {{"x", 1}};
  j["pieces"][0]["colour"] = "red";
  j.erase("stats");
  j.erase("min_connection");
  j.erase("gather");
  j["pieces"][1].erase("plane");
  j["pieces"][1].erase("area");
  const Design d = design_from_json(j.dump(), "mem");
  EXPECT_EQ(d.pieces.size(), 2u);
  EXPECT_EQ(d.min_connection_mm, 0.0);
  EXPECT_EQ(d.gather_mm, 0.0);
  EXPECT_EQ(d.candidate_area_mm2, 0.0);
  EXPECT_EQ(d.options_summary, "");
  EXPECT_EQ(d.pieces[1].plane_index, -1);
  EXPECT_EQ(d.pieces[1].area_mm2, 0.0);
  EXPECT_EQ(d.pieces[0].plane_index, 3);
}

// ------------------------------------------------------------------------------------------------
// Reader errors

/// Parses `j` and returns the error; checks it is bad_design and names "mem" and every `words`.
void expect_bad(const json& j, std::initializer_list<const char*> words) {
  const Error e = error_of([&] { design_from_json(j.dump(), "mem.json"); });
  EXPECT_EQ(e.code(), ExitCode::bad_design) << e.what();
  const std::string msg = e.what();
  EXPECT_NE(msg.find("mem.json"), std::string::npos) << msg;
  for (const char* w : words) EXPECT_NE(msg.find(w), std::string::npos) << "'" << w << "' not in: " << msg;
}

TEST(DesignIoRead, BadJsonIsBadDesign) {
  for (const char* text : {"", "{", "not json", "{\"format\": \"crdbrd.design\",}", "[1,2"}) {
    const Error e = error_of([&] { design_from_json(text, "x.json"); });
    EXPECT_EQ(e.code(), ExitCode::bad_design) << text;
    EXPECT_NE(std::string(e.what()).find("x.json"), std::string::npos);
  }
  // Valid JSON that is not an object.
  EXPECT_EQ(error_of([] { design_from_json("[1, 2, 3]", "x.json"); }).code(), ExitCode::bad_design);
  EXPECT_EQ(error_of([] { design_from_json("42", "x.json"); }).code(), ExitCode::bad_design);
}

TEST(DesignIoRead, WrongFormatOrVersion) {
  const json good = json::parse(design_to_json(sample_design()));
  json j = good;
  j["format"] = "crdbrd.layout";
  expect_bad(j, {"format"});
  j = good;
  j.erase("format");
  expect_bad(j, {"format"});
  j = good;
  j["format"] = 1;
  expect_bad(j, {"format"});
  j = good;
  j["version"] = 2;
  expect_bad(j, {"version"});
  j = good;
  j.erase("version");
  expect_bad(j, {"version"});
}

TEST(DesignIoRead, MissingOrWrongTopLevelFields) {
  const json good = json::parse(design_to_json(sample_design()));
  for (const char* field : {"thickness", "clearance", "source", "pieces"}) {
    json j = good;
    j.erase(field);
    expect_bad(j, {field});
  }
  json j = good;
  j["thickness"] = "3";
  expect_bad(j, {"thickness"});
  j = good;
  j["clearance"] = nullptr;
  expect_bad(j, {"clearance"});
  j = good;
  j["pieces"] = json::object();
  expect_bad(j, {"pieces"});
  j = good;
  j["source"]["transform"] = json::array({1, 2, 3});
  expect_bad(j, {"source.transform"});
  j = good;
  j["source"]["transform"][5] = "x";
  expect_bad(j, {"source.transform"});
  j = good;
  j["gather"] = "much";
  expect_bad(j, {"gather"});
}

TEST(DesignIoRead, MissingOrWrongPieceFieldsNameThePiece) {
  const json good = json::parse(design_to_json(sample_design()));
  for (const char* field : {"id", "step", "pivot", "origin", "u", "v", "normal", "direction", "outline", "holes", "slits"}) {
    json j = good;
    j["pieces"][1].erase(field);
    expect_bad(j, {"pieces[1]", field});
  }
  json j = good;
  j["pieces"][0]["id"] = 1.5;
  expect_bad(j, {"pieces[0]"});
  j = good;
  j["pieces"][1]["pivot"] = "one";
  expect_bad(j, {"pieces[1].pivot"});
  j = good;
  j["pieces"][0]["origin"] = json::array({1, 2});
  expect_bad(j, {"pieces[0].origin"});
  j = good;
  j["pieces"][1]["direction"] = json::array({1, 2, 3});
  expect_bad(j, {"pieces[1].direction"});
  j = good;
  j["pieces"][0]["outline"] = json::array({json::array({0, 0}), json::array({1, 0})});
  expect_bad(j, {"pieces[0].outline"});
  j = good;
  j["pieces"][0]["outline"][1] = json::array({1, "a"});
  expect_bad(j, {"pieces[0].outline[1]"});
  j = good;
  j["pieces"][0]["holes"][0] = json::array({json::array({0, 0})});
  expect_bad(j, {"pieces[0].holes[0]"});
  j = good;
  j["pieces"][1]["slits"][1].erase("width");
  expect_bad(j, {"pieces[1].slits[1]", "width"});
  j = good;
  j["pieces"][1]["slits"][0]["partner"] = "p";
  expect_bad(j, {"pieces[1].slits[0].partner"});
  j = good;
  j["pieces"][1]["slits"][0]["mouth"] = 3;
  expect_bad(j, {"pieces[1].slits[0].mouth"});
}

// ------------------------------------------------------------------------------------------------
// Files

class DesignIoFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("crdbrd_test_design_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  static std::string slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
  }
  std::size_t entries() const { return static_cast<std::size_t>(std::distance(fs::directory_iterator(dir_), fs::directory_iterator())); }
  fs::path dir_;
};

TEST_F(DesignIoFile, WriteThenReadRoundTrips) {
  const Design d = sample_design();
  const fs::path path = dir_ / "design.json";
  write_design(d, path.string());
  ASSERT_TRUE(fs::exists(path));
  EXPECT_EQ(slurp(path), design_to_json(d));
  expect_same_design(read_design(path.string()), d);
  // No temporary file left next to it.
  EXPECT_EQ(entries(), 1u);
  // Readable by others (0644), as the CLI's other outputs.
  const auto perms = fs::status(path).permissions();
  EXPECT_NE(perms & fs::perms::owner_read, fs::perms::none);
  EXPECT_NE(perms & fs::perms::others_read, fs::perms::none);
}

TEST_F(DesignIoFile, OverwritesAnExistingFileAtomically) {
  const fs::path path = dir_ / "design.json";
  std::ofstream(path) << "old contents that are longer than nothing";
  Design d = sample_design();
  d.pieces.resize(1);
  write_design(d, path.string());
  EXPECT_EQ(slurp(path), design_to_json(d));
  EXPECT_EQ(entries(), 1u);
}

TEST_F(DesignIoFile, WritingIntoAMissingFolderFails) {
  const fs::path path = dir_ / "no" / "such" / "folder" / "design.json";
  const Error e = error_of([&] { write_design(sample_design(), path.string()); });
  EXPECT_EQ(e.code(), ExitCode::write_failed);
  EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
  EXPECT_FALSE(fs::exists(path));
  EXPECT_EQ(entries(), 0u);
}

TEST_F(DesignIoFile, WritingOntoADirectoryFailsAndLeavesNoTemporary) {
  const fs::path path = dir_ / "taken";
  fs::create_directories(path / "inside");
  const Error e = error_of([&] { write_design(sample_design(), path.string()); });
  EXPECT_EQ(e.code(), ExitCode::write_failed);
  EXPECT_TRUE(fs::is_directory(path));
  EXPECT_EQ(entries(), 1u);  // only "taken"
}

TEST_F(DesignIoFile, ReadingAMissingFileIsUnreadable) {
  const fs::path path = dir_ / "missing.json";
  const Error e = error_of([&] { read_design(path.string()); });
  EXPECT_EQ(e.code(), ExitCode::file_unreadable);
  EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos);
}

TEST_F(DesignIoFile, ReadingAFileNamesItInErrors) {
  const fs::path path = dir_ / "broken.json";
  json j = json::parse(design_to_json(sample_design()));
  j["pieces"][0].erase("outline");
  std::ofstream(path) << j.dump();
  const Error e = error_of([&] { read_design(path.string()); });
  EXPECT_EQ(e.code(), ExitCode::bad_design);
  const std::string msg = e.what();
  EXPECT_NE(msg.find(path.string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("outline"), std::string::npos) << msg;
}

TEST_F(DesignIoFile, ReadingAnEmptyFileIsUnreadable) {
  // README "Exit codes": 3 = input file missing, unreadable or empty.
  const fs::path path = dir_ / "empty.json";
  std::ofstream{path};
  const Error e = error_of([&] { read_design(path.string()); });
  ASSERT_NE(e.code(), ExitCode::ok);
  if (e.code() != ExitCode::file_unreadable)
    FAIL() << "regression: read_design on an empty file throws exit code " << e.exit_code()
                 << " (bad_design, a JSON parse error) instead of 3 (file_unreadable), which README "
                    "'Exit codes' and error.hpp reserve for 'missing, unreadable or empty' input; "
                    "load_mesh does report empty files as file_unreadable. Message: "
                 << e.what();
  EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos);
}

}  // namespace
}  // namespace crdbrd
