#pragma once
/// \file board.hpp
/// A board during construction and the geometry between two boards: the line where their planes
/// cross, one board's footprint in the other's plane (with both thicknesses), and the sweep shadow
/// of a footprint along an insertion direction. All in millimetres.
#include <cstdint>
#include <optional>
#include <vector>

#include "crdbrd/planner/design.hpp"
#include "crdbrd/planner/geometry.hpp"
#include "crdbrd/planner/polygon.hpp"

namespace crdbrd {

/// One board's part in holding a joint. From the slits' meeting point `at` (s,t), the board
/// must keep material for `keep_mm` along the crossing line in `dir` (where the partner's notch
/// holds it), and along both walls of its own slit in -dir, `wall_offset_mm` to either side
/// (where it holds the partner). Otherwise the boards touch over less than the minimal
/// connection and the joint loosens.
struct JointSide {
  int partner = 0;
  Vec2 at, dir;
  double keep_mm = 0;
  double wall_offset_mm = 0;
};

/// A piece placed in an intermediate model (what becomes a design Piece).
struct Board {
  int id = 0;
  int candidate = -1;             ///< index into the candidate list
  int plane_index = -1;
  PlaneFrame frame;
  Region material;                ///< (s,t) region, slits cut out; one connected component
  std::optional<int> pivot;
  std::optional<Vec2> direction;  ///< unit, in (s,t)
  Vec3 pivot_point;               ///< c (§4.2), 3D
  std::vector<Slit> slits;
  std::vector<JointSide> joint_sides;  ///< its sides of its joints: later cuts must leave them
  std::uint64_t version = 0;      ///< changes whenever material does (keys the planner's caches)
};

/// The line where plane `other` crosses the plane of `host`, in host's (s,t) coordinates.
struct CrossingLine {
  bool parallel = false;     ///< planes (nearly) parallel: no line
  double plane_gap_mm = 0;   ///< for parallel planes, signed distance of other from host
  Vec2 origin;               ///< a point of the line (s,t)
  Vec2 dir;                  ///< unit direction in (s,t): host.direction_to_2d(dir3)
  Vec3 origin3, dir3;        ///< the same line in 3D; dir3 = normalize(host.normal x other.normal)
  Vec2 toward_front;         ///< unit (s,t) normal of the line pointing to other's positive side
  double sin_angle = 0;      ///< |sin| of the angle between the planes
};
CrossingLine crossing_line(const PlaneFrame& host, const Plane& other);

/// Half-width (mm) across the crossing line, in host's plane, of the region where two boards of
/// `thickness_mm` at angle asin(sin_angle) meet: t/2/sin + t/2*|cot|; t/2 when perpendicular.
double crossing_half_width(double thickness_mm, double sin_angle);

/// The part of board `other`'s solid that meets the slab of a board on `host` (both of
/// `thickness_mm`), projected into host's (s,t) plane and grown by `gap_mm`. Empty when the
/// boards can never meet (parallel planes at least a thickness apart).
Region footprint(const Board& other, const PlaneFrame& host, double thickness_mm, double gap_mm);

/// The shadow of `footprint` along the unit insertion direction d (s,t): footprint swept from
/// 0 to `reach_mm` along +d. Material of a board that moves along +d into place must avoid the
/// shadows of the earlier boards (it would have passed through them).
Region sweep_shadow(const Region& footprint, Vec2 d, double reach_mm);

/// Largest distance (mm) of any vertex of `region` from `p` — a reach for sweep_shadow.
double region_radius(const Region& region, Vec2 p);

}  // namespace crdbrd
