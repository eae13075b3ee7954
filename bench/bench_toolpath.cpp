// Cut order benchmark: travel of the optimized order (nearest neighbour + 2-opt, insides first)
// next to the layout's own order, its run time, and the estimated machine time, on the jobs of
// the five test meshes (planned and laid out here on 600 x 400 mm sheets, 2 s of nesting).
//   crdbrd_bench_toolpath [--grid N ...]   (default: grids 4 and 8)
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "crdbrd/device/program.hpp"
#include "crdbrd/layout/layout.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "crdbrd/planner/planner.hpp"
#include "crdbrd/planner/sampling.hpp"

using namespace crdbrd;

int main(int argc, char** argv) {
  std::vector<int> grids;
  for (int i = 1; i + 1 < argc; ++i)
    if (!std::strcmp(argv[i], "--grid")) grids.push_back(std::atoi(argv[++i]));
  if (grids.empty()) grids = {4, 8};
  const device::MachineProfile co2 = device::find_profile("grbl-co2-600");
  std::printf("%-10s %4s %5s %7s %12s %12s %7s %9s %10s\n", "mesh", "grid", "sheet", "strokes", "layout [m]",
              "optimized[m]", "ratio", "order [ms]", "co2 [min]");
  double sum_naive = 0, sum_best = 0;
  for (const char* name : {"elephant", "bunny00", "armadillo", "cow", "camel"}) {
    MeshLoadOptions lo;
    lo.size_mm = 200;
    const Mesh mesh = load_mesh(std::string(CRDBRD_TEST_DATA) + "/" + name + ".off", lo);
    for (int g : grids) {
      PlanOptions po;
      po.grid = parse_grid_spec(std::to_string(g));
      const PlanResult plan_result = plan(mesh, po);
      layout::LayoutOptions lopt;
      lopt.time_limit_s = 2;
      const layout::Layout lay = layout::make_layout(plan_result.design, lopt);
      for (std::size_t s = 0; s < lay.sheets.size(); ++s) {
        device::ToolpathOptions keep;
        keep.optimize = false;
        const device::SheetToolpath naive = device::plan_toolpath(lay.sheets[s], keep);
        const auto t0 = std::chrono::steady_clock::now();
        const device::SheetToolpath best = device::plan_toolpath(lay.sheets[s]);
        const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        const device::MachineProgram prog = device::build_program(lay.sheets[s], co2);
        std::printf("%-10s %4d %5zu %7zu %12.2f %12.2f %7.2f %9.1f %10.1f\n", name, g, s + 1, best.strokes.size(),
                    naive.travel_mm / 1000, best.travel_mm / 1000, best.travel_mm / naive.travel_mm, ms,
                    prog.estimated_s / 60);
        sum_naive += naive.travel_mm, sum_best += best.travel_mm;
      }
    }
  }
  std::printf("all sheets: travel %.2f m in the layout's order, %.2f m optimized (%.0f %% less)\n", sum_naive / 1000,
              sum_best / 1000, 100 * (1 - sum_best / sum_naive));
  return 0;
}
