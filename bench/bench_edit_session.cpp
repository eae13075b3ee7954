// The design editor's re-planning speed (issue 19): a scripted edit session on bunny00 (200 mm,
// as `crdbrd plan` scales it), replayed through one PlanSession. Edit-to-result time is
// session.plan()'s wall time per edit. After every edit (untimed) the session's design is compared
// with a fresh crdbrd::plan() of the same options: the session's promise is byte-identical designs.
//
// The session, as the editor would run it: the --grid 8 planes made explicit as manual planes
// (grid 0, quality 0), default thickness 3 mm, beam 3, exact clipping, refill. The edits:
//  1. add an oblique plane through the bunny's centre, normal (1,0,1)/sqrt 2 (45 degrees between
//     the x and z planes of the grid). An operator adding a plane by hand mostly wants to catch what
//     the axis planes miss — the bunny's slanted back and ears — and a 45-degree plane is the
//     plainest such choice; it meets every grid plane at 45 or 90 degrees, so it can join them. It
//     is not a plane picked for being cheap: its slice is large (it is scored early in the order),
//     which is the hard case for reusing search steps;
//  2. drag it along its normal in 20 steps of 1.5 mm (as a drag in the editor sends them);
//  3. rotate it by 10 degrees about the y axis (which lies in the plane);
//  4. delete it.
// Usage: crdbrd_bench_edit [--mesh PATH] [--steps N] [--step-mm D] [--grid N] [--no-verify]
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "crdbrd/planner/design.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "crdbrd/planner/plan_session.hpp"
#include "crdbrd/planner/planner.hpp"
#include "crdbrd/planner/sampling.hpp"

using namespace crdbrd;

namespace {

/// CPU seconds of this process (all threads) so far: on a shared machine, the load-independent figure.
double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double pos = q * (v.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(std::floor(pos)), hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - lo) * (v[hi] - v[lo]);
}

Plane rotated_about_y(const Plane& p, double degrees) {
  const double a = degrees * 3.14159265358979323846 / 180, c = std::cos(a), s = std::sin(a);
  const Vec3 n = p.normal;
  Plane out;
  out.normal = normalized(Vec3{c * n.x + s * n.z, n.y, -s * n.x + c * n.z});
  out.offset = p.offset;  // the rotation axis (the y axis through the point offset*normal's foot) stays put
  // The plane keeps the point of the old plane nearest the origin on the rotation axis: offset along
  // the new normal of that point.
  const Vec3 foot = p.offset * p.normal;
  out.offset = dot(out.normal, foot);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  std::string mesh_path = std::string(CRDBRD_TEST_DATA) + "/bunny00.off";
  int steps = 20, grid = 8;
  double step_mm = 1.5;
  bool verify = true;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--mesh") && i + 1 < argc) mesh_path = argv[++i];
    else if (!std::strcmp(argv[i], "--steps") && i + 1 < argc) steps = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--step-mm") && i + 1 < argc) step_mm = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--grid") && i + 1 < argc) grid = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--no-verify")) verify = false;
    else {
      std::fprintf(stderr, "usage: %s [--mesh PATH] [--steps N] [--step-mm D] [--grid N] [--no-verify]\n", argv[0]);
      return 2;
    }
  }
  MeshLoadOptions lo;
  lo.size_mm = 200;
  const Mesh mesh = load_mesh(mesh_path, lo);
  PlanOptions o;
  o.grid = {0, 0, 0};
  for (const auto& p : grid_planes(mesh, {grid, grid, grid})) o.manual_planes.push_back(p.plane);
  const std::size_t base_planes = o.manual_planes.size();

  struct Edit {
    std::string name;
    std::vector<Plane> planes;
  };
  std::vector<Edit> edits;
  std::vector<Plane> planes = o.manual_planes;
  Plane added{normalized(Vec3{1, 0, 1}), 0.0};
  planes.push_back(added);
  edits.push_back({"add oblique plane", planes});
  for (int k = 1; k <= steps; ++k) {
    planes.back().offset = added.offset + k * step_mm;
    edits.push_back({"drag " + std::to_string(k), planes});
  }
  planes.back() = rotated_about_y(planes.back(), 10);
  edits.push_back({"rotate 10 deg", planes});
  planes.pop_back();
  edits.push_back({"delete", planes});

  std::printf("mesh %s, %zu triangles, %zu grid planes as manual planes (--grid %d), %zu edits\n", mesh_path.c_str(),
              mesh.triangles.size(), base_planes, grid, edits.size());
  PlanSession session(mesh);
  const auto t0 = std::chrono::steady_clock::now();
  SessionPlan first = session.plan(o);
  std::printf("start plan: %.3f s (session, cold), %zu pieces, %.1f %%\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
              first.result.design.pieces.size(), first.result.inserted_area_percent());

  std::vector<double> times, cpus;
  bool all_identical = true;
  std::printf("%-20s %9s %9s %8s %8s %7s %9s\n", "edit", "seconds", "cpu s", "reused", "steps", "pieces", "identical");
  for (const Edit& e : edits) {
    PlanOptions eo = o;
    eo.manual_planes = e.planes;
    const double c0 = cpu_seconds();
    const auto t = std::chrono::steady_clock::now();
    SessionPlan sp = session.plan(eo);
    const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
    const double cpu = cpu_seconds() - c0;
    times.push_back(sec);
    cpus.push_back(cpu);
    std::string same = "-";
    if (verify) {
      const bool ok = design_to_json(plan(mesh, eo).design) == design_to_json(sp.result.design);
      all_identical = all_identical && ok;
      same = ok ? "yes" : "NO";
    }
    std::printf("%-20s %9.3f %9.3f %8zu %8zu %7zu %9s\n", e.name.c_str(), sec, cpu, sp.reused_steps, sp.total_steps,
                sp.result.design.pieces.size(), same.c_str());
  }
  std::printf("edit-to-result: p50 %.3f s, p95 %.3f s, max %.3f s over %zu edits\n", percentile(times, 0.5),
              percentile(times, 0.95), *std::max_element(times.begin(), times.end()), times.size());
  std::printf("cpu per edit (all threads): p50 %.3f s, p95 %.3f s, max %.3f s\n", percentile(cpus, 0.5),
              percentile(cpus, 0.95), *std::max_element(cpus.begin(), cpus.end()));
  if (verify) std::printf("identical: %s\n", all_identical ? "yes" : "no");
  return all_identical ? 0 : 1;
}
