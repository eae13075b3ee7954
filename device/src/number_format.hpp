#pragma once
// The one number formatter of the program writers: fixed point, at most `decimals` digits after
// the point, trailing zeros and a lone point dropped, never "-0". Locale-independent.
#include <charconv>
#include <cmath>
#include <string>

namespace crdbrd::device::detail {

inline std::string format_number(double v, int decimals = 3) {
  const double scale = std::pow(10.0, decimals);
  v = std::round(v * scale) / scale;
  if (v == 0) v = 0;  // -0 -> 0
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, decimals);
  std::string s(buf, r.ptr);
  if (s.find('.') != std::string::npos) {
    while (s.back() == '0') s.pop_back();
    if (s.back() == '.') s.pop_back();
  }
  if (s == "-0") s = "0";
  return s;
}

/// Text safe inside a program comment: printable ASCII only, without GRBL's real-time
/// characters (? ! ~) and without the comment delimiters and line breaks.
inline std::string comment_text(const std::string& in) {
  std::string out;
  for (unsigned char c : in) {
    if (c < 0x20 || c >= 0x7f || c == '?' || c == '!' || c == '~' || c == '(' || c == ')' || c == ';' || c == '%')
      out += '_';
    else
      out += static_cast<char>(c);
  }
  return out;
}

}  // namespace crdbrd::device::detail
