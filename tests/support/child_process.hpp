#pragma once
/// \file child_process.hpp
/// What the black-box tests (tests/station, tests/editor) and the station benchmarks share to run
/// a program from the outside: a child process with its output in files (started, watched for
/// the line it prints when it is up, stopped with a signal), a shell command's output, the
/// environment's defaults and a whole file. Header-only, POSIX.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace crdbrd::test_support {

/// The environment variable, else `fallback` (the build's defaults for CRDBRD_BIN and the data).
inline std::string env_or(const char* name, const char* fallback) {
  const char* v = std::getenv(name);
  return v && *v ? v : fallback;
}

/// A whole file ("" when it cannot be read).
inline std::string slurp_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// A shell command's stdout, and its exit code in `code` (-1 when it did not exit normally).
inline std::string run_capture(const std::string& command, int& code) {
  std::string out;
  FILE* p = ::popen(command.c_str(), "r");
  if (!p) return out;
  char buf[4096];
  while (std::fgets(buf, sizeof buf, p)) out += buf;
  const int st = ::pclose(p);
  code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return out;
}

/// One program in a child process, its stdout and stderr in files; SIGTERM (30 s, then SIGKILL)
/// when it still runs on destruction.
class ChildProcess {
 public:
  ChildProcess() = default;
  ~ChildProcess() { stop(); }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  /// Starts argv[0] (a path) with `argv`; stdout to `out`, stderr to `err` (to `out` as well when
  /// `err` is empty), both truncated.
  void start(std::vector<std::string> argv, const std::filesystem::path& out, const std::filesystem::path& err = {}) {
    pid_ = ::fork();
    if (pid_ == 0) {
      const int out_fd = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int err_fd = err.empty() ? out_fd : ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(out_fd, 1);
      ::dup2(err_fd, 2);
      std::vector<char*> args;
      for (auto& a : argv) args.push_back(a.data());
      args.push_back(nullptr);
      ::execv(args[0], args.data());
      ::_exit(127);
    }
  }

  /// Reads `file` every 100 ms for at most `timeout_s` until it holds `marker` and a newline
  /// after it: then the text between them. "" when the child exited first (exit_code() says how)
  /// or the time ran out.
  std::string await_line(const std::filesystem::path& file, const std::string& marker, double timeout_s) {
    for (int i = 0; i < static_cast<int>(timeout_s * 10) && running(); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      const std::string text = slurp_file(file);
      const std::size_t at = text.find(marker);
      const std::size_t end = at == std::string::npos ? at : text.find('\n', at);
      if (end != std::string::npos) return text.substr(at + marker.size(), end - at - marker.size());
    }
    return "";
  }

  /// Whether it still runs (when it has exited, it is reaped here and exit_code() says how).
  bool running() {
    int st = 0;
    if (pid_ > 0 && ::waitpid(pid_, &st, WNOHANG) == pid_) {
      pid_ = -1;
      exit_code_ = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    }
    return pid_ > 0;
  }

  /// Sends `sig`, then waits up to `timeout_s` for the exit; SIGKILL after that. The exit code
  /// (-1 when it had to be killed or ended by a signal); the same again when it already ended.
  int stop(int sig = SIGTERM, double timeout_s = 30) {
    if (pid_ <= 0) return exit_code_;
    ::kill(pid_, sig);
    for (int i = 0; i < static_cast<int>(timeout_s * 10); ++i) {
      if (!running()) return exit_code_;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    kill9();
    return exit_code_ = -1;
  }

  /// SIGKILL: no chance to clean up (a power cut, an OOM kill); exit_code() is -9 after it.
  void kill9() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGKILL);
    int st = 0;
    ::waitpid(pid_, &st, 0);
    pid_ = -1;
    exit_code_ = -9;
  }

  /// The exit code once it has ended; -1 while it runs (or when it never started).
  int exit_code() const { return exit_code_; }

 private:
  pid_t pid_ = -1;
  int exit_code_ = -1;
};

}  // namespace crdbrd::test_support
