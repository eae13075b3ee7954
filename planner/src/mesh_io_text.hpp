#pragma once
// Private to the mesh readers (mesh_*.cpp): a cursor over a text buffer that tracks line numbers and parses numbers
// with std::from_chars (no iostreams, no locale), plus small formatting helpers for messages.
#include <charconv>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

namespace crdbrd::mesh_io {

inline bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }
inline bool is_space(char c) { return is_blank(c) || c == '\n'; }
inline char lower(char c) { return (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c; }
inline bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (lower(a[i]) != lower(b[i])) return false;
  return true;
}

/// 1234567 -> "1,234,567".
inline std::string group(std::uint64_t n) {
  std::string digits = std::to_string(n), out;
  for (std::size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) out += ',';
    out += digits[i];
  }
  return out;
}

/// "3 triangles" / "1 triangle".
inline std::string count_of(std::uint64_t n, std::string_view noun) {
  std::string s = group(n) + " ";
  if (n == 1) return s + std::string(noun);
  if (noun.ends_with("vertex")) return s + std::string(noun.substr(0, noun.size() - 2)) + "ices";
  return s + std::string(noun) + "s";
}

/// A token quoted for a message: at most 24 characters, unprintable bytes shown as '?'.
inline std::string quoted(std::string_view token) {
  std::string out = "'";
  for (std::size_t i = 0; i < token.size() && i < 24; ++i) {
    const unsigned char c = static_cast<unsigned char>(token[i]);
    out += (c >= 0x20 && c < 0x7f) ? static_cast<char>(c) : '?';
  }
  if (token.size() > 24) out += "...";
  return out + "'";
}

/// A forward cursor over text. Lines are counted from 1 as newlines are passed.
class Text {
 public:
  explicit Text(std::string_view s) : p_(s.data()), e_(s.data() + s.size()) {
    if (s.size() >= 3 && static_cast<unsigned char>(s[0]) == 0xEF &&
        static_cast<unsigned char>(s[1]) == 0xBB && static_cast<unsigned char>(s[2]) == 0xBF)
      p_ += 3;  // UTF-8 byte order mark
  }
  bool eof() const { return p_ >= e_; }
  /// Bytes from the cursor to the end of the text.
  std::size_t remaining() const { return static_cast<std::size_t>(e_ - p_); }
  std::size_t line() const { return line_; }
  char peek() const { return p_ < e_ ? *p_ : '\0'; }

  /// Skips spaces and tabs, not newlines.
  void skip_blank() {
    while (p_ < e_ && is_blank(*p_)) ++p_;
  }
  /// Skips whitespace including newlines, and comments from `comment` (if not 0) to end of line.
  void skip_space(char comment = 0) {
    while (p_ < e_) {
      if (is_blank(*p_)) {
        ++p_;
      } else if (*p_ == '\n') {
        ++p_;
        ++line_;
      } else if (comment != 0 && *p_ == comment) {
        while (p_ < e_ && *p_ != '\n') ++p_;
      } else {
        break;
      }
    }
  }
  /// True at end of line / end of file / start of a comment, after skipping blanks.
  bool at_eol(char comment = 0) {
    skip_blank();
    return p_ >= e_ || *p_ == '\n' || (comment != 0 && *p_ == comment);
  }
  /// Moves past the next newline.
  void skip_line() {
    while (p_ < e_ && *p_ != '\n') ++p_;
    if (p_ < e_) {
      ++p_;
      ++line_;
    }
  }
  std::string_view peek_token() const {
    const char* q = p_;
    while (q < e_ && !is_space(*q)) ++q;
    return {p_, static_cast<std::size_t>(q - p_)};
  }
  /// True if the next token runs to the end of the file (so it may have been cut short).
  bool token_reaches_end() const { return p_ + peek_token().size() >= e_; }
  std::string_view token() {
    std::string_view t = peek_token();
    p_ += t.size();
    return t;
  }

  /// Parses a floating-point number at the cursor (accepts a leading '+', "nan", "inf"). It must
  /// end at whitespace, end of file or `delim`. On failure the cursor does not move.
  bool number(double& out, char delim = 0) {
    const char* q = p_;
    if (q < e_ && *q == '+') ++q;
    auto [end, ec] = std::from_chars(q, e_, out);
    if (ec == std::errc::invalid_argument) return false;
    if (!ends_token(end, delim)) return false;
    if (ec == std::errc::result_out_of_range) {  // 1e999 -> inf, 1e-999 -> 0 (like strtod)
      std::string copy(p_, end);
      out = std::strtod(copy.c_str(), nullptr);
    }
    p_ = end;
    return true;
  }
  /// Parses a decimal integer (optional sign) that ends at whitespace, end of file or `delim`.
  bool integer(std::int64_t& out, char delim = 0) {
    const char* q = p_;
    if (q < e_ && *q == '+') ++q;
    auto [end, ec] = std::from_chars(q, e_, out);
    if (ec != std::errc() || !ends_token(end, delim)) return false;
    p_ = end;
    return true;
  }
  /// Skips the rest of a token (non-space characters).
  void skip_token() {
    while (p_ < e_ && !is_space(*p_)) ++p_;
  }

 private:
  bool ends_token(const char* end, char delim) const {
    return end >= e_ || is_space(*end) || (delim != 0 && *end == delim);
  }
  const char* p_;
  const char* e_;
  std::size_t line_ = 1;
};

}  // namespace crdbrd::mesh_io
