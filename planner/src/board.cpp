#include "crdbrd/planner/board.hpp"

#include <algorithm>
#include <cmath>

namespace crdbrd {

namespace {
// Below this |sin| between two planes they are treated as parallel (about 2.9 degrees).
constexpr double kParallelSin = 0.05;
}  // namespace

CrossingLine crossing_line(const PlaneFrame& host, const Plane& other) {
  CrossingLine L;
  const Vec3 n1 = host.normal, n2 = other.normal;
  const double d1 = dot(n1, host.origin), d2 = other.offset;
  const Vec3 x = cross(n1, n2);
  const double s = norm(x), c = dot(n1, n2);
  L.sin_angle = s;
  if (s < kParallelSin) {
    L.parallel = true;
    L.plane_gap_mm = (c > 0 ? 1.0 : -1.0) * d2 - d1;
    return L;
  }
  L.dir3 = x / s;
  L.origin3 = ((d1 - d2 * c) * n1 + (d2 - d1 * c) * n2) / (1 - c * c);
  L.origin = host.to_2d(L.origin3);
  L.dir = normalized(host.direction_to_2d(L.dir3));
  L.toward_front = normalized(host.direction_to_2d(n2));
  return L;
}

double crossing_half_width(double thickness_mm, double sin_angle) {
  const double s = std::max(sin_angle, kParallelSin);
  const double cot = std::sqrt(std::max(0.0, 1 - s * s)) / s;
  return 0.5 * thickness_mm / s + 0.5 * thickness_mm * cot;
}

double region_radius(const Region& region, Vec2 p) {
  double r = 0;
  for (const auto& poly : region)
    for (Vec2 v : poly.outer) r = std::max(r, norm(v - p));
  return r;
}

namespace {

bool is_convex(const Ring& r) {  // counter-clockwise ring
  const std::size_t n = r.size();
  for (std::size_t i = 0; i < n; ++i)
    if (cross(r[(i + 1) % n] - r[i], r[(i + 2) % n] - r[(i + 1) % n]) < -1e-12) return false;
  return true;
}

}  // namespace

Region footprint(const Board& other, const PlaneFrame& host, double thickness_mm, double gap_mm) {
  const CrossingLine L = crossing_line(host, other.frame.plane());
  if (L.parallel) {
    // (Nearly) parallel: they meet only where other's board comes within a thickness of host's
    // plane; nearly parallel planes can do that far from where their offsets are measured, so
    // the test uses other's vertices, and the footprint is all of other, projected (conservative).
    const Plane hp = host.plane();
    double lo = 1e300, hi = -1e300;
    for (const auto& poly : other.material)
      for (Vec2 v : poly.outer) {
        const double d = hp.signed_distance(other.frame.to_3d(v));
        lo = std::min(lo, d), hi = std::max(hi, d);
      }
    const double reach = thickness_mm + gap_mm - 1e-9;
    if (lo >= reach || hi <= -reach) return {};
    std::vector<Ring> rings;
    for (const auto& poly : other.material) {
      Ring r;
      for (Vec2 v : poly.outer) r.push_back(host.to_2d(other.frame.to_3d(v)));
      rings.push_back(r);
      for (const auto& h : poly.holes) {
        Ring hr;
        for (Vec2 v : h) hr.push_back(host.to_2d(other.frame.to_3d(v)));
        rings.push_back(hr);
      }
    }
    return offset(region_from_rings(rings), gap_mm);
  }
  // The strip of other's plane whose board (with its own thickness) reaches into host's slab:
  // around the line host ∩ other, as seen in other's coordinates. A mid-plane point at distance
  // x from the line is x*sin from host's plane, and other's faces are t/2*|cos| nearer, so the
  // half-width is (t/2)(1 + |cos|)/sin — the crossing half-width, by symmetry (plus the gap).
  const CrossingLine M = crossing_line(other.frame, host.plane());
  const double reach = region_radius(other.material, M.origin) + 1;
  const double hw = crossing_half_width(thickness_mm, L.sin_angle) + gap_mm;
  const Region in_slab = intersection(other.material, strip_region(M.origin, M.dir, hw, -reach, reach));
  // Each connected part spans an interval along the line; in host's plane that interval, widened
  // to the crossing width, is where other's board meets host's board.
  std::vector<Region> rects;
  for (const auto& part : in_slab) {
    double lo = 1e300, hi = -1e300;
    for (Vec2 v : part.outer) {
      const double tau = dot(other.frame.to_3d(v) - L.origin3, L.dir3);
      lo = std::min(lo, tau);
      hi = std::max(hi, tau);
    }
    rects.push_back(strip_region(L.origin, L.dir, hw, lo - gap_mm, hi + gap_mm));
  }
  return rects.size() == 1 ? rects[0] : unite_all(rects);
}

Region sweep_shadow(const Region& fp, Vec2 d, double reach_mm) {
  if (fp.empty()) return {};
  const Vec2 v = reach_mm * d;
  std::vector<Ring> rings;
  auto add_ring = [&](const Ring& r) {
    rings.push_back(r);
    Ring moved = r;
    for (Vec2& p : moved) p = p + v;
    rings.push_back(moved);
    const std::size_t n = r.size();
    for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
      Ring quad = {r[j], r[i], r[i] + v, r[j] + v};
      if (signed_area(quad) < 0) std::reverse(quad.begin(), quad.end());
      if (std::fabs(signed_area(quad)) > 1e-12) rings.push_back(quad);
    }
  };
  std::vector<Vec2> hull_points;
  for (const auto& poly : fp) {
    Ring outer = poly.outer;
    if (signed_area(outer) < 0) std::reverse(outer.begin(), outer.end());
    if (is_convex(outer)) {
      // The sweep of a convex ring is the hull of it and its translate.
      hull_points = outer;
      for (Vec2 p : outer) hull_points.push_back(p + v);
      for (auto& h : convex_region(hull_points)) rings.push_back(h.outer);
    } else {
      add_ring(outer);  // holes of an obstacle do not let a board through: fill them
    }
  }
  return region_from_rings(rings, false);  // an obstacle, only ever subtracted
}

}  // namespace crdbrd
