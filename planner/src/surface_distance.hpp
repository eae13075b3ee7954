#pragma once
// Ray distances from points to the mesh surface (CGAL AABB tree, kept out of every header).
#include <memory>

#include "crdbrd/planner/mesh.hpp"

namespace crdbrd::detail {

class SurfaceDistance {
 public:
  explicit SurfaceDistance(const Mesh& mesh);
  ~SurfaceDistance();
  /// Distance along +dir (unit) from p to the first surface hit; `none` when nothing is hit.
  double along(Vec3 p, Vec3 dir, double none) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace crdbrd::detail
