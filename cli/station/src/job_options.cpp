// Submission options: the CLI's long option names, checked and turned into library options.
#include "job_options.hpp"

#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "crdbrd/layout/sheet.hpp"
#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/sampling.hpp"
#include "crdbrd/station/station.hpp"

namespace crdbrd::station {

using nlohmann::json;

const std::vector<JobOptionName>& job_option_names() {
  static const std::vector<JobOptionName> names = {
      {"size"},         {"scale"},          {"grid"},      {"planes"},          {"thickness"}, {"clearance"},
      {"min-connection"}, {"gather"},       {"beam"},      {"clip"},            {"no-refill", true},
      {"sheet"},        {"margin"},         {"spacing"},   {"rotations"},       {"grain-lock", true},
      {"no-holes", true}, {"kerf"},         {"flare"},     {"no-labels", true}, {"label-height"},
      {"fit-test", true}, {"nest-time"},    {"seed"}};
  return names;
}

namespace {

bool truthy(const std::string& key, const std::string& v) {
  if (v.empty() || v == "1" || v == "true" || v == "yes" || v == "on") return true;
  if (v == "0" || v == "false" || v == "no" || v == "off") return false;
  throw Error(ExitCode::usage, "option " + key + ": must be true or false, got " + v);
}

double number(const std::string& key, const std::string& v, double min, bool min_exclusive) {
  double x = NAN;
  std::size_t used = 0;
  try {
    x = std::stod(v, &used);
  } catch (...) {
    used = 0;
  }
  if (used != v.size() || !std::isfinite(x) || x < min || (min_exclusive && x == min))
    throw Error(ExitCode::usage, "option " + key + ": must be a number " + (min_exclusive ? "above " : "of at least ") +
                                     std::to_string(static_cast<int>(min)) + ", got " + v);
  return x;
}

const std::set<std::string>& known_options() {
  static const std::set<std::string> k = [] {
    std::set<std::string> out;
    for (const auto& o : job_option_names()) out.insert(o.name);
    return out;
  }();
  return k;
}

}  // namespace

/// The options as the libraries take them; Error(usage) naming the option when one is wrong.
JobSettings settings_of(const std::map<std::string, std::string>& o) {
  JobSettings s;
  s.mesh.size_mm = 200;
  auto get = [&](const char* k) -> const std::string* {
    const auto it = o.find(k);
    return it == o.end() ? nullptr : &it->second;
  };
  for (const auto& [k, v] : o)
    if (!known_options().count(k)) {
      std::string list;
      for (const auto& n : known_options()) list += (list.empty() ? "" : ", ") + n;
      throw Error(ExitCode::usage, "unknown option " + k + " (known: name, machine, " + list + ")");
    }
  if (auto v = get("size")) s.mesh.size_mm = number("size", *v, 0, true);
  if (auto v = get("scale")) {
    if (get("size")) throw Error(ExitCode::usage, "give size or scale, not both");
    s.mesh.scale = number("scale", *v, 0, true);
    s.mesh.size_mm = 0;
  }
  PlanOptions& p = s.plan;
  if (auto v = get("planes")) {
    if (get("grid")) throw Error(ExitCode::usage, "give grid or planes, not both");
    const PlaneSpec spec = parse_plane_spec(*v);
    p.grid = spec.grid;
    p.quality_planes = spec.quality;
  }
  if (auto v = get("grid")) p.grid = parse_grid_spec(*v);
  if (auto v = get("thickness")) p.thickness_mm = number("thickness", *v, 0, true);
  if (auto v = get("clearance")) p.clearance_mm = number("clearance", *v, -1e9, false);
  if (auto v = get("min-connection")) p.min_connection_mm = number("min-connection", *v, 0, false);
  if (auto v = get("gather")) p.gather_mm = number("gather", *v, 0, false);
  if (auto v = get("beam")) {
    const double b = number("beam", *v, 1, false);
    if (b > 64 || b != std::floor(b)) throw Error(ExitCode::usage, "option beam: must be a whole number 1 to 64, got " + *v);
    p.beam = static_cast<int>(b);
  }
  if (auto v = get("clip")) {
    if (*v != "exact" && *v != "half-space")
      throw Error(ExitCode::usage, "option clip: must be exact or half-space, got " + *v);
    p.clip = *v == "exact" ? ClipMode::exact : ClipMode::half_space;
  }
  if (auto v = get("no-refill")) p.refill = !truthy("no-refill", *v);

  layout::LayoutOptions& l = s.layout;
  if (auto v = get("sheet")) l.sheet = layout::parse_sheet_size(*v);
  if (auto v = get("margin")) l.margin_mm = number("margin", *v, 0, false);
  if (auto v = get("spacing")) l.spacing_mm = number("spacing", *v, 0, false);
  const bool grain = get("grain-lock") && truthy("grain-lock", *get("grain-lock"));
  l.rotations_deg = layout::parse_rotations(get("rotations") ? *get("rotations") : "4", grain);
  if (auto v = get("no-holes")) l.nest_in_holes = !truthy("no-holes", *v);
  if (auto v = get("kerf")) l.tile.kerf_mm = number("kerf", *v, 0, false);
  if (auto v = get("flare")) l.tile.flare_mm = number("flare", *v, 0, false);
  if (auto v = get("no-labels")) l.tile.labels = !truthy("no-labels", *v);
  if (auto v = get("label-height")) {
    l.tile.label_height_mm = number("label-height", *v, 0, true);
    l.tile.min_label_height_mm = std::min(l.tile.min_label_height_mm, l.tile.label_height_mm);
  }
  if (auto v = get("fit-test")) l.fit_test = truthy("fit-test", *v);
  if (auto v = get("nest-time")) l.time_limit_s = number("nest-time", *v, 0, true);
  if (auto v = get("seed")) {
    const double x = number("seed", *v, 0, false);
    if (x != std::floor(x) || x > 4e9) throw Error(ExitCode::usage, "option seed: must be a whole number, got " + *v);
    l.seed = static_cast<unsigned>(x);
  }
  return s;
}

std::map<std::string, std::string> options_of(const std::string& options_json) {
  std::map<std::string, std::string> out;
  const json j = json::parse(options_json);
  for (const auto& [k, v] : j.items()) out[k] = v.get<std::string>();
  return out;
}

}  // namespace crdbrd::station
