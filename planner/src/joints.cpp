#include "crdbrd/planner/joints.hpp"

#include <algorithm>
#include <cmath>

namespace crdbrd {
namespace {

// Area lost by a morphological opening of radius r: what is thinner than 2r.
double thin_area(const Region& m, double r) { return area(m) - area(offset(offset(m, -r), r)); }

}  // namespace

Joint plan_joint(const PlaneFrame& pf, const Region& p_material, const Board& q, Vec3 d3,
                 const JointParams& jp) {
  Joint j;
  const CrossingLine lp = crossing_line(pf, q.frame.plane());
  if (lp.parallel) {
    j.reason = "parallel planes";
    return j;
  }
  const CrossingLine lq = crossing_line(q.frame, pf.plane());
  const Vec2 dp = normalized(pf.direction_to_2d(d3)), dq = normalized(q.frame.direction_to_2d(d3));
  // Common parameter tau along d3, measured from lp.origin3.
  const double q_shift = dot(lq.origin3 - lp.origin3, d3);
  const Vec2 p0 = pf.to_2d(lp.origin3);
  const auto ip = line_intervals(p_material, p0, dp);
  auto iq = line_intervals(q.material, lq.origin, dq);
  if (ip.empty() || iq.empty()) {
    j.reason = "the boards do not meet";
    return j;
  }
  for (auto& iv : iq) iv = {iv.first + q_shift, iv.second + q_shift};
  // P's slit runs from m to P's leading contour, Q's from Q's trailing contour to m: so m must lie
  // in P's last interval and in Q's first (each slit crosses its contour once).
  const auto [pa, pb] = ip.back();
  const auto [qa, qb] = iq.front();
  const double lo = std::max(pa, qa), hi = std::min(pb, qb);
  j.overlap_mm = hi - lo;
  if (hi - lo < jp.min_connection_mm) {
    j.reason = hi > lo ? "joint overlap shorter than the minimal connection" : "no slit can reach the joint";
    return j;
  }
  j.width_mm = 2 * crossing_half_width(jp.thickness_mm, lp.sin_angle) + jp.clearance_mm;
  if (j.width_mm <= 0) {
    j.reason = "slit width not positive (clearance too negative)";
    return j;
  }
  // Where the slits meet: the middle of the overlap, or, where a board is too thin there for
  // both walls of its slit, the nearest point (1 mm steps) that still leaves half the minimal
  // connection to either side. Both boards need both walls of their slits (and their own
  // material under the partner's notch) along half the connection, or the joint does not lock.
  // The walls lie just outside the slits and the material under the notch before m, so the
  // uncut boards tell.
  const double keep = 0.5 * jp.min_connection_mm, wall = 0.5 * j.width_mm + 0.01;
  const double mid = 0.5 * (lo + hi), room = std::max(0.0, 0.5 * (hi - lo) - keep);
  double m = mid;
  bool found = false;
  for (int k = 0; k <= 2 * static_cast<int>(room) + 1 && !found; ++k) {
    const double shift = (k % 2 ? 1 : -1) * std::ceil(0.5 * k);  // 0, +1, -1, +2, -2, ...
    if (std::fabs(shift) > room + 1e-9) continue;
    m = mid + shift;
    j.side_p = {q.id, p0 + m * dp, -dp, keep, wall};
    j.side_q = {0, lq.origin + (m - q_shift) * dq, dq, keep, wall};
    found = sides_intact(p_material, {j.side_p}) && sides_intact(q.material, {j.side_q});
  }
  if (!found) {
    j.reason = "a slit would lose a wall: a board is too thin at the joint";
    return j;
  }
  const double reach_p = region_radius(p_material, p0) + 1;
  const double reach_q = region_radius(q.material, lq.origin) + std::fabs(q_shift) + 1;
  j.cut_p = strip_region(p0, dp, 0.5 * j.width_mm, m, m + 2 * reach_p);
  j.cut_q = strip_region(lq.origin, dq, 0.5 * j.width_mm, m - q_shift - 2 * reach_q, m - q_shift);
  // Mouths where the centre line leaves the material; locate_mouths() refines them.
  j.slit_p = {q.id, p0 + pb * dp, p0 + m * dp, j.width_mm};
  j.slit_q = {0, lq.origin + (qa - q_shift) * dq, lq.origin + (m - q_shift) * dq, j.width_mm};
  j.meet3 = lp.origin3 + m * d3;
  j.p_origin = p0;
  j.p_dir = dp;
  j.lo = lo, j.m = m, j.hi = hi;
  j.ok = true;
  return j;
}

void locate_mouths(Joint& j, const Region& p_material, const Region& q_material) {
  // Each notch leaves its material at the farthest point of the removed part, out along the
  // slit: a contour slanted across a slit opens it beyond the centre line's exit.
  auto refine = [](Slit& slit, const Region& removed) {
    const Vec2 out = normalized(slit.mouth - slit.end);
    double ext = 0;
    for (const auto& poly : removed)
      for (Vec2 v : poly.outer) ext = std::max(ext, dot(v - slit.mouth, out));
    slit.mouth = slit.mouth + ext * out;
  };
  refine(j.slit_p, intersection(p_material, j.cut_p));
  refine(j.slit_q, intersection(q_material, j.cut_q));
}

bool sides_intact(const Region& material, const std::vector<JointSide>& sides) {
  auto holds = [&](Vec2 at, Vec2 dir, double keep) {
    for (auto [a, b] : line_intervals(material, at, dir))
      if (a <= 1e-3 && b >= keep - 1e-3) return true;
    return false;
  };
  for (const JointSide& side : sides) {
    if (!holds(side.at, side.dir, side.keep_mm)) return false;
    const Vec2 n = perp(side.dir) * side.wall_offset_mm;
    if (!holds(side.at + n, -side.dir, side.keep_mm) || !holds(side.at - n, -side.dir, side.keep_mm)) return false;
  }
  return true;
}

namespace {
// The neighbourhood of a cut: its bounding box grown by `margin` on every side.
Region window_around(const Region& cut, double margin) {
  double lo_x = 1e300, lo_y = 1e300, hi_x = -1e300, hi_y = -1e300;
  for (const auto& poly : cut)
    for (Vec2 v : poly.outer) {
      lo_x = std::min(lo_x, v.x), lo_y = std::min(lo_y, v.y);
      hi_x = std::max(hi_x, v.x), hi_y = std::max(hi_y, v.y);
    }
  lo_x -= margin, lo_y -= margin, hi_x += margin, hi_y += margin;
  return convex_region({{lo_x, lo_y}, {hi_x, lo_y}, {hi_x, hi_y}, {lo_x, hi_y}});
}
std::size_t opened_parts(const Region& m, double r) { return offset(offset(m, -r), r).size(); }
}  // namespace

bool cut_slit(Region& material, const Region& cut, double min_feature_mm) {
  Region res = difference(material, cut);
  if (res.size() != 1) return false;
  const Region touched = intersection(cut, material);
  if (touched.empty()) return true;  // the cut misses the board: nothing changes
  // Necks and thin walls can only appear next to the cut: compare the neighbourhood before and
  // after. A cut that leaves a neck thinner than min_feature splits the opened neighbourhood into
  // more parts; a thin wall along the slit shows as more area lost to the opening.
  const double r = 0.5 * min_feature_mm;
  const Region before = intersection(material, window_around(touched, 4 * r));
  const Region after = difference(before, cut);
  if (opened_parts(after, r) > opened_parts(before, r)) return false;
  if (thin_area(after, r) > thin_area(before, r) + 8 * r * r + 1e-3) return false;
  material = std::move(res);
  return true;
}

Region component_containing(const Region& material, Vec2 keep) {
  for (const auto& poly : material)
    if (contains(poly, keep)) return {poly};
  return {};
}

Region clean_part(const Region& material, Vec2 keep, double min_feature_mm) {
  Region comp = component_containing(material, keep);
  if (comp.empty()) return {};
  const double r = 0.5 * min_feature_mm;
  Region core = component_containing(offset(comp, -r), keep);
  if (core.empty()) return {};
  Region grown = offset(core, r + 2 * kPolygonResolution_mm);
  return component_containing(intersection(comp, grown), keep);
}

}  // namespace crdbrd
