// crdbrd_bench_scaling: how planning time and memory grow with the input (issue 16). Not a test:
// it prints, it asserts nothing.
//   crdbrd_bench_scaling [--timeout S] [--quality N] [--case NAME]...
// Cases (meshes generated here, in mm, planned with the default options: --grid 4, beam 3):
//   cyl-50k .. cyl-400k  a finely divided cylinder (r 50, h 150) whose side is one quad per
//                        segment (2 long slivers) and whose caps are fanned from the centre
//   fan-200k             a prism whose two faces have 200,000 corners each, fanned from their
//                        first corner as a mesh reader fans an OFF face (200k slivers per face)
//   bunny-1.2m           bunny00.off (scaled to 200 mm) split twice into 4 (1.2 M well-shaped triangles)
// --quality N plans with --planes quality:N+grid:4 instead (the plane-quality sampling's cost).
// Each case runs in a child process of its own: wall time per stage, and the peak resident memory
// (the child's ru_maxrss). A case still running after --timeout seconds (default 300) is killed
// and printed as "> S". Last, the growth exponents: the log-log slope of time and memory between
// consecutive cylinder sizes and over the whole series.
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "mesh_generators.hpp"
#include "crdbrd/planner/planner.hpp"

using namespace crdbrd;
using crdbrd::bench::subdivide;

namespace {

constexpr double kPi = 3.14159265358979323846;

/// 4m triangles: m side quads (two slivers each, the full height), two caps of m fan triangles.
Mesh sliver_cylinder(std::size_t triangles) {
  const std::uint32_t m = static_cast<std::uint32_t>(triangles / 4);
  const double r = 50, h0 = -75, h1 = 75;
  Mesh mesh;
  for (std::uint32_t i = 0; i < m; ++i) {
    const double a = 2 * kPi * i / m;
    mesh.vertices.push_back({r * std::cos(a), r * std::sin(a), h0});
    mesh.vertices.push_back({r * std::cos(a), r * std::sin(a), h1});
  }
  const std::uint32_t bottom = 2 * m, top = 2 * m + 1;
  mesh.vertices.push_back({0, 0, h0});
  mesh.vertices.push_back({0, 0, h1});
  for (std::uint32_t i = 0; i < m; ++i) {
    const std::uint32_t j = (i + 1) % m;
    const std::uint32_t b0 = 2 * i, t0 = 2 * i + 1, b1 = 2 * j, t1 = 2 * j + 1;
    mesh.triangles.push_back({b0, b1, t1});
    mesh.triangles.push_back({b0, t1, t0});
    mesh.triangles.push_back({bottom, b1, b0});
    mesh.triangles.push_back({top, t0, t1});
  }
  return mesh;
}

/// A prism (r 50, h 150) whose faces have `corners` corners each, fanned from corner 0; the side
/// is one quad per edge. 4 * corners - 4 triangles.
Mesh fan_prism(std::uint32_t corners) {
  const double r = 50, h0 = -75, h1 = 75;
  Mesh mesh;
  for (std::uint32_t i = 0; i < corners; ++i) {
    const double a = 2 * kPi * i / corners;
    mesh.vertices.push_back({r * std::cos(a), r * std::sin(a), h0});
    mesh.vertices.push_back({r * std::cos(a), r * std::sin(a), h1});
  }
  for (std::uint32_t i = 0; i < corners; ++i) {
    const std::uint32_t j = (i + 1) % corners;
    mesh.triangles.push_back({2 * i, 2 * j, 2 * j + 1});
    mesh.triangles.push_back({2 * i, 2 * j + 1, 2 * i + 1});
  }
  for (std::uint32_t i = 1; i + 1 < corners; ++i) {
    mesh.triangles.push_back({0, 2 * (i + 1), 2 * i});   // bottom, seen from below
    mesh.triangles.push_back({1, 2 * i + 1, 2 * (i + 1) + 1});  // top
  }
  return mesh;
}


Mesh make_case(const std::string& name) {
  if (name.rfind("cyl-", 0) == 0) return sliver_cylinder(static_cast<std::size_t>(std::atof(name.c_str() + 4) * 1000));
  if (name == "fan-200k") return fan_prism(200000);
  if (name == "bunny-1.2m") {
    MeshLoadOptions lo;
    lo.size_mm = 200;
    return subdivide(subdivide(load_mesh(std::string(CRDBRD_TEST_DATA) + "/bunny00.off", lo)));
  }
  throw Error(ExitCode::usage, "unknown case " + name);
}

struct Figures {
  bool ok = false, timed_out = false;
  double triangles = 0, make_s = 0, sampling_s = 0, slicing_s = 0, construction_s = 0, total_s = 0;
  double pieces = 0, peak_mib = 0;
  char error[256] = {};
};

/// Runs one case in a child process; its figures come back through a pipe.
Figures run_case(const std::string& name, double timeout_s, int quality) {
  int fd[2];
  if (::pipe(fd) != 0) std::exit(1);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(fd[0]);
    Figures f;
    try {
      const auto t0 = std::chrono::steady_clock::now();
      const Mesh mesh = make_case(name);
      f.make_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      f.triangles = static_cast<double>(mesh.triangles.size());
      PlanOptions o;
      o.quality_planes = quality;
      const PlanResult r = plan(mesh, o);
      f.sampling_s = r.timings.sampling_s, f.slicing_s = r.timings.slicing_s;
      f.construction_s = r.timings.construction_s, f.total_s = r.timings.total_s;
      f.pieces = static_cast<double>(r.design.pieces.size());
      f.ok = true;
    } catch (const std::exception& e) {
      std::snprintf(f.error, sizeof f.error, "%s", e.what());
    }
    if (::write(fd[1], &f, sizeof f) != static_cast<ssize_t>(sizeof f)) ::_exit(1);
    ::_exit(0);
  }
  ::close(fd[1]);
  Figures f;
  const auto t0 = std::chrono::steady_clock::now();
  int status = 0;
  rusage ru{};
  while (::wait4(pid, &status, WNOHANG, &ru) == 0) {
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > timeout_s) {
      ::kill(pid, SIGKILL);
      ::wait4(pid, &status, 0, &ru);
      f.timed_out = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  if (!f.timed_out && ::read(fd[0], &f, sizeof f) != static_cast<ssize_t>(sizeof f)) f.ok = false;
  ::close(fd[0]);
  f.peak_mib = static_cast<double>(ru.ru_maxrss) / 1024.0;  // kB
  return f;
}

double slope(double x0, double y0, double x1, double y1) { return std::log(y1 / y0) / std::log(x1 / x0); }

}  // namespace

int main(int argc, char** argv) {
  double timeout_s = 300;
  int quality = 0;
  std::vector<std::string> cases;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--timeout") && i + 1 < argc) timeout_s = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--case") && i + 1 < argc) cases.push_back(argv[++i]);
    else if (!std::strcmp(argv[i], "--quality") && i + 1 < argc) quality = std::atoi(argv[++i]);
    else {
      std::fprintf(stderr, "usage: crdbrd_bench_scaling [--timeout S] [--quality N] [--case cyl-50k|cyl-100k|cyl-200k|cyl-400k|fan-200k|bunny-1.2m]...\n");
      return 2;
    }
  }
  if (cases.empty()) cases = {"cyl-50k", "cyl-100k", "cyl-200k", "cyl-400k", "fan-200k", "bunny-1.2m"};
  std::printf("%-11s %10s %9s %9s %9s %13s %9s %7s %9s\n", "case", "triangles", "mesh s", "sampling", "slicing",
              "construction", "total s", "pieces", "peak MiB");
  std::vector<std::pair<double, Figures>> cylinders;
  for (const auto& name : cases) {
    const Figures f = run_case(name, timeout_s, quality);
    if (f.timed_out)
      std::printf("%-11s %10s %9s %9s %9s %13s %8s%.0f %7s %9.0f  (killed)\n", name.c_str(), "", "", "", "", "", ">",
                  timeout_s, "", f.peak_mib);
    else if (!f.ok)
      std::printf("%-11s failed: %s (peak %.0f MiB)\n", name.c_str(), f.error, f.peak_mib);
    else
      std::printf("%-11s %10.0f %9.3f %9.3f %9.3f %13.3f %9.3f %7.0f %9.0f\n", name.c_str(), f.triangles, f.make_s,
                  f.sampling_s, f.slicing_s, f.construction_s, f.total_s, f.pieces, f.peak_mib);
    std::fflush(stdout);
    if (name.rfind("cyl-", 0) == 0 && f.ok) cylinders.push_back({f.triangles, f});
  }
  if (cylinders.size() >= 2) {
    std::printf("\ngrowth exponents of the cylinder series (log-log slope; 1 = linear, 2 = quadratic):\n");
    for (std::size_t i = 1; i < cylinders.size(); ++i) {
      const auto& [n0, a] = cylinders[i - 1];
      const auto& [n1, b] = cylinders[i];
      std::printf("  %7.0f -> %7.0f triangles: time %.2f (sampling %.2f, slicing %.2f), memory %.2f\n", n0, n1,
                  slope(n0, a.total_s, n1, b.total_s), slope(n0, a.sampling_s, n1, b.sampling_s),
                  slope(n0, a.slicing_s, n1, b.slicing_s), slope(n0, a.peak_mib, n1, b.peak_mib));
    }
    const auto& [n0, a] = cylinders.front();
    const auto& [n1, b] = cylinders.back();
    std::printf("  whole series: time %.2f, memory %.2f\n", slope(n0, a.total_s, n1, b.total_s),
                slope(n0, a.peak_mib, n1, b.peak_mib));
  }
  return 0;
}
