// crdbrd_bench: planner figures for docs/benchmarks.md. Not a test: it prints, it asserts nothing.
//   crdbrd_bench [--orders N] [--mesh FILE]...   (defaults: bunny00.off and armadillo.off, N = 100)
// For each mesh (scaled to 200 mm): time per stage, pieces and inserted area for --grid 8 with
// exact and half-space clipping, then the paper's Fig. 11 experiment: the median inserted area of
// N random insertion orders against the scored order with beam 1 and beam 3, without and with
// the refill pass.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "crdbrd/planner/planner.hpp"

using namespace crdbrd;

namespace {

void report(const char* label, const PlanResult& r) {
  std::printf("  %-26s %3zu pieces  %5.1f %% area  sampling %.3f s  slicing %.3f s  construction %.3f s  total %.3f s\n",
              label, r.design.pieces.size(), r.inserted_area_percent(), r.timings.sampling_s, r.timings.slicing_s,
              r.timings.construction_s, r.timings.total_s);
}

PlanResult best_of(const Mesh& mesh, const PlanOptions& o, int runs) {
  PlanResult best = plan(mesh, o);
  for (int i = 1; i < runs; ++i) {
    PlanResult r = plan(mesh, o);
    if (r.timings.total_s < best.timings.total_s) best = r;
  }
  return best;
}

}  // namespace

int main(int argc, char** argv) {
  int orders = 100;
  std::vector<std::string> meshes;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--orders") && i + 1 < argc) orders = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--mesh") && i + 1 < argc) meshes.push_back(argv[++i]);
    else {
      std::fprintf(stderr, "usage: crdbrd_bench [--orders N] [--mesh FILE]...\n");
      return 2;
    }
  }
  if (meshes.empty()) meshes = {std::string(CRDBRD_TEST_DATA) + "/bunny00.off", std::string(CRDBRD_TEST_DATA) + "/armadillo.off"};
  try {
    for (const auto& path : meshes) {
      const auto t0 = std::chrono::steady_clock::now();
      MeshLoadOptions lo;
      lo.size_mm = 200;
      Mesh mesh = load_mesh(path, lo);
      const double load_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::printf("%s: %zu triangles, load %.3f s\n", path.c_str(), mesh.triangles.size(), load_s);
      PlanOptions o;
      o.grid = {8, 8, 8};
      report("grid 8, exact, beam 3", best_of(mesh, o, 3));
      PlanOptions h = o;
      h.clip = ClipMode::half_space;
      report("grid 8, half-space, beam 3", best_of(mesh, h, 1));
      PlanOptions b1 = o;
      b1.beam = 1;
      report("grid 8, exact, beam 1", plan(mesh, b1));
      // Fig. 11: random insertion orders (each constructed greedily, beam 1) against the scored
      // order, first without the refill pass (the paper's setting: order alone), then with it.
      for (bool refill : {false, true}) {
        PlanOptions base = o;
        base.refill = refill;
        PlanOptions greedy = base;
        greedy.beam = 1;
        const PlanResult r1 = plan(mesh, greedy), r3 = plan(mesh, base);
        std::vector<double> areas;
        std::mt19937 rng(12345);
        std::vector<int> order(r1.candidates);
        for (int k = 0; k < orders; ++k) {
          for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
          std::shuffle(order.begin(), order.end(), rng);
          PlanOptions ro = base;
          ro.forced_order = order;
          areas.push_back(plan(mesh, ro).inserted_area_percent());
        }
        std::sort(areas.begin(), areas.end());
        const double median = areas.empty() ? 0 : (areas[(areas.size() - 1) / 2] + areas[areas.size() / 2]) / 2;
        std::printf("  Fig. 11 (%s): %d random orders median %.1f %% (min %.1f, max %.1f) | beam 1 %.1f %% | beam 3 %.1f %%\n",
                    refill ? "with refill" : "no refill", orders, median, areas.empty() ? 0 : areas.front(),
                    areas.empty() ? 0 : areas.back(), r1.inserted_area_percent(), r3.inserted_area_percent());
      }
    }
  } catch (const Error& e) {
    std::fprintf(stderr, "crdbrd_bench: %s\n", e.what());
    return e.exit_code();
  }
  return 0;
}
