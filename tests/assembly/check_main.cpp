/// crdbrd-check DESIGN.json [--mesh MESH] [--no-mesh] [--threads N]
/// The independent assembly check as a program: prints a report; exit 0 ok, 1 failure, 2 usage.
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>

#include "assembly_check.hpp"

namespace {

int usage(const char* msg) {
  if (msg) std::cerr << "crdbrd-check: " << msg << "\n";
  std::cerr << "usage: crdbrd-check DESIGN.json [--mesh MESH] [--no-mesh] [--threads N]\n"
               "  Checks that a crdbrd design can be assembled: well-formed file, one-part pieces,\n"
               "  collision-free insertion paths, pivot joints, pieces inside the mesh, sane slits.\n"
               "  --mesh MESH   mesh to test inclusion against (default: source.mesh of the design)\n"
               "  --no-mesh     skip the inside-mesh check\n"
               "exit status: 0 constructible, 1 failures found, 2 usage error\n";
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string design, mesh;
  assembly_check::Options opt;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "-h" || a == "--help") {
      usage(nullptr);
      return 2;
    } else if (a == "--mesh") {
      if (++i >= argc) return usage("--mesh needs a file");
      mesh = argv[i];
    } else if (a.rfind("--mesh=", 0) == 0) {
      mesh = a.substr(7);
    } else if (a == "--no-mesh") {
      opt.check_mesh = false;
    } else if (a == "--threads") {
      if (++i >= argc) return usage("--threads needs a number");
      char* end = nullptr;
      long n = std::strtol(argv[i], &end, 10);
      if (!end || *end || n < 0 || n > 256) return usage("--threads needs a number 0..256");
      opt.threads = static_cast<unsigned>(n);
    } else if (!a.empty() && a[0] == '-') {
      return usage(("unknown option " + a).c_str());
    } else if (design.empty()) {
      design = a;
    } else {
      return usage("more than one design file");
    }
  }
  if (design.empty()) return usage("no design file");
  assembly_check::Result r = assembly_check::check_design_file(design, mesh, opt);
  std::cout << "crdbrd-check " << design << "\n" << assembly_check::report(r, 1000);
  return r.ok ? 0 : 1;
}
