#pragma once
// Reading the job's files back with real readers in the layout tests: running a program
// (rsvg-convert, pdfinfo, pdftoppm), the python3 that has ezdxf, and tests/layout/read_dxf.py.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <utility>
#include <vector>
#include <sstream>
#include <string>

namespace layout_test {

namespace fs = std::filesystem;

inline std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline std::string quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

struct RunResult {
  int exit_code = -1;
  std::string out;
};

/// Runs a shell command; stdout and stderr captured together.
inline RunResult run(const std::string& command) {
  RunResult r;
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return r;
  std::array<char, 4096> buffer;
  std::size_t n;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) r.out.append(buffer.data(), n);
  const int status = ::pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

inline bool have_program(const std::string& name) {
  return run("command -v " + quote(name) + " >/dev/null").exit_code == 0;
}

/// ezdxf is the Debian package python3-ezdxf, for /usr/bin/python3 (a pyenv python3 on PATH may
/// not have it).
inline std::string python_with_ezdxf() {
  for (const std::string py : {"/usr/bin/python3", "python3"})
    if (run(quote(py) + " -c 'import ezdxf' >/dev/null").exit_code == 0) return py;
  return {};
}

inline fs::path read_dxf_script() {
  const fs::path here = fs::path(__FILE__).parent_path() / "read_dxf.py";
  if (fs::exists(here)) return here;
  return fs::path(CRDBRD_ESICUP_DIR).parent_path().parent_path() / "layout" / "read_dxf.py";
}

struct PdfInfo {
  int pages = 0;
  std::vector<std::pair<double, double>> sizes_mm;
};

/// pdfinfo's page count and every page's size, converted from points to mm.
inline PdfInfo pdf_info(const fs::path& pdf) {
  PdfInfo info;
  const RunResult r = run("pdfinfo -f 1 -l 100000 " + quote(pdf.string()));
  if (r.exit_code != 0) return info;
  std::smatch m;
  if (std::regex_search(r.out, m, std::regex("Pages:\\s+(\\d+)"))) info.pages = std::stoi(m[1]);
  const std::regex size_re("Page\\s+\\d+ size:\\s+([0-9.]+) x ([0-9.]+) pts");
  for (auto it = std::sregex_iterator(r.out.begin(), r.out.end(), size_re); it != std::sregex_iterator(); ++it)
    info.sizes_mm.emplace_back(std::stod((*it)[1]) * 25.4 / 72, std::stod((*it)[2]) * 25.4 / 72);
  return info;
}

}  // namespace layout_test
