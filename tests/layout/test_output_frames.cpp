// The SVG's description of its coordinate frame and the DXF's header and objects, on the files of
// a real job (the elephant, --fit-test, on A5: several sheets): the SVG's <desc> says what its
// numbers do (origin top-left, y down, y = height - sheet y) and they do it; the DXF's
// $EXTMIN/$EXTMAX are the drawing's extents (not the sheet), $LIMMIN/$LIMMAX the sheet, and
// ezdxf's audit of every DXF reports no error and makes no fix.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <regex>
#include <string>

#include <nlohmann/json.hpp>

#include "crdbrd/layout/job.hpp"
#include "crdbrd/layout/render.hpp"
#include "readers.hpp"
#include "real_job.hpp"

namespace {

namespace fs = std::filesystem;
using namespace crdbrd;
using namespace crdbrd::layout;
using namespace layout_test;

struct Bounds {
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
};
Bounds bounds(const Sheet& s) {
  Bounds b;
  for (const SheetPath& p : s.paths)
    for (Vec2 q : p.line.points)
      b.x0 = std::min(b.x0, q.x), b.y0 = std::min(b.y0, q.y), b.x1 = std::max(b.x1, q.x), b.y1 = std::max(b.y1, q.y);
  return b;
}

class RealJobFiles : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (crdbrd::test_support::data_file("elephant.off").empty()) return;
    layout = &real_layout("elephant.off", "A5", true);
    dir = fs::temp_directory_path() / ("crdbrd_test_frames_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    write_job(*layout, planned_design("elephant.off"), dir.string());
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    if (!dir.empty()) fs::remove_all(dir, ec);
  }
  void SetUp() override {
    if (!layout) GTEST_SKIP() << "no test data";
  }
  static const Layout* layout;
  static fs::path dir;
};
const Layout* RealJobFiles::layout = nullptr;
fs::path RealJobFiles::dir;

TEST_F(RealJobFiles, SvgDescriptionTellsTheFrameItsNumbersUse) {
  ASSERT_GE(layout->sheets.size(), 2u) << "the elephant on A5 should need several sheets";
  for (std::size_t i = 0; i < layout->sheets.size(); ++i) {
    const Sheet& s = layout->sheets[i];
    const std::string svg = read_file(dir / ("sheet-" + std::to_string(i + 1) + ".svg"));
    std::smatch m;
    ASSERT_TRUE(std::regex_search(svg, m, std::regex("<desc>([^<]*)</desc>"))) << i;
    const std::string desc = m[1];
    EXPECT_NE(desc.find("origin at the top-left corner"), std::string::npos) << desc;
    EXPECT_NE(desc.find("y downwards"), std::string::npos) << desc;
    EXPECT_EQ(desc.find("Origin: bottom-left"), std::string::npos) << desc;
    std::ostringstream h;
    h << "(x, " << s.height_mm << " - y)";
    EXPECT_NE(desc.find(h.str()), std::string::npos) << desc << " lacks " << h.str();

    // And the numbers do that: the first cut-outer path's first point is (x, H - y).
    const SheetPath* outer = nullptr;
    for (const SheetPath& p : s.paths)
      if (p.operation == Operation::cut_outer) { outer = &p; break; }
    ASSERT_NE(outer, nullptr);
    ASSERT_TRUE(std::regex_search(svg, m, std::regex("<g id=\"cut-outer\"[^>]*>\\s*<path d=\"M([-0-9.]+) ([-0-9.]+)L")));
    EXPECT_NEAR(std::stod(m[1]), outer->line.points[0].x, 0.001);
    EXPECT_NEAR(std::stod(m[2]), s.height_mm - outer->line.points[0].y, 0.001);
  }
}

TEST_F(RealJobFiles, DxfExtentsAreTheDrawingsAndAStrictReaderFixesNothing) {
  const std::string python = python_with_ezdxf();
  if (python.empty()) GTEST_SKIP() << "python3-ezdxf not installed";
  const std::string script =
      "import ezdxf, json, sys\n"
      "from ezdxf import bbox\n"
      "doc = ezdxf.readfile(sys.argv[1])\n"
      "a = doc.audit()\n"
      "e = bbox.extents(doc.modelspace())\n"
      "h = doc.header\n"
      "print(json.dumps({'errors': [str(x.message) for x in a.errors], 'fixes': [str(x.message) for x in a.fixes],\n"
      "  'extmin': list(h['$EXTMIN']), 'extmax': list(h['$EXTMAX']), 'limmin': list(h['$LIMMIN']),\n"
      "  'limmax': list(h['$LIMMAX']), 'bbox': [list(e.extmin), list(e.extmax)]}))\n";
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() != ".dxf") continue;
    ++files;
    const int i = std::stoi(entry.path().stem().string().substr(6)) - 1;  // sheet-N.dxf
    ASSERT_LT(i, static_cast<int>(layout->sheets.size()));
    const Sheet& s = layout->sheets[static_cast<std::size_t>(i)];
    SCOPED_TRACE(entry.path().filename().string());
    const RunResult r = run(quote(python) + " -c " + quote(script) + " " + quote(entry.path().string()));
    ASSERT_EQ(r.exit_code, 0) << r.out;
    const nlohmann::json j = nlohmann::json::parse(r.out);
    EXPECT_TRUE(j["errors"].empty()) << j["errors"].dump(1);
    EXPECT_TRUE(j["fixes"].empty()) << j["fixes"].dump(1);
    const Bounds b = bounds(s);
    EXPECT_NEAR(j["extmin"][0].get<double>(), b.x0, 1e-3);
    EXPECT_NEAR(j["extmin"][1].get<double>(), b.y0, 1e-3);
    EXPECT_NEAR(j["extmax"][0].get<double>(), b.x1, 1e-3);
    EXPECT_NEAR(j["extmax"][1].get<double>(), b.y1, 1e-3);
    // ezdxf's own bounding box of the entities agrees with the header.
    for (int k = 0; k < 2; ++k) {
      EXPECT_NEAR(j["bbox"][0][k].get<double>(), j["extmin"][k].get<double>(), 1e-3);
      EXPECT_NEAR(j["bbox"][1][k].get<double>(), j["extmax"][k].get<double>(), 1e-3);
    }
    EXPECT_LT(j["extmax"][0].get<double>(), s.width_mm - 1);  // the margin: not the sheet size
    EXPECT_NEAR(j["limmax"][0].get<double>(), s.width_mm, 1e-6);
    EXPECT_NEAR(j["limmax"][1].get<double>(), s.height_mm, 1e-6);
  }
  EXPECT_EQ(files, static_cast<int>(layout->sheets.size()));
}

TEST(DxfHeader, AnEmptySheetHasAutoCadsEmptyExtents) {
  const std::string python = python_with_ezdxf();
  if (python.empty()) GTEST_SKIP() << "python3-ezdxf not installed";
  Layout L;
  Sheet empty;
  empty.width_mm = 300;
  empty.height_mm = 200;
  L.sheets.push_back(empty);
  const fs::path file = fs::temp_directory_path() / ("crdbrd_empty_" + std::to_string(::getpid()) + ".dxf");
  {
    std::ofstream out(file, std::ios::binary);
    out << sheet_dxf(L, 0);
  }
  const RunResult r = run(quote(python) + " -c " +
                          quote("import ezdxf,sys\nd=ezdxf.readfile(sys.argv[1]);a=d.audit()\n"
                                "print(len(a.errors), len(a.fixes), d.header['$EXTMIN'][0], d.header['$EXTMAX'][0])") +
                          " " + quote(file.string()));
  fs::remove(file);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_EQ(r.out, "0 0 1e+20 -1e+20\n");
}

}  // namespace
