#include "crdbrd/layout/sheet.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <set>
#include <sstream>

#include "crdbrd/layout/remnant.hpp"
#include "crdbrd/planner/error.hpp"

namespace crdbrd::layout {

namespace {

constexpr double kInch_mm = 25.4;

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t");
  return s.substr(b, e - b + 1);
}

/// Parses a whole string as a finite double (locale-independent); false if it is not one.
bool parse_number(const std::string& s, double& out) {
  const std::string t = trim(s);
  if (t.empty()) return false;
  const char* end = t.data() + t.size();
  auto [ptr, ec] = std::from_chars(t.data(), end, out);
  return ec == std::errc() && ptr == end && std::isfinite(out);
}

std::string preset_list() {
  std::string out;
  for (const auto& p : sheet_presets()) out += (out.empty() ? "" : ", ") + p.name;
  return out;
}

}  // namespace

const std::vector<SheetSize>& sheet_presets() {
  // Landscape (width >= height): laser beds and cutter mats are loaded that way. Give "HxW" for
  // the other orientation.
  static const std::vector<SheetSize> presets = {
      {"A5", 210, 148},          {"A4", 297, 210},          {"A3", 420, 297},
      {"A2", 594, 420},          {"A1", 841, 594},          {"A0", 1189, 841},
      {"Letter", 279.4, 215.9},  {"Legal", 355.6, 215.9},   {"Tabloid", 431.8, 279.4},
      {"12x12in", 304.8, 304.8}, {"12x24in", 609.6, 304.8}, {"24x18in", 609.6, 457.2},
      {"300x200", 300, 200},     {"400x400", 400, 400},     {"600x400", 600, 400},
      {"900x600", 900, 600},     {"1000x600", 1000, 600},   {"1300x900", 1300, 900},
  };
  return presets;
}

namespace {

/// parse_sheet_size, its errors starting with `what` ("--sheet 600xabc").
SheetSize parse_size(const std::string& text, const std::string& what) {
  const std::string key = lower(trim(text));
  for (const auto& p : sheet_presets())
    if (lower(p.name) == key) return p;
  auto bad = [&](const std::string& why) {
    return Error(ExitCode::usage, what + ": " + why +
                                      "; give WxH in millimetres (e.g. 600x400, or 12x24in in inches) "
                                      "or a preset: " + preset_list());
  };
  std::string body = key;
  double unit = 1.0;
  if (body.size() > 2 && body.ends_with("in")) {
    unit = kInch_mm;
    body.resize(body.size() - 2);
  } else if (body.size() > 2 && body.ends_with("mm")) {
    body.resize(body.size() - 2);
  }
  const auto x = body.find('x');
  if (x == std::string::npos) throw bad("not a size and not a known preset");
  double w = 0, h = 0;
  if (!parse_number(body.substr(0, x), w) || !parse_number(body.substr(x + 1), h))
    throw bad("width and height must be numbers");
  if (w <= 0 || h <= 0) throw bad("width and height must be positive");
  if (w * unit < 10 || h * unit < 10) throw bad("a sheet must be at least 10 x 10 mm");
  if (w * unit > 10000 || h * unit > 10000) throw bad("a sheet side over 10 m is surely a typo");
  return SheetSize{trim(text), w * unit, h * unit};
}

bool is_remnant_file(const std::string& entry) {
  const std::string l = lower(entry);
  return l.size() > 4 && (l.ends_with(".svg") || l.ends_with(".dxf"));
}

}  // namespace

SheetSize parse_sheet_size(const std::string& text) { return parse_size(text, "--sheet " + text); }

std::vector<NestBin> parse_stock(const std::string& text) {
  constexpr int kMaxCount = 10000;
  const std::string how = "; give sizes with an optional count, comma-separated (e.g. 600x400*2,A4*10; no "
                          "count: as many as needed), or the SVG or DXF file of a remnant";
  if (trim(text).empty()) throw Error(ExitCode::usage, "--sheets: no stock given" + how);
  std::vector<NestBin> stock;
  std::size_t begin = 0;
  for (int n = 1;; ++n) {
    const std::size_t comma = text.find(',', begin);
    const std::string entry = trim(text.substr(begin, comma == std::string::npos ? std::string::npos : comma - begin));
    const std::string where = "--sheets " + text + ": entry " + std::to_string(n);
    if (entry.empty()) throw Error(ExitCode::usage, where + " is empty" + how);
    const std::size_t star = entry.rfind('*');
    const std::string size = trim(entry.substr(0, star));
    if (is_remnant_file(entry) || (star != std::string::npos && is_remnant_file(size))) {
      if (star != std::string::npos && !is_remnant_file(entry))
        throw Error(ExitCode::usage, where + " '" + entry + "': a remnant file is one sheet; drop the *" +
                                         trim(entry.substr(star + 1)) + " (list the file again for a copy)");
      stock.push_back(read_remnant(entry));
      stock.back().count = 1;
    } else {
      if (size.empty()) throw Error(ExitCode::usage, where + " '" + entry + "' has a count but no size" + how);
      const SheetSize s = parse_size(size, where + " '" + entry + "'");
      int count = NestBin::kUnlimited;
      if (star != std::string::npos) {
        const std::string c = trim(entry.substr(star + 1));
        double v = 0;
        if (!parse_number(c, v) || v != std::floor(v) || v < 1 || v > kMaxCount)
          throw Error(ExitCode::usage, where + " '" + entry + "': the count '" + c + "' is not a whole number from 1 to " +
                                           std::to_string(kMaxCount) + "; write SIZE*COUNT, e.g. A4*10, or leave "
                                           "the count out for as many as needed");
        count = static_cast<int>(v);
      }
      NestBin bin;
      bin.width_mm = s.width_mm;
      bin.height_mm = s.height_mm;
      bin.count = count;
      bin.name = s.name;
      stock.push_back(std::move(bin));
    }
    if (comma == std::string::npos) break;
    begin = comma + 1;
  }
  return stock;
}

std::vector<double> parse_rotations(const std::string& text, bool grain_lock) {
  const std::string t = lower(trim(text));
  auto bad = [&](const std::string& why) {
    return Error(ExitCode::usage, "--rotations " + text + ": " + why +
                                      "; give a step count N (N rotations 360/N apart, e.g. 4), a list of "
                                      "angles in degrees with commas (e.g. 0,90 or 45,), or 'free'");
  };
  std::vector<double> angles;
  if (t == "free") {
    for (int k = 0; k < 36; ++k) angles.push_back(10.0 * k);  // "free" = every 10 degrees
  } else if (t.find(',') == std::string::npos) {
    double n = 0;
    if (!parse_number(t, n) || n != std::floor(n)) throw bad("not a whole step count");
    if (n < 1 || n > 360) throw bad("the step count must be 1 to 360");
    const int steps = static_cast<int>(n);
    for (int k = 0; k < steps; ++k) angles.push_back(360.0 * k / steps);
  } else {
    std::stringstream ss(t);
    std::string item;
    while (std::getline(ss, item, ',')) {
      if (trim(item).empty()) continue;
      double a = 0;
      if (!parse_number(item, a)) throw bad("'" + trim(item) + "' is not an angle");
      a = std::fmod(a, 360.0);
      if (a < 0) a += 360.0;
      angles.push_back(a);
    }
    if (angles.empty()) throw bad("no angle given");
  }
  std::sort(angles.begin(), angles.end());
  angles.erase(std::unique(angles.begin(), angles.end(),
                           [](double a, double b) { return std::abs(a - b) < 1e-9; }),
               angles.end());
  if (grain_lock) {
    // The grain keeps its direction under 0 and 180 degrees only: a step count becomes {0, 180}
    // (or {0} for 1), a list keeps its 0 and 180.
    const bool is_list = t.find(',') != std::string::npos;
    std::vector<double> kept;
    if (!is_list) {
      kept = angles.size() == 1 ? std::vector<double>{0} : std::vector<double>{0, 180};
    } else {
      for (double a : angles)
        if (std::abs(a) < 1e-9 || std::abs(a - 180) < 1e-9) kept.push_back(a);
      if (kept.empty()) throw bad("with --grain-lock only 0 and 180 keep the grain; the list has neither");
    }
    angles = kept;
  }
  return angles;
}

}  // namespace crdbrd::layout
