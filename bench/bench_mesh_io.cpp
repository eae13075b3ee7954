// crdbrd_bench_mesh_io: how long load_mesh takes per format on a 1.2 M-triangle mesh. Not a test:
// it prints, it asserts nothing.
//   crdbrd_bench_mesh_io [--triangles N] [--dir DIR]
// A torus (R 60, r 25 mm) of N triangles (default 1,200,000) is written as binary STL, ASCII STL,
// OFF, binary PLY, OBJ and 3MF (lib3mf's writer, deflate) in DIR (default: a temporary folder,
// removed afterwards); each is loaded three times and the best wall time is printed, with the file
// size and the throughput.
#include <unistd.h>

#include <Model/COM/NMR_DLLInterfaces.h>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/mesh.hpp"

using namespace crdbrd;
namespace fs = std::filesystem;

namespace {

Mesh torus(std::size_t triangles) {
  const auto n = static_cast<std::size_t>(std::sqrt(static_cast<double>(triangles) / 2 / 2.4));  // minor segments
  const std::size_t m = std::max<std::size_t>(3, triangles / (2 * n));                          // major segments
  Mesh t;
  const double R = 60, r = 25, pi = 3.14159265358979323846;
  for (std::size_t i = 0; i < m; ++i)
    for (std::size_t j = 0; j < n; ++j) {
      const double u = 2 * pi * i / m, v = 2 * pi * j / n;
      t.vertices.push_back({(R + r * std::cos(v)) * std::cos(u), (R + r * std::cos(v)) * std::sin(u), r * std::sin(v)});
    }
  auto id = [&](std::size_t i, std::size_t j) { return static_cast<std::uint32_t>((i % m) * n + j % n); };
  for (std::size_t i = 0; i < m; ++i)
    for (std::size_t j = 0; j < n; ++j) {
      t.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      t.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return t;
}

void put_f(std::string& o, float f) {
  const auto u = std::bit_cast<std::uint32_t>(f);
  for (int i = 0; i < 4; ++i) o += static_cast<char>((u >> (8 * i)) & 0xFF);
}
void put_u(std::string& o, std::uint32_t u) {
  for (int i = 0; i < 4; ++i) o += static_cast<char>((u >> (8 * i)) & 0xFF);
}
std::string num(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.9g", x);
  return b;
}

void save(const std::string& path, const std::string& s) { std::ofstream(path, std::ios::binary) << s; }

void write_all(const Mesh& t, const fs::path& dir) {
  std::string stl(80, ' '), astl = "solid torus\n", off, ply, obj;
  put_u(stl, static_cast<std::uint32_t>(t.triangles.size()));
  for (const auto& f : t.triangles) {
    for (int k = 0; k < 3; ++k) put_f(stl, 0);
    astl += "facet normal 0 0 0\nouter loop\n";
    for (auto i : f) {
      const Vec3 p = t.vertices[i];
      put_f(stl, static_cast<float>(p.x)), put_f(stl, static_cast<float>(p.y)), put_f(stl, static_cast<float>(p.z));
      astl += "vertex " + num(p.x) + " " + num(p.y) + " " + num(p.z) + "\n";
    }
    astl += "endloop\nendfacet\n";
    stl += std::string(2, '\0');
  }
  astl += "endsolid torus\n";
  save((dir / "torus.stl").string(), stl);
  save((dir / "torus-ascii.stl").string(), astl);
  off = "OFF\n" + std::to_string(t.vertices.size()) + " " + std::to_string(t.triangles.size()) + " 0\n";
  ply = "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(t.vertices.size()) +
        "\nproperty float x\nproperty float y\nproperty float z\nelement face " + std::to_string(t.triangles.size()) +
        "\nproperty list uchar int vertex_indices\nend_header\n";
  for (const Vec3& p : t.vertices) {
    off += num(p.x) + " " + num(p.y) + " " + num(p.z) + "\n";
    obj += "v " + num(p.x) + " " + num(p.y) + " " + num(p.z) + "\n";
    put_f(ply, static_cast<float>(p.x)), put_f(ply, static_cast<float>(p.y)), put_f(ply, static_cast<float>(p.z));
  }
  for (const auto& f : t.triangles) {
    off += "3 " + std::to_string(f[0]) + " " + std::to_string(f[1]) + " " + std::to_string(f[2]) + "\n";
    obj += "f " + std::to_string(f[0] + 1) + " " + std::to_string(f[1] + 1) + " " + std::to_string(f[2] + 1) + "\n";
    ply += '\3';
    for (auto i : f) put_u(ply, i);
  }
  save((dir / "torus.off").string(), off);
  save((dir / "torus.ply").string(), ply);
  save((dir / "torus.obj").string(), obj);

  using namespace NMR;
  PLib3MFModel* model = nullptr;
  PLib3MFModelMeshObject* mesh = nullptr;
  PLib3MFModelBuildItem* item = nullptr;
  PLib3MFModelWriter* writer = nullptr;
  std::vector<MODELMESHVERTEX> v;
  for (const Vec3& p : t.vertices) v.push_back({{static_cast<float>(p.x), static_cast<float>(p.y), static_cast<float>(p.z)}});
  std::vector<MODELMESHTRIANGLE> tr;
  for (const auto& f : t.triangles) tr.push_back({{f[0], f[1], f[2]}});
  if (lib3mf_createmodel(&model) != LIB3MF_OK || lib3mf_model_addmeshobject(model, &mesh) != LIB3MF_OK ||
      lib3mf_meshobject_setgeometry(mesh, v.data(), static_cast<DWORD>(v.size()), tr.data(), static_cast<DWORD>(tr.size())) != LIB3MF_OK ||
      lib3mf_model_addbuilditem(model, mesh, nullptr, &item) != LIB3MF_OK ||
      lib3mf_model_querywriter(model, "3mf", &writer) != LIB3MF_OK ||
      lib3mf_writer_writetofileutf8(writer, (dir / "torus.3mf").string().c_str()) != LIB3MF_OK)
    std::fprintf(stderr, "lib3mf could not write torus.3mf\n");
  for (PLib3MFBase* p : {writer, item, mesh, model})
    if (p) lib3mf_release(p);
}

}  // namespace

int main(int argc, char** argv) {
  std::size_t triangles = 1'200'000;
  std::string dir_arg;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--triangles") == 0) triangles = std::strtoull(argv[i + 1], nullptr, 10);
    else if (std::strcmp(argv[i], "--dir") == 0) dir_arg = argv[i + 1];
  }
  fs::path dir = dir_arg;
  if (dir.empty()) {
    std::string tmpl = (fs::temp_directory_path() / "crdbrd_bench_io_XXXXXX").string();
    if (!::mkdtemp(tmpl.data())) return 1;
    dir = tmpl;
  }
  const Mesh t = torus(triangles);
  std::printf("torus: %zu vertices, %zu triangles; writing the files in %s\n", t.vertices.size(), t.triangles.size(),
              dir.c_str());
  write_all(t, dir);
  std::printf("%-16s %10s %10s %10s\n", "file", "MB", "load s", "MB/s");
  for (const char* name : {"torus.stl", "torus-ascii.stl", "torus.off", "torus.ply", "torus.obj", "torus.3mf"}) {
    const std::string path = (dir / name).string();
    double best = 1e30;
    std::size_t tris = 0;
    try {
      for (int rep = 0; rep < 3; ++rep) {
        const auto t0 = std::chrono::steady_clock::now();
        const Mesh m = load_mesh(path, MeshLoadOptions{});
        best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        tris = m.triangles.size();
      }
    } catch (const Error& e) {
      std::printf("%-16s error: %s\n", name, e.what());
      continue;
    }
    const double mb = static_cast<double>(fs::file_size(path)) / 1e6;
    std::printf("%-16s %10.1f %10.3f %10.0f   (%zu triangles)\n", name, mb, best, mb / best, tris);
  }
  if (dir_arg.empty()) fs::remove_all(dir);
  return 0;
}
