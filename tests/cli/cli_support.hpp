#pragma once
// Running the crdbrd program from tests: its path, a scratch folder, and a run that collects
// the exit code, stdout and stderr.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace cli_support {

namespace fs = std::filesystem;

inline std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

inline std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct Result {
  int exit_code = -1;
  std::string out, err;
};

/// A fixture with the program ($CRDBRD_BIN, else the build's) and a fresh scratch folder.
class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const char* bin = std::getenv("CRDBRD_BIN");
    bin_ = bin && *bin ? bin : CRDBRD_BIN_DEFAULT;
    ASSERT_TRUE(fs::exists(bin_)) << bin_ << " not found: build the crdbrd target";
    std::string tmpl = (fs::temp_directory_path() / "crdbrd_cli_XXXXXX").string();
    ASSERT_NE(::mkdtemp(tmpl.data()), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override {
    std::error_code ec;
    if (!dir_.empty()) fs::remove_all(dir_, ec);
  }

  std::string write(const std::string& name, const std::string& content) {
    const std::string path = (dir_ / name).string();
    std::ofstream(path, std::ios::binary) << content;
    return path;
  }

  /// Runs `crdbrd ARGS` (ARGS already shell-quoted where needed).
  Result run(const std::string& args) {
    const fs::path out = dir_ / "stdout.txt", err = dir_ / "stderr.txt";
    const std::string cmd = shell_quote(bin_) + " " + args + " >" + shell_quote(out.string()) + " 2>" +
                            shell_quote(err.string()) + " </dev/null";
    const int status = std::system(cmd.c_str());
    Result r;
    if (status != -1 && WIFEXITED(status)) r.exit_code = WEXITSTATUS(status);
    r.out = slurp(out);
    r.err = slurp(err);
    fs::remove(out);
    fs::remove(err);
    return r;
  }

  /// A test mesh from $CRDBRD_TEST_DATA (else the build's).
  static std::string mesh(const char* name) {
    const char* d = std::getenv("CRDBRD_TEST_DATA");
    return (fs::path(d && *d ? d : CRDBRD_TEST_DATA_DEFAULT) / name).string();
  }

  /// The elephant planned into dir_/design.json (grid 4: quick), once per test.
  std::string elephant_design() {
    const std::string path = (dir_ / "design.json").string();
    if (!fs::exists(path)) {
      const Result r = run("plan " + shell_quote(mesh("elephant.off")) + " --grid 4 -q -o " + shell_quote(path));
      EXPECT_EQ(r.exit_code, 0) << r.err;
    }
    return path;
  }

  /// The elephant made into a job on one 600 x 400 sheet (grid 4, 1 s of nesting), once per test.
  std::string elephant_job() {
    const fs::path j = dir_ / "job";
    if (!fs::exists(j / "layout.json")) {
      const Result r = run("make " + shell_quote(mesh("elephant.off")) +
                           " --grid 4 --sheet 600x400 --nest-time 1 -q -o " + shell_quote(j.string()));
      EXPECT_EQ(r.exit_code, 0) << r.err;
    }
    return j.string();
  }

  void expect_error(const Result& r, int code, const std::string& phrase) {
    EXPECT_EQ(r.exit_code, code) << r.err;
    EXPECT_NE(r.err.find(phrase), std::string::npos) << "expected \"" << phrase << "\" in: " << r.err;
  }

  std::string bin_;
  fs::path dir_;
};

}  // namespace cli_support
