// The design editor's page in a real browser (issue 19): `crdbrd edit elephant.off --grid 4` in a
// child process, then Debian's chromium (headless, WebGL on SwiftShader, driven by playwright-core
// from npm; see tests/editor/browser/editor_page.mjs) adds a plane with a click on the mesh, drags
// it with the mouse, undoes, deletes it and saves. Then, apart from the editor:
//  * `crdbrd plan MESH --grid 0 --planes-file <saved planes.txt>` with the page's options gives
//    the piece count and inserted area the page showed;
//  * the saved design passes the independent assembly check (tests/assembly);
//  * the screenshots are PNG files with something drawn (kept in test-output/editor-browser/).
// CRDBRD_EDITOR_README_SHOT=FILE also writes the README's picture of the editor.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

#include "../support/browser_harness.hpp"
#include "assembly_check.hpp"
#include "editor_process.hpp"

namespace fs = std::filesystem;
using crdbrd::editor_test::crdbrd_bin;
using crdbrd::editor_test::EditorProcess;
using crdbrd::test_support::env_or;
using crdbrd::test_support::run_capture;
using crdbrd::test_support::run_script;
using nlohmann::json;

namespace {

fs::path mesh_file(const std::string& name) {
  return fs::path(env_or("CRDBRD_TEST_DATA", CRDBRD_TEST_DATA_DEFAULT)) / name;
}
std::string slurp(const fs::path& p) { return crdbrd::test_support::slurp_file(p); }

/// The playwright harness of this test (tests/editor/browser).
const fs::path kHarness = fs::path(CRDBRD_SOURCE_DIR) / "tests/editor/browser";

/// A fresh folder under the temp dir, removed at the end.
struct Scratch {
  Scratch() {
    std::string t = (fs::temp_directory_path() / "crdbrd_editor_browser_XXXXXX").string();
    if (!::mkdtemp(t.data())) throw std::runtime_error("mkdtemp");
    dir = t;
  }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
  fs::path dir;
};

std::string number(double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}

}  // namespace

TEST(EditorBrowser, AddDragUndoDeleteSaveAndTheSavedDesignReplans) {
  REQUIRE_BROWSER(kHarness);  // in CI a missing browser is a failure, not a skip

  Scratch scratch;
  const fs::path mesh = mesh_file("elephant.off");
  const fs::path out = scratch.dir / "edit-out";
  EditorProcess edit(scratch.dir / "edit", {mesh.string(), "--grid", "4", "-o", out.string(), "--port", "0"});
  ASSERT_FALSE(edit.url().empty()) << "crdbrd edit did not print its URL:\n" << edit.log();

  const fs::path shots = fs::path(CRDBRD_TEST_OUTPUT_DIR) / "editor-browser";
  fs::remove_all(shots);
  int code = 0;
  const json res =
      run_script(kHarness, "editor_page.mjs", "--url " + edit.url() + " --out '" + shots.string() + "'", code);
  EXPECT_EQ(code, 0) << res.dump(1);
  EXPECT_TRUE(res.value("ok", false)) << res.dump(1) << "\n" << edit.log();
  EXPECT_TRUE(res.value("console_errors", json::array()).empty()) << res.dump(1);

  // Every stage has its screenshot, a PNG with something drawn (a blank page compresses to a few KB).
  const json screenshots = res.value("screenshots", json::array());
  EXPECT_EQ(screenshots.size(), 6u) << res.dump(1);
  for (const auto& f : screenshots) {
    const std::string png = slurp(f.get<std::string>());
    EXPECT_EQ(png.substr(1, 3), "PNG") << f;
    EXPECT_GT(png.size(), 40u * 1024) << f << ": an almost blank screenshot";
    std::printf("screenshot: %s (%zu bytes)\n", f.get<std::string>().c_str(), png.size());
  }
  if (res.contains("readme_shot")) std::printf("README picture: %s\n", res["readme_shot"].get<std::string>().c_str());

  ASSERT_TRUE(res.contains("saved") && res["saved"].is_object()) << res.dump(1);
  const json& saved = res["saved"];
  const fs::path design = saved.at("design").get<std::string>();
  const fs::path planes = saved.at("planes_file").get<std::string>();
  ASSERT_TRUE(fs::exists(design)) << design;
  ASSERT_TRUE(fs::exists(planes)) << planes;
  const int page_pieces = res.at("totals").at("pieces").get<int>();
  const double page_area = res.at("totals").at("inserted_area_mm2").get<double>();
  EXPECT_GT(page_pieces, 0);

  // The saved design is the one the page showed.
  const json saved_design = json::parse(slurp(design));
  EXPECT_EQ(static_cast<int>(saved_design.at("pieces").size()), page_pieces);
  EXPECT_NEAR(saved_design.at("stats").at("inserted_area_mm2").get<double>(), page_area, 0.5);

  // Re-planned from the saved planes file by `crdbrd plan`, with the page's options: the same design.
  const json& opt = res.at("options");
  std::string cmd = "'" + crdbrd_bin() + "' plan '" + mesh.string() + "' --grid 0 --planes-file '" + planes.string() +
                    "' --thickness " + number(opt.at("thickness_mm").get<double>()) + " --clearance " +
                    number(opt.at("clearance_mm").get<double>()) + " --min-connection " +
                    number(opt.at("min_connection_mm").get<double>());
  const int first = res.value("first_plane", -1);
  if (first >= 0) cmd += " --first-plane " + std::to_string(first + 1);
  const fs::path replanned = scratch.dir / "replanned.json";
  cmd += " -q -o '" + replanned.string() + "' 2>&1";
  const std::string plan_out = run_capture(cmd, code);
  ASSERT_EQ(code, 0) << cmd << "\n" << plan_out;
  const json again = json::parse(slurp(replanned));
  EXPECT_EQ(static_cast<int>(again.at("pieces").size()), page_pieces) << cmd;
  EXPECT_NEAR(again.at("stats").at("inserted_area_mm2").get<double>(), page_area, 0.5) << cmd;

  // The independent assembly check on the saved design.
  const assembly_check::Result r = assembly_check::check_design_file(design.string(), mesh.string());
  EXPECT_TRUE(r.ok) << assembly_check::report(r, 60);
  EXPECT_TRUE(r.mesh_checked) << assembly_check::report(r);

  EXPECT_EQ(edit.stop(), 0) << edit.log();
}
