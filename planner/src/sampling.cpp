#include "crdbrd/planner/sampling.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <fstream>
#include <sstream>

#include "crdbrd/planner/atomic_file.hpp"
#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/slicer.hpp"
#include "parallel.hpp"

namespace crdbrd {
namespace {

bool parse_int(const std::string& s, int& out) {
  auto r = std::from_chars(s.data(), s.data() + s.size(), out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

std::vector<std::string> split_numbers(const std::string& text) {
  std::string t = text;
  std::replace(t.begin(), t.end(), ',', ' ');
  std::istringstream in(t);
  std::vector<std::string> parts;
  for (std::string w; in >> w;) parts.push_back(w);
  return parts;
}

bool to_plane(const std::vector<std::string>& parts, Plane& out) {
  if (parts.size() != 4) return false;
  double v[4];
  for (int i = 0; i < 4; ++i) {
    std::size_t used = 0;
    try {
      v[i] = std::stod(parts[i], &used);
    } catch (...) {
      return false;
    }
    if (used != parts[i].size() || !std::isfinite(v[i])) return false;
  }
  Vec3 n{v[0], v[1], v[2]};
  double len = norm(n);
  if (!(len > 1e-12)) return false;
  // A normal of unit length up to rounding (a written plane read back) keeps its exact bits.
  if (std::fabs(len - 1) <= 4 * std::numeric_limits<double>::epsilon()) len = 1;
  out = {n / len, v[3] / len};
  return true;
}

}  // namespace

GridSpec parse_grid_spec(const std::string& text) {
  GridSpec g;
  int n = 0;
  if (parse_int(text, n) && n >= 0 && n <= 64) return {n, n, n};
  std::vector<std::string> parts;
  std::string cur;
  for (char ch : text) {
    if (ch == 'x' || ch == 'X') {
      parts.push_back(cur);
      cur.clear();
    } else {
      cur += ch;
    }
  }
  parts.push_back(cur);
  int v[3];
  if (parts.size() == 3 && parse_int(parts[0], v[0]) && parse_int(parts[1], v[1]) &&
      parse_int(parts[2], v[2]) && v[0] >= 0 && v[1] >= 0 && v[2] >= 0 && v[0] <= 64 &&
      v[1] <= 64 && v[2] <= 64)
    return {v[0], v[1], v[2]};
  throw Error(ExitCode::usage, "--grid '" + text +
                                   "': expected N or NxMxK with whole numbers 0..64 (planes per axis), e.g. --grid 8 or --grid 6x4x8");
}

PlaneSpec parse_plane_spec(const std::string& text) {
  const std::string hint = "--planes '" + text +
                           "': expected terms joined by '+': quality:N (N skeleton planes, 1..64) and/or grid:N or "
                           "grid:NxMxK, e.g. --planes quality:8 or --planes quality:6+grid:4";
  PlaneSpec spec;
  bool seen_quality = false, seen_grid = false;
  std::size_t pos = 0;
  if (text.empty()) throw Error(ExitCode::usage, hint);
  while (pos <= text.size()) {
    const std::size_t plus = std::min(text.find('+', pos), text.size());
    const std::string term = text.substr(pos, plus - pos);
    const std::size_t colon = term.find(':');
    if (colon == std::string::npos) throw Error(ExitCode::usage, hint);
    const std::string kind = term.substr(0, colon), value = term.substr(colon + 1);
    if (kind == "quality" && !seen_quality) {
      int n = 0;
      if (!parse_int(value, n) || n < 1 || n > 64) throw Error(ExitCode::usage, hint);
      spec.quality = n;
      seen_quality = true;
    } else if (kind == "grid" && !seen_grid) {
      try {
        spec.grid = parse_grid_spec(value);
      } catch (const Error&) {
        throw Error(ExitCode::usage, hint);
      }
      seen_grid = true;
    } else {
      throw Error(ExitCode::usage, hint);
    }
    pos = plus + 1;
  }
  if (spec.quality == 0 && !spec.grid.any())
    throw Error(ExitCode::usage, "--planes '" + text + "' gives no planes; e.g. --planes quality:8");
  return spec;
}

Plane parse_plane(const std::string& text) {
  Plane p;
  if (!to_plane(split_numbers(text), p))
    throw Error(ExitCode::usage, "--plane '" + text +
                                     "': expected nx,ny,nz,d (four numbers, normal not zero; the plane nx*x+ny*y+nz*z = d in mm), e.g. --plane 0,0,1,10");
  return p;
}

std::vector<Plane> read_planes_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(ExitCode::file_unreadable, path + ": cannot open the planes file; check the path");
  std::vector<Plane> planes;
  std::string line;
  for (int lineno = 1; std::getline(in, line); ++lineno) {
    if (auto h = line.find('#'); h != std::string::npos) line.erase(h);
    auto parts = split_numbers(line);
    if (parts.empty()) continue;
    Plane p;
    if (!to_plane(parts, p))
      throw Error(ExitCode::bad_format, path + ":" + std::to_string(lineno) + ": expected 'nx,ny,nz,d' (four numbers, normal not zero), got '" + line + "'");
    planes.push_back(p);
  }
  return planes;
}

void write_planes_file(const std::vector<Plane>& planes, const std::string& path) {
  std::string text = "# crdbrd planes: nx,ny,nz,d (the plane nx*x+ny*y+nz*z = d, design millimetres)\n";
  char line[160];
  for (const Plane& p : planes) {
    std::snprintf(line, sizeof line, "%.17g,%.17g,%.17g,%.17g\n", p.normal.x, p.normal.y, p.normal.z, p.offset);
    text += line;
  }
  write_file_atomically(path, text);
}

namespace {

// Same segment orientation as slicer.cpp (start: + to -, end: - to +), with the on-plane
// vertex counted positive; contribution = n . (start x end).
double triangle_term(const Mesh& mesh, const std::array<std::uint32_t, 3>& t, int axis, double h) {
  double d[3];
  Vec3 p[3];
  for (int i = 0; i < 3; ++i) {
    p[i] = mesh.vertices[t[i]];
    d[i] = p[i][axis] - h;
  }
  int si = -1, ei = -1;
  for (int e = 0; e < 3; ++e) {
    bool pa = d[e] >= 0, pb = d[(e + 1) % 3] >= 0;
    if (pa && !pb) si = e;
    if (!pa && pb) ei = e;
  }
  if (si < 0 || ei < 0) return 0;
  auto at = [&](int e) {
    int a = e, b = (e + 1) % 3;
    if (t[a] > t[b]) std::swap(a, b);
    return p[a] + (d[a] / (d[a] - d[b])) * (p[b] - p[a]);
  };
  Vec3 c = cross(at(si), at(ei));
  return c[axis];
}

/// Cross-section areas at many heights along one axis. Each triangle adds its term only to the
/// heights within its own extent (a binary search in the sorted heights), so the cost is the
/// number of (triangle, height it crosses) pairs plus n log(heights): a long sliver costs what
/// it crosses, not a copy in every bin of a grid it spans. Per height the terms are summed in
/// triangle order, as a bucketed sweep would.
std::vector<double> axis_areas(const Mesh& mesh, int axis, const std::vector<double>& heights, const Budget& budget) {
  std::vector<std::size_t> order(heights.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return heights[a] < heights[b]; });
  std::vector<double> sorted(heights.size());
  for (std::size_t i = 0; i < order.size(); ++i) sorted[i] = heights[order[i]];
  std::vector<double> sum(heights.size(), 0.0);  // by sorted index
  for (std::uint32_t t = 0; t < mesh.triangles.size(); ++t) {
    if ((t & 4095u) == 0) budget.check("sampling");
    const auto& tri = mesh.triangles[t];
    double a = 1e300, b = -1e300;
    for (auto vi : tri) {
      a = std::min(a, mesh.vertices[vi][axis]);
      b = std::max(b, mesh.vertices[vi][axis]);
    }
    // Only a < h <= b can be crossed (a vertex on the plane counts as positive).
    const auto first = std::upper_bound(sorted.begin(), sorted.end(), a);
    const auto last = std::upper_bound(first, sorted.end(), b);
    for (auto it = first; it != last; ++it) {
      const std::size_t q = static_cast<std::size_t>(it - sorted.begin());
      sum[q] += triangle_term(mesh, tri, axis, *it);
    }
  }
  std::vector<double> out(heights.size());
  for (std::size_t i = 0; i < order.size(); ++i) out[order[i]] = 0.5 * sum[i];
  return out;
}

}  // namespace

std::vector<SamplePlane> grid_planes(const Mesh& mesh, const GridSpec& spec, int phase_samples, const Budget& budget) {
  budget.check("sampling");
  const BBox3 box = mesh.bounds();
  const int counts[3] = {spec.x, spec.y, spec.z};
  const char* names[3] = {"grid-x", "grid-y", "grid-z"};
  double best_phases[3] = {0, 0, 0};
  detail::parallel_for(3, [&](std::size_t axis_index) {
    const int axis = static_cast<int>(axis_index);
    const int n = counts[axis];
    if (n <= 0) return;
    const double lo = box.min[axis], hi = box.max[axis];
    const double spacing = (hi - lo) / n;
    std::vector<double> heights;
    for (int j = 0; j < phase_samples; ++j)
      for (int k = 0; k < n; ++k) heights.push_back(lo + (j + 0.5) / phase_samples * spacing + k * spacing);
    const std::vector<double> areas = axis_areas(mesh, axis, heights, budget);
    double best_phase = 0.5 * spacing, best_area = -1;
    for (int j = 0; j < phase_samples; ++j) {
      const double phase = (j + 0.5) / phase_samples * spacing;
      double total = 0;
      for (int k = 0; k < n; ++k) total += areas[static_cast<std::size_t>(j) * n + k];
      // Ties (a box: every phase cuts the same area) go to the phase nearest the centred grid.
      const bool tie = std::fabs(total - best_area) <= 1e-9 * std::max(1.0, std::fabs(best_area));
      if ((total > best_area && !tie) ||
          (tie && std::fabs(phase - 0.5 * spacing) < std::fabs(best_phase - 0.5 * spacing)))
        best_area = std::max(best_area, total), best_phase = phase;
    }
    best_phases[axis] = best_phase;
  });
  std::vector<SamplePlane> out;
  for (int axis = 0; axis < 3; ++axis) {
    const int n = counts[axis];
    const double spacing = (box.max[axis] - box.min[axis]) / std::max(n, 1);
    for (int k = 0; k < n; ++k) {
      Plane p;
      p.normal = Vec3{};
      p.normal[axis] = 1;
      p.offset = box.min[axis] + best_phases[axis] + k * spacing;
      out.push_back({p, names[axis]});
    }
  }
  return out;
}

}  // namespace crdbrd
