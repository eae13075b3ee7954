#pragma once
// Locale-independent number formatting for the simulators' replies and files.
#include <charconv>
#include <cmath>
#include <string>

namespace crdbrd::sim {

/// `v` with exactly `decimals` decimals ("-0.000" comes out as "0.000").
inline std::string fixed(double v, int decimals) {
  if (!std::isfinite(v)) v = 0;
  const double scale = std::pow(10.0, decimals);
  if (std::fabs(v) * scale < 0.5) v = 0;
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, decimals);
  return std::string(buf, r.ptr);
}

}  // namespace crdbrd::sim
