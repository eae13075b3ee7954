#include "surface_distance.hpp"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>

#include <vector>

namespace crdbrd::detail {

using K = CGAL::Simple_cartesian<double>;
using Triangle = K::Triangle_3;
using Iterator = std::vector<Triangle>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<K, Iterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>>;

struct SurfaceDistance::Impl {
  std::vector<Triangle> triangles;
  Tree tree;
};

SurfaceDistance::SurfaceDistance(const Mesh& mesh) : impl_(std::make_unique<Impl>()) {
  auto P = [&](std::uint32_t i) {
    const Vec3 v = mesh.vertices[i];
    return K::Point_3(v.x, v.y, v.z);
  };
  impl_->triangles.reserve(mesh.triangles.size());
  for (const auto& t : mesh.triangles) {
    Triangle tri(P(t[0]), P(t[1]), P(t[2]));
    if (!tri.is_degenerate()) impl_->triangles.push_back(tri);
  }
  impl_->tree.insert(impl_->triangles.begin(), impl_->triangles.end());
  impl_->tree.build();
}

SurfaceDistance::~SurfaceDistance() = default;

double SurfaceDistance::along(Vec3 p, Vec3 dir, double none) const {
  const K::Ray_3 ray(K::Point_3(p.x, p.y, p.z), K::Vector_3(dir.x, dir.y, dir.z));
  auto hit = impl_->tree.first_intersection(ray);
  if (!hit) return none;
  if (const K::Point_3* q = boost::get<K::Point_3>(&hit->first)) {
    const double dx = q->x() - p.x, dy = q->y() - p.y, dz = q->z() - p.z;
    return std::sqrt(dx * dx + dy * dy + dz * dz);
  }
  if (const K::Segment_3* s = boost::get<K::Segment_3>(&hit->first)) {
    const K::Point_3 q = s->source();
    return std::sqrt(CGAL::squared_distance(q, K::Point_3(p.x, p.y, p.z)));
  }
  return none;
}

}  // namespace crdbrd::detail
