#pragma once
/// \file sheet_cases.hpp
/// Helpers shared by the nesting benchmarks (bench_nesting.cpp, bench_sheets.cpp): timing, the
/// check's one-word verdict, what libnest2d is fed (the parts' outer rings and true areas), and a
/// test mesh planned in-process. Header-only.
#include <chrono>
#include <cmath>
#include <string>
#include <vector>

#include "crdbrd/layout/nest.hpp"
#include "crdbrd/planner/design.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "crdbrd/planner/planner.hpp"
#include "crdbrd/planner/polygon.hpp"
#include "nesting_check.hpp"

namespace crdbrd::bench {

using Clock = std::chrono::steady_clock;

inline double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// "ok" or "N viol." for a table cell.
inline std::string check_word(const nesting::CheckReport& r) {
  return r.ok() ? "ok" : std::to_string(r.violations.size()) + " viol.";
}

/// The items as libnest2d's sheet and strip runs take them: outer rings (it nests their convex
/// hulls) and each part's true area (holes subtracted), with the total.
struct HullInput {
  std::vector<Ring> outers;
  std::vector<double> areas;
  double total_area_mm2 = 0;
};

inline HullInput hull_input(const std::vector<layout::NestItem>& items) {
  HullInput in;
  for (const layout::NestItem& it : items) {
    in.outers.push_back(it.shape.outer);
    double a = std::abs(signed_area(it.shape.outer));
    for (const Ring& h : it.shape.holes) a -= std::abs(signed_area(h));
    in.areas.push_back(a);
    in.total_area_mm2 += a;
  }
  return in;
}

/// A mesh of the test data (CRDBRD_TEST_DATA/NAME.off) planned as `crdbrd plan MESH --size S
/// --thickness T --grid G` would, default options otherwise.
inline Design plan_test_mesh(const std::string& mesh, int grid, double size_mm, double thickness_mm) {
  MeshLoadOptions lo;
  lo.size_mm = size_mm;
  PlanOptions po;
  po.grid = {grid, grid, grid};
  po.thickness_mm = thickness_mm;
  return plan(load_mesh(std::string(CRDBRD_TEST_DATA) + "/" + mesh + ".off", lo), po).design;
}

}  // namespace crdbrd::bench
