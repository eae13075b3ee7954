// GRBL 1.1's G-code parser (gcode.c of the firmware, in the simulator's model): one line checked
// and turned into its modal state, target and arc chords, nothing applied yet. See
// grbl_simulator.hpp for what is supported.
#include <algorithm>
#include <cmath>

#include "crdbrd/sim/grbl_simulator.hpp"
#include "grbl_codes.hpp"

namespace crdbrd::sim {

using namespace grbl_detail;

int GrblSimulator::parse_gcode(const std::string& line, Parsed& p) const {
  p.modal = modal_;
  Modal& m = p.modal;
  std::array<bool, 3> axis_given{}, offset_given{};
  std::array<double, 3> axis_value{}, offset_value{};
  bool seen_r = false;
  double r_value = 0;
  bool seen_motion = false, seen_units = false, seen_distance = false, seen_plane = false,
       seen_feed_mode = false, seen_nonmodal = false, seen_spindle = false,
       seen_coolant = false, seen_stop = false, seen_coord = false, seen_path = false;
  bool seen_f = false, seen_s = false, seen_p = false, seen_n = false, seen_t = false;
  double f = 0, s = 0, pv = 0;
  bool dwell = false;
  const auto once = [](bool& flag) {
    if (flag) return false;
    flag = true;
    return true;
  };

  std::size_t i = 0;
  while (i < line.size()) {
    const char letter = line[i++];
    if (letter < 'A' || letter > 'Z') return kExpectedCommandLetter;
    double value = 0;
    if (!read_number(line, i, value)) return kBadNumberFormat;
    const bool integral = std::fabs(value - std::round(value)) < 1e-6;
    const int iv = static_cast<int>(std::lround(value));
    switch (letter) {
      case 'G':
        if (!integral) return kUnsupportedCommand;
        switch (iv) {
          case 0: case 1: case 2: case 3:
            if (!once(seen_motion)) return kModalGroupViolation;
            m.motion = iv;
            break;
          case 4:
            if (!once(seen_nonmodal)) return kModalGroupViolation;
            dwell = true;
            break;
          case 17: case 18: case 19:
            if (!once(seen_plane)) return kModalGroupViolation;
            m.plane = iv;
            break;
          case 20: case 21:
            if (!once(seen_units)) return kModalGroupViolation;
            m.inches = iv == 20;
            break;
          case 90: case 91:
            if (!once(seen_distance)) return kModalGroupViolation;
            m.relative = iv == 91;
            break;
          case 94:
            if (!once(seen_feed_mode)) return kModalGroupViolation;
            break;
          case 54:
            if (!once(seen_coord)) return kModalGroupViolation;
            break;
          case 61:
            if (!once(seen_path)) return kModalGroupViolation;
            break;
          default:
            return kUnsupportedCommand;  // G10, G28, G38.x, G53, G80, G92, G93 ...
        }
        break;
      case 'M':
        if (!integral) return kUnsupportedCommand;
        switch (iv) {
          case 0: case 1: case 2: case 30:
            if (!once(seen_stop)) return kModalGroupViolation;
            if (iv == 0) p.pause = true;
            if (iv == 2 || iv == 30) p.program_end = true;
            break;
          case 3: case 4: case 5:
            if (!once(seen_spindle)) return kModalGroupViolation;
            m.spindle = iv;
            break;
          case 7: case 8: case 9:
            if (!once(seen_coolant)) return kModalGroupViolation;
            m.coolant = iv;
            break;
          default:
            return kUnsupportedCommand;
        }
        break;
      case 'F':
        if (!once(seen_f)) return kWordRepeated;
        f = value;
        break;
      case 'S':
        if (!once(seen_s)) return kWordRepeated;
        s = value;
        break;
      case 'P':
        if (!once(seen_p)) return kWordRepeated;
        pv = value;
        break;
      case 'N':
        if (!once(seen_n)) return kWordRepeated;
        if (value < 0) return kNegativeValue;
        if (value > 10000000) return kInvalidLineNumber;
        break;
      case 'T':
        if (!once(seen_t)) return kWordRepeated;
        if (!integral) return kCommandValueNotInteger;
        if (value < 0) return kNegativeValue;
        if (value > 255) return kMaxToolNumberExceeded;
        break;
      case 'X': case 'Y': case 'Z': {
        const int a = letter - 'X';
        if (axis_given[a]) return kWordRepeated;
        axis_given[a] = true;
        axis_value[a] = value;
        break;
      }
      case 'I': case 'J': case 'K': {
        const int a = letter - 'I';
        if (offset_given[a]) return kWordRepeated;
        offset_given[a] = true;
        offset_value[a] = value;
        break;
      }
      case 'R':
        if (!once(seen_r)) return kWordRepeated;
        r_value = value;
        break;
      case 'L':
        return kUnusedWords;  // only G10 uses L, and G10 is not supported
      default:
        return kUnsupportedCommand;
    }
  }
  if ((seen_f && f < 0) || (seen_s && s < 0) || (seen_p && pv < 0)) return kNegativeValue;
  const double unit = m.inches ? 25.4 : 1.0;
  if (seen_f) m.feed_mm_min = f * unit;
  if (seen_s) m.s = s;
  if (seen_p && !dwell) return kUnusedWords;
  if (dwell) {
    if (!seen_p) return kValueWordMissing;
    p.dwell = true;
    p.dwell_s = pv;
  }
  p.has_axes = axis_given[0] || axis_given[1] || axis_given[2];
  if (p.has_axes && dwell) return kUnsupportedCommand;  // axis words beside G4: not simulated
  const bool arc = m.motion == 2 || m.motion == 3;
  const bool offsets = offset_given[0] || offset_given[1] || offset_given[2];
  if ((offsets || seen_r) && !(arc && p.has_axes)) return kUnusedWords;
  if (p.has_axes) {
    if (m.motion != 0 && m.feed_mm_min <= 0) return kUndefinedFeedRate;
    for (int a = 0; a < 3; ++a) {
      p.target[a] = !axis_given[a] ? parser_pos_[a]
                    : m.relative   ? parser_pos_[a] + axis_value[a] * unit
                                   : axis_value[a] * unit;
    }
  }
  if (arc && p.has_axes) {
    // gcode.c + motion_control.c (mc_arc): the arc in the selected plane, cut into chords
    // within the arc tolerance $12; the third axis moves linearly (helix).
    const int a0 = m.plane == 17 ? 0 : m.plane == 18 ? 2 : 1;
    const int a1 = m.plane == 17 ? 1 : m.plane == 18 ? 0 : 2;
    const int lin = 3 - a0 - a1;
    if (!axis_given[a0] && !axis_given[a1]) return kNoAxisWordsInPlane;
    const double x = p.target[a0] - parser_pos_[a0], y = p.target[a1] - parser_pos_[a1];
    double off0 = 0, off1 = 0;
    if (seen_r) {
      if (x == 0 && y == 0) return kInvalidTarget;
      double r = r_value * unit;
      double h = 4.0 * r * r - x * x - y * y;
      if (h < 0) return kInvalidTarget;
      h = -std::sqrt(h) / std::hypot(x, y);
      if (m.motion == 3) h = -h;
      if (r < 0) {
        h = -h;
        r = -r;
      }
      off0 = 0.5 * (x - y * h);
      off1 = 0.5 * (y + x * h);
    } else {
      if (!offset_given[a0] && !offset_given[a1]) return kNoOffsetsInPlane;
      off0 = offset_value[a0] * unit;
      off1 = offset_value[a1] * unit;
      const double r_start = std::hypot(off0, off1);
      const double r_end = std::hypot(x - off0, y - off1);
      const double delta = std::fabs(r_end - r_start);
      if (delta > 0.005 && delta > 0.001 * r_start) return kInvalidTarget;
    }
    const double c0 = parser_pos_[a0] + off0, c1 = parser_pos_[a1] + off1;
    const double r0 = -off0, r1 = -off1;  // centre to start
    const double rt0 = p.target[a0] - c0, rt1 = p.target[a1] - c1;
    double travel = std::atan2(r0 * rt1 - r1 * rt0, r0 * rt0 + r1 * rt1);
    constexpr double kAngularEps = 5e-7;
    if (m.motion == 2) {
      if (travel >= -kAngularEps) travel -= 2 * M_PI;
    } else if (travel <= kAngularEps) {
      travel += 2 * M_PI;
    }
    const double radius = std::hypot(r0, r1);
    if (radius <= 0) return kArcRadiusError;
    const double tol = std::max(setting(12), 1e-4);
    const int segments = std::max(
        1, static_cast<int>(std::floor(std::fabs(0.5 * travel * radius) /
                                       std::sqrt(tol * (2 * radius - tol)))));
    const double start_angle = std::atan2(r1, r0);
    for (int k = 1; k < segments; ++k) {
      const double frac = static_cast<double>(k) / segments;
      std::array<double, 3> q{};
      q[a0] = c0 + radius * std::cos(start_angle + travel * frac);
      q[a1] = c1 + radius * std::sin(start_angle + travel * frac);
      q[lin] = parser_pos_[lin] + (p.target[lin] - parser_pos_[lin]) * frac;
      p.arc.push_back(q);
    }
    p.arc.push_back(p.target);
  }
  return kOk;
}

}  // namespace crdbrd::sim
