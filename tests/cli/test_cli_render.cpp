// End-to-end: `crdbrd render` on a planned elephant, the pictures read back with real readers
// (python3's struct for the PNG header, rsvg-convert for the SVG, pdfinfo for the PDF), and its
// errors with their exit codes.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <regex>
#include <string>

#include "cli_support.hpp"

namespace {

namespace fs = std::filesystem;
using cli_support::Result;
using cli_support::shell_quote;

constexpr int kUsage = 2, kFileUnreadable = 3, kBadFormat = 4, kBadDesign = 8;

bool have_program(const std::string& name) {
  return std::system(("command -v " + shell_quote(name) + " >/dev/null 2>&1").c_str()) == 0;
}

class CliRender : public cli_support::CliTest {
 protected:
  std::string design() { return elephant_design(); }
  std::string out(const std::string& name) const { return (dir_ / name).string(); }
  Result render(const std::string& output, const std::string& options = "") {
    return run("render " + shell_quote(design()) + " -o " + shell_quote(output) + " " + options);
  }
  /// "W H" of a PNG from its IHDR chunk, read by python3's struct; "not a PNG" otherwise.
  Result png_header(const std::string& file) {
    const std::string script =
        "import struct,sys\n"
        "b=open(sys.argv[1],'rb').read(24)\n"
        "ok=b[:8]==b'\\x89PNG\\r\\n\\x1a\\n' and b[12:16]==b'IHDR'\n"
        "print('%d %d' % struct.unpack('>II', b[16:24]) if ok else 'not a PNG')\n";
    return shell("python3 -c " + shell_quote(script) + " " + shell_quote(file));
  }
  /// Runs a shell command; stdout and stderr together in `out`.
  Result shell(const std::string& cmd) {
    Result r;
    FILE* pipe = ::popen((cmd + " 2>&1").c_str(), "r");
    if (!pipe) return r;
    char buf[512];
    while (std::fgets(buf, sizeof buf, pipe)) r.out += buf;
    const int status = ::pclose(pipe);
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return r;
  }
};

TEST_F(CliRender, WritesAPngOfTheAskedSize) {
  const std::string png = out("elephant.png");
  const Result r = render(png, "--width 480 --height 360 --title elephant --ids");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("wrote " + png + " (480 x 360 px, "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(" pieces)"), std::string::npos) << r.out;
  const Result h = png_header(png);
  ASSERT_EQ(h.exit_code, 0) << h.out;
  EXPECT_EQ(h.out, "480 360\n");
  // No temporary file left next to it.
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir_)) files += e.path().extension() == ".png";
  EXPECT_EQ(files, 1);

  // Default size, another viewpoint, quiet.
  const Result q = render(out("z.PNG"), "--up z --azimuth 200 --elevation 40 -q");
  ASSERT_EQ(q.exit_code, 0) << q.err;
  EXPECT_EQ(q.out, "");
  EXPECT_EQ(png_header(out("z.PNG")).out, "1200 900\n");
}

TEST_F(CliRender, WritesSvgAndPdfThatRealReadersAccept) {
  if (!have_program("rsvg-convert") || !have_program("pdfinfo"))
    GTEST_SKIP() << "librsvg2-bin / poppler-utils not installed";
  const std::string svg = out("elephant.svg"), pdf = out("elephant.pdf");
  Result r = render(svg, "--width 400 --height 300");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("(400 x 300 px"), std::string::npos) << r.out;
  const std::string back = out("svg.png");
  const Result c = shell("rsvg-convert -o " + shell_quote(back) + " " + shell_quote(svg));
  ASSERT_EQ(c.exit_code, 0) << c.out;
  EXPECT_EQ(png_header(back).out, "400 300\n");

  r = render(pdf, "--width 400 --height 300 --title 'elephant, grid 4'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Result info = shell("pdfinfo " + shell_quote(pdf));
  ASSERT_EQ(info.exit_code, 0) << info.out;
  EXPECT_TRUE(std::regex_search(info.out, std::regex("Pages:\\s+1\n"))) << info.out;
  EXPECT_NE(info.out.find("400 x 300 pts"), std::string::npos) << info.out;
  EXPECT_NE(info.out.find("elephant, grid 4"), std::string::npos) << info.out;  // the title
}

TEST_F(CliRender, BadInputsAreClearErrors) {
  const std::string png = out("x.png");
  // A missing design file.
  const std::string missing = out("nope.json");
  Result r = run("render " + shell_quote(missing) + " -o " + shell_quote(png));
  EXPECT_EQ(r.exit_code, kFileUnreadable) << r.err;
  EXPECT_NE(r.err.find("nope.json"), std::string::npos) << r.err;
  // A file that is not a design: a mesh, and JSON of another kind.
  r = run("render " + shell_quote(mesh("elephant.off")) + " -o " + shell_quote(png));
  EXPECT_TRUE(r.exit_code == kBadDesign || r.exit_code == kBadFormat) << r.exit_code << r.err;
  EXPECT_NE(r.err.find("elephant.off"), std::string::npos) << r.err;
  r = run("render " + shell_quote(write("other.json", R"({"format": "something else"})")) + " -o " +
          shell_quote(png));
  EXPECT_EQ(r.exit_code, kBadDesign) << r.err;
  EXPECT_FALSE(fs::exists(png));

  // Unknown or no extension: the message names the supported ones.
  for (const char* name : {"x.jpg", "picture"}) {
    r = render(out(name));
    expect_error(r, kUsage, ".png, .svg or .pdf");
    EXPECT_FALSE(fs::exists(out(name)));
  }
  // Sizes and viewpoints out of range.
  expect_error(render(png, "--width 0"), kUsage, "--width");
  expect_error(render(png, "--height 9000"), kUsage, "--height");
  expect_error(render(png, "--up w"), kUsage, "--up");
  expect_error(render(png, "--elevation 90"), kUsage, "--elevation");
  EXPECT_FALSE(fs::exists(png));
  // No output given.
  expect_error(run("render " + shell_quote(design())), kUsage, "--output");
}

}  // namespace
