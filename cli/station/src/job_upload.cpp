// A finished job folder sent to the station: read and checked. The upload is never parsed whole
// or written back out: a scan bounds its nesting and finds the spans of its two members, and
// each span is read as the file it was (a deep or huge JSON costs no stack and no copy).
#include "job_upload.hpp"

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <string_view>

#include "crdbrd/layout/job.hpp"
#include "crdbrd/planner/error.hpp"

namespace crdbrd::station {

namespace {

constexpr int kMaxDepth = 32;  // layout.json and design.json nest 7 deep

/// The members of a JSON object, as spans of `text`; Error(bad_format) naming `name` when the
/// text is not one object, nests deeper than kMaxDepth, or has a member twice.
std::map<std::string, std::string_view> object_members(std::string_view text, const std::string& name) {
  const auto bad = [&](const std::string& what) {
    return Error(ExitCode::bad_format, name + ": " + what + "; a finished job is {\"layout\": layout.json, \"design\": design.json}");
  };
  std::size_t i = 0;
  const auto skip_space = [&] {
    while (i < text.size() && (text[i] == ' ' || text[i] == '\n' || text[i] == '\r' || text[i] == '\t')) ++i;
  };
  // From an opening quote to after its closing one.
  const auto skip_string = [&] {
    for (++i; i < text.size(); ++i) {
      if (text[i] == '\\') ++i;
      else if (text[i] == '"') return ++i, true;
    }
    return false;
  };
  // One value, whatever it holds, to its end, its depth counted without recursion. What is
  // inside is checked when the span is read as JSON.
  const auto skip_value = [&] {
    if (i >= text.size()) return false;
    if (text[i] == '"') return skip_string();
    if (text[i] != '{' && text[i] != '[') {  // a number, true, false, null
      while (i < text.size() && text[i] != ',' && text[i] != '}' && text[i] != ' ' && text[i] != '\n' &&
             text[i] != '\r' && text[i] != '\t')
        ++i;
      return true;
    }
    int depth = 0;
    while (i < text.size()) {
      const char c = text[i];
      if (c == '"') {
        if (!skip_string()) return false;
        continue;
      }
      if (c == '{' || c == '[') {
        if (++depth >= kMaxDepth) throw bad("it nests deeper than " + std::to_string(kMaxDepth) + " levels");
      } else if (c == '}' || c == ']') {
        if (--depth == 0) return ++i, true;
      }
      ++i;
    }
    return false;
  };
  std::map<std::string, std::string_view> out;
  skip_space();
  if (i >= text.size() || text[i] != '{') throw bad("not a JSON object");
  ++i;
  skip_space();
  if (i < text.size() && text[i] == '}') return out;
  for (;;) {
    skip_space();
    if (i >= text.size() || text[i] != '"') throw bad("not valid JSON");
    const std::size_t k0 = i + 1;
    if (!skip_string()) throw bad("not valid JSON");
    const std::string key(text.substr(k0, i - 1 - k0));
    skip_space();
    if (i >= text.size() || text[i] != ':') throw bad("not valid JSON");
    ++i;
    skip_space();
    const std::size_t v0 = i;
    if (!skip_value()) throw bad("not valid JSON");
    if (out.count(key)) throw bad("\"" + key.substr(0, 40) + "\" is given twice");
    out[key] = text.substr(v0, i - v0);
    skip_space();
    if (i < text.size() && text[i] == ',') {
      ++i;
      continue;
    }
    if (i < text.size() && text[i] == '}') break;
    throw bad("not valid JSON");
  }
  ++i;
  skip_space();
  if (i != text.size()) throw bad("text after the JSON object");
  return out;
}

/// Every path lies on its sheet (within 0.01 mm); Error(bad_format) naming the first that does not.
void check_paths_on_sheets(const layout::Layout& lay, const std::string& name) {
  constexpr double tol = 0.01;
  for (std::size_t s = 0; s < lay.sheets.size(); ++s) {
    const layout::Sheet& sheet = lay.sheets[s];
    for (const layout::SheetPath& p : sheet.paths)
      for (const Vec2& q : p.line.points)
        if (!std::isfinite(q.x) || !std::isfinite(q.y) || q.x < -tol || q.y < -tol || q.x > sheet.width_mm + tol ||
            q.y > sheet.height_mm + tol) {
          std::ostringstream m;
          m << name << ": sheet " << s + 1 << ": a path of piece " << p.piece_id << " reaches (" << q.x << ", " << q.y
            << ") mm, outside the sheet's " << sheet.width_mm << " x " << sheet.height_mm
            << " mm; the job folder is damaged or was edited: lay it out again (crdbrd layout design.json)";
          throw Error(ExitCode::bad_format, m.str());
        }
  }
}

}  // namespace

JobUpload read_job_upload(const std::string& path, const std::string& name) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  const auto members = object_members(text, name);
  for (const auto& [k, v] : members)
    if (k != "layout" && k != "design")
      throw Error(ExitCode::bad_format, name + ": unknown member \"" + k.substr(0, 40) +
                                            "\"; a finished job is {\"layout\": layout.json, \"design\": design.json}");
  if (!members.count("layout") || !members.count("design"))
    throw Error(ExitCode::bad_format, name + ": a finished job needs both \"layout\" (layout.json) and \"design\" (design.json)");
  JobUpload up;
  up.layout_json = std::string(members.at("layout"));
  up.layout = layout::layout_from_json(up.layout_json, name + " (layout)");
  check_paths_on_sheets(up.layout, name + " (layout)");
  up.design = design_from_json(std::string(members.at("design")), name + " (design)");
  return up;
}

}  // namespace crdbrd::station
