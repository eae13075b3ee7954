#pragma once
// Private to the GRBL simulator: GRBL 1.1's status codes, its number reader, and one parsed
// G-code line — what grbl_simulator.cpp (the machine) and grbl_gcode.cpp (the parser) share.
#include <array>
#include <string>
#include <vector>

#include "crdbrd/sim/grbl_simulator.hpp"

namespace crdbrd::sim::grbl_detail {

// GRBL 1.1 status codes used here (report.c / doc/markdown/interface.md).
enum ErrorCode : int {
  kOk = 0,
  kExpectedCommandLetter = 1,
  kBadNumberFormat = 2,
  kInvalidStatement = 3,
  kNegativeValue = 4,
  kSettingDisabled = 5,
  kIdleError = 8,
  kSystemGcLock = 9,
  kOverflow = 11,
  kUnsupportedCommand = 20,
  kModalGroupViolation = 21,
  kUndefinedFeedRate = 22,
  kCommandValueNotInteger = 23,
  kWordRepeated = 25,
  kInvalidLineNumber = 27,
  kValueWordMissing = 28,
  kNoAxisWordsInPlane = 32,
  kInvalidTarget = 33,
  kArcRadiusError = 34,
  kNoOffsetsInPlane = 35,
  kUnusedWords = 36,
  kMaxToolNumberExceeded = 38,
};

// GRBL's read_float: optional sign, digits with at most one '.', no exponent.
inline bool read_number(const std::string& s, std::size_t& i, double& value) {
  std::size_t j = i;
  bool negative = false;
  if (j < s.size() && (s[j] == '-' || s[j] == '+')) negative = s[j++] == '-';
  double v = 0, scale = 1;
  bool digits = false, point = false;
  for (; j < s.size(); ++j) {
    const char c = s[j];
    if (c >= '0' && c <= '9') {
      digits = true;
      if (point) {
        scale /= 10;
        v += (c - '0') * scale;
      } else {
        v = v * 10 + (c - '0');
      }
    } else if (c == '.' && !point) {
      point = true;
    } else {
      break;
    }
  }
  if (!digits) return false;
  value = negative ? -v : v;
  i = j;
  return true;
}

}  // namespace crdbrd::sim::grbl_detail

namespace crdbrd::sim {

// One G-code line, checked but not yet applied.
struct GrblSimulator::Parsed {
  Modal modal;                         // the modal state after the line
  bool dwell = false;
  double dwell_s = 0;
  bool program_end = false, pause = false;
  bool has_axes = false;
  std::array<double, 3> target{};      // mm, machine coordinates
  std::vector<std::array<double, 3>> arc;  // G2/G3: the segment ends, target last
};

}  // namespace crdbrd::sim
