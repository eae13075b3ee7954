#pragma once
// `crdbrd render`: a picture of a design as boards (PNG, SVG or PDF by the output's extension).
#include <CLI/CLI.hpp>

#include <string>

namespace crdbrd::cli {

struct RenderArgs {
  std::string design;
  std::string output;
  int width_px = 1200, height_px = 900;
  std::string up;  // x | y | z; empty: the preview PDF's
  double azimuth_deg = 35, elevation_deg = 25;
  std::string title;
  bool ids = false;
  bool quiet = false;
};

CLI::App* add_render_command(CLI::App& app, RenderArgs& a);
int run_render(const RenderArgs& a);

}  // namespace crdbrd::cli
