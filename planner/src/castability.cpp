#include "crdbrd/planner/castability.hpp"

#include <cmath>

namespace crdbrd {

bool clip_path_monotone(const Region& part, const std::vector<ClipLine>& lines, Vec2 d, double tol) {
  auto on_clip = [&](Vec2 p) {
    for (const auto& l : lines)
      if (std::fabs(dot(p - l.point, l.normal)) <= tol) return true;
    return false;
  };
  auto ring_ok = [&](const Ring& r) {
    const std::size_t n = r.size();
    if (n == 0) return true;
    // Start the walk at a vertex not on a clip line so runs are not split at the seam.
    std::size_t start = 0;
    while (start < n && on_clip(r[start])) ++start;
    if (start == n) start = 0;
    std::vector<double> run;
    auto run_ok = [&]() {
      int dir = 0;
      for (std::size_t k = 1; k < run.size(); ++k) {
        const double delta = run[k] - run[k - 1];
        if (std::fabs(delta) <= tol) continue;
        const int s = delta > 0 ? 1 : -1;
        if (dir != 0 && s != dir) return false;
        dir = s;
      }
      return true;
    };
    for (std::size_t k = 0; k <= n; ++k) {
      const Vec2 p = r[(start + k) % n];
      if (k < n && on_clip(p)) {
        run.push_back(cross(d, p));
      } else {
        if (!run_ok()) return false;
        run.clear();
      }
    }
    return true;
  };
  for (const auto& poly : part) {
    if (!ring_ok(poly.outer)) return false;
    for (const auto& h : poly.holes)
      if (!ring_ok(h)) return false;
  }
  return true;
}

double sweep_overlap_mm2(const Region& part, const Region& shadows, double tol) {
  if (part.empty() || shadows.empty()) return 0;
  return area(intersection(offset(part, -tol), shadows));
}

}  // namespace crdbrd
