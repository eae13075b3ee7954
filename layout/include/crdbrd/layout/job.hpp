#pragma once
/// \file job.hpp
/// The job folder: layout.json, per sheet sheet-N.svg/.dxf/.png and leftover-N.svg (what is left
/// of the sheet, a remnant for --sheets; not for cutting), preview.pdf, summary.json, and
/// the design it came from (design.json); with LayoutOptions::print_paper also print-<paper>.pdf
/// (print-A4.pdf, print-Letter.pdf or print-A3.pdf: tiled_pdf). Every file is written atomically;
/// a print-*.pdf of an earlier job that this one does not write is removed.
#include <string>

#include "crdbrd/layout/layout.hpp"
#include "crdbrd/planner/design.hpp"

namespace crdbrd::layout {

/// layout.json (documented in docs/layout-format.md).
std::string layout_to_json(const Layout& layout);
std::string summary_to_json(const Layout& layout, const LayoutSummary& summary);

/// Reads a job's layout.json back: the sheets with their paths, sizes, stock names and keep-out
/// regions, the sheet size (options.sheet) or the stock list (options.stock), the lower bound,
/// the offcut, the design name and the thickness (tiles and placements are not read: machines
/// need only the paths). Older jobs (one options.sheet, no stock) read as sheets of that size.
/// Throws Error(file_unreadable) for a missing or empty file, Error(bad_format) naming the file
/// and the field for anything malformed.
Layout read_layout(const std::string& layout_json_path);
Layout layout_from_json(const std::string& text, const std::string& name);

/// Creates `dir` if needed and writes every file of the job. Throws Error(write_failed).
void write_job(const Layout& layout, const Design& design, const std::string& dir);

}  // namespace crdbrd::layout
