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

  std::string bin_;
  fs::path dir_;
};

}  // namespace cli_support
