#pragma once
/// \file quality.hpp
/// Plane-quality sampling (paper §6.2): the "skeleton" planes of a shape, chosen greedily from
/// the whole plane space by the quality measure μ = ∫ V·I·D.
///
/// The measure, as computed here. For a plane P (unit normal n, offset o) and a point x of its
/// polygon (P ∩ solid), the ray x + t·n meets the surface first at distance d_f with outward
/// normal l_f, the ray x − t·n at d_b with normal l_b. Then
///   D(x) = 1 − |d_f − d_b| / (d_f + d_b)          distance symmetry, in [0, 1]
///   I_f  = max(0, n·l_f),  I_b = max(0, −n·l_b)    surface symmetry (Lambert shading with the
///                                                   light against the plane normal), in [0, 1]
///   μ(P) = ∫_polygon D(x) · ½ (V_f·I_f + V_b·I_b) dA          [mm²]
/// where V_f, V_b ∈ {0, 1} are the visibility of the two surface points hit: 1 until a chosen
/// plane's projected volume has reached them. (Integrating over the polygon with the hit points'
/// terms is the paper's integral over the surface Ω seen from the polygon, in the image space
/// its GPU buffers sum over.) A slab's mid-plane scores its area; a plane far off-centre or
/// across curved surface scores less.
///
/// How it is computed: per normal direction, one orthographic layered-depth rasterization of the
/// mesh (every surface crossing of every pixel's ray, sorted) gives d_f, d_b, I and V for every
/// offset at once; each pixel's inside interval contributes a tent function of the offset,
/// summed exactly for all offsets with prefix sums. Coverage is kept on the surface in cells of
/// about a pixel (a voxel of the hit point and its normal's dominant axis), so marking only
/// switches cells off: μ never rises, and the greedy queue is re-evaluated lazily and exactly.
///
/// Geometry only: no I/O. Deterministic for given inputs, whatever the number of cores.
#include <cstddef>
#include <functional>
#include <memory>
#include <vector>

#include "crdbrd/planner/budget.hpp"
#include "crdbrd/planner/geometry.hpp"
#include "crdbrd/planner/mesh.hpp"

namespace crdbrd {

/// `count` nearly uniform unit vectors on the sphere (Saff & Kuijlaars 1997, the spiral points).
/// Deterministic; count ≥ 1.
std::vector<Vec3> saff_kuijlaars_points(int count);

/// The terms of μ for one plane, under the current coverage (for tests and reports).
struct PlaneQualityTerms {
  double mu_mm2 = 0;         ///< μ
  double area_mm2 = 0;       ///< polygon area (pixels inside the solid)
  double mean_d = 0;         ///< area-weighted mean of D over the polygon
  double mean_i = 0;         ///< area-weighted mean of ½ (I_f + I_b), ignoring visibility
  double visible = 0;        ///< area-weighted mean of ½ (V_f + V_b)
};

/// The quality field of one mesh: rasterizes directions, evaluates μ and keeps the coverage.
/// Not thread-safe for concurrent cover(); evaluate() may run concurrently with itself.
class QualityField {
 public:
  /// `resolution`: pixels across the bounding sphere's diameter in every direction's image
  /// (8..1024). Throws Error(usage) for an empty mesh or a bad resolution.
  QualityField(const Mesh& mesh, int resolution = 160);
  ~QualityField();
  QualityField(QualityField&&) noexcept;
  QualityField& operator=(QualityField&&) noexcept;

  /// Centre and radius (mm) of the bounding sphere the plane space is built on.
  Vec3 centre() const;
  double radius_mm() const;
  /// Pixel size of the images (mm).
  double pixel_mm() const;

  /// μ for the planes with unit normal `normal` at the offsets (mm, along `normal` from
  /// centre()): the plane {x : normal·(x − centre) = offset}. One rasterization for all offsets.
  std::vector<double> evaluate(Vec3 normal, const std::vector<double>& offsets_mm) const;
  /// The terms of one plane (normal·x = offset, design coordinates, like Plane).
  PlaneQualityTerms terms(const Plane& plane) const;
  /// Marks the surface points seen from the plane's polygon (its projected volume) as covered.
  void cover(const Plane& plane);
  /// Fraction of the surface area covered so far, in [0, 1].
  double covered_fraction() const;
  /// Length (mm) of the line where two planes' polygons cross inside the solid, measured on
  /// `plane`'s image (0 when they do not meet inside the solid).
  double crossing_length_mm(const Plane& plane, const Plane& other) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct QualityOptions {
  int max_planes = 8;         ///< N skeleton planes at most
  int normals = 4000;         ///< directions: Saff–Kuijlaars points on the whole sphere
  int offsets = 100;          ///< offsets per direction, k·r/offsets for k = 0..offsets−1 (r: bounding radius)
  int resolution = 160;       ///< image pixels across the bounding sphere
  double epsilon = 0.02;      ///< a new plane attaches only where |n_j·n| ≤ epsilon to a chosen plane j
  double min_crossing_mm = 6; ///< ... and their polygons cross inside the solid over at least this
  double min_gain = 0.005;    ///< stop when the best μ falls below this fraction of the first plane's μ
  double coverage_target = 0.99;  ///< stop when this fraction of the surface is covered
  /// Progress (fraction 0..1 of the full-space evaluation); return false to cancel (throws Error(interrupted)).
  std::function<bool(double)> progress;
  /// Checked per direction and per selection step (stage "plane quality"): Error(time_limit).
  Budget budget;
};

struct QualityPlane {
  Plane plane;                ///< design coordinates (normal·x = offset)
  double mu_mm2 = 0;          ///< μ when it was chosen
  int attached_to = -1;       ///< index of the chosen plane it is nearly orthogonal to (-1: the first)
  double coverage_after = 0;  ///< surface fraction covered after choosing it
};

struct QualityResult {
  std::vector<QualityPlane> planes;   ///< in the order chosen
  std::size_t candidates = 0;         ///< planes in the space (normals × offsets)
  std::size_t reevaluated_directions = 0;  ///< directions the lazy queue evaluated again (all offsets each)
  double full_space_s = 0;            ///< wall time of the first evaluation of the whole space
  double selection_s = 0;             ///< wall time of the greedy selection after it
  double total_s = 0;
  double candidates_per_s() const { return full_space_s > 0 ? candidates / full_space_s : 0; }
};

/// §6.2: evaluates the plane space and picks planes greedily (lazy priority queue), each new one
/// nearly orthogonal to an earlier one it crosses, until max_planes, the coverage target or the
/// minimal gain is reached. Throws Error(usage) for bad options.
QualityResult quality_planes(const Mesh& mesh, const QualityOptions& options);

}  // namespace crdbrd
