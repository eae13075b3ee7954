#pragma once
// Test helpers for the device tests that run the crdbrd program itself: where it is, starting it
// in the background with standard input /dev/null (not a terminal) and waiting for its exit code.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "device_support.hpp"

namespace device_test {

/// The crdbrd binary: $CRDBRD_BIN, or the one this build made.
inline std::string crdbrd_bin() {
  const char* b = std::getenv("CRDBRD_BIN");
  return b && *b ? b : CRDBRD_BIN_DEFAULT;
}

/// Starts `crdbrd ARGS` in the background, output to `log`, standard input /dev/null; its pid.
inline pid_t spawn_crdbrd(const std::string& args, const std::filesystem::path& log) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    const std::string cmd = "exec " + layout_test::quote(crdbrd_bin()) + " " + args + " >" +
                            layout_test::quote(log.string()) + " 2>&1 </dev/null";
    ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  return pid;
}

/// Waits for `pid`; its exit code, or -1 when it died from a signal.
inline int wait_exit(pid_t pid) {
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace device_test
