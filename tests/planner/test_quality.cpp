// Plane-quality sampling (§6.2): the terms on shapes with known answers (sphere, box, cylinder),
// coverage that never raises μ, the greedy selection's rules and determinism, and the options.
#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "crdbrd/planner/planner.hpp"
#include "crdbrd/planner/quality.hpp"
#include "crdbrd/planner/sampling.hpp"
#include "test_support.hpp"

using namespace crdbrd;
using namespace crdbrd::test_support;

namespace {

constexpr double kPi = 3.14159265358979323846;

/// A UV sphere of radius r around the origin, outward.
Mesh sphere_mesh(double r, int slices = 192, int stacks = 96) {
  Mesh m;
  m.vertices.push_back({0, 0, -r});
  for (int i = 1; i < stacks; ++i) {
    const double th = -kPi / 2 + kPi * i / stacks;
    for (int j = 0; j < slices; ++j) {
      const double ph = 2 * kPi * j / slices;
      m.vertices.push_back({r * std::cos(th) * std::cos(ph), r * std::cos(th) * std::sin(ph), r * std::sin(th)});
    }
  }
  m.vertices.push_back({0, 0, r});
  auto ring = [&](int i, int j) { return static_cast<std::uint32_t>(1 + (i - 1) * slices + (j % slices)); };
  const auto top = static_cast<std::uint32_t>(m.vertices.size() - 1);
  for (int j = 0; j < slices; ++j) m.triangles.push_back({0, ring(1, j + 1), ring(1, j)});
  for (int i = 1; i + 1 < stacks; ++i)
    for (int j = 0; j < slices; ++j) {
      m.triangles.push_back({ring(i, j), ring(i, j + 1), ring(i + 1, j + 1)});
      m.triangles.push_back({ring(i, j), ring(i + 1, j + 1), ring(i + 1, j)});
    }
  for (int j = 0; j < slices; ++j) m.triangles.push_back({ring(stacks - 1, j), ring(stacks - 1, j + 1), top});
  return m;
}

/// A closed cylinder of radius r from x = -half to x = +half, outward.
Mesh cylinder_mesh(double r, double half, int segments = 256) {
  Mesh m;
  for (int s = 0; s < 2; ++s)
    for (int j = 0; j < segments; ++j) {
      const double ph = 2 * kPi * j / segments;
      m.vertices.push_back({s ? half : -half, r * std::cos(ph), r * std::sin(ph)});
    }
  const auto c0 = static_cast<std::uint32_t>(m.vertices.size());
  m.vertices.push_back({-half, 0, 0});
  m.vertices.push_back({half, 0, 0});
  auto at = [&](int s, int j) { return static_cast<std::uint32_t>(s * segments + (j % segments)); };
  for (int j = 0; j < segments; ++j) {
    m.triangles.push_back({at(0, j), at(0, j + 1), at(1, j + 1)});
    m.triangles.push_back({at(0, j), at(1, j + 1), at(1, j)});
    m.triangles.push_back({c0, at(0, j + 1), at(0, j)});
    m.triangles.push_back({c0 + 1, at(1, j), at(1, j + 1)});
  }
  return m;
}

double mu(const QualityField& f, Vec3 n, double offset) { return f.terms(Plane{normalized(n), offset}).mu_mm2; }

}  // namespace

TEST(Quality, TestShapesAreClosedAndOutward) {
  EXPECT_GT(sphere_mesh(50).volume(), 0.99 * 4.0 / 3 * kPi * 50 * 50 * 50);
  EXPECT_GT(cylinder_mesh(30, 80).volume(), 0.99 * kPi * 30 * 30 * 160);
  EXPECT_NEAR(box_mesh({-60, -40, -20}, {60, 40, 20}).volume(), 120.0 * 80 * 40, 1e-6);
}

TEST(Quality, SaffKuijlaarsPointsAreUnitAndSpread) {
  const auto p = saff_kuijlaars_points(4000);
  ASSERT_EQ(p.size(), 4000u);
  Vec3 sum{};
  for (const Vec3& v : p) {
    EXPECT_NEAR(norm(v), 1.0, 1e-12);
    sum = sum + v;
  }
  EXPECT_LT(norm(sum) / 4000, 0.01);  // no side favoured
  // Nearest-neighbour distances: all close to the uniform spacing sqrt(4 pi / N).
  const double spacing = std::sqrt(4 * kPi / 4000);
  for (std::size_t i = 0; i < p.size(); i += 97) {
    double nearest = 10;
    for (std::size_t j = 0; j < p.size(); ++j)
      if (j != i) nearest = std::min(nearest, norm(p[i] - p[j]));
    EXPECT_GT(nearest, 0.5 * spacing) << i;
    EXPECT_LT(nearest, 1.5 * spacing) << i;
  }
  EXPECT_EQ(saff_kuijlaars_points(4000)[1234], p[1234]);
  EXPECT_EQ(saff_kuijlaars_points(1).size(), 1u);
}

TEST(Quality, SphereMatchesTheClosedForm) {
  // Through the centre: D = 1 and I = h/R over the disc: mu = 2/3 pi R^2. At offset o:
  // mu(o) = [2 pi/3 (R^3 - o^3) - pi o (R^2 - o^2)] / R.
  const double R = 50;
  const QualityField f(sphere_mesh(R), 256);
  auto expected = [&](double o) {
    return (2 * kPi / 3 * (R * R * R - o * o * o) - kPi * o * (R * R - o * o)) / R;
  };
  for (Vec3 n : {Vec3{0, 0, 1}, Vec3{1, 0, 0}, Vec3{0.3, -0.5, 0.81}, Vec3{-0.7, 0.7, 0.1}}) {
    const PlaneQualityTerms t = f.terms(Plane{normalized(n), 0});
    EXPECT_NEAR(t.area_mm2, kPi * R * R, 0.01 * kPi * R * R);
    EXPECT_NEAR(t.mean_d, 1.0, 0.01);
    EXPECT_NEAR(t.mean_i, 2.0 / 3, 0.01);
    EXPECT_DOUBLE_EQ(t.visible, 1.0);
    EXPECT_NEAR(t.mu_mm2, expected(0), 0.015 * expected(0)) << n.x << " " << n.y << " " << n.z;
    for (double o : {10.0, 25.0, 40.0}) EXPECT_NEAR(mu(f, n, o), expected(o), 0.02 * expected(0)) << o;
  }
  // The evaluation of all offsets at once (the tent sums) agrees with the direct one.
  std::vector<double> offsets;
  for (int k = 0; k < 20; ++k) offsets.push_back(k * 2.5);
  const auto all = f.evaluate({0.3, -0.5, 0.81}, offsets);
  for (std::size_t k = 0; k < offsets.size(); ++k)
    EXPECT_NEAR(all[k], mu(f, {0.3, -0.5, 0.81}, offsets[k]), 1e-6 * expected(0) + 1e-9) << offsets[k];
}

TEST(Quality, BoxMidPlanesScoreTheirArea) {
  // Faces parallel to the plane: I = 1; D = 1 at the mid-plane and 1 - 2|z|/c off it.
  // The polygon is counted in pixels: its area is off by at most about half its perimeter times
  // a pixel.
  const QualityField f(box_mesh({-60, -40, -20}, {60, 40, 20}), 200);
  const double px = f.pixel_mm();
  EXPECT_NEAR(mu(f, {0, 0, 1}, 0), 120.0 * 80, 200 * px);
  EXPECT_NEAR(mu(f, {0, 0, 1}, 10), 120.0 * 80 * 0.5, 200 * px);
  EXPECT_NEAR(mu(f, {0, 0, -1}, -15), 120.0 * 80 * 0.25, 200 * px);
  EXPECT_NEAR(mu(f, {1, 0, 0}, 0), 80.0 * 40, 120 * px);
  EXPECT_NEAR(mu(f, {0, 1, 0}, 0), 120.0 * 40, 160 * px);
  // Oblique planes see the faces at an angle and off-centre: less than the best mid-plane.
  EXPECT_LT(mu(f, {0.2, 0, 1}, 0), 0.9 * 9600);
  EXPECT_LT(mu(f, {1, 1, 1}, 0), 0.5 * 9600);
  // The whole space: the first skeleton plane is the largest mid-plane.
  QualityOptions o;
  o.max_planes = 1;
  o.normals = 1000;
  o.offsets = 50;
  o.resolution = 128;
  const QualityResult r = quality_planes(box_mesh({-60, -40, -20}, {60, 40, 20}), o);
  ASSERT_EQ(r.planes.size(), 1u);
  EXPECT_GT(std::fabs(r.planes[0].plane.normal.z), 0.995);
  EXPECT_LT(std::fabs(r.planes[0].plane.offset), 1.0);
}

TEST(Quality, CylinderCrossAndLengthwiseCuts) {
  // Across the axis at the middle: caps parallel, symmetric: mu = pi r^2. Along the axis through
  // it: D = 1, I = sqrt(1 - (y/r)^2) over the 2r x L rectangle: mu = L pi r / 2.
  const double r = 30, L = 160;
  const QualityField f(cylinder_mesh(r, L / 2), 256);
  EXPECT_NEAR(mu(f, {1, 0, 0}, 0), kPi * r * r, 0.015 * kPi * r * r);
  EXPECT_NEAR(mu(f, {0, 1, 0}, 0), L * kPi * r / 2, 0.015 * L * kPi * r / 2);
  EXPECT_NEAR(mu(f, {0, 0.6, 0.8}, 0), L * kPi * r / 2, 0.015 * L * kPi * r / 2);  // any plane through the axis
  EXPECT_NEAR(mu(f, {1, 0, 0}, 40), kPi * r * r * 0.5, 0.015 * kPi * r * r);         // D = 1 - 40/80
  // The lengthwise cut wins the whole space.
  QualityOptions o;
  o.max_planes = 2;
  o.normals = 1000;
  o.offsets = 50;
  o.resolution = 128;
  const QualityResult q = quality_planes(cylinder_mesh(r, L / 2), o);
  ASSERT_GE(q.planes.size(), 1u);
  EXPECT_LT(std::fabs(q.planes[0].plane.normal.x), 0.05);
  EXPECT_LT(std::fabs(q.planes[0].plane.offset), 2.0);
}

TEST(Quality, CoverageSwitchesOffOnlyWhatThePlaneSees) {
  QualityField f(box_mesh({-60, -40, -20}, {60, 40, 20}), 200);
  const double x_before = mu(f, {1, 0, 0}, 0), y_before = mu(f, {0, 1, 0}, 10);
  EXPECT_DOUBLE_EQ(f.covered_fraction(), 0.0);
  f.cover(Plane{{0, 0, 1}, 0});
  // The top and bottom faces: 2 x 120 x 80 of the box's 2 (9600 + 3200 + 4800).
  EXPECT_NEAR(f.covered_fraction(), 9600.0 / 17600, 0.01);
  EXPECT_LT(mu(f, {0, 0, 1}, 0), 0.01 * 9600);
  EXPECT_LT(mu(f, {0, 0, 1}, 12), 0.01 * 9600);
  EXPECT_DOUBLE_EQ(mu(f, {1, 0, 0}, 0), x_before);  // the x faces are not seen from a z plane
  EXPECT_DOUBLE_EQ(mu(f, {0, 1, 0}, 10), y_before);
}

TEST(Quality, AddedCoverageNeverRaisesAnyCandidate) {
  const Mesh* mesh = elephant();
  if (!mesh) GTEST_SKIP() << "no test data";
  QualityField f(*mesh, 64);
  const auto normals = saff_kuijlaars_points(300);
  std::vector<double> offsets;
  for (int k = 0; k < 25; ++k) offsets.push_back(k * f.radius_mm() / 25);
  auto all = [&] {
    std::vector<double> v;
    for (const Vec3& n : normals) {
      const auto m = f.evaluate(n, offsets);
      v.insert(v.end(), m.begin(), m.end());
    }
    return v;
  };
  std::vector<double> before = all();
  double covered = 0;
  const Plane cuts[] = {{{0, 0, 1}, 0}, {normalized({1, 0.2, 0}), 10}, {normalized({0.1, 1, 0.3}), -20}, {{1, 0, 0}, 0}};
  for (const Plane& p : cuts) {
    f.cover(p);
    EXPECT_GE(f.covered_fraction(), covered);
    covered = f.covered_fraction();
    const std::vector<double> after = all();
    std::size_t lowered = 0;
    for (std::size_t i = 0; i < after.size(); ++i) {
      // (Up to rounding: the offsets' sums are prefix sums of the pixels' tents.)
      ASSERT_LE(after[i], before[i] + 1e-9 * std::max(1.0, before[i])) << "candidate " << i << " rose after covering";
      lowered += after[i] < before[i] - 1e-9 * std::max(1.0, before[i]);
    }
    EXPECT_GT(lowered, after.size() / 20);  // and coverage does lower many
    before = after;
  }
  EXPECT_GT(covered, 0.5);
  EXPECT_LE(covered, 1.0);
}

TEST(Quality, SelectionIsDeterministicAndAttachesOrthogonally) {
  const Mesh* mesh = elephant();
  if (!mesh) GTEST_SKIP() << "no test data";
  QualityOptions o;
  o.max_planes = 8;
  o.normals = 1500;
  o.offsets = 60;
  o.resolution = 96;
  const QualityResult a = quality_planes(*mesh, o), b = quality_planes(*mesh, o);
  ASSERT_EQ(a.planes.size(), b.planes.size());
  ASSERT_GE(a.planes.size(), 3u);
  EXPECT_EQ(a.candidates, 1500u * 60u);
  double coverage = 0;
  for (std::size_t i = 0; i < a.planes.size(); ++i) {
    const QualityPlane& p = a.planes[i];
    EXPECT_EQ(p.plane.normal, b.planes[i].plane.normal);
    EXPECT_EQ(p.plane.offset, b.planes[i].plane.offset);
    EXPECT_EQ(p.mu_mm2, b.planes[i].mu_mm2);
    EXPECT_GT(p.mu_mm2, 0);
    EXPECT_GE(p.coverage_after, coverage);
    coverage = p.coverage_after;
    if (i == 0) {
      EXPECT_EQ(p.attached_to, -1);
      continue;
    }
    ASSERT_GE(p.attached_to, 0);
    ASSERT_LT(p.attached_to, static_cast<int>(i));
    EXPECT_LE(std::fabs(dot(p.plane.normal, a.planes[static_cast<std::size_t>(p.attached_to)].plane.normal)), o.epsilon);
  }
}

TEST(Quality, BadOptionsAreUsageErrors) {
  const Mesh box = box_mesh({-1, -1, -1}, {1, 1, 1});
  QualityOptions o;
  o.max_planes = 0;
  EXPECT_EQ(caught([&] { quality_planes(box, o); })->code(), ExitCode::usage);
  o = {};
  o.normals = 1;
  EXPECT_EQ(caught([&] { quality_planes(box, o); })->code(), ExitCode::usage);
  o = {};
  o.offsets = 0;
  EXPECT_EQ(caught([&] { quality_planes(box, o); })->code(), ExitCode::usage);
  EXPECT_EQ(caught([&] { QualityField(box, 4); })->code(), ExitCode::usage);
  EXPECT_EQ(caught([&] { QualityField(Mesh{}, 64); })->code(), ExitCode::usage);
}

TEST(Quality, PlaneSpecs) {
  PlaneSpec s = parse_plane_spec("quality:8");
  EXPECT_EQ(s.quality, 8);
  EXPECT_FALSE(s.grid.any());
  s = parse_plane_spec("quality:6+grid:4");
  EXPECT_EQ(s.quality, 6);
  EXPECT_EQ(s.grid.x, 4);
  EXPECT_EQ(s.grid.z, 4);
  s = parse_plane_spec("grid:3x0x5+quality:2");
  EXPECT_EQ(s.quality, 2);
  EXPECT_EQ(s.grid.y, 0);
  EXPECT_EQ(s.grid.z, 5);
  for (const char* bad : {"", "quality", "quality:0", "quality:65", "quality:x", "grid:4+grid:5",
                          "quality:3+quality:4", "grid:0", "random:5", "quality:4+", "+grid:4", "quality:4 grid:4"})
    EXPECT_EQ(caught([&] { parse_plane_spec(bad); })->code(), ExitCode::usage) << bad;
}

TEST(Quality, PlannerUsesTheSkeletonPlanes) {
  const Mesh* mesh = elephant();
  if (!mesh) GTEST_SKIP() << "no test data";
  PlanOptions o;
  o.grid = {};
  o.quality_planes = 6;
  o.quality.normals = 1000;
  o.quality.offsets = 50;
  o.quality.resolution = 96;
  const PlanResult r = plan(*mesh, o);
  EXPECT_EQ(r.quality.planes.size(), r.planes);
  EXPECT_GE(r.design.pieces.size(), 4u);
  EXPECT_NE(r.design.options_summary.find("quality:6"), std::string::npos);
}
