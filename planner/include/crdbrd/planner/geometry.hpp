#pragma once
/// \file geometry.hpp
/// Small value types for points, vectors and planes. All lengths in millimetres.
#include <array>
#include <cmath>

namespace crdbrd {

struct Vec3 {
  double x = 0, y = 0, z = 0;
  double& operator[](int i) { return i == 0 ? x : (i == 1 ? y : z); }
  double operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
  friend Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
  friend Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
  friend Vec3 operator-(Vec3 a) { return {-a.x, -a.y, -a.z}; }
  friend Vec3 operator*(double s, Vec3 a) { return {s * a.x, s * a.y, s * a.z}; }
  friend Vec3 operator*(Vec3 a, double s) { return s * a; }
  friend Vec3 operator/(Vec3 a, double s) { return {a.x / s, a.y / s, a.z / s}; }
  friend bool operator==(Vec3 a, Vec3 b) = default;
};

inline double dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3 cross(Vec3 a, Vec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double norm(Vec3 a) { return std::sqrt(dot(a, a)); }
inline Vec3 normalized(Vec3 a) { return a / norm(a); }

struct Vec2 {
  double x = 0, y = 0;
  friend Vec2 operator+(Vec2 a, Vec2 b) { return {a.x + b.x, a.y + b.y}; }
  friend Vec2 operator-(Vec2 a, Vec2 b) { return {a.x - b.x, a.y - b.y}; }
  friend Vec2 operator-(Vec2 a) { return {-a.x, -a.y}; }
  friend Vec2 operator*(double s, Vec2 a) { return {s * a.x, s * a.y}; }
  friend Vec2 operator*(Vec2 a, double s) { return s * a; }
  friend Vec2 operator/(Vec2 a, double s) { return {a.x / s, a.y / s}; }
  friend bool operator==(Vec2 a, Vec2 b) = default;
};
inline double dot(Vec2 a, Vec2 b) { return a.x * b.x + a.y * b.y; }
/// z of the 3D cross product: > 0 when b is counter-clockwise from a.
inline double cross(Vec2 a, Vec2 b) { return a.x * b.y - a.y * b.x; }
inline double norm(Vec2 a) { return std::sqrt(dot(a, a)); }
inline Vec2 normalized(Vec2 a) { return a / norm(a); }
inline Vec2 perp(Vec2 a) { return {-a.y, a.x}; }  ///< a rotated +90 degrees

/// The plane {p : dot(normal, p) == offset}, normal of unit length.
struct Plane {
  Vec3 normal{0, 0, 1};
  double offset = 0;
  double signed_distance(Vec3 p) const { return dot(normal, p) - offset; }
};

/// An orthonormal frame on a plane: 3D point = origin + s*u + t*v; normal = u x v.
struct PlaneFrame {
  Vec3 origin, u, v, normal;
  Vec3 to_3d(Vec2 st) const { return origin + st.x * u + st.y * v; }
  Vec2 to_2d(Vec3 p) const { return {dot(p - origin, u), dot(p - origin, v)}; }
  Vec2 direction_to_2d(Vec3 d) const { return {dot(d, u), dot(d, v)}; }
  Plane plane() const { return {normal, dot(normal, origin)}; }
};

/// A frame on `plane` whose u, v follow the coordinate axes where the plane is axis-aligned
/// (so axis-aligned pieces lay out upright), origin = projection of `near` onto the plane.
PlaneFrame make_frame(const Plane& plane, Vec3 near);

struct BBox3 {
  Vec3 min{1e300, 1e300, 1e300}, max{-1e300, -1e300, -1e300};
  void add(Vec3 p) {
    for (int i = 0; i < 3; ++i) {
      min[i] = std::fmin(min[i], p[i]);
      max[i] = std::fmax(max[i], p[i]);
    }
  }
  Vec3 center() const { return 0.5 * (min + max); }
  Vec3 size() const { return max - min; }
  bool empty() const { return min.x > max.x; }
};

}  // namespace crdbrd
