// crdbrd_bench_mesh_repair: what the self-intersection check (run on every load) and the repair
// cost. Not a test: it prints, it asserts nothing.
//   crdbrd_bench_mesh_repair [--dir DIR]
// Loads the largest of CGAL's meshes (CRDBRD_TEST_DATA), bunny00 subdivided twice (1,206,528
// triangles, 1:4 midpoint split: the same surface, no new intersections), a crumpled sphere (vertices
// moved at random by up to half the radius: thousands of intersecting pairs) and the meshes that
// are repaired. Prints, per mesh, the best of three load_mesh wall times, the time of the
// self-intersection check within it and what was found. Generated meshes are written to DIR
// (default: a temporary folder, removed afterwards).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "mesh_generators.hpp"

using namespace crdbrd;
using crdbrd::bench::subdivide;
namespace fs = std::filesystem;

namespace {

void write_off(const Mesh& m, const fs::path& path) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) {
    std::perror(path.c_str());
    std::exit(1);
  }
  std::fprintf(f, "OFF\n%zu %zu 0\n", m.vertices.size(), m.triangles.size());
  for (const Vec3& v : m.vertices) std::fprintf(f, "%.17g %.17g %.17g\n", v.x, v.y, v.z);
  for (const auto& t : m.triangles) std::fprintf(f, "3 %u %u %u\n", t[0], t[1], t[2]);
  std::fclose(f);
}


/// An octahedron subdivided `levels` times onto the unit sphere, radius 50, then every vertex moved
/// by a random vector of up to `crumple` x radius.
Mesh crumpled_sphere(int levels, double crumple) {
  Mesh m;
  m.vertices = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  m.triangles = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  for (int i = 0; i < levels; ++i) m = subdivide(m);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (Vec3& v : m.vertices) {
    v = (50 / norm(v)) * v;
    v = v + (50 * crumple) * Vec3{u(rng), u(rng), u(rng)};
  }
  return m;
}

void run(const std::string& label, const std::string& path, bool allow) {
  double best = 1e300, best_si = 0;
  MeshReport r;
  std::string error;
  std::size_t triangles = 0;
  for (int i = 0; i < 3; ++i) {
    MeshLoadOptions o;
    o.size_mm = 200;
    o.allow_self_intersections = allow;
    MeshReport rep;
    const auto t0 = std::chrono::steady_clock::now();
    try {
      triangles = load_mesh(path, o, &rep).triangles.size();
      error.clear();
    } catch (const Error& e) {
      error = e.what();
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (s < best) best = s, best_si = rep.self_intersection_s, r = rep;
  }
  std::string found = r.self_intersections ? (r.self_intersections_at_least ? ">= " : "") + std::to_string(r.self_intersections) + " pairs" : "none";
  if (!error.empty()) {
    const auto at = error.find("intersects itself");
    found = at != std::string::npos ? "refused: " + error.substr(at, 60) : "refused: " + error.substr(0, 80);
  }
  std::string repaired;
  if (r.nonmanifold_edges_repaired) repaired += std::to_string(r.nonmanifold_edges_repaired) + " nm edges ";
  if (r.holes_filled) repaired += std::to_string(r.holes_filled) + " holes";
  std::printf("%-28s %10zu %9.3f %9.3f  %-14s %s\n", label.c_str(), triangles ? triangles : r.file_triangles, best,
              best_si, repaired.empty() ? "-" : repaired.c_str(), found.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  fs::path dir;
  bool keep = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--dir") && i + 1 < argc) dir = argv[++i], keep = true;
    else {
      std::fprintf(stderr, "usage: crdbrd_bench_mesh_repair [--dir DIR]\n");
      return 2;
    }
  }
  const char* env = std::getenv("CRDBRD_TEST_DATA");
  const fs::path data = fs::path(env && *env ? env : CRDBRD_TEST_DATA);
  if (dir.empty()) dir = fs::temp_directory_path() / ("crdbrd_bench_repair_" + std::to_string(::getpid()));
  fs::create_directories(dir);

  std::printf("%-28s %10s %9s %9s  %-14s %s\n", "mesh", "triangles", "load s", "SI s", "repaired", "self-intersections");
  // allow: --allow-self-intersections (it changes nothing for local self-intersections, which load
  // anyway; a crumpled surface would be refused once one past 5 % of its triangles cross).
  struct Input {
    const char* name;
    bool allow;
  };
  for (const Input& in : {Input{"bunny00.off", false}, Input{"armadillo.off", false}, Input{"refined_elephant.off", false},
                          Input{"fandisk_large.off", false}, Input{"blade.off", false}, Input{"diplodocus.off", true},
                          Input{"ChineseDragon-10kv.off", true}, Input{"man.off", true}})
    if (fs::exists(data / in.name)) run(in.name, (data / in.name).string(), in.allow);

  if (fs::exists(data / "bunny00.off")) {
    const Mesh bunny = load_mesh((data / "bunny00.off").string(), MeshLoadOptions{});
    const fs::path big = dir / "bunny00_x16.off";
    write_off(subdivide(subdivide(bunny)), big);
    run("bunny00 subdivided x16", big.string(), false);
  }
  for (double crumple : {0.05, 0.5}) {
    const fs::path p = dir / ("crumpled_" + std::to_string(crumple) + ".off");
    write_off(crumpled_sphere(6, crumple), p);
    run("sphere crumpled by " + std::to_string(crumple).substr(0, 4) + " r", p.string(), false);
  }
  if (!keep) fs::remove_all(dir);
  return 0;
}
