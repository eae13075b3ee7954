#pragma once
/// \file job.hpp
/// The job folder: layout.json, per sheet sheet-N.svg/.dxf/.png, preview.pdf, summary.json, and
/// the design it came from (design.json). Every file is written atomically.
#include <string>

#include "crdbrd/layout/layout.hpp"
#include "crdbrd/planner/design.hpp"

namespace crdbrd::layout {

/// layout.json (documented in docs/layout-format.md).
std::string layout_to_json(const Layout& layout);
std::string summary_to_json(const Layout& layout, const LayoutSummary& summary);

/// Creates `dir` if needed and writes every file of the job. Throws Error(write_failed).
void write_job(const Layout& layout, const Design& design, const std::string& dir);

}  // namespace crdbrd::layout
