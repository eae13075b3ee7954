// The job folder: every file of a laid-out job, each written atomically.
#include "crdbrd/layout/job.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <system_error>

#include "crdbrd/layout/render.hpp"
#include "crdbrd/planner/atomic_file.hpp"
#include "crdbrd/planner/error.hpp"
#include "leftover.hpp"

namespace crdbrd::layout {

namespace {

using nlohmann::json;

/// Lengths are written to 0.001 mm (a micrometre): far below any machine's resolution.
double um(double mm) { return std::round(mm * 1000.0) / 1000.0; }
json point(Vec2 p) { return json::array({um(p.x), um(p.y)}); }

json path_json(const SheetPath& p) {
  json pts = json::array();
  for (Vec2 q : p.line.points) pts.push_back(point(q));
  return json{{"piece", p.piece_id}, {"closed", p.line.closed}, {"points", std::move(pts)}};
}

std::string sheet_file(int sheet_index, const char* ext) {
  return "sheet-" + std::to_string(sheet_index + 1) + "." + ext;
}

json ring_json(const Ring& ring) {
  json pts = json::array();
  for (Vec2 q : ring) pts.push_back(point(q));
  return pts;
}

json regions_json(const std::vector<PolygonWithHoles>& regions) {
  json out = json::array();
  for (const auto& r : regions) {
    json holes = json::array();
    for (const Ring& h : r.holes) holes.push_back(ring_json(h));
    out.push_back({{"outer", ring_json(r.outer)}, {"holes", std::move(holes)}});
  }
  return out;
}

json stock_json(const std::vector<NestBin>& stock) {
  json out = json::array();
  for (const NestBin& b : stock) {
    json e = {{"name", b.name},
              {"width", um(b.width_mm)},
              {"height", um(b.height_mm)},
              {"count", b.count == NestBin::kUnlimited ? json(nullptr) : json(b.count)}};
    if (!b.keep_out.empty()) e["keep_out"] = regions_json(b.keep_out);
    out.push_back(std::move(e));
  }
  return out;
}

/// 1-based sheet, mm; null for none.
json offcut_json(const Offcut& c) {
  if (c.sheet < 0) return nullptr;
  return {{"sheet", c.sheet + 1}, {"x", um(c.x_mm)}, {"y", um(c.y_mm)}, {"width", um(c.width_mm)},
          {"height", um(c.height_mm)}};
}

}  // namespace

std::string layout_to_json(const Layout& layout) {
  const LayoutOptions& o = layout.options;
  json j;
  j["format"] = "crdbrd.layout";
  j["version"] = 1;
  j["units"] = "mm";
  j["coordinates"] = {{"origin", "bottom-left corner of each sheet"}, {"x", "right"}, {"y", "up"}};
  j["design"] = layout.design_name;
  j["thickness"] = um(layout.thickness_mm);
  j["options"] = {{"stock", stock_json(layout_stock(o))},
                  {"margin", um(o.margin_mm)},
                  {"spacing", um(o.spacing_mm)},
                  {"rotations_deg", o.rotations_deg},
                  {"nest_in_holes", o.nest_in_holes},
                  {"kerf", um(o.tile.kerf_mm)},
                  {"flare", um(o.tile.flare_mm)},
                  {"labels", o.tile.labels},
                  {"fit_test", o.fit_test},
                  {"group_steps", o.group_steps}};
  // One sheet size (--sheet): as version 1 always wrote it.
  if (o.stock.empty())
    j["options"]["sheet"] = {{"name", o.sheet.name}, {"width", um(o.sheet.width_mm)}, {"height", um(o.sheet.height_mm)}};
  j["lower_bound"] = {{"sheets", layout.lower_bound_sheets}, {"area", std::round(layout.lower_bound_area_mm2 * 10) / 10}};
  j["offcut"] = offcut_json(layout.offcut);
  json parts = json::array();
  for (const auto& pt : layout.placements) {
    const Tile& t = layout.tiles[pt.tile];
    parts.push_back({{"piece", t.piece_id},
                     {"name", t.name},
                     {"step", t.step},
                     {"sheet", pt.sheet + 1},
                     {"rotation_deg", um(pt.placement.rotation_deg)},
                     {"translation", point(pt.placement.translation_mm)},
                     {"area", std::round(t.area_mm2() * 10) / 10}});
  }
  j["placements"] = std::move(parts);
  json sheets = json::array();
  for (std::size_t i = 0; i < layout.sheets.size(); ++i) {
    const Sheet& s = layout.sheets[i];
    json paths = json::object();
    for (Operation op : kOperations) paths[operation_name(op)] = json::array();
    for (const auto& p : s.paths) paths[operation_name(p.operation)].push_back(path_json(p));
    json sj = {{"sheet", i + 1},
               {"width", um(s.width_mm)},
               {"height", um(s.height_mm)},
               {"stock", s.stock_name},
               {"parts_area", std::round(s.parts_area_mm2 * 10) / 10},
               {"files", {{"svg", sheet_file(static_cast<int>(i), "svg")},
                          {"dxf", sheet_file(static_cast<int>(i), "dxf")},
                          {"png", sheet_file(static_cast<int>(i), "png")},
                          {"leftover", detail::leftover_file(static_cast<int>(i))}}}};
    if (!s.keep_out.empty()) sj["keep_out"] = regions_json(s.keep_out);
    sj["paths"] = std::move(paths);
    sheets.push_back(std::move(sj));
  }
  j["sheets"] = std::move(sheets);
  return j.dump(1) + "\n";
}

std::string summary_to_json(const Layout& layout, const LayoutSummary& s) {
  json j;
  j["format"] = "crdbrd.summary";
  j["version"] = 1;
  j["design"] = layout.design_name;
  j["sheets"] = s.sheets;
  // "sheet": the size of every sheet when they are all one (whole) stock kind.
  if (s.stock_used.size() == 1 && !s.stock_used.front().remnant) {
    const StockUse& u = s.stock_used.front();
    j["sheet"] = {{"name", u.name}, {"width", um(u.width_mm)}, {"height", um(u.height_mm)}};
  }
  json used = json::array();
  for (const StockUse& u : s.stock_used)
    used.push_back({{"name", u.name}, {"width", um(u.width_mm)}, {"height", um(u.height_mm)},
                    {"remnant", u.remnant}, {"sheets", u.sheets}});
  j["stock_used"] = std::move(used);
  j["sheets_area_mm2"] = std::round(s.sheets_area_mm2);
  j["lower_bound_sheets"] = s.lower_bound_sheets;
  j["lower_bound_area_mm2"] = std::round(s.lower_bound_area_mm2);
  j["offcut"] = offcut_json(s.offcut);
  j["parts"] = s.parts;
  j["parts_area_mm2"] = std::round(s.parts_area_mm2);
  j["utilization_percent"] = std::round(s.utilization_percent * 10) / 10;
  j["cut_length_mm"] = std::round(s.cut_length_mm);
  j["score_length_mm"] = std::round(s.score_length_mm);
  j["labels_left_out"] = s.labels_left_out;
  j["nesting"] = {{"seconds", std::round(layout.nest_seconds * 100) / 100},
                  {"evaluations", layout.nest_evaluations}};
  return j.dump(1) + "\n";
}

namespace {

/// Reading layout.json: every failure names the file and the field.
struct LayoutReader {
  std::string name;
  [[noreturn]] void fail(const std::string& where, const std::string& what) const {
    throw Error(ExitCode::bad_format, name + ": " + where + ": " + what +
                                          "; the job folder may be damaged: re-run `crdbrd layout`");
  }
  const json& at(const json& j, const char* key, const std::string& where) const {
    if (!j.is_object() || !j.contains(key)) fail(where, std::string("missing \"") + key + "\"");
    return j[key];
  }
  double num(const json& j, const std::string& where) const {
    if (!j.is_number()) fail(where, "expected a number");
    const double v = j.get<double>();
    if (!std::isfinite(v)) fail(where, "not a finite number");
    return v;
  }
  Ring ring(const json& j, const std::string& where) const {
    if (!j.is_array() || j.size() < 3) fail(where, "expected a ring of at least three [x, y] points");
    Ring out;
    for (const json& q : j) {
      if (!q.is_array() || q.size() != 2) fail(where, "expected [x, y] pairs");
      out.push_back({num(q[0], where), num(q[1], where)});
    }
    return out;
  }
  std::vector<PolygonWithHoles> regions(const json& j, const std::string& where) const {
    if (!j.is_array()) fail(where, "expected an array of regions");
    std::vector<PolygonWithHoles> out;
    for (std::size_t i = 0; i < j.size(); ++i) {
      const std::string w = where + "[" + std::to_string(i) + "]";
      PolygonWithHoles r;
      r.outer = ring(at(j[i], "outer", w), w + ".outer");
      if (j[i].contains("holes")) {
        const json& holes = j[i]["holes"];
        if (!holes.is_array()) fail(w + ".holes", "expected an array of rings");
        for (std::size_t k = 0; k < holes.size(); ++k)
          r.holes.push_back(ring(holes[k], w + ".holes[" + std::to_string(k) + "]"));
      }
      out.push_back(std::move(r));
    }
    return out;
  }
  std::string text(const json& j, const char* key, const std::string& where) const {
    if (!j.contains(key)) return {};
    if (!j[key].is_string()) fail(where + "." + key, "expected a string");
    return j[key].get<std::string>();
  }
};

}  // namespace

Layout layout_from_json(const std::string& text, const std::string& name) {
  const LayoutReader r{name};
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    r.fail("JSON", e.what());
  }
  if (r.at(j, "format", "top level") != "crdbrd.layout") r.fail("format", "expected \"crdbrd.layout\"");
  if (r.at(j, "version", "top level") != 1) r.fail("version", "this crdbrd reads version 1");
  if (r.at(j, "units", "top level") != "mm") r.fail("units", "expected \"mm\"");
  Layout lay;
  if (j.contains("design") && j["design"].is_string()) lay.design_name = j["design"];
  if (j.contains("thickness")) lay.thickness_mm = r.num(j["thickness"], "thickness");
  // One sheet size ("sheet", as every job before stock lists has it), else the stock list.
  if (j.contains("options") && j["options"].contains("sheet")) {
    const json& sh = j["options"]["sheet"];
    if (sh.contains("name") && sh["name"].is_string()) lay.options.sheet.name = sh["name"];
    lay.options.sheet.width_mm = r.num(r.at(sh, "width", "options.sheet"), "options.sheet.width");
    lay.options.sheet.height_mm = r.num(r.at(sh, "height", "options.sheet"), "options.sheet.height");
  } else if (j.contains("options") && j["options"].contains("stock")) {
    const json& st = j["options"]["stock"];
    if (!st.is_array() || st.empty()) r.fail("options.stock", "expected a list of stock kinds");
    for (std::size_t i = 0; i < st.size(); ++i) {
      const std::string w = "options.stock[" + std::to_string(i) + "]";
      NestBin b;
      b.name = r.text(st[i], "name", w);
      b.width_mm = r.num(r.at(st[i], "width", w), w + ".width");
      b.height_mm = r.num(r.at(st[i], "height", w), w + ".height");
      if (!(b.width_mm > 0 && b.height_mm > 0)) r.fail(w, "the stock size must be positive");
      b.count = NestBin::kUnlimited;
      if (st[i].contains("count") && !st[i]["count"].is_null()) {
        const json& c = st[i]["count"];
        if (!c.is_number_integer() || c.get<long>() < 1 || c.get<long>() > 1000000)
          r.fail(w + ".count", "expected a whole number of sheets, or null for as many as needed");
        b.count = c.get<int>();
      }
      if (st[i].contains("keep_out")) b.keep_out = r.regions(st[i]["keep_out"], w + ".keep_out");
      lay.options.stock.push_back(std::move(b));
    }
  }
  if (j.contains("lower_bound") && j["lower_bound"].is_object()) {
    const json& lb = j["lower_bound"];
    if (lb.contains("sheets")) {
      if (!lb["sheets"].is_number_integer()) r.fail("lower_bound.sheets", "expected a whole number");
      lay.lower_bound_sheets = lb["sheets"];
    }
    if (lb.contains("area")) lay.lower_bound_area_mm2 = r.num(lb["area"], "lower_bound.area");
  }
  const json& sheets = r.at(j, "sheets", "top level");
  if (!sheets.is_array()) r.fail("sheets", "expected an array");
  for (std::size_t i = 0; i < sheets.size(); ++i) {
    const std::string w = "sheets[" + std::to_string(i) + "]";
    const json& sj = sheets[i];
    Sheet s;
    s.width_mm = r.num(r.at(sj, "width", w), w + ".width");
    s.height_mm = r.num(r.at(sj, "height", w), w + ".height");
    if (!(s.width_mm > 0 && s.height_mm > 0)) r.fail(w, "the sheet size must be positive");
    if (sj.contains("parts_area")) s.parts_area_mm2 = r.num(sj["parts_area"], w + ".parts_area");
    // Jobs before stock lists: every sheet is the one sheet size of the options.
    s.stock_name = sj.contains("stock") ? r.text(sj, "stock", w) : lay.options.sheet.name;
    if (sj.contains("keep_out")) s.keep_out = r.regions(sj["keep_out"], w + ".keep_out");
    const json& paths = r.at(sj, "paths", w);
    for (Operation op : kOperations) {
      const std::string wo = w + ".paths." + operation_name(op);
      if (!paths.contains(operation_name(op))) continue;
      const json& list = paths[operation_name(op)];
      if (!list.is_array()) r.fail(wo, "expected an array");
      for (std::size_t k = 0; k < list.size(); ++k) {
        const std::string wp = wo + "[" + std::to_string(k) + "]";
        SheetPath p;
        p.operation = op;
        const json& piece = r.at(list[k], "piece", wp);
        if (!piece.is_number_integer()) r.fail(wp + ".piece", "expected an id");
        p.piece_id = piece;
        const json& closed = r.at(list[k], "closed", wp);
        if (!closed.is_boolean()) r.fail(wp + ".closed", "expected true or false");
        p.line.closed = closed;
        const json& pts = r.at(list[k], "points", wp);
        if (!pts.is_array() || pts.size() < 2) r.fail(wp + ".points", "expected at least two points");
        for (const json& q : pts) {
          if (!q.is_array() || q.size() != 2) r.fail(wp + ".points", "expected [x, y] pairs");
          p.line.points.push_back({r.num(q[0], wp + ".points"), r.num(q[1], wp + ".points")});
        }
        s.paths.push_back(std::move(p));
      }
    }
    lay.sheets.push_back(std::move(s));
  }
  if (lay.sheets.empty()) r.fail("sheets", "the layout has no sheet");
  if (j.contains("offcut") && !j["offcut"].is_null()) {
    const json& c = j["offcut"];
    const json& sheet = r.at(c, "sheet", "offcut");
    if (!sheet.is_number_integer() || sheet.get<long>() < 1 || sheet.get<long>() > static_cast<long>(lay.sheets.size()))
      r.fail("offcut.sheet", "expected a sheet number from 1 to " + std::to_string(lay.sheets.size()));
    lay.offcut.sheet = sheet.get<int>() - 1;
    lay.offcut.x_mm = r.num(r.at(c, "x", "offcut"), "offcut.x");
    lay.offcut.y_mm = r.num(r.at(c, "y", "offcut"), "offcut.y");
    lay.offcut.width_mm = r.num(r.at(c, "width", "offcut"), "offcut.width");
    lay.offcut.height_mm = r.num(r.at(c, "height", "offcut"), "offcut.height");
  }
  return lay;
}

Layout read_layout(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw Error(ExitCode::file_unreadable,
                path + ": cannot open the layout; give a job folder written by `crdbrd layout` or `crdbrd make`");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (ss.str().empty()) throw Error(ExitCode::file_unreadable, path + ": the layout is empty; re-run `crdbrd layout`");
  return layout_from_json(ss.str(), path);
}

void write_job(const Layout& layout, const Design& design, const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir))
    throw Error(ExitCode::write_failed, dir + ": cannot create the job folder (" + ec.message() +
                                            "); check the path and its permissions");
  const fs::path d(dir);
  // Everything is rendered before the first file is written, so an error in rendering leaves an
  // earlier job in the folder as it was.
  std::vector<std::pair<std::string, std::string>> files;
  files.emplace_back("design.json", design_to_json(design));
  files.emplace_back("layout.json", layout_to_json(layout));
  for (std::size_t i = 0; i < layout.sheets.size(); ++i) {
    const int s = static_cast<int>(i);
    files.emplace_back(sheet_file(s, "svg"), sheet_svg(layout, s));
    files.emplace_back(sheet_file(s, "dxf"), sheet_dxf(layout, s));
    files.emplace_back(sheet_file(s, "png"), sheet_png(layout, s));
    // What is left of the sheet, as a remnant file for --sheets (not for cutting).
    files.emplace_back(detail::leftover_file(s), detail::leftover_svg(layout, s));
  }
  files.emplace_back("preview.pdf", preview_pdf(layout, design));
  std::string print_file;
  if (!layout.options.print_paper.empty()) {
    TiledPrintOptions po;
    po.paper = print_paper(layout.options.print_paper).name;
    print_file = "print-" + po.paper + ".pdf";
    files.emplace_back(print_file, tiled_pdf(layout, po));
  }
  files.emplace_back("summary.json", summary_to_json(layout, summarize(layout)));
  for (const auto& [name, bytes] : files) write_file_atomically((d / name).string(), bytes);
  // A tiled print of an earlier job (another paper, or none asked for now) would not match.
  for (const char* paper : {"A4", "Letter", "A3"})
    if (print_file != std::string("print-") + paper + ".pdf") fs::remove(d / (std::string("print-") + paper + ".pdf"), ec);
  // Sheets of an earlier, longer job in the same folder would be mistaken for this one's.
  for (int s = static_cast<int>(layout.sheets.size());; ++s) {
    bool any = false;
    for (const char* ext : {"svg", "dxf", "png"}) any |= fs::remove(d / sheet_file(s, ext), ec);
    any |= fs::remove(d / detail::leftover_file(s), ec);
    if (!any) break;
  }
}

}  // namespace crdbrd::layout
