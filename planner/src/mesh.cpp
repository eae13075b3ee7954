// Mesh measurements: bounding box, surface area, signed volume.
#include "crdbrd/planner/mesh.hpp"

namespace crdbrd {

BBox3 Mesh::bounds() const {
  BBox3 box;
  for (const Vec3& v : vertices) box.add(v);
  return box;
}

double Mesh::surface_area() const {
  double area = 0;
  for (const auto& t : triangles) {
    const Vec3 a = vertices[t[0]], b = vertices[t[1]], c = vertices[t[2]];
    area += norm(cross(b - a, c - a));
  }
  return 0.5 * area;
}

double Mesh::volume() const {
  // Divergence theorem: sum of signed tetrahedra (origin, a, b, c). Taken relative to the first
  // vertex rather than the origin, which gives the same result for a closed mesh with less
  // cancellation when the mesh lies far from the origin.
  if (vertices.empty()) return 0;
  const Vec3 o = vertices.front();
  double six_v = 0;
  for (const auto& t : triangles) {
    const Vec3 a = vertices[t[0]] - o, b = vertices[t[1]] - o, c = vertices[t[2]] - o;
    six_v += dot(a, cross(b, c));
  }
  return six_v / 6.0;
}

}  // namespace crdbrd
