// Plane-quality sampling (§6.2). See quality.hpp for the measure; this file is the machinery:
// a layered-depth rasterizer per direction, the tent-function accumulation over offsets, the
// surface coverage cells and the lazy greedy selection.
#include "crdbrd/planner/quality.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <queue>
#include <string>

#include "crdbrd/planner/error.hpp"
#include "parallel.hpp"

namespace crdbrd {

std::vector<Vec3> saff_kuijlaars_points(int count) {
  if (count < 1) throw Error(ExitCode::usage, "the number of plane normals must be at least 1");
  std::vector<Vec3> out;
  out.reserve(static_cast<std::size_t>(count));
  if (count == 1) return {Vec3{0, 0, 1}};
  const double pi = 3.14159265358979323846;
  double phi = 0;
  for (int k = 0; k < count; ++k) {
    const double h = -1 + 2.0 * k / (count - 1);
    const double theta = std::acos(std::clamp(h, -1.0, 1.0));
    if (k == 0 || k == count - 1) phi = 0;
    else phi = std::fmod(phi + 3.6 / std::sqrt(static_cast<double>(count)) / std::sqrt(1 - h * h), 2 * pi);
    out.push_back({std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), h});
  }
  return out;
}

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

/// One surface crossing of a pixel's ray.
struct Fragment {
  float t;              ///< depth along the direction, from the centre's plane (mm)
  std::uint32_t elem;   ///< the surface element hit (a part of a triangle, see Impl)
  bool exit;            ///< the ray leaves the solid here (surface normal along the direction)
};

/// Every pixel's crossings, sorted by depth: pixel p's are frags[start[p] .. start[p+1]).
struct LayeredImage {
  int res = 0;
  double pixel = 0;      ///< mm
  Vec3 u, v, n;          ///< image axes and the direction
  std::vector<std::uint32_t> start;
  std::vector<Fragment> frags;
};

/// Orthonormal image axes for a direction (u × v = n).
void image_axes(Vec3 n, Vec3& u, Vec3& v) {
  const double ax = std::fabs(n.x), ay = std::fabs(n.y), az = std::fabs(n.z);
  Vec3 a = ax <= ay && ax <= az ? Vec3{1, 0, 0} : (ay <= az ? Vec3{0, 1, 0} : Vec3{0, 0, 1});
  u = normalized(cross(a, n));
  v = cross(n, u);
}

/// Scratch memory of one thread's rasterization.
struct Projected {
  std::int32_t x, y;  ///< image position, 1/256 pixel
  float t;            ///< depth
};
struct Scratch {
  std::vector<Projected> P;
  std::vector<std::pair<std::uint32_t, Fragment>> raw;
  std::vector<std::uint32_t> count;
};

}  // namespace

struct QualityField::Impl {
  std::vector<Vec3> vertices;                       // relative to the centre
  std::vector<std::array<std::uint32_t, 3>> tris;
  std::vector<Vec3> face_normal;                    // unit, outward
  Vec3 centre;
  double radius = 0, pixel = 0;
  int res = 0;
  // Coverage lives on surface elements of about a pixel: each triangle gets a grid of square
  // cells in its own plane, along its longest edge (a small triangle is one cell). Local
  // coordinates: the longest edge's first vertex at (0, 0), its second at (bx, 0), the third at
  // (cx, cy) with 0 ≤ cx ≤ bx and cy ≥ 0 (the angles at the longest edge are acute).
  struct ElemGrid {
    std::uint32_t base = 0;
    std::uint16_t nx = 1, ny = 1;
    std::uint8_t rot = 0;  // the longest edge runs from vertex rot to rot + 1
    float bx = 0, cx = 0, cy = 0;
  };
  std::vector<ElemGrid> grid;
  double cell = 0;
  std::vector<std::uint32_t> elem_tri;
  std::vector<Vec3> elem_centre;  // centroid of cell ∩ triangle
  std::vector<float> elem_area;   // area of cell ∩ triangle (0: outside)
  std::vector<std::uint8_t> covered;  // per element
  bool any_covered = false;
  double surface_area = 0;

  /// The element of triangle t at barycentric weights (of its vertices 0, 1, 2).
  std::uint32_t element(std::size_t t, double w0, double w1, double w2) const {
    const ElemGrid& g = grid[t];
    if (g.nx == 1 && g.ny == 1) return g.base;
    const double w[3] = {w0, w1, w2};
    const double wb = w[(g.rot + 1) % 3], wc = w[(g.rot + 2) % 3];
    const double x = (wb * g.bx + wc * g.cx) / cell, y = wc * g.cy / cell;
    const int i = std::clamp(static_cast<int>(x), 0, g.nx - 1), j = std::clamp(static_cast<int>(y), 0, g.ny - 1);
    return g.base + static_cast<std::uint32_t>(j * g.nx + i);
  }

  void rasterize(Vec3 n, int image_res, LayeredImage& img, Scratch& s) const;
  /// A plane's offset along its unit normal from the centre (the plane: normal·x = offset).
  double offset_from_centre(const Plane& plane) const {
    return plane.offset / norm(plane.normal) - dot(normalized(plane.normal), centre);
  }
  /// The pixel of image point (pu, pv) (mm from the centre along u, v); false outside the image.
  bool pixel_at(const LayeredImage& img, double pu, double pv, std::size_t& p) const {
    const long i = static_cast<long>(std::floor((pu + radius) / img.pixel));
    const long j = static_cast<long>(std::floor((pv + radius) / img.pixel));
    if (i < 0 || j < 0 || i >= img.res || j >= img.res) return false;
    p = static_cast<std::size_t>(j) * static_cast<std::size_t>(img.res) + static_cast<std::size_t>(i);
    return true;
  }
  /// The inside interval [a, b] of pixel p that holds depth o; false when o is outside the solid.
  static bool interval_at(const LayeredImage& img, std::size_t p, double o, float& a, float& b) {
    int w = 0;
    float enter = 0;
    for (std::uint32_t q = img.start[p]; q < img.start[p + 1]; ++q) {
      const Fragment& fr = img.frags[q];
      if (!fr.exit) {
        if (w++ == 0) enter = fr.t;
      } else if (w > 0 && --w == 0 && enter <= o && o <= fr.t) {
        a = enter, b = fr.t;
        return true;
      }
    }
    return false;
  }
  /// The terms of the plane at offset o (from the centre) of the direction img was made for.
  PlaneQualityTerms terms_on(const LayeredImage& img, double o) const;
  bool visible(const Fragment& f) const { return !any_covered || !covered[f.elem]; }
  double shade(const LayeredImage& img, const Fragment& f) const {
    const double c = dot(img.n, face_normal[elem_tri[f.elem]]);
    return std::max(0.0, f.exit ? c : -c);
  }
  /// Calls f(i, j, entry, exit) for every inside interval of every pixel.
  template <class F>
  static void for_intervals(const LayeredImage& img, F&& f) {
    for (int j = 0; j < img.res; ++j)
      for (int i = 0; i < img.res; ++i) {
        const std::size_t p = static_cast<std::size_t>(j) * img.res + i;
        int w = 0;
        const Fragment* enter = nullptr;
        for (std::uint32_t q = img.start[p]; q < img.start[p + 1]; ++q) {
          const Fragment& fr = img.frags[q];
          if (!fr.exit) {
            if (w++ == 0) enter = &fr;
          } else if (w > 0 && --w == 0) {
            if (fr.t > enter->t) f(i, j, *enter, fr);
          }
        }
      }
  }
  void evaluate_grid(Vec3 n, double o0, double step, int count, double* out, Scratch& s, LayeredImage& img) const;
};

namespace {
thread_local Scratch tl_scratch;
thread_local LayeredImage tl_image;
}  // namespace

void QualityField::Impl::rasterize(Vec3 n, int image_res, LayeredImage& img, Scratch& s) const {
  img.res = image_res;
  img.pixel = 2 * radius / image_res;
  img.n = n;
  image_axes(n, img.u, img.v);
  const std::size_t nv = vertices.size();
  s.P.resize(nv);
  const double scale = 256.0 / img.pixel;
  const Vec3 su = scale * img.u, sv = scale * img.v;
  const double shift = radius * scale + 0.5;  // + 0.5 and truncation: rounding (|p| ≤ radius, so ≥ 0)
  for (std::size_t k = 0; k < nv; ++k) {
    const Vec3& p = vertices[k];
    s.P[k] = {static_cast<std::int32_t>(dot(p, su) + shift), static_cast<std::int32_t>(dot(p, sv) + shift),
              static_cast<float>(dot(p, n))};
  }
  s.raw.clear();
  const std::int64_t last = image_res - 1;
  for (std::size_t t = 0; t < tris.size(); ++t) {
    const Projected& A = s.P[tris[t][0]];
    const Projected& B = s.P[tris[t][1]];
    const Projected& C = s.P[tris[t][2]];
    std::int64_t x0 = A.x, y0 = A.y, x1 = B.x, y1 = B.y, x2 = C.x, y2 = C.y;
    // Pixel centres are at 256 i + 128.
    const std::int64_t minx = std::min({x0, x1, x2}), maxx = std::max({x0, x1, x2});
    const std::int64_t miny = std::min({y0, y1, y2}), maxy = std::max({y0, y1, y2});
    std::int64_t i0 = (minx - 128 + 255) >> 8, i1 = (maxx - 128) >> 8;
    std::int64_t j0 = (miny - 128 + 255) >> 8, j1 = (maxy - 128) >> 8;
    if (i0 > i1 || j0 > j1) continue;  // no pixel centre in the bounding box
    i0 = std::max<std::int64_t>(i0, 0), j0 = std::max<std::int64_t>(j0, 0);
    i1 = std::min(i1, last), j1 = std::min(j1, last);
    if (i0 > i1 || j0 > j1) continue;
    std::int64_t area2 = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0);
    if (area2 == 0) continue;  // edge-on: the rays pass through its neighbours
    const bool exit = area2 > 0;  // u × v = n: counter-clockwise on the image = normal along n
    float t0 = A.t, t1 = B.t, t2 = C.t;
    if (!exit) {  // make it counter-clockwise for the edge functions
      std::swap(x1, x2), std::swap(y1, y2), std::swap(t1, t2);
      area2 = -area2;
    }
    const bool single = grid[t].nx == 1 && grid[t].ny == 1;
    // Edge (p -> q) owns its boundary pixels when it points up, or left when horizontal: exactly
    // one of two triangles sharing an edge (which run it in opposite directions) takes them.
    auto bias = [](std::int64_t dx, std::int64_t dy) { return (dy > 0 || (dy == 0 && dx < 0)) ? 0 : -1; };
    const std::int64_t b01 = bias(x1 - x0, y1 - y0), b12 = bias(x2 - x1, y2 - y1), b20 = bias(x0 - x2, y0 - y2);
    const double inv = 1.0 / static_cast<double>(area2);
    for (std::int64_t j = j0; j <= j1; ++j) {
      const std::int64_t py = j * 256 + 128;
      // On this row every edge function is linear in px: the span of pixel centres where all
      // three can hold is found directly (in doubles, widened by a pixel each side; the exact
      // integer test below decides), so a long thin triangle visits its few pixels, not its
      // whole bounding box.
      std::int64_t lo = i0, hi = i1;
      auto clip_span = [&](std::int64_t ax, std::int64_t ay, std::int64_t bx, std::int64_t by, std::int64_t b) {
        const std::int64_t d = by - ay;
        const std::int64_t c = (bx - ax) * (py - ay) + d * ax + b;  // e(px) + bias = c - d px
        if (d == 0) {
          if (c < 0) hi = lo - 1;
          return;
        }
        const double at = (static_cast<double>(c) / static_cast<double>(d) - 128) * (1.0 / 256);  // e = 0 here (in i)
        if (d > 0) hi = std::min(hi, static_cast<std::int64_t>(std::floor(at)) + 1);
        else lo = std::max(lo, static_cast<std::int64_t>(std::ceil(at)) - 1);
      };
      if (i1 - i0 > 2) {
        clip_span(x0, y0, x1, y1, b01);
        clip_span(x1, y1, x2, y2, b12);
        clip_span(x2, y2, x0, y0, b20);
      }
      for (std::int64_t i = lo; i <= hi; ++i) {
        const std::int64_t px = i * 256 + 128;
        const std::int64_t e01 = (x1 - x0) * (py - y0) - (y1 - y0) * (px - x0);
        const std::int64_t e12 = (x2 - x1) * (py - y1) - (y2 - y1) * (px - x1);
        const std::int64_t e20 = (x0 - x2) * (py - y2) - (y0 - y2) * (px - x2);
        if (e01 + b01 < 0 || e12 + b12 < 0 || e20 + b20 < 0) continue;
        // Barycentric weights: vertex 0 by the opposite edge 12, and so on.
        const double w0 = e12 * inv, w1 = e20 * inv, w2 = e01 * inv;
        const float depth = static_cast<float>(w0 * t0 + w1 * t1 + w2 * t2);
        // Weights of the triangle's own vertices b and c (swapped above for back faces).
        const std::uint32_t elem = single ? grid[t].base : (exit ? element(t, w0, w1, w2) : element(t, w0, w2, w1));
        s.raw.push_back({static_cast<std::uint32_t>(j * image_res + i), Fragment{depth, elem, exit}});
      }
    }
  }
  // Counting sort by pixel, then by depth within each pixel (entries before exits on ties, so a
  // zero-thickness touch opens and closes an empty interval).
  const std::size_t pixels = static_cast<std::size_t>(image_res) * image_res;
  s.count.assign(pixels + 1, 0);
  for (const auto& r : s.raw) ++s.count[r.first + 1];
  for (std::size_t p = 0; p < pixels; ++p) s.count[p + 1] += s.count[p];
  img.start.assign(s.count.begin(), s.count.end());
  img.frags.resize(s.raw.size());
  for (const auto& r : s.raw) img.frags[s.count[r.first]++] = r.second;
  for (std::size_t p = 0; p < pixels; ++p) {
    auto* b = img.frags.data() + img.start[p];
    auto* e = img.frags.data() + img.start[p + 1];
    if (e - b < 2) continue;
    std::sort(b, e, [](const Fragment& l, const Fragment& r) {
      if (l.t != r.t) return l.t < r.t;
      if (l.exit != r.exit) return !l.exit;
      return l.elem < r.elem;
    });
  }
}

void QualityField::Impl::evaluate_grid(Vec3 n, double o0, double step, int count, double* out, Scratch& s,
                                       LayeredImage& img) const {
  rasterize(n, res, img, s);
  // μ(o) = Σ tents; a tent of height w on [a, b] is k·(ramp(o−a) − 2 ramp(o−m) + ramp(o−b)) with
  // k = 2w/(b−a). Σ k·ramp(o_j − c) = o_j·Σk − Σk·c over the ramps that started before o_j.
  std::vector<double> A(static_cast<std::size_t>(count) + 1, 0.0), B(static_cast<std::size_t>(count) + 1, 0.0);
  const double last = o0 + (count - 1) * step;
  const double pixel_area = img.pixel * img.pixel;
  auto ramp = [&](double c, double k) {
    long j = c < o0 ? 0 : static_cast<long>(std::floor((c - o0) / step)) + 1;
    if (j >= count) return;
    A[static_cast<std::size_t>(j)] += k;
    B[static_cast<std::size_t>(j)] += k * c;
  };
  for_intervals(img, [&](int i, int j, const Fragment& in, const Fragment& outf) {
    const double a = in.t, b = outf.t;
    if (b < o0 || a > last) return;
    const double vb = visible(in) ? shade(img, in) : 0.0;
    const double vf = visible(outf) ? shade(img, outf) : 0.0;
    const double w = pixel_area * 0.5 * (vb + vf);
    if (w <= 0) return;
    const double k = 2 * w / (b - a);
    ramp(a, k);
    ramp(0.5 * (a + b), -2 * k);
    ramp(b, k);
  });
  double sa = 0, sb = 0;
  for (int j = 0; j < count; ++j) {
    sa += A[static_cast<std::size_t>(j)];
    sb += B[static_cast<std::size_t>(j)];
    out[j] = std::max(0.0, (o0 + j * step) * sa - sb);
  }
}

QualityField::QualityField(const Mesh& mesh, int resolution) : impl_(std::make_unique<Impl>()) {
  if (mesh.triangles.empty()) throw Error(ExitCode::usage, "plane-quality sampling needs a mesh with triangles");
  if (resolution < 8 || resolution > 1024)
    throw Error(ExitCode::usage, "plane-quality resolution must be 8..1024 pixels, got " + std::to_string(resolution));
  Impl& m = *impl_;
  m.res = resolution;
  m.centre = mesh.bounds().center();
  for (const Vec3& p : mesh.vertices) {
    m.vertices.push_back(p - m.centre);
    m.radius = std::max(m.radius, norm(p - m.centre));
  }
  m.radius = std::max(m.radius * (1 + 1e-6), 1e-6);
  m.pixel = 2 * m.radius / resolution;
  m.tris = mesh.triangles;
  m.face_normal.resize(m.tris.size());
  for (std::size_t t = 0; t < m.tris.size(); ++t) {
    const Vec3 a = m.vertices[m.tris[t][0]], b = m.vertices[m.tris[t][1]], c = m.vertices[m.tris[t][2]];
    Vec3 nrm = cross(b - a, c - a);
    const double len = norm(nrm);
    m.face_normal[t] = len > 0 ? nrm / len : Vec3{0, 0, 1};
  }
  // Surface elements of about a pixel, but at most about 4 million of them (a cell's grid over a
  // triangle's bounding rectangle holds up to twice its area).
  double total_area = 0;
  for (std::size_t t = 0; t < m.tris.size(); ++t) {
    const Vec3 a = m.vertices[m.tris[t][0]], b = m.vertices[m.tris[t][1]], c = m.vertices[m.tris[t][2]];
    total_area += 0.5 * norm(cross(b - a, c - a));
  }
  m.surface_area = total_area;
  m.cell = std::max(m.pixel, std::sqrt(2 * total_area / 4e6));
  m.grid.resize(m.tris.size());
  std::vector<Vec2> poly, next;
  for (std::size_t t = 0; t < m.tris.size(); ++t) {
    Impl::ElemGrid& g = m.grid[t];
    g.base = static_cast<std::uint32_t>(m.elem_tri.size());
    const Vec3 p[3] = {m.vertices[m.tris[t][0]], m.vertices[m.tris[t][1]], m.vertices[m.tris[t][2]]};
    const double area = 0.5 * norm(cross(p[1] - p[0], p[2] - p[0]));
    int rot = 0;
    for (int r = 1; r < 3; ++r)
      if (norm(p[(r + 1) % 3] - p[r]) > norm(p[(rot + 1) % 3] - p[rot])) rot = r;
    const Vec3 a = p[rot], b = p[(rot + 1) % 3], c = p[(rot + 2) % 3];
    const double bx = norm(b - a);
    if (!(area > 0) || !(bx > 0)) {  // degenerate: one element of no area
      m.elem_tri.push_back(static_cast<std::uint32_t>(t));
      m.elem_centre.push_back((a + b + c) / 3);
      m.elem_area.push_back(0.0f);
      continue;
    }
    const Vec3 ex = (b - a) / bx;
    const double cx = std::clamp(dot(c - a, ex), 0.0, bx);
    const Vec3 fy = normalized((c - a) - dot(c - a, ex) * ex);
    const double cy = dot(c - a, fy);
    g.rot = static_cast<std::uint8_t>(rot);
    g.bx = static_cast<float>(bx), g.cx = static_cast<float>(cx), g.cy = static_cast<float>(cy);
    g.nx = static_cast<std::uint16_t>(std::clamp(static_cast<int>(std::ceil(bx / m.cell)), 1, 65535));
    g.ny = static_cast<std::uint16_t>(std::clamp(static_cast<int>(std::ceil(cy / m.cell)), 1, 65535));
    if (g.nx == 1 && g.ny == 1) {
      m.elem_tri.push_back(static_cast<std::uint32_t>(t));
      m.elem_centre.push_back((a + b + c) / 3);
      m.elem_area.push_back(static_cast<float>(area));
      continue;
    }
    // Each cell clipped by the triangle's three edges (counter-clockwise in local coordinates).
    const Vec2 tri[3] = {{0, 0}, {bx, 0}, {cx, cy}};
    for (int j = 0; j < g.ny; ++j)
      for (int i = 0; i < g.nx; ++i) {
        const double x0 = i * m.cell, y0 = j * m.cell, x1 = x0 + m.cell, y1 = y0 + m.cell;
        poly = {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
        for (int e = 0; e < 3 && !poly.empty(); ++e) {
          const Vec2 q0 = tri[e], q1 = tri[(e + 1) % 3];
          auto side = [&](Vec2 v) { return cross(q1 - q0, v - q0); };
          next.clear();
          for (std::size_t k = 0; k < poly.size(); ++k) {
            const Vec2 u = poly[k], v = poly[(k + 1) % poly.size()];
            const double su = side(u), sv = side(v);
            if (su >= 0) next.push_back(u);
            if ((su >= 0) != (sv >= 0)) next.push_back(u + (su / (su - sv)) * (v - u));
          }
          std::swap(poly, next);
        }
        double ar = 0;
        Vec2 cen{};
        for (std::size_t k = 0; k < poly.size(); ++k) {
          const Vec2 u = poly[k], v = poly[(k + 1) % poly.size()];
          const double cr = cross(u, v);
          ar += cr;
          cen = cen + cr * (u + v);
        }
        ar *= 0.5;
        const Vec2 centroid = ar > 1e-12 ? cen / (6 * ar) : Vec2{x0 + 0.5 * m.cell, y0 + 0.5 * m.cell};
        m.elem_tri.push_back(static_cast<std::uint32_t>(t));
        m.elem_centre.push_back(a + centroid.x * ex + centroid.y * fy);
        m.elem_area.push_back(static_cast<float>(std::max(0.0, ar)));
      }
  }
  m.covered.assign(m.elem_tri.size(), 0);
}

QualityField::~QualityField() = default;
QualityField::QualityField(QualityField&&) noexcept = default;
QualityField& QualityField::operator=(QualityField&&) noexcept = default;

Vec3 QualityField::centre() const { return impl_->centre; }
double QualityField::radius_mm() const { return impl_->radius; }
double QualityField::pixel_mm() const { return impl_->pixel; }

std::vector<double> QualityField::evaluate(Vec3 normal, const std::vector<double>& offsets) const {
  std::vector<double> out(offsets.size(), 0.0);
  if (offsets.empty()) return out;
  const Vec3 n = normalized(normal);
  bool grid = offsets.size() >= 2;
  const double step = grid ? offsets[1] - offsets[0] : 0;
  if (grid && !(step > 0)) grid = false;
  for (std::size_t k = 1; grid && k < offsets.size(); ++k)
    if (std::fabs(offsets[k] - (offsets[0] + k * step)) > 1e-9 * std::max(1.0, std::fabs(offsets[k]))) grid = false;
  if (grid) {
    impl_->evaluate_grid(n, offsets[0], step, static_cast<int>(offsets.size()), out.data(), tl_scratch, tl_image);
    return out;
  }
  impl_->rasterize(n, impl_->res, tl_image, tl_scratch);
  for (std::size_t k = 0; k < offsets.size(); ++k) out[k] = impl_->terms_on(tl_image, offsets[k]).mu_mm2;
  return out;
}

PlaneQualityTerms QualityField::terms(const Plane& plane) const {
  impl_->rasterize(normalized(plane.normal), impl_->res, tl_image, tl_scratch);
  return impl_->terms_on(tl_image, impl_->offset_from_centre(plane));
}

PlaneQualityTerms QualityField::Impl::terms_on(const LayeredImage& img, double o) const {
  const Impl& m = *this;
  const double pa = img.pixel * img.pixel;
  PlaneQualityTerms r;
  double sd = 0, si = 0, sv = 0;
  Impl::for_intervals(img, [&](int i, int j, const Fragment& in, const Fragment& out) {
    if (!(in.t <= o && o <= out.t)) return;
    const double db = o - in.t, df = out.t - o;
    const double d = 1 - std::fabs(df - db) / (df + db);
    const double ib = m.shade(img, in), iff = m.shade(img, out);
    const double vb = m.visible(in) ? 1 : 0, vf = m.visible(out) ? 1 : 0;
    r.area_mm2 += pa;
    sd += pa * d;
    si += pa * 0.5 * (ib + iff);
    sv += pa * 0.5 * (vb + vf);
    r.mu_mm2 += pa * d * 0.5 * (vb * ib + vf * iff);
  });
  if (r.area_mm2 > 0) r.mean_d = sd / r.area_mm2, r.mean_i = si / r.area_mm2, r.visible = sv / r.area_mm2;
  return r;
}

void QualityField::cover(const Plane& plane) {
  Impl& m = *impl_;
  const Vec3 n = normalized(plane.normal);
  const double o = m.offset_from_centre(plane);
  // An element is covered when the polygon sees it: its centre projects into the polygon and it
  // is the first surface the ray from there meets (depth within what the pixel's slope allows).
  // Twice the evaluation resolution, so neighbouring surface hides less.
  LayeredImage img;
  Scratch s;
  m.rasterize(n, 2 * m.res, img, s);
  const double pix = img.pixel;
  for (std::size_t e = 0; e < m.elem_tri.size(); ++e) {
    if (m.covered[e] || !(m.elem_area[e] > 0)) continue;
    const Vec3 p = m.elem_centre[e];
    const double c = dot(n, m.face_normal[m.elem_tri[e]]);
    if (std::fabs(c) < 1e-3) continue;  // edge-on: seen by no ray
    const double depth = dot(p, n);
    if (c > 0 ? depth < o : depth > o) continue;  // facing away from the plane
    std::size_t px = 0;
    float a = 0, b = 0;
    if (!m.pixel_at(img, dot(p, img.u), dot(p, img.v), px) || !Impl::interval_at(img, px, o, a, b)) continue;
    const double ac = std::max(std::fabs(c), 0.2);
    const double tol = 0.75 * pix * std::sqrt(1 - ac * ac) / ac + 1e-3 * pix;
    if (std::fabs((c > 0 ? b : a) - depth) <= tol) {
      m.covered[e] = 1;
      m.any_covered = true;
    }
  }
}

double QualityField::covered_fraction() const {
  const Impl& m = *impl_;
  if (!(m.surface_area > 0)) return 0;
  double c = 0;
  for (std::size_t e = 0; e < m.covered.size(); ++e)
    if (m.covered[e]) c += m.elem_area[e];
  return std::min(1.0, c / m.surface_area);
}

double QualityField::crossing_length_mm(const Plane& plane, const Plane& other) const {
  const Impl& m = *impl_;
  const Vec3 n = normalized(plane.normal);
  const double o = m.offset_from_centre(plane);
  const Vec3 mn = normalized(other.normal);
  const double mo = m.offset_from_centre(other);
  m.rasterize(n, m.res, tl_image, tl_scratch);
  const LayeredImage& img = tl_image;
  // The line on the image: u (mn·U) + v (mn·V) = mo − o (mn·n).
  const double a = dot(mn, img.u), b = dot(mn, img.v), rhs = mo - o * dot(mn, n);
  const double len2 = a * a + b * b;
  if (len2 < 1e-12) return 0;
  const double len = std::sqrt(len2);
  const double p0u = rhs * a / len2, p0v = rhs * b / len2, du = -b / len, dv = a / len;
  const double step = 0.5 * img.pixel;
  const int samples = static_cast<int>(std::ceil(2 * m.radius / step));
  int inside = 0;
  for (int k = 0; k <= samples; ++k) {
    const double s = -m.radius + k * step;
    const double pu = p0u + s * du, pv = p0v + s * dv;
    std::size_t px = 0;
    float lo = 0, hi = 0;
    inside += m.pixel_at(img, pu, pv, px) && Impl::interval_at(img, px, o, lo, hi);
  }
  return inside * step;
}

QualityResult quality_planes(const Mesh& mesh, const QualityOptions& opt) {
  if (opt.max_planes < 1) throw Error(ExitCode::usage, "quality:N needs N ≥ 1 planes");
  if (opt.normals < 2 || opt.normals > 200000)
    throw Error(ExitCode::usage, "plane-quality normals must be 2..200000, got " + std::to_string(opt.normals));
  if (opt.offsets < 1 || opt.offsets > 10000)
    throw Error(ExitCode::usage, "plane-quality offsets must be 1..10000, got " + std::to_string(opt.offsets));
  if (!(opt.epsilon >= 0 && opt.epsilon < 1)) throw Error(ExitCode::usage, "plane-quality epsilon must be in [0, 1)");
  const auto t0 = Clock::now();
  constexpr const char* kStage = "plane quality";
  opt.budget.check(kStage);
  QualityResult result;
  QualityField field(mesh, opt.resolution);
  const std::vector<Vec3> normals = saff_kuijlaars_points(opt.normals);
  const int K = opt.offsets;
  const std::size_t D = normals.size();
  const double step = field.radius_mm() / K;
  std::vector<double> offsets(static_cast<std::size_t>(K));
  for (int k = 0; k < K; ++k) offsets[static_cast<std::size_t>(k)] = k * step;
  result.candidates = D * static_cast<std::size_t>(K);

  // The whole space, in batches so progress and cancel run on this thread.
  std::vector<double> mu(D * static_cast<std::size_t>(K), 0.0);
  const std::size_t batch = 256;
  for (std::size_t b0 = 0; b0 < D; b0 += batch) {
    const std::size_t b1 = std::min(D, b0 + batch);
    detail::parallel_for(b1 - b0, [&](std::size_t i) {
      const std::size_t d = b0 + i;
      opt.budget.check(kStage);
      const auto v = field.evaluate(normals[d], offsets);
      std::copy(v.begin(), v.end(), mu.begin() + static_cast<std::ptrdiff_t>(d * K));
    });
    if (opt.progress && !opt.progress(static_cast<double>(b1) / D))
      throw Error(ExitCode::interrupted, "plane-quality sampling cancelled");
  }
  result.full_space_s = seconds_since(t0);
  const auto t1 = Clock::now();

  // Lazy greedy selection. Entries carry the epoch (number of planes chosen) of the evaluation
  // they come from; coverage only removes quality, so a stale entry is an upper bound and a
  // fresh one at the top of the queue is the true maximum among eligible planes.
  struct Entry {
    double mu;
    std::uint32_t d, k;
    int epoch;
    bool operator<(const Entry& o) const {
      if (mu != o.mu) return mu < o.mu;
      if (d != o.d) return d > o.d;  // ties: lower direction, then lower offset first
      return k > o.k;
    }
  };
  std::priority_queue<Entry> queue;
  for (std::uint32_t d = 0; d < D; ++d)
    for (std::uint32_t k = 0; k < static_cast<std::uint32_t>(K); ++k)
      if (mu[d * K + k] > 0) queue.push({mu[d * K + k], d, k, 0});
  std::vector<int> dir_epoch(D, 0);
  std::vector<std::vector<Entry>> parked(D);  // popped while their direction could not attach
  std::vector<Entry> deferred;                // eligible direction, but the polygon meets no chosen one
  int epoch = 0;
  double threshold = 0;
  auto plane_of = [&](std::uint32_t d, std::uint32_t k) {
    return Plane{normals[d], offsets[k] + dot(normals[d], field.centre())};
  };
  auto attachable_dir = [&](std::uint32_t d) {
    if (result.planes.empty()) return true;
    for (const auto& c : result.planes)
      if (std::fabs(dot(c.plane.normal, normals[d])) <= opt.epsilon) return true;
    return false;
  };
  while (!queue.empty() && static_cast<int>(result.planes.size()) < opt.max_planes) {
    opt.budget.check(kStage);
    const Entry e = queue.top();
    queue.pop();
    if (e.epoch != dir_epoch[e.d]) continue;  // superseded by a later evaluation of its direction
    if (e.mu <= threshold) break;
    if (!attachable_dir(e.d)) {
      parked[e.d].push_back(e);
      continue;
    }
    if (e.epoch < epoch) {
      // Stale: re-evaluate its direction under the current coverage, together with the next
      // few stale directions at the top of the queue, on all cores (evaluating more than the
      // lazy order needs changes nothing but time).
      std::vector<std::uint32_t> dirs{e.d};
      std::vector<Entry> keep;
      while (!queue.empty() && dirs.size() < 8) {
        const Entry f = queue.top();
        if (f.mu <= threshold) break;
        queue.pop();
        if (f.epoch != dir_epoch[f.d]) continue;
        if (!attachable_dir(f.d)) parked[f.d].push_back(f);
        else if (f.epoch == epoch) keep.push_back(f);
        else if (std::find(dirs.begin(), dirs.end(), f.d) == dirs.end()) dirs.push_back(f.d);
      }
      for (const Entry& f : keep) queue.push(f);
      std::vector<std::vector<double>> fresh(dirs.size());
      detail::parallel_for(dirs.size(), [&](std::size_t i) {
        opt.budget.check(kStage);
        fresh[i] = field.evaluate(normals[dirs[i]], offsets);
      });
      for (std::size_t i = 0; i < dirs.size(); ++i) {
        const std::uint32_t d = dirs[i];
        ++result.reevaluated_directions;
        dir_epoch[d] = epoch;
        parked[d].clear();
        for (std::uint32_t k = 0; k < static_cast<std::uint32_t>(K); ++k)
          if (fresh[i][k] > threshold) queue.push({fresh[i][k], d, k, epoch});
      }
      continue;
    }
    const Plane p = plane_of(e.d, e.k);
    int attach = -1;
    double best_len = 0;
    for (std::size_t c = 0; c < result.planes.size(); ++c) {
      if (std::fabs(dot(result.planes[c].plane.normal, p.normal)) > opt.epsilon) continue;
      const double len = field.crossing_length_mm(p, result.planes[c].plane);
      if (len >= opt.min_crossing_mm && len > best_len) best_len = len, attach = static_cast<int>(c);
    }
    if (!result.planes.empty() && attach < 0) {
      deferred.push_back(e);
      continue;
    }
    field.cover(p);
    ++epoch;
    QualityPlane q;
    q.plane = p;
    q.mu_mm2 = e.mu;
    q.attached_to = attach;
    q.coverage_after = field.covered_fraction();
    result.planes.push_back(q);
    if (result.planes.size() == 1) threshold = opt.min_gain * e.mu;
    if (q.coverage_after >= opt.coverage_target) break;
    // What could not attach before may attach to the new plane (stale entries: re-evaluated).
    for (std::uint32_t d = 0; d < D; ++d)
      if (!parked[d].empty() && std::fabs(dot(normals[d], p.normal)) <= opt.epsilon) {
        for (const Entry& pe : parked[d]) queue.push(pe);
        parked[d].clear();
      }
    for (const Entry& de : deferred) queue.push(de);
    deferred.clear();
  }
  result.selection_s = seconds_since(t1);
  result.total_s = seconds_since(t0);
  return result;
}

}  // namespace crdbrd
