#pragma once
/// \file remnant_internal.hpp
/// What the remnant readers (remnant_svg.cpp, remnant_dxf.cpp) share with remnant.cpp.
#include <optional>
#include <string>
#include <vector>

#include "crdbrd/layout/remnant.hpp"

namespace crdbrd::layout::detail {

/// Curves are flattened to within this distance of the true curve.
inline constexpr double kRemnantFlatten_mm = 0.05;
/// Two ends this close are one point (an open path closing on itself, LINE/ARC chains).
inline constexpr double kRemnantJoin_mm = 0.01;

/// An axis-aligned rectangle, mm.
struct Box {
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};

/// What a reader found in a file, mm, y up.
struct RemnantOutlines {
  std::vector<Ring> rings;  ///< closed outlines, last point not repeated
  /// The sheet of a file crdbrd wrote (its page), when the file is one: see remnant.hpp.
  std::optional<Box> page;
};

/// The bin from a reader's outlines; `path` names the file in errors, the bin gets its file name.
NestBin remnant_from_outlines(RemnantOutlines outlines, const std::string& path);

RemnantOutlines read_svg_outlines(const std::string& path);
RemnantOutlines read_dxf_outlines(const std::string& path);

/// Appends the points of the elliptical arc centre + R(rotation) (rx cos t, ry sin t) for t from
/// start to start + sweep (radians, counter-clockwise for sweep > 0), without the start point and
/// with the end point, close to the true arc within tolerance (same units as the radii).
void append_elliptic_arc(std::vector<Vec2>& out, Vec2 centre, double rx, double ry,
                         double rotation_rad, double start_rad, double sweep_rad,
                         double tolerance);

/// A polyline whose ends meet within join as a closed ring (the repeated end dropped), or
/// nothing. Consecutive duplicate points are dropped.
std::optional<Ring> close_if_ends_meet(std::vector<Vec2> points, double join);

}  // namespace crdbrd::layout::detail
