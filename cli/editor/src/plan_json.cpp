// The editor API's JSON (plan_json.hpp).
#include "plan_json.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>

#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/sampling.hpp"

namespace crdbrd::editor {

using nlohmann::json;

namespace {

json vec(Vec3 v) { return json::array({v.x, v.y, v.z}); }
json vec(Vec2 v) { return json::array({v.x, v.y}); }

json ring_json(const Ring& ring) {
  json out = json::array();
  for (const Vec2& p : ring) out.push_back(vec(p));
  return out;
}

json rings_json(const std::vector<Ring>& rings) {
  json out = json::array();
  for (const Ring& r : rings) out.push_back(ring_json(r));
  return out;
}

json region_json(const Region& region) {
  json out = json::array();
  for (const PolygonWithHoles& p : region) out.push_back({{"outer", ring_json(p.outer)}, {"holes", rings_json(p.holes)}});
  return out;
}

json frame_json(const PlaneFrame& f) {
  return {{"origin", vec(f.origin)}, {"u", vec(f.u)}, {"v", vec(f.v)}, {"normal", vec(f.normal)}};
}

/// A finite number (an integer JSON number counts).
double number(const json& j, const std::string& where) {
  if (!j.is_number()) throw RequestError(400, where + " must be a number");
  const double x = j.get<double>();
  if (!std::isfinite(x)) throw RequestError(400, where + " must be a finite number");
  return x;
}

/// An option of the plan: a finite number in [lo, hi] (lo excluded when open_lo).
double option(const json& body, const char* name, double fallback, double lo, double hi, bool open_lo,
              const std::string& range) {
  if (!body.contains(name)) return fallback;
  const double x = number(body[name], name);
  if (x > hi || x < lo || (open_lo && x == lo)) throw RequestError(400, std::string(name) + " must be " + range);
  return x;
}

}  // namespace

json parse_body(std::string_view body) {
  if (body.find_first_not_of(" \t\r\n") == std::string_view::npos) return json::object();
  // The nesting, before the parser sees it: a body of a million '[' is no plan request.
  int depth = 0;
  bool in_string = false, escaped = false;
  for (const char c : body) {
    if (in_string) {
      if (escaped) escaped = false;
      else if (c == '\\') escaped = true;
      else if (c == '"') in_string = false;
      continue;
    }
    if (c == '"') in_string = true;
    else if (c == '[' || c == '{') {
      if (++depth > 32) throw RequestError(400, "the JSON body is nested deeper than 32 levels");
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  json j = json::parse(body.begin(), body.end(), nullptr, false);
  if (j.is_discarded()) throw RequestError(400, "the body is not JSON; send a JSON object");
  if (!j.is_object()) throw RequestError(400, "the body must be a JSON object");
  return j;
}

Plane canonical_plane(Vec3 normal, double offset, const std::string& where) {
  if (!std::isfinite(normal.x) || !std::isfinite(normal.y) || !std::isfinite(normal.z))
    throw RequestError(400, where + ".normal must be three finite numbers");
  if (!std::isfinite(offset)) throw RequestError(400, where + ".offset must be a finite number");
  // Through the planes file's own reader: what `crdbrd plan --planes-file` will plan.
  auto read_back = [&](Vec3 n, double d) {
    char text[160];
    std::snprintf(text, sizeof text, "%.17g,%.17g,%.17g,%.17g", n.x, n.y, n.z, d);
    try {
      return parse_plane(text);
    } catch (const Error&) {
      throw RequestError(400, where + ".normal is zero (or too short to give a direction): a plane needs a normal");
    }
  };
  Plane p = read_back(normal, offset);
  for (int i = 0; i < 8; ++i) {
    const Plane q = read_back(p.normal, p.offset);
    if (q.normal.x == p.normal.x && q.normal.y == p.normal.y && q.normal.z == p.normal.z && q.offset == p.offset) break;
    p = q;
  }
  return p;
}

std::vector<Plane> parse_planes(const json& planes, const std::string& where) {
  if (!planes.is_array()) throw RequestError(400, where + " must be an array of {\"normal\":[x,y,z],\"offset\":d}");
  if (planes.size() > kMaxPlanes)
    throw RequestError(400, where + ": " + std::to_string(planes.size()) + " planes, at most " +
                                std::to_string(kMaxPlanes) + " are taken");
  std::vector<Plane> out;
  for (std::size_t i = 0; i < planes.size(); ++i) {
    const std::string at = where + "[" + std::to_string(i) + "]";
    const json& p = planes[i];
    if (!p.is_object() || !p.contains("normal") || !p.contains("offset"))
      throw RequestError(400, at + " must be {\"normal\":[x,y,z],\"offset\":d}");
    const json& n = p["normal"];
    if (!n.is_array() || n.size() != 3) throw RequestError(400, at + ".normal must be three numbers [x,y,z]");
    for (const auto& c : n)
      if (!c.is_number()) throw RequestError(400, at + ".normal must be three finite numbers");
    if (!p["offset"].is_number()) throw RequestError(400, at + ".offset must be a number (mm)");
    out.push_back(canonical_plane({n[0].get<double>(), n[1].get<double>(), n[2].get<double>()},
                                  p["offset"].get<double>(), at));
  }
  return out;
}

json planes_json(const std::vector<Plane>& planes) {
  json out = json::array();
  for (const Plane& p : planes) out.push_back({{"normal", vec(p.normal)}, {"offset", p.offset}});
  return out;
}

PlanRequest parse_plan_request(const json& body, const PlanRequest& defaults) {
  PlanRequest r = defaults;
  if (body.contains("revision")) {
    const json& v = body["revision"];
    if (v.is_number_integer()) r.revision = v.get<long long>();
    else if (v.is_number_float() && std::isfinite(v.get<double>()) && std::floor(v.get<double>()) == v.get<double>() &&
             std::fabs(v.get<double>()) < 9e15)
      r.revision = static_cast<long long>(v.get<double>());
    else throw RequestError(400, "revision must be a whole number");
  }
  if (!body.contains("planes")) throw RequestError(400, "planes is missing: [{\"normal\":[x,y,z],\"offset\":d}, ...]");
  r.planes = parse_planes(body["planes"], "planes");
  if (r.planes.empty()) throw RequestError(400, "planes is empty: a design needs at least one plane");
  r.first_plane = -1;
  if (body.contains("first_plane") && !body["first_plane"].is_null()) {
    const json& f = body["first_plane"];
    if (!f.is_number_integer() || f.get<long long>() < -1 || f.get<long long>() >= static_cast<long long>(r.planes.size()))
      throw RequestError(400, "first_plane must be -1 (none) or the index of one of the " +
                                  std::to_string(r.planes.size()) + " planes");
    r.first_plane = static_cast<int>(f.get<long long>());
  }
  r.thickness_mm = option(body, "thickness_mm", defaults.thickness_mm, 0, 100, true, "above 0 and at most 100 mm");
  r.clearance_mm = option(body, "clearance_mm", defaults.clearance_mm, -r.thickness_mm, r.thickness_mm, true,
                          "between -thickness_mm (excluded) and thickness_mm");
  r.min_connection_mm =
      option(body, "min_connection_mm", defaults.min_connection_mm, 0, 1000, false, "0 (2 x thickness) to 1000 mm");
  return r;
}

json plan_json(const PlanRequest& request, const SessionPlan& plan) {
  const Design& d = plan.result.design;
  json pieces = json::array();
  for (std::size_t i = 0; i < d.pieces.size(); ++i) {
    const Piece& p = d.pieces[i];
    json slits = json::array();
    json pivot_point = nullptr;
    for (const Slit& s : p.slits) {
      slits.push_back({{"partner", s.partner}, {"mouth", vec(s.mouth)}, {"end", vec(s.end)}, {"width_mm", s.width_mm}});
      // Where the piece meets its pivot: the end of its slit towards it (where the two slits meet).
      if (p.pivot && s.partner == *p.pivot && pivot_point.is_null()) pivot_point = vec(p.frame.to_3d(s.end));
    }
    pieces.push_back({
        {"id", p.id},
        {"step", p.step},
        {"pivot", p.pivot ? json(*p.pivot) : json(nullptr)},
        {"plane", i < plan.piece_plane.size() ? plan.piece_plane[i] : -1},
        {"frame", frame_json(p.frame)},
        {"outline", ring_json(p.outline)},
        {"holes", rings_json(p.holes)},
        {"slits", slits},
        {"direction", p.direction ? vec(*p.direction) : json(nullptr)},
        {"pivot_point", pivot_point},
        {"area_mm2", p.area_mm2},
        {"candidate_area_mm2", p.candidate_area_mm2},
        {"clipped", i < plan.clipped.size() ? region_json(plan.clipped[i]) : json::array()},
    });
  }
  json planes = json::array();
  for (std::size_t i = 0; i < plan.planes.size(); ++i) {
    const PlaneReport& r = plan.planes[i];
    planes.push_back({{"index", i},
                      {"twin_of", r.twin_of},
                      {"candidates", r.candidates},
                      {"pieces", r.pieces},
                      {"candidate_area_mm2", r.candidate_area_mm2},
                      {"kept_area_mm2", r.kept_area_mm2}});
  }
  json unplaced = json::array();
  for (const UnplacedCandidate& u : plan.unplaced)
    unplaced.push_back(
        {{"plane", u.plane}, {"frame", frame_json(u.frame)}, {"regions", region_json(u.region)}, {"area_mm2", u.area_mm2}});
  return {
      {"revision", request.revision},
      {"seconds", plan.seconds},
      {"reused_steps", plan.reused_steps},
      {"total_steps", plan.total_steps},
      {"totals",
       {{"pieces", d.pieces.size()},
        {"inserted_area_mm2", d.inserted_area_mm2},
        {"candidate_area_mm2", d.candidate_area_mm2},
        {"percent", plan.result.inserted_area_percent()}}},
      {"planes", planes},
      {"pieces", pieces},
      {"unplaced", unplaced},
      {"thickness_mm", d.thickness_mm},
  };
}

json explanation_json(int plane, const Explanation& e) {
  json pieces = json::array();
  for (const auto& c : e.pieces)
    pieces.push_back({{"id", c.piece_id}, {"clipped_mm2", c.clipped_mm2}, {"blocked_by", c.blocked_by}});
  json refused = json::array();
  for (const auto& r : e.refused)
    refused.push_back({{"area_mm2", r.area_mm2}, {"reason", refusal_name(r.reason)}, {"why", r.why}});
  return {{"plane", plane}, {"pieces", pieces}, {"refused", refused}};
}

std::string number_text(double x) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, r.ptr);
}

}  // namespace crdbrd::editor
