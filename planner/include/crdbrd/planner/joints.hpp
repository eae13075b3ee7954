#pragma once
/// \file joints.hpp
/// §4.5 slits: where a board P sliding along d meets a board Q whose crossing line is parallel to
/// d, both get a half-slit of the crossing width (thickness + clearance for perpendicular boards),
/// meeting at the middle m of their overlap along the line. P's slit opens at P's leading (+d) end
/// of the overlap, Q's at its trailing end, so P slides onto Q until the slits' ends meet.
#include <string>

#include "crdbrd/planner/board.hpp"

namespace crdbrd {

struct JointParams {
  double thickness_mm = 3;
  double clearance_mm = 0;
  double min_connection_mm = 6;  ///< minimal overlap length along the line
};

struct Joint {
  bool ok = false;
  std::string reason;        ///< why not, when !ok
  double overlap_mm = 0;     ///< length of the overlap along the line
  double width_mm = 0;       ///< slit width
  Vec3 meet3;                ///< 3D point where the slits' ends meet (the pivot point c)
  Slit slit_p, slit_q;       ///< in P's and Q's (s,t)
  Region cut_p, cut_q;       ///< the slit rectangles to remove from P and Q
  /// Each board's side of the contact: half the minimal connection on either side of m.
  JointSide side_p, side_q;
  Vec2 p_origin, p_dir;      ///< the crossing line in P's (s,t); tau = dot(x - p_origin, p_dir)
  double lo = 0, m = 0, hi = 0;  ///< the overlap [lo, hi] and the slits' meeting point, as tau
};

/// Plans the joint of P (moving along d3, a unit 3D vector along the crossing line) with Q.
/// `p_material` is P's current material (P's frame). Fails (ok = false, reason set) when the
/// overlap is shorter than min_connection, or a slit would cross a contour more than once.
Joint plan_joint(const PlaneFrame& p_frame, const Region& p_material, const Board& q, Vec3 d3,
                 const JointParams& params);

/// Moves the slits' mouths to where the notches really leave the materials (a contour slanted
/// across a slit opens it beyond the centre line's exit). Call on the final joint, with the
/// materials it was planned on, before the cuts.
void locate_mouths(Joint& joint, const Region& p_material, const Region& q_material);

/// True when `material` still holds every joint side (material along each side's line from its
/// meeting point for at least keep_mm).
bool sides_intact(const Region& material, const std::vector<JointSide>& sides);

/// Applies a slit cut to a board's material. Returns false (board untouched) when the cut would
/// sever the board or leave a sliver thinner than `min_feature_mm`.
bool cut_slit(Region& material, const Region& cut, double min_feature_mm);

/// The connected part of `material` containing `keep` (empty when none does).
Region component_containing(const Region& material, Vec2 keep);

/// Removes slivers thinner than min_feature_mm and keeps the connected part containing `keep`.
/// Returns an empty region when `keep` is not in the material.
Region clean_part(const Region& material, Vec2 keep, double min_feature_mm);

}  // namespace crdbrd
