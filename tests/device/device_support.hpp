#pragma once
// Test helpers of the device tests, written apart from the device library: the real job folder,
// the layout's paths read straight from layout.json, a G-code and an HPGL reader of their own,
// and a two-way match of tool-down segments against the layout's paths.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "crdbrd/layout/layout.hpp"
#include "crdbrd/planner/error.hpp"
#include "readers.hpp"

namespace device_test {

namespace fs = std::filesystem;

/// The crdbrd::Error `f` throws, or a test failure.
template <class F>
crdbrd::Error thrown(F&& f) {
  try {
    f();
  } catch (const crdbrd::Error& e) {
    return e;
  }
  ADD_FAILURE() << "no crdbrd::Error thrown";
  return crdbrd::Error(crdbrd::ExitCode::ok, "");
}

inline bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

/// A closed axis-aligned rectangle path of a sheet (sheet mm).
inline crdbrd::layout::SheetPath square(crdbrd::layout::Operation op, int piece, double x0, double y0, double x1,
                                        double y1) {
  return {op, piece, {{{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}}, true}};
}

struct P {
  double x = 0, y = 0;
};
inline double dist(P a, P b) { return std::hypot(a.x - b.x, a.y - b.y); }

/// A tool-down segment; `op` is the operation name (or a power/pen tag, as the test wants).
struct Seg {
  P a, b;
  std::string op;
  double power = 0;
};

inline double dist_to_seg(P p, const Seg& s) {
  const double dx = s.b.x - s.a.x, dy = s.b.y - s.a.y, l2 = dx * dx + dy * dy;
  double t = l2 > 0 ? ((p.x - s.a.x) * dx + (p.y - s.a.y) * dy) / l2 : 0;
  t = std::clamp(t, 0.0, 1.0);
  return dist(p, {s.a.x + t * dx, s.a.y + t * dy});
}

/// The real job: the elephant planned at grid 4 and laid out on one 600 x 400 sheet by the
/// crdbrd program (the CTest fixture device_make_job makes it; by hand it is made here).
inline fs::path real_job() {
  const fs::path job = CRDBRD_TEST_JOB;
  if (!fs::exists(job / "layout.json")) {
    const char* bin = std::getenv("CRDBRD_BIN");
    const std::string b = bin && *bin ? bin : CRDBRD_BIN_DEFAULT;
    const char* data = std::getenv("CRDBRD_TEST_DATA");
    const std::string d = data && *data ? data : CRDBRD_TEST_DATA_DEFAULT;
    layout_test::run(layout_test::quote(b) + " make " + layout_test::quote(d + "/elephant.off") +
                     " --grid 4 --sheet 600x400 --nest-time 60 --nest-evaluations 2000 -q -o " + layout_test::quote(job.string()));
  }
  return job;
}

/// A scratch copy of the real job (tests write programs into it).
inline fs::path job_copy(const std::string& name) {
  const fs::path dst = fs::temp_directory_path() / ("crdbrd_device_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dst);
  fs::create_directories(dst);
  for (const auto& e : fs::directory_iterator(real_job())) fs::copy(e.path(), dst / e.path().filename());
  return dst;
}

/// Every segment of the layout's paths of one sheet, straight from layout.json.
inline std::vector<Seg> layout_segments(const fs::path& job, int sheet = 1) {
  const auto j = nlohmann::json::parse(layout_test::read_file(job / "layout.json"));
  std::vector<Seg> out;
  const auto& paths = j.at("sheets").at(sheet - 1).at("paths");
  for (const auto& [op, list] : paths.items())
    for (const auto& path : list) {
      std::vector<P> pts;
      for (const auto& q : path.at("points")) pts.push_back({q.at(0).get<double>(), q.at(1).get<double>()});
      if (path.at("closed").get<bool>()) pts.push_back(pts.front());
      for (std::size_t k = 1; k < pts.size(); ++k) out.push_back({pts[k - 1], pts[k], op, 0});
    }
  return out;
}

/// The farthest any point of `a` (sampled every `step` mm) is from the segments of `b` with the
/// same op. Spatial grid of 5 mm cells.
inline double one_way_deviation(const std::vector<Seg>& a, const std::vector<Seg>& b, double step = 0.5) {
  const double cell = 5;
  std::map<std::pair<long, long>, std::vector<std::size_t>> grid;
  auto key = [&](double x, double y) { return std::make_pair(std::lround(std::floor(x / cell)), std::lround(std::floor(y / cell))); };
  for (std::size_t i = 0; i < b.size(); ++i) {
    const auto k0 = key(std::min(b[i].a.x, b[i].b.x), std::min(b[i].a.y, b[i].b.y));
    const auto k1 = key(std::max(b[i].a.x, b[i].b.x), std::max(b[i].a.y, b[i].b.y));
    for (long x = k0.first; x <= k1.first; ++x)
      for (long y = k0.second; y <= k1.second; ++y) grid[{x, y}].push_back(i);
  }
  double worst = 0;
  for (const Seg& s : a) {
    const double l = dist(s.a, s.b);
    const int n = std::max(1, static_cast<int>(std::ceil(l / step)));
    for (int k = 0; k <= n; ++k) {
      const P p{s.a.x + (s.b.x - s.a.x) * k / n, s.a.y + (s.b.y - s.a.y) * k / n};
      double best = 1e9;
      const auto c = key(p.x, p.y);
      for (long x = c.first - 1; x <= c.first + 1; ++x)
        for (long y = c.second - 1; y <= c.second + 1; ++y) {
          auto it = grid.find({x, y});
          if (it == grid.end()) continue;
          for (std::size_t i : it->second)
            if (b[i].op == s.op) best = std::min(best, dist_to_seg(p, b[i]));
        }
      worst = std::max(worst, best);
    }
  }
  return worst;
}

/// Both ways: every cut lies on a layout path and every layout path is cut.
inline double deviation(const std::vector<Seg>& a, const std::vector<Seg>& b) {
  return std::max(one_way_deviation(a, b), one_way_deviation(b, a));
}

inline double total_length(const std::vector<Seg>& s, const std::string& op = "") {
  double l = 0;
  for (const Seg& g : s)
    if (op.empty() || g.op == op) l += dist(g.a, g.b);
  return l;
}

// ------------------------------------------------------------------------------------------------
// A G-code reader of the tests' own (GRBL 1.1 laser mode semantics, the subset a laser job uses).

struct GcodeRun {
  std::vector<Seg> burns;   ///< beam-on moves; op = "" (power in `power`, S units)
  std::vector<Seg> travel;  ///< G0 moves
  int m4 = 0, m3 = 0, m5 = 0, m8 = 0, m9 = 0;
  bool g21 = false, g90 = false;
  std::vector<std::string> problems;  ///< anything GRBL would reject or a laser job should not do
  std::size_t longest_line = 0;
};

inline GcodeRun read_gcode(const std::string& text, double max_s) {
  GcodeRun r;
  std::istringstream in(text);
  std::string raw;
  int motion = -1;
  double x = 0, y = 0, s = 0, f = 0;
  bool spindle_on = false;
  int lineno = 0;
  while (std::getline(in, raw)) {
    ++lineno;
    r.longest_line = std::max(r.longest_line, raw.size() + 1);  // with the newline
    for (unsigned char c : raw)
      if (c >= 0x80 || c == '?' || c == '!' || c == '~')
        r.problems.push_back("line " + std::to_string(lineno) + ": real-time or non-ASCII byte");
    std::string l;
    bool paren = false;
    for (char c : raw) {
      if (c == ';' && !paren) break;
      if (c == '(') paren = true;
      else if (c == ')') paren = false;
      else if (!paren && c != ' ') l += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    }
    double nx = x, ny = y;
    bool moved = false;
    for (std::size_t i = 0; i < l.size();) {
      const char w = l[i++];
      std::size_t j = i;
      while (j < l.size() && (std::isdigit(static_cast<unsigned char>(l[j])) || l[j] == '.' || l[j] == '-')) ++j;
      const double v = std::stod(l.substr(i, j - i));
      i = j;
      switch (w) {
        case 'G':
          if (v == 0 || v == 1) motion = static_cast<int>(v);
          else if (v == 21) r.g21 = true;
          else if (v == 90) r.g90 = true;
          else if (v != 94) r.problems.push_back("line " + std::to_string(lineno) + ": G" + std::to_string(v));
          break;
        case 'M':
          if (v == 3) ++r.m3, spindle_on = true;
          else if (v == 4) ++r.m4, spindle_on = true;
          else if (v == 5) ++r.m5, spindle_on = false;
          else if (v == 8) ++r.m8;
          else if (v == 9) ++r.m9;
          break;
        case 'X': nx = v, moved = true; break;
        case 'Y': ny = v, moved = true; break;
        case 'S':
          s = v;
          if (s > max_s) r.problems.push_back("line " + std::to_string(lineno) + ": S above $30");
          break;
        case 'F': f = v; break;
        default: r.problems.push_back("line " + std::to_string(lineno) + ": word " + std::string(1, w));
      }
    }
    if (!moved) continue;
    if (motion == 1 && f <= 0) r.problems.push_back("line " + std::to_string(lineno) + ": G1 without feed");
    const Seg seg{{x, y}, {nx, ny}, "", s};
    if (motion == 1 && spindle_on && s > 0) r.burns.push_back(seg);
    else r.travel.push_back(seg);
    x = nx, y = ny;
  }
  return r;
}

// ------------------------------------------------------------------------------------------------
// An HPGL reader of the tests' own: PU/PD/PA/PR with coordinate lists, SP, in plotter units.

struct HpglRun {
  std::vector<Seg> down;  ///< pen-down moves (plotter units); op = "pen N"
  std::vector<std::string> commands;
};

inline HpglRun read_hpgl(const std::string& text) {
  HpglRun r;
  double x = 0, y = 0;
  bool pen_down = false, relative = false;
  int pen = 0;
  std::string cmd;
  auto run = [&](const std::string& c) {
    if (c.size() < 2) return;
    const std::string name = c.substr(0, 2);
    r.commands.push_back(name);
    std::vector<double> args;
    std::string num;
    for (std::size_t i = 2; i <= c.size(); ++i) {
      if (i == c.size() || c[i] == ',' || c[i] == ' ') {
        if (!num.empty()) args.push_back(std::stod(num));
        num.clear();
      } else {
        num += c[i];
      }
    }
    if (name == "SP") pen = args.empty() ? 0 : static_cast<int>(args[0]);
    if (name == "PA") relative = false;
    if (name == "PR") relative = true;
    if (name == "PU" || name == "PD" || name == "PA" || name == "PR") {
      if (name == "PU") pen_down = false;
      if (name == "PD") pen_down = true;
      for (std::size_t i = 0; i + 1 < args.size(); i += 2) {
        const double nx = relative ? x + args[i] : args[i], ny = relative ? y + args[i + 1] : args[i + 1];
        if (pen_down) r.down.push_back({{x, y}, {nx, ny}, "pen " + std::to_string(pen), 0});
        x = nx, y = ny;
      }
    }
  };
  for (char c : text) {
    if (c == ';' || c == '\n') {
      run(cmd);
      cmd.clear();
    } else if (c != '\r') {
      cmd += c;
    }
  }
  run(cmd);
  return r;
}

}  // namespace device_test
