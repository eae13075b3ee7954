// The design file, format "crdbrd.design" version 1 (docs/design-format.md).
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "crdbrd/planner/atomic_file.hpp"
#include "crdbrd/planner/design.hpp"
#include "crdbrd/planner/error.hpp"

namespace crdbrd {
namespace {

using nlohmann::json;

json v3(Vec3 v) { return json::array({v.x, v.y, v.z}); }
json v2(Vec2 v) { return json::array({v.x, v.y}); }
json ring(const Ring& r) {
  json a = json::array();
  for (Vec2 p : r) a.push_back(v2(p));
  return a;
}

struct Reader {
  std::string name;
  [[noreturn]] void fail(const std::string& where, const std::string& what) const {
    throw Error(ExitCode::bad_design, name + ": " + where + ": " + what +
                                          "; the file is not a valid crdbrd design (re-run `crdbrd plan`)");
  }
  const json& at(const json& j, const char* key, const std::string& where) const {
    if (!j.is_object() || !j.contains(key)) fail(where, std::string("missing \"") + key + "\"");
    return j.at(key);
  }
  double num(const json& j, const std::string& where) const {
    if (!j.is_number()) fail(where, "expected a number");
    double v = j.get<double>();
    if (!std::isfinite(v)) fail(where, "number is not finite");
    return v;
  }
  Vec3 vec3(const json& j, const std::string& where) const {
    if (!j.is_array() || j.size() != 3) fail(where, "expected [x, y, z]");
    return {num(j[0], where), num(j[1], where), num(j[2], where)};
  }
  Vec2 vec2(const json& j, const std::string& where) const {
    if (!j.is_array() || j.size() != 2) fail(where, "expected [s, t]");
    return {num(j[0], where), num(j[1], where)};
  }
  Ring ring(const json& j, const std::string& where) const {
    if (!j.is_array() || j.size() < 3) fail(where, "expected a ring of at least 3 [s, t] points");
    Ring r;
    for (std::size_t i = 0; i < j.size(); ++i) r.push_back(vec2(j[i], where + "[" + std::to_string(i) + "]"));
    return r;
  }
};

}  // namespace

std::string design_to_json(const Design& d) {
  json j;
  j["format"] = "crdbrd.design";
  j["version"] = 1;
  j["units"] = "mm";
  j["thickness"] = d.thickness_mm;
  j["clearance"] = d.clearance_mm;
  j["min_connection"] = d.min_connection_mm;
  j["gather"] = d.gather_mm;
  j["source"] = {{"mesh", d.source.mesh}, {"triangles", d.source.triangles},
                 {"transform", d.source.transform}};
  j["stats"] = {{"pieces", d.pieces.size()},
                {"candidate_area_mm2", d.candidate_area_mm2},
                {"inserted_area_mm2", d.inserted_area_mm2},
                {"inserted_area_percent",
                 d.candidate_area_mm2 > 0 ? 100.0 * d.inserted_area_mm2 / d.candidate_area_mm2 : 0.0},
                {"options", d.options_summary}};
  json pieces = json::array();
  for (const Piece& p : d.pieces) {
    json pj;
    pj["id"] = p.id;
    pj["step"] = p.step;
    pj["pivot"] = p.pivot ? json(*p.pivot) : json(nullptr);
    pj["origin"] = v3(p.frame.origin);
    pj["u"] = v3(p.frame.u);
    pj["v"] = v3(p.frame.v);
    pj["normal"] = v3(p.frame.normal);
    pj["direction"] = p.direction ? v2(*p.direction) : json(nullptr);
    pj["outline"] = ring(p.outline);
    json holes = json::array();
    for (const auto& h : p.holes) holes.push_back(ring(h));
    pj["holes"] = holes;
    json slits = json::array();
    for (const auto& s : p.slits)
      slits.push_back({{"partner", s.partner}, {"mouth", v2(s.mouth)}, {"end", v2(s.end)}, {"width", s.width_mm}});
    pj["slits"] = slits;
    pj["plane"] = p.plane_index;
    pj["area"] = p.area_mm2;
    pj["candidate_area"] = p.candidate_area_mm2;
    pieces.push_back(pj);
  }
  j["pieces"] = pieces;
  json planes = json::array();
  for (const Plane& p : d.planes) planes.push_back({{"normal", v3(p.normal)}, {"offset", p.offset}});
  j["planes"] = planes;
  j["first_plane"] = d.first_plane;
  return j.dump(1) + "\n";
}

void write_design(const Design& design, const std::string& path) {
  write_file_atomically(path, design_to_json(design));
}

Design design_from_json(const std::string& text, const std::string& name) {
  Reader r{name};
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    r.fail("JSON", e.what());
  }
  if (r.at(j, "format", "top level") != "crdbrd.design") r.fail("format", "expected \"crdbrd.design\"");
  if (r.at(j, "version", "top level") != 1) r.fail("version", "this crdbrd reads version 1");
  Design d;
  d.thickness_mm = r.num(r.at(j, "thickness", "top level"), "thickness");
  d.clearance_mm = r.num(r.at(j, "clearance", "top level"), "clearance");
  if (j.contains("min_connection")) d.min_connection_mm = r.num(j["min_connection"], "min_connection");
  if (j.contains("gather")) d.gather_mm = r.num(j["gather"], "gather");
  const json& src = r.at(j, "source", "top level");
  if (src.contains("mesh") && src["mesh"].is_string()) d.source.mesh = src["mesh"];
  if (src.contains("triangles") && src["triangles"].is_number_unsigned()) d.source.triangles = src["triangles"];
  if (src.contains("transform")) {
    const json& t = src["transform"];
    if (!t.is_array() || t.size() != 16) r.fail("source.transform", "expected 16 numbers");
    for (int i = 0; i < 16; ++i) d.source.transform[i] = r.num(t[i], "source.transform");
  }
  const json& pieces = r.at(j, "pieces", "top level");
  if (!pieces.is_array()) r.fail("pieces", "expected an array");
  for (std::size_t i = 0; i < pieces.size(); ++i) {
    const json& pj = pieces[i];
    const std::string w = "pieces[" + std::to_string(i) + "]";
    Piece p;
    const json& id = r.at(pj, "id", w);
    const json& step = r.at(pj, "step", w);
    if (!id.is_number_integer() || !step.is_number_integer()) r.fail(w, "id and step must be integers");
    p.id = id;
    p.step = step;
    const json& pv = r.at(pj, "pivot", w);
    if (pv.is_number_integer()) p.pivot = pv.get<int>();
    else if (!pv.is_null()) r.fail(w + ".pivot", "expected an id or null");
    p.frame.origin = r.vec3(r.at(pj, "origin", w), w + ".origin");
    p.frame.u = r.vec3(r.at(pj, "u", w), w + ".u");
    p.frame.v = r.vec3(r.at(pj, "v", w), w + ".v");
    p.frame.normal = r.vec3(r.at(pj, "normal", w), w + ".normal");
    const json& dir = r.at(pj, "direction", w);
    if (!dir.is_null()) p.direction = r.vec2(dir, w + ".direction");
    p.outline = r.ring(r.at(pj, "outline", w), w + ".outline");
    const json& holes = r.at(pj, "holes", w);
    if (!holes.is_array()) r.fail(w + ".holes", "expected an array");
    for (std::size_t h = 0; h < holes.size(); ++h)
      p.holes.push_back(r.ring(holes[h], w + ".holes[" + std::to_string(h) + "]"));
    const json& slits = r.at(pj, "slits", w);
    if (!slits.is_array()) r.fail(w + ".slits", "expected an array");
    for (std::size_t s = 0; s < slits.size(); ++s) {
      const std::string ws = w + ".slits[" + std::to_string(s) + "]";
      Slit sl;
      const json& partner = r.at(slits[s], "partner", ws);
      if (!partner.is_number_integer()) r.fail(ws + ".partner", "expected an id");
      sl.partner = partner;
      sl.mouth = r.vec2(r.at(slits[s], "mouth", ws), ws + ".mouth");
      sl.end = r.vec2(r.at(slits[s], "end", ws), ws + ".end");
      sl.width_mm = r.num(r.at(slits[s], "width", ws), ws + ".width");
      p.slits.push_back(sl);
    }
    if (pj.contains("plane") && pj["plane"].is_number_integer()) p.plane_index = pj["plane"];
    if (pj.contains("area") && pj["area"].is_number()) p.area_mm2 = pj["area"];
    if (pj.contains("candidate_area") && pj["candidate_area"].is_number()) p.candidate_area_mm2 = pj["candidate_area"];
    d.pieces.push_back(std::move(p));
  }
  if (j.contains("planes")) {
    const json& planes = j["planes"];
    if (!planes.is_array()) r.fail("planes", "expected an array");
    for (std::size_t i = 0; i < planes.size(); ++i) {
      const std::string w = "planes[" + std::to_string(i) + "]";
      Plane p;
      p.normal = r.vec3(r.at(planes[i], "normal", w), w + ".normal");
      p.offset = r.num(r.at(planes[i], "offset", w), w + ".offset");
      d.planes.push_back(p);
    }
  }
  if (j.contains("first_plane")) {
    const json& f = j["first_plane"];
    if (!f.is_number_integer() || f.get<long long>() < -1 || f.get<long long>() >= static_cast<long long>(d.planes.size()))
      r.fail("first_plane", "expected -1 or an index into \"planes\"");
    d.first_plane = f.get<int>();
  }
  if (j.contains("stats")) {
    const json& s = j["stats"];
    if (s.contains("candidate_area_mm2") && s["candidate_area_mm2"].is_number()) d.candidate_area_mm2 = s["candidate_area_mm2"];
    if (s.contains("inserted_area_mm2") && s["inserted_area_mm2"].is_number()) d.inserted_area_mm2 = s["inserted_area_mm2"];
    if (s.contains("options") && s["options"].is_string()) d.options_summary = s["options"];
  }
  return d;
}

Design read_design(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(ExitCode::file_unreadable, path + ": cannot open the design file; check the path");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (ss.str().empty())
    throw Error(ExitCode::file_unreadable, path + ": the design file is empty; re-run `crdbrd plan`");
  return design_from_json(ss.str(), path);
}

}  // namespace crdbrd
