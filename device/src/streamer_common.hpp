#pragma once
// Private to crdbrd::device: what the GRBL and HPGL streamers share — the program's lines, the
// path each line runs (for matching a reported position to a line), and the time estimate per
// line (for percent and ETA).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "crdbrd/device/program.hpp"
#include "crdbrd/device/stream.hpp"
#include "crdbrd/device/writer.hpp"

namespace crdbrd::device::detail {

using Clock = std::chrono::steady_clock;

/// The program's lines, without their '\n' (a '\r' before it is dropped too).
inline std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> out;
  std::size_t at = 0;
  while (at < text.size()) {
    std::size_t nl = text.find('\n', at);
    if (nl == std::string::npos) nl = text.size();
    std::string l = text.substr(at, nl - at);
    if (!l.empty() && l.back() == '\r') l.pop_back();
    out.push_back(std::move(l));
    at = nl + 1;
  }
  return out;
}

inline double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

/// Per program line: the moves it runs and their estimated time.
class LineMap {
 public:
  /// `start_mm`: where the machine is before the program's first move.
  LineMap(const MachineProgram& program, const ProgramText& text, std::size_t lines, Vec2 start_mm)
      : program_(program), start_(start_mm) {
    first_.assign(lines, -1);
    last_.assign(lines, -1);
    int prev = -1;
    for (std::size_t i = 0; i < lines; ++i) {
      const int m = i < text.line_move.size() ? text.line_move[i] : -1;
      if (m >= 0 && m < static_cast<int>(program.moves.size()) && m > prev) {
        first_[i] = prev + 1;
        last_[i] = m;
        prev = m;
      }
    }
    // Estimated seconds per move: length at the move's speed, scaled to the program's estimate.
    move_s_.resize(program.moves.size());
    double sum = 0;
    for (std::size_t k = 0; k < program.moves.size(); ++k) {
      const Move& mv = program.moves[k];
      const double speed = mv.cut ? program.profile.op(mv.operation).speed_mm_min : program.profile.travel_speed_mm_min;
      const double len = length(from(static_cast<int>(k)), mv.to);
      move_s_[k] = speed > 0 ? len / speed * 60 : 0;
      sum += move_s_[k];
    }
    const double scale = program.estimated_s > 0 && sum > 0 ? program.estimated_s / sum : 1;
    for (double& s : move_s_) s *= scale;
    before_.assign(program.moves.size() + 1, 0);
    for (std::size_t k = 0; k < move_s_.size(); ++k) before_[k + 1] = before_[k] + move_s_[k];
  }

  /// `v` with at most 3 decimals, no trailing zeros, '.' always (for messages and G-code).
  static std::string format(double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.3f", std::abs(v) < 5e-4 ? 0.0 : v);
    std::string s = buf;
    while (!s.empty() && s.back() == '0') s.pop_back();
    if (!s.empty() && s.back() == '.') s.pop_back();
    return s;
  }

  std::size_t size() const { return first_.size(); }
  bool moves(std::size_t line) const { return line < last_.size() && last_[line] >= 0; }
  /// Where move `k` starts.
  Vec2 from(int k) const { return k <= 0 ? start_ : program_.moves[static_cast<std::size_t>(k - 1)].to; }

  /// True when `p` lies within `tol` of the path line `line` runs.
  bool on_line(std::size_t line, Vec2 p, double tol) const {
    if (!moves(line)) return false;
    for (int k = first_[line]; k <= last_[line]; ++k)
      if (distance_to_segment(p, from(k), program_.moves[static_cast<std::size_t>(k)].to) <= tol) return true;
    return false;
  }

  /// Length of the path line `line` runs (mm; 0 for lines without moves).
  double path_mm(std::size_t line) const {
    if (!moves(line)) return 0;
    double l = 0;
    for (int k = first_[line]; k <= last_[line]; ++k) l += length(from(k), program_.moves[static_cast<std::size_t>(k)].to);
    return l;
  }

  /// Estimated seconds of the whole program.
  double total_s() const { return before_.back(); }
  /// Estimated seconds done once line `line` is done (lines without moves: the moves before).
  double done_after(std::int64_t line) const {
    int m = -1;
    for (std::int64_t i = std::min<std::int64_t>(line, static_cast<std::int64_t>(size()) - 1); i >= 0; --i)
      if (last_[static_cast<std::size_t>(i)] >= 0) {
        m = last_[static_cast<std::size_t>(i)];
        break;
      }
    return before_[static_cast<std::size_t>(m + 1)];
  }
  /// Estimated seconds done when the machine is at `p` on line `line`.
  double done_at(std::size_t line, Vec2 p) const {
    double t = done_after(static_cast<std::int64_t>(line) - 1);
    if (!moves(line)) return t;
    for (int k = first_[line]; k <= last_[line]; ++k) {
      const Vec2 a = from(k), b = program_.moves[static_cast<std::size_t>(k)].to;
      if (distance_to_segment(p, a, b) <= 0.05) {
        const double l = length(a, b);
        return t + (l > 0 ? std::clamp(length(a, p) / l, 0.0, 1.0) : 1.0) * move_s_[static_cast<std::size_t>(k)];
      }
      t += move_s_[static_cast<std::size_t>(k)];
    }
    return t;
  }

  /// The stroke and operation of the line's last move ("travel", -1 for travel and no move).
  void describe(std::size_t line, Progress& p) const {
    if (!moves(line)) {
      p.stroke = -1;
      p.operation = "travel";
      return;
    }
    const Move& mv = program_.moves[static_cast<std::size_t>(last_[line])];
    p.stroke = mv.cut ? mv.stroke : -1;
    p.operation = mv.cut ? layout::operation_name(mv.operation) : "travel";
  }
  /// Where the line's last move ends (the start position for lines before any move).
  Vec2 end_of(std::int64_t line) const {
    for (std::int64_t i = std::min<std::int64_t>(line, static_cast<std::int64_t>(size()) - 1); i >= 0; --i)
      if (last_[static_cast<std::size_t>(i)] >= 0) return program_.moves[static_cast<std::size_t>(last_[static_cast<std::size_t>(i)])].to;
    return start_;
  }

  /// Percent and ETA from the estimate done so far and the real time it took.
  void fill_time(double done_s, double elapsed_s, Progress& p) const {
    const double total = total_s();
    p.percent = total > 0 ? std::clamp(100 * done_s / total, 0.0, 100.0) : 0;
    const double left = std::max(0.0, total - done_s);
    // The pace so far (real seconds per estimated second), once there is some to go by.
    const double pace = done_s > 0.02 * total && done_s > 0 ? elapsed_s / done_s : 1;
    p.eta_s = left * pace;
  }

 private:
  static double length(Vec2 a, Vec2 b) { return std::hypot(b.x - a.x, b.y - a.y); }
  static double distance_to_segment(Vec2 p, Vec2 a, Vec2 b) {
    const double dx = b.x - a.x, dy = b.y - a.y, l2 = dx * dx + dy * dy;
    const double t = l2 > 0 ? std::clamp(((p.x - a.x) * dx + (p.y - a.y) * dy) / l2, 0.0, 1.0) : 0.0;
    return std::hypot(p.x - (a.x + t * dx), p.y - (a.y + t * dy));
  }

  const MachineProgram& program_;
  Vec2 start_;
  std::vector<int> first_, last_;  // moves of each line (inclusive), -1: none
  std::vector<double> move_s_, before_;
};

}  // namespace crdbrd::device::detail
