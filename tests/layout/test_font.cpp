// Tests of the single-stroke Hershey font (layout/include/crdbrd/layout/font.hpp): the compiled-in
// futural font's glyphs, 'H' stroke by stroke, widths, ascent/descent, unknown characters, and
// the JHF parser on records that wrap over several lines.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "crdbrd/layout/font.hpp"

namespace crdbrd::layout {
namespace {

struct Bounds {
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
};
Bounds bounds(const std::vector<Polyline>& lines) {
  Bounds b;
  for (const auto& l : lines)
    for (Vec2 p : l.points) {
      b.x0 = std::min(b.x0, p.x), b.x1 = std::max(b.x1, p.x);
      b.y0 = std::min(b.y0, p.y), b.y1 = std::max(b.y1, p.y);
    }
  return b;
}

TEST(Font, HasEveryPrintableAsciiGlyph) {
  const StrokeFont& f = StrokeFont::simplex();
  EXPECT_EQ(f.glyph_count(), 96u);  // ' ' (32) to '~' (126), and DEL (127) drawn as a block
  EXPECT_TRUE(f.glyph(' ').strokes.empty());
  EXPECT_GT(f.glyph(' ').right - f.glyph(' ').left, 0);
  for (char c = '!'; c <= '~'; ++c) EXPECT_FALSE(f.glyph(c).strokes.empty()) << "glyph '" << c << "'";
}

TEST(Font, CapitalHIsTwoUprightsAndABar) {
  const StrokeFont& f = StrokeFont::simplex();
  EXPECT_DOUBLE_EQ(f.cap_height_units(), 21.0);  // futural: 'H' spans JHF y -12 .. 9
  const StrokeFont::Glyph& h = f.glyph('H');
  ASSERT_EQ(h.strokes.size(), 3u);
  for (const auto& s : h.strokes) ASSERT_EQ(s.size(), 2u);
  // Futural 'H' (G]KFK[ RYFY[ RKPYP): x -7 and 7, y up with the baseline at 0.
  EXPECT_DOUBLE_EQ(h.left, -11);
  EXPECT_DOUBLE_EQ(h.right, 11);
  EXPECT_EQ(h.strokes[0][0].x, -7);
  EXPECT_EQ(h.strokes[0][0].y, 21);  // from the top ...
  EXPECT_EQ(h.strokes[0][1].x, -7);
  EXPECT_EQ(h.strokes[0][1].y, 0);   // ... down to the baseline
  EXPECT_EQ(h.strokes[1][0].x, 7);
  EXPECT_EQ(h.strokes[1][1].y, 0);
  EXPECT_EQ(h.strokes[2][0].y, h.strokes[2][1].y);  // the bar is horizontal
  EXPECT_EQ(h.strokes[2][0].y, 11);                 // JHF 'P' = -2: 9 - (-2)
}

TEST(Font, RenderScalesToCapHeightAndOrigin) {
  const StrokeFont& f = StrokeFont::simplex();
  const auto lines = f.render("H", 10.0, {5, 7});
  ASSERT_EQ(lines.size(), 3u);
  const Bounds b = bounds(lines);
  EXPECT_NEAR(b.y0, 7.0, 1e-12);   // baseline at the origin
  EXPECT_NEAR(b.y1, 17.0, 1e-12);  // cap height 10 mm
  // The glyph's left bound sits at the origin: the left upright is 4 units right of it.
  EXPECT_NEAR(b.x0, 5.0 + 4 * 10.0 / 21, 1e-12);
  EXPECT_NEAR(b.x1, 5.0 + 18 * 10.0 / 21, 1e-12);
  EXPECT_NEAR(f.width_mm("H", 10.0), 22 * 10.0 / 21, 1e-12);
}

TEST(Font, WidthGrowsWithTextAndHeight) {
  const StrokeFont& f = StrokeFont::simplex();
  EXPECT_GT(f.width_mm("12", 5), f.width_mm("1", 5));
  EXPECT_GT(f.width_mm("step 12", 5), f.width_mm("step 1", 5));
  EXPECT_NEAR(f.width_mm("100 mm", 5), f.width_mm("100", 5) + f.width_mm(" mm", 5), 1e-12);
  EXPECT_NEAR(f.width_mm("42", 6), 2 * f.width_mm("42", 3), 1e-12);
  EXPECT_EQ(f.width_mm("", 5), 0);
  EXPECT_TRUE(f.render("", 5, {0, 0}).empty());
  // The strokes of a longer text reach further right, and every glyph starts where the last ended.
  EXPECT_GT(bounds(f.render("1111", 5, {0, 0})).x1, bounds(f.render("11", 5, {0, 0})).x1);
  const auto one = f.render("1", 5, {0, 0}), two = f.render("11", 5, {0, 0});
  ASSERT_EQ(two.size(), 2 * one.size());
  EXPECT_NEAR(two.back().points.front().x - one.back().points.front().x, f.width_mm("1", 5), 1e-12);
}

TEST(Font, AscentAndDescent) {
  const StrokeFont& f = StrokeFont::simplex();
  EXPECT_LT(f.descent(), -0.2);  // 'g', 'p', 'y' hang below the baseline
  EXPECT_GE(f.ascent(), 1.0);    // brackets reach above the capitals
  const Bounds g = bounds(f.render("g", 21, {0, 0}));
  EXPECT_LT(g.y0, -1);
  EXPECT_GE(g.y0, f.descent() * 21 - 1e-9);
}

TEST(Font, UnknownCharactersDrawAsQuestionMark) {
  const StrokeFont& f = StrokeFont::simplex();
  const auto q = f.render("?", 5, {0, 0});
  for (const char* s : {"\x01", "\x7f", "\xc3"}) {
    const auto u = f.render(s, 5, {0, 0});
    ASSERT_EQ(u.size(), q.size());
    for (std::size_t i = 0; i < q.size(); ++i) EXPECT_EQ(u[i].points, q[i].points);
    EXPECT_EQ(f.width_mm(s, 5), f.width_mm("?", 5));
  }
}

TEST(Font, ParsesRecordsThatWrapOverLines) {
  // Three glyphs (' ', '!', '"'); the second record wraps after its 7th pair, the third has a
  // header with leading spaces in the glyph number and wraps twice.
  const std::string jhf =
      "12345  1JZ\n"
      "12345  9MWRFRT RRYQZR[S\n"
      "ZRY\n"
      "    3  6JZNFNM \n"
      "RVF\n"
      "VM\n";
  const StrokeFont f = StrokeFont::from_jhf(jhf);
  ASSERT_EQ(f.glyph_count(), 3u);
  const auto& bang = f.glyph('!');
  EXPECT_EQ(bang.left, 'M' - 'R');
  EXPECT_EQ(bang.right, 'W' - 'R');
  ASSERT_EQ(bang.strokes.size(), 2u);
  EXPECT_EQ(bang.strokes[0].size(), 2u);
  EXPECT_EQ(bang.strokes[1].size(), 5u);
  const auto& quote = f.glyph('"');
  ASSERT_EQ(quote.strokes.size(), 2u);
  EXPECT_EQ(quote.strokes[1][0].x, 'V' - 'R');
  EXPECT_EQ(quote.strokes[1][1].x, 'V' - 'R');
  EXPECT_THROW(StrokeFont::from_jhf("12345  9MWRFRT"), std::logic_error);  // truncated
}

}  // namespace
}  // namespace crdbrd::layout
