// `crdbrd render DESIGN -o OUT.png|.svg|.pdf`: the finished model drawn as boards.
#include "render.hpp"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>

#include "crdbrd/layout/render.hpp"
#include "crdbrd/planner/atomic_file.hpp"
#include "crdbrd/planner/design.hpp"
#include "crdbrd/planner/error.hpp"

namespace crdbrd::cli {

CLI::App* add_render_command(CLI::App& app, RenderArgs& a) {
  CLI::App* cmd = app.add_subcommand("render", "Draw a design's finished model as boards: a PNG, SVG or PDF picture");
  cmd->add_option("design", a.design, "Design file written by crdbrd plan")->required();
  cmd->add_option("-o,--output", a.output, "Picture to write: .png, .svg or .pdf (written atomically)")->required();
  cmd->add_option("--width", a.width_px, "Picture width in px (pt in a PDF), 16 to 8192")
      ->capture_default_str()->check(CLI::Range(16, 8192));
  cmd->add_option("--height", a.height_px, "Picture height in px (pt in a PDF), 16 to 8192")
      ->capture_default_str()->check(CLI::Range(16, 8192));
  cmd->add_option("--up", a.up, "Axis drawn upwards: x, y or z (default: the preview PDF's, y)")
      ->check(CLI::IsMember({"x", "y", "z"}));
  cmd->add_option("--azimuth", a.azimuth_deg, "Viewpoint around the up axis, degrees")
      ->capture_default_str()->check(CLI::Range(-360.0, 360.0));
  cmd->add_option("--elevation", a.elevation_deg, "Viewpoint above the plane normal to the up axis, degrees")
      ->capture_default_str()->check(CLI::Range(-89.0, 89.0));
  cmd->add_option("--title", a.title, "Text drawn small at the top-left (e.g. the mesh name)");
  cmd->add_flag("--ids", a.ids, "Draw each piece's id at its centroid");
  cmd->add_flag("-q,--quiet", a.quiet, "Print only errors");
  return cmd;
}

int run_render(const RenderArgs& a) {
  std::string ext = std::filesystem::path(a.output).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext != ".png" && ext != ".svg" && ext != ".pdf")
    throw Error(ExitCode::usage, a.output + ": " +
                                     (ext.empty() ? std::string("no picture type") : "unknown picture type " + ext) +
                                     "; the output must end in .png, .svg or .pdf");
  layout::ModelPictureOptions o;
  o.width_px = a.width_px;
  o.height_px = a.height_px;
  o.up_axis = a.up.empty() ? -1 : a.up[0] - 'x';
  o.azimuth_deg = a.azimuth_deg;
  o.elevation_deg = a.elevation_deg;
  o.title = a.title;
  o.show_ids = a.ids;
  const Design design = read_design(a.design);
  const std::string bytes = ext == ".png"   ? layout::design_png(design, o)
                            : ext == ".svg" ? layout::design_svg(design, o)
                                            : layout::design_pdf(design, o);
  write_file_atomically(a.output, bytes);
  if (!a.quiet)
    std::printf("wrote %s (%d x %d px, %zu pieces)\n", a.output.c_str(), o.width_px, o.height_px,
                design.pieces.size());
  return 0;
}

}  // namespace crdbrd::cli
