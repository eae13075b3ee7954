/// \file nest_stock.cpp
/// Sheet nesting onto stock (nest_stock): lower bounds, the choice of sheets, and the packing.
/// PROVISIONAL: the first stock kind only, through the bottom-left search (being replaced).
#include <algorithm>
#include <cmath>
#include <limits>

#include "crdbrd/planner/error.hpp"
#include "nest_internal.hpp"

namespace crdbrd::layout {

namespace nest_detail {
std::vector<NestPlacement> to_placements(const Nester& nester, const Layout& layout);
}

StockNestResult nest_stock(const std::vector<NestItem>& items, const std::vector<NestBin>& stock,
                           const NestOptions& options) {
  using namespace nest_detail;
  if (stock.empty()) throw Error(ExitCode::usage, "nesting: no stock given (--sheets is empty)");
  StockNestResult result;
  if (items.empty()) return result;
  const NestBin& bin = stock.front();
  Nester nester(items, stock, options);
  const Layout best = nester.run(result.evaluations);
  result.placements = to_placements(nester, best);
  result.sheets.assign(std::size_t(best.score.sheets), 0);
  result.sheets_area_mm2 = double(best.score.sheets) * bin.width_mm * bin.height_mm;
  double a = 0;
  for (const NestItem& it : items) a += area(it.shape);
  const double usable = (bin.width_mm - 2 * options.margin_mm) * (bin.height_mm - 2 * options.margin_mm);
  result.lower_bound_sheets = int(std::ceil(a / usable - 1e-9));
  result.lower_bound_area_mm2 = result.lower_bound_sheets * bin.width_mm * bin.height_mm;
  return result;
}

}  // namespace crdbrd::layout
