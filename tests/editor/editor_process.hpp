#pragma once
/// \file editor_process.hpp
/// `crdbrd edit ARGS` in a child process, for the editor's black-box tests (test_editor_api.cpp,
/// test_editor_browser.cpp): started, its URL read from the "editor: URL" line it prints when it
/// serves, stopped with SIGTERM.
#include <signal.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "../support/child_process.hpp"

namespace crdbrd::editor_test {

/// The program under test: $CRDBRD_BIN, else the build's.
inline std::string crdbrd_bin() { return test_support::env_or("CRDBRD_BIN", CRDBRD_BIN_DEFAULT); }

/// `crdbrd edit ARGS` in a child process (stdout and stderr to DIR/stdout.txt and DIR/stderr.txt),
/// stopped with SIGTERM on destruction. url() and port() are empty / 0 when it did not print its
/// URL within 60 s (an error: exit_code() then says how it ended, err() why).
class EditorProcess {
 public:
  EditorProcess(const std::filesystem::path& dir, std::vector<std::string> args) : dir_(dir) {
    std::filesystem::create_directories(dir);
    args.insert(args.begin(), {crdbrd_bin(), "edit"});
    child_.start(std::move(args), dir / "stdout.txt", dir / "stderr.txt");
    url_ = child_.await_line(dir / "stdout.txt", "editor: ", 60);
    const std::string loopback = "http://127.0.0.1:";
    if (url_.rfind(loopback, 0) == 0) port_ = std::atoi(url_.c_str() + loopback.size());
  }

  const std::string& url() const { return url_; }
  /// The port of a loopback URL (0: none).
  int port() const { return port_; }
  std::string out() const { return test_support::slurp_file(dir_ / "stdout.txt"); }
  std::string err() const { return test_support::slurp_file(dir_ / "stderr.txt"); }
  /// Both, for a failure's message.
  std::string log() const { return out() + err(); }
  /// The exit code once it exited by itself (an error before serving); -1 while it runs.
  int exit_code() const { return child_.exit_code(); }
  /// SIGTERM, then the exit code (-1 if it had to be killed after 30 s).
  int stop() { return child_.stop(SIGTERM, 30); }

 private:
  std::filesystem::path dir_;
  test_support::ChildProcess child_;
  std::string url_;
  int port_ = 0;
};

}  // namespace crdbrd::editor_test
