#pragma once
/// \file sampling.hpp
/// Where the slicing planes come from: the axis-aligned grid of §6.1 and manual planes (§6.3).
#include <string>
#include <vector>

#include "crdbrd/planner/budget.hpp"
#include "crdbrd/planner/geometry.hpp"
#include "crdbrd/planner/mesh.hpp"

namespace crdbrd {

/// A plane to slice with and where it came from ("grid-x", "manual", ...).
struct SamplePlane {
  Plane plane;
  std::string origin;
};

/// Planes per axis for the grid; 0 on an axis means none on it.
struct GridSpec {
  int x = 0, y = 0, z = 0;
  bool any() const { return x > 0 || y > 0 || z > 0; }
};

/// Parses "N" (N on every axis) or "NxMxK". Throws Error(usage) on anything else.
GridSpec parse_grid_spec(const std::string& text);

/// A plane-sampling recipe: `--planes quality:N+grid:M` (§6.2 skeleton planes, then the grid).
struct PlaneSpec {
  int quality = 0;  ///< skeleton planes by plane quality
  GridSpec grid;    ///< planes per axis
};

/// Parses terms joined by '+': "quality:N" (N = 1..64) and "grid:N" or "grid:NxMxK", each at most
/// once, e.g. "quality:8", "quality:6+grid:4", "grid:8". Throws Error(usage).
PlaneSpec parse_plane_spec(const std::string& text);

/// Parses "nx,ny,nz,d" (the plane nx*x+ny*y+nz*z = d in design millimetres; the normal is
/// normalised and d scaled with it). Throws Error(usage).
Plane parse_plane(const std::string& text);

/// Reads a planes file: one "nx,ny,nz,d" (commas or spaces) per line, '#' starts a comment.
/// Throws Error(file_unreadable / bad_format) naming the file and line.
std::vector<Plane> read_planes_file(const std::string& path);

/// Writes planes as read_planes_file reads them (a comment line, then "nx,ny,nz,d" per line with
/// every double in full precision, %.17g), atomically: reading the file back gives the same bits
/// (a normal already of unit length is not normalised again). Throws Error(write_failed).
void write_planes_file(const std::vector<Plane>& planes, const std::string& path);

/// §6.1: per axis, `count` equidistant planes (spacing = extent / count) whose common phase is
/// chosen by sweeping for the largest total cross-section area. `phase_samples` phases are tried.
/// Checks `budget` (stage "sampling"): throws Error(time_limit) when it runs out.
inline constexpr int kGridPhaseSamples = 64;  ///< grid_planes' default number of phases tried
std::vector<SamplePlane> grid_planes(const Mesh& mesh, const GridSpec& spec, int phase_samples = kGridPhaseSamples,
                                     const Budget& budget = {});

}  // namespace crdbrd
