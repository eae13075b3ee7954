#pragma once
/// \file slicer.hpp
/// §4.1: a plane through the mesh gives closed polygons with holes; §4.4: gathering surface
/// features near the plane.
#include <vector>

#include "crdbrd/planner/budget.hpp"
#include "crdbrd/planner/geometry.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "crdbrd/planner/polygon.hpp"

namespace crdbrd {

/// Before the polygon clipper sees them, slice loops are thinned (Douglas–Peucker) so that no
/// crossing point is farther than this from the loop kept: 1 µm, ten steps of Clipper's grid,
/// twenty times below the planner's outline tolerance (0.02 mm) and a hundred below any kerf.
inline constexpr double kSliceMergeTolerance_mm = 1e-3;

/// The cross-section of `mesh` with the plane of `frame`, in the frame's (s,t) coordinates, as
/// connected components with holes. Vertices exactly on the plane are treated as lying on its
/// positive side (simulation of simplicity), so the loops are always closed and consistent.
/// gather_mm > 0: every triangle within gather_mm of the plane is projected onto it and united
/// with the cross-section (§4.4). Checks `budget` (stage "slicing") every few thousand triangles.
Region slice_mesh(const Mesh& mesh, const PlaneFrame& frame, double gather_mm = 0, const Budget& budget = {});

/// Area in mm² of the cross-section at `plane` (no polygon building; fast, for sweeps).
double cross_section_area(const Mesh& mesh, const Plane& plane);

}  // namespace crdbrd
