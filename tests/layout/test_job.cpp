// End-to-end tests of the job folder (job.hpp) on REAL layouts: the elephant and the bunny planned
// in-process (grid 4, 200 mm, 3 mm boards), laid out by make_layout (real nester, small budget),
// written by write_job, and read back with real readers: nlohmann::json for layout.json and
// summary.json, rsvg-convert for the SVG, ezdxf (read_dxf.py) for the DXF, pdfinfo/pdftoppm for
// the PDF, the PNG header by hand. Geometry is measured on the output (layout.json's points), not
// on the library's in-memory structures, with helpers written here.
//
// Each test plans and lays out once per process (ctest runs every test in a process of its own).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "crdbrd/layout/job.hpp"
#include "crdbrd/layout/layout.hpp"
#include "crdbrd/layout/render.hpp"
#include "crdbrd/layout/sheet.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "crdbrd/planner/planner.hpp"
#include "readers.hpp"
#include "test_support.hpp"

namespace {

namespace fs = std::filesystem;
using namespace crdbrd;
using namespace crdbrd::layout;
using nlohmann::json;

constexpr double kTol = 0.01;  // mm: the geometric tolerance of the output checks

// ------------------------------------------------------------------------------------------------
// Files and processes

fs::path root_dir() {
  static const fs::path dir =
      fs::temp_directory_path() / ("crdbrd_test_job_" + std::to_string(::getpid()));
  return dir;
}

struct CleanUp : ::testing::Environment {
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(root_dir(), ec);
  }
};
[[maybe_unused]] ::testing::Environment* const clean_up =
    ::testing::AddGlobalTestEnvironment(new CleanUp);

fs::path scratch_dir(const std::string& name) {
  const fs::path dir = root_dir() / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

using namespace layout_test;

std::pair<int, int> png_size(const std::string& png) {  // from IHDR; {0,0} if not a PNG
  static const std::string signature("\x89PNG\r\n\x1a\n", 8);
  if (png.size() < 24 || png.compare(0, 8, signature) != 0 || png.compare(12, 4, "IHDR") != 0)
    return {0, 0};
  auto be32 = [&](std::size_t at) {
    return (static_cast<unsigned>(static_cast<unsigned char>(png[at])) << 24) |
           (static_cast<unsigned>(static_cast<unsigned char>(png[at + 1])) << 16) |
           (static_cast<unsigned>(static_cast<unsigned char>(png[at + 2])) << 8) |
           static_cast<unsigned>(static_cast<unsigned char>(png[at + 3]));
  };
  return {static_cast<int>(be32(16)), static_cast<int>(be32(20))};
}

// ------------------------------------------------------------------------------------------------
// Plane geometry on the output's points (independent of the library's polygon code)

using Pts = std::vector<Vec2>;

Pts points_of(const json& path) {
  Pts out;
  for (const auto& p : path["points"]) out.push_back({p[0].get<double>(), p[1].get<double>()});
  return out;
}

double ring_area(const Pts& r) {  // absolute shoelace area
  double a = 0;
  for (std::size_t i = 0; i < r.size(); ++i) a += cross(r[i], r[(i + 1) % r.size()]);
  return std::fabs(a) / 2;
}

double ring_perimeter(const Pts& r) {
  double len = 0;
  for (std::size_t i = 0; i < r.size(); ++i) len += norm(r[(i + 1) % r.size()] - r[i]);
  return len;
}

Vec2 ring_centroid(const Pts& r) {
  double a = 0, cx = 0, cy = 0;
  for (std::size_t i = 0; i < r.size(); ++i) {
    const Vec2 p = r[i], q = r[(i + 1) % r.size()];
    const double c = cross(p, q);
    a += c;
    cx += (p.x + q.x) * c;
    cy += (p.y + q.y) * c;
  }
  return {cx / (3 * a), cy / (3 * a)};
}

Vec2 rotate(Vec2 v, double deg) {
  const double r = deg * M_PI / 180, c = std::cos(r), s = std::sin(r);
  return {c * v.x - s * v.y, s * v.x + c * v.y};
}

/// The placement as layout.json documents it: sheet point = R(rotation) * (s, t) + translation.
struct JsonPlacement {
  int piece = 0, sheet = 0, step = 0;  // sheet 1-based
  std::string name;
  double rotation_deg = 0, area = 0;
  Vec2 translation;
  Vec2 apply(Vec2 p) const { return rotate(p, rotation_deg) + translation; }
};

/// The line o + t d (d unit) against closed rings: the nearest crossing on each side of o;
/// returns t_plus - t_minus, or -1 when one side has none.
double width_across(Vec2 o, Vec2 d, const std::vector<Pts>& rings) {
  double t_plus = 1e300, t_minus = -1e300;
  for (const Pts& r : rings)
    for (std::size_t i = 0; i < r.size(); ++i) {
      const Vec2 a = r[i], b = r[(i + 1) % r.size()], e = b - a;
      const double den = cross(d, e);
      if (std::fabs(den) < 1e-12) continue;
      const Vec2 w = a - o;
      const double t = cross(w, e) / den, u = cross(w, d) / den;
      if (u < -1e-9 || u > 1 + 1e-9) continue;
      if (t > 0) t_plus = std::min(t_plus, t);
      if (t < 0) t_minus = std::max(t_minus, t);
    }
  return t_plus < 1e299 && t_minus > -1e299 ? t_plus - t_minus : -1;
}

// ------------------------------------------------------------------------------------------------
// Real designs and real layouts

const Design& planned(const std::string& mesh, double clearance_mm = 0) {
  static std::map<std::pair<std::string, double>, Design> cache;
  const auto key = std::make_pair(mesh, clearance_mm);
  auto it = cache.find(key);
  if (it != cache.end()) return it->second;
  const std::string path = test_support::data_file(mesh.c_str());
  if (path.empty()) throw std::runtime_error("test mesh " + mesh + " not found (CRDBRD_TEST_DATA)");
  MeshLoadOptions lo;
  lo.size_mm = 200;
  PlanOptions po;
  po.grid = {4, 4, 4};
  po.thickness_mm = 3;
  po.clearance_mm = clearance_mm;
  Design d = plan(load_mesh(path, lo), po).design;
  d.source.mesh = mesh;  // what the CLI records
  return cache.emplace(key, std::move(d)).first->second;
}

LayoutOptions layout_options(const std::string& sheet, double kerf_mm, bool fit_test, bool quick) {
  LayoutOptions o;
  o.sheet = parse_sheet_size(sheet);
  o.margin_mm = 5;
  o.spacing_mm = 2;
  o.tile.kerf_mm = kerf_mm;
  o.fit_test = fit_test;
  o.max_evaluations = 30;  // the nester is slow: a small budget
  if (quick) {              // where the nesting does not matter: the least work
    o.max_evaluations = 4;
    o.rotations_deg = {0, 180};
  }
  o.time_limit_s = 20;
  return o;
}

/// A job written to disk and read back.
struct Job {
  const Design* design = nullptr;
  Layout layout;
  fs::path dir;
  json layout_json, summary_json;
  double seconds = 0;  // make_layout + write_job

  std::vector<JsonPlacement> placements() const {
    std::vector<JsonPlacement> out;
    for (const auto& p : layout_json["placements"]) {
      JsonPlacement q;
      q.piece = p["piece"];
      q.sheet = p["sheet"];
      q.step = p["step"];
      q.name = p["name"];
      q.rotation_deg = p["rotation_deg"];
      q.translation = {p["translation"][0].get<double>(), p["translation"][1].get<double>()};
      q.area = p["area"];
      out.push_back(q);
    }
    return out;
  }
  /// The rings (cut-outer first, then cut-inner) of `piece` in layout.json, on its sheet.
  std::vector<Pts> rings_of(int piece, int sheet /*1-based*/) const {
    std::vector<Pts> out;
    const json& s = layout_json["sheets"][sheet - 1]["paths"];
    for (const char* op : {"cut-outer", "cut-inner"})
      for (const auto& p : s[op])
        if (p["piece"] == piece) out.push_back(points_of(p));
    return out;
  }
  Pts outer_of(int piece, int sheet) const {
    for (const auto& p : layout_json["sheets"][sheet - 1]["paths"]["cut-outer"])
      if (p["piece"] == piece) return points_of(p);
    return {};
  }
  int sheet_count() const { return static_cast<int>(layout_json["sheets"].size()); }
};

std::string job_key(const std::string& mesh, const std::string& sheet, double kerf, bool fit,
                    double clearance, bool quick) {
  std::ostringstream ss;
  ss << mesh << "_" << sheet << "_k" << kerf << (fit ? "_fit" : "") << "_c" << clearance
     << (quick ? "_quick" : "");
  std::string s = ss.str();
  for (char& c : s)
    if (c == '.') c = 'p';
  return s;
}

const Job& job(const std::string& mesh, const std::string& sheet, double kerf = 0,
               bool fit_test = false, double clearance = 0, bool quick = false) {
  static std::map<std::string, Job> cache;
  const std::string key = job_key(mesh, sheet, kerf, fit_test, clearance, quick);
  auto it = cache.find(key);
  if (it != cache.end()) return it->second;
  Job j;
  j.design = &planned(mesh, clearance);
  const auto t0 = std::chrono::steady_clock::now();
  j.layout = make_layout(*j.design, layout_options(sheet, kerf, fit_test, quick));
  j.dir = scratch_dir(key);
  write_job(j.layout, *j.design, j.dir.string());
  j.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("[job] %s: %zu pieces, %zu sheets, nesting %.2f s (%ld evaluations), total %.2f s\n",
              key.c_str(), j.design->pieces.size(), j.layout.sheets.size(), j.layout.nest_seconds,
              j.layout.nest_evaluations, j.seconds);
  j.layout_json = json::parse(read_file(j.dir / "layout.json"));
  j.summary_json = json::parse(read_file(j.dir / "summary.json"));
  return cache.emplace(key, std::move(j)).first->second;
}

/// Per 1-based sheet: the parts placed on it and their holes, from the design and the placements
/// (not from the sheets' paths).
struct Expected {
  int parts = 0, holes = 0;
};
std::map<int, Expected> expected_per_sheet(const Job& j) {
  std::map<int, Expected> out;
  for (const PlacedTile& pt : j.layout.placements) {
    Expected& e = out[pt.sheet + 1];
    ++e.parts;
    e.holes += static_cast<int>(j.layout.tiles.at(pt.tile).cut.holes.size());
  }
  return out;
}

// ------------------------------------------------------------------------------------------------
// The jobs: elephant and bunny on 600 x 400 and on A4, the cheese (holes) on 600 x 400

struct Case {
  const char* mesh;
  const char* sheet;
};
std::ostream& operator<<(std::ostream& os, const Case& c) { return os << c.mesh << " on " << c.sheet; }

// Each check reads one kind of file back; the test below runs them all on one job (a job costs a
// plan and a nesting run, ~10 s: one process per job under ctest keeps the suite short).
/// Slit widths across the placed cut contour of every design slit: {measured, expected}.
struct SlitWidth {
  int piece = 0, partner = 0;
  double measured = 0, expected = 0;
};
std::vector<SlitWidth> slit_widths(const Job& job, double kerf) {
  std::vector<SlitWidth> out;
  const auto placements = job.placements();
  for (const Piece& piece : job.design->pieces) {
    const auto it = std::find_if(placements.begin(), placements.end(),
                                 [&](const JsonPlacement& p) { return p.piece == piece.id; });
    if (it == placements.end()) continue;
    const std::vector<Pts> rings = job.rings_of(piece.id, it->sheet);
    for (const Slit& s : piece.slits) {
      const Vec2 along = s.end - s.mouth;
      if (norm(along) < 1e-6) continue;
      // Across the slit near its end, on the placed polygon: the design's mouth can lie well
      // outside the material (the slit's rectangle starts on the unclipped slice), so the only
      // place sure to have a wall on both sides is just short of the end (1.5 mm, beyond the
      // kerf's 0.1 mm and any rounding of the corners).
      const double len = norm(along);
      const Vec2 mid = it->apply(s.end - std::min(1.5, 0.25 * len) / len * along);
      const Vec2 across = rotate(perp(normalized(along)), it->rotation_deg);
      out.push_back({piece.id, s.partner, width_across(mid, across, rings), s.width_mm - kerf});
    }
  }
  return out;
}

void skipped(const char* why) { std::printf("[ SKIPPED  ] part of the test: %s\n", why); }

void LayoutJsonHasTheDocumentedFieldsAndOnePlacementPerTile(const Job* j, const Case& param) {
  const json& L = j->layout_json;
  EXPECT_EQ(L["format"], "crdbrd.layout");
  EXPECT_EQ(L["version"], 1);
  EXPECT_EQ(L["units"], "mm");
  EXPECT_EQ(L["coordinates"]["origin"], "bottom-left corner of each sheet");
  EXPECT_EQ(L["coordinates"]["x"], "right");
  EXPECT_EQ(L["coordinates"]["y"], "up");
  EXPECT_EQ(L["design"], param.mesh);
  EXPECT_DOUBLE_EQ(L["thickness"].get<double>(), 3.0);
  const SheetSize sheet = parse_sheet_size(param.sheet);
  EXPECT_DOUBLE_EQ(L["options"]["sheet"]["width"].get<double>(), sheet.width_mm);
  EXPECT_DOUBLE_EQ(L["options"]["sheet"]["height"].get<double>(), sheet.height_mm);
  EXPECT_DOUBLE_EQ(L["options"]["margin"].get<double>(), 5);
  EXPECT_DOUBLE_EQ(L["options"]["spacing"].get<double>(), 2);
  EXPECT_DOUBLE_EQ(L["options"]["kerf"].get<double>(), 0);
  EXPECT_EQ(L["options"]["fit_test"], false);

  // One placement per design piece, in step order, with the design's ids and steps.
  const Design& d = *j->design;
  const auto placements = j->placements();
  ASSERT_EQ(placements.size(), d.pieces.size());
  std::map<int, const Piece*> by_id;
  for (const Piece& p : d.pieces) by_id[p.id] = &p;
  std::set<int> seen;
  int last_step = 0;
  for (const JsonPlacement& p : placements) {
    ASSERT_TRUE(by_id.count(p.piece)) << "unknown piece " << p.piece;
    EXPECT_TRUE(seen.insert(p.piece).second) << "piece " << p.piece << " placed twice";
    EXPECT_EQ(p.step, by_id[p.piece]->step) << p.piece;
    EXPECT_GE(p.step, last_step);
    last_step = p.step;
    EXPECT_EQ(p.name, "piece " + std::to_string(p.piece));
    EXPECT_GE(p.sheet, 1);
    EXPECT_LE(p.sheet, j->sheet_count());
    // The translation means what the format says: the design outline's centroid, moved by the
    // placement, is the centroid of the piece's cut-outer path (no kerf here).
    const Pts outer = j->outer_of(p.piece, p.sheet);
    ASSERT_FALSE(outer.empty()) << "piece " << p.piece << " has no cut-outer path on sheet " << p.sheet;
    const Vec2 c = p.apply(ring_centroid(by_id[p.piece]->outline)), c_out = ring_centroid(outer);
    EXPECT_NEAR(c.x, c_out.x, kTol) << "piece " << p.piece;
    EXPECT_NEAR(c.y, c_out.y, kTol) << "piece " << p.piece;
    EXPECT_NEAR(p.area, by_id[p.piece]->area_mm2, 0.1 + 1e-4 * p.area) << "piece " << p.piece;
    // ... and has the outline's area (coordinates are rounded to 0.001 mm).
    const Pts& outline = by_id[p.piece]->outline;
    EXPECT_NEAR(ring_area(outer), ring_area(outline), 1e-3 * ring_perimeter(outline)) << "piece " << p.piece;
  }
  // Without a kerf, each slit across the placed contour is the design's slit width.
  const auto widths = slit_widths(*j, 0);
  EXPECT_GT(widths.size(), 3u);
  for (const SlitWidth& w : widths)
    EXPECT_NEAR(w.measured, w.expected, kTol) << "piece " << w.piece << ", slit for piece " << w.partner;
  EXPECT_EQ(j->sheet_count(), static_cast<int>(j->layout.sheets.size()));
}

void LayoutJsonPathsPerSheetMatchThePartsOnIt(const Job* j, const Case& param) {
  const auto expected = expected_per_sheet(*j);
  const SheetSize size = parse_sheet_size(param.sheet);
  const auto placements = j->placements();
  const double m = 5;
  for (const json& s : j->layout_json["sheets"]) {
    const int n = s["sheet"];
    SCOPED_TRACE("sheet " + std::to_string(n));
    EXPECT_DOUBLE_EQ(s["width"].get<double>(), size.width_mm);
    EXPECT_DOUBLE_EQ(s["height"].get<double>(), size.height_mm);
    EXPECT_EQ(s["files"]["svg"], "sheet-" + std::to_string(n) + ".svg");
    EXPECT_EQ(s["files"]["dxf"], "sheet-" + std::to_string(n) + ".dxf");
    EXPECT_EQ(s["files"]["png"], "sheet-" + std::to_string(n) + ".png");
    for (const char* f : {"svg", "dxf", "png"})
      EXPECT_TRUE(fs::exists(j->dir / s["files"][f].get<std::string>())) << f;
    const json& paths = s["paths"];
    const Expected e = expected.count(n) ? expected.at(n) : Expected{};
    EXPECT_GT(e.parts, 0) << "an empty sheet";
    EXPECT_EQ(paths["cut-outer"].size(), static_cast<std::size_t>(e.parts));
    EXPECT_EQ(paths["cut-inner"].size(), static_cast<std::size_t>(e.holes));
    // Every cut-outer path belongs to a part placed on this sheet, once.
    std::multiset<int> on_sheet, outers;
    for (const auto& p : placements)
      if (p.sheet == n) on_sheet.insert(p.piece);
    for (const auto& p : paths["cut-outer"]) outers.insert(p["piece"].get<int>());
    EXPECT_EQ(outers, on_sheet);
    // Every point of every path lies inside the sheet minus the margin.
    double parts_area = 0;
    for (const auto& p : placements)
      if (p.sheet == n) parts_area += p.area;
    EXPECT_NEAR(s["parts_area"].get<double>(), parts_area, 0.1 * (e.parts + 1));
    int outside = 0;
    std::string first_outside;
    for (const char* op : {"score", "cut-inner", "cut-outer"})
      for (const auto& p : paths[op]) {
        if (std::string(op) != "score") {
          EXPECT_TRUE(p["closed"].get<bool>()) << op;
        }
        EXPECT_GE(p["points"].size(), 2u) << op;
        for (const Vec2 q : points_of(p))
          if (q.x < m - kTol || q.y < m - kTol || q.x > size.width_mm - m + kTol ||
              q.y > size.height_mm - m + kTol) {
            if (outside++ == 0)
              first_outside = std::string(op) + " piece " + std::to_string(p["piece"].get<int>()) +
                              " (" + std::to_string(q.x) + ", " + std::to_string(q.y) + ")";
          }
      }
    EXPECT_EQ(outside, 0) << "points outside the margin, first: " << first_outside;
  }
}

double svg_attribute_mm(const std::string& svg, const std::string& name) {
  std::smatch m;
  if (!std::regex_search(svg, m, std::regex("<svg[^>]*\\s" + name + "=\"([0-9.]+)mm\""))) return -1;
  return std::stod(m[1]);
}

void SvgRendersAtTrueScaleWithTheLayoutsPaths(const Job* j, const Case& param) {
  if (!have_program("rsvg-convert")) return skipped("rsvg-convert (librsvg2-bin) not installed");
  const fs::path out = scratch_dir(std::string("svg_png_") + param.mesh + param.sheet);
  for (const json& s : j->layout_json["sheets"]) {
    const int n = s["sheet"];
    SCOPED_TRACE("sheet " + std::to_string(n));
    const fs::path file = j->dir / s["files"]["svg"].get<std::string>();
    const std::string svg = read_file(file);
    EXPECT_DOUBLE_EQ(svg_attribute_mm(svg, "width"), s["width"].get<double>());
    EXPECT_DOUBLE_EQ(svg_attribute_mm(svg, "height"), s["height"].get<double>());
    for (const char* op : {"score", "cut-inner", "cut-outer"}) {
      std::size_t closed = 0, open = 0;
      for (const auto& p : s["paths"][op]) (p["closed"].get<bool>() ? closed : open)++;
      const auto start = svg.find("<g id=\"" + std::string(op) + "\"");
      ASSERT_NE(start, std::string::npos) << op;
      const auto end = svg.find("</g>", start);
      const std::string group = svg.substr(start, end - start);
      std::size_t svg_closed = 0, svg_open = 0;
      const std::regex path_re("<path [^>]*d=\"M[^\"]*Z\"");
      svg_closed = static_cast<std::size_t>(
          std::distance(std::sregex_iterator(group.begin(), group.end(), path_re), std::sregex_iterator()));
      for (auto p = group.find("<polyline "); p != std::string::npos; p = group.find("<polyline ", p + 1))
        ++svg_open;
      EXPECT_EQ(svg_closed, closed) << op;
      EXPECT_EQ(svg_open, open) << op;
    }
    // rsvg-convert at 25.4 dpi: one pixel per mm.
    const fs::path png = out / ("sheet-" + std::to_string(n) + ".png");
    const RunResult r = run("rsvg-convert --dpi-x 25.4 --dpi-y 25.4 -o " + quote(png.string()) +
                            " " + quote(file.string()));
    ASSERT_EQ(r.exit_code, 0) << r.out;
    const auto [w, h] = png_size(read_file(png));
    EXPECT_EQ(w, static_cast<int>(std::lround(s["width"].get<double>())));
    EXPECT_EQ(h, static_cast<int>(std::lround(s["height"].get<double>())));
  }
}

void DxfReadsBackInEzdxfWithOnePolylinePerContour(const Job* j, const Case& param) {
  const std::string python = python_with_ezdxf();
  if (python.empty()) return skipped("python3-ezdxf not installed");
  const auto expected = expected_per_sheet(*j);
  for (const json& s : j->layout_json["sheets"]) {
    const int n = s["sheet"];
    SCOPED_TRACE("sheet " + std::to_string(n));
    const fs::path file = j->dir / s["files"]["dxf"].get<std::string>();
    const RunResult r =
        run(quote(python) + " " + quote(read_dxf_script().string()) + " " + quote(file.string()));
    ASSERT_EQ(r.exit_code, 0) << r.out;
    const json d = json::parse(r.out);
    ASSERT_TRUE(d["ok"].get<bool>()) << r.out;
    EXPECT_EQ(d["insunits"], 4);
    EXPECT_TRUE(d["audit_errors"].empty()) << d["audit_errors"].dump(1);
    EXPECT_EQ(d["audit_fixes"], 0) << d["audit_fix_messages"].dump(1);  // nothing for a strict reader to fix
    for (const char* layer : {"score", "cut-inner", "cut-outer"})
      EXPECT_TRUE(d["layers"].contains(layer)) << layer;
    EXPECT_TRUE(d["other_entities"].empty()) << d["other_entities"].dump();
    auto count = [&](const char* layer, const char* kind) -> int {
      return d["polylines"].contains(layer) ? d["polylines"][layer][kind].get<int>() : 0;
    };
    const Expected e = expected.count(n) ? expected.at(n) : Expected{};
    EXPECT_EQ(count("cut-outer", "closed"), e.parts);
    EXPECT_EQ(count("cut-outer", "open"), 0);
    EXPECT_EQ(count("cut-inner", "closed"), e.holes);
    EXPECT_EQ(count("cut-inner", "open"), 0);
    int score_closed = 0, score_open = 0;
    for (const auto& p : s["paths"]["score"]) (p["closed"].get<bool>() ? score_closed : score_open)++;
    EXPECT_EQ(count("score", "closed"), score_closed);
    EXPECT_EQ(count("score", "open"), score_open);
  }
}


void check_pdf(const Job& job, const fs::path& scratch) {
  const fs::path file = job.dir / "preview.pdf";
  const PdfInfo info = pdf_info(file);
  const std::size_t sheets = job.layout_json["sheets"].size(), steps = job.design->pieces.size();
  // render.hpp: pages = 1 (summary) + sheets + pieces (one assembly step each).
  ASSERT_EQ(info.pages, static_cast<int>(1 + sheets + steps));
  ASSERT_EQ(info.sizes_mm.size(), 1 + sheets + steps);
  EXPECT_NEAR(info.sizes_mm[0].first, 297, 0.1);  // the summary: A4 landscape
  EXPECT_NEAR(info.sizes_mm[0].second, 210, 0.1);
  for (std::size_t i = 0; i < sheets; ++i) {
    EXPECT_NEAR(info.sizes_mm[1 + i].first, job.layout_json["sheets"][i]["width"].get<double>(), 0.1) << i;
    EXPECT_NEAR(info.sizes_mm[1 + i].second, job.layout_json["sheets"][i]["height"].get<double>(), 0.1) << i;
  }
  const fs::path prefix = scratch / "page";
  const RunResult r = run("pdftoppm -r 20 -f 2 -l 2 -singlefile " + quote(file.string()) + " " +
                          quote(prefix.string()));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const std::string ppm = read_file(prefix.string() + ".ppm");
  std::istringstream in(ppm);
  std::string magic;
  int w = 0, h = 0;
  in >> magic >> w >> h;
  EXPECT_EQ(magic, "P6");
  // 20 dpi: the sheet's size in mm * 20 / 25.4 pixels.
  EXPECT_NEAR(w, job.layout_json["sheets"][0]["width"].get<double>() * 20 / 25.4, 1.5);
  EXPECT_NEAR(h, job.layout_json["sheets"][0]["height"].get<double>() * 20 / 25.4, 1.5);
}

void PreviewPdfHasSummarySheetsAndStepsAtTheirSizes(const Job* j, const Case& param) {
  if (!have_program("pdfinfo") || !have_program("pdftoppm")) return skipped("poppler-utils not installed");
  check_pdf(*j, scratch_dir(std::string("pdf_") + param.mesh + param.sheet));
}

void PngThumbnailsHaveTheDocumentedLongerSide(const Job* j, const Case& param) {
  for (const json& s : j->layout_json["sheets"]) {
    const std::string png = read_file(j->dir / s["files"]["png"].get<std::string>());
    ASSERT_GE(png.size(), 8u);
    EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
    const auto [w, h] = png_size(png);
    const double sw = s["width"], sh = s["height"];
    EXPECT_EQ(std::max(w, h), 800) << "render.hpp: sheet_png's default longest side";
    EXPECT_EQ(w >= h, sw >= sh);
    EXPECT_NEAR(std::min(w, h), 800 * std::min(sw, sh) / std::max(sw, sh), 1.0);
  }
}

void SummaryJsonAgreesWithLayoutJson(const Job* j, const Case& param) {
  const json& S = j->summary_json;
  const json& L = j->layout_json;
  EXPECT_EQ(S["sheets"], L["sheets"].size());
  EXPECT_EQ(S["parts"], L["placements"].size());
  double parts_area = 0;
  for (const auto& p : L["placements"]) parts_area += p["area"].get<double>();
  const SheetSize size = parse_sheet_size(param.sheet);
  const double utilization =
      100 * parts_area / (static_cast<double>(L["sheets"].size()) * size.width_mm * size.height_mm);
  EXPECT_NEAR(S["utilization_percent"].get<double>(), utilization, 0.06);
  EXPECT_NEAR(S["parts_area_mm2"].get<double>(), parts_area, 0.5 + 0.05 * L["placements"].size());
  EXPECT_GT(utilization, 0);
  EXPECT_LE(utilization, 100);
}

void NoTemporaryFilesAndOnlyTheDocumentedOnes(const Job* j, const Case& param) {
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(j->dir)) names.insert(e.path().filename().string());
  std::set<std::string> expected = {"design.json", "layout.json", "preview.pdf", "summary.json"};
  for (int n = 1; n <= j->sheet_count(); ++n) {
    for (const char* ext : {"svg", "dxf", "png"}) expected.insert("sheet-" + std::to_string(n) + "." + ext);
    expected.insert("leftover-" + std::to_string(n) + ".svg");
  }
  EXPECT_EQ(names, expected);
  for (const auto& n : names) EXPECT_NE(n.front(), '.') << "temporary file left: " << n;
}

double point_segment_distance(Vec2 p, Vec2 a, Vec2 b) {
  const Vec2 ab = b - a;
  const double len2 = dot(ab, ab);
  const double t = len2 > 0 ? std::clamp(dot(p - a, ab) / len2, 0.0, 1.0) : 0.0;
  return norm(p - (a + t * ab));
}

/// Smallest distance between the boundaries of two sets of closed rings.
double ring_distance(const std::vector<Pts>& A, const std::vector<Pts>& B) {
  double best = 1e300;
  for (const Pts& r : A)
    for (std::size_t i = 0; i < r.size(); ++i) {
      const Vec2 a0 = r[i], a1 = r[(i + 1) % r.size()];
      for (const Pts& q : B)
        for (std::size_t k = 0; k < q.size(); ++k) {
          const Vec2 b0 = q[k], b1 = q[(k + 1) % q.size()];
          const double d1 = cross(a1 - a0, b0 - a0), d2 = cross(a1 - a0, b1 - a0);
          const double d3 = cross(b1 - b0, a0 - b0), d4 = cross(b1 - b0, a1 - b0);
          if (((d1 > 0) != (d2 > 0)) && ((d3 > 0) != (d4 > 0))) return 0;  // they cross
          best = std::min({best, point_segment_distance(a0, b0, b1), point_segment_distance(a1, b0, b1),
                           point_segment_distance(b0, a0, a1), point_segment_distance(b1, a0, a1)});
        }
    }
  return best;
}

void PartsDoNotOverlapAndKeepTheSpacing(const Job* j, const Case& param) {
  // The parts as layout.json has them (cut-outer and its cut-inner holes): no two on a sheet may
  // overlap (one inside another's hole is fine: their boundaries are then apart) or come closer
  // than the spacing, 2 mm (minus the tolerance).
  struct Part {
    int piece;
    std::vector<Pts> rings;
    Region region;
    double x0, y0, x1, y1;
  };
  for (const json& s : j->layout_json["sheets"]) {
    std::vector<Part> parts;
    for (const auto& outer : s["paths"]["cut-outer"]) {
      Part p{outer["piece"], {points_of(outer)}, {}, 1e300, 1e300, -1e300, -1e300};
      for (const auto& h : s["paths"]["cut-inner"])
        if (h["piece"] == p.piece) p.rings.push_back(points_of(h));
      std::vector<Ring> rings = p.rings;
      if (signed_area(rings[0]) < 0) std::reverse(rings[0].begin(), rings[0].end());
      for (std::size_t i = 1; i < rings.size(); ++i)
        if (signed_area(rings[i]) > 0) std::reverse(rings[i].begin(), rings[i].end());
      p.region = region_from_rings(rings, false);
      for (const Vec2 q : p.rings[0])
        p.x0 = std::min(p.x0, q.x), p.y0 = std::min(p.y0, q.y), p.x1 = std::max(p.x1, q.x), p.y1 = std::max(p.y1, q.y);
      parts.push_back(std::move(p));
    }
    int close = 0;
    for (std::size_t a = 0; a < parts.size(); ++a)
      for (std::size_t b = a + 1; b < parts.size(); ++b) {
        const Part &p = parts[a], &q = parts[b];
        if (p.x1 + 2 < q.x0 || q.x1 + 2 < p.x0 || p.y1 + 2 < q.y0 || q.y1 + 2 < p.y0) continue;
        ++close;
        EXPECT_LT(area(intersection(p.region, q.region)), 1e-3)
            << "sheet " << s["sheet"] << ": pieces " << p.piece << " and " << q.piece << " overlap";
        EXPECT_GE(ring_distance(p.rings, q.rings), 2 - kTol)
            << "sheet " << s["sheet"] << ": pieces " << p.piece << " and " << q.piece
            << " are closer than the spacing (2 mm)";
      }
    std::printf("[spacing] sheet %d: %d pairs of parts near each other checked\n", s["sheet"].get<int>(), close);
  }
}

class JobFiles : public ::testing::TestWithParam<Case> {};

TEST_P(JobFiles, EveryFileReadsBackWithARealReader) {
  if (test_support::data_file(GetParam().mesh).empty())
    GTEST_SKIP() << GetParam().mesh << " not found: set CRDBRD_TEST_DATA";
  const Job* j = &job(GetParam().mesh, GetParam().sheet);
  {
    SCOPED_TRACE("LayoutJsonHasTheDocumentedFieldsAndOnePlacementPerTile");
    LayoutJsonHasTheDocumentedFieldsAndOnePlacementPerTile(j, GetParam());
  }
  {
    SCOPED_TRACE("LayoutJsonPathsPerSheetMatchThePartsOnIt");
    LayoutJsonPathsPerSheetMatchThePartsOnIt(j, GetParam());
  }
  {
    SCOPED_TRACE("PartsDoNotOverlapAndKeepTheSpacing");
    PartsDoNotOverlapAndKeepTheSpacing(j, GetParam());
  }
  {
    SCOPED_TRACE("SvgRendersAtTrueScaleWithTheLayoutsPaths");
    SvgRendersAtTrueScaleWithTheLayoutsPaths(j, GetParam());
  }
  {
    SCOPED_TRACE("DxfReadsBackInEzdxfWithOnePolylinePerContour");
    DxfReadsBackInEzdxfWithOnePolylinePerContour(j, GetParam());
  }
  {
    SCOPED_TRACE("PreviewPdfHasSummarySheetsAndStepsAtTheirSizes");
    PreviewPdfHasSummarySheetsAndStepsAtTheirSizes(j, GetParam());
  }
  {
    SCOPED_TRACE("PngThumbnailsHaveTheDocumentedLongerSide");
    PngThumbnailsHaveTheDocumentedLongerSide(j, GetParam());
  }
  {
    SCOPED_TRACE("SummaryJsonAgreesWithLayoutJson");
    SummaryJsonAgreesWithLayoutJson(j, GetParam());
  }
  {
    SCOPED_TRACE("NoTemporaryFilesAndOnlyTheDocumentedOnes");
    NoTemporaryFilesAndOnlyTheDocumentedOnes(j, GetParam());
  }
}

INSTANTIATE_TEST_SUITE_P(RealMeshes, JobFiles,
                         ::testing::Values(Case{"elephant.off", "600x400"}, Case{"elephant.off", "A4"},
                                           Case{"bunny00.off", "600x400"}, Case{"bunny00.off", "A4"},
                                           // the cheese: the one with holes (49 at grid 4), for cut-inner
                                           Case{"cheese.off", "600x400"}),
                         [](const ::testing::TestParamInfo<Case>& param) {
                           std::string s = std::string(param.param.mesh) + "_" + param.param.sheet;
                           s.erase(std::remove_if(s.begin(), s.end(), [](char c) { return !std::isalnum(static_cast<unsigned char>(c)) && c != '_'; }), s.end());
                           return s;
                         });

// ------------------------------------------------------------------------------------------------
// Kerf, measured on the output

// The kerf-0 contours are the design's own rings (JobFiles checks that the kerf-0 cut-outer path
// is the design outline moved by the placement), so one layout with the kerf is enough here.
class Kerf : public ::testing::TestWithParam<const char*> {
 protected:
  void SetUp() override {
    if (test_support::data_file(GetParam()).empty()) GTEST_SKIP() << "set CRDBRD_TEST_DATA";
  }
};

TEST_P(Kerf, OuterContoursGrowAndHolesShrinkByHalfTheKerfTimesThePerimeter) {
  constexpr double kerf = 0.2;
  const Job& cut = job(GetParam(), "600x400", kerf);
  EXPECT_DOUBLE_EQ(cut.layout_json["options"]["kerf"].get<double>(), kerf);
  const auto placements = cut.placements();
  ASSERT_EQ(placements.size(), cut.design->pieces.size());
  int holes = 0;
  for (const Piece& piece : cut.design->pieces) {
    SCOPED_TRACE("piece " + std::to_string(piece.id));
    const auto b = std::find_if(placements.begin(), placements.end(),
                                [&](const JsonPlacement& q) { return q.piece == piece.id; });
    ASSERT_NE(b, placements.end());
    // The finished area does not change with the kerf.
    EXPECT_NEAR(b->area, piece.area_mm2, 0.1 + 1e-4 * piece.area_mm2);
    const std::vector<Pts> rings = cut.rings_of(piece.id, b->sheet);  // outer, then holes
    ASSERT_EQ(rings.size(), 1 + piece.holes.size());
    const double grown = ring_area(rings[0]) - ring_area(piece.outline),
                 predicted = kerf / 2 * ring_perimeter(piece.outline);
    EXPECT_NEAR(grown, predicted, 0.1 * predicted)
        << "cut-outer area " << ring_area(piece.outline) << " -> " << ring_area(rings[0]);
    double hole0 = 0, hole1 = 0, hole_perimeter = 0;
    for (const Ring& h : piece.holes) hole0 += ring_area(h), hole_perimeter += ring_perimeter(h), ++holes;
    for (std::size_t i = 1; i < rings.size(); ++i) hole1 += ring_area(rings[i]);
    const double shrink = kerf / 2 * hole_perimeter;
    EXPECT_NEAR(hole0 - hole1, shrink, 0.1 * shrink + 1e-3) << "holes " << hole0 << " -> " << hole1;
  }
  std::printf("[kerf] %zu pieces, %d holes checked\n", cut.design->pieces.size(), holes);
}

TEST_P(Kerf, SlitsOnThePlacedPolygonAreTheSlitWidthMinusTheKerf) {
  constexpr double kerf = 0.2;  // kerf 0: in JobFiles
  const Job& jb = job(GetParam(), "600x400", kerf);
  const auto widths = slit_widths(jb, kerf);
  ASSERT_GT(widths.size(), 3u);
  for (const SlitWidth& w : widths)
    EXPECT_NEAR(w.measured, w.expected, kTol) << "piece " << w.piece << ", slit for piece " << w.partner;
}

// The elephant (slits only) and the cheese (holes too).
INSTANTIATE_TEST_SUITE_P(RealMeshes, Kerf, ::testing::Values("elephant.off", "cheese.off"),
                         [](const ::testing::TestParamInfo<const char*>& param) {
                           return std::string(param.param).substr(0, std::string(param.param).find('.'));
                         });

// ------------------------------------------------------------------------------------------------
// Fit test

class FitTest : public ::testing::TestWithParam<Case> {};

TEST_P(FitTest, CouponsAndBarGoOnTheFirstSheetWithTheDesignsSlitWidth) {
  const char* const mesh = GetParam().mesh;
  const char* const sheet = GetParam().sheet;
  if (test_support::data_file(mesh).empty()) GTEST_SKIP() << "set CRDBRD_TEST_DATA";
  constexpr double kerf = 0.2, clearance = 0.25;
  {
    const Job& jb = job(mesh, sheet, kerf, /*fit_test=*/true, clearance);
    EXPECT_EQ(jb.layout_json["options"]["fit_test"], true);
    const auto placements = jb.placements();
    ASSERT_EQ(placements.size(), jb.design->pieces.size() + 3);
    std::map<int, JsonPlacement> fit;
    for (const auto& p : placements)
      if (p.piece <= 0) fit[p.piece] = p;
    ASSERT_EQ(fit.size(), 3u);
    for (const auto& [id, p] : fit) {
      EXPECT_EQ(p.sheet, 1) << p.name << " is not on the first sheet";
      EXPECT_EQ(p.step, 0) << p.name;
    }
    EXPECT_EQ(fit[0].name, "fit-test A");
    EXPECT_EQ(fit[-1].name, "fit-test B");
    EXPECT_EQ(fit[-2].name, "calibration bar 100 mm");
    // The finished sizes: coupons 40 x 25 minus a half-height slit, the bar 100 x 10.
    const double slit = 3 + clearance;
    EXPECT_NEAR(fit[0].area, 40 * 25 - slit * 12.5, 0.1);
    EXPECT_NEAR(fit[-1].area, 40 * 25 - slit * 12.5, 0.1);
    EXPECT_NEAR(fit[-2].area, 100 * 10, 0.1);
    // The coupons' slits, across the placed cut contour (tile.hpp: A's slit from the top edge's
    // middle, B's from the bottom edge's, half the height deep): thickness + clearance - kerf.
    const struct {
      int id;
      Vec2 mouth, end;
    } slits[] = {{0, {20, 25}, {20, 12.5}}, {-1, {20, 0}, {20, 12.5}}};
    for (const auto& s : slits) {
      const JsonPlacement& p = fit[s.id];
      const Vec2 along = s.end - s.mouth;
      const double w = width_across(p.apply(s.mouth + 0.5 * along),
                                    rotate(perp(normalized(along)), p.rotation_deg),
                                    jb.rings_of(s.id, p.sheet));
      EXPECT_NEAR(w, slit - kerf, kTol) << p.name;
      // And the bar's length across the kerf-grown contour: 100 + kerf.
    }
    const JsonPlacement& bar = fit[-2];
    EXPECT_NEAR(width_across(bar.apply({50, 5}), rotate({1, 0}, bar.rotation_deg), jb.rings_of(-2, bar.sheet)),
                100 + kerf, kTol);
    // The sheet's path counts include the three parts.
    const auto expected = expected_per_sheet(jb);
    EXPECT_EQ(jb.layout_json["sheets"][0]["paths"]["cut-outer"].size(),
              static_cast<std::size_t>(expected.at(1).parts));
    if (have_program("pdfinfo") && have_program("pdftoppm"))
      check_pdf(jb, scratch_dir(std::string("pdf_fit_") + (sheet[0] == 'A' ? "a4" : "600")));
    if (std::string(sheet) == "A4") {
      EXPECT_GT(jb.sheet_count(), 1) << "meant to test a job of several sheets";
    }
  }
}

// The bunny needs several A4 sheets: there the fit-test parts must still be on the first.
INSTANTIATE_TEST_SUITE_P(RealMeshes, FitTest,
                         ::testing::Values(Case{"elephant.off", "600x400"}, Case{"bunny00.off", "A4"}),
                         [](const ::testing::TestParamInfo<Case>& param) {
                           std::string s = std::string(param.param.mesh) + "_" + param.param.sheet;
                           s.erase(std::remove_if(s.begin(), s.end(), [](char c) { return !std::isalnum(static_cast<unsigned char>(c)) && c != '_'; }), s.end());
                           return s;
                         });

// Regression: the nester once spread the three fit-test parts over several sheets (the bunny on
// A4, seed 2: A and B on sheet 2, the bar on sheet 1). They now travel as one block.
TEST(FitTest, AllOnTheFirstSheetWhateverTheSeed) {
  if (test_support::data_file("bunny00.off").empty()) GTEST_SKIP() << "set CRDBRD_TEST_DATA";
  const Design& d = planned("bunny00.off", 0.25);
  for (unsigned seed = 1; seed <= 4; ++seed) {
    LayoutOptions o = layout_options("A4", 0.2, /*fit_test=*/true, /*quick=*/false);
    o.seed = seed;
    const Layout L = make_layout(d, o);
    EXPECT_GT(L.sheets.size(), 1u);
    for (const PlacedTile& p : L.placements)
      if (L.tiles[p.tile].piece_id <= 0) {
        EXPECT_EQ(p.sheet, 0) << "seed " << seed << ": " << L.tiles[p.tile].name << " is on sheet "
                              << p.sheet + 1 << " of " << L.sheets.size();
      }
  }
}

// ------------------------------------------------------------------------------------------------
// Atomic writes and stale sheets

TEST(JobFolder, ASecondJobWithFewerSheetsRemovesTheStaleSheetFiles) {
  if (test_support::data_file("elephant.off").empty() || test_support::data_file("bunny00.off").empty())
    GTEST_SKIP() << "set CRDBRD_TEST_DATA";
  // Two real layouts, the first with more sheets (the bunny on A4: 3) than the second (the
  // elephant on 600 x 400: 1). The nesting quality does not matter here: the least work.
  const Job& many = job("bunny00.off", "A4", 0, false, 0, /*quick=*/true);
  const Job& few = job("elephant.off", "600x400", 0, false, 0, /*quick=*/true);
  ASSERT_GT(many.layout.sheets.size(), few.layout.sheets.size())
      << "the test needs the first job to have more sheets than the second";
  const fs::path dir = scratch_dir("rewrite");
  write_job(many.layout, *many.design, dir.string());
  const int n_many = static_cast<int>(many.layout.sheets.size()), n_few = static_cast<int>(few.layout.sheets.size());
  for (int n = 1; n <= n_many; ++n) {
    for (const char* ext : {"svg", "dxf", "png"})
      EXPECT_TRUE(fs::exists(dir / ("sheet-" + std::to_string(n) + "." + ext))) << n << ext;
    EXPECT_TRUE(fs::exists(dir / ("leftover-" + std::to_string(n) + ".svg"))) << n;
  }
  // An unrelated file of the user's stays.
  { std::ofstream(dir / "notes.txt") << "mine"; }
  write_job(few.layout, *few.design, dir.string());
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.insert(e.path().filename().string());
  std::set<std::string> expected = {"design.json", "layout.json", "preview.pdf", "summary.json", "notes.txt"};
  for (int n = 1; n <= n_few; ++n) {
    for (const char* ext : {"svg", "dxf", "png"}) expected.insert("sheet-" + std::to_string(n) + "." + ext);
    expected.insert("leftover-" + std::to_string(n) + ".svg");
  }
  EXPECT_EQ(names, expected);
  for (const auto& n : names) EXPECT_NE(n.front(), '.') << "temporary file left: " << n;
  // The files are the second job's.
  const json L = json::parse(read_file(dir / "layout.json"));
  EXPECT_EQ(L["sheets"].size(), static_cast<std::size_t>(n_few));
  EXPECT_EQ(L["options"]["sheet"]["width"], 600);
  EXPECT_EQ(read_file(dir / "sheet-1.svg"), read_file(few.dir / "sheet-1.svg"));
  EXPECT_EQ(read_file(dir / "layout.json"), read_file(few.dir / "layout.json"));
  const json S = json::parse(read_file(dir / "summary.json"));
  EXPECT_EQ(S["sheets"], n_few);
}

}  // namespace
