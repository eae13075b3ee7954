/// \file remnant.cpp
/// A remnant's closed outlines -> a NestBin (the rules are in remnant.hpp), shared by the SVG and
/// DXF readers; read_remnant picks the reader by the file's extension.
///
/// Nesting: the outlines are sorted by area, largest first; an outline's parent is the smallest
/// larger outline that contains it (its box inside the other's, and most of its vertices inside
/// the other's ring: outlines that touch at a point or along an edge still nest). The boundary is
/// the largest; its children are the holes; children of holes are ignored; an outline with no
/// parent other than the boundary is outside it.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <string>
#include <system_error>

#include "crdbrd/planner/error.hpp"
#include "remnant_internal.hpp"

namespace crdbrd::layout {
namespace detail {
namespace {

constexpr double kPi = 3.14159265358979323846;

Box box_of(const Ring& ring) {
  Box b{ring[0].x, ring[0].y, ring[0].x, ring[0].y};
  for (const Vec2& p : ring) {
    b.x0 = std::min(b.x0, p.x), b.y0 = std::min(b.y0, p.y);
    b.x1 = std::max(b.x1, p.x), b.y1 = std::max(b.y1, p.y);
  }
  return b;
}

bool box_inside(const Box& a, const Box& b, double tolerance) {
  return a.x0 >= b.x0 - tolerance && a.y0 >= b.y0 - tolerance && a.x1 <= b.x1 + tolerance &&
         a.y1 <= b.y1 + tolerance;
}

bool same_box(const Box& a, const Box& b, double tolerance) {
  return std::fabs(a.x0 - b.x0) <= tolerance && std::fabs(a.y0 - b.y0) <= tolerance &&
         std::fabs(a.x1 - b.x1) <= tolerance && std::fabs(a.y1 - b.y1) <= tolerance;
}

/// Crossing-number point-in-ring test (a point on the ring may go either way).
bool inside_ring(const Ring& ring, Vec2 p) {
  bool in = false;
  for (std::size_t i = 0, j = ring.size() - 1; i < ring.size(); j = i++) {
    const Vec2 a = ring[i], b = ring[j];
    if ((a.y > p.y) != (b.y > p.y)) {
      const double x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
      if (p.x < x) in = !in;
    }
  }
  return in;
}

struct Outline {
  Ring ring;
  double area = 0;  ///< > 0
  Box box;
  std::size_t input = 0;  ///< its index in the reader's order, for messages
};

/// a lies inside b: a's box in b's, and more than half of (up to 64 of) a's vertices in b.
bool outline_inside(const Outline& a, const Outline& b) {
  if (!box_inside(a.box, b.box, 1e-6)) return false;
  const std::size_t n = a.ring.size();
  const std::size_t samples = std::min<std::size_t>(n, 64);
  std::size_t in = 0;
  for (std::size_t k = 0; k < samples; ++k)
    if (inside_ring(b.ring, a.ring[k * n / samples])) ++in;
  return 2 * in > samples;
}

Ring oriented(Ring ring, bool counter_clockwise) {
  if ((signed_area(ring) > 0) != counter_clockwise) std::reverse(ring.begin(), ring.end());
  return ring;
}

std::string format_mm(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.1f", std::fabs(v) < 0.05 ? 0.0 : v);
  return buffer;
}

std::string file_name(const std::string& path) {
  const std::string name = std::filesystem::path(path).filename().string();
  return name.empty() ? path : name;
}

Ring box_ring(const Box& b) { return {{b.x0, b.y0}, {b.x1, b.y0}, {b.x1, b.y1}, {b.x0, b.y1}}; }

}  // namespace

void append_elliptic_arc(std::vector<Vec2>& out, Vec2 centre, double rx, double ry,
                         double rotation_rad, double start_rad, double sweep_rad,
                         double tolerance) {
  const double r = std::max(std::fabs(rx), std::fabs(ry));
  int n = 1;
  if (r > tolerance && tolerance > 0) {
    // A chord spanning dt radians of a circle of radius r is off by r (1 - cos(dt / 2)).
    const double step = 2 * std::acos(std::max(-1.0, 1 - tolerance / r));
    n = static_cast<int>(std::ceil(std::fabs(sweep_rad) / std::max(step, 1e-4)));
  } else {
    n = static_cast<int>(std::ceil(std::fabs(sweep_rad) / (kPi / 2)));
  }
  n = std::clamp(n, 1, 100000);
  const double c = std::cos(rotation_rad), s = std::sin(rotation_rad);
  for (int i = 1; i <= n; ++i) {
    const double t = start_rad + sweep_rad * i / n;
    const double x = rx * std::cos(t), y = ry * std::sin(t);
    out.push_back({centre.x + c * x - s * y, centre.y + s * x + c * y});
  }
}

std::optional<Ring> close_if_ends_meet(std::vector<Vec2> points, double join) {
  Ring ring;
  ring.reserve(points.size());
  for (const Vec2& p : points)
    if (ring.empty() || norm(p - ring.back()) > 1e-9) ring.push_back(p);
  if (ring.size() < 3 || norm(ring.back() - ring.front()) > join) return std::nullopt;
  ring.pop_back();
  if (ring.size() < 3) return std::nullopt;
  return ring;
}

NestBin remnant_from_outlines(RemnantOutlines input, const std::string& path) {
  const std::string name = file_name(path);
  const std::size_t found = input.rings.size();

  // Clean rings: no repeated points (nor a repeated first point), at least 3 points, some area.
  std::vector<Outline> outlines;
  for (std::size_t i = 0; i < input.rings.size(); ++i) {
    Ring ring;
    for (const Vec2& p : input.rings[i]) {
      if (!std::isfinite(p.x) || !std::isfinite(p.y)) {
        ring.clear();
        break;
      }
      if (ring.empty() || norm(p - ring.back()) > 1e-9) ring.push_back(p);
    }
    while (ring.size() > 1 && norm(ring.back() - ring.front()) <= 1e-9) ring.pop_back();
    if (ring.size() < 3) continue;
    const double a = std::fabs(signed_area(ring));
    if (!(a > 1e-6)) continue;
    Outline o;
    o.box = box_of(ring);
    o.area = a;
    o.ring = std::move(ring);
    o.input = i;
    outlines.push_back(std::move(o));
  }

  // crdbrd's own sheet files: the page is the sheet unless an outline around everything is drawn
  // whose box is the page.
  if (input.page && input.page->x1 > input.page->x0 && input.page->y1 > input.page->y0) {
    const Box& page = *input.page;
    bool drawn = false;
    if (!outlines.empty()) {
      const auto largest = std::max_element(
          outlines.begin(), outlines.end(),
          [](const Outline& a, const Outline& b) { return a.area < b.area; });
      drawn = same_box(largest->box, page, 0.1) &&
              std::all_of(outlines.begin(), outlines.end(), [&](const Outline& o) {
                return &o == &*largest || outline_inside(o, *largest);
              });
    }
    if (!drawn) {
      Outline o;
      o.ring = box_ring(page);
      o.box = page;
      o.area = (page.x1 - page.x0) * (page.y1 - page.y0);
      o.input = found;
      outlines.push_back(std::move(o));
    }
  }

  if (outlines.empty()) {
    if (found == 0)
      throw Error(ExitCode::bad_format,
                  "no closed outline found in " + path +
                      ": a remnant file needs the sheet's outline as a closed path (a closed "
                      "path, polygon, rect or circle; in a DXF a closed polyline or a loop of "
                      "lines and arcs); open strokes do not count");
    throw Error(ExitCode::bad_format,
                "the " + std::to_string(found) + " closed outline(s) in " + path +
                    " have fewer than 3 distinct points or no area: a remnant file needs the "
                    "sheet's outline as a closed path around some area");
  }

  std::stable_sort(outlines.begin(), outlines.end(),
                   [](const Outline& a, const Outline& b) { return a.area > b.area; });

  // Duplicates (the same outline drawn twice) merge into the first.
  std::vector<bool> duplicate(outlines.size(), false);
  std::vector<int> parent(outlines.size(), -1);
  for (std::size_t i = 1; i < outlines.size(); ++i) {
    for (std::size_t j = i; j-- > 0;) {
      if (duplicate[j]) continue;
      if (outlines[j].area - outlines[i].area <= 1e-4 * outlines[j].area &&
          same_box(outlines[i].box, outlines[j].box, kRemnantJoin_mm)) {
        duplicate[i] = true;
        break;
      }
      if (!outline_inside(outlines[i], outlines[j])) continue;
      parent[i] = static_cast<int>(j);
      break;
    }
  }

  const Outline& boundary = outlines[0];
  std::size_t outside = 0;
  const Outline* first_outside = nullptr;
  for (std::size_t i = 1; i < outlines.size(); ++i)
    if (!duplicate[i] && parent[i] < 0) {
      if (!first_outside) first_outside = &outlines[i];
      ++outside;
    }
  if (outside > 0) {
    const Box& b = first_outside->box;
    const Box& o = outlines[0].box;
    throw Error(ExitCode::bad_format,
                std::to_string(outside) + " closed outline(s) in " + path +
                    " lie outside the largest outline (" + format_mm(o.x1 - o.x0) + " x " +
                    format_mm(o.y1 - o.y0) + " mm; the first stray one spans x " +
                    format_mm(b.x0 - o.x0) + ".." + format_mm(b.x1 - o.x0) + " mm, y " +
                    format_mm(b.y0 - o.y0) + ".." + format_mm(b.y1 - o.y0) +
                    " mm from its bottom-left corner, y up); is this one remnant? A remnant file "
                    "holds one piece of board: its outline and, inside it, the regions already cut out. Remove the stray "
                    "outlines, or draw the board's edge around them as one closed path");
  }

  const Box& bb = boundary.box;
  const Vec2 shift{-bb.x0, -bb.y0};
  NestBin bin;
  bin.width_mm = bb.x1 - bb.x0;
  bin.height_mm = bb.y1 - bb.y0;
  bin.count = 1;
  bin.name = name;
  if (!(bin.width_mm > 0 && bin.height_mm > 0))
    throw Error(ExitCode::bad_format, "the largest outline in " + path +
                                          " has no area: a remnant file needs the sheet's "
                                          "outline as a closed path around some area");
  auto moved = [&](const Ring& ring) {
    Ring out = ring;
    for (Vec2& p : out) p = p + shift;
    return out;
  };
  for (std::size_t i = 1; i < outlines.size(); ++i)
    if (!duplicate[i] && parent[i] == 0)
      bin.keep_out.push_back({oriented(moved(outlines[i].ring), true), {}});
  const double rectangle = bin.width_mm * bin.height_mm;
  if (boundary.area < rectangle * (1 - 1e-4)) {
    PolygonWithHoles outside_region;
    outside_region.outer = box_ring({0, 0, bin.width_mm, bin.height_mm});
    outside_region.holes.push_back(oriented(moved(boundary.ring), false));
    bin.keep_out.push_back(std::move(outside_region));
  }
  return bin;
}

}  // namespace detail

NestBin remnant_from_rings(std::vector<Ring> closed_rings, const std::string& name) {
  detail::RemnantOutlines outlines;
  outlines.rings = std::move(closed_rings);
  return detail::remnant_from_outlines(std::move(outlines), name);
}

NestBin read_remnant(const std::string& path) {
  std::string extension = std::filesystem::path(path).extension().string();
  for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (extension != ".svg" && extension != ".dxf")
    throw Error(ExitCode::usage,
                "cannot read the remnant " + path + ": unknown file type '" + extension +
                    "'; give the remnant's outline as an .svg or a .dxf file");
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw Error(ExitCode::file_unreadable,
                "cannot read the remnant " + path + ": " +
                    (std::filesystem::exists(path, ec) ? "not a regular file" : "no such file") +
                    "; check the path of the remnant's SVG or DXF");
  if (std::filesystem::file_size(path, ec) == 0 && !ec)
    throw Error(ExitCode::file_unreadable,
                "cannot read the remnant " + path +
                    ": the file is empty; give the SVG or DXF of the remnant's outline");
  if (!std::ifstream(path, std::ios::binary))
    throw Error(ExitCode::file_unreadable,
                "cannot read the remnant " + path +
                    ": the file cannot be opened; check that it is readable (its permissions)");
  detail::RemnantOutlines outlines =
      extension == ".svg" ? detail::read_svg_outlines(path) : detail::read_dxf_outlines(path);
  return detail::remnant_from_outlines(std::move(outlines), path);
}

}  // namespace crdbrd::layout
