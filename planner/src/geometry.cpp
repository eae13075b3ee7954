#include "crdbrd/planner/geometry.hpp"

namespace crdbrd {

PlaneFrame make_frame(const Plane& plane, Vec3 near) {
  PlaneFrame f;
  f.normal = normalized(plane.normal);
  f.origin = near - f.normal * plane.signed_distance(near);
  // u: the coordinate axis most perpendicular to the normal, made orthogonal. For a plane of
  // constant x this gives u = y, v = z; constant y: u = x... chosen so v points "up" (z) where it can.
  const Vec3 axes[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const double az = std::fabs(f.normal.z);
  Vec3 v_hint = az < 0.9 ? axes[2] : axes[1];  // up = +z unless the plane is (nearly) horizontal
  Vec3 u = cross(v_hint, f.normal);
  f.u = normalized(u);
  f.v = cross(f.normal, f.u);
  return f;
}

}  // namespace crdbrd
