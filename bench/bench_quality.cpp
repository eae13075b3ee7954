// crdbrd_bench_quality: plane-quality sampling (§6.2) figures for docs/benchmarks.md. It prints,
// it asserts nothing.
//   crdbrd_bench_quality [--normals N] [--offsets K] [--resolution PX] [--planes P] [--mesh FILE]...
// Defaults: bunny00.off and refined_elephant.off scaled to 200 mm, 4000 normals x 100 offsets,
// 160 px, 8 planes. For each mesh: the full-space evaluation time and candidates/s, the greedy
// selection's time and re-evaluations, the chosen planes, and how much of the surface the
// grid's planes cover by the same measure.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "crdbrd/planner/quality.hpp"
#include "crdbrd/planner/sampling.hpp"

using namespace crdbrd;

int main(int argc, char** argv) {
  QualityOptions o;
  std::vector<std::string> meshes;
  for (int i = 1; i < argc; ++i) {
    auto next = [&] { return i + 1 < argc ? std::atoi(argv[++i]) : 0; };
    if (!std::strcmp(argv[i], "--normals")) o.normals = next();
    else if (!std::strcmp(argv[i], "--offsets")) o.offsets = next();
    else if (!std::strcmp(argv[i], "--resolution")) o.resolution = next();
    else if (!std::strcmp(argv[i], "--planes")) o.max_planes = next();
    else if (!std::strcmp(argv[i], "--mesh") && i + 1 < argc) meshes.push_back(argv[++i]);
    else {
      std::fprintf(stderr, "usage: crdbrd_bench_quality [--normals N] [--offsets K] [--resolution PX] [--planes P] [--mesh FILE]...\n");
      return 2;
    }
  }
  if (meshes.empty())
    meshes = {std::string(CRDBRD_TEST_DATA) + "/bunny00.off", std::string(CRDBRD_TEST_DATA) + "/refined_elephant.off"};
  std::printf("threads %u, %d normals x %d offsets, %d px, up to %d planes\n", std::thread::hardware_concurrency(),
              o.normals, o.offsets, o.resolution, o.max_planes);
  try {
    for (const auto& path : meshes) {
      MeshLoadOptions lo;
      lo.size_mm = 200;
      Mesh mesh = load_mesh(path, lo);
      QualityResult r = quality_planes(mesh, o);
      std::printf("%s: %zu triangles\n", path.c_str(), mesh.triangles.size());
      std::printf("  full space  %zu candidates in %.2f s = %.0f candidates/s\n", r.candidates, r.full_space_s,
                  r.candidates_per_s());
      std::printf("  selection   %zu planes in %.2f s (%zu direction re-evaluations), total %.2f s\n", r.planes.size(),
                  r.selection_s, r.reevaluated_directions, r.total_s);
      // The same coverage measure for the grid's planes (§6.1), for comparison.
      for (int g : {2, 4, 8}) {
        QualityField field(mesh, o.resolution);
        const auto planes = grid_planes(mesh, GridSpec{g, g, g});
        for (const auto& p : planes) field.cover(p.plane);
        std::printf("  grid %d      %zu planes cover %.1f %% of the surface\n", g, planes.size(), 100 * field.covered_fraction());
      }
      for (std::size_t i = 0; i < r.planes.size(); ++i) {
        const auto& p = r.planes[i];
        std::printf("  %2zu  n = (%+.3f, %+.3f, %+.3f)  d = %+7.2f mm  mu = %8.1f mm2  attached to %2d  covered %.1f %%\n",
                    i, p.plane.normal.x, p.plane.normal.y, p.plane.normal.z, p.plane.offset, p.mu_mm2, p.attached_to,
                    100 * p.coverage_after);
      }
    }
  } catch (const Error& e) {
    std::fprintf(stderr, "crdbrd_bench_quality: %s\n", e.what());
    return 1;
  }
  return 0;
}
