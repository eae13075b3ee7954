// The Hershey "futural" single-stroke font, parsed once from the JHF text compiled into the
// program (font_data.cpp, generated from /usr/share/hershey-fonts/futural.jhf).
//
// JHF: one record per glyph, in ASCII order from ' ' (32):
//   5 chars glyph number, 3 chars vertex count N, then N pairs of characters; each character
//   encodes a coordinate as (char - 'R'). The first pair is the glyph's left and right advance
//   bounds; " R" (space, 'R') lifts the pen. Records may wrap over several lines at a fixed width:
//   line breaks inside a record carry no meaning and are skipped. JHF y grows downward.
#include "crdbrd/layout/font.hpp"

#include <algorithm>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace crdbrd::layout {
namespace detail {
extern const char* const kHersheyFuturalJhf;
}  // namespace detail

namespace {

struct RawGlyph {
  int left = 0, right = 0;
  std::vector<std::vector<std::pair<int, int>>> strokes;  // JHF units, y down
};

bool is_line_break(char c) { return c == '\n' || c == '\r'; }

std::vector<RawGlyph> parse_jhf(std::string_view text) {
  std::vector<RawGlyph> glyphs;
  std::size_t i = 0;
  const std::size_t n = text.size();
  // Next character of the current record, skipping line breaks (records may wrap).
  auto next = [&]() -> int {
    while (i < n && is_line_break(text[i])) ++i;
    return i < n ? static_cast<unsigned char>(text[i++]) : -1;
  };
  while (true) {
    // Between records: line breaks only (a record's 5-character number may start with spaces).
    while (i < n && is_line_break(text[i])) ++i;
    if (text.substr(i).find_first_not_of(" \t\r\n") == std::string_view::npos) break;
    if (i + 8 > n) throw std::logic_error("Hershey font data: truncated record header");
    const std::string count_text(text.substr(i + 5, 3));
    i += 8;  // 5 characters glyph number, 3 characters vertex count
    const int count = std::atoi(count_text.c_str());
    if (count < 1) throw std::logic_error("Hershey font data: bad vertex count '" + count_text + "'");
    RawGlyph g;
    const int l = next(), r = next();
    if (l < 0 || r < 0) throw std::logic_error("Hershey font data: truncated record");
    g.left = l - 'R';
    g.right = r - 'R';
    bool pen_down = false;
    for (int k = 1; k < count; ++k) {
      const int x = next(), y = next();
      if (x < 0 || y < 0) throw std::logic_error("Hershey font data: truncated record");
      if (x == ' ' && y == 'R') {
        pen_down = false;
        continue;
      }
      if (!pen_down) g.strokes.emplace_back();
      pen_down = true;
      g.strokes.back().push_back({x - 'R', y - 'R'});
    }
    // Single-point strokes draw nothing; drop them.
    std::erase_if(g.strokes, [](const auto& s) { return s.size() < 2; });
    glyphs.push_back(std::move(g));
    // The rest of the line (nothing, in well-formed files) up to the line break.
    while (i < n && !is_line_break(text[i])) ++i;
  }
  return glyphs;
}

StrokeFont build(std::string_view jhf) {
  const std::vector<RawGlyph> raw = parse_jhf(jhf);
  if (raw.empty()) throw std::logic_error("Hershey font data: no glyphs");
  // Baseline and cap height from 'H': its lowest point (largest JHF y) is the baseline. Without
  // an 'H', the Hershey convention: capitals from y = -12 to the baseline at 9.
  int top = -12, bottom = 9;
  if (raw.size() > static_cast<std::size_t>('H' - 32) && !raw['H' - 32].strokes.empty()) {
    top = 1 << 20, bottom = -(1 << 20);
    for (const auto& s : raw['H' - 32].strokes)
      for (auto [x, y] : s) {
        top = std::min(top, y);
        bottom = std::max(bottom, y);
      }
    if (bottom <= top) throw std::logic_error("Hershey font data: 'H' has no height");
  }
  std::vector<StrokeFont::Glyph> glyphs;
  glyphs.reserve(raw.size());
  for (const RawGlyph& g : raw) {
    StrokeFont::Glyph out;
    out.left = g.left;
    out.right = g.right;
    for (const auto& s : g.strokes) {
      std::vector<Vec2> pts;
      pts.reserve(s.size());
      for (auto [x, y] : s) pts.push_back({double(x), double(bottom - y)});  // y up, baseline 0
      out.strokes.push_back(std::move(pts));
    }
    glyphs.push_back(std::move(out));
  }
  return StrokeFont(std::move(glyphs), double(bottom - top));
}

}  // namespace

StrokeFont::StrokeFont(std::vector<Glyph> glyphs_from_space, double cap_height_units)
    : glyphs_(std::move(glyphs_from_space)), cap_units_(cap_height_units) {
  if (glyphs_.empty()) glyphs_.push_back({});
  if (!(cap_units_ > 0)) cap_units_ = 21;
  double lo = 0, hi = 0;
  for (const Glyph& g : glyphs_)
    for (const auto& s : g.strokes)
      for (Vec2 p : s) {
        lo = std::min(lo, p.y);
        hi = std::max(hi, p.y);
      }
  descent_ = lo / cap_units_;
  ascent_ = hi / cap_units_;
}

const StrokeFont& StrokeFont::simplex() {
  static const StrokeFont font = build(detail::kHersheyFuturalJhf);
  return font;
}

StrokeFont StrokeFont::from_jhf(std::string_view jhf) { return build(jhf); }

const StrokeFont::Glyph& StrokeFont::glyph(char c) const {
  // Printable ASCII only: the JHF file's 96th glyph (DEL, 127) is a filled block, not a character.
  const int index = static_cast<unsigned char>(c) - 32;
  if (index >= 0 && index < 95 && index < static_cast<int>(glyphs_.size())) return glyphs_[index];
  const int question = '?' - 32;
  return question < static_cast<int>(glyphs_.size()) ? glyphs_[question] : glyphs_.front();
}

std::vector<Polyline> StrokeFont::render(std::string_view text, double cap_height_mm, Vec2 origin) const {
  std::vector<Polyline> out;
  const double k = cap_height_mm / cap_units_;
  double x = origin.x;
  for (char c : text) {
    const Glyph& g = glyph(c);
    for (const auto& s : g.strokes) {
      Polyline line;
      line.points.reserve(s.size());
      for (Vec2 p : s) line.points.push_back({x + (p.x - g.left) * k, origin.y + p.y * k});
      out.push_back(std::move(line));
    }
    x += (g.right - g.left) * k;
  }
  return out;
}

double StrokeFont::width_mm(std::string_view text, double cap_height_mm) const {
  const double k = cap_height_mm / cap_units_;
  double w = 0;
  for (char c : text) {
    const Glyph& g = glyph(c);
    w += (g.right - g.left) * k;
  }
  return w;
}

double StrokeFont::descent() const { return descent_; }
double StrokeFont::ascent() const { return ascent_; }

}  // namespace crdbrd::layout
